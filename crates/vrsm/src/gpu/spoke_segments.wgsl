// spoke_segments.wgsl — the radial method's shadow data for spoke_inscatter.wgsl, in group 1 of the passes
// that walk spokes (gpu/segments.rs, SegmentWalkBindings): each spoke's segments (segment.wgsl), walked by
// walk.wgsl.

// Leave an overflowing spoke dark past its last segment instead of marching its rays (--overflow drop).
override DROP_OVERFLOW: bool = false;

// the segments (segment.wgsl)
@group(1) @binding(0) var<storage, read> segments: array<f32>;
// per spoke: stored, needed
@group(1) @binding(1) var<storage, read> counts: array<vec2<u32>>;
// per spoke: first segment
@group(1) @binding(2) var<storage, read> offsets: array<u32>;

// Whether spoke i's rays can walk it: not when it overflowed, unless DROP_OVERFLOW.
fn spoke_walkable(i: u32) -> bool {
    let count = counts[i];
    return count.y <= count.x || DROP_OVERFLOW;
}

fn walk_spoke(i: u32, u0: f32, u1: f32, q: f32, ctx: WalkContext) -> Walk {
    let count = counts[i];
    return walk_segments(offsets[i], count.x, count.y > count.x, u0, u1, q, ctx);
}
