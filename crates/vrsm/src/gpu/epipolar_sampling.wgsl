// epipolar_sampling.wgsl — epipolar sampling on radial segments (twin of crate::epipolar_sampling): the
// radial walk (inscatter() of spoke_inscatter.wgsl) at a few samples along each slice's screen line,
// interpolated along the lines and then to the pixels. Entry points, in the order the pass runs them:
//   keys          per sample: camera depth, end state and unshadowed in-scatter
//   sources       per sample: is it walked? (steps, breaks, bends) -> appended to the source list
//   walk_sources  per listed source: the radial walk, scaled by glow_scale
//   interpolate   per other sample: linear between its nearest sources
//   unwarp        per pixel: bilateral taps of the two nearest slices, else onto the direct list
//   walk_direct   per listed pixel: the radial walk
// Groups 0 and 1 are the spoke walks' (spoke_inscatter.wgsl) and the spoke data's (spoke_segments.wgsl);
// with group 2, its own, they bind 8 storage buffers, all that WebGPU grants a stage by default.

// Count the sources, direct pixels and their segments (the statistics).
override EPIPOLAR_STATS: bool = true;

// `EpipolarParams` and `SliceLine` are declared once in Rust (gpu/epipolar_sampling.rs and
// src/epipolar_sampling.rs); their WGSL declarations are generated from them and included before this file.

// A list's length and its walk's indirect dispatch (`groups`, raised by the workgroups that append, as
// list_workgroups in shared.wgsl says; copied to the dispatch buffer, since the walk binds the list too).
struct ListHeader {
    count: atomic<u32>,
    groups: array<atomic<u32>, 3>,
}

// The lists, the source masks and the statistics, in one buffer (EpipolarLists in Rust).
struct EpipolarLists {
    // sample indices (slice * samples_per_slice + j), from words[epi.source_items]
    sources: ListHeader,
    // pixels (x | y << 16) without a valid sample, from words[epi.direct_items]
    direct: ListHeader,
    // sources' segments, direct pixels, direct pixels' segments, (padding)
    stats: array<atomic<u32>, 4>,
    // the source masks (per slice and step interval j / step: bit j % step set for each source), then the
    // two lists' items
    words: array<atomic<u32>>,
}

@group(2) @binding(0) var<uniform> epi: EpipolarParams;
@group(2) @binding(1) var<storage, read> lines: array<SliceLine>;
@group(2) @binding(2) var front_map: texture_2d<f32>;
// per sample: camera depth, in-scatter times glow_scale (INVALID where unusable), end state (as bits),
// unshadowed in-scatter; one record, so that a pixel's tap is one read. Then, from epi.slots on, per
// sample: the second and third channels' in-scatter times glow_scale in xy (COLOURED_MEDIUM; the first is
// the record's y), read with sample_gb
@group(2) @binding(3) var<storage, read_write> samples: array<vec4<f32>>;
@group(2) @binding(4) var<storage, read_write> lists: EpipolarLists;

const INVALID: f32 = -1e30;
const END_LIT_BIAS: f32 = 0.01;
const END_INSET: f32 = 1e-3;
const MIN_UNWARP_WEIGHT: f32 = 1e-3;
const EPIPOLE_DIRECT_RADIUS: f32 = 2.0;

// The second and third channels' in-scatter of sample `index` (a coloured medium's).
fn sample_gb(index: u32) -> vec2<f32> {
    return samples[epi.slots + index].xy;
}

fn set_sample_gb(index: u32, gb: vec2<f32>) {
    samples[epi.slots + index] = vec4<f32>(gb, 0.0, 0.0);
}

// twin: crate::epipolar_sampling::SliceLine::sample_position
fn sample_position(line: SliceLine, j: u32) -> vec2<f32> {
    return line.start + (line.end - line.start) * (f32(j) / f32(max(line.samples - 1u, 1u)));
}

// The camera depth of the pixel containing screen point p.
fn depth_at(p: vec2<f32>) -> f32 {
    let x = min(u32(max(p.x, 0.0)), frame.width - 1u);
    let y = min(u32(max(p.y, 0.0)), frame.height - 1u);
    return textureLoad(t_hit_map, vec2<i32>(i32(x), i32(y)), 0).r;
}

// twin: crate::epipolar_sampling::end_state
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

// twin: crate::epipolar_sampling::unshadowed
fn unshadowed(r: PrimaryRay) -> f32 {
    if (!r.valid) {
        return 0.0;
    }
    // Summed over the medium's channels.
    let m = frame_medium(frame);
    let tails = tail_rays(m, r.light);
    var v: vec3<f32>;
    if (r.in_band) {
        v = cone_tail_rgb(m, r, tails, r.t_min);
    } else {
        v = inscatter_tail_rgb(tails, r.t_min) - inscatter_tail_rgb(tails, r.t_max);
    }
    return (v.x + v.y + v.z) * glow_scale(r.light);
}

// twin: crate::epipolar_sampling::is_source
fn is_source(
    j: u32, samples: u32, before: SampleKey, prev: SampleKey, key: SampleKey, next: SampleKey, after: SampleKey,
) -> bool {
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

@compute @workgroup_size(64)
fn keys(@builtin(workgroup_id) wg: vec3<u32>, @builtin(local_invocation_index) local: u32) {
    let index = list_index(wg, local);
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
    samples[index] = vec4<f32>(t, 0.0, bitcast<f32>(end_state(r, t)), unshadowed(r));
}

fn key_at(index: u32) -> SampleKey {
    let record = samples[index];
    return SampleKey(record.x, bitcast<u32>(record.z), record.w);
}

// The workgroup's sources, appended to the list with one global atomic per workgroup.
var<workgroup> group_sources: atomic<u32>;
var<workgroup> group_sources_first: u32;

// Is sample `index` a source (a break, a bend, or a step)? Its slice's mask records it.
fn find_source(index: u32) -> bool {
    if (index >= epi.slots) {
        return false;
    }
    let line = lines[index / epi.samples_per_slice];
    let j = index % epi.samples_per_slice;
    if (j >= line.samples) {
        return false;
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
    if (!is_source(j, line.samples, before, prev, key, next, after)) {
        return false;
    }
    let slice = index / epi.samples_per_slice;
    atomicOr(&lists.words[slice * epi.intervals + j / epi.step], 1u << (j % epi.step));
    return true;
}

@compute @workgroup_size(64)
fn find_sources(@builtin(workgroup_id) wg: vec3<u32>, @builtin(local_invocation_index) local: u32) {
    if (local == 0u) {
        atomicStore(&group_sources, 0u);
    }
    workgroupBarrier();
    let index = list_index(wg, local);
    var slot = NO_SLOT;
    if (find_source(index)) {
        slot = atomicAdd(&group_sources, 1u);
    }
    workgroupBarrier();
    if (local == 0u) {
        let found = atomicLoad(&group_sources);
        if (found > 0u) {
            group_sources_first = atomicAdd(&lists.sources.count, found);
            let groups = list_workgroups(group_sources_first + found);
            atomicMax(&lists.sources.groups[0], groups.x);
            atomicMax(&lists.sources.groups[1], groups.y);
            atomicMax(&lists.sources.groups[2], groups.z);
        }
    }
    workgroupBarrier();
    if (slot != NO_SLOT) {
        atomicStore(&lists.words[epi.source_items + group_sources_first + slot], index);
    }
}

var<workgroup> group_source_reads: atomic<u32>;

@compute @workgroup_size(64)
fn walk_sources(@builtin(workgroup_id) wg: vec3<u32>, @builtin(local_invocation_index) local: u32) {
    if (local == 0u) {
        atomicStore(&group_source_reads, 0u);
    }
    workgroupBarrier();
    let n = list_index(wg, local);
    if (n < atomicLoad(&lists.sources.count)) {
        let index = atomicLoad(&lists.words[epi.source_items + n]);
        let line = lines[index / epi.samples_per_slice];
        let r = sample_ray(line, index % epi.samples_per_slice, samples[index].x);
        let p = inscatter(r);
        let scaled = p.value * glow_scale(r.light);
        samples[index].y = select(scaled.x, INVALID, p.fell_back);
        if (COLOURED_MEDIUM) {
            set_sample_gb(index, scaled.yz);
        }
        if (EPIPOLAR_STATS) {
            atomicAdd(&group_source_reads, p.reads);
        }
    }
    workgroupBarrier();
    if (EPIPOLAR_STATS && local == 0u) {
        atomicAdd(&lists.stats[0], atomicLoad(&group_source_reads));
    }
}

// Between the nearest sources on either side, found in the sample's step interval's source mask (its first
// sample, on the step grid, is always a source; past the interval's last source the next is the next
// interval's first sample, or the line's last).
// twin: crate::epipolar_sampling::interpolate_along_line
@compute @workgroup_size(64)
fn interpolate(@builtin(workgroup_id) wg: vec3<u32>, @builtin(local_invocation_index) local: u32) {
    let index = list_index(wg, local);
    if (index >= epi.slots) {
        return;
    }
    let slice = index / epi.samples_per_slice;
    let line = lines[slice];
    let j = index % epi.samples_per_slice;
    let bit = j % epi.step;
    let mask = atomicLoad(&lists.words[slice * epi.intervals + j / epi.step]);
    if (j >= line.samples || ((mask >> bit) & 1u) != 0u) {
        return;
    }
    let base = index - j;
    let first = j - bit;
    let left = first + 31u - countLeadingZeros(mask & ((1u << bit) - 1u));
    let above = (mask >> bit) >> 1u;
    var right = min(first + epi.step, line.samples - 1u);
    if (above != 0u) {
        right = j + 1u + countTrailingZeros(above);
    }
    let a = samples[base + left].y;
    let b = samples[base + right].y;
    let w = f32(j - left) / f32(right - left);
    // Sources too far apart to interpolate between (judged on the channel sum of a coloured medium).
    var key_a = a;
    var key_b = b;
    if (COLOURED_MEDIUM) {
        let ga = sample_gb(base + left);
        let gb = sample_gb(base + right);
        set_sample_gb(index, ga + w * (gb - ga));
        key_a += ga.x + ga.y;
        key_b += gb.x + gb.y;
    }
    let steep = spread_too_far(min(key_a, key_b), max(key_a, key_b));
    samples[index].y = select(a + w * (b - a), INVALID, a == INVALID || b == INVALID || steep);
}

// The two taps of one slice (one half of unwarp_taps'): the samples bracketing the pixel's projection
// onto the slice's line, with weights slice_weight (1 - psi) and slice_weight psi; weight 0 where there are
// none. Written without arrays: a private array indexed in a loop is slow on some drivers.
struct SliceTaps {
    index: u32,
    w0: f32,
    w1: f32,
}

// twin: crate::epipolar_sampling::unwarp_taps
fn slice_taps(slice_in: i32, slice_weight: f32, full: bool, pixel: vec2<f32>) -> SliceTaps {
    let none = SliceTaps(0u, 0.0, 0.0);
    let spokes = i32(epi.slices);
    var slice = slice_in;
    if (full) {
        slice = ((slice % spokes) + spokes) % spokes;
    }
    if (slice < 0 || slice >= spokes) {
        return none;
    }
    let line = lines[slice];
    if (line.samples < 2u) {
        return none;
    }
    let ab = line.end - line.start;
    let last = f32(line.samples - 1u);
    let s = dot(pixel - line.start, ab) / max(dot(ab, ab), 1e-12) * last;
    if (!(s >= -1.0 && s <= last + 1.0)) {
        return none;
    }
    let sc = clamp(s, 0.0, last);
    let j0 = min(u32(floor(sc)), line.samples - 2u);
    let psi = sc - f32(j0);
    return SliceTaps(u32(slice) * epi.samples_per_slice + j0, slice_weight * (1.0 - psi), slice_weight * psi);
}

// A tap's sample record, or an unusable one where the tap has no weight.
fn load_tap(index: u32, weight: f32) -> vec4<f32> {
    if (weight > 0.0) {
        return samples[index];
    }
    return vec4<f32>(0.0, INVALID, 0.0, 0.0);
}

// Whether a tap's sample is valid and sees the pixel's surface.
fn tap_usable(record: vec4<f32>, t_pixel: f32) -> bool {
    return record.y != INVALID && !depth_break(record.x, t_pixel, epi.depth_threshold);
}

// The lowest and highest end state (x, y) of the usable taps so far.
fn tap_states(acc: vec2<u32>, record: vec4<f32>, t_pixel: f32) -> vec2<u32> {
    if (!tap_usable(record, t_pixel)) {
        return acc;
    }
    let state = bitcast<u32>(record.z);
    return vec2<u32>(min(acc.x, state), max(acc.y, state));
}

// The taps' weighted sums so far: the first channel, the total weight, the lowest and highest value (the
// channels' sum for a coloured medium, as EpipolarSamples::unwarp's spread), and the other two channels.
struct TapSum {
    acc: vec4<f32>,
    gb: vec2<f32>,
    // the lowest and highest value of every valid tap (of another depth or end state too), and whether
    // such a tap was dropped
    all_lo: f32,
    all_hi: f32,
    dropped: bool,
}

// One tap's contribution if it is usable and its ray ends in `state`.
fn add_tap(sum: TapSum, index: u32, record: vec4<f32>, weight: f32, t_pixel: f32, state: u32) -> TapSum {
    if (record.y == INVALID) {
        return sum;
    }
    let v = record.y;
    var out = sum;
    var spread = v;
    var gb = vec2<f32>(0.0);
    if (COLOURED_MEDIUM) {
        gb = sample_gb(index);
        spread = v + gb.x + gb.y;
    }
    out.all_lo = min(sum.all_lo, spread);
    out.all_hi = max(sum.all_hi, spread);
    if (!tap_usable(record, t_pixel) || bitcast<u32>(record.z) != state) {
        out.dropped = true;
        return out;
    }
    if (COLOURED_MEDIUM) {
        out.gb += weight * gb;
    }
    out.acc = vec4<f32>(sum.acc.x + weight * v, sum.acc.y + weight, min(sum.acc.z, spread), max(sum.acc.w, spread));
    return out;
}

struct Unwarped {
    value: vec3<f32>,
    valid: bool,
}

// twin: crate::epipolar_sampling::EpipolarSamples::unwarp
fn unwarp_pixel(r: PrimaryRay, pixel: vec2<f32>, t_pixel: f32) -> Unwarped {
    let to_epipole = pixel - epi.screen_epipole;
    if (dot(to_epipole, to_epipole) < EPIPOLE_DIRECT_RADIUS * EPIPOLE_DIRECT_RADIUS) {
        return Unwarped(vec3<f32>(0.0), false);
    }
    let s = ray_spoke(frame.eye_clip, frame.epipole, r.dir_clip);
    if (!s.valid) {
        return Unwarped(vec3<f32>(0.0), false);
    }
    let fraction = angular_fraction(frame.angular_start, frame.angular_width, s.angle);
    let full = frame.angular_width >= TAU;
    let f = fraction * f32(epi.slices) - 0.5;
    let i0 = floor(f);
    let phi = f - i0;
    let a = slice_taps(i32(i0), 1.0 - phi, full, pixel);
    let b = slice_taps(i32(i0) + 1, phi, full, pixel);
    let ra = load_tap(a.index, a.w0);
    let rb = load_tap(a.index + 1u, a.w1);
    let rc = load_tap(b.index, b.w0);
    let rd = load_tap(b.index + 1u, b.w1);
    // The pixel's own end state only where the samples' states differ (twin of EpipolarSamples::unwarp).
    var states = vec2<u32>(0xffffffffu, 0u);
    states = tap_states(states, ra, t_pixel);
    states = tap_states(states, rb, t_pixel);
    states = tap_states(states, rc, t_pixel);
    states = tap_states(states, rd, t_pixel);
    var state = states.x;
    if (states.x != states.y && states.x != 0xffffffffu) {
        state = end_state(r, t_pixel);
    }
    var sum = TapSum(vec4<f32>(0.0, 0.0, 3.4e38, 0.0), vec2<f32>(0.0), 3.4e38, 0.0, false);
    sum = add_tap(sum, a.index, ra, a.w0, t_pixel, state);
    sum = add_tap(sum, a.index + 1u, rb, a.w1, t_pixel, state);
    sum = add_tap(sum, b.index, rc, b.w0, t_pixel, state);
    sum = add_tap(sum, b.index + 1u, rd, b.w1, t_pixel, state);
    let acc = sum.acc;
    // Taps left out on one side of a depth or state change, whose values differ from the rest: the pixel
    // would extrapolate a ramp (twin of EpipolarSamples::unwarp's `one_sided`).
    let one_sided = sum.dropped && spread_too_far(sum.all_lo, sum.all_hi);
    let valid = acc.y >= MIN_UNWARP_WEIGHT && !one_sided && !spread_too_far(acc.z, acc.w);
    let value = channels_or_first(vec3<f32>(acc.x, sum.gb));
    return Unwarped(value / (max(acc.y, 1e-30) * glow_scale(r.light)), valid);
}

var<workgroup> group_direct: atomic<u32>;
var<workgroup> group_direct_first: u32;

// The pixels interpolate; those without a valid sample go to the direct list, walked by walk_direct (one
// global atomic per workgroup appends them).
@compute @workgroup_size(8, 8)
fn unwarp(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(local_invocation_index) local: u32) {
    if (local == 0u) {
        atomicStore(&group_direct, 0u);
    }
    workgroupBarrier();
    var slot = NO_SLOT;
    if (gid.x < frame.width && gid.y < frame.height) {
        let t_pixel = textureLoad(t_hit_map, vec2<i32>(gid.xy), 0).r;
        let r = primary_ray(frame, pixel_ray(frame, gid.xy), t_pixel);
        var u = Unwarped(vec3<f32>(0.0), true);
        if (r.valid) {
            u = unwarp_pixel(r, vec2<f32>(gid.xy) + vec2<f32>(0.5), t_pixel);
        }
        if (u.valid) {
            store_inscatter(vec2<i32>(gid.xy), u.value * frame.light_intensity);
        } else {
            slot = atomicAdd(&group_direct, 1u);
        }
    }
    workgroupBarrier();
    if (local == 0u) {
        let direct = atomicLoad(&group_direct);
        if (direct > 0u) {
            group_direct_first = atomicAdd(&lists.direct.count, direct);
            let groups = list_workgroups(group_direct_first + direct);
            atomicMax(&lists.direct.groups[0], groups.x);
            atomicMax(&lists.direct.groups[1], groups.y);
            atomicMax(&lists.direct.groups[2], groups.z);
        }
        if (EPIPOLAR_STATS) {
            atomicAdd(&lists.stats[1], direct);
        }
    }
    workgroupBarrier();
    if (slot != NO_SLOT) {
        atomicStore(&lists.words[epi.direct_items + group_direct_first + slot], gid.x | (gid.y << 16u));
    }
}

var<workgroup> group_direct_reads: atomic<u32>;
var<workgroup> group_direct_marched: atomic<u32>;
var<workgroup> group_direct_marched_first: u32;

// The pixels of the direct list walk their own spoke (the radial method's inscatter()); those that must be
// marched go on to the radial march's list (one global atomic per workgroup).
@compute @workgroup_size(64)
fn walk_direct(@builtin(workgroup_id) wg: vec3<u32>, @builtin(local_invocation_index) local: u32) {
    if (local == 0u) {
        atomicStore(&group_direct_reads, 0u);
        atomicStore(&group_direct_marched, 0u);
    }
    workgroupBarrier();
    let n = list_index(wg, local);
    var slot = NO_SLOT;
    var packed = 0u;
    if (n < atomicLoad(&lists.direct.count)) {
        packed = atomicLoad(&lists.words[epi.direct_items + n]);
        let pixel = vec2<u32>(packed & 0xffffu, packed >> 16u);
        let r = primary_ray(frame, pixel_ray(frame, pixel), textureLoad(t_hit_map, vec2<i32>(pixel), 0).r);
        let p = inscatter(r);
        if (p.fell_back) {
            slot = atomicAdd(&group_direct_marched, 1u);
        } else {
            store_inscatter(vec2<i32>(pixel), p.value * frame.light_intensity);
        }
        if (EPIPOLAR_STATS) {
            atomicAdd(&group_direct_reads, p.reads);
        }
    }
    workgroupBarrier();
    if (local == 0u) {
        let marched = atomicLoad(&group_direct_marched);
        if (marched > 0u) {
            group_direct_marched_first = atomicAdd(&march_list.count, marched);
            let groups = list_workgroups(group_direct_marched_first + marched);
            atomicMax(&march_list.groups[0], groups.x);
            atomicMax(&march_list.groups[1], groups.y);
            atomicMax(&march_list.groups[2], groups.z);
        }
        if (EPIPOLAR_STATS) {
            atomicAdd(&lists.stats[2], atomicLoad(&group_direct_reads));
        }
    }
    workgroupBarrier();
    if (slot != NO_SLOT) {
        march_list.pixels[group_direct_marched_first + slot] = packed;
    }
}
