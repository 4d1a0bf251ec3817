//! The bytes each pass of a GPU frame writes to its render targets and buffers, worked out from the
//! frame's settings and counts (the statistics of a read-back frame: segments stored, rays marched,
//! epipolar sources and directly walked pixels). With the dispatches and invocations the bench counts
//! ([`super::PassWork`]), it gives the shape of a frame's work without a GPU to time it on; docs/design.md,
//! "Render targets and traffic", has the same figures per pixel. Each term is what a pass stores, as its
//! WGSL does: a pixel pass one texel per pixel it writes, a list one `u32` per entry plus its 16-byte header,
//! the segments pass its stored segments and the per-spoke counts and offsets. Reads are not counted.

use std::collections::BTreeMap;

use super::light_depth::{DEPTH_FORMAT, DISTANCE_FORMAT};
use super::radial_map::RadialMapConfig;
use super::{FrameTargets, LIST_HEADER};
use crate::method::{Plan, WalkAt};
use crate::scene::Scene;
use crate::settings::{RenderSettings, SegmentSource};
use crate::stats::RenderStats;

/// What a frame did that decides what it wrote, summed over its lights.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FrameCounts {
    /// Bytes of the segments stored.
    pub segment_bytes: u64,
    /// Rays marched instead of walked (the fallback march's list).
    pub marched: u64,
    pub epipolar_sources: u64,
    pub direct_pixels: u64,
    /// The frame fell back to the traditional march.
    pub fell_back: bool,
}

impl FrameCounts {
    pub fn of(stats: &RenderStats) -> Self {
        let segments = stats.segments.as_ref();
        Self {
            segment_bytes: segments.map_or(0, |s| s.bytes),
            marched: segments.map_or(0, |s| s.fallback_pixels),
            epipolar_sources: stats.counts.epipolar_sources,
            direct_pixels: stats.counts.direct_pixels,
            fell_back: stats.fallback.is_some(),
        }
    }
}

/// Bytes a texel of `format` takes.
fn texel_bytes(format: wgpu::TextureFormat) -> u64 {
    format.block_copy_size(None).expect("the targets are colour or depth formats with a size") as u64
}

/// Bytes written per pass (by the passes' timer-scope names) in a frame of `scene` with `settings`, render
/// targets of `targets`, and `counts`.
pub fn bytes_written(
    scene: &Scene,
    settings: &RenderSettings,
    targets: FrameTargets,
    counts: &FrameCounts,
) -> BTreeMap<&'static str, u64> {
    let pixels = scene.camera.width as u64 * scene.camera.height as u64;
    let lights = scene.lights.len().max(1) as u64;
    // The surface light's texel, and what a pass writes for a pixel's in-scatter: its target's texel, or
    // where the composite is folded the displayed texel (Rgba8Unorm).
    let surface_texel = texel_bytes(targets.format());
    let texel = if targets.folds_composite() { 4 } else { surface_texel };
    let distance = texel_bytes(DISTANCE_FORMAT);
    let depth = texel_bytes(DEPTH_FORMAT);
    let map = settings.shadow_map as u64 * settings.shadow_map as u64;
    let mut bytes = BTreeMap::new();
    // Per light: the front and the back map, each with its depth buffer.
    bytes.insert("light_depth", lights * 2 * map * (distance + depth));
    // Per light (it shades with that light's map): t_hit, the surface light, the depth buffer.
    bytes.insert("camera", lights * pixels * (distance + surface_texel + depth));
    let combined = if targets.writes_combined() { surface_texel } else { 0 };
    if !targets.folds_composite() {
        bytes.insert("composite", pixels * (4 + combined));
    }
    if lights > 1 {
        // `start` and each `add` write the sums (two vec4<f32> per pixel), `finish` the two targets.
        bytes.insert("accumulate", (lights - 1) * pixels * 32 + pixels * 2 * texel);
    }
    let marched = counts.marched;
    let plan = match counts.fell_back {
        true => Plan::March(crate::method::MarchStart::Midpoint),
        false => settings.method.plan(),
    };
    let (data, at) = match plan {
        Plan::Spokes { data, at } => (data, at),
        Plan::March(_) => {
            bytes.insert("traditional", lights * pixels * texel);
            return bytes;
        }
        // Every cell twice (its density, then its sum in place), and the pixels.
        Plan::Froxels => {
            let cells = settings.froxel_grid.iter().map(|&n| n as u64).product::<u64>();
            bytes.insert("froxel", lights * (cells * 2 * 16 + pixels * texel));
            return bytes;
        }
        // The reference runs on the CPU only: no GPU pass writes anything.
        Plan::Exact => return bytes,
    };
    let spokes = settings.spokes as u64;
    if plan.explicit_radial_map(settings.segment_source == SegmentSource::RadialMap) {
        let config = RadialMapConfig { spokes: settings.spokes, steps: settings.steps, texel_major: false };
        bytes.insert("radial_map", lights * config.bytes());
    }
    bytes.insert(data.stage_name(), data.kind().bytes_written(settings, lights, counts));
    bytes.insert("fallback_march", marched * texel);
    match at {
        // Every walked pixel's in-scatter; the marched ones' list entries instead.
        WalkAt::Pixels => {
            bytes.insert("spoke_inscatter", (pixels * lights - marched) * texel + marched * 4 + lights * LIST_HEADER);
        }
        WalkAt::EpipolarSamples => {
            let slots = settings.spokes as u64 * settings.epipolar_samples as u64;
            let (sources, direct) = (counts.epipolar_sources, counts.direct_pixels);
            let masks = spokes * settings.epipolar_samples.div_ceil(settings.epipolar_step) as u64 * 4;
            // The second and third channels of a coloured medium's samples (a second 16-byte record).
            let coloured = if scene.medium.is_grey() { 0 } else { 16 };
            // One record per sample; the source list and the mask words; the sources' in-scatter; the
            // other samples' interpolation; every pixel's in-scatter but the direct ones', listed instead;
            // the direct pixels' walks (the marched ones listed once more for the march).
            bytes.insert("epipolar_keys", lights * slots * 16);
            bytes.insert("epipolar_sources", sources * 4 + lights * (LIST_HEADER + masks));
            bytes.insert("epipolar_walk", sources * (4 + coloured));
            bytes.insert("epipolar_interpolate", (lights * slots).saturating_sub(sources) * (4 + coloured));
            bytes.insert("epipolar_unwarp", (pixels * lights - direct) * texel + direct * 4 + lights * LIST_HEADER);
            bytes
                .insert("epipolar_direct", direct.saturating_sub(marched) * texel + marched * 4 + lights * LIST_HEADER);
        }
    }
    bytes
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::method::Method;

    /// The shown radial frame at 1080p writes 28 bytes per pixel in its full-screen targets (camera 16,
    /// walk 8, composite 4), the read-back frame 60, and the shown frame with the composite folded 20
    /// (camera 16, walk 4: the display), as docs/design.md's table says.
    #[test]
    fn full_screen_bytes_match_the_design_notes() {
        let scene = crate::scene::builtin::paper();
        let pixels = scene.camera.width as f64 * scene.camera.height as f64;
        let settings = RenderSettings { method: Method::Radial, ..RenderSettings::default() };
        let full_screen = |targets| {
            let b = bytes_written(&scene, &settings, targets, &FrameCounts::default());
            let composite = b.get("composite").copied().unwrap_or(0);
            (b["camera"] + b["spoke_inscatter"] - LIST_HEADER + composite) as f64 / pixels
        };
        assert_eq!(full_screen(FrameTargets::Display), 28.0);
        assert_eq!(full_screen(FrameTargets::ReadBack), 60.0);
        assert_eq!(full_screen(FrameTargets::Shown), 20.0);
        // Marched rays move their texels from the walk to the march, and add a list entry each.
        let marched = FrameCounts { marched: 1000, ..FrameCounts::default() };
        let b = bytes_written(&scene, &settings, FrameTargets::Display, &marched);
        let none = bytes_written(&scene, &settings, FrameTargets::Display, &FrameCounts::default());
        assert_eq!(b["fallback_march"], 8000);
        assert_eq!(none["spoke_inscatter"] - b["spoke_inscatter"], 1000 * (8 - 4));
        let fell_back = FrameCounts { fell_back: true, ..FrameCounts::default() };
        let march = bytes_written(&scene, &settings, FrameTargets::Display, &fell_back);
        assert_eq!(march["traditional"] as f64, 8.0 * pixels, "a frame that fell back to the march");
        assert!(!march.contains_key("segments"));
        // Several lights: each light's passes write their targets, the sum is composited once.
        let mut two = scene.clone();
        two.lights.push(two.lights[0].clone());
        let both = bytes_written(&two, &settings, FrameTargets::Display, &fell_back);
        assert_eq!((both["traditional"], both["camera"]), (2 * march["traditional"], 2 * march["camera"]));
        assert_eq!(both["composite"], march["composite"]);
        assert_eq!(both["accumulate"] as f64, (32.0 + 2.0 * 8.0) * pixels);
    }
}
