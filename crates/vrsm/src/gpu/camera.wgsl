// camera.wgsl — the camera pass: rasterises the scene from the camera and writes, per pixel, the distance
// t_hit to the nearest surface and its attenuated direct light T(t_hit) L_surf, shadowed by the front-face
// shadow map with percentage-closer filtering (shadow_pcf.wgsl; twin of ShadowMaps::surface_visibility and the CPU
// renderer's surface term).

@group(0) @binding(0) var<uniform> frame: FrameUniforms;
@group(0) @binding(1) var front_map: texture_2d<f32>;

struct VsOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) @interpolate(flat) normal: vec3<f32>,
    @location(2) @interpolate(flat) albedo: vec3<f32>,
}

@vertex
fn vs_main(@location(0) position: vec3<f32>, @location(1) normal: vec3<f32>, @location(2) albedo: vec3<f32>) -> VsOut {
    var out: VsOut;
    out.clip = frame.camera_clip_from_world * vec4<f32>(position, 1.0);
    out.world = position;
    out.normal = normal;
    out.albedo = albedo;
    return out;
}

struct FsOut {
    @location(0) t_hit: f32,
    @location(1) surface: vec4<f32>,
}

// Filtered shadow test of a surface point, in [0, 1] (shadow_visibility), with a slope-scaled bias of about
// 1.5 texels.
// twin: crate::shadow_map::ShadowMaps::surface_visibility
fn surface_visibility(point: vec3<f32>, n_dot_l: f32) -> f32 {
    return shadow_visibility(point, 1.5 * texel_footprint(frame, light_path(frame, point)) / max(n_dot_l, 0.1));
}

@fragment
fn fs_main(in: VsOut) -> FsOut {
    let eye = frame.eye;
    let t_hit = length(in.world - eye);
    let dir = (in.world - eye) / t_hit;
    var n = normalize(in.normal);
    if (dot(n, dir) > 0.0) {
        n = -n;
    }
    // Towards the light, and the light arriving per unit emission (light_kind.wgsl).
    let l = to_light(frame, in.world);
    let spreading = light_spreading(frame, in.world);
    let n_dot_l = dot(n, l);
    var radiance = vec3<f32>(0.0);
    if (n_dot_l > 0.0) {
        let visibility = surface_visibility(in.world, n_dot_l);
        radiance = in.albedo / PI * frame.light_intensity
            * frame_transmittance(frame, max(light_path(frame, in.world), 0.0)) * (visibility * spreading * n_dot_l);
    }
    var out: FsOut;
    out.t_hit = t_hit;
    out.surface = target_texel(radiance * frame_transmittance(frame, t_hit));
    return out;
}
