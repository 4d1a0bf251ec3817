//! Adapter and device selection for the GPU renderer.

use anyhow::{anyhow, bail, Result};

type SurfaceMaker<'a> = dyn Fn(&wgpu::Instance) -> Result<wgpu::Surface<'static>, wgpu::CreateSurfaceError> + 'a;

/// A device ready for vrsm's passes.
pub struct GpuContext {
    pub adapter: wgpu::Adapter,
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub info: wgpu::AdapterInfo,
    /// Timestamp queries are available (per-pass GPU timing).
    pub timestamps: bool,
    /// The first error wgpu reported outside an error scope (validation, out of memory, device loss),
    /// recorded instead of panicking; see [`GpuContext::check_errors`].
    errors: std::sync::Arc<std::sync::Mutex<Option<String>>>,
}

impl GpuContext {
    /// The adapter wgpu picks, honouring `WGPU_BACKEND` and `WGPU_ADAPTER_NAME`; an error if there is none.
    pub fn new() -> Result<Self> {
        Self::open(None).map(|(ctx, _)| ctx)
    }

    /// Like [`GpuContext::new`], with an adapter that can present to a surface made for `window`, which is
    /// returned too. `window` is anything wgpu can make a surface for (a winit `Arc<Window>`, for example):
    /// the library itself depends on no windowing crate.
    pub fn with_surface<W>(window: W) -> Result<(Self, wgpu::Surface<'static>)>
    where
        W: Into<wgpu::SurfaceTarget<'static>> + Clone,
    {
        let make = |instance: &wgpu::Instance| instance.create_surface(window.clone());
        let (ctx, surface) = Self::open(Some(&make))?;
        Ok((ctx, surface.expect("a surface was asked for")))
    }

    /// Opens the adapter; with `make_surface`, one that can present to the surface it makes.
    fn open(make_surface: Option<&SurfaceMaker>) -> Result<(Self, Option<wgpu::Surface<'static>>)> {
        // WGPU_BACKEND decides when set; otherwise the primary backends (Vulkan, Metal, DX12) first, then GL,
        // so that a GL-only machine (llvmpipe) still gets an adapter without probing GL everywhere.
        let attempts = match wgpu::Backends::from_env() {
            Some(b) => vec![b],
            None => vec![wgpu::Backends::PRIMARY, wgpu::Backends::GL],
        };
        let mut found = None;
        let mut last_error = String::from("no backend tried");
        for backends in attempts {
            let mut desc = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
            desc.backends = backends;
            let instance = wgpu::Instance::new(desc);
            let surface = match make_surface {
                Some(make) => match make(&instance) {
                    Ok(s) => Some(s),
                    Err(e) => {
                        last_error = format!("cannot create a window surface: {e}");
                        continue;
                    }
                },
                None => None,
            };
            match pollster::block_on(wgpu::util::initialize_adapter_from_env_or_default(&instance, surface.as_ref())) {
                Ok(adapter) => {
                    found = Some((adapter, surface));
                    break;
                }
                Err(e) => last_error = e.to_string(),
            }
        }
        let (adapter, surface) = found.ok_or_else(|| {
            anyhow!("no GPU adapter found ({last_error}); install a Vulkan driver (e.g. mesa-vulkan-drivers for lavapipe) or use --renderer cpu")
        })?;
        let info = adapter.get_info();
        check_capabilities(&adapter)
            .map_err(|e| anyhow!("adapter {} ({:?}) cannot run vrsm's passes: {e}", info.name, info.backend))?;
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
        let errors = std::sync::Arc::new(std::sync::Mutex::new(None));
        let sink = errors.clone();
        device.on_uncaptured_error(std::sync::Arc::new(move |e: wgpu::Error| {
            let mut slot = sink.lock().unwrap_or_else(|p| p.into_inner());
            if slot.is_none() {
                *slot = Some(e.to_string());
            }
        }));
        Ok((Self { adapter, device, queue, info, timestamps, errors }, surface))
    }

    /// Fails with the first GPU error recorded since the last check (out of memory, device lost, ...).
    pub fn check_errors(&self) -> Result<()> {
        let mut slot = self.errors.lock().unwrap_or_else(|p| p.into_inner());
        match slot.take() {
            Some(e) => {
                let text: Vec<&str> = e.lines().map(str::trim).filter(|l| !l.is_empty()).collect();
                bail!("GPU error on {}: {}", self.info.name, text.join(" / "))
            }
            None => Ok(()),
        }
    }

    /// "name (backend, device type)".
    pub fn describe(&self) -> String {
        format!("{} ({:?}, {:?})", self.info.name, self.info.backend, self.info.device_type)
    }
}

/// What the passes need beyond WebGPU's baseline, checked before any pipeline is made.
fn check_capabilities(adapter: &wgpu::Adapter) -> Result<()> {
    let downlevel = adapter.get_downlevel_capabilities();
    if !downlevel.flags.contains(wgpu::DownlevelFlags::COMPUTE_SHADERS) {
        bail!("no compute shaders");
    }
    use wgpu::TextureUsages as U;
    for (format, usages, what) in [
        (
            wgpu::TextureFormat::R32Float,
            U::RENDER_ATTACHMENT | U::TEXTURE_BINDING | U::STORAGE_BINDING,
            "R32Float render targets",
        ),
        (
            wgpu::TextureFormat::Rgba32Float,
            U::RENDER_ATTACHMENT | U::TEXTURE_BINDING | U::STORAGE_BINDING,
            "Rgba32Float render and storage targets",
        ),
        (wgpu::TextureFormat::Rgba8Unorm, U::STORAGE_BINDING, "Rgba8Unorm storage textures"),
    ] {
        if !adapter.get_texture_format_features(format).allowed_usages.contains(usages) {
            bail!("no {what}");
        }
    }
    Ok(())
}

/// Checks image, shadow-map and storage-buffer sizes against `device`'s limits.
pub fn check_device_limits(
    device: &wgpu::Device,
    width: u32,
    height: u32,
    shadow_map: u32,
    storage_bytes: &[(&str, u64)],
) -> Result<()> {
    let limits = device.limits();
    let max_dim = limits.max_texture_dimension_2d;
    for (what, v) in [("image width", width), ("image height", height), ("shadow map", shadow_map)] {
        if v > max_dim {
            bail!("{what} {v} exceeds this GPU's largest texture ({max_dim})");
        }
    }
    let max_bytes = limits.max_storage_buffer_binding_size.min(limits.max_buffer_size);
    for (what, bytes) in storage_bytes {
        if *bytes > max_bytes {
            bail!("{what} needs {bytes} bytes, more than this GPU allows in one storage buffer ({max_bytes})");
        }
    }
    Ok(())
}
