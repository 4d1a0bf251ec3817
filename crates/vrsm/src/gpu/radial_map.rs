//! Radial shadow map pass (paper Section 3.3): one invocation per texel re-samples the front and back
//! shadow maps along the spokes into `(front, back)` versine β (twin of
//! [`crate::spokes::radial_map::radial_texel`]). It owns the radial map buffer.

use anyhow::Result;

use super::pass::{bind_group, dispatch, BindGroupDecl, DeclaredLayout, Workgroups};
use super::{groups, Timer};
use crate::scene::LightKind;

const OWNER: &str = "radial_map";
bind_group! {
    /// The pass's bindings.
    pub struct RadialMapBindings {
        frame: Uniform,
        front_map: Texture,
        back_map: Texture,
        spokes: Storage,
        radial_map: StorageReadWrite,
    }
}

pub struct RadialMapConfig {
    pub spokes: u32,
    pub steps: u32,
}

impl RadialMapConfig {
    /// Bytes of the radial map: `(front, back)` as two `f32` per texel.
    pub fn bytes(&self) -> u64 {
        self.spokes as u64 * self.steps as u64 * 8
    }
}

pub struct RadialMapInputs<'a> {
    pub frame: &'a wgpu::Buffer,
    pub front_map: &'a wgpu::TextureView,
    pub back_map: &'a wgpu::TextureView,
    pub spokes: &'a wgpu::Buffer,
    /// The light's kind: the pipeline compiled for it samples the maps.
    pub light: LightKind,
}

pub struct RadialMapPass {
    pub config: RadialMapConfig,
    layout: DeclaredLayout,
    pipelines: super::KindPipelines,
    /// `(front, back)` versine per texel, spoke-major (`spokes × steps`).
    pub radial_map: wgpu::Buffer,
}

impl RadialMapPass {
    pub fn new(device: &wgpu::Device, cache: &super::PipelineCache, config: RadialMapConfig) -> Result<Self> {
        let layout = DeclaredLayout::new(device, OWNER, wgpu::ShaderStages::COMPUTE, RadialMapBindings::BINDINGS);
        let source = super::wgsl::assemble(&[&super::wgsl::RADIAL_MAP], "")?;
        let parts = [source.as_str()];
        let pipelines =
            super::KindPipelines::compute_per_kind(device, cache, OWNER, "main", &[Some(&layout)], &parts, &[])?;
        let radial_map = super::storage_buffer(device, "radial_map::texels", config.bytes());
        Ok(Self { config, layout, pipelines, radial_map })
    }

    pub fn encode(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        timer: Timer,
        inputs: &RadialMapInputs,
    ) {
        let bind = self.layout.bind_group(
            device,
            &RadialMapBindings {
                frame: inputs.frame,
                front_map: inputs.front_map,
                back_map: inputs.back_map,
                spokes: inputs.spokes,
                radial_map: &self.radial_map,
            },
        );
        let workgroups = [groups(self.config.steps, 64), self.config.spokes, 1];
        let pipeline = self.pipelines.get(device, inputs.light);
        dispatch(encoder, timer, OWNER, &pipeline, &[&bind], Workgroups::Direct(workgroups));
    }
}
