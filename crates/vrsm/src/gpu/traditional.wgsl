// traditional.wgsl — paper Section 4: per pixel, the frustum- and depth-clipped ray march with
// `steps` samples against the front-face shadow map (twin of traditional::march); with MARCH_JITTERED,
// the jittered method's march.

@group(0) @binding(0) var<uniform> frame: FrameUniforms;
@group(0) @binding(1) var front_map: texture_2d<f32>;
@group(0) @binding(2) var t_hit_map: texture_2d<f32>;
@group(0) @binding(3) var inscatter_out: texture_storage_2d<rgba32float, write>;
// The jittered method: each pixel's samples at its own fraction of their steps (march_jitter), not the
// midpoint.
override MARCH_JITTERED: bool = false;
// Count the rays marched (the statistics); off where nobody reads them (the viewer).
override COUNT_STATS: bool = true;

// rays marched (each takes `steps` shadow-map reads)
@group(0) @binding(4) var<storage, read_write> stats: array<atomic<u32>, 1>;
@group(0) @binding(5) var front_sampler: sampler;

var<workgroup> group_marched: atomic<u32>;

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(local_invocation_index) local: u32) {
    if (local == 0u) {
        atomicStore(&group_marched, 0u);
    }
    workgroupBarrier();
    if (gid.x < frame.width && gid.y < frame.height) {
        let r = primary_ray(frame, pixel_ray(frame, gid.xy), textureLoad(t_hit_map, vec2<i32>(gid.xy), 0).r);
        var value = vec3<f32>(0.0);
        if (r.valid) {
            var start = 0.5;
            if (MARCH_JITTERED) {
                start = march_jitter(gid.xy);
            }
            value = march(r, frame.steps, start);
            if (COUNT_STATS) {
                atomicAdd(&group_marched, 1u);
            }
        }
        store_inscatter(vec2<i32>(gid.xy), value * frame.light_intensity);
    }
    workgroupBarrier();
    if (COUNT_STATS && local == 0u) {
        atomicAdd(&stats[0], atomicLoad(&group_marched));
    }
}
