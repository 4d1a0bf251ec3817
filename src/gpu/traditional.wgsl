// traditional.wgsl — paper Section 4: per pixel, the frustum- and depth-clipped ray march with
// `steps` samples against the front-face shadow map.

@group(0) @binding(0) var<uniform> frame: FrameUniforms;
@group(0) @binding(1) var front_map: texture_2d<f32>;
@group(0) @binding(2) var t_hit_map: texture_2d<f32>;
@group(0) @binding(3) var inscatter_out: texture_storage_2d<rgba32float, write>;

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    if (gid.x >= frame.sizes.x || gid.y >= frame.sizes.y) {
        return;
    }
    let r = pixel_ray(frame, gid.xy, textureLoad(t_hit_map, vec2<i32>(gid.xy), 0).r);
    var value = 0.0;
    if (r.valid) {
        value = march(r.dir_clip, r.light, r.t_min, r.t_max, frame.sizes.w);
    }
    textureStore(inscatter_out, vec2<i32>(gid.xy), vec4<f32>(value * frame.light_intensity.xyz, 1.0));
}
