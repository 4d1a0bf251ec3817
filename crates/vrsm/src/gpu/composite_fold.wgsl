// composite_fold.wgsl — the composite (composite.wgsl) folded into the pass that writes a pixel's
// in-scatter, for frames that are only shown (gpu::FrameTargets::Shown): the pass adds the in-scatter,
// rounded as the half-float target would hold it, to the surface light and writes the displayed texel, so
// the in-scatter is neither stored nor read again. It takes inscatter_store.wgsl's place; its group is the
// including pass's last (wgsl::writer_source sets FOLD_GROUP).

@group(FOLD_GROUP) @binding(0) var fold_surface: texture_2d<f32>;
@group(FOLD_GROUP) @binding(1) var fold_display: texture_storage_2d<rgba8unorm, write>;
// exposure scale, 0, 0, 0 (the composite's own uniform)
@group(FOLD_GROUP) @binding(2) var<uniform> fold_exposure: vec4<f32>;

fn store_inscatter(p: vec2<i32>, v: vec3<f32>) {
    let linear = textureLoad(fold_surface, p, 0).rgb + target_texel(v).rgb;
    textureStore(fold_display, p, display_texel(linear, fold_exposure.x));
}
