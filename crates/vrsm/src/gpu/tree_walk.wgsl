// tree_walk.wgsl — the min-max tree descent of one camera ray over its spoke (twin of
// spokes::minmax::walk_tree): from the leaf under the ray's start, climb while the node above is decided
// (lit: q <= its smallest back; shadowed: q > its largest front), jump to that node's end, and hand every
// change between lit and shadowed to set_lit (lit_ranges.wgsl). The including shader defines `radial_map`
// (the leaves), `tree` (the nodes above them), both texel-major (tree_layout.wgsl), and `boundary`.

// 1: taken as lit, 0: as shadowed, -1: neither; where both would do the ray keeps its state `lit`.
// twin: crate::spokes::minmax::node_decides
fn node_decides(node: vec2<f32>, q: f32, lit: bool) -> i32 {
    let lit_ok = q <= node.y;
    let shadow_ok = q > node.x;
    if (lit_ok && shadow_ok) {
        return select(0, 1, lit);
    }
    if (lit_ok) {
        return 1;
    }
    if (shadow_ok) {
        return 0;
    }
    return -1;
}

// Descends spoke i's tree (of `spokes` spokes of steps texels, leaves leaves) over [u0, u1] for a ray of
// versine q; reads counts the nodes visited.
// twin: crate::spokes::minmax::walk_tree
fn walk_tree(i: u32, spokes: u32, steps: u32, leaves: u32, u0: f32, u1: f32, q: f32, ctx: WalkContext) -> Walk {
    var w = Walk(vec3<f32>(0.0), 0u);
    var state = WalkState(vec3<f32>(0.0), false);
    var p = u0;
    var j = min(u32(max(floor(u0 * f32(steps)), 0.0)), steps - 1u);
    loop {
        w.reads += 1u;
        var lit = node_decides(radial_map[texel_major(i, j, spokes)], q, state.lit) == 1;
        var level = 0u;
        loop {
            if ((leaves >> (level + 1u)) == 0u) {
                break;
            }
            w.reads += 1u;
            let node = tree[texel_major(i, level_offset(leaves, level + 1u) + (j >> (level + 1u)), spokes)];
            let decided = node_decides(node, q, state.lit);
            if (decided < 0) {
                break;
            }
            lit = decided == 1;
            level += 1u;
        }
        set_lit(&state, p, lit, ctx);
        let end_texel = ((j >> level) + 1u) << level;
        if (end_texel >= steps) {
            break;
        }
        let end = f32(end_texel) / f32(steps);
        if (end >= u1) {
            break;
        }
        p = end;
        j = end_texel;
    }
    set_lit(&state, u1, false, ctx);
    w.value = state.value;
    return w;
}
