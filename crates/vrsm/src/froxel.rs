//! The `froxel` method: volumetric fog as engines ship it (Wronski 2014, "Volumetric fog: unified
//! compute shader based solution to atmospheric scattering"; Hillaire 2015, "Physically based and unified
//! volumetric rendering in Frostbite"), a rival that costs the same at any step count.
//!
//! The camera's frustum is cut into a grid of cells ("froxels"): `columns × rows` screen tiles and
//! `slices` depth slices, exponentially spaced in view depth so that near slices are thin. Three passes:
//!
//! 1. **Inject** ([`inject_cell`]): each cell evaluates the in-scatter density once, at a jittered depth
//!    inside it on its tile's centre ray, with the shadow map's visibility filtered over 2×2 texels (PCF).
//! 2. **Integrate** ([`integrate_column`]): each column of cells is integrated front to back along its
//!    centre ray, the density constant across a slice and the transmittance exact (Hillaire's
//!    energy-conserving step), into the in-scatter from the camera to each slice's far boundary.
//! 3. **Apply** ([`froxel_apply`]): each pixel reads that volume trilinearly at its surface's depth.
//!
//! The grid's depth range is fitted to the lit volume seen from the camera ([`FroxelGrid::fit`]: the
//! light's frustum or box, and its range), which engines leave to a fixed fog distance: no slice is spent
//! where no light is. Its artefacts are those of a grid: light leaks across occluders thinner than a cell
//! (one sample per cell, PCF over a texel), shaft edges are blurred over a tile, and the in-scatter is
//! linear in depth within a slice (banding in depth). Medium, phase function and light kinds are every
//! other method's ([`crate::medium`], [`crate::geometry::LightFrame`]).

use glam::{Vec3, Vec4Swizzles};

use crate::geometry::{CameraFrame, LightFrame};
use crate::medium::{exp_ratio, phase_hg, transmittance, Medium};
use crate::shadow_map::ShadowMaps;

/// How fast the slices thicken with depth: slice boundary `w` (of `slices`) lies at
/// `z_min + (z_max − z_min) · (2^(w/slices · log2(1 + K)) − 1) / K`, so the last slice is
/// `(1 + K)^(1 − 1/slices)` times as thick as the first (at 64 slices, 0.28 % of the range first, 4.6 %
/// last).
pub const FROXEL_DEPTH_SCALE: f32 = 16.0;

/// The grid's size for callers without a view: Wronski's 160 × 90 × 64, 12-pixel tiles at 1080p.
pub const DEFAULT_FROXEL_GRID: [u32; 3] = [160, 90, 64];

/// Pixels across a tile of the grid chosen from the image ([`view_grid`]): Wronski's 160 × 90 at 1080p
/// (Unreal's default is 16, Frostbite's 8).
pub const FROXEL_TILE_PIXELS: u32 = 12;

/// Depth slices of the grid chosen from the image: Wronski's and Unreal's 64.
pub const FROXEL_SLICES: u32 = 64;

/// The grid of an image of `width × height`, as engines size it: tiles of [`FROXEL_TILE_PIXELS`] pixels
/// and [`FROXEL_SLICES`] slices (160 × 90 × 64 at 1920 × 1080).
pub fn view_grid(width: u32, height: u32) -> [u32; 3] {
    [width.div_ceil(FROXEL_TILE_PIXELS), height.div_ceil(FROXEL_TILE_PIXELS), FROXEL_SLICES]
}

/// Most cells in a grid: each takes 16 bytes, and WebGPU binds at most 128 MiB in one storage buffer.
pub const MAX_FROXEL_CELLS: u64 = 1 << 23;

/// Most tiles or slices along one axis of the grid.
pub const MAX_FROXEL_AXIS: u32 = 2048;

/// A froxel grid in a frame: its size and the view depths its slices span.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FroxelGrid {
    /// Tiles across and down the image, and depth slices.
    pub columns: u32,
    pub rows: u32,
    pub slices: u32,
    /// The view depths (along the camera's forward axis) of the first slice's near boundary and the last
    /// slice's far boundary.
    pub z_min: f32,
    pub z_max: f32,
}

impl FroxelGrid {
    /// The grid of size `[columns, rows, slices]` over the depths where `light` can light the medium seen
    /// by `camera`: the view depths of the lit volume's corners (a spot light's apex and far corners, a
    /// directional light's box), narrowed by the light's range, within `[0, far]`.
    pub fn fit(camera: &CameraFrame, light: &LightFrame, size: [u32; 3]) -> Self {
        let world_from_lit_clip = light.lit_clip_from_world.inverse();
        let depth = |p: Vec3| (p - camera.position).dot(camera.forward);
        // The apex (a directional light's near-face centre, inside its box) and the corners of the near
        // and far faces.
        let mut corners = vec![light.position];
        for z in [0.0, 1.0] {
            for (x, y) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
                let c = world_from_lit_clip * glam::Vec4::new(x, y, z, 1.0);
                corners.push(c.xyz() / c.w);
            }
        }
        let (mut lo, mut hi) = corners.iter().fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &p| {
            let z = depth(p);
            (lo.min(z), hi.max(z))
        });
        if let Some(range) = light.range {
            let z = depth(light.position);
            (lo, hi) = (lo.max(z - range), hi.min(z + range));
        }
        // A ray ends at `far`, so no depth beyond it is seen.
        let z_min = lo.clamp(0.0, camera.far);
        let z_max = hi.clamp(0.0, camera.far).max(z_min + 1e-6 * camera.far.max(1e-6));
        Self { columns: size[0], rows: size[1], slices: size[2], z_min, z_max }
    }

    /// Cells in the grid.
    pub fn cells(&self) -> u64 {
        self.columns as u64 * self.rows as u64 * self.slices as u64
    }

    /// Where cell `(column, row, slice)` lies in the grid's buffers: slice by slice, row-major in each, so
    /// that neighbouring invocations of every pass touch neighbouring cells.
    pub fn index(&self, column: u32, row: u32, slice: u32) -> usize {
        ((slice * self.rows + row) * self.columns + column) as usize
    }

    /// The film point (pixel units) at the centre of tile `(column, row)` of a `width × height` image.
    pub fn tile_centre(&self, column: u32, row: u32, width: u32, height: u32) -> (f32, f32) {
        (
            (column as f32 + 0.5) * width as f32 / self.columns as f32,
            (row as f32 + 0.5) * height as f32 / self.rows as f32,
        )
    }
}

/// The view depth of slice coordinate `w` (slice boundary `k` at `w = k`, `0 ≤ w ≤ slices`).
/// WGSL twin: `froxel_depth` in froxel_math.wgsl.
pub fn froxel_depth(z_min: f32, z_max: f32, slices: u32, w: f32) -> f32 {
    let octaves = (1.0 + FROXEL_DEPTH_SCALE).log2();
    z_min + (z_max - z_min) * ((w / slices as f32 * octaves).exp2() - 1.0) / FROXEL_DEPTH_SCALE
}

/// The slice coordinate of view depth `z`, the inverse of [`froxel_depth`], clamped to `[0, slices]`.
/// WGSL twin: `froxel_slice` in froxel_math.wgsl.
pub fn froxel_slice(z_min: f32, z_max: f32, slices: u32, z: f32) -> f32 {
    let octaves = (1.0 + FROXEL_DEPTH_SCALE).log2();
    let x = ((z - z_min) / (z_max - z_min)).clamp(0.0, 1.0);
    ((1.0 + FROXEL_DEPTH_SCALE * x).log2() / octaves * slices as f32).clamp(0.0, slices as f32)
}

/// Where in its slice cell `(column, row, slice)` is sampled, as a fraction of the slice in `[0, 1)`: a
/// fixed pattern (interleaved gradient noise over the tiles, stepped by the golden ratio from slice to
/// slice), so that neighbouring cells sample different depths and the images of both renderers agree.
/// WGSL twin: `froxel_jitter` in froxel_math.wgsl.
pub fn froxel_jitter(column: u32, row: u32, slice: u32) -> f32 {
    (crate::traditional::march_jitter(column, row) + 0.618_034 * slice as f32).fract()
}

/// The in-scatter density per unit emission, per channel, at `p` seen along unit direction `dir`:
/// `σ_s · T(light path) · phase · spreading · V`, with the shadow map's visibility `V` filtered over 2×2
/// texels ([`ShadowMaps::shadow_visibility`], no bias: a point of the medium does not shadow itself).
/// WGSL twin: `froxel_density` in froxel.wgsl.
pub fn froxel_density(light: &LightFrame, maps: &ShadowMaps, medium: &Medium, p: Vec3, dir: Vec3) -> Vec3 {
    let v = maps.shadow_visibility(light, p, 0.0);
    if v == 0.0 {
        return Vec3::ZERO;
    }
    let path = light.light_path(p).max(0.0);
    let weight = phase_hg(light.to_light(p).dot(dir), medium.g) * light.spreading(p) * v;
    medium.per_channel(|_, m| m.sigma_s * transmittance(m.sigma_t(), path)) * weight
}

/// Pass 1 for one cell: the density at its jittered depth on its tile's centre ray.
pub fn inject_cell(
    grid: &FroxelGrid,
    camera: &CameraFrame,
    light: &LightFrame,
    maps: &ShadowMaps,
    medium: &Medium,
    cell: (u32, u32, u32),
) -> Vec3 {
    let (column, row, slice) = cell;
    let (x, y) = grid.tile_centre(column, row, camera.width, camera.height);
    let dir = camera.ray_through(x, y);
    let z = froxel_depth(grid.z_min, grid.z_max, grid.slices, slice as f32 + froxel_jitter(column, row, slice));
    let p = camera.position + (z / dir.dot(camera.forward)) * dir;
    froxel_density(light, maps, medium, p, dir)
}

/// Pass 2 for one column: turns its cells' densities (`cells[slice]`, in place) into the in-scatter per
/// unit emission from the camera to each slice's far boundary, along the tile's centre ray: across a slice
/// of length `Δt` the density `S` is constant, so the slice adds `T · S · Δt · χ(σ_t Δt)` and its
/// transmittance is `exp(−σ_t Δt)` (Hillaire 2015), exactly; the medium before the first slice is
/// attenuating only.
pub fn integrate_column(
    grid: &FroxelGrid,
    camera: &CameraFrame,
    medium: &Medium,
    column: u32,
    row: u32,
    cells: &mut [Vec3],
) {
    let (x, y) = grid.tile_centre(column, row, camera.width, camera.height);
    let cos = camera.ray_through(x, y).dot(camera.forward);
    let sigma_t = medium.sigma_t();
    let mut t = grid.z_min / cos;
    let mut transmitted = medium.transmittance(t);
    let mut sum = Vec3::ZERO;
    for (slice, cell) in cells.iter_mut().enumerate() {
        let t_next = froxel_depth(grid.z_min, grid.z_max, grid.slices, slice as f32 + 1.0) / cos;
        let dt = t_next - t;
        // The slice's transmittance, and χ from the same exponential (its series where σ_t Δt is small).
        let x = sigma_t * dt;
        let e = medium.transmittance(dt);
        let chi = Vec3::from_array(std::array::from_fn(|c| match x[c].abs() < 0.1 {
            true => exp_ratio(x[c]),
            false => (1.0 - e[c]) / x[c],
        }));
        sum += transmitted * *cell * dt * chi;
        transmitted *= e;
        *cell = sum;
        t = t_next;
    }
}

/// Pass 3 for one pixel: the integrated volume (`integrated`, indexed by [`FroxelGrid::index`]) at the
/// pixel's surface, `t_hit` along unit direction `dir` through film point `(x, y)`: bilinear between the
/// four nearest tile centres, linear in the slice coordinate between slice boundaries (the first slice's
/// near boundary holds 0).
/// WGSL twin: `froxel_apply` in froxel.wgsl.
pub fn froxel_apply(
    grid: &FroxelGrid,
    camera: &CameraFrame,
    integrated: &[Vec3],
    x: f32,
    y: f32,
    dir: Vec3,
    t_hit: f32,
) -> Vec3 {
    let z = t_hit * dir.dot(camera.forward);
    let w = froxel_slice(grid.z_min, grid.z_max, grid.slices, z);
    let s0 = (w.floor() as u32).min(grid.slices - 1);
    let fs = w - s0 as f32;
    // Tile coordinates with the centres at whole numbers.
    let u = (x / camera.width as f32 * grid.columns as f32 - 0.5).clamp(0.0, (grid.columns - 1) as f32);
    let v = (y / camera.height as f32 * grid.rows as f32 - 0.5).clamp(0.0, (grid.rows - 1) as f32);
    let (c0, r0) = (u.floor() as u32, v.floor() as u32);
    let (c1, r1) = ((c0 + 1).min(grid.columns - 1), (r0 + 1).min(grid.rows - 1));
    let (fu, fv) = (u - c0 as f32, v - r0 as f32);
    // The in-scatter at a slice boundary of a column: 0 at the first, then the slices' sums.
    let boundary = |c: u32, r: u32, b: u32| if b == 0 { Vec3::ZERO } else { integrated[grid.index(c, r, b - 1)] };
    let at = |c: u32, r: u32| boundary(c, r, s0) * (1.0 - fs) + boundary(c, r, s0 + 1) * fs;
    let top = at(c0, r0) * (1.0 - fu) + at(c1, r0) * fu;
    let bottom = at(c0, r1) * (1.0 - fu) + at(c1, r1) * fu;
    top * (1.0 - fv) + bottom * fv
}

/// The whole method on the CPU: in-scatter per pixel, per unit emission, over the camera's `t_hit`.
pub fn render(
    grid: &FroxelGrid,
    camera: &CameraFrame,
    light: &LightFrame,
    maps: &ShadowMaps,
    medium: &Medium,
    t_hit: &[f32],
) -> Vec<Vec3> {
    use rayon::prelude::*;
    let (columns, rows) = (grid.columns as usize, grid.rows as usize);
    let slice_cells = columns * rows;
    // Injection, slice by slice.
    let mut cells = vec![Vec3::ZERO; grid.cells() as usize];
    cells.par_chunks_mut(slice_cells).enumerate().for_each(|(slice, cells)| {
        for (k, cell) in cells.iter_mut().enumerate() {
            let (column, row) = ((k % columns) as u32, (k / columns) as u32);
            *cell = inject_cell(grid, camera, light, maps, medium, (column, row, slice as u32));
        }
    });
    // Integration, column by column (gathered from the slice-major layout and scattered back).
    let integrated: Vec<Vec<Vec3>> = (0..slice_cells)
        .into_par_iter()
        .map(|k| {
            let (column, row) = ((k % columns) as u32, (k / columns) as u32);
            let mut column_cells: Vec<Vec3> = (0..grid.slices).map(|s| cells[grid.index(column, row, s)]).collect();
            integrate_column(grid, camera, medium, column, row, &mut column_cells);
            column_cells
        })
        .collect();
    for (k, column_cells) in integrated.iter().enumerate() {
        for (s, v) in column_cells.iter().enumerate() {
            cells[s * slice_cells + k] = *v;
        }
    }
    // Application, per pixel.
    let (width, height) = (camera.width, camera.height);
    (0..width as usize * height as usize)
        .into_par_iter()
        .map(|i| {
            let (px, py) = ((i % width as usize) as u32, (i / width as usize) as u32);
            let (x, y) = (px as f32 + 0.5, py as f32 + 0.5);
            froxel_apply(grid, camera, &cells, x, y, camera.pixel_ray(px, py), t_hit[i])
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_slice_of_a_depth_inverts_the_depth_of_a_slice() {
        let (z_min, z_max, slices) = (0.5, 40.0, 64);
        assert!((froxel_depth(z_min, z_max, slices, 0.0) - z_min).abs() < 1e-6);
        assert!((froxel_depth(z_min, z_max, slices, slices as f32) - z_max).abs() < 1e-4);
        let mut last = z_min;
        for k in 1..=slices * 4 {
            let w = k as f32 / 4.0;
            let z = froxel_depth(z_min, z_max, slices, w);
            assert!(z > last, "depths increase with the slice");
            last = z;
            assert!((froxel_slice(z_min, z_max, slices, z) - w).abs() < 1e-3, "{w}");
        }
        // Thin near slices, thick far ones: (1 + K)^(1 − 1/slices) times as thick.
        let first = froxel_depth(z_min, z_max, slices, 1.0) - z_min;
        let final_ = z_max - froxel_depth(z_min, z_max, slices, slices as f32 - 1.0);
        let ratio = (1.0 + FROXEL_DEPTH_SCALE).powf(1.0 - 1.0 / slices as f32);
        assert!((final_ / first - ratio).abs() < 1e-2 * ratio, "{} vs {ratio}", final_ / first);
        assert_eq!(froxel_slice(z_min, z_max, slices, -3.0), 0.0);
        assert_eq!(froxel_slice(z_min, z_max, slices, 1e9), slices as f32);
    }

    #[test]
    fn a_column_of_constant_density_integrates_exactly() {
        // A constant density S along the whole ray: the in-scatter to depth t is S (1 − e^{−σ_t t}) / σ_t
        // from the camera, less the part before z_min, whatever the slices.
        let camera = CameraFrame::new(&crate::scene::builtin::paper().camera);
        let medium = Medium::grey(0.08, 0.02, 0.3);
        let grid = FroxelGrid { columns: 4, rows: 3, slices: 32, z_min: 1.0, z_max: 30.0 };
        let s = Vec3::new(0.7, 0.7, 0.7);
        let mut cells = vec![s; 32];
        integrate_column(&grid, &camera, &medium, 1, 2, &mut cells);
        let (x, y) = grid.tile_centre(1, 2, camera.width, camera.height);
        let cos = camera.ray_through(x, y).dot(camera.forward);
        let sigma_t = 0.1f32;
        let closed = |t: f32| s.x * (1.0 - (-sigma_t * t).exp()) / sigma_t;
        for (k, v) in cells.iter().enumerate() {
            let t = froxel_depth(1.0, 30.0, 32, k as f32 + 1.0) / cos;
            let want = closed(t) - closed(1.0 / cos);
            assert!((v.x - want).abs() <= 1e-5 * want.max(1.0), "slice {k}: {} vs {want}", v.x);
        }
    }

    #[test]
    fn the_view_grid_is_wronskis_at_1080p() {
        assert_eq!(view_grid(1920, 1080), DEFAULT_FROXEL_GRID);
        assert_eq!(view_grid(480, 270), [40, 23, 64]);
        assert_eq!(view_grid(1, 1), [1, 1, 64]);
    }

    #[test]
    fn the_jitter_stays_in_its_slice_and_varies_between_cells() {
        let mut distinct = std::collections::BTreeSet::new();
        for s in 0..8 {
            for c in 0..8 {
                let j = froxel_jitter(c, 3, s);
                assert!((0.0..1.0).contains(&j));
                distinct.insert((j * 1000.0) as u32);
            }
        }
        assert!(distinct.len() > 48, "{} distinct jitters of 64", distinct.len());
    }
}
