// segments.wgsl — paper Section 3.4: each spoke of the radial shadow map run-length encoded into shadow
// segments of constant versine. One invocation per spoke, as in the paper (twin of
// radial::segments::build_spoke_segments).

@group(0) @binding(0) var<uniform> frame: FrameUniforms;
@group(0) @binding(1) var<storage, read> spokes: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> radial_map: array<vec2<f32>>;
// per segment: end (fraction of the radial range), versine (NO_OCCLUDER: lit)
@group(0) @binding(3) var<storage, read_write> segments: array<vec2<f32>>;
// per spoke: stored, needed
@group(0) @binding(4) var<storage, read_write> counts: array<vec2<u32>>;

var<private> spoke_base: u32;
var<private> stored: u32;
var<private> needed: u32;

fn push_segment(end_texel: u32, value: f32) {
    if (stored < frame.max_segments) {
        segments[spoke_base + stored] = vec2<f32>(f32(end_texel) / f32(frame.steps), value);
        stored += 1u;
    }
    needed += 1u;
}

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    if (gid.x < frame.spokes) {
        build_spoke_segments(gid.x);
    }
}

// Encodes spoke i into at most max_segments segments and records how many it needed.
fn build_spoke_segments(i: u32) {
    spoke_base = i * frame.max_segments;
    stored = 0u;
    needed = 0u;
    let spoke = spokes[i];
    if (spoke.y > spoke.x) {
        let steps = frame.steps;
        let row = i * steps;
        var lit = true;
        var lo = 0.0;
        var hi = 0.0;
        for (var j = 0u; j < steps; j++) {
            let t = radial_map[row + j];
            let object = t.x < 1e38;
            if (j == 0u) {
                lit = !object;
                lo = t.x;
                hi = t.y;
                continue;
            }
            if (lit && !object) {
                continue;
            }
            if (!lit && object && max(lo, t.x) <= min(hi, t.y)) {
                lo = max(lo, t.x);
                hi = min(hi, t.y);
                continue;
            }
            push_segment(j, select(0.5 * (lo + hi), NO_OCCLUDER, lit));
            lit = !object;
            lo = t.x;
            hi = t.y;
        }
        push_segment(steps, select(0.5 * (lo + hi), NO_OCCLUDER, lit));
    }
    counts[i] = vec2<u32>(stored, needed);
}
