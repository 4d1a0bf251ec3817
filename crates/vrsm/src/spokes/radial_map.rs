//! The radial shadow map (paper Section 3.3): the front- and back-face shadow maps re-sampled along the
//! spokes. Row `i` is spoke `i` of the angular range; texel `j` of a row is the light ray at radial distance
//! `r_min + (j + ½)/steps · (r_max - r_min)` from the epipole. Each texel stores the secondary value of the
//! front and back hit on that light ray as versine β (= 1 − cos β; see [`crate::geometry::spoke_geometry`]),
//! `+∞` where the light ray meets no occluder (the paper's lit state).

use glam::Vec2;
use rayon::prelude::*;

use super::angular_range::{radial_range, AngularRange};
use crate::geometry::spoke_geometry::SpokeGeometry;
use crate::geometry::LightFrame;
use crate::shadow_map::ShadowMaps;

pub struct RadialShadowMap {
    pub spokes: u32,
    pub steps: u32,
    pub angular: AngularRange,
    /// `(r_min, r_max)` per spoke; equal values mark a spoke that misses the shadow map.
    pub radial_ranges: Vec<(f32, f32)>,
    /// versine β of the front hit per texel, row-major (`spokes × steps`).
    pub front: Vec<f32>,
    /// versine β of the back hit per texel (never below the front value).
    pub back: Vec<f32>,
}

/// Value stored where a light ray meets no occluder.
pub const NO_OCCLUDER: f32 = f32::INFINITY;

impl RadialShadowMap {
    pub fn build(
        light: &LightFrame,
        epi: &SpokeGeometry,
        maps: &ShadowMaps,
        angular: AngularRange,
        spokes: u32,
        steps: u32,
    ) -> Self {
        let table = spoke_table(epi, &angular, spokes);
        let radial_ranges: Vec<(f32, f32)> = table.iter().map(|s| (s[0], s[1])).collect();
        let n = spokes as usize * steps as usize;
        let mut front = vec![NO_OCCLUDER; n];
        let mut back = vec![NO_OCCLUDER; n];
        front.par_chunks_mut(steps as usize).zip(back.par_chunks_mut(steps as usize)).enumerate().for_each(
            |(i, (front, back))| {
                let (r_min, r_max) = radial_ranges[i];
                if r_max <= r_min {
                    return;
                }
                let dir = Vec2::new(table[i][2], table[i][3]);
                for j in 0..steps as usize {
                    let r = r_min + (j as f32 + 0.5) / steps as f32 * (r_max - r_min);
                    let (f, b) = radial_texel(light, epi, maps, epi.epipole + r * dir);
                    front[j] = f;
                    back[j] = b;
                }
            },
        );
        Self { spokes, steps, angular, radial_ranges, front, back }
    }

    pub fn row(&self, spoke: u32) -> (&[f32], &[f32]) {
        let s = spoke as usize * self.steps as usize;
        let e = s + self.steps as usize;
        (&self.front[s..e], &self.back[s..e])
    }
}

/// Per spoke `[r_min, r_max, direction.x, direction.y]` (Section 3.2); `r_min = r_max = 0` marks a spoke
/// that misses the shadow map. The CPU and GPU radial maps both read this table.
pub fn spoke_table(epi: &SpokeGeometry, angular: &AngularRange, spokes: u32) -> Vec<[f32; 4]> {
    (0..spokes)
        .map(|i| {
            let a = angular.spoke_angle(i, spokes);
            let dir = Vec2::new(a.cos(), a.sin());
            let (r_min, r_max) = radial_range(epi.epipole, dir).unwrap_or((0.0, 0.0));
            [r_min, r_max, dir.x, dir.y]
        })
        .collect()
}

/// Front and back versine β of the light ray through shadow-map point `ndc`. The depth comes from the
/// nearest shadow-map texel, the direction from `ndc` itself, so that the point lies in the spoke's
/// epipolar plane. A missing or nearer back face gives no slack (back = front).
/// WGSL twin: `radial_texel` in radial_texel.wgsl.
pub fn radial_texel(light: &LightFrame, epi: &SpokeGeometry, maps: &ShadowMaps, ndc: Vec2) -> (f32, f32) {
    let Some((front, back)) = maps.sample(ndc) else { return (NO_OCCLUDER, NO_OCCLUDER) };
    if !front.is_finite() {
        return (NO_OCCLUDER, NO_OCCLUDER);
    }
    let (origin, dir) = light.light_ray_through_ndc(ndc);
    let front_v = epi.point_versine(origin + front * dir);
    let back_v =
        if back.is_finite() && back > front { epi.point_versine(origin + back * dir).max(front_v) } else { front_v };
    (front_v, back_v)
}
