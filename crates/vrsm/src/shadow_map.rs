//! The light depth pass (paper Section 3.3): front- and back-face shadow maps storing the distance from the
//! light, rendered on the CPU by casting each texel's centre ray against the triangles that cover it.
//!
//! Front faces face the light. The back map holds the nearest back face; open meshes (no inside) are
//! written to both maps, so the radial method gets no slack across them. Geometry in front of the light's
//! near plane is ignored, as a rasteriser would clip it, but a closed solid that the near plane cuts still
//! casts its shadow from there on: where a texel's nearest face beyond the plane is a closed solid's back
//! face, its light ray starts inside that solid, and the front map holds the light path of the near plane,
//! the cut's cap (docs/design.md, "Solids cut by the near plane"). Empty texels hold `+∞`.

use glam::{Vec2, Vec3, Vec4Swizzles};
use rayon::prelude::*;

use crate::bvh::{ray_triangle, Bvh, Triangle};
use crate::geometry::{LightFrame, TexelGrid};
use crate::scene::Scene;

pub struct ShadowMaps {
    pub grid: TexelGrid,
    /// Distance from the light to the nearest front face, row-major, `+∞` where empty.
    pub front: Vec<f32>,
    /// Distance from the light to the nearest back face (or open-mesh face), `+∞` where empty.
    pub back: Vec<f32>,
}

/// Rows per rasterisation band (one rayon task each).
const BAND_ROWS: u32 = 16;

impl ShadowMaps {
    pub fn render(scene: &Scene, light: &LightFrame, resolution: u32) -> Self {
        let grid = TexelGrid { resolution };
        let triangles = scene.triangles();
        // Screen-space texel bounds of every triangle (clipped to the near plane) and its facing.
        let binned: Vec<(Triangle, [u32; 4], bool, bool)> = triangles
            .par_iter()
            .filter_map(|tri| {
                let bounds = texel_bounds(light, &grid, tri)?;
                let front = tri.normal().dot(-light.to_light(tri.v[0])) < 0.0;
                let open = !scene.meshes[tri.mesh as usize].closed;
                Some((*tri, bounds, front, open))
            })
            .collect();
        let n = (resolution as usize) * (resolution as usize);
        let mut front = vec![f32::INFINITY; n];
        let mut back = vec![f32::INFINITY; n];
        let band_len = (BAND_ROWS * resolution) as usize;
        front.par_chunks_mut(band_len).zip(back.par_chunks_mut(band_len)).enumerate().for_each(
            |(band, (front, back))| {
                let row0 = band as u32 * BAND_ROWS;
                let row1 = (row0 + BAND_ROWS).min(resolution);
                for (tri, b, is_front, open) in &binned {
                    let (r0, r1) = (b[1].max(row0), b[3].min(row1 - 1));
                    if r0 > r1 {
                        continue;
                    }
                    for row in r0..=r1 {
                        for column in b[0]..=b[2] {
                            let (origin, dir) = light.light_ray_through_ndc(grid.ndc_of_texel(column, row));
                            let Some(dist) = ray_triangle(origin, dir, tri) else { continue };
                            // The projection's near plane, as the GPU's depth pass clips.
                            if dist * dir.dot(light.map_forward) < light.near {
                                continue;
                            }
                            let i = ((row - row0) * resolution + column) as usize;
                            if *is_front || *open {
                                front[i] = front[i].min(dist);
                            }
                            if !*is_front || *open {
                                back[i] = back[i].min(dist);
                            }
                        }
                    }
                }
            },
        );
        cap_cut_solids(scene, light, &grid, &triangles, &mut front, &back);
        Self { grid, front, back }
    }

    /// Front and back distances at the texel containing NDC point `ndc` (nearest texel), or `None` outside
    /// the map.
    pub fn sample(&self, ndc: Vec2) -> Option<(f32, f32)> {
        let (column, row) = self.grid.texel_of_ndc(ndc)?;
        let i = (row * self.grid.resolution + column) as usize;
        Some((self.front[i], self.back[i]))
    }

    /// Filtered shadow test of a surface point with cosine `n_dot_l` between its normal and the light
    /// direction, in [0, 1] ([`ShadowMaps::shadow_visibility`]): a slope-scaled bias of about 1.5 texels
    /// hides the lit surface's self-shadowing, also for the neighbouring texels, which lie within a texel of
    /// the point.
    /// WGSL twin: `surface_visibility` in camera.wgsl.
    pub fn surface_visibility(&self, light: &LightFrame, point: Vec3, n_dot_l: f32) -> f32 {
        let footprint = light.texel_footprint(light.light_path(point), self.grid.resolution);
        self.shadow_visibility(light, point, 1.5 * footprint / n_dot_l.max(0.1))
    }

    /// Filtered shadow test of a point, in [0, 1], its light path compared with the front map less `bias`:
    /// percentage-closer filtering over the 2×2 texels around the point, weighted bilinearly by its
    /// position among their centres, so that a shadow edge is a ramp one texel wide instead of a staircase
    /// of texels. Outside the lit frustum and the light's range the point is unlit.
    /// WGSL twin: `shadow_visibility` in shadow_pcf.wgsl.
    pub fn shadow_visibility(&self, light: &LightFrame, point: Vec3, bias: f32) -> f32 {
        // Lit only inside the lit frustum and the range; the map is the projection's.
        if !light.clip_inside(light.lit_clip_of_point(point)) || !light.in_range(point) {
            return 0.0;
        }
        let c = light.clip_of_point(point);
        let dist = light.light_path(point);
        let res = self.grid.resolution;
        let ndc = c.xy() / c.w;
        // Texel coordinates with the centres at whole numbers.
        let u = (ndc.x * 0.5 + 0.5) * res as f32 - 0.5;
        let v = (0.5 - ndc.y * 0.5) * res as f32 - 0.5;
        let (u0, v0) = (u.floor(), v.floor());
        let (fu, fv) = (u - u0, v - v0);
        let last = res as i32 - 1;
        let lit = |du: i32, dv: i32| {
            let column = (u0 as i32 + du).clamp(0, last) as u32;
            let row = (v0 as i32 + dv).clamp(0, last) as u32;
            (dist <= self.front[(row * res + column) as usize] + bias) as u32 as f32
        };
        let top = lit(0, 0) * (1.0 - fu) + lit(1, 0) * fu;
        let bottom = lit(0, 1) * (1.0 - fu) + lit(1, 1) * fu;
        top * (1.0 - fv) + bottom * fv
    }
}

/// Caps the solids the near plane cuts: a texel whose first face beyond the plane is a closed solid's back
/// face (`back < front`; an open face is in both maps with one distance, so it never passes) has its light
/// ray start inside that solid, and its front map gets the near plane's light path. The GPU's rasteriser
/// decides that test watertightly; a cast ray may meet a back face at a solid's outline and slip past the
/// front face beside it, so here each such texel is confirmed by the parity of the closed faces its light
/// ray crosses before the near plane (the light itself lies outside every solid).
fn cap_cut_solids(
    scene: &Scene,
    light: &LightFrame,
    grid: &TexelGrid,
    triangles: &[Triangle],
    front: &mut [f32],
    back: &[f32],
) {
    let candidates: Vec<usize> = (0..front.len()).filter(|&i| back[i] < front[i]).collect();
    if candidates.is_empty() {
        return;
    }
    // The closed faces that reach before the near plane (z < 0 in the projection's clip space).
    let before: Vec<Triangle> = triangles
        .iter()
        .filter(|t| scene.meshes[t.mesh as usize].closed && t.v.iter().any(|&v| light.clip_of_point(v).z < 0.0))
        .copied()
        .collect();
    let bvh = Bvh::new(before);
    let resolution = grid.resolution;
    let caps: Vec<(usize, f32)> = candidates
        .par_iter()
        .filter_map(|&i| {
            let ndc = grid.ndc_of_texel(i as u32 % resolution, i as u32 / resolution);
            let path = light.near_plane_path(ndc);
            let (origin, dir) = light.light_ray_through_ndc(ndc);
            let start = origin + dir * path;
            // Back towards the light: to it for a point light, to infinity for a directional one.
            let reach = light.reach_back_to_light(path);
            let (mut crossings, mut t) = (0u32, 0.0f32);
            while let Some(hit) = bvh.closest_hit(start, -dir, t, reach) {
                crossings += 1;
                t = hit.t;
            }
            (crossings % 2 == 1).then_some((i, path))
        })
        .collect();
    for (i, path) in caps {
        front[i] = path;
    }
}

/// Inclusive texel rectangle `[col0, row0, col1, row1]` covered by a triangle, after clipping it to the
/// near plane (z ≥ 0 in clip space); `None` if it is entirely outside the frustum.
fn texel_bounds(light: &LightFrame, grid: &TexelGrid, tri: &Triangle) -> Option<[u32; 4]> {
    let clip = tri.v.map(|v| light.clip_of_point(v));
    // Sutherland–Hodgman against z >= 0 (which also keeps w > 0 for a perspective projection).
    let mut poly: Vec<glam::Vec4> = Vec::with_capacity(4);
    for i in 0..3 {
        let (a, b) = (clip[i], clip[(i + 1) % 3]);
        if a.z >= 0.0 {
            poly.push(a);
        }
        if (a.z >= 0.0) != (b.z >= 0.0) {
            let s = a.z / (a.z - b.z);
            poly.push(a + (b - a) * s);
        }
    }
    let mut lo = Vec2::splat(f32::INFINITY);
    let mut hi = Vec2::splat(f32::NEG_INFINITY);
    for p in &poly {
        if p.w <= 0.0 {
            // On the near plane at the light itself: unbounded; cover everything.
            lo = Vec2::splat(-1.0);
            hi = Vec2::splat(1.0);
            continue;
        }
        let ndc = p.xy() / p.w;
        lo = lo.min(ndc);
        hi = hi.max(ndc);
    }
    if poly.is_empty() || lo.x > 1.0 || lo.y > 1.0 || hi.x < -1.0 || hi.y < -1.0 {
        return None;
    }
    let res = grid.resolution as f32;
    let to_col = |x: f32| ((x * 0.5 + 0.5) * res).floor().clamp(0.0, res - 1.0) as u32;
    let to_row = |y: f32| ((0.5 - y * 0.5) * res).floor().clamp(0.0, res - 1.0) as u32;
    Some([to_col(lo.x), to_row(hi.y), to_col(hi.x), to_row(lo.y)])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bvh::Bvh;
    use crate::scene::builtin;

    #[test]
    fn front_map_matches_ray_casting() {
        let scene = builtin::paper();
        let light = LightFrame::new(&scene.lights[0]);
        let maps = ShadowMaps::render(&scene, &light, 64);
        let bvh = Bvh::new(scene.triangles());
        let mut covered = 0;
        for row in 0..64 {
            for column in 0..64 {
                let dir = light.direction_through_ndc(maps.grid.ndc_of_texel(column, row));
                let hit = bvh.closest_hit(light.position, dir, 0.0, f32::INFINITY).map(|h| h.t);
                let stored = maps.front[(row * 64 + column) as usize];
                match hit {
                    Some(t) => {
                        covered += 1;
                        assert!((stored - t).abs() < 1e-3 * t, "texel {column},{row}: {stored} vs {t}");
                    }
                    None => assert!(stored.is_infinite()),
                }
                assert!(maps.back[(row * 64 + column) as usize] >= stored - 1e-4);
            }
        }
        assert!(covered > 1000);
    }

    /// A solid cut by the near plane: the texels whose light ray starts inside it (at the near plane) hold
    /// the near plane's light path, the cut's cap, and no other texel does; with the paper's near plane,
    /// which cuts nothing, no texel is capped.
    #[test]
    fn solids_cut_by_the_near_plane_are_capped() {
        let res = 128;
        let uncut = builtin::paper();
        let light = LightFrame::new(&uncut.lights[0]);
        // At the default map size too, where texel rays graze the solids' outlines by the thousand.
        let count_caps = |maps: &ShadowMaps, light: &LightFrame| {
            let r = maps.grid.resolution;
            (0..r * r)
                .filter(|&i| maps.front[i as usize] == light.near_plane_path(maps.grid.ndc_of_texel(i % r, i / r)))
                .count()
        };
        for resolution in [res, 1024] {
            let maps = ShadowMaps::render(&uncut, &light, resolution);
            assert_eq!(count_caps(&maps, &light), 0, "the paper's near plane cuts no solid ({resolution}²)");
        }

        let mut scene = builtin::paper();
        scene.lights[0].as_spot_mut().expect("the paper's light is a spot light").near = 4.0; // the cuboid with the hole begins at depth 3.1
        let light = LightFrame::new(&scene.lights[0]);
        let maps = ShadowMaps::render(&scene, &light, res);
        let (mut capped, mut mismatched) = (0, 0);
        for row in 0..res {
            for column in 0..res {
                let ndc = maps.grid.ndc_of_texel(column, row);
                let near_path = light.near_plane_path(ndc);
                let (origin, dir) = light.light_ray_through_ndc(ndc);
                let inside = scene.closed_mesh_containing(origin + dir * near_path).is_some();
                let front = maps.front[(row * res + column) as usize];
                let is_cap = front == near_path;
                capped += is_cap as u32;
                mismatched += (is_cap != inside) as u32;
            }
        }
        assert!(capped > 200, "{capped} capped texels");
        // A texel whose centre ray grazes the cut's outline may go either way.
        assert!(mismatched * 1000 <= capped, "{mismatched} of {capped} capped texels disagree");
        assert!((light.near_plane_path(Vec2::ZERO) - 4.0).abs() < 1e-4);
    }

    /// A shadow edge is a ramp one texel wide: points crossing it from the shadowed side in sub-texel
    /// steps see the visibility rise from 0 to 1 through intermediate values, never falling, and points
    /// well inside either side see 0 or 1.
    #[test]
    fn filtered_surface_shadow_ramps_across_an_edge() {
        let scene = builtin::paper();
        let light = LightFrame::new(&scene.lights[0]);
        let res = 256;
        // A synthetic map: an occluder 4 units from the light over the left half of the map, nothing on
        // the right.
        let mut front = vec![f32::INFINITY; (res * res) as usize];
        for row in 0..res {
            for column in 0..res / 2 {
                front[(row * res + column) as usize] = 4.0;
            }
        }
        let maps = ShadowMaps { grid: TexelGrid { resolution: res }, back: front.clone(), front };
        // Points 10 units along light rays across the map's middle column edge (NDC x = 0).
        let at = |x: f32| {
            let dir = light.direction_through_ndc(Vec2::new(x, 0.1));
            light.position + dir * 10.0
        };
        let texel = 2.0 / res as f32;
        let mut last = 0.0f32;
        let mut between = 0;
        for k in 0..=40 {
            let x = -2.0 * texel + k as f32 * 0.1 * texel;
            let v = maps.surface_visibility(&light, at(x), 1.0);
            assert!((0.0..=1.0).contains(&v) && v >= last - 1e-6, "x = {x}: {v} after {last}");
            between += (v > 0.01 && v < 0.99) as u32;
            last = v;
        }
        assert!(between >= 5, "the edge should ramp over about a texel ({between} intermediate values)");
        assert_eq!(maps.surface_visibility(&light, at(-0.5), 1.0), 0.0);
        assert_eq!(maps.surface_visibility(&light, at(0.5), 1.0), 1.0);
        // Outside the light frustum: unlit.
        assert_eq!(maps.surface_visibility(&light, light.position - light.forward, 1.0), 0.0);
    }
}
