//! Traditional in-scatter pass (paper Section 4): per pixel, the frustum- and depth-clipped ray march
//! against the front-face shadow map (twin of [`crate::traditional::march`]). Bindings: frame, front map,
//! t_hit, in-scatter (out).

use super::{groups, ComputeKernel, MARCH_WGSL};

pub fn kernel(device: &wgpu::Device) -> ComputeKernel {
    ComputeKernel::new(device, "traditional", &[MARCH_WGSL, include_str!("traditional.wgsl")])
}

pub fn workgroups(width: u32, height: u32) -> [u32; 3] {
    [groups(width, 8), groups(height, 8), 1]
}
