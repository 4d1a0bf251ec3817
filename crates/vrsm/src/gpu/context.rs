//! Adapter and device selection for the GPU renderer.

use anyhow::{anyhow, bail, Result};

type SurfaceMaker<'a> = dyn Fn(&wgpu::Instance) -> Result<wgpu::Surface<'static>, wgpu::CreateSurfaceError> + 'a;

/// A device ready for vrsm's passes.
pub struct GpuContext {
    /// Kept as long as the device: a browser stops presenting to a canvas whose instance is gone.
    pub instance: wgpu::Instance,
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

/// How [`GpuContext::open`] treats a software adapter (`DeviceType::Cpu`: lavapipe, llvmpipe, SwiftShader,
/// WARP), the CPU emulating a GPU. Its times are a CPU's, so a benchmark that lands on one while a GPU sits
/// unused (wgpu 30 reached it by name, or a container lacks the GPU's graphics driver) measures the wrong
/// machine.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum SoftwareAdapters {
    /// Any adapter: rendering, the viewer and the tests (CI has only lavapipe).
    #[default]
    Allow,
    /// A software adapter only where no hardware adapter exists (`vrsm bench` without `--allow-software`).
    RefuseBesideHardware,
    /// No software adapter at all (`vrsm bench --require-hardware`, `scripts/gpu-table1.sh`).
    Refuse,
}

/// Which adapter [`GpuContext::open`] opens.
#[derive(Clone, Debug, Default)]
pub struct AdapterRequest {
    /// The first adapter whose name contains this (case-insensitive; `vrsm --adapter`, else
    /// `WGPU_ADAPTER_NAME`); an error listing the adapters that exist when none does. `None`: the
    /// high-performance adapter (`PowerPreference::HighPerformance`, or `WGPU_POWER_PREF` where set).
    pub name: Option<String>,
    pub software: SoftwareAdapters,
    /// The limits the device is opened with.
    pub limits: DeviceLimits,
}

/// The limits [`GpuContext::open`] asks the device for.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum DeviceLimits {
    /// The adapter's own, so that large images and buffers work where the hardware allows.
    #[default]
    Adapter,
    /// WebGPU's defaults (`wgpu::Limits::default()`: 8 storage buffers per shader stage, 4 bind groups,
    /// 16 KiB of workgroup memory, 128 MiB storage bindings), all that a browser grants without asking:
    /// a native test opens one to find a pass that would not run in a page.
    WebGpuDefaults,
}

impl AdapterRequest {
    /// The adapter `WGPU_ADAPTER_NAME` names, if set and not empty; any adapter kind.
    pub fn from_env() -> Self {
        let name = std::env::var("WGPU_ADAPTER_NAME").ok().filter(|n| !n.trim().is_empty());
        Self { name, software: SoftwareAdapters::Allow, limits: DeviceLimits::Adapter }
    }

    /// `name` where given, else `WGPU_ADAPTER_NAME`.
    pub fn named(name: Option<&str>, software: SoftwareAdapters) -> Self {
        let name = name.map(str::to_string).or(Self::from_env().name);
        Self { name, software, limits: DeviceLimits::Adapter }
    }
}

/// The adapter asked for cannot be had: no adapter has the name asked for, or the one chosen is a software
/// adapter that [`SoftwareAdapters`] refuses. Unlike "no adapter at all", a caller that falls back to the
/// CPU renderer when there is no GPU should not fall back on this: it was asked for something specific
/// (`anyhow::Error::downcast_ref::<AdapterChoiceError>()` tells them apart).
#[derive(Debug)]
pub struct AdapterChoiceError(pub String);

impl std::fmt::Display for AdapterChoiceError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for AdapterChoiceError {}

/// A software adapter: the CPU emulating a GPU.
pub fn is_software(info: &wgpu::AdapterInfo) -> bool {
    info.device_type == wgpu::DeviceType::Cpu
}

/// "name (backend, device type, driver driver_info)", e.g. "llvmpipe (LLVM 15.0.6, 256 bits) (Vulkan, Cpu,
/// llvmpipe Mesa 22.3.6)".
pub fn describe_adapter(info: &wgpu::AdapterInfo) -> String {
    let driver =
        [info.driver.trim(), info.driver_info.trim()].into_iter().filter(|s| !s.is_empty()).collect::<Vec<_>>();
    let driver = if driver.is_empty() { String::new() } else { format!(", {}", driver.join(" ")) };
    format!("{} ({:?}, {:?}{driver})", info.name, info.backend, info.device_type)
}

/// [`GpuContext::info`]'s name where the adapter gives none (a browser's WebGPU adapter may not).
pub const UNNAMED_ADAPTER: &str = "unnamed";

impl GpuContext {
    /// The adapter `WGPU_ADAPTER_NAME` names, else the high-performance one, honouring `WGPU_BACKEND`; an
    /// error if there is none, or if the named one does not exist.
    pub fn new() -> Result<Self> {
        Self::open(&AdapterRequest::from_env())
    }

    /// The adapter `request` asks for; an error naming the adapters that exist where it names none of them,
    /// or naming the adapter where `request.software` refuses it.
    ///
    /// This blocks until the device is open, which a browser cannot do: a page calls
    /// [`GpuContext::open_async`].
    pub fn open(request: &AdapterRequest) -> Result<Self> {
        pollster::block_on(Self::open_async(request))
    }

    /// [`GpuContext::open`] without blocking: what a page (wasm32, WebGPU) awaits.
    pub async fn open_async(request: &AdapterRequest) -> Result<Self> {
        Self::open_with(request, None).await.map(|(ctx, _)| ctx)
    }

    /// Like [`GpuContext::new`], with an adapter that can present to a surface made for `window`, which is
    /// returned too. `window` is anything wgpu can make a surface for (a winit `Arc<Window>`, for example):
    /// the library itself depends on no windowing crate.
    pub fn with_surface<W>(window: W) -> Result<(Self, wgpu::Surface<'static>)>
    where
        W: Into<wgpu::SurfaceTarget<'static>> + Clone,
    {
        Self::with_surface_for(window, &AdapterRequest::from_env())
    }

    /// [`GpuContext::with_surface`] on the adapter `request` asks for.
    pub fn with_surface_for<W>(window: W, request: &AdapterRequest) -> Result<(Self, wgpu::Surface<'static>)>
    where
        W: Into<wgpu::SurfaceTarget<'static>> + Clone,
    {
        pollster::block_on(Self::with_surface_async(window, request))
    }

    /// [`GpuContext::with_surface_for`] without blocking: what a page awaits for its canvas.
    pub async fn with_surface_async<W>(window: W, request: &AdapterRequest) -> Result<(Self, wgpu::Surface<'static>)>
    where
        W: Into<wgpu::SurfaceTarget<'static>> + Clone,
    {
        let make = |instance: &wgpu::Instance| instance.create_surface(window.clone());
        let (ctx, surface) = Self::open_with(request, Some(&make)).await?;
        Ok((ctx, surface.expect("a surface was asked for")))
    }

    /// Opens the adapter; with `make_surface`, one that can present to the surface it makes.
    async fn open_with(
        request: &AdapterRequest,
        make_surface: Option<&SurfaceMaker<'_>>,
    ) -> Result<(Self, Option<wgpu::Surface<'static>>)> {
        // WGPU_BACKEND decides when set; otherwise the primary backends (Vulkan, Metal, DX12) first, then GL,
        // so that a GL-only machine (llvmpipe) still gets an adapter without probing GL everywhere.
        let attempts = match wgpu::Backends::from_env() {
            Some(b) => vec![b],
            None => vec![wgpu::Backends::PRIMARY, wgpu::Backends::GL],
        };
        let wanted = request.name.as_deref().map(str::to_lowercase);
        let mut found = None;
        let mut last_error = String::from("no backend tried");
        // Every adapter seen (that can present to the surface, where there is one), for the messages and
        // for the question whether a hardware adapter exists.
        let mut seen: Vec<wgpu::AdapterInfo> = Vec::new();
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
            let adapters: Vec<wgpu::Adapter> = instance
                .enumerate_adapters(backends)
                .await
                .into_iter()
                .filter(|a| surface.as_ref().is_none_or(|s| a.is_surface_supported(s)))
                .collect();
            seen.extend(adapters.iter().map(|a| a.get_info()));
            let chosen = match &wanted {
                Some(name) => adapters.into_iter().find(|a| a.get_info().name.to_lowercase().contains(name.as_str())),
                None => {
                    let options = wgpu::RequestAdapterOptions {
                        power_preference: wgpu::PowerPreference::from_env()
                            .unwrap_or(wgpu::PowerPreference::HighPerformance),
                        compatible_surface: surface.as_ref(),
                        force_fallback_adapter: false,
                        ..Default::default()
                    };
                    match instance.request_adapter(&options).await {
                        Ok(a) => Some(a),
                        Err(e) => {
                            last_error = e.to_string();
                            None
                        }
                    }
                }
            };
            if let Some(adapter) = chosen {
                found = Some((instance, adapter, surface));
                break;
            }
        }
        let list = || match seen.is_empty() {
            true => "none".to_string(),
            false => seen.iter().map(describe_adapter).collect::<Vec<_>>().join("; "),
        };
        let (instance, adapter, surface) = match (found, &request.name) {
            (Some(found), _) => found,
            (None, Some(name)) => {
                return Err(AdapterChoiceError(format!(
                    "no GPU adapter's name contains \"{name}\" (asked for by --adapter or WGPU_ADAPTER_NAME); the \
                     adapters here: {}",
                    list()
                ))
                .into())
            }
            (None, None) => bail!(
                "no GPU adapter found ({last_error}); install a Vulkan driver (e.g. mesa-vulkan-drivers for \
                 lavapipe) or use --renderer cpu"
            ),
        };
        let mut info = adapter.get_info();
        if info.name.trim().is_empty() {
            info.name = UNNAMED_ADAPTER.to_string();
        }
        if is_software(&info) {
            let hardware: Vec<String> = seen.iter().filter(|i| !is_software(i)).map(describe_adapter).collect();
            match request.software {
                SoftwareAdapters::Allow => {}
                SoftwareAdapters::RefuseBesideHardware if hardware.is_empty() => {}
                SoftwareAdapters::RefuseBesideHardware => {
                    return Err(AdapterChoiceError(format!(
                        "adapter {} is a software adapter (the CPU emulating a GPU), refused where a hardware \
                         adapter exists: {}",
                        describe_adapter(&info),
                        hardware.join("; ")
                    ))
                    .into())
                }
                SoftwareAdapters::Refuse => {
                    return Err(AdapterChoiceError(format!(
                        "adapter {} is a software adapter (the CPU emulating a GPU), refused: its times would be \
                         a CPU's (the adapters here: {})",
                        describe_adapter(&info),
                        list()
                    ))
                    .into())
                }
            }
        }
        check_capabilities(&adapter)
            .map_err(|e| anyhow!("adapter {} ({:?}) cannot run vrsm's passes: {e}", info.name, info.backend))?;
        let timestamps = adapter.features().contains(wgpu::Features::TIMESTAMP_QUERY);
        let required_features = if timestamps { wgpu::Features::TIMESTAMP_QUERY } else { wgpu::Features::empty() };
        let required_limits = match request.limits {
            DeviceLimits::Adapter => adapter.limits(),
            DeviceLimits::WebGpuDefaults => wgpu::Limits::default(),
        };
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: Some("vrsm::device"),
                required_features,
                required_limits,
                ..Default::default()
            })
            .await
            .map_err(|e| anyhow!("could not open a device on {} ({:?}): {e}", info.name, info.backend))?;
        let errors = std::sync::Arc::new(std::sync::Mutex::new(None));
        let sink = errors.clone();
        device.on_uncaptured_error(std::sync::Arc::new(move |e: wgpu::Error| {
            let mut slot = sink.lock().unwrap_or_else(|p| p.into_inner());
            if slot.is_none() {
                *slot = Some(e.to_string());
            }
        }));
        Ok((Self { instance, adapter, device, queue, info, timestamps, errors }, surface))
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

    /// [`GpuContext::describe`] with the driver: "name (backend, device type, driver driver_info)".
    pub fn describe_with_driver(&self) -> String {
        describe_adapter(&self.info)
    }

    /// The adapter is a software one ([`SoftwareAdapters`]).
    pub fn is_software(&self) -> bool {
        is_software(&self.info)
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
