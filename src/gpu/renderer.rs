//! The GPU frame: sets up the resources for one render, encodes the passes in the paper's order, reads
//! the images and statistics back, and reports per-pass times (GPU timestamps where the adapter supports
//! them, otherwise wall-clock around separately submitted passes).

use std::time::Instant;

use anyhow::{bail, Result};
use glam::Vec3;
use wgpu::util::DeviceExt;

use super::camera::{CameraPass, CameraTargets};
use super::light_depth::SceneBuffers;
use super::shafts::LightShafts;
use super::{composite, GpuContext, Timer};
use crate::geometry::{CameraFrame, LightFrame};
use crate::render::{Method, RenderOutput, RenderSettings, RenderStats, SegmentStats};
use crate::scene::Scene;

#[derive(Clone, Debug, serde::Serialize)]
pub struct PassTiming {
    pub name: String,
    pub ms: f64,
}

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

fn storage_texture(device: &wgpu::Device, label: &str, width: u32, height: u32, format: wgpu::TextureFormat) -> wgpu::Texture {
    let usage = wgpu::TextureUsages::STORAGE_BINDING | wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_SRC;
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
    if settings.method == Method::Reference {
        bail!("the reference method runs on the CPU renderer only (use --renderer cpu or auto)");
    }
    let (width, height) = (scene.camera.width, scene.camera.height);
    let start = Instant::now();
    let device = &ctx.device;
    let stride = std::mem::size_of::<super::light_depth::SceneVertex>() as u64;
    let shafts = LightShafts::new(device, settings, width, height, stride).map_err(|e| anyhow::anyhow!("{e:#} (adapter {})", ctx.info.name))?;
    let plan = shafts.prepare(&ctx.queue, scene);
    let method = plan.method;
    let camera = CameraFrame::new(&scene.camera);
    let light = LightFrame::new(&scene.light);

    let scene_buffers = SceneBuffers::new(device, scene);
    let casters = scene_buffers.casters();
    let camera_targets = CameraTargets::new(device, width, height);
    let camera_pass = CameraPass::new(device, &shafts.frame_layout);
    let front_view = shafts.light_targets.front.create_view(&Default::default());
    let t_hit_view = camera_targets.t_hit.create_view(&Default::default());
    let surface_view = camera_targets.surface.create_view(&Default::default());
    let maps_bind = super::bind_group(device, "camera::maps_bind_group", &camera_pass.maps_layout, &[wgpu::BindingResource::TextureView(&front_view)]);

    let inscatter = storage_texture(device, "inscatter::output", width, height, wgpu::TextureFormat::Rgba32Float);
    let combined = storage_texture(device, "composite::combined", width, height, wgpu::TextureFormat::Rgba32Float);
    let display = storage_texture(device, "composite::display", width, height, wgpu::TextureFormat::Rgba8Unorm);
    let inscatter_view = inscatter.create_view(&Default::default());
    let combined_view = combined.create_view(&Default::default());
    let display_view = display.create_view(&Default::default());
    let exposure_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("composite::exposure"),
        contents: bytemuck::cast_slice(&[exposure.exp2(), 0.0, 0.0, 0.0]),
        usage: wgpu::BufferUsages::UNIFORM,
    });
    let tex = wgpu::BindingResource::TextureView;
    let comp = composite::kernel(device);
    let comp_bind = comp.bind(
        device,
        &[
            shafts.frame_buffer.as_entire_binding(),
            tex(&surface_view),
            tex(&inscatter_view),
            tex(&combined_view),
            tex(&display_view),
            exposure_buffer.as_entire_binding(),
        ],
    );

    // The passes in order; each encodes into the encoder it is given.
    type Encode<'a> = Box<dyn Fn(&mut wgpu::CommandEncoder, Timer) + 'a>;
    let passes: Vec<(&str, Encode)> = vec![
        ("light_depth", Box::new(|e: &mut wgpu::CommandEncoder, t| shafts.encode_light_depth(e, t, &casters))),
        (
            "camera",
            Box::new(|e: &mut wgpu::CommandEncoder, t| {
                camera_pass.encode(e, t, shafts.frame_bind_group(), &maps_bind, &scene_buffers, &camera_targets, camera.far)
            }),
        ),
        ("inscatter", Box::new(|e: &mut wgpu::CommandEncoder, t| shafts.encode_inscatter(device, e, t, &plan, &t_hit_view, &inscatter_view))),
        ("composite", Box::new(|e: &mut wgpu::CommandEncoder, t| comp.encode(e, t, &comp_bind, composite::workgroups(width, height)))),
    ];

    let wait = || {
        device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| anyhow::anyhow!("the GPU device was lost or timed out: {e}"))
    };
    let mut timings = Vec::new();
    let timing_source;
    if ctx.timestamps {
        timing_source = "GPU timestamps";
        let mut profiler = wgpu_profiler::GpuProfiler::new(device, wgpu_profiler::GpuProfilerSettings::default())
            .map_err(|e| anyhow::anyhow!("GPU profiler: {e}"))?;
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("frame::encoder") });
        for (_, encode) in &passes {
            encode(&mut encoder, Timer { profiler: Some(&profiler) });
        }
        profiler.resolve_queries(&mut encoder);
        ctx.queue.submit([encoder.finish()]);
        profiler.end_frame().map_err(|e| anyhow::anyhow!("GPU profiler: {e}"))?;
        wait()?;
        if let Some(results) = profiler.process_finished_frame(ctx.queue.get_timestamp_period()) {
            for r in results {
                if let Some(t) = r.time {
                    timings.push(PassTiming { name: r.label, ms: (t.end - t.start) * 1e3 });
                }
            }
        }
    } else {
        timing_source = "wall clock (no timestamp queries on this adapter)";
        for (name, encode) in &passes {
            let t0 = Instant::now();
            let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("frame::encoder") });
            encode(&mut encoder, Timer { profiler: None });
            ctx.queue.submit([encoder.finish()]);
            wait()?;
            timings.push(PassTiming { name: name.to_string(), ms: t0.elapsed().as_secs_f64() * 1e3 });
        }
    }
    drop(passes);

    let to_vec3 = |v: Vec<[f32; 4]>| v.into_iter().map(|p| Vec3::new(p[0], p[1], p[2])).collect::<Vec<_>>();
    let inscatter_px = to_vec3(super::read_rgba32f(device, &ctx.queue, &inscatter)?);
    let surface_px = to_vec3(super::read_rgba32f(device, &ctx.queue, &camera_targets.surface)?);
    let combined_px = to_vec3(super::read_rgba32f(device, &ctx.queue, &combined)?);

    let (spokes, steps) = (settings.spokes, settings.steps);
    let pixels = width as u64 * height as u64;
    let (reads, segments) = if method == Method::Radial {
        let counts: Vec<[u32; 2]> = bytemuck::cast_slice(&super::read_buffer(device, &ctx.queue, &shafts.counts_buffer, spokes as u64 * 8)?).to_vec();
        let stats: Vec<u32> = bytemuck::cast_slice(&super::read_buffer(device, &ctx.queue, &shafts.stats_buffer, 8)?).to_vec();
        let active: Vec<u32> = counts.iter().map(|c| c[1]).filter(|&n| n > 0).collect();
        let seg = SegmentStats {
            spokes,
            segments_mean: if active.is_empty() { 0.0 } else { active.iter().sum::<u32>() as f64 / active.len() as f64 },
            segments_max: active.iter().copied().max().unwrap_or(0),
            capped_spokes: counts.iter().filter(|c| c[1] > c[0]).count() as u32,
            fallback_pixels: stats[1] as u64,
        };
        (stats[0] as u64 + stats[1] as u64 * steps as u64, Some(seg))
    } else {
        // Every ray with a non-empty frustum interval takes `steps` samples; count them on the CPU.
        let eye_clip = light.clip_of_point(camera.position);
        let marched = (0..height)
            .flat_map(|y| (0..width).map(move |x| (x, y)))
            .filter(|&(x, y)| {
                let d = camera.pixel_ray(x, y);
                crate::geometry::clip::clip_ray_to_light_frustum(eye_clip, light.clip_of_direction(d), 0.0, camera.far).is_some()
            })
            .count() as u64;
        (marched * steps as u64, None)
    };
    let stats = RenderStats {
        method,
        renderer: format!("gpu: {}", ctx.describe()),
        width,
        height,
        seconds: start.elapsed().as_secs_f64(),
        reads_per_pixel: reads as f64 / pixels as f64,
        segments,
        fallback: plan.fallback.clone(),
    };
    let intermediates = if keep_intermediates {
        let red = |t: &wgpu::Texture| super::read_r32f(device, &ctx.queue, t);
        let mut i = GpuIntermediates {
            front: red(&shafts.light_targets.front)?,
            back: red(&shafts.light_targets.back)?,
            t_hit: red(&camera_targets.t_hit)?,
            ..Default::default()
        };
        if method == Method::Radial {
            let radial_bytes = spokes as u64 * steps as u64 * 8;
            let segment_bytes = spokes as u64 * settings.max_segments as u64 * 8;
            i.radial_map = bytemuck::cast_slice(&super::read_buffer(device, &ctx.queue, &shafts.radial_buffer, radial_bytes)?).to_vec();
            i.counts = bytemuck::cast_slice(&super::read_buffer(device, &ctx.queue, &shafts.counts_buffer, spokes as u64 * 8)?).to_vec();
            i.segments = bytemuck::cast_slice(&super::read_buffer(device, &ctx.queue, &shafts.segments_buffer, segment_bytes)?).to_vec();
        }
        Some(i)
    } else {
        None
    };
    let output = RenderOutput { width, height, inscatter: inscatter_px, surface: surface_px, stats, combined: Some(combined_px) };
    Ok(GpuRender { output, intermediates, timings, timing_source })
}
