//! Radial shadow map pass (paper Section 3.3): one invocation per texel re-samples the front and back
//! shadow maps along the spokes into `(front, back)` versine β (twin of
//! [`crate::spokes::radial_map::radial_texel`]). It owns the radial map buffer.

use anyhow::Result;

use super::pass::{compute_pipeline, decl, dispatch, Binding, BindingDecl, DeclaredLayout, Workgroups};
use super::{groups, Timer};

const OWNER: &str = "radial_map";
/// One radial texel from the shadow maps (included here and by the segments pass built from the maps).
pub const RADIAL_TEXEL_WGSL: &str = include_str!("radial_texel.wgsl");
const BINDINGS: &[BindingDecl] = &[
    decl("frame", Binding::Uniform),
    decl("front_map", Binding::Texture),
    decl("back_map", Binding::Texture),
    decl("spokes", Binding::Storage),
    decl("radial_map", Binding::StorageReadWrite),
];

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
}

pub struct RadialMapPass {
    pub config: RadialMapConfig,
    layout: DeclaredLayout,
    pipeline: wgpu::ComputePipeline,
    /// `(front, back)` versine per texel, spoke-major (`spokes × steps`).
    pub radial_map: wgpu::Buffer,
}

impl RadialMapPass {
    pub fn new(device: &wgpu::Device, config: RadialMapConfig) -> Result<Self> {
        let layout = DeclaredLayout::new(device, OWNER, wgpu::ShaderStages::COMPUTE, BINDINGS);
        let parts = [RADIAL_TEXEL_WGSL, include_str!("radial_map.wgsl")];
        let pipeline = compute_pipeline(device, OWNER, &[&layout], &parts, &[])?;
        let radial_map = super::storage_buffer(device, "radial_map::texels", config.bytes());
        Ok(Self { config, layout, pipeline, radial_map })
    }

    pub fn encode(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        timer: Timer,
        inputs: &RadialMapInputs,
    ) {
        let tex = wgpu::BindingResource::TextureView;
        let bind = self.layout.bind(
            device,
            &[
                inputs.frame.as_entire_binding(),
                tex(inputs.front_map),
                tex(inputs.back_map),
                inputs.spokes.as_entire_binding(),
                self.radial_map.as_entire_binding(),
            ],
        );
        let workgroups = [groups(self.config.steps, 64), self.config.spokes, 1];
        dispatch(encoder, timer, OWNER, &self.pipeline, &[&bind], Workgroups::Direct(workgroups));
    }
}
