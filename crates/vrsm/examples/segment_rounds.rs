//! How many rounds the parallel segment build needs on a scene's real spokes (docs/design.md, "Building a
//! spoke in parallel"): builds the radial map of a built-in scene at 1920×1080 on the CPU, runs
//! [`build_spoke_segments_chunked`] on every spoke for both segment shapes, checks it against the
//! sequential build, and prints the distribution of rounds.
//!
//! `cargo run --release --example segment_rounds -- paper 1024` (scene, steps).

use anyhow::{bail, Context, Result};
use vrsm::geometry::{CameraFrame, LightFrame};
use vrsm::shadow_map::ShadowMaps;
use vrsm::spokes::segments::{build_spoke_segments, build_spoke_segments_chunked, Segment};
use vrsm::spokes::SpokeFrame;
use vrsm::{Method, RenderSettings, SegmentShape};

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [name, steps] = &args[..] else { bail!("usage: segment_rounds SCENE STEPS") };
    let steps: u32 = steps.parse().context("STEPS is a whole number")?;
    let mut scene = vrsm::scene::builtin::desc(name)?.build(std::path::Path::new("."))?;
    scene.camera.width = 1920;
    scene.camera.height = 1080;
    let settings =
        RenderSettings { steps, method: Method::Radial, ..RenderSettings::default() }.with_view_spokes(&scene);
    settings.validate()?;
    let camera = CameraFrame::new(&scene.camera);
    let light = LightFrame::for_spokes(&scene.lights[0], camera.position);
    let maps = ShadowMaps::render(&scene, &light, settings.shadow_map);
    let frame = SpokeFrame::prepare(&camera, &light, &maps, &scene.medium, &settings, &mut |_| {})
        .map_err(|d| anyhow::anyhow!("the camera placement is degenerate: {d:?}"))?;
    let Some(map) = frame.map.as_ref() else { bail!("the light's spokes miss the image") };
    for shape in [SegmentShape::TwoAngle, SegmentShape::Constant] {
        let mut rounds = std::collections::BTreeMap::new();
        let (mut chunked, mut sequential) =
            (vec![Segment::EMPTY; steps as usize], vec![Segment::EMPTY; steps as usize]);
        for i in 0..map.spokes {
            let (r_min, r_max) = map.radial_ranges[i as usize];
            if r_max <= r_min {
                continue;
            }
            let (front, back) = map.row(i);
            let build = build_spoke_segments_chunked(front, back, shape, &mut chunked);
            let (stored, _) = build_spoke_segments(front, back, shape, &mut sequential);
            if (build.stored, &chunked[..build.stored as usize]) != (stored, &sequential[..stored as usize]) {
                bail!("spoke {i}: the chunked build differs from the sequential one");
            }
            *rounds.entry(build.rounds).or_insert(0u32) += 1;
        }
        let spokes: u32 = rounds.values().sum();
        let mean = rounds.iter().map(|(r, n)| (r * n) as f64).sum::<f64>() / spokes.max(1) as f64;
        let max = rounds.keys().last().copied().unwrap_or(0);
        println!("{name}, {steps} steps, {spokes} spokes, {shape:?}: rounds mean {mean:.2}, max {max}; {rounds:?}");
    }
    Ok(())
}
