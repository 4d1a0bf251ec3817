//! Epipolar sampling pass (method `epipolar`; twin of [`crate::epipolar_sampling`]): the radial walk at a
//! few samples along each slice's screen line, interpolated along the lines and then to the pixels with
//! bilateral weights (Engelhardt & Dachsbacher 2010 on the paper's radial segments). Six dispatches, one
//! timer scope per stage: `keys`; `find_sources`, which appends the walked samples to a list; `walk_sources`;
//! `interpolate`; `unwarp`, which puts the pixels without a usable sample onto a second list; and
//! `walk_direct` over that list. A list's filling dispatch writes its walk's indirect arguments into the
//! list's header, copied (12 bytes) to the walk's dispatch buffer, since the walk binds the list too.
//! Pixels that must be marched go on to the fallback march's list. It owns the slice lines, the sample
//! records, both lists, the source masks, its statistics and an airlight table. Group 0 is the spoke
//! in-scatter pass's segment layout, so that `inscatter()` is the radial method's own function.

use super::layout::{shader_struct, ShaderStruct};
use std::sync::Arc;

use anyhow::Result;

use super::pass::{bind_group, compute_pipeline_at, dispatch_steps, BindGroupDecl, DeclaredLayout, Workgroups};
use super::spoke_inscatter::{AirlightBuffer, SegmentWalkBindings};
use super::{Timer, LIST_GROUPS, LIST_HEADER};
use crate::epipolar_sampling::SliceLine;
use crate::settings::{Integrator, Overflow, SegmentShape};

const OWNER: &str = "epipolar_sampling";
bind_group! {
    /// Group 1: the samples.
    pub struct EpipolarSampleBindings {
        epi: Uniform,
        lines: Storage,
        front_map: Texture,
        samples: StorageReadWrite,
        sources: StorageReadWrite,
        epi_stats: StorageReadWrite,
        source_masks: StorageReadWrite,
        direct_list: StorageReadWrite,
        sample_gb: StorageReadWrite,
    }
}

shader_struct! {
/// The pass's uniform block (`params` in epipolar_sampling.wgsl).
pub struct EpipolarParams {
    pub samples_per_slice: u32,
    pub step: u32,
    pub depth_threshold: f32,
    pub bend_threshold: f32,
    pub slices: u32,
    pub slots: u32,
    /// Step intervals per slice: `ceil(samples_per_slice / step)`.
    pub intervals: u32,
    /// [`crate::epipolar_sampling::screen_epipole`], or `1e30` where there is none: the pixels within
    /// `EPIPOLE_DIRECT_RADIUS` of it walk themselves.
    pub screen_epipole: [f32; 2],
}
}

pub struct EpipolarSamplingConfig {
    pub width: u32,
    pub height: u32,
    /// Slices: the spokes of the frame.
    pub slices: u32,
    pub samples_per_slice: u32,
    pub step: u32,
    pub depth_threshold: f32,
    pub bend_threshold: f32,
    pub integrator: Integrator,
    pub shape: SegmentShape,
    pub overflow: Overflow,
    /// Count sources, direct pixels and their segments; compiled out when false.
    pub statistics: bool,
    /// The render targets' formats ([`super::FrameTargets`]).
    pub targets: super::FrameTargets,
}

impl EpipolarSamplingConfig {
    /// Sample slots: `slices × samples_per_slice`.
    pub fn slots(&self) -> u64 {
        self.slices as u64 * self.samples_per_slice as u64
    }

    /// Step intervals per slice.
    pub fn intervals(&self) -> u32 {
        self.samples_per_slice.div_ceil(self.step)
    }

    /// Bytes of the source masks (one `u32` per slice and step interval).
    pub fn mask_bytes(&self) -> u64 {
        self.slices as u64 * self.intervals() as u64 * 4
    }

    /// Bytes of the sample records, the source list and the masks together.
    pub fn bytes(&self) -> u64 {
        self.slots() * (16 + 4) + LIST_HEADER + self.mask_bytes()
    }
}

pub struct EpipolarSamplingInputs<'a> {
    pub frame: &'a wgpu::Buffer,
    pub t_hit: &'a wgpu::TextureView,
    pub front_map: &'a wgpu::TextureView,
    pub spokes: &'a wgpu::Buffer,
    pub segments: &'a wgpu::Buffer,
    pub counts: &'a wgpu::Buffer,
    pub offsets: &'a wgpu::Buffer,
    /// Receives the in-scattered radiance (Rgba32Float) of the pixels not marched.
    pub output: &'a wgpu::TextureView,
    /// Receives the pixels to be marched (the fallback march pass's list; cleared here).
    pub march_list: &'a wgpu::Buffer,
    /// The frame's compiled variant (the light's kind, a soft spot cone's falloff, a coloured medium).
    pub variant: super::VariantKey,
}

/// What the last frame's statistics counted.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct EpipolarCounts {
    pub sources: u64,
    pub source_segments: u64,
    pub direct_pixels: u64,
    pub direct_segments: u64,
}

pub struct EpipolarSamplingPass {
    pub config: EpipolarSamplingConfig,
    radial_layout: DeclaredLayout,
    sample_layout: DeclaredLayout,
    /// `find_sources`, which integrates nothing.
    find_sources: super::pass::ComputePipeline,
    /// `keys`, `walk_sources`, `walk_direct`, `interpolate` and `unwarp` in the frame variants
    /// ([`super::VariantPipelines`]): the entry points that evaluate or carry in-scatter.
    variant_pipelines: [super::VariantPipelines; 5],
    /// `[count, walk_direct's workgroups (3), pixel (x | y << 16), ...]`: the pixels without a valid sample.
    direct_list: wgpu::Buffer,
    /// `walk_direct`'s indirect arguments, copied from the direct list's header.
    direct_dispatch: wgpu::Buffer,
    params: wgpu::Buffer,
    /// The slice lines, written by [`EpipolarSamplingPass::set_frame`].
    pub lines: wgpu::Buffer,
    /// Per sample `[depth, in-scatter × glow_scale (-1e30 where unusable), end state (bits), unshadowed]`;
    /// the in-scatter is the first channel's.
    pub samples: wgpu::Buffer,
    /// Per sample, the second and third channels' in-scatter × glow_scale (written for a coloured medium).
    sample_gb: wgpu::Buffer,
    /// `[count, walk_sources' workgroups (3), sample index, ...]`.
    pub sources: wgpu::Buffer,
    /// Per slice and step interval, a bit per source.
    source_masks: wgpu::Buffer,
    /// `walk_sources`' indirect arguments, copied from the source list's header.
    dispatch: wgpu::Buffer,
    /// `[sources' segments, direct pixels, direct pixels' segments]`.
    stats: wgpu::Buffer,
    /// The walks' segment count of group 0 (`spoke_inscatter`'s `stats` binding; unused by these entry points).
    radial_stats: wgpu::Buffer,
    pub airlight: Arc<AirlightBuffer>,
}

impl EpipolarSamplingPass {
    /// The pass with its own airlight table.
    pub fn new(device: &wgpu::Device, cache: &super::PipelineCache, config: EpipolarSamplingConfig) -> Result<Self> {
        Self::with_airlight(device, cache, config, Arc::new(AirlightBuffer::new(device, OWNER)))
    }

    /// The pass reading a shared airlight table.
    pub fn with_airlight(
        device: &wgpu::Device,
        cache: &super::PipelineCache,
        config: EpipolarSamplingConfig,
        airlight: Arc<AirlightBuffer>,
    ) -> Result<Self> {
        let radial_layout = DeclaredLayout::with_targets(
            device,
            OWNER,
            wgpu::ShaderStages::COMPUTE,
            SegmentWalkBindings::BINDINGS,
            config.targets,
        );
        let sample_layout = DeclaredLayout::new(
            device,
            "epipolar_sampling::samples",
            wgpu::ShaderStages::COMPUTE,
            EpipolarSampleBindings::BINDINGS,
        );
        let source =
            super::wgsl::for_targets(super::wgsl::assemble(&[&super::wgsl::EPIPOLAR_SAMPLING], "")?, config.targets);
        let parts = [source.as_str()];
        let constants = [
            ("PAPER_INTEGRATOR", (config.integrator == Integrator::Paper) as u32 as f64),
            ("COUNT_STATS", 0.0),
            ("DROP_OVERFLOW", (config.overflow == Overflow::Drop) as u32 as f64),
            ("TWO_ANGLE", (config.shape == SegmentShape::TwoAngle) as u32 as f64),
            ("EPIPOLAR_STATS", config.statistics as u32 as f64),
        ];
        let samples = [Some(&radial_layout), Some(&sample_layout)];
        let variants =
            |entry: &str| super::VariantPipelines::compute(device, cache, OWNER, entry, &samples, &parts, &constants);
        let variant_pipelines = [
            variants("keys")?,
            variants("walk_sources")?,
            variants("walk_direct")?,
            variants("interpolate")?,
            variants("unwarp")?,
        ];
        let plain = [("SOFT_CONE", 0.0), ("COLOURED_MEDIUM", 0.0)];
        let find_sources = compute_pipeline_at(
            device,
            cache,
            OWNER,
            "find_sources",
            &samples,
            &parts,
            &[&constants[..], &plain[..]].concat(),
        )?;
        let slots = config.slots();
        let buffer = |name: &str, bytes: u64| super::storage_buffer(device, &format!("{OWNER}::{name}"), bytes.max(4));
        let params = super::uniform_buffer(device, "epipolar_sampling::params", EpipolarParams::size() as u64);
        let indirect = |label: &str| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: 12,
                // COPY_SRC: read back for the bench's count of invocations.
                usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::INDIRECT,
                mapped_at_creation: false,
            })
        };
        let dispatch = indirect("epipolar_sampling::dispatch");
        let direct_dispatch = indirect("epipolar_sampling::direct_dispatch");
        Ok(Self {
            lines: buffer("lines", config.slices as u64 * SliceLine::stride() as u64),
            samples: buffer("samples", slots * 16),
            sample_gb: buffer("sample_gb", slots * 8),
            sources: buffer("sources", LIST_HEADER + slots * 4),
            source_masks: buffer("source_masks", config.mask_bytes()),
            direct_list: buffer("direct_list", LIST_HEADER + 4 * config.width as u64 * config.height as u64),
            direct_dispatch,
            stats: buffer("stats", 12),
            radial_stats: buffer("radial_stats", 4),
            airlight,
            config,
            radial_layout,
            sample_layout,
            find_sources,
            variant_pipelines,
            params,
            dispatch,
        })
    }

    /// The uniform block of a frame whose slices meet at `screen_epipole`.
    pub fn params(&self, screen_epipole: Option<glam::Vec2>) -> EpipolarParams {
        let c = &self.config;
        EpipolarParams {
            samples_per_slice: c.samples_per_slice,
            step: c.step,
            depth_threshold: c.depth_threshold,
            bend_threshold: c.bend_threshold,
            slices: c.slices,
            slots: c.slots() as u32,
            intervals: c.intervals(),
            screen_epipole: screen_epipole.map_or([1e30; 2], |e| e.to_array()),
        }
    }

    /// Writes this frame's slice lines ([`crate::epipolar_sampling::slice_lines`]) and uniforms.
    pub fn set_frame(&self, queue: &wgpu::Queue, lines: &[SliceLine], screen_epipole: Option<glam::Vec2>) {
        debug_assert_eq!(lines.len(), self.config.slices as usize, "one line per slice");
        queue.write_buffer(&self.lines, 0, &SliceLine::slice_bytes(lines));
        queue.write_buffer(&self.params, 0, &self.params(screen_epipole).to_bytes());
    }

    pub fn encode(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        timer: Timer,
        inputs: &EpipolarSamplingInputs,
    ) {
        let radial = self.radial_layout.bind_group(
            device,
            &SegmentWalkBindings {
                frame: inputs.frame,
                t_hit_map: inputs.t_hit,
                spokes: inputs.spokes,
                segments: inputs.segments,
                counts: inputs.counts,
                offsets: inputs.offsets,
                airlight: &self.airlight.buffer,
                inscatter_out: inputs.output,
                stats: &self.radial_stats,
                march_list: inputs.march_list,
            },
        );
        let samples = self.sample_layout.bind_group(
            device,
            &EpipolarSampleBindings {
                epi: &self.params,
                lines: &self.lines,
                front_map: inputs.front_map,
                samples: &self.samples,
                sources: &self.sources,
                epi_stats: &self.stats,
                source_masks: &self.source_masks,
                direct_list: &self.direct_list,
                sample_gb: &self.sample_gb,
            },
        );
        encoder.clear_buffer(&self.stats, 0, None);
        encoder.clear_buffer(&self.sources, 0, Some(LIST_HEADER));
        encoder.clear_buffer(&self.source_masks, 0, None);
        encoder.clear_buffer(&self.direct_list, 0, Some(LIST_HEADER));
        encoder.clear_buffer(inputs.march_list, 0, Some(LIST_HEADER));
        let groups = super::groups(self.config.slots() as u32, 64);
        let per_sample = Workgroups::Direct([groups.min(65535), groups.div_ceil(65535), 1]);
        let both: &[(u32, &wgpu::BindGroup)] = &[(0, &radial), (1, &samples)];
        let [keys, walk_sources, walk_direct, interpolate, unwarp] =
            self.variant_pipelines.each_ref().map(|v| v.get(device, inputs.variant));
        // One timer scope per stage, so that the bench shows where the time goes.
        let pixels = Workgroups::Direct(super::pixel_workgroups(self.config.width, self.config.height));
        dispatch_steps(encoder, timer, "epipolar_keys", &[(&keys, both, per_sample)]);
        dispatch_steps(encoder, timer, "epipolar_sources", &[(&self.find_sources, both, per_sample)]);
        encoder.copy_buffer_to_buffer(&self.sources, LIST_GROUPS, &self.dispatch, 0, 12);
        let walk = Workgroups::Indirect { buffer: &self.dispatch, offset: 0 };
        dispatch_steps(encoder, timer, "epipolar_walk", &[(&walk_sources, both, walk)]);
        dispatch_steps(encoder, timer, "epipolar_interpolate", &[(&interpolate, both, per_sample)]);
        dispatch_steps(encoder, timer, "epipolar_unwarp", &[(&unwarp, both, pixels)]);
        encoder.copy_buffer_to_buffer(&self.direct_list, LIST_GROUPS, &self.direct_dispatch, 0, 12);
        let walk = Workgroups::Indirect { buffer: &self.direct_dispatch, offset: 0 };
        dispatch_steps(encoder, timer, "epipolar_direct", &[(&walk_direct, both, walk)]);
    }

    /// The last frame's statistics (blocking).
    pub fn read_counts(&self, device: &wgpu::Device, queue: &wgpu::Queue) -> Result<EpipolarCounts> {
        let stats = super::read_buffer(device, queue, &self.stats, 12)?;
        let stats: &[u32] = bytemuck::cast_slice(&stats);
        let sources = super::read_buffer(device, queue, &self.sources, 4)?;
        Ok(EpipolarCounts {
            sources: bytemuck::cast_slice::<u8, u32>(&sources)[0] as u64,
            source_segments: stats[0] as u64,
            direct_pixels: stats[1] as u64,
            direct_segments: stats[2] as u64,
        })
    }
}
