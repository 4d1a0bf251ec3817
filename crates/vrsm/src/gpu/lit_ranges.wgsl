// lit_ranges.wgsl — what a walk along a spoke accumulates (twin of spokes::walk::LitRanges and Walk):
// the sum over the ray's lit ranges [a, b] of boundary(a) - boundary(b), fed with the points where the ray
// changes between lit and shadowed, the one place a walk evaluates `boundary`. Shared by the segment walk
// (walk.wgsl) and the min-max tree descent (tree_walk.wgsl); the including shader defines `boundary` and
// `WalkContext`.

struct Walk {
    // the sum of boundary(a) - boundary(b) over the lit ranges [a, b], per medium channel
    value: vec3<f32>,
    // shadow reads: binary-search probes plus segments visited, or tree nodes visited
    reads: u32,
}

// Accumulates boundary(ctx, p) with the sign of the change when the ray's lit state changes at p.
struct WalkState {
    value: vec3<f32>,
    lit: bool,
}

// twin: crate::spokes::walk::LitRanges::set
fn set_lit(state: ptr<function, WalkState>, p: f32, now: bool, ctx: WalkContext) {
    if (now != (*state).lit) {
        let g = boundary(ctx, p);
        (*state).value += select(-g, g, now);
        (*state).lit = now;
    }
}

