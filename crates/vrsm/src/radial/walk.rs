//! The per-pixel segment walk (paper Section 3.5, Algorithm 1).
//!
//! A camera ray covers the fractions `[u0, u1]` of its spoke's radial range (already limited by the light
//! frustum — the far-clip constraint — and by the depth of the surface it hits — the depth constraint). The
//! walk visits the segments overlapping that range in order and reports the maximal lit sub-ranges: a
//! segment lights the ray where the ray's versine β does not exceed the segment's. Unlike Algorithm 1 we do
//! not assume the ray starts at the epipole (`u0` may be anywhere, e.g. for a camera behind the light's
//! plane), and lit ranges are reported for exact integration rather than weighted by their length.

use super::segments::Segment;

/// Calls `lit(a, b)` for each maximal lit range `[a, b]` within `[u0, u1]` (`u0 <= u1`) and returns the
/// number of segments visited. The first segment extends below 0 and, unless the spoke was capped, the
/// last above 1, so rays reaching slightly past the sampled range (spoke quantisation) stay covered; a
/// capped spoke's uncovered tail is dark.
pub fn walk_segments(
    segments: &[Segment],
    capped: bool,
    u0: f32,
    u1: f32,
    ray_versine: f32,
    mut lit: impl FnMut(f32, f32),
) -> u32 {
    let mut visited = 0;
    let mut start = f32::NEG_INFINITY;
    let mut open: Option<(f32, f32)> = None;
    let last = segments.len().wrapping_sub(1);
    for (k, s) in segments.iter().enumerate() {
        let end = if k == last && !capped { f32::INFINITY } else { s.end };
        if end <= u0 {
            start = end;
            continue;
        }
        if start >= u1 {
            break;
        }
        visited += 1;
        let (a, b) = (start.max(u0), end.min(u1));
        if ray_versine <= s.versine {
            open = match open {
                Some((o, e)) if e >= a => Some((o, b)),
                Some((o, e)) => {
                    lit(o, e);
                    Some((a, b))
                }
                None => Some((a, b)),
            };
        } else if let Some((o, e)) = open.take() {
            lit(o, e);
        }
        start = end;
    }
    if let Some((o, e)) = open {
        lit(o, e);
    }
    visited
}

#[cfg(test)]
mod tests {
    use super::*;

    fn collect(segs: &[Segment], capped: bool, u0: f32, u1: f32, q: f32) -> Vec<(f32, f32)> {
        let mut out = Vec::new();
        walk_segments(segs, capped, u0, u1, q, |a, b| out.push((a, b)));
        out
    }

    #[test]
    fn walk_reports_merged_lit_ranges() {
        let segs = [
            Segment { end: 0.25, versine: f32::INFINITY },
            Segment { end: 0.5, versine: 0.3 },
            Segment { end: 0.75, versine: 0.1 },
            Segment { end: 1.0, versine: f32::INFINITY },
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
    }
}
