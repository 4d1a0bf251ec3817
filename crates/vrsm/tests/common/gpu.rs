//! What the GPU test targets share (tests/gpu.rs and tests/twins.rs include this file): the adapter or a
//! skip, and the relative comparison of two values.

use vrsm::gpu::GpuContext;

/// The GPU, or `None` (with a message) where there is no adapter; under `CI` a missing adapter fails.
pub fn gpu() -> Option<GpuContext> {
    match GpuContext::new() {
        Ok(ctx) => Some(ctx),
        Err(e) if std::env::var_os("CI").is_some() => panic!("CI must provide a GPU adapter (lavapipe): {e:#}"),
        Err(e) => {
            eprintln!("skipping GPU test: {e:#}");
            None
        }
    }
}

/// Whether `a` and `b` agree within `rel` of the larger, or within 1e-7.
pub fn close(a: f32, b: f32, rel: f32) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs()).max(1e-30) || (a - b).abs() <= 1e-7
}
