// epipolar_sampling.wgsl — epipolar sampling on radial segments (twin of crate::epipolar_sampling): the
// radial walk (inscatter() of radial_inscatter.wgsl) at a few samples along each slice's screen line,
// interpolated along the lines and then to the pixels. Entry points, in the order the pass runs them:
//   keys          per sample: camera depth, end state and unshadowed in-scatter
//   sources       per sample: is it walked? (steps, breaks, bends) -> appended to the source list
//   source_groups one invocation: the walk's indirect dispatch from the list's length
//   walk_sources  per listed source: the radial walk, scaled by glow_scale
//   interpolate   per other sample: linear between its nearest sources
//   unwarp        per pixel: bilateral taps of the two nearest slices, else the walk itself
// Group 0 is the radial in-scatter pass's (radial_inscatter.wgsl).

// Count the sources, direct pixels and their segments (the statistics).
override EPIPOLAR_STATS: bool = true;

struct EpipolarParams {
    samples_per_slice: u32,
    step: u32,
    depth_threshold: f32,
    bend_threshold: f32,
    slices: u32,
    slots: u32,
    _pad0: u32,
    _pad1: u32,
}

// Twin of SliceLine.
struct SliceLine {
    start: vec2<f32>,
    end: vec2<f32>,
    samples: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

struct SourceList {
    count: atomic<u32>,
    // sample indices (slice * samples_per_slice + j)
    items: array<u32>,
}

struct SourceCount {
    count: u32,
}

@group(1) @binding(0) var<uniform> epi: EpipolarParams;
@group(1) @binding(1) var<storage, read> lines: array<SliceLine>;
@group(1) @binding(2) var front_map: texture_2d<f32>;
@group(1) @binding(3) var<storage, read_write> sample_depth: array<f32>;
// end_state << 2, | FLAG_SOURCE once walked
@group(1) @binding(4) var<storage, read_write> sample_flags: array<u32>;
@group(1) @binding(5) var<storage, read_write> sample_unshadowed: array<f32>;
// in-scatter times glow_scale; INVALID where unusable
@group(1) @binding(6) var<storage, read_write> sample_inscatter: array<f32>;
@group(1) @binding(7) var<storage, read_write> sources: SourceList;
// sources' segments, direct pixels, direct pixels' segments
@group(1) @binding(8) var<storage, read_write> epi_stats: array<atomic<u32>, 3>;
// source_groups' own group (the workgroups are the walk's indirect argument, which it may not bind)
@group(2) @binding(0) var<storage, read> source_count: SourceCount;
@group(2) @binding(1) var<storage, read_write> source_workgroups: array<u32, 3>;

const FLAG_SOURCE: u32 = 1u;
const INVALID: f32 = -1e30;
const END_LIT_BIAS: f32 = 0.01;
const END_INSET: f32 = 1e-3;
const MIN_UNWARP_WEIGHT: f32 = 1e-3;
const GROUP: u32 = 64u;
const MAX_GROUPS_X: u32 = 65535u;

fn sample_position(line: SliceLine, j: u32) -> vec2<f32> {
    return line.start + (line.end - line.start) * (f32(j) / f32(max(line.samples - 1u, 1u)));
}

// The camera depth of the pixel containing screen point p.
fn depth_at(p: vec2<f32>) -> f32 {
    let x = min(u32(max(p.x, 0.0)), frame.width - 1u);
    let y = min(u32(max(p.y, 0.0)), frame.height - 1u);
    return textureLoad(t_hit_map, vec2<i32>(i32(x), i32(y)), 0).r;
}

fn depth_break(t_a: f32, t_b: f32, threshold: f32) -> bool {
    return abs(t_a - t_b) > threshold * min(t_a, t_b);
}

fn glow_scale(h: f32, near: f32) -> f32 {
    return sqrt(h * h + near * near);
}

fn end_state(r: PrimaryRay, t_hit: f32) -> u32 {
    if (!r.valid) {
        return 0u;
    }
    let t_end = r.t_max - END_INSET * (r.t_max - r.t_min);
    let c = frame.eye_clip + t_end * r.dir_clip;
    let texel = texel_of_ndc(c.xy / c.w, frame.shadow_map);
    var lit = false;
    if (texel.z != 0) {
        lit = light_distance(r.light, t_end) <= textureLoad(front_map, texel.xy, 0).r * (1.0 + END_LIT_BIAS);
    }
    return 1u + select(0u, 2u, lit) + select(0u, 4u, r.t_max < t_hit * (1.0 - 1e-4));
}

fn unshadowed(r: PrimaryRay) -> f32 {
    if (!r.valid) {
        return 0.0;
    }
    let tail = tail_ray(frame_medium(frame), r.light);
    return (inscatter_tail(tail, r.t_min) - inscatter_tail(tail, r.t_max)) * glow_scale(r.light.y, frame.light_near);
}

fn bends(before: f32, mid: f32, after: f32, threshold: f32) -> bool {
    return abs(mid - 0.5 * (before + after)) > threshold * abs(mid);
}

struct SampleKey {
    t: f32,
    state: u32,
    unshadowed: f32,
}

fn sample_break(a: SampleKey, b: SampleKey, threshold: f32) -> bool {
    return a.state != b.state || depth_break(a.t, b.t, threshold);
}

fn refine_half(j: u32, step: u32) -> u32 {
    if (j % step == 0u) {
        return 0u;
    }
    return 1u << countTrailingZeros(j);
}

fn is_source(j: u32, samples: u32, before: SampleKey, prev: SampleKey, key: SampleKey, next: SampleKey, after: SampleKey) -> bool {
    return j % epi.step == 0u
        || j + 1u == samples
        || (j > 0u && sample_break(prev, key, epi.depth_threshold))
        || (j + 1u < samples && sample_break(key, next, epi.depth_threshold))
        || bends(before.unshadowed, key.unshadowed, after.unshadowed, epi.bend_threshold);
}

// The ray of sample j of a line, ending at the camera depth there.
fn sample_ray(line: SliceLine, j: u32, t: f32) -> PrimaryRay {
    let p = sample_position(line, j);
    return primary_ray(frame, ray_through(frame, p.x, p.y), t);
}

fn slot_index(wg: vec3<u32>, local: u32) -> u32 {
    return (wg.y * MAX_GROUPS_X + wg.x) * GROUP + local;
}

@compute @workgroup_size(64)
fn keys(@builtin(workgroup_id) wg: vec3<u32>, @builtin(local_invocation_index) local: u32) {
    let index = slot_index(wg, local);
    if (index >= epi.slots) {
        return;
    }
    let line = lines[index / epi.samples_per_slice];
    let j = index % epi.samples_per_slice;
    if (j >= line.samples) {
        return;
    }
    let t = depth_at(sample_position(line, j));
    let r = sample_ray(line, j, t);
    sample_depth[index] = t;
    sample_flags[index] = end_state(r, t) << 2u;
    sample_unshadowed[index] = unshadowed(r);
}

fn key_at(index: u32) -> SampleKey {
    return SampleKey(sample_depth[index], sample_flags[index] >> 2u, sample_unshadowed[index]);
}

@compute @workgroup_size(64)
fn find_sources(@builtin(workgroup_id) wg: vec3<u32>, @builtin(local_invocation_index) local: u32) {
    let index = slot_index(wg, local);
    if (index >= epi.slots) {
        return;
    }
    let line = lines[index / epi.samples_per_slice];
    let j = index % epi.samples_per_slice;
    if (j >= line.samples) {
        return;
    }
    let base = index - j;
    let last = line.samples - 1u;
    let half = refine_half(j, epi.step);
    let key = key_at(index);
    var before = key;
    var after = key;
    if (half != 0u) {
        before = key_at(base + j - half);
        after = key_at(base + min(j + half, last));
    }
    let prev = key_at(base + select(j - 1u, 0u, j == 0u));
    let next = key_at(base + min(j + 1u, last));
    if (is_source(j, line.samples, before, prev, key, next, after)) {
        let slot = atomicAdd(&sources.count, 1u);
        sources.items[slot] = index;
    }
}

// One invocation: the walk's workgroups for the list, as x × y within the per-dimension limit.
@compute @workgroup_size(1)
fn source_groups() {
    let groups = (source_count.count + GROUP - 1u) / GROUP;
    source_workgroups[0] = min(groups, MAX_GROUPS_X);
    source_workgroups[1] = (groups + MAX_GROUPS_X - 1u) / MAX_GROUPS_X;
    source_workgroups[2] = 1u;
}

var<workgroup> group_source_reads: atomic<u32>;

@compute @workgroup_size(64)
fn walk_sources(@builtin(workgroup_id) wg: vec3<u32>, @builtin(local_invocation_index) local: u32) {
    if (local == 0u) {
        atomicStore(&group_source_reads, 0u);
    }
    workgroupBarrier();
    let n = slot_index(wg, local);
    if (n < atomicLoad(&sources.count)) {
        let index = sources.items[n];
        let line = lines[index / epi.samples_per_slice];
        let r = sample_ray(line, index % epi.samples_per_slice, sample_depth[index]);
        let p = inscatter(r);
        sample_inscatter[index] = select(p.value * glow_scale(r.light.y, frame.light_near), INVALID, p.fell_back);
        sample_flags[index] |= FLAG_SOURCE;
        if (EPIPOLAR_STATS) {
            atomicAdd(&group_source_reads, p.reads);
        }
    }
    workgroupBarrier();
    if (EPIPOLAR_STATS && local == 0u) {
        atomicAdd(&epi_stats[0], atomicLoad(&group_source_reads));
    }
}

fn is_walked(index: u32) -> bool {
    return (sample_flags[index] & FLAG_SOURCE) != 0u;
}

// Twin of interpolate_along_line: between the nearest sources on either side (a step-grid sample and the
// last sample are always sources, so neither scan passes them).
@compute @workgroup_size(64)
fn interpolate(@builtin(workgroup_id) wg: vec3<u32>, @builtin(local_invocation_index) local: u32) {
    let index = slot_index(wg, local);
    if (index >= epi.slots) {
        return;
    }
    let line = lines[index / epi.samples_per_slice];
    let j = index % epi.samples_per_slice;
    if (j >= line.samples || is_walked(index)) {
        return;
    }
    let base = index - j;
    var left = j - 1u;
    while (!is_walked(base + left)) {
        left -= 1u;
    }
    var right = j + 1u;
    while (!is_walked(base + right)) {
        right += 1u;
    }
    let a = sample_inscatter[base + left];
    let b = sample_inscatter[base + right];
    let w = f32(j - left) / f32(right - left);
    sample_inscatter[index] = select(a + w * (b - a), INVALID, a == INVALID || b == INVALID);
}

struct Tap {
    index: u32,
    weight: f32,
}

// Twin of unwarp_taps: the two slices nearest to angular fraction `fraction`, and on each the two samples
// bracketing the pixel's projection onto its line (weight 0 where there is none).
fn unwarp_taps(fraction: f32, full: bool, pixel: vec2<f32>) -> array<Tap, 4> {
    var taps = array<Tap, 4>(Tap(0u, 0.0), Tap(0u, 0.0), Tap(0u, 0.0), Tap(0u, 0.0));
    let spokes = i32(epi.slices);
    let f = fraction * f32(spokes) - 0.5;
    let i0 = floor(f);
    let phi = f - i0;
    for (var k = 0; k < 2; k++) {
        var slice = i32(i0) + k;
        let slice_weight = select(1.0 - phi, phi, k == 1);
        if (full) {
            slice = ((slice % spokes) + spokes) % spokes;
        }
        if (slice < 0 || slice >= spokes) {
            continue;
        }
        let line = lines[slice];
        if (line.samples < 2u) {
            continue;
        }
        let ab = line.end - line.start;
        let last = f32(line.samples - 1u);
        let s = dot(pixel - line.start, ab) / max(dot(ab, ab), 1e-12) * last;
        if (!(s >= -1.0 && s <= last + 1.0)) {
            continue;
        }
        let sc = clamp(s, 0.0, last);
        let j0 = min(u32(floor(sc)), line.samples - 2u);
        let psi = sc - f32(j0);
        let base = u32(slice) * epi.samples_per_slice + j0;
        taps[2 * k] = Tap(base, slice_weight * (1.0 - psi));
        taps[2 * k + 1] = Tap(base + 1u, slice_weight * psi);
    }
    return taps;
}

struct Unwarped {
    value: f32,
    valid: bool,
}

// Twin of EpipolarSamples::unwarp.
fn unwarp_pixel(r: PrimaryRay, pixel: vec2<f32>, t_pixel: f32) -> Unwarped {
    let s = ray_spoke(frame.eye_clip, frame.epipole, r.dir_clip);
    if (!s.valid) {
        return Unwarped(0.0, false);
    }
    let fraction = angular_fraction(frame.angular_start, frame.angular_width, s.angle);
    let taps = unwarp_taps(fraction, frame.angular_width >= TAU, pixel);
    var sum = 0.0;
    var total = 0.0;
    for (var k = 0; k < 4; k++) {
        let tap = taps[k];
        if (tap.weight > 0.0) {
            let v = sample_inscatter[tap.index];
            if (v != INVALID && !depth_break(sample_depth[tap.index], t_pixel, epi.depth_threshold)) {
                sum += tap.weight * v;
                total += tap.weight;
            }
        }
    }
    return Unwarped(sum / (max(total, 1e-30) * glow_scale(r.light.y, frame.light_near)), total >= MIN_UNWARP_WEIGHT);
}

var<workgroup> group_direct: atomic<u32>;
var<workgroup> group_direct_reads: atomic<u32>;

@compute @workgroup_size(8, 8)
fn unwarp(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(local_invocation_index) local: u32) {
    if (local == 0u) {
        atomicStore(&group_direct, 0u);
        atomicStore(&group_direct_reads, 0u);
    }
    workgroupBarrier();
    if (gid.x < frame.width && gid.y < frame.height) {
        let t_pixel = textureLoad(t_hit_map, vec2<i32>(gid.xy), 0).r;
        let r = primary_ray(frame, pixel_ray(frame, gid.xy), t_pixel);
        var u = Unwarped(0.0, true);
        if (r.valid) {
            u = unwarp_pixel(r, vec2<f32>(gid.xy) + vec2<f32>(0.5), t_pixel);
        }
        if (u.valid) {
            textureStore(inscatter_out, vec2<i32>(gid.xy), vec4<f32>(u.value * frame.light_intensity, 1.0));
        } else {
            let p = inscatter(r);
            if (p.fell_back) {
                let slot = atomicAdd(&march_list.count, 1u);
                march_list.pixels[slot] = gid.x | (gid.y << 16u);
            } else {
                textureStore(inscatter_out, vec2<i32>(gid.xy), vec4<f32>(p.value * frame.light_intensity, 1.0));
            }
            if (EPIPOLAR_STATS) {
                atomicAdd(&group_direct, 1u);
                atomicAdd(&group_direct_reads, p.reads);
            }
        }
    }
    workgroupBarrier();
    if (EPIPOLAR_STATS && local == 0u) {
        atomicAdd(&epi_stats[1], atomicLoad(&group_direct));
        atomicAdd(&epi_stats[2], atomicLoad(&group_direct_reads));
    }
}
