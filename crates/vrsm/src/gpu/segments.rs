//! Shadow segments pass (paper Section 3.4): one invocation per spoke, as in the paper, encodes the spoke
//! into segments (twin of [`crate::spokes::segments::SpokeSegments::build`]). Adaptive storage (the
//! default) counts each spoke's segments, lays them out by an exclusive prefix sum over the counts (a
//! parallel scan in one workgroup) and writes every spoke's segments at its offset, within a capacity that
//! starts small and grows, up to the memory budget, when a frame needed more
//! ([`SegmentsPass::grow_if_needed`]). Fixed storage keeps the paper's `max_segments` per spoke. By default
//! it samples each spoke straight from the shadow maps (the paper's third future-work item); it can read
//! the explicit radial map instead. It owns the segment, count and offset buffers.

use anyhow::Result;

use super::pass::{bind_group, compute_pipeline_at, dispatch_steps, BindGroupDecl, DeclaredLayout, Workgroups};
use super::{groups, Timer};
use crate::scene::LightKind;
use crate::settings::{SegmentBuild, SegmentShape};
use crate::spokes::segments::{Segment, SegmentCapacity};

const OWNER: &str = "segments";
bind_group! {
    /// The pass's bindings.
    pub struct SegmentsBindings {
        frame: Uniform,
        spokes: Storage,
        radial_map: Storage,
        segments: StorageReadWrite,
        counts: StorageReadWrite,
        offsets: StorageReadWrite,
        params: Uniform,
        front_map: Texture,
        back_map: Texture,
    }
}

/// Workgroups per row of the grid of one workgroup per spoke (`SPOKE_GRID_X` in segments.wgsl).
const SPOKE_GRID_X: u32 = 32768;

/// Segments an adaptive buffer starts with per spoke (it grows when a frame needs more).
const INITIAL_SEGMENTS_PER_SPOKE: u64 = 64;

pub struct SegmentsConfig {
    pub spokes: u32,
    pub steps: u32,
    pub shape: SegmentShape,
    pub capacity: SegmentCapacity,
    /// Sample the spokes straight from the shadow maps instead of reading the radial map.
    pub from_shadow_maps: bool,
    pub build: SegmentBuild,
}

impl SegmentsConfig {
    /// Segments the buffer holds at first: `spokes × max_segments` (fixed), or a start that grows up to
    /// the budget (adaptive; never more than one per texel).
    pub fn initial_slots(&self) -> u64 {
        let spokes = self.spokes as u64;
        match self.capacity {
            SegmentCapacity::Fixed(max) => spokes * max as u64,
            SegmentCapacity::Adaptive(budget) => {
                budget.min(spokes * INITIAL_SEGMENTS_PER_SPOKE).min(spokes * self.steps as u64).max(1)
            }
        }
    }

    /// The most segments the buffer may ever hold.
    pub fn max_slots(&self) -> u64 {
        match self.capacity {
            SegmentCapacity::Fixed(max) => self.spokes as u64 * max as u64,
            SegmentCapacity::Adaptive(budget) => budget.min(self.spokes as u64 * self.steps as u64).max(1),
        }
    }

    /// Bytes of the segment buffer at its largest.
    pub fn max_bytes(&self) -> u64 {
        self.max_slots() * self.shape.segment_bytes()
    }

    /// Bytes of `slots` segments.
    pub fn segment_bytes(&self, slots: u64) -> u64 {
        slots * self.shape.segment_bytes()
    }

    /// Bytes of the count buffer: `(stored, needed)` per spoke.
    pub fn count_bytes(&self) -> u64 {
        self.spokes as u64 * 8
    }

    /// Bytes of the offset buffer: one per spoke and the total.
    pub fn offset_bytes(&self) -> u64 {
        (self.spokes as u64 + 1) * 4
    }
}

pub struct SegmentsInputs<'a> {
    pub frame: &'a wgpu::Buffer,
    pub spokes: &'a wgpu::Buffer,
    /// The radial map; `None` when the pass samples the shadow maps.
    pub radial_map: Option<&'a wgpu::Buffer>,
    pub front_map: &'a wgpu::TextureView,
    pub back_map: &'a wgpu::TextureView,
    /// The light's kind: the pipelines compiled for it sample the maps.
    pub light: LightKind,
}

pub struct SegmentsPass {
    pub config: SegmentsConfig,
    layout: DeclaredLayout,
    count_pipelines: super::KindPipelines,
    scan_pipeline: wgpu::ComputePipeline,
    write_pipelines: super::KindPipelines,
    /// `(end, versine)` per segment, and the slope after them for two-angle segments; spoke `i` stores `counts[i].0` of them from `offsets[i]` on.
    pub segments: wgpu::Buffer,
    /// Segments `segments` holds.
    pub capacity: u64,
    /// `(stored, needed)` per spoke.
    pub counts: wgpu::Buffer,
    /// First segment per spoke, then the segments all spokes needed.
    pub offsets: wgpu::Buffer,
    params: wgpu::Buffer,
    /// Bound in place of the radial map when the pass samples the shadow maps.
    no_radial_map: wgpu::Buffer,
}

impl SegmentsPass {
    pub fn new(device: &wgpu::Device, queue: &wgpu::Queue, config: SegmentsConfig) -> Result<Self> {
        let layout = DeclaredLayout::new(device, OWNER, wgpu::ShaderStages::COMPUTE, SegmentsBindings::BINDINGS);
        let adaptive = matches!(config.capacity, SegmentCapacity::Adaptive(_));
        let constants = [
            ("ADAPTIVE", adaptive as u32 as f64),
            ("FROM_SHADOW_MAPS", config.from_shadow_maps as u32 as f64),
            ("TWO_ANGLE", (config.shape == SegmentShape::TwoAngle) as u32 as f64),
        ];
        let source = super::wgsl::assemble(&[&super::wgsl::SEGMENTS], "")?;
        let parts = [source.as_str()];
        let groups = [Some(&layout)];
        let (count, write) = match config.build {
            SegmentBuild::Workgroup => ("count_wide", "main_wide"),
            SegmentBuild::Invocation => ("count", "main"),
        };
        let per_kind =
            |entry| super::KindPipelines::compute_per_kind(device, OWNER, entry, &groups, &parts, &constants);
        let count_pipelines = per_kind(count)?;
        let scan_pipeline = compute_pipeline_at(device, OWNER, "scan", &groups, &parts, &constants)?;
        let write_pipelines = per_kind(write)?;
        let capacity = config.initial_slots();
        let params = super::uniform_buffer(device, "segments::params", 16);
        queue.write_buffer(&params, 0, bytemuck::cast_slice(&[capacity as u32, 0, 0, 0]));
        Ok(Self {
            segments: super::storage_buffer(device, "segments::segments", config.segment_bytes(capacity)),
            capacity,
            counts: super::storage_buffer(device, "segments::counts", config.count_bytes()),
            offsets: super::storage_buffer(device, "segments::offsets", config.offset_bytes()),
            params,
            no_radial_map: super::storage_buffer(device, "segments::no_radial_map", 16),
            config,
            layout,
            count_pipelines,
            scan_pipeline,
            write_pipelines,
        })
    }

    pub fn encode(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        timer: Timer,
        inputs: &SegmentsInputs,
    ) {
        let bind = self.layout.bind_group(
            device,
            &SegmentsBindings {
                frame: inputs.frame,
                spokes: inputs.spokes,
                radial_map: inputs.radial_map.unwrap_or(&self.no_radial_map),
                segments: &self.segments,
                counts: &self.counts,
                offsets: &self.offsets,
                params: &self.params,
                front_map: inputs.front_map,
                back_map: inputs.back_map,
            },
        );
        let spokes = self.config.spokes;
        let per_spoke = match self.config.build {
            // A grid of SPOKE_GRID_X workgroups per row (segments.wgsl).
            SegmentBuild::Workgroup => Workgroups::Direct([spokes.min(SPOKE_GRID_X), spokes.div_ceil(SPOKE_GRID_X), 1]),
            SegmentBuild::Invocation => Workgroups::Direct([groups(spokes, 64), 1, 1]),
        };
        let group: &[(u32, &wgpu::BindGroup)] = &[(0, &bind)];
        let write_pipeline = self.write_pipelines.get(device, inputs.light);
        match self.config.capacity {
            SegmentCapacity::Fixed(_) => {
                dispatch_steps(encoder, timer, OWNER, &[(&write_pipeline, group, per_spoke)]);
            }
            SegmentCapacity::Adaptive(_) => dispatch_steps(
                encoder,
                timer,
                OWNER,
                &[
                    (&self.count_pipelines.get(device, inputs.light), group, per_spoke),
                    (&self.scan_pipeline, group, Workgroups::Direct([1, 1, 1])),
                    (&write_pipeline, group, per_spoke),
                ],
            ),
        }
    }

    /// Adaptive storage: after a frame has completed, grows the buffer when that frame's spokes needed
    /// more segments than it holds (up to the budget; the frame itself marched the spokes that did not
    /// fit). Returns whether it grew. The buffer is never shrunk, so a steady view reallocates nothing.
    pub fn grow_if_needed(&mut self, device: &wgpu::Device, queue: &wgpu::Queue) -> Result<bool> {
        if matches!(self.config.capacity, SegmentCapacity::Fixed(_)) || self.capacity >= self.config.max_slots() {
            return Ok(false);
        }
        // Only the total, the offset buffer's last entry.
        let at = self.config.spokes as u64 * 4;
        let bytes = super::readback::read_buffer_at(device, queue, &self.offsets, at, 4)?;
        let total = bytemuck::cast_slice::<u8, u32>(&bytes)[0] as u64;
        if total <= self.capacity {
            return Ok(false);
        }
        // A quarter more than needed, so that a view that changes a little does not grow every frame.
        self.capacity = (total + total / 4).min(self.config.max_slots());
        self.segments = super::storage_buffer(device, "segments::segments", self.config.segment_bytes(self.capacity));
        queue.write_buffer(&self.params, 0, bytemuck::cast_slice(&[self.capacity as u32, 0, 0, 0]));
        Ok(true)
    }

    /// The whole segment buffer (blocking; for tests and debugging). Lit segments read back with versine
    /// `NO_OCCLUDER`.
    pub fn read_segments(&self, device: &wgpu::Device, queue: &wgpu::Queue) -> Result<Vec<Segment>> {
        let bytes = super::read_buffer(device, queue, &self.segments, self.config.segment_bytes(self.capacity))?;
        let words: &[f32] = bytemuck::cast_slice(&bytes);
        Ok(match self.config.shape {
            SegmentShape::Constant => {
                words.chunks_exact(2).map(|w| Segment { end: w[0], versine: w[1], slope: 0.0 }).collect()
            }
            SegmentShape::TwoAngle => {
                words.chunks_exact(3).map(|w| Segment { end: w[0], versine: w[1], slope: w[2] }).collect()
            }
        })
    }
}
