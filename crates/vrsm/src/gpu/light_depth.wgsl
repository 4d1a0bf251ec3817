// light_depth.wgsl — paper Section 3.3: front- and back-face shadow maps storing the distance from the
// light (R32Float), or a directional light's distance from its box's near face. The pipeline's cull mode picks the faces; open meshes are drawn into both maps.
// fs_cap caps closed solids cut by the near plane: drawn over the front map with the closed solids' back
// faces, it passes the depth test only where a back face comes before every front face, and writes the
// near plane's light path there (twin of shadow_map::cap_cut_solids).

@group(0) @binding(0) var<uniform> frame: FrameUniforms;

struct VsOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
}

@vertex
fn vs_main(@location(0) position: vec3<f32>) -> VsOut {
    var out: VsOut;
    out.clip = frame.light_depth_clip_from_world * vec4<f32>(position, 1.0);
    out.world = position;
    return out;
}

@fragment
fn fs_main(in: VsOut) -> @location(0) f32 {
    return light_path(frame, in.world);
}

@fragment
fn fs_cap(in: VsOut) -> @location(0) f32 {
    let res = f32(frame.shadow_map);
    // The fragment's position is its texel's centre in framebuffer coordinates (y down).
    let ndc = vec2<f32>(in.clip.x / res * 2.0 - 1.0, 1.0 - in.clip.y / res * 2.0);
    return near_plane_path(frame, ndc);
}
