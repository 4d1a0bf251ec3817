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
    let d = camera_ray_through(frame, f32(gid.x) + 0.5, f32(gid.y) + 0.5);
    let t_hit = textureLoad(t_hit_map, vec2<i32>(gid.xy), 0).r;
    let dir_clip = frame.light_clip_from_world * vec4<f32>(d, 0.0);
    let clip = clip_ray_to_light_frustum(frame.eye_clip, dir_clip, 0.0, t_hit);
    var value = 0.0;
    if (clip.z > 0.0) {
        let ray = ray_light(frame.eye.xyz, d, frame.light_position.xyz);
        value = march(dir_clip, ray, clip.x, clip.y, frame.sizes.w);
    }
    textureStore(inscatter_out, vec2<i32>(gid.xy), vec4<f32>(value * frame.light_intensity.xyz, 1.0));
}
