// The twin harness (tests/twins.rs): the bindings and the walks' `boundary` hook. The harness appends a
// `main` that evaluates one twin per invocation on four input vec4s, from the twin's entry in the registry.
@group(0) @binding(0) var<storage, read> inputs: array<vec4<f32>>;
@group(0) @binding(1) var<storage, read_write> outputs: array<vec4<f32>>;
// x: the number of cases
@group(0) @binding(2) var<uniform> params: vec4<u32>;
@group(0) @binding(3) var<storage, read> segments: array<f32>;
@group(0) @binding(4) var airlight: texture_2d<f32>;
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
