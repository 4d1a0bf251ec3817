// radial_map.wgsl — paper Section 3.3: the shadow maps re-sampled along the spokes. One invocation per
// texel (x: texel along the spoke, y: spoke); each stores (front, back) versine beta (twin of radial_texel).

@group(0) @binding(0) var<uniform> frame: FrameUniforms;
@group(0) @binding(1) var front_map: texture_2d<f32>;
@group(0) @binding(2) var back_map: texture_2d<f32>;
// per spoke: r_min, r_max, direction (unit, NDC)
@group(0) @binding(3) var<storage, read> spokes: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read_write> radial_map: array<vec2<f32>>;

fn direction_through_ndc(ndc: vec2<f32>) -> vec3<f32> {
    let p = frame.world_from_light_clip * vec4<f32>(ndc, 1.0, 1.0);
    return normalize(p.xyz / p.w - frame.light_position);
}

fn point_versine(p: vec3<f32>) -> f32 {
    let d = p - frame.eye;
    let l = length(d);
    let dir = select(vec3<f32>(0.0), d / l, l > 0.0);
    return versine(frame.baseline, dir);
}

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
    let dir = direction_through_ndc(ndc);
    let front_v = point_versine(frame.light_position + front * dir);
    var back_v = front_v;
    if (back < 1e38 && back > front) {
        back_v = max(point_versine(frame.light_position + back * dir), front_v);
    }
    return vec2<f32>(front_v, back_v);
}

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let steps = frame.steps;
    let j = gid.x;
    let i = gid.y;
    if (j >= steps || i >= frame.spokes) {
        return;
    }
    let spoke = spokes[i];
    var value = vec2<f32>(NO_OCCLUDER);
    if (spoke.y > spoke.x) {
        let r = spoke.x + (f32(j) + 0.5) / f32(steps) * (spoke.y - spoke.x);
        value = radial_texel(frame.epipole + r * spoke.zw);
    }
    radial_map[i * steps + j] = value;
}
