// depth_to_distance.wgsl — turns an application's depth buffer into the distance along each pixel's ray
// to the nearest surface (the camera's far distance where the depth is cleared, depth >= 1).

@group(0) @binding(0) var<uniform> frame: FrameUniforms;
@group(0) @binding(1) var depth_map: texture_depth_2d;
@group(0) @binding(2) var distance_out: texture_storage_2d<r32float, write>;
@group(0) @binding(3) var<uniform> world_from_camera_clip: mat4x4<f32>;

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    if (gid.x >= frame.width || gid.y >= frame.height) {
        return;
    }
    let p = vec2<i32>(gid.xy);
    let depth = textureLoad(depth_map, p, 0);
    var distance = frame.camera_far;
    if (depth < 1.0) {
        let ndc = vec3<f32>(
            (f32(gid.x) + 0.5) / f32(frame.width) * 2.0 - 1.0,
            1.0 - (f32(gid.y) + 0.5) / f32(frame.height) * 2.0,
            depth,
        );
        let world = world_from_camera_clip * vec4<f32>(ndc, 1.0);
        distance = min(length(world.xyz / world.w - frame.eye), frame.camera_far);
    }
    textureStore(distance_out, p, vec4<f32>(distance, 0.0, 0.0, 0.0));
}
