//! Radial in-scatter pass (paper Section 3.5, Algorithm 1): per pixel, the segment walk with the far-clip
//! and depth constraints and the exact interval integral (twin of
//! [`crate::radial::RadialFrame::inscatter`]; the walk itself, `walk.wgsl`, is the twin of
//! [`crate::radial::walk::walk_segments`]). The integrator and the overflow treatment are compiled in as
//! pipeline-overridable constants. It owns its statistics counters.

use anyhow::Result;

use super::pass::{compute_pipeline, decl, dispatch, Binding, BindingDecl, DeclaredLayout, Workgroups};
use super::{Timer, MARCH_WGSL};
use crate::settings::{Integrator, Overflow};

const OWNER: &str = "radial_inscatter";
const BINDINGS: &[BindingDecl] = &[
    decl("frame", Binding::Uniform),
    decl("front_map", Binding::Texture),
    decl("t_hit", Binding::Texture),
    decl("spokes", Binding::Storage),
    decl("segments", Binding::Storage),
    decl("counts", Binding::Storage),
    decl("output", Binding::StorageTexture(wgpu::TextureFormat::Rgba32Float)),
    decl("stats", Binding::StorageReadWrite),
];

/// The walk's WGSL (included by the pass and by the twin tests).
pub const WALK_WGSL: &str = include_str!("walk.wgsl");

pub struct RadialInscatterConfig {
    pub width: u32,
    pub height: u32,
    pub integrator: Integrator,
    pub overflow: Overflow,
}

pub struct RadialInscatterInputs<'a> {
    pub frame: &'a wgpu::Buffer,
    pub front_map: &'a wgpu::TextureView,
    pub t_hit: &'a wgpu::TextureView,
    pub spokes: &'a wgpu::Buffer,
    pub segments: &'a wgpu::Buffer,
    pub counts: &'a wgpu::Buffer,
    /// Receives the in-scattered radiance (Rgba32Float).
    pub output: &'a wgpu::TextureView,
}

/// The pass's counters, read back after a frame.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RadialInscatterStats {
    pub segments_walked: u32,
    pub rays_marched: u32,
}

pub struct RadialInscatterPass {
    config: RadialInscatterConfig,
    layout: DeclaredLayout,
    pipeline: wgpu::ComputePipeline,
    /// `[segments walked, rays marched instead]`, cleared by every `encode`.
    pub stats: wgpu::Buffer,
}

impl RadialInscatterPass {
    pub fn new(device: &wgpu::Device, config: RadialInscatterConfig) -> Result<Self> {
        let layout = DeclaredLayout::new(device, OWNER, wgpu::ShaderStages::COMPUTE, BINDINGS);
        let constants = [
            ("PAPER_INTEGRATOR", (config.integrator == Integrator::Paper) as u32 as f64),
            ("DROP_OVERFLOW", (config.overflow == Overflow::Drop) as u32 as f64),
        ];
        let parts = [MARCH_WGSL, WALK_WGSL, include_str!("radial_inscatter.wgsl")];
        let pipeline = compute_pipeline(device, OWNER, &[&layout], &parts, &constants)?;
        let stats = super::storage_buffer(device, "radial_inscatter::stats", 8);
        Ok(Self { config, layout, pipeline, stats })
    }

    pub fn encode(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        timer: Timer,
        inputs: &RadialInscatterInputs,
    ) {
        let tex = wgpu::BindingResource::TextureView;
        let bind = self.layout.bind(
            device,
            &[
                inputs.frame.as_entire_binding(),
                tex(inputs.front_map),
                tex(inputs.t_hit),
                inputs.spokes.as_entire_binding(),
                inputs.segments.as_entire_binding(),
                inputs.counts.as_entire_binding(),
                tex(inputs.output),
                self.stats.as_entire_binding(),
            ],
        );
        encoder.clear_buffer(&self.stats, 0, None);
        let workgroups = super::pixel_workgroups(self.config.width, self.config.height);
        dispatch(encoder, timer, OWNER, &self.pipeline, &[&bind], Workgroups::Direct(workgroups));
    }

    /// The counters of the last frame (blocking).
    pub fn read_stats(&self, device: &wgpu::Device, queue: &wgpu::Queue) -> Result<RadialInscatterStats> {
        let bytes = super::read_buffer(device, queue, &self.stats, 8)?;
        let v: &[u32] = bytemuck::cast_slice(&bytes);
        Ok(RadialInscatterStats { segments_walked: v[0], rays_marched: v[1] })
    }
}
