// camera.wgsl — the camera pass: rasterises the scene from the camera and writes, per pixel, the distance
// t_hit to the nearest surface and its attenuated direct light T(t_hit) L_surf, shadowed by the front-face
// shadow map with percentage-closer filtering (twin of ShadowMaps::surface_visibility and the CPU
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

// twin: crate::geometry::clip_inside_frustum
fn clip_inside_frustum(c: vec4<f32>, near_bound: bool) -> bool {
    return c.w > 0.0 && abs(c.x) <= c.w && abs(c.y) <= c.w && c.z <= c.w && (!near_bound || c.z >= 0.0);
}

// Filtered shadow test of a surface point, in [0, 1]: percentage-closer filtering over the 2x2 texels
// around it, weighted bilinearly, with a slope-scaled bias of about 1.5 texels.
// twin: crate::shadow_map::ShadowMaps::surface_visibility
fn surface_visibility(point: vec3<f32>, n_dot_l: f32) -> f32 {
    // Lit only inside the lit frustum and the range; the map is the projection's.
    if (!clip_inside_frustum(frame.lit_clip_from_world * vec4<f32>(point, 1.0), light_lit_from_near_face())
        || !in_range(frame, point)) {
        return 0.0;
    }
    let c = frame.light_clip_from_world * vec4<f32>(point, 1.0);
    let dist = light_path(frame, point);
    let res = f32(frame.shadow_map);
    let bias = 1.5 * texel_footprint(frame, dist) / max(n_dot_l, 0.1);
    let ndc = c.xy / c.w;
    let uv = vec2<f32>((ndc.x * 0.5 + 0.5) * res - 0.5, (0.5 - ndc.y * 0.5) * res - 0.5);
    let base = floor(uv);
    let f = uv - base;
    let last = i32(frame.shadow_map) - 1;
    let t00 = clamp(vec2<i32>(base), vec2<i32>(0), vec2<i32>(last));
    let t11 = clamp(vec2<i32>(base) + vec2<i32>(1), vec2<i32>(0), vec2<i32>(last));
    let lit00 = select(0.0, 1.0, dist <= textureLoad(front_map, vec2<i32>(t00.x, t00.y), 0).r + bias);
    let lit10 = select(0.0, 1.0, dist <= textureLoad(front_map, vec2<i32>(t11.x, t00.y), 0).r + bias);
    let lit01 = select(0.0, 1.0, dist <= textureLoad(front_map, vec2<i32>(t00.x, t11.y), 0).r + bias);
    let lit11 = select(0.0, 1.0, dist <= textureLoad(front_map, vec2<i32>(t11.x, t11.y), 0).r + bias);
    let top = lit00 * (1.0 - f.x) + lit10 * f.x;
    let bottom = lit01 * (1.0 - f.x) + lit11 * f.x;
    return top * (1.0 - f.y) + bottom * f.y;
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
