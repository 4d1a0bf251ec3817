// segments.wgsl — paper Section 3.4: each spoke of the radial shadow map run-length encoded into shadow
// segments of constant versine, or two-angle segments (TWO_ANGLE, segment.wgsl). `parallel` (the default)
// builds a spoke with one workgroup of SPOKE_LANES invocations, each scanning a chunk of at most MAX_CHUNK
// texels, speculation repaired in rounds (the paper's second future-work item; twin of
// spokes::segments::build_spoke_segments_chunked, docs/design.md "Building a spoke in parallel"); `main`
// builds it with one invocation, as in the paper (twin of spokes::segments::build_spoke_segments). Both
// give the same segments in one dispatch. Adaptive storage: a spoke takes its range of the buffer with
// one atomic add on the total (offsets[spokes]; cleared before the pass) and stores its segments there
// if it ends within the capacity. Fixed storage (the paper's): max_segments slots per spoke. With
// FROM_SHADOW_MAPS (the default) each texel is sampled straight from the shadow maps (radial_texel.wgsl)
// instead of being read from the radial map, which the frame then does not build.

// Adaptive storage (a range of one buffer per spoke) instead of max_segments slots per spoke.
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
// per spoke: first segment; [spokes]: the segments all spokes need (adaptive storage: the allocator)
@group(0) @binding(5) var<storage, read_write> offsets: array<atomic<u32>>;
@group(0) @binding(6) var<uniform> params: SegmentParams;
@group(0) @binding(7) var front_map: texture_2d<f32>;
@group(0) @binding(8) var back_map: texture_2d<f32>;

// The spoke's first slot in `segments`, how many it may store there, and (sequential build) how many it
// has needed so far.
var<private> spoke_base: u32;
var<private> limit: u32;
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

// Writes segment `index` of the spoke (if it is within `limit`): the one `run` ends as at texel boundary
// end_texel (constant where a constant fits).
fn write_segment(index: u32, end_texel: u32, run: Run) {
    if (index >= limit) {
        return;
    }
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
    let at = (spoke_base + index) * segment_words();
    segments[at] = s.end;
    segments[at + 1u] = s.versine;
    if (TWO_ANGLE) {
        segments[at + 2u] = s.slope;
    }
}

// The sequential build's writer: the next segment, counted in `needed` and stored while within `limit`.
fn push_segment(end_texel: u32, run: Run) {
    write_segment(needed, end_texel, run);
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

// Where spoke i's segments go once it knows it needs `need`: its slots and how many it may store, and the
// (stored, needed) it reports. Fixed storage: its max_segments slots. Adaptive storage: a range taken by
// one atomic add on the total, all of it if it ends within the capacity, else none (the spoke is marched).
fn allocate(i: u32, need: u32) -> vec2<u32> {
    if (ADAPTIVE) {
        let base = atomicAdd(&offsets[frame.spokes], need);
        let fits = base + need <= params.capacity && base + need >= base;
        return vec2<u32>(base, select(0u, need, fits));
    }
    return vec2<u32>(i * frame.max_segments, frame.max_segments);
}

// One invocation per spoke, as in the paper: adaptive storage scans the spoke twice (count, then write).
@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= frame.spokes) {
        return;
    }
    if (ADAPTIVE) {
        spoke_base = 0u;
        limit = 0u;
        build_spoke_segments(i);
    } else {
        spoke_base = i * frame.max_segments;
        limit = frame.max_segments;
        build_spoke_segments(i);
    }
    let need = needed;
    let slots = allocate(i, need);
    if (ADAPTIVE && slots.y > 0u) {
        spoke_base = slots.x;
        limit = slots.y;
        build_spoke_segments(i);
    }
    counts[i] = vec2<u32>(min(need, slots.y), need);
    atomicStore(&offsets[i], slots.x);
}

// ---- The parallel build: one workgroup per spoke. ----

// Invocations per spoke, and the most texels one of them scans per window (SPOKE_LANES × MAX_CHUNK
// texels, the window, are sampled once into workgroup memory; twins of spokes::segments::SPOKE_LANES and
// MAX_CHUNK).
const SPOKE_LANES: u32 = 64u;
const MAX_CHUNK: u32 = 16u;
const WINDOW_TEXELS: u32 = 1024u;
// Workgroups per row of the grid (wgpu allows 65535 per dimension).
const SPOKE_GRID_X: u32 = 32768u;
// The identity of every lit run, and of "no run": a segment starts at the chunk's first texel.
const LIT_RUN: u32 = 0xffffffffu;
const NO_RUN: u32 = 0xfffffffeu;
const NO_CHUNK: u32 = 0xffffffffu;

// What the texels of a chunk do to a given run that enters it (twin of spokes::segments::ChunkBounds).
struct ChunkBounds {
    flat_lo: f32,
    flat_hi: f32,
    slope_lo: f32,
    slope_hi: f32,
    other_kind: bool,
}

struct ChunkScan {
    run: Run,
    closed: u32,
}

struct Crossing {
    run: Run,
    ended: bool,
}

var<workgroup> window_texels: array<vec2<f32>, 1024>;
// Per chunk: the run it is entered with and the run open at its end.
var<workgroup> chunk_entry: array<Run, 64>;
var<workgroup> chunk_exit: array<Run, 64>;
var<workgroup> chunk_bounds_of: array<ChunkBounds, 64>;
var<workgroup> chunk_closed: array<u32, 64>;
var<workgroup> frontier_vote: atomic<u32>;
// Values every invocation reads with workgroupUniformLoad.
var<workgroup> shared_word: u32;
var<workgroup> shared_slots: vec2<u32>;

// twin: crate::spokes::segments::chunk_texels
fn chunk_texels(steps: u32) -> u32 {
    return clamp((steps + SPOKE_LANES - 1u) / SPOKE_LANES, 1u, MAX_CHUNK);
}

fn no_run() -> Run {
    return Run(true, false, 0.0, 0.0, false, NO_RUN, 0.0, 0.0, 0.0);
}

// twin: crate::spokes::segments::Run::identity
fn run_identity(run: Run) -> u32 {
    if (run.lit) {
        return select(LIT_RUN, NO_RUN, run.line_first == NO_RUN);
    }
    return run.line_first;
}

// Scans window texels [a, b) from `entry` (NO_RUN: a segment starts at a); counts the segments that end
// in them and, with `emit`, writes them from segment `first_index` of the spoke on.
fn scan_chunk(entry: Run, a: u32, b: u32, w0: u32, emit: bool, first_index: u32) -> ChunkScan {
    var run = entry;
    var closed = 0u;
    for (var j = a; j < b; j++) {
        let t = window_texels[j - w0];
        if (run_identity(run) == NO_RUN) {
            run = start_run(j, t);
        } else if (!extend_run(&run, j, t)) {
            if (emit) {
                write_segment(first_index + closed, j, run);
            }
            closed += 1u;
            run = start_run(j, t);
        }
    }
    return ChunkScan(run, closed);
}

// twin: crate::spokes::segments::chunk_bounds
fn chunk_bounds(run: Run, a: u32, b: u32, w0: u32) -> ChunkBounds {
    var bounds = ChunkBounds(-UNBOUNDED, UNBOUNDED, -UNBOUNDED, UNBOUNDED, false);
    var line = run;
    for (var j = a; j < b; j++) {
        let t = window_texels[j - w0];
        let object = t.x < 1e38;
        if (run.lit || !object) {
            bounds.other_kind = bounds.other_kind || (run.lit == object);
            continue;
        }
        bounds.flat_lo = max(bounds.flat_lo, t.x);
        bounds.flat_hi = min(bounds.flat_hi, t.y);
        if (run.line_ok) {
            line.slope_lo = bounds.slope_lo;
            line.slope_hi = bounds.slope_hi;
            fit_texel(&line, f32(j - run.line_first), t);
            bounds.slope_lo = line.slope_lo;
            bounds.slope_hi = line.slope_hi;
        }
    }
    return bounds;
}

// twin: crate::spokes::segments::cross_chunk
fn cross_chunk(run: Run, bounds: ChunkBounds) -> Crossing {
    if (bounds.other_kind) {
        return Crossing(run, true);
    }
    if (run.lit) {
        return Crossing(run, false);
    }
    var next = run;
    next.flat_lo = max(next.flat_lo, bounds.flat_lo);
    next.flat_hi = min(next.flat_hi, bounds.flat_hi);
    next.flat_ok = next.flat_ok && next.flat_lo <= next.flat_hi;
    if (next.line_ok) {
        next.slope_lo = max(next.slope_lo, bounds.slope_lo);
        next.slope_hi = min(next.slope_hi, bounds.slope_hi);
        next.line_ok = next.slope_lo <= next.slope_hi;
    }
    return Crossing(next, !next.flat_ok && !next.line_ok);
}

// Samples window texels [w0, w0 + WINDOW_TEXELS) of spoke i into workgroup memory, neighbouring
// invocations neighbouring texels.
fn load_window(spoke: vec4<f32>, i: u32, w0: u32, local: u32) {
    let end = min(w0 + WINDOW_TEXELS, frame.steps);
    for (var j = w0 + local; j < end; j += SPOKE_LANES) {
        window_texels[j - w0] = spoke_texel_of(spoke, i * frame.steps, j);
    }
}

// Makes every chunk's entry the one the sequential scan reaches it with (the rounds of the CPU's
// build_spoke_segments_chunked): the speculative scan, then rounds of the jump and the repair until no
// chunk's entry differs from its predecessor's exit. `carried` is the run the previous
// window left open (NO_RUN for the first). Returns how many segments end in this invocation's chunk.
// Call in uniform control flow.
fn settle_window(w0: u32, chunk: u32, chunks: u32, carried: Run, local: u32) -> u32 {
    let a = w0 + local * chunk;
    let b = min(a + chunk, frame.steps);
    let in_window = local < chunks;
    var closed = 0u;
    if (in_window) {
        var entry = no_run();
        if (local == 0u) {
            entry = carried;
        }
        let scan = scan_chunk(entry, a, b, w0, false, 0u);
        chunk_entry[local] = entry;
        chunk_exit[local] = scan.run;
        closed = scan.closed;
    }
    loop {
        // The frontier: the first chunk whose entry is not its predecessor's exit.
        if (local == 0u) {
            atomicStore(&frontier_vote, NO_CHUNK);
        }
        workgroupBarrier();
        if (in_window && local > 0u && run_identity(chunk_entry[local]) != run_identity(chunk_exit[local - 1u])) {
            atomicMin(&frontier_vote, local);
        }
        workgroupBarrier();
        if (local == 0u) {
            shared_word = atomicLoad(&frontier_vote);
        }
        let f = workgroupUniformLoad(&shared_word);
        if (f == NO_CHUNK) {
            break;
        }
        // The jump: the run open at the frontier crosses every chunk it survives whole.
        let crossing = chunk_exit[f - 1u];
        if (in_window && local >= f) {
            chunk_bounds_of[local] = chunk_bounds(crossing, a, b, w0);
        }
        workgroupBarrier();
        if (local == 0u) {
            var run = crossing;
            var m = chunks;
            for (var k = f; k < chunks; k++) {
                chunk_entry[k] = run;
                let crossed = cross_chunk(run, chunk_bounds_of[k]);
                if (crossed.ended) {
                    m = k;
                    break;
                }
                run = crossed.run;
                chunk_exit[k] = run;
            }
            shared_word = m;
        }
        let m = workgroupUniformLoad(&shared_word);
        // The repair: chunk m rescans from its final entry, every later chunk whose predecessor's exit
        // changed rescans from it (read by all before any is written).
        var entry = no_run();
        if (in_window) {
            entry = chunk_entry[local];
        }
        var arriving = entry;
        if (in_window && local > m) {
            arriving = chunk_exit[local - 1u];
        }
        workgroupBarrier();
        if (in_window && local >= f && local < m) {
            closed = 0u;
        }
        if (in_window && local >= m) {
            var rescan = local == m;
            if (local > m && run_identity(arriving) != run_identity(entry)) {
                entry = arriving;
                chunk_entry[local] = entry;
                rescan = true;
            }
            if (rescan) {
                let scan = scan_chunk(entry, a, b, w0, false, 0u);
                chunk_exit[local] = scan.run;
                closed = scan.closed;
            }
        }
        workgroupBarrier();
    }
    return closed;
}

// Segments that end in the chunks before this invocation's (chunk_closed holds each chunk's count), and
// in all of them. Call in uniform control flow.
fn closed_before(closed: u32, local: u32) -> vec2<u32> {
    chunk_closed[local] = closed;
    workgroupBarrier();
    var before = 0u;
    var total = 0u;
    for (var k = 0u; k < SPOKE_LANES; k++) {
        let n = chunk_closed[k];
        before += select(0u, n, k < local);
        total += n;
    }
    workgroupBarrier();
    return vec2<u32>(before, total);
}

// One workgroup builds spoke i: every window is sampled once and settled; the spoke counts its segments,
// takes its slots, and each invocation writes the segments that end in its chunk. A spoke longer than
// one window samples its windows again to write them.
// twin: crate::spokes::segments::build_spoke_segments_chunked
fn build_spoke_segments_parallel(i: u32, local: u32) {
    let spoke = spokes[i];
    if (local == 0u) {
        shared_word = u32(spoke.y > spoke.x);
    }
    if (workgroupUniformLoad(&shared_word) == 0u) {
        if (local == 0u) {
            counts[i] = vec2<u32>(0u, 0u);
            atomicStore(&offsets[i], 0u);
        }
        return;
    }
    let steps = frame.steps;
    let chunk = chunk_texels(steps);
    let window = SPOKE_LANES * chunk;
    let windows = (steps + window - 1u) / window;
    // Count.
    var carried = no_run();
    var need = 0u;
    var closed = 0u;
    for (var w = 0u; w < windows; w++) {
        let w0 = w * window;
        workgroupBarrier();
        load_window(spoke, i, w0, local);
        workgroupBarrier();
        let chunks = min(SPOKE_LANES, (steps - w0 + chunk - 1u) / chunk);
        closed = settle_window(w0, chunk, chunks, carried, local);
        carried = chunk_exit[chunks - 1u];
        need += closed_before(closed, local).y;
    }
    // The segment the last run ends as at the spoke's end.
    need += 1u;
    if (local == 0u) {
        shared_slots = allocate(i, need);
        counts[i] = vec2<u32>(min(need, shared_slots.y), need);
        atomicStore(&offsets[i], shared_slots.x);
    }
    let slots = workgroupUniformLoad(&shared_slots);
    if (slots.y == 0u) {
        return;
    }
    spoke_base = slots.x;
    limit = slots.y;
    // Write: a one-window spoke still holds its texels and settled entries.
    var written = 0u;
    carried = no_run();
    for (var w = 0u; w < windows; w++) {
        let w0 = w * window;
        let chunks = min(SPOKE_LANES, (steps - w0 + chunk - 1u) / chunk);
        if (windows > 1u) {
            workgroupBarrier();
            load_window(spoke, i, w0, local);
            workgroupBarrier();
            closed = settle_window(w0, chunk, chunks, carried, local);
        }
        let before = closed_before(closed, local);
        if (local < chunks) {
            let a = w0 + local * chunk;
            scan_chunk(chunk_entry[local], a, min(a + chunk, steps), w0, true, written + before.x);
        }
        written += before.y;
        carried = chunk_exit[chunks - 1u];
        workgroupBarrier();
    }
    if (local == 0u) {
        write_segment(written, steps, carried);
    }
}

@compute @workgroup_size(64)
fn parallel(@builtin(workgroup_id) wid: vec3<u32>, @builtin(local_invocation_index) local: u32) {
    let i = wid.x + wid.y * SPOKE_GRID_X;
    if (i < frame.spokes) {
        build_spoke_segments_parallel(i, local);
    }
}
