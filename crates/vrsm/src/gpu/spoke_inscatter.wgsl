// spoke_inscatter.wgsl — paper Section 3.5, Algorithm 1: per pixel, find the ray's spoke and versine and
// walk the spoke's segments (spoke_segments.wgsl) or descend its min-max tree (spoke_tree.wgsl) over the
// ray's frustum- and depth-clipped range; each lit range is the difference of two tabulated tails (twin of
// SpokeFrame::inscatter). Rays that must be marched (no usable
// spoke, or a capped spoke unless DROP_OVERFLOW) are appended to `march_list` and marched by the
// fallback_march pass, so that no lane group waits for one lane's march.

// Algorithm 1's weighting sigma_s * l * r_diff * 2 instead of the exact integral (--integrator paper).
override PAPER_INTEGRATOR: bool = false;
// Count the segments read (the statistics); off where nobody reads them (the viewer).
override COUNT_STATS: bool = true;

@group(0) @binding(0) var<uniform> frame: FrameUniforms;
@group(0) @binding(1) var t_hit_map: texture_2d<f32>;
// per spoke: r_min, r_max, direction (unit, NDC)
@group(0) @binding(2) var<storage, read> spokes: array<vec4<f32>>;
// bindings 3-5: the spoke's shadow data (spoke_segments.wgsl or spoke_tree.wgsl)
@group(0) @binding(6) var<storage, read> airlight: array<f32>;
@group(0) @binding(7) var inscatter_out: texture_storage_2d<rgba32float, write>;
// shadow reads of the walks (segments or tree nodes)
@group(0) @binding(8) var<storage, read_write> stats: array<atomic<u32>, 1>;
@group(0) @binding(9) var<storage, read_write> march_list: MarchList;

struct MarchList {
    count: atomic<u32>,
    // the fallback march's indirect dispatch (list_workgroups)
    groups: array<atomic<u32>, 3>,
    // x | y << 16
    pixels: array<u32>,
}

struct WalkContext {
    spoke: RaySpoke,
    channels: Medium,
    tails: TailRays,
    // r_min, span of the spoke's radial range
    r_min: f32,
    span: f32,
    t_min: f32,
    t_max: f32,
    ray: PrimaryRay,
}

// The tail of the in-scatter from fraction u of the radial range on (or the paper's weighting).
fn boundary(ctx: WalkContext, u: f32) -> vec3<f32> {
    if (PAPER_INTEGRATOR) {
        return -frame.sigma_s * 2.0 * ctx.span * u;
    }
    let t = clamp(t_from_radial(ctx.spoke, ctx.r_min + u * ctx.span), ctx.t_min, ctx.t_max);
    return cone_tail_rgb(ctx.channels, ctx.ray, ctx.tails, t);
}

// Per-workgroup statistics, added to the global counter once per workgroup (not once per pixel).
var<workgroup> group_reads: atomic<u32>;
// The workgroup's pixels to march, appended to the list with one global atomic per workgroup.
var<workgroup> group_marched: atomic<u32>;
var<workgroup> group_first: u32;

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(local_invocation_index) local: u32) {
    if (local == 0u) {
        atomicStore(&group_reads, 0u);
        atomicStore(&group_marched, 0u);
    }
    workgroupBarrier();
    var slot = NO_SLOT;
    if (gid.x < frame.width && gid.y < frame.height) {
        let r = primary_ray(frame, pixel_ray(frame, gid.xy), textureLoad(t_hit_map, vec2<i32>(gid.xy), 0).r);
        let p = inscatter(r);
        if (p.fell_back) {
            slot = atomicAdd(&group_marched, 1u);
        } else {
            textureStore(inscatter_out, vec2<i32>(gid.xy), target_texel(p.value * frame.light_intensity));
        }
        if (COUNT_STATS) {
            atomicAdd(&group_reads, p.reads);
        }
    }
    workgroupBarrier();
    if (local == 0u) {
        let marched = atomicLoad(&group_marched);
        if (marched > 0u) {
            group_first = atomicAdd(&march_list.count, marched);
            let groups = list_workgroups(group_first + marched);
            atomicMax(&march_list.groups[0], groups.x);
            atomicMax(&march_list.groups[1], groups.y);
            atomicMax(&march_list.groups[2], groups.z);
        }
        if (COUNT_STATS) {
            atomicAdd(&stats[0], atomicLoad(&group_reads));
        }
    }
    workgroupBarrier();
    if (slot != NO_SLOT) {
        march_list.pixels[group_first + slot] = gid.x | (gid.y << 16u);
    }
}

// Twin of PixelInscatter.
struct PixelInscatter {
    value: vec3<f32>,
    reads: u32,
    fell_back: bool,
}

// In-scatter per unit intensity along one primary ray; rays to be marched come back with fell_back set.
// twin: crate::spokes::SpokeFrame::inscatter
fn inscatter(r: PrimaryRay) -> PixelInscatter {
    var p = PixelInscatter(vec3<f32>(0.0), 0u, false);
    if (!r.valid) {
        return p;
    }
    let s = ray_spoke(frame.eye_clip, frame.epipole, r.dir_clip);
    if (!s.valid) {
        p.fell_back = true;
        return p;
    }
    let i = spoke_index(frame.angular_start, frame.angular_width, s.angle, frame.spokes);
    let range = spokes[i];
    let span = range.y - range.x;
    if (!(span > 0.0) || !spoke_walkable(i)) {
        p.fell_back = true;
        return p;
    }
    let ra = radial_from_t(s, r.t_min);
    let rb = radial_from_t(s, r.t_max);
    if (near_epipole(ra, rb, span, frame.steps)) {
        p.fell_back = true;
        return p;
    }
    let ua = (ra - range.x) / span;
    let ub = (rb - range.x) / span;
    let m = frame_medium(frame);
    let ctx = WalkContext(s, m, tail_rays(m, r.light), range.x, span, r.t_min, r.t_max, r);
    let q = versine(frame.baseline, r.dir);
    let w = walk_spoke(i, min(ua, ub), max(ua, ub), q, ctx);
    // Where t decreases with u (camera behind the light's plane) the tail differences change sign.
    p.value = select(w.value, -w.value, s.w_eye < 0.0 && !PAPER_INTEGRATOR);
    p.reads = w.reads;
    return p;
}
