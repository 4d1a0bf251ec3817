//! The spoke geometry of a camera and the light ([`SpokeGeometry`]): where a camera ray lands in the shadow
//! map.
//!
//! With `c_eye = light_clip_from_world (E, 1) = (xE, yE, zE, wE)` and a ray direction `c_dir =
//! light_clip_from_world (d, 0)`, the ray's image is the half-line from the epipole `e = c_eye.xy / wE` along
//! `v = c_dir.xy - wd e` (its **spoke**; paper Section 3, Figure 2), and its radial distance from the epipole is
//! the linear-fractional function
//!
//! ```text
//!     r(t) = k t / (wE + t wd),    t(r) = r wE / (k - r wd),    k = |v|
//! ```
//!
//! valid where `w(t) = wE + t wd > 0` (in front of the light). For `wE < 0` (camera behind the light's
//! plane) `r` decreases along the ray, so no code may assume a ray starts at `r = 0`.
//!
//! The secondary angle β of a point `X` (paper Section 3, Figure 1) is the angle at `E` between `X - E` and the
//! baseline `b = normalize(L - E)`. We store `versine β = 1 - cos β`, computed as `½ |normalize(X - E) - b|²`,
//! which carries the same ordering as the paper's `cos β` without cancellation near the baseline. Along a
//! light ray, away from the light, versine β increases, so a camera-ray point is **in shadow iff its versine
//! exceeds that of the first front face on its light ray**.

use glam::{Vec2, Vec3, Vec4, Vec4Swizzles};

use super::LightFrame;

/// How far the epipole may lie from the shadow map (in NDC units) before the spoke parametrisation loses
/// precision in f32; beyond it the camera is treated as lying in the light's plane (see
/// [`SpokeGeometry::degeneracy`]).
pub const MAX_EPIPOLE_DISTANCE: f32 = 256.0;

/// Why a frame cannot use the spoke parametrisation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Degeneracy {
    /// The camera is (nearly) in the plane through the light parallel to its near plane: the epipole is at
    /// (or near) infinity and the spokes become parallel lines.
    CameraInLightPlane,
    /// The camera is at the light's position: there is no baseline.
    CameraAtLight,
    /// The camera lies so far beside a directional light's box that its epipole is beyond
    /// [`MAX_EPIPOLE_DISTANCE`] (a directional light has no plane for the camera to lie in).
    FarBesideBox,
}

impl Degeneracy {
    pub fn describe(self) -> &'static str {
        match self {
            Degeneracy::CameraInLightPlane => "camera in the light's plane (epipole at infinity)",
            Degeneracy::CameraAtLight => "camera at the light position",
            Degeneracy::FarBesideBox => "camera far beside the directional light's box (epipole beyond 256 NDC units)",
        }
    }
}

/// The epipolar system of one camera position and one light.
#[derive(Clone, Debug)]
pub struct SpokeGeometry {
    pub eye: Vec3,
    /// Camera position in light clip space (homogeneous).
    pub eye_clip: Vec4,
    /// The camera seen from the light, in shadow-map NDC.
    pub epipole: Vec2,
    /// `normalize(L - E)`.
    pub baseline: Vec3,
    pub baseline_length: f32,
}

/// A camera ray's spoke and radial mapping.
#[derive(Clone, Copy, Debug)]
pub struct RaySpoke {
    /// Unit direction of the spoke in shadow-map NDC.
    pub direction: Vec2,
    /// Spoke angle α = atan2(direction).
    pub angle: f32,
    /// `k = |c_dir.xy - wd e|`.
    pub k: f32,
    pub w_eye: f32,
    pub w_dir: f32,
}

impl SpokeGeometry {
    /// A directional light's baseline is its direction reversed (towards the light at infinity), of
    /// infinite length.
    pub fn new(eye: Vec3, light: &LightFrame) -> Self {
        let eye_clip = light.clip_of_point(eye);
        let (to_light, baseline_length) = light.towards_light(eye);
        // A light at infinity's direction is already a unit vector.
        let baseline = if baseline_length.is_finite() { to_light / baseline_length } else { to_light };
        Self { eye, eye_clip, epipole: eye_clip.xy() / eye_clip.w, baseline, baseline_length }
    }

    /// Whether the spoke parametrisation is unusable for this frame, and why.
    pub fn degeneracy(&self, light: &LightFrame) -> Option<Degeneracy> {
        let scale = light.near.max(1e-6);
        if !(self.baseline_length > 1e-4 * scale) || !self.baseline.is_finite() {
            return Some(Degeneracy::CameraAtLight);
        }
        let e = self.epipole;
        if !e.is_finite() || e.x.abs().max(e.y.abs()) > MAX_EPIPOLE_DISTANCE {
            return Some(light.far_epipole_degeneracy());
        }
        None
    }

    /// Unnormalised spoke vector `v = c_dir.xy - wd e` of a direction (zero along the baseline).
    pub fn spoke_vector(&self, dir_clip: Vec4) -> Vec2 {
        dir_clip.xy() - dir_clip.w * self.epipole
    }

    /// The spoke of a camera ray with clip-space direction `dir_clip`; `None` for a ray along the baseline,
    /// whose image is the epipole itself.
    /// WGSL twin: `ray_spoke` in shared.wgsl.
    pub fn ray_spoke(&self, dir_clip: Vec4) -> Option<RaySpoke> {
        let v = self.spoke_vector(dir_clip);
        let k = v.length();
        if !(k > 1e-12) {
            return None;
        }
        let direction = v / k;
        Some(RaySpoke {
            direction,
            angle: direction.y.atan2(direction.x),
            k,
            w_eye: self.eye_clip.w,
            w_dir: dir_clip.w,
        })
    }

    /// versine β of a world point: `1 - cos β = ½ |normalize(X - E) - b|²`.
    /// WGSL twin: `point_versine` in radial_texel.wgsl.
    pub fn point_versine(&self, point: Vec3) -> f32 {
        versine(self.baseline, (point - self.eye).normalize_or_zero())
    }

    /// versine β of a camera ray (constant along it).
    pub fn ray_versine(&self, dir: Vec3) -> f32 {
        versine(self.baseline, dir)
    }
}

/// Radial texels from the epipole within which a ray's whole image lies for [`near_epipole`].
pub const NEAR_EPIPOLE_TEXELS: f32 = 8.0;

/// Whether a ray whose image runs from radial distance `r_a` to `r_b` stays within [`NEAR_EPIPOLE_TEXELS`]
/// radial texels (`span / steps` each) of the epipole, where the radial map cannot resolve it: its points
/// and its occluders lie on light rays a fraction of a texel apart, whose versines differ by far more
/// than the ray's margin (a ray looking at the sun through an occluder, whose every point is just
/// downstream of it). The methods that walk spokes march such a ray instead.
/// WGSL twin: `near_epipole` in shared.wgsl.
pub fn near_epipole(r_a: f32, r_b: f32, span: f32, steps: u32) -> bool {
    r_a.max(r_b) < NEAR_EPIPOLE_TEXELS * span / steps as f32
}

/// `1 - dot(a, b)` for unit vectors, computed as `½ |a - b|²` (no cancellation when a ≈ b).
/// WGSL twin: `versine` in shared.wgsl.
pub fn versine(a: Vec3, b: Vec3) -> f32 {
    0.5 * (a - b).length_squared()
}

impl RaySpoke {
    /// Radial distance from the epipole of the ray point at parameter `t`.
    /// WGSL twin: `radial_from_t` in shared.wgsl.
    pub fn radial_from_t(&self, t: f32) -> f32 {
        self.k * t / (self.w_eye + t * self.w_dir)
    }

    /// Ray parameter of the point at radial distance `r` (inverse of [`Self::radial_from_t`]).
    /// WGSL twin: `t_from_radial` in shared.wgsl.
    pub fn t_from_radial(&self, r: f32) -> f32 {
        r * self.w_eye / (self.k - r * self.w_dir)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;
    use crate::scene::builtin;

    fn paper_light() -> LightFrame {
        LightFrame::new(&builtin::paper().lights[0])
    }

    #[test]
    fn ray_image_lies_on_its_spoke_at_radial_distance() {
        let light = paper_light();
        let mut rng = SplitMix64::new(3);
        for eye in [Vec3::new(2.0, 3.0, 9.0), light.position - light.forward * 2.0 + Vec3::new(0.3, 0.0, 0.0)] {
            let epi = SpokeGeometry::new(eye, &light);
            for _ in 0..200 {
                let d = rng.unit_vector();
                let dc = light.clip_of_direction(d);
                let Some(spoke) = epi.ray_spoke(dc) else { continue };
                for t in [0.5f32, 2.0, 7.0] {
                    let c = epi.eye_clip + t * dc;
                    if c.w <= 1e-3 {
                        continue;
                    }
                    let q = c.xy() / c.w;
                    let r = spoke.radial_from_t(t);
                    let expect = epi.epipole + r * spoke.direction;
                    assert!((q - expect).length() < 1e-3 * (1.0 + q.length()), "q={q} expected {expect}");
                    assert!(r >= 0.0);
                }
            }
        }
    }

    #[test]
    fn radial_and_t_round_trip_for_both_signs_of_w_eye() {
        let light = paper_light();
        let mut rng = SplitMix64::new(11);
        let eyes = [Vec3::new(2.0, 3.0, 9.0), light.position - light.forward * 3.0 + Vec3::new(0.0, 0.5, 0.0)];
        let mut seen_negative = false;
        for eye in eyes {
            let epi = SpokeGeometry::new(eye, &light);
            seen_negative |= epi.eye_clip.w < 0.0;
            for _ in 0..500 {
                let d = rng.unit_vector();
                let dc = light.clip_of_direction(d);
                let Some(spoke) = epi.ray_spoke(dc) else { continue };
                let t = rng.range(0.01, 20.0);
                if spoke.w_eye + t * spoke.w_dir <= 1e-2 {
                    continue; // behind the light: outside the mapping's domain
                }
                let r = spoke.radial_from_t(t);
                let back = spoke.t_from_radial(r);
                assert!((back - t).abs() <= 1e-3 * t.max(1.0), "t={t} r={r} back={back}");
            }
        }
        assert!(seen_negative, "the second eye should be behind the light's plane");
    }

    #[test]
    fn versine_increases_and_cos_beta_decreases_along_light_rays() {
        let light = paper_light();
        let epi = SpokeGeometry::new(Vec3::new(2.0, 3.0, 9.0), &light);
        let mut rng = SplitMix64::new(5);
        for _ in 0..500 {
            let u = rng.unit_vector();
            let mut last_versine = -1.0f32;
            let mut last_cos = 2.0f32;
            for i in 1..200 {
                let x = light.position + u * (i as f32 * 0.1);
                let v = epi.point_versine(x);
                let cos_beta = (x - epi.eye).normalize().dot(epi.baseline);
                assert!(v >= last_versine - 1e-6, "versine must not decrease");
                assert!(cos_beta <= last_cos + 1e-6, "cos β must not increase");
                assert!((1.0 - cos_beta - v).abs() < 1e-5);
                last_versine = v;
                last_cos = cos_beta;
            }
        }
    }

    #[test]
    fn degenerate_placements_are_detected() {
        let light = paper_light();
        let at_light = SpokeGeometry::new(light.position, &light);
        assert_eq!(at_light.degeneracy(&light), Some(Degeneracy::CameraAtLight));
        // A point in the light's plane: perpendicular to the light's forward axis.
        let side = light.forward.cross(Vec3::Y).normalize();
        let in_plane = SpokeGeometry::new(light.position + side * 3.0, &light);
        assert_eq!(in_plane.degeneracy(&light), Some(Degeneracy::CameraInLightPlane));
        let normal = SpokeGeometry::new(Vec3::new(2.0, 3.0, 9.0), &light);
        assert_eq!(normal.degeneracy(&light), None);
        // A directional light: no plane and no position for the camera to be in, wherever it stands near
        // the box (also at the near face's centre), but a camera kilometres beside it is reported.
        let sun = LightFrame::new(&builtin::desc("sun").unwrap().build(std::path::Path::new(".")).unwrap().lights[0]);
        let side = sun.forward.cross(Vec3::Y).normalize();
        for eye in [sun.position, sun.position + side * 30.0, sun.position - sun.forward * 1e3] {
            assert_eq!(SpokeGeometry::new(eye, &sun).degeneracy(&sun), None, "{eye}");
        }
        let far = SpokeGeometry::new(sun.position + side * 1e4, &sun);
        assert_eq!(far.degeneracy(&sun), Some(Degeneracy::FarBesideBox));
        assert!(Degeneracy::FarBesideBox.describe().contains("directional"));
    }
}
