//! Spoke in-scatter pass (paper Section 3.5, Algorithm 1; spoke_pixels.wgsl over spoke_inscatter.wgsl): per
//! pixel, the walk over its spoke's data ([`super::spoke_data`]: the segment walk of `radial`, or, for the
//! rival `minmax`, the descent of the spoke's min-max tree) with the far-clip and depth constraints, each
//! lit range the difference of two tabulated tails ([`crate::airlight`]; twin
//! of [`crate::spokes::SpokeFrame::inscatter`]; the walk itself, `walk.wgsl`, is the twin of
//! [`crate::spokes::walk::walk_segments`]). Rays that must be marched go to the list of the
//! [`super::fallback_march`] pass. The integrator and the overflow treatment are compiled in as
//! pipeline-overridable constants. It owns its statistics counter and reads the airlight table its
//! renderer shares between the lights.

use anyhow::Result;

use std::sync::Mutex;

use super::pass::{bind_group, dispatch_steps, BindGroupDecl, DeclaredLayout, Workgroups};
use super::Timer;
use std::sync::Arc;

use super::spoke_data::{SpokeDataPass, WALK_DATA_GROUP};
use crate::airlight::{AirlightTable, AIRLIGHT_COLUMNS, AIRLIGHT_ROWS};
use crate::settings::Integrator;

const OWNER: &str = "spoke_inscatter";
bind_group! {
    /// Group 0 of both passes that walk spokes (spoke_inscatter.wgsl): this per-pixel pass and epipolar
    /// sampling, which calls the same `inscatter()`. Group 1 is the spoke data's
    /// ([`super::spoke_data::SpokeDataPass::walk_layout`]).
    pub(crate) struct SpokeWalkBindings {
        frame: Uniform,
        t_hit_map: Texture,
        spokes: Storage,
        airlight: Texture,
        inscatter_out: StorageTexture(wgpu::TextureFormat::Rgba32Float),
        march_list: StorageReadWrite,
    }
}

/// The folded composite's group in the passes that walk spokes (after their own, group 2).
const FOLD_GROUP: u32 = WALK_DATA_GROUP + 2;

/// What both passes that walk spokes are made of besides their own group: group 0 ([`SpokeWalkBindings`]),
/// the shader of their entry points' piece with the spoke data's walk piece beside it, and the constants
/// of the integrator and the data's walk. It remembers which data it was made for.
pub(crate) struct SpokeWalkShader {
    pub layout: DeclaredLayout,
    /// The folded composite's group 3, where the targets fold it.
    pub fold: Option<super::composite::CompositeFold>,
    pub source: String,
    pub constants: Vec<(&'static str, f64)>,
    /// The owner of the data's walk layout (checked against each frame's data).
    data_owner: &'static str,
}

impl SpokeWalkShader {
    pub fn new(
        device: &wgpu::Device,
        owner: &'static str,
        targets: super::FrameTargets,
        integrator: Integrator,
        entry_points: &'static super::wgsl::Piece,
        data: &dyn SpokeDataPass,
    ) -> Result<Self> {
        let layout = DeclaredLayout::with_targets(
            device,
            owner,
            wgpu::ShaderStages::COMPUTE,
            SpokeWalkBindings::BINDINGS,
            targets,
        );
        let source = super::wgsl::writer_source(&[data.walk_piece(), entry_points], targets, FOLD_GROUP)?;
        let mut constants = vec![("PAPER_INTEGRATOR", (integrator == Integrator::Paper) as u32 as f64)];
        constants.extend(data.walk_constants());
        let fold = super::composite::CompositeFold::for_pass(device, owner, targets, FOLD_GROUP);
        Ok(Self { layout, fold, source, constants, data_owner: data.walk_layout().owner })
    }

    /// The pipelines' groups: this one, the data's, the including pass's own `own` (group 2), and the
    /// folded composite's where the targets fold it.
    pub fn groups<'a>(
        &'a self,
        data: &'a dyn SpokeDataPass,
        own: &'a DeclaredLayout,
    ) -> Vec<Option<&'a DeclaredLayout>> {
        // Groups 0, WALK_DATA_GROUP and the pass's own, in that order.
        const _: () = assert!(WALK_DATA_GROUP == 1);
        let mut groups = vec![Some(&self.layout), Some(data.walk_layout()), Some(own)];
        groups.extend(self.fold.as_ref().map(|f| Some(f.layout())));
        groups
    }

    /// Group 0 with `inputs` and the pass's `airlight` table, the data's group 1, and the folded
    /// composite's group where the targets fold it; panics, naming the pass, for data other than the
    /// shader was made for.
    pub fn bind(&self, device: &wgpu::Device, airlight: &AirlightTexture, inputs: &SpokeWalkInputs) -> WalkGroups {
        assert_eq!(
            inputs.data.walk_layout().owner,
            self.data_owner,
            "{}: the frame's spoke data is not the one the pass was made for",
            self.layout.owner
        );
        let group = SpokeWalkBindings {
            frame: inputs.frame,
            t_hit_map: inputs.t_hit,
            spokes: inputs.spokes,
            airlight: &airlight.view,
            inscatter_out: inputs.output,
            march_list: inputs.march_list,
        };
        WalkGroups {
            walk: self.layout.bind_group(device, &group),
            data: inputs.data.walk_bind_group(device, inputs.radial_map),
            fold: self.fold.as_ref().map(|f| f.bind(device, inputs.fold)),
        }
    }
}

/// The bind groups of a walking pass but its own (group 2).
pub(crate) struct WalkGroups {
    walk: wgpu::BindGroup,
    data: wgpu::BindGroup,
    fold: Option<(u32, wgpu::BindGroup)>,
}

impl WalkGroups {
    /// Every group of the pass's dispatches, with `own` as group 2.
    pub fn with<'a>(&'a self, own: &'a wgpu::BindGroup) -> Vec<(u32, &'a wgpu::BindGroup)> {
        let mut groups = vec![(0, &self.walk), (WALK_DATA_GROUP, &self.data), (WALK_DATA_GROUP + 1, own)];
        groups.extend(self.fold.as_ref().map(|(g, b)| (*g, b)));
        groups
    }
}

bind_group! {
    /// Group 2 of the per-pixel pass (spoke_pixels.wgsl).
    struct SpokePixelStatsBindings {
        stats: StorageReadWrite,
    }
}

pub struct SpokeInscatterConfig {
    pub width: u32,
    pub height: u32,
    pub integrator: Integrator,
    /// Count the shadow reads, segments or tree nodes ([`SpokeInscatterPass::read_shadow_reads`]); compiled out when false.
    pub statistics: bool,
    /// The render targets' formats ([`super::FrameTargets`]).
    pub targets: super::FrameTargets,
}

/// What both passes that walk spokes read each frame (this pass's inputs; epipolar sampling's with its
/// shadow map).
pub struct SpokeWalkInputs<'a> {
    pub frame: &'a wgpu::Buffer,
    pub t_hit: &'a wgpu::TextureView,
    pub spokes: &'a wgpu::Buffer,
    /// What the rays walk: the data the walking pass was made for.
    pub data: &'a dyn SpokeDataPass,
    /// The frame's explicit radial map, if it makes one (the data's walk may read it).
    pub radial_map: Option<&'a wgpu::Buffer>,
    /// Receives the in-scattered radiance (Rgba32Float) of the rays walked.
    pub output: &'a wgpu::TextureView,
    /// Receives the rays to be marched (the fallback march pass's list; cleared by the walking pass).
    pub march_list: &'a wgpu::Buffer,
    /// Where the frame folds the composite ([`super::FrameTargets::Shown`]): what the pass writes instead.
    pub fold: Option<&'a super::composite::FoldTargets>,
    /// The frame's compiled variant (the light's kind, a soft spot cone's falloff, a coloured medium).
    pub variant: super::VariantKey,
}

/// The per-pixel pass's inputs.
pub type SpokeInscatterInputs<'a> = SpokeWalkInputs<'a>;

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
    walk: SpokeWalkShader,
    stats_layout: DeclaredLayout,
    /// The frame variants ([`super::VariantPipelines`], compiled on first use).
    pipelines: super::VariantPipelines,
    /// `[segments read]`, cleared by every `encode`.
    pub stats: wgpu::Buffer,
    airlight: Arc<AirlightTexture>,
}

impl SpokeInscatterPass {
    /// The pass walking `data`, with its own airlight table.
    pub fn new(
        device: &wgpu::Device,
        cache: &super::PipelineCache,
        config: SpokeInscatterConfig,
        data: &dyn SpokeDataPass,
    ) -> Result<Self> {
        Self::with_airlight(device, cache, config, data, Arc::new(AirlightTexture::new(device, OWNER)))
    }

    /// The pass walking `data` (read through its group 1), reading a shared airlight table.
    pub fn with_airlight(
        device: &wgpu::Device,
        cache: &super::PipelineCache,
        config: SpokeInscatterConfig,
        data: &dyn SpokeDataPass,
        airlight: Arc<AirlightTexture>,
    ) -> Result<Self> {
        let walk =
            SpokeWalkShader::new(device, OWNER, config.targets, config.integrator, &super::wgsl::SPOKE_PIXELS, data)?;
        let stats_layout = DeclaredLayout::new(
            device,
            "spoke_inscatter::stats",
            wgpu::ShaderStages::COMPUTE,
            SpokePixelStatsBindings::BINDINGS,
        );
        let constants = [&walk.constants[..], &[("COUNT_STATS", config.statistics as u32 as f64)]].concat();
        let parts = [walk.source.as_str()];
        let groups = walk.groups(data, &stats_layout);
        let pipelines = super::VariantPipelines::compute(device, cache, OWNER, "main", &groups, &parts, &constants)?;
        let stats = super::storage_buffer(device, "spoke_inscatter::stats", 4);
        Ok(Self { config, walk, stats_layout, pipelines, stats, airlight })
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
        let walk = self.walk.bind(device, &self.airlight, inputs);
        let stats = self.stats_layout.bind_group(device, &SpokePixelStatsBindings { stats: &self.stats });
        encoder.clear_buffer(&self.stats, 0, None);
        encoder.clear_buffer(inputs.march_list, 0, Some(super::LIST_HEADER));
        let workgroups = super::pixel_workgroups(self.config.width, self.config.height);
        let pipeline = self.pipelines.get(device, inputs.variant);
        dispatch_steps(encoder, timer, OWNER, &[(&pipeline, &walk.with(&stats), Workgroups::Direct(workgroups))]);
    }

    /// The shadow reads (segments or tree nodes) of the walks of the last frame (blocking).
    pub fn read_shadow_reads(&self, device: &wgpu::Device, queue: &wgpu::Queue) -> Result<u32> {
        let bytes = super::read_buffer(device, queue, &self.stats, 4)?;
        Ok(bytemuck::cast_slice::<u8, u32>(&bytes)[0])
    }
}
