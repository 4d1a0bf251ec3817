//! Camera pass: rasterises the scene from the camera into the distance to the nearest surface (`t_hit`,
//! R32Float, cleared to the camera's far distance) and the attenuated surface radiance `T(t_hit) L_surf`
//! (in the renderer's target format, [`super::FrameTargets`]), shadowed by the front-face shadow map (twin of the CPU renderer's surface term and
//! [`crate::shadow_map::ShadowMaps::surface_visibility`]).

use anyhow::Result;

use super::light_depth::DISTANCE_FORMAT;
use super::pass::{bind_group, checked, pipeline_layout, shader_module, BindGroupDecl, DeclaredLayout};
use super::scene_buffers::SceneBuffers;
use super::Timer;
use crate::scene::LightKind;

const OWNER: &str = "camera";
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

bind_group! {
    /// The pass's bindings.
    pub struct CameraBindings {
        frame: Uniform,
        front_map: Texture,
    }
}

pub struct CameraConfig {
    pub width: u32,
    pub height: u32,
    /// The surface target's format ([`super::FrameTargets`]).
    pub targets: super::FrameTargets,
}

pub struct CameraInputs<'a> {
    pub frame: &'a wgpu::Buffer,
    pub front_map: &'a wgpu::TextureView,
    pub scene: &'a SceneBuffers,
    /// Where rays that hit nothing end (the clear value of `t_hit`).
    pub camera_far: f32,
    /// The light's kind: the pipeline compiled for it shades the surfaces.
    pub light: LightKind,
}

pub struct CameraPass {
    layout: DeclaredLayout,
    pipelines: super::Variants<LightKind, wgpu::RenderPipeline>,
    /// Distance along each pixel's ray to the nearest surface.
    pub t_hit: super::ViewedTexture,
    /// `T(t_hit) L_surf` per pixel.
    pub surface: super::ViewedTexture,
    depth: super::ViewedTexture,
}

impl CameraPass {
    pub fn new(device: &wgpu::Device, config: &CameraConfig) -> Result<Self> {
        let layout = DeclaredLayout::new(device, OWNER, wgpu::ShaderStages::VERTEX_FRAGMENT, CameraBindings::BINDINGS);
        let declared = layout.clone();
        let targets = config.targets;
        let surface_format = targets.format();
        let build = move |device: &wgpu::Device, kind: LightKind| {
            let module = shader_module(
                device,
                OWNER,
                &[Some(&declared)],
                &[&super::wgsl::for_targets(super::wgsl::assemble(&[&super::wgsl::CAMERA], "")?, targets)],
            )?;
            checked(device, OWNER, &[&declared], || {
                let pipeline_layout = pipeline_layout(device, OWNER, &[Some(&declared)]);
                let constants = [super::light_kind_constant(kind)];
                let compilation_options =
                    || wgpu::PipelineCompilationOptions { constants: &constants, ..Default::default() };
                device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                    label: Some("camera::pipeline"),
                    layout: Some(&pipeline_layout),
                    vertex: wgpu::VertexState {
                        module: &module,
                        entry_point: Some("vs_main"),
                        compilation_options: compilation_options(),
                        buffers: &[Some(SceneBuffers::vertex_layout())],
                    },
                    primitive: wgpu::PrimitiveState { cull_mode: None, ..Default::default() },
                    depth_stencil: Some(super::depth_state(DEPTH_FORMAT)),
                    multisample: Default::default(),
                    fragment: Some(wgpu::FragmentState {
                        module: &module,
                        entry_point: Some("fs_main"),
                        compilation_options: compilation_options(),
                        targets: &[Some(DISTANCE_FORMAT.into()), Some(surface_format.into())],
                    }),
                    multiview_mask: None,
                    cache: None,
                })
            })
        };
        let pipelines = super::Variants::new(device, OWNER, LightKind::default(), build)?;
        let make = |label, format, usage| super::texture_2d(device, label, config.width, config.height, format, usage);
        let usage = wgpu::TextureUsages::RENDER_ATTACHMENT
            | wgpu::TextureUsages::TEXTURE_BINDING
            | wgpu::TextureUsages::COPY_SRC;
        Ok(Self {
            layout,
            pipelines,
            t_hit: make("camera::t_hit", DISTANCE_FORMAT, usage),
            surface: make("camera::surface", config.targets.format(), usage),
            depth: make("camera::depth", DEPTH_FORMAT, wgpu::TextureUsages::RENDER_ATTACHMENT),
        })
    }

    pub fn encode(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        timer: Timer,
        inputs: &CameraInputs,
    ) {
        let bind = self.layout.bind_group(device, &CameraBindings { frame: inputs.frame, front_map: inputs.front_map });
        let query = timer.begin(OWNER, encoder);
        let t_view = self.t_hit.view.clone();
        let s_view = self.surface.view.clone();
        let d_view = self.depth.view.clone();
        let clear = |c: wgpu::Color| wgpu::Operations { load: wgpu::LoadOp::Clear(c), store: wgpu::StoreOp::Store };
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("camera::pass"),
                color_attachments: &[
                    Some(wgpu::RenderPassColorAttachment {
                        view: &t_view,
                        depth_slice: None,
                        resolve_target: None,
                        ops: clear(wgpu::Color { r: inputs.camera_far as f64, g: 0.0, b: 0.0, a: 0.0 }),
                    }),
                    Some(wgpu::RenderPassColorAttachment {
                        view: &s_view,
                        depth_slice: None,
                        resolve_target: None,
                        ops: clear(wgpu::Color::TRANSPARENT),
                    }),
                ],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &d_view,
                    depth_ops: Some(wgpu::Operations { load: wgpu::LoadOp::Clear(1.0), store: wgpu::StoreOp::Discard }),
                    stencil_ops: None,
                }),
                timestamp_writes: query.as_ref().and_then(|q| q.render_pass_timestamp_writes()),
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_pipeline(&self.pipelines.get(device, inputs.light));
            pass.set_bind_group(0, &bind, &[]);
            pass.set_vertex_buffer(0, inputs.scene.vertices.slice(..));
            let total = inputs.scene.closed_vertices + inputs.scene.open_vertices;
            if total > 0 {
                pass.draw(0..total, 0..1);
            }
        }
        timer.end(encoder, query);
    }
}
