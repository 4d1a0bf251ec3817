// tree_layout.wgsl — how the min-max trees lie in their buffer: each spoke's levels 1 ..= log2(leaves)
// follow each other, halving, as in spokes::minmax::MinMaxTrees, but texel-major on the GPU: node n of
// every spoke lie side by side (node n of spoke i at n * spokes + i), and so do the radial map's texels
// for the min-max method (texel j of spoke i at j * spokes + i). The camera rays of neighbouring pixels walk
// neighbouring spokes at nearby texels, so they read neighbouring memory; spoke-major, they read
// steps × 8 bytes apart. (The CPU's walk is one ray at a time: it keeps each spoke's nodes together.)

struct TreeParams {
    // leaves per tree: steps rounded up to a power of two
    leaves: u32,
}

// Where level l >= 1 of a tree with `leaves` leaves starts among its leaves - 1 stored nodes.
// twin: crate::spokes::minmax::level_offset
fn level_offset(leaves: u32, level: u32) -> u32 {
    return leaves - (leaves >> (level - 1u));
}

// Where texel (or node) n of spoke i lies among `spokes` spokes, texel-major.
fn texel_major(i: u32, n: u32, spokes: u32) -> u32 {
    return n * spokes + i;
}
