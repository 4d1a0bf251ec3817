//! A directional light's in-scatter (the sun's): irradiance `E` travelling along unit `ω`, confined to a
//! box. The light path to `x(t)` is measured from the box's near face, `s(t) = s_E + t (ω·d)`, and the
//! phase angle is constant along the ray, `μ = −ω·d`. The integrand is
//! `σ_s p(μ) E V e^{−σ_t (s_E + (1 + ω·d) t)}`, so a lit interval has the closed form
//! `σ_s p(μ) e^{−σ_t (s(t0) + t0)} (t1 − t0) χ(k (t1 − t0))` with `k = σ_t (1 + ω·d) ≥ 0` and
//! `χ(x) = (1 − e^{−x}) / x` ([`exp_ratio`]); [`DirectionalTail`] is its walk tail. It has no glow.

use crate::medium::{exp_ratio, gauss_legendre, phase_hg, transmittance, Channel};

/// `s_eye + t cos_travel`: the light path from the box's near face.
pub fn light_distance(s_eye: f32, cos_travel: f32, t: f32) -> f32 {
    s_eye + t * cos_travel
}

/// The phase, the same at every point of the ray.
pub fn directional_phase(cos_travel: f32, g: f32) -> f32 {
    phase_hg(-cos_travel, g)
}

/// `T(t) σ_s p(μ) T_L` per unit irradiance.
/// WGSL twin: `directional_density` in light_kind.wgsl.
pub fn directional_density(medium: &Channel, s_eye: f32, cos_travel: f32, t: f32) -> f32 {
    let s = s_eye + t * cos_travel;
    medium.sigma_s * phase_hg(-cos_travel, medium.g) * transmittance(medium.sigma_t(), t + s)
}

/// The in-scatter per unit irradiance over `[t0, t1]`: the closed form, anchored at `t0`.
pub fn directional_interval(medium: &Channel, s_eye: f32, cos_travel: f32, t0: f32, t1: f32) -> f32 {
    if !(t1 > t0) {
        return 0.0;
    }
    let sigma_t = medium.sigma_t();
    let k = sigma_t * (1.0 + cos_travel).max(0.0);
    let at_t0 = transmittance(sigma_t, s_eye + (1.0 + cos_travel) * t0);
    medium.sigma_s * phase_hg(-cos_travel, medium.g) * at_t0 * (t1 - t0) * exp_ratio(k * (t1 - t0))
}

/// [`directional_interval`] with the irradiance scaled by `weight(t)`: the integrand is an exponential
/// times the weight, so Gauss–Legendre in `t`, about one e-fold of extinction per piece.
pub fn directional_interval_weighted(
    medium: &Channel,
    s_eye: f32,
    cos_travel: f32,
    t0: f32,
    t1: f32,
    weight: impl Fn(f32) -> f32,
) -> f32 {
    if !(t1 > t0) {
        return 0.0;
    }
    let pieces = (2.0 * medium.sigma_t() * (t1 - t0)).ceil().clamp(1.0, 64.0) as u32;
    gauss_legendre(t0, t1, pieces, |t| directional_density(medium, s_eye, cos_travel, t) * weight(t))
}

/// The walk tail of a directional light's in-scatter along one ray, per unit irradiance (twin of WGSL
/// `ClosedTail`): `G(t) = −scale · (t − t_anchor) · χ(k (t − t_anchor))`, so that `G(t0) − G(t1)` is the
/// integral over `[t0, t1]`. The anchor is where the ray enters the box's half-space beyond its near face
/// (or its origin), so `scale = σ_s p(μ) e^{−σ_t (s + t)}` at the anchor has a non-positive exponent and
/// cannot overflow, and the tail's values stay of the order of the interval's length.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DirectionalTail {
    pub t_anchor: f32,
    pub scale: f32,
    /// `σ_t (1 + ω·d)`, the exponent's rate along the ray.
    pub k: f32,
}

/// The per-ray constants of [`directional_tail_value`].
/// WGSL twin: `directional_tail` in light_kind.wgsl.
pub fn directional_tail(medium: &Channel, s_eye: f32, cos_travel: f32) -> DirectionalTail {
    let sigma_t = medium.sigma_t();
    let t_anchor = if s_eye < 0.0 && cos_travel > 0.0 { -s_eye / cos_travel } else { 0.0 };
    let exponent = -sigma_t * (s_eye + (1.0 + cos_travel) * t_anchor);
    // Positive only for a ray that never enters the box (nothing is integrated); kept finite.
    let scale = medium.sigma_s * phase_hg(-cos_travel, medium.g) * exponent.min(80.0).exp();
    DirectionalTail { t_anchor, scale, k: sigma_t * (1.0 + cos_travel).max(0.0) }
}

/// `G(t)` of a [`DirectionalTail`]. Before the anchor the ray is outside the box's half-space and gathers
/// nothing: `G` is 0 there.
/// WGSL twin: `directional_tail_value` in light_kind.wgsl.
pub fn directional_tail_value(tail: &DirectionalTail, t: f32) -> f32 {
    let dt = (t - tail.t_anchor).max(0.0);
    -tail.scale * dt * exp_ratio(tail.k * dt)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::light::{inscatter_interval, inscatter_interval_weighted, RayLight};

    /// The directional closed form, its walk tail and the weighted rule against a brute-force sum in f64,
    /// across extinction rates from none to strong and rays from straight into the light to along it.
    #[test]
    fn directional_interval_and_tail_match_brute_force() {
        let media = [
            Channel { sigma_s: 0.05, sigma_a: 0.01, g: 0.3 },
            Channel { sigma_s: 0.3, sigma_a: 0.2, g: -0.6 },
            Channel { sigma_s: 1e-6, sigma_a: 0.0, g: 0.9 },
        ];
        let mut rng = crate::rng::SplitMix64::new(23);
        for case in 0..300 {
            let m = media[case % 3];
            let cos_travel = if case % 7 == 0 { -1.0 } else { rng.range(-1.0, 1.0) };
            // A ray that starts before the near face and runs nearly along it enters far away: not here.
            let s_eye = if cos_travel > 0.05 { rng.range(-10.0, 20.0) } else { rng.range(0.0, 20.0) };
            let ray = RayLight::Directional { s_eye, cos_travel };
            // Inside the box's half-space: s(t) >= 0.
            let enter = if s_eye < 0.0 { -s_eye / cos_travel } else { 0.0 };
            let t0 = enter + rng.range(0.0, 5.0);
            let t1 = t0 + rng.range(0.2, 40.0);
            let (g, st) = (m.g as f64, m.sigma_t() as f64);
            let n = 20000;
            let dt = (t1 - t0) as f64 / n as f64;
            let mu = -(cos_travel as f64);
            let denom = 1.0 + g * g - 2.0 * g * mu;
            let p = (1.0 - g * g) / (4.0 * std::f64::consts::PI * denom * denom.sqrt());
            let expect: f64 = (0..n)
                .map(|i| {
                    let t = t0 as f64 + (i as f64 + 0.5) * dt;
                    m.sigma_s as f64 * p * (-st * (t + s_eye as f64 + t * cos_travel as f64)).exp() * dt
                })
                .sum();
            let closed = inscatter_interval(&m, &ray, t0, t1) as f64;
            assert!((closed - expect).abs() <= 1e-4 * expect + 1e-12, "case {case}: {closed} vs {expect}");
            let tail = directional_tail(&m, s_eye, cos_travel);
            let walked = (directional_tail_value(&tail, t0) - directional_tail_value(&tail, t1)) as f64;
            // A difference of two tails: its error is bounded by theirs (f32 rounding of values up to
            // scale · min(t1 − t0, 1/k)), not by the interval's own size once extinction has dimmed it.
            let tails = tail.scale as f64 * ((t1 - t0) as f64).min(1.0 / tail.k as f64);
            assert!((walked - expect).abs() <= 2e-4 * expect + 1e-6 * tails, "case {case}: tail {walked} vs {expect}");
            let weighted = inscatter_interval_weighted(&m, &ray, t0, t1, |_| 1.0) as f64;
            assert!((weighted - expect).abs() <= 1e-4 * expect + 1e-12, "case {case}: weighted {weighted}");
        }
    }
}
