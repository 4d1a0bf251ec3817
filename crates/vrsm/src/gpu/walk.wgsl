// walk.wgsl — paper Section 3.5, Algorithm 1: the segment walk of one camera ray (twin of
// spokes::walk::walk_segments). The ray covers the fractions [u0, u1] of its spoke's radial range. A
// binary search on the segment ends finds the first segment overlapping it; the walk then visits the
// segments in order and, at every point where the ray changes between lit and shadowed (the two ends
// included), adds or subtracts `boundary(ctx, u)`, the tail of the in-scatter from u on. That is the one
// place the integral is evaluated. Within a two-angle segment the ray changes at most once, where the
// segment's line meets the ray's versine. The including shader defines `boundary`, `WalkContext` and the
// `segments` buffer (segment.wgsl); lit_ranges.wgsl comes first.

// The end of segment k of count (the last one extends to infinity unless the spoke was capped).
fn segment_end(base: u32, k: u32, count: u32, capped: bool) -> f32 {
    return select(segment_end_at(base + k), NO_OCCLUDER, k + 1u == count && !capped);
}

// Where the line of a segment meets the ray's versine, within [a, b].
// twin: crate::spokes::walk::crossing
fn crossing(end: f32, versine: f32, slope: f32, ray_versine: f32, a: f32, b: f32) -> f32 {
    return clamp(end + (ray_versine - versine) / slope, a, b);
}

// twin: crate::spokes::walk::walk_segments
fn walk_segments(base: u32, count: u32, capped: bool, u0: f32, u1: f32, ray_versine: f32, ctx: WalkContext) -> Walk {
    var w = Walk(vec3<f32>(0.0), 0u);
    var lo = 0u;
    var hi = count;
    // Most rays start in the spoke's first segment (a camera inside the light frustum): test it first.
    if (count > 0u && segment_end(base, 0u, count, capped) > u0) {
        hi = 0u;
    }
    while (lo < hi) {
        let mid = (lo + hi) / 2u;
        w.reads += 1u;
        if (segment_end(base, mid, count, capped) <= u0) {
            lo = mid + 1u;
        } else {
            hi = mid;
        }
    }
    var k = lo;
    if (k == count) {
        return w;
    }
    var state = WalkState(vec3<f32>(0.0), false);
    var a = u0;
    // One set_lit site in the loop: an iteration takes a segment's start, or the crossing it left pending
    // (lanes that diverge between two sites would each run the costly boundary twice).
    var pending = false;
    var cross_at = 0.0;
    var cross_lit = false;
    var end = 0.0;
    loop {
        var p = cross_at;
        var now = cross_lit;
        if (pending) {
            pending = false;
        } else {
            w.reads += 1u;
            let s = load_segment(base + k);
            end = segment_end(base, k, count, capped);
            let b = min(end, u1);
            p = a;
            now = ray_versine <= segment_versine(s.end, s.versine, s.slope, a);
            // A two-angle segment lights the ray on one side of the point where its line meets the ray's
            // versine.
            if (TWO_ANGLE && s.slope != 0.0) {
                cross_lit = ray_versine <= segment_versine(s.end, s.versine, s.slope, b);
                pending = cross_lit != now;
                cross_at = crossing(s.end, s.versine, s.slope, ray_versine, a, b);
            }
        }
        set_lit(&state, p, now, ctx);
        if (pending) {
            continue;
        }
        if (end >= u1) {
            a = u1;
            break;
        }
        a = end;
        k += 1u;
        if (k == count) {
            break; // past a capped spoke's last segment: dark
        }
    }
    set_lit(&state, a, false, ctx);
    w.value = state.value;
    return w;
}
