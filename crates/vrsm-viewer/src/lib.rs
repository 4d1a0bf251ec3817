//! The vrsm viewer: an interactive view of the GPU pipeline, in a window (`vrsm view`) or in a browser page
//! (`crates/vrsm-web`, WebGPU). An egui panel sets the scene, the method and its parameters, the medium,
//! the light and the exposure. The viewer shows per-pass GPU timings where the adapter grants timestamps,
//! and the paper's debug views. Orbit and fly camera controls are listed in the help overlay (F1).
//! Natively, `--frames N --screenshot FILE` renders N frames, writes the view and exits, for scripts and
//! tests.
//!
//! The two platforms differ only in how the window and the GPU are had ([`run`] and `web::start`): a
//! page cannot block, so the GPU is opened asynchronously and handed to the event loop as a
//! [`ViewerEvent::GpuReady`], which the native viewer sends itself at once. A file dropped on the window
//! (or the page) is shown with the same loaders and errors everywhere.

mod panel;
#[cfg(target_arch = "wasm32")]
pub mod web;

use std::path::PathBuf;
use std::sync::Arc;

use anyhow::{anyhow, Result};
use glam::{Vec2, Vec3};
use web_time::Instant;
use winit::application::ApplicationHandler;
use winit::event::{ElementState, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, EventLoop, EventLoopProxy};
use winit::keyboard::{KeyCode, PhysicalKey};
use winit::window::{Window, WindowId};

use panel::{settings_panel, PanelEdit, PanelInfo};
use vrsm::debug_views::{render_view, DebugView};
use vrsm::gpu::{GpuContext, GpuSceneRenderer};
use vrsm::image_io::rgb8_to_rgba8;
use vrsm::scene::Scene;
use vrsm::{Choice, Method, RenderSettings, SegmentShape, SegmentStorage};

/// The controls, shown in the help overlay.
pub const CONTROLS: &[(&str, &str)] = &[
    ("left drag", "orbit the camera around its target"),
    ("right drag", "pan the target"),
    ("wheel", "zoom (move towards the target)"),
    ("W A S D", "fly forward, left, back, right"),
    ("Q E", "fly down, up"),
    ("shift", "fly faster"),
    ("L + left drag", "swing the selected light around its target"),
    ("P or F12", "save a screenshot (vrsm-screenshot-N.png)"),
    ("F1", "show or hide this help"),
    ("Esc", "quit"),
];

pub struct ViewOptions {
    pub scene: Scene,
    pub settings: RenderSettings,
    pub exposure: f32,
    /// Render this many frames, write `screenshot` and exit.
    pub frames: Option<u32>,
    pub screenshot: Option<PathBuf>,
    /// The adapter to open (`--adapter`, else `WGPU_ADAPTER_NAME`, else the high-performance one).
    pub adapter: vrsm::gpu::AdapterRequest,
    /// Paint each frame into a texture of the window's size instead of the window, never presenting: for
    /// a page's browser test, since headless Chromium cannot read anything back from a device once it
    /// has presented to a canvas (its `mapAsync` then aborts; see docs/design.md).
    pub offscreen: bool,
}

/// What reaches the viewer's event loop from outside its window's events.
pub enum ViewerEvent {
    /// The GPU opened for the viewer's window: at once natively, when the browser's promises resolve in a
    /// page.
    GpuReady(Box<Result<(GpuContext, wgpu::Surface<'static>)>>),
    /// A scene file dropped on the window or the page (or picked in it), read: shown, or its error named
    /// in the panel.
    SceneFile { name: String, scene: Result<Scene> },
}

/// The width of the settings panel, which the scene view leaves free.
const PANEL_WIDTH: u32 = 300;

/// Settings edited in the panel; a change of any of them rebuilds the GPU pipeline.
#[derive(Clone, Copy, PartialEq)]
struct PipelineKey {
    method: Method,
    steps: u32,
    spokes: u32,
    max_segments: u32,
    segment_shape: SegmentShape,
    segment_storage: SegmentStorage,
    shadow_map: u32,
    width: u32,
    height: u32,
    /// Epipolar: samples, step, depth and bend thresholds (the pass is built for them).
    epipolar: (u32, u32, f32, f32),
    froxel_grid: [u32; 3],
    /// Counts the scenes loaded: a new scene (new geometry, another number of lights) needs new passes.
    scene: u32,
}

struct Gfx {
    window: Arc<Window>,
    ctx: &'static GpuContext,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    /// What frames are painted into with [`ViewOptions::offscreen`] (else the window's surface).
    offscreen: Option<wgpu::Texture>,
    egui_ctx: egui::Context,
    egui_state: egui_winit::State,
    egui_renderer: egui_wgpu::Renderer,
    /// The shown pipeline: what it was made for, and the texture that shows its frames.
    pipeline: Option<(PipelineKey, RenderSettings, GpuSceneRenderer<'static>, egui::TextureId)>,
    debug_texture: Option<egui::TextureHandle>,
}

struct Viewer {
    opts: ViewOptions,
    /// Sends [`ViewerEvent`]s to the event loop.
    proxy: EventLoopProxy<ViewerEvent>,
    window: Option<Arc<Window>>,
    gfx: Option<Gfx>,
    error: Option<anyhow::Error>,
    frame: u32,
    show_help: bool,
    view: Option<DebugView>,
    debug_dirty: bool,
    timings: Vec<(String, f64)>,
    last_total: [Option<f64>; 2],
    frame_ms: f64,
    last_frame: Instant,
    dragging: Option<(MouseButton, Vec2)>,
    light_key: bool,
    /// The light that the panel edits and L + drag swings.
    selected_light: usize,
    /// The built-in scene shown, if it is one; the scenes loaded so far.
    scene_name: Option<&'static str>,
    scenes_loaded: u32,
    /// The last frame is still on the GPU ([`Viewer::redraw`]).
    in_flight: Arc<std::sync::atomic::AtomicBool>,
    keys: std::collections::HashSet<KeyCode>,
    shift: bool,
    screenshots: u32,
    status: String,
}

/// Runs the viewer in a window until it is closed (or has rendered `opts.frames`).
#[cfg(not(target_arch = "wasm32"))]
pub fn run(opts: ViewOptions) -> Result<()> {
    if std::env::var_os("DISPLAY").is_none() && std::env::var_os("WAYLAND_DISPLAY").is_none() {
        anyhow::bail!(
            "vrsm view needs a display (DISPLAY or WAYLAND_DISPLAY is unset); use `vrsm render --view ...` headless"
        );
    }
    let event_loop = EventLoop::with_user_event().build().map_err(|e| anyhow!("cannot open the display: {e}"))?;
    let mut viewer = Viewer::new(opts, &event_loop);
    event_loop.run_app(&mut viewer).map_err(|e| anyhow!("window event loop failed: {e}"))?;
    match viewer.error {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

impl Viewer {
    fn new(opts: ViewOptions, event_loop: &EventLoop<ViewerEvent>) -> Self {
        Self {
            opts,
            proxy: event_loop.create_proxy(),
            window: None,
            gfx: None,
            error: None,
            frame: 0,
            show_help: false,
            view: None,
            debug_dirty: true,
            timings: Vec::new(),
            last_total: [None, None],
            frame_ms: 0.0,
            last_frame: Instant::now(),
            dragging: None,
            light_key: false,
            selected_light: 0,
            scene_name: None,
            scenes_loaded: 0,
            in_flight: Default::default(),
            keys: Default::default(),
            shift: false,
            screenshots: 0,
            status: String::new(),
        }
    }

    /// Makes the window (a canvas that fills the page, in a browser) and starts opening the GPU for it.
    fn open_window(&mut self, event_loop: &ActiveEventLoop) -> Result<()> {
        let attrs = Window::default_attributes().with_title("vrsm — volumetric radial shadow maps");
        // A page's style sizes its canvas.
        #[cfg(target_arch = "wasm32")]
        let attrs = web::window_attributes(attrs)?;
        #[cfg(not(target_arch = "wasm32"))]
        let attrs = {
            let cam = &self.opts.scene.camera;
            let (width, height) = (cam.width.clamp(320, 1600) + PANEL_WIDTH, cam.height.clamp(720, 1000));
            attrs.with_inner_size(winit::dpi::PhysicalSize::new(width, height))
        };
        let window = Arc::new(event_loop.create_window(attrs).map_err(|e| anyhow!("cannot create a window: {e}"))?);
        self.window = Some(window.clone());
        let (request, proxy) = (self.opts.adapter.clone(), self.proxy.clone());
        let open = async move {
            let ready = GpuContext::with_surface_async(window, &request).await;
            // The loop is gone only when the viewer has quit.
            let _ = proxy.send_event(ViewerEvent::GpuReady(Box::new(ready)));
        };
        #[cfg(target_arch = "wasm32")]
        wasm_bindgen_futures::spawn_local(open);
        #[cfg(not(target_arch = "wasm32"))]
        pollster::block_on(open);
        Ok(())
    }

    /// Configures the window's surface and the UI once the GPU is open.
    fn gpu_ready(&mut self, ready: Result<(GpuContext, wgpu::Surface<'static>)>) -> Result<()> {
        let window = self.window.clone().expect("the GPU is opened for a window");
        #[allow(unused_mut)] // named by the page in a browser, where WebGPU may give no name
        let (mut ctx, surface) = ready.map_err(|e| e.context("vrsm view"))?;
        #[cfg(target_arch = "wasm32")]
        if ctx.info.name == vrsm::gpu::UNNAMED_ADAPTER {
            ctx.info.name = web::page_adapter().unwrap_or(ctx.info.name);
        }
        // The context lives for the rest of the process, so the pipeline may borrow it.
        let ctx: &'static GpuContext = Box::leak(Box::new(ctx));
        let size = window.inner_size();
        let caps = surface.get_capabilities(&ctx.adapter);
        let (Some(&first), Some(&alpha_mode)) = (caps.formats.first(), caps.alpha_modes.first()) else {
            anyhow::bail!("the adapter {} cannot present to this window", ctx.info.name);
        };
        let format = match self.opts.offscreen {
            true => wgpu::TextureFormat::Rgba8Unorm,
            false => caps.formats.iter().copied().find(|f| !f.is_srgb()).unwrap_or(first),
        };
        // Copyable where it can be, for a page's capture of what it shows (`web::request_capture`). A
        // WebGPU canvas can always be (wgpu lists only RENDER_ATTACHMENT among a canvas's usages).
        let copyable = match cfg!(target_arch = "wasm32") {
            true => wgpu::TextureUsages::COPY_SRC,
            false => caps.usages & wgpu::TextureUsages::COPY_SRC,
        };
        let config = wgpu::SurfaceConfiguration {
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | copyable,
            format,
            width: size.width.max(1),
            height: size.height.max(1),
            present_mode: wgpu::PresentMode::AutoVsync,
            desired_maximum_frame_latency: 2,
            alpha_mode,
            view_formats: vec![],
            color_space: Default::default(),
        };
        let egui_ctx = egui::Context::default();
        let egui_state = egui_winit::State::new(egui_ctx.clone(), egui::ViewportId::ROOT, &window, None, None, None);
        let egui_renderer = egui_wgpu::Renderer::new(&ctx.device, format, Default::default());
        log(&format!("vrsm view: {}", ctx.describe()));
        self.gfx = Some(Gfx {
            window: window.clone(),
            ctx,
            surface,
            config,
            offscreen: None,
            egui_ctx,
            egui_state,
            egui_renderer,
            pipeline: None,
            debug_texture: None,
        });
        self.resize(size);
        window.request_redraw();
        Ok(())
    }

    /// The scene view follows the window, less the panel.
    fn resize(&mut self, size: winit::dpi::PhysicalSize<u32>) {
        let Some(gfx) = self.gfx.as_mut() else { return };
        gfx.config.width = size.width.max(1);
        gfx.config.height = size.height.max(1);
        match self.opts.offscreen {
            false => gfx.surface.configure(&gfx.ctx.device, &gfx.config),
            true => {
                gfx.offscreen = Some(gfx.ctx.device.create_texture(&wgpu::TextureDescriptor {
                    label: Some("viewer::offscreen"),
                    size: wgpu::Extent3d {
                        width: gfx.config.width,
                        height: gfx.config.height,
                        depth_or_array_layers: 1,
                    },
                    mip_level_count: 1,
                    sample_count: 1,
                    dimension: wgpu::TextureDimension::D2,
                    format: gfx.config.format,
                    usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
                    view_formats: &[],
                }))
            }
        }
        self.opts.scene.camera.width = size.width.saturating_sub(PANEL_WIDTH).max(64);
        self.opts.scene.camera.height = size.height.max(64);
    }

    /// Shows the built-in scene `name` at the current view's size, with the current settings.
    fn load_scene(&mut self, name: &'static str) -> Result<()> {
        let desc = vrsm::scene::builtin::desc(name)?;
        let scene = desc.build(std::path::Path::new(".")).map_err(|e| e.context(format!("scene {name}")))?;
        self.show_scene(scene);
        self.scene_name = Some(name);
        Ok(())
    }

    /// Shows a scene file's scene, or names its error in the panel (and the log).
    fn show_file(&mut self, name: &str, scene: Result<Scene>) {
        match scene {
            Ok(scene) => {
                let triangles: usize = scene.meshes.iter().map(|m| m.triangles.len()).sum();
                self.status = format!("{name}: {triangles} triangles, {} lights", scene.lights.len());
                log(&format!("vrsm view: loaded {}", self.status));
                self.show_scene(scene);
                self.scene_name = None;
            }
            Err(e) => {
                self.status = format!("{name}: {e:#}");
                log(&format!("vrsm view: could not load {}", self.status));
            }
        }
    }

    /// Shows `scene` from its own camera at the current view's size, with the current settings.
    fn show_scene(&mut self, mut scene: Scene) {
        scene.camera.width = self.opts.scene.camera.width;
        scene.camera.height = self.opts.scene.camera.height;
        self.opts.settings = self.opts.settings.with_view_spokes(&scene).with_view_froxels(&scene);
        self.opts.scene = scene;
        self.scenes_loaded += 1;
        self.selected_light = 0;
        self.debug_dirty = true;
    }

    fn key(&self) -> PipelineKey {
        let s = &self.opts.settings;
        PipelineKey {
            method: s.method,
            steps: s.steps,
            spokes: s.spokes,
            max_segments: s.max_segments,
            segment_shape: s.segment_shape,
            segment_storage: s.segment_storage,
            shadow_map: s.shadow_map,
            width: self.opts.scene.camera.width,
            height: self.opts.scene.camera.height,
            epipolar: (s.epipolar_samples, s.epipolar_step, s.epipolar_depth_threshold, s.epipolar_bend_threshold),
            froxel_grid: s.froxel_grid,
            scene: self.scenes_loaded,
        }
    }

    /// One frame: the scene through the GPU pipeline, the debug view if one is shown, the UI, the paint.
    /// None while the last one is still on the GPU (false): frames are not waited for, and where no
    /// surface paces them (offscreen) they would otherwise queue up faster than a slow adapter runs them.
    fn redraw(&mut self) -> Result<bool> {
        let gfx = self.gfx.as_ref().expect("initialised");
        // Runs the callback below natively (a no-op in a page, whose browser runs it).
        gfx.ctx.device.poll(wgpu::PollType::Poll).map_err(|e| anyhow!("GPU device lost: {e}"))?;
        if self.in_flight.swap(true, std::sync::atomic::Ordering::AcqRel) {
            return Ok(false);
        }
        let dt = self.last_frame.elapsed().as_secs_f32().min(0.1);
        self.fly(dt);
        let scene_texture = self.render_scene()?;
        self.refresh_debug_view();
        let output = self.run_ui(scene_texture);
        self.paint(output)?;
        let in_flight = self.in_flight.clone();
        let gfx = self.gfx.as_ref().expect("initialised");
        gfx.ctx.queue.on_submitted_work_done(move || in_flight.store(false, std::sync::atomic::Ordering::Release));
        Ok(true)
    }

    /// Renders the scene, rebuilding the GPU pipeline when a setting it was made for changed; returns the
    /// egui texture that shows it.
    fn render_scene(&mut self) -> Result<egui::TextureId> {
        let key = self.key();
        let gfx = self.gfx.as_mut().expect("initialised");
        let ctx = gfx.ctx;
        if gfx.pipeline.as_ref().map(|p| p.0) != Some(key) {
            match GpuSceneRenderer::for_display(ctx, &self.opts.scene, &self.opts.settings, self.opts.exposure) {
                Ok(r) => {
                    if let Some((_, _, _, id)) = gfx.pipeline.take() {
                        gfx.egui_renderer.free_texture(&id);
                    }
                    let view = r.display_texture().create_view(&Default::default());
                    let id = gfx.egui_renderer.register_native_texture(&ctx.device, &view, wgpu::FilterMode::Linear);
                    gfx.pipeline = Some((key, self.opts.settings, r, id));
                    self.debug_dirty = true;
                }
                // Settings the device cannot run (a pass beyond the device's limits, say) are named in the
                // panel, and the view goes back to those it was showing.
                Err(e) => match &gfx.pipeline {
                    Some((shown, settings, _, _)) if shown.scene == key.scene => {
                        self.status = format!("{e:#}");
                        self.opts.settings = *settings;
                    }
                    _ => return Err(e),
                },
            }
        }
        let (_, _, renderer, scene_texture) = gfx.pipeline.as_mut().expect("built above");
        let scene = &self.opts.scene;
        renderer.set_view(&scene.camera, &scene.lights, &scene.medium);
        renderer.set_exposure(self.opts.exposure);
        // Never waited for: the times shown are of a frame a little earlier.
        let timing = renderer.frame_with(vrsm::gpu::FrameClock::Display)?;
        if !timing.passes.is_empty() {
            if self.timings.is_empty() {
                // The browser test looks for this line where the adapter has timestamps.
                log(&format!("vrsm view: GPU times of {} passes came back", timing.passes.len()));
            }
            self.timings = timing.passes.iter().map(|p| (p.name.clone(), p.ms)).collect();
        }
        // The frame's own timestamp scope (gaps and clears included).
        if let Some(total) = timing.frame_ms {
            self.last_total[(renderer.method() == Method::Traditional) as usize] = Some(total);
        }
        self.frame_ms = self.last_frame.elapsed().as_secs_f64() * 1e3;
        self.last_frame = Instant::now();
        Ok(*scene_texture)
    }

    /// Redraws the debug view from the CPU passes (at most 640×360) when it is shown and out of date.
    fn refresh_debug_view(&mut self) {
        let (Some(view), true) = (self.view, self.debug_dirty) else { return };
        self.debug_dirty = false;
        let mut settings = self.opts.settings;
        settings.shadow_map = settings.shadow_map.min(1024);
        let mut small = self.opts.scene.clone();
        small.camera.width = small.camera.width.min(640);
        small.camera.height = small.camera.height.min(360);
        match render_view(&small, &settings, view) {
            Ok(image) => {
                // The in-scatter is radiance (tone-mapped like PNG output); the other views are display-ready.
                let rgb = if view == DebugView::Inscatter {
                    image.to_srgb8(self.opts.exposure)
                } else {
                    image.display_rgb8()
                };
                let size = [image.width as usize, image.height as usize];
                let color = egui::ColorImage::from_rgba_unmultiplied(size, &rgb8_to_rgba8(&rgb));
                let gfx = self.gfx.as_mut().expect("initialised");
                gfx.debug_texture = Some(gfx.egui_ctx.load_texture("debug_view", color, egui::TextureOptions::NEAREST));
            }
            Err(e) => self.status = format!("{e:#}"),
        }
    }

    /// Runs the UI (settings panel, the image, the help overlay) and applies what the user changed.
    fn run_ui(&mut self, scene_texture: egui::TextureId) -> egui::FullOutput {
        let gfx = self.gfx.as_mut().expect("initialised");
        let raw = gfx.egui_state.take_egui_input(&gfx.window);
        let mut edit = PanelEdit {
            settings: self.opts.settings,
            scene: self.opts.scene.clone(),
            exposure: self.opts.exposure,
            view: self.view,
            show_help: self.show_help,
            selected_light: self.selected_light,
            scene_name: self.scene_name,
        };
        let info = PanelInfo {
            summary: renderer_summary(gfx),
            timings: self.timings.clone(),
            frame_ms: self.frame_ms,
            totals: self.last_total,
            status: self.status.clone(),
            scenes: &vrsm::scene::builtin::NAMES,
        };
        let debug_texture = gfx.debug_texture.as_ref().map(|t| (t.id(), t.size_vec2()));
        let full = gfx.egui_ctx.run_ui(raw, |ui| {
            egui::Panel::right("settings").min_size(280.0).show(ui, |ui| settings_panel(ui, &mut edit, &info));
            egui::CentralPanel::default().show(ui, |ui| {
                let avail = ui.available_size();
                match (edit.view, debug_texture) {
                    (Some(_), Some((id, size))) => {
                        let s = (avail.x / size.x).min(avail.y / size.y);
                        ui.image(egui::load::SizedTexture::new(id, size * s));
                    }
                    _ => {
                        ui.image(egui::load::SizedTexture::new(scene_texture, avail));
                    }
                }
            });
            if edit.show_help {
                egui::Window::new("controls").show(ui.ctx(), |ui| {
                    for (k, what) in CONTROLS {
                        ui.label(format!("{k:<16} {what}"));
                    }
                });
            }
        });
        gfx.egui_state.handle_platform_output(&gfx.window, full.platform_output.clone());
        let (old, new) = (&self.opts.settings, &edit.settings);
        let maps_changed = (new.shadow_map, new.steps, new.spokes) != (old.shadow_map, old.steps, old.spokes);
        let view_changed = edit.scene.lights != self.opts.scene.lights
            || edit.scene.medium != self.opts.scene.medium
            || edit.view != self.view;
        if maps_changed || view_changed {
            self.debug_dirty = true;
        }
        self.opts.settings = edit.settings;
        self.opts.scene = edit.scene;
        self.opts.exposure = edit.exposure;
        self.view = edit.view;
        self.show_help = edit.show_help;
        self.selected_light = edit.selected_light;
        if let Some(name) = edit.scene_name.filter(|n| Some(*n) != self.scene_name) {
            // A scene that cannot be had (the dragon without its file, in a page) is named in the panel.
            match self.load_scene(name) {
                Ok(()) => self.status.clear(),
                Err(e) => self.status = format!("{e:#}"),
            }
        }
        full
    }

    /// Paints the UI into the window's next frame.
    fn paint(&mut self, full: egui::FullOutput) -> Result<()> {
        let gfx = self.gfx.as_mut().expect("initialised");
        let ctx = gfx.ctx;
        let current = gfx.offscreen.is_none().then(|| gfx.surface.get_current_texture());
        let frame = match current {
            None => None,
            Some(wgpu::CurrentSurfaceTexture::Success(f) | wgpu::CurrentSurfaceTexture::Suboptimal(f)) => Some(f),
            Some(other) => {
                gfx.surface.configure(&ctx.device, &gfx.config);
                self.status = format!("could not get a frame from the window surface: {other:?}");
                return Ok(());
            }
        };
        let texture = match (&frame, &gfx.offscreen) {
            (Some(frame), _) => &frame.texture,
            (None, offscreen) => offscreen.as_ref().expect("an offscreen frame when there is no surface frame"),
        };
        let screen = egui_wgpu::ScreenDescriptor {
            size_in_pixels: [gfx.config.width, gfx.config.height],
            pixels_per_point: full.pixels_per_point,
        };
        let jobs = gfx.egui_ctx.tessellate(full.shapes, full.pixels_per_point);
        for (id, deltas) in &full.textures_delta.set {
            for delta in deltas.iter() {
                gfx.egui_renderer.update_texture(&ctx.device, &ctx.queue, *id, delta);
            }
        }
        let mut encoder =
            ctx.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("viewer::encoder") });
        let extra = gfx.egui_renderer.update_buffers(&ctx.device, &ctx.queue, &mut encoder, &jobs, &screen);
        let target = texture.create_view(&Default::default());
        {
            let pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("viewer::ui_pass"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &target,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: None,
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            gfx.egui_renderer.render(&mut pass.forget_lifetime(), &jobs, &screen);
        }
        #[cfg(target_arch = "wasm32")]
        let capture = web::capture_if_requested(ctx, &mut encoder, texture);
        ctx.queue.submit(extra.into_iter().chain([encoder.finish()]));
        #[cfg(target_arch = "wasm32")]
        if let Some(capture) = capture {
            capture.finish();
        }
        if let Some(frame) = frame {
            ctx.queue.present(frame);
        }
        for id in &full.textures_delta.free {
            gfx.egui_renderer.free_texture(id);
        }
        ctx.check_errors()?;
        Ok(())
    }

    /// Writes the current scene view (or debug view) as PNG.
    fn screenshot(&mut self, path: &std::path::Path) -> Result<()> {
        let gfx = self.gfx.as_ref().expect("initialised");
        let (_, _, renderer, _) = gfx.pipeline.as_ref().ok_or_else(|| anyhow!("nothing rendered yet"))?;
        let texture = renderer.display_texture();
        let bytes = vrsm::gpu::read_rgba8(&gfx.ctx.device, &gfx.ctx.queue, texture)?;
        let image = vrsm::image_io::Image::from_rgba8(texture.width(), texture.height(), &bytes);
        vrsm::image_io::OutputFile::create(path)?.commit_srgb8(&image)?;
        log(&format!("screenshot -> {}", path.display()));
        Ok(())
    }

    fn fly(&mut self, dt: f32) {
        let cam = &mut self.opts.scene.camera;
        let forward = (cam.target - cam.position).normalize();
        let right = forward.cross(cam.up).normalize();
        let speed = if self.shift { 8.0 } else { 2.5 } * dt;
        let mut m = Vec3::ZERO;
        for (k, d) in [
            (KeyCode::KeyW, forward),
            (KeyCode::KeyS, -forward),
            (KeyCode::KeyD, right),
            (KeyCode::KeyA, -right),
            (KeyCode::KeyE, Vec3::Y),
            (KeyCode::KeyQ, -Vec3::Y),
        ] {
            if self.keys.contains(&k) {
                m += d;
            }
        }
        if m != Vec3::ZERO {
            cam.position += m * speed;
            cam.target += m * speed;
            self.debug_dirty = true;
        }
    }

    fn drag(&mut self, button: MouseButton, delta: Vec2) {
        let (yaw, pitch) = (-delta.x * 0.005, -delta.y * 0.005);
        let rotate = |p: Vec3, c: Vec3| {
            let v = p - c;
            let r = v.length();
            let mut az = v.z.atan2(v.x) + yaw;
            let mut el = (v.y / r).clamp(-1.0, 1.0).asin() + pitch;
            el = el.clamp(-1.45, 1.45);
            az %= std::f32::consts::TAU;
            c + r * Vec3::new(el.cos() * az.cos(), el.sin(), el.cos() * az.sin())
        };
        if self.light_key && button == MouseButton::Left {
            let pose = self.opts.scene.lights[self.selected_light].pose_mut();
            pose.position = rotate(pose.position, pose.target);
        } else {
            let cam = &mut self.opts.scene.camera;
            match button {
                MouseButton::Left => cam.position = rotate(cam.position, cam.target),
                MouseButton::Right => {
                    let forward = (cam.target - cam.position).normalize();
                    let right = forward.cross(cam.up).normalize();
                    let up = right.cross(forward);
                    let scale = (cam.target - cam.position).length() * 0.002;
                    let shift = (-right * delta.x + up * delta.y) * scale;
                    cam.position += shift;
                    cam.target += shift;
                }
                _ => {}
            }
        }
        self.debug_dirty = true;
    }
}

fn renderer_summary(gfx: &Gfx) -> String {
    gfx.ctx.describe()
}

/// The scene a file dropped on the native window holds: a TOML or glTF scene file, or an OBJ or PLY mesh
/// on the paper's stage (as `vrsm render --scene` and `--mesh` read them).
fn read_scene_file(path: &std::path::Path) -> Result<Scene> {
    let name = path.to_string_lossy().to_ascii_lowercase();
    let mesh = [".obj", ".ply", ".obj.gz", ".ply.gz"].iter().any(|ext| name.ends_with(ext));
    match mesh {
        true => vrsm::scene::builtin::with_mesh(path)?.build(std::path::Path::new(".")),
        false => vrsm::scene::SceneDesc::load(path).map(|(_, scene)| scene),
    }
}

/// A line for the user: the terminal natively, the browser's console in a page.
fn log(line: &str) {
    #[cfg(target_arch = "wasm32")]
    web::log(line);
    #[cfg(not(target_arch = "wasm32"))]
    eprintln!("{line}");
}

impl Viewer {
    /// Ends the viewer with `e`: [`run`] returns it natively; a page shows it in place of the canvas.
    fn fail(&mut self, event_loop: &ActiveEventLoop, e: anyhow::Error) {
        #[cfg(target_arch = "wasm32")]
        web::show_error(&format!("{e:#}"));
        self.error = Some(e);
        event_loop.exit();
    }
}

impl ApplicationHandler<ViewerEvent> for Viewer {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.window.is_none() {
            if let Err(e) = self.open_window(event_loop) {
                self.fail(event_loop, e);
            }
        }
    }

    fn user_event(&mut self, event_loop: &ActiveEventLoop, event: ViewerEvent) {
        match event {
            ViewerEvent::GpuReady(ready) => {
                if let Err(e) = self.gpu_ready(*ready) {
                    self.fail(event_loop, e);
                }
            }
            ViewerEvent::SceneFile { name, scene } => self.show_file(&name, scene),
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        let Some(gfx) = self.gfx.as_mut() else { return };
        let consumed = gfx.egui_state.on_window_event(&gfx.window, &event).consumed;
        match event {
            WindowEvent::CloseRequested => event_loop.exit(),
            WindowEvent::Resized(size) => self.resize(size),
            WindowEvent::DroppedFile(path) => {
                let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
                self.show_file(&name, read_scene_file(&path));
            }
            WindowEvent::RedrawRequested => {
                match self.redraw() {
                    Ok(true) => self.frame += 1,
                    Ok(false) => {
                        self.gfx.as_ref().expect("drawn before").window.request_redraw();
                        return;
                    }
                    Err(e) => {
                        self.fail(event_loop, e);
                        return;
                    }
                }
                if self.frame == 1 {
                    // The browser test times the first frame by this line.
                    log(&format!("vrsm view: first frame ({})", self.opts.settings.method.name()));
                }
                if let Some(n) = self.opts.frames {
                    if self.frame >= n {
                        if let Some(path) = self.opts.screenshot.clone() {
                            if let Err(e) = self.screenshot(&path) {
                                self.error = Some(e);
                            }
                        }
                        event_loop.exit();
                        return;
                    }
                }
                if let Some(g) = &self.gfx {
                    g.window.request_redraw();
                }
            }
            WindowEvent::KeyboardInput { event, .. } if !consumed => {
                if let PhysicalKey::Code(code) = event.physical_key {
                    let down = event.state == ElementState::Pressed;
                    match code {
                        KeyCode::ShiftLeft | KeyCode::ShiftRight => self.shift = down,
                        KeyCode::KeyL => self.light_key = down,
                        // A page is closed by its tab.
                        KeyCode::Escape if down && !cfg!(target_arch = "wasm32") => event_loop.exit(),
                        KeyCode::F1 if down => self.show_help = !self.show_help,
                        KeyCode::KeyP | KeyCode::F12 if down && cfg!(target_arch = "wasm32") => {
                            self.status = "screenshots are the native viewer's (vrsm view)".to_string();
                        }
                        KeyCode::KeyP | KeyCode::F12 if down => {
                            self.screenshots += 1;
                            let path = PathBuf::from(format!("vrsm-screenshot-{}.png", self.screenshots));
                            if let Err(e) = self.screenshot(&path) {
                                self.status = format!("{e:#}");
                            }
                        }
                        _ => {}
                    }
                    if down {
                        self.keys.insert(code);
                    } else {
                        self.keys.remove(&code);
                    }
                }
            }
            WindowEvent::MouseInput { state, button, .. } if !consumed => {
                self.dragging = if state == ElementState::Pressed { Some((button, Vec2::NAN)) } else { None };
            }
            WindowEvent::CursorMoved { position, .. } => {
                let p = Vec2::new(position.x as f32, position.y as f32);
                if let Some((button, last)) = self.dragging {
                    if last.is_finite() && !consumed {
                        self.drag(button, p - last);
                    }
                    self.dragging = Some((button, p));
                }
            }
            WindowEvent::MouseWheel { delta, .. } if !consumed => {
                let amount = match delta {
                    MouseScrollDelta::LineDelta(_, y) => y,
                    MouseScrollDelta::PixelDelta(p) => p.y as f32 / 40.0,
                };
                let cam = &mut self.opts.scene.camera;
                let v = cam.position - cam.target;
                cam.position = cam.target + v * (1.0 - 0.1 * amount).clamp(0.2, 5.0);
                self.debug_dirty = true;
            }
            _ => {}
        }
    }

    fn about_to_wait(&mut self, _event_loop: &ActiveEventLoop) {
        if let Some(g) = &self.gfx {
            g.window.request_redraw();
        }
    }
}
