//! # vrsm — Volumetric Radial Shadow Maps
//!
//! Reference implementation of *Volumetric Radial Shadow Maps* (Jakab & Szécsi): single-scattering light
//! shafts from frustum-confined point lights and the sun in a homogeneous medium, rendered seven ways that
//! compute the same physical quantity (see [`medium`] for the model); [`method`] holds each method's plan:
//!
//! * [`reference`](mod@reference) — ground truth: exact geometric visibility and exact lit intervals per camera ray;
//! * [`traditional`] — the paper's baseline (Section 4): a frustum-clipped ray march against a shadow map,
//!   and `jittered`, the march at few steps with a per-pixel jittered start, as engines ship it;
//! * [`froxel`] — volumetric fog on a camera-frustum grid, as engines ship it (Wronski 2014, Hillaire 2015);
//! * [`spokes`] — what every spoke method shares (Sections 3.1–3.3: angular and radial ranges, the radial
//!   shadow map), the paper's method (Sections 3.4–3.5: shadow segments and their walk), and its rival
//!   `minmax`, 1D min-max trees over the same spokes ([`spokes::minmax`]);
//! * [`epipolar_sampling`] — the radial walk at a few samples along each spoke's screen line, interpolated
//!   to the pixels (epipolar sampling on radial segments).
//!
//! There are two renderers of the same pipeline: [`cpu`] (rayon; the readable twin and the only renderer
//! of the reference) and [`gpu`] (wgpu 30, including [`gpu::LightShafts`] for embedding in another wgpu
//! application). Both take the settings of [`settings`] and report the statistics of [`stats`]; the GPU
//! renderer never imports the CPU renderer.
//!
//! The crate is organised along the paper's pipeline. Geometry that several methods need lives once in
//! [`geometry`] (frames and projection, frustum clipping, the spokes' geometry), [`medium`] (the medium,
//! phase function, transmittance) and [`light`] (the in-scatter along a ray per kind of light: density,
//! the exact interval integral, the walk's tail). The design notes are `docs/design.md`.
//!
//! The library has no windowing, UI, command-line or progress-bar dependency; the `vrsm` command is the
//! separate `vrsm-cli` package.

pub mod airlight;
pub mod bvh;
pub mod cpu;
pub mod debug_views;
pub mod epipolar_sampling;
pub mod froxel;
pub mod geometry;
pub mod gpu;
pub mod image_io;
pub mod light;
pub mod medium;
pub mod method;
pub mod metrics;
pub mod reference;
pub mod rng;
pub mod scene;
pub mod settings;
pub mod shadow_map;
pub mod spokes;
pub mod spot_cone;
pub mod stats;
pub mod traditional;

pub use settings::{
    Aov, Choice, Integrator, Method, Overflow, RenderSettings, SegmentBuild, SegmentShape, SegmentSource,
    SegmentStorage,
};
pub use stats::{PassTiming, PixelCounts, RenderOutput, RenderStats, SegmentStats};
