// tree_layout.wgsl — how the min-max trees lie in their buffer (twin of spokes::minmax::MinMaxTrees):
// spoke i's levels 1 ..= log2(leaves) follow each other from i * (leaves - 1) on, halving.

struct TreeParams {
    // leaves per tree: steps rounded up to a power of two
    leaves: u32,
}

// Where level l >= 1 of a tree with `leaves` leaves starts among its leaves - 1 stored nodes.
// twin: crate::spokes::minmax::level_offset
fn level_offset(leaves: u32, level: u32) -> u32 {
    return leaves - (leaves >> (level - 1u));
}
