//! Depth-to-distance pass (embedding): turns an application's depth buffer into the distance along each
//! pixel's ray to the nearest surface, the `t_hit` the in-scatter passes read. It owns the distance image
//! and the uniform with the application's inverse camera projection.

use anyhow::Result;
use glam::Mat4;

use super::pass::{bind_group, compute_pipeline, dispatch, BindGroupDecl, DeclaredLayout, Workgroups};
use super::Timer;

const OWNER: &str = "depth_to_distance";
bind_group! {
    /// The pass's bindings.
    pub struct DepthToDistanceBindings {
        frame: Uniform,
        depth_map: DepthTexture,
        distance_out: StorageTexture(wgpu::TextureFormat::R32Float),
        world_from_camera_clip: Uniform,
    }
}

pub struct DepthToDistanceConfig {
    pub width: u32,
    pub height: u32,
}

pub struct DepthToDistanceInputs<'a> {
    pub frame: &'a wgpu::Buffer,
    /// `Depth32Float`, z in [0, 1], cleared to 1.
    pub depth: &'a wgpu::TextureView,
}

pub struct DepthToDistancePass {
    config: DepthToDistanceConfig,
    layout: DeclaredLayout,
    pipeline: super::pass::ComputePipeline,
    /// Distance to the nearest surface per pixel (R32Float).
    pub distance: super::ViewedTexture,
    world_from_camera_clip: wgpu::Buffer,
}

impl DepthToDistancePass {
    pub fn new(device: &wgpu::Device, cache: &super::PipelineCache, config: DepthToDistanceConfig) -> Result<Self> {
        let layout = DeclaredLayout::new(device, OWNER, wgpu::ShaderStages::COMPUTE, DepthToDistanceBindings::BINDINGS);
        let pipeline = compute_pipeline(
            device,
            cache,
            OWNER,
            &[&layout],
            &[&super::wgsl::assemble(&[&super::wgsl::DEPTH_TO_DISTANCE], "")?],
            &[],
        )?;
        let usage = wgpu::TextureUsages::STORAGE_BINDING | wgpu::TextureUsages::TEXTURE_BINDING;
        let distance = super::texture_2d(
            device,
            "depth_to_distance::distance",
            config.width,
            config.height,
            wgpu::TextureFormat::R32Float,
            usage,
        );
        let world_from_camera_clip = super::uniform_buffer(device, "depth_to_distance::world_from_camera_clip", 64);
        Ok(Self { config, layout, pipeline, distance, world_from_camera_clip })
    }

    /// Sets the inverse of the projection the application's depth buffer was made with.
    pub fn set_projection(&self, queue: &wgpu::Queue, world_from_camera_clip: Mat4) {
        queue.write_buffer(
            &self.world_from_camera_clip,
            0,
            bytemuck::cast_slice(&world_from_camera_clip.to_cols_array()),
        );
    }

    pub fn encode(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        timer: Timer,
        inputs: &DepthToDistanceInputs,
    ) {
        let bind = self.layout.bind_group(
            device,
            &DepthToDistanceBindings {
                frame: inputs.frame,
                depth_map: inputs.depth,
                distance_out: &self.distance.view.clone(),
                world_from_camera_clip: &self.world_from_camera_clip,
            },
        );
        let workgroups = super::pixel_workgroups(self.config.width, self.config.height);
        dispatch(encoder, timer, OWNER, &self.pipeline, &[&bind], Workgroups::Direct(workgroups));
    }
}
