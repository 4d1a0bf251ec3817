// minmax_tree.wgsl — the min-max trees of the rival method (Chen et al. 2011) over the radial map's
// spokes (twin of spokes::minmax::build_tree). `blocks`: one invocation per block of up to 64 leaves of a
// spoke builds the levels inside its block; `top`: one invocation per spoke builds the levels above.
// Neighbouring invocations build neighbouring spokes, whose nodes lie side by side.
// Node = (largest front, smallest back) versine; padding leaves past the spoke's end decide nothing.

@group(0) @binding(0) var<uniform> frame: FrameUniforms;
@group(0) @binding(1) var<storage, read> radial_map: array<vec2<f32>>;
// texel-major (tree_layout.wgsl), as is the radial map: levels 1 ..= log2(leaves) of every spoke
@group(0) @binding(2) var<storage, read_write> tree: array<vec2<f32>>;
@group(0) @binding(3) var<uniform> params: TreeParams;

const BLOCK: u32 = 64u;
// Larger than any versine; a padding leaf is (-BIG, BIG).
const BIG: f32 = 3.4e38;

fn combine(a: vec2<f32>, b: vec2<f32>) -> vec2<f32> {
    return vec2<f32>(max(a.x, b.x), min(a.y, b.y));
}

// twin: crate::spokes::minmax::leaf
fn leaf(i: u32, j: u32) -> vec2<f32> {
    if (j < frame.steps) {
        return radial_map[texel_major(i, j, frame.spokes)];
    }
    return vec2<f32>(-BIG, BIG);
}

// Node k of level l >= 1 of spoke i.
fn node_at(i: u32, level: u32, k: u32) -> u32 {
    return texel_major(i, level_offset(params.leaves, level) + k, frame.spokes);
}

// Builds the levels above leaves [first_leaf, first_leaf + width) up to their one root (width a power of
// two).
fn build_block(i: u32, first_leaf: u32, width: u32) {
    for (var level = 1u; (width >> level) > 0u; level++) {
        let first = first_leaf >> level;
        for (var k = first; k < first + (width >> level); k++) {
            var v: vec2<f32>;
            if (level == 1u) {
                v = combine(leaf(i, 2u * k), leaf(i, 2u * k + 1u));
            } else {
                v = combine(tree[node_at(i, level - 1u, 2u * k)], tree[node_at(i, level - 1u, 2u * k + 1u)]);
            }
            tree[node_at(i, level, k)] = v;
        }
    }
}

@compute @workgroup_size(64)
fn blocks(@builtin(global_invocation_id) gid: vec3<u32>) {
    let width = min(BLOCK, params.leaves);
    let per_spoke = params.leaves / width;
    let i = gid.x;
    let block = gid.y;
    if (i >= frame.spokes || block >= per_spoke || params.leaves < 2u) {
        return;
    }
    build_block(i, block * width, width);
}

@compute @workgroup_size(64)
fn top(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= frame.spokes || params.leaves <= BLOCK) {
        return;
    }
    // Levels above the blocks' top (log2 BLOCK = 6), from the blocks' roots.
    for (var level = 7u; (params.leaves >> level) > 0u; level++) {
        for (var k = 0u; k < (params.leaves >> level); k++) {
            tree[node_at(i, level, k)] = combine(tree[node_at(i, level - 1u, 2u * k)], tree[node_at(i, level - 1u, 2u * k + 1u)]);
        }
    }
}
