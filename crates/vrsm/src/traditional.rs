//! The traditional method (paper Section 4): each camera ray, clipped to the light frustum and to the
//! surface it hits, is marched with a fixed number of steps (midpoint rule), testing every sample against
//! the front-face shadow map.
//!
//! The step is written for its cost, as the best rival deserves ([`crate::light::march_sample`]): the light distance of
//! the shadow test, the phase angle and the `1/|x − L|²` falloff share one inverse square root, the phase
//! function takes one more, the transmittance one exponential per channel, and the shadow map one
//! projective division and a nearest fetch.
//!
//! The `jittered` method marches the same way at few steps, each pixel's samples shifted within their
//! steps by interleaved gradient noise ([`march_jitter`]), as engines do to turn banding into noise.
//!
//! The paper's steps are equal in `t` ([`Spacing::Uniform`]). The radial method's fallbacks march with
//! equal steps in the angle seen from the light instead ([`Spacing::Equiangular`]), as they stand in for
//! an exact integral: the medium is lit right up to the light, and a ray passing at distance `h` from it
//! has a `1/|x − L|²` peak of width `h`, which equal steps in `t` miss or overweight once `h` is below a
//! step (a camera next to the light, or the glow of a light in view).

use glam::{Vec3, Vec4Swizzles};

use crate::geometry::PrimaryRay;
use crate::light::{march_ray_phase, march_sample};
use crate::medium::{transmittance, Medium};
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

/// Where pixel `(px, py)`'s jittered march puts each sample within its step, as a fraction of the step in
/// `[0, 1)`: interleaved gradient noise (Jimenez 2014, "Next generation post processing in Call of Duty:
/// Advanced Warfare"), whose neighbouring pixels take well-spread fractions, so that the bands a few
/// steps leave become a fine noise that a small blur or temporal accumulation removes.
/// WGSL twin: `march_jitter` in shared.wgsl.
pub fn march_jitter(px: u32, py: u32) -> f32 {
    let f = (0.067_110_56 * px as f32 + 0.005_837_15 * py as f32).fract();
    (52.982_918 * f).fract()
}

/// In-scatter per unit emission along `ray`, per channel, with `steps` shadow-map samples spaced by
/// `spacing`, each at fraction `start` of its step (0.5, the midpoint rule, or [`march_jitter`]); each
/// sample's visibility is shared by the channels.
/// WGSL twin: `march` in march.wgsl.
pub fn march(maps: &ShadowMaps, medium: &Medium, ray: &PrimaryRay, steps: u32, spacing: Spacing, start: f32) -> Vec3 {
    let Some((t_min, t_max)) = ray.interval else { return Vec3::ZERO };
    // A directional light's integrand has no peak: equal steps in t serve it.
    let angle = match spacing {
        Spacing::Equiangular => ray.light.closest_approach(),
        Spacing::Uniform => None,
    };
    // The march variable s: t itself, or the angle φ.
    let (s_min, s_max) = match angle {
        None => (t_min, t_max),
        Some((t_c, h)) => (((t_min - t_c) / h).atan(), ((t_max - t_c) / h).atan()),
    };
    let ds = (s_max - s_min) / steps as f32;
    let phase = MarchPhase::new(medium.g);
    let ray_phase = march_ray_phase(&ray.light, medium.g);
    let mut sum = Vec3::ZERO;
    for k in 0..steps {
        let s = s_min + (k as f32 + start) * ds;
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
        let (distance, weight) = march_sample(&ray.light, t, &phase, ray_phase);
        if distance <= front {
            let falloff = ray.band.map_or(1.0, |band| band.falloff(t));
            let w = weight * dt_ds * falloff;
            sum += medium.per_channel(|_, m| m.sigma_s * transmittance(m.sigma_t(), t + distance)) * w;
        }
    }
    sum * ds
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The jitter is a fraction of a step, spread evenly over `[0, 1)` in every block of pixels, and
    /// differs between neighbours.
    #[test]
    fn march_jitter_spreads_evenly_over_a_step() {
        let mut deciles = [0u32; 10];
        let mut neighbours_close = 0;
        for py in 0..64 {
            for px in 0..64 {
                let j = march_jitter(px, py);
                assert!((0.0..1.0).contains(&j), "({px}, {py}): {j}");
                deciles[(j * 10.0) as usize] += 1;
                neighbours_close += ((j - march_jitter(px + 1, py)).abs() < 0.05) as u32;
            }
        }
        // 4096 values: about 410 per decile.
        assert!(deciles.iter().all(|&n| (330..=490).contains(&n)), "{deciles:?}");
        assert!(neighbours_close < 4096 / 10, "{neighbours_close} neighbours within 0.05");
    }
}
