// spoke_tree.wgsl — the min-max method's shadow data for spoke_inscatter.wgsl, in group 1 of the passes
// that walk spokes (gpu/minmax_tree.rs, TreeWalkBindings): the radial map's texels (the leaves) and the
// tree nodes above them (minmax_tree.wgsl), descended by tree_walk.wgsl.

@group(1) @binding(0) var<storage, read> radial_map: array<vec2<f32>>;
@group(1) @binding(1) var<storage, read> tree: array<vec2<f32>>;
@group(1) @binding(2) var<uniform> tree_params: TreeParams;

// Every spoke with a radial range can be descended.
fn spoke_walkable(i: u32) -> bool {
    return true;
}

fn walk_spoke(i: u32, u0: f32, u1: f32, q: f32, ctx: WalkContext) -> Walk {
    return walk_tree(i, frame.spokes, frame.steps, tree_params.leaves, u0, u1, q, ctx);
}
