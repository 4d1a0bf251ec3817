//! The per-pixel segment walk (paper Section 3.5, Algorithm 1).
//!
//! A camera ray covers the fractions `[u0, u1]` of its spoke's radial range (already limited by the light
//! frustum, the far-clip constraint, and by the depth of the surface it hits, the depth constraint). A
//! segment lights the ray where the ray's versine β does not exceed the segment's. The walk finds the
//! first segment overlapping the range by a binary search on the segment ends, then visits the segments
//! in order. Every lit range `[a, b]` contributes `boundary(a) − boundary(b)`, where `boundary` is the
//! tail of the in-scatter from that point on (or the paper's weighting). The walk therefore evaluates
//! `boundary` at one place only: at each point where the ray changes between lit and shadowed, including
//! the two ends of its range. A ray's β is constant, so within a two-angle segment, whose β is linear in
//! `u`, the ray changes at most once, where the line crosses the ray's β: the walk solves for that point. Unlike Algorithm 1 it does not assume that the ray starts at the epipole:
//! `u0` may be anywhere, for example for a camera behind the light's plane.

use super::segments::Segment;

/// What one walk found.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Walk<V = f32> {
    /// The sum of `boundary(a) − boundary(b)` over the maximal lit ranges `[a, b]` (one value per medium
    /// channel for the in-scatter, `f32` in the tests).
    pub value: V,
    /// Segments read: the binary search's probes plus the segments visited.
    pub reads: u32,
}

/// Walks `segments` over `[u0, u1]` (`u0 <= u1`) for a ray of versine `ray_versine`. The first segment
/// extends below 0 and, unless the spoke was capped, the last above 1, so rays reaching slightly past the
/// sampled range (spoke quantisation) stay covered. A capped spoke's uncovered tail is dark.
/// WGSL twin: `walk_segments` in walk.wgsl.
pub fn walk_segments<V: Value>(
    segments: &[Segment],
    capped: bool,
    u0: f32,
    u1: f32,
    ray_versine: f32,
    mut boundary: impl FnMut(f32) -> V,
) -> Walk<V> {
    let n = segments.len();
    let end = |k: usize| if k + 1 == n && !capped { f32::INFINITY } else { segments[k].end };
    // The first segment whose end lies beyond u0.
    let (mut lo, mut hi, mut reads) = (0usize, n, 0u32);
    // Most rays start in the spoke's first segment (a camera inside the light frustum): test it first.
    if n > 0 && end(0) > u0 {
        hi = 0;
    }
    while lo < hi {
        let mid = (lo + hi) / 2;
        reads += 1;
        if end(mid) <= u0 {
            lo = mid + 1;
        } else {
            hi = mid;
        }
    }
    let mut k = lo;
    if k == n {
        return Walk { value: V::default(), reads };
    }
    // Visit the segments over [u0, u1]; at every change between lit and shadowed add ±boundary.
    let mut ranges = LitRanges::new(&mut boundary);
    let mut set_lit = |p: f32, now: bool| ranges.set(p, now);
    let mut a = u0;
    loop {
        reads += 1;
        let segment = &segments[k];
        let b = end(k).min(u1);
        let lit_a = ray_versine <= segment.versine_at(a);
        set_lit(a, lit_a);
        // A two-angle segment lights the ray on one side of the point where its line meets the ray's β.
        if segment.slope != 0.0 {
            let lit_b = ray_versine <= segment.versine_at(b);
            if lit_b != lit_a {
                set_lit(crossing(segment.end, segment.versine, segment.slope, ray_versine, a, b), lit_b);
            }
        }
        if end(k) >= u1 {
            a = u1;
            break;
        }
        a = end(k);
        k += 1;
        if k == n {
            break; // past a capped spoke's last segment: dark
        }
    }
    set_lit(a, false);
    Walk { value: ranges.value, reads }
}

/// The sum over a ray's lit ranges `[a, b]` of `boundary(a) − boundary(b)`, fed with the points where the
/// ray changes between lit and shadowed: the one place a walk evaluates `boundary`. Shared by the segment
/// walk and the min-max tree descent. Twin of `WalkState` and `set_lit` in lit_ranges.wgsl.
pub struct LitRanges<'b, V, B: FnMut(f32) -> V> {
    pub value: V,
    pub lit: bool,
    boundary: &'b mut B,
}

/// What a walk sums: `f32`, or a `Vec3` of the medium's channels.
pub trait Value: Copy + Default + std::ops::AddAssign + std::ops::SubAssign {}
impl<V: Copy + Default + std::ops::AddAssign + std::ops::SubAssign> Value for V {}

impl<'b, V: Value, B: FnMut(f32) -> V> LitRanges<'b, V, B> {
    pub fn new(boundary: &'b mut B) -> Self {
        Self { value: V::default(), lit: false, boundary }
    }

    /// From `p` on the ray is lit (`now`) or shadowed.
    /// WGSL twin: `set_lit` in lit_ranges.wgsl.
    pub fn set(&mut self, p: f32, now: bool) {
        if now != self.lit {
            let g = (self.boundary)(p);
            if now {
                self.value += g;
            } else {
                self.value -= g;
            }
            self.lit = now;
        }
    }
}

/// Where the line of a segment (ending at `end` with `versine` there and `slope`) meets β = `ray_versine`,
/// within `[a, b]`.
/// WGSL twin: `crossing` in walk.wgsl.
pub fn crossing(end: f32, versine: f32, slope: f32, ray_versine: f32, a: f32, b: f32) -> f32 {
    (end + (ray_versine - versine) / slope).clamp(a, b)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The lit ranges, recovered from the boundary calls (entering and leaving alternate).
    fn collect(segs: &[Segment], capped: bool, u0: f32, u1: f32, q: f32) -> Vec<(f32, f32)> {
        let mut points = Vec::new();
        walk_segments(segs, capped, u0, u1, q, |p| {
            points.push(p);
            0.0
        });
        assert!(points.len() % 2 == 0, "every lit range is closed: {points:?}");
        points.chunks(2).map(|c| (c[0], c[1])).collect()
    }

    #[test]
    fn walk_reports_merged_lit_ranges() {
        let segs = [
            Segment { end: 0.25, versine: f32::INFINITY, slope: 0.0 },
            Segment { end: 0.5, versine: 0.3, slope: 0.0 },
            Segment { end: 0.75, versine: 0.1, slope: 0.0 },
            Segment { end: 1.0, versine: f32::INFINITY, slope: 0.0 },
        ];
        // q = 0.2: lit, lit (0.2 <= 0.3), shadowed (0.2 > 0.1), lit.
        assert_eq!(collect(&segs, false, 0.0, 1.0, 0.2), vec![(0.0, 0.5), (0.75, 1.0)]);
        // q = 0.05: all lit, one merged range.
        assert_eq!(collect(&segs, false, 0.1, 0.9, 0.05), vec![(0.1, 0.9)]);
        // q = 0.5: only the lit-state segments.
        assert_eq!(collect(&segs, false, 0.0, 1.0, 0.5), vec![(0.0, 0.25), (0.75, 1.0)]);
        // Beyond the ends: uncapped spokes extend; capped ones go dark past the last segment.
        assert_eq!(collect(&segs, false, -0.1, 1.2, 0.5), vec![(-0.1, 0.25), (0.75, 1.2)]);
        assert_eq!(collect(&segs, true, 0.8, 1.2, 0.5), vec![(0.8, 1.0)]);
        assert!(collect(&segs[..2], true, 0.6, 0.9, 0.0).is_empty());
        // An empty range gives nothing; the value is the boundary difference.
        assert!(collect(&segs, false, 0.3, 0.3, 0.5).is_empty());
        assert_eq!(collect(&segs, false, 0.3, 0.3, 0.2), vec![(0.3, 0.3)]);
        let w = walk_segments(&segs, false, 0.0, 1.0, 0.2, |p| -p);
        assert!((w.value - 0.75).abs() < 1e-6, "{w:?}"); // (0.5 - 0) + (1 - 0.75)
        assert!(w.reads >= 4);
    }

    #[test]
    fn a_two_angle_segment_changes_the_ray_once_where_its_line_meets_the_ray() {
        // β rises from 0.1 at u = 0 to 0.5 at u = 1: a ray of β 0.3 is shadowed up to u = 0.5, lit after.
        let rising = [Segment { end: 1.0, versine: 0.5, slope: 0.4 }];
        let ranges = collect(&rising, false, 0.0, 1.0, 0.3);
        assert_eq!(ranges.len(), 1);
        assert!((ranges[0].0 - 0.5).abs() < 1e-6 && ranges[0].1 == 1.0, "{ranges:?}");
        // Falling: lit up to the crossing; beyond the spoke's ends the end values hold.
        let falling = [Segment { end: 1.0, versine: 0.1, slope: -0.4 }];
        let ranges = collect(&falling, false, -0.5, 1.5, 0.3);
        assert!(ranges[0].0 == -0.5 && (ranges[0].1 - 0.5).abs() < 1e-6, "{ranges:?}");
        assert_eq!(collect(&falling, false, -0.5, 1.5, 0.05), vec![(-0.5, 1.5)]);
        assert!(collect(&falling, false, -0.5, 1.5, 0.6).is_empty());
    }

    /// The walk against a per-point brute force on random spokes of constant and two-angle segments: the
    /// lit length it reports equals the measure of the points of [u0, u1] whose segment lights the ray.
    #[test]
    fn walk_matches_brute_force() {
        let mut rng = crate::rng::SplitMix64::new(5);
        for trial in 0..1000 {
            let two_angle = trial % 2 == 1;
            let n = 1 + (rng.next_u64() % 10) as usize;
            let mut ends: Vec<f32> = (0..n).map(|_| rng.range(0.0, 1.0)).collect();
            ends.sort_by(f32::total_cmp);
            *ends.last_mut().unwrap() = 1.0;
            let segs: Vec<Segment> = ends
                .iter()
                .map(|&end| {
                    if rng.next_f32() < 0.4 {
                        Segment { end, versine: f32::INFINITY, slope: 0.0 }
                    } else {
                        let slope = if two_angle { rng.range(-2.0, 2.0) } else { 0.0 };
                        Segment { end, versine: rng.range(0.0, 0.5), slope }
                    }
                })
                .collect();
            let capped = rng.next_f32() < 0.3;
            let u0 = rng.range(-0.2, 1.1);
            let u1 = u0 + rng.range(0.0, 0.6);
            let q = rng.range(0.0, 0.5);
            let w = walk_segments(&segs, capped, u0, u1, q, |p| -p);
            let m = 20000;
            let lit: f64 = (0..m)
                .map(|i| {
                    let u = u0 + (i as f32 + 0.5) / m as f32 * (u1 - u0);
                    let seg = segs.iter().enumerate().find(|(k, s)| u < s.end || (*k + 1 == n && !capped));
                    seg.map_or(0.0, |(_, s)| (q <= s.versine_at(u)) as u32 as f64)
                })
                .sum::<f64>()
                / m as f64
                * (u1 - u0) as f64;
            assert!(
                (w.value as f64 - lit).abs() <= 2e-3 * (u1 - u0) as f64 + 1e-6,
                "{segs:?} {u0} {u1} {q}: {w:?} vs {lit}"
            );
        }
    }
}
