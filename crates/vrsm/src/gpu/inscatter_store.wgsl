// inscatter_store.wgsl — how a pass stores a pixel's in-scatter (radiance): into its in-scatter target, as
// the target holds it (target_texel). Where the frame folds the composite, composite_fold.wgsl takes this
// piece's place (wgsl::writer_source).

fn store_inscatter(p: vec2<i32>, v: vec3<f32>) {
    textureStore(inscatter_out, p, target_texel(v));
}
