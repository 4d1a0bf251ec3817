//! The traditional method (paper Section 4): each camera ray, clipped to the light frustum and to the
//! surface it hits, is marched with a fixed number of steps (midpoint rule), testing every sample against
//! the front-face shadow map.
//!
//! The paper's steps are equal in `t` ([`Spacing::Uniform`]). The radial method's fallbacks march with
//! equal steps in the angle seen from the light instead ([`Spacing::Equiangular`]), as they stand in for
//! an exact integral: the medium is lit right up to the light, and a ray passing at distance `h` from it
//! has a `1/|x − L|²` peak of width `h`, which equal steps in `t` miss or overweight once `h` is below a
//! step (a camera next to the light, or the glow of a light in view).

use glam::{Vec3, Vec4Swizzles};

use crate::geometry::PrimaryRay;
use crate::medium::{inscatter_density, Medium, RayLight};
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
        let Some((front, _)) = maps.sample(c.xy() / c.w) else { continue };
        if ray.light.light_distance(t) <= front {
            let falloff = ray.band.map_or(1.0, |band| band.falloff(t));
            sum += medium.per_channel(|_, m| inscatter_density(m, &ray.light, t)) * (dt_ds * falloff);
        }
    }
    sum * ds
}
