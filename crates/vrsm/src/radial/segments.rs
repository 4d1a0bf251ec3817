//! Shadow segments (paper Section 3.4): every spoke of the radial shadow map run-length encoded into
//! segments of constant secondary value.
//!
//! A camera-ray point on light ray `j` is in shadow iff its versine β exceeds the front value `f_j`. Between
//! `f_j` and the back value `b_j` the light ray runs inside a solid, which the camera cannot see, so any
//! constant `c` with `f_j <= c <= b_j` for every texel of a run answers the shadow test identically for every
//! visible point. Scanning a spoke we keep `lo = max f_j` and `hi = min b_j` and start a new segment when
//! `lo > hi` (the paper's "minimum and maximum would cross") or when the run switches between object and lit
//! state. A lit segment stores `+∞` (never shadowed).
//!
//! Storage is adaptive by default: each spoke's segments are counted, an exclusive prefix sum over the
//! counts gives every spoke its offset in one buffer, and each spoke then writes all its segments there.
//! Only spokes that would end beyond the memory budget are *capped* (they store none and fall back). The
//! paper's fixed capacity (`max_segments` per spoke, its Figures 10–11) remains: a spoke that needs more
//! stores the first `max_segments` and is capped. The number of segments each spoke needed is kept for
//! statistics.

use rayon::prelude::*;

use super::radial_map::RadialShadowMap;

/// One segment: it ends at `end` (fraction of the spoke's radial range, in `(0, 1]`) and starts where the
/// previous one ends (or at 0).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segment {
    pub end: f32,
    /// versine β of the segment; `+∞` for a lit segment.
    pub versine: f32,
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

/// The adaptive layout of spokes that need `needed` segments each within `capacity` segments: the
/// exclusive prefix sum of the counts, and what each spoke may store (all it needs if it ends within the
/// capacity, else nothing). Twin of the GPU's scan (`segments.wgsl`).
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
    pub fn build(map: &RadialShadowMap, capacity: SegmentCapacity) -> Self {
        let spokes = map.spokes as usize;
        let row = |i: usize| {
            let (r_min, r_max) = map.radial_ranges[i];
            (r_max > r_min).then(|| map.row(i as u32))
        };
        match capacity {
            SegmentCapacity::Fixed(max_segments) => {
                let mut segments = vec![Segment { end: 0.0, versine: 0.0 }; spokes * max_segments as usize];
                let counts: Vec<(u32, u32)> = segments
                    .par_chunks_mut(max_segments as usize)
                    .enumerate()
                    .map(|(i, out)| row(i).map_or((0, 0), |(front, back)| build_spoke_segments(front, back, out)))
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
                    .map(|i| row(i).map_or(0, |(front, back)| build_spoke_segments(front, back, &mut []).1))
                    .collect();
                let (offsets, stored) = adaptive_layout(&needed, capacity);
                let total: usize = stored.iter().map(|&n| n as usize).sum();
                let mut segments = vec![Segment { end: 0.0, versine: 0.0 }; total];
                let mut rest: &mut [Segment] = &mut segments;
                let mut chunks = Vec::with_capacity(spokes);
                for (i, &n) in stored.iter().enumerate() {
                    let (chunk, tail) = std::mem::take(&mut rest).split_at_mut(n as usize);
                    chunks.push((i, chunk));
                    rest = tail;
                }
                chunks.into_par_iter().for_each(|(i, out)| {
                    if let (false, Some((front, back))) = (out.is_empty(), row(i)) {
                        build_spoke_segments(front, back, out);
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

/// Encodes one spoke (`front`, `back` versine rows) into `out`; returns `(stored, needed)`.
pub fn build_spoke_segments(front: &[f32], back: &[f32], out: &mut [Segment]) -> (u32, u32) {
    let steps = front.len();
    let mut stored = 0usize;
    let mut needed = 0u32;
    let mut push = |end_texel: usize, versine: f32| {
        if stored < out.len() {
            out[stored] = Segment { end: end_texel as f32 / steps as f32, versine };
            stored += 1;
        }
        needed += 1;
    };
    // Current run: None before the first texel; Some(None) lit; Some(Some((lo, hi))) object.
    let mut run: Option<Option<(f32, f32)>> = None;
    for j in 0..steps {
        let texel = front[j].is_finite().then(|| (front[j], back[j]));
        run = match (run, texel) {
            (None, t) => Some(t),
            (Some(None), None) => Some(None),
            (Some(Some((lo, hi))), Some((f, b))) if lo.max(f) <= hi.min(b) => Some(Some((lo.max(f), hi.min(b)))),
            (Some(current), t) => {
                push(j, segment_value(current));
                Some(t)
            }
        };
    }
    if let Some(current) = run {
        push(steps, segment_value(current));
    }
    (stored as u32, needed)
}

/// The constant stored for a run: the middle of its admissible interval, `+∞` for a lit run.
fn segment_value(run: Option<(f32, f32)>) -> f32 {
    match run {
        None => f32::INFINITY,
        Some((lo, hi)) => 0.5 * (lo + hi),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;

    /// Per-texel answer of the original maps: shadowed iff an occluder's front lies before `q`.
    fn texel_shadowed(front: f32, q: f32) -> bool {
        front.is_finite() && q > front
    }

    fn segment_shadowed(segs: &[Segment], texel: usize, steps: usize, q: f32) -> bool {
        let u = (texel as f32 + 0.5) / steps as f32;
        let s = segs.iter().find(|s| u < s.end).expect("segments cover the spoke");
        q > s.versine
    }

    #[test]
    fn segments_answer_like_texels_outside_solids() {
        let mut rng = SplitMix64::new(99);
        for trial in 0..300 {
            let steps = 1 + (rng.next_u64() % 200) as usize;
            // Random rows with runs of objects of random depth and thickness, and lit gaps.
            let mut front = vec![f32::INFINITY; steps];
            let mut back = vec![f32::INFINITY; steps];
            let mut j = 0;
            while j < steps {
                let len = 1 + (rng.next_u64() % 20) as usize;
                let object = rng.next_f32() < 0.6;
                let base = rng.range(0.0, 0.5);
                for k in j..(j + len).min(steps) {
                    if object {
                        front[k] = base + rng.range(0.0, 0.05) * (trial % 3) as f32;
                        back[k] = front[k] + if trial % 5 == 0 { 0.0 } else { rng.range(0.0, 0.3) };
                    }
                }
                j += len;
            }
            let mut out = vec![Segment { end: 0.0, versine: 0.0 }; steps];
            let (stored, needed) = build_spoke_segments(&front, &back, &mut out);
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
                    assert_eq!(
                        segment_shadowed(segs, texel, steps, q),
                        texel_shadowed(front[texel], q),
                        "trial {trial} texel {texel} q {q}: front {} back {}",
                        front[texel],
                        back[texel]
                    );
                }
            }
        }
    }

    #[test]
    fn slack_merges_and_lit_runs_stay_lit() {
        // Two overlapping thick texels merge; a lit gap splits; crossing intervals split.
        let front = [0.1, 0.15, f32::INFINITY, 0.5, 0.1];
        let back = [0.3, 0.35, f32::INFINITY, 0.6, 0.2];
        let mut out = [Segment { end: 0.0, versine: 0.0 }; 8];
        let (stored, _) = build_spoke_segments(&front, &back, &mut out);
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
                angular: crate::radial::angular_range::AngularRange::FULL,
                radial_ranges: (0..spokes).map(|i| if i % 7 == 3 { (0.0, 0.0) } else { (0.0, 1.0) }).collect(),
                front,
                back,
            };
            let built = SpokeSegments::build(&map, SegmentCapacity::Adaptive(1 << 30));
            let mut total = 0u64;
            for i in 0..spokes {
                let (segs, capped) = built.spoke(i);
                let mut unbounded = vec![Segment { end: 0.0, versine: 0.0 }; steps as usize];
                let expect = if map.radial_ranges[i as usize].1 > 0.0 {
                    let (f, b) = map.row(i);
                    let (stored, _) = build_spoke_segments(f, b, &mut unbounded);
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
            let tight = SpokeSegments::build(&map, SegmentCapacity::Adaptive(budget));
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
        let mut out = [Segment { end: 0.0, versine: 0.0 }; 8];
        let (stored, needed) = build_spoke_segments(&front, &back, &mut out);
        assert_eq!((stored, needed), (8, 64));
    }
}
