//! End-to-end checks of the methods (`radial`, `traditional`, `jittered`, `minmax`, `epipolar` and the
//! `reference`) on the CPU renderer.

#[path = "common/placements.rs"]
#[allow(dead_code)] // the placements themselves are tests/placements.rs's
mod placements;

use std::f32::consts::PI;

use glam::Vec3;
use vrsm::cpu::render;
use vrsm::geometry::{CameraFrame, LightFrame};
use vrsm::image_io::Image;
use vrsm::metrics::psnr;
use vrsm::scene::{builtin, Scene, SpotCone};
use vrsm::{Aov, Method, RenderSettings, SegmentShape, SegmentStorage};

fn paper_small() -> Scene {
    let mut scene = builtin::paper();
    scene.camera.width = 320;
    scene.camera.height = 180;
    scene
}

fn inscatter(scene: &Scene, method: Method, steps: u32) -> Image {
    let settings = RenderSettings { method, steps, ..RenderSettings::default() };
    render(scene, &settings).expect("render").image(Aov::Inscatter)
}

fn mse(a: &Image, b: &Image) -> f64 {
    a.pixels.iter().zip(&b.pixels).map(|(x, y)| (*x - *y).as_dvec3().length_squared()).sum::<f64>()
        / a.pixels.len() as f64
}

/// Mean over pixels of the absolute difference, averaged over the channels.
fn mean_abs_error(a: &Image, b: &Image) -> f64 {
    a.pixels.iter().zip(&b.pixels).map(|(x, y)| (*x - *y).abs().as_dvec3().element_sum() / 3.0).sum::<f64>()
        / a.pixels.len() as f64
}

fn mean(a: &Image) -> f64 {
    a.pixels.iter().map(|p| p.as_dvec3().element_sum() / 3.0).sum::<f64>() / a.pixels.len() as f64
}

/// Each pixel's mean over the `k × k` block around it (clamped at the edges): what a small blur or a few
/// frames of accumulation leave of an image's noise.
fn box_blur(a: &Image, k: u32) -> Image {
    let (w, h) = (a.width, a.height);
    let mut out = a.clone();
    for y in 0..h {
        for x in 0..w {
            let (mut sum, mut n) = (Vec3::ZERO, 0.0);
            for yy in y.saturating_sub(k / 2)..(y + k.div_ceil(2)).min(h) {
                for xx in x.saturating_sub(k / 2)..(x + k.div_ceil(2)).min(w) {
                    sum += a.get(xx, yy);
                    n += 1.0;
                }
            }
            out.pixels[(y * w + x) as usize] = sum / n;
        }
    }
    out
}

/// The jittered march at few steps: nearer the reference's mean than the midpoint march (each pixel's
/// estimate is unbiased over its jitter, where the midpoint rule's error has a sign), and its error is
/// noise where the midpoint march's is bands, so that a small blur removes most of it and leaves the
/// midpoint march's bands.
#[test]
fn the_jittered_march_turns_the_bands_of_few_steps_into_noise() {
    let scene = paper_small();
    let reference = inscatter(&scene, Method::Reference, 256);
    let blurred_reference = box_blur(&reference, 4);
    for steps in [8, 16] {
        let midpoint = inscatter(&scene, Method::Traditional, steps);
        let jittered = inscatter(&scene, Method::Jittered, steps);
        let rel = |a: &Image, b: &Image| mean_abs_error(a, b) / mean(b);
        let bias = (mean(&jittered) - mean(&reference)).abs() / mean(&reference);
        let bias_m = (mean(&midpoint) - mean(&reference)).abs() / mean(&reference);
        let (raw_m, raw_j) = (rel(&midpoint, &reference), rel(&jittered, &reference));
        let (blur_m, blur_j) =
            (rel(&box_blur(&midpoint, 4), &blurred_reference), rel(&box_blur(&jittered, 4), &blurred_reference));
        eprintln!(
            "{steps} steps: mean bias midpoint {bias_m:.2e}, jittered {bias:.2e}; rel_mean midpoint {raw_m:.3e}, jittered {raw_j:.3e}; \
             after a 4x4 blur midpoint {blur_m:.3e}, jittered {blur_j:.3e}"
        );
        // Measured (320×180): bias 5.2e-2 / 3.4e-2 at 8 steps, 2.7e-2 / 1.4e-2 at 16; blurred error 0.70 and
        // 0.76 of the midpoint's; the blur takes 70 % of the jittered error.
        assert!(bias < bias_m, "{steps} steps: the jittered mean is off by {bias:.3}, the midpoint's by {bias_m:.3}");
        assert!(blur_j < 0.85 * blur_m, "{steps} steps: blurred jittered {blur_j:.3e} vs midpoint {blur_m:.3e}");
        assert!(blur_j < 0.4 * raw_j, "{steps} steps: a blur removes the jitter's noise ({raw_j:.3e} → {blur_j:.3e})");
    }
}

/// The froxel method against the reference on the built-in scenes, within the error its grid leaves
/// (measured at 320×180 with the default 160×90×64 grid: rel_mean 7.9e-2 paper, 6.6e-2 fence, 1.3e-2
/// sun), and nearer with a finer grid: its error is the grid's, not a bias of the model.
#[test]
fn froxels_approach_the_reference_as_their_grid_refines() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let rel = |a: &Image, b: &Image| mean_abs_error(a, b) / mean(b);
    let froxels = |scene: &Scene, froxel_grid: [u32; 3]| {
        let settings = RenderSettings { method: Method::Froxel, froxel_grid, ..RenderSettings::default() };
        render(scene, &settings).expect("render").image(Aov::Inscatter)
    };
    for (name, bound) in [("paper", 0.10), ("fence", 0.09), ("sun", 0.025)] {
        let mut scene = builtin::desc(name).unwrap().build(&root).unwrap();
        scene.camera.width = 320;
        scene.camera.height = 180;
        let reference = inscatter(&scene, Method::Reference, 256);
        let default = rel(&froxels(&scene, vrsm::froxel::DEFAULT_FROXEL_GRID), &reference);
        eprintln!("{name}: froxel rel_mean {default:.3e}");
        assert!(default <= bound, "{name}: froxel rel_mean {default:.3e} above {bound}");
        if name == "paper" {
            let coarse = rel(&froxels(&scene, [40, 23, 16]), &reference);
            let fine = rel(&froxels(&scene, [320, 180, 128]), &reference);
            eprintln!("{name}: 40x23x16 {coarse:.3e}, 320x180x128 {fine:.3e}");
            assert!(fine < 0.7 * default && default < 0.8 * coarse, "{coarse:.3e} > {default:.3e} > {fine:.3e}");
        }
    }
}

#[test]
fn radial_matches_reference_and_traditional_converges() {
    let scene = paper_small();
    let reference = inscatter(&scene, Method::Reference, 256);
    assert!(mean(&reference) > 0.0, "the paper scene must show in-scatter");
    let radial = inscatter(&scene, Method::Radial, 256);
    let p = psnr(&radial, &reference).unwrap();
    assert!(p >= 35.0, "radial vs reference PSNR {p:.2} dB");
    // PSNR against the peak is dominated by the glow near the light; also bound the mean error.
    let mae = mean_abs_error(&radial, &reference);
    assert!(mae <= 0.02 * mean(&reference), "radial MAE {mae} vs mean {}", mean(&reference));

    let errors: Vec<f64> =
        [64, 256, 1024].iter().map(|&s| mse(&inscatter(&scene, Method::Traditional, s), &reference)).collect();
    assert!(errors[0] > errors[1] && errors[1] > errors[2], "traditional error must shrink with steps: {errors:?}");
}

/// The min-max trees against the reference on the paper scene, the fence and (when its model has been
/// fetched) the dragon; and against the radial method with constant segments, which answers every visible
/// point as the same texels do and changes state at the same texel edges, so the two agree to rounding.
#[test]
fn minmax_matches_reference_and_radial() {
    let dragon = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/stanford-dragon");
    let mut names = vec!["paper", "fence"];
    if dragon.join("dragon.ply.gz").exists() || dragon.join("dragon.ply").exists() {
        names.push("dragon");
    } else {
        eprintln!(
            "minmax_matches_reference_and_radial: no dragon model (scripts/fetch-dragon.sh), paper and fence only"
        );
    }
    for name in names {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        let mut scene = builtin::desc(name).unwrap().build(&root).unwrap();
        scene.camera.width = 160;
        scene.camera.height = 90;
        let reference = inscatter(&scene, Method::Reference, 256);
        let rel = |img: &Image, to: &Image| {
            img.pixels.iter().zip(&to.pixels).map(|(a, b)| (*a - *b).abs().as_dvec3().element_sum() / 3.0).sum::<f64>()
                / img.pixels.len() as f64
                / mean(to)
        };
        let settings = RenderSettings { method: Method::MinMax, steps: 512, ..RenderSettings::default() };
        let out = render(&scene, &settings).unwrap();
        let minmax = out.image(Aov::Inscatter);
        assert!(out.stats.counts.tree_nodes > 0 && out.stats.counts.segments_walked == 0, "{:?}", out.stats.counts);
        assert!(out.stats.summary().contains("minmax"), "{}", out.stats.summary());
        let vs_reference = rel(&minmax, &reference);
        assert!(vs_reference <= 0.02, "{name}: minmax vs reference {vs_reference:.4}");
        let constant = RenderSettings { method: Method::Radial, segment_shape: SegmentShape::Constant, ..settings };
        let radial = render(&scene, &constant).unwrap().image(Aov::Inscatter);
        let vs_radial = rel(&minmax, &radial);
        assert!(vs_radial <= 1e-4, "{name}: minmax vs radial {vs_radial:.2e}");
    }
}

/// Epipolar sampling within 2 % of the reference and close to the radial method it samples, on the paper
/// scene, the fence and (when fetched) the dragon, at 1024 steps and the image's own slice count, walking
/// fewer than a third as many rays as there are pixels.
#[test]
fn epipolar_matches_reference_and_radial() {
    let dragon = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/stanford-dragon");
    let mut names = vec!["paper", "fence"];
    if dragon.join("dragon.ply.gz").exists() || dragon.join("dragon.ply").exists() {
        names.push("dragon");
    }
    for name in names {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        let mut scene = builtin::desc(name).unwrap().build(&root).unwrap();
        scene.camera.width = 480;
        scene.camera.height = 270;
        let reference = inscatter(&scene, Method::Reference, 256);
        let rel = |img: &Image, to: &Image| {
            img.pixels.iter().zip(&to.pixels).map(|(a, b)| (*a - *b).abs().as_dvec3().element_sum() / 3.0).sum::<f64>()
                / img.pixels.len() as f64
                / mean(to)
        };
        let settings = RenderSettings { method: Method::EpipolarSampling, steps: 1024, ..RenderSettings::default() }
            .with_view_spokes(&scene);
        let out = render(&scene, &settings).unwrap();
        let c = out.stats.counts;
        let pixels = (scene.camera.width * scene.camera.height) as u64;
        // Far fewer walks than pixels, even at this small size (at 1080p: about 6 per 100): that is the method.
        assert!(c.epipolar_sources > 0 && c.epipolar_sources + c.direct_pixels < pixels / 3, "{name}: {c:?}");
        assert!(out.stats.summary().contains("epipolar samples walked"), "{}", out.stats.summary());
        let epipolar = out.image(Aov::Inscatter);
        assert!(epipolar.pixels.iter().all(|p| p.is_finite()), "{name}: non-finite pixels");
        let vs_reference = rel(&epipolar, &reference);
        assert!(vs_reference <= 0.02, "{name}: epipolar vs reference {vs_reference:.4}");
        let radial = inscatter(&scene, Method::Radial, 1024);
        let vs_radial = rel(&epipolar, &radial);
        eprintln!("{name}: epipolar vs reference {vs_reference:.2e}, vs radial {vs_radial:.2e}, {c:?}");
        assert!(vs_radial <= 0.01, "{name}: epipolar vs radial {vs_radial:.4}");
    }
}

/// No occluders, no absorption, isotropic phase, thin medium: the in-scatter of a ray is
/// `σ_s I (φ1 - φ0) / (4π h)` over the part of the ray inside the light frustum.
#[test]
fn unoccluded_ray_matches_closed_form_in_every_method() {
    let mut scene = paper_small();
    scene.meshes.clear();
    scene.medium = vrsm::medium::Medium::grey(1e-6, 0.0, 0.0);
    scene.camera.width = 64;
    scene.camera.height = 36;
    let (checked, before_near) = closed_form_checks(&scene);
    assert!(checked > 20, "the view must cross the light frustum ({checked} pixels checked)");
    // A hard spot cone: `LightFrame::contains` includes it, so the bisection finds the cone's interval.
    let mut coned = scene.clone();
    coned.lights[0].as_spot_mut().unwrap().cone = Some(SpotCone { inner_deg: 12.0, outer_deg: 12.0 });
    assert!(closed_form_checks(&coned).0 > 10, "the view must cross the cone");
    // The medium between the light and its near plane is lit: a camera beside the light looking across the
    // space just in front of it, with the near plane pushed beyond everything its rays cross there.
    let l = *scene.lights[0].pose();
    let forward = (l.target - l.position).normalize();
    let side = forward.cross(Vec3::Y).normalize();
    scene.lights[0].as_spot_mut().unwrap().near = 3.0;
    scene.camera.position = l.position + forward * 1.5 + side * 4.0;
    scene.camera.target = l.position + forward * 1.5;
    scene.camera.fov_y_deg = 20.0;
    let (checked, before_near) = {
        let (c, b) = closed_form_checks(&scene);
        (c + checked, b + before_near)
    };
    assert!(before_near > 20, "rays wholly before the near plane must be checked ({before_near} of {checked})");

    // A directional light: σ_s E (t1 − t0) / 4π over the part of the ray inside its box, from inside it and
    // from before its near face (where the light enters, so the clip's near bound shows).
    let mut sun = builtin::desc("sun").unwrap().build(std::path::Path::new(".")).unwrap();
    sun.meshes.clear();
    sun.medium = vrsm::medium::Medium::grey(1e-6, 0.0, 0.0);
    sun.camera.width = 64;
    sun.camera.height = 36;
    assert!(closed_form_checks(&sun).0 > 40, "the view must lie in the sun's box");
    let l = *sun.lights[0].pose();
    let direction = (l.target - l.position).normalize();
    sun.camera.position = l.position - direction * 5.0 + Vec3::new(0.0, 3.0, 0.0);
    sun.camera.target = l.position + direction * 3.0;
    let entering = LightFrame::new(&sun.lights[0]);
    assert!(!entering.contains(sun.camera.position), "the camera is before the near face");
    assert!(closed_form_checks(&sun).0 > 40, "the view must cross the near face");
}

/// Compares every method with the closed form on a grid of pixels of an empty, isotropic, nearly clear
/// scene; returns the pixels checked and how many of them see only medium nearer than the near plane.
fn closed_form_checks(scene: &Scene) -> (u32, u32) {
    let camera = CameraFrame::new(&scene.camera);
    let light = LightFrame::new(&scene.lights[0]);
    let outputs: Vec<(Method, Image)> = [
        (Method::Reference, 256),
        (Method::Radial, 256),
        (Method::MinMax, 256),
        (Method::EpipolarSampling, 256),
        (Method::Traditional, 4096),
    ]
    .iter()
    .map(|&(m, s)| (m, inscatter(scene, m, s)))
    .collect();
    let (mut checked, mut before_near) = (0, 0);
    for py in (0..36).step_by(5) {
        for px in (0..64).step_by(5) {
            let d = camera.pixel_ray(px, py);
            // The frustum interval by bisection on membership, independent of the clipping code.
            let inside = |t: f32| light.contains(camera.position + t * d);
            let samples: Vec<f32> = (0..20000).map(|i| i as f32 * scene.camera.far / 20000.0).collect();
            let Some(first) = samples.iter().position(|&t| inside(t)) else { continue };
            let last = samples.iter().rposition(|&t| inside(t)).unwrap();
            let refine = |mut lo: f32, mut hi: f32, lo_inside: bool| {
                for _ in 0..40 {
                    let mid = 0.5 * (lo + hi);
                    if inside(mid) == lo_inside {
                        lo = mid
                    } else {
                        hi = mid
                    }
                }
                0.5 * (lo + hi)
            };
            let t0 = if first == 0 { 0.0 } else { refine(samples[first - 1], samples[first], false) };
            let t1 = if last + 1 == samples.len() {
                scene.camera.far
            } else {
                refine(samples[last], samples[last + 1], true)
            };
            let closed = if light.kind == vrsm::scene::LightKind::Directional {
                scene.medium.sigma_s / (4.0 * PI) * (t1 - t0) * scene.lights[0].emission()
            } else {
                let to_light = light.position - camera.position;
                let t_c = to_light.dot(d);
                let h = (to_light - t_c * d).length();
                let phi = |t: f32| ((t - t_c) / h).atan();
                scene.medium.sigma_s / (4.0 * PI * h) * (phi(t1) - phi(t0)) * scene.lights[0].emission()
            };
            for (method, image) in &outputs {
                let got = image.get(px, py);
                // The march's steps, and epipolar's interpolation between samples (bend threshold 0.5 %).
                let tol = match method {
                    Method::Traditional => 2e-2,
                    Method::EpipolarSampling => 1e-2,
                    _ => 1e-3,
                };
                assert!(
                    (got - closed).abs().max_element() <= tol * closed.max_element(),
                    "{method:?} pixel {px},{py}: {got} vs closed form {closed}"
                );
            }
            checked += 1;
            let depth = |t: f32| (camera.position + t * d - light.position).dot(light.forward);
            before_near += (depth(t0).max(depth(t1)) < light.near) as u32;
        }
    }
    (checked, before_near)
}

/// A soft spot cone in every method against the reference; and the reference between the hard cones of
/// the inner and the outer angle, pixel by pixel, as the falloff lies between 0 and 1.
#[test]
fn soft_spot_cone_matches_reference_in_every_method() {
    let mut scene = paper_small();
    scene.camera.width = 192;
    scene.camera.height = 108;
    let with_cone = |inner_deg: f32, outer_deg: f32| {
        let mut s = scene.clone();
        s.lights[0].as_spot_mut().unwrap().cone = Some(SpotCone { inner_deg, outer_deg });
        s
    };
    let soft = with_cone(8.0, 16.0);
    let reference = inscatter(&soft, Method::Reference, 256);
    let (inner, outer) = (
        inscatter(&with_cone(8.0, 8.0), Method::Reference, 256),
        inscatter(&with_cone(16.0, 16.0), Method::Reference, 256),
    );
    for ((s, i), o) in reference.pixels.iter().zip(&inner.pixels).zip(&outer.pixels) {
        assert!(s.cmpge(*i * 0.9999).all() && s.cmple(*o * 1.0001).all(), "soft {s} not within [{i}, {o}]");
    }
    assert!(mean(&reference) > 1.2 * mean(&inner) && mean(&reference) < 0.9 * mean(&outer));
    for (method, steps, tolerance) in [
        (Method::Radial, 1024, 0.01),
        (Method::MinMax, 1024, 0.01),
        (Method::EpipolarSampling, 1024, 0.02),
        (Method::Traditional, 1024, 0.02),
    ] {
        let rel = mean_abs_error(&inscatter(&soft, method, steps), &reference) / mean(&reference);
        eprintln!("soft cone: {method:?} rel_mean {rel:.2e}");
        assert!(rel <= tolerance, "{method:?}: mean relative error {rel} against the reference");
    }
}

#[test]
fn a_gltf_spot_light_scene_matches_the_reference_without_fallback() {
    // scenes/spot-import.toml: scenes/spot.gltf (a KHR_lights_punctual spot light with an 8°/16° cone)
    // with a medium, a camera of its own and a pillar in the shaft.
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/spot-import.toml");
    let (_, mut scene) = vrsm::scene::SceneDesc::load(&path).expect("the example imports");
    assert!(scene.lights[0].cone().is_some_and(|c| c.inner_deg < c.outer_deg), "the file's soft cone is used");
    scene.camera.width = 192;
    scene.camera.height = 108;
    let reference = inscatter(&scene, Method::Reference, 256);
    assert!(mean(&reference) > 0.0);
    for method in [Method::Radial, Method::MinMax, Method::EpipolarSampling] {
        let settings = RenderSettings { method, steps: 1024, ..RenderSettings::default() };
        let out = render(&scene, &settings).expect("render");
        assert_eq!((out.stats.method, out.stats.fallback.as_deref()), (method, None));
        if let Some(segments) = &out.stats.segments {
            assert_eq!(segments.fallback_pixels, 0, "{method:?}");
        }
        let rel = mean_abs_error(&out.image(Aov::Inscatter), &reference) / mean(&reference);
        eprintln!("glTF spot: {method:?} rel_mean {rel:.2e}");
        assert!(rel <= 0.02, "{method:?}: mean relative error {rel} against the reference");
    }
}

#[test]
fn a_coloured_medium_is_three_grey_ones() {
    let mut scene = paper_small();
    scene.camera.width = 192;
    scene.camera.height = 108;
    scene.medium.sigma_s = Vec3::new(0.09, 0.06, 0.03);
    scene.medium.sigma_a = Vec3::new(0.0, 0.01, 0.04);
    scene.lights[0].as_spot_mut().unwrap().cone = Some(SpotCone { inner_deg: 10.0, outer_deg: 18.0 });
    let grey = |c: usize| {
        let mut s = scene.clone();
        s.medium = vrsm::medium::Medium::grey(scene.medium.sigma_s[c], scene.medium.sigma_a[c], scene.medium.g);
        s
    };
    let reference = inscatter(&scene, Method::Reference, 256);
    for c in 0..3 {
        let channel = inscatter(&grey(c), Method::Reference, 256);
        assert!(reference.pixels.iter().zip(&channel.pixels).all(|(a, b)| a[c] == b[c]), "reference channel {c}");
    }
    // Blue scatters least and is absorbed most: the shafts are reddish.
    let sum = reference.pixels.iter().fold(Vec3::ZERO, |acc, p| acc + *p);
    assert!(sum.x > 1.5 * sum.z, "{sum}");
    for (method, tolerance) in
        [(Method::Radial, 0.01), (Method::MinMax, 0.01), (Method::EpipolarSampling, 0.02), (Method::Traditional, 0.02)]
    {
        let coloured = inscatter(&scene, method, 1024);
        // Each channel as its grey medium renders it (epipolar chooses its samples on the channels' sum, so
        // only it differs).
        if method != Method::EpipolarSampling {
            for c in 0..3 {
                let channel = inscatter(&grey(c), method, 1024);
                let same =
                    coloured.pixels.iter().zip(&channel.pixels).all(|(a, b)| (a[c] - b[c]).abs() <= 1e-6 * b[c].abs());
                assert!(same, "{method:?}: channel {c} differs from its grey render");
            }
        }
        for c in 0..3 {
            let channel_of = |image: &Image| Image {
                pixels: image.pixels.iter().map(|p| Vec3::splat(p[c])).collect(),
                ..image.clone()
            };
            let (got, want) = (channel_of(&coloured), channel_of(&reference));
            let rel = mean_abs_error(&got, &want) / mean(&want);
            eprintln!("coloured medium: {method:?} channel {c} rel_mean {rel:.2e}");
            assert!(rel <= tolerance, "{method:?}: channel {c} mean relative error {rel} against the reference");
        }
    }
}

#[test]
fn a_camera_in_the_light_plane_is_rendered_by_the_radial_method() {
    let mut scene = paper_small();
    scene.camera.width = 192;
    scene.camera.height = 108;
    let l = scene.lights[0].pose();
    let forward = (l.target - l.position).normalize();
    let side = forward.cross(Vec3::Y).normalize();
    // In the plane through the light perpendicular to its axis (w_E = 0 up to rounding), looking at the
    // shaft; with a soft spot cone too.
    scene.camera.position = l.position + side * 4.0;
    scene.camera.target = l.target;
    let frame = LightFrame::new(&scene.lights[0]);
    let epi = vrsm::geometry::spoke_geometry::SpokeGeometry::new(scene.camera.position, &frame);
    assert!(epi.eye_clip.w.abs() < 1e-4, "w_E = {}", epi.eye_clip.w);
    let tilted = LightFrame::for_spokes(&scene.lights[0], scene.camera.position);
    assert!(tilted.is_tilted() && !frame.is_tilted());
    assert!(vrsm::geometry::spoke_geometry::SpokeGeometry::new(scene.camera.position, &tilted)
        .degeneracy(&tilted)
        .is_none());
    for cone in [None, Some(SpotCone { inner_deg: 8.0, outer_deg: 16.0 })] {
        scene.lights[0].as_spot_mut().unwrap().cone = cone;
        let reference = inscatter(&scene, Method::Reference, 256);
        assert!(mean(&reference) > 0.0);
        for method in [Method::Radial, Method::MinMax, Method::EpipolarSampling] {
            let settings = RenderSettings { method, steps: 1024, ..RenderSettings::default() };
            let out = render(&scene, &settings).unwrap();
            assert_eq!((out.stats.method, out.stats.fallback.as_deref()), (method, None), "no fallback");
            let rel = mean_abs_error(&out.image(Aov::Inscatter), &reference) / mean(&reference);
            eprintln!("camera in the light's plane, cone {cone:?}: {method:?} rel_mean {rel:.2e}");
            assert!(rel <= 0.02, "{method:?} (cone {cone:?}): mean relative error {rel} against the reference");
            assert!(out.image(Aov::Combined).pixels.iter().all(|p| p.is_finite()));
        }
    }
}

/// The two-light example at 192×108.
fn two_lights() -> Scene {
    let scene = example_scene("two-lights.toml");
    assert_eq!(scene.lights.len(), 2);
    scene
}

/// An example scene of `scenes/` at 192×108.
fn example_scene(file: &str) -> Scene {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes").join(file);
    let (_, mut scene) = vrsm::scene::SceneDesc::load(&path).unwrap_or_else(|e| panic!("scenes/{file}: {e:#}"));
    scene.camera.width = 192;
    scene.camera.height = 108;
    scene
}

#[test]
fn several_lights_add_up_and_match_the_reference() {
    let scene = two_lights();
    let alone = |k: usize| Scene { lights: vec![scene.lights[k].clone()], ..scene.clone() };
    for method in [Method::Reference, Method::Radial, Method::Traditional] {
        let settings = RenderSettings { method, steps: 256, ..RenderSettings::default() };
        let both = render(&scene, &settings).unwrap();
        let (a, b) = (render(&alone(0), &settings).unwrap(), render(&alone(1), &settings).unwrap());
        for aov in [Aov::Inscatter, Aov::Surface] {
            let (both, a, b) = (both.image(aov), a.image(aov), b.image(aov));
            let sum_matches = both
                .pixels
                .iter()
                .zip(a.pixels.iter().zip(&b.pixels))
                .all(|(s, (x, y))| (*s - (*x + *y)).abs().max_element() <= 1e-6 * (1.0 + s.max_element()));
            assert!(sum_matches, "{method:?} {aov:?}: two lights are not the sum of each alone");
            assert!(mean(&a) > 0.0 && mean(&b) > 0.0, "{method:?} {aov:?}: both lights show");
        }
        assert_eq!(both.stats.lights.len(), 2);
        assert_eq!(both.stats.counts.reads(256), a.stats.counts.reads(256) + b.stats.counts.reads(256));
        assert!(both.stats.summary().contains("light 1:"), "{}", both.stats.summary());
    }
    let reference = inscatter(&scene, Method::Reference, 256);
    for method in [Method::Radial, Method::MinMax, Method::EpipolarSampling] {
        matches_reference("two lights", &scene, method, &reference);
    }
}

/// `method` on `scene` at 1024 steps: no fallback, and within 2 % `rel_mean` of `reference` (printed as
/// `name`'s). Returns the render.
fn matches_reference(name: &str, scene: &Scene, method: Method, reference: &Image) -> vrsm::stats::RenderOutput {
    let out = render(scene, &RenderSettings { method, steps: 1024, ..RenderSettings::default() }).unwrap();
    assert_eq!((out.stats.method, out.stats.fallback.as_deref()), (method, None));
    assert!(out.stats.lights.iter().all(|l| l.method == method && l.fallback.is_none()));
    let rel = mean_abs_error(&out.image(Aov::Inscatter), reference) / mean(reference);
    eprintln!("{name}: {method:?} rel_mean {rel:.2e}");
    assert!(rel <= 0.02, "{name}, {method:?}: mean relative error {rel} against the reference");
    out
}

/// The paper scene with the light's near plane at 4, which cuts the cuboid with the hole (it begins at depth
/// 3.1): the part beyond the plane casts its shadow as in the reference (the front map's cap, see
/// shadow_map.rs), so every method stays within 1 % of the reference. Without the cap they were 26 % too
/// bright.
///
/// The same for a directional light whose box's near face runs through the cuboid.
#[test]
fn a_solid_cut_by_the_near_plane_casts_its_shadow_in_every_method() {
    let mut spot = paper_small();
    spot.lights[0].as_spot_mut().unwrap().near = 4.0;
    let mut sun = paper_small();
    sun.lights[0] = placements::directional_light_cutting_the_cuboid(&spot.lights[0]);
    for (name, scene) in [("near plane at 4", spot), ("near face through the cuboid", sun)] {
        let reference = inscatter(&scene, Method::Reference, 256);
        for method in [Method::Radial, Method::MinMax, Method::EpipolarSampling, Method::Traditional] {
            let out = render(&scene, &RenderSettings { method, steps: 1024, ..RenderSettings::default() }).unwrap();
            assert_eq!((out.stats.method, out.stats.fallback.as_deref()), (method, None));
            let rel = vrsm::metrics::rel_mean(&out.image(Aov::Inscatter), &reference).unwrap();
            eprintln!("{name}: {method:?} rel_mean {rel:.2e}");
            assert!(rel <= 0.01, "{name}, {method:?}: rel_mean {rel:.2e} against the reference");
        }
    }
}

/// A spot light with a range (glTF's `range`): no light farther than 11 from it, a sphere that cuts the pool
/// on the ground round and the shafts short of the far plane. Every method matches the reference, and the
/// surface light stops at the sphere: every lit surface point is within the range, and the range darkens
/// surface pixels that the light without it reaches.
#[test]
fn a_spot_light_range_is_a_sphere_in_every_method() {
    let mut scene = paper_small();
    scene.lights[0].as_spot_mut().unwrap().range = Some(11.0);
    let reference = inscatter(&scene, Method::Reference, 256);
    let unbounded = inscatter(&paper_small(), Method::Reference, 256);
    let cut = mean(&reference) / mean(&unbounded);
    assert!(cut > 0.2 && cut < 0.95, "the range should cut part of the shafts: {cut:.3} of the light left");
    for method in [Method::Radial, Method::MinMax, Method::EpipolarSampling, Method::Traditional] {
        matches_reference("range 11", &scene, method, &reference);
    }
    // The surface: a pixel lit with the range hits a point within it (its ray's surface point, from the
    // camera's distance buffer); some pixels lit without the range are dark with it.
    let settings = RenderSettings { method: Method::Radial, ..RenderSettings::default() };
    let with = render(&scene, &settings).unwrap();
    let without = render(&paper_small(), &settings).unwrap();
    let (lit_with, lit_without) = (with.image(Aov::Surface), without.image(Aov::Surface));
    let camera = CameraFrame::new(&scene.camera);
    let light = scene.lights[0].pose().position;
    let bvh = vrsm::bvh::Bvh::new(scene.triangles());
    let (mut darkened, mut lit) = (0, 0);
    for (i, (a, b)) in lit_with.pixels.iter().zip(&lit_without.pixels).enumerate() {
        let (x, y) = ((i as u32) % camera.width, (i as u32) / camera.width);
        let dir = camera.pixel_ray(x, y);
        let Some(hit) = bvh.closest_hit(camera.position, dir, 0.0, camera.far) else { continue };
        let distance = (camera.position + hit.t * dir - light).length();
        if a.max_element() > 1e-6 {
            lit += 1;
            assert!(distance <= 11.0 + 0.05, "pixel {x},{y} lit at distance {distance} from the light");
        }
        darkened += (b.max_element() > 1e-3 && a.max_element() == 0.0) as u32;
    }
    assert!(lit > 100 && darkened > 100, "{lit} lit, {darkened} darkened by the range");
}

/// The `sun` scene (a directional light through a colonnade) at 192×108: every method within 2 % of the
/// reference at 1024 steps, the spoke methods with no fallback. They march only the rays that look at the
/// sun itself, whose images lie within a few radial texels of the epipole (`near_epipole`).
#[test]
fn a_directional_light_matches_the_reference_in_every_method() {
    let mut scene = builtin::desc("sun").unwrap().build(std::path::Path::new(".")).unwrap();
    assert_eq!(scene.lights[0].kind(), vrsm::scene::LightKind::Directional);
    scene.camera.width = 192;
    scene.camera.height = 108;
    let reference = inscatter(&scene, Method::Reference, 256);
    assert!(mean(&reference) > 0.0, "the sun's shafts must show");
    for method in [Method::Radial, Method::MinMax, Method::EpipolarSampling, Method::Traditional] {
        let out = matches_reference("sun", &scene, method, &reference);
        if method != Method::Traditional {
            let marched = out.stats.counts.rays_marched as f64 / (192.0 * 108.0);
            eprintln!("sun: {method:?} marched {:.2} % of the pixels", 100.0 * marched);
            assert!(marched > 0.0 && marched < 0.01, "{method:?}: {marched} of the pixels marched");
        }
    }
}

/// A directional light's box far away from the camera: the camera's points lie thousands of units before
/// its near face, where the light path is very negative and its transmittance would overflow; the images
/// are finite, and dark where the box is not seen.
#[test]
fn a_far_directional_box_renders_finite() {
    let mut scene = builtin::desc("sun").unwrap().build(std::path::Path::new(".")).unwrap();
    scene.camera.width = 64;
    scene.camera.height = 36;
    let shift = Vec3::new(4000.0, 0.0, -3000.0);
    scene.lights[0].pose_mut().position += shift;
    scene.lights[0].pose_mut().target += shift;
    for method in [Method::Reference, Method::Traditional, Method::Radial, Method::MinMax, Method::EpipolarSampling] {
        let out = render(&scene, &RenderSettings { method, ..RenderSettings::default() }).unwrap();
        for aov in [Aov::Combined, Aov::Inscatter, Aov::Surface] {
            assert!(out.image(aov).pixels.iter().all(|p| p.is_finite()), "{method:?} {aov:?}");
        }
        assert_eq!(mean(&out.image(Aov::Combined)), 0.0, "{method:?}: the box is out of view");
    }
}

/// The lights example: two spot lights and a low sun at 192×108.
fn spots_and_sun() -> Scene {
    let scene = example_scene("spots-and-sun.toml");
    assert_eq!(
        scene.lights.iter().map(|l| l.kind() == vrsm::scene::LightKind::Directional).collect::<Vec<_>>(),
        [false, false, true]
    );
    scene
}

/// Two spot lights and a directional light: the sum of each alone, and within 2 % of the reference in
/// every spoke method with no fallback.
#[test]
fn spot_lights_and_a_directional_light_add_up_and_match_the_reference() {
    let scene = spots_and_sun();
    let settings = RenderSettings { steps: 1024, ..RenderSettings::default() };
    let all = render(&scene, &settings).unwrap().image(Aov::Inscatter);
    let sum = (0..3)
        .map(|k| render(&Scene { lights: vec![scene.lights[k].clone()], ..scene.clone() }, &settings).unwrap())
        .fold(vec![Vec3::ZERO; all.pixels.len()], |acc, out| {
            acc.iter().zip(&out.image(Aov::Inscatter).pixels).map(|(a, b)| *a + *b).collect()
        });
    assert!(all.pixels.iter().zip(&sum).all(|(a, b)| (*a - *b).abs().max_element() <= 1e-6 * (1.0 + a.max_element())));
    let reference = inscatter(&scene, Method::Reference, 256);
    for method in [Method::Radial, Method::MinMax, Method::EpipolarSampling] {
        matches_reference("spots and sun", &scene, method, &reference);
    }
}

#[test]
fn a_camera_in_one_lights_plane_among_several_is_walked() {
    let mut scene = two_lights();
    // The camera in the second light's plane: that light's maps are tilted, the first's are not.
    let l = scene.lights[1].pose();
    let side = (l.target - l.position).normalize().cross(Vec3::Y).normalize();
    scene.camera.position = l.position - side * 5.0;
    scene.camera.target = Vec3::new(-1.0, 1.0, 0.5);
    assert!(LightFrame::for_spokes(&scene.lights[1], scene.camera.position).is_tilted());
    assert!(!LightFrame::for_spokes(&scene.lights[0], scene.camera.position).is_tilted());
    let reference = inscatter(&scene, Method::Reference, 256);
    let out = render(&scene, &RenderSettings { steps: 1024, ..RenderSettings::default() }).unwrap();
    assert!(out.stats.fallback.is_none() && out.stats.lights.iter().all(|l| l.method == Method::Radial));
    let rel = mean_abs_error(&out.image(Aov::Inscatter), &reference) / mean(&reference);
    eprintln!("two lights, camera in the second's plane: radial rel_mean {rel:.2e}");
    assert!(rel <= 0.02, "mean relative error {rel} against the reference");
}

#[test]
fn camera_at_the_light_falls_back_and_says_so() {
    let mut scene = paper_small();
    scene.camera.position = scene.lights[0].pose().position;
    let out = render(&scene, &RenderSettings::default()).unwrap();
    assert_eq!(out.stats.method, Method::Traditional);
    assert!(out.stats.fallback.as_deref().unwrap_or_default().contains("at the light"));
    assert!(out.stats.summary().contains("FALLBACK"));
    assert!(out.image(Aov::Combined).pixels.iter().all(|p| p.is_finite()));
}

#[test]
fn paper_integrator_and_drop_overflow_render_finite_images() {
    let scene = paper_small();
    let settings = RenderSettings {
        integrator: vrsm::Integrator::Paper,
        overflow: vrsm::Overflow::Drop,
        segment_storage: SegmentStorage::Fixed,
        max_segments: 4,
        ..RenderSettings::default()
    };
    let out = render(&scene, &settings).unwrap();
    let seg = out.stats.segments.clone().unwrap();
    assert!(seg.capped_spokes > 0 && seg.fallback_pixels == 0, "{seg:?}");
    let image = out.image(Aov::Inscatter);
    assert!(image.pixels.iter().all(|p| p.is_finite()) && mean(&image) > 0.0);
    // With marching on overflow the same cap gives the uncapped answer where the spoke overflowed.
    let fixed = RenderSettings { segment_storage: SegmentStorage::Fixed, max_segments: 4, ..RenderSettings::default() };
    let marched = render(&scene, &fixed).unwrap();
    assert!(marched.stats.segments.unwrap().fallback_pixels > 0);
}

/// The picket fence needs far more than 32 segments on many spokes. With adaptive storage (the default)
/// every spoke stores them all: no spoke is capped, no pixel is marched, and the radial in-scatter is
/// within 2 % mean error of the reference. In the paper's fixed storage (32 per spoke) the overflowing
/// spokes are marched, so the image still matches, while the paper's `--overflow drop` loses light.
#[test]
fn fence_overflows_without_artifacts() {
    let mut scene = builtin::desc("fence").unwrap().build(std::path::Path::new(".")).unwrap();
    scene.camera.width = 160;
    scene.camera.height = 90;
    let reference = inscatter(&scene, Method::Reference, 256);
    let err = |img: &Image| {
        img.pixels
            .iter()
            .zip(&reference.pixels)
            .map(|(a, b)| (*a - *b).abs().as_dvec3().element_sum() / 3.0)
            .sum::<f64>()
            / img.pixels.len() as f64
            / mean(&reference)
    };
    let adaptive = render(&scene, &RenderSettings::default()).unwrap();
    let seg = adaptive.stats.segments.clone().unwrap();
    assert!(seg.segments_max > 32 && seg.capped_spokes == 0 && seg.fallback_pixels == 0, "{seg:?}");
    let adaptive_err = err(&adaptive.image(Aov::Inscatter));
    assert!(adaptive_err <= 0.02, "adaptive radial: relative error {adaptive_err:.4}");

    // The paper's mode: constant segments, at most 32 per spoke.
    let fixed = RenderSettings {
        segment_shape: SegmentShape::Constant,
        segment_storage: SegmentStorage::Fixed,
        ..RenderSettings::default()
    };
    let out = render(&scene, &fixed).unwrap();
    let seg = out.stats.segments.clone().unwrap();
    assert!(seg.segments_max > 32 && seg.capped_spokes > 0 && seg.fallback_pixels > 0, "{seg:?}");
    let marched = err(&out.image(Aov::Inscatter));
    assert!(marched <= 0.05, "radial with overflow marching: relative error {marched:.4}");
    let dropped = render(&scene, &RenderSettings { overflow: vrsm::Overflow::Drop, ..fixed }).unwrap();
    let dropped_err = err(&dropped.image(Aov::Inscatter));
    assert!(
        dropped_err > 2.0 * marched,
        "dropping overflowing segments should visibly lose light: {dropped_err:.4} vs {marched:.4}"
    );
}

/// A segment budget smaller than the view needs: the spokes beyond it fall back to the march (so the image
/// stays right) and the statistics say how many spokes and pixels.
#[test]
fn spokes_beyond_the_segment_budget_fall_back_and_are_counted() {
    let mut scene = builtin::desc("fence").unwrap().build(std::path::Path::new(".")).unwrap();
    scene.camera.width = 160;
    scene.camera.height = 90;
    // 1 MiB = 131072 constant segments; 8192 spokes × 1024 steps of the fence need more (and 87381
    // two-angle segments are not enough either at 16384 spokes).
    for (shape, spokes) in [(SegmentShape::Constant, 8192), (SegmentShape::TwoAngle, 16384)] {
        budget_overflow(
            &scene,
            RenderSettings {
                steps: 1024,
                spokes,
                segment_shape: shape,
                segment_budget_mib: 1,
                ..RenderSettings::default()
            },
        );
    }
}

fn budget_overflow(scene: &Scene, tight: RenderSettings) {
    let out = render(scene, &tight).unwrap();
    let seg = out.stats.segments.clone().unwrap();
    let all = render(scene, &RenderSettings { segment_budget_mib: 128, ..tight }).unwrap();
    let all_seg = all.stats.segments.clone().unwrap();
    assert!(all_seg.bytes > 1 << 20 && all_seg.capped_spokes == 0, "{all_seg:?}");
    assert!(seg.capped_spokes > 0 && seg.fallback_pixels > 0 && seg.bytes <= 1 << 20, "{seg:?}");
    assert!(out.stats.summary().contains("capped"), "{}", out.stats.summary());
    let (a, b) = (out.image(Aov::Inscatter), all.image(Aov::Inscatter));
    assert!((mean(&a) - mean(&b)).abs() <= 0.03 * mean(&b), "{} vs {}", mean(&a), mean(&b));
}

/// Open meshes have no inside: drawn into both shadow maps, they give no slack, and the radial method
/// still matches the reference around a free-standing quad in the shaft.
#[test]
fn open_mesh_occluder_matches_reference() {
    let mut desc = builtin::desc("paper").unwrap();
    desc.meshes.truncate(1);
    desc.meshes.push(vrsm::scene::MeshDesc {
        name: Some("sheet".into()),
        shape: vrsm::scene::Shape::Plane,
        size: Some(vec![1.5, 1.5]),
        hole: None,
        path: None,
        fit: None,
        position: [-3.5, 2.8, 0.0],
        rotation_deg: [0.0, 0.0, -60.0],
        scale: [1.0, 1.0, 1.0],
        albedo: [0.8, 0.8, 0.8],
        closed: None,
    });
    let mut scene = desc.build(std::path::Path::new(".")).unwrap();
    assert!(!scene.meshes[1].closed);
    scene.camera.width = 160;
    scene.camera.height = 90;
    let reference = inscatter(&scene, Method::Reference, 256);
    let radial = inscatter(&scene, Method::Radial, 256);
    let err = radial
        .pixels
        .iter()
        .zip(&reference.pixels)
        .map(|(a, b)| (*a - *b).abs().as_dvec3().element_sum() / 3.0)
        .sum::<f64>()
        / radial.pixels.len() as f64
        / mean(&reference);
    assert!(err <= 0.03, "open sheet: relative error {err:.4}");
    // The sheet really casts a shadow (the test would be vacuous otherwise).
    let mut no_sheet = scene.clone();
    no_sheet.meshes.truncate(1);
    assert!(mean(&inscatter(&no_sheet, Method::Reference, 256)) > 1.01 * mean(&reference));
}

#[test]
fn camera_inside_a_solid_is_reported() {
    let mut scene = paper_small();
    let cube = scene.meshes.iter().find(|m| m.name == "cube").unwrap();
    let centre = cube.triangles.iter().flatten().fold(Vec3::ZERO, |a, v| a + *v) / (cube.triangles.len() * 3) as f32;
    scene.camera.position = centre;
    scene.camera.target = centre + Vec3::X;
    let out = render(&scene, &RenderSettings::default()).unwrap();
    assert!(
        out.stats.summary().contains("WARNING: the camera is inside the closed mesh 'cube'"),
        "{}",
        out.stats.summary()
    );
    assert!(paper_small().warnings().is_empty());
}
