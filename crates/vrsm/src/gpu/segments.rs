//! Shadow segments pass (paper Section 3.4): encodes every spoke into segments (twin of
//! [`crate::spokes::segments::SpokeSegments::build`]) in one dispatch. By default one workgroup of 64
//! builds a spoke in parallel, the paper's second future-work item (`--segment-build parallel`;
//! [`crate::spokes::segments::build_spoke_segments_chunked`], docs/design.md "Building a spoke in
//! parallel"); `invocation` builds it in one invocation, as in the paper. Adaptive storage (the default)
//! gives each spoke a range of one buffer, taken with one atomic add on a total, within a capacity that
//! starts small and grows, up to the memory budget, when a frame needed more; the total is read back
//! without waiting ([`SegmentsPass::grow_if_needed`]). Fixed storage keeps the paper's `max_segments` per
//! spoke. By default it samples each spoke straight from the shadow maps (the paper's third future-work
//! item); it can read the explicit radial map instead. It owns the segment, count and offset buffers.

use std::sync::atomic::{AtomicU8, Ordering};
use std::sync::Arc;

use anyhow::Result;

use super::pass::{bind_group, dispatch_steps, BindGroupDecl, DeclaredLayout, Workgroups};
use super::spoke_data::{SpokeBuildInputs, SpokeDataPass};
use super::{groups, Timer};
use crate::settings::{Overflow, RenderSettings, SegmentBuild, SegmentShape};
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

bind_group! {
    /// The segments as the walks read them: group 1 of the spoke walks (spoke_segments.wgsl).
    pub struct SegmentWalkBindings {
        segments: Storage,
        counts: Storage,
        offsets: Storage,
    }
}

/// Workgroups per row of the grid of one workgroup per spoke (`SPOKE_GRID_X` in segments.wgsl).
pub const SPOKE_GRID_X: u32 = 32768;

/// Segments an adaptive buffer starts with per spoke (it grows when a frame needs more).
const INITIAL_SEGMENTS_PER_SPOKE: u64 = 64;

pub struct SegmentsConfig {
    pub spokes: u32,
    pub steps: u32,
    pub shape: SegmentShape,
    pub capacity: SegmentCapacity,
    /// Sample the spokes straight from the shadow maps instead of reading the radial map.
    pub from_shadow_maps: bool,
    /// How a spoke is built (`Auto` is resolved for the device when the pass is made).
    pub build: SegmentBuild,
    /// How the walks treat a capped spoke's rays (the walk's `DROP_OVERFLOW`).
    pub overflow: Overflow,
}

impl SegmentsConfig {
    /// The pass `settings` ask for, sampling the shadow maps unless `from_radial_map`.
    pub fn of(settings: &RenderSettings, from_radial_map: bool) -> Self {
        Self {
            spokes: settings.spokes,
            steps: settings.steps,
            shape: settings.segment_shape,
            capacity: SegmentCapacity::of(settings),
            from_shadow_maps: !from_radial_map,
            build: settings.segment_build,
            overflow: settings.overflow,
        }
    }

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

/// The build `build` stands for on `device`: `Auto` is the parallel build on a GPU and the one-invocation
/// build on a software adapter (see [`SegmentBuild::Auto`]).
pub fn resolve_build(device: &wgpu::Device, build: SegmentBuild) -> SegmentBuild {
    match build {
        SegmentBuild::Auto if device.adapter_info().device_type == wgpu::DeviceType::Cpu => SegmentBuild::Invocation,
        SegmentBuild::Auto => SegmentBuild::Parallel,
        chosen => chosen,
    }
}

/// What the pass reads each frame (the spoke builds' inputs).
pub type SegmentsInputs<'a> = SpokeBuildInputs<'a>;

pub struct SegmentsPass {
    pub config: SegmentsConfig,
    layout: DeclaredLayout,
    /// The walks' group 1 ([`SegmentWalkBindings`]).
    walk_layout: DeclaredLayout,
    pipelines: super::KindPipelines,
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
    /// The total the spokes needed, copied here by a frame and mapped without waiting (adaptive storage).
    total: TotalReadback,
}

/// The adaptive total's way back: a frame copies it into `staging` when no copy is in flight, the next
/// [`SegmentsPass::grow_if_needed`] maps it without waiting, and a later one reads it once mapped.
struct TotalReadback {
    staging: wgpu::Buffer,
    state: Arc<AtomicU8>,
}

/// [`TotalReadback::state`]: free for a copy, copy encoded (not yet mapped), being mapped, mapped.
const TOTAL_FREE: u8 = 0;
const TOTAL_COPIED: u8 = 1;
const TOTAL_MAPPING: u8 = 2;
const TOTAL_MAPPED: u8 = 3;

impl SegmentsPass {
    pub fn new(
        device: &wgpu::Device,
        cache: &super::PipelineCache,
        queue: &wgpu::Queue,
        config: SegmentsConfig,
    ) -> Result<Self> {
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
        let config = SegmentsConfig { build: resolve_build(device, config.build), ..config };
        let entry = match config.build {
            SegmentBuild::Parallel => "parallel",
            SegmentBuild::Invocation => "main",
            SegmentBuild::Auto => unreachable!("resolved above"),
        };
        let pipelines =
            super::KindPipelines::compute_per_kind(device, cache, OWNER, entry, &groups, &parts, &constants)?;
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
            total: TotalReadback {
                staging: device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("segments::total_staging"),
                    size: 4,
                    usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
                    mapped_at_creation: false,
                }),
                state: Arc::new(AtomicU8::new(TOTAL_FREE)),
            },
            config,
            layout,
            walk_layout: DeclaredLayout::new(
                device,
                "segments::walk",
                wgpu::ShaderStages::COMPUTE,
                SegmentWalkBindings::BINDINGS,
            ),
            pipelines,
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
            SegmentBuild::Parallel => Workgroups::Direct([spokes.min(SPOKE_GRID_X), spokes.div_ceil(SPOKE_GRID_X), 1]),
            SegmentBuild::Invocation => Workgroups::Direct([groups(spokes, 64), 1, 1]),
            SegmentBuild::Auto => unreachable!("resolved by SegmentsPass::new"),
        };
        let total_at = spokes as u64 * 4;
        let adaptive = matches!(self.config.capacity, SegmentCapacity::Adaptive(_));
        if adaptive {
            // The spokes' allocator starts from zero.
            encoder.clear_buffer(&self.offsets, total_at, Some(4));
        }
        let pipeline = self.pipelines.get(device, inputs.light);
        dispatch_steps(encoder, timer, OWNER, &[(&pipeline, &[(0, &bind)], per_spoke)]);
        // The total goes back for growth unless the buffer is at its largest or a copy is in flight.
        let can_grow = adaptive && self.capacity < self.config.max_slots();
        if can_grow
            && (self.total.state)
                .compare_exchange(TOTAL_FREE, TOTAL_COPIED, Ordering::AcqRel, Ordering::Acquire)
                .is_ok()
        {
            encoder.copy_buffer_to_buffer(&self.offsets, total_at, &self.total.staging, 0, 4);
        }
    }

    /// Invocations the pass launches per frame: 64 per spoke (parallel) or one per spoke, rounded up to
    /// whole workgroups of 64 (invocation).
    pub fn invocations(&self) -> u64 {
        let spokes = self.config.spokes as u64;
        match self.config.build {
            SegmentBuild::Parallel => spokes * 64,
            SegmentBuild::Invocation => spokes.div_ceil(64) * 64,
            SegmentBuild::Auto => unreachable!("resolved by SegmentsPass::new"),
        }
    }

    /// Adaptive storage: after a frame has been submitted, grows the buffer when a frame's spokes needed
    /// more segments than it holds (up to the budget; that frame marched the spokes that did not fit).
    /// Never waits: the frame copied the total it needed, this maps the copy, and a later call reads it
    /// once the GPU is done, so a frame's growth shows a frame or two later. Returns whether it grew. The
    /// buffer is never shrunk, so a steady view reallocates nothing.
    pub fn grow_if_needed(&mut self, device: &wgpu::Device, queue: &wgpu::Queue) -> Result<bool> {
        let state = &self.total.state;
        if state.compare_exchange(TOTAL_COPIED, TOTAL_MAPPING, Ordering::AcqRel, Ordering::Acquire).is_ok() {
            let mapped = state.clone();
            self.total.staging.map_async(wgpu::MapMode::Read, 0..4, move |r| {
                // A failed map frees the copy for the next frame.
                mapped.store(if r.is_ok() { TOTAL_MAPPED } else { TOTAL_FREE }, Ordering::Release);
            });
        }
        if state.load(Ordering::Acquire) == TOTAL_MAPPING {
            // Runs the callback if the GPU has finished the frame; does not wait for it.
            device.poll(wgpu::PollType::Poll).map_err(|e| anyhow::anyhow!("GPU device lost: {e}"))?;
        }
        if state.load(Ordering::Acquire) != TOTAL_MAPPED {
            return Ok(false);
        }
        let total = {
            let view =
                self.total.staging.get_mapped_range(0..4).map_err(|e| anyhow::anyhow!("segment total: {e:?}"))?;
            bytemuck::cast_slice::<u8, u32>(&view)[0] as u64
        };
        self.total.staging.unmap();
        state.store(TOTAL_FREE, Ordering::Release);
        if total <= self.capacity || self.capacity >= self.config.max_slots() {
            return Ok(false);
        }
        // A quarter more than needed, so that a view that changes a little does not grow every frame.
        self.capacity = (total + total / 4).min(self.config.max_slots());
        let grown = super::storage_buffer(device, "segments::segments", self.config.segment_bytes(self.capacity));
        // The bind groups the layouts keep still hold the old buffer: destroyed, its memory goes back as soon
        // as the frames in flight are done with it (wgpu waits for them), not when those groups are evicted.
        std::mem::replace(&mut self.segments, grown).destroy();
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

impl SpokeDataPass for SegmentsPass {
    fn encode(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        timer: Timer,
        inputs: &SpokeBuildInputs,
    ) {
        SegmentsPass::encode(self, device, encoder, timer, inputs);
    }

    fn walk_piece(&self) -> &'static super::wgsl::Piece {
        &super::wgsl::SPOKE_SEGMENTS
    }

    fn walk_constants(&self) -> Vec<(&'static str, f64)> {
        vec![
            ("DROP_OVERFLOW", (self.config.overflow == Overflow::Drop) as u32 as f64),
            ("TWO_ANGLE", (self.config.shape == SegmentShape::TwoAngle) as u32 as f64),
        ]
    }

    fn walk_layout(&self) -> &DeclaredLayout {
        &self.walk_layout
    }

    fn walk_bind_group(&self, device: &wgpu::Device, _radial_map: Option<&wgpu::Buffer>) -> wgpu::BindGroup {
        let group = SegmentWalkBindings { segments: &self.segments, counts: &self.counts, offsets: &self.offsets };
        self.walk_layout.bind_group(device, &group)
    }

    fn grow_if_needed(&mut self, device: &wgpu::Device, queue: &wgpu::Queue) -> Result<bool> {
        SegmentsPass::grow_if_needed(self, device, queue)
    }

    fn segments(&self) -> Option<&SegmentsPass> {
        Some(self)
    }
}
