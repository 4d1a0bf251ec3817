// radial_map.wgsl — paper Section 3.3: the shadow maps re-sampled along the spokes. One invocation per
// texel (x: texel along the spoke, y: spoke); each stores (front, back) versine beta (radial_texel.wgsl).

@group(0) @binding(0) var<uniform> frame: FrameUniforms;
@group(0) @binding(1) var front_map: texture_2d<f32>;
@group(0) @binding(2) var back_map: texture_2d<f32>;
// per spoke: r_min, r_max, direction (unit, NDC)
@group(0) @binding(3) var<storage, read> spokes: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read_write> radial_map: array<vec2<f32>>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let j = gid.x;
    let i = gid.y;
    if (j >= frame.steps || i >= frame.spokes) {
        return;
    }
    radial_map[i * frame.steps + j] = spoke_texel(spokes[i], j);
}
