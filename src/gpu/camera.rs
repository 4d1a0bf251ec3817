//! Camera pass: rasterises the scene from the camera into the distance to the nearest surface (`t_hit`,
//! R32Float, cleared to the camera's far distance) and the attenuated surface radiance `T(t_hit) L_surf`
//! (Rgba32Float), shadowed by the front-face shadow map.

use super::light_depth::{SceneBuffers, DISTANCE_FORMAT};
use super::Timer;

pub const SURFACE_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Float;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

pub struct CameraTargets {
    pub t_hit: wgpu::Texture,
    pub surface: wgpu::Texture,
    depth: wgpu::Texture,
}

impl CameraTargets {
    pub fn new(device: &wgpu::Device, width: u32, height: u32) -> Self {
        let make = |label, format, usage| super::texture_2d(device, label, width, height, format, usage);
        let usage = wgpu::TextureUsages::RENDER_ATTACHMENT
            | wgpu::TextureUsages::TEXTURE_BINDING
            | wgpu::TextureUsages::COPY_SRC;
        Self {
            t_hit: make("camera::t_hit", DISTANCE_FORMAT, usage),
            surface: make("camera::surface", SURFACE_FORMAT, usage),
            depth: make("camera::depth", DEPTH_FORMAT, wgpu::TextureUsages::RENDER_ATTACHMENT),
        }
    }
}

pub struct CameraPass {
    pipeline: wgpu::RenderPipeline,
    pub maps_layout: wgpu::BindGroupLayout,
}

impl CameraPass {
    pub fn new(device: &wgpu::Device, frame_layout: &wgpu::BindGroupLayout) -> Self {
        let module = super::shader(device, "camera::shader", &[include_str!("camera.wgsl")]);
        let maps_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("camera::maps_layout"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Texture {
                    sample_type: wgpu::TextureSampleType::Float { filterable: false },
                    view_dimension: wgpu::TextureViewDimension::D2,
                    multisampled: false,
                },
                count: None,
            }],
        });
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("camera::layout"),
            bind_group_layouts: &[Some(frame_layout), Some(&maps_layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("camera::pipeline"),
            layout: Some(&layout),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[Some(SceneBuffers::vertex_layout())],
            },
            primitive: wgpu::PrimitiveState { cull_mode: None, ..Default::default() },
            depth_stencil: Some(super::depth_state(DEPTH_FORMAT)),
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some("fs_main"),
                compilation_options: Default::default(),
                targets: &[Some(DISTANCE_FORMAT.into()), Some(SURFACE_FORMAT.into())],
            }),
            multiview_mask: None,
            cache: None,
        });
        Self { pipeline, maps_layout }
    }

    #[allow(clippy::too_many_arguments)]
    pub fn encode(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        timer: Timer,
        frame: &wgpu::BindGroup,
        maps: &wgpu::BindGroup,
        scene: &SceneBuffers,
        targets: &CameraTargets,
        camera_far: f32,
    ) {
        let query = timer.begin("camera", encoder);
        let t_view = targets.t_hit.create_view(&Default::default());
        let s_view = targets.surface.create_view(&Default::default());
        let d_view = targets.depth.create_view(&Default::default());
        let clear = |c: wgpu::Color| wgpu::Operations { load: wgpu::LoadOp::Clear(c), store: wgpu::StoreOp::Store };
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("camera::pass"),
                color_attachments: &[
                    Some(wgpu::RenderPassColorAttachment {
                        view: &t_view,
                        depth_slice: None,
                        resolve_target: None,
                        ops: clear(wgpu::Color { r: camera_far as f64, g: 0.0, b: 0.0, a: 0.0 }),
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
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, frame, &[]);
            pass.set_bind_group(1, maps, &[]);
            pass.set_vertex_buffer(0, scene.vertices.slice(..));
            let total = scene.closed_vertices + scene.open_vertices;
            if total > 0 {
                pass.draw(0..total, 0..1);
            }
        }
        timer.end(encoder, query);
    }
}
