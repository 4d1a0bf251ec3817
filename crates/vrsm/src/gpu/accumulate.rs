//! Accumulate pass (issue 13): the sum of a scene's lights. Every light has its own light-depth maps,
//! spokes and segments ([`super::LightShafts`]) and renders its surface light and in-scatter into the
//! frame's textures in turn; after each light this pass keeps (`start`), adds (`add`) or, after the last,
//! writes out (`finish`) the running sum, into [`AccumulatePass::surface`] and
//! [`AccumulatePass::inscatter`], which the composite then reads. A one-light frame does not run it.

use anyhow::Result;

use super::pass::{bind_group, compute_pipeline_at, dispatch, BindGroupDecl, DeclaredLayout, Workgroups};
use super::Timer;

const OWNER: &str = "accumulate";
bind_group! {
    /// The accumulate pass's bindings.
    pub struct AccumulateBindings {
        params: Uniform,
        surface_map: Texture,
        inscatter_map: Texture,
        sums: StorageReadWrite,
        surface_out: StorageTexture(wgpu::TextureFormat::Rgba32Float),
        inscatter_out: StorageTexture(wgpu::TextureFormat::Rgba32Float),
    }
}

pub struct AccumulateConfig {
    pub width: u32,
    pub height: u32,
    /// The render targets' formats ([`super::FrameTargets`]).
    pub targets: super::FrameTargets,
}

/// Where a light stands among the frame's lights.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LightTurn {
    First,
    Middle,
    Last,
}

impl LightTurn {
    /// Light `k` of `lights` (at least two).
    pub fn of(k: usize, lights: usize) -> Self {
        debug_assert!(lights >= 2, "one light needs no sum");
        match k {
            0 => LightTurn::First,
            k if k + 1 == lights => LightTurn::Last,
            _ => LightTurn::Middle,
        }
    }
}

pub struct AccumulateInputs<'a> {
    /// This light's `T(t_hit) L_surf` and in-scatter.
    pub surface: &'a wgpu::TextureView,
    pub inscatter: &'a wgpu::TextureView,
    pub turn: LightTurn,
}

pub struct AccumulatePass {
    config: AccumulateConfig,
    layout: DeclaredLayout,
    /// `start`, `add`, `finish`.
    pipelines: [super::pass::ComputePipeline; 3],
    params: wgpu::Buffer,
    sums: wgpu::Buffer,
    /// The lights' summed surface light and in-scatter (in the targets' format), written by the last
    /// light's turn.
    pub surface: super::ViewedTexture,
    pub inscatter: super::ViewedTexture,
}

impl AccumulatePass {
    pub fn new(
        device: &wgpu::Device,
        cache: &super::PipelineCache,
        queue: &wgpu::Queue,
        config: AccumulateConfig,
    ) -> Result<Self> {
        let layout = DeclaredLayout::with_targets(
            device,
            OWNER,
            wgpu::ShaderStages::COMPUTE,
            AccumulateBindings::BINDINGS,
            config.targets,
        );
        let source = super::wgsl::for_targets(super::wgsl::assemble(&[&super::wgsl::ACCUMULATE], "")?, config.targets);
        let parts = [source.as_str()];
        let pipeline = |entry: &str| compute_pipeline_at(device, cache, OWNER, entry, &[Some(&layout)], &parts, &[]);
        let pipelines = [pipeline("start")?, pipeline("add")?, pipeline("finish")?];
        let (w, h) = (config.width, config.height);
        let params = super::uniform_buffer(device, "accumulate::params", 16);
        queue.write_buffer(&params, 0, bytemuck::cast_slice(&[w, h, 0, 0]));
        let sums = super::storage_buffer(device, "accumulate::sums", w as u64 * h as u64 * 32);
        let usage =
            wgpu::TextureUsages::STORAGE_BINDING | wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_SRC;
        let texture = |name: &str| super::texture_2d(device, name, w, h, config.targets.format(), usage);
        let (surface, inscatter) = (texture("accumulate::surface"), texture("accumulate::inscatter"));
        Ok(Self { config, layout, pipelines, params, sums, surface, inscatter })
    }

    pub fn encode(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        timer: Timer,
        inputs: &AccumulateInputs,
    ) {
        let bind = self.layout.bind_group(
            device,
            &AccumulateBindings {
                params: &self.params,
                surface_map: inputs.surface,
                inscatter_map: inputs.inscatter,
                sums: &self.sums,
                surface_out: &self.surface.view.clone(),
                inscatter_out: &self.inscatter.view.clone(),
            },
        );
        let pipeline = &self.pipelines[inputs.turn as usize];
        let workgroups = super::pixel_workgroups(self.config.width, self.config.height);
        dispatch(encoder, timer, OWNER, pipeline, &[&bind], Workgroups::Direct(workgroups));
    }
}
