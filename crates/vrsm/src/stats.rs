//! What a render reports, defined once for both renderers: per-pixel work counts, segment statistics,
//! pass times and the output images. The CPU renderer counts per pixel; the GPU passes count the same
//! events with per-workgroup atomics, and a test checks that both report the same figures for one frame.

use glam::Vec3;
use serde::Serialize;

use crate::image_io::Image;
use crate::settings::{Aov, Choice, Method};

/// The time one pass (or CPU stage) took.
#[derive(Clone, Debug, Serialize)]
pub struct PassTiming {
    pub name: String,
    pub ms: f64,
}

/// The per-pixel work of one frame, summed over its pixels.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct PixelCounts {
    /// Radial: segments visited by the walks.
    pub segments_walked: u64,
    /// Min-max: tree nodes visited by the descents (leaves included).
    pub tree_nodes: u64,
    /// Rays marched against the shadow map: every ray with a non-empty frustum interval before its hit
    /// (traditional), or a ray that fell back (radial: no usable spoke, or a capped spoke).
    pub rays_marched: u64,
    /// Reference: lit intervals integrated.
    pub lit_intervals: u64,
    /// Epipolar: samples evaluated by the walk (their segments are in `segments_walked`).
    pub epipolar_sources: u64,
    /// Epipolar: pixels without a valid sample, evaluated by the walk themselves.
    pub direct_pixels: u64,
    /// Froxel: cells injected (each reads 2×2 shadow-map texels).
    pub froxel_cells: u64,
}

impl PixelCounts {
    /// Counts `reads` shadow reads of a spoke walk over `data`: segments walked, or tree nodes visited.
    pub fn add_spoke_reads(&mut self, data: crate::method::SpokeData, reads: u64) {
        data.kind().add_reads(self, reads);
    }

    /// Shadow-information reads: segments walked, tree nodes visited, `steps` samples per marched ray, lit
    /// intervals, 4 texels per froxel cell.
    pub fn reads(&self, steps: u32) -> u64 {
        self.segments_walked
            + self.tree_nodes
            + self.rays_marched * steps as u64
            + self.lit_intervals
            + 4 * self.froxel_cells
    }

    pub fn add(&mut self, other: &PixelCounts) {
        self.segments_walked += other.segments_walked;
        self.tree_nodes += other.tree_nodes;
        self.rays_marched += other.rays_marched;
        self.lit_intervals += other.lit_intervals;
        self.epipolar_sources += other.epipolar_sources;
        self.direct_pixels += other.direct_pixels;
        self.froxel_cells += other.froxel_cells;
    }
}

/// Statistics of the radial method's segment buffer.
#[derive(Clone, Debug, Default, Serialize, PartialEq)]
pub struct SegmentStats {
    pub spokes: u32,
    pub segments_mean: f64,
    pub segments_max: u32,
    /// Spokes whose segments did not all fit (fixed: more than `max_segments`; adaptive: beyond the
    /// budget).
    pub capped_spokes: u32,
    /// Pixels whose ray was marched instead: no usable spoke, or (with `--overflow march`) a capped one.
    pub fallback_pixels: u64,
    /// Bytes of the segments stored.
    pub bytes: u64,
}

impl SegmentStats {
    /// Statistics from the `(stored, needed)` segment counts of each spoke; spokes that need none (outside
    /// the map) are left out of the mean.
    pub fn from_counts(counts: impl IntoIterator<Item = (u32, u32)>, segment_bytes: u64, fallback_pixels: u64) -> Self {
        let (mut spokes, mut active, mut sum, mut max, mut capped) = (0u32, 0u32, 0u64, 0u32, 0u32);
        let mut stored_total = 0u64;
        for (stored, needed) in counts {
            spokes += 1;
            stored_total += stored as u64;
            capped += (needed > stored) as u32;
            if needed > 0 {
                active += 1;
                sum += needed as u64;
                max = max.max(needed);
            }
        }
        Self {
            spokes,
            segments_mean: if active == 0 { 0.0 } else { sum as f64 / active as f64 },
            segments_max: max,
            capped_spokes: capped,
            fallback_pixels,
            bytes: stored_total * segment_bytes,
        }
    }
}

impl SegmentStats {
    /// The statistics of two lights' segment buffers together (the mean weighted by spokes).
    pub fn merge(a: &SegmentStats, b: &SegmentStats) -> SegmentStats {
        let spokes = a.spokes + b.spokes;
        let mean = if spokes == 0 {
            0.0
        } else {
            (a.segments_mean * a.spokes as f64 + b.segments_mean * b.spokes as f64) / spokes as f64
        };
        SegmentStats {
            spokes,
            segments_mean: mean,
            segments_max: a.segments_max.max(b.segments_max),
            capped_spokes: a.capped_spokes + b.capped_spokes,
            fallback_pixels: a.fallback_pixels + b.fallback_pixels,
            bytes: a.bytes + b.bytes,
        }
    }
}

/// What one light of a frame did: its method (the traditional march when its spoke frame is degenerate),
/// its work and segments, and the time its passes took.
#[derive(Clone, Debug, Serialize)]
pub struct LightStats {
    pub method: Method,
    /// Set when this light used another method than requested, with the reason.
    pub fallback: Option<String>,
    pub reads_per_pixel: f64,
    pub counts: PixelCounts,
    pub segments: Option<SegmentStats>,
    /// The light's share of the frame (its passes), in milliseconds.
    pub ms: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct RenderStats {
    pub method: Method,
    /// "cpu, N threads" or "gpu: adapter (backend, type)".
    pub renderer: String,
    pub width: u32,
    pub height: u32,
    pub seconds: f64,
    /// Shadow-information reads per pixel ([`PixelCounts::reads`]).
    pub reads_per_pixel: f64,
    pub counts: PixelCounts,
    pub segments: Option<SegmentStats>,
    /// Set when the whole frame used another method than requested, with the reason.
    pub fallback: Option<String>,
    /// Set-ups outside the methods' premises (see [`crate::scene::Scene::warnings`]).
    pub warnings: Vec<String>,
    /// Wall-clock time of the CPU renderer's stages (empty for the GPU renderer, which reports its pass
    /// times separately).
    pub passes: Vec<PassTiming>,
    /// Each light's own figures; the fields above are their sums (one entry for a one-light scene).
    pub lights: Vec<LightStats>,
}

impl RenderStats {
    /// The frame's statistics from its lights': counts and segments summed, the first light's method, and
    /// every light's fallback (named by its index where there are several).
    pub fn of_lights(
        lights: Vec<LightStats>,
        renderer: String,
        (width, height, steps): (u32, u32, u32),
        seconds: f64,
        warnings: Vec<String>,
        passes: Vec<PassTiming>,
    ) -> Self {
        let mut counts = PixelCounts::default();
        let mut segments: Option<SegmentStats> = None;
        let mut fallbacks = Vec::new();
        for (k, l) in lights.iter().enumerate() {
            counts.add(&l.counts);
            if let Some(s) = &l.segments {
                segments = Some(segments.map_or_else(|| s.clone(), |t| SegmentStats::merge(&t, s)));
            }
            if let Some(f) = &l.fallback {
                fallbacks.push(if lights.len() > 1 { format!("light {k}: {f}") } else { f.clone() });
            }
        }
        Self {
            method: lights.first().map_or(Method::Traditional, |l| l.method),
            renderer,
            width,
            height,
            seconds,
            reads_per_pixel: Self::reads_per_pixel(&counts, steps, width, height),
            counts,
            segments,
            fallback: (!fallbacks.is_empty()).then(|| fallbacks.join("; ")),
            warnings,
            passes,
            lights,
        }
    }

    /// Per-pixel reads from `counts` over a `width × height` frame with `steps` march samples.
    pub fn reads_per_pixel(counts: &PixelCounts, steps: u32, width: u32, height: u32) -> f64 {
        counts.reads(steps) as f64 / (width as f64 * height as f64)
    }

    pub fn summary(&self) -> String {
        let mut s = format!(
            "{} {}x{} in {:.3} s ({}), {:.1} reads/pixel",
            self.method.name(),
            self.width,
            self.height,
            self.seconds,
            self.renderer,
            self.reads_per_pixel
        );
        if let Some(seg) = &self.segments {
            s += &format!(
                "; segments per spoke mean {:.2} max {} over {} spokes ({:.2} MiB), {} capped",
                seg.segments_mean,
                seg.segments_max,
                seg.spokes,
                seg.bytes as f64 / (1 << 20) as f64,
                seg.capped_spokes
            );
            if seg.fallback_pixels > 0 {
                s += &format!(", {} pixels marched instead", seg.fallback_pixels);
            }
        }
        if self.method == Method::EpipolarSampling {
            let pixels = self.width as f64 * self.height as f64;
            s += &format!(
                "; {} epipolar samples walked ({:.2} per 100 pixels), {} pixels walked directly ({:.2} %)",
                self.counts.epipolar_sources,
                100.0 * self.counts.epipolar_sources as f64 / pixels,
                self.counts.direct_pixels,
                100.0 * self.counts.direct_pixels as f64 / pixels
            );
        }
        if self.lights.len() > 1 {
            for (k, l) in self.lights.iter().enumerate() {
                s += &format!("; light {k}: {} {:.1} reads/pixel", l.method.name(), l.reads_per_pixel);
                // Per-light times where the passes were timed one by one (the CPU, or GPU wall clock).
                if l.ms > 0.0 {
                    s += &format!(", {:.1} ms", l.ms);
                }
                if let Some(seg) = &l.segments {
                    s += &format!(", segments mean {:.2} max {}", seg.segments_mean, seg.segments_max);
                }
            }
        }
        if let Some(f) = &self.fallback {
            s += &format!("; FALLBACK: {f}");
        }
        for w in &self.warnings {
            s += &format!("; WARNING: {w}");
        }
        s
    }
}

pub struct RenderOutput {
    pub width: u32,
    pub height: u32,
    pub inscatter: Vec<Vec3>,
    /// `T(t_hit) L_surf`.
    pub surface: Vec<Vec3>,
    /// The composite pass's sum, where a GPU produced it (else `surface + inscatter` is formed here).
    pub combined: Option<Vec<Vec3>>,
    pub stats: RenderStats,
    /// The CPU renderer's epipolar samples and the pixels it walked directly (method `epipolar`), for the
    /// `epipolar-samples` debug view.
    pub epipolar: Option<Box<crate::epipolar_sampling::EpipolarFrameSamples>>,
}

impl RenderOutput {
    pub fn image(&self, aov: Aov) -> Image {
        let pixels = match aov {
            Aov::Combined => match &self.combined {
                Some(c) => c.clone(),
                None => self.inscatter.iter().zip(&self.surface).map(|(a, b)| *a + *b).collect(),
            },
            Aov::Inscatter => self.inscatter.clone(),
            Aov::Surface => self.surface.clone(),
        };
        Image::new(self.width, self.height, pixels)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segment_stats_leave_empty_spokes_out_of_the_mean() {
        let s = SegmentStats::from_counts([(0, 0), (4, 4), (8, 12), (2, 2)], 12, 7);
        assert_eq!((s.spokes, s.segments_max, s.capped_spokes, s.fallback_pixels), (4, 12, 1, 7));
        assert_eq!(s.bytes, (4 + 8 + 2) * 12);
        assert!((s.segments_mean - 6.0).abs() < 1e-12);
        let c =
            PixelCounts { segments_walked: 10, tree_nodes: 5, rays_marched: 2, lit_intervals: 3, ..Default::default() };
        assert_eq!(c.reads(100), 218);
    }
}
