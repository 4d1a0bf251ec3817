//! Spoke in-scatter pass (paper Section 3.5, Algorithm 1; spoke_pixels.wgsl over spoke_inscatter.wgsl): per pixel, the segment walk of `radial` (or, for
//! the rival `minmax`, the descent of the spoke's min-max tree) with the far-clip and depth constraints, each lit range the difference of two tabulated tails ([`crate::airlight`]; twin
//! of [`crate::spokes::SpokeFrame::inscatter`]; the walk itself, `walk.wgsl`, is the twin of
//! [`crate::spokes::walk::walk_segments`]). Rays that must be marched go to the list of the
//! [`super::fallback_march`] pass. The integrator and the overflow treatment are compiled in as
//! pipeline-overridable constants. It owns its statistics counter and reads the airlight table its
//! renderer shares between the lights.

use anyhow::Result;

use std::sync::Mutex;

use super::pass::{bind_group, dispatch, BindGroupDecl, DeclaredLayout, Workgroups};
use super::Timer;
use std::sync::Arc;

use crate::airlight::{AirlightTable, AIRLIGHT_COLUMNS, AIRLIGHT_ROWS};
use crate::settings::{Integrator, Overflow, SegmentShape};

const OWNER: &str = "spoke_inscatter";
bind_group! {
    /// The bindings with the radial method's segments (spoke_segments.wgsl). The epipolar sampling pass,
    /// which calls the same `inscatter()`, binds the same group but the last (its statistics).
    pub(crate) struct SegmentWalkBindings {
        frame: Uniform,
        t_hit_map: Texture,
        spokes: Storage,
        segments: Storage,
        counts: Storage,
        offsets: Storage,
        airlight: Texture,
        inscatter_out: StorageTexture(wgpu::TextureFormat::Rgba32Float),
        march_list: StorageReadWrite,
        stats: StorageReadWrite,
    }
}

bind_group! {
    /// The bindings with the min-max method's trees (spoke_tree.wgsl).
    struct TreeWalkBindings {
        frame: Uniform,
        t_hit_map: Texture,
        spokes: Storage,
        radial_map: Storage,
        tree: Storage,
        tree_params: Uniform,
        airlight: Texture,
        inscatter_out: StorageTexture(wgpu::TextureFormat::Rgba32Float),
        march_list: StorageReadWrite,
        stats: StorageReadWrite,
    }
}

/// What each ray walks along its spoke.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SpokeWalker {
    /// The radial method: the spoke's segments of `shape`; `overflow` treats capped spokes.
    Segments { shape: SegmentShape, overflow: Overflow },
    /// The min-max method: the radial map's texels and the trees above them.
    Tree,
}

/// The buffers a [`SpokeWalker`] reads.
pub enum SpokeShadow<'a> {
    Segments { segments: &'a wgpu::Buffer, counts: &'a wgpu::Buffer, offsets: &'a wgpu::Buffer },
    Tree { radial_map: &'a wgpu::Buffer, tree: &'a wgpu::Buffer, params: &'a wgpu::Buffer },
}

pub struct SpokeInscatterConfig {
    pub width: u32,
    pub height: u32,
    pub integrator: Integrator,
    pub walker: SpokeWalker,
    /// Count the shadow reads, segments or tree nodes ([`SpokeInscatterPass::read_shadow_reads`]); compiled out when false.
    pub statistics: bool,
    /// The render targets' formats ([`super::FrameTargets`]).
    pub targets: super::FrameTargets,
}

pub struct SpokeInscatterInputs<'a> {
    pub frame: &'a wgpu::Buffer,
    pub t_hit: &'a wgpu::TextureView,
    pub spokes: &'a wgpu::Buffer,
    /// What the walker reads; must match the config's [`SpokeWalker`].
    pub shadow: SpokeShadow<'a>,
    /// Receives the in-scattered radiance (Rgba32Float) of the rays walked.
    pub output: &'a wgpu::TextureView,
    /// Receives the rays to be marched (the fallback march pass's list; cleared here).
    pub march_list: &'a wgpu::Buffer,
    /// The frame's compiled variant (the light's kind, a soft spot cone's falloff, a coloured medium).
    pub variant: super::VariantKey,
}

/// The [`AirlightTable`] of one phase asymmetry on the GPU, an R32Float texture of `AIRLIGHT_COLUMNS` ×
/// `AIRLIGHT_ROWS` read with `textureLoad` (airlight.wgsl), rewritten only when the asymmetry changes. A
/// renderer makes one and shares it (`Arc`) between its lights, which all see the same medium.
pub struct AirlightTexture {
    texture: wgpu::Texture,
    pub view: wgpu::TextureView,
    table_g: Mutex<Option<u32>>,
}

impl AirlightTexture {
    pub fn new(device: &wgpu::Device, owner: &str) -> Self {
        let texture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some(&format!("{owner}::airlight")),
            size: wgpu::Extent3d {
                width: AIRLIGHT_COLUMNS as u32,
                height: AIRLIGHT_ROWS as u32,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::R32Float,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        });
        let view = texture.create_view(&Default::default());
        Self { texture, view, table_g: Mutex::new(None) }
    }

    /// Writes the table of phase asymmetry `g` unless it is there already.
    pub fn set_phase(&self, queue: &wgpu::Queue, g: f32) {
        let mut current = self.table_g.lock().unwrap_or_else(|p| p.into_inner());
        if *current != Some(g.to_bits()) {
            queue.write_texture(
                self.texture.as_image_copy(),
                AirlightTable::shared(g).bytes(),
                wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(AIRLIGHT_COLUMNS as u32 * 4),
                    rows_per_image: None,
                },
                self.texture.size(),
            );
            *current = Some(g.to_bits());
        }
    }
}

pub struct SpokeInscatterPass {
    config: SpokeInscatterConfig,
    layout: DeclaredLayout,
    /// The frame variants ([`super::VariantPipelines`], compiled on first use).
    pipelines: super::VariantPipelines,
    /// `[segments read]`, cleared by every `encode`.
    pub stats: wgpu::Buffer,
    airlight: Arc<AirlightTexture>,
}

impl SpokeInscatterPass {
    /// The pass with its own airlight table.
    pub fn new(device: &wgpu::Device, cache: &super::PipelineCache, config: SpokeInscatterConfig) -> Result<Self> {
        Self::with_airlight(device, cache, config, Arc::new(AirlightTexture::new(device, OWNER)))
    }

    /// The pass reading a shared airlight table.
    pub fn with_airlight(
        device: &wgpu::Device,
        cache: &super::PipelineCache,
        config: SpokeInscatterConfig,
        airlight: Arc<AirlightTexture>,
    ) -> Result<Self> {
        let bindings = match config.walker {
            SpokeWalker::Segments { .. } => SegmentWalkBindings::BINDINGS,
            SpokeWalker::Tree => TreeWalkBindings::BINDINGS,
        };
        let layout = DeclaredLayout::with_targets(device, OWNER, wgpu::ShaderStages::COMPUTE, bindings, config.targets);
        let mut constants = vec![
            ("PAPER_INTEGRATOR", (config.integrator == Integrator::Paper) as u32 as f64),
            ("COUNT_STATS", config.statistics as u32 as f64),
        ];
        let shadow_data = match config.walker {
            SpokeWalker::Segments { shape, overflow } => {
                constants.push(("DROP_OVERFLOW", (overflow == Overflow::Drop) as u32 as f64));
                constants.push(("TWO_ANGLE", (shape == SegmentShape::TwoAngle) as u32 as f64));
                &super::wgsl::SPOKE_SEGMENTS
            }
            SpokeWalker::Tree => &super::wgsl::SPOKE_TREE,
        };
        let source = super::wgsl::for_targets(
            super::wgsl::assemble(&[shadow_data, &super::wgsl::SPOKE_PIXELS], "")?,
            config.targets,
        );
        let parts = [source.as_str()];
        let pipelines =
            super::VariantPipelines::compute(device, cache, OWNER, "main", &[Some(&layout)], &parts, &constants)?;
        let stats = super::storage_buffer(device, "spoke_inscatter::stats", 4);
        Ok(Self { config, layout, pipelines, stats, airlight })
    }

    /// The airlight table it reads.
    pub fn airlight(&self) -> &Arc<AirlightTexture> {
        &self.airlight
    }

    /// Writes the airlight table of phase asymmetry `g` unless it is there already.
    pub fn set_phase(&self, queue: &wgpu::Queue, g: f32) {
        self.airlight.set_phase(queue, g);
    }

    pub fn encode(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        timer: Timer,
        inputs: &SpokeInscatterInputs,
    ) {
        let (frame, t_hit_map, spokes, inscatter_out) = (inputs.frame, inputs.t_hit, inputs.spokes, inputs.output);
        let (airlight, stats, march_list) = (&self.airlight.view, &self.stats, inputs.march_list);
        let bind = match (&inputs.shadow, self.config.walker) {
            (&SpokeShadow::Segments { segments, counts, offsets }, SpokeWalker::Segments { .. }) => {
                let group = SegmentWalkBindings {
                    frame,
                    t_hit_map,
                    spokes,
                    segments,
                    counts,
                    offsets,
                    airlight,
                    inscatter_out,
                    stats,
                    march_list,
                };
                self.layout.bind_group(device, &group)
            }
            (&SpokeShadow::Tree { radial_map, tree, params }, SpokeWalker::Tree) => {
                let group = TreeWalkBindings {
                    frame,
                    t_hit_map,
                    spokes,
                    radial_map,
                    tree,
                    tree_params: params,
                    airlight,
                    inscatter_out,
                    stats,
                    march_list,
                };
                self.layout.bind_group(device, &group)
            }
            _ => panic!("spoke_inscatter: the inputs' shadow data does not match the pass's walker"),
        };
        encoder.clear_buffer(&self.stats, 0, None);
        encoder.clear_buffer(inputs.march_list, 0, Some(super::LIST_HEADER));
        let workgroups = super::pixel_workgroups(self.config.width, self.config.height);
        let pipeline = self.pipelines.get(device, inputs.variant);
        dispatch(encoder, timer, OWNER, &pipeline, &[&bind], Workgroups::Direct(workgroups));
    }

    /// The shadow reads (segments or tree nodes) of the walks of the last frame (blocking).
    pub fn read_shadow_reads(&self, device: &wgpu::Device, queue: &wgpu::Queue) -> Result<u32> {
        let bytes = super::read_buffer(device, queue, &self.stats, 4)?;
        Ok(bytemuck::cast_slice::<u8, u32>(&bytes)[0])
    }
}
