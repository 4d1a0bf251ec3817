//! Min-max tree pass of the rival method `minmax` (Chen et al. 2011): the 1D min-max trees over the
//! spokes of the explicit radial map (twin of [`crate::spokes::minmax::MinMaxTrees::build`]). One
//! invocation per block of 64 leaves builds the six levels inside its block, then one invocation per
//! spoke the levels above. It owns the tree buffer, and says how the walks descend the trees: their group
//! 1 ([`TreeWalkBindings`]) and the WGSL of the descent ([`SPOKE_TREE`], over [`TREE_WALK`]).

use anyhow::Result;

use super::pass::{bind_group, compute_pipeline_at, dispatch_steps, BindGroupDecl, DeclaredLayout, Workgroups};
use super::spoke_data::{SpokeBuildInputs, SpokeDataPass};
use super::wgsl::{file_piece, Piece, LIT_RANGES, TREE_LAYOUT};
use super::{groups, Timer};

file_piece!(
    /// The min-max tree descent.
    TREE_WALK = "tree_walk.wgsl", requires [LIT_RANGES, TREE_LAYOUT], needs ["radial_map", "tree", "boundary"]
);
file_piece!(
    /// The min-max method's shadow data for the spoke walks: its bindings (group 1) and `walk_spoke`.
    SPOKE_TREE = "spoke_tree.wgsl", requires [TREE_WALK], needs []
);
file_piece!(
    /// The pass `minmax_tree.wgsl`.
    MINMAX_TREE = "minmax_tree.wgsl", requires [TREE_LAYOUT], needs []
);
/// The method's WGSL pieces.
pub static PIECES: &[&Piece] = &[&TREE_WALK, &SPOKE_TREE, &MINMAX_TREE];

const OWNER: &str = "minmax_tree";
bind_group! {
    /// The pass's bindings.
    pub struct MinMaxTreeBindings {
        frame: Uniform,
        radial_map: Storage,
        tree: StorageReadWrite,
        params: Uniform,
    }
}
bind_group! {
    /// The trees as the walks read them: group 1 of the spoke walks (spoke_tree.wgsl).
    pub struct TreeWalkBindings {
        radial_map: Storage,
        tree: Storage,
        tree_params: Uniform,
    }
}
/// Leaves per block of the first step (`BLOCK` in minmax_tree.wgsl).
const BLOCK: u32 = 64;

pub struct MinMaxTreeConfig {
    pub spokes: u32,
    pub steps: u32,
}

impl MinMaxTreeConfig {
    /// Leaves per tree: `steps` rounded up to a power of two.
    pub fn leaves(&self) -> u32 {
        self.steps.next_power_of_two()
    }

    /// Bytes of the tree buffer: `leaves − 1` nodes of two `f32` per spoke.
    pub fn bytes(&self) -> u64 {
        self.spokes as u64 * (self.leaves() as u64 - 1) * 8
    }
}

pub struct MinMaxTreeInputs<'a> {
    pub frame: &'a wgpu::Buffer,
    pub radial_map: &'a wgpu::Buffer,
}

pub struct MinMaxTreePass {
    pub config: MinMaxTreeConfig,
    layout: DeclaredLayout,
    blocks_pipeline: super::pass::ComputePipeline,
    top_pipeline: super::pass::ComputePipeline,
    /// `(max front, min back)` per node; spoke `i`'s levels from `i · (leaves − 1)` on.
    pub tree: wgpu::Buffer,
    /// `[leaves, 0, 0, 0]`, bound by the descent too.
    pub params: wgpu::Buffer,
    /// The walks' group 1 ([`TreeWalkBindings`]).
    walk_layout: DeclaredLayout,
}

impl MinMaxTreePass {
    pub fn new(
        device: &wgpu::Device,
        cache: &super::PipelineCache,
        queue: &wgpu::Queue,
        config: MinMaxTreeConfig,
    ) -> Result<Self> {
        let layout = DeclaredLayout::new(device, OWNER, wgpu::ShaderStages::COMPUTE, MinMaxTreeBindings::BINDINGS);
        let source = super::wgsl::assemble(&[&MINMAX_TREE], "")?;
        let parts = [source.as_str()];
        let groups = [Some(&layout)];
        let blocks_pipeline = compute_pipeline_at(device, cache, OWNER, "blocks", &groups, &parts, &[])?;
        let top_pipeline = compute_pipeline_at(device, cache, OWNER, "top", &groups, &parts, &[])?;
        let tree = super::storage_buffer(device, "minmax_tree::tree", config.bytes());
        let params = super::uniform_buffer(device, "minmax_tree::params", 16);
        queue.write_buffer(&params, 0, bytemuck::cast_slice(&[config.leaves(), 0, 0, 0]));
        let walk_layout =
            DeclaredLayout::new(device, "minmax_tree::walk", wgpu::ShaderStages::COMPUTE, TreeWalkBindings::BINDINGS);
        Ok(Self { config, layout, blocks_pipeline, top_pipeline, tree, params, walk_layout })
    }

    pub fn encode(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        timer: Timer,
        inputs: &MinMaxTreeInputs,
    ) {
        let bind = self.layout.bind_group(
            device,
            &MinMaxTreeBindings {
                frame: inputs.frame,
                radial_map: inputs.radial_map,
                tree: &self.tree,
                params: &self.params,
            },
        );
        let group: &[(u32, &wgpu::BindGroup)] = &[(0, &bind)];
        let blocks = self.config.leaves().div_ceil(BLOCK);
        let spokes = self.config.spokes;
        dispatch_steps(
            encoder,
            timer,
            OWNER,
            &[
                (&self.blocks_pipeline, group, Workgroups::Direct([groups(spokes, 64), blocks, 1])),
                (&self.top_pipeline, group, Workgroups::Direct([groups(spokes, 64), 1, 1])),
            ],
        );
    }
}

impl SpokeDataPass for MinMaxTreePass {
    fn encode(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        timer: Timer,
        inputs: &SpokeBuildInputs,
    ) {
        let radial_map = inputs.radial_map.expect("the trees' plan makes the explicit radial map");
        MinMaxTreePass::encode(self, device, encoder, timer, &MinMaxTreeInputs { frame: inputs.frame, radial_map });
    }

    fn walk_piece(&self) -> &'static Piece {
        &SPOKE_TREE
    }

    fn walk_constants(&self) -> Vec<(&'static str, f64)> {
        Vec::new()
    }

    fn walk_layout(&self) -> &DeclaredLayout {
        &self.walk_layout
    }

    fn walk_bind_group(&self, device: &wgpu::Device, radial_map: Option<&wgpu::Buffer>) -> wgpu::BindGroup {
        let radial_map = radial_map.expect("the trees' plan makes the explicit radial map");
        let group = TreeWalkBindings { radial_map, tree: &self.tree, tree_params: &self.params };
        self.walk_layout.bind_group(device, &group)
    }
}
