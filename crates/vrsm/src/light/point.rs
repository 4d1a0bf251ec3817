//! A point light's in-scatter (the spot light's): a camera ray `E + t d` passes the light `L` at
//! `t_c = dot(L − E, d)`, at distance `h`, and the substitution `t − t_c = h tan φ` makes the integrand
//! smooth in the angle `φ` seen from the light: `dt / |x − L|² = dφ / h`, `μ = −sin φ` (paper Section 3;
//! [`crate::medium`]'s module docs). The interval integral is Gauss–Legendre in `φ`, the walk's tail is
//! the tabulated airlight function ([`crate::airlight`]), and the in-scatter grows as `1/h` near the light
//! (the glow).

use glam::Vec3;

use super::RayLight;
use crate::airlight::{airlight_lookup, airlight_row, TableRow, AIRLIGHT_COLUMNS, AIRLIGHT_HALF};
use crate::medium::{gauss_legendre, phase_hg, transmittance, Channel, MIN_LIGHT_DISTANCE};
use crate::traditional::MarchPhase;

/// The closest approach of the ray `eye + t dir` (unit `dir`) to the light.
/// WGSL twin: `ray_light` in shared.wgsl.
pub fn ray_light(eye: Vec3, dir: Vec3, light: Vec3) -> RayLight {
    let to_light = light - eye;
    let t_c = to_light.dot(dir);
    let h = (to_light - t_c * dir).length().max(MIN_LIGHT_DISTANCE);
    RayLight::Point { t_c, h }
}

/// `|x(t) − L|`.
pub fn light_distance(t_c: f32, h: f32, t: f32) -> f32 {
    (h * h + (t - t_c) * (t - t_c)).sqrt()
}

/// `T(t) σ_s p(μ) T_L / |x − L|²` per unit intensity.
pub fn point_density(medium: &Channel, t_c: f32, h: f32, t: f32) -> f32 {
    let dist2 = h * h + (t - t_c) * (t - t_c);
    let dist = dist2.sqrt();
    // normalize(x - L) · (-d) = -(t - t_c) / |x - L|
    let mu = -(t - t_c) / dist;
    medium.sigma_s * phase_hg(mu, medium.g) * transmittance(medium.sigma_t(), t + dist) / dist2
}

/// The in-scatter per unit intensity over `[t0, t1]` with the intensity scaled by `weight(t)`:
/// Gauss–Legendre in `φ`, in pieces narrow enough for the phase lobe and for about one e-fold of
/// extinction each.
pub fn point_interval_weighted(
    medium: &Channel,
    t_c: f32,
    h: f32,
    t0: f32,
    t1: f32,
    weight: impl Fn(f32) -> f32,
) -> f32 {
    if !(t1 > t0) {
        return 0.0;
    }
    let sigma_t = medium.sigma_t();
    let phi0 = ((t0 - t_c) / h).atan();
    let phi1 = ((t1 - t_c) / h).atan();
    // Pieces: narrow enough for the phase lobe (width ~ 1 - |g|) and for about one e-fold of extinction each.
    let piece_width = 1.0 - 0.9 * medium.g.abs();
    let by_angle = ((phi1 - phi0) / piece_width).ceil();
    let by_extinction = (2.0 * sigma_t * (t1 - t0)).ceil();
    let pieces = by_angle.max(by_extinction).clamp(1.0, 64.0) as u32;
    let in_angle = gauss_legendre(phi0, phi1, pieces, |phi| {
        let t = t_c + h * phi.tan();
        phase_hg(-phi.sin(), medium.g) * transmittance(sigma_t, t + light_distance(t_c, h, t)) * weight(t)
    });
    medium.sigma_s * in_angle / h
}

/// A point light's [`super::TailRay`]: the airlight table's constants of one ray.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointTail {
    pub t_c: f32,
    pub h: f32,
    pub inv_h: f32,
    pub sigma_t: f32,
    /// `σ_s / h`.
    pub scale: f32,
    /// `u = σ_t h`.
    pub u: f32,
    /// The first half's row (of `u`) and `1 / (1 + u)`.
    pub row: TableRow,
    pub inv_1pu: f32,
    /// `√u`, for the second half's row.
    pub sqrt_u: f32,
}

/// The per-ray constants of [`point_tail_value`].
pub fn point_tail(medium: &Channel, t_c: f32, h: f32) -> PointTail {
    let sigma_t = medium.sigma_t();
    let u = (sigma_t * h).max(0.0);
    let sqrt_u = u.sqrt();
    PointTail {
        t_c,
        h,
        inv_h: 1.0 / h,
        sigma_t,
        scale: medium.sigma_s / h,
        u,
        row: airlight_row(sqrt_u),
        inv_1pu: 1.0 / (1.0 + u),
        sqrt_u,
    }
}

/// `G(t)` from the airlight table: `σ_s / h · K(u, φ(t)) · e^{−σ_t (t + |x(t) − L|)}` ([`crate::airlight`]).
pub fn point_tail_value(table: &[f32], ray: &PointTail, t: f32) -> f32 {
    let s = (t - ray.t_c) * ray.inv_h;
    let root = (1.0 + s * s).sqrt(); // |x − L| / h
    let half = AIRLIGHT_HALF as f32;
    let k = if s <= 0.0 {
        let x = s / (1.0 - s);
        airlight_lookup(table, (1.0 + x) * half, 0, AIRLIGHT_HALF, ray.row) * ray.inv_1pu
    } else {
        let e0 = s + root;
        let z = ray.u * e0;
        // One inverse square root gives the column (`1 − 1/√e0`) and the row's `√z = √u e0 / √e0`.
        let inv_sqrt_e0 = 1.0 / e0.sqrt();
        let xi = 1.0 - inv_sqrt_e0;
        let row = airlight_row(ray.sqrt_u * e0 * inv_sqrt_e0);
        airlight_lookup(table, half + xi * half, AIRLIGHT_HALF, AIRLIGHT_COLUMNS - 1, row) / (e0 * (1.0 + z))
    };
    ray.scale * k * (-ray.sigma_t * (t + ray.h * root)).exp()
}

/// A march sample of a point light: its light distance, phase angle and `1/|x − L|²` falloff share one
/// inverse square root, its phase one more ([`super::march_sample`]).
pub fn point_march_sample(t_c: f32, h: f32, t: f32, phase: &MarchPhase) -> (f32, f32) {
    let offset = t - t_c;
    let dist2 = h * h + offset * offset;
    let inv_dist = 1.0 / dist2.sqrt();
    // normalize(x − L) · (−d) = −(t − t_c) / |x − L|
    let mu = -offset * inv_dist;
    let x = 1.0 / (phase.a + phase.b * mu).sqrt();
    (dist2 * inv_dist, phase.scale * x * x * x * inv_dist * inv_dist)
}

#[cfg(test)]
mod tests {
    use std::f32::consts::PI;

    use super::*;
    use crate::light::{inscatter_density, inscatter_interval};

    fn brute_force(medium: &Channel, ray: &RayLight, t0: f32, t1: f32) -> f64 {
        let n = 400_000;
        let dt = (t1 as f64 - t0 as f64) / n as f64;
        let (sigma_s, sigma_t, g) = (medium.sigma_s as f64, medium.sigma_t() as f64, medium.g as f64);
        let RayLight::Point { t_c, h } = *ray else { panic!("a point light's ray") };
        let (h, t_c) = (h as f64, t_c as f64);
        (0..n)
            .map(|i| {
                let t = t0 as f64 + (i as f64 + 0.5) * dt;
                let d2 = h * h + (t - t_c) * (t - t_c);
                let d = d2.sqrt();
                let mu = -(t - t_c) / d;
                let denom = 1.0 + g * g - 2.0 * g * mu;
                let p = (1.0 - g * g) / (4.0 * std::f64::consts::PI * denom * denom.sqrt());
                sigma_s * p * (-sigma_t * (t + d)).exp() / d2 * dt
            })
            .sum()
    }

    #[test]
    fn unextinguished_isotropic_interval_has_closed_form() {
        let medium = Channel { sigma_s: 1e-5, sigma_a: 0.0, g: 0.0 };
        let ray = ray_light(Vec3::ZERO, Vec3::X, Vec3::new(3.0, 2.0, 0.0));
        let (t0, t1) = (0.5, 9.0);
        let RayLight::Point { t_c, h } = ray else { panic!("a point light's ray") };
        let phi = |t: f32| ((t - t_c) / h).atan();
        let closed = medium.sigma_s / (4.0 * PI) * (phi(t1) - phi(t0)) / h;
        let got = inscatter_interval(&medium, &ray, t0, t1);
        assert!((got - closed).abs() <= 1e-4 * closed, "{got} vs {closed}");
    }

    #[test]
    fn interval_integral_matches_brute_force() {
        let cases = [
            (Channel { sigma_s: 0.05, sigma_a: 0.01, g: 0.3 }, Vec3::new(3.0, 2.0, 0.0), 0.0, 20.0),
            (Channel { sigma_s: 0.2, sigma_a: 0.2, g: -0.5 }, Vec3::new(-1.0, 0.3, 0.2), 0.1, 5.0),
            (Channel { sigma_s: 0.02, sigma_a: 0.0, g: 0.9 }, Vec3::new(8.0, 0.5, 0.0), 0.0, 30.0),
            (Channel { sigma_s: 0.1, sigma_a: 0.5, g: 0.6 }, Vec3::new(4.0, 1.0, 0.0), 2.0, 60.0),
        ];
        for (medium, light, t0, t1) in cases {
            let ray = ray_light(Vec3::ZERO, Vec3::X, light);
            let got = inscatter_interval(&medium, &ray, t0, t1) as f64;
            let expect = brute_force(&medium, &ray, t0, t1);
            assert!((got - expect).abs() <= 2e-4 * expect, "{medium:?}: {got} vs {expect}");
            // The density agrees with the brute-force integrand at a point.
            let t = 0.5 * (t0 + t1);
            let dens = inscatter_density(&medium, &ray, t) as f64;
            let one = brute_force(&medium, &ray, t - 1e-3, t + 1e-3) / 2e-3;
            assert!((dens - one).abs() <= 1e-3 * one, "density {dens} vs {one}");
        }
    }

    #[test]
    fn empty_or_reversed_interval_is_zero() {
        let medium = Channel { sigma_s: 0.1, sigma_a: 0.0, g: 0.0 };
        let ray = ray_light(Vec3::ZERO, Vec3::X, Vec3::Y);
        assert_eq!(inscatter_interval(&medium, &ray, 2.0, 2.0), 0.0);
        assert_eq!(inscatter_interval(&medium, &ray, 3.0, 2.0), 0.0);
    }
}
