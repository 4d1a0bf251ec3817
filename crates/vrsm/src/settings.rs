//! User settings shared by both renderers, the embedding API and the command line: the method, its
//! parameters and their limits. The defaults live in one place, [`RenderSettings::DEFAULT`]. The GPU
//! uniform is built from these settings by one function, [`crate::gpu::uniforms::FrameUniforms::build`].

use anyhow::{bail, Result};

/// A setting chosen by name (command line, viewer, bench tables): its names and a line of help each.
pub trait Choice: Sized + Copy + PartialEq + 'static {
    /// Every value, in the order a user should see them.
    const ALL: &'static [Self];
    /// The name used on the command line and in reports.
    fn name(self) -> &'static str;
    /// One line of help.
    fn help(self) -> &'static str;
    /// The value of `name`, if there is one.
    fn from_name(name: &str) -> Option<Self> {
        Self::ALL.iter().copied().find(|v| v.name() == name)
    }
}

/// Implements [`Choice`] from a table of `Variant => ("name", "help")`.
macro_rules! choice {
    ($ty:ty { $($variant:ident => ($name:literal, $help:literal)),+ $(,)? }) => {
        impl Choice for $ty {
            const ALL: &'static [Self] = &[$(<$ty>::$variant),+];
            fn name(self) -> &'static str {
                match self { $(<$ty>::$variant => $name),+ }
            }
            fn help(self) -> &'static str {
                match self { $(<$ty>::$variant => $help),+ }
            }
        }
    };
}
pub(crate) use choice;

pub use crate::method::Method;

/// Which image a render writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Aov {
    /// `T(t_hit) L_surf + L_in`.
    #[default]
    Combined,
    /// The in-scatter integral alone.
    Inscatter,
    /// The attenuated surface term `T(t_hit) L_surf`.
    Surface,
}

choice!(Aov {
    Combined => ("combined", "T(t_hit) L_surf + L_in"),
    Inscatter => ("inscatter", "the in-scattered light L_in alone"),
    Surface => ("surface", "the attenuated surface light T(t_hit) L_surf alone"),
});

/// How the radial method turns lit ranges into radiance.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Integrator {
    /// The physical model, integrated exactly over each lit interval (default).
    #[default]
    Exact,
    /// The paper's Algorithm 1 weighting: `σ_s · l · r_diff · 2` per lit segment (`l` its length in texture
    /// space, `r_diff = r_max - r_min`), for reproducing the paper's images; not physically comparable.
    Paper,
}

choice!(Integrator {
    Exact => ("exact", "the physical model, integrated exactly over each lit interval"),
    Paper => ("paper", "Algorithm 1's weighting sigma_s * l * r_diff * 2 (not physically comparable)"),
});

/// What happens to the rays of a spoke that needs more than `max_segments` segments.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Overflow {
    /// March those rays against the shadow map instead (correct; reported in the statistics).
    #[default]
    March,
    /// Keep the first `max_segments` and leave the rest of the spoke dark, as the paper does (its
    /// Figures 10–11).
    Drop,
}

choice!(Overflow {
    March => ("march", "march the rays of an overflowing spoke against the shadow map (correct)"),
    Drop => ("drop", "leave an overflowing spoke dark past its last segment, as in the paper"),
});

/// How the radial method stores each spoke's segments.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum SegmentStorage {
    /// Every spoke stores all the segments it needs, in one buffer laid out by a prefix sum over the
    /// counts, within `segment_budget_mib` (default).
    #[default]
    Adaptive,
    /// At most `max_segments` per spoke, as in the paper (its Figures 10–11).
    Fixed,
}

choice!(SegmentStorage {
    Adaptive => ("adaptive", "every spoke stores all its segments, within --segment-budget"),
    Fixed => ("fixed", "at most --max-segments per spoke, as in the paper"),
});

/// Where the segments pass reads the spokes' texels.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum SegmentSource {
    /// Straight from the front and back shadow maps, sampling each spoke on the fly (no radial map pass).
    #[default]
    ShadowMaps,
    /// From the explicit radial shadow map, built by its own pass first (the paper's pipeline).
    RadialMap,
}

choice!(SegmentSource {
    ShadowMaps => ("shadow-maps", "sample each spoke straight from the shadow maps (no radial map pass)"),
    RadialMap => ("radial-map", "build the radial shadow map first, as in the paper"),
});

/// How the GPU's segments pass spreads a spoke's build (the paper's second future-work item). All give
/// the same segments.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum SegmentBuild {
    /// `Parallel` on a GPU, `Invocation` on a software adapter (lavapipe), whose SIMD lanes already build 8
    /// spokes at once and on which workgroup barriers are costly (the parallel build's segments pass is
    /// 5–20 times slower there; docs/bench.md).
    #[default]
    Auto,
    /// One workgroup of 64 per spoke: each invocation scans a chunk of at most 16 texels of a
    /// 1024-texel window sampled once into workgroup memory, speculatively, and rounds repair the
    /// speculation where a run crosses chunks (docs/design.md, "Building a spoke in parallel").
    Parallel,
    /// One invocation per spoke, sampling and scanning every texel in sequence, as in the paper (adaptive
    /// storage scans twice: count, then write).
    Invocation,
}

choice!(SegmentBuild {
    Auto => ("auto", "parallel on a GPU, invocation on a software adapter"),
    Parallel => ("parallel", "one workgroup per spoke, 64 chunks scanned in parallel"),
    Invocation => ("invocation", "one invocation per spoke, as in the paper"),
});

/// What a shadow segment stores (paper Section 3.4 and its first future-work item).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum SegmentShape {
    /// One versine per segment, as in the paper.
    Constant,
    /// The versine at both ends, interpolated linearly along the segment (the paper's "two angles"), so
    /// that a run whose front value changes smoothly is one segment instead of a staircase.
    #[default]
    TwoAngle,
}

choice!(SegmentShape {
    Constant => ("constant", "one versine per segment, as in the paper"),
    TwoAngle => ("two-angle", "a versine at both ends, interpolated linearly along the segment"),
});

impl SegmentShape {
    /// Bytes one stored segment takes: end and versine, plus the slope for two-angle segments.
    pub const fn segment_bytes(self) -> u64 {
        match self {
            SegmentShape::Constant => 8,
            SegmentShape::TwoAngle => 12,
        }
    }
}

/// Render settings (the image size comes from the scene's camera).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderSettings {
    pub method: Method,
    /// Traditional: samples per ray. Radial: texels per spoke of the radial shadow map.
    pub steps: u32,
    /// Shadow-map resolution (square).
    pub shadow_map: u32,
    /// Radial: spokes (rows of the radial shadow map). [`RenderSettings::with_view_spokes`] chooses it from
    /// the image (what `vrsm` does by default); the fixed default is for callers without a view.
    pub spokes: u32,
    /// Radial: what each segment stores.
    pub segment_shape: SegmentShape,
    /// Radial: how segments are stored.
    pub segment_storage: SegmentStorage,
    /// Radial, GPU renderer: how the segments pass spreads a spoke's build over invocations. (The CPU
    /// renderer builds each spoke on one thread; both give the same segments.)
    pub segment_build: SegmentBuild,
    /// Radial, GPU renderer: where the segments pass reads the spokes' texels. (The CPU renderer keeps the
    /// explicit radial map, which the debug views show; both read the same texels.)
    pub segment_source: SegmentSource,
    /// Radial, fixed storage: segment capacity per spoke.
    pub max_segments: u32,
    /// Radial, adaptive storage: the most memory the segments may take (MiB; a segment takes
    /// [`SegmentShape::segment_bytes`]). Spokes
    /// beyond it fall back to the march, and the statistics count them.
    pub segment_budget_mib: u32,
    pub integrator: Integrator,
    /// Radial: treatment of spokes whose segments do not fit (fixed: more than `max_segments`; adaptive:
    /// beyond the budget).
    pub overflow: Overflow,
    /// Epipolar: sample slots per slice (spoke) line; a shorter line gets about one sample per pixel.
    pub epipolar_samples: u32,
    /// Epipolar: every this many samples along a line is evaluated by the walk (besides the samples at
    /// depth breaks and line ends); the others interpolate.
    pub epipolar_step: u32,
    /// Epipolar: two camera depths belong to different surfaces when they differ by more than this
    /// fraction of the nearer one (depth breaks along a line, and the pixels' bilateral weights).
    pub epipolar_depth_threshold: f32,
    /// Epipolar: a sample between two others a level up is walked too when the unshadowed in-scatter there
    /// departs from their mean by more than this fraction (bisection where the glow and the frustum bend
    /// the in-scatter).
    pub epipolar_bend_threshold: f32,
    /// Froxel: the grid's tiles across and down the image and its depth slices.
    /// [`RenderSettings::with_view_froxels`] chooses it from the image (what `vrsm` does by default); the
    /// fixed default, [`crate::froxel::DEFAULT_FROXEL_GRID`], is the one of a 1080p image.
    pub froxel_grid: [u32; 3],
}

impl Default for RenderSettings {
    fn default() -> Self {
        Self::DEFAULT
    }
}

pub const MAX_STEPS: u32 = 65536;
pub const MAX_SHADOW_MAP: u32 = 16384;
/// One GPU dispatch row per spoke (the radial map and min-max tree passes): wgpu allows 65535.
pub const MAX_SPOKES: u32 = 65535;
pub const MAX_SEGMENTS: u32 = 4096;
/// How many pixels apart `epipolar`'s slices leave the screen when the spoke count is chosen from the
/// view: at 1080p on the paper scene, 4 gives the error of 1 (`rel_mean` 0.10 %) with a quarter of the
/// walked samples, and 8 starts to cost error (docs/history.md, "Slices: how far apart").
pub const EPIPOLAR_SLICE_SPACING: u32 = 4;
/// Largest `epipolar_step`: the GPU keeps a 32-bit mask of the sources of each step interval.
pub const MAX_EPIPOLAR_STEP: u32 = 32;
/// Most sample slots per epipolar slice.
pub const MAX_EPIPOLAR_SAMPLES: u32 = 8192;
/// Largest epipolar sample array (slices × samples) accepted.
pub const MAX_EPIPOLAR_SLOTS: u64 = 1 << 26;
/// Largest radial shadow map (texels) and segment buffer (segments) accepted.
pub const MAX_RADIAL_TEXELS: u64 = 1 << 27;
pub const MAX_SEGMENT_SLOTS: u64 = 1 << 26;
/// Largest segment budget accepted (MiB): `MAX_SEGMENT_SLOTS` constant segments.
pub const MAX_SEGMENT_BUDGET_MIB: u32 = ((MAX_SEGMENT_SLOTS * SegmentShape::Constant.segment_bytes()) >> 20) as u32;

impl RenderSettings {
    /// The defaults, here and nowhere else (the command line and the viewer read them from here).
    pub const DEFAULT: RenderSettings = RenderSettings {
        method: Method::Radial,
        steps: 256,
        shadow_map: 1024,
        spokes: 1024,
        segment_shape: SegmentShape::TwoAngle,
        segment_storage: SegmentStorage::Adaptive,
        segment_source: SegmentSource::ShadowMaps,
        segment_build: SegmentBuild::Auto,
        max_segments: 32,
        segment_budget_mib: 128,
        integrator: Integrator::Exact,
        overflow: Overflow::March,
        epipolar_samples: 512,
        epipolar_step: 16,
        epipolar_depth_threshold: 0.02,
        epipolar_bend_threshold: 0.005,
        froxel_grid: crate::froxel::DEFAULT_FROXEL_GRID,
    };

    /// These settings with the spoke count chosen from `scene`'s view
    /// ([`crate::spokes::angular_range::view_spokes`]: neighbouring spokes about a pixel apart where they
    /// leave the screen; for `epipolar`, whose pixels interpolate between slices, [`EPIPOLAR_SLICE_SPACING`]
    /// pixels apart); the count stays as it is for a placement without usable spokes. With several lights,
    /// the largest of their counts (all lights share the setting).
    pub fn with_view_spokes(self, scene: &crate::scene::Scene) -> Self {
        let camera = crate::geometry::CameraFrame::new(&scene.camera);
        let spokes = scene
            .lights
            .iter()
            .filter_map(|light| {
                let light = crate::geometry::LightFrame::for_spokes(light, camera.position);
                crate::spokes::angular_range::view_spokes(&camera, &light)
            })
            .max();
        match spokes {
            Some(spokes) if self.method == Method::EpipolarSampling => {
                let min = crate::spokes::angular_range::VIEW_SPOKES_MIN;
                RenderSettings {
                    spokes: (spokes / EPIPOLAR_SLICE_SPACING).div_ceil(64).saturating_mul(64).max(min),
                    ..self
                }
            }
            Some(spokes) => RenderSettings { spokes, ..self },
            None => self,
        }
    }

    /// These settings with the froxel grid chosen from `scene`'s image ([`crate::froxel::view_grid`]: tiles
    /// of 12 pixels, 64 slices).
    pub fn with_view_froxels(self, scene: &crate::scene::Scene) -> Self {
        RenderSettings { froxel_grid: crate::froxel::view_grid(scene.camera.width, scene.camera.height), ..self }
    }

    /// Texels of the radial shadow map (`spokes × steps`).
    pub fn radial_texels(&self) -> u64 {
        self.spokes as u64 * self.steps as u64
    }

    /// The most segments the segment buffer holds: `spokes × max_segments` (fixed), or the budget's
    /// worth (adaptive).
    pub fn segment_slots(&self) -> u64 {
        match self.segment_storage {
            SegmentStorage::Fixed => self.spokes as u64 * self.max_segments as u64,
            SegmentStorage::Adaptive => ((self.segment_budget_mib as u64) << 20) / self.segment_shape.segment_bytes(),
        }
    }

    pub fn validate(&self) -> Result<()> {
        let check = |name: &str, v: u32, max: u32| {
            if v == 0 || v > max {
                bail!("--{name} {v}: must be between 1 and {max}");
            }
            Ok(())
        };
        check("steps", self.steps, MAX_STEPS)?;
        check("shadow-map", self.shadow_map, MAX_SHADOW_MAP)?;
        check("spokes", self.spokes, MAX_SPOKES)?;
        check("max-segments", self.max_segments, MAX_SEGMENTS)?;
        check("segment-budget", self.segment_budget_mib, MAX_SEGMENT_BUDGET_MIB)?;
        check("epipolar-samples", self.epipolar_samples, MAX_EPIPOLAR_SAMPLES)?;
        if self.epipolar_samples < 2 {
            bail!("--epipolar-samples {}: a line needs at least 2 samples", self.epipolar_samples);
        }
        check("epipolar-step", self.epipolar_step, MAX_EPIPOLAR_STEP.min(self.epipolar_samples))?;
        let t = self.epipolar_depth_threshold;
        if !(t.is_finite() && t > 0.0 && t <= 1.0) {
            bail!("--epipolar-depth-threshold {t}: must be a number in (0, 1]");
        }
        let b = self.epipolar_bend_threshold;
        if !(b.is_finite() && b > 0.0) {
            bail!("--epipolar-bend-threshold {b}: must be a positive number");
        }
        let [columns, rows, slices] = self.froxel_grid;
        let axis = crate::froxel::MAX_FROXEL_AXIS;
        if [columns, rows, slices].iter().any(|&n| n == 0 || n > axis) {
            bail!("--froxel-grid {columns}x{rows}x{slices}: each of tiles across, tiles down and slices must be between 1 and {axis}");
        }
        let cells = columns as u64 * rows as u64 * slices as u64;
        if cells > crate::froxel::MAX_FROXEL_CELLS {
            bail!(
                "--froxel-grid {columns}x{rows}x{slices} = {cells} cells exceeds the limit of {}",
                crate::froxel::MAX_FROXEL_CELLS
            );
        }
        if self.method == Method::EpipolarSampling {
            let slots = self.spokes as u64 * self.epipolar_samples as u64;
            if slots > MAX_EPIPOLAR_SLOTS {
                bail!(
                    "--spokes {} × --epipolar-samples {} = {slots} samples exceeds the limit of {MAX_EPIPOLAR_SLOTS}",
                    self.spokes,
                    self.epipolar_samples
                );
            }
        }
        if self.method.uses_spokes() {
            let texels = self.radial_texels();
            if texels > MAX_RADIAL_TEXELS {
                bail!(
                    "--spokes {} × --steps {} = {texels} radial texels exceeds the limit of {MAX_RADIAL_TEXELS}",
                    self.spokes,
                    self.steps
                );
            }
            let slots = self.segment_slots();
            if self.segment_storage == SegmentStorage::Fixed && slots > MAX_SEGMENT_SLOTS {
                bail!(
                    "--spokes {} × --max-segments {} = {slots} segments exceeds the limit of {MAX_SEGMENT_SLOTS}",
                    self.spokes,
                    self.max_segments
                );
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn choices_round_trip_through_their_names() {
        fn check<T: Choice + std::fmt::Debug>() {
            for &v in T::ALL {
                assert_eq!(T::from_name(v.name()), Some(v));
                assert!(!v.help().is_empty());
            }
            assert_eq!(T::from_name("no such name"), None);
        }
        check::<Method>();
        check::<Aov>();
        check::<Integrator>();
        check::<Overflow>();
        check::<SegmentStorage>();
        check::<SegmentSource>();
        check::<SegmentShape>();
        check::<SegmentBuild>();
    }

    #[test]
    fn limits_are_enforced() {
        assert!(RenderSettings::DEFAULT.validate().is_ok());
        let bad = RenderSettings { steps: 0, ..RenderSettings::DEFAULT };
        assert!(bad.validate().unwrap_err().to_string().contains("--steps 0"));
        let step = RenderSettings { epipolar_step: 64, ..RenderSettings::DEFAULT };
        assert!(step.validate().unwrap_err().to_string().contains("--epipolar-step 64: must be between 1 and 32"));
        let nan = RenderSettings { epipolar_depth_threshold: f32::NAN, ..RenderSettings::DEFAULT };
        assert!(nan.validate().unwrap_err().to_string().contains("--epipolar-depth-threshold NaN"));
        let flat = RenderSettings { froxel_grid: [160, 0, 64], ..RenderSettings::DEFAULT };
        assert!(flat.validate().unwrap_err().to_string().contains("--froxel-grid 160x0x64"));
        let dense = RenderSettings { froxel_grid: [2048, 2048, 64], ..RenderSettings::DEFAULT };
        assert!(dense.validate().unwrap_err().to_string().contains("cells exceeds the limit"));
        let huge = RenderSettings { spokes: 65535, steps: 65536, ..RenderSettings::DEFAULT };
        assert!(huge.validate().unwrap_err().to_string().contains("radial texels"));
    }
}
