//! The in-scatter along a camera ray, per kind of light: what the methods integrate ([`crate::medium`]'s
//! module docs derive it). Each in-scatter model lives in its own module, with every function of it:
//!
//! - [`point`]: a point light (the spot light), whose ray passes it at `(t_c, h)`: the integral in the angle
//!   `φ` seen from the light (`t − t_c = h tan φ`), the tabulated tail ([`crate::airlight`]), the glow;
//! - [`directional`]: a directional light (the sun) along `ω`, whose phase angle is constant along the ray:
//!   closed forms.
//!
//! [`RayLight`] (a ray's relation to the light) and [`TailRay`] (a walk's per-ray tail constants) have one
//! case per model, and the functions below, which every method calls, pass each case to its model's
//! module: the matches on them are here and nowhere else. A light kind with an in-scatter of its own adds
//! its module, its cases and its arms here (the compiler lists them), its WGSL branches in
//! `gpu/light_kind.wgsl`, and nothing in the methods (docs/design.md, "Adding a light kind").

pub mod directional;
pub mod point;

use crate::medium::Channel;
use crate::traditional::MarchPhase;
pub use directional::DirectionalTail;
pub use point::PointTail;

/// A camera ray's relation to the light (twin of WGSL's `vec2` `(t_c, h)` or `(s_eye, cos_travel)`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RayLight {
    /// A point light: the closest-approach parameter `t_c` and distance `h` ([`point::ray_light`]).
    Point { t_c: f32, h: f32 },
    /// A directional light: the light path `s_eye` at the ray's origin (from the box's near face, negative
    /// before it) and `cos_travel = ω·d`, the cosine between the light's direction and the ray's.
    Directional { s_eye: f32, cos_travel: f32 },
}

impl RayLight {
    /// The light path to `x(t)`: the distance `|x(t) - L|`, or a directional light's `s_eye + t cos_travel`
    /// (what the shadow maps store).
    /// WGSL twin: `light_distance` in light_kind.wgsl.
    pub fn light_distance(&self, t: f32) -> f32 {
        match *self {
            RayLight::Point { t_c, h } => point::light_distance(t_c, h, t),
            RayLight::Directional { s_eye, cos_travel } => directional::light_distance(s_eye, cos_travel, t),
        }
    }

    /// Where the in-scatter peaks, if it does: a point light's closest approach `(t_c, h)`, around which a
    /// march steps in equal angles ([`crate::traditional::Spacing::Equiangular`]) and a range's sphere is
    /// clipped. A directional light's in-scatter has no peak.
    pub fn closest_approach(&self) -> Option<(f32, f32)> {
        match *self {
            RayLight::Point { t_c, h } => Some((t_c, h)),
            RayLight::Directional { .. } => None,
        }
    }
}

/// The in-scatter integrand per unit emission at ray parameter `t`, without visibility:
/// `T(t) σ_s p(μ) T_L / |x - L|²`, or `T(t) σ_s p(μ) T_L` for a directional light: what the interval
/// integrals integrate, and what the tests' brute-force sums sample.
/// WGSL twin: `inscatter_density` in light_kind.wgsl.
pub fn inscatter_density(medium: &Channel, ray: &RayLight, t: f32) -> f32 {
    match *ray {
        RayLight::Point { t_c, h } => point::point_density(medium, t_c, h, t),
        RayLight::Directional { s_eye, cos_travel } => directional::directional_density(medium, s_eye, cos_travel, t),
    }
}

/// The exact in-scatter integral per unit emission over a lit interval `[t0, t1]` of the ray.
pub fn inscatter_interval(medium: &Channel, ray: &RayLight, t0: f32, t1: f32) -> f32 {
    match *ray {
        RayLight::Point { t_c, h } => point::point_interval_weighted(medium, t_c, h, t0, t1, |_| 1.0),
        RayLight::Directional { s_eye, cos_travel } => {
            directional::directional_interval(medium, s_eye, cos_travel, t0, t1)
        }
    }
}

/// [`inscatter_interval`] with the emission scaled by `weight(t)` (a spot cone's falloff), which must be
/// smooth over the interval: each model's quadrature integrates the product.
/// WGSL twin: `inscatter_interval_weighted` in spot_cone.wgsl.
pub fn inscatter_interval_weighted(
    medium: &Channel,
    ray: &RayLight,
    t0: f32,
    t1: f32,
    weight: impl Fn(f32) -> f32,
) -> f32 {
    match *ray {
        RayLight::Point { t_c, h } => point::point_interval_weighted(medium, t_c, h, t0, t1, weight),
        RayLight::Directional { s_eye, cos_travel } => {
            directional::directional_interval_weighted(medium, s_eye, cos_travel, t0, t1, weight)
        }
    }
}

/// What [`inscatter_tail`] needs of one ray, computed once per ray (twin of WGSL `TailRay`): the table's
/// constants for a point light, or a directional light's closed form, which needs no table.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TailRay {
    Point(PointTail),
    Directional(DirectionalTail),
}

/// The per-ray constants of [`inscatter_tail`].
/// WGSL twin: `tail_ray` in airlight.wgsl.
pub fn tail_ray(medium: &Channel, ray: &RayLight) -> TailRay {
    match *ray {
        RayLight::Point { t_c, h } => TailRay::Point(point::point_tail(medium, t_c, h)),
        RayLight::Directional { s_eye, cos_travel } => {
            TailRay::Directional(directional::directional_tail(medium, s_eye, cos_travel))
        }
    }
}

/// `G(t)`: the unoccluded in-scatter per unit emission from ray distance `t` to infinity. A lit
/// interval `[t0, t1]` is `G(t0) − G(t1)`. `table` is the point light's ([`crate::airlight::AirlightTable`]).
/// WGSL twin: `inscatter_tail` in airlight.wgsl.
pub fn inscatter_tail(table: &[f32], ray: &TailRay, t: f32) -> f32 {
    match ray {
        TailRay::Point(tail) => point::point_tail_value(table, tail, t),
        TailRay::Directional(tail) => directional::directional_tail_value(tail, t),
    }
}

/// What epipolar sampling's samples interpolate is the in-scatter times this: `h`, the ray's distance from
/// a point light. Near the light a ray's in-scatter grows as `1/h`, the glow (the medium is lit right up to
/// the light: its near plane limits shadow casting only), and linear interpolation between samples would
/// overestimate that convex curve, while `L·h` is the integral over the lit angle (`dt/|x − L|² = dφ/h`)
/// and varies slowly. A directional light has no glow: its scale is 1.
/// WGSL twin: `glow_scale` in light_kind.wgsl.
pub fn glow_scale(ray: &RayLight) -> f32 {
    match *ray {
        RayLight::Point { h, .. } => h,
        RayLight::Directional { .. } => 1.0,
    }
}

/// The part of a march sample's weight that is the same at every sample of the ray, set once per ray: a
/// directional light's phase (its phase angle is constant), 0 where the sample computes its own.
/// WGSL twin: `march_ray_phase` in light_kind.wgsl.
pub fn march_ray_phase(ray: &RayLight, g: f32) -> f32 {
    match *ray {
        RayLight::Point { .. } => 0.0,
        RayLight::Directional { cos_travel, .. } => directional::directional_phase(cos_travel, g),
    }
}

/// One march sample at `t`: the light distance (for the shadow test) and the integrand's geometric weight,
/// `phase(μ) / |x − L|²` for a point light, or `ray_phase` ([`march_ray_phase`]) for a directional light.
/// The in-scatter density is `σ_s · exp(−σ_t (t + distance)) · weight` ([`inscatter_density`]).
/// WGSL twin: `march_sample` in light_kind.wgsl.
pub fn march_sample(light: &RayLight, t: f32, phase: &MarchPhase, ray_phase: f32) -> (f32, f32) {
    match *light {
        RayLight::Point { t_c, h } => point::point_march_sample(t_c, h, t, phase),
        RayLight::Directional { s_eye, cos_travel } => (directional::light_distance(s_eye, cos_travel, t), ray_phase),
    }
}
