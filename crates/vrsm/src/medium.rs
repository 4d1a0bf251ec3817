//! The physical model shared by every method: Henyey–Greenstein phase function, transmittance, and the
//! single-scattering in-scatter integral over a lit interval of a camera ray.
//!
//! For a camera ray `x(t) = E + t d` the in-scattered radiance is
//!
//! ```text
//!     L_in = ∫ T(t) σ_s p(μ(t)) I V(x(t)) T_L(x(t)) / |x(t) - L|² dt
//! ```
//!
//! with `T(t) = exp(-σ_t t)`, `T_L(x) = exp(-σ_t |x - L|)` and `μ = dot(normalize(x - L), -d)`. Over an interval
//! where `V = 1` we substitute `t - t_c = h tan φ` (`t_c = dot(L - E, d)`, `h` the distance of the light from
//! the ray's line): then `dt / |x - L|² = dφ / h`, `μ = -sin φ`, and the remaining integrand is smooth in φ, so
//! a few Gauss–Legendre points per piece integrate it to near machine precision. With no extinction and an
//! isotropic phase function the integral is exactly `σ_s I (φ1 - φ0) / (4π h)`. The reference integrates it so
//! ([`crate::light::inscatter_interval`]); the radial method looks it up in a table ([`crate::airlight`]). A
//! coloured medium is three such integrals, one per channel ([`Medium::per_channel`]).
//!
//! For a **directional light** of irradiance `E` travelling along unit `ω`, the light path to `x(t)` is
//! measured from the box's near face, `s(t) = s_E + t (ω·d)`, and the phase angle is constant,
//! `μ = −ω·d`. The integrand is `σ_s p(μ) E V e^{−σ_t (s_E + (1 + ω·d) t)}`, so a lit interval has the
//! closed form `σ_s p(μ) e^{−σ_t (s(t0) + t0)} (t1 − t0) χ(k (t1 − t0))` with `k = σ_t (1 + ω·d) ≥ 0` and
//! `χ(x) = (1 − e^{−x}) / x` ([`exp_ratio`]).
//!
//! This module holds what every light shares: the medium, the phase function, transmittance and the
//! quadrature. What depends on the light (a ray's relation to it, the density, the interval integral, the
//! walk's tail) is in [`crate::light`], one module per kind of in-scatter.

use std::f32::consts::PI;

use glam::Vec3;

/// A homogeneous participating medium, per RGB channel. Each channel is integrated on its own ([`Channel`]);
/// a grey medium (all channels equal) is integrated once.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Medium {
    /// Scattering coefficient σ_s per channel (1/unit length).
    pub sigma_s: Vec3,
    /// Absorption coefficient σ_a per channel (1/unit length).
    pub sigma_a: Vec3,
    /// Henyey–Greenstein asymmetry g in (-1, 1), shared by the channels.
    pub g: f32,
}

impl Medium {
    /// The same coefficients in every channel.
    pub fn grey(sigma_s: f32, sigma_a: f32, g: f32) -> Self {
        Self { sigma_s: Vec3::splat(sigma_s), sigma_a: Vec3::splat(sigma_a), g }
    }

    /// Extinction σ_t = σ_s + σ_a per channel.
    pub fn sigma_t(&self) -> Vec3 {
        self.sigma_s + self.sigma_a
    }

    /// Whether every channel has the same coefficients.
    pub fn is_grey(&self) -> bool {
        let (s, a) = (self.sigma_s, self.sigma_a);
        s.x == s.y && s.y == s.z && a.x == a.y && a.y == a.z
    }

    /// Channel `c` (0 red, 1 green, 2 blue).
    /// WGSL twin: `frame_channel` in shared.wgsl.
    pub fn channel(&self, c: usize) -> Channel {
        Channel { sigma_s: self.sigma_s[c], sigma_a: self.sigma_a[c], g: self.g }
    }

    /// `f(c, channel c)` for each channel; for a grey medium once, in every channel.
    pub fn per_channel(&self, mut f: impl FnMut(usize, &Channel) -> f32) -> Vec3 {
        if self.is_grey() {
            Vec3::splat(f(0, &self.channel(0)))
        } else {
            Vec3::new(f(0, &self.channel(0)), f(1, &self.channel(1)), f(2, &self.channel(2)))
        }
    }

    /// Transmittance `exp(-σ_t s)` per channel over a distance `s`.
    /// WGSL twin: `frame_transmittance` in shared.wgsl.
    pub fn transmittance(&self, distance: f32) -> Vec3 {
        (-self.sigma_t() * distance).exp()
    }
}

/// One channel of a [`Medium`]: what the scalar integrals below take.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Channel {
    pub sigma_s: f32,
    pub sigma_a: f32,
    pub g: f32,
}

impl Channel {
    /// Extinction σ_t = σ_s + σ_a.
    pub fn sigma_t(&self) -> f32 {
        self.sigma_s + self.sigma_a
    }
}

/// Henyey–Greenstein phase function, normalised over the sphere: `(1 - g²) / (4π (1 + g² - 2gμ)^{3/2})`.
/// WGSL twin: `phase_hg` in shared.wgsl.
pub fn phase_hg(cos_theta: f32, g: f32) -> f32 {
    let denom = 1.0 + g * g - 2.0 * g * cos_theta;
    (1.0 - g * g) / (4.0 * PI * denom * denom.sqrt())
}

/// Transmittance `exp(-σ_t s)` over a distance `s`.
/// WGSL twin: `transmittance` in shared.wgsl.
pub fn transmittance(sigma_t: f32, distance: f32) -> f32 {
    (-sigma_t * distance).exp()
}

/// Below this distance of the light from a ray's line the 1/d² singularity is cut off (a ray through a
/// point light would see infinite radiance).
pub const MIN_LIGHT_DISTANCE: f32 = 1e-4;

/// `χ(x) = (1 − e^{−x}) / x`, with `χ(0) = 1`: a Taylor series below 0.1, where the quotient cancels.
/// WGSL twin: `exp_ratio` in shared.wgsl.
pub fn exp_ratio(x: f32) -> f32 {
    if x.abs() < 0.1 {
        // Σ (−x)ⁿ / (n + 1)!, to n = 6 (the next term is below 3e-12).
        let y = -x;
        1.0 + y / 2.0 * (1.0 + y / 3.0 * (1.0 + y / 4.0 * (1.0 + y / 5.0 * (1.0 + y / 6.0 * (1.0 + y / 7.0)))))
    } else {
        (1.0 - (-x).exp()) / x
    }
}

const GAUSS_LEGENDRE_4: [(f32, f32); 4] = [
    (-0.861_136_3, 0.347_854_85),
    (-0.339_981_04, 0.652_145_15),
    (0.339_981_04, 0.652_145_15),
    (0.861_136_3, 0.347_854_85),
];

/// `∫_a^b f` by 4-point Gauss–Legendre on `pieces` equal pieces.
pub(crate) fn gauss_legendre(a: f32, b: f32, pieces: u32, f: impl Fn(f32) -> f32) -> f32 {
    let step = (b - a) / pieces as f32;
    let mut sum = 0.0f32;
    for piece in 0..pieces {
        let mid = a + (piece as f32 + 0.5) * step;
        for (x, w) in GAUSS_LEGENDRE_4 {
            sum += w * f(mid + 0.5 * step * x);
        }
    }
    sum * 0.5 * step
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hg_phase_integrates_to_one() {
        for g in [-0.9f32, -0.3, 0.0, 0.5, 0.9] {
            let n = 200_000;
            let sum: f64 = (0..n)
                .map(|i| {
                    let mu = -1.0 + (i as f64 + 0.5) * 2.0 / n as f64;
                    phase_hg(mu as f32, g) as f64 * 2.0 / n as f64
                })
                .sum();
            // ∫ p dΩ = 2π ∫ p dμ
            let total = sum * std::f64::consts::TAU;
            assert!((total - 1.0).abs() < 2e-3, "g={g}: ∫p dΩ = {total}");
        }
        assert!((phase_hg(0.3, 0.0) - 1.0 / (4.0 * PI)).abs() < 1e-7);
    }

    #[test]
    fn transmittance_is_exponential() {
        assert_eq!(transmittance(0.3, 0.0), 1.0);
        let a = transmittance(0.2, 1.5) * transmittance(0.2, 2.5);
        assert!((a - transmittance(0.2, 4.0)).abs() < 1e-6);
        assert!((transmittance(1.0, 1.0) - (-1.0f32).exp()).abs() < 1e-7);
    }

    #[test]
    fn exp_ratio_is_continuous_and_exact_at_zero() {
        assert_eq!(exp_ratio(0.0), 1.0);
        assert!((exp_ratio(0.0999999) - exp_ratio(0.1)).abs() < 1e-6);
        assert!((exp_ratio(-0.0999999) - exp_ratio(-0.1)).abs() < 1e-6);
    }
}
