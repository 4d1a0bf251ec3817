//! Radial shadow map pass (paper Section 3.3): one invocation per texel re-samples the front and back
//! shadow maps along the spokes into `(front, back)` versine β (twin of
//! [`crate::radial::radial_map::radial_texel`]). Bindings: frame, front map, back map, spoke table,
//! radial map (out).

use super::{groups, ComputeKernel};

pub fn kernel(device: &wgpu::Device) -> ComputeKernel {
    ComputeKernel::new(device, "radial_map", &[include_str!("radial_map.wgsl")])
}

pub fn workgroups(spokes: u32, steps: u32) -> [u32; 3] {
    [groups(steps, 64), spokes, 1]
}
