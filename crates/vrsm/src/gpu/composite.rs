//! Composite pass: `L = T(t_hit) L_surf + L_in` in linear float (for EXR/PFM and the combined AOV) and the
//! display transform (exposure, ACES filmic, sRGB; twins of [`crate::image_io::aces_filmic`] and
//! [`crate::image_io::encode_srgb`]) into 8 bits. It owns both images and the exposure uniform.
//!
//! In frames that are only shown, with one light ([`super::FrameTargets::Shown`]), the pass does not run:
//! the passes that write a pixel's in-scatter write its displayed texel themselves ([`CompositeFold`],
//! `composite_fold.wgsl`), reading the surface and writing this pass's display with its exposure.

use anyhow::Result;

use super::pass::{bind_group, compute_pipeline, dispatch, BindGroupDecl, DeclaredLayout, Workgroups};
use super::Timer;

const OWNER: &str = "composite";
bind_group! {
    /// The composite pass's bindings.
    pub struct CompositeBindings {
        frame: Uniform,
        surface_map: Texture,
        inscatter_map: Texture,
        combined_out: StorageTexture(wgpu::TextureFormat::Rgba32Float),
        display_out: StorageTexture(wgpu::TextureFormat::Rgba8Unorm),
        exposure_scale: Uniform,
    }
}

bind_group! {
    /// The folded composite's group in a pass that writes in-scatter (composite_fold.wgsl).
    pub struct FoldBindings {
        fold_surface: Texture,
        fold_display: StorageTexture(wgpu::TextureFormat::Rgba8Unorm),
        fold_exposure: Uniform,
    }
}

/// What a frame's folded composite reads and writes: the surface light, the display image and the
/// exposure uniform (the camera's and the composite pass's own).
#[derive(Clone)]
pub struct FoldTargets {
    /// The attenuated surface light `T(t_hit) L_surf`, a float texture the size of the image (read with
    /// `textureLoad`).
    pub surface: wgpu::TextureView,
    /// Receives the displayed image: an Rgba8Unorm storage texture holding sRGB-encoded values.
    pub display: wgpu::TextureView,
    /// A 16-byte uniform `[2^exposure, 0, 0, 0]` of `f32`.
    pub exposure: wgpu::Buffer,
}

/// The composite folded into a pass that writes in-scatter: its group's layout, at the index the pass
/// gives it (its last). Made only where the targets fold the composite ([`CompositeFold::for_pass`]).
pub struct CompositeFold {
    layout: DeclaredLayout,
    group: u32,
}

impl CompositeFold {
    /// The fold of `owner`'s pass at group `group`, or `None` where `targets` do not fold the composite.
    pub fn for_pass(
        device: &wgpu::Device,
        owner: &'static str,
        targets: super::FrameTargets,
        group: u32,
    ) -> Option<Self> {
        targets.folds_composite().then(|| Self {
            layout: DeclaredLayout::new(device, owner, wgpu::ShaderStages::COMPUTE, FoldBindings::BINDINGS),
            group,
        })
    }

    /// The group's layout.
    pub fn layout(&self) -> &DeclaredLayout {
        &self.layout
    }

    /// The group's bind group with `targets` and its index.
    pub fn bind(&self, device: &wgpu::Device, targets: Option<&FoldTargets>) -> (u32, wgpu::BindGroup) {
        let t = targets
            .expect("a pass that folds the composite is given the frame's display (LightShafts::fold_composite_into)");
        let group = FoldBindings { fold_surface: &t.surface, fold_display: &t.display, fold_exposure: &t.exposure };
        (self.group, self.layout.bind_group(device, &group))
    }
}

pub struct CompositeConfig {
    pub width: u32,
    pub height: u32,
    /// The render targets' formats, and whether the combined image is written ([`super::FrameTargets`]).
    pub targets: super::FrameTargets,
}

pub struct CompositeInputs<'a> {
    pub frame: &'a wgpu::Buffer,
    pub surface: &'a wgpu::TextureView,
    pub inscatter: &'a wgpu::TextureView,
}

pub struct CompositePass {
    config: CompositeConfig,
    layout: DeclaredLayout,
    pipeline: super::pass::ComputePipeline,
    /// Linear `surface + inscatter` (Rgba32Float; one texel when the frames are only shown).
    pub combined: super::ViewedTexture,
    /// The tone-mapped image (Rgba8Unorm holding sRGB-encoded values).
    pub display: super::ViewedTexture,
    /// `[2^exposure, 0, 0, 0]`.
    pub exposure: wgpu::Buffer,
}

impl CompositePass {
    /// What the in-scatter passes need to fold this pass into theirs.
    pub fn fold_targets(&self, surface: &wgpu::TextureView) -> FoldTargets {
        FoldTargets { surface: surface.clone(), display: self.display.view.clone(), exposure: self.exposure.clone() }
    }

    pub fn new(device: &wgpu::Device, cache: &super::PipelineCache, config: CompositeConfig) -> Result<Self> {
        let targets = config.targets;
        let layout = DeclaredLayout::with_targets(
            device,
            OWNER,
            wgpu::ShaderStages::COMPUTE,
            CompositeBindings::BINDINGS,
            targets,
        );
        let source = super::wgsl::for_targets(super::wgsl::assemble(&[&super::wgsl::COMPOSITE], "")?, targets);
        let constants = [("WRITE_COMBINED", targets.writes_combined() as u32 as f64)];
        let pipeline = compute_pipeline(device, cache, OWNER, &[&layout], &[&source], &constants)?;
        let usage =
            wgpu::TextureUsages::STORAGE_BINDING | wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_SRC;
        let (w, h) = (config.width, config.height);
        // Without a combined image, a texel to bind in its place.
        let (cw, ch) = if targets.writes_combined() { (w, h) } else { (1, 1) };
        let combined = super::texture_2d(device, "composite::combined", cw, ch, targets.format(), usage);
        let display = super::texture_2d(device, "composite::display", w, h, wgpu::TextureFormat::Rgba8Unorm, usage);
        let exposure = super::uniform_buffer(device, "composite::exposure", 16);
        Ok(Self { config, layout, pipeline, combined, display, exposure })
    }

    /// Sets the display transform's exposure (stops) for the next frames.
    pub fn set_exposure(&self, queue: &wgpu::Queue, exposure: f32) {
        queue.write_buffer(&self.exposure, 0, bytemuck::cast_slice(&[exposure.exp2(), 0.0, 0.0, 0.0]));
    }

    pub fn encode(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        timer: Timer,
        inputs: &CompositeInputs,
    ) {
        let bind = self.layout.bind_group(
            device,
            &CompositeBindings {
                frame: inputs.frame,
                surface_map: inputs.surface,
                inscatter_map: inputs.inscatter,
                combined_out: &self.combined.view.clone(),
                display_out: &self.display.view.clone(),
                exposure_scale: &self.exposure,
            },
        );
        let workgroups = super::pixel_workgroups(self.config.width, self.config.height);
        dispatch(encoder, timer, OWNER, &self.pipeline, &[&bind], Workgroups::Direct(workgroups));
    }
}
