//! The embeddable light-shaft renderer: [`LightShafts`] runs vrsm's light-depth and in-scatter passes
//! inside another wgpu application. It is created from the application's `wgpu::Device` and documented
//! settings ([`RenderSettings`]); each frame it is given the camera, light and medium, the application's
//! shadow casters (a vertex buffer of positions) and its scene depth, encodes its passes into the
//! application's command encoder, and writes the in-scattered radiance into a texture the application owns.
//!
//! ```ignore
//! let shafts = LightShafts::new(&device, &RenderSettings::default(), width, height, 12)?;
//! // every frame:
//! shafts.encode(&device, &queue, &mut encoder, &ShaftFrame {
//!     camera: &camera, light: &light, medium: &medium,
//!     casters: Casters { buffer: &vertices, stride: 12, closed: 0..n, open: 0..0 },
//!     depth: SceneDepth::Depth { view: &depth_view, world_from_camera_clip },
//!     output: &inscatter_view, // Rgba32Float, STORAGE_BINDING
//! }, Timer { profiler: None })?;
//! ```

use std::ops::Range;

use anyhow::{bail, Result};
use glam::Mat4;

use super::light_depth::{LightDepthPass, LightDepthTargets};
use super::uniforms::FrameUniforms;
use super::{radial_inscatter, radial_map, segments, traditional, ComputeKernel, Timer};
use crate::geometry::epipolar::EpipolarFrame;
use crate::geometry::{CameraFrame, LightFrame};
use crate::medium::Medium;
use crate::radial::angular_range::{angular_range, AngularRange};
use crate::render::{Method, RenderSettings};
use crate::scene::{Camera, Light, Scene};

/// Shadow casters: positions (`Float32x3` at offset 0 of each vertex) of non-indexed triangles, counter-
/// clockwise outside; `closed` vertices form closed solids, `open` vertices open surfaces (see the README).
pub struct Casters<'a> {
    pub buffer: &'a wgpu::Buffer,
    pub stride: u64,
    pub closed: Range<u32>,
    pub open: Range<u32>,
}

/// The application's scene depth.
pub enum SceneDepth<'a> {
    /// R32Float distance along each pixel's ray to the nearest surface (camera far where empty).
    Distance(&'a wgpu::TextureView),
    /// A depth buffer (`Depth32Float`, z in [0, 1], cleared to 1) made with `world_from_camera_clip`'s
    /// inverse.
    Depth { view: &'a wgpu::TextureView, world_from_camera_clip: Mat4 },
}

pub struct ShaftFrame<'a> {
    pub camera: &'a Camera,
    pub light: &'a Light,
    pub medium: &'a Medium,
    pub casters: Casters<'a>,
    pub depth: SceneDepth<'a>,
    /// Receives the in-scattered radiance: `Rgba32Float` with `STORAGE_BINDING`, the camera's size.
    pub output: &'a wgpu::TextureView,
}

/// What a frame did.
#[derive(Clone, Debug)]
pub struct FramePlan {
    pub method: Method,
    /// Why the frame used the traditional march although the radial method was asked for.
    pub fallback: Option<String>,
}

pub struct LightShafts {
    pub settings: RenderSettings,
    pub width: u32,
    pub height: u32,
    pub caster_stride: u64,
    pub frame_layout: wgpu::BindGroupLayout,
    pub frame_buffer: wgpu::Buffer,
    frame_bind: wgpu::BindGroup,
    light_pass: LightDepthPass,
    pub light_targets: LightDepthTargets,
    distance: wgpu::Texture,
    depth_kernel: ComputeKernel,
    clip_buffer: wgpu::Buffer,
    pub spokes_buffer: wgpu::Buffer,
    pub radial_buffer: wgpu::Buffer,
    pub segments_buffer: wgpu::Buffer,
    pub counts_buffer: wgpu::Buffer,
    pub stats_buffer: wgpu::Buffer,
    map_kernel: ComputeKernel,
    segments_kernel: ComputeKernel,
    walk_kernel: ComputeKernel,
    march_kernel: ComputeKernel,
}

fn storage(device: &wgpu::Device, label: &str, size: u64) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: size.max(16),
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

impl LightShafts {
    /// Creates the passes and their buffers for images of `width × height` and shadow casters with
    /// `caster_stride` bytes per vertex; checks the sizes against the device's limits first.
    pub fn new(
        device: &wgpu::Device,
        settings: &RenderSettings,
        width: u32,
        height: u32,
        caster_stride: u64,
    ) -> Result<Self> {
        settings.validate()?;
        crate::scene::validate_image_size(width, height)?;
        if settings.method == Method::Reference {
            bail!("the reference method runs on the CPU renderer only");
        }
        let radial_bytes = settings.spokes as u64 * settings.steps as u64 * 8;
        let segment_bytes = settings.spokes as u64 * settings.max_segments as u64 * 8;
        super::context::check_device_limits(
            device,
            width,
            height,
            settings.shadow_map,
            &[("the radial shadow map", radial_bytes), ("the segment buffer", segment_bytes)],
        )?;
        let frame_buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("shafts::frame_uniforms"),
            size: std::mem::size_of::<FrameUniforms>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let frame_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("shafts::frame_layout"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let frame_bind =
            super::bind_group(device, "shafts::frame_bind_group", &frame_layout, &[frame_buffer.as_entire_binding()]);
        let radial = settings.method == Method::Radial;
        let usage = wgpu::TextureUsages::STORAGE_BINDING | wgpu::TextureUsages::TEXTURE_BINDING;
        let distance =
            super::texture_2d(device, "shafts::distance", width, height, wgpu::TextureFormat::R32Float, usage);
        Ok(Self {
            settings: *settings,
            width,
            height,
            caster_stride,
            light_pass: LightDepthPass::new(device, &frame_layout, caster_stride),
            light_targets: LightDepthTargets::new(device, settings.shadow_map),
            frame_layout,
            frame_buffer,
            frame_bind,
            distance,
            depth_kernel: ComputeKernel::new(device, "depth_to_distance", &[include_str!("depth_to_distance.wgsl")]),
            clip_buffer: device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("depth_to_distance::world_from_camera_clip"),
                size: 64,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }),
            spokes_buffer: storage(device, "radial::spoke_table", settings.spokes as u64 * 16),
            radial_buffer: storage(device, "radial_map::texels", if radial { radial_bytes } else { 16 }),
            segments_buffer: storage(device, "segments::segments", if radial { segment_bytes } else { 16 }),
            counts_buffer: storage(device, "segments::counts", settings.spokes as u64 * 8),
            stats_buffer: storage(device, "radial_inscatter::stats", 8),
            map_kernel: radial_map::kernel(device),
            segments_kernel: segments::kernel(device),
            walk_kernel: radial_inscatter::kernel(device),
            march_kernel: traditional::kernel(device),
        })
    }

    /// The per-frame CPU work (Sections 3.1–3.2 and the uniforms), written through `queue`.
    pub fn prepare(&self, queue: &wgpu::Queue, scene: &Scene) -> FramePlan {
        let camera = CameraFrame::new(&scene.camera);
        let light = LightFrame::new(&scene.light);
        let epi = EpipolarFrame::new(camera.position, &light);
        let mut plan = FramePlan { method: self.settings.method, fallback: None };
        if plan.method == Method::Radial {
            if let Some(d) = epi.degeneracy(&light) {
                plan.fallback = Some(format!("{}: rendered with the traditional march", d.describe()));
                plan.method = Method::Traditional;
            }
        }
        let range = angular_range(&camera, &light, &epi).unwrap_or(AngularRange::FULL);
        let uniforms = FrameUniforms::build(scene, &camera, &light, &self.settings, Some((&epi, range)));
        queue.write_buffer(&self.frame_buffer, 0, bytemuck::bytes_of(&uniforms));
        let table = crate::radial::radial_map::spoke_table(&epi, &range, self.settings.spokes);
        queue.write_buffer(&self.spokes_buffer, 0, bytemuck::cast_slice(&table));
        queue.write_buffer(&self.stats_buffer, 0, &[0u8; 8]);
        plan
    }

    /// The bind group of the frame uniforms (group 0 of the render pipelines).
    pub fn frame_bind_group(&self) -> &wgpu::BindGroup {
        &self.frame_bind
    }

    /// Encodes the light depth pass (front and back shadow maps).
    pub fn encode_light_depth(&self, encoder: &mut wgpu::CommandEncoder, timer: Timer, casters: &Casters) {
        self.light_pass.encode(encoder, timer, &self.frame_bind, casters, &self.light_targets);
    }

    /// Encodes the in-scatter passes of `plan.method` reading `distance` (R32Float) into `output`.
    pub fn encode_inscatter(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        timer: Timer,
        plan: &FramePlan,
        distance: &wgpu::TextureView,
        output: &wgpu::TextureView,
    ) {
        let front = self.light_targets.front.create_view(&Default::default());
        let back = self.light_targets.back.create_view(&Default::default());
        let tex = wgpu::BindingResource::TextureView;
        let frame = self.frame_buffer.as_entire_binding();
        let (w, h, s) = (self.width, self.height, &self.settings);
        if plan.method == Method::Radial {
            let bind = self.map_kernel.bind(
                device,
                &[
                    frame.clone(),
                    tex(&front),
                    tex(&back),
                    self.spokes_buffer.as_entire_binding(),
                    self.radial_buffer.as_entire_binding(),
                ],
            );
            self.map_kernel.encode(encoder, timer, &bind, radial_map::workgroups(s.spokes, s.steps));
            let bind = self.segments_kernel.bind(
                device,
                &[
                    frame.clone(),
                    self.spokes_buffer.as_entire_binding(),
                    self.radial_buffer.as_entire_binding(),
                    self.segments_buffer.as_entire_binding(),
                    self.counts_buffer.as_entire_binding(),
                ],
            );
            self.segments_kernel.encode(encoder, timer, &bind, segments::workgroups(s.spokes));
            let bind = self.walk_kernel.bind(
                device,
                &[
                    frame,
                    tex(&front),
                    tex(distance),
                    self.spokes_buffer.as_entire_binding(),
                    self.segments_buffer.as_entire_binding(),
                    self.counts_buffer.as_entire_binding(),
                    tex(output),
                    self.stats_buffer.as_entire_binding(),
                ],
            );
            self.walk_kernel.encode(encoder, timer, &bind, radial_inscatter::workgroups(w, h));
        } else {
            let bind = self.march_kernel.bind(device, &[frame, tex(&front), tex(distance), tex(output)]);
            self.march_kernel.encode(encoder, timer, &bind, traditional::workgroups(w, h));
        }
    }

    /// Everything for one frame of an embedding application: uniforms, light depth, depth conversion and
    /// in-scatter, encoded into `encoder`.
    pub fn encode(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        frame: &ShaftFrame,
        timer: Timer,
    ) -> Result<FramePlan> {
        if frame.casters.stride != self.caster_stride {
            bail!(
                "caster stride {} differs from the {} this LightShafts was created for",
                frame.casters.stride,
                self.caster_stride
            );
        }
        if (frame.camera.width, frame.camera.height) != (self.width, self.height) {
            bail!(
                "camera size {}x{} differs from the {}x{} this LightShafts was created for",
                frame.camera.width,
                frame.camera.height,
                self.width,
                self.height
            );
        }
        let scene = Scene {
            camera: frame.camera.clone(),
            light: frame.light.clone(),
            medium: *frame.medium,
            meshes: Vec::new(),
        };
        let plan = self.prepare(queue, &scene);
        self.encode_light_depth(encoder, timer, &frame.casters);
        let converted;
        let distance = match &frame.depth {
            SceneDepth::Distance(view) => *view,
            SceneDepth::Depth { view, world_from_camera_clip } => {
                queue.write_buffer(&self.clip_buffer, 0, bytemuck::cast_slice(&world_from_camera_clip.to_cols_array()));
                converted = self.distance.create_view(&Default::default());
                let bind = self.depth_kernel.bind(
                    device,
                    &[
                        self.frame_buffer.as_entire_binding(),
                        wgpu::BindingResource::TextureView(view),
                        wgpu::BindingResource::TextureView(&converted),
                        self.clip_buffer.as_entire_binding(),
                    ],
                );
                self.depth_kernel.encode(encoder, timer, &bind, [self.width.div_ceil(8), self.height.div_ceil(8), 1]);
                &converted
            }
        };
        self.encode_inscatter(device, encoder, timer, &plan, distance, frame.output);
        Ok(plan)
    }
}
