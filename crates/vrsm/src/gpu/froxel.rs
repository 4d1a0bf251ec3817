//! The froxel pass (twin of [`crate::froxel`]): volumetric fog as engines ship it (Wronski 2014, Hillaire
//! 2015). Three dispatches in one timer scope: `inject` (one invocation per cell: the density at a
//! jittered depth, with 2×2 PCF), `integrate` (one per column, front to back) and `apply` (one per pixel,
//! trilinear at its surface's depth). The pass owns the grid's buffer, 16 bytes a cell, which `integrate`
//! rewrites in place, and its uniform block.

use anyhow::Result;

use super::layout::{shader_struct, ShaderStruct};
use super::pass::{bind_group, dispatch_steps, BindGroupDecl, DeclaredLayout, Workgroups};
use super::Timer;
use crate::froxel::FroxelGrid;

const OWNER: &str = "froxel";

shader_struct! {
/// The pass's uniform block (`grid` in froxel.wgsl): the grid's size and depth range
/// ([`crate::froxel::FroxelGrid`]).
pub struct FroxelParams {
    pub columns: u32,
    pub rows: u32,
    pub slices: u32,
    pub z_min: f32,
    pub z_max: f32,
}
}

impl FroxelParams {
    /// The uniform block of `grid`.
    pub fn build(grid: &FroxelGrid) -> Self {
        Self { columns: grid.columns, rows: grid.rows, slices: grid.slices, z_min: grid.z_min, z_max: grid.z_max }
    }
}

bind_group! {
    /// The pass's bindings (every dispatch's).
    pub struct FroxelBindings {
        frame: Uniform,
        grid: Uniform,
        front_map: Texture,
        t_hit_map: Texture,
        cells: StorageReadWrite,
        inscatter_out: StorageTexture(wgpu::TextureFormat::Rgba32Float),
    }
}

pub struct FroxelConfig {
    pub width: u32,
    pub height: u32,
    /// The grid's tiles across and down and its slices ([`crate::settings::RenderSettings::froxel_grid`]).
    pub size: [u32; 3],
    /// The render targets' formats ([`super::FrameTargets`]).
    pub targets: super::FrameTargets,
}

impl FroxelConfig {
    /// Bytes of the grid's buffer.
    pub fn bytes(&self) -> u64 {
        self.size.iter().map(|&n| n as u64).product::<u64>() * 16
    }
}

pub struct FroxelInputs<'a> {
    pub frame: &'a wgpu::Buffer,
    pub front_map: &'a wgpu::TextureView,
    pub t_hit: &'a wgpu::TextureView,
    /// Receives the in-scattered radiance.
    pub output: &'a wgpu::TextureView,
    /// Where the frame folds the composite ([`super::FrameTargets::Shown`]): what `apply` writes instead.
    pub fold: Option<&'a super::composite::FoldTargets>,
    /// The frame's compiled variant (the light's kind, a soft spot cone, a coloured medium).
    pub variant: super::VariantKey,
}

pub struct FroxelPass {
    config: FroxelConfig,
    layout: DeclaredLayout,
    /// The folded composite's group 1, where the targets fold it.
    fold: Option<super::composite::CompositeFold>,
    inject: super::VariantPipelines,
    integrate: super::VariantPipelines,
    apply: super::VariantPipelines,
    /// The grid's uniform block, written per frame by [`FroxelPass::set_grid`].
    pub params: wgpu::Buffer,
    /// Per cell: the density, then the in-scatter to its slice's far boundary.
    pub cells: wgpu::Buffer,
}

impl FroxelPass {
    pub fn new(device: &wgpu::Device, cache: &super::PipelineCache, config: FroxelConfig) -> Result<Self> {
        let layout = DeclaredLayout::with_targets(
            device,
            OWNER,
            wgpu::ShaderStages::COMPUTE,
            FroxelBindings::BINDINGS,
            config.targets,
        );
        let fold = super::composite::CompositeFold::for_pass(device, OWNER, config.targets, 1);
        let source = super::wgsl::writer_source(&[&super::wgsl::FROXEL], config.targets, 1)?;
        let parts = [source.as_str()];
        let groups = [Some(&layout), fold.as_ref().map(|f| f.layout())];
        let pipelines =
            |entry: &str| super::VariantPipelines::compute(device, cache, OWNER, entry, &groups, &parts, &[]);
        Ok(Self {
            inject: pipelines("inject")?,
            integrate: pipelines("integrate")?,
            apply: pipelines("apply")?,
            params: super::uniform_buffer(device, "froxel::params", FroxelParams::size() as u64),
            cells: super::storage_buffer(device, "froxel::cells", config.bytes()),
            layout,
            fold,
            config,
        })
    }

    /// Writes the frame's grid (its depth range follows the camera and the light).
    pub fn set_grid(&self, queue: &wgpu::Queue, grid: &FroxelGrid) {
        debug_assert_eq!([grid.columns, grid.rows, grid.slices], self.config.size, "the grid the pass was made for");
        queue.write_buffer(&self.params, 0, &FroxelParams::build(grid).to_bytes());
    }

    pub fn encode(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        timer: Timer,
        inputs: &FroxelInputs,
    ) {
        let bind = self.layout.bind_group(
            device,
            &FroxelBindings {
                frame: inputs.frame,
                grid: &self.params,
                front_map: inputs.front_map,
                t_hit_map: inputs.t_hit,
                cells: &self.cells,
                inscatter_out: inputs.output,
            },
        );
        let [columns, rows, slices] = self.config.size;
        let (inject, integrate, apply) = (
            self.inject.get(device, inputs.variant),
            self.integrate.get(device, inputs.variant),
            self.apply.get(device, inputs.variant),
        );
        let folded = self.fold.as_ref().map(|f| f.bind(device, inputs.fold));
        let mut groups = vec![(0, &bind)];
        groups.extend(folded.as_ref().map(|(g, b)| (*g, b)));
        let tiles = [columns.div_ceil(8), rows.div_ceil(8), 1];
        dispatch_steps(
            encoder,
            timer,
            OWNER,
            &[
                (&inject, &groups, Workgroups::Direct([tiles[0], tiles[1], slices])),
                (&integrate, &groups, Workgroups::Direct(tiles)),
                (&apply, &groups, Workgroups::Direct(super::pixel_workgroups(self.config.width, self.config.height))),
            ],
        );
    }
}
