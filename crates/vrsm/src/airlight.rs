//! The exact interval integral as a table lookup: the radial method's in-scatter over a lit interval is
//! the difference of two values of one tabulated function (Sun et al. 2005's airlight function with the
//! Henyey–Greenstein phase folded in). The `reference` method keeps its own quadrature
//! ([`crate::light::inscatter_interval`]) and so stays an independent check.
//!
//! With `t − t_c = h tan φ` (see [`crate::medium`]), `|x − L| = h / cos φ`, `μ = −sin φ` and
//! `t + |x − L| = t_c + h E(φ)` where `E(φ) = (1 + sin φ) / cos φ`, the in-scatter over `[t0, t1]` is
//!
//! ```text
//!     σ_s / h · e^{−σ_t t_c} · ∫_{φ0}^{φ1} p_g(−sin ψ) e^{−u E(ψ)} dψ,        u = σ_t h.
//! ```
//!
//! `e^{−σ_t t_c}` overflows when the light is far behind the camera (`t_c ≪ 0`) while the integral
//! underflows, so vrsm factors the terms differently. It writes the integral as a difference of tails,
//! `T(φ) = ∫_φ^{π/2} p e^{−u E(ψ)} dψ`, and tabulates the scaled tail
//!
//! ```text
//!     K(u, φ) = e^{u E(φ)} T(φ) = ∫_φ^{π/2} p_g(−sin ψ) e^{−u (E(ψ) − E(φ))} dψ,
//! ```
//!
//! which lies between 0 and `∫ p dψ` because `E` increases. The tail of the in-scatter from ray distance
//! `t` onwards is then
//!
//! ```text
//!     G(t) = σ_s / h · K(u, φ(t)) · e^{−σ_t (t + |x(t) − L|)},
//! ```
//!
//! whose exponent is never negative (`t + |x − L| ≥ |E − L|`), so nothing overflows. A lit interval is
//! `G(t0) − G(t1)`. The table depends on `g` only, and is indexed without trigonometry.
//!
//! **Two halves.** In terms of `E0 = E(φ) = s + √(1 + s²)` (with `s = (t − t_c)/h = tan φ`), `K` is a
//! Laplace transform, `K(u, E0) = ∫_0^∞ f(E0 + v) e^{−u v} dv` with `f(E) = 2 p_g(−sin ψ) / (1 + E²)`.
//!
//! - Before the closest approach (`s ≤ 0`, `E0 ≤ 1`), `K` is smooth in `x = s / (1 − s) ∈ [−1, 0]` and
//!   `w = √u / (1 + √u)`. The square root resolves the `u log u` behaviour near `u = 0`. The half stores
//!   `(1 + u) K`, which stays bounded as `u → ∞`.
//! - Beyond it (`s > 0`), `K ≈ (2 p_g(1) / E0) J(u E0)` once `E0` is large, where
//!   `J(z) = ∫_0^∞ e^{−z y} / (1 + y)² dy`. `K` changes regime where `u E0 ≈ 1`, which for a ray passing
//!   close to the light (small `u`) lies arbitrarily far out. This half is therefore indexed by
//!   `ξ = 1 − 1/√E0 ∈ [0, 1]` and by `z = u E0` (as `√z / (1 + √z)`), and it stores `K E0 (1 + z)`, which
//!   tends to `2 p_g(1)` as `E0 → ∞`.
//!
//! At `s = 0` both halves index and store the same thing (`E0 = 1`, `z = u`), so they form one table of
//! `AIRLIGHT_COLUMNS` columns. Lookups are bilinear within a half. `tests` measures the interval error
//! against an independent quadrature over the range of `u` and φ that scenes produce.

use std::sync::{Arc, Mutex};

use rayon::prelude::*;

/// Columns per half: `x` over `[−1, 0]` before the closest approach, `ξ` over `[0, 1]` beyond it.
pub const AIRLIGHT_HALF: usize = 512;
/// Columns of the table (the two halves share the column at `s = 0`).
pub const AIRLIGHT_COLUMNS: usize = 2 * AIRLIGHT_HALF + 1;
/// Rows: `w = √u / (1 + √u)` (first half) or `√z / (1 + √z)` (second half) over `[0, 1]`.
pub const AIRLIGHT_ROWS: usize = 513;

/// The scaled tails for one phase asymmetry `g`: `AIRLIGHT_ROWS` rows of `AIRLIGHT_COLUMNS` values.
#[derive(Clone, Debug, PartialEq)]
pub struct AirlightTable {
    pub g: f32,
    pub values: Vec<f32>,
}

fn phase_hg64(cos_theta: f64, g: f64) -> f64 {
    let denom = 1.0 + g * g - 2.0 * g * cos_theta;
    (1.0 - g * g) / (4.0 * std::f64::consts::PI * denom * denom.sqrt())
}

/// `E0 = E(φ)` at column `c`.
fn column_e0(c: usize) -> f64 {
    if c <= AIRLIGHT_HALF {
        let x = -1.0 + c as f64 / AIRLIGHT_HALF as f64;
        if x <= -1.0 {
            return 0.0;
        }
        let s = x / (1.0 + x); // x = s / (1 − s) for s ≤ 0
        s + (1.0 + s * s).sqrt()
    } else {
        let xi = (c - AIRLIGHT_HALF) as f64 / AIRLIGHT_HALF as f64;
        if xi >= 1.0 {
            f64::INFINITY
        } else {
            1.0 / ((1.0 - xi) * (1.0 - xi))
        }
    }
}

/// The row variable (`u` or `z`) at row `j` (`∞` for the last).
fn row_value(j: usize) -> f64 {
    let w = j as f64 / (AIRLIGHT_ROWS - 1) as f64;
    if w >= 1.0 {
        f64::INFINITY
    } else {
        (w / (1.0 - w)).powi(2)
    }
}

/// `f(E) = 2 p_g(−sin ψ) / (1 + E²)`, with `sin ψ = (E² − 1) / (E² + 1)`.
fn laplace_f(e: f64, g: f64) -> f64 {
    let e2 = e * e;
    if e2.is_infinite() {
        return 0.0;
    }
    2.0 * phase_hg64(-(e2 - 1.0) / (e2 + 1.0), g) / (1.0 + e2)
}

/// Gauss–Legendre nodes and weights on [−1, 1], 8 points.
const GL8: [(f64, f64); 8] = [
    (-0.960_289_856_497_536_3, 0.101_228_536_290_376_26),
    (-0.796_666_477_413_626_7, 0.222_381_034_453_374_47),
    (-0.525_532_409_916_329, 0.313_706_645_877_887_3),
    (-0.183_434_642_495_649_8, 0.362_683_783_378_362),
    (0.183_434_642_495_649_8, 0.362_683_783_378_362),
    (0.525_532_409_916_329, 0.313_706_645_877_887_3),
    (0.796_666_477_413_626_7, 0.222_381_034_453_374_47),
    (0.960_289_856_497_536_3, 0.101_228_536_290_376_26),
];

impl AirlightTable {
    /// Tabulates the scaled tails for asymmetry `g`, in f64. The second half takes each value by
    /// quadrature of the Laplace form over `v = E0 c r / (1 − r)`, `c = 1 / (1 + z)`, which follows both
    /// the `1/E²` decay and the extinction; the first half runs the tail recurrence from `s = 0` towards
    /// `s = −∞` (each column adds the integral over its span and carries the next column's value over with
    /// a factor `e^{−u ΔE} ≤ 1`, so the recurrence is stable).
    pub fn build(g: f32) -> Self {
        let g64 = g as f64;
        let e0: Vec<f64> = (0..AIRLIGHT_COLUMNS).map(column_e0).collect();
        let mut values = vec![0.0f32; AIRLIGHT_COLUMNS * AIRLIGHT_ROWS];
        let back = 2.0 * phase_hg64(1.0, g64); // lim f(E) E² as E → ∞
        values.par_chunks_mut(AIRLIGHT_COLUMNS).enumerate().for_each(|(j, row)| {
            let rv = row_value(j);
            // Second half: K E0 (1 + z) with z = rv.
            for c in AIRLIGHT_HALF..AIRLIGHT_COLUMNS {
                let e = e0[c];
                row[c] = if e.is_infinite() {
                    back
                } else if rv.is_infinite() {
                    laplace_f(e, g64) * e * e
                } else {
                    let z = rv;
                    let u = z / e;
                    // K = ∫_0^∞ f(E0 + v) e^{−u v} dv on geometric pieces of v (the integrand falls off on
                    // the scale E0, the extinction on the scale 1/u), then the rest in closed form
                    // (f ≈ 2 p(1) / E², J(z) ≈ 1 / (1 + z)).
                    let mut k = 0.0;
                    let (mut v0, mut v1) = (0.0, e / 16.0);
                    let v_end = (40.0 / u.max(1e-300)).min(1e7 * e.max(1.0));
                    while v0 < v_end {
                        let (mid, half) = (0.5 * (v0 + v1), 0.5 * (v1 - v0));
                        k += GL8
                            .iter()
                            .map(|&(x, w)| {
                                let v = mid + half * x;
                                w * laplace_f(e + v, g64) * (-u * v).exp()
                            })
                            .sum::<f64>()
                            * half;
                        v0 = v1;
                        v1 *= 2.0;
                    }
                    let rest = e + v0;
                    k += back / rest * (-u * v0).exp() / (1.0 + u * rest);
                    k * e * (1.0 + z)
                } as f32;
            }
            // First half: (1 + u) K with u = rv, from K(u, E0 = 1) inwards.
            let u = rv;
            if u.is_infinite() {
                for c in 0..AIRLIGHT_HALF {
                    row[c] = laplace_f(e0[c], g64) as f32;
                }
                return;
            }
            let mut k = row[AIRLIGHT_HALF] as f64 / (1.0 + u);
            for c in (0..AIRLIGHT_HALF).rev() {
                let (a, b) = (e0[c], e0[c + 1]);
                let (mid, half) = (0.5 * (a + b), 0.5 * (b - a));
                let span: f64 = GL8
                    .iter()
                    .map(|&(x, w)| w * laplace_f(mid + half * x, g64) * (-u * (half * (1.0 + x))).exp())
                    .sum::<f64>()
                    * half;
                k = span + (-u * (b - a)).exp() * k;
                row[c] = ((1.0 + u) * k) as f32;
            }
        });
        Self { g, values }
    }

    /// The table for `g`, built once and shared while `g` stays the same (the last one is kept).
    pub fn shared(g: f32) -> Arc<AirlightTable> {
        static LAST: Mutex<Option<Arc<AirlightTable>>> = Mutex::new(None);
        let mut last = LAST.lock().unwrap_or_else(|p| p.into_inner());
        match last.as_ref() {
            Some(t) if t.g.to_bits() == g.to_bits() => t.clone(),
            _ => {
                let t = Arc::new(Self::build(g));
                *last = Some(t.clone());
                t
            }
        }
    }

    /// The table as the GPU stores it (row-major f32).
    pub fn bytes(&self) -> &[u8] {
        bytemuck::cast_slice(&self.values)
    }
}

/// A row position of the table: the row below and the fraction towards the next.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TableRow {
    pub row: u32,
    pub frac: f32,
}

/// The row of row variable `rv` (`u` or `z`) from its square root `sr >= 0`, at `sr / (1 + sr)` (the
/// callers have the root: `√u` per ray, and `√z = √u e0 / √e0` from the column's inverse square root).
/// WGSL twin: `airlight_row` in airlight.wgsl.
pub fn airlight_row(sr: f32) -> TableRow {
    let last = (AIRLIGHT_ROWS - 1) as f32;
    let fr = (sr / (1.0 + sr) * last).clamp(0.0, last);
    let row = (fr as u32).min(AIRLIGHT_ROWS as u32 - 2);
    TableRow { row, frac: fr - row as f32 }
}

/// One bilinear lookup at fractional column `fc`, kept within columns `lo..=hi`.
/// WGSL twin: `airlight_lookup` in airlight.wgsl.
pub(crate) fn airlight_lookup(table: &[f32], fc: f32, lo: usize, hi: usize, r: TableRow) -> f32 {
    let fc = fc.clamp(lo as f32, hi as f32);
    let i = (fc as usize).clamp(lo, hi - 1);
    let ac = fc - i as f32;
    let r0 = r.row as usize * AIRLIGHT_COLUMNS + i;
    let r1 = r0 + AIRLIGHT_COLUMNS;
    let a = table[r0] + ac * (table[r0 + 1] - table[r0]);
    let b = table[r1] + ac * (table[r1 + 1] - table[r1]);
    a + r.frac * (b - a)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::light::point::ray_light;
    use crate::light::{inscatter_tail, tail_ray, RayLight};
    use crate::medium::Channel;

    /// The interval integral in f64 by composite Gauss–Legendre in φ (1024 pieces), `t1 = ∞` allowed.
    fn exact64(medium: &Channel, ray: &RayLight, t0: f32, t1: f32) -> f64 {
        let RayLight::Point { t_c, h } = *ray else { panic!("a point light's ray") };
        let (t_c, h) = (t_c as f64, h as f64);
        let sigma_t = medium.sigma_t() as f64;
        let phi = |t: f32| if t.is_infinite() { std::f64::consts::FRAC_PI_2 } else { ((t as f64 - t_c) / h).atan() };
        let (p0, p1) = (phi(t0), phi(t1));
        let pieces = 1024;
        let step = (p1 - p0) / pieces as f64;
        let mut sum = 0.0;
        for k in 0..pieces {
            let mid = p0 + (k as f64 + 0.5) * step;
            for &(x, w) in &GL8 {
                let psi = mid + 0.5 * step * x;
                let e = (std::f64::consts::FRAC_PI_4 + 0.5 * psi).tan();
                sum += w * phase_hg64(-psi.sin(), medium.g as f64) * (-sigma_t * (t_c + h * e)).exp();
            }
        }
        medium.sigma_s as f64 / h * sum * 0.5 * step
    }
    use crate::rng::SplitMix64;
    use glam::Vec3;

    /// Both halves against direct quadrature of K in ψ at a few points.
    #[test]
    fn table_matches_direct_quadrature() {
        for g in [-0.6f32, 0.0, 0.8] {
            let table = AirlightTable::build(g);
            for (j, c) in [(0usize, 0usize), (0, 300), (40, 300), (128, 512), (60, 700), (200, 1000), (3, 1020)] {
                let e0 = column_e0(c);
                let phi = 2.0 * e0.atan() - std::f64::consts::FRAC_PI_2;
                let (u, scale) = if c <= AIRLIGHT_HALF {
                    (row_value(j), 1.0 + row_value(j))
                } else {
                    (row_value(j) / e0, e0 * (1.0 + row_value(j)))
                };
                let n = 400_000;
                let e_of = |p: f64| (std::f64::consts::FRAC_PI_4 + 0.5 * p).tan();
                let dpsi = (std::f64::consts::FRAC_PI_2 - phi) / n as f64;
                let k: f64 = (0..n)
                    .map(|m| {
                        let psi = phi + (m as f64 + 0.5) * dpsi;
                        phase_hg64(-psi.sin(), g as f64) * (-u * (e_of(psi) - e0)).exp() * dpsi
                    })
                    .sum();
                let got = table.values[j * AIRLIGHT_COLUMNS + c] as f64 / scale;
                assert!((got - k).abs() <= 1e-4 * k.max(1e-30), "g {g} row {j} column {c}: {got} vs {k}");
            }
        }
    }

    /// Interval error of `G(t0) − G(t1)` against an independent f64 quadrature, over random rays of the
    /// range that scenes produce: σ_t up to 1, h from 1e-3 to 50 (u up to 50), the light anywhere along
    /// the ray, intervals from 1e-3 to 100 long, g in [−0.9, 0.9]. Measured against the ray's whole
    /// unoccluded in-scatter `total` (what a pixel shows): the error is at most 1e-3 of `total` for every
    /// interval, and at most 1e-3 of the interval itself wherever the interval holds at least 10 % of
    /// `total`. (A much shorter interval is the difference of two nearly equal tails, so its error is
    /// bounded by theirs, not by its own size. Measured: 3.0e-4 of the interval, 7.0e-5 of `total`.)
    #[test]
    fn interval_error_is_below_1e3() {
        let mut rng = SplitMix64::new(10);
        let (mut worst_rel, mut worst_total) = (0.0f64, 0.0f64);
        for g in [-0.9f32, -0.4, 0.0, 0.3, 0.6, 0.9] {
            let table = AirlightTable::build(g);
            for _ in 0..1500 {
                let medium = Channel { sigma_s: rng.range(0.01, 0.5), sigma_a: rng.range(0.0, 0.5), g };
                let h = 10f32.powf(rng.range(-3.0, 1.7));
                let ray = ray_light(Vec3::ZERO, Vec3::X, Vec3::new(rng.range(-30.0, 60.0), h, 0.0));
                let t0 = rng.range(0.0, 60.0);
                let t1 = t0 + 10f32.powf(rng.range(-3.0, 2.0));
                let tr = tail_ray(&medium, &ray);
                let got = inscatter_tail(&table.values, &tr, t0) as f64 - inscatter_tail(&table.values, &tr, t1) as f64;
                let exact = exact64(&medium, &ray, t0, t1);
                let total = exact64(&medium, &ray, 0.0, f32::INFINITY);
                let err = (got - exact).abs();
                worst_total = worst_total.max(err / total);
                if exact >= 0.1 * total {
                    worst_rel = worst_rel.max(err / exact);
                }
            }
        }
        eprintln!("airlight table: worst interval error {worst_rel:.2e} of the interval, {worst_total:.2e} of the ray");
        assert!(worst_rel <= 1e-3, "worst relative interval error {worst_rel:.3e}");
        assert!(worst_total <= 1e-3, "worst error relative to the ray's in-scatter {worst_total:.3e}");
    }

    #[test]
    fn tail_is_finite_when_the_light_is_far_behind_the_camera() {
        let table = AirlightTable::build(0.5);
        let medium = Channel { sigma_s: 0.5, sigma_a: 0.5, g: 0.5 };
        // t_c = -2000: e^{-σ_t t_c} alone would be e^{2000}.
        let ray = RayLight::Point { t_c: -2000.0, h: 3.0 };
        let g = inscatter_tail(&table.values, &tail_ray(&medium, &ray), 0.0);
        assert!(g.is_finite() && g >= 0.0, "{g}");
        let shared = AirlightTable::shared(0.5);
        assert_eq!(*shared, table);
        assert!(Arc::ptr_eq(&shared, &AirlightTable::shared(0.5)));
    }
}
