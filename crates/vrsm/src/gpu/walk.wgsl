// walk.wgsl — paper Section 3.5, Algorithm 1: the segment walk of one camera ray (twin of
// radial::walk::walk_segments). The ray covers the fractions [u0, u1] of its spoke's radial range. A
// binary search on the segment ends finds the first segment overlapping it; the walk then visits the
// segments in order and, at every point where the ray changes between lit and shadowed (the two ends
// included), adds or subtracts `boundary(ctx, u)`, the tail of the in-scatter from u on. That is the one
// place the integral is evaluated. The including shader defines `boundary`, `WalkContext` and the
// `segments` buffer.

struct Walk {
    // the sum of boundary(a) - boundary(b) over the lit ranges [a, b]
    value: f32,
    // segments read: binary-search probes plus segments visited
    reads: u32,
}

// The end of segment k of count (the last one extends to infinity unless the spoke was capped).
fn segment_end(base: u32, k: u32, count: u32, capped: bool) -> f32 {
    return select(segments[base + k].x, NO_OCCLUDER, k + 1u == count && !capped);
}

fn walk_segments(base: u32, count: u32, capped: bool, u0: f32, u1: f32, ray_versine: f32, ctx: WalkContext) -> Walk {
    var w = Walk(0.0, 0u);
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
    w.reads += 1u;
    var lit = false;
    var done = false;
    var now = ray_versine <= segments[base + k].y;
    var p = u0;
    var b = segment_end(base, k, count, capped);
    loop {
        if (now != lit) {
            let g = boundary(ctx, p);
            w.value += select(-g, g, now);
        }
        lit = now;
        if (done) {
            break;
        }
        if (b < u1) {
            p = b;
            k += 1u;
            if (k < count) {
                w.reads += 1u;
                now = ray_versine <= segments[base + k].y;
                b = segment_end(base, k, count, capped);
            } else {
                now = false;
                b = NO_OCCLUDER;
            }
        } else {
            p = u1;
            now = false;
            done = true;
        }
    }
    return w;
}
