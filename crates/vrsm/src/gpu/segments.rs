//! Shadow segments pass (paper Section 3.4): one invocation per spoke, as in the paper, encodes the spoke
//! into at most `max_segments` segments and records how many it needed (twin of
//! [`crate::radial::segments::build_spoke_segments`]). It owns the segment and count buffers.

use anyhow::Result;

use super::pass::{compute_pipeline, decl, dispatch, Binding, BindingDecl, DeclaredLayout, Workgroups};
use super::{groups, Timer};

const OWNER: &str = "segments";
const BINDINGS: &[BindingDecl] = &[
    decl("frame", Binding::Uniform),
    decl("spokes", Binding::Storage),
    decl("radial_map", Binding::Storage),
    decl("segments", Binding::StorageReadWrite),
    decl("counts", Binding::StorageReadWrite),
];

pub struct SegmentsConfig {
    pub spokes: u32,
    pub max_segments: u32,
}

impl SegmentsConfig {
    /// Bytes of the segment buffer: `(end, versine)` per slot, `max_segments` slots per spoke.
    pub fn segment_bytes(&self) -> u64 {
        self.spokes as u64 * self.max_segments as u64 * 8
    }

    /// Bytes of the count buffer: `(stored, needed)` per spoke.
    pub fn count_bytes(&self) -> u64 {
        self.spokes as u64 * 8
    }
}

pub struct SegmentsInputs<'a> {
    pub frame: &'a wgpu::Buffer,
    pub spokes: &'a wgpu::Buffer,
    pub radial_map: &'a wgpu::Buffer,
}

pub struct SegmentsPass {
    pub config: SegmentsConfig,
    layout: DeclaredLayout,
    pipeline: wgpu::ComputePipeline,
    /// `(end, versine)` per segment; spoke `i` uses slots `i × max_segments ..`.
    pub segments: wgpu::Buffer,
    /// `(stored, needed)` per spoke.
    pub counts: wgpu::Buffer,
}

impl SegmentsPass {
    pub fn new(device: &wgpu::Device, config: SegmentsConfig) -> Result<Self> {
        let layout = DeclaredLayout::new(device, OWNER, wgpu::ShaderStages::COMPUTE, BINDINGS);
        let pipeline = compute_pipeline(device, OWNER, &[&layout], &[include_str!("segments.wgsl")], &[])?;
        let segments = super::storage_buffer(device, "segments::segments", config.segment_bytes());
        let counts = super::storage_buffer(device, "segments::counts", config.count_bytes());
        Ok(Self { config, layout, pipeline, segments, counts })
    }

    pub fn encode(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        timer: Timer,
        inputs: &SegmentsInputs,
    ) {
        let bind = self.layout.bind(
            device,
            &[
                inputs.frame.as_entire_binding(),
                inputs.spokes.as_entire_binding(),
                inputs.radial_map.as_entire_binding(),
                self.segments.as_entire_binding(),
                self.counts.as_entire_binding(),
            ],
        );
        let workgroups = [groups(self.config.spokes, 64), 1, 1];
        dispatch(encoder, timer, OWNER, &self.pipeline, &[&bind], Workgroups::Direct(workgroups));
    }
}
