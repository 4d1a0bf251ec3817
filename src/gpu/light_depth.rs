//! Light depth pass (paper Section 3.3): the front-face and back-face shadow maps, storing the distance
//! from the light in R32Float (cleared to "no occluder"), rasterised from the light's frustum. Front faces
//! face the light (counter-clockwise); open meshes are drawn into both maps, as on the CPU
//! ([`crate::shadow_map`]).

use bytemuck::{Pod, Zeroable};
use wgpu::util::DeviceExt;

use super::Timer;
use crate::scene::Scene;

/// One vertex of the scene's triangle soup (flat normals, per-mesh albedo).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct SceneVertex {
    pub position: [f32; 3],
    pub normal: [f32; 3],
    pub albedo: [f32; 3],
}

pub const SCENE_VERTEX_ATTRIBUTES: [wgpu::VertexAttribute; 3] =
    wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x3];

/// The scene's triangles on the GPU: closed meshes first, then open ones.
pub struct SceneBuffers {
    pub vertices: wgpu::Buffer,
    pub closed_vertices: u32,
    pub open_vertices: u32,
}

impl SceneBuffers {
    pub fn new(device: &wgpu::Device, scene: &Scene) -> Self {
        let mut closed = Vec::new();
        let mut open = Vec::new();
        for mesh in &scene.meshes {
            let out = if mesh.closed { &mut closed } else { &mut open };
            for t in &mesh.triangles {
                let n = (t[1] - t[0]).cross(t[2] - t[0]).normalize_or_zero().to_array();
                for v in t {
                    out.push(SceneVertex { position: v.to_array(), normal: n, albedo: mesh.albedo.to_array() });
                }
            }
        }
        let (closed_vertices, open_vertices) = (closed.len() as u32, open.len() as u32);
        closed.extend(open);
        if closed.is_empty() {
            closed.push(SceneVertex::zeroed()); // a buffer may not be empty; nothing is drawn from it
        }
        let vertices = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("scene::vertices"),
            contents: bytemuck::cast_slice(&closed),
            usage: wgpu::BufferUsages::VERTEX,
        });
        Self { vertices, closed_vertices, open_vertices }
    }

    /// The scene as shadow casters for [`LightDepthPass`].
    pub fn casters(&self) -> super::shafts::Casters<'_> {
        let end = self.closed_vertices + self.open_vertices;
        super::shafts::Casters {
            buffer: &self.vertices,
            stride: std::mem::size_of::<SceneVertex>() as u64,
            closed: 0..self.closed_vertices,
            open: self.closed_vertices..end,
        }
    }

    pub fn vertex_layout() -> wgpu::VertexBufferLayout<'static> {
        wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<SceneVertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &SCENE_VERTEX_ATTRIBUTES,
        }
    }
}

pub const DISTANCE_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Float;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// The two shadow maps.
pub struct LightDepthTargets {
    pub front: wgpu::Texture,
    pub back: wgpu::Texture,
    depth: wgpu::Texture,
}

impl LightDepthTargets {
    pub fn new(device: &wgpu::Device, resolution: u32) -> Self {
        let make = |label, format, usage| super::texture_2d(device, label, resolution, resolution, format, usage);
        let usage = wgpu::TextureUsages::RENDER_ATTACHMENT
            | wgpu::TextureUsages::TEXTURE_BINDING
            | wgpu::TextureUsages::COPY_SRC;
        Self {
            front: make("light_depth::front", DISTANCE_FORMAT, usage),
            back: make("light_depth::back", DISTANCE_FORMAT, usage),
            depth: make("light_depth::depth", DEPTH_FORMAT, wgpu::TextureUsages::RENDER_ATTACHMENT),
        }
    }
}

pub struct LightDepthPass {
    front: wgpu::RenderPipeline,
    back: wgpu::RenderPipeline,
    open: wgpu::RenderPipeline,
}

impl LightDepthPass {
    /// `stride`: bytes per vertex of the caster buffers this pass will draw (positions at offset 0).
    pub fn new(device: &wgpu::Device, frame_layout: &wgpu::BindGroupLayout, stride: u64) -> Self {
        let module = super::shader(device, "light_depth::shader", &[include_str!("light_depth.wgsl")]);
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("light_depth::layout"),
            bind_group_layouts: &[Some(frame_layout)],
            immediate_size: 0,
        });
        let pipeline = |label: &str, cull: Option<wgpu::Face>| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(&layout),
                vertex: wgpu::VertexState {
                    module: &module,
                    entry_point: Some("vs_main"),
                    compilation_options: Default::default(),
                    buffers: &[Some(wgpu::VertexBufferLayout {
                        array_stride: stride,
                        step_mode: wgpu::VertexStepMode::Vertex,
                        attributes: &SCENE_VERTEX_ATTRIBUTES[..1],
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
                    entry_point: Some("fs_main"),
                    compilation_options: Default::default(),
                    targets: &[Some(DISTANCE_FORMAT.into())],
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        Self {
            front: pipeline("light_depth::front_pipeline", Some(wgpu::Face::Back)),
            back: pipeline("light_depth::back_pipeline", Some(wgpu::Face::Front)),
            open: pipeline("light_depth::open_pipeline", None),
        }
    }

    pub fn encode(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        timer: Timer,
        frame: &wgpu::BindGroup,
        casters: &super::shafts::Casters,
        targets: &LightDepthTargets,
    ) {
        let query = timer.begin("light_depth", encoder);
        let depth_view = targets.depth.create_view(&Default::default());
        for (i, (texture, faces)) in
            [(&targets.front, &self.front), (&targets.back, &self.back)].into_iter().enumerate()
        {
            let view = texture.create_view(&Default::default());
            // Only the first pass carries the timestamp writes, so the scope spans both.
            let timestamps = if i == 0 { query.as_ref().and_then(|q| q.render_pass_timestamp_writes()) } else { None };
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some(if i == 0 { "light_depth::front_pass" } else { "light_depth::back_pass" }),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color { r: 3.0e38, g: 0.0, b: 0.0, a: 0.0 }),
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
            pass.set_bind_group(0, frame, &[]);
            pass.set_vertex_buffer(0, casters.buffer.slice(..));
            if !casters.closed.is_empty() {
                pass.set_pipeline(faces);
                pass.draw(casters.closed.clone(), 0..1);
            }
            if !casters.open.is_empty() {
                pass.set_pipeline(&self.open);
                pass.draw(casters.open.clone(), 0..1);
            }
        }
        timer.end(encoder, query);
    }
}
