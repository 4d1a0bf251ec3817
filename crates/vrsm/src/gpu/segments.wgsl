// segments.wgsl — paper Section 3.4: each spoke of the radial shadow map run-length encoded into shadow
// segments of constant versine, or two-angle segments (TWO_ANGLE, segment.wgsl), by one invocation per spoke
// as in the paper or by one workgroup per spoke (the `_wide` entry points; twin of
// spokes::segments::build_spoke_segments). Adaptive storage runs three entry points: `count` (segments
// each spoke needs), `scan` (an exclusive prefix sum over the counts in one workgroup: every spoke's
// offset, and whether it ends within the capacity; twin of spokes::segments::adaptive_layout) and `main`
// (every spoke that fits writes its segments at its offset). Fixed storage (the paper's) runs `main` only,
// with at most max_segments per spoke. With FROM_SHADOW_MAPS (the default) each texel is sampled straight
// from the shadow maps (radial_texel.wgsl) instead of being read from the radial map, which the frame then
// does not build.

// Adaptive storage (count, scan, main) instead of max_segments slots per spoke (main alone).
override ADAPTIVE: bool = true;
// Sample each spoke straight from the shadow maps instead of reading the radial map.
override FROM_SHADOW_MAPS: bool = true;

struct SegmentParams {
    // segments the buffer holds
    capacity: u32,
}

@group(0) @binding(0) var<uniform> frame: FrameUniforms;
@group(0) @binding(1) var<storage, read> spokes: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> radial_map: array<vec2<f32>>;
// per segment: end (fraction of the radial range), versine (NO_OCCLUDER: lit)
@group(0) @binding(3) var<storage, read_write> segments: array<f32>;
// per spoke: stored, needed
@group(0) @binding(4) var<storage, read_write> counts: array<vec2<u32>>;
// per spoke: first segment; [spokes]: the segments all spokes need
@group(0) @binding(5) var<storage, read_write> offsets: array<u32>;
@group(0) @binding(6) var<uniform> params: SegmentParams;
@group(0) @binding(7) var front_map: texture_2d<f32>;
@group(0) @binding(8) var back_map: texture_2d<f32>;

var<private> spoke_base: u32;
var<private> limit: u32;
var<private> stored: u32;
var<private> needed: u32;

// The run a segment is being built from (twin of spokes::segments::Run): lit texels, or texels with an
// occluder that some constant in [flat_lo, flat_hi] fits (flat_ok) or, for two-angle segments, that the
// line through line_pivot at the centre of texel line_first with any slope in [slope_lo, slope_hi] fits
// over every texel's footprint (line_ok).
struct Run {
    lit: bool,
    flat_ok: bool,
    flat_lo: f32,
    flat_hi: f32,
    line_ok: bool,
    line_first: u32,
    line_pivot: f32,
    slope_lo: f32,
    slope_hi: f32,
}

// Stands for an unbounded slope (CPU: ±∞); every real bound is far smaller.
const UNBOUNDED: f32 = 3.0e38;

// pivot + s·x within [front, back] (x ≠ 0) narrows the slopes s to this.
fn fit_offset(lo: f32, hi: f32, pivot: f32, x: f32, t: vec2<f32>) -> vec2<f32> {
    let a = (t.x - pivot) / x;
    let b = (t.y - pivot) / x;
    if (x > 0.0) {
        return vec2<f32>(max(lo, a), min(hi, b));
    }
    return vec2<f32>(max(lo, b), min(hi, a));
}

// Keeps the run's line within texel t over its whole footprint, d texels after the pivot: at both edges.
// twin: crate::spokes::segments::Line::fit_texel
fn fit_texel(run: ptr<function, Run>, d: f32, t: vec2<f32>) {
    let near = fit_offset((*run).slope_lo, (*run).slope_hi, (*run).line_pivot, d - 0.5, t);
    let far = fit_offset(near.x, near.y, (*run).line_pivot, d + 0.5, t);
    (*run).slope_lo = far.x;
    (*run).slope_hi = far.y;
}

// twin: crate::spokes::segments::Run::start
fn start_run(j: u32, t: vec2<f32>) -> Run {
    let lit = !(t.x < 1e38);
    var run = Run(lit, !lit, t.x, t.y, TWO_ANGLE && !lit, j, 0.5 * (t.x + t.y), -UNBOUNDED, UNBOUNDED);
    if (run.line_ok) {
        fit_texel(&run, 0.0, t);
    }
    return run;
}

// Extends the run by texel j; false (and the run unchanged) when the texel needs a new segment.
// twin: crate::spokes::segments::Run::extend
fn extend_run(run: ptr<function, Run>, j: u32, t: vec2<f32>) -> bool {
    let object = t.x < 1e38;
    if ((*run).lit || !object) {
        return (*run).lit && !object;
    }
    var next = *run;
    next.flat_lo = max(next.flat_lo, t.x);
    next.flat_hi = min(next.flat_hi, t.y);
    next.flat_ok = next.flat_ok && next.flat_lo <= next.flat_hi;
    if (next.line_ok) {
        fit_texel(&next, f32(j - next.line_first), t);
        next.line_ok = next.slope_lo <= next.slope_hi;
    }
    if (!next.flat_ok && !next.line_ok) {
        return false;
    }
    *run = next;
    return true;
}

// The slope kept for a finished two-angle run: the flattest admissible one.
// twin: crate::spokes::segments::two_angle_slope
fn two_angle_slope(lo: f32, hi: f32) -> f32 {
    return clamp(0.0, lo, hi);
}

// Writes the segment `run` ends as at texel boundary end_texel (constant where a constant fits).
fn push_segment(end_texel: u32, run: Run) {
    if (stored < limit) {
        var s = Segment(f32(end_texel) / f32(frame.steps), NO_OCCLUDER, 0.0);
        if (!run.lit) {
            if (run.flat_ok) {
                s.versine = 0.5 * (run.flat_lo + run.flat_hi);
            } else {
                let slope = two_angle_slope(run.slope_lo, run.slope_hi);
                let last = f32(end_texel - 1u - run.line_first);
                s.versine = run.line_pivot + slope * last + 0.5 * slope;
                s.slope = slope * f32(frame.steps);
            }
        }
        let at = (spoke_base + stored) * segment_words();
        segments[at] = s.end;
        segments[at + 1u] = s.versine;
        if (TWO_ANGLE) {
            segments[at + 2u] = s.slope;
        }
        stored += 1u;
    }
    needed += 1u;
}

// Texel j of spoke i (row = i * steps).
fn spoke_texel_of(spoke: vec4<f32>, row: u32, j: u32) -> vec2<f32> {
    if (FROM_SHADOW_MAPS) {
        return spoke_texel(spoke, j);
    }
    return radial_map[row + j];
}

// Adds texel j to the run, writing the segment it closes.
fn scan_texel(run: ptr<function, Run>, j: u32, t: vec2<f32>) {
    if (j == 0u) {
        *run = start_run(j, t);
    } else if (!extend_run(run, j, t)) {
        push_segment(j, *run);
        *run = start_run(j, t);
    }
}

// One invocation per spoke, as in the paper: encodes spoke i into at most `limit` segments from
// `spoke_base` on and counts what it needed.
// twin: crate::spokes::segments::build_spoke_segments
fn build_spoke_segments(i: u32) {
    stored = 0u;
    needed = 0u;
    let spoke = spokes[i];
    if (spoke.y > spoke.x) {
        var run: Run;
        for (var j = 0u; j < frame.steps; j++) {
            scan_texel(&run, j, spoke_texel_of(spoke, i * frame.steps, j));
        }
        push_segment(frame.steps, run);
    }
}

// One workgroup per spoke (count_wide, main_wide): the workgroup samples the spoke 64 texels at a time into
// workgroup memory, the costly part, and invocation 0 runs the same greedy scan over them, so the
// segments are those of build_spoke_segments. Call in uniform control flow; only invocation 0's
// stored/needed are meaningful.
const SPOKE_CHUNK: u32 = 64u;
var<workgroup> chunk: array<vec2<f32>, 64>;

fn build_spoke_segments_wide(i: u32, local: u32) {
    stored = 0u;
    needed = 0u;
    let spoke = spokes[i];
    let occupied = spoke.y > spoke.x;
    let steps = frame.steps;
    var run: Run;
    for (var first = 0u; first < steps; first += SPOKE_CHUNK) {
        let j = first + local;
        if (occupied && j < steps) {
            chunk[local] = spoke_texel_of(spoke, i * steps, j);
        }
        workgroupBarrier();
        if (occupied && local == 0u) {
            for (var k = 0u; k < min(SPOKE_CHUNK, steps - first); k++) {
                scan_texel(&run, first + k, chunk[k]);
            }
        }
        workgroupBarrier();
    }
    if (occupied && local == 0u) {
        push_segment(steps, run);
    }
}

// Workgroups per row of the grid of count_wide and main_wide (wgpu allows 65535 per dimension).
const SPOKE_GRID_X: u32 = 32768u;

@compute @workgroup_size(64)
fn count(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i < frame.spokes) {
        spoke_base = 0u;
        limit = 0u;
        build_spoke_segments(i);
        counts[i] = vec2<u32>(0u, needed);
    }
}

@compute @workgroup_size(64)
fn count_wide(@builtin(workgroup_id) wid: vec3<u32>, @builtin(local_invocation_index) local: u32) {
    let i = wid.x + wid.y * SPOKE_GRID_X;
    if (i < frame.spokes) {
        spoke_base = 0u;
        limit = 0u;
        build_spoke_segments_wide(i, local);
        if (local == 0u) {
            counts[i] = vec2<u32>(0u, needed);
        }
    }
}

const SCAN_THREADS: u32 = 256u;
var<workgroup> partial: array<u32, 256>;

// twin: crate::spokes::segments::adaptive_layout
@compute @workgroup_size(256)
fn scan(@builtin(local_invocation_index) t: u32) {
    let n = frame.spokes;
    let per = (n + SCAN_THREADS - 1u) / SCAN_THREADS;
    let begin = min(t * per, n);
    let end = min(begin + per, n);
    var sum = 0u;
    for (var i = begin; i < end; i++) {
        sum += counts[i].y;
    }
    partial[t] = sum;
    workgroupBarrier();
    // Hillis–Steele inclusive scan of the 256 partial sums.
    for (var d = 1u; d < SCAN_THREADS; d *= 2u) {
        let v = select(0u, partial[max(t, d) - d], t >= d);
        workgroupBarrier();
        partial[t] += v;
        workgroupBarrier();
    }
    var offset = partial[t] - sum;
    for (var i = begin; i < end; i++) {
        let need = counts[i].y;
        offsets[i] = offset;
        counts[i].x = select(0u, need, offset + need <= params.capacity);
        offset += need;
    }
    if (t == SCAN_THREADS - 1u) {
        offsets[n] = partial[t];
    }
}

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= frame.spokes) {
        return;
    }
    if (ADAPTIVE) {
        let fits = counts[i].x;
        if (fits > 0u) {
            spoke_base = offsets[i];
            limit = fits;
            build_spoke_segments(i);
        }
    } else {
        spoke_base = i * frame.max_segments;
        limit = frame.max_segments;
        build_spoke_segments(i);
        counts[i] = vec2<u32>(stored, needed);
        offsets[i] = spoke_base;
    }
}

// Whether spoke i fits, broadcast to the workgroup so that its build stays in uniform control flow.
var<workgroup> spoke_fits: u32;

@compute @workgroup_size(64)
fn main_wide(@builtin(workgroup_id) wid: vec3<u32>, @builtin(local_invocation_index) local: u32) {
    let i = wid.x + wid.y * SPOKE_GRID_X;
    if (i >= frame.spokes) {
        return;
    }
    if (ADAPTIVE) {
        if (local == 0u) {
            spoke_fits = counts[i].x;
        }
        let fits = workgroupUniformLoad(&spoke_fits);
        if (fits > 0u) {
            spoke_base = offsets[i];
            limit = fits;
            build_spoke_segments_wide(i, local);
        }
    } else {
        spoke_base = i * frame.max_segments;
        limit = frame.max_segments;
        build_spoke_segments_wide(i, local);
        if (local == 0u) {
            counts[i] = vec2<u32>(stored, needed);
            offsets[i] = spoke_base;
        }
    }
}
