// fallback_march.wgsl — the radial method's fallback: the rays the spoke_inscatter pass could not walk
// (no usable spoke, or a capped spoke) are marched against the shadow map here, in a dispatch sized on the
// GPU by the pass that filled their list (twin of the CPU's fallback to traditional::march).

@group(0) @binding(0) var<uniform> frame: FrameUniforms;
@group(0) @binding(1) var front_map: texture_2d<f32>;
@group(0) @binding(2) var t_hit_map: texture_2d<f32>;
@group(0) @binding(3) var<storage, read> march_list: MarchList;
@group(0) @binding(4) var inscatter_out: texture_storage_2d<rgba32float, write>;
@group(0) @binding(5) var front_sampler: sampler;

// Read only: the list is also this dispatch's indirect argument (`groups`, written by the pass that filled
// it, list_workgroups in shared.wgsl).
struct MarchList {
    count: u32,
    groups: array<u32, 3>,
    // x | y << 16
    pixels: array<u32>,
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
    let value = march(r, frame.steps, 0.5);
    store_inscatter(vec2<i32>(pixel), value * frame.light_intensity);
}
