// accumulate.wgsl — the sum over a scene's lights (issue 13): each light renders its surface light and
// in-scatter into the frame's textures; `start` keeps the first light's, `add` adds a middle one's, and
// `finish` writes the sum with the last light's into the sum textures, which the composite reads.

struct AccumulateParams {
    width: u32,
    height: u32,
    _pad0: u32,
    _pad1: u32,
}

@group(0) @binding(0) var<uniform> params: AccumulateParams;
@group(0) @binding(1) var surface_map: texture_2d<f32>;
@group(0) @binding(2) var inscatter_map: texture_2d<f32>;
// per pixel: the surface light's sum, then the in-scatter's
@group(0) @binding(3) var<storage, read_write> sums: array<vec4<f32>>;
@group(0) @binding(4) var surface_out: texture_storage_2d<rgba32float, write>;
@group(0) @binding(5) var inscatter_out: texture_storage_2d<rgba32float, write>;

fn this_light(gid: vec3<u32>) -> array<vec4<f32>, 2> {
    let p = vec2<i32>(gid.xy);
    return array<vec4<f32>, 2>(textureLoad(surface_map, p, 0), textureLoad(inscatter_map, p, 0));
}

@compute @workgroup_size(8, 8)
fn start(@builtin(global_invocation_id) gid: vec3<u32>) {
    if (gid.x >= params.width || gid.y >= params.height) {
        return;
    }
    let i = 2u * (gid.y * params.width + gid.x);
    let v = this_light(gid);
    sums[i] = v[0];
    sums[i + 1u] = v[1];
}

@compute @workgroup_size(8, 8)
fn add(@builtin(global_invocation_id) gid: vec3<u32>) {
    if (gid.x >= params.width || gid.y >= params.height) {
        return;
    }
    let i = 2u * (gid.y * params.width + gid.x);
    let v = this_light(gid);
    sums[i] += v[0];
    sums[i + 1u] += v[1];
}

@compute @workgroup_size(8, 8)
fn finish(@builtin(global_invocation_id) gid: vec3<u32>) {
    if (gid.x >= params.width || gid.y >= params.height) {
        return;
    }
    let i = 2u * (gid.y * params.width + gid.x);
    let v = this_light(gid);
    let p = vec2<i32>(gid.xy);
    textureStore(surface_out, p, target_texel((sums[i] + v[0]).rgb));
    textureStore(inscatter_out, p, target_texel((sums[i + 1u] + v[1]).rgb));
}
