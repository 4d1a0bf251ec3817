//! Angular range (paper Section 3.1) and per-spoke radial ranges (Section 3.2).
//!
//! The camera's primary rays form the convex cone spanned by its four corner rays. The spoke vector is
//! linear in the ray direction and vanishes only along the baseline, so the cone maps onto the arc spanned
//! by the corners' spoke angles — unless it contains the baseline direction (camera looking towards or away
//! from the light), when every angle occurs. Sorting the corner angles and finding the largest circular gap
//! tells which: a gap above π leaves the complementary arc; otherwise the full circle is needed. We also
//! intersect with the arc that the shadow map itself subtends from an epipole outside it: spokes outside
//! that arc never meet the light frustum.

use std::f32::consts::{PI, TAU};

use glam::Vec2;

use crate::geometry::spoke_geometry::SpokeGeometry;
use crate::geometry::{CameraFrame, LightFrame};

/// An arc of spoke angles `[start, start + width]` (radians, `width` in `(0, 2π]`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AngularRange {
    pub start: f32,
    pub width: f32,
}

impl AngularRange {
    pub const FULL: AngularRange = AngularRange { start: -PI, width: TAU };

    pub fn is_full(&self) -> bool {
        self.width >= TAU
    }

    /// The smallest arc containing all `angles` by the largest-gap rule; full if the largest gap is not
    /// above π (or there are no angles).
    pub fn from_angles(angles: &[f32]) -> AngularRange {
        if angles.is_empty() {
            return Self::FULL;
        }
        let mut sorted: Vec<f32> = angles.iter().map(|&a| wrap(a)).collect();
        sorted.sort_by(f32::total_cmp);
        let mut gap = sorted[0] + TAU - sorted[sorted.len() - 1];
        let mut after_gap = sorted[0];
        for pair in sorted.windows(2) {
            if pair[1] - pair[0] > gap {
                gap = pair[1] - pair[0];
                after_gap = pair[1];
            }
        }
        if gap <= PI {
            Self::FULL
        } else {
            AngularRange { start: after_gap, width: TAU - gap }
        }
    }

    /// Offset of `angle` from the start, in `[0, 2π)`.
    fn offset(&self, angle: f32) -> f32 {
        let o = (angle - self.start).rem_euclid(TAU);
        if o >= TAU {
            0.0
        } else {
            o
        }
    }

    /// Position of `angle` in the arc as a fraction in `[0, 1]`; angles outside clamp to the nearer end.
    /// WGSL twin: `angular_fraction` in shared.wgsl.
    pub fn angular_fraction(&self, angle: f32) -> f32 {
        let o = self.offset(angle);
        if o <= self.width {
            o / self.width
        } else if o - self.width < TAU - o {
            1.0
        } else {
            0.0
        }
    }

    /// Centre angle of spoke `i` of `spokes`.
    pub fn spoke_angle(&self, i: u32, spokes: u32) -> f32 {
        self.start + (i as f32 + 0.5) / spokes as f32 * self.width
    }

    /// Index of the spoke nearest to `angle`.
    /// WGSL twin: `spoke_index` in shared.wgsl.
    pub fn spoke_index(&self, angle: f32, spokes: u32) -> u32 {
        ((self.angular_fraction(angle) * spokes as f32) as u32).min(spokes - 1)
    }

    /// An arc containing the intersection of two arcs (exact when the intersection is one arc), or `None`
    /// when they are disjoint.
    pub fn intersect(&self, other: &AngularRange) -> Option<AngularRange> {
        if self.is_full() {
            return Some(*other);
        }
        if other.is_full() {
            return Some(*self);
        }
        // Work in self's frame: self = [0, w]; other = [s, s + w'] with s in [0, 2π).
        let s = self.offset(other.start);
        let mut pieces = Vec::with_capacity(2);
        if s < self.width {
            pieces.push((s, (s + other.width).min(self.width)));
        }
        if s + other.width > TAU {
            pieces.push((0.0, (s + other.width - TAU).min(self.width)));
        }
        match pieces.as_slice() {
            [] => None,
            [(a, b)] => Some(AngularRange { start: wrap(self.start + a), width: (b - a).max(1e-6) }),
            // Two pieces: keep the smaller input arc, which contains both.
            _ => Some(if self.width <= other.width { *self } else { *other }),
        }
    }
}

/// Wraps an angle into `[-π, π)`.
fn wrap(a: f32) -> f32 {
    (a + PI).rem_euclid(TAU) - PI
}

/// The spoke angles needed for this camera and light (Section 3.1), or `None` if no camera ray can meet
/// the light frustum.
pub fn angular_range(camera: &CameraFrame, light: &LightFrame, epi: &SpokeGeometry) -> Option<AngularRange> {
    let mut angles = Vec::with_capacity(4);
    let mut through_baseline = false;
    for d in camera.corner_rays() {
        match epi.ray_spoke(light.clip_of_direction(d)) {
            Some(spoke) => angles.push(spoke.angle),
            None => through_baseline = true,
        }
    }
    let camera_arc = if through_baseline { AngularRange::FULL } else { AngularRange::from_angles(&angles) };
    let e = epi.epipole;
    let map_arc = if e.x.abs() <= 1.0 && e.y.abs() <= 1.0 {
        AngularRange::FULL
    } else {
        let corners = [Vec2::new(-1.0, -1.0), Vec2::new(1.0, -1.0), Vec2::new(1.0, 1.0), Vec2::new(-1.0, 1.0)];
        let angles: Vec<f32> = corners.iter().map(|c| (c.y - e.y).atan2(c.x - e.x)).collect();
        AngularRange::from_angles(&angles)
    };
    camera_arc.intersect(&map_arc)
}

/// Fewest and most spokes [`view_spokes`] chooses.
pub const VIEW_SPOKES_MIN: u32 = 256;
pub const VIEW_SPOKES_MAX: u32 = 16384;

/// The spoke count for this view: enough that neighbouring spokes are about a pixel apart where they
/// leave the screen, over the angular range actually used (the radial method's remaining error is the
/// angle between a pixel's ray and its nearest spoke). Walking the image border one pixel at a time, the
/// spoke angle of consecutive border pixels changes by `|Δα|`; the median of those steps inside the range
/// is the spacing, and the count is the range's width over it, rounded up to a multiple of 64 and kept in
/// `[VIEW_SPOKES_MIN, VIEW_SPOKES_MAX]`. `None` when the placement has no usable spokes.
pub fn view_spokes(camera: &CameraFrame, light: &LightFrame) -> Option<u32> {
    let epi = SpokeGeometry::new(camera.position, light);
    if epi.degeneracy(light).is_some() {
        return None;
    }
    let range = angular_range(camera, light, &epi)?;
    let (w, h) = (camera.width as f32, camera.height as f32);
    // The border at pixel centres, clockwise from the top-left corner.
    let mut border = Vec::with_capacity(2 * (camera.width + camera.height) as usize);
    border.extend((0..camera.width).map(|x| (x as f32 + 0.5, 0.5)));
    border.extend((0..camera.height).map(|y| (w - 0.5, y as f32 + 0.5)));
    border.extend((0..camera.width).rev().map(|x| (x as f32 + 0.5, h - 0.5)));
    border.extend((0..camera.height).rev().map(|y| (0.5, y as f32 + 0.5)));
    let angles: Vec<Option<f32>> = border
        .iter()
        .map(|&(x, y)| epi.ray_spoke(light.clip_of_direction(camera.ray_through(x, y))).map(|s| s.angle))
        .collect();
    let inside = |a: f32| {
        let f = range.angular_fraction(a);
        f > 0.0 && f < 1.0
    };
    let mut steps: Vec<f32> = (0..angles.len())
        .filter_map(|i| match (angles[i], angles[(i + 1) % angles.len()]) {
            (Some(a), Some(b)) if inside(a) && inside(b) => Some(wrap(b - a).abs()).filter(|d| *d > 0.0),
            _ => None,
        })
        .collect();
    if steps.is_empty() {
        return None;
    }
    steps.sort_by(f32::total_cmp);
    let median = steps[steps.len() / 2];
    let count = (range.width / median).ceil().max(1.0) as u32;
    Some(count.div_ceil(64).saturating_mul(64).clamp(VIEW_SPOKES_MIN, VIEW_SPOKES_MAX))
}

/// The part `[r_min, r_max]` of the spoke from `epipole` along unit `direction` that lies inside the
/// shadow map's [-1, 1]² square (Section 3.2), or `None` if the spoke misses it.
pub fn radial_range(epipole: Vec2, direction: Vec2) -> Option<(f32, f32)> {
    let (mut r_min, mut r_max) = (0.0f32, f32::INFINITY);
    for axis in 0..2 {
        let (e, d) = (epipole[axis], direction[axis]);
        if d.abs() < 1e-12 {
            if e.abs() > 1.0 {
                return None;
            }
            continue;
        }
        let (a, b) = ((-1.0 - e) / d, (1.0 - e) / d);
        r_min = r_min.max(a.min(b));
        r_max = r_max.min(a.max(b));
    }
    (r_max > r_min).then_some((r_min, r_max))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;
    use crate::scene::{builtin, Camera};
    use glam::Vec3;

    fn frames(eye: Vec3, target: Vec3, fov: f32) -> (CameraFrame, LightFrame, SpokeGeometry) {
        let scene = builtin::paper();
        let light = LightFrame::new(&scene.lights[0]);
        let camera = CameraFrame::new(&Camera { position: eye, target, fov_y_deg: fov, ..scene.camera });
        let epi = SpokeGeometry::new(eye, &light);
        (camera, light, epi)
    }

    /// The view's spoke count grows with the image and stays in its bounds; the paper scene at 1080p needs
    /// several thousand.
    #[test]
    fn view_spokes_follow_the_image() {
        let scene = builtin::paper();
        let light = LightFrame::new(&scene.lights[0]);
        let at = |w: u32, h: u32| {
            let camera = CameraFrame::new(&Camera { width: w, height: h, ..scene.camera.clone() });
            view_spokes(&camera, &light).expect("the paper view has spokes")
        };
        let (small, full) = (at(320, 180), at(1920, 1080));
        eprintln!("view spokes: {small} at 320x180, {} at 960x540, {full} at 1920x1080", at(960, 540));
        assert!(small < full, "{small} vs {full}");
        assert!(full.is_multiple_of(64) && (2048..=VIEW_SPOKES_MAX).contains(&full), "{full}");
        assert!(small >= VIEW_SPOKES_MIN);
    }

    /// Every pixel ray whose spoke exists falls inside the computed range.
    fn assert_covers(camera: &CameraFrame, light: &LightFrame, epi: &SpokeGeometry, range: &AngularRange) {
        for py in (0..camera.height).step_by(37) {
            for px in (0..camera.width).step_by(37) {
                let d = camera.pixel_ray(px, py);
                if let Some(s) = epi.ray_spoke(light.clip_of_direction(d)) {
                    let o = range.offset(s.angle);
                    let hits_map = radial_range(epi.epipole, s.direction).is_some();
                    assert!(!hits_map || o <= range.width + 1e-4, "angle {} outside {range:?}", s.angle);
                }
            }
        }
    }

    #[test]
    fn camera_inside_light_frustum_looking_along_it_needs_full_circle() {
        let scene = builtin::paper();
        let l = scene.lights[0].pose();
        let fwd = (l.target - l.position).normalize();
        let eye = l.position + fwd * 3.0;
        let (camera, light, epi) = frames(eye, eye + fwd, 50.0);
        assert!(light.contains(eye));
        let range = angular_range(&camera, &light, &epi).unwrap();
        assert!(range.is_full(), "{range:?}");
    }

    #[test]
    fn camera_beside_the_frustum_gets_a_wedge() {
        let eye = Vec3::new(2.0, 3.0, 16.0);
        let (camera, light, epi) = frames(eye, Vec3::new(4.0, 0.5, 0.0), 40.0);
        // Premise: outside the light frustum, and neither the light nor the direction away from it in view.
        assert!(!light.contains(eye));
        let half_diagonal = camera.corner_rays()[0].dot(camera.forward);
        assert!(epi.baseline.dot(camera.forward).abs() < half_diagonal);
        let range = angular_range(&camera, &light, &epi).unwrap();
        assert!(!range.is_full() && range.width < PI, "{range:?}");
        assert_covers(&camera, &light, &epi, &range);
    }

    #[test]
    fn camera_looking_at_the_light_needs_full_circle() {
        let scene = builtin::paper();
        let eye = Vec3::new(6.0, 2.2, 7.5);
        let (camera, light, epi) = frames(eye, scene.lights[0].pose().position, 40.0);
        let range = angular_range(&camera, &light, &epi).unwrap();
        // The camera arc is full; what remains is the arc the shadow map subtends from the epipole.
        let e = epi.epipole;
        if e.x.abs() <= 1.0 && e.y.abs() <= 1.0 {
            assert!(range.is_full());
        } else {
            assert!(range.width < PI);
        }
        let arc = AngularRange::from_angles(
            &camera
                .corner_rays()
                .iter()
                .map(|&d| epi.ray_spoke(light.clip_of_direction(d)).unwrap().angle)
                .collect::<Vec<_>>(),
        );
        assert!(arc.is_full(), "corners around the baseline must give the full circle: {arc:?}");
        assert_covers(&camera, &light, &epi, &range);
    }

    #[test]
    fn random_placements_are_covered() {
        let mut rng = SplitMix64::new(21);
        for _ in 0..40 {
            let eye = Vec3::new(rng.range(-10.0, 10.0), rng.range(0.2, 8.0), rng.range(-10.0, 10.0));
            let target = eye + rng.unit_vector();
            let (camera, light, epi) = frames(eye, target, rng.range(20.0, 100.0));
            if epi.degeneracy(&light).is_some() || (target - eye).normalize().cross(Vec3::Y).length() < 0.05 {
                continue;
            }
            if let Some(range) = angular_range(&camera, &light, &epi) {
                assert_covers(&camera, &light, &epi, &range);
            }
        }
    }

    #[test]
    fn largest_gap_and_intersection() {
        let r = AngularRange::from_angles(&[0.1, 0.5, 0.3]);
        assert!((r.start - 0.1).abs() < 1e-6 && (r.width - 0.4).abs() < 1e-6);
        let wrapped = AngularRange::from_angles(&[3.0, -3.0]);
        assert!((wrapped.start - 3.0).abs() < 1e-6 && (wrapped.width - (TAU - 6.0)).abs() < 1e-5);
        assert!(AngularRange::from_angles(&[0.0, 2.0, 4.0]).is_full());
        let a = AngularRange { start: 0.0, width: 1.0 };
        let b = AngularRange { start: 0.5, width: 1.0 };
        let i = a.intersect(&b).unwrap();
        assert!((i.start - 0.5).abs() < 1e-6 && (i.width - 0.5).abs() < 1e-6);
        assert!(a.intersect(&AngularRange { start: 2.0, width: 1.0 }).is_none());
        assert_eq!(a.angular_fraction(0.5), 0.5);
        assert_eq!(a.angular_fraction(1.2), 1.0);
        assert_eq!(a.angular_fraction(-0.2), 0.0);
        assert_eq!(a.spoke_index(0.99, 10), 9);
    }

    #[test]
    fn radial_range_clips_to_the_square() {
        let (a, b) = radial_range(Vec2::ZERO, Vec2::X).unwrap();
        assert!(a == 0.0 && (b - 1.0).abs() < 1e-6);
        let (a, b) = radial_range(Vec2::new(-3.0, 0.0), Vec2::X).unwrap();
        assert!((a - 2.0).abs() < 1e-6 && (b - 4.0).abs() < 1e-6);
        assert!(radial_range(Vec2::new(-3.0, 0.0), -Vec2::X).is_none());
        assert!(radial_range(Vec2::new(0.0, 2.0), Vec2::X).is_none());
    }
}
