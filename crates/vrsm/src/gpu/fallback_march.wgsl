// fallback_march.wgsl — the radial method's fallback: the rays the spoke_inscatter pass could not walk
// (no usable spoke, or a capped spoke) are marched against the shadow map here, in a dispatch sized on the
// GPU by the length of their list (twin of the CPU's fallback to traditional::march).

@group(0) @binding(0) var<uniform> frame: FrameUniforms;
@group(0) @binding(1) var front_map: texture_2d<f32>;
@group(0) @binding(2) var t_hit_map: texture_2d<f32>;
@group(0) @binding(3) var<storage, read> march_list: MarchList;
@group(0) @binding(4) var inscatter_out: texture_storage_2d<rgba32float, write>;
@group(0) @binding(5) var front_sampler: sampler;
// dispatch_size's own group (the dispatch buffer is the march's indirect argument, so the march may not
// bind it)
@group(1) @binding(0) var<storage, read> size_list: MarchList;
// x, y, z workgroups of the indirect dispatch
@group(1) @binding(1) var<storage, read_write> workgroups_out: array<u32, 3>;

struct MarchList {
    count: u32,
    // x | y << 16
    pixels: array<u32>,
}

// One invocation: the workgroups for the list.
@compute @workgroup_size(1)
fn dispatch_size() {
    let groups = list_workgroups(size_list.count);
    workgroups_out[0] = groups.x;
    workgroups_out[1] = groups.y;
    workgroups_out[2] = groups.z;
}

@compute @workgroup_size(64)
fn main(@builtin(workgroup_id) wg: vec3<u32>, @builtin(local_invocation_index) local: u32) {
    let index = list_index(wg, local);
    if (index >= march_list.count) {
        return;
    }
    let packed = march_list.pixels[index];
    let pixel = vec2<u32>(packed & 0xffffu, packed >> 16u);
    let r = primary_ray(frame, pixel_ray(frame, pixel), textureLoad(t_hit_map, vec2<i32>(pixel), 0).r);
    let value = march(r, frame.steps);
    textureStore(inscatter_out, vec2<i32>(pixel), target_texel(value * frame.light_intensity));
}
