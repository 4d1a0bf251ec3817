//! The CPU renderer: camera pass (nearest surface and its direct light), then one of the methods
//! ([`crate::method::Method::ALL`], each run as its plan says) for the in-scatter, composed as
//! `L = T(t_hit) L_surf + L_in`. It is the readable twin of the GPU renderer ([`crate::gpu`]) and the only
//! renderer of the `reference` method.

use web_time::Instant;

use anyhow::{bail, Result};
use glam::{Vec2, Vec3};
use rayon::prelude::*;

use crate::bvh::Bvh;
use crate::bvh::Hit;
use crate::epipolar_sampling::{EpipolarFrameSamples, EpipolarSamples};
use crate::froxel::{self, FroxelGrid};
use crate::geometry::{primary_ray, CameraFrame, LightFrame};
use crate::method::{MarchStart, Method, Plan, Stage, WalkAt};
use crate::scene::{validate_image_size, Light, Scene};
use crate::settings::{Choice, RenderSettings};
use crate::shadow_map::ShadowMaps;
use crate::spokes::SpokeFrame;
use crate::stats::{LightStats, PassTiming, PixelCounts, RenderOutput, RenderStats, SegmentStats};
use crate::{reference, traditional};

/// How surfaces and the medium see the light in this frame.
enum Visibility<'a> {
    Exact,
    ShadowMap(&'a ShadowMaps),
}

/// Told how far a long render has come (the command line draws a progress bar with it).
pub trait ProgressSink: Sync {
    /// The render is about to do `total` units of work (image rows).
    fn start(&self, label: &str, total: u64);
    /// `n` more units are done.
    fn advance(&self, n: u64);
    /// The render has finished.
    fn finish(&self);
}

/// A [`ProgressSink`] that ignores everything.
pub struct NoProgress;

impl ProgressSink for NoProgress {
    fn start(&self, _: &str, _: u64) {}
    fn advance(&self, _: u64) {}
    fn finish(&self) {}
}

/// Renders `scene` with `settings` on all cores.
pub fn render(scene: &Scene, settings: &RenderSettings) -> Result<RenderOutput> {
    render_with_progress(scene, settings, &NoProgress)
}

/// [`render`], reporting its progress to `progress`.
pub fn render_with_progress(
    scene: &Scene,
    settings: &RenderSettings,
    progress: &dyn ProgressSink,
) -> Result<RenderOutput> {
    settings.validate()?;
    let (width, height) = (scene.camera.width, scene.camera.height);
    validate_image_size(width, height)?;
    if scene.lights.is_empty() {
        bail!("the scene has no light");
    }
    let start = Instant::now();
    let mut passes = Vec::new();
    let mut stage = Instant::now();
    let mut lap = |name: &str| {
        passes.push(PassTiming { name: name.to_string(), ms: stage.elapsed().as_secs_f64() * 1e3 });
        stage = Instant::now();
    };
    let camera = CameraFrame::new(&scene.camera);
    let bvh = Bvh::new(scene.triangles());
    lap(Stage::Bvh.name());
    let lights = scene.lights.len() as u64;
    progress.start(&format!("{} {width}x{height}", settings.method.name()), (1 + 2 * lights) * height as u64);
    // The camera pass, shared by every light: each pixel's nearest surface.
    let hits: Vec<Option<Hit>> = (0..height)
        .into_par_iter()
        .flat_map_iter(|py| {
            let row: Vec<Option<Hit>> = (0..width)
                .map(|px| bvh.closest_hit(camera.position, camera.pixel_ray(px, py), 0.0, camera.far))
                .collect();
            progress.advance(1);
            row
        })
        .collect();
    let t_hit: Vec<f32> = hits.iter().map(|h| h.map_or(camera.far, |h| h.t)).collect();
    lap(Stage::Camera.name());

    // Each light on its own (its maps, spokes and segments), summed: the in-scatter and the surface light
    // are linear in the lights.
    let pixels = width as usize * height as usize;
    let (mut inscatter, mut surface) = (vec![Vec3::ZERO; pixels], vec![Vec3::ZERO; pixels]);
    let mut per_light = Vec::with_capacity(scene.lights.len());
    let mut epipolar = None;
    for (k, light) in scene.lights.iter().enumerate() {
        let suffix = if lights > 1 { format!("[{k}]") } else { String::new() };
        let light_start = Instant::now();
        let one = render_light(scene, light, settings, &camera, &bvh, &hits, &t_hit, progress, &mut |stage| {
            lap(&format!("{}{suffix}", stage.name()))
        });
        inscatter.iter_mut().zip(&one.inscatter).for_each(|(sum, v)| *sum += *v);
        surface.iter_mut().zip(&one.surface).for_each(|(sum, v)| *sum += *v);
        per_light.push(LightStats { ms: light_start.elapsed().as_secs_f64() * 1e3, ..one.stats });
        if epipolar.is_none() {
            epipolar = one.epipolar;
        }
    }
    progress.finish();
    let stats = RenderStats::of_lights(
        per_light,
        format!("cpu, {} threads", rayon::current_num_threads()),
        (width, height, settings.steps),
        start.elapsed().as_secs_f64(),
        scene.warnings(),
        passes,
    );
    Ok(RenderOutput { width, height, inscatter, surface, combined: None, stats, epipolar })
}

/// What one light adds to a frame.
struct LightImages {
    inscatter: Vec<Vec3>,
    surface: Vec<Vec3>,
    stats: LightStats,
    epipolar: Option<Box<EpipolarFrameSamples>>,
}

/// How one light's frame evaluates its pixels.
enum Pixels<'a> {
    /// The spoke frame of a spoke method.
    Spokes(Box<SpokeFrame>),
    /// The march, with its spacing and where its samples sit in their steps.
    March(&'a ShadowMaps, traditional::Spacing, MarchStart),
    /// The froxel method's in-scatter per pixel (per unit emission), computed over the whole image first.
    Froxels(Vec<Vec3>),
    /// The exact reference.
    Exact,
}

/// One light's maps, spokes, surface light and in-scatter, over the camera's shared `hits`.
#[allow(clippy::too_many_arguments)]
fn render_light(
    scene: &Scene,
    light: &Light,
    settings: &RenderSettings,
    camera: &CameraFrame,
    bvh: &Bvh,
    hits: &[Option<Hit>],
    t_hit: &[f32],
    progress: &dyn ProgressSink,
    lap: &mut dyn FnMut(Stage),
) -> LightImages {
    let (width, height) = (scene.camera.width, scene.camera.height);
    // The spoke methods tilt the maps' projection for a camera in the light's plane.
    let light = match settings.method.uses_spokes() {
        true => LightFrame::for_spokes(light, camera.position),
        false => LightFrame::new(light),
    };
    let maps =
        settings.method.plan().uses_shadow_maps().then(|| ShadowMaps::render(scene, &light, settings.shadow_map));
    if maps.is_some() {
        lap(Stage::LightDepth);
    }

    let visibility = match &maps {
        Some(m) => Visibility::ShadowMap(m),
        None => Visibility::Exact,
    };

    let eye_clip = light.clip_of_point(camera.position);
    // The surface light: albedo/π · I · V · T_L · max(0, n·l) / |x - L|² (a directional light's E · V · T_L ·
    // max(0, n·l)), seen through T(t_hit); V is the filtered shadow-map test, or exact for the reference.
    let surface: Vec<Vec3> = (0..height)
        .into_par_iter()
        .flat_map_iter(|py| {
            let row: Vec<Vec3> = (0..width)
                .map(|px| {
                    let i = (py * width + px) as usize;
                    let Some(h) = hits[i] else { return Vec3::ZERO };
                    let dir = camera.pixel_ray(px, py);
                    let tri = &bvh.triangles[h.triangle as usize];
                    let mesh = &scene.meshes[tri.mesh as usize];
                    let mut n = tri.normal().normalize();
                    if n.dot(dir) > 0.0 {
                        n = -n;
                    }
                    let x = camera.position + h.t * dir;
                    let n_dot_l = n.dot(light.to_light(x));
                    if !(n_dot_l > 0.0) {
                        return Vec3::ZERO;
                    }
                    let visibility = match visibility {
                        Visibility::Exact => reference::surface_visible(bvh, &light, x, n) as u32 as f32,
                        Visibility::ShadowMap(m) => m.surface_visibility(&light, x, n_dot_l),
                    };
                    let radiance = mesh.albedo / std::f32::consts::PI
                        * light.emission
                        // A point before a directional light's near face (unlit) has a negative path,
                        // whose transmittance may overflow: 0 · ∞ would be NaN.
                        * scene.medium.transmittance(light.light_path(x).max(0.0))
                        * (visibility * light.spreading(x) * n_dot_l);
                    radiance * scene.medium.transmittance(h.t)
                })
                .collect();
            progress.advance(1);
            row
        })
        .collect();
    lap(Stage::Surface);

    // The spokes after the surface light, so that the stages after the spoke data (the walk, or epipolar
    // sampling) hold the tabulated integral's first build, as they use it.
    // What this light's frame runs: the method's plan, or the march where its spokes are unusable.
    let mut method = settings.method;
    let mut fallback = None;
    let pixels = match (settings.method.plan(), &maps) {
        (Plan::Spokes { .. }, Some(maps)) => {
            match SpokeFrame::prepare(camera, &light, maps, &scene.medium, settings, lap) {
                Ok(frame) => Pixels::Spokes(Box::new(frame)),
                Err(degeneracy) => {
                    fallback = Some(format!("{}: rendered with the traditional march", degeneracy.describe()));
                    method = Method::Traditional;
                    // A spoke frame that fell back marches as a spoke method's own fallback does.
                    Pixels::March(maps, traditional::Spacing::Equiangular, MarchStart::Midpoint)
                }
            }
        }
        (Plan::March(start), Some(maps)) => Pixels::March(maps, traditional::Spacing::Uniform, start),
        (Plan::Froxels, Some(maps)) => {
            let grid = FroxelGrid::fit(camera, &light, settings.froxel_grid);
            Pixels::Froxels(froxel::render(&grid, camera, &light, maps, &scene.medium, t_hit))
        }
        (Plan::Exact, None) => Pixels::Exact,
        (Plan::Spokes { .. } | Plan::March(_) | Plan::Froxels, None) | (Plan::Exact, Some(_)) => {
            unreachable!("the plan decides whether the shadow maps are rendered")
        }
    };

    // Epipolar sampling: the samples along the slices, walked and interpolated, before the pixels.
    let samples = match (&pixels, &maps) {
        (Pixels::Spokes(frame), Some(m)) if frame.walk_at == WalkAt::EpipolarSamples => {
            let samples = EpipolarSamples::build(camera, &light, frame, m, &scene.medium, t_hit, settings);
            lap(Stage::EpipolarSampling);
            Some(samples)
        }
        _ => None,
    };
    // The in-scatter pass.
    let rows: Vec<(Vec<Vec3>, PixelCounts, Vec<u32>)> = (0..height)
        .into_par_iter()
        .map(|py| {
            let mut inscatter = Vec::with_capacity(width as usize);
            let mut counts = PixelCounts::default();
            let mut direct = Vec::new();
            for px in 0..width {
                let dir = camera.pixel_ray(px, py);
                let t_hit = t_hit[(py * width + px) as usize];
                let ray = primary_ray(&light, camera.position, eye_clip, dir, t_hit);
                let value = match &pixels {
                    Pixels::Spokes(frame) => {
                        let m = maps.as_ref().expect("a spoke frame is built from the shadow maps");
                        let pixel = Vec2::new(px as f32 + 0.5, py as f32 + 0.5);
                        let interpolated = match (&samples, ray.interval) {
                            (Some(s), Some(_)) => s.unwarp(frame, m, pixel, &ray, t_hit),
                            (Some(_), None) => Some(Vec3::ZERO),
                            (None, _) => None,
                        };
                        match interpolated {
                            Some(v) => v,
                            None => {
                                let p = frame.inscatter(m, &scene.medium, &ray);
                                counts.add_spoke_reads(frame.data, p.reads as u64);
                                if frame.walk_at == WalkAt::EpipolarSamples {
                                    counts.direct_pixels += 1;
                                    direct.push(py * width + px);
                                }
                                counts.rays_marched += p.fell_back as u64;
                                p.value
                            }
                        }
                    }
                    Pixels::March(m, spacing, start) => {
                        counts.rays_marched += ray.interval.is_some() as u64;
                        let start = match start {
                            MarchStart::Midpoint => 0.5,
                            MarchStart::Jittered => traditional::march_jitter(px, py),
                        };
                        traditional::march(m, &scene.medium, &ray, settings.steps, *spacing, start)
                    }
                    Pixels::Froxels(values) => values[(py * width + px) as usize],
                    Pixels::Exact => {
                        let (v, intervals) = reference::inscatter(bvh, &light, &scene.medium, &ray);
                        counts.lit_intervals += intervals as u64;
                        v
                    }
                };
                inscatter.push(light.emission * value);
            }
            progress.advance(1);
            (inscatter, counts, direct)
        })
        .collect();
    lap(match &pixels {
        Pixels::Spokes(_) => Stage::SpokeWalk,
        Pixels::March(..) => Stage::March,
        Pixels::Froxels(_) => Stage::Froxels,
        Pixels::Exact => Stage::Exact,
    });

    let mut inscatter = Vec::with_capacity(width as usize * height as usize);
    let mut counts = PixelCounts::default();
    let mut direct = Vec::new();
    for (a, c, d) in rows {
        inscatter.extend(a);
        counts.add(&c);
        direct.extend(d);
    }
    if matches!(pixels, Pixels::Froxels(_)) {
        counts.froxel_cells = settings.froxel_grid.iter().map(|&n| n as u64).product();
    }
    if let Some(s) = &samples {
        counts.epipolar_sources += s.sources;
        counts.segments_walked += s.source_segments;
    }
    let spoke_frame = match &pixels {
        Pixels::Spokes(frame) => Some(frame),
        Pixels::March(..) | Pixels::Froxels(_) | Pixels::Exact => None,
    };
    let segments = spoke_frame.and_then(|frame| {
        let seg = frame.segments()?;
        let per_spoke = seg.stored.iter().copied().zip(seg.needed.iter().copied());
        Some(SegmentStats::from_counts(per_spoke, frame.settings.segment_shape.segment_bytes(), counts.rays_marched))
    });
    let stats = LightStats {
        method,
        fallback,
        reads_per_pixel: RenderStats::reads_per_pixel(&counts, settings.steps, width, height),
        counts,
        segments,
        ms: 0.0,
    };
    let epipolar = samples.map(|samples| Box::new(EpipolarFrameSamples { samples, direct }));
    LightImages { inscatter, surface, stats, epipolar }
}
