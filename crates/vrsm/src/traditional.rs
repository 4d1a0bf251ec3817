//! The traditional method (paper Section 4): each camera ray, clipped to the light frustum and to the
//! surface it hits, is marched with a fixed number of steps (midpoint rule), testing every sample against
//! the front-face shadow map.
//!
//! The step is written for its cost, as the best rival deserves ([`march_sample`]): the light distance of
//! the shadow test, the phase angle and the `1/|x − L|²` falloff share one inverse square root, the phase
//! function takes one more, the transmittance one exponential per channel, and the shadow map one
//! projective division and a nearest fetch.
//!
//! The paper's steps are equal in `t` ([`Spacing::Uniform`]). The radial method's fallbacks march with
//! equal steps in the angle seen from the light instead ([`Spacing::Equiangular`]), as they stand in for
//! an exact integral: the medium is lit right up to the light, and a ray passing at distance `h` from it
//! has a `1/|x − L|²` peak of width `h`, which equal steps in `t` miss or overweight once `h` is below a
//! step (a camera next to the light, or the glow of a light in view).

use glam::{Vec3, Vec4Swizzles};

use crate::geometry::PrimaryRay;
use crate::medium::{phase_hg, transmittance, Medium, RayLight};
use crate::shadow_map::ShadowMaps;

/// Where a march puts its samples along the ray.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Spacing {
    /// Equal steps in `t`: the paper's traditional method.
    Uniform,
    /// Equal steps in `φ`, with `t − t_c = h tan φ` (equiangular sampling): `dt / |x − L|² = dφ / h`, so
    /// the integrand is as smooth near the light as anywhere else.
    Equiangular,
}

/// Henyey–Greenstein's phase function as `scale · (a + b μ)^(−3/2)`, its constants set once per ray.
#[derive(Clone, Copy, Debug)]
pub struct MarchPhase {
    pub scale: f32,
    pub a: f32,
    pub b: f32,
}

impl MarchPhase {
    /// The constants of asymmetry `g`: `(1 − g²) / 4π`, `1 + g²`, `−2g`.
    pub fn new(g: f32) -> Self {
        Self { scale: (1.0 - g * g) / (4.0 * std::f32::consts::PI), a: 1.0 + g * g, b: -2.0 * g }
    }
}

/// One march sample at `t`: the light distance (for the shadow test) and the integrand's geometric weight,
/// `phase(μ) / |x − L|²` for a point light, or `directional_phase`, a directional light's phase, the same
/// at every sample of the ray. A point
/// light's distance, phase angle and falloff come from one inverse square root, its phase from one more.
/// The in-scatter density is `σ_s · exp(−σ_t (t + distance)) · weight` ([`crate::medium::inscatter_density`]).
/// WGSL twin: `march_sample` in march.wgsl.
pub fn march_sample(light: &RayLight, t: f32, phase: &MarchPhase, directional_phase: f32) -> (f32, f32) {
    match *light {
        RayLight::Point { t_c, h } => {
            let offset = t - t_c;
            let dist2 = h * h + offset * offset;
            let inv_dist = 1.0 / dist2.sqrt();
            // normalize(x − L) · (−d) = −(t − t_c) / |x − L|
            let mu = -offset * inv_dist;
            let x = 1.0 / (phase.a + phase.b * mu).sqrt();
            (dist2 * inv_dist, phase.scale * x * x * x * inv_dist * inv_dist)
        }
        RayLight::Directional { s_eye, cos_travel } => (s_eye + t * cos_travel, directional_phase),
    }
}

/// In-scatter per unit emission along `ray`, per channel, with `steps` shadow-map samples spaced by
/// `spacing` (each sample's visibility is shared by the channels).
/// WGSL twin: `march` in march.wgsl.
pub fn march(maps: &ShadowMaps, medium: &Medium, ray: &PrimaryRay, steps: u32, spacing: Spacing) -> Vec3 {
    let Some((t_min, t_max)) = ray.interval else { return Vec3::ZERO };
    // A directional light's integrand has no peak: equal steps in t serve it.
    let angle = match (spacing, ray.light) {
        (Spacing::Equiangular, RayLight::Point { t_c, h }) => Some((t_c, h)),
        _ => None,
    };
    // The march variable s: t itself, or the angle φ.
    let (s_min, s_max) = match angle {
        None => (t_min, t_max),
        Some((t_c, h)) => (((t_min - t_c) / h).atan(), ((t_max - t_c) / h).atan()),
    };
    let ds = (s_max - s_min) / steps as f32;
    let phase = MarchPhase::new(medium.g);
    let directional_phase = match ray.light {
        RayLight::Directional { cos_travel, .. } => phase_hg(-cos_travel, medium.g),
        RayLight::Point { .. } => 0.0,
    };
    let mut sum = Vec3::ZERO;
    for k in 0..steps {
        let s = s_min + (k as f32 + 0.5) * ds;
        // The sample's t and dt/ds.
        let (t, dt_ds) = match angle {
            None => (s, 1.0),
            Some((t_c, h)) => {
                let offset = h * s.tan();
                (t_c + offset, (h * h + offset * offset) / h)
            }
        };
        let c = ray.origin_clip + t * ray.dir_clip;
        let Some((front, _)) = maps.sample(c.xy() * (1.0 / c.w)) else { continue };
        let (distance, weight) = march_sample(&ray.light, t, &phase, directional_phase);
        if distance <= front {
            let falloff = ray.band.map_or(1.0, |band| band.falloff(t));
            let w = weight * dt_ds * falloff;
            sum += medium.per_channel(|_, m| m.sigma_s * transmittance(m.sigma_t(), t + distance)) * w;
        }
    }
    sum * ds
}
