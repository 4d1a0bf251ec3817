//! Epipolar sampling pass (method `epipolar`; twin of [`crate::epipolar_sampling`]): the radial walk at a
//! few samples along each slice's screen line, interpolated along the lines and then to the pixels with
//! bilateral weights (Engelhardt & Dachsbacher 2010 on the paper's radial segments). Six dispatches, one
//! timer scope per stage: `keys`; `find_sources`, which appends the walked samples to a list; `walk_sources`;
//! `interpolate`; `unwarp`, which puts the pixels without a usable sample onto a second list; and
//! `walk_direct` over that list. A list's filling dispatch writes its walk's indirect arguments into the
//! list's header, copied (12 bytes) to the walk's dispatch buffer, since the walk binds the list too.
//! Pixels that must be marched go on to the fallback march's list. It owns the slice lines, the sample
//! records, both lists, the source masks, its statistics and an airlight table. Groups 0 and 1 are the spoke
//! in-scatter pass's (the walk's bindings and the spoke data's, [`super::spoke_data`]), so that `inscatter()`
//! is the radial method's own function; group 2 is its own.
//!
//! Its groups bind 8 storage buffers to the compute stage, all that WebGPU grants by default: the
//! second channels' in-scatter lies in the sample records' buffer (after the records), and the two lists,
//! the source masks and the statistics share one buffer ([`EpipolarLists`]).

use super::layout::{shader_struct, ShaderStruct};
use std::sync::Arc;

use anyhow::Result;

use super::pass::{bind_group, compute_pipeline_at, dispatch_steps, BindGroupDecl, DeclaredLayout, Workgroups};
use super::spoke_data::SpokeDataPass;
use super::spoke_inscatter::{AirlightTexture, SpokeWalkInputs, SpokeWalkShader};
use super::{Timer, LIST_GROUPS, LIST_HEADER};
use crate::epipolar_sampling::SliceLine;
use crate::settings::Integrator;

const OWNER: &str = "epipolar_sampling";
bind_group! {
    /// Group 2: the samples (group 0 is the spoke walks' `SpokeWalkBindings`, group 1 the spoke data's).
    pub struct EpipolarSampleBindings {
        epi: Uniform,
        lines: Storage,
        front_map: Texture,
        samples: StorageReadWrite,
        lists: StorageReadWrite,
    }
}

/// Where the parts of the lists' buffer (`EpipolarLists` in epipolar_sampling.wgsl) lie, in bytes: the
/// source list's header (count, then its walk's workgroups), the direct list's, the statistics, then the
/// words: the source masks, the source list's items and the direct list's items.
pub struct EpipolarLists;

impl EpipolarLists {
    pub const SOURCES: u64 = 0;
    pub const DIRECT: u64 = LIST_HEADER;
    /// Sources' segments, direct pixels, direct pixels' segments (and a word of padding).
    pub const STATS: u64 = 2 * LIST_HEADER;
    pub const WORDS: u64 = 2 * LIST_HEADER + 16;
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
    /// The first word of the source list's items in the lists' words (after the masks).
    pub source_items: u32,
    /// The first word of the direct list's items.
    pub direct_items: u32,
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

    /// Words of the source masks.
    pub fn mask_words(&self) -> u32 {
        (self.mask_bytes() / 4) as u32
    }

    /// Bytes of the lists' buffer: headers, statistics, masks and both lists' items.
    pub fn list_bytes(&self) -> u64 {
        EpipolarLists::WORDS + self.mask_bytes() + 4 * (self.slots() + self.width as u64 * self.height as u64)
    }

    /// Bytes of the samples' buffer: a record per sample, then the other channels' in-scatter per sample.
    pub fn sample_bytes(&self) -> u64 {
        self.slots() * 32
    }
}

pub struct EpipolarSamplingInputs<'a> {
    /// What the samples' and the direct pixels' rays walk, and where the pixels go.
    pub walk: SpokeWalkInputs<'a>,
    pub front_map: &'a wgpu::TextureView,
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
    walk: SpokeWalkShader,
    sample_layout: DeclaredLayout,
    /// `find_sources`, which integrates nothing.
    find_sources: super::pass::ComputePipeline,
    /// `keys`, `walk_sources`, `walk_direct`, `interpolate` and `unwarp` in the frame variants
    /// ([`super::VariantPipelines`]): the entry points that evaluate or carry in-scatter.
    variant_pipelines: [super::VariantPipelines; 5],
    /// `walk_direct`'s indirect arguments, copied from the direct list's header.
    direct_dispatch: wgpu::Buffer,
    params: wgpu::Buffer,
    /// The slice lines, written by [`EpipolarSamplingPass::set_frame`].
    pub lines: wgpu::Buffer,
    /// Per sample `[depth, in-scatter × glow_scale (-1e30 where unusable), end state (bits), unshadowed]`;
    /// the in-scatter is the first channel's. After the `slots` records, one per sample whose `xy` is the
    /// second and third channels' in-scatter × glow_scale (written for a coloured medium).
    pub samples: wgpu::Buffer,
    /// The source list (sample indices), the direct list (the pixels without a valid sample, x | y << 16),
    /// the source masks (per slice and step interval, a bit per source) and the statistics
    /// ([`EpipolarLists`]).
    lists: wgpu::Buffer,
    /// `walk_sources`' indirect arguments, copied from the source list's header.
    dispatch: wgpu::Buffer,
    pub airlight: Arc<AirlightTexture>,
}

impl EpipolarSamplingPass {
    /// The pass walking `data`, with its own airlight table.
    pub fn new(
        device: &wgpu::Device,
        cache: &super::PipelineCache,
        config: EpipolarSamplingConfig,
        data: &dyn SpokeDataPass,
    ) -> Result<Self> {
        Self::with_airlight(device, cache, config, data, Arc::new(AirlightTexture::new(device, OWNER)))
    }

    /// The pass walking `data` (read through its group 1), reading a shared airlight table.
    pub fn with_airlight(
        device: &wgpu::Device,
        cache: &super::PipelineCache,
        config: EpipolarSamplingConfig,
        data: &dyn SpokeDataPass,
        airlight: Arc<AirlightTexture>,
    ) -> Result<Self> {
        let walk = SpokeWalkShader::new(
            device,
            OWNER,
            config.targets,
            config.integrator,
            &super::wgsl::EPIPOLAR_SAMPLING,
            data,
        )?;
        let sample_layout = DeclaredLayout::new(
            device,
            "epipolar_sampling::samples",
            wgpu::ShaderStages::COMPUTE,
            EpipolarSampleBindings::BINDINGS,
        );
        let parts = [walk.source.as_str()];
        let constants = [&walk.constants[..], &[("EPIPOLAR_STATS", config.statistics as u32 as f64)]].concat();
        let samples = walk.groups(data, &sample_layout);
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
            samples: buffer("samples", config.sample_bytes()),
            lists: buffer("lists", config.list_bytes()),
            direct_dispatch,
            airlight,
            config,
            walk,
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
            source_items: c.mask_words(),
            direct_items: c.mask_words() + c.slots() as u32,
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
        let walk = self.walk.bind(device, &self.airlight, &inputs.walk);
        let samples = self.sample_layout.bind_group(
            device,
            &EpipolarSampleBindings {
                epi: &self.params,
                lines: &self.lines,
                front_map: inputs.front_map,
                samples: &self.samples,
                lists: &self.lists,
            },
        );
        // The headers, the statistics and the masks lie together at the buffer's start: one clear.
        encoder.clear_buffer(&self.lists, 0, Some(EpipolarLists::WORDS + self.config.mask_bytes()));
        encoder.clear_buffer(inputs.walk.march_list, 0, Some(LIST_HEADER));
        let groups = super::groups(self.config.slots() as u32, 64);
        let per_sample = Workgroups::Direct([groups.min(65535), groups.div_ceil(65535), 1]);
        let bound = &walk.with(&samples)[..];
        let [keys, walk_sources, walk_direct, interpolate, unwarp] =
            self.variant_pipelines.each_ref().map(|v| v.get(device, inputs.walk.variant));
        // One timer scope per stage, so that the bench shows where the time goes.
        let pixels = Workgroups::Direct(super::pixel_workgroups(self.config.width, self.config.height));
        dispatch_steps(encoder, timer, "epipolar_keys", &[(&keys, bound, per_sample)]);
        dispatch_steps(encoder, timer, "epipolar_sources", &[(&self.find_sources, bound, per_sample)]);
        encoder.copy_buffer_to_buffer(&self.lists, EpipolarLists::SOURCES + LIST_GROUPS, &self.dispatch, 0, 12);
        let walk = Workgroups::Indirect { buffer: &self.dispatch, offset: 0 };
        dispatch_steps(encoder, timer, "epipolar_walk", &[(&walk_sources, bound, walk)]);
        dispatch_steps(encoder, timer, "epipolar_interpolate", &[(&interpolate, bound, per_sample)]);
        dispatch_steps(encoder, timer, "epipolar_unwarp", &[(&unwarp, bound, pixels)]);
        encoder.copy_buffer_to_buffer(&self.lists, EpipolarLists::DIRECT + LIST_GROUPS, &self.direct_dispatch, 0, 12);
        let walk = Workgroups::Indirect { buffer: &self.direct_dispatch, offset: 0 };
        dispatch_steps(encoder, timer, "epipolar_direct", &[(&walk_direct, bound, walk)]);
    }

    /// The last frame's statistics (blocking).
    pub fn read_counts(&self, device: &wgpu::Device, queue: &wgpu::Queue) -> Result<EpipolarCounts> {
        let head = super::read_buffer(device, queue, &self.lists, EpipolarLists::WORDS)?;
        let word = |at: u64| bytemuck::cast_slice::<u8, u32>(&head)[(at / 4) as usize] as u64;
        Ok(EpipolarCounts {
            sources: word(EpipolarLists::SOURCES),
            source_segments: word(EpipolarLists::STATS),
            direct_pixels: word(EpipolarLists::STATS + 4),
            direct_segments: word(EpipolarLists::STATS + 8),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// [`EpipolarLists`]' offsets are those naga gives the WGSL struct of the same name.
    #[test]
    fn the_lists_offsets_match_the_wgsl_struct() {
        use super::super::wgsl::{writer_source, EPIPOLAR_SAMPLING, SPOKE_SEGMENTS};
        let source = writer_source(&[&SPOKE_SEGMENTS, &EPIPOLAR_SAMPLING], super::super::FrameTargets::ReadBack, 3);
        let source = source.unwrap();
        let module = naga::front::wgsl::parse_str(&source).expect("epipolar_sampling.wgsl parses");
        let mut layouter = naga::proc::Layouter::default();
        layouter.update(module.to_ctx()).expect("the structs lay out");
        let (_, ty) =
            module.types.iter().find(|(_, t)| t.name.as_deref() == Some("EpipolarLists")).expect("the struct");
        let naga::TypeInner::Struct { members, .. } = &ty.inner else { panic!("EpipolarLists is a struct") };
        let offsets: Vec<(&str, u64)> =
            members.iter().map(|m| (m.name.as_deref().unwrap_or(""), m.offset as u64)).collect();
        assert_eq!(
            offsets,
            [
                ("sources", EpipolarLists::SOURCES),
                ("direct", EpipolarLists::DIRECT),
                ("stats", EpipolarLists::STATS),
                ("words", EpipolarLists::WORDS)
            ]
        );
    }
}
