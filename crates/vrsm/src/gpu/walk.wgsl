// walk.wgsl — paper Section 3.5, Algorithm 1: the segment walk of one camera ray (twin of
// radial::walk::walk_segments). The ray covers the fractions [u0, u1] of its spoke's radial range; the
// walk visits the segments overlapping it and hands each maximal lit range to `lit_range`, which the
// including shader defines together with `LitContext` and the `segments` buffer.

struct Walk {
    // the sum of lit_range over the lit ranges
    value: f32,
    // segments visited
    visited: u32,
}

// Segments base .. base + count of `segments`; the first extends below 0 and, unless `capped`, the last
// above 1, so rays reaching slightly past the sampled range stay covered.
fn walk_segments(base: u32, count: u32, capped: bool, u0: f32, u1: f32, ray_versine: f32, ctx: LitContext) -> Walk {
    var w = Walk(0.0, 0u);
    var start = -NO_OCCLUDER;
    var open = false;
    var o = 0.0;
    var e = 0.0;
    for (var k = 0u; k < count; k++) {
        let seg = segments[base + k];
        let end = select(seg.x, NO_OCCLUDER, k + 1u == count && !capped);
        if (end <= u0) {
            start = end;
            continue;
        }
        if (start >= u1) {
            break;
        }
        w.visited += 1u;
        let a = max(start, u0);
        let b = min(end, u1);
        if (ray_versine <= seg.y) {
            if (open && e >= a) {
                e = b;
            } else {
                if (open) {
                    w.value += lit_range(ctx, o, e);
                }
                open = true;
                o = a;
                e = b;
            }
        } else if (open) {
            w.value += lit_range(ctx, o, e);
            open = false;
        }
        start = end;
    }
    if (open) {
        w.value += lit_range(ctx, o, e);
    }
    return w;
}
