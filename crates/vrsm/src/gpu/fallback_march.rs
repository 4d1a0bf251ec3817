//! Fallback march of the spoke methods: the rays the spoke in-scatter (or epipolar sampling) pass could not
//! walk (no usable spoke, or a capped spoke with `--overflow march`) are listed by that pass and marched
//! here against the shadow map (twin of the CPU's fallback to [`crate::traditional::march`]). The dispatch
//! is indirect, sized by the pass that fills the list (in the list's header: `list_workgroups` in
//! `shared.wgsl`), so a march never holds up a lane group of walks and no dispatch of its own sizes it. It
//! owns the list.

use anyhow::Result;

use super::pass::{bind_group, dispatch_steps, BindGroupDecl, DeclaredLayout, Workgroups};
use super::Timer;

const OWNER: &str = "fallback_march";
bind_group! {
    /// Group 0 of `main`: the march.
    pub struct FallbackMarchBindings {
        frame: Uniform,
        front_map: Texture,
        t_hit_map: Texture,
        march_list: Storage,
        inscatter_out: StorageTexture(wgpu::TextureFormat::Rgba32Float),
        front_sampler: Sampler,
    }
}

pub struct FallbackMarchConfig {
    pub width: u32,
    pub height: u32,
    /// The render targets' formats ([`super::FrameTargets`]).
    pub targets: super::FrameTargets,
}

impl FallbackMarchConfig {
    /// Bytes of the list: its header (length, workgroups), then one packed pixel per entry (every pixel
    /// at most once).
    pub fn list_bytes(&self) -> u64 {
        super::LIST_HEADER + 4 * self.width as u64 * self.height as u64
    }
}

pub struct FallbackMarchInputs<'a> {
    pub frame: &'a wgpu::Buffer,
    pub front_map: &'a wgpu::TextureView,
    pub t_hit: &'a wgpu::TextureView,
    /// Receives the marched rays' in-scatter (the same image the walk writes the others into).
    pub output: &'a wgpu::TextureView,
    /// Where the frame folds the composite ([`super::FrameTargets::Shown`]): what the pass writes instead.
    pub fold: Option<&'a super::composite::FoldTargets>,
    /// The frame's compiled variant (the light's kind, a soft spot cone's falloff, a coloured medium).
    pub variant: super::VariantKey,
}

pub struct FallbackMarchPass {
    march_layout: DeclaredLayout,
    /// The folded composite's group 1, where the targets fold it.
    fold: Option<super::composite::CompositeFold>,
    /// The frame variants ([`super::VariantPipelines`], compiled on first use).
    march_pipelines: super::VariantPipelines,
    /// `[length, workgroups (3), pixel (x | y << 16), ...]`: filled (workgroups included) by the spoke
    /// in-scatter (or epipolar sampling) pass, cleared by it too; the march's indirect argument.
    pub march_list: wgpu::Buffer,
    /// The shadow map's nearest sampler.
    front_sampler: wgpu::Sampler,
}

impl FallbackMarchPass {
    pub fn new(device: &wgpu::Device, cache: &super::PipelineCache, config: FallbackMarchConfig) -> Result<Self> {
        let march_layout = DeclaredLayout::with_targets(
            device,
            OWNER,
            wgpu::ShaderStages::COMPUTE,
            FallbackMarchBindings::BINDINGS,
            config.targets,
        );
        let fold = super::composite::CompositeFold::for_pass(device, OWNER, config.targets, 1);
        let source = super::wgsl::writer_source(&[&super::wgsl::FALLBACK_MARCH], config.targets, 1)?;
        let parts = [source.as_str()];
        // Equiangular, like the CPU's fallback: the march stands in for the exact walk.
        let equiangular = [("MARCH_EQUIANGULAR", 1.0)];
        let groups = [Some(&march_layout), fold.as_ref().map(|f| f.layout())];
        let march_pipelines =
            super::VariantPipelines::compute(device, cache, OWNER, "main", &groups, &parts, &equiangular)?;
        let march_list = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("fallback_march::list"),
            size: config.list_bytes(),
            usage: wgpu::BufferUsages::STORAGE
                | wgpu::BufferUsages::INDIRECT
                | wgpu::BufferUsages::COPY_SRC
                | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let front_sampler = super::nearest_sampler(device, "fallback_march::front_sampler");
        Ok(Self { march_layout, fold, march_pipelines, march_list, front_sampler })
    }

    pub fn encode(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        timer: Timer,
        inputs: &FallbackMarchInputs,
    ) {
        let march = self.march_layout.bind_group(
            device,
            &FallbackMarchBindings {
                frame: inputs.frame,
                front_map: inputs.front_map,
                t_hit_map: inputs.t_hit,
                march_list: &self.march_list,
                inscatter_out: inputs.output,
                front_sampler: &self.front_sampler,
            },
        );
        let pipeline = self.march_pipelines.get(device, inputs.variant);
        let workgroups = Workgroups::Indirect { buffer: &self.march_list, offset: super::LIST_GROUPS };
        let folded = self.fold.as_ref().map(|f| f.bind(device, inputs.fold));
        let mut groups = vec![(0, &march)];
        groups.extend(folded.as_ref().map(|(g, b)| (*g, b)));
        dispatch_steps(encoder, timer, OWNER, &[(&pipeline, &groups, workgroups)]);
    }

    /// The number of rays marched in the last frame (blocking).
    pub fn read_rays_marched(&self, device: &wgpu::Device, queue: &wgpu::Queue) -> Result<u32> {
        let bytes = super::read_buffer(device, queue, &self.march_list, 4)?;
        Ok(bytemuck::cast_slice::<u8, u32>(&bytes)[0])
    }
}
