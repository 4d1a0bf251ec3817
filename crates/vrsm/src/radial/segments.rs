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
//! Each spoke holds at most `max_segments`; a spoke needing more is *capped*: its tail is not covered and
//! receives no light (the paper's Figures 10–11). The number of segments each spoke needed is kept for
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

pub struct SpokeSegments {
    pub max_segments: u32,
    /// `spokes × max_segments` segments; spoke `i` uses the first `stored[i]`.
    pub segments: Vec<Segment>,
    pub stored: Vec<u32>,
    /// How many segments each spoke needed (more than `stored` when capped).
    pub needed: Vec<u32>,
}

impl SpokeSegments {
    pub fn build(map: &RadialShadowMap, max_segments: u32) -> Self {
        let spokes = map.spokes as usize;
        let mut segments = vec![Segment { end: 0.0, versine: 0.0 }; spokes * max_segments as usize];
        let counts: Vec<(u32, u32)> = segments
            .par_chunks_mut(max_segments as usize)
            .enumerate()
            .map(|(i, out)| {
                let (r_min, r_max) = map.radial_ranges[i];
                if r_max <= r_min {
                    return (0, 0);
                }
                let (front, back) = map.row(i as u32);
                build_spoke_segments(front, back, out)
            })
            .collect();
        Self {
            max_segments,
            segments,
            stored: counts.iter().map(|c| c.0).collect(),
            needed: counts.iter().map(|c| c.1).collect(),
        }
    }

    /// The stored segments of a spoke and whether it was capped.
    pub fn spoke(&self, i: u32) -> (&[Segment], bool) {
        let s = i as usize * self.max_segments as usize;
        let stored = self.stored[i as usize];
        (&self.segments[s..s + stored as usize], self.needed[i as usize] > stored)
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

    #[test]
    fn capped_spokes_count_what_they_needed() {
        let front: Vec<f32> = (0..64).map(|j| if j % 2 == 0 { 0.1 } else { f32::INFINITY }).collect();
        let back = front.clone();
        let mut out = [Segment { end: 0.0, versine: 0.0 }; 8];
        let (stored, needed) = build_spoke_segments(&front, &back, &mut out);
        assert_eq!((stored, needed), (8, 64));
    }
}
