//! The CPU renderer: camera pass (nearest surface and its direct light), then one of the three methods
//! for the in-scatter, composed as `L = T(t_hit) L_surf + L_in`.

use std::time::Instant;

use anyhow::{bail, Result};
use glam::Vec3;
use rayon::prelude::*;
use serde::Serialize;

use crate::bvh::Bvh;
use crate::geometry::{CameraFrame, LightFrame, PrimaryRay};
use crate::image_io::Image;
use crate::medium::transmittance;
use crate::progress::Progress;
use crate::radial::{Integrator, Overflow, RadialFrame, RadialSettings};
use crate::scene::{validate_image_size, Scene};
use crate::shadow_map::ShadowMaps;
use crate::{reference, traditional};

#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, clap::ValueEnum, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// The paper's method: radial shadow map and shadow segments.
    #[default]
    Radial,
    /// Frustum-clipped ray march against the shadow map.
    Traditional,
    /// Ground truth: exact visibility and exact lit intervals.
    Reference,
}

impl Method {
    pub fn name(self) -> &'static str {
        match self {
            Method::Radial => "radial",
            Method::Traditional => "traditional",
            Method::Reference => "reference",
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum Aov {
    /// `T(t_hit) L_surf + L_in`.
    #[default]
    Combined,
    /// The in-scatter integral alone.
    Inscatter,
    /// The attenuated surface term `T(t_hit) L_surf`.
    Surface,
}

/// Render settings (the image size comes from the scene's camera).
#[derive(Clone, Copy, Debug)]
pub struct RenderSettings {
    pub method: Method,
    /// Traditional: samples per ray. Radial: texels per spoke of the radial shadow map.
    pub steps: u32,
    /// Shadow-map resolution (square).
    pub shadow_map: u32,
    /// Radial: spokes (rows of the radial shadow map).
    pub spokes: u32,
    /// Radial: segment capacity per spoke.
    pub max_segments: u32,
    pub integrator: Integrator,
    /// Radial: treatment of spokes that need more than `max_segments`.
    pub overflow: Overflow,
    /// Show a progress bar on long renders.
    pub progress: bool,
}

impl Default for RenderSettings {
    fn default() -> Self {
        Self {
            method: Method::Radial,
            steps: 256,
            shadow_map: 1024,
            spokes: 1024,
            max_segments: 32,
            integrator: Integrator::Exact,
            overflow: Overflow::March,
            progress: false,
        }
    }
}

pub const MAX_STEPS: u32 = 65536;
pub const MAX_SHADOW_MAP: u32 = 16384;
pub const MAX_SPOKES: u32 = 65536;
pub const MAX_SEGMENTS: u32 = 4096;
/// Largest radial shadow map (texels) and segment buffer (segments) accepted.
pub const MAX_RADIAL_TEXELS: u64 = 1 << 27;
pub const MAX_SEGMENT_SLOTS: u64 = 1 << 26;

impl RenderSettings {
    /// The radial method's part of the settings.
    pub fn radial(&self) -> RadialSettings {
        RadialSettings {
            spokes: self.spokes,
            steps: self.steps,
            max_segments: self.max_segments,
            integrator: self.integrator,
            overflow: self.overflow,
        }
    }

    pub fn validate(&self) -> Result<()> {
        let check = |name: &str, v: u32, max: u32| {
            if v == 0 || v > max {
                bail!("--{name} {v}: must be between 1 and {max}");
            }
            Ok(())
        };
        check("steps", self.steps, MAX_STEPS)?;
        check("shadow-map", self.shadow_map, MAX_SHADOW_MAP)?;
        check("spokes", self.spokes, MAX_SPOKES)?;
        check("max-segments", self.max_segments, MAX_SEGMENTS)?;
        if self.method == Method::Radial {
            let texels = self.spokes as u64 * self.steps as u64;
            if texels > MAX_RADIAL_TEXELS {
                bail!(
                    "--spokes {} × --steps {} = {texels} radial texels exceeds the limit of {MAX_RADIAL_TEXELS}",
                    self.spokes,
                    self.steps
                );
            }
            let slots = self.spokes as u64 * self.max_segments as u64;
            if slots > MAX_SEGMENT_SLOTS {
                bail!(
                    "--spokes {} × --max-segments {} = {slots} segments exceeds the limit of {MAX_SEGMENT_SLOTS}",
                    self.spokes,
                    self.max_segments
                );
            }
        }
        Ok(())
    }
}

/// The time one pass (or CPU stage) took.
#[derive(Clone, Debug, Serialize)]
pub struct PassTiming {
    pub name: String,
    pub ms: f64,
}

/// Statistics of the radial method's segment buffer.
#[derive(Clone, Debug, Default, Serialize)]
pub struct SegmentStats {
    pub spokes: u32,
    pub segments_mean: f64,
    pub segments_max: u32,
    pub capped_spokes: u32,
    /// Pixels whose ray was marched instead: no usable spoke, or (with `--overflow march`) a capped one.
    pub fallback_pixels: u64,
}

impl SegmentStats {
    /// Statistics from the segments each spoke needed; spokes that need none (outside the map) are
    /// left out of the mean.
    pub fn from_counts(needed: &[u32], capped_spokes: u32, fallback_pixels: u64) -> Self {
        let active: Vec<u32> = needed.iter().copied().filter(|&n| n > 0).collect();
        Self {
            spokes: needed.len() as u32,
            segments_mean: if active.is_empty() {
                0.0
            } else {
                active.iter().map(|&n| n as f64).sum::<f64>() / active.len() as f64
            },
            segments_max: active.iter().copied().max().unwrap_or(0),
            capped_spokes,
            fallback_pixels,
        }
    }
}

#[derive(Clone, Debug, Serialize)]
pub struct RenderStats {
    pub method: Method,
    /// "cpu, N threads" or "gpu: adapter (backend, type)".
    pub renderer: String,
    pub width: u32,
    pub height: u32,
    pub seconds: f64,
    /// Shadow-information reads per pixel: samples (traditional), segments walked (radial), lit intervals
    /// (reference).
    pub reads_per_pixel: f64,
    pub segments: Option<SegmentStats>,
    /// Set when the whole frame used another method than requested, with the reason.
    pub fallback: Option<String>,
    /// Set-ups outside the methods' premises (see [`Scene::warnings`]).
    pub warnings: Vec<String>,
    /// Wall-clock time of the CPU renderer's stages (empty for the GPU renderer, which reports its pass
    /// times separately).
    pub passes: Vec<PassTiming>,
}

impl RenderStats {
    pub fn summary(&self) -> String {
        let mut s = format!(
            "{} {}x{} in {:.3} s ({}), {:.1} reads/pixel",
            self.method.name(),
            self.width,
            self.height,
            self.seconds,
            self.renderer,
            self.reads_per_pixel
        );
        if let Some(seg) = &self.segments {
            s += &format!(
                "; segments per spoke mean {:.2} max {} over {} spokes, {} capped",
                seg.segments_mean, seg.segments_max, seg.spokes, seg.capped_spokes
            );
            if seg.fallback_pixels > 0 {
                s += &format!(", {} pixels marched instead", seg.fallback_pixels);
            }
        }
        if let Some(f) = &self.fallback {
            s += &format!("; FALLBACK: {f}");
        }
        for w in &self.warnings {
            s += &format!("; WARNING: {w}");
        }
        s
    }
}

pub struct RenderOutput {
    pub width: u32,
    pub height: u32,
    pub inscatter: Vec<Vec3>,
    /// `T(t_hit) L_surf`.
    pub surface: Vec<Vec3>,
    /// The composite pass's sum, where a GPU produced it (else `surface + inscatter` is formed here).
    pub combined: Option<Vec<Vec3>>,
    pub stats: RenderStats,
}

impl RenderOutput {
    pub fn image(&self, aov: Aov) -> Image {
        let pixels = match aov {
            Aov::Combined => match &self.combined {
                Some(c) => c.clone(),
                None => self.inscatter.iter().zip(&self.surface).map(|(a, b)| *a + *b).collect(),
            },
            Aov::Inscatter => self.inscatter.clone(),
            Aov::Surface => self.surface.clone(),
        };
        Image::new(self.width, self.height, pixels)
    }
}

/// How surfaces and the medium see the light in this frame.
enum Visibility<'a> {
    Exact,
    ShadowMap(&'a ShadowMaps),
}

/// Renders `scene` with `settings` on all cores.
pub fn render(scene: &Scene, settings: &RenderSettings) -> Result<RenderOutput> {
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
    let light = LightFrame::new(&scene.light);
    let bvh = Bvh::new(scene.triangles());
    lap("bvh", &mut passes);
    let maps = (settings.method != Method::Reference).then(|| ShadowMaps::render(scene, &light, settings.shadow_map));
    if maps.is_some() {
        lap("light_depth", &mut passes);
    }

    let mut method = settings.method;
    let mut fallback = None;
    let radial = match (settings.method, &maps) {
        (Method::Radial, Some(maps)) => match RadialFrame::prepare(&camera, &light, maps, settings.radial()) {
            Ok(frame) => Some(frame),
            Err(degeneracy) => {
                fallback = Some(format!("{}: rendered with the traditional march", degeneracy.describe()));
                method = Method::Traditional;
                None
            }
        },
        _ => None,
    };
    if radial.is_some() {
        lap("radial_map+segments", &mut passes);
    }
    let visibility = match &maps {
        Some(m) => Visibility::ShadowMap(m),
        None => Visibility::Exact,
    };

    let eye_clip = light.clip_of_point(camera.position);
    let tan_half_light_fov = (scene.light.fov_y_deg.to_radians() * 0.5).tan();
    let sigma_t = scene.medium.sigma_t();
    let progress = Progress::new(&format!("{} {width}x{height}", method.name()), height as u64, settings.progress);
    let rows: Vec<(Vec<Vec3>, Vec<Vec3>, u64, u64)> = (0..height)
        .into_par_iter()
        .map(|py| {
            let mut inscatter = Vec::with_capacity(width as usize);
            let mut surface = Vec::with_capacity(width as usize);
            let (mut reads, mut fell_back) = (0u64, 0u64);
            for px in 0..width {
                let dir = camera.pixel_ray(px, py);
                let hit = bvh.closest_hit(camera.position, dir, 0.0, camera.far);
                let t_hit = hit.map_or(camera.far, |h| h.t);
                let ray = PrimaryRay::new(&light, camera.position, eye_clip, dir, t_hit);

                // Surface: albedo/π · I · V · T_L · max(0, n·l) / |x - L|², seen through T(t_hit).
                let mut radiance = Vec3::ZERO;
                if let Some(h) = hit {
                    let tri = &bvh.triangles[h.triangle as usize];
                    let mesh = &scene.meshes[tri.mesh as usize];
                    let mut n = tri.normal().normalize();
                    if n.dot(dir) > 0.0 {
                        n = -n;
                    }
                    let x = ray.at(t_hit);
                    let to_light = light.position - x;
                    let dist = to_light.length();
                    let n_dot_l = n.dot(to_light / dist);
                    if n_dot_l > 0.0 {
                        let visible = match visibility {
                            Visibility::Exact => reference::surface_visible(&bvh, &light, x, n),
                            Visibility::ShadowMap(m) => m.lit_surface(&light, x, n_dot_l, tan_half_light_fov),
                        };
                        if visible {
                            radiance = mesh.albedo / std::f32::consts::PI
                                * light.intensity
                                * (n_dot_l * transmittance(sigma_t, dist) / (dist * dist));
                        }
                    }
                }
                surface.push(radiance * transmittance(sigma_t, t_hit));

                let value = match (method, &maps, &radial) {
                    (Method::Radial, Some(m), Some(frame)) => {
                        let p = frame.inscatter(m, &scene.medium, &ray);
                        reads += if p.fell_back { settings.steps as u64 } else { p.segments_walked as u64 };
                        fell_back += p.fell_back as u64;
                        p.value
                    }
                    (Method::Traditional, Some(m), _) => {
                        reads += ray.interval.map_or(0, |_| settings.steps as u64);
                        traditional::march(m, &scene.medium, &ray, settings.steps)
                    }
                    _ => {
                        let (v, intervals) = reference::inscatter(&bvh, &light, &scene.medium, &ray);
                        reads += intervals as u64;
                        v
                    }
                };
                inscatter.push(light.intensity * value);
            }
            progress.inc(1);
            (inscatter, surface, reads, fell_back)
        })
        .collect();
    progress.finish();
    lap("pixels", &mut passes);

    let pixels = width as usize * height as usize;
    let mut inscatter = Vec::with_capacity(pixels);
    let mut surface = Vec::with_capacity(pixels);
    let (mut reads, mut fell_back) = (0u64, 0u64);
    for (a, b, r, f) in rows {
        inscatter.extend(a);
        surface.extend(b);
        reads += r;
        fell_back += f;
    }
    let segments = radial.as_ref().and_then(|frame| {
        let seg = frame.segments.as_ref()?;
        Some(SegmentStats::from_counts(&seg.needed, seg.capped_spokes(), fell_back))
    });
    let stats = RenderStats {
        method,
        renderer: format!("cpu, {} threads", rayon::current_num_threads()),
        width,
        height,
        seconds: start.elapsed().as_secs_f64(),
        reads_per_pixel: reads as f64 / pixels as f64,
        segments,
        fallback,
        warnings: scene.warnings(),
        passes,
    };
    Ok(RenderOutput { width, height, inscatter, surface, combined: None, stats })
}
