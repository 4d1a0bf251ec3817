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
//! ([`inscatter_interval`]); the radial method looks it up in a table ([`crate::airlight`]). A coloured
//! medium is three such integrals, one per channel ([`Medium::per_channel`]).
//!
//! For a **directional light** of irradiance `E` travelling along unit `ω`, the light path to `x(t)` is
//! measured from the box's near face, `s(t) = s_E + t (ω·d)`, and the phase angle is constant,
//! `μ = −ω·d`. The integrand is `σ_s p(μ) E V e^{−σ_t (s_E + (1 + ω·d) t)}`, so a lit interval has the
//! closed form `σ_s p(μ) e^{−σ_t (s(t0) + t0)} (t1 − t0) χ(k (t1 − t0))` with `k = σ_t (1 + ω·d) ≥ 0` and
//! `χ(x) = (1 − e^{−x}) / x` ([`exp_ratio`]); [`DirectionalTail`] is its walk tail.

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

/// A camera ray's relation to the light (twin of WGSL's `vec2` `(t_c, h)` or `(s_eye, cos_travel)`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RayLight {
    /// A point light: the closest-approach parameter `t_c` and distance `h`.
    Point { t_c: f32, h: f32 },
    /// A directional light: the light path `s_eye` at the ray's origin (from the box's near face, negative
    /// before it) and `cos_travel = ω·d`, the cosine between the light's direction and the ray's.
    Directional { s_eye: f32, cos_travel: f32 },
}

/// Below this distance of the light from a ray's line the 1/d² singularity is cut off (a ray through a
/// point light would see infinite radiance).
pub const MIN_LIGHT_DISTANCE: f32 = 1e-4;

/// The closest approach of the ray `eye + t dir` (unit `dir`) to the light.
/// WGSL twin: `ray_light` in shared.wgsl.
pub fn ray_light(eye: Vec3, dir: Vec3, light: Vec3) -> RayLight {
    let to_light = light - eye;
    let t_c = to_light.dot(dir);
    let h = (to_light - t_c * dir).length().max(MIN_LIGHT_DISTANCE);
    RayLight::Point { t_c, h }
}

impl RayLight {
    /// The light path to `x(t)`: the distance `|x(t) - L|`, or a directional light's `s_eye + t cos_travel`
    /// (what the shadow maps store).
    /// WGSL twin: `light_distance` in light_kind.wgsl.
    pub fn light_distance(&self, t: f32) -> f32 {
        match *self {
            RayLight::Point { t_c, h } => (h * h + (t - t_c) * (t - t_c)).sqrt(),
            RayLight::Directional { s_eye, cos_travel } => s_eye + t * cos_travel,
        }
    }
}

/// The in-scatter integrand per unit intensity at ray parameter `t`, without visibility:
/// `T(t) σ_s p(μ) T_L / |x - L|²`, or `T(t) σ_s p(μ) T_L` for a directional light. The traditional march
/// samples this.
/// WGSL twin: `inscatter_density` in shared.wgsl.
pub fn inscatter_density(medium: &Channel, ray: &RayLight, t: f32) -> f32 {
    match *ray {
        RayLight::Point { t_c, h } => {
            let dist2 = h * h + (t - t_c) * (t - t_c);
            let dist = dist2.sqrt();
            // normalize(x - L) · (-d) = -(t - t_c) / |x - L|
            let mu = -(t - t_c) / dist;
            medium.sigma_s * phase_hg(mu, medium.g) * transmittance(medium.sigma_t(), t + dist) / dist2
        }
        RayLight::Directional { s_eye, cos_travel } => directional_density(medium, s_eye, cos_travel, t),
    }
}

/// [`inscatter_density`] of a directional light.
/// WGSL twin: `directional_density` in shared.wgsl.
pub fn directional_density(medium: &Channel, s_eye: f32, cos_travel: f32, t: f32) -> f32 {
    let s = s_eye + t * cos_travel;
    medium.sigma_s * phase_hg(-cos_travel, medium.g) * transmittance(medium.sigma_t(), t + s)
}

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

/// The walk tail of a directional light's in-scatter along one ray, per unit irradiance (twin of the
/// directional half of WGSL `TailRay`): `G(t) = −scale · (t − t_anchor) · χ(k (t − t_anchor))`, so that
/// `G(t0) − G(t1)` is the integral over `[t0, t1]`. The anchor is where the ray enters the box's
/// half-space beyond its near face (or its origin), so `scale = σ_s p(μ) e^{−σ_t (s + t)}` at the anchor
/// has a non-positive exponent and cannot overflow, and the tail's values stay of the order of the
/// interval's length.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DirectionalTail {
    pub t_anchor: f32,
    pub scale: f32,
    /// `σ_t (1 + ω·d)`, the exponent's rate along the ray.
    pub k: f32,
}

/// The per-ray constants of [`directional_tail_value`].
/// WGSL twin: `directional_tail` in airlight.wgsl.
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
/// WGSL twin: `directional_tail_value` in airlight.wgsl.
pub fn directional_tail_value(tail: &DirectionalTail, t: f32) -> f32 {
    let dt = (t - tail.t_anchor).max(0.0);
    -tail.scale * dt * exp_ratio(tail.k * dt)
}

const GAUSS_LEGENDRE_4: [(f32, f32); 4] = [
    (-0.861_136_3, 0.347_854_85),
    (-0.339_981_04, 0.652_145_15),
    (0.339_981_04, 0.652_145_15),
    (0.861_136_3, 0.347_854_85),
];

/// The exact in-scatter integral per unit intensity over a lit interval `[t0, t1]` of the ray
/// (Gauss–Legendre in the angle φ; see the module docs).
pub fn inscatter_interval(medium: &Channel, ray: &RayLight, t0: f32, t1: f32) -> f32 {
    match *ray {
        RayLight::Point { .. } => inscatter_interval_weighted(medium, ray, t0, t1, |_| 1.0),
        RayLight::Directional { s_eye, cos_travel } => {
            if !(t1 > t0) {
                return 0.0;
            }
            // The closed form (module docs), anchored at t0.
            let sigma_t = medium.sigma_t();
            let k = sigma_t * (1.0 + cos_travel).max(0.0);
            let at_t0 = transmittance(sigma_t, s_eye + (1.0 + cos_travel) * t0);
            medium.sigma_s * phase_hg(-cos_travel, medium.g) * at_t0 * (t1 - t0) * exp_ratio(k * (t1 - t0))
        }
    }
}

/// [`inscatter_interval`] with the intensity scaled by `weight(t)` (a spot cone's falloff), which must be
/// smooth over the interval: the same Gauss–Legendre rule in φ integrates the product.
/// WGSL twin: `inscatter_interval_weighted` in spot_cone.wgsl.
pub fn inscatter_interval_weighted(
    medium: &Channel,
    ray: &RayLight,
    t0: f32,
    t1: f32,
    weight: impl Fn(f32) -> f32,
) -> f32 {
    if !(t1 > t0) {
        return 0.0;
    }
    let sigma_t = medium.sigma_t();
    let (t_c, h) = match *ray {
        RayLight::Point { t_c, h } => (t_c, h),
        RayLight::Directional { .. } => {
            // The integrand is an exponential times the weight: in t, about one e-fold of extinction per piece.
            let pieces = (2.0 * sigma_t * (t1 - t0)).ceil().clamp(1.0, 64.0) as u32;
            return gauss_legendre(t0, t1, pieces, |t| inscatter_density(medium, ray, t) * weight(t));
        }
    };
    let phi0 = ((t0 - t_c) / h).atan();
    let phi1 = ((t1 - t_c) / h).atan();
    // Pieces: narrow enough for the phase lobe (width ~ 1 - |g|) and for about one e-fold of extinction each.
    let piece_width = 1.0 - 0.9 * medium.g.abs();
    let by_angle = ((phi1 - phi0) / piece_width).ceil();
    let by_extinction = (2.0 * sigma_t * (t1 - t0)).ceil();
    let pieces = by_angle.max(by_extinction).clamp(1.0, 64.0) as u32;
    let in_angle = gauss_legendre(phi0, phi1, pieces, |phi| {
        let t = t_c + h * phi.tan();
        phase_hg(-phi.sin(), medium.g) * transmittance(sigma_t, t + ray.light_distance(t)) * weight(t)
    });
    medium.sigma_s * in_angle / h
}

/// `∫_a^b f` by 4-point Gauss–Legendre on `pieces` equal pieces.
fn gauss_legendre(a: f32, b: f32, pieces: u32, f: impl Fn(f32) -> f32) -> f32 {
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
        // χ is continuous across the series' threshold and exact at 0.
        assert_eq!(exp_ratio(0.0), 1.0);
        assert!((exp_ratio(0.0999999) - exp_ratio(0.1)).abs() < 1e-6);
        assert!((exp_ratio(-0.0999999) - exp_ratio(-0.1)).abs() < 1e-6);
    }

    #[test]
    fn empty_or_reversed_interval_is_zero() {
        let medium = Channel { sigma_s: 0.1, sigma_a: 0.0, g: 0.0 };
        let ray = ray_light(Vec3::ZERO, Vec3::X, Vec3::Y);
        assert_eq!(inscatter_interval(&medium, &ray, 2.0, 2.0), 0.0);
        assert_eq!(inscatter_interval(&medium, &ray, 3.0, 2.0), 0.0);
    }
}
