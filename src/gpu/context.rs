//! Adapter and device selection for the GPU renderer.

use anyhow::{anyhow, bail, Result};

/// A device ready for vrsm's passes.
pub struct GpuContext {
    pub adapter: wgpu::Adapter,
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub info: wgpu::AdapterInfo,
    /// Timestamp queries are available (per-pass GPU timing).
    pub timestamps: bool,
}

impl GpuContext {
    /// The adapter wgpu picks, honouring `WGPU_BACKEND` and `WGPU_ADAPTER_NAME`; an error if there is none.
    pub fn new() -> Result<Self> {
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let adapter = pollster::block_on(wgpu::util::initialize_adapter_from_env_or_default(&instance, None))
            .map_err(|e| anyhow!("no GPU adapter found ({e}); install a Vulkan driver (e.g. mesa-vulkan-drivers for lavapipe) or use --renderer cpu"))?;
        let info = adapter.get_info();
        let timestamps = adapter.features().contains(wgpu::Features::TIMESTAMP_QUERY);
        let required_features = if timestamps { wgpu::Features::TIMESTAMP_QUERY } else { wgpu::Features::empty() };
        // Ask for the adapter's own limits so that large images and buffers work where the hardware allows.
        let required_limits = adapter.limits();
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("vrsm::device"),
            required_features,
            required_limits,
            ..Default::default()
        }))
        .map_err(|e| anyhow!("could not open a device on {} ({:?}): {e}", info.name, info.backend))?;
        Ok(Self { adapter, device, queue, info, timestamps })
    }

    /// "name (backend, device type)".
    pub fn describe(&self) -> String {
        format!("{} ({:?}, {:?})", self.info.name, self.info.backend, self.info.device_type)
    }

    /// Checks sizes against the device limits before any GPU work.
    pub fn check_limits(&self, width: u32, height: u32, shadow_map: u32, storage_bytes: &[(&str, u64)]) -> Result<()> {
        let limits = self.device.limits();
        let max_dim = limits.max_texture_dimension_2d;
        for (what, v) in [("image width", width), ("image height", height), ("shadow map", shadow_map)] {
            if v > max_dim {
                bail!("{what} {v} exceeds this GPU's largest texture ({max_dim}) on {}", self.info.name);
            }
        }
        for (what, bytes) in storage_bytes {
            if *bytes > limits.max_storage_buffer_binding_size as u64 || *bytes > limits.max_buffer_size {
                bail!(
                    "{what} needs {bytes} bytes, more than this GPU allows in one storage buffer ({}) on {}",
                    (limits.max_storage_buffer_binding_size as u64).min(limits.max_buffer_size),
                    self.info.name
                );
            }
        }
        Ok(())
    }
}
