//! `vrsm view`: an interactive window on the GPU pipeline. An egui panel sets the method and its
//! parameters, the medium, the light and the exposure. The viewer shows per-pass GPU timings and the
//! paper's debug views. Orbit and fly camera controls are listed in the help overlay (F1).
//! `--frames N --screenshot FILE` renders N frames, writes the view and exits, for scripts and tests.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

use anyhow::{anyhow, Context, Result};
use glam::{Vec2, Vec3};
use winit::application::ApplicationHandler;
use winit::event::{ElementState, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, EventLoop};
use winit::keyboard::{KeyCode, PhysicalKey};
use winit::window::{Window, WindowId};

use vrsm::debug_views::{render_view, DebugView};
use vrsm::gpu::{GpuContext, GpuSceneRenderer};
use vrsm::image_io::rgb8_to_rgba8;
use vrsm::scene::{Light, Scene};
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
}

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
}

struct Gfx {
    window: Arc<Window>,
    ctx: &'static GpuContext,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    egui_ctx: egui::Context,
    egui_state: egui_winit::State,
    egui_renderer: egui_wgpu::Renderer,
    pipeline: Option<(PipelineKey, GpuSceneRenderer<'static>, egui::TextureId)>,
    debug_texture: Option<egui::TextureHandle>,
}

struct Viewer {
    opts: ViewOptions,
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
    keys: std::collections::HashSet<KeyCode>,
    shift: bool,
    screenshots: u32,
    status: String,
}

pub fn run(opts: ViewOptions) -> Result<()> {
    if std::env::var_os("DISPLAY").is_none() && std::env::var_os("WAYLAND_DISPLAY").is_none() {
        anyhow::bail!(
            "vrsm view needs a display (DISPLAY or WAYLAND_DISPLAY is unset); use `vrsm render --view ...` headless"
        );
    }
    let event_loop = EventLoop::new().map_err(|e| anyhow!("cannot open the display: {e}"))?;
    let mut viewer = Viewer {
        opts,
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
        keys: Default::default(),
        shift: false,
        screenshots: 0,
        status: String::new(),
    };
    event_loop.run_app(&mut viewer).map_err(|e| anyhow!("window event loop failed: {e}"))?;
    match viewer.error {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

impl Viewer {
    fn init(&mut self, event_loop: &ActiveEventLoop) -> Result<()> {
        let cam = &self.opts.scene.camera;
        let attrs = Window::default_attributes().with_title("vrsm — volumetric radial shadow maps").with_inner_size(
            winit::dpi::PhysicalSize::new(cam.width.clamp(320, 1600) + 300, cam.height.clamp(720, 1000)),
        );
        let window = Arc::new(event_loop.create_window(attrs).map_err(|e| anyhow!("cannot create a window: {e}"))?);
        let (ctx, surface) = GpuContext::with_surface_for(window.clone(), &self.opts.adapter).context("vrsm view")?;
        // The context lives for the rest of the process, so the pipeline may borrow it.
        let ctx: &'static GpuContext = Box::leak(Box::new(ctx));
        let size = window.inner_size();
        let caps = surface.get_capabilities(&ctx.adapter);
        let (Some(&first), Some(&alpha_mode)) = (caps.formats.first(), caps.alpha_modes.first()) else {
            anyhow::bail!("the adapter {} cannot present to this window", ctx.info.name);
        };
        let format = caps.formats.iter().copied().find(|f| !f.is_srgb()).unwrap_or(first);
        let config = wgpu::SurfaceConfiguration {
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            format,
            width: size.width.max(1),
            height: size.height.max(1),
            present_mode: wgpu::PresentMode::AutoVsync,
            desired_maximum_frame_latency: 2,
            alpha_mode,
            view_formats: vec![],
            color_space: Default::default(),
        };
        surface.configure(&ctx.device, &config);
        let egui_ctx = egui::Context::default();
        let egui_state = egui_winit::State::new(egui_ctx.clone(), egui::ViewportId::ROOT, &window, None, None, None);
        let egui_renderer = egui_wgpu::Renderer::new(&ctx.device, format, Default::default());
        eprintln!("vrsm view: {}", ctx.describe());
        self.gfx = Some(Gfx {
            window,
            ctx,
            surface,
            config,
            egui_ctx,
            egui_state,
            egui_renderer,
            pipeline: None,
            debug_texture: None,
        });
        Ok(())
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
        }
    }

    /// One frame: the scene through the GPU pipeline, the debug view if one is shown, the UI, the paint.
    fn redraw(&mut self) -> Result<()> {
        let scene_texture = self.render_scene()?;
        self.refresh_debug_view();
        let output = self.run_ui(scene_texture);
        self.paint(output)
    }

    /// Renders the scene, rebuilding the GPU pipeline when a setting it was made for changed; returns the
    /// egui texture that shows it.
    fn render_scene(&mut self) -> Result<egui::TextureId> {
        let key = self.key();
        let gfx = self.gfx.as_mut().expect("initialised");
        let ctx = gfx.ctx;
        if gfx.pipeline.as_ref().map(|p| p.0) != Some(key) {
            if let Some((_, _, id)) = gfx.pipeline.take() {
                gfx.egui_renderer.free_texture(&id);
            }
            let r = GpuSceneRenderer::for_display(ctx, &self.opts.scene, &self.opts.settings, self.opts.exposure)?;
            let view = r.display_texture().create_view(&Default::default());
            let id = gfx.egui_renderer.register_native_texture(&ctx.device, &view, wgpu::FilterMode::Linear);
            gfx.pipeline = Some((key, r, id));
            self.debug_dirty = true;
        }
        let (_, renderer, scene_texture) = gfx.pipeline.as_mut().expect("built above");
        let scene = &self.opts.scene;
        renderer.set_view(&scene.camera, &scene.lights, &scene.medium);
        renderer.set_exposure(self.opts.exposure);
        let timing = renderer.frame_with(vrsm::gpu::FrameClock::Timestamps)?;
        self.timings = timing.passes.iter().map(|p| (p.name.clone(), p.ms)).collect();
        // The frame's own timestamp scope (gaps and clears included), else its wall clock.
        let total = timing.frame_ms.unwrap_or(timing.wall_ms);
        self.last_total[(renderer.method() == Method::Traditional) as usize] = Some(total);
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
        };
        let info = PanelInfo {
            summary: renderer_summary(gfx),
            timings: self.timings.clone(),
            frame_ms: self.frame_ms,
            totals: self.last_total,
            status: self.status.clone(),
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
        full
    }

    /// Paints the UI into the window's next frame.
    fn paint(&mut self, full: egui::FullOutput) -> Result<()> {
        let gfx = self.gfx.as_mut().expect("initialised");
        let ctx = gfx.ctx;
        let frame = match gfx.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(f) | wgpu::CurrentSurfaceTexture::Suboptimal(f) => f,
            other => {
                gfx.surface.configure(&ctx.device, &gfx.config);
                self.status = format!("could not get a frame from the window surface: {other:?}");
                return Ok(());
            }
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
        let target = frame.texture.create_view(&Default::default());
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
        ctx.queue.submit(extra.into_iter().chain([encoder.finish()]));
        ctx.queue.present(frame);
        for id in &full.textures_delta.free {
            gfx.egui_renderer.free_texture(id);
        }
        ctx.check_errors()?;
        Ok(())
    }

    /// Writes the current scene view (or debug view) as PNG.
    fn screenshot(&mut self, path: &std::path::Path) -> Result<()> {
        let gfx = self.gfx.as_ref().expect("initialised");
        let (_, renderer, _) = gfx.pipeline.as_ref().ok_or_else(|| anyhow!("nothing rendered yet"))?;
        let texture = renderer.display_texture();
        let bytes = vrsm::gpu::read_rgba8(&gfx.ctx.device, &gfx.ctx.queue, texture)?;
        let image = vrsm::image_io::Image::from_rgba8(texture.width(), texture.height(), &bytes);
        vrsm::image_io::OutputFile::create(path)?.commit_srgb8(&image)?;
        eprintln!("screenshot -> {}", path.display());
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

impl ApplicationHandler for Viewer {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.gfx.is_none() {
            if let Err(e) = self.init(event_loop) {
                self.error = Some(e);
                event_loop.exit();
            }
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        let Some(gfx) = self.gfx.as_mut() else { return };
        let consumed = gfx.egui_state.on_window_event(&gfx.window, &event).consumed;
        match event {
            WindowEvent::CloseRequested => event_loop.exit(),
            WindowEvent::Resized(size) => {
                gfx.config.width = size.width.max(1);
                gfx.config.height = size.height.max(1);
                gfx.surface.configure(&gfx.ctx.device, &gfx.config);
                // The scene view follows the window, less the panel.
                self.opts.scene.camera.width = size.width.saturating_sub(300).max(64);
                self.opts.scene.camera.height = size.height.max(64);
            }
            WindowEvent::RedrawRequested => {
                let dt = self.last_frame.elapsed().as_secs_f32().min(0.1);
                self.fly(dt);
                if let Err(e) = self.redraw() {
                    self.error = Some(e);
                    event_loop.exit();
                    return;
                }
                self.frame += 1;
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
                        KeyCode::Escape if down => event_loop.exit(),
                        KeyCode::F1 if down => self.show_help = !self.show_help,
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

/// What the settings panel edits; applied after the frame's UI has run.
struct PanelEdit {
    settings: RenderSettings,
    scene: Scene,
    exposure: f32,
    view: Option<DebugView>,
    show_help: bool,
    selected_light: usize,
}

/// What the settings panel shows.
struct PanelInfo {
    summary: String,
    timings: Vec<(String, f64)>,
    frame_ms: f64,
    /// The last whole-frame time of the radial and the traditional method.
    totals: [Option<f64>; 2],
    status: String,
}

/// The settings panel: method and its parameters, the medium, the light, exposure, view, timings.
fn settings_panel(ui: &mut egui::Ui, edit: &mut PanelEdit, info: &PanelInfo) {
    let (settings, scene) = (&mut edit.settings, &mut edit.scene);
    ui.heading("vrsm");
    ui.label(&info.summary);
    ui.separator();
    ui.horizontal(|ui| {
        for method in Method::gpu_methods() {
            ui.selectable_value(&mut settings.method, method, method.name());
        }
    });
    if settings.method == Method::EpipolarSampling {
        let max_step = vrsm::settings::MAX_EPIPOLAR_STEP;
        ui.add(egui::Slider::new(&mut settings.epipolar_samples, 16..=4096).logarithmic(true).text("samples per line"));
        ui.add(egui::Slider::new(&mut settings.epipolar_step, 1..=max_step).text("walk every"));
        ui.add(
            egui::Slider::new(&mut settings.epipolar_depth_threshold, 0.001..=0.5)
                .logarithmic(true)
                .text("depth break"),
        );
        ui.add(egui::Slider::new(&mut settings.epipolar_bend_threshold, 0.001..=0.5).logarithmic(true).text("bend"));
        settings.epipolar_step = settings.epipolar_step.min(settings.epipolar_samples);
    }
    if settings.method == Method::Froxel {
        let [columns, rows, slices] = &mut settings.froxel_grid;
        ui.add(egui::Slider::new(columns, 8..=640).logarithmic(true).text("froxel tiles across"));
        ui.add(egui::Slider::new(rows, 8..=360).logarithmic(true).text("froxel tiles down"));
        ui.add(egui::Slider::new(slices, 8..=256).logarithmic(true).text("froxel slices"));
        // Within the grid's limit of cells: fewer slices where the tiles are many.
        let most = vrsm::froxel::MAX_FROXEL_CELLS / (*columns as u64 * *rows as u64);
        *slices = (*slices).min(most as u32).max(1);
    }
    // The jittered march is meant for a few steps.
    ui.add(egui::Slider::new(&mut settings.steps, 4..=2048).logarithmic(true).text("steps"));
    ui.add(egui::Slider::new(&mut settings.spokes, 64..=16384).logarithmic(true).text("spokes"));
    ui.horizontal(|ui| {
        ui.label("segments");
        for shape in SegmentShape::ALL {
            ui.selectable_value(&mut settings.segment_shape, *shape, shape.name());
        }
    });
    ui.horizontal(|ui| {
        ui.label("storage");
        for storage in SegmentStorage::ALL {
            ui.selectable_value(&mut settings.segment_storage, *storage, storage.name());
        }
    });
    if settings.segment_storage == SegmentStorage::Fixed {
        ui.add(egui::Slider::new(&mut settings.max_segments, 4..=256).logarithmic(true).text("max segments"));
    }
    ui.add(egui::Slider::new(&mut settings.shadow_map, 128..=4096).logarithmic(true).text("shadow map"));
    ui.separator();
    ui.label("medium");
    // Like the intensity below: the slider sets the largest channel and keeps a coloured medium's ratios.
    for (coefficient, label) in [(&mut scene.medium.sigma_s, "σ_s"), (&mut scene.medium.sigma_a, "σ_a")] {
        let mut largest = coefficient.max_element();
        if ui.add(egui::Slider::new(&mut largest, 0.0..=0.5).text(label)).changed() {
            let old = coefficient.max_element();
            *coefficient = if old > 0.0 { *coefficient * (largest / old) } else { glam::Vec3::splat(largest) };
        }
    }
    ui.add(egui::Slider::new(&mut scene.medium.g, -0.9..=0.9).text("g"));
    // Several lights: the one the sliders below (and L + drag) move.
    if scene.lights.len() > 1 {
        ui.horizontal_wrapped(|ui| {
            ui.label("light");
            for k in 0..scene.lights.len() {
                ui.selectable_value(&mut edit.selected_light, k, format!("{k}"));
            }
        });
    } else {
        ui.label("light");
    }
    let selected = edit.selected_light.min(scene.lights.len() - 1);
    let light = &mut scene.lights[selected];
    // The emission in the kind's unit: a spot light's intensity, the sun's irradiance.
    let unit = if light.is_directional() { "irradiance" } else { "intensity" };
    let mut emission = light.emission().max_element();
    if ui.add(egui::Slider::new(&mut emission, 0.0..=5000.0).logarithmic(true).text(unit)).changed() {
        let old = light.emission().max_element().max(1e-6);
        *light.emission_mut() *= emission / old;
    }
    match light {
        Light::Directional(sun) => {
            // The sun's elevation and azimuth; the box keeps its centre (target) and depth.
            let direction = (sun.pose.target - sun.pose.position).normalize();
            let (mut elevation, mut azimuth): (f32, f32) =
                ((-direction.y).asin().to_degrees(), direction.z.atan2(direction.x).to_degrees());
            let changed = ui.add(egui::Slider::new(&mut elevation, 1.0..=89.0).text("sun elevation°")).changed()
                | ui.add(egui::Slider::new(&mut azimuth, -180.0..=180.0).text("sun azimuth°")).changed();
            if changed {
                let (e, a) = (elevation.to_radians(), azimuth.to_radians());
                let direction = glam::Vec3::new(e.cos() * a.cos(), -e.sin(), e.cos() * a.sin());
                sun.pose.position = sun.pose.target - direction * (0.5 * sun.depth);
            }
        }
        Light::Spot(spot) => {
            ui.add(egui::Slider::new(&mut spot.fov_y_deg, 5.0..=120.0).text("light fov"));
            // The spot cone: off, or outer and inner half-angles (inner at most outer, both below 90°).
            let mut has_cone = spot.cone.is_some();
            if ui.checkbox(&mut has_cone, "spot cone").changed() {
                spot.cone = has_cone.then_some(vrsm::scene::SpotCone { inner_deg: 10.0, outer_deg: 18.0 });
            }
            if let Some(cone) = &mut spot.cone {
                ui.add(egui::Slider::new(&mut cone.outer_deg, 1.0..=89.0).text("cone outer°"));
                ui.add(egui::Slider::new(&mut cone.inner_deg, 0.5..=89.0).text("cone inner°"));
                cone.inner_deg = cone.inner_deg.min(cone.outer_deg);
            }
            for (axis, name) in ["x", "y", "z"].iter().enumerate() {
                ui.add(egui::Slider::new(&mut spot.pose.position[axis], -20.0..=20.0).text(format!("light {name}")));
            }
        }
    }
    finish_panel(ui, edit, info);
}

/// The panel below the light's controls: exposure, debug views, timings and status.
fn finish_panel(ui: &mut egui::Ui, edit: &mut PanelEdit, info: &PanelInfo) {
    ui.add(egui::Slider::new(&mut edit.exposure, -6.0..=6.0).text("exposure (stops)"));
    ui.separator();
    ui.label("view");
    ui.horizontal_wrapped(|ui| {
        ui.selectable_value(&mut edit.view, None, "scene");
        for v in DebugView::ALL {
            ui.selectable_value(&mut edit.view, Some(*v), v.name());
        }
    });
    ui.separator();
    ui.label(format!("frame {:.1} ms", info.frame_ms));
    for (name, ms) in &info.timings {
        ui.monospace(format!("{name:<18}{ms:9.3} ms"));
    }
    if let [Some(radial), Some(trad)] = info.totals {
        ui.label(format!("traditional / radial: {:.2}x", trad / radial));
    }
    if !info.status.is_empty() {
        ui.colored_label(egui::Color32::LIGHT_RED, &info.status);
    }
    ui.checkbox(&mut edit.show_help, "help (F1)");
}
