//! Radial in-scatter pass (paper Section 3.5, Algorithm 1): per pixel, the segment walk with the far-clip
//! and depth constraints and the exact interval integral (twin of
//! [`crate::radial::RadialFrame::inscatter`]). Bindings: frame, front map, t_hit, spoke table, segments,
//! counts, in-scatter (out), statistics counters.

use super::{groups, ComputeKernel, MARCH_WGSL};

pub fn kernel(device: &wgpu::Device) -> ComputeKernel {
    ComputeKernel::new(device, "radial_inscatter", &[MARCH_WGSL, include_str!("radial_inscatter.wgsl")])
}

pub fn workgroups(width: u32, height: u32) -> [u32; 3] {
    [groups(width, 8), groups(height, 8), 1]
}
