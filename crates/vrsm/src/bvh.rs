//! A bounding-volume hierarchy over the scene's triangles: closest-hit rays for the camera pass, any-hit
//! shadow rays and a plane-restricted query for the reference method's exact lit intervals.

use glam::Vec3;

/// One triangle of the scene with the index of the mesh it belongs to.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Triangle {
    pub v: [Vec3; 3],
    pub mesh: u32,
}

impl Triangle {
    /// Unnormalised geometric normal, `(v1 - v0) × (v2 - v0)` (counter-clockwise winding faces it).
    pub fn normal(&self) -> Vec3 {
        (self.v[1] - self.v[0]).cross(self.v[2] - self.v[0])
    }
}

#[derive(Clone, Copy, Debug)]
struct Node {
    min: Vec3,
    max: Vec3,
    /// Leaf: index of the first triangle; interior: index of the second child (the first follows the node).
    start_or_right: u32,
    /// Number of triangles in a leaf, 0 for an interior node.
    count: u32,
}

/// A closest hit.
#[derive(Clone, Copy, Debug)]
pub struct Hit {
    pub t: f32,
    pub triangle: u32,
}

pub struct Bvh {
    nodes: Vec<Node>,
    /// Triangles reordered so that every leaf owns a contiguous range.
    pub triangles: Vec<Triangle>,
}

const LEAF_SIZE: usize = 4;

impl Bvh {
    pub fn new(triangles: Vec<Triangle>) -> Self {
        let mut bvh = Self { nodes: Vec::with_capacity(2 * triangles.len() / LEAF_SIZE + 1), triangles };
        let mut centroids: Vec<(Vec3, u32)> =
            bvh.triangles.iter().enumerate().map(|(i, t)| ((t.v[0] + t.v[1] + t.v[2]) / 3.0, i as u32)).collect();
        if !centroids.is_empty() {
            bvh.build(&mut centroids, 0);
        }
        let order: Vec<Triangle> = centroids.iter().map(|&(_, i)| bvh.triangles[i as usize]).collect();
        bvh.triangles = order;
        bvh
    }

    fn build(&mut self, items: &mut [(Vec3, u32)], first: usize) -> usize {
        let (mut min, mut max) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
        let (mut cmin, mut cmax) = (min, max);
        for &(c, i) in items.iter() {
            for v in self.triangles[i as usize].v {
                min = min.min(v);
                max = max.max(v);
            }
            cmin = cmin.min(c);
            cmax = cmax.max(c);
        }
        let index = self.nodes.len();
        self.nodes.push(Node { min, max, start_or_right: first as u32, count: items.len() as u32 });
        let extent = cmax - cmin;
        if items.len() <= LEAF_SIZE || extent.max_element() <= 0.0 {
            return index;
        }
        let axis = if extent.x >= extent.y && extent.x >= extent.z {
            0
        } else if extent.y >= extent.z {
            1
        } else {
            2
        };
        let mid = items.len() / 2;
        items.select_nth_unstable_by(mid, |a, b| a.0[axis].total_cmp(&b.0[axis]));
        let (left, right) = items.split_at_mut(mid);
        self.build(left, first);
        let right_index = self.build(right, first + mid);
        self.nodes[index].start_or_right = right_index as u32;
        self.nodes[index].count = 0;
        index
    }

    /// Visits the triangles of every leaf whose box passes `enter`, depth first.
    fn traverse(&self, mut enter: impl FnMut(Vec3, Vec3) -> bool, mut leaf: impl FnMut(&[Triangle], u32) -> bool) {
        if self.nodes.is_empty() {
            return;
        }
        let mut stack = [0u32; 64];
        let mut top = 1;
        while top > 0 {
            top -= 1;
            let index = stack[top];
            let node = &self.nodes[index as usize];
            if !enter(node.min, node.max) {
                continue;
            }
            if node.count > 0 {
                let start = node.start_or_right as usize;
                if !leaf(&self.triangles[start..start + node.count as usize], start as u32) {
                    return;
                }
            } else {
                debug_assert!(top + 2 <= stack.len(), "median split keeps the depth near log2(n)");
                // The left child directly follows its parent; visit it first.
                stack[top] = node.start_or_right;
                stack[top + 1] = index + 1;
                top += 2;
            }
        }
    }

    /// Nearest hit along `origin + t dir` with `t` in `(t_min, t_max)`.
    pub fn closest_hit(&self, origin: Vec3, dir: Vec3, t_min: f32, t_max: f32) -> Option<Hit> {
        let inv = dir.recip();
        // The box test reads the current best distance while the leaf visitor updates it.
        let best_t = std::cell::Cell::new(t_max);
        let mut best = u32::MAX;
        self.traverse(
            |min, max| ray_box(origin, inv, min, max, t_min, best_t.get()),
            |tris, start| {
                for (i, tri) in tris.iter().enumerate() {
                    if let Some(t) = ray_triangle(origin, dir, tri) {
                        if t > t_min && t < best_t.get() {
                            best_t.set(t);
                            best = start + i as u32;
                        }
                    }
                }
                true
            },
        );
        (best != u32::MAX).then_some(Hit { t: best_t.get(), triangle: best })
    }

    /// Whether anything lies on the open segment `origin + t dir`, `t` in `(t_min, t_max)`.
    pub fn any_hit(&self, origin: Vec3, dir: Vec3, t_min: f32, t_max: f32) -> bool {
        let inv = dir.recip();
        let mut hit = false;
        self.traverse(
            |min, max| ray_box(origin, inv, min, max, t_min, t_max),
            |tris, _| {
                hit = tris.iter().any(|tri| ray_triangle(origin, dir, tri).is_some_and(|t| t > t_min && t < t_max));
                !hit
            },
        );
        hit
    }

    /// Calls `f` for every triangle whose leaf box meets both the plane `dot(n, x) = c` and the box
    /// `[lo, hi]` (a conservative superset of the triangles touching a planar region inside that box).
    pub fn for_each_near_plane(&self, n: Vec3, c: f32, lo: Vec3, hi: Vec3, mut f: impl FnMut(&Triangle)) {
        self.traverse(
            |min, max| {
                if min.cmpgt(hi).any() || max.cmplt(lo).any() {
                    return false;
                }
                let centre = 0.5 * (min + max);
                let half = 0.5 * (max - min);
                (n.dot(centre) - c).abs() <= n.abs().dot(half)
            },
            |tris, _| {
                tris.iter().for_each(&mut f);
                true
            },
        );
    }
}

/// Slab test of a ray against a box over `[t_min, t_max]`.
fn ray_box(origin: Vec3, inv_dir: Vec3, min: Vec3, max: Vec3, t_min: f32, t_max: f32) -> bool {
    let t0 = (min - origin) * inv_dir;
    let t1 = (max - origin) * inv_dir;
    let near = t0.min(t1).max_element().max(t_min);
    let far = t0.max(t1).min_element().min(t_max);
    near <= far
}

/// Möller–Trumbore ray–triangle intersection (both sides); the hit distance, if any, with `t > 0`.
pub fn ray_triangle(origin: Vec3, dir: Vec3, tri: &Triangle) -> Option<f32> {
    let e1 = tri.v[1] - tri.v[0];
    let e2 = tri.v[2] - tri.v[0];
    let p = dir.cross(e2);
    let det = e1.dot(p);
    if det.abs() < 1e-12 {
        return None;
    }
    let inv_det = 1.0 / det;
    let s = origin - tri.v[0];
    let u = s.dot(p) * inv_det;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let q = s.cross(e1);
    let v = dir.dot(q) * inv_det;
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    let t = e2.dot(q) * inv_det;
    (t > 0.0).then_some(t)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;

    fn random_soup(n: usize, seed: u64) -> Vec<Triangle> {
        let mut rng = SplitMix64::new(seed);
        (0..n)
            .map(|i| {
                let c = Vec3::new(rng.range(-5.0, 5.0), rng.range(-5.0, 5.0), rng.range(-5.0, 5.0));
                let v = [c, c + rng.unit_vector() * 0.7, c + rng.unit_vector() * 0.7];
                Triangle { v, mesh: i as u32 }
            })
            .collect()
    }

    #[test]
    fn bvh_queries_match_brute_force() {
        let soup = random_soup(500, 1);
        let bvh = Bvh::new(soup.clone());
        let mut rng = SplitMix64::new(2);
        for _ in 0..500 {
            let o = rng.unit_vector() * 8.0;
            let d = rng.unit_vector();
            let brute = soup
                .iter()
                .filter_map(|t| ray_triangle(o, d, t).map(|h| (h, t.mesh)))
                .min_by(|a, b| a.0.total_cmp(&b.0));
            let hit = bvh.closest_hit(o, d, 0.0, f32::INFINITY);
            match (brute, hit) {
                (None, None) => {}
                (Some((t, mesh)), Some(h)) => {
                    assert!((t - h.t).abs() < 1e-5);
                    assert_eq!(bvh.triangles[h.triangle as usize].mesh, mesh);
                }
                other => panic!("mismatch {other:?}"),
            }
            let limit = rng.range(0.0, 16.0);
            let brute_any = soup.iter().any(|t| ray_triangle(o, d, t).is_some_and(|h| h < limit));
            assert_eq!(bvh.any_hit(o, d, 0.0, limit), brute_any);
        }
    }

    #[test]
    fn plane_query_is_a_superset() {
        let soup = random_soup(800, 9);
        let bvh = Bvh::new(soup.clone());
        let n = Vec3::new(0.3, 1.0, -0.2).normalize();
        let mut found = Vec::new();
        bvh.for_each_near_plane(n, 0.5, Vec3::splat(-10.0), Vec3::splat(10.0), |t| found.push(t.mesh));
        for t in &soup {
            let s: Vec<f32> = t.v.iter().map(|v| n.dot(*v) - 0.5).collect();
            let crosses = s.iter().any(|&x| x <= 0.0) && s.iter().any(|&x| x >= 0.0);
            if crosses {
                assert!(found.contains(&t.mesh), "triangle {} crosses the plane but was not visited", t.mesh);
            }
        }
        assert!(found.len() < soup.len(), "the query should prune");
    }
}
