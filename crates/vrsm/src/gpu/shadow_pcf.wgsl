// shadow_pcf.wgsl — the filtered shadow test of a point against the front-face shadow map, shared by the
// camera pass (surfaces) and the froxel method (the medium).

// twin: crate::geometry::clip_inside_frustum
fn clip_inside_frustum(c: vec4<f32>, near_bound: bool) -> bool {
    return c.w > 0.0 && abs(c.x) <= c.w && abs(c.y) <= c.w && c.z <= c.w && (!near_bound || c.z >= 0.0);
}

// Filtered shadow test of a point, in [0, 1], its light path compared with the front map less `bias`:
// percentage-closer filtering over the 2x2 texels around it, weighted bilinearly; unlit outside the lit
// frustum and the range.
// twin: crate::shadow_map::ShadowMaps::shadow_visibility
fn shadow_visibility(point: vec3<f32>, bias: f32) -> f32 {
    // Lit only inside the lit frustum and the range; the map is the projection's.
    if (!clip_inside_frustum(frame.lit_clip_from_world * vec4<f32>(point, 1.0), light_lit_from_near_face())
        || !in_range(frame, point)) {
        return 0.0;
    }
    let c = frame.light_clip_from_world * vec4<f32>(point, 1.0);
    let dist = light_path(frame, point);
    let res = f32(frame.shadow_map);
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
