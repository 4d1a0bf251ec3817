//! Traditional in-scatter pass (paper Section 4): per pixel, the frustum- and depth-clipped ray march
//! against the front-face shadow map (twin of [`crate::traditional::march`]), for the traditional and the
//! jittered method. It owns its counter of marched rays.

use anyhow::Result;

use super::pass::{bind_group, dispatch_steps, BindGroupDecl, DeclaredLayout, Workgroups};
use super::Timer;
use crate::method::MarchStart;
use crate::traditional::Spacing;

const OWNER: &str = "traditional";
bind_group! {
    /// The pass's bindings.
    pub struct TraditionalBindings {
        frame: Uniform,
        front_map: Texture,
        t_hit_map: Texture,
        inscatter_out: StorageTexture(wgpu::TextureFormat::Rgba32Float),
        stats: StorageReadWrite,
        front_sampler: Sampler,
    }
}

pub struct TraditionalConfig {
    pub width: u32,
    pub height: u32,
    /// Count the rays marched ([`TraditionalPass::read_rays_marched`]); compiled out when false.
    pub statistics: bool,
    /// Where the samples go: uniform for the traditional method, equiangular where the pass is the
    /// spoke methods' whole-frame fallback (compiled in as `MARCH_EQUIANGULAR`).
    pub spacing: Spacing,
    /// Where the samples sit in their steps: the midpoint, or the jittered method's per-pixel fraction
    /// (compiled in as `MARCH_JITTERED`).
    pub start: MarchStart,
    /// The render targets' formats ([`super::FrameTargets`]).
    pub targets: super::FrameTargets,
}

pub struct TraditionalInputs<'a> {
    pub frame: &'a wgpu::Buffer,
    pub front_map: &'a wgpu::TextureView,
    pub t_hit: &'a wgpu::TextureView,
    /// Receives the in-scattered radiance (Rgba32Float).
    pub output: &'a wgpu::TextureView,
    /// Where the frame folds the composite ([`super::FrameTargets::Shown`]): what the pass writes instead.
    pub fold: Option<&'a super::composite::FoldTargets>,
    /// The frame's compiled variant (the light's kind, a soft spot cone's falloff, a coloured medium).
    pub variant: super::VariantKey,
}

pub struct TraditionalPass {
    config: TraditionalConfig,
    layout: DeclaredLayout,
    /// The folded composite's group 1, where the targets fold it.
    fold: Option<super::composite::CompositeFold>,
    /// The frame variants ([`super::VariantPipelines`], compiled on first use).
    pipelines: super::VariantPipelines,
    /// `[rays marched]`, cleared by every `encode`.
    pub stats: wgpu::Buffer,
    /// The shadow map's nearest sampler.
    front_sampler: wgpu::Sampler,
}

impl TraditionalPass {
    pub fn new(device: &wgpu::Device, cache: &super::PipelineCache, config: TraditionalConfig) -> Result<Self> {
        let layout = DeclaredLayout::with_targets(
            device,
            OWNER,
            wgpu::ShaderStages::COMPUTE,
            TraditionalBindings::BINDINGS,
            config.targets,
        );
        let fold = super::composite::CompositeFold::for_pass(device, OWNER, config.targets, 1);
        let source = super::wgsl::writer_source(&[&super::wgsl::TRADITIONAL], config.targets, 1)?;
        let parts = [source.as_str()];
        let constants = [
            ("COUNT_STATS", config.statistics as u32 as f64),
            ("MARCH_EQUIANGULAR", (config.spacing == Spacing::Equiangular) as u32 as f64),
            ("MARCH_JITTERED", (config.start == MarchStart::Jittered) as u32 as f64),
        ];
        let groups = [Some(&layout), fold.as_ref().map(|f| f.layout())];
        let pipelines = super::VariantPipelines::compute(device, cache, OWNER, "main", &groups, &parts, &constants)?;
        let stats = super::storage_buffer(device, "traditional::stats", 4);
        let front_sampler = super::nearest_sampler(device, "traditional::front_sampler");
        Ok(Self { config, layout, fold, pipelines, stats, front_sampler })
    }

    pub fn encode(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        timer: Timer,
        inputs: &TraditionalInputs,
    ) {
        let bind = self.layout.bind_group(
            device,
            &TraditionalBindings {
                frame: inputs.frame,
                front_map: inputs.front_map,
                t_hit_map: inputs.t_hit,
                inscatter_out: inputs.output,
                stats: &self.stats,
                front_sampler: &self.front_sampler,
            },
        );
        encoder.clear_buffer(&self.stats, 0, None);
        let workgroups = super::pixel_workgroups(self.config.width, self.config.height);
        let pipeline = self.pipelines.get(device, inputs.variant);
        let folded = self.fold.as_ref().map(|f| f.bind(device, inputs.fold));
        let mut groups = vec![(0, &bind)];
        groups.extend(folded.as_ref().map(|(g, b)| (*g, b)));
        dispatch_steps(encoder, timer, OWNER, &[(&pipeline, &groups, Workgroups::Direct(workgroups))]);
    }

    /// Rays marched in the last frame (blocking).
    pub fn read_rays_marched(&self, device: &wgpu::Device, queue: &wgpu::Queue) -> Result<u32> {
        let bytes = super::read_buffer(device, queue, &self.stats, 4)?;
        Ok(bytemuck::cast_slice::<u8, u32>(&bytes)[0])
    }
}
