//! Light depth pass (paper Section 3.3): the front-face and back-face shadow maps, storing the distance
//! from the light in R32Float (cleared to "no occluder"), rasterised from the light's frustum. Front faces
//! face the light (counter-clockwise); open meshes are drawn into both maps, as on the CPU
//! ([`crate::shadow_map`]). After the front faces, the closed solids' back faces are drawn over the front
//! map once more by the cap pipeline: where one is nearer than every front face, the texel's light ray
//! starts inside a solid that the near plane cuts, and the front map gets the near plane's light path.

use std::ops::Range;

use anyhow::Result;

use super::pass::{bind_group, checked, pipeline_layout, shader_module, BindGroupDecl, DeclaredLayout, PipelineKey};
use super::Timer;
use crate::scene::LightKind;

const OWNER: &str = "light_depth";
pub const DISTANCE_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Float;
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
/// What the maps hold where a light ray meets no occluder (WGSL `NO_OCCLUDER`; the CPU uses `+∞`).
pub const NO_OCCLUDER: f32 = 3.0e38;

bind_group! {
    /// The pass's bindings.
    pub struct LightDepthBindings {
        frame: Uniform,
    }
}

/// Shadow casters: positions (`Float32x3` at offset 0 of each vertex) of non-indexed triangles, counter-
/// clockwise outside; `closed` vertices form closed solids, `open` vertices open surfaces, which are drawn
/// into both maps and give no slack (docs/design.md, section 3, "Slack and segments").
pub struct Casters<'a> {
    pub buffer: &'a wgpu::Buffer,
    pub stride: u64,
    pub closed: Range<u32>,
    pub open: Range<u32>,
}

pub struct LightDepthConfig {
    /// Shadow-map resolution (square).
    pub resolution: u32,
    /// Bytes per vertex of the caster buffers this pass will draw (positions at offset 0).
    pub caster_stride: u64,
}

pub struct LightDepthInputs<'a> {
    pub frame: &'a wgpu::Buffer,
    pub casters: &'a Casters<'a>,
    /// The light's kind: the pipelines compiled for it draw the maps.
    pub light: LightKind,
}

/// The pass's pipelines for one light kind.
#[derive(Clone)]
struct LightDepthPipelines {
    front: wgpu::RenderPipeline,
    back: wgpu::RenderPipeline,
    open: wgpu::RenderPipeline,
    cap: wgpu::RenderPipeline,
}

/// The pass: its pipelines and the two shadow maps it writes.
pub struct LightDepthPass {
    pub caster_stride: u64,
    layout: DeclaredLayout,
    pipelines: super::Variants<LightKind, LightDepthPipelines>,
    /// Distance of the nearest front face (facing the light) per texel.
    pub front: super::ViewedTexture,
    /// Distance of the nearest back face per texel.
    pub back: super::ViewedTexture,
    depth: super::ViewedTexture,
}

impl LightDepthPass {
    pub fn new(device: &wgpu::Device, cache: &super::PipelineCache, config: &LightDepthConfig) -> Result<Self> {
        let layout =
            DeclaredLayout::new(device, OWNER, wgpu::ShaderStages::VERTEX_FRAGMENT, LightDepthBindings::BINDINGS);
        let stride = config.caster_stride;
        let declared = layout.clone();
        let cache = cache.clone();
        let build = move |device: &wgpu::Device, kind: LightKind| {
            let source = super::wgsl::assemble(&[&super::wgsl::LIGHT_DEPTH], "")?;
            let constants = [super::light_kind_constant(kind)];
            // The vertex stride is part of the pipelines' descriptor.
            let key = PipelineKey::new(OWNER, "vs_main", source.clone(), &constants, &[Some(&declared)], stride);
            cache.get_or_create(key, || {
                let module = shader_module(device, OWNER, &[Some(&declared)], &[&source])?;
                checked(device, OWNER, &[&declared], || {
                    let layout = &declared;
                    let compilation_options =
                        || wgpu::PipelineCompilationOptions { constants: &constants, ..Default::default() };
                    let pipeline_layout = pipeline_layout(device, OWNER, &[Some(layout)]);
                    let pipeline = |label: &str, cull: Option<wgpu::Face>, fragment: &str| {
                        device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                            label: Some(label),
                            layout: Some(&pipeline_layout),
                            vertex: wgpu::VertexState {
                                module: &module,
                                entry_point: Some("vs_main"),
                                compilation_options: compilation_options(),
                                buffers: &[Some(wgpu::VertexBufferLayout {
                                    array_stride: stride,
                                    step_mode: wgpu::VertexStepMode::Vertex,
                                    attributes: &super::scene_buffers::SCENE_VERTEX_ATTRIBUTES[..1],
                                })],
                            },
                            primitive: wgpu::PrimitiveState {
                                front_face: wgpu::FrontFace::Ccw,
                                cull_mode: cull,
                                ..Default::default()
                            },
                            depth_stencil: Some(super::depth_state(DEPTH_FORMAT)),
                            multisample: Default::default(),
                            fragment: Some(wgpu::FragmentState {
                                module: &module,
                                entry_point: Some(fragment),
                                compilation_options: compilation_options(),
                                targets: &[Some(DISTANCE_FORMAT.into())],
                            }),
                            multiview_mask: None,
                            cache: None,
                        })
                    };
                    LightDepthPipelines {
                        front: pipeline("light_depth::front_pipeline", Some(wgpu::Face::Back), "fs_main"),
                        back: pipeline("light_depth::back_pipeline", Some(wgpu::Face::Front), "fs_main"),
                        open: pipeline("light_depth::open_pipeline", None, "fs_main"),
                        cap: pipeline("light_depth::cap_pipeline", Some(wgpu::Face::Front), "fs_cap"),
                    }
                })
            })
        };
        let pipelines = super::Variants::new(device, OWNER, LightKind::default(), build)?;
        let resolution = config.resolution;
        let make = |label, format, usage| super::texture_2d(device, label, resolution, resolution, format, usage);
        let usage = wgpu::TextureUsages::RENDER_ATTACHMENT
            | wgpu::TextureUsages::TEXTURE_BINDING
            | wgpu::TextureUsages::COPY_SRC;
        Ok(Self {
            caster_stride: stride,
            layout,
            pipelines,
            front: make("light_depth::front", DISTANCE_FORMAT, usage),
            back: make("light_depth::back", DISTANCE_FORMAT, usage),
            depth: make("light_depth::depth", DEPTH_FORMAT, wgpu::TextureUsages::RENDER_ATTACHMENT),
        })
    }

    pub fn encode(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        timer: Timer,
        inputs: &LightDepthInputs,
    ) {
        let bind = self.layout.bind_group(device, &LightDepthBindings { frame: inputs.frame });
        let casters = inputs.casters;
        let query = timer.begin(OWNER, encoder);
        let depth_view = self.depth.view.clone();
        let pipelines = self.pipelines.get(device, inputs.light);
        for (i, (texture, faces)) in
            [(&self.front, &pipelines.front), (&self.back, &pipelines.back)].into_iter().enumerate()
        {
            let view = texture.view.clone();
            // The scope starts with the front pass and ends with the back pass.
            let timestamps = query.as_ref().and_then(|q| q.render_pass_timestamp_writes()).map(|w| {
                wgpu::RenderPassTimestampWrites {
                    query_set: w.query_set,
                    beginning_of_pass_write_index: if i == 0 { w.beginning_of_pass_write_index } else { None },
                    end_of_pass_write_index: if i == 1 { w.end_of_pass_write_index } else { None },
                }
            });
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some(if i == 0 { "light_depth::front_pass" } else { "light_depth::back_pass" }),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color { r: NO_OCCLUDER as f64, g: 0.0, b: 0.0, a: 0.0 }),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &depth_view,
                    depth_ops: Some(wgpu::Operations { load: wgpu::LoadOp::Clear(1.0), store: wgpu::StoreOp::Discard }),
                    stencil_ops: None,
                }),
                timestamp_writes: timestamps,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_bind_group(0, &bind, &[]);
            pass.set_vertex_buffer(0, casters.buffer.slice(..));
            if !casters.closed.is_empty() {
                pass.set_pipeline(faces);
                pass.draw(casters.closed.clone(), 0..1);
            }
            if !casters.open.is_empty() {
                pass.set_pipeline(&pipelines.open);
                pass.draw(casters.open.clone(), 0..1);
            }
            // The front map's caps, after every front face is in the depth buffer.
            if i == 0 && !casters.closed.is_empty() {
                pass.set_pipeline(&pipelines.cap);
                pass.draw(casters.closed.clone(), 0..1);
            }
        }
        timer.end(encoder, query);
    }
}
