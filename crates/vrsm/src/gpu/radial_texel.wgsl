// radial_texel.wgsl — one texel of the radial shadow map (paper Section 3.3; twin of
// spokes::radial_map::radial_texel): the front and back versine beta of the light ray through a
// shadow-map point. Shared by the radial map pass and the segments pass built straight from the shadow
// maps; the including shader declares `frame`, `front_map` and `back_map`.

// twin: crate::geometry::spoke_geometry::SpokeGeometry::point_versine
fn point_versine(p: vec3<f32>) -> f32 {
    let d = p - frame.eye;
    let l2 = dot(d, d);
    // One inverse square root normalises.
    let dir = select(vec3<f32>(0.0), d * inverseSqrt(l2), l2 > 0.0);
    return versine(frame.baseline, dir);
}

// twin: crate::spokes::radial_map::radial_texel
fn radial_texel(ndc: vec2<f32>) -> vec2<f32> {
    let texel = texel_of_ndc(ndc, frame.shadow_map);
    if (texel.z == 0) {
        return vec2<f32>(NO_OCCLUDER);
    }
    let front = textureLoad(front_map, texel.xy, 0).r;
    if (front >= 1e38) {
        return vec2<f32>(NO_OCCLUDER);
    }
    let back = textureLoad(back_map, texel.xy, 0).r;
    let ray = light_ray_through_ndc(frame.world_from_light_clip, frame.light_position, frame.light_forward, ndc);
    let front_v = point_versine(ray.origin + front * ray.dir);
    var back_v = front_v;
    if (back < 1e38 && back > front) {
        back_v = max(point_versine(ray.origin + back * ray.dir), front_v);
    }
    return vec2<f32>(front_v, back_v);
}

// Texel j of spoke i (`spoke` = r_min, r_max, direction): at radial distance r_min + (j + 1/2)/steps of
// the range.
fn spoke_texel(spoke: vec4<f32>, j: u32) -> vec2<f32> {
    if (!(spoke.y > spoke.x)) {
        return vec2<f32>(NO_OCCLUDER);
    }
    let r = spoke.x + (f32(j) + 0.5) / f32(frame.steps) * (spoke.y - spoke.x);
    return radial_texel(frame.epipole + r * spoke.zw);
}
