//! Clipping a camera ray to the lit volume of the light (Liang–Barsky in light clip space).
//!
//! The light shines into its whole pyramid up to the far plane: `-w <= x <= w`, `-w <= y <= w` (which imply
//! `w >= 0`, the half-space in front of the light) and `z <= w`. The near plane is not a bound: it only says
//! that geometry nearer than `near` casts no shadow (the depth passes clip it), while the medium between the
//! light and its near plane is lit. In clip space the ray is `c(t) = c_eye + t c_dir` and every bound is a
//! linear inequality `a + t b >= 0`, so the part of the ray inside the lit volume is a single interval. The traditional march uses it to restrict its samples (the
//! paper's "slight optimisation", Section 4) and the radial walk uses it as the far-clip constraint of
//! Section 3.5: the paper's `r_far = (w_eye - z_eye) / (z_ray - w_ray)` is the `w - z >= 0` bound below.

use glam::{Vec3, Vec4};

#[cfg(test)]
use crate::light::RayLight;

/// The interval `[t_min, t_max]` of ray parameters inside the lit pyramid, intersected with
/// `[t_lo, t_hi]`; `None` when that is empty. `near_bound` adds `z >= 0`: a directional light's box starts
/// at its near face (its clip space is orthographic, `w = 1`, so the other bounds do not imply it).
/// WGSL twin: `clip_ray_to_light_frustum` in shared.wgsl.
pub fn clip_ray_to_light_frustum(
    eye_clip: Vec4,
    dir_clip: Vec4,
    t_lo: f32,
    t_hi: f32,
    near_bound: bool,
) -> Option<(f32, f32)> {
    let (e, d) = (eye_clip, dir_clip);
    // Without a near bound the sixth is always met.
    let near = if near_bound { (e.z, d.z) } else { (1.0, 0.0) };
    let bounds = [
        (e.w + e.x, d.w + d.x),
        (e.w - e.x, d.w - d.x),
        (e.w + e.y, d.w + d.y),
        (e.w - e.y, d.w - d.y),
        (e.w - e.z, d.w - d.z),
        near,
    ];
    let (mut t_min, mut t_max) = (t_lo, t_hi);
    for (a, b) in bounds {
        if b == 0.0 {
            if a < 0.0 {
                return None;
            }
        } else {
            let t = -a / b;
            if b > 0.0 {
                t_min = t_min.max(t);
            } else {
                t_max = t_max.min(t);
            }
        }
    }
    (t_min < t_max).then_some((t_min, t_max))
}

/// The interval `[t_min, t_max]` of ray parameters within distance `range` of the light, intersected with
/// `[t_lo, t_hi]`, from the ray's closest approach to the light (parameter `t_c`, distance `h`); `None` when
/// that is empty.
/// WGSL twin: `clip_ray_to_sphere` in shared.wgsl.
pub fn clip_ray_to_sphere(t_c: f32, h: f32, range: f32, t_lo: f32, t_hi: f32) -> Option<(f32, f32)> {
    if !(h < range) {
        return None;
    }
    // (range − h)(range + h) rather than range² − h², which cancels for rays grazing the sphere.
    let half = ((range - h) * (range + h)).sqrt();
    let (lo, hi) = ((t_c - half).max(t_lo), (t_c + half).min(t_hi));
    (lo < hi).then_some((lo, hi))
}

/// The interval `[t_min, t_max]` of ray parameters inside the solid cone of half-angle `acos(cos_half)`
/// (below 90°) around unit `axis` with its apex at the light, intersected with `[t_lo, t_hi]`; `None` when
/// that is empty. `rel` is the ray's origin relative to the apex and `dir` its unit direction.
///
/// Inside means `g(t) = (rel + t dir)·axis − cos_half |rel + t dir| ≥ 0`. `g` is concave (linear minus a
/// norm), so its part ≥ 0 is one interval, bounded by roots of the squared condition `A t² + B t + C = 0`
/// that lie on the cone's front nappe. A direction inside the cone's angle (`dir·axis > cos_half`) makes
/// `g` rise from −∞ to +∞: one root, and the ray stays inside beyond it; one pointing out of the opposite
/// nappe's angle is the mirror case; any other direction is inside between two front roots, or nowhere.
/// WGSL twin: `clip_ray_to_cone` in shared.wgsl.
pub fn clip_ray_to_cone(rel: Vec3, dir: Vec3, axis: Vec3, cos_half: f32, t_lo: f32, t_hi: f32) -> Option<(f32, f32)> {
    // In τ = t − t_s from the ray's closest approach to the apex, `near` (at distance h) is perpendicular to
    // `dir`, so B = 2 α β and the discriminant B² − 4 A C = 4 c² (α² + A h²) has no large terms that cancel
    // (from a far origin, B² and 4 A C are each about 4 |rel|², and f32 lost their small difference).
    let t_s = -rel.dot(dir);
    let near = rel + t_s * dir;
    let (alpha, beta) = (near.dot(axis), dir.dot(axis));
    let (c2, h2) = (cos_half * cos_half, near.length_squared());
    let a = beta * beta - c2;
    let b = 2.0 * alpha * beta;
    let c = alpha * alpha - c2 * h2;
    let front = |tau: f32| alpha + tau * beta;
    // The roots in τ (r0 <= r1); for a direction along a generator (A = 0) the one root of B τ + C.
    let (r0, r1) = if a.abs() <= 1e-6 * c2 {
        if b == 0.0 {
            return None;
        }
        (-c / b, -c / b)
    } else {
        let quarter_disc = c2 * (alpha * alpha + a * h2);
        if quarter_disc < 0.0 && beta.abs() <= cos_half {
            return None;
        }
        // Cancellation-free roots: q / a and c / q.
        let sign_b = if b >= 0.0 { 1.0 } else { -1.0 };
        let q = -(0.5 * b + sign_b * quarter_disc.max(0.0).sqrt());
        let (x, y) = (q / a, if q != 0.0 { c / q } else { q / a });
        (x.min(y), x.max(y))
    };
    // The root on the front nappe, where one root belongs to each.
    let front_root = if front(r0) >= front(r1) { r0 } else { r1 };
    let (lo, hi) = if beta >= cos_half {
        (front_root, f32::INFINITY)
    } else if beta <= -cos_half {
        (f32::NEG_INFINITY, front_root)
    } else if front(0.5 * (r0 + r1)) >= 0.0 {
        (r0, r1)
    } else {
        return None;
    };
    let (lo, hi) = ((lo + t_s).max(t_lo), (hi + t_s).min(t_hi));
    (lo < hi).then_some((lo, hi))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::LightFrame;
    use crate::scene::builtin;

    #[test]
    fn clipped_interval_is_inside_and_maximal() {
        let scene = builtin::paper();
        let light = LightFrame::new(&scene.lights[0]);
        // From just behind the near plane, so that many rays cross the lit space before it.
        let eye = light.position + light.forward * (0.5 * light.near) + light.up * 0.05;
        let mut rng = crate::rng::SplitMix64::new(7);
        let (mut nonempty, mut nearer_than_near) = (0, 0);
        for _ in 0..2000 {
            let d = rng.unit_vector();
            let clip =
                clip_ray_to_light_frustum(light.clip_of_point(eye), light.clip_of_direction(d), 0.0, 100.0, false);
            // Dense reference sampling of the membership function.
            let samples: Vec<f32> = (0..4000).map(|i| (i as f32 + 0.5) * 100.0 / 4000.0).collect();
            let inside: Vec<bool> = samples.iter().map(|&t| light.contains(eye + t * d)).collect();
            nearer_than_near += inside
                .iter()
                .zip(&samples)
                .filter(|&(&inn, &t)| inn && (eye + t * d - light.position).dot(light.forward) < light.near)
                .count();
            match clip {
                None => assert!(inside.iter().all(|&x| !x), "missed interval for {d}"),
                Some((t0, t1)) => {
                    nonempty += 1;
                    for (&t, &inn) in samples.iter().zip(&inside) {
                        let margin = 1e-3 * (1.0 + t);
                        if t > t0 + margin && t < t1 - margin {
                            assert!(inn, "t={t} in [{t0},{t1}] but outside the frustum");
                        }
                        if t < t0 - margin || t > t1 + margin {
                            assert!(!inn, "t={t} outside [{t0},{t1}] but inside the frustum");
                        }
                    }
                }
            }
        }
        assert!(nonempty > 50, "test should exercise non-empty clips, got {nonempty}");
        assert!(nearer_than_near > 0, "some inside samples should lie between the light and its near plane");
    }

    #[test]
    fn cone_clip_is_inside_and_maximal() {
        let mut rng = crate::rng::SplitMix64::new(11);
        let mut kinds = [0u32; 3]; // empty, bounded, reaching t_hi
        for case in 0..3000 {
            let axis = rng.unit_vector();
            let cos_half = rng.range(0.05, 0.98);
            // Origins all around the apex, some inside the cone, some behind it.
            let rel = rng.unit_vector() * rng.range(0.1, 5.0) + if case % 3 == 0 { axis * 2.0 } else { Vec3::ZERO };
            let dir = rng.unit_vector();
            let inside = |t: f32| {
                let p = rel + t * dir;
                p.dot(axis) >= cos_half * p.length()
            };
            let clip = clip_ray_to_cone(rel, dir, axis, cos_half, 0.0, 20.0);
            let samples: Vec<f32> = (0..2000).map(|i| (i as f32 + 0.5) * 20.0 / 2000.0).collect();
            match clip {
                None => {
                    kinds[0] += 1;
                    let n = samples.iter().filter(|&&t| inside(t)).count();
                    assert!(n <= 2, "case {case}: missed {n} inside samples");
                }
                Some((t0, t1)) => {
                    kinds[1 + (t1 == 20.0) as usize] += 1;
                    for &t in &samples {
                        let margin = 2e-3 * (1.0 + t);
                        if t > t0 + margin && t < t1 - margin {
                            assert!(inside(t), "case {case}: t={t} in [{t0},{t1}] but outside the cone");
                        }
                        if t < t0 - margin || t > t1 + margin {
                            assert!(!inside(t), "case {case}: t={t} outside [{t0},{t1}] but inside the cone");
                        }
                    }
                }
            }
        }
        assert!(kinds.iter().all(|&k| k > 100), "every kind of clip should occur: {kinds:?}");
    }

    /// Rays from far away that pass 0.001 to 0.3 from the apex: the interval's ends agree with the cone's
    /// crossings found in f64 (bisection on the membership function) to 1e-4 of the distance.
    #[test]
    fn cone_clip_keeps_its_precision_near_the_apex() {
        let mut rng = crate::rng::SplitMix64::new(5);
        let mut worst = 0.0f64;
        for _ in 0..2000 {
            let axis = rng.unit_vector();
            let cos_half = rng.range(0.5, 0.98);
            let dir = rng.unit_vector();
            // A point at distance h from the apex on the ray, and the origin 8 to 20 units before it.
            let h = 10f32.powf(rng.range(-3.0, -0.5));
            let side = (rng.unit_vector() - dir * rng.unit_vector().dot(dir)).normalize_or_zero();
            if side == Vec3::ZERO {
                continue;
            }
            let side = (side - dir * side.dot(dir)).normalize();
            let t_near = rng.range(8.0, 20.0);
            let rel = side * h - dir * t_near;
            let Some((t0, t1)) = clip_ray_to_cone(rel, dir, axis, cos_half, 0.0, 40.0) else { continue };
            let (rel64, dir64, axis64) = (rel.as_dvec3(), dir.as_dvec3(), axis.as_dvec3());
            let g = |t: f64| {
                let p = rel64 + t * dir64;
                p.dot(axis64) - cos_half as f64 * p.length()
            };
            // Each finite end inside (0, 40) is a sign change of g; bisect it in f64 within ±0.5.
            for end in [t0, t1] {
                if end <= 0.0 || end >= 40.0 {
                    continue;
                }
                let (mut lo, mut hi) = (end as f64 - 0.5, end as f64 + 0.5);
                if g(lo).signum() == g(hi).signum() {
                    continue; // a second crossing within the bracket: too close to call here
                }
                for _ in 0..80 {
                    let mid = 0.5 * (lo + hi);
                    if g(mid).signum() == g(lo).signum() {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                worst = worst.max((end as f64 - lo).abs() / t_near as f64);
            }
        }
        // Measured: 6.1e-5, where the quadratic in t reached 1.2e-3 (4.6e-4 for rays passing 0.01 to 0.3 from
        // the apex). What is left is `near`'s rounding, eps |rel|, across a grazing crossing.
        assert!(worst < 1e-4, "an end is off by {worst:.2e} of the ray's distance");
    }

    #[test]
    fn sphere_clip_is_inside_and_maximal() {
        let mut rng = crate::rng::SplitMix64::new(3);
        let mut kinds = [0u32; 2]; // empty, not
        for case in 0..2000 {
            let (rel, dir) = (rng.unit_vector() * rng.range(0.0, 12.0), rng.unit_vector());
            let range = rng.range(0.5, 8.0);
            let RayLight::Point { t_c, h } = crate::light::point::ray_light(Vec3::ZERO, dir, -rel) else {
                unreachable!()
            };
            let clip = clip_ray_to_sphere(t_c, h, range, 0.0, 20.0);
            let inside = |t: f32| (rel + t * dir).length() <= range;
            let samples: Vec<f32> = (0..2000).map(|i| (i as f32 + 0.5) * 0.01).collect();
            kinds[clip.is_some() as usize] += 1;
            match clip {
                None => assert!(samples.iter().filter(|&&t| inside(t)).count() <= 1, "case {case}: missed"),
                Some((t0, t1)) => {
                    for &t in &samples {
                        let margin = 1e-4 * (1.0 + t);
                        assert!(inside(t) || t < t0 + margin || t > t1 - margin, "case {case}: t={t} outside");
                        assert!(!inside(t) || (t > t0 - margin && t < t1 + margin), "case {case}: t={t} inside");
                    }
                }
            }
        }
        assert!(kinds.iter().all(|&k| k > 200), "{kinds:?}");
    }

    #[test]
    fn ray_parallel_to_a_plane_outside_is_empty() {
        // A constant clip position outside the frustum with a direction that never changes the bound.
        let eye = Vec4::new(2.0, 0.0, 0.5, 1.0);
        assert_eq!(clip_ray_to_light_frustum(eye, Vec4::ZERO, 0.0, 10.0, false), None);
        let inside = Vec4::new(0.0, 0.0, 0.5, 1.0);
        assert_eq!(clip_ray_to_light_frustum(inside, Vec4::ZERO, 0.0, 10.0, false), Some((0.0, 10.0)));
    }
}
