//! Radial shadow map pass (paper Section 3.3): one invocation per texel re-samples the front and back
//! shadow maps along the spokes into `(front, back)` versine β (twin of
//! [`crate::spokes::radial_map::radial_texel`]). It owns the radial map buffer.

use anyhow::Result;

use super::pass::{bind_group, dispatch, BindGroupDecl, DeclaredLayout, Workgroups};
use super::{groups, Timer};
use crate::scene::LightKind;

const OWNER: &str = "radial_map";
bind_group! {
    /// The pass's bindings.
    pub struct RadialMapBindings {
        frame: Uniform,
        front_map: Texture,
        back_map: Texture,
        spokes: Storage,
        radial_map: StorageReadWrite,
    }
}

pub struct RadialMapConfig {
    pub spokes: u32,
    pub steps: u32,
    /// The map is laid out texel-major (for the min-max trees, `tree_layout.wgsl`), not spoke-major (for
    /// the segments pass).
    pub texel_major: bool,
}

impl RadialMapConfig {
    /// Bytes of the radial map: `(front, back)` as two `f32` per texel.
    pub fn bytes(&self) -> u64 {
        self.spokes as u64 * self.steps as u64 * 8
    }
}

/// `values` (one per texel of `spokes × steps`, texel-major: texel `j` of spoke `i` at `j × spokes + i`)
/// rearranged spoke-major (at `i × steps + j`).
pub fn spoke_major<T: Copy>(values: &[T], spokes: u32, steps: u32) -> Vec<T> {
    let (spokes, steps) = (spokes as usize, steps as usize);
    debug_assert_eq!(values.len(), spokes * steps, "one value per texel");
    (0..spokes * steps).map(|n| values[(n % steps) * spokes + n / steps]).collect()
}

/// `values` (spoke-major) rearranged texel-major: the inverse of [`spoke_major`].
pub fn texel_major<T: Copy>(values: &[T], spokes: u32, steps: u32) -> Vec<T> {
    let (spokes, steps) = (spokes as usize, steps as usize);
    debug_assert_eq!(values.len(), spokes * steps, "one value per texel");
    (0..spokes * steps).map(|n| values[(n % spokes) * steps + n / spokes]).collect()
}

pub struct RadialMapInputs<'a> {
    pub frame: &'a wgpu::Buffer,
    pub front_map: &'a wgpu::TextureView,
    pub back_map: &'a wgpu::TextureView,
    pub spokes: &'a wgpu::Buffer,
    /// The light's kind: the pipeline compiled for it samples the maps.
    pub light: LightKind,
}

pub struct RadialMapPass {
    pub config: RadialMapConfig,
    layout: DeclaredLayout,
    pipelines: super::KindPipelines,
    /// `(front, back)` versine per texel: spoke-major (`spokes × steps`), or texel-major
    /// ([`RadialMapConfig::texel_major`]).
    pub radial_map: wgpu::Buffer,
}

impl RadialMapPass {
    pub fn new(device: &wgpu::Device, cache: &super::PipelineCache, config: RadialMapConfig) -> Result<Self> {
        let layout = DeclaredLayout::new(device, OWNER, wgpu::ShaderStages::COMPUTE, RadialMapBindings::BINDINGS);
        let source = super::wgsl::assemble(&[&super::wgsl::RADIAL_MAP], "")?;
        let parts = [source.as_str()];
        let constants = [("TEXEL_MAJOR", config.texel_major as u32 as f64)];
        let pipelines =
            super::KindPipelines::compute_per_kind(device, cache, OWNER, "main", &[Some(&layout)], &parts, &constants)?;
        let radial_map = super::storage_buffer(device, "radial_map::texels", config.bytes());
        Ok(Self { config, layout, pipelines, radial_map })
    }

    pub fn encode(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        timer: Timer,
        inputs: &RadialMapInputs,
    ) {
        let bind = self.layout.bind_group(
            device,
            &RadialMapBindings {
                frame: inputs.frame,
                front_map: inputs.front_map,
                back_map: inputs.back_map,
                spokes: inputs.spokes,
                radial_map: &self.radial_map,
            },
        );
        let (spokes, steps) = (self.config.spokes, self.config.steps);
        // x runs along the layout's fast axis, so neighbouring invocations write neighbouring texels.
        let workgroups = match self.config.texel_major {
            false => [groups(steps, 64), spokes, 1],
            true => [groups(spokes, 64), steps, 1],
        };
        let pipeline = self.pipelines.get(device, inputs.light);
        dispatch(encoder, timer, OWNER, &pipeline, &[&bind], Workgroups::Direct(workgroups));
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_layouts_are_each_others_inverse() {
        let (spokes, steps) = (3u32, 5u32);
        let spoke_major: Vec<u32> = (0..spokes * steps).collect();
        let texel_major = super::texel_major(&spoke_major, spokes, steps);
        // Texel 1 of spokes 0, 1, 2 side by side, after texel 0 of each.
        assert_eq!(texel_major[3..6], [1, 6, 11]);
        assert_eq!(super::spoke_major(&texel_major, spokes, steps), spoke_major);
    }
}
