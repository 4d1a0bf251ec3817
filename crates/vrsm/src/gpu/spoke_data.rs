//! What a spoke method builds per spoke, as the GPU sees it: [`SpokeDataPass`] is the pass that builds a
//! [`crate::method::SpokeData`] case every frame (the shadow segments of Section 3.4, or the min-max trees),
//! and the walk's view of what it built, so that the passes that walk spokes (the per-pixel walk,
//! [`super::spoke_inscatter`], and epipolar sampling) and the renderer ([`super::shafts`]) never name the
//! case. A case's pass comes from its [`crate::spokes::SpokeDataKind::gpu_pass`].
//!
//! The walk reads the data through bind group 1 of the walking passes, which the data's pass declares and
//! fills ([`SpokeDataPass::walk_layout`], [`SpokeDataPass::walk_bind_group`]), and through one WGSL piece
//! ([`SpokeDataPass::walk_piece`]) that declares those bindings (`@group(1)`) and defines
//! `spoke_walkable(i)` and `walk_spoke(i, u0, u1, q, ctx)` for spoke_inscatter.wgsl.

use anyhow::Result;

use super::pass::DeclaredLayout;
use super::wgsl::Piece;
use super::Timer;
use crate::scene::LightKind;
use crate::settings::RenderSettings;

/// The bind group the walking passes bind the spoke data at.
pub const WALK_DATA_GROUP: u32 = 1;

/// What a case's pass is made with.
pub struct SpokePassContext<'a> {
    pub device: &'a wgpu::Device,
    pub queue: &'a wgpu::Queue,
    pub cache: &'a super::PipelineCache,
    pub settings: &'a RenderSettings,
    /// Whether the frame makes the explicit radial map (the pass then reads it, else the shadow maps).
    pub explicit_radial_map: bool,
}

/// What a build pass reads each frame.
pub struct SpokeBuildInputs<'a> {
    pub frame: &'a wgpu::Buffer,
    /// Per spoke `[r_min, r_max, direction]`.
    pub spokes: &'a wgpu::Buffer,
    /// The explicit radial map, when the frame makes one.
    pub radial_map: Option<&'a wgpu::Buffer>,
    pub front_map: &'a wgpu::TextureView,
    pub back_map: &'a wgpu::TextureView,
    /// The light's kind: the pipelines compiled for it sample the maps.
    pub light: LightKind,
}

/// A [`crate::method::SpokeData`] case on the GPU: the pass that builds it, and how a walk reads it.
pub trait SpokeDataPass: Send + Sync {
    /// Encodes the build (the stage [`crate::method::Stage::SpokeBuild`]).
    fn encode(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        timer: Timer,
        inputs: &SpokeBuildInputs,
    );

    /// The WGSL piece that declares the data's bindings in group [`WALK_DATA_GROUP`] and defines
    /// `spoke_walkable` and `walk_spoke`.
    fn walk_piece(&self) -> &'static Piece;

    /// The walk's override constants (how the data is walked: its shape, a capped spoke's treatment).
    fn walk_constants(&self) -> Vec<(&'static str, f64)>;

    /// The layout of the walk's group [`WALK_DATA_GROUP`].
    fn walk_layout(&self) -> &DeclaredLayout;

    /// The walk's group [`WALK_DATA_GROUP`] with the data as it is now (made again only when a buffer
    /// changed, as a grown segment buffer does); `radial_map` is the frame's explicit map, if any.
    fn walk_bind_group(&self, device: &wgpu::Device, radial_map: Option<&wgpu::Buffer>) -> wgpu::BindGroup;

    /// After a frame has been submitted: grows what the data is stored in when an earlier frame needed
    /// more, without waiting for the GPU. Returns whether it grew.
    fn grow_if_needed(&mut self, _device: &wgpu::Device, _queue: &wgpu::Queue) -> Result<bool> {
        Ok(false)
    }

    /// The segments pass, for what reads the segments beside the walk (statistics, read-backs); `None`
    /// for data that is not segments.
    fn segments(&self) -> Option<&super::segments::SegmentsPass> {
        None
    }
}
