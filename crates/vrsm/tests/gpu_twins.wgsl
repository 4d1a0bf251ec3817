// Test harness: evaluates one shared.wgsl (or walk.wgsl) function per invocation on four input vec4s.
@group(0) @binding(0) var<storage, read> inputs: array<vec4<f32>>;
@group(0) @binding(1) var<storage, read_write> outputs: array<vec4<f32>>;
@group(0) @binding(2) var<uniform> which: vec4<u32>;
@group(0) @binding(3) var<storage, read> segments: array<f32>;
@group(0) @binding(4) var<storage, read> airlight: array<f32>;
// the leaves and nodes of the min-max trees fed to walk_tree
@group(0) @binding(5) var<storage, read> radial_map: array<vec2<f32>>;
@group(0) @binding(6) var<storage, read> tree: array<vec2<f32>>;

// The walk's hook: a nonlinear value of the boundary, and a count of the calls.
struct WalkContext {
    unused: f32,
}
var<private> boundary_calls: u32;
// (The walks carry one value per medium channel; the channels here are the same.)
fn boundary(ctx: WalkContext, u: f32) -> vec3<f32> {
    boundary_calls += 1u;
    return vec3<f32>(u * u + 0.3 * u);
}

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let n = which.y;
    let i = gid.x;
    if (i >= n) {
        return;
    }
    let a = inputs[4u * i];
    let b = inputs[4u * i + 1u];
    let c = inputs[4u * i + 2u];
    let d = inputs[4u * i + 3u];
    var out = vec4<f32>(0.0);
    switch which.x {
        case 0u: { out.x = phase_hg(a.x, a.y); }
        case 1u: { out.x = transmittance(a.x, a.y); }
        case 3u: { out.x = inscatter_density(Medium(a.x, a.y, a.z), vec2<f32>(b.x, b.y), b.z); }
        case 4u: { out = vec4<f32>(clip_ray_to_light_frustum(a, b, c.x, c.y, c.z > 0.5), 0.0); }
        case 5u: { out.x = versine(normalize(a.xyz), normalize(b.xyz)); }
        case 6u: {
            let s = ray_spoke(a, b.xy, c);
            out = vec4<f32>(s.angle, s.k, radial_from_t(s, d.x), t_from_radial(s, d.y));
        }
        case 7u: { out = vec4<f32>(angular_fraction(a.x, a.y, a.z), f32(spoke_index(a.x, a.y, a.z, u32(a.w))), 0.0, 0.0); }
        case 8u: { out = vec4<f32>(aces_filmic(a.x), encode_srgb(a.y), 0.0, 0.0); }
        case 9u: { out = vec4<f32>(vec3<f32>(texel_of_ndc(a.xy, u32(a.z))), 0.0); }
        case 10u: {
            boundary_calls = 0u;
            let w = walk_segments(u32(a.x), u32(a.y), a.z > 0.5, b.x, b.y, a.w, WalkContext(0.0));
            out = vec4<f32>(w.value.x, f32(w.reads), f32(boundary_calls), 0.0);
        }
        case 11u: { out.x = inscatter_tail(tail_ray(Medium(a.x, a.y, a.z), vec2<f32>(b.x, b.y)), b.z); }
        case 12u: {
            boundary_calls = 0u;
            let w = walk_tree(u32(a.x), u32(a.y), u32(a.z), b.x, b.y, a.w, WalkContext(0.0));
            out = vec4<f32>(w.value.x, f32(w.reads), f32(boundary_calls), 0.0);
        }
        case 13u: {
            out = vec4<f32>(glow_scale(vec2<f32>(0.0, a.x)), select(0.0, 1.0, depth_break(a.z, a.w, b.x)),
                select(0.0, 1.0, bends(b.y, b.z, b.w, c.x)), f32(refine_half(u32(c.y), u32(c.z))));
        }
        case 14u: {
            out.x = select(0.0, 1.0, sample_break(SampleKey(a.x, u32(a.y), 0.0), SampleKey(a.z, u32(a.w), 0.0), b.x));
        }
        case 15u: { out = vec4<f32>(clip_ray_to_cone(a.xyz, b.xyz, c.xyz, a.w, c.w, d.x), 0.0); }
        case 16u: { out.x = cone_falloff(a.x, a.y, a.z); }
        case 17u: { out = vec4<f32>(directional_density(Medium(a.x, a.y, a.z), b.xy, b.z), exp_ratio(b.w), 0.0, 0.0); }
        case 18u: {
            let tail = directional_tail(Medium(a.x, a.y, a.z), b.xy);
            out = vec4<f32>(directional_tail_value(tail, b.z), tail.t_anchor, tail.scale, tail.k);
        }
        case 19u: { out = vec4<f32>(clip_ray_to_sphere(a.x, a.y, a.z, a.w, b.x), 0.0); }
        default: {}
    }
    outputs[i] = out;
}
