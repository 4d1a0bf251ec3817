// spoke_inscatter.wgsl — paper Section 3.5, Algorithm 1: one primary ray's in-scatter by its spoke
// (`inscatter()`, twin of SpokeFrame::inscatter): find the ray's spoke and versine and walk the spoke's
// segments (spoke_segments.wgsl) or descend its min-max tree (spoke_tree.wgsl) over the ray's frustum- and
// depth-clipped range; each lit range is the difference of two tabulated tails. Rays that must be marched
// (no usable spoke, or a capped spoke unless DROP_OVERFLOW) come back with `fell_back` set, and their
// callers (the per-pixel pass, spoke_pixels.wgsl, and epipolar sampling) append them to `march_list`, for
// the fallback_march pass, so that no lane group waits for one lane's march.

// Algorithm 1's weighting sigma_s * l * r_diff * 2 instead of the exact integral (--integrator paper).
override PAPER_INTEGRATOR: bool = false;

@group(0) @binding(0) var<uniform> frame: FrameUniforms;
@group(0) @binding(1) var t_hit_map: texture_2d<f32>;
// per spoke: r_min, r_max, direction (unit, NDC)
@group(0) @binding(2) var<storage, read> spokes: array<vec4<f32>>;
@group(0) @binding(3) var airlight: texture_2d<f32>;
@group(0) @binding(4) var inscatter_out: texture_storage_2d<rgba32float, write>;
@group(0) @binding(5) var<storage, read_write> march_list: MarchList;
// group 1: the spoke's shadow data, declared by its piece (spoke_segments.wgsl, spoke_tree.wgsl)
// group 2: the including pass's own (spoke_pixels.wgsl's statistics, epipolar sampling's samples)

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
