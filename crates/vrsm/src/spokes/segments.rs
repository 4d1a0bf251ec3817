//! Shadow segments (paper Section 3.4): every spoke of the radial shadow map run-length encoded into
//! segments of constant secondary value, or (by default) two-angle segments whose value is linear along
//! them (the paper's first future-work item).
//!
//! A camera-ray point on light ray `j` is in shadow iff its versine β exceeds the front value `f_j`. Between
//! `f_j` and the back value `b_j` the light ray runs inside a solid, which the camera cannot see, so any
//! constant `c` with `f_j <= c <= b_j` for every texel of a run answers the shadow test identically for every
//! visible point. Scanning a spoke we keep `lo = max f_j` and `hi = min b_j` and start a new segment when
//! `lo > hi` (the paper's "minimum and maximum would cross") or when the run switches between object and lit
//! state. A lit segment stores `+∞` (never shadowed).
//!
//! Two-angle segments apply the same argument to a line: a run may also go on while some line through a
//! pivot at its first texel stays within every texel's `[f_j, b_j]` over the texel's whole footprint (the
//! swing door, O(1) per texel), so it answers every visible point as the texels do, like a constant. A run is stored as a constant when one fits, else as the flattest such line, so the
//! build never stores more segments than the constant one (docs/design.md).
//!
//! Storage is adaptive by default: each spoke's segments are counted, an exclusive prefix sum over the
//! counts gives every spoke its offset in one buffer, and each spoke then writes all its segments there.
//! Only spokes that would end beyond the memory budget are *capped* (they store none and fall back). The
//! paper's fixed capacity (`max_segments` per spoke, its Figures 10–11) remains: a spoke that needs more
//! stores the first `max_segments` and is capped. The number of segments each spoke needed is kept for
//! statistics.

use rayon::prelude::*;

use glam::Vec3;

use super::radial_map::RadialShadowMap;
use super::walk::{walk_segments, Walk};
use super::{SpokeDataKind, SpokeStructure};
use crate::gpu::segments::{SegmentsConfig, SegmentsPass};
use crate::gpu::spoke_data::{SpokeDataPass, SpokePassContext};
use crate::gpu::traffic::FrameCounts;
use crate::settings::{Overflow, RenderSettings, SegmentShape};
use crate::stats::PixelCounts;

/// One segment: it ends at `end` (fraction of the spoke's radial range, in `(0, 1]`) and starts where the
/// previous one ends (or at 0).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segment {
    pub end: f32,
    /// versine β of the segment at `end`; `+∞` for a lit segment.
    pub versine: f32,
    /// Change of β per unit of `u` along the segment (0 for constant and lit segments).
    pub slope: f32,
}

impl Segment {
    pub const EMPTY: Segment = Segment { end: 0.0, versine: 0.0, slope: 0.0 };

    /// β at fraction `u` of the radial range, held constant beyond the spoke's ends (`u < 0` in the first
    /// segment, `u > end` in an uncapped last one). It is [`segment_versine`] of this segment.
    pub fn versine_at(&self, u: f32) -> f32 {
        segment_versine(self.end, self.versine, self.slope, u)
    }
}

/// β of a segment ending at `end` with `versine` there and `slope`, at `u` (clamped to `[0, end]`).
/// WGSL twin: `segment_versine` in segment.wgsl.
pub fn segment_versine(end: f32, versine: f32, slope: f32, u: f32) -> f32 {
    if slope == 0.0 {
        versine
    } else {
        versine + slope * (u.clamp(0.0, end) - end)
    }
}

/// How many segments may be stored.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SegmentCapacity {
    /// At most this many per spoke (the paper's mode).
    Fixed(u32),
    /// All a spoke needs, as long as the buffer stays within this many segments in all.
    Adaptive(u64),
}

impl SegmentCapacity {
    pub fn of(settings: &crate::settings::RenderSettings) -> Self {
        match settings.segment_storage {
            crate::settings::SegmentStorage::Fixed => SegmentCapacity::Fixed(settings.max_segments),
            crate::settings::SegmentStorage::Adaptive => SegmentCapacity::Adaptive(settings.segment_slots()),
        }
    }
}

pub struct SpokeSegments {
    /// Spoke `i` stores `stored[i]` segments from `offsets[i]` on.
    pub segments: Vec<Segment>,
    pub offsets: Vec<u32>,
    pub stored: Vec<u32>,
    /// How many segments each spoke needed (more than `stored` when capped).
    pub needed: Vec<u32>,
}

/// The radial method's [`SpokeData::Segments`](crate::method::SpokeData::Segments): shadow segments,
/// built here on the CPU and by [`crate::gpu::segments`] on the GPU, walked by [`super::walk`].
pub struct SegmentData;

/// [`SegmentData`]'s one instance ([`crate::method::SpokeData::kind`]).
pub static SEGMENT_DATA: SegmentData = SegmentData;

impl SpokeDataKind for SegmentData {
    fn build(&self, map: &RadialShadowMap, settings: &RenderSettings) -> Box<dyn SpokeStructure> {
        Box::new(SpokeSegments::build(map, settings.segment_shape, SegmentCapacity::of(settings)))
    }

    fn gpu_pass(&self, gpu: &SpokePassContext) -> anyhow::Result<Box<dyn SpokeDataPass>> {
        let config = SegmentsConfig::of(gpu.settings, gpu.explicit_radial_map);
        Ok(Box::new(SegmentsPass::new(gpu.device, gpu.cache, gpu.queue, config)?))
    }

    fn largest_buffer(&self, settings: &RenderSettings) -> (&'static str, u64) {
        ("the segment buffer", SegmentsConfig::of(settings, false).max_bytes())
    }

    /// The stored segments, each spoke's counts (stored, needed) and offset, and the allocator's total.
    fn bytes_written(&self, settings: &RenderSettings, lights: u64, counts: &FrameCounts) -> u64 {
        counts.segment_bytes + lights * (settings.spokes as u64 * (8 + 4) + 4)
    }

    fn add_reads(&self, counts: &mut PixelCounts, reads: u64) {
        counts.segments_walked += reads;
    }
}

impl SpokeStructure for SpokeSegments {
    fn walk(
        &self,
        _map: &RadialShadowMap,
        i: u32,
        u0: f32,
        u1: f32,
        q: f32,
        settings: &RenderSettings,
        boundary: &mut dyn FnMut(f32) -> Vec3,
    ) -> Option<Walk<Vec3>> {
        let (segments, capped) = self.spoke(i);
        if capped && settings.overflow == Overflow::March {
            return None;
        }
        Some(walk_segments(segments, capped, u0, u1, q, boundary))
    }

    fn segments(&self) -> Option<&SpokeSegments> {
        Some(self)
    }
}

/// The adaptive layout of spokes that need `needed` segments each within `capacity` segments: the
/// exclusive prefix sum of the counts, and what each spoke may store (all it needs if it ends within the
/// capacity, else nothing).
pub fn adaptive_layout(needed: &[u32], capacity: u64) -> (Vec<u32>, Vec<u32>) {
    let mut offsets = Vec::with_capacity(needed.len());
    let mut stored = Vec::with_capacity(needed.len());
    let mut sum = 0u64;
    for &n in needed {
        offsets.push(sum.min(u32::MAX as u64) as u32);
        stored.push(if sum + n as u64 <= capacity { n } else { 0 });
        sum += n as u64;
    }
    (offsets, stored)
}

impl SpokeSegments {
    pub fn build(map: &RadialShadowMap, shape: SegmentShape, capacity: SegmentCapacity) -> Self {
        let spokes = map.spokes as usize;
        let row = |i: usize| {
            let (r_min, r_max) = map.radial_ranges[i];
            (r_max > r_min).then(|| map.row(i as u32))
        };
        match capacity {
            SegmentCapacity::Fixed(max_segments) => {
                let mut segments = vec![Segment::EMPTY; spokes * max_segments as usize];
                let counts: Vec<(u32, u32)> = segments
                    .par_chunks_mut(max_segments as usize)
                    .enumerate()
                    .map(|(i, out)| {
                        row(i).map_or((0, 0), |(front, back)| build_spoke_segments(front, back, shape, out))
                    })
                    .collect();
                Self {
                    segments,
                    offsets: (0..spokes as u32).map(|i| i * max_segments).collect(),
                    stored: counts.iter().map(|c| c.0).collect(),
                    needed: counts.iter().map(|c| c.1).collect(),
                }
            }
            SegmentCapacity::Adaptive(capacity) => {
                // Count, lay out by a prefix sum, then write every spoke that fits at its offset.
                let needed: Vec<u32> = (0..spokes)
                    .into_par_iter()
                    .map(|i| row(i).map_or(0, |(front, back)| build_spoke_segments(front, back, shape, &mut []).1))
                    .collect();
                let (offsets, stored) = adaptive_layout(&needed, capacity);
                let total: usize = stored.iter().map(|&n| n as usize).sum();
                let mut segments = vec![Segment::EMPTY; total];
                let mut rest: &mut [Segment] = &mut segments;
                let mut chunks = Vec::with_capacity(spokes);
                for (i, &n) in stored.iter().enumerate() {
                    let (chunk, tail) = std::mem::take(&mut rest).split_at_mut(n as usize);
                    chunks.push((i, chunk));
                    rest = tail;
                }
                chunks.into_par_iter().for_each(|(i, out)| {
                    if let (false, Some((front, back))) = (out.is_empty(), row(i)) {
                        build_spoke_segments(front, back, shape, out);
                    }
                });
                // Stored spokes are packed in order, so their offsets are those of the prefix sum.
                Self { segments, offsets, stored, needed }
            }
        }
    }

    /// The stored segments of a spoke and whether it was capped.
    pub fn spoke(&self, i: u32) -> (&[Segment], bool) {
        let (i, s) = (i as usize, self.offsets[i as usize] as usize);
        let stored = self.stored[i] as usize;
        let segments = if stored == 0 { &[][..] } else { &self.segments[s..s + stored] };
        (segments, self.needed[i] > self.stored[i])
    }

    pub fn capped_spokes(&self) -> u32 {
        self.stored.iter().zip(&self.needed).filter(|(s, n)| n > s).count() as u32
    }
}

/// Encodes one spoke (`front`, `back` versine rows) into `out` as segments of `shape`; returns
/// `(stored, needed)`. One pass, greedy: each segment is extended while some value (constant) or some line
/// through the run's pivot (two-angle) stays within `[front, back]` at every texel centre of the run.
/// WGSL twin: `build_spoke_segments` in segments.wgsl.
pub fn build_spoke_segments(front: &[f32], back: &[f32], shape: SegmentShape, out: &mut [Segment]) -> (u32, u32) {
    let steps = front.len();
    let mut stored = 0usize;
    let mut needed = 0u32;
    let mut push = |end_texel: usize, run: &Run| {
        if stored < out.len() {
            out[stored] = run.segment(end_texel, steps);
            stored += 1;
        }
        needed += 1;
    };
    let mut run: Option<Run> = None;
    for j in 0..steps {
        let texel = front[j].is_finite().then(|| (front[j], back[j]));
        run = Some(match run {
            None => Run::start(j, texel, shape),
            Some(mut current) => {
                if current.extend(j, texel) {
                    current
                } else {
                    push(j, &current);
                    Run::start(j, texel, shape)
                }
            }
        });
    }
    if let Some(current) = run {
        push(steps, &current);
    }
    (stored as u32, needed)
}

/// Invocations that build one spoke together in the parallel build (`SPOKE_LANES` in segments.wgsl).
pub const SPOKE_LANES: usize = 64;
/// The most texels one invocation scans per window (`MAX_CHUNK` in segments.wgsl): a window is
/// `SPOKE_LANES` chunks of [`chunk_texels`] texels.
pub const MAX_CHUNK: usize = 16;

/// Texels per chunk for a spoke of `steps` texels: enough for `SPOKE_LANES` chunks to cover it, at most
/// [`MAX_CHUNK`] (longer spokes are built a window of `SPOKE_LANES × MAX_CHUNK` texels at a time).
/// WGSL twin: `chunk_texels` in segments.wgsl.
pub fn chunk_texels(steps: usize) -> usize {
    steps.div_ceil(SPOKE_LANES).clamp(1, MAX_CHUNK)
}

/// What the chunked build did on one spoke.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ChunkedBuild {
    pub stored: u32,
    pub needed: u32,
    /// Rounds the slowest window needed (the speculative scan and each repair): each round makes final
    /// at least one more chunk, so at most `SPOKE_LANES`.
    pub rounds: u32,
}

/// The parallel build of [`build_spoke_segments`] as the GPU's segments pass runs it, with the same
/// result. A window of the spoke is cut into `SPOKE_LANES` chunks. Round 1 scans every chunk as if a
/// segment began at its first texel (a speculation; exact for the first chunk, which continues the run the
/// previous window left open). Each further round starts at the *frontier*, the first chunk whose entry
/// is not its predecessor's exit (the run open at its end, known by where that run began): every chunk
/// before it is final. The run open there is carried across every chunk it survives whole (the jump) to
/// the chunk in which it ends, which rescans from it; every later chunk whose predecessor's exit changed
/// rescans from that exit (repairing its speculation, which it meets again at its first lit↔object
/// change). The rounds end when no chunk's entry differs from its predecessor's exit; then every entry is
/// the one the sequential scan reaches the chunk with (docs/design.md, "Building a spoke in parallel"),
/// and a last scan from it writes the chunk's segments.
/// WGSL twin: `build_spoke_segments_parallel` in segments.wgsl.
pub fn build_spoke_segments_chunked(
    front: &[f32],
    back: &[f32],
    shape: SegmentShape,
    out: &mut [Segment],
) -> ChunkedBuild {
    let steps = front.len();
    let texel = |j: usize| front[j].is_finite().then(|| (front[j], back[j]));
    // Scans texels [a, b) from `entry` (a segment starts at `a` when `None`), handing every segment that
    // ends in them to `emit`; returns the run open at `b`.
    let scan = |a: usize, b: usize, entry: Option<Run>, emit: &mut dyn FnMut(usize, &Run)| -> Run {
        let mut run = entry;
        for j in a..b {
            run = Some(match run {
                None => Run::start(j, texel(j), shape),
                Some(mut current) => {
                    if current.extend(j, texel(j)) {
                        current
                    } else {
                        emit(j, &current);
                        Run::start(j, texel(j), shape)
                    }
                }
            });
        }
        run.expect("a chunk holds a texel")
    };
    let chunk = chunk_texels(steps);
    let mut build = ChunkedBuild::default();
    let mut push = |end_texel: usize, run: &Run| {
        if (build.stored as usize) < out.len() {
            out[build.stored as usize] = run.segment(end_texel, steps);
            build.stored += 1;
        }
        build.needed += 1;
    };
    let mut carried: Option<Run> = None;
    for w0 in (0..steps).step_by(SPOKE_LANES * chunk) {
        let bounds: Vec<(usize, usize)> = (0..SPOKE_LANES)
            .map(|k| (w0 + k * chunk, (w0 + (k + 1) * chunk).min(steps)))
            .filter(|(a, b)| a < b)
            .collect();
        let mut entry: Vec<Option<Run>> = vec![None; bounds.len()];
        entry[0] = carried;
        let mut exit: Vec<Run> = bounds.iter().zip(&entry).map(|(&(a, b), &e)| scan(a, b, e, &mut |_, _| ())).collect();
        let mut rounds = 1;
        let id = |run: Option<Run>| run.map(|r| r.identity());
        // The first chunk whose entry is not its predecessor's exit: every chunk before it is final.
        let frontier =
            |entry: &[Option<Run>], exit: &[Run]| (1..entry.len()).find(|&k| id(entry[k]) != id(Some(exit[k - 1])));
        while let Some(f) = frontier(&entry, &exit) {
            // The jump: the run open where the final chunks end crosses every chunk it survives whole,
            // up to the chunk `m` in which it ends (the GPU combines per-chunk summaries for this).
            let mut m = bounds.len();
            let mut crossing = exit[f - 1];
            let summaries: Vec<ChunkBounds> =
                bounds.iter().map(|&(a, b)| chunk_bounds(&crossing, (a..b).map(|j| (j, texel(j))))).collect();
            for k in f..bounds.len() {
                entry[k] = Some(crossing);
                match cross_chunk(crossing, &summaries[k]) {
                    Some(run) => {
                        crossing = run;
                        exit[k] = run;
                    }
                    None => {
                        m = k;
                        break;
                    }
                }
            }
            // Then chunk m rescans from its final entry, and every later chunk whose predecessor's exit
            // (of before this step) changed rescans from it.
            let arriving: Vec<Run> = exit.clone();
            for j in m..bounds.len() {
                if j > m && id(entry[j]) != id(Some(arriving[j - 1])) {
                    entry[j] = Some(arriving[j - 1]);
                } else if j > m {
                    continue;
                }
                let (a, b) = bounds[j];
                exit[j] = scan(a, b, entry[j], &mut |_, _| ());
            }
            rounds += 1;
        }
        build.rounds = build.rounds.max(rounds);
        for (&(a, b), &e) in bounds.iter().zip(&entry) {
            carried = Some(scan(a, b, e, &mut push));
        }
    }
    if let Some(run) = carried {
        push(steps, &run);
    }
    build
}

/// What the texels of a chunk do to a given run that enters it: the bounds they put on its constant and
/// on its line's slope, and whether one of them is of the other kind (lit where the run has an occluder,
/// or the reverse), which ends the run. The bounds are intersections, so a run crossing chunks in order
/// is bounded by them as by its texels one at a time.
#[derive(Clone, Copy, Debug)]
struct ChunkBounds {
    flat: Flat,
    slope_lo: f32,
    slope_hi: f32,
    other_kind: bool,
}

/// The bounds the texels `(j, texel)` of one chunk put on `run` (its pivot decides the slopes').
/// WGSL twin: `chunk_bounds` in segments.wgsl.
fn chunk_bounds(run: &Run, texels: impl Iterator<Item = (usize, Option<(f32, f32)>)>) -> ChunkBounds {
    let mut bounds = ChunkBounds {
        flat: Flat { lo: f32::NEG_INFINITY, hi: f32::INFINITY },
        slope_lo: f32::NEG_INFINITY,
        slope_hi: f32::INFINITY,
        other_kind: false,
    };
    for (j, texel) in texels {
        match (run, texel) {
            (Run::Lit, None) => {}
            (Run::Object { line, .. }, Some((f, b))) => {
                bounds.flat = Flat { lo: bounds.flat.lo.max(f), hi: bounds.flat.hi.min(b) };
                if let Some(l) = line {
                    let free = Line { slope_lo: bounds.slope_lo, slope_hi: bounds.slope_hi, ..*l };
                    let fitted = free.fit_texel((j - l.first) as f32, f, b);
                    (bounds.slope_lo, bounds.slope_hi) = (fitted.slope_lo, fitted.slope_hi);
                }
            }
            _ => bounds.other_kind = true,
        }
    }
    bounds
}

/// `run` after crossing a chunk whose bounds are `bounds`, or `None` if it ends in the chunk (as its
/// texel-by-texel extension would: the bounds only narrow, so it ends in the chunk iff it ends by its end).
/// WGSL twin: `cross_chunk` in segments.wgsl.
fn cross_chunk(run: Run, bounds: &ChunkBounds) -> Option<Run> {
    if bounds.other_kind {
        return None;
    }
    match run {
        Run::Lit => Some(Run::Lit),
        Run::Object { first, flat, line } => {
            let flat = flat
                .map(|c| Flat { lo: c.lo.max(bounds.flat.lo), hi: c.hi.min(bounds.flat.hi) })
                .filter(|c| c.lo <= c.hi);
            let line = line
                .map(|l| Line {
                    slope_lo: l.slope_lo.max(bounds.slope_lo),
                    slope_hi: l.slope_hi.min(bounds.slope_hi),
                    ..l
                })
                .filter(|l| l.slope_lo <= l.slope_hi);
            (flat.is_some() || line.is_some()).then_some(Run::Object { first, flat, line })
        }
    }
}

/// The run a segment is being built from.
#[derive(Clone, Copy, Debug)]
enum Run {
    /// Texels without an occluder.
    Lit,
    /// Texels with an occluder: `flat` while some constant fits them all, `line` while some line through
    /// the pivot does (two-angle runs only). The run ends when neither does.
    Object { first: usize, flat: Option<Flat>, line: Option<Line> },
}

/// Every value in `[lo, hi]` lies within every texel's `[front, back]`.
#[derive(Clone, Copy, Debug)]
struct Flat {
    lo: f32,
    hi: f32,
}

/// The line through `pivot` at the centre of texel `first`, with any slope (β per texel) in
/// `[slope_lo, slope_hi]`, lies within every texel's `[front, back]` over the texel's whole footprint
/// (the swing door).
#[derive(Clone, Copy, Debug)]
struct Line {
    first: usize,
    pivot: f32,
    slope_lo: f32,
    slope_hi: f32,
}

impl Line {
    /// The slopes that keep the line within `[front, back]` over the whole footprint of the texel `d`
    /// texels after the pivot: at both its edges, `d ∓ ½` (a line's extremes over an interval are at its
    /// ends).
    /// WGSL twin: `fit_texel` in segments.wgsl.
    fn fit_texel(self, d: f32, front: f32, back: f32) -> Line {
        let fit = |(lo, hi): (f32, f32), x: f32| {
            // pivot + s·x within [front, back], for x ≠ 0.
            let (a, b) = ((front - self.pivot) / x, (back - self.pivot) / x);
            if x > 0.0 {
                (lo.max(a), hi.min(b))
            } else {
                (lo.max(b), hi.min(a))
            }
        };
        let (slope_lo, slope_hi) = fit(fit((self.slope_lo, self.slope_hi), d - 0.5), d + 0.5);
        Line { slope_lo, slope_hi, ..self }
    }
}

impl Run {
    /// What tells two computations of the run open at a texel apart: a run's state is a function of
    /// where it began and of the texels since, and every lit run is the same.
    /// WGSL twin: `run_identity` in segments.wgsl.
    fn identity(&self) -> u32 {
        match *self {
            Run::Lit => u32::MAX,
            Run::Object { first, .. } => first as u32,
        }
    }

    /// WGSL twin: `start_run` in segments.wgsl.
    fn start(j: usize, texel: Option<(f32, f32)>, shape: SegmentShape) -> Run {
        let Some((f, b)) = texel else { return Run::Lit };
        let line = (shape == SegmentShape::TwoAngle).then(|| {
            let unbounded =
                Line { first: j, pivot: two_angle_pivot(f, b), slope_lo: f32::NEG_INFINITY, slope_hi: f32::INFINITY };
            unbounded.fit_texel(0.0, f, b)
        });
        Run::Object { first: j, flat: Some(Flat { lo: f, hi: b }), line }
    }

    /// Extends the run by texel `j`; false (and the run unchanged) when the texel needs a new segment.
    /// WGSL twin: `extend_run` in segments.wgsl.
    fn extend(&mut self, j: usize, texel: Option<(f32, f32)>) -> bool {
        match (*self, texel) {
            (Run::Lit, None) => true,
            (Run::Object { first, flat, line }, Some((f, b))) => {
                let flat = flat.map(|c| Flat { lo: c.lo.max(f), hi: c.hi.min(b) }).filter(|c| c.lo <= c.hi);
                let line = line.map(|l| l.fit_texel((j - l.first) as f32, f, b)).filter(|l| l.slope_lo <= l.slope_hi);
                if flat.is_none() && line.is_none() {
                    return false;
                }
                *self = Run::Object { first, flat, line };
                true
            }
            _ => false,
        }
    }

    /// The segment this run ends as at texel boundary `end_texel`: constant where a constant fits (no
    /// crossing for the walk to solve), else the line.
    fn segment(&self, end_texel: usize, steps: usize) -> Segment {
        let end = end_texel as f32 / steps as f32;
        match *self {
            Run::Lit => Segment { end, versine: f32::INFINITY, slope: 0.0 },
            Run::Object { flat: Some(Flat { lo, hi }), .. } => Segment { end, versine: 0.5 * (lo + hi), slope: 0.0 },
            Run::Object { flat: None, line: Some(Line { first, pivot, slope_lo, slope_hi }), .. } => {
                let slope = two_angle_slope(slope_lo, slope_hi);
                // The line at the run's last texel centre, extended half a texel to the segment's end.
                let last = (end_texel - 1 - first) as f32;
                Segment { end, versine: pivot + slope * last + 0.5 * slope, slope: slope * steps as f32 }
            }
            Run::Object { flat: None, line: None, .. } => unreachable!("a run ends before it fits neither"),
        }
    }
}

/// Where a two-angle run's line passes its first texel: the middle of its `[front, back]`, which leaves
/// room to rise and to fall (on the paper scene, the dragon and the fence, when lines were still fitted at
/// texel centres only, it stored 9–18% fewer segments than a pivot on the front).
fn two_angle_pivot(front: f32, back: f32) -> f32 {
    0.5 * (front + back)
}

/// The slope kept for a finished two-angle run: the flattest admissible one. (Which one does not change
/// the segmentation, only the values: the flattest keeps the line's values, and so its rounding, as small
/// as the run's own; the middle slope can overshoot to β ≈ 3 beside texels whose `[front, back]` is
/// 1e-9 wide, where the rounding of `versine + slope · (u − end)` then decides the shadow test.) A run
/// stored as a line spans at least two texels, so both bounds are finite.
/// WGSL twin: `two_angle_slope` in segments.wgsl.
fn two_angle_slope(lo: f32, hi: f32) -> f32 {
    debug_assert!(lo.is_finite() && hi.is_finite() && lo <= hi, "a line run has finite admissible slopes");
    0.0f32.clamp(lo, hi)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;
    use crate::settings::Choice;

    /// Per-texel answer of the original maps: shadowed iff an occluder's front lies before `q`.
    fn texel_shadowed(front: f32, q: f32) -> bool {
        front.is_finite() && q > front
    }

    /// The segments' answer at `u` (a point of texel `texel`, `offset` from its centre in `(-½, ½)`).
    fn segment_shadowed(segs: &[Segment], texel: usize, offset: f32, steps: usize, q: f32) -> bool {
        let u = (texel as f32 + 0.5 + offset) / steps as f32;
        let s = segs.iter().find(|s| u < s.end).expect("segments cover the spoke");
        q > s.versine_at(u)
    }

    /// Both shapes answer the shadow test of every visible point, anywhere on the spoke, as the texel it
    /// lies in does.
    #[test]
    fn segments_answer_like_texels_outside_solids() {
        let mut rng = SplitMix64::new(99);
        for trial in 0..600 {
            let shape = SegmentShape::ALL[trial % 2];
            let steps = 1 + (rng.next_u64() % 200) as usize;
            // Random rows with runs of objects of random depth and thickness, and lit gaps.
            let mut front = vec![f32::INFINITY; steps];
            let mut back = vec![f32::INFINITY; steps];
            let mut j = 0;
            while j < steps {
                let len = 1 + (rng.next_u64() % 20) as usize;
                let object = rng.next_f32() < 0.6;
                let base = rng.range(0.0, 0.5);
                // Some runs are sloped surfaces, on which two-angle segments merge texels.
                let slope = if trial % 4 >= 2 { rng.range(-0.02, 0.02) } else { 0.0 };
                for k in j..(j + len).min(steps) {
                    if object {
                        front[k] = base + slope * (k - j) as f32 + rng.range(0.0, 0.05) * (trial % 3) as f32;
                        back[k] = front[k] + if trial % 5 == 0 { 0.0 } else { rng.range(0.0, 0.3) };
                    }
                }
                j += len;
            }
            let mut out = vec![Segment::EMPTY; steps];
            let (stored, needed) = build_spoke_segments(&front, &back, shape, &mut out);
            assert_eq!(stored, needed);
            let segs = &out[..stored as usize];
            assert!((segs.last().unwrap().end - 1.0).abs() < 1e-6);
            assert!(segs.windows(2).all(|w| w[0].end < w[1].end));
            for texel in 0..steps {
                for _ in 0..20 {
                    let q = rng.range(-0.1, 1.0);
                    let inside_solid = front[texel].is_finite() && q > front[texel] && q < back[texel];
                    if inside_solid {
                        continue;
                    }
                    // Anywhere in the texel (short of its edges, where the neighbour's answer may apply).
                    let offset = rng.range(-0.499, 0.499);
                    assert_eq!(
                        segment_shadowed(segs, texel, offset, steps, q),
                        texel_shadowed(front[texel], q),
                        "trial {trial} ({shape:?}) texel {texel} q {q}: front {} back {}",
                        front[texel],
                        back[texel]
                    );
                }
            }
        }
    }

    /// Random rows of objects (flat or sloped, with and without slack) and lit gaps.
    fn random_row(rng: &mut SplitMix64, steps: usize, max_run: u64) -> (Vec<f32>, Vec<f32>) {
        let (mut front, mut back) = (vec![f32::INFINITY; steps], vec![f32::INFINITY; steps]);
        let mut j = 0;
        while j < steps {
            let len = 1 + (rng.next_u64() % max_run) as usize;
            let object = rng.next_f32() < 0.6;
            let base = rng.range(0.0, 0.5);
            let slope = if rng.next_f32() < 0.5 { rng.range(-0.02, 0.02) } else { 0.0 };
            let slack = if rng.next_f32() < 0.2 { 0.0 } else { rng.range(0.0, 0.3) };
            for k in j..(j + len).min(steps) {
                if object {
                    front[k] = base + slope * (k - j) as f32 + rng.range(0.0, 0.02);
                    back[k] = front[k] + slack * rng.next_f32();
                }
            }
            j += len;
        }
        (front, back)
    }

    /// The chunked build stores exactly the sequential build's segments, for both shapes, spokes of one
    /// chunk to several windows, runs much longer than a chunk, and a capacity below what a spoke needs.
    #[test]
    fn chunked_build_equals_the_sequential_build() {
        let mut rng = SplitMix64::new(4242);
        for trial in 0..400 {
            let shape = SegmentShape::ALL[trial % 2];
            let steps = match trial % 4 {
                0 => 1 + (rng.next_u64() % 64) as usize,
                1 => 65 + (rng.next_u64() % 1000) as usize,
                2 => 1024,
                _ => 1025 + (rng.next_u64() % 3000) as usize,
            };
            let (front, back) = random_row(&mut rng, steps, [4, 24, 200][trial % 3]);
            let cap = if trial % 5 == 0 { 1 + (rng.next_u64() % 8) as usize } else { steps };
            let (mut sequential, mut chunked) = (vec![Segment::EMPTY; cap], vec![Segment::EMPTY; cap]);
            let (stored, needed) = build_spoke_segments(&front, &back, shape, &mut sequential);
            let build = build_spoke_segments_chunked(&front, &back, shape, &mut chunked);
            assert_eq!((build.stored, build.needed), (stored, needed), "trial {trial} ({shape:?}, {steps} steps)");
            assert_eq!(chunked, sequential, "trial {trial} ({shape:?}, {steps} steps)");
            assert!((1..=SPOKE_LANES as u32).contains(&build.rounds), "trial {trial}: {} rounds", build.rounds);
        }
    }

    /// Rounds: a row with a lit↔object change in every chunk needs two; the worst case, constant
    /// segments of exactly two texels that a chain entering at an odd texel never meets, needs one round
    /// per chunk.
    #[test]
    fn chunked_build_rounds_follow_resynchronisation() {
        let steps = 1024;
        // Objects of 3 texels and lit gaps of 5: a change every 8 texels, inside every 16-texel chunk.
        let front: Vec<f32> = (0..steps).map(|j| if j % 8 < 3 { 0.2 } else { f32::INFINITY }).collect();
        let mut out = vec![Segment::EMPTY; steps];
        assert_eq!(build_spoke_segments_chunked(&front, &front, SegmentShape::Constant, &mut out).rounds, 2);
        // Lit texel 0, then [j, j + 1.5]: texel j overlaps j + 1 but not j + 2, so every segment is two
        // texels long. The true chain's segments start at odd texels, every speculation's (at a chunk's
        // first texel, a multiple of 16) at even ones: they never meet.
        let front: Vec<f32> = (0..steps).map(|j| if j == 0 { f32::INFINITY } else { j as f32 }).collect();
        let back: Vec<f32> = front.iter().map(|f| f + 1.5).collect();
        let build = build_spoke_segments_chunked(&front, &back, SegmentShape::Constant, &mut out);
        let mut sequential = vec![Segment::EMPTY; steps];
        assert_eq!(build.stored, build_spoke_segments(&front, &back, SegmentShape::Constant, &mut sequential).0);
        assert_eq!(build.rounds, SPOKE_LANES as u32, "one round per chunk: the chain never meets a speculation");
    }

    #[test]
    fn slack_merges_and_lit_runs_stay_lit() {
        // Two overlapping thick texels merge; a lit gap splits; crossing intervals split.
        let front = [0.1, 0.15, f32::INFINITY, 0.5, 0.1];
        let back = [0.3, 0.35, f32::INFINITY, 0.6, 0.2];
        let mut out = [Segment::EMPTY; 8];
        let (stored, _) = build_spoke_segments(&front, &back, SegmentShape::Constant, &mut out);
        assert_eq!(stored, 4);
        assert_eq!(out[0].end, 0.4);
        assert!(out[0].versine >= 0.15 && out[0].versine <= 0.3);
        assert_eq!(out[1].versine, f32::INFINITY);
        assert_eq!(out[3].end, 1.0);
    }

    /// Adaptive storage stores exactly the segments of the unbounded sequential build, spoke by spoke,
    /// at the offsets of the prefix sum; a budget below the total caps the spokes beyond it.
    #[test]
    fn adaptive_build_stores_the_unbounded_segments() {
        let mut rng = SplitMix64::new(123);
        for trial in 0..20 {
            let (spokes, steps) = (1 + (rng.next_u64() % 40) as u32, 1 + (rng.next_u64() % 120) as u32);
            let mut front = vec![f32::INFINITY; (spokes * steps) as usize];
            let mut back = front.clone();
            for i in 0..front.len() {
                if rng.next_f32() < 0.5 {
                    front[i] = rng.range(0.0, 0.5);
                    back[i] = front[i] + rng.range(0.0, 0.2);
                }
            }
            let map = RadialShadowMap {
                spokes,
                steps,
                angular: crate::spokes::angular_range::AngularRange::FULL,
                radial_ranges: (0..spokes).map(|i| if i % 7 == 3 { (0.0, 0.0) } else { (0.0, 1.0) }).collect(),
                front,
                back,
            };
            let shape = SegmentShape::ALL[trial % 2];
            let built = SpokeSegments::build(&map, shape, SegmentCapacity::Adaptive(1 << 30));
            let mut total = 0u64;
            for i in 0..spokes {
                let (segs, capped) = built.spoke(i);
                let mut unbounded = vec![Segment::EMPTY; steps as usize];
                let expect = if map.radial_ranges[i as usize].1 > 0.0 {
                    let (f, b) = map.row(i);
                    let (stored, _) = build_spoke_segments(f, b, shape, &mut unbounded);
                    &unbounded[..stored as usize]
                } else {
                    &unbounded[..0]
                };
                assert!(!capped, "trial {trial} spoke {i}");
                assert_eq!(segs, expect, "trial {trial} spoke {i}");
                assert_eq!(built.offsets[i as usize] as u64, total);
                total += segs.len() as u64;
            }
            // Half the total: the spokes that end beyond it store nothing and are capped.
            let budget = total / 2;
            let tight = SpokeSegments::build(&map, shape, SegmentCapacity::Adaptive(budget));
            let stored: u64 = tight.stored.iter().map(|&n| n as u64).sum();
            assert!(stored <= budget);
            for i in 0..spokes as usize {
                let fits = tight.offsets[i] as u64 + built.needed[i] as u64 <= budget;
                assert_eq!(tight.stored[i], if fits { built.needed[i] } else { 0 });
                assert_eq!(tight.spoke(i as u32).1, !fits && built.needed[i] > 0);
            }
        }
    }

    #[test]
    fn capped_spokes_count_what_they_needed() {
        let front: Vec<f32> = (0..64).map(|j| if j % 2 == 0 { 0.1 } else { f32::INFINITY }).collect();
        let back = front.clone();
        let mut out = [Segment::EMPTY; 8];
        let (stored, needed) = build_spoke_segments(&front, &back, SegmentShape::TwoAngle, &mut out);
        assert_eq!((stored, needed), (8, 64));
    }
}
