// radial_map.wgsl — paper Section 3.3: the shadow maps re-sampled along the spokes. One invocation per
// texel; each stores (front, back) versine beta (radial_texel.wgsl). Spoke-major (texel j of spoke i at
// i * steps + j, x: texel along the spoke) for the segments pass, which builds a spoke's segments with a
// workgroup over its texels; texel-major (tree_layout.wgsl, x: spoke) for the min-max method, whose camera
// rays read neighbouring spokes.

// The map's layout.
override TEXEL_MAJOR: bool = false;

@group(0) @binding(0) var<uniform> frame: FrameUniforms;
@group(0) @binding(1) var front_map: texture_2d<f32>;
@group(0) @binding(2) var back_map: texture_2d<f32>;
// per spoke: r_min, r_max, direction (unit, NDC)
@group(0) @binding(3) var<storage, read> spokes: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read_write> radial_map: array<vec2<f32>>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    var i = gid.y;
    var j = gid.x;
    var at = i * frame.steps + j;
    if (TEXEL_MAJOR) {
        i = gid.x;
        j = gid.y;
        at = texel_major(i, j, frame.spokes);
    }
    if (j >= frame.steps || i >= frame.spokes) {
        return;
    }
    radial_map[at] = spoke_texel(spokes[i], j);
}
