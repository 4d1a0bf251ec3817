//! Shadow segments pass (paper Section 3.4): one invocation per spoke, as in the paper, encodes the spoke
//! into at most `max_segments` segments and records how many it needed (twin of
//! [`crate::radial::segments::build_spoke_segments`]). Bindings: frame, spoke table, radial map, segments
//! (out), counts (out).

use super::{groups, ComputeKernel};

pub fn kernel(device: &wgpu::Device) -> ComputeKernel {
    ComputeKernel::new(device, "segments", &[include_str!("segments.wgsl")])
}

pub fn workgroups(spokes: u32) -> [u32; 3] {
    [groups(spokes, 64), 1, 1]
}
