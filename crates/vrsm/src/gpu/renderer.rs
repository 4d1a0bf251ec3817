//! The GPU frame: sets up the resources for one render, encodes the passes in the paper's order, reads
//! the images and statistics back, and reports per-pass times (GPU timestamps where the adapter supports
//! them, otherwise wall-clock around separately submitted passes) and, with timestamps, the time of the
//! whole frame from a scope that encloses every pass, clear and gap ([`FrameClock`]).

use web_time::Instant;

use anyhow::Result;
use glam::Vec3;

use super::accumulate::{AccumulateConfig, AccumulateInputs, AccumulatePass, LightTurn};
use super::camera::{CameraConfig, CameraInputs, CameraPass};
use super::composite::{CompositeConfig, CompositeInputs, CompositePass};
use super::scene_buffers::SceneBuffers;
use super::shafts::{FramePlan, LightShafts};
use super::FrameTargets;
use super::{GpuContext, Timer};
use crate::method::{Method, Stage};
use crate::scene::Scene;
use crate::settings::RenderSettings;
use crate::spokes::segments::Segment;
use crate::stats::{LightStats, PassTiming, RenderOutput, RenderStats};

/// Intermediate results read back for tests and debug views.
#[derive(Default)]
pub struct GpuIntermediates {
    /// Front and back distance maps, row-major, `NO_OCCLUDER` (3e38) where empty.
    pub front: Vec<f32>,
    pub back: Vec<f32>,
    /// Per pixel distance to the nearest surface.
    pub t_hit: Vec<f32>,
    /// Radial shadow map texels `(front, back)` versine (a spoke method with an explicit radial map only).
    /// Spoke-major, as the CPU's (`spokes × steps`), whatever the GPU's layout.
    pub radial_map: Vec<[f32; 2]>,
    /// Per spoke `(stored, needed)`, the segments of the buffer (lit ones with versine `NO_OCCLUDER`),
    /// and where each spoke's segments start (then the total needed).
    pub counts: Vec<[u32; 2]>,
    pub segments: Vec<Segment>,
    pub offsets: Vec<u32>,
    /// Epipolar only: per sample slot, the camera depth and the in-scatter times `glow_scale` (`-1e30`
    /// where unusable; slots past a line's samples hold stale values).
    pub epipolar_depth: Vec<f32>,
    pub epipolar_inscatter: Vec<f32>,
}

pub struct GpuRender {
    pub output: RenderOutput,
    pub intermediates: Option<GpuIntermediates>,
    pub timings: Vec<PassTiming>,
    /// "GPU timestamps" or "wall clock (no timestamp queries on this adapter)".
    pub timing_source: &'static str,
}

/// Renders `scene` on the GPU; the output matches the CPU renderer's ([`crate::cpu::render`]).
pub fn render_gpu(ctx: &GpuContext, scene: &Scene, settings: &RenderSettings, exposure: f32) -> Result<GpuRender> {
    render_gpu_with(ctx, scene, settings, exposure, false)
}

/// [`render_gpu`], optionally reading back the intermediate maps and buffers.
pub fn render_gpu_with(
    ctx: &GpuContext,
    scene: &Scene,
    settings: &RenderSettings,
    exposure: f32,
    keep_intermediates: bool,
) -> Result<GpuRender> {
    let start = Instant::now();
    let mut renderer = GpuSceneRenderer::new(ctx, scene, settings, exposure)?;
    let clock = FrameClock::for_adapter(ctx);
    let mut timing = renderer.frame_with(clock)?;
    if renderer.grew_segments {
        // The first frame needed more segments than the buffer held; render again with all of them.
        timing = renderer.frame_with(clock)?;
    }
    let output = renderer.output(start.elapsed().as_secs_f64())?;
    let intermediates = if keep_intermediates { Some(renderer.intermediates()?) } else { None };
    Ok(GpuRender { output, intermediates, timings: timing.passes, timing_source: timing.source })
}

/// The label of the timestamp scope that encloses a whole frame ([`FrameTiming::frame_ms`]).
pub const FRAME_SCOPE: &str = "frame";

/// How [`GpuSceneRenderer::frame`] submits and times a frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FrameClock {
    /// One submission, with a timestamp scope around each pass and one around the whole frame where the
    /// adapter has timestamp queries (none where it has not).
    Timestamps,
    /// One submission without timestamp queries; the frame's time is the wall clock from its submission to
    /// its completion.
    Wall,
    /// Each pass submitted and waited for on its own and timed by the clock (no frame time: the frame is
    /// not run as one).
    WallPerPass,
    /// For showing frames (the viewer, a page): one submission, never waited for, with timestamps where
    /// the adapter has them, read when they come back: the timing returned is an earlier frame's, or has
    /// no passes while none has come back yet. The only clock a browser can run, which cannot block.
    Display,
}

impl FrameClock {
    /// What [`render_gpu`] uses on `ctx`: timestamps where the adapter has them, else the clock per pass.
    pub fn for_adapter(ctx: &GpuContext) -> Self {
        if ctx.timestamps {
            Self::Timestamps
        } else {
            Self::WallPerPass
        }
    }
}

/// Times of one frame.
#[derive(Clone, Debug)]
pub struct FrameTiming {
    /// Per pass: GPU timestamps ([`FrameClock::Timestamps`] on an adapter that has them), the wall clock of
    /// separately submitted passes ([`FrameClock::WallPerPass`]), or none.
    pub passes: Vec<PassTiming>,
    /// The whole frame, gaps between passes and clears included: its own timestamp scope
    /// ([`FrameClock::Timestamps`]), or the wall clock from submission to completion ([`FrameClock::Wall`]).
    pub frame_ms: Option<f64>,
    /// [`FrameClock::Timestamps`]: the scopes (passes, or [`FRAME_SCOPE`]) that yielded no timestamp.
    pub untimed: Vec<String>,
    pub source: &'static str,
    /// Wall clock of the whole frame: per-frame CPU work, encoding, submission and completion (not the
    /// segment buffers' growth check after it).
    pub wall_ms: f64,
}

/// The whole GPU pipeline for one scene and settings, created once and run frame after frame. It only
/// chains passes: each pass owns its pipeline and its resources.
pub struct GpuSceneRenderer<'c> {
    ctx: &'c GpuContext,
    scene: Scene,
    settings: RenderSettings,
    /// One per light: its maps, spokes, segments and uniforms.
    shafts: Vec<LightShafts>,
    plans: Vec<FramePlan>,
    /// The sum over the lights (scenes with more than one).
    accumulate: Option<AccumulatePass>,
    scene_buffers: SceneBuffers,
    camera: CameraPass,
    /// The in-scatter passes' output (in the targets' format).
    inscatter: super::ViewedTexture,
    /// What the frames are for: the targets' formats.
    targets: FrameTargets,
    composite: CompositePass,
    profiler: Option<wgpu_profiler::GpuProfiler>,
    /// The last frame grew an adaptive segment buffer (its overflowing spokes were marched).
    pub grew_segments: bool,
    /// Each light's share of the last frame (its passes' wall clock, where they were timed one by one).
    light_ms: Vec<f64>,
}

impl<'c> GpuSceneRenderer<'c> {
    pub fn new(ctx: &'c GpuContext, scene: &Scene, settings: &RenderSettings, exposure: f32) -> Result<Self> {
        Self::create(ctx, scene, settings, exposure, true, FrameTargets::ReadBack)
    }

    /// [`GpuSceneRenderer::new`] with render targets for `targets`: with [`FrameTargets::Display`] the
    /// frames are those the viewer shows (half-float targets, no combined image), still read back by
    /// [`GpuSceneRenderer::output`] (to measure what half floats cost).
    pub fn with_targets(
        ctx: &'c GpuContext,
        scene: &Scene,
        settings: &RenderSettings,
        exposure: f32,
        targets: FrameTargets,
    ) -> Result<Self> {
        Self::create(ctx, scene, settings, exposure, true, targets)
    }

    /// [`GpuSceneRenderer::new`] for showing frames only: the statistics counters are compiled out, the
    /// targets are half floats and no combined image is written ([`FrameTargets::Display`]), and
    /// [`GpuSceneRenderer::output`] fails.
    /// The targets of [`GpuSceneRenderer::for_display`]'s frames of `scene`: with one light the in-scatter
    /// passes write the display themselves ([`FrameTargets::Shown`]); several lights sum theirs first, and
    /// the composite reads the sums ([`FrameTargets::Display`]).
    pub fn display_targets(scene: &Scene) -> FrameTargets {
        if scene.lights.len() == 1 {
            FrameTargets::Shown
        } else {
            FrameTargets::Display
        }
    }

    pub fn for_display(ctx: &'c GpuContext, scene: &Scene, settings: &RenderSettings, exposure: f32) -> Result<Self> {
        Self::create(ctx, scene, settings, exposure, false, Self::display_targets(scene))
    }

    fn create(
        ctx: &'c GpuContext,
        scene: &Scene,
        settings: &RenderSettings,
        exposure: f32,
        statistics: bool,
        targets: FrameTargets,
    ) -> Result<Self> {
        settings.method.check_gpu()?;
        let (width, height) = (scene.camera.width, scene.camera.height);
        let device = &ctx.device;
        let stride = std::mem::size_of::<super::scene_buffers::SceneVertex>() as u64;
        let in_adapter = |e: anyhow::Error| anyhow::anyhow!("{e:#} (adapter {})", ctx.info.name);
        if scene.lights.is_empty() {
            anyhow::bail!("the scene has no light");
        }
        if targets.folds_composite() && scene.lights.len() > 1 {
            anyhow::bail!(
                "the composite is folded into the in-scatter passes with one light only ({} here): use FrameTargets::Display",
                scene.lights.len()
            );
        }
        // One set of pipelines and one airlight table for every light: they differ only in their maps,
        // segments and uniforms, and all see the scene's medium.
        let shared = super::shafts::SharedByLights::new(device);
        let mut shafts = scene
            .lights
            .iter()
            .map(|_| {
                let shared = Some(&shared);
                LightShafts::with_options(
                    device, &ctx.queue, settings, width, height, stride, statistics, targets, shared,
                )
            })
            .collect::<Result<Vec<_>>>()
            .map_err(in_adapter)?;
        let camera = CameraPass::new(device, &CameraConfig { width, height, targets }).map_err(in_adapter)?;
        let cache = &shared.pipelines;
        let composite =
            CompositePass::new(device, cache, CompositeConfig { width, height, targets }).map_err(in_adapter)?;
        let accumulate = match scene.lights.len() {
            1 => None,
            _ => Some(
                AccumulatePass::new(device, cache, &ctx.queue, AccumulateConfig { width, height, targets })
                    .map_err(in_adapter)?,
            ),
        };
        if targets.folds_composite() {
            shafts[0].fold_composite_into(composite.fold_targets(&camera.surface.view));
        }
        ctx.check_errors()?;
        composite.set_exposure(&ctx.queue, exposure);
        let plans = shafts
            .iter()
            .zip(&scene.lights)
            .map(|(s, light)| s.prepare(&ctx.queue, &scene.camera, light, &scene.medium))
            .collect();
        let usage =
            wgpu::TextureUsages::STORAGE_BINDING | wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_SRC;
        // Where the composite is folded nothing writes the in-scatter target: a texel to bind in its place.
        let (iw, ih) = if targets.folds_composite() { (1, 1) } else { (width, height) };
        let inscatter = super::texture_2d(device, "renderer::inscatter", iw, ih, targets.format(), usage);
        // Display frames are not waited for, and a browser resolves their timestamps' maps a few frames
        // later: room for that many before the profiler drops one.
        let profiler_settings = wgpu_profiler::GpuProfilerSettings { max_num_pending_frames: 8, ..Default::default() };
        let profiler = if ctx.timestamps {
            Some(
                wgpu_profiler::GpuProfiler::new(device, profiler_settings)
                    .map_err(|e| anyhow::anyhow!("GPU profiler: {e}"))?,
            )
        } else {
            None
        };
        Ok(Self {
            ctx,
            scene: scene.clone(),
            settings: *settings,
            shafts,
            plans,
            accumulate,
            scene_buffers: SceneBuffers::new(device, scene),
            camera,
            inscatter,
            targets,
            composite,
            profiler,
            grew_segments: false,
            light_ms: Vec::new(),
        })
    }

    /// Changes the camera, lights and medium for the next frames (the geometry, settings and the number of
    /// lights stay).
    pub fn set_view(
        &mut self,
        camera: &crate::scene::Camera,
        lights: &[crate::scene::Light],
        medium: &crate::medium::Medium,
    ) {
        debug_assert_eq!(lights.len(), self.shafts.len(), "the renderer was made for this many lights");
        self.scene.camera = camera.clone();
        self.scene.lights = lights.to_vec();
        self.scene.medium = *medium;
    }

    /// How many airlight tables the lights' passes read (one, however many lights, for the spoke methods).
    pub fn airlight_tables(&self) -> usize {
        let mut tables: Vec<*const super::spoke_inscatter::AirlightTexture> =
            self.shafts.iter().filter_map(|s| s.airlight().map(std::sync::Arc::as_ptr)).collect();
        tables.sort_unstable();
        tables.dedup();
        tables.len()
    }

    /// Sets the display transform's exposure (stops) for the next frames.
    pub fn set_exposure(&self, exposure: f32) {
        self.composite.set_exposure(&self.ctx.queue, exposure);
    }

    /// The tone-mapped 8-bit image of the last frame (Rgba8Unorm holding sRGB-encoded values).
    pub fn display_texture(&self) -> &wgpu::Texture {
        &self.composite.display
    }

    /// The method the frame runs for its first light (the traditional march when the spoke frame is
    /// degenerate).
    pub fn method(&self) -> Method {
        self.plans[0].method
    }

    /// Runs one frame. With `per_pass_wall_clock` each pass is submitted and waited for on its own
    /// ([`FrameClock::WallPerPass`]), else the frame is submitted at once with timestamps where the adapter
    /// has them ([`FrameClock::Timestamps`]); [`GpuSceneRenderer::frame_with`] offers every [`FrameClock`].
    pub fn frame(&mut self, per_pass_wall_clock: bool) -> Result<FrameTiming> {
        self.frame_with(match per_pass_wall_clock {
            true => FrameClock::WallPerPass,
            false => FrameClock::Timestamps,
        })
    }

    /// Runs one frame (submitted at once) and returns its compute work per pass scope: the dispatches and
    /// the invocations they launched, the indirect dispatches' workgroups read back afterwards (blocking,
    /// so not for a timed frame). The light-depth and camera passes draw, and are not in it.
    pub fn frame_work(&mut self) -> Result<std::collections::BTreeMap<String, super::PassWork>> {
        let (timing, work) = super::pass::record_work(|| self.frame_with(FrameClock::Wall));
        timing?;
        super::pass::resolve_work(&self.ctx.device, &self.ctx.queue, &work)
    }

    /// Runs one frame, submitted and timed as `clock` says. Afterwards an adaptive segment buffer grows if
    /// the frame needed more (`grew_segments`), outside the frame's wall clock.
    pub fn frame_with(&mut self, clock: FrameClock) -> Result<FrameTiming> {
        let t0 = Instant::now();
        let ctx = self.ctx;
        let device = &ctx.device;
        let scene = &self.scene;
        self.plans = (self.shafts.iter().zip(&scene.lights))
            .map(|(s, light)| s.prepare(&ctx.queue, &scene.camera, light, &scene.medium))
            .collect();
        let casters = self.scene_buffers.casters();
        let t_hit = self.camera.t_hit.view.clone();
        let surface = self.camera.surface.view.clone();
        let inscatter = self.inscatter.view.clone();
        let front_maps: Vec<wgpu::TextureView> = self.shafts.iter().map(|s| s.light_depth.front.view.clone()).collect();
        let (camera, composite, accumulate) = (&self.camera, &self.composite, &self.accumulate);
        let camera_inputs: Vec<CameraInputs> = (self.shafts.iter().zip(&front_maps).zip(&self.plans))
            .map(|((shafts, front_map), plan)| CameraInputs {
                frame: &shafts.frame,
                front_map,
                scene: &self.scene_buffers,
                camera_far: scene.camera.far,
                light: plan.variant.light,
            })
            .collect();
        // With several lights the composite reads their sum.
        let (sum_surface, sum_inscatter) = match accumulate {
            Some(a) => (Some(a.surface.view.clone()), Some(a.inscatter.view.clone())),
            None => (None, None),
        };
        let composite_inputs = CompositeInputs {
            frame: &self.shafts[0].frame,
            surface: sum_surface.as_ref().unwrap_or(&surface),
            inscatter: sum_inscatter.as_ref().unwrap_or(&inscatter),
        };
        type Encode<'a> = Box<dyn Fn(&mut wgpu::CommandEncoder, Timer) + 'a>;
        // (name, light, encode): each light's passes in turn, then the composite.
        let mut passes: Vec<(String, Option<usize>, Encode)> = Vec::new();
        let lights = self.shafts.len();
        let (t_hit, inscatter, surface) = (&t_hit, &inscatter, &surface);
        for (k, (shafts, plan)) in self.shafts.iter().zip(&self.plans).enumerate() {
            let name = |pass: &str| if lights > 1 { format!("{pass}[{k}]") } else { pass.to_string() };
            let casters = &casters;
            passes.push((
                name(Stage::LightDepth.name()),
                Some(k),
                Box::new(move |e: &mut wgpu::CommandEncoder, t| shafts.encode_light_depth(device, e, t, plan, casters)),
            ));
            // The camera pass shades the surfaces with this light (t_hit is the same for every light).
            let camera_inputs = &camera_inputs[k];
            passes.push((
                name(Stage::Camera.name()),
                Some(k),
                Box::new(move |e: &mut wgpu::CommandEncoder, t| camera.encode(device, e, t, camera_inputs)),
            ));
            // Each in-scatter pass on its own, so that per-pass wall-clock timing separates them too.
            for step in shafts.inscatter_steps(plan) {
                passes.push((
                    name(step.name()),
                    Some(k),
                    Box::new(move |e: &mut wgpu::CommandEncoder, t| {
                        shafts.encode_step(device, e, t, plan, step, t_hit, inscatter)
                    }),
                ));
            }
            if let Some(accumulate) = accumulate {
                let inputs = AccumulateInputs { surface, inscatter, turn: LightTurn::of(k, lights) };
                passes.push((
                    name(Stage::Accumulate.name()),
                    Some(k),
                    Box::new(move |e: &mut wgpu::CommandEncoder, t| accumulate.encode(device, e, t, &inputs)),
                ));
            }
        }
        // Where it is folded, the in-scatter passes wrote the display.
        if !self.targets.folds_composite() {
            passes.push((
                Stage::Composite.name().to_string(),
                None,
                Box::new(|e: &mut wgpu::CommandEncoder, t| composite.encode(device, e, t, &composite_inputs)),
            ));
        }
        let wait = || {
            device
                .poll(wgpu::PollType::wait_indefinitely())
                .map_err(|e| anyhow::anyhow!("the GPU device was lost or timed out: {e}"))
        };
        let mut timings = Vec::new();
        let mut light_ms = vec![0.0; lights];
        let mut frame_ms = None;
        let source;
        match clock {
            FrameClock::WallPerPass => {
                source = "wall clock (separately submitted passes)";
                for (name, light, encode) in &passes {
                    let p0 = Instant::now();
                    let mut encoder = device
                        .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("frame::encoder") });
                    encode(&mut encoder, Timer::NONE);
                    ctx.queue.submit([encoder.finish()]);
                    wait()?;
                    let ms = p0.elapsed().as_secs_f64() * 1e3;
                    if let Some(k) = light {
                        light_ms[*k] += ms;
                    }
                    timings.push(PassTiming { name: name.clone(), ms });
                }
            }
            FrameClock::Timestamps | FrameClock::Wall | FrameClock::Display => {
                let profiler = match clock {
                    FrameClock::Timestamps | FrameClock::Display => self.profiler.as_ref(),
                    _ => None,
                };
                let mut encoder =
                    device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("frame::encoder") });
                // The frame's own scope: its first timestamp in an empty compute pass before every pass and
                // clear, its last in one after them all, so that it holds the gaps between passes too.
                let frame_query = profiler.map(|p| p.begin_pass_query(FRAME_SCOPE, &mut encoder));
                let frame_writes = frame_query.as_ref().and_then(|q| q.compute_pass_timestamp_writes());
                let mark = |encoder: &mut wgpu::CommandEncoder, begin: bool| {
                    if let Some(w) = &frame_writes {
                        let (b, e) = match begin {
                            true => (w.beginning_of_pass_write_index, None),
                            false => (None, w.end_of_pass_write_index),
                        };
                        let writes = wgpu::ComputePassTimestampWrites {
                            query_set: w.query_set,
                            beginning_of_pass_write_index: b,
                            end_of_pass_write_index: e,
                        };
                        encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                            label: Some("frame::timestamp"),
                            timestamp_writes: Some(writes),
                        });
                    }
                };
                mark(&mut encoder, true);
                for (_, _, encode) in &passes {
                    encode(&mut encoder, Timer { profiler });
                }
                mark(&mut encoder, false);
                if let (Some(p), Some(q)) = (profiler, frame_query) {
                    p.end_query(&mut encoder, q);
                }
                let timed = profiler.is_some();
                if let (true, Some(p)) = (timed, self.profiler.as_mut()) {
                    p.resolve_queries(&mut encoder);
                }
                let buffer = encoder.finish();
                let s0 = Instant::now();
                ctx.queue.submit([buffer]);
                if clock != FrameClock::Display {
                    wait()?;
                }
                source = match (clock, timed) {
                    (FrameClock::Wall, _) => "wall clock (the whole frame, one submission)",
                    (FrameClock::Display, true) => "GPU timestamps (of an earlier frame)",
                    (_, true) => "GPU timestamps",
                    (_, false) => "none (no timestamp queries on this adapter)",
                };
                if clock == FrameClock::Wall {
                    frame_ms = Some(s0.elapsed().as_secs_f64() * 1e3);
                }
            }
        }
        drop(passes);
        drop(camera_inputs);
        ctx.check_errors()?;
        // The frame's wall clock ends here: the segment buffers' growth check below (a read-back until they
        // reach their size) and the timestamps' read-back are outside it, for every method alike.
        let wall_ms = t0.elapsed().as_secs_f64() * 1e3;
        self.light_ms = light_ms;
        self.grew_segments = false;
        for shafts in &mut self.shafts {
            self.grew_segments |= shafts.grow_segments_if_needed(device, &ctx.queue)?;
        }
        let mut untimed = Vec::new();
        let profiled = match clock {
            FrameClock::Timestamps | FrameClock::Display => self.profiler.as_mut(),
            FrameClock::Wall | FrameClock::WallPerPass => None,
        };
        if let Some(profiler) = profiled {
            profiler.end_frame().map_err(|e| anyhow::anyhow!("GPU profiler: {e}"))?;
            let period = ctx.queue.get_timestamp_period();
            let results = match clock {
                // Whatever frame's timestamps have come back, without waiting for this one's.
                FrameClock::Display => {
                    device.poll(wgpu::PollType::Poll).map_err(|e| anyhow::anyhow!("GPU device lost: {e}"))?;
                    profiler.process_finished_frame(period).unwrap_or_default()
                }
                // The queries were resolved with the frame; poll until the profiler has mapped them.
                _ => {
                    let mut results = None;
                    for _ in 0..100 {
                        device
                            .poll(wgpu::PollType::wait_indefinitely())
                            .map_err(|e| anyhow::anyhow!("GPU device lost: {e}"))?;
                        results = profiler.process_finished_frame(period);
                        if results.is_some() {
                            break;
                        }
                    }
                    results.ok_or_else(|| {
                        anyhow::anyhow!(
                            "GPU profiler: the frame's timestamps never came back (adapter {})",
                            ctx.info.name
                        )
                    })?
                }
            };
            let came_back = !results.is_empty();
            for r in results {
                match (r.label == FRAME_SCOPE, r.time) {
                    (true, Some(t)) => frame_ms = Some((t.end - t.start) * 1e3),
                    (false, Some(t)) => timings.push(PassTiming { name: r.label, ms: (t.end - t.start) * 1e3 }),
                    (_, None) => untimed.push(r.label),
                }
            }
            if came_back && frame_ms.is_none() && !untimed.iter().any(|n| n == FRAME_SCOPE) {
                untimed.push(FRAME_SCOPE.to_string());
            }
        }
        Ok(FrameTiming { passes: timings, frame_ms, untimed, source, wall_ms })
    }

    /// Fails where the frames keep no in-scatter to read back (the composite folded into its passes).
    fn check_kept(&self) -> Result<()> {
        if self.targets.folds_composite() {
            anyhow::bail!(
                "this renderer folds the composite into its in-scatter passes (FrameTargets::Shown): its frames \
                 keep only the display image; make it with FrameTargets::Display to read the in-scatter back"
            );
        }
        Ok(())
    }

    /// Reads the last frame's images and statistics back.
    pub fn output(&self, seconds: f64) -> Result<RenderOutput> {
        self.check_kept()?;
        let (ctx, device) = (self.ctx, &self.ctx.device);
        let (width, height) = (self.scene.camera.width, self.scene.camera.height);
        let to_vec3 = |v: Vec<[f32; 4]>| v.into_iter().map(|p| Vec3::new(p[0], p[1], p[2])).collect::<Vec<_>>();
        let (surface, inscatter) = match &self.accumulate {
            Some(a) => (&a.surface, &a.inscatter),
            None => (&self.camera.surface, &self.inscatter),
        };
        let read = |t: &wgpu::Texture| match self.targets {
            FrameTargets::ReadBack => super::read_rgba32f(device, &ctx.queue, t),
            FrameTargets::Display | FrameTargets::Shown => super::readback::read_rgba16f(device, &ctx.queue, t),
        };
        let inscatter = to_vec3(read(inscatter)?);
        let surface = to_vec3(read(surface)?);
        let combined = match self.targets.writes_combined() {
            true => to_vec3(read(&self.composite.combined)?),
            // As the composite sums them.
            false => surface.iter().zip(&inscatter).map(|(s, i)| *s + *i).collect(),
        };
        let mut lights = Vec::with_capacity(self.shafts.len());
        for (k, (shafts, plan)) in self.shafts.iter().zip(&self.plans).enumerate() {
            let (counts, segments) = shafts.read_stats(device, &ctx.queue, plan)?;
            lights.push(LightStats {
                method: plan.method,
                fallback: plan.fallback.clone(),
                reads_per_pixel: RenderStats::reads_per_pixel(&counts, self.settings.steps, width, height),
                counts,
                segments,
                ms: self.light_ms.get(k).copied().unwrap_or(0.0),
            });
        }
        ctx.check_errors()?;
        let stats = RenderStats::of_lights(
            lights,
            format!("gpu: {}", ctx.describe()),
            (width, height, self.settings.steps),
            seconds,
            self.scene.warnings(),
            Vec::new(),
        );
        Ok(RenderOutput { width, height, inscatter, surface, combined: Some(combined), stats, epipolar: None })
    }

    /// The last frame's in-scatter (radiance, rows of `[r, g, b, a]`), read back without blocking: what a
    /// page awaits to compare its image with a native one ([`GpuSceneRenderer::output`] blocks).
    pub async fn inscatter_async(&self) -> Result<Vec<[f32; 4]>> {
        self.check_kept()?;
        let (device, queue) = (&self.ctx.device, &self.ctx.queue);
        let inscatter = self.accumulate.as_ref().map_or(&self.inscatter, |a| &a.inscatter);
        let pixels = match self.targets {
            FrameTargets::ReadBack => {
                bytemuck::cast_slice(&super::read_texture_async(device, queue, inscatter, 16).await?).to_vec()
            }
            FrameTargets::Display | FrameTargets::Shown => {
                super::readback::rgba16f_texels(&super::read_texture_async(device, queue, inscatter, 8).await?)
            }
        };
        self.ctx.check_errors()?;
        Ok(pixels)
    }

    /// Reads the intermediate maps and buffers of the last frame.
    pub fn intermediates(&self) -> Result<GpuIntermediates> {
        let (ctx, device) = (self.ctx, &self.ctx.device);
        let red = |t: &wgpu::Texture| super::read_r32f(device, &ctx.queue, t);
        // The first light's.
        let (shafts, plan) = (&self.shafts[0], &self.plans[0]);
        let mut i = GpuIntermediates {
            front: red(&shafts.light_depth.front)?,
            back: red(&shafts.light_depth.back)?,
            t_hit: red(&self.camera.t_hit)?,
            ..Default::default()
        };
        if let (Some(spoke), true) = (&shafts.spoke_passes, plan.method.uses_spokes()) {
            let read = |b: &wgpu::Buffer, n: u64| super::read_buffer(device, &ctx.queue, b, n);
            if let Some(map) = &spoke.map {
                let texels: Vec<[f32; 2]> = bytemuck::cast_slice(&read(&map.radial_map, map.config.bytes())?).to_vec();
                // Spoke-major, as the CPU's map.
                i.radial_map = match map.config.texel_major {
                    false => texels,
                    true => super::radial_map::spoke_major(&texels, map.config.spokes, map.config.steps),
                };
            }
            if let Some(segments) = spoke.data.segments() {
                i.counts = shafts.read_segment_counts(device, &ctx.queue)?;
                i.segments = segments.read_segments(device, &ctx.queue)?;
                i.offsets = bytemuck::cast_slice(&read(&segments.offsets, segments.config.offset_bytes())?).to_vec();
            }
            if let Some(epipolar) = &spoke.epipolar {
                let bytes = read(&epipolar.samples, epipolar.config.slots() * 16)?;
                let records: &[[f32; 4]] = bytemuck::cast_slice(&bytes);
                i.epipolar_depth = records.iter().map(|r| r[0]).collect();
                i.epipolar_inscatter = records.iter().map(|r| r[1]).collect();
            }
        }
        Ok(i)
    }
}
