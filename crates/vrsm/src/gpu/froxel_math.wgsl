// froxel_math.wgsl — the froxel grid's pure functions: where its slices lie in view depth and where each
// cell is sampled (twins of crate::froxel). FROXEL_DEPTH_SCALE is prepended from crate::froxel.

// The view depth of slice coordinate w (slice boundary k at w = k).
// twin: crate::froxel::froxel_depth
fn froxel_depth(z_min: f32, z_max: f32, slices: u32, w: f32) -> f32 {
    let octaves = log2(1.0 + FROXEL_DEPTH_SCALE);
    return z_min + (z_max - z_min) * (exp2(w / f32(slices) * octaves) - 1.0) / FROXEL_DEPTH_SCALE;
}

// The slice coordinate of view depth z, clamped to [0, slices].
// twin: crate::froxel::froxel_slice
fn froxel_slice(z_min: f32, z_max: f32, slices: u32, z: f32) -> f32 {
    let octaves = log2(1.0 + FROXEL_DEPTH_SCALE);
    let x = clamp((z - z_min) / (z_max - z_min), 0.0, 1.0);
    return clamp(log2(1.0 + FROXEL_DEPTH_SCALE * x) / octaves * f32(slices), 0.0, f32(slices));
}

// Where in its slice a cell is sampled, a fraction in [0, 1): interleaved gradient noise over the tiles,
// stepped by the golden ratio from slice to slice.
// twin: crate::froxel::froxel_jitter
fn froxel_jitter(column: u32, row: u32, slice: u32) -> f32 {
    return fract(march_jitter(vec2<u32>(column, row)) + 0.618034 * f32(slice));
}
