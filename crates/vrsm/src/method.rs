//! The methods and their plans: the one place that says what each method builds and which stages it runs.
//!
//! A method's [`Plan`] is read by the CPU renderer (`cpu.rs`), the GPU renderer (`gpu/shafts.rs`), the
//! bench, the viewer and the tests; each of them matches on the plan, never on a list of methods, and
//! every match is exhaustive, so a new method that the compiler does not point to cannot fall into another
//! method's renderer. The stages have one set of names ([`Stage::name`]) for both renderers: they label
//! the GPU's timer scopes and the CPU's stage timings.
//!
//! Adding a method that walks spokes: its variant and [`Method::plan`] here, its [`SpokeData`] or
//! [`WalkAt`] case if it builds or evaluates something new, its module (`spokes/` for the CPU, its pass in
//! `gpu/`), and the places the compiler then points to (see docs/design.md, "Adding a method").

use anyhow::{bail, Result};
use serde::Serialize;

use crate::settings::Choice;
pub use crate::spokes::SpokeDataKind;

/// How the in-scattered light is computed. All methods compute the same physical quantity.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// The paper's method: radial shadow map and shadow segments.
    #[default]
    Radial,
    /// Frustum-clipped ray march against the shadow map.
    Traditional,
    /// The march at few steps with a per-pixel jittered start, as game engines ship it (Bevy's volumetric
    /// fog): each pixel's samples are shifted along the ray by a fraction of a step from interleaved
    /// gradient noise (Jimenez 2014), trading the march's banding for noise.
    Jittered,
    /// The strongest rival on the same radial map: each ray descends a 1D min-max tree of its spoke (Chen
    /// et al. 2011) instead of walking segments.
    #[serde(rename = "minmax")]
    MinMax,
    /// The radial walk at a few samples along each spoke's screen line (epipolar sampling, Engelhardt &
    /// Dachsbacher 2010), interpolated to the pixels with depth-aware weights; pixels without a valid
    /// sample walk their spoke themselves. Its name on the command line is `epipolar`.
    #[serde(rename = "epipolar")]
    EpipolarSampling,
    /// Volumetric fog as engines ship it (Wronski 2014, Hillaire 2015): the in-scatter injected into a
    /// camera-frustum grid of cells with PCF visibility, integrated front to back, and read at each
    /// pixel's depth ([`crate::froxel`]); its cost does not depend on `steps`.
    Froxel,
    /// Ground truth: exact visibility and exact lit intervals (CPU renderer only).
    Reference,
}

crate::settings::choice!(Method {
    Radial => ("radial", "the paper's method: radial shadow map and shadow segments"),
    Traditional => ("traditional", "frustum-clipped ray march against the shadow map"),
    Jittered => ("jittered", "the march at few steps with a per-pixel jittered start (interleaved gradient noise)"),
    Froxel => ("froxel", "volumetric fog on a camera-frustum grid (--froxel-grid), as engines ship it"),
    MinMax => ("minmax", "1D min-max trees over the radial map's spokes (Chen et al. 2011)"),
    EpipolarSampling => ("epipolar", "the radial walk at epipolar samples along each spoke's screen line, interpolated"),
    Reference => ("reference", "ground truth: exact visibility and exact lit intervals (CPU only)"),
});

/// What a spoke method builds from each spoke of the radial shadow map. Each case is described once, by
/// its [`SpokeDataKind`] in its own module ([`SpokeData::kind`]): its CPU build and walk, its GPU pass and
/// the walk's view of it, its sizes and where its reads are counted. The renderers, the bench and the
/// tests go through that description, never through a list of the cases.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SpokeData {
    /// Shadow segments (Section 3.4), walked in Section 3.5 ([`crate::spokes::segments`]).
    Segments,
    /// A 1D min-max tree per spoke over the explicit radial map, descended instead of walked
    /// ([`crate::spokes::minmax`]).
    Trees,
}

impl SpokeData {
    /// Every case.
    pub const ALL: [SpokeData; 2] = [SpokeData::Segments, SpokeData::Trees];

    /// The case's description, in its own module.
    pub fn kind(self) -> &'static dyn SpokeDataKind {
        match self {
            SpokeData::Segments => &crate::spokes::segments::SEGMENT_DATA,
            SpokeData::Trees => &crate::spokes::minmax::TREE_DATA,
        }
    }

    /// The name of its build stage ([`Stage::SpokeBuild`]): its GPU pass's module.
    pub const fn stage_name(self) -> &'static str {
        match self {
            SpokeData::Segments => "segments",
            SpokeData::Trees => "minmax_tree",
        }
    }

    /// Whether it is built from the explicit radial map whatever the settings say (else only when
    /// `--segments-from radial-map` asks for it).
    pub const fn needs_radial_map(self) -> bool {
        match self {
            SpokeData::Segments => false,
            SpokeData::Trees => true,
        }
    }

    /// Whether it reads the explicit radial map texel-major (neighbouring spokes' texels side by side, as
    /// the trees' blocks do) rather than spoke-major.
    pub const fn reads_radial_map_texel_major(self) -> bool {
        match self {
            SpokeData::Segments => false,
            SpokeData::Trees => true,
        }
    }
}

/// Where a spoke method evaluates its walk.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WalkAt {
    /// At every pixel.
    Pixels,
    /// At epipolar samples along each spoke's screen line, interpolated to the pixels; a pixel without
    /// valid samples walks its spoke itself.
    EpipolarSamples,
}

/// Where a march puts each step's sample within its step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MarchStart {
    /// At the step's midpoint (the midpoint rule): the same for every pixel.
    Midpoint,
    /// At a per-pixel fraction of the step, from interleaved gradient noise
    /// ([`crate::traditional::march_jitter`]): neighbouring pixels sample the shadow map at different
    /// depths, so the march's bands become noise.
    Jittered,
}

/// What a method computes a frame's in-scatter from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Plan {
    /// Marches each camera ray against the shadow map, its samples placed in their steps as `start` says.
    March(MarchStart),
    /// Re-samples the shadow maps along spokes (Sections 3.1–3.3), builds `data` per spoke and walks it
    /// `at` pixels or samples; a ray that cannot use its spoke is marched.
    Spokes { data: SpokeData, at: WalkAt },
    /// Injects the in-scatter into a camera-frustum grid, integrates it front to back and reads it per
    /// pixel.
    Froxels,
    /// Exact visibility and lit intervals against the scene's triangles (no shadow maps; CPU only).
    Exact,
}

impl Method {
    /// Every method, in the order the command line lists them.
    pub const ALL: [Method; 7] = [
        Method::Radial,
        Method::Traditional,
        Method::Jittered,
        Method::Froxel,
        Method::MinMax,
        Method::EpipolarSampling,
        Method::Reference,
    ];

    /// Where the method's rows go in reports (the bench's tables and plots): the baseline first, then the
    /// engines' rivals (their march, their froxels), the rival on the radial map, the paper's method,
    /// epipolar sampling on its segments, the reference.
    pub const fn report_rank(self) -> u8 {
        match self {
            Method::Traditional => 0,
            Method::Jittered => 1,
            Method::Froxel => 2,
            Method::MinMax => 3,
            Method::Radial => 4,
            Method::EpipolarSampling => 5,
            Method::Reference => 6,
        }
    }

    /// The method's plan.
    pub const fn plan(self) -> Plan {
        match self {
            Method::Radial => Plan::Spokes { data: SpokeData::Segments, at: WalkAt::Pixels },
            Method::MinMax => Plan::Spokes { data: SpokeData::Trees, at: WalkAt::Pixels },
            Method::EpipolarSampling => Plan::Spokes { data: SpokeData::Segments, at: WalkAt::EpipolarSamples },
            Method::Traditional => Plan::March(MarchStart::Midpoint),
            Method::Jittered => Plan::March(MarchStart::Jittered),
            Method::Froxel => Plan::Froxels,
            Method::Reference => Plan::Exact,
        }
    }

    /// Whether the method walks the spokes of the radial shadow map (Sections 3.1–3.3 and the per-ray
    /// set-up are theirs in common).
    pub const fn uses_spokes(self) -> bool {
        matches!(self.plan(), Plan::Spokes { .. })
    }

    /// Whether the GPU renderer has the method.
    pub const fn on_gpu(self) -> bool {
        self.plan().on_gpu()
    }

    /// The methods the GPU renderer has, in [`Method::ALL`]'s order.
    pub fn gpu_methods() -> impl Iterator<Item = Method> {
        Method::ALL.into_iter().filter(|m| m.on_gpu())
    }

    /// Fails for a method the GPU renderer does not have (the one place this refusal is worded).
    pub fn check_gpu(self) -> Result<()> {
        if !self.on_gpu() {
            bail!("the {} method runs on the CPU renderer only (use --renderer cpu or auto)", self.name());
        }
        Ok(())
    }
}

impl Plan {
    /// Whether the plan reads the light's shadow maps.
    pub const fn uses_shadow_maps(self) -> bool {
        !matches!(self, Plan::Exact)
    }

    /// Whether the GPU renderer runs the plan.
    pub const fn on_gpu(self) -> bool {
        !matches!(self, Plan::Exact)
    }

    /// Whether the plan samples the explicit radial map (always for trees; for segments only when they
    /// are built from it rather than from the shadow maps directly).
    pub const fn explicit_radial_map(self, segments_from_radial_map: bool) -> bool {
        match self {
            Plan::Spokes { data, .. } => data.needs_radial_map() || segments_from_radial_map,
            Plan::March(_) | Plan::Froxels | Plan::Exact => false,
        }
    }

    /// The in-scatter stages the plan runs, in order, on the GPU (after the light depth and camera passes,
    /// before the composite); the CPU renderer runs the same stages but marches a spoke method's fallback
    /// rays inside its walk.
    pub fn inscatter_stages(self, segments_from_radial_map: bool) -> Vec<Stage> {
        let mut stages = Vec::with_capacity(4);
        match self {
            Plan::Spokes { data, at } => {
                if self.explicit_radial_map(segments_from_radial_map) {
                    stages.push(Stage::RadialMap);
                }
                stages.push(Stage::SpokeBuild(data));
                stages.push(match at {
                    WalkAt::Pixels => Stage::SpokeWalk,
                    WalkAt::EpipolarSamples => Stage::EpipolarSampling,
                });
                stages.push(Stage::FallbackMarch);
            }
            Plan::March(_) => stages.push(Stage::March),
            Plan::Froxels => stages.push(Stage::Froxels),
            Plan::Exact => stages.push(Stage::Exact),
        }
        stages
    }
}

/// A stage of a frame, on either renderer. Its [`Stage::name`] labels the GPU pass's timer scope and the
/// CPU renderer's stage timing.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Stage {
    /// CPU: the bounding-volume hierarchy of the scene's triangles.
    Bvh,
    /// Each pixel's nearest surface (the GPU pass also computes its direct light).
    Camera,
    /// The front- and back-face distance maps of one light (Section 3.3).
    LightDepth,
    /// CPU: one light's direct light on the visible surfaces (the GPU does it in [`Stage::Camera`]).
    Surface,
    /// The explicit radial shadow map (Section 3.3).
    RadialMap,
    /// What the plan builds per spoke ([`SpokeData`]): the shadow segments of every spoke (Section 3.4),
    /// or the min-max trees.
    SpokeBuild(SpokeData),
    /// The per-pixel segment walk or tree descent (Section 3.5); on the CPU with its fallback rays.
    SpokeWalk,
    /// Epipolar sampling: the samples, their walks, and the interpolation to pixels (on the CPU, the
    /// samples; the interpolation and the direct walks are then its [`Stage::SpokeWalk`]).
    EpipolarSampling,
    /// GPU: the march of the rays a spoke method could not walk (indirect dispatch over a list).
    FallbackMarch,
    /// The traditional ray march (paper Section 4), and the jittered march.
    March,
    /// The froxel grid: injection, integration and the read per pixel.
    Froxels,
    /// The exact reference.
    Exact,
    /// GPU, with several lights: one light's surface and in-scatter added to the sums.
    Accumulate,
    /// GPU: the surface and in-scatter composited and display-transformed.
    Composite,
}

impl Stage {
    /// The stage's name; the GPU pass of a stage is the `gpu` module of this name.
    pub const fn name(self) -> &'static str {
        match self {
            Stage::Bvh => "bvh",
            Stage::Camera => "camera",
            Stage::LightDepth => "light_depth",
            Stage::Surface => "surface",
            Stage::RadialMap => "radial_map",
            Stage::SpokeBuild(data) => data.stage_name(),
            Stage::SpokeWalk => "spoke_inscatter",
            Stage::EpipolarSampling => "epipolar_sampling",
            Stage::FallbackMarch => "fallback_march",
            Stage::March => "traditional",
            Stage::Froxels => "froxel",
            Stage::Exact => "reference",
            Stage::Accumulate => "accumulate",
            Stage::Composite => "composite",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn all_lists_every_method_once_and_the_names_parse_back() {
        for (i, m) in Method::ALL.iter().enumerate() {
            assert!(!Method::ALL[..i].contains(m), "{m:?} listed twice");
            assert_eq!(Method::from_name(m.name()), Some(*m));
        }
        assert_eq!(<Method as Choice>::ALL, Method::ALL.as_slice());
    }

    #[test]
    fn every_spoke_plan_ends_with_its_fallback_and_only_trees_force_the_radial_map() {
        for m in Method::ALL {
            for from_map in [false, true] {
                let stages = m.plan().inscatter_stages(from_map);
                assert_eq!(stages.last() == Some(&Stage::FallbackMarch), m.uses_spokes(), "{m:?}");
                assert_eq!(
                    stages.contains(&Stage::RadialMap),
                    m == Method::MinMax || (from_map && m.uses_spokes()),
                    "{m:?} {from_map}"
                );
            }
        }
        assert_eq!(Method::gpu_methods().collect::<Vec<_>>().len(), 6);
        assert!(Method::Reference.check_gpu().is_err() && Method::Radial.check_gpu().is_ok());
    }

    #[test]
    fn stage_names_are_distinct() {
        let mut all = vec![
            Stage::Bvh,
            Stage::Camera,
            Stage::LightDepth,
            Stage::Surface,
            Stage::RadialMap,
            Stage::SpokeWalk,
            Stage::EpipolarSampling,
            Stage::FallbackMarch,
            Stage::March,
            Stage::Froxels,
            Stage::Exact,
            Stage::Accumulate,
            Stage::Composite,
        ];
        all.extend(SpokeData::ALL.map(Stage::SpokeBuild));
        for (i, s) in all.iter().enumerate() {
            assert!(all[..i].iter().all(|o| o.name() != s.name()), "{s:?}");
        }
    }

    #[test]
    fn spoke_data_all_lists_every_case_in_order() {
        // A new case does not compile here until it has its place in `ALL`.
        let place = |d: SpokeData| match d {
            SpokeData::Segments => 0,
            SpokeData::Trees => 1,
        };
        assert!(SpokeData::ALL.iter().enumerate().all(|(i, &d)| place(d) == i));
    }
}
