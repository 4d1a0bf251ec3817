//! A soft spot cone's falloff integrated along a camera ray (issue 13).
//!
//! The cone clip is exact in every method: it is part of the ray's interval ([`crate::geometry::clip`]). Between
//! the inner and outer angles the intensity is scaled by the falloff `f` ([`crate::geometry::Cone::falloff`]).
//! The cone is convex, and so is its inner cone, so a ray's interval splits into at most three pieces: a
//! band piece, the core (full intensity), a band piece. The in-scatter over a lit range `[a, b]` is
//! `F(a) − F(b)` with `F(t)` the falloff-weighted in-scatter from `t` to the interval's end, so the radial
//! walk, which evaluates its boundary function only where visibility changes, stays as it is with `F` in
//! place of the table's tail: [`cone_tail`] takes the core from the table (two tails) and integrates the
//! band pieces by Gauss–Legendre in φ with the falloff in the integrand, which is smooth there (`cos θ` is a
//! sinusoid in φ). The reference does the same over each lit interval ([`cone_interval`]) with the exact
//! integral in the core. Rays that do not reach into a band cost nothing extra.

use crate::geometry::PrimaryRay;
use crate::light::{inscatter_interval, inscatter_interval_weighted, inscatter_tail, TailRay};
use crate::medium::Channel;

/// The in-scatter per unit intensity over `[t0, t1]` of `ray` with the cone's falloff, exactly.
pub fn cone_interval(medium: &Channel, ray: &PrimaryRay, t0: f32, t1: f32) -> f32 {
    let Some(band) = &ray.band else { return inscatter_interval(medium, &ray.light, t0, t1) };
    let weighted = |a: f32, b: f32| inscatter_interval_weighted(medium, &ray.light, a, b, |t| band.falloff(t));
    match band.core {
        None => weighted(t0, t1),
        Some((c0, c1)) => {
            weighted(t0, t1.min(c0))
                + inscatter_interval(medium, &ray.light, t0.max(c0), t1.min(c1))
                + weighted(t0.max(c1), t1)
        }
    }
}

/// `F(t)`: the in-scatter per unit intensity with the cone's falloff from `t` to the end of the ray's
/// interval, the radial walk's boundary function for a ray that reaches into a soft cone's band. Without
/// a band it is the table's tail (up to a constant, which the walk's differences cancel).
/// WGSL twin: `cone_tail` in spot_cone.wgsl.
pub fn cone_tail(table: &[f32], tail: &TailRay, medium: &Channel, ray: &PrimaryRay, t: f32) -> f32 {
    let Some(band) = &ray.band else { return inscatter_tail(table, tail, t) };
    let Some((_, t_max)) = ray.interval else { return 0.0 };
    let weighted = |a: f32, b: f32| inscatter_interval_weighted(medium, &ray.light, a, b, |t| band.falloff(t));
    match band.core {
        None => weighted(t, t_max),
        Some((c0, c1)) => {
            let core =
                if t < c1 { inscatter_tail(table, tail, t.max(c0)) - inscatter_tail(table, tail, c1) } else { 0.0 };
            weighted(t, c0) + core + weighted(t.max(c1), t_max)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::airlight::AirlightTable;
    use crate::geometry::{primary_ray, LightFrame};
    use crate::light::inscatter_density;
    use crate::light::tail_ray;
    use crate::scene::{builtin, SpotCone};

    #[test]
    fn falloff_integrals_match_brute_force() {
        let mut scene = builtin::paper();
        scene.lights[0].as_spot_mut().expect("the paper's light is a spot light").cone =
            Some(SpotCone { inner_deg: 6.0, outer_deg: 14.0 });
        scene.medium.g = 0.5;
        let light = LightFrame::new(&scene.lights[0]);
        let table = AirlightTable::build(scene.medium.g);
        let eye = scene.camera.position;
        let mut rng = crate::rng::SplitMix64::new(5);
        let (mut banded, mut cored) = (0, 0);
        for _ in 0..400 {
            // Directions towards points around the light's axis, so that many rays cross the band.
            let target =
                light.position + light.forward * rng.range(2.0, 12.0) + rng.unit_vector() * rng.range(0.0, 3.0);
            let dir = (target - eye).normalize();
            let ray = primary_ray(&light, eye, light.clip_of_point(eye), dir, 40.0);
            let (Some(band), Some((t_min, t_max))) = (ray.band, ray.interval) else { continue };
            banded += 1;
            cored += band.core.is_some() as u32;
            let n = 20000;
            let dt = (t_max - t_min) / n as f32;
            let brute: f64 = (0..n)
                .map(|k| {
                    let t = t_min + (k as f32 + 0.5) * dt;
                    (inscatter_density(&scene.medium.channel(0), &ray.light, t) * band.falloff(t) * dt) as f64
                })
                .sum();
            let exact = cone_interval(&scene.medium.channel(0), &ray, t_min, t_max) as f64;
            assert!((exact - brute).abs() <= 2e-3 * brute.abs() + 1e-9, "interval {exact} vs brute force {brute}");
            // The tail: F(t_min) − F(t_max) is the whole interval, and F falls monotonically along it.
            let tail = tail_ray(&scene.medium.channel(0), &ray.light);
            let f = |t: f32| cone_tail(&table.values, &tail, &scene.medium.channel(0), &ray, t) as f64;
            assert!(
                (f(t_min) - f(t_max) - exact).abs() <= 2e-3 * exact + 1e-9,
                "tail {} vs {exact}",
                f(t_min) - f(t_max)
            );
            let mid = 0.5 * (t_min + t_max);
            assert!(f(t_min) >= f(mid) - 1e-7 && f(mid) >= f(t_max) - 1e-7);
        }
        assert!(banded > 100 && cored > 20, "rays must cross the band ({banded}) and the core ({cored})");
    }
}
