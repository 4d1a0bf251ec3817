//! The GPU frame: sets up the resources for one render, encodes the passes in the paper's order, reads
//! the images and statistics back, and reports per-pass times (GPU timestamps where the adapter supports
//! them, otherwise wall-clock around separately submitted passes).

use std::time::Instant;

use anyhow::{bail, Result};
use glam::Vec3;
use wgpu::util::DeviceExt;

use super::camera::{CameraPass, CameraTargets};
use super::light_depth::SceneBuffers;
use super::shafts::{FramePlan, LightShafts};
use super::{composite, GpuContext, Timer};
use crate::geometry::{CameraFrame, LightFrame};
use crate::render::{Method, PassTiming, RenderOutput, RenderSettings, RenderStats, SegmentStats};
use crate::scene::Scene;

/// Intermediate results read back for tests and debug views.
#[derive(Default)]
pub struct GpuIntermediates {
    /// Front and back distance maps, row-major, `NO_OCCLUDER` (3e38) where empty.
    pub front: Vec<f32>,
    pub back: Vec<f32>,
    /// Per pixel distance to the nearest surface.
    pub t_hit: Vec<f32>,
    /// Radial shadow map texels `(front, back)` versine (radial method only).
    pub radial_map: Vec<[f32; 2]>,
    /// Per spoke `(stored, needed)` and the segments (`end`, versine) of every spoke slot.
    pub counts: Vec<[u32; 2]>,
    pub segments: Vec<[f32; 2]>,
}

pub struct GpuRender {
    pub output: RenderOutput,
    pub intermediates: Option<GpuIntermediates>,
    pub timings: Vec<PassTiming>,
    /// "GPU timestamps" or "wall clock (no timestamp queries on this adapter)".
    pub timing_source: &'static str,
}

fn storage_texture(
    device: &wgpu::Device,
    label: &str,
    width: u32,
    height: u32,
    format: wgpu::TextureFormat,
) -> wgpu::Texture {
    let usage =
        wgpu::TextureUsages::STORAGE_BINDING | wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_SRC;
    super::texture_2d(device, label, width, height, format, usage)
}

/// Renders `scene` on the GPU; the output matches [`crate::render::render`]'s.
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
    let timing = renderer.frame(!ctx.timestamps)?;
    let output = renderer.output(start.elapsed().as_secs_f64())?;
    let intermediates = if keep_intermediates { Some(renderer.intermediates()?) } else { None };
    Ok(GpuRender { output, intermediates, timings: timing.passes, timing_source: timing.source })
}

/// Times of one frame.
#[derive(Clone, Debug)]
pub struct FrameTiming {
    /// Per pass: GPU timestamps where supported, else wall clock around separately submitted passes.
    pub passes: Vec<PassTiming>,
    pub source: &'static str,
    /// Wall clock of the whole frame: per-frame CPU work, encoding, submission and completion.
    pub wall_ms: f64,
}

/// The whole GPU pipeline for one scene and settings, created once and run frame after frame.
pub struct GpuSceneRenderer<'c> {
    ctx: &'c GpuContext,
    scene: Scene,
    settings: RenderSettings,
    shafts: LightShafts,
    plan: FramePlan,
    scene_buffers: SceneBuffers,
    camera_targets: CameraTargets,
    camera_pass: CameraPass,
    maps_bind: wgpu::BindGroup,
    inscatter: wgpu::Texture,
    combined: wgpu::Texture,
    display: wgpu::Texture,
    exposure_buffer: wgpu::Buffer,
    composite: super::ComputeKernel,
    composite_bind: wgpu::BindGroup,
    profiler: Option<wgpu_profiler::GpuProfiler>,
}

impl<'c> GpuSceneRenderer<'c> {
    pub fn new(ctx: &'c GpuContext, scene: &Scene, settings: &RenderSettings, exposure: f32) -> Result<Self> {
        if settings.method == Method::Reference {
            bail!("the reference method runs on the CPU renderer only (use --renderer cpu or auto)");
        }
        let (width, height) = (scene.camera.width, scene.camera.height);
        let device = &ctx.device;
        let stride = std::mem::size_of::<super::light_depth::SceneVertex>() as u64;
        let shafts = LightShafts::new(device, settings, width, height, stride)
            .map_err(|e| anyhow::anyhow!("{e:#} (adapter {})", ctx.info.name))?;
        ctx.check_errors()?;
        let plan = shafts.prepare(&ctx.queue, scene);
        let scene_buffers = SceneBuffers::new(device, scene);
        let camera_targets = CameraTargets::new(device, width, height);
        let camera_pass = CameraPass::new(device, &shafts.frame_layout);
        let front_view = shafts.light_targets.front.create_view(&Default::default());
        let surface_view = camera_targets.surface.create_view(&Default::default());
        let maps_bind = super::bind_group(
            device,
            "camera::maps_bind_group",
            &camera_pass.maps_layout,
            &[wgpu::BindingResource::TextureView(&front_view)],
        );
        let inscatter = storage_texture(device, "inscatter::output", width, height, wgpu::TextureFormat::Rgba32Float);
        let combined = storage_texture(device, "composite::combined", width, height, wgpu::TextureFormat::Rgba32Float);
        let display = storage_texture(device, "composite::display", width, height, wgpu::TextureFormat::Rgba8Unorm);
        let exposure_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("composite::exposure"),
            contents: bytemuck::cast_slice(&[exposure.exp2(), 0.0, 0.0, 0.0]),
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        });
        let tex = wgpu::BindingResource::TextureView;
        let composite = composite::kernel(device);
        let composite_bind = composite.bind(
            device,
            &[
                shafts.frame_buffer.as_entire_binding(),
                tex(&surface_view),
                tex(&inscatter.create_view(&Default::default())),
                tex(&combined.create_view(&Default::default())),
                tex(&display.create_view(&Default::default())),
                exposure_buffer.as_entire_binding(),
            ],
        );
        let profiler = if ctx.timestamps {
            Some(
                wgpu_profiler::GpuProfiler::new(device, wgpu_profiler::GpuProfilerSettings::default())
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
            plan,
            scene_buffers,
            camera_targets,
            camera_pass,
            maps_bind,
            inscatter,
            combined,
            display,
            exposure_buffer,
            composite,
            composite_bind,
            profiler,
        })
    }

    /// Changes the camera, light and medium for the next frames (the geometry and settings stay).
    pub fn set_view(
        &mut self,
        camera: &crate::scene::Camera,
        light: &crate::scene::Light,
        medium: &crate::medium::Medium,
    ) {
        self.scene.camera = camera.clone();
        self.scene.light = light.clone();
        self.scene.medium = *medium;
    }

    /// Sets the display transform's exposure (stops) for the next frames.
    pub fn set_exposure(&self, exposure: f32) {
        self.ctx.queue.write_buffer(&self.exposure_buffer, 0, bytemuck::cast_slice(&[exposure.exp2(), 0.0, 0.0, 0.0]));
    }

    /// The tone-mapped 8-bit image of the last frame (Rgba8Unorm holding sRGB-encoded values).
    pub fn display_texture(&self) -> &wgpu::Texture {
        &self.display
    }

    /// The method the frame runs (the traditional march when the radial frame is degenerate).
    pub fn method(&self) -> Method {
        self.plan.method
    }

    /// Runs one frame. With `per_pass_wall_clock` (used when there are no timestamp queries) each pass is
    /// submitted and waited for on its own, so that its wall-clock time can be taken.
    pub fn frame(&mut self, per_pass_wall_clock: bool) -> Result<FrameTiming> {
        let t0 = Instant::now();
        let ctx = self.ctx;
        let device = &ctx.device;
        self.plan = self.shafts.prepare(&ctx.queue, &self.scene);
        let (width, height) = (self.scene.camera.width, self.scene.camera.height);
        let casters = self.scene_buffers.casters();
        let t_hit_view = self.camera_targets.t_hit.create_view(&Default::default());
        let inscatter_view = self.inscatter.create_view(&Default::default());
        let (shafts, plan, camera_pass, maps_bind, scene_buffers, camera_targets) =
            (&self.shafts, &self.plan, &self.camera_pass, &self.maps_bind, &self.scene_buffers, &self.camera_targets);
        let far = self.scene.camera.far;
        let (composite, composite_bind) = (&self.composite, &self.composite_bind);
        type Encode<'a> = Box<dyn Fn(&mut wgpu::CommandEncoder, Timer) + 'a>;
        let passes: Vec<(&str, Encode)> = vec![
            ("light_depth", Box::new(|e: &mut wgpu::CommandEncoder, t| shafts.encode_light_depth(e, t, &casters))),
            (
                "camera",
                Box::new(|e: &mut wgpu::CommandEncoder, t| {
                    camera_pass.encode(e, t, shafts.frame_bind_group(), maps_bind, scene_buffers, camera_targets, far)
                }),
            ),
            (
                "inscatter",
                Box::new(|e: &mut wgpu::CommandEncoder, t| {
                    shafts.encode_inscatter(device, e, t, plan, &t_hit_view, &inscatter_view)
                }),
            ),
            (
                "composite",
                Box::new(|e: &mut wgpu::CommandEncoder, t| {
                    composite.encode(e, t, composite_bind, composite::workgroups(width, height))
                }),
            ),
        ];
        let wait = || {
            device
                .poll(wgpu::PollType::wait_indefinitely())
                .map_err(|e| anyhow::anyhow!("the GPU device was lost or timed out: {e}"))
        };
        let mut timings = Vec::new();
        let source;
        if per_pass_wall_clock {
            source = "wall clock (separately submitted passes)";
            for (name, encode) in &passes {
                let p0 = Instant::now();
                let mut encoder =
                    device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("frame::encoder") });
                encode(&mut encoder, Timer { profiler: None });
                ctx.queue.submit([encoder.finish()]);
                wait()?;
                timings.push(PassTiming { name: name.to_string(), ms: p0.elapsed().as_secs_f64() * 1e3 });
            }
        } else {
            let mut encoder =
                device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("frame::encoder") });
            for (_, encode) in &passes {
                encode(&mut encoder, Timer { profiler: self.profiler.as_ref() });
            }
            if let Some(p) = self.profiler.as_mut() {
                p.resolve_queries(&mut encoder);
            }
            ctx.queue.submit([encoder.finish()]);
            wait()?;
            source =
                if self.profiler.is_some() { "GPU timestamps" } else { "none (no timestamp queries on this adapter)" };
        }
        drop(passes);
        ctx.check_errors()?;
        let wall_ms = t0.elapsed().as_secs_f64() * 1e3;
        if let (false, Some(profiler)) = (per_pass_wall_clock, self.profiler.as_mut()) {
            profiler.end_frame().map_err(|e| anyhow::anyhow!("GPU profiler: {e}"))?;
            // The queries were resolved with the frame; poll until the profiler has mapped them.
            for _ in 0..100 {
                device
                    .poll(wgpu::PollType::wait_indefinitely())
                    .map_err(|e| anyhow::anyhow!("GPU device lost: {e}"))?;
                if let Some(results) = profiler.process_finished_frame(ctx.queue.get_timestamp_period()) {
                    timings = results
                        .into_iter()
                        .filter_map(|r| r.time.map(|t| PassTiming { name: r.label, ms: (t.end - t.start) * 1e3 }))
                        .collect();
                    break;
                }
            }
        }
        Ok(FrameTiming { passes: timings, source, wall_ms })
    }

    /// Reads the last frame's images and statistics back.
    pub fn output(&self, seconds: f64) -> Result<RenderOutput> {
        let (ctx, device) = (self.ctx, &self.ctx.device);
        let (width, height) = (self.scene.camera.width, self.scene.camera.height);
        let to_vec3 = |v: Vec<[f32; 4]>| v.into_iter().map(|p| Vec3::new(p[0], p[1], p[2])).collect::<Vec<_>>();
        let inscatter = to_vec3(super::read_rgba32f(device, &ctx.queue, &self.inscatter)?);
        let surface = to_vec3(super::read_rgba32f(device, &ctx.queue, &self.camera_targets.surface)?);
        let combined = to_vec3(super::read_rgba32f(device, &ctx.queue, &self.combined)?);
        ctx.check_errors()?;
        let (spokes, steps) = (self.settings.spokes, self.settings.steps);
        let method = self.plan.method;
        let pixels = width as u64 * height as u64;
        let (reads, segments) = if method == Method::Radial {
            let counts: Vec<[u32; 2]> = bytemuck::cast_slice(&super::read_buffer(
                device,
                &ctx.queue,
                &self.shafts.counts_buffer,
                spokes as u64 * 8,
            )?)
            .to_vec();
            let stats: Vec<u32> =
                bytemuck::cast_slice(&super::read_buffer(device, &ctx.queue, &self.shafts.stats_buffer, 8)?).to_vec();
            let needed: Vec<u32> = counts.iter().map(|c| c[1]).collect();
            let capped = counts.iter().filter(|c| c[1] > c[0]).count() as u32;
            (
                stats[0] as u64 + stats[1] as u64 * steps as u64,
                Some(SegmentStats::from_counts(&needed, capped, stats[1] as u64)),
            )
        } else {
            // Every ray with a non-empty frustum interval takes `steps` samples; count them on the CPU.
            let camera = CameraFrame::new(&self.scene.camera);
            let light = LightFrame::new(&self.scene.light);
            let eye_clip = light.clip_of_point(camera.position);
            let marched = (0..height)
                .flat_map(|y| (0..width).map(move |x| (x, y)))
                .filter(|&(x, y)| {
                    let d = camera.pixel_ray(x, y);
                    crate::geometry::clip::clip_ray_to_light_frustum(
                        eye_clip,
                        light.clip_of_direction(d),
                        0.0,
                        camera.far,
                    )
                    .is_some()
                })
                .count() as u64;
            (marched * steps as u64, None)
        };
        let stats = RenderStats {
            method,
            renderer: format!("gpu: {}", ctx.describe()),
            width,
            height,
            seconds,
            reads_per_pixel: reads as f64 / pixels as f64,
            segments,
            fallback: self.plan.fallback.clone(),
            warnings: self.scene.warnings(),
            passes: Vec::new(),
        };
        Ok(RenderOutput { width, height, inscatter, surface, combined: Some(combined), stats })
    }

    /// Reads the intermediate maps and buffers of the last frame.
    pub fn intermediates(&self) -> Result<GpuIntermediates> {
        let (ctx, device) = (self.ctx, &self.ctx.device);
        let red = |t: &wgpu::Texture| super::read_r32f(device, &ctx.queue, t);
        let mut i = GpuIntermediates {
            front: red(&self.shafts.light_targets.front)?,
            back: red(&self.shafts.light_targets.back)?,
            t_hit: red(&self.camera_targets.t_hit)?,
            ..Default::default()
        };
        if self.plan.method == Method::Radial {
            let s = &self.settings;
            let read = |b: &wgpu::Buffer, n: u64| super::read_buffer(device, &ctx.queue, b, n);
            i.radial_map =
                bytemuck::cast_slice(&read(&self.shafts.radial_buffer, s.spokes as u64 * s.steps as u64 * 8)?).to_vec();
            i.counts = bytemuck::cast_slice(&read(&self.shafts.counts_buffer, s.spokes as u64 * 8)?).to_vec();
            i.segments =
                bytemuck::cast_slice(&read(&self.shafts.segments_buffer, s.spokes as u64 * s.max_segments as u64 * 8)?)
                    .to_vec();
        }
        Ok(i)
    }
}
