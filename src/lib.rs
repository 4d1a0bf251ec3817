//! # vrsm — Volumetric Radial Shadow Maps
//!
//! Reference implementation of *Volumetric Radial Shadow Maps* (Jakab & Szécsi): single-scattering light
//! shafts from a frustum-confined point light in a homogeneous medium, rendered three ways that compute the
//! same physical quantity (see [`medium`] for the model):
//!
//! * [`reference`] — ground truth: exact geometric visibility and exact lit intervals per camera ray;
//! * [`traditional`] — the paper's baseline (Section 4): a frustum-clipped ray march against a shadow map;
//! * [`radial`] — the paper's method (Sections 3.1–3.5): radial shadow map, shadow segments, segment walk.
//!
//! The crate is organised along the paper's pipeline. Geometry that several methods need lives once in
//! [`geometry`] (frames and projection, frustum clipping, the epipolar spoke mapping) and [`medium`]
//! (phase function, transmittance, the exact interval integral).

pub mod bench;
pub mod bvh;
pub mod cli;
pub mod debug_views;
pub mod geometry;
pub mod gpu;
pub mod image_io;
pub mod medium;
pub mod metrics;
pub mod plot;
pub mod progress;
pub mod radial;
pub mod reference;
pub mod render;
pub mod rng;
pub mod scene;
pub mod shadow_map;
pub mod traditional;
pub mod viewer;
