//! Property test over random camera placements of every class in the geometry notes: no NaN or Inf
//! anywhere, and the radial in-scatter close to the traditional march at a high step count (except for a
//! camera at the light, where the march does not converge) and to the reference; epipolar sampling close to
//! the reference on every fourth placement. The spot light's seeds are drawn twice, under the class mapping
//! [`CLASSES`] and under [`RESHUFFLED_CLASSES`], which adds the near plane's cut and puts most seeds in
//! another class. A failing case prints its seed and class; replay one with
//! `VRSM_SEED=<seed> [VRSM_CLASS=<class>] cargo test --release --test placements`.

#[path = "common/placements.rs"]
mod placements;

use placements::{placement, Class, CLASSES, RESHUFFLED_CLASSES, SUN_CLASSES};
use rayon::prelude::*;
use vrsm::cpu::render;
use vrsm::geometry::spoke_geometry::SpokeGeometry;
use vrsm::geometry::LightFrame;
use vrsm::image_io::Image;
use vrsm::{Aov, Method, RenderSettings, SegmentShape};

fn mean_abs(a: &Image, b: &Image) -> f64 {
    a.pixels.iter().zip(&b.pixels).map(|(x, y)| (*x - *y).abs().as_dvec3().element_sum() / 3.0).sum::<f64>()
        / a.pixels.len() as f64
}

fn mean(a: &Image) -> f64 {
    a.pixels.iter().map(|p| p.as_dvec3().element_sum() / 3.0).sum::<f64>() / a.pixels.len() as f64
}

/// Mean absolute error allowed between radial and the others, relative to the mean in-scatter of the same
/// view with no occluders (so that a view that is almost entirely in shadow is judged by how much light
/// leaks, not divided by nearly zero). Shadow-map discretisation at 32×18 with small maps causes it.
const TOLERANCE: f64 = 0.03;

/// Every third placement gets a second light: the first swung 120° about the vertical through its target,
/// at half the intensity (the multi-light case of issue 13); a directional light gets the paper's spot
/// light, so that the kinds mix.
fn with_second_light(mut scene: vrsm::scene::Scene, seed: u64) -> vrsm::scene::Scene {
    if seed.is_multiple_of(3) {
        let mut light = scene.lights[0].clone();
        if light.kind() == vrsm::scene::LightKind::Directional {
            light = vrsm::scene::builtin::paper().lights[0].clone();
        } else {
            let turn = glam::Quat::from_rotation_y(120f32.to_radians());
            let pose = light.pose_mut();
            pose.position = pose.target + turn * (pose.position - pose.target);
        }
        *light.emission_mut() *= 0.5;
        scene.lights.push(light);
    }
    scene
}

fn check(seed: u64, class: Class) -> Result<f64, String> {
    let scene = with_second_light(placement(seed, class), seed);
    // 512 texels per spoke: with adaptive segment storage every spoke is walked, also the dense ones of a
    // camera next to the light (about one segment per texel), where a radial map coarser than the 512²
    // shadow map would be the error's limit (at 256 texels three such placements of 1008 reach 3.3–4 %).
    let small = RenderSettings { shadow_map: 512, spokes: 256, steps: 512, ..RenderSettings::default() };
    let radial = render(&scene, &small).map_err(|e| format!("radial failed: {e:#}"))?;
    let traditional = render(&scene, &RenderSettings { method: Method::Traditional, steps: 2048, ..small })
        .map_err(|e| format!("traditional failed: {e:#}"))?;
    let reference = render(&scene, &RenderSettings { method: Method::Reference, ..small })
        .map_err(|e| format!("reference failed: {e:#}"))?;
    // Only a camera at the (first) light falls back; in a light's plane the maps' projection is tilted. A
    // directional light's epipole is always finite.
    if class != Class::AtLight && radial.stats.fallback.is_some() {
        return Err(format!("the radial method fell back: {}", radial.stats.summary()));
    }
    for (name, out) in [("radial", &radial), ("traditional", &traditional), ("reference", &reference)] {
        for aov in [Aov::Combined, Aov::Inscatter, Aov::Surface] {
            if out.image(aov).pixels.iter().any(|p| !p.is_finite()) {
                return Err(format!("{name} {aov:?} has non-finite pixels"));
            }
        }
    }
    let (r, t, g) = (radial.image(Aov::Inscatter), traditional.image(Aov::Inscatter), reference.image(Aov::Inscatter));
    let mut open = scene.clone();
    open.meshes.clear();
    let unoccluded =
        render(&open, &RenderSettings { method: Method::Reference, ..small }).map_err(|e| format!("{e:#}"))?;
    let scale = mean(&unoccluded.image(Aov::Inscatter)).max(1e-12);
    let (mut vs_trad, vs_ref) = (mean_abs(&r, &t) / scale, mean_abs(&r, &g) / scale);
    // The paper's march steps equally in t. The medium is lit right up to the light, and a ray passing a
    // camera next to the light at distance h has a 1/|x − L|² peak of width h, far below a step: there
    // 2048 steps are 3–18 % off the reference, so the radial method is judged by the reference alone.
    if class == Class::AtLight {
        vs_trad = 0.0;
    }
    if vs_trad > TOLERANCE || vs_ref > TOLERANCE {
        return Err(format!(
            "radial error {vs_trad:.3} vs traditional, {vs_ref:.3} vs reference (mean in-scatter {scale:.3e}; {})",
            radial.stats.summary()
        ));
    }
    Ok(vs_trad.max(vs_ref))
}

/// Epipolar sampling on a random placement at 128×72 with the view's slices: no NaN or Inf, and within
/// [`TOLERANCE`] of the reference. Interpolating needs pixels finer than the in-scatter's features: at
/// 32×18 the glow of a light in view, or the frustum's side seen edge-on from the light, changes several
/// times over from one pixel to the next, and placements of those classes reach 5–10 %.
fn check_epipolar(seed: u64, class: Class) -> Result<f64, String> {
    let mut scene = placement(seed, class);
    scene.camera.width = 128;
    scene.camera.height = 72;
    let settings =
        RenderSettings { method: Method::EpipolarSampling, shadow_map: 512, steps: 512, ..RenderSettings::default() }
            .with_view_spokes(&scene);
    let epipolar = render(&scene, &settings).map_err(|e| format!("epipolar failed: {e:#}"))?;
    for aov in [Aov::Combined, Aov::Inscatter, Aov::Surface] {
        if epipolar.image(aov).pixels.iter().any(|p| !p.is_finite()) {
            return Err(format!("epipolar {aov:?} has non-finite pixels"));
        }
    }
    let reference_settings = RenderSettings { method: Method::Reference, ..settings };
    let reference = render(&scene, &reference_settings).map_err(|e| format!("reference failed: {e:#}"))?;
    let mut open = scene.clone();
    open.meshes.clear();
    let unoccluded = render(&open, &reference_settings).map_err(|e| format!("{e:#}"))?;
    let scale = mean(&unoccluded.image(Aov::Inscatter)).max(1e-12);
    let error = mean_abs(&epipolar.image(Aov::Inscatter), &reference.image(Aov::Inscatter)) / scale;
    if error > TOLERANCE {
        return Err(format!("epipolar error {error:.3} vs reference ({})", epipolar.stats.summary()));
    }
    Ok(error)
}

/// On the radial shadow map of a random placement (random meshes, random camera), for both segment
/// shapes: the adaptive build stores exactly the segments of the unbounded sequential build, spoke by
/// spoke, and they answer the shadow test of every visible point anywhere in a texel as the texel does
/// (shadowed iff β > front, for every β outside the texel's solid `(front, back)`).
fn segments_answer_like_texels(seed: u64, class: Class) -> Result<(), String> {
    use vrsm::spokes::radial_map::RadialShadowMap;
    use vrsm::spokes::segments::{build_spoke_segments, Segment, SegmentCapacity, SpokeSegments};
    let scene = placement(seed, class);
    let camera = vrsm::geometry::CameraFrame::new(&scene.camera);
    let light = LightFrame::for_spokes(&scene.lights[0], camera.position);
    let epi = SpokeGeometry::new(camera.position, &light);
    if epi.degeneracy(&light).is_some() {
        return Ok(());
    }
    let Some(range) = vrsm::spokes::angular_range::angular_range(&camera, &light, &epi) else { return Ok(()) };
    let maps = vrsm::shadow_map::ShadowMaps::render(&scene, &light, 512);
    let map = RadialShadowMap::build(&light, &epi, &maps, range, 256, 512);
    let mut rng = vrsm::rng::SplitMix64::new(seed);
    for shape in [SegmentShape::Constant, SegmentShape::TwoAngle] {
        let built = SpokeSegments::build(&map, shape, SegmentCapacity::Adaptive(1 << 30));
        for i in 0..map.spokes {
            let (segments, capped) = built.spoke(i);
            let (front, back) = map.row(i);
            let (r_min, r_max) = map.radial_ranges[i as usize];
            let mut unbounded = vec![Segment::EMPTY; map.steps as usize];
            let stored = if r_max > r_min { build_spoke_segments(front, back, shape, &mut unbounded).0 } else { 0 };
            if capped || segments != &unbounded[..stored as usize] {
                return Err(format!("{shape:?} spoke {i}: the adaptive build differs from the sequential one"));
            }
            let mut k = 0;
            for j in 0..map.steps as usize {
                let u = (j as f32 + 0.5) / map.steps as f32;
                while k + 1 < segments.len() && segments[k].end <= u {
                    k += 1;
                }
                let Some(segment) = segments.get(k) else { break };
                // β at the texel's front and back (the boundaries), and random β in the light.
                let mut probes = vec![rng.range(0.0, 2.0), rng.range(0.0, 2.0)];
                if front[j].is_finite() {
                    probes.extend([front[j], back[j], rng.range(0.0, front[j])]);
                }
                for q in probes {
                    // Anywhere in the texel (segment ends lie on texel edges, so still in `segment`).
                    let u = (j as f32 + 0.5 + rng.range(-0.499, 0.499)) / map.steps as f32;
                    if front[j].is_finite() && q > front[j] && q < back[j] {
                        continue; // inside the solid: the camera cannot see it
                    }
                    let texel = front[j].is_finite() && q > front[j];
                    let segment_says = q > segment.versine_at(u);
                    // At a texel's front or back the line may round either way: within the rounding of
                    // `versine + slope · (u − end)`.
                    let terms = q.abs() + segment.versine.abs() + (segment.slope * (u - segment.end)).abs();
                    let tie = (q - segment.versine_at(u)).abs() <= 4.0 * f32::EPSILON * terms;
                    if texel != segment_says && !tie {
                        return Err(format!(
                            "{shape:?} spoke {i} texel {j}: beta {q} front {} back {} segment {segment:?}",
                            front[j], back[j]
                        ));
                    }
                }
            }
        }
    }
    Ok(())
}

/// The first seed of the placements around a directional light.
const SUN_SEEDS: u64 = 1008;

#[test]
fn random_placements_are_finite_and_agree() {
    // Seeds below SUN_SEEDS place the camera around the spot light, under both mappings: 112 per class of
    // CLASSES, and about 100 per class of RESHUFFLED_CLASSES; the 208 from SUN_SEEDS on around a directional
    // light, 52 per class. The third field is the stride of the segment and epipolar checks below.
    let classes_of = |seed: u64| match seed.checked_sub(SUN_SEEDS) {
        None => {
            let (old, new) = (CLASSES[(seed % 9) as usize], RESHUFFLED_CLASSES[(seed % 10) as usize]);
            if old == new {
                vec![(old, 4)]
            } else {
                vec![(old, 4), (new, 3)]
            }
        }
        Some(k) => vec![(SUN_CLASSES[(k % SUN_CLASSES.len() as u64) as usize], 5)],
    };
    let replay_class = std::env::var("VRSM_CLASS").ok();
    let cases: Vec<(u64, Class, u64)> = match std::env::var("VRSM_SEED").ok().and_then(|s| s.parse::<u64>().ok()) {
        Some(seed) => classes_of(seed)
            .into_iter()
            .filter(|(c, _)| replay_class.as_ref().is_none_or(|name| format!("{c:?}") == *name))
            .map(|(c, every)| (seed, c, every))
            .take(1)
            .chain(
                // A class the seed does not draw under either mapping.
                replay_class.as_ref().and_then(|name| {
                    let all = RESHUFFLED_CLASSES.iter().chain(&SUN_CLASSES);
                    all.copied().find(|c| format!("{c:?}") == *name).map(|c| (seed, c, 1))
                }),
            )
            .take(1)
            .collect(),
        None => (0..SUN_SEEDS + 208)
            .flat_map(|seed| classes_of(seed).into_iter().map(move |(c, every)| (seed, c, every)))
            .collect(),
    };
    // The placements in parallel: each renders images too small to keep two cores busy by itself.
    struct Outcome {
        class_index: usize,
        error: Option<f64>,
        epipolar_error: Option<f64>,
        failures: Vec<String>,
    }
    let single = cases.len() == 1;
    let outcomes: Vec<Outcome> = cases
        .par_iter()
        .map(|&(seed, class, every)| {
            let mut out = Outcome {
                class_index: RESHUFFLED_CLASSES.iter().chain(&SUN_CLASSES).position(|c| *c == class).unwrap(),
                error: None,
                epipolar_error: None,
                failures: Vec::new(),
            };
            let scene = placement(seed, class);
            // Confirm the class really is what it claims where that is checkable.
            let light = LightFrame::new(&scene.lights[0]);
            let epi = SpokeGeometry::new(scene.camera.position, &light);
            if class == Class::BehindLightPlane {
                assert!(epi.eye_clip.w < 0.0, "seed {seed}: not behind the light's plane");
            }
            if class == Class::AcrossNearPlane {
                // Some texel's light ray starts inside a solid: the front map holds its cap.
                let maps = vrsm::shadow_map::ShadowMaps::render(&scene, &light, 64);
                let capped = (0..64 * 64)
                    .any(|i| maps.front[i as usize] == light.near_plane_path(maps.grid.ndc_of_texel(i % 64, i / 64)));
                assert!(capped, "seed {seed}: the near plane cuts no solid");
            }
            match check(seed, class) {
                Ok(e) => out.error = Some(e),
                Err(e) => out.failures.push(format!("seed {seed} ({class:?}): {e}")),
            }
            if class == Class::SunBeforeNearFace {
                assert!(!light.contains(scene.camera.position), "seed {seed}: not before the sun's near face");
            }
            if class.is_directional() {
                assert!(
                    light.kind == vrsm::scene::LightKind::Directional && epi.degeneracy(&light).is_none(),
                    "seed {seed}: degenerate"
                );
            }
            // Every fourth placement of CLASSES (every class, as 4 and 9 are coprime; every third of
            // RESHUFFLED_CLASSES and every fifth around the sun, coprime to 10 and 4): the segments against
            // the texels, and epipolar sampling.
            let k = if class.is_directional() { seed - SUN_SEEDS } else { seed };
            if k % every == 0 || single {
                if let Err(e) = segments_answer_like_texels(seed, class) {
                    out.failures.push(format!("seed {seed} ({class:?}) segments: {e}"));
                }
            }
            if k % every == 1 || single {
                match check_epipolar(seed, class) {
                    Ok(e) => out.epipolar_error = Some(e),
                    Err(e) => out.failures.push(format!("seed {seed} ({class:?}): {e}")),
                }
            }
            out
        })
        .collect();
    let mut counts = [0usize; RESHUFFLED_CLASSES.len() + SUN_CLASSES.len()];
    for o in &outcomes {
        counts[o.class_index] += 1;
    }
    let mut errors: Vec<f64> = outcomes.iter().filter_map(|o| o.error).collect();
    let mut epipolar_errors: Vec<f64> = outcomes.iter().filter_map(|o| o.epipolar_error).collect();
    let failures: Vec<String> = outcomes.into_iter().flat_map(|o| o.failures).collect();
    errors.sort_by(f64::total_cmp);
    if let Some(worst) = errors.last() {
        eprintln!(
            "radial relative error over {} placements: median {:.4}, 99th percentile {:.4}, max {worst:.4} (tolerance {TOLERANCE})",
            errors.len(),
            errors[errors.len() / 2],
            errors[errors.len() * 99 / 100]
        );
    }
    epipolar_errors.sort_by(f64::total_cmp);
    if let Some(worst) = epipolar_errors.last() {
        eprintln!(
            "epipolar relative error over {} placements at 128x72: median {:.4}, max {worst:.4}",
            epipolar_errors.len(),
            epipolar_errors[epipolar_errors.len() / 2]
        );
    }
    assert!(counts.iter().all(|&c| c > 0 || cases.len() == 1));
    assert!(
        failures.is_empty(),
        "{} of {} placements failed (replay with VRSM_SEED):\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
}
