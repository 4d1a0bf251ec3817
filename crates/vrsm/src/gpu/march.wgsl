// march.wgsl — the traditional frustum-clipped ray march (twin of traditional::march). The including
// shader declares `frame` and `front_map`.

fn march(dir_clip: vec4<f32>, ray: vec2<f32>, t_min: f32, t_max: f32, steps: u32) -> f32 {
    let m = frame_medium(frame);
    let dt = (t_max - t_min) / f32(steps);
    var sum = 0.0;
    for (var k = 0u; k < steps; k++) {
        let t = t_min + (f32(k) + 0.5) * dt;
        let c = frame.eye_clip + t * dir_clip;
        let texel = texel_of_ndc(c.xy / c.w, frame.shadow_map);
        if (texel.z == 0) {
            continue;
        }
        if (light_distance(ray, t) <= textureLoad(front_map, texel.xy, 0).r) {
            sum += inscatter_density(m, ray, t);
        }
    }
    return sum * dt;
}
