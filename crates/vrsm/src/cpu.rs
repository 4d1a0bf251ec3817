//! The CPU renderer: camera pass (nearest surface and its direct light), then one of the three methods
//! for the in-scatter, composed as `L = T(t_hit) L_surf + L_in`. It is the readable twin of the GPU
//! renderer ([`crate::gpu`]) and the only renderer of the `reference` method.

use std::time::Instant;

use anyhow::Result;
use glam::{Vec2, Vec3};
use rayon::prelude::*;

use crate::bvh::Bvh;
use crate::epipolar_sampling::{EpipolarFrameSamples, EpipolarSamples};
use crate::geometry::{primary_ray, CameraFrame, LightFrame};
use crate::radial::RadialFrame;
use crate::scene::{validate_image_size, Scene};
use crate::settings::{Choice, Method, RenderSettings};
use crate::shadow_map::ShadowMaps;
use crate::stats::{PassTiming, PixelCounts, RenderOutput, RenderStats, SegmentStats};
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
    let start = Instant::now();
    let mut passes = Vec::new();
    let mut stage = Instant::now();
    let mut lap = |name: &str, passes: &mut Vec<PassTiming>| {
        passes.push(PassTiming { name: name.to_string(), ms: stage.elapsed().as_secs_f64() * 1e3 });
        stage = Instant::now();
    };
    let camera = CameraFrame::new(&scene.camera);
    // The spoke methods tilt the maps' projection for a camera in the light's plane.
    let light = match settings.method.uses_spokes() {
        true => LightFrame::for_spokes(&scene.light, camera.position),
        false => LightFrame::new(&scene.light),
    };
    let bvh = Bvh::new(scene.triangles());
    lap("bvh", &mut passes);
    let maps = (settings.method != Method::Reference).then(|| ShadowMaps::render(scene, &light, settings.shadow_map));
    if maps.is_some() {
        lap("light_depth", &mut passes);
    }

    let mut method = settings.method;
    let mut fallback = None;
    let radial = match (settings.method, &maps) {
        (Method::Radial | Method::MinMax | Method::Epipolar, Some(maps)) => {
            match RadialFrame::prepare(&camera, &light, maps, &scene.medium, settings) {
                Ok(frame) => Some(frame),
                Err(degeneracy) => {
                    fallback = Some(format!("{}: rendered with the traditional march", degeneracy.describe()));
                    method = Method::Traditional;
                    None
                }
            }
        }
        _ => None,
    };
    // A radial frame that fell back marches as the radial method's own fallback does.
    let spacing = if fallback.is_some() { traditional::Spacing::Equiangular } else { traditional::Spacing::Uniform };
    if radial.is_some() {
        lap(if method == Method::MinMax { "radial_map+trees" } else { "radial_map+segments" }, &mut passes);
    }
    let visibility = match &maps {
        Some(m) => Visibility::ShadowMap(m),
        None => Visibility::Exact,
    };

    let eye_clip = light.clip_of_point(camera.position);
    let tan_half_light_fov = light.tan_half_fov_y();
    progress.start(&format!("{} {width}x{height}", method.name()), 2 * height as u64);
    // The camera pass: each pixel's nearest surface and its attenuated direct light.
    let camera_rows: Vec<(Vec<f32>, Vec<Vec3>)> = (0..height)
        .into_par_iter()
        .map(|py| {
            let mut t_hits = Vec::with_capacity(width as usize);
            let mut surface = Vec::with_capacity(width as usize);
            for px in 0..width {
                let dir = camera.pixel_ray(px, py);
                let hit = bvh.closest_hit(camera.position, dir, 0.0, camera.far);
                let t_hit = hit.map_or(camera.far, |h| h.t);
                t_hits.push(t_hit);

                // Surface: albedo/π · I · V · T_L · max(0, n·l) / |x - L|², seen through T(t_hit); V is the
                // filtered shadow-map test, or exact for the reference.
                let mut radiance = Vec3::ZERO;
                if let Some(h) = hit {
                    let tri = &bvh.triangles[h.triangle as usize];
                    let mesh = &scene.meshes[tri.mesh as usize];
                    let mut n = tri.normal().normalize();
                    if n.dot(dir) > 0.0 {
                        n = -n;
                    }
                    let x = camera.position + t_hit * dir;
                    let to_light = light.position - x;
                    let dist = to_light.length();
                    let n_dot_l = n.dot(to_light / dist);
                    if n_dot_l > 0.0 {
                        let visibility = match visibility {
                            Visibility::Exact => reference::surface_visible(&bvh, &light, x, n) as u32 as f32,
                            Visibility::ShadowMap(m) => m.surface_visibility(&light, x, n_dot_l, tan_half_light_fov),
                        };
                        radiance = mesh.albedo / std::f32::consts::PI
                            * light.intensity
                            * scene.medium.transmittance(dist)
                            * (visibility * light.falloff(x) * n_dot_l / (dist * dist));
                    }
                }
                surface.push(radiance * scene.medium.transmittance(t_hit));
            }
            progress.advance(1);
            (t_hits, surface)
        })
        .collect();
    let pixels = width as usize * height as usize;
    let mut t_hit = Vec::with_capacity(pixels);
    let mut surface = Vec::with_capacity(pixels);
    for (t, s) in camera_rows {
        t_hit.extend(t);
        surface.extend(s);
    }
    lap("camera", &mut passes);

    // Epipolar sampling: the samples along the slices, walked and interpolated, before the pixels.
    let samples = match (method, &maps, &radial) {
        (Method::Epipolar, Some(m), Some(frame)) => {
            let samples = EpipolarSamples::build(&camera, &light, frame, m, &scene.medium, &t_hit, settings);
            lap("epipolar_samples", &mut passes);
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
                let value = match (method, &maps, &radial) {
                    (Method::Radial | Method::MinMax | Method::Epipolar, Some(m), Some(frame)) => {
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
                                match method {
                                    Method::MinMax => counts.tree_nodes += p.reads as u64,
                                    _ => counts.segments_walked += p.reads as u64,
                                }
                                if method == Method::Epipolar {
                                    counts.direct_pixels += 1;
                                    direct.push(py * width + px);
                                }
                                counts.rays_marched += p.fell_back as u64;
                                p.value
                            }
                        }
                    }
                    (Method::Traditional, Some(m), _) => {
                        counts.rays_marched += ray.interval.is_some() as u64;
                        traditional::march(m, &scene.medium, &ray, settings.steps, spacing)
                    }
                    _ => {
                        let (v, intervals) = reference::inscatter(&bvh, &light, &scene.medium, &ray);
                        counts.lit_intervals += intervals as u64;
                        v
                    }
                };
                inscatter.push(light.intensity * value);
            }
            progress.advance(1);
            (inscatter, counts, direct)
        })
        .collect();
    progress.finish();
    lap("pixels", &mut passes);

    let mut inscatter = Vec::with_capacity(pixels);
    let mut counts = PixelCounts::default();
    let mut direct = Vec::new();
    for (a, c, d) in rows {
        inscatter.extend(a);
        counts.add(&c);
        direct.extend(d);
    }
    if let Some(s) = &samples {
        counts.epipolar_sources += s.sources;
        counts.segments_walked += s.source_segments;
    }
    let segments = radial.as_ref().and_then(|frame| {
        let seg = frame.segments.as_ref()?;
        let per_spoke = seg.stored.iter().copied().zip(seg.needed.iter().copied());
        Some(SegmentStats::from_counts(per_spoke, frame.settings.segment_shape.segment_bytes(), counts.rays_marched))
    });
    let stats = RenderStats {
        method,
        renderer: format!("cpu, {} threads", rayon::current_num_threads()),
        width,
        height,
        seconds: start.elapsed().as_secs_f64(),
        reads_per_pixel: RenderStats::reads_per_pixel(&counts, settings.steps, width, height),
        counts,
        segments,
        fallback,
        warnings: scene.warnings(),
        passes,
    };
    let epipolar = samples.map(|samples| Box::new(EpipolarFrameSamples { samples, direct }));
    Ok(RenderOutput { width, height, inscatter, surface, combined: None, stats, epipolar })
}
