// epipolar_math.wgsl — the epipolar sampling's pure functions (twins in crate::epipolar_sampling), apart
// from the pass's bindings so that the twin tests can call them.

// twin: crate::epipolar_sampling::depth_break
fn depth_break(t_a: f32, t_b: f32, threshold: f32) -> bool {
    return abs(t_a - t_b) > threshold * min(t_a, t_b);
}

// twin: crate::epipolar_sampling::bends
fn bends(before: f32, mid: f32, after: f32, threshold: f32) -> bool {
    return abs(mid - 0.5 * (before + after)) > threshold * abs(mid);
}

struct SampleKey {
    t: f32,
    state: u32,
    unshadowed: f32,
}

// twin: crate::epipolar_sampling::sample_break
fn sample_break(a: SampleKey, b: SampleKey, threshold: f32) -> bool {
    return a.state != b.state || depth_break(a.t, b.t, threshold);
}

// twin: crate::epipolar_sampling::refine_half
fn refine_half(j: u32, step: u32) -> u32 {
    if (j % step == 0u) {
        return 0u;
    }
    return 1u << countTrailingZeros(j);
}

const MAX_TAP_SPREAD: f32 = 0.25;

// twin: crate::epipolar_sampling::spread_too_far
fn spread_too_far(lo: f32, hi: f32) -> bool {
    return hi - lo > MAX_TAP_SPREAD * hi;
}
