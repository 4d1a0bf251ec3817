//! The paper's figures as images: the traditional (front-face) shadow map (Figure 4), the back-face map,
//! the radial shadow map (Figure 5), segment counts per spoke drawn over the light's view with capped spokes
//! marked (Figure 10), and the in-scatter alone. `vrsm render --view ...` writes them headless; the
//! values are display-ready in [0, 1].

use anyhow::{bail, Result};
use glam::{Vec2, Vec3};

use crate::cpu::render;
use crate::geometry::{CameraFrame, LightFrame};
use crate::image_io::Image;
use crate::scene::Scene;
use crate::settings::{choice, Aov, Choice, RenderSettings};
use crate::shadow_map::ShadowMaps;
use crate::spokes::SpokeFrame;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DebugView {
    /// Front-face shadow map, distance from the light (near bright, far dark, empty black).
    ShadowMap,
    /// Back-face shadow map.
    BackShadowMap,
    /// Radial shadow map: spokes as rows, texels along each spoke as columns, front versine β.
    RadialMap,
    /// Segments per spoke as a heat map over the light's view; capped spokes in red.
    Segments,
    /// The camera view with the in-scatter only.
    Inscatter,
    /// Epipolar sampling over the dimmed image: some slices' lines (grey), the samples walked at a
    /// fixed step (green) and at breaks (yellow), and the pixels walked directly (red).
    EpipolarSamples,
}

choice!(DebugView {
    ShadowMap => ("shadow-map", "front-face shadow map (the paper's Figure 4)"),
    BackShadowMap => ("back-shadow-map", "back-face shadow map"),
    RadialMap => ("radial-map", "radial shadow map, spokes x steps (Figure 5)"),
    Segments => ("segments", "segments per spoke over the light's view, capped spokes red (Figure 10)"),
    Inscatter => ("inscatter", "the camera view with the in-scatter only"),
    EpipolarSamples => ("epipolar-samples", "epipolar slices, walked samples and directly walked pixels over the image"),
});

/// Largest side of a debug image drawn from a shadow map.
const MAX_VIEW_SIDE: u32 = 2048;

/// Distances (or versines) to grey levels: the smallest finite value white, the largest dark grey,
/// missing values black.
fn grey(values: &[f32], width: u32, height: u32) -> Image {
    let finite = values.iter().copied().filter(|v| v.is_finite());
    let (lo, hi) = finite.fold((f32::MAX, f32::MIN), |(a, b), v| (a.min(v), b.max(v)));
    let span = (hi - lo).max(1e-12);
    let pixels = values
        .iter()
        .map(|&v| if v.is_finite() { Vec3::splat(1.0 - 0.8 * (v - lo) / span) } else { Vec3::ZERO })
        .collect();
    Image::new(width, height, pixels)
}

/// A blue–green–yellow heat colour for `t` in [0, 1].
pub fn heat(t: f32) -> Vec3 {
    let t = t.clamp(0.0, 1.0);
    let stops = [Vec3::new(0.1, 0.2, 0.8), Vec3::new(0.1, 0.8, 0.5), Vec3::new(1.0, 0.9, 0.1)];
    if t < 0.5 {
        stops[0].lerp(stops[1], t * 2.0)
    } else {
        stops[1].lerp(stops[2], (t - 0.5) * 2.0)
    }
}

/// Renders one debug view of `scene` with `settings` on the CPU passes.
pub fn render_view(scene: &Scene, settings: &RenderSettings, view: DebugView) -> Result<Image> {
    settings.validate()?;
    if view == DebugView::Inscatter {
        return Ok(render(scene, settings)?.image(Aov::Inscatter));
    }
    if view == DebugView::EpipolarSamples {
        return epipolar_samples_view(scene, settings);
    }
    if settings.shadow_map > MAX_VIEW_SIDE && view != DebugView::RadialMap {
        bail!("--view {view:?}: shadow maps above {MAX_VIEW_SIDE} are not drawn (use --shadow-map {MAX_VIEW_SIDE} or less)");
    }
    // The first light's maps, as the spoke methods render them: tilted for a camera in the light's plane.
    let first = scene.lights.first().ok_or_else(|| anyhow::anyhow!("--view {view:?}: the scene has no light"))?;
    let light = LightFrame::for_spokes(first, scene.camera.position);
    let maps = ShadowMaps::render(scene, &light, settings.shadow_map);
    let res = settings.shadow_map;
    match view {
        DebugView::ShadowMap => Ok(grey(&maps.front, res, res)),
        DebugView::BackShadowMap => Ok(grey(&maps.back, res, res)),
        DebugView::RadialMap | DebugView::Segments => {
            let camera = CameraFrame::new(&scene.camera);
            // The views draw the radial method's map and segments, whichever method the settings name.
            let radial = RenderSettings { method: crate::method::Method::Radial, ..*settings };
            let frame = SpokeFrame::prepare(&camera, &light, &maps, &scene.medium, &radial, &mut |_| {})
                .map_err(|d| anyhow::anyhow!("--view {view:?}: no radial frame: {}", d.describe()))?;
            let (Some(map), Some(segments)) = (&frame.map, frame.segments()) else {
                bail!("--view {view:?}: no camera ray meets the light frustum, so there are no spokes");
            };
            if view == DebugView::RadialMap {
                if map.spokes as u64 * map.steps as u64 > (MAX_VIEW_SIDE as u64).pow(2) * 4 {
                    bail!("--view radial-map: {}×{} texels is too large to draw", map.steps, map.spokes);
                }
                return Ok(grey(&map.front, map.steps, map.spokes));
            }
            let mut image = grey(&maps.front, res, res);
            for p in &mut image.pixels {
                *p *= 0.35;
            }
            let max_needed = segments.needed.iter().copied().max().unwrap_or(1).max(1) as f32;
            let table = crate::spokes::radial_map::spoke_table(&frame.epi, &map.angular, map.spokes);
            // Draw every spoke whose index is a multiple of the stride, so that lines stay distinct.
            let stride = (map.spokes / 256).max(1);
            for (i, s) in table.iter().enumerate().step_by(stride as usize) {
                if s[1] <= s[0] {
                    continue;
                }
                let needed = segments.needed[i];
                let colour = if needed > segments.stored[i] {
                    Vec3::new(1.0, 0.1, 0.1)
                } else {
                    heat(needed as f32 / max_needed)
                };
                let dir = Vec2::new(s[2], s[3]);
                let n = ((s[1] - s[0]) * res as f32) as usize + 1;
                for k in 0..=n {
                    let ndc = frame.epi.epipole + (s[0] + (s[1] - s[0]) * k as f32 / n as f32) * dir;
                    if let Some((col, row)) = maps.grid.texel_of_ndc(ndc) {
                        image.pixels[(row * res + col) as usize] = colour;
                    }
                }
            }
            Ok(image)
        }
        DebugView::Inscatter | DebugView::EpipolarSamples => unreachable!("handled above"),
    }
}

/// Colours of [`DebugView::EpipolarSamples`].
pub const SLICE_COLOUR: Vec3 = Vec3::new(0.35, 0.35, 0.35);
pub const STEP_SOURCE_COLOUR: Vec3 = Vec3::new(0.1, 0.9, 0.2);
pub const BREAK_SOURCE_COLOUR: Vec3 = Vec3::new(1.0, 0.9, 0.1);
pub const DIRECT_PIXEL_COLOUR: Vec3 = Vec3::new(1.0, 0.1, 0.1);

/// [`DebugView::EpipolarSamples`]: an epipolar render, dimmed, with every 32nd slice, the sources of every
/// 8th slice, and every pixel walked directly.
fn epipolar_samples_view(scene: &Scene, settings: &RenderSettings) -> Result<Image> {
    let settings = RenderSettings { method: crate::settings::Method::EpipolarSampling, ..*settings };
    let output = render(scene, &settings)?;
    let mut image = output.image(Aov::Combined);
    for p in &mut image.pixels {
        *p = (*p / (*p + Vec3::ONE)) * 0.6;
    }
    let Some(epipolar) = &output.epipolar else {
        bail!(
            "--view epipolar-samples: the frame has no epipolar samples ({})",
            output.stats.fallback.as_deref().unwrap_or("no camera ray meets the light frustum")
        );
    };
    let (w, h) = (image.width, image.height);
    let mut plot = |p: Vec2, colour: Vec3| {
        if p.x >= 0.0 && p.y >= 0.0 && (p.x as u32) < w && (p.y as u32) < h {
            image.pixels[(p.y as u32 * w + p.x as u32) as usize] = colour;
        }
    };
    let samples = &epipolar.samples;
    let step = settings.epipolar_step;
    for (i, line) in samples.lines.iter().enumerate() {
        if line.samples < 2 {
            continue;
        }
        if i % 32 == 0 {
            let (a, b) = (Vec2::from(line.start), Vec2::from(line.end));
            let n = (b - a).length().ceil() as u32 + 1;
            for k in 0..=n {
                plot(a + (b - a) * (k as f32 / n as f32), SLICE_COLOUR);
            }
        }
        if i % 8 == 0 {
            let base = i * samples.samples_per_slice as usize;
            for j in 0..line.samples {
                if samples.flags[base + j as usize] & crate::epipolar_sampling::FLAG_SOURCE != 0 {
                    let colour =
                        if j % step == 0 || j + 1 == line.samples { STEP_SOURCE_COLOUR } else { BREAK_SOURCE_COLOUR };
                    plot(line.sample_position(j), colour);
                }
            }
        }
    }
    for &i in &epipolar.direct {
        image.pixels[i as usize] = DIRECT_PIXEL_COLOUR;
    }
    Ok(image)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn views_show_the_scene() {
        let mut scene = crate::scene::builtin::paper();
        scene.camera.width = 64;
        scene.camera.height = 36;
        let settings = RenderSettings { shadow_map: 256, spokes: 128, steps: 64, ..RenderSettings::default() };
        for view in [
            DebugView::ShadowMap,
            DebugView::BackShadowMap,
            DebugView::RadialMap,
            DebugView::Segments,
            DebugView::Inscatter,
            DebugView::EpipolarSamples,
        ] {
            let image = render_view(&scene, &settings, view).unwrap();
            let distinct: std::collections::HashSet<[u32; 3]> =
                image.pixels.iter().map(|p| p.to_array().map(|c| (c * 255.0) as u32)).collect();
            assert!(distinct.len() > 8, "{view:?} looks flat");
            assert!(image.pixels.iter().all(|p| p.is_finite()));
        }
        let radial = render_view(&scene, &settings, DebugView::RadialMap).unwrap();
        assert_eq!((radial.width, radial.height), (64, 128));
        let fence = crate::scene::builtin::desc("fence").unwrap().build(std::path::Path::new(".")).unwrap();
        let seg = render_view(
            &fence,
            &RenderSettings {
                shadow_map: 512,
                spokes: 256,
                segment_storage: crate::settings::SegmentStorage::Fixed,
                ..RenderSettings::default()
            },
            DebugView::Segments,
        )
        .unwrap();
        assert!(seg.pixels.iter().any(|p| *p == Vec3::new(1.0, 0.1, 0.1)), "capped spokes are marked in red");
    }
}
