// radial_inscatter.wgsl — paper Section 3.5, Algorithm 1: per pixel, find the ray's spoke and versine, walk
// the spoke's segments over the ray's frustum- and depth-clipped range, and integrate every lit range
// exactly (twin of RadialFrame::inscatter and walk_segments). Rays without a usable spoke, and rays of
// overflowing spokes unless overflow = drop, are marched against the shadow map instead.

@group(0) @binding(0) var<uniform> frame: FrameUniforms;
@group(0) @binding(1) var front_map: texture_2d<f32>;
@group(0) @binding(2) var t_hit_map: texture_2d<f32>;
@group(0) @binding(3) var<storage, read> spokes: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> segments: array<vec2<f32>>;
@group(0) @binding(5) var<storage, read> counts: array<vec2<u32>>;
@group(0) @binding(6) var inscatter_out: texture_storage_2d<rgba32float, write>;
// [0]: segments walked, [1]: pixels marched instead
@group(0) @binding(7) var<storage, read_write> stats: array<atomic<u32>, 2>;

fn lit_range(s: RaySpoke, ray: vec2<f32>, spoke: vec4<f32>, a: f32, b: f32, t_min: f32, t_max: f32) -> f32 {
    let span = spoke.y - spoke.x;
    if (frame.radial.z == 1u) {
        return frame.medium.x * (b - a) * span * 2.0;
    }
    let ta = clamp(t_from_radial(s, spoke.x + a * span), t_min, t_max);
    let tb = clamp(t_from_radial(s, spoke.x + b * span), t_min, t_max);
    return inscatter_interval(frame_medium(frame), ray, min(ta, tb), max(ta, tb));
}

// Per-workgroup statistics, added to the global counters once per workgroup (not once per pixel).
var<workgroup> group_walked: atomic<u32>;
var<workgroup> group_marched: atomic<u32>;

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(local_invocation_index) local: u32) {
    if (local == 0u) {
        atomicStore(&group_walked, 0u);
        atomicStore(&group_marched, 0u);
    }
    workgroupBarrier();
    let counts_walked = shade(gid);
    atomicAdd(&group_walked, counts_walked.x);
    atomicAdd(&group_marched, counts_walked.y);
    workgroupBarrier();
    if (local == 0u) {
        atomicAdd(&stats[0], atomicLoad(&group_walked));
        atomicAdd(&stats[1], atomicLoad(&group_marched));
    }
}

// Shades one pixel; returns (segments walked, 1 if marched instead).
fn shade(gid: vec3<u32>) -> vec2<u32> {
    if (gid.x >= frame.sizes.x || gid.y >= frame.sizes.y) {
        return vec2<u32>(0u);
    }
    var walked = 0u;
    var marched = 0u;
    let r = pixel_ray(frame, gid.xy, textureLoad(t_hit_map, vec2<i32>(gid.xy), 0).r);
    let d = r.dir;
    let dir_clip = r.dir_clip;
    var value = 0.0;
    if (r.valid) {
        let t_min = r.t_min;
        let t_max = r.t_max;
        let ray = r.light;
        let s = ray_spoke(frame.eye_clip, frame.epipole_range.xy, dir_clip);
        var fallback = !s.valid;
        if (!fallback) {
            let i = spoke_index(frame.epipole_range.z, frame.epipole_range.w, s.angle, frame.radial.x);
            let spoke = spokes[i];
            let span = spoke.y - spoke.x;
            let count = counts[i];
            let capped = count.y > count.x;
            if (!(span > 0.0) || (capped && frame.radial.w == 0u)) {
                fallback = true;
            } else {
                let ua = (radial_from_t(s, t_min) - spoke.x) / span;
                let ub = (radial_from_t(s, t_max) - spoke.x) / span;
                let u0 = min(ua, ub);
                let u1 = max(ua, ub);
                let q = versine(frame.baseline.xyz, d);
                let base = i * frame.radial.y;
                var start = -NO_OCCLUDER;
                var open = false;
                var o = 0.0;
                var e = 0.0;
                for (var k = 0u; k < count.x; k++) {
                    let seg = segments[base + k];
                    let end = select(seg.x, NO_OCCLUDER, k + 1u == count.x && !capped);
                    if (end <= u0) {
                        start = end;
                        continue;
                    }
                    if (start >= u1) {
                        break;
                    }
                    walked += 1u;
                    let a = max(start, u0);
                    let b = min(end, u1);
                    if (q <= seg.y) {
                        if (open && e >= a) {
                            e = b;
                        } else {
                            if (open) {
                                value += lit_range(s, ray, spoke, o, e, t_min, t_max);
                            }
                            open = true;
                            o = a;
                            e = b;
                        }
                    } else if (open) {
                        value += lit_range(s, ray, spoke, o, e, t_min, t_max);
                        open = false;
                    }
                    start = end;
                }
                if (open) {
                    value += lit_range(s, ray, spoke, o, e, t_min, t_max);
                }
            }
        }
        if (fallback) {
            value = march(dir_clip, ray, t_min, t_max, frame.sizes.w);
            marched = 1u;
        }
    }
    textureStore(inscatter_out, vec2<i32>(gid.xy), vec4<f32>(value * frame.light_intensity.xyz, 1.0));
    return vec2<u32>(walked, marched);
}
