// composite.wgsl — L = T(t_hit) L_surf + L_in in linear float, and the display transform (exposure, ACES
// filmic, sRGB) into 8-bit for showing or saving.

@group(0) @binding(0) var<uniform> frame: FrameUniforms;
@group(0) @binding(1) var surface_map: texture_2d<f32>;
@group(0) @binding(2) var inscatter_map: texture_2d<f32>;
@group(0) @binding(3) var combined_out: texture_storage_2d<rgba32float, write>;
@group(0) @binding(4) var display_out: texture_storage_2d<rgba8unorm, write>;
@group(0) @binding(5) var<uniform> exposure_scale: vec4<f32>;
// Write the linear image (off for frames that are only shown: nothing reads it).
override WRITE_COMBINED: bool = true;

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    if (gid.x >= frame.width || gid.y >= frame.height) {
        return;
    }
    let p = vec2<i32>(gid.xy);
    let linear = textureLoad(surface_map, p, 0).rgb + textureLoad(inscatter_map, p, 0).rgb;
    if (WRITE_COMBINED) {
        textureStore(combined_out, p, vec4<f32>(linear, 1.0));
    }
    textureStore(display_out, p, display_texel(linear, exposure_scale.x));
}
