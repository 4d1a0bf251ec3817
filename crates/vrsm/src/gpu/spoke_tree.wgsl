// spoke_tree.wgsl — the min-max method's shadow data for spoke_inscatter.wgsl: the radial map's texels
// (the leaves) and the tree nodes above them (minmax_tree.wgsl), descended by tree_walk.wgsl.

@group(0) @binding(3) var<storage, read> radial_map: array<vec2<f32>>;
@group(0) @binding(4) var<storage, read> tree: array<vec2<f32>>;
@group(0) @binding(5) var<uniform> tree_params: TreeParams;

// Every spoke with a radial range can be descended.
fn spoke_walkable(i: u32) -> bool {
    return true;
}

fn walk_spoke(i: u32, u0: f32, u1: f32, q: f32, ctx: WalkContext) -> Walk {
    return walk_tree(i, frame.spokes, frame.steps, tree_params.leaves, u0, u1, q, ctx);
}
