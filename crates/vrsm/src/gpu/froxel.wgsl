// froxel.wgsl — the froxel method (crate::froxel): inject the in-scatter density into a camera-frustum
// grid, integrate each column front to back, and read the volume at each pixel's surface.

@group(0) @binding(0) var<uniform> frame: FrameUniforms;
@group(0) @binding(1) var<uniform> grid: FroxelParams;
@group(0) @binding(2) var front_map: texture_2d<f32>;
@group(0) @binding(3) var t_hit_map: texture_2d<f32>;
// Per cell (slice by slice, row-major): the density after `inject`, the in-scatter to the slice's far
// boundary after `integrate` (xyz).
@group(0) @binding(4) var<storage, read_write> cells: array<vec4<f32>>;
@group(0) @binding(5) var inscatter_out: texture_storage_2d<rgba32float, write>;

fn cell_index(column: u32, row: u32, slice: u32) -> u32 {
    return (slice * grid.rows + row) * grid.columns + column;
}

// The unit direction through the centre of tile (column, row).
fn tile_ray(column: u32, row: u32) -> vec3<f32> {
    let x = (f32(column) + 0.5) * f32(frame.width) / f32(grid.columns);
    let y = (f32(row) + 0.5) * f32(frame.height) / f32(grid.rows);
    return ray_through(frame, x, y);
}

// The in-scatter density per unit emission at p seen along dir, with the shadow map's 2x2 PCF visibility.
// twin: crate::froxel::froxel_density
fn froxel_density(p: vec3<f32>, dir: vec3<f32>) -> vec3<f32> {
    let v = shadow_visibility(p, 0.0);
    if (v == 0.0) {
        return vec3<f32>(0.0);
    }
    let path = max(light_path(frame, p), 0.0);
    let weight = phase_hg(dot(to_light(frame, p), dir), frame.g) * light_spreading(frame, p) * v;
    // A grey medium takes one exponential, not three.
    if (COLOURED_MEDIUM) {
        return frame.sigma_s * frame_transmittance(frame, path) * weight;
    }
    return vec3<f32>(frame.sigma_s.x * exp(-(frame.sigma_s.x + frame.sigma_a.x) * path) * weight);
}

// One slice of length dt of a column: its transmittance exp(-sigma_t dt) and chi(sigma_t dt) =
// (1 - exp(-x)) / x, which shares that exponential (exp_ratio's series where x is small); per channel, or
// the first channel's for a grey medium.
fn froxel_slice_step(sigma_t: vec3<f32>, dt: f32) -> array<vec3<f32>, 2> {
    let x = sigma_t * dt;
    if (!COLOURED_MEDIUM) {
        let e = exp(-x.x);
        var chi = (1.0 - e) / x.x;
        if (abs(x.x) < 0.1) {
            chi = exp_ratio(x.x);
        }
        return array<vec3<f32>, 2>(vec3<f32>(e), vec3<f32>(chi));
    }
    let e = exp(-x);
    var chi = (vec3<f32>(1.0) - e) / x;
    for (var c = 0u; c < 3u; c++) {
        if (abs(x[c]) < 0.1) {
            chi[c] = exp_ratio(x[c]);
        }
    }
    return array<vec3<f32>, 2>(e, chi);
}

// Pass 1: one invocation per cell.
@compute @workgroup_size(8, 8, 1)
fn inject(@builtin(global_invocation_id) gid: vec3<u32>) {
    if (gid.x >= grid.columns || gid.y >= grid.rows || gid.z >= grid.slices) {
        return;
    }
    let dir = tile_ray(gid.x, gid.y);
    let w = f32(gid.z) + froxel_jitter(gid.x, gid.y, gid.z);
    let z = froxel_depth(grid.z_min, grid.z_max, grid.slices, w);
    let p = frame.eye + (z / dot(dir, frame.camera_forward)) * dir;
    cells[cell_index(gid.x, gid.y, gid.z)] = vec4<f32>(froxel_density(p, dir), 0.0);
}

// Pass 2: one invocation per column, front to back, as crate::froxel::integrate_column.
@compute @workgroup_size(8, 8, 1)
fn integrate(@builtin(global_invocation_id) gid: vec3<u32>) {
    if (gid.x >= grid.columns || gid.y >= grid.rows) {
        return;
    }
    let cos = dot(tile_ray(gid.x, gid.y), frame.camera_forward);
    let sigma_t = frame.sigma_s + frame.sigma_a;
    var t = grid.z_min / cos;
    var transmitted = frame_transmittance(frame, t);
    var sum = vec3<f32>(0.0);
    for (var s = 0u; s < grid.slices; s++) {
        let t_next = froxel_depth(grid.z_min, grid.z_max, grid.slices, f32(s + 1u)) / cos;
        let dt = t_next - t;
        let step = froxel_slice_step(sigma_t, dt);
        let i = cell_index(gid.x, gid.y, s);
        sum += transmitted * cells[i].xyz * dt * step[1];
        transmitted *= step[0];
        cells[i] = vec4<f32>(sum, 0.0);
        t = t_next;
    }
}

// The in-scatter at slice boundary b of column (c, r): 0 at the first, then the slices' sums.
fn froxel_boundary(c: u32, r: u32, b: u32) -> vec3<f32> {
    if (b == 0u) {
        return vec3<f32>(0.0);
    }
    return cells[cell_index(c, r, b - 1u)].xyz;
}

// The integrated volume at a pixel's surface (t_hit along dir through film point xy): bilinear between
// tile centres, linear between slice boundaries.
// twin: crate::froxel::froxel_apply
fn froxel_apply(xy: vec2<f32>, dir: vec3<f32>, t_hit: f32) -> vec3<f32> {
    let z = t_hit * dot(dir, frame.camera_forward);
    let w = froxel_slice(grid.z_min, grid.z_max, grid.slices, z);
    let s0 = min(u32(floor(w)), grid.slices - 1u);
    let fs = w - f32(s0);
    let u = clamp(xy.x / f32(frame.width) * f32(grid.columns) - 0.5, 0.0, f32(grid.columns - 1u));
    let v = clamp(xy.y / f32(frame.height) * f32(grid.rows) - 0.5, 0.0, f32(grid.rows - 1u));
    let c0 = u32(floor(u));
    let r0 = u32(floor(v));
    let c1 = min(c0 + 1u, grid.columns - 1u);
    let r1 = min(r0 + 1u, grid.rows - 1u);
    let fu = u - f32(c0);
    let fv = v - f32(r0);
    let a00 = froxel_boundary(c0, r0, s0) * (1.0 - fs) + froxel_boundary(c0, r0, s0 + 1u) * fs;
    let a10 = froxel_boundary(c1, r0, s0) * (1.0 - fs) + froxel_boundary(c1, r0, s0 + 1u) * fs;
    let a01 = froxel_boundary(c0, r1, s0) * (1.0 - fs) + froxel_boundary(c0, r1, s0 + 1u) * fs;
    let a11 = froxel_boundary(c1, r1, s0) * (1.0 - fs) + froxel_boundary(c1, r1, s0 + 1u) * fs;
    let top = a00 * (1.0 - fu) + a10 * fu;
    let bottom = a01 * (1.0 - fu) + a11 * fu;
    return top * (1.0 - fv) + bottom * fv;
}

// Pass 3: one invocation per pixel.
@compute @workgroup_size(8, 8, 1)
fn apply(@builtin(global_invocation_id) gid: vec3<u32>) {
    if (gid.x >= frame.width || gid.y >= frame.height) {
        return;
    }
    let t_hit = textureLoad(t_hit_map, vec2<i32>(gid.xy), 0).r;
    let value = froxel_apply(vec2<f32>(gid.xy) + vec2<f32>(0.5), pixel_ray(frame, gid.xy), t_hit);
    store_inscatter(vec2<i32>(gid.xy), value * frame.light_intensity);
}
