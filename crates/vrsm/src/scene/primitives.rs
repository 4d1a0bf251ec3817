//! Built-in shapes, as counter-clockwise (outward-facing) triangles in local coordinates.

use glam::Vec3;

/// Pushes a planar quad `a b c d` (in order around its boundary) as two triangles facing `outward`.
fn push_quad(out: &mut Vec<[Vec3; 3]>, q: [Vec3; 4], outward: Vec3) {
    let n = (q[1] - q[0]).cross(q[2] - q[0]);
    if n.dot(outward) >= 0.0 {
        out.push([q[0], q[1], q[2]]);
        out.push([q[0], q[2], q[3]]);
    } else {
        out.push([q[0], q[2], q[1]]);
        out.push([q[0], q[3], q[2]]);
    }
}

/// An axis-aligned rectangle in the plane `axis = offset`, spanning `[lo, hi]` in the other two axes.
fn rect(out: &mut Vec<[Vec3; 3]>, axis: usize, offset: f32, lo: [f32; 2], hi: [f32; 2], outward_sign: f32) {
    let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
    let corner = |a: f32, b: f32| {
        let mut p = Vec3::ZERO;
        p[axis] = offset;
        p[u] = a;
        p[v] = b;
        p
    };
    let mut outward = Vec3::ZERO;
    outward[axis] = outward_sign;
    push_quad(out, [corner(lo[0], lo[1]), corner(hi[0], lo[1]), corner(hi[0], hi[1]), corner(lo[0], hi[1])], outward);
}

/// A box centred at the origin with full extents `size` (12 triangles, closed).
pub fn cuboid(size: Vec3) -> Vec<[Vec3; 3]> {
    let h = size * 0.5;
    let mut out = Vec::with_capacity(12);
    for axis in 0..3 {
        let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
        for sign in [-1.0f32, 1.0] {
            rect(&mut out, axis, sign * h[axis], [-h[u], -h[v]], [h[u], h[v]], sign);
        }
    }
    out
}

/// A box with a rectangular tunnel of extents `hole_x × hole_y` through it along z (closed, and without
/// T-junctions: every face is cut at the hole's x and y so that all edges are shared exactly).
pub fn cuboid_with_hole(size: Vec3, hole_x: f32, hole_y: f32) -> Vec<[Vec3; 3]> {
    let h = size * 0.5;
    let xs = [-h.x, -hole_x * 0.5, hole_x * 0.5, h.x];
    let ys = [-h.y, -hole_y * 0.5, hole_y * 0.5, h.y];
    let mut out = Vec::with_capacity(64);
    for sign in [-1.0f32, 1.0] {
        for k in 0..3 {
            // Outer x faces cut along y; outer y faces cut along x (rect's axes for 0 are (y, z), for 1 (z, x)).
            rect(&mut out, 0, sign * h.x, [ys[k], -h.z], [ys[k + 1], h.z], sign);
            rect(&mut out, 1, sign * h.y, [-h.z, xs[k]], [h.z, xs[k + 1]], sign);
        }
        // The z faces: the 3×3 grid of cells around the hole, less the hole itself.
        for i in 0..3 {
            for j in 0..3 {
                if (i, j) != (1, 1) {
                    rect(&mut out, 2, sign * h.z, [xs[i], ys[j]], [xs[i + 1], ys[j + 1]], sign);
                }
            }
        }
        // Tunnel walls face the tunnel's axis.
        rect(&mut out, 0, sign * xs[2], [ys[1], -h.z], [ys[2], h.z], -sign);
        rect(&mut out, 1, sign * ys[2], [-h.z, xs[1]], [h.z, xs[2]], -sign);
    }
    out
}

/// A quad in the xz plane centred at the origin, facing +y (2 triangles, open).
pub fn plane(size_x: f32, size_z: f32) -> Vec<[Vec3; 3]> {
    let mut out = Vec::with_capacity(2);
    rect(&mut out, 1, 0.0, [-size_z * 0.5, -size_x * 0.5], [size_z * 0.5, size_x * 0.5], 1.0);
    out
}

/// Scales triangles uniformly so that their largest extent is `fit`, centred on x and z, resting on y = 0.
pub fn fit_to_ground(tris: &mut [[Vec3; 3]], fit: f32) {
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for v in tris.iter().flatten() {
        lo = lo.min(*v);
        hi = hi.max(*v);
    }
    let extent = (hi - lo).max_element();
    if !(extent > 0.0) {
        return;
    }
    let s = fit / extent;
    let anchor = Vec3::new(0.5 * (lo.x + hi.x), lo.y, 0.5 * (lo.z + hi.z));
    for v in tris.iter_mut().flatten() {
        *v = (*v - anchor) * s;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::mesh_io::IndexedMesh;

    /// Signed volume by the divergence theorem; positive for outward-facing closed surfaces.
    fn volume(tris: &[[Vec3; 3]]) -> f32 {
        tris.iter().map(|t| t[0].dot(t[1].cross(t[2])) / 6.0).sum()
    }

    #[test]
    fn primitives_are_closed_and_outward() {
        let b = cuboid(Vec3::new(1.0, 2.0, 3.0));
        assert_eq!(b.len(), 12);
        assert!((volume(&b) - 6.0).abs() < 1e-5);
        assert!(IndexedMesh::from_triangles(&b).is_closed());
        let h = cuboid_with_hole(Vec3::new(2.0, 2.0, 0.5), 1.0, 0.5);
        assert_eq!(h.len(), 64);
        assert!((volume(&h) - (4.0 - 0.5) * 0.5).abs() < 1e-5, "volume {}", volume(&h));
        assert!(IndexedMesh::from_triangles(&h).is_closed());
        let p = plane(4.0, 2.0);
        assert!(p.iter().all(|t| (t[1] - t[0]).cross(t[2] - t[0]).y > 0.0));
        assert!(!IndexedMesh::from_triangles(&p).is_closed());
    }

    #[test]
    fn fit_places_on_ground() {
        let mut b = cuboid(Vec3::new(4.0, 2.0, 1.0));
        fit_to_ground(&mut b, 2.0);
        let lo = b.iter().flatten().fold(Vec3::splat(9.0), |a, v| a.min(*v));
        let hi = b.iter().flatten().fold(Vec3::splat(-9.0), |a, v| a.max(*v));
        assert!((lo.y).abs() < 1e-6 && (hi.x - lo.x - 2.0).abs() < 1e-5 && (lo.x + hi.x).abs() < 1e-6);
    }
}
