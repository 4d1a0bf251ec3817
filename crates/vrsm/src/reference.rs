//! The reference method: ground truth with exact geometric visibility.
//!
//! A point `x` is shadowed by triangle `ABC` iff the segment from the light `L` to `x` crosses it, i.e. iff
//! `x` lies in the triangle's shadow volume: inside the three planes through `L` and its edges and beyond
//! its own plane. That is an intersection of four half-spaces, so along a camera ray it is one interval,
//! found exactly by clipping. The union of these intervals over all triangles is the ray's shadowed set;
//! its complement within the frustum-clipped interval is integrated exactly ([`cone_interval`], which is
//! [`crate::light::inscatter_interval`] without a soft spot cone).
//! Only triangles touching the ray's epipolar triangle `(L, x(t_min), x(t_max))` can contribute, which a BVH
//! query finds. Surfaces use exact shadow rays.
//!
//! A directional light's shadow volumes are prisms: the planes through each edge contain the light's
//! direction, the near face (where the light enters) takes the near plane's place, and the epipolar
//! triangle becomes the strip between the ray's segment and its shadow on the near face.

use glam::{DVec3, Vec3};

use crate::bvh::{Bvh, Triangle};
use crate::geometry::{LightFrame, PrimaryRay};
use crate::medium::Medium;
use crate::spot_cone::cone_interval;

/// Revision of the light model the reference implements; part of every cache key of reference renders.
/// Bump it whenever a change alters what the reference computes. Revision 2: the medium between the light
/// and its near plane is lit, and only geometry beyond the near plane casts shadows. Revision 3: lights may
/// be directional. Revision 4: spot lights may have a range, and the cone clip keeps its precision near the
/// light.
pub const MODEL_REVISION: u32 = 4;

/// What casts shadows, for the shadow volumes: the light's position (a directional light's near-face
/// centre), its axis, its near distance (0 for a directional light) and whether its rays are parallel.
#[derive(Clone, Copy, Debug)]
pub struct ShadowSource {
    pub position: DVec3,
    pub forward: DVec3,
    pub near: f64,
    pub parallel: bool,
}

impl ShadowSource {
    pub fn of(frame: &LightFrame) -> Self {
        Self {
            position: frame.position.as_dvec3(),
            forward: frame.forward.as_dvec3(),
            near: frame.near as f64,
            parallel: frame.kind.has_parallel_rays(),
        }
    }
}

/// Samples per ray in the rare case that the epipolar plane is undefined (a ray through the light).
const SAMPLES_ON_LIGHT_LINE: u32 = 4096;

/// The interval of `t` in `[t_min, t_max]` where `eye + t dir` is in `tri`'s shadow volume. Only the part of
/// the triangle beyond the light's near plane casts a shadow, as the depth passes clip the rest away.
pub fn shadow_interval(
    light: &ShadowSource,
    eye: DVec3,
    dir: DVec3,
    tri: &Triangle,
    t_min: f64,
    t_max: f64,
) -> Option<(f64, f64)> {
    let (v, n_v) = clip_beyond_near(tri.v.map(|p| p.as_dvec3()), light.position, light.forward, light.near);
    if n_v < 3 {
        return None;
    }
    let v = &v[..n_v];
    let centroid = v.iter().sum::<DVec3>() / n_v as f64;
    // The polygon's shadow volume: inside the planes through the light (or along its direction) and each
    // edge, beyond its own plane.
    let mut bounds: [(f64, f64); 5] = [(0.0, 0.0); 5];
    for e in 0..n_v {
        let (p, q) = (v[e], v[(e + 1) % n_v]);
        let (n, anchor) = if light.parallel {
            ((q - p).cross(light.forward), p)
        } else {
            ((p - light.position).cross(q - light.position), light.position)
        };
        let s = n.dot(centroid - anchor).signum();
        if s == 0.0 {
            return None; // the polygon is edge-on to the light: no shadow volume
        }
        bounds[e] = (s * n.dot(eye - anchor), s * n.dot(dir));
    }
    let n = (v[1] - v[0]).cross(v[2] - v[0]);
    // Which side of its plane the light is on.
    let side = if light.parallel { -n.dot(light.forward) } else { n.dot(light.position - v[0]) };
    if side == 0.0 {
        return None;
    }
    let s = -side.signum();
    bounds[n_v] = (s * n.dot(eye - v[0]), s * n.dot(dir));
    let (mut lo, mut hi) = (t_min, t_max);
    for &(a, b) in &bounds[..=n_v] {
        if b == 0.0 {
            if a < 0.0 {
                return None;
            }
        } else if b > 0.0 {
            lo = lo.max(-a / b);
        } else {
            hi = hi.min(-a / b);
        }
    }
    (lo < hi).then_some((lo, hi))
}

/// The part of triangle `v` whose depth along the light's axis is at least `near` (Sutherland–Hodgman
/// against one plane): a convex polygon of up to four vertices, in order, and its vertex count (0 when the
/// triangle lies wholly nearer).
fn clip_beyond_near(v: [DVec3; 3], light: DVec3, forward: DVec3, near: f64) -> ([DVec3; 4], usize) {
    let depth = v.map(|p| (p - light).dot(forward) - near);
    let mut out = [DVec3::ZERO; 4];
    let mut n = 0;
    for i in 0..3 {
        let j = (i + 1) % 3;
        if depth[i] >= 0.0 {
            out[n] = v[i];
            n += 1;
        }
        if (depth[i] >= 0.0) != (depth[j] >= 0.0) {
            let s = depth[i] / (depth[i] - depth[j]);
            out[n] = v[i] + s * (v[j] - v[i]);
            n += 1;
        }
    }
    (out, n)
}

/// The lit sub-intervals of `[t_min, t_max]` along `eye + t dir`, exactly.
pub fn lit_intervals(bvh: &Bvh, frame: &LightFrame, eye: Vec3, dir: Vec3, t_min: f32, t_max: f32) -> Vec<(f32, f32)> {
    let source = ShadowSource::of(frame);
    let (e, d) = (eye.as_dvec3(), dir.as_dvec3());
    let (t0, t1) = (t_min as f64, t_max as f64);
    let (a, b) = (e + t0 * d, e + t1 * d);
    // The epipolar plane, and the box around the part of it that can hold occluders: the triangle from
    // the light to the ray's segment, or the strip from the segment back to the near face.
    let (normal, scale, lo, hi) = if source.parallel {
        // Back along the light to the near face.
        let back = |p: DVec3| p - source.forward * (p - source.position).dot(source.forward).max(0.0);
        let (a_back, b_back) = (back(a), back(b));
        (d.cross(source.forward), 1.0, a.min(b).min(a_back).min(b_back), a.max(b).max(a_back).max(b_back))
    } else {
        let l = source.position;
        (d.cross(l - e), (l - e).length().max(1e-9), l.min(a).min(b), l.max(a).max(b))
    };
    if normal.length() < 1e-9 * scale {
        return sampled_lit_intervals(bvh, frame, eye, dir, t_min, t_max);
    }
    let (lo, hi) = (lo.as_vec3() - Vec3::splat(1e-4), hi.as_vec3() + Vec3::splat(1e-4));
    let n = normal.normalize().as_vec3();
    let mut shadows: Vec<(f64, f64)> = Vec::new();
    bvh.for_each_near_plane(n, n.dot(eye), lo, hi, |tri| {
        if let Some(iv) = shadow_interval(&source, e, d, tri, t0, t1) {
            shadows.push(iv);
        }
    });
    complement(shadows, t0, t1)
}

/// Lit intervals when every point of the ray lies on one light ray's line: sampled, with each change of
/// visibility placed at the midpoint between samples.
fn sampled_lit_intervals(
    bvh: &Bvh,
    light: &LightFrame,
    eye: Vec3,
    dir: Vec3,
    t_min: f32,
    t_max: f32,
) -> Vec<(f32, f32)> {
    let n = SAMPLES_ON_LIGHT_LINE;
    let dt = (t_max - t_min) / n as f32;
    let mut shadows = Vec::new();
    for k in 0..n {
        let t = t_min + (k as f32 + 0.5) * dt;
        let x = eye + t * dir;
        let reach = light.shadow_ray_reach(x);
        if reach > 1e-5 && bvh.any_hit(x, light.to_light(x), 1e-5, reach) {
            shadows.push(((t - 0.5 * dt) as f64, (t + 0.5 * dt) as f64));
        }
    }
    complement(shadows, t_min as f64, t_max as f64)
}

/// `[t0, t1]` minus the union of `shadows`.
fn complement(mut shadows: Vec<(f64, f64)>, t0: f64, t1: f64) -> Vec<(f32, f32)> {
    shadows.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut lit = Vec::new();
    let mut cursor = t0;
    for (a, b) in shadows {
        if a > cursor {
            lit.push((cursor as f32, a as f32));
        }
        cursor = cursor.max(b);
    }
    if cursor < t1 {
        lit.push((cursor as f32, t1 as f32));
    }
    lit
}

/// In-scatter per unit emission along `ray` with exact visibility; also returns the number of lit
/// intervals.
pub fn inscatter(bvh: &Bvh, light: &LightFrame, medium: &Medium, ray: &PrimaryRay) -> (Vec3, u32) {
    let Some((t_min, t_max)) = ray.interval else { return (Vec3::ZERO, 0) };
    let lit = lit_intervals(bvh, light, ray.origin, ray.dir, t_min, t_max);
    let value = lit.iter().map(|&(a, b)| medium.per_channel(|_, m| cone_interval(m, ray, a, b))).sum();
    (value, lit.len() as u32)
}

/// Exact light visibility of a surface point with unit normal `normal` facing the light side.
pub fn surface_visible(bvh: &Bvh, light: &LightFrame, point: Vec3, normal: Vec3) -> bool {
    if !light.contains(point) {
        return false;
    }
    let eps = 1e-4 * (1.0 + point.abs().max_element());
    let origin = point + normal * eps;
    let reach = light.shadow_ray_reach(origin);
    reach == 0.0 || !bvh.any_hit(origin, light.to_light(origin), 0.0, reach)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;
    use crate::scene::LightKind;

    /// A light looking down at (0, 6, 0) whose near plane (depth 3.5) cuts through the triangles' layer.
    fn overhead_light() -> LightFrame {
        LightFrame::new(&crate::scene::Light::Spot(crate::scene::SpotLight {
            pose: crate::scene::LightPose { position: Vec3::new(0.0, 6.0, 0.0), target: Vec3::ZERO, up: Vec3::Z },
            fov_y_deg: 150.0,
            aspect: 1.0,
            near: 3.5,
            far: 30.0,
            intensity: Vec3::ONE,
            cone: None,
            range: None,
        }))
    }

    /// `lit_intervals` against shadow rays towards the light at 400 points of each of 200 random rays
    /// through 40 random triangles in a layer that the light's near plane (or near face) cuts. Returns the
    /// samples in shadow and those that the near plane left lit (only occluders beyond it count: a shadow
    /// ray up to its reach, against one along the whole way to the light).
    fn agrees_with_shadow_rays(frame: &LightFrame, seed: u64) -> (u32, u32) {
        let mut rng = SplitMix64::new(seed);
        let tris: Vec<Triangle> = (0..40)
            .map(|i| {
                let c = Vec3::new(rng.range(-2.0, 2.0), rng.range(2.0, 4.0), rng.range(-2.0, 2.0));
                Triangle { v: [c, c + rng.unit_vector(), c + rng.unit_vector()], mesh: i }
            })
            .collect();
        let bvh = Bvh::new(tris);
        let (mut shadowed_samples, mut clipped) = (0, 0);
        for _ in 0..200 {
            let eye = Vec3::new(rng.range(-6.0, 6.0), rng.range(-1.0, 1.0), 8.0);
            let dir = (Vec3::new(rng.range(-2.0, 2.0), rng.range(0.0, 3.0), 0.0) - eye).normalize();
            let lit = lit_intervals(&bvh, frame, eye, dir, 0.0, 16.0);
            for k in 0..400 {
                let t = (k as f32 + 0.5) * 16.0 / 400.0;
                if lit.iter().any(|&(a, b)| (t - a).abs() < 1e-3 || (t - b).abs() < 1e-3) {
                    continue;
                }
                let x = eye + t * dir;
                let to_light = frame.to_light(x);
                let whole_way = match frame.kind {
                    LightKind::Spot => (frame.position - x).length(),
                    LightKind::Directional => 100.0,
                };
                let shadowed = bvh.any_hit(x, to_light, 0.0, frame.shadow_ray_reach(x));
                clipped += (shadowed != bvh.any_hit(x, to_light, 0.0, whole_way)) as u32;
                shadowed_samples += shadowed as u32;
                let in_lit = lit.iter().any(|&(a, b)| t > a && t < b);
                assert_eq!(in_lit, !shadowed, "t={t} lit={lit:?}");
            }
        }
        (shadowed_samples, clipped)
    }

    #[test]
    fn shadow_intervals_agree_with_shadow_rays() {
        let (shadowed, clipped) = agrees_with_shadow_rays(&overhead_light(), 17);
        assert!(shadowed > 1000, "{shadowed} samples in shadow");
        assert!(clipped > 100, "the near plane should remove shadows from some samples ({clipped})");
    }

    /// The directional light's prisms, with the near face cutting through the triangles' layer.
    #[test]
    fn directional_shadow_intervals_agree_with_shadow_rays() {
        let light = crate::scene::Light::Directional(crate::scene::DirectionalLight {
            pose: crate::scene::LightPose {
                position: Vec3::new(0.0, 3.5, 0.0),
                target: Vec3::new(0.3, 0.0, 0.2),
                up: Vec3::Z,
            },
            width: 30.0,
            height: 30.0,
            depth: 30.0,
            irradiance: Vec3::ONE,
        });
        let (shadowed, clipped) = agrees_with_shadow_rays(&LightFrame::new(&light), 19);
        assert!(shadowed > 1000 && clipped > 100, "{shadowed} shadowed, {clipped} clipped");
    }

    #[test]
    fn a_triangle_is_clipped_to_the_part_beyond_the_near_plane() {
        let (l, f) = (DVec3::ZERO, DVec3::Z);
        let tri = [DVec3::new(0.0, 0.0, 0.0), DVec3::new(2.0, 0.0, 2.0), DVec3::new(0.0, 2.0, 2.0)];
        let (poly, n) = clip_beyond_near(tri, l, f, 1.0);
        assert_eq!(n, 4, "one vertex nearer: a quadrilateral");
        assert!(poly[..n].iter().all(|p| p.z >= 1.0 - 1e-12), "{poly:?}");
        assert_eq!(clip_beyond_near(tri, l, f, 3.0).1, 0);
        assert_eq!(clip_beyond_near(tri, l, f, -1.0), ([tri[0], tri[1], tri[2], DVec3::ZERO], 3));
        // A surface point whose shadow ray meets only geometry nearer than the near plane is lit.
        let frame = overhead_light();
        let blocker =
            Triangle { v: [Vec3::new(-1.0, 5.0, -1.0), Vec3::new(1.0, 5.0, -1.0), Vec3::new(0.0, 5.0, 1.0)], mesh: 0 };
        let bvh = Bvh::new(vec![blocker]);
        assert!(surface_visible(&bvh, &frame, Vec3::ZERO, Vec3::Y), "the blocker at depth 1 is nearer than 3.5");
        assert!(frame.shadow_ray_reach(Vec3::new(0.0, 3.0, 0.0)) == 0.0);
        assert!((frame.shadow_ray_reach(Vec3::ZERO) - 2.5).abs() < 1e-5);
    }

    #[test]
    fn complement_merges_overlaps() {
        let lit = complement(vec![(2.0, 3.0), (1.0, 2.5), (5.0, 6.0)], 0.0, 10.0);
        assert_eq!(lit, vec![(0.0, 1.0), (3.0, 5.0), (6.0, 10.0)]);
        assert!(complement(vec![(-1.0, 11.0)], 0.0, 10.0).is_empty());
    }
}
