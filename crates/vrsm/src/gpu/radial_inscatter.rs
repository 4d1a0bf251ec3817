//! Radial in-scatter pass (paper Section 3.5, Algorithm 1): per pixel, the segment walk with the far-clip
//! and depth constraints, each lit range the difference of two tabulated tails ([`crate::airlight`]; twin
//! of [`crate::radial::RadialFrame::inscatter`]; the walk itself, `walk.wgsl`, is the twin of
//! [`crate::radial::walk::walk_segments`]). Rays that must be marched go to the list of the
//! [`super::radial_march`] pass. The integrator and the overflow treatment are compiled in as
//! pipeline-overridable constants. It owns its statistics counter and the airlight table.

use anyhow::Result;

use std::sync::Mutex;

use super::pass::{compute_pipeline, decl, dispatch, Binding, BindingDecl, DeclaredLayout, Workgroups};
use super::Timer;
use crate::airlight::{AirlightTable, AIRLIGHT_COLUMNS, AIRLIGHT_HALF, AIRLIGHT_ROWS};
use crate::settings::{Integrator, Overflow, SegmentShape};

const OWNER: &str = "radial_inscatter";
const BINDINGS: &[BindingDecl] = &[
    decl("frame", Binding::Uniform),
    decl("t_hit", Binding::Texture),
    decl("spokes", Binding::Storage),
    decl("segments", Binding::Storage),
    decl("counts", Binding::Storage),
    decl("offsets", Binding::Storage),
    decl("airlight", Binding::Storage),
    decl("output", Binding::StorageTexture(wgpu::TextureFormat::Rgba32Float)),
    decl("stats", Binding::StorageReadWrite),
    decl("march_list", Binding::StorageReadWrite),
];

/// The walk's WGSL (included by the pass and by the twin tests).
pub const WALK_WGSL: &str = include_str!("walk.wgsl");

/// The airlight lookup's WGSL with the table's dimensions from [`crate::airlight`] (included by the pass
/// and by the twin tests).
pub fn airlight_wgsl() -> String {
    format!(
        "const AIRLIGHT_HALF: u32 = {AIRLIGHT_HALF}u;\nconst AIRLIGHT_COLUMNS: u32 = {AIRLIGHT_COLUMNS}u;\nconst AIRLIGHT_ROWS: u32 = {AIRLIGHT_ROWS}u;\n{}",
        include_str!("airlight.wgsl")
    )
}

pub struct RadialInscatterConfig {
    pub width: u32,
    pub height: u32,
    pub integrator: Integrator,
    pub overflow: Overflow,
    /// The segments' layout (segment.wgsl).
    pub shape: SegmentShape,
    /// Count the segments read ([`RadialInscatterPass::read_segment_reads`]); compiled out when false.
    pub statistics: bool,
}

pub struct RadialInscatterInputs<'a> {
    pub frame: &'a wgpu::Buffer,
    pub t_hit: &'a wgpu::TextureView,
    pub spokes: &'a wgpu::Buffer,
    pub segments: &'a wgpu::Buffer,
    pub counts: &'a wgpu::Buffer,
    pub offsets: &'a wgpu::Buffer,
    /// Receives the in-scattered radiance (Rgba32Float) of the rays walked.
    pub output: &'a wgpu::TextureView,
    /// Receives the rays to be marched (the radial march pass's list; cleared here).
    pub march_list: &'a wgpu::Buffer,
}

pub struct RadialInscatterPass {
    config: RadialInscatterConfig,
    layout: DeclaredLayout,
    pipeline: wgpu::ComputePipeline,
    /// `[segments read]`, cleared by every `encode`.
    pub stats: wgpu::Buffer,
    /// The [`AirlightTable`] of the phase asymmetry `table_g`.
    airlight: wgpu::Buffer,
    table_g: Mutex<Option<u32>>,
}

impl RadialInscatterPass {
    pub fn new(device: &wgpu::Device, config: RadialInscatterConfig) -> Result<Self> {
        let layout = DeclaredLayout::new(device, OWNER, wgpu::ShaderStages::COMPUTE, BINDINGS);
        let constants = [
            ("PAPER_INTEGRATOR", (config.integrator == Integrator::Paper) as u32 as f64),
            ("DROP_OVERFLOW", (config.overflow == Overflow::Drop) as u32 as f64),
            ("COUNT_STATS", config.statistics as u32 as f64),
            ("TWO_ANGLE", (config.shape == SegmentShape::TwoAngle) as u32 as f64),
        ];
        let airlight_source = airlight_wgsl();
        let parts =
            [airlight_source.as_str(), super::segments::SEGMENT_WGSL, WALK_WGSL, include_str!("radial_inscatter.wgsl")];
        let pipeline = compute_pipeline(device, OWNER, &[&layout], &parts, &constants)?;
        let stats = super::storage_buffer(device, "radial_inscatter::stats", 4);
        let airlight =
            super::storage_buffer(device, "radial_inscatter::airlight", (AIRLIGHT_COLUMNS * AIRLIGHT_ROWS * 4) as u64);
        Ok(Self { config, layout, pipeline, stats, airlight, table_g: Mutex::new(None) })
    }

    /// Writes the airlight table of phase asymmetry `g` unless it is there already.
    pub fn set_phase(&self, queue: &wgpu::Queue, g: f32) {
        let mut current = self.table_g.lock().unwrap_or_else(|p| p.into_inner());
        if *current != Some(g.to_bits()) {
            queue.write_buffer(&self.airlight, 0, AirlightTable::shared(g).bytes());
            *current = Some(g.to_bits());
        }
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
                tex(inputs.t_hit),
                inputs.spokes.as_entire_binding(),
                inputs.segments.as_entire_binding(),
                inputs.counts.as_entire_binding(),
                inputs.offsets.as_entire_binding(),
                self.airlight.as_entire_binding(),
                tex(inputs.output),
                self.stats.as_entire_binding(),
                inputs.march_list.as_entire_binding(),
            ],
        );
        encoder.clear_buffer(&self.stats, 0, None);
        encoder.clear_buffer(inputs.march_list, 0, Some(4));
        let workgroups = super::pixel_workgroups(self.config.width, self.config.height);
        dispatch(encoder, timer, OWNER, &self.pipeline, &[&bind], Workgroups::Direct(workgroups));
    }

    /// The segments read by the walks of the last frame (blocking).
    pub fn read_segment_reads(&self, device: &wgpu::Device, queue: &wgpu::Queue) -> Result<u32> {
        let bytes = super::read_buffer(device, queue, &self.stats, 4)?;
        Ok(bytemuck::cast_slice::<u8, u32>(&bytes)[0])
    }
}
