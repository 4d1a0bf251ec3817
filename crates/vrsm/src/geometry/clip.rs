//! Clipping a camera ray to the lit volume of the light (Liang–Barsky in light clip space).
//!
//! The light shines into its whole pyramid up to the far plane: `-w <= x <= w`, `-w <= y <= w` (which imply
//! `w >= 0`, the half-space in front of the light) and `z <= w`. The near plane is not a bound: it only says
//! that geometry nearer than `near` casts no shadow (the depth passes clip it), while the medium between the
//! light and its near plane is lit. In clip space the ray is `c(t) = c_eye + t c_dir` and every bound is a
//! linear inequality `a + t b >= 0`, so the part of the ray inside the lit volume is a single interval. The traditional march uses it to restrict its samples (the
//! paper's "slight optimisation", Section 4) and the radial walk uses it as the far-clip constraint of
//! Section 3.5: the paper's `r_far = (w_eye - z_eye) / (z_ray - w_ray)` is the `w - z >= 0` bound below.

use glam::Vec4;

/// The interval `[t_min, t_max]` of ray parameters inside the lit pyramid, intersected with
/// `[t_lo, t_hi]`; `None` when that is empty.
pub fn clip_ray_to_light_frustum(eye_clip: Vec4, dir_clip: Vec4, t_lo: f32, t_hi: f32) -> Option<(f32, f32)> {
    let (e, d) = (eye_clip, dir_clip);
    let bounds = [
        (e.w + e.x, d.w + d.x),
        (e.w - e.x, d.w - d.x),
        (e.w + e.y, d.w + d.y),
        (e.w - e.y, d.w - d.y),
        (e.w - e.z, d.w - d.z),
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::LightFrame;
    use crate::scene::builtin;

    #[test]
    fn clipped_interval_is_inside_and_maximal() {
        let scene = builtin::paper();
        let light = LightFrame::new(&scene.light);
        // From just behind the near plane, so that many rays cross the lit space before it.
        let eye = light.position + light.forward * (0.5 * light.near) + light.up * 0.05;
        let mut rng = crate::rng::SplitMix64::new(7);
        let (mut nonempty, mut nearer_than_near) = (0, 0);
        for _ in 0..2000 {
            let d = rng.unit_vector();
            let clip = clip_ray_to_light_frustum(light.clip_of_point(eye), light.clip_of_direction(d), 0.0, 100.0);
            // Dense reference sampling of the membership function.
            let samples: Vec<f32> = (0..4000).map(|i| (i as f32 + 0.5) * 100.0 / 4000.0).collect();
            let inside: Vec<bool> = samples.iter().map(|&t| light.contains(eye + t * d)).collect();
            nearer_than_near += inside.iter().zip(&samples).filter(|&(&inn, &t)| {
                inn && (eye + t * d - light.position).dot(light.forward) < light.near
            }).count();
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
    fn ray_parallel_to_a_plane_outside_is_empty() {
        // A constant clip position outside the frustum with a direction that never changes the bound.
        let eye = Vec4::new(2.0, 0.0, 0.5, 1.0);
        assert_eq!(clip_ray_to_light_frustum(eye, Vec4::ZERO, 0.0, 10.0), None);
        let inside = Vec4::new(0.0, 0.0, 0.5, 1.0);
        assert_eq!(clip_ray_to_light_frustum(inside, Vec4::ZERO, 0.0, 10.0), Some((0.0, 10.0)));
    }
}
