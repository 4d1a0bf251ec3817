//! Composite pass: `L = T(t_hit) L_surf + L_in` in linear float (for EXR/PFM and the combined AOV) and the
//! display transform (exposure, ACES filmic, sRGB; twins of [`crate::image_io::aces_filmic`] and
//! [`crate::image_io::encode_srgb`]) into 8 bits. Bindings: frame, surface, in-scatter, combined (out),
//! display (out), exposure scale.

use super::{groups, ComputeKernel};

pub fn kernel(device: &wgpu::Device) -> ComputeKernel {
    ComputeKernel::new(device, "composite", &[include_str!("composite.wgsl")])
}

pub fn workgroups(width: u32, height: u32) -> [u32; 3] {
    [groups(width, 8), groups(height, 8), 1]
}
