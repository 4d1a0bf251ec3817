// radial_inscatter.wgsl — paper Section 3.5, Algorithm 1: per pixel, find the ray's spoke and versine, walk
// the spoke's segments over the ray's frustum- and depth-clipped range, and integrate every lit range
// exactly (twin of RadialFrame::inscatter). Rays without a usable spoke, and rays of overflowing spokes
// unless DROP_OVERFLOW, are marched against the shadow map instead.

// Algorithm 1's weighting sigma_s * l * r_diff * 2 instead of the exact integral (--integrator paper).
override PAPER_INTEGRATOR: bool = false;
// Leave an overflowing spoke dark past its last segment instead of marching its rays (--overflow drop).
override DROP_OVERFLOW: bool = false;

@group(0) @binding(0) var<uniform> frame: FrameUniforms;
@group(0) @binding(1) var front_map: texture_2d<f32>;
@group(0) @binding(2) var t_hit_map: texture_2d<f32>;
// per spoke: r_min, r_max, direction (unit, NDC)
@group(0) @binding(3) var<storage, read> spokes: array<vec4<f32>>;
// per segment: end (fraction of the radial range), versine (NO_OCCLUDER: lit)
@group(0) @binding(4) var<storage, read> segments: array<vec2<f32>>;
// per spoke: stored, needed
@group(0) @binding(5) var<storage, read> counts: array<vec2<u32>>;
@group(0) @binding(6) var inscatter_out: texture_storage_2d<rgba32float, write>;
// segments walked, rays marched instead
@group(0) @binding(7) var<storage, read_write> stats: array<atomic<u32>, 2>;

struct LitContext {
    spoke: RaySpoke,
    light: vec2<f32>,
    // r_min, r_max, direction of the spoke
    range: vec4<f32>,
    t_min: f32,
    t_max: f32,
}

// In-scatter over the lit fractions [a, b] of the spoke's radial range.
fn lit_range(ctx: LitContext, a: f32, b: f32) -> f32 {
    let span = ctx.range.y - ctx.range.x;
    if (PAPER_INTEGRATOR) {
        return frame.sigma_s * (b - a) * span * 2.0;
    }
    let ta = clamp(t_from_radial(ctx.spoke, ctx.range.x + a * span), ctx.t_min, ctx.t_max);
    let tb = clamp(t_from_radial(ctx.spoke, ctx.range.x + b * span), ctx.t_min, ctx.t_max);
    return inscatter_interval(frame_medium(frame), ctx.light, min(ta, tb), max(ta, tb));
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
    if (gid.x < frame.width && gid.y < frame.height) {
        let r = primary_ray(frame, pixel_ray(frame, gid.xy), textureLoad(t_hit_map, vec2<i32>(gid.xy), 0).r);
        let p = inscatter(r);
        textureStore(inscatter_out, vec2<i32>(gid.xy), vec4<f32>(p.value * frame.light_intensity, 1.0));
        atomicAdd(&group_walked, p.walked);
        atomicAdd(&group_marched, select(0u, 1u, p.fell_back));
    }
    workgroupBarrier();
    if (local == 0u) {
        atomicAdd(&stats[0], atomicLoad(&group_walked));
        atomicAdd(&stats[1], atomicLoad(&group_marched));
    }
}

// Twin of PixelInscatter.
struct PixelInscatter {
    value: f32,
    walked: u32,
    fell_back: bool,
}

// In-scatter per unit intensity along one primary ray (twin of RadialFrame::inscatter).
fn inscatter(r: PrimaryRay) -> PixelInscatter {
    var p = PixelInscatter(0.0, 0u, false);
    if (!r.valid) {
        return p;
    }
    let s = ray_spoke(frame.eye_clip, frame.epipole, r.dir_clip);
    var fallback = !s.valid;
    if (!fallback) {
        let i = spoke_index(frame.angular_start, frame.angular_width, s.angle, frame.spokes);
        let range = spokes[i];
        let span = range.y - range.x;
        let count = counts[i];
        let capped = count.y > count.x;
        if (!(span > 0.0) || (capped && !DROP_OVERFLOW)) {
            fallback = true;
        } else {
            let ua = (radial_from_t(s, r.t_min) - range.x) / span;
            let ub = (radial_from_t(s, r.t_max) - range.x) / span;
            let ctx = LitContext(s, r.light, range, r.t_min, r.t_max);
            let w = walk_segments(
                i * frame.max_segments, count.x, capped, min(ua, ub), max(ua, ub), versine(frame.baseline, r.dir), ctx);
            p.value = w.value;
            p.walked = w.visited;
        }
    }
    if (fallback) {
        p.value = march(r.dir_clip, r.light, r.t_min, r.t_max, frame.steps);
        p.fell_back = true;
    }
    return p;
}
