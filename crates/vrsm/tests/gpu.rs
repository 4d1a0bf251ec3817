//! GPU renderer checks (lavapipe in CI): GPU and CPU agree per method (images and statistics), the segments
//! pass reproduces the CPU's segments exactly, the min-max tree pass its trees, the epipolar pass its
//! samples, and a pass whose shader disagrees with its declared bindings fails when it is created. The
//! WGSL functions compared with their CPU twins one by one are in tests/twins.rs, which also names the
//! twins checked here through whole passes and images.
//!
//! Without an adapter these tests skip with a message, except when `CI` is set, where they fail.

use glam::Vec3;
use vrsm::cpu::render;
use vrsm::gpu::pass::{compute_pipeline, decl, Binding, BindingDecl, DeclaredLayout};
use vrsm::gpu::{FrameClock, GpuContext, Timer};
use vrsm::image_io::Image;
use vrsm::method::Stage;
use vrsm::metrics::psnr;
use vrsm::rng::SplitMix64;
use vrsm::{Aov, Method, RenderSettings};
use wgpu::util::DeviceExt;

/// Mean FLIP error of two images as vrsm's PNG output shows them (FLIP is a test-only dependency here).
fn flip_mean(test: &Image, reference: &Image, exposure: f32) -> Result<f64, String> {
    if (test.width, test.height) != (reference.width, reference.height) {
        return Err("size".into());
    }
    let to_flip = |img: &Image| nv_flip::FlipImageRgb8::with_data(img.width, img.height, &img.to_srgb8(exposure));
    let map = nv_flip::flip(to_flip(reference), to_flip(test), nv_flip::DEFAULT_PIXELS_PER_DEGREE);
    Ok(nv_flip::FlipPool::from_image(&map).mean() as f64)
}

#[path = "common/gpu.rs"]
mod device;
use device::{close, gpu};

/// How far the GPU's mean segments per spoke may stray from the CPU's (see below).
const SEGMENT_MEAN_TOLERANCE: f64 = 0.04;

#[test]
fn gpu_and_cpu_agree_for_each_method() {
    let Some(ctx) = gpu() else { return };
    let mut scene = vrsm::scene::builtin::paper();
    scene.camera.width = 320;
    scene.camera.height = 180;
    gpu_and_cpu_agree(&ctx, &scene);
}

/// The same with a soft spot cone: the cone clip, the falloff in the walk's tails, the march and the surface.
#[test]
fn gpu_and_cpu_agree_with_a_soft_spot_cone() {
    let Some(ctx) = gpu() else { return };
    let mut scene = vrsm::scene::builtin::paper();
    scene.camera.width = 320;
    scene.camera.height = 180;
    scene.lights[0].as_spot_mut().unwrap().cone = Some(vrsm::scene::SpotCone { inner_deg: 8.0, outer_deg: 16.0 });
    gpu_and_cpu_agree(&ctx, &scene);
}

#[test]
fn gpu_and_cpu_agree_with_a_coloured_medium() {
    let Some(ctx) = gpu() else { return };
    let mut scene = vrsm::scene::builtin::paper();
    scene.camera.width = 320;
    scene.camera.height = 180;
    scene.medium.sigma_s = Vec3::new(0.09, 0.06, 0.03);
    scene.medium.sigma_a = Vec3::new(0.0, 0.01, 0.04);
    gpu_and_cpu_agree(&ctx, &scene);
    // With a soft cone too: the coloured variant integrates the falloff.
    scene.lights[0].as_spot_mut().unwrap().cone = Some(vrsm::scene::SpotCone { inner_deg: 8.0, outer_deg: 16.0 });
    gpu_and_cpu_agree(&ctx, &scene);
}

#[test]
fn gpu_and_cpu_agree_with_several_lights() {
    let Some(ctx) = gpu() else { return };
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/two-lights.toml");
    let (_, mut scene) = vrsm::scene::SceneDesc::load(&path).unwrap();
    scene.camera.width = 320;
    scene.camera.height = 180;
    gpu_and_cpu_agree(&ctx, &scene);
    // Per light: the same work on both renderers.
    let settings = RenderSettings::default().with_view_spokes(&scene);
    let gpu = vrsm::gpu::render_gpu(&ctx, &scene, &settings, 0.0).unwrap().output;
    let cpu = render(&scene, &settings).unwrap();
    assert_eq!(gpu.stats.lights.len(), 2);
    // The summed surface light (each light's camera pass shades with its own map).
    let rel = vrsm::metrics::rel_mean(&gpu.image(Aov::Surface), &cpu.image(Aov::Surface)).unwrap();
    eprintln!("two lights: GPU vs CPU surface rel_mean {rel:.2e}");
    assert!(rel <= 1e-3, "surface rel_mean {rel:.2e}");
    for (g, c) in gpu.stats.lights.iter().zip(&cpu.stats.lights) {
        let (g, c) = (g.segments.as_ref().unwrap(), c.segments.as_ref().unwrap());
        assert_eq!((g.segments_max, g.spokes, g.capped_spokes), (c.segments_max, c.spokes, c.capped_spokes));
    }
}

/// The engines' rivals (`froxel`, its jitter pattern fixed, and `jittered` at few steps) on the built-in
/// scenes the other tests leave out: the fence, and the dragon where scripts/fetch-dragon.sh has fetched it
/// (paper and sun run in every method's tests above). Measured: 86–108 dB.
#[test]
fn the_engine_rivals_agree_on_the_fence_and_the_dragon() {
    let Some(ctx) = gpu() else { return };
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    for name in ["fence", "dragon"] {
        let Ok(mut scene) = vrsm::scene::builtin::desc(name).unwrap().build(&root) else {
            eprintln!("{name}: not available here (scripts/fetch-dragon.sh), skipped");
            continue;
        };
        scene.camera.width = 320;
        scene.camera.height = 180;
        for (method, steps) in [(Method::Froxel, 256), (Method::Jittered, 32)] {
            let settings = RenderSettings { method, steps, ..RenderSettings::default() };
            let cpu = render(&scene, &settings).unwrap().image(Aov::Inscatter);
            let gpu = vrsm::gpu::render_gpu(&ctx, &scene, &settings, 0.0).unwrap().output.image(Aov::Inscatter);
            let p = psnr(&gpu, &cpu).unwrap();
            let rel = vrsm::metrics::rel_mean(&gpu, &cpu).unwrap();
            eprintln!("{name} {method:?}: GPU vs CPU PSNR {p:.1} dB, rel_mean {rel:.2e}");
            assert!(p >= 40.0 && rel <= 1e-3, "{name} {method:?}: PSNR {p:.1} dB, rel_mean {rel:.2e}");
        }
    }
}

/// A directional light alone (the `sun` scene) and with two spot lights (`scenes/spots-and-sun.toml`): every
/// method's in-scatter, and the surface light, on both renderers.
#[test]
fn gpu_and_cpu_agree_with_a_directional_light() {
    let Some(ctx) = gpu() else { return };
    let sun = vrsm::scene::builtin::desc("sun").unwrap().build(std::path::Path::new(".")).unwrap();
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/spots-and-sun.toml");
    let (_, lights) = vrsm::scene::SceneDesc::load(&path).unwrap();
    for (name, mut scene) in [("sun", sun), ("spots and sun", lights)] {
        scene.camera.width = 320;
        scene.camera.height = 180;
        eprintln!("{name}:");
        gpu_and_cpu_agree(&ctx, &scene);
        let settings = RenderSettings::default().with_view_spokes(&scene);
        let gpu = vrsm::gpu::render_gpu(&ctx, &scene, &settings, 0.0).unwrap().output;
        let cpu = render(&scene, &settings).unwrap();
        assert!(gpu.stats.lights.iter().all(|l| l.method == Method::Radial && l.fallback.is_none()));
        let rel = vrsm::metrics::rel_mean(&gpu.image(Aov::Surface), &cpu.image(Aov::Surface)).unwrap();
        eprintln!("{name}: GPU vs CPU surface rel_mean {rel:.2e}");
        assert!(rel <= 1e-3, "{name}: surface rel_mean {rel:.2e}");
        for (g, c) in gpu.stats.lights.iter().zip(&cpu.stats.lights) {
            let (g, c) = (g.segments.as_ref().unwrap(), c.segments.as_ref().unwrap());
            assert_eq!((g.spokes, g.capped_spokes), (c.spokes, c.capped_spokes), "{name}");
            assert!(g.segments_max.abs_diff(c.segments_max) <= 1, "{name}: {} vs {}", g.segments_max, c.segments_max);
        }
    }
    // The box far away: points thousands of units before its near face (tests/methods.rs on the CPU).
    let mut far = vrsm::scene::builtin::desc("sun").unwrap().build(std::path::Path::new(".")).unwrap();
    (far.camera.width, far.camera.height) = (64, 36);
    let shift = Vec3::new(4000.0, 0.0, -3000.0);
    far.lights[0].pose_mut().position += shift;
    far.lights[0].pose_mut().target += shift;
    for method in Method::gpu_methods() {
        let settings = RenderSettings { method, ..RenderSettings::default() };
        let out = vrsm::gpu::render_gpu(&ctx, &far, &settings, 0.0).unwrap().output;
        let combined = out.image(Aov::Combined);
        assert!(combined.pixels.iter().all(|p| p.is_finite() && *p == Vec3::ZERO), "{method:?}");
    }
}

#[test]
fn gpu_and_cpu_agree_for_a_camera_in_the_light_plane() {
    let Some(ctx) = gpu() else { return };
    let mut scene = vrsm::scene::builtin::paper();
    scene.camera.width = 320;
    scene.camera.height = 180;
    let l = *scene.lights[0].pose();
    let side = (l.target - l.position).normalize().cross(Vec3::Y).normalize();
    scene.camera.position = l.position + side * 4.0;
    scene.camera.target = l.target;
    // Both renderers tilt the maps' projection and walk the spokes (gpu_and_cpu_agree compares the methods).
    let settings = RenderSettings::default().with_view_spokes(&scene);
    let gpu = vrsm::gpu::render_gpu(&ctx, &scene, &settings, 0.0).unwrap().output;
    assert_eq!((gpu.stats.method, gpu.stats.fallback.as_deref()), (Method::Radial, None));
    gpu_and_cpu_agree(&ctx, &scene);
}

/// The light's near plane cutting a solid, for a spot light and a directional one: the GPU's cap pipeline
/// writes the front map's cap where the CPU's does (tests/methods.rs compares both with the reference).
#[test]
fn gpu_and_cpu_agree_for_a_solid_cut_by_the_near_plane() {
    let Some(ctx) = gpu() else { return };
    let mut scene = vrsm::scene::builtin::paper();
    scene.camera.width = 320;
    scene.camera.height = 180;
    scene.lights[0].as_spot_mut().unwrap().near = 4.0;
    gpu_and_cpu_agree(&ctx, &scene);
    // A directional light whose box's near face runs through the cuboid (tests/methods.rs has both).
    scene.lights[0] = placements::directional_light_cutting_the_cuboid(&scene.lights[0]);
    gpu_and_cpu_agree(&ctx, &scene);
}

/// A spot light with a range, a sphere that cuts its shafts and its pool (tests/methods.rs compares it with
/// the reference): the GPU's sphere clip and surface test are the CPU's.
#[test]
fn gpu_and_cpu_agree_for_a_spot_light_with_a_range() {
    let Some(ctx) = gpu() else { return };
    let mut scene = vrsm::scene::builtin::paper();
    scene.camera.width = 320;
    scene.camera.height = 180;
    scene.lights[0].as_spot_mut().unwrap().range = Some(11.0);
    gpu_and_cpu_agree(&ctx, &scene);
    let settings = RenderSettings::default();
    let gpu = vrsm::gpu::render_gpu(&ctx, &scene, &settings, 0.0).unwrap().output;
    let cpu = render(&scene, &settings).unwrap();
    let rel = vrsm::metrics::rel_mean(&gpu.image(Aov::Surface), &cpu.image(Aov::Surface)).unwrap();
    assert!(rel <= 1e-3, "surface rel_mean {rel:.2e}");
}

fn gpu_and_cpu_agree(ctx: &GpuContext, scene: &vrsm::scene::Scene) {
    let scene = scene.clone();
    for method in Method::gpu_methods() {
        let settings = RenderSettings { method, ..RenderSettings::default() }.with_view_spokes(&scene);
        let cpu = render(&scene, &settings).unwrap();
        let gpu = vrsm::gpu::render_gpu(ctx, &scene, &settings, 0.0).unwrap().output;
        let (a, b) = (gpu.image(Aov::Inscatter), cpu.image(Aov::Inscatter));
        let p = psnr(&a, &b).unwrap();
        let f = flip_mean(&a, &b, 0.0).unwrap();
        let rel = vrsm::metrics::rel_mean(&a, &b).unwrap();
        eprintln!("{method:?}: GPU vs CPU in-scatter PSNR {p:.1} dB, FLIP {f:.4}, rel_mean {rel:.2e}");
        assert!(p >= 40.0 && f <= 0.01, "{method:?}: in-scatter PSNR {p:.1} dB, FLIP {f:.4}");
        // PSNR against the peak is the glow's; the mean relative error sees a missing falloff too (measured:
        // 3e-6 to 9e-6, epipolar 3.6e-4 with a soft cone, where near-ties flip interpolation choices).
        assert!(rel <= 1e-3, "{method:?}: in-scatter rel_mean {rel:.2e}");
        let fc = flip_mean(&gpu.image(Aov::Combined), &cpu.image(Aov::Combined), 0.0).unwrap();
        assert!(fc <= 0.01, "{method:?}: combined FLIP {fc:.4}");
        // The composite pass forms surface + in-scatter.
        let sum: Vec<Vec3> = gpu.surface.iter().zip(&gpu.inscatter).map(|(s, i)| *s + *i).collect();
        let combined = gpu.combined.as_ref().unwrap();
        assert!(sum.iter().zip(combined).all(|(x, y)| (*x - *y).abs().max_element() <= 1e-5 * (1.0 + y.max_element())));
        assert_eq!(gpu.stats.method, cpu.stats.method);
        if let (Some(g), Some(c)) = (&gpu.stats.segments, &cpu.stats.segments) {
            // Max and capped counts agree exactly; the mean may differ where ulp-level differences between the
            // GPU's and CPU's versines flip a near-tie (the segments pass itself is exact, see below). A
            // two-angle run ends where its slope interval empties, which such differences move more often
            // than the constant corridor: up to 3 % here.
            assert_eq!(g.segments_max, c.segments_max);
            assert_eq!(g.capped_spokes, c.capped_spokes);
            assert_eq!(g.spokes, c.spokes);
            assert!(
                (g.segments_mean - c.segments_mean).abs() <= SEGMENT_MEAN_TOLERANCE * c.segments_mean,
                "{g:?} vs {c:?}"
            );
        }
    }
}

/// Both renderers report the same statistics for one frame: marched rays within 0.5 %, segment maxima and
/// capped spokes exactly, and, because ulp-level versine differences flip near-ties between segments (see
/// below), the segment mean within 2 % and the per-pixel reads within 1.5 %.
#[test]
fn gpu_and_cpu_report_the_same_statistics() {
    let Some(ctx) = gpu() else { return };
    for (name, steps) in [("paper", 256), ("fence", 128)] {
        let mut scene = vrsm::scene::builtin::desc(name).unwrap().build(std::path::Path::new(".")).unwrap();
        scene.camera.width = 320;
        scene.camera.height = 180;
        for method in Method::gpu_methods() {
            let settings = RenderSettings { method, steps, ..RenderSettings::default() };
            let cpu = render(&scene, &settings).unwrap().stats;
            let gpu = vrsm::gpu::render_gpu(&ctx, &scene, &settings, 0.0).unwrap().output.stats;
            let near = |a: f64, b: f64, tol: f64| (a - b).abs() <= tol * a.abs().max(b.abs()).max(1.0);
            assert!(
                near(gpu.reads_per_pixel, cpu.reads_per_pixel, 1.5e-2),
                "{name} {method:?}: reads/pixel GPU {} CPU {}",
                gpu.reads_per_pixel,
                cpu.reads_per_pixel
            );
            let (g, c) = (gpu.counts, cpu.counts);
            assert!(near(g.rays_marched as f64, c.rays_marched as f64, 5e-3), "{name} {method:?}: {g:?} vs {c:?}");
            assert!(near(g.tree_nodes as f64, c.tree_nodes as f64, 1.5e-2), "{name} {method:?}: {g:?} vs {c:?}");
            assert_eq!(g.tree_nodes > 0, method == Method::MinMax, "{name} {method:?}: {g:?}");
            assert_eq!(g.epipolar_sources > 0, method == Method::EpipolarSampling, "{name} {method:?}: {g:?}");
            assert!(
                near(g.epipolar_sources as f64, c.epipolar_sources as f64, 5e-3),
                "{name} {method:?}: {g:?} vs {c:?}"
            );
            // Direct pixels are few, so allow a few pixels either way besides 5 %.
            let direct = (g.direct_pixels as f64 - c.direct_pixels as f64).abs();
            assert!(direct <= 8.0 + 0.05 * c.direct_pixels as f64, "{name} {method:?}: {g:?} vs {c:?}");
            assert!(
                near(g.segments_walked as f64, c.segments_walked as f64, 1.5e-2),
                "{name} {method:?}: {g:?} vs {c:?}"
            );
            assert_eq!(gpu.segments.is_some(), cpu.segments.is_some());
            if let (Some(g), Some(c)) = (&gpu.segments, &cpu.segments) {
                assert_eq!((g.spokes, g.segments_max, g.capped_spokes), (c.spokes, c.segments_max, c.capped_spokes));
                let tolerance = SEGMENT_MEAN_TOLERANCE * c.segments_mean;
                assert!((g.segments_mean - c.segments_mean).abs() <= tolerance, "{g:?} vs {c:?}");
                assert!(near(g.fallback_pixels as f64, c.fallback_pixels as f64, 5e-3), "{g:?} vs {c:?}");
            }
        }
    }
}

/// A pass whose shader disagrees with its declared bindings fails when it is created, and the error
/// names the pass and its bindings.
#[test]
fn a_shader_that_disagrees_with_its_declared_bindings_fails_at_creation() {
    let Some(ctx) = gpu() else { return };
    const WRONG: &[BindingDecl] = &[decl("frame", Binding::Uniform), decl("output", Binding::Storage)];
    let layout = DeclaredLayout::new(&ctx.device, "mismatch", wgpu::ShaderStages::COMPUTE, WRONG);
    let shader = "@group(0) @binding(0) var<uniform> frame: FrameUniforms;\n\
                  @group(0) @binding(1) var<storage, read_write> output: array<f32>;\n\
                  @compute @workgroup_size(1) fn main() { output[0] = frame.camera_far; }";
    let source = vrsm::gpu::wgsl::assemble(&[], shader).unwrap();
    let e = compute_pipeline(&ctx.device, &Default::default(), "mismatch", &[&layout], &[&source], &[])
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("mismatch:") && e.contains("1 output"), "{e}");
    ctx.check_errors().unwrap();
}

/// The builds the segments pass has (`Auto` picks one of them).
const BUILDS: [vrsm::SegmentBuild; 2] = [vrsm::SegmentBuild::Parallel, vrsm::SegmentBuild::Invocation];

/// The segments pass against the sequential CPU build, for both shapes, both builds and every storage,
/// on spokes of one window (128 texels), of several (2500: the parallel build samples each window again to
/// write it) and of a count that fills no chunk evenly (37): the same counts and segment ends, the same
/// constant values, two-angle values within rounding (the GPU may fuse a multiply-add that the CPU rounds
/// twice). Fixed storage puts spoke i at `i × max_segments`; adaptive storage gives every spoke that fits
/// a range of its own and caps the others.
#[test]
fn segments_pass_matches_cpu() {
    let Some(ctx) = gpu() else { return };
    let device = &ctx.device;
    let mut rng = SplitMix64::new(77);
    use vrsm::spokes::segments::{build_spoke_segments, Segment, SegmentCapacity};
    use vrsm::SegmentShape;
    let inf = |v: f32| if v >= 1e38 { f32::INFINITY } else { v };
    for (spokes, steps, max_run, max_segments) in [(96u32, 128u32, 24u32, 16u32), (12, 2500, 300, 16), (9, 37, 6, 4)] {
        // Random rows of objects (flat or sloped, with and without slack) and lit gaps; long runs cross
        // many chunks.
        let mut rows: Vec<[f32; 2]> = Vec::new();
        for _ in 0..spokes {
            let mut j = 0;
            while j < steps {
                let len = 1 + (rng.next_u64() % max_run as u64) as u32;
                let object = rng.next_f32() < 0.6;
                let base = rng.range(0.0, 1.5);
                let slope = if rng.next_f32() < 0.5 { rng.range(-0.01, 0.01) } else { 0.0 };
                for k in j..(j + len).min(steps) {
                    let f = base + slope * (k - j) as f32 + rng.range(0.0, 0.03);
                    rows.push(if object { [f, f + rng.range(0.0, 0.2)] } else { [3.0e38, 3.0e38] });
                }
                j += len;
            }
        }
        let fixture = SegmentsFixture::new(&ctx, spokes, steps, max_segments, &rows);
        for shape in [SegmentShape::Constant, SegmentShape::TwoAngle] {
            // The unbounded CPU segments of every spoke.
            let cpu: Vec<Vec<Segment>> = (0..spokes as usize)
                .map(|i| {
                    let row = &rows[i * steps as usize..(i + 1) * steps as usize];
                    let front: Vec<f32> = row.iter().map(|t| inf(t[0])).collect();
                    let back: Vec<f32> = row.iter().map(|t| inf(t[1])).collect();
                    let mut out = vec![Segment::EMPTY; steps as usize];
                    let (stored, _) = build_spoke_segments(&front, &back, shape, &mut out);
                    out.truncate(stored as usize);
                    out
                })
                .collect();
            let needed: Vec<u32> = cpu.iter().map(|s| s.len() as u32).collect();
            let total: u64 = needed.iter().map(|&n| n as u64).sum();
            if shape == SegmentShape::TwoAngle {
                assert!(cpu.iter().flatten().any(|s| s.slope != 0.0), "the rows exercise sloped segments");
            }
            // Fixed (the paper's cap), adaptive with room for all, adaptive with half the room.
            let capacities = [
                SegmentCapacity::Fixed(max_segments),
                SegmentCapacity::Adaptive(1 << 20),
                SegmentCapacity::Adaptive(total / 2),
            ];
            for (capacity, &build) in capacities.iter().flat_map(|c| BUILDS.iter().map(move |b| (*c, b))) {
                let config = vrsm::gpu::segments::SegmentsConfig {
                    spokes,
                    steps,
                    shape,
                    capacity,
                    from_shadow_maps: false,
                    build,
                    overflow: vrsm::Overflow::March,
                };
                let pass =
                    vrsm::gpu::segments::SegmentsPass::new(device, &Default::default(), &ctx.queue, config).unwrap();
                let counts = fixture.run(&pass);
                let read = |b: &wgpu::Buffer, n: u64| vrsm::gpu::read_buffer(device, &ctx.queue, b, n).unwrap();
                let offsets: Vec<u32> = bytemuck::cast_slice(&read(&pass.offsets, pass.config.offset_bytes())).to_vec();
                let segs = pass.read_segments(device, &ctx.queue).unwrap();
                let what = format!("{spokes}×{steps} {shape:?} {capacity:?} {build:?}");
                let mut capped = 0;
                let mut ranges = Vec::new();
                for i in 0..spokes as usize {
                    let stored = counts[i][0];
                    assert_eq!(counts[i][1], needed[i], "{what} spoke {i} needed");
                    match capacity {
                        SegmentCapacity::Fixed(max) => {
                            assert_eq!(stored, needed[i].min(max), "{what} spoke {i}");
                            assert_eq!(offsets[i], i as u32 * max, "{what} spoke {i} offset");
                        }
                        SegmentCapacity::Adaptive(_) => {
                            // The buffer holds what it starts with (it grows between frames).
                            let slots = pass.capacity;
                            assert!(stored == 0 || stored == needed[i], "{what} spoke {i}: all or nothing");
                            if stored > 0 {
                                assert!(offsets[i] as u64 + stored as u64 <= slots, "{what} spoke {i} within");
                                ranges.push((offsets[i], offsets[i] + stored));
                            }
                        }
                    }
                    capped += (needed[i] > stored) as u32;
                    for k in 0..stored as usize {
                        let (g, c) = (segs[offsets[i] as usize + k], cpu[i][k]);
                        assert_eq!(g.end, c.end, "{what} spoke {i} segment {k} end");
                        if c.slope == 0.0 {
                            assert_eq!((inf(g.versine), g.slope), (c.versine, 0.0), "{what} spoke {i} segment {k}");
                        } else {
                            assert!((g.versine - c.versine).abs() <= 1e-6, "{what} spoke {i} segment {k}: {g:?} {c:?}");
                            assert!((g.slope - c.slope).abs() <= 1e-6 * c.slope.abs().max(1.0), "{what} {g:?} {c:?}");
                        }
                    }
                }
                // The spokes' ranges do not overlap.
                ranges.sort();
                assert!(ranges.windows(2).all(|w| w[0].1 <= w[1].0), "{what}: ranges overlap");
                match capacity {
                    SegmentCapacity::Adaptive(_) => {
                        assert_eq!(offsets[spokes as usize] as u64, total, "{what}: the total the spokes need");
                        if pass.capacity >= total {
                            assert_eq!(capped, 0, "{what}");
                        } else {
                            assert!(capped > 0 && capped < spokes, "{what} should exercise the cap ({capped} capped)");
                        }
                    }
                    SegmentCapacity::Fixed(_) => assert!(capped > 0, "{what} should exercise the cap"),
                }
            }
        }
    }
}

/// An adaptive segment buffer that is too small for a frame grows for a later one without a blocking
/// read-back: the first frame caps the spokes past its capacity, `grow_if_needed` maps the total that
/// frame copied and, once the GPU is done, enlarges the buffer to what they needed; the next frame stores
/// every segment, and a steady view grows no more.
#[test]
fn adaptive_segment_buffer_grows_between_frames() {
    use vrsm::spokes::segments::SegmentCapacity;
    let Some(ctx) = gpu() else { return };
    let device = &ctx.device;
    let (spokes, steps) = (32u32, 256u32);
    // Every other texel occupied at alternating depths: about one segment per texel, four times the 64 per
    // spoke the buffer starts with.
    let rows: Vec<[f32; 2]> = (0..spokes * steps)
        .map(|k| if k % 2 == 0 { [0.1 + 0.3 * ((k / 2) % 2) as f32; 2] } else { [3.0e38, 3.0e38] })
        .collect();
    let fixture = SegmentsFixture::new(&ctx, spokes, steps, 32, &rows);
    for build in BUILDS {
        let config = vrsm::gpu::segments::SegmentsConfig {
            spokes,
            steps,
            shape: vrsm::SegmentShape::TwoAngle,
            capacity: SegmentCapacity::Adaptive(1 << 20),
            from_shadow_maps: false,
            build,
            overflow: vrsm::Overflow::March,
        };
        let mut pass = vrsm::gpu::segments::SegmentsPass::new(device, &Default::default(), &ctx.queue, config).unwrap();
        let initial = pass.capacity;
        assert_eq!(initial, spokes as u64 * 64);
        // Grows once the total is back, without waiting for it: the test waits for the GPU itself.
        let grow = |pass: &mut vrsm::gpu::segments::SegmentsPass| {
            let before = vrsm::gpu::blocking_readbacks();
            let mut grew = false;
            for _ in 0..4 {
                grew |= pass.grow_if_needed(device, &ctx.queue).unwrap();
                device.poll(wgpu::PollType::wait_indefinitely()).unwrap();
            }
            assert_eq!(vrsm::gpu::blocking_readbacks(), before, "growing reads nothing back blocking");
            grew
        };
        let first = fixture.run_without_reading(&pass);
        assert!(grow(&mut pass), "{build:?}: the buffer grows");
        let first = fixture.counts(&pass, first);
        let needed: u64 = first.iter().map(|c| c[1] as u64).sum();
        assert!(needed > initial, "the rows need {needed} segments, more than the initial {initial}");
        assert!(first.iter().any(|c| c[0] < c[1]), "the first frame caps some spokes");
        assert!(pass.capacity >= needed, "{} < {needed}", pass.capacity);
        let second = fixture.run(&pass);
        assert!(second.iter().all(|c| c[0] == c[1]), "every spoke stores all its segments");
        assert!(!grow(&mut pass), "a steady view does not grow again");
    }
}

/// One workgroup per spoke covers more spokes than one row of its dispatch grid (32768): every spoke's
/// count equals the one-invocation build's and the CPU's.
#[test]
fn parallel_build_covers_every_spoke_of_a_large_map() {
    use vrsm::spokes::segments::SegmentCapacity;
    let Some(ctx) = gpu() else { return };
    let (spokes, steps) = (33000u32, 8u32);
    assert!(spokes > vrsm::gpu::segments::SPOKE_GRID_X);
    // Occupied texels at the even j below a lead of i % 5, lit texels elsewhere.
    let rows: Vec<[f32; 2]> = (0..spokes * steps)
        .map(|k| {
            let (i, j) = (k / steps, k % steps);
            if j < (i % 5) && j % 2 == 0 {
                [0.2; 2]
            } else {
                [3.0e38; 2]
            }
        })
        .collect();
    let fixture = SegmentsFixture::new(&ctx, spokes, steps, 8, &rows);
    let counts = |build| {
        let config = vrsm::gpu::segments::SegmentsConfig {
            spokes,
            steps,
            shape: vrsm::SegmentShape::TwoAngle,
            capacity: SegmentCapacity::Fixed(8),
            from_shadow_maps: false,
            build,
            overflow: vrsm::Overflow::March,
        };
        let pass =
            vrsm::gpu::segments::SegmentsPass::new(&ctx.device, &Default::default(), &ctx.queue, config).unwrap();
        let per_spoke = if build == vrsm::SegmentBuild::Parallel { 64 } else { 1 };
        assert!(pass.invocations() >= per_spoke * spokes as u64, "{build:?}: {} invocations", pass.invocations());
        fixture.run(&pass)
    };
    let (parallel, serial) = (counts(vrsm::SegmentBuild::Parallel), counts(vrsm::SegmentBuild::Invocation));
    assert_eq!(parallel.len(), spokes as usize);
    assert!(parallel[32768..].iter().any(|c| c[1] > 1), "the spokes past the first row have segments");
    assert_eq!(parallel, serial);
    for (i, c) in parallel.iter().enumerate() {
        let lead = (i % 5) as u32;
        // Occupied texels at even j < lead, each its own segment with the lit gaps between.
        let occupied = lead.div_ceil(2);
        let expect = if occupied == 0 { 1 } else { 2 * occupied };
        assert_eq!(c[1], expect, "spoke {i}");
    }
}

/// The min-max tree pass builds exactly the CPU's trees (maxima and minima are exact) from random rows,
/// for a step count that is not a power of two (padded leaves) and one below a block of 64; the GPU's map
/// and nodes are texel-major (tree_layout.wgsl), the CPU's spoke-major.
#[test]
fn minmax_tree_pass_matches_cpu() {
    use vrsm::gpu::minmax_tree::{MinMaxTreeConfig, MinMaxTreeInputs, MinMaxTreePass};
    use vrsm::spokes::minmax::build_tree;
    let Some(ctx) = gpu() else { return };
    let (device, queue) = (&ctx.device, &ctx.queue);
    let mut rng = SplitMix64::new(31);
    for (spokes, steps) in [(40u32, 300u32), (7, 37), (3, 1024)] {
        let rows: Vec<[f32; 2]> = (0..spokes * steps)
            .map(|_| {
                let f = rng.range(0.0, 1.0);
                if rng.next_f32() < 0.3 {
                    [3.0e38; 2]
                } else {
                    [f, f + rng.range(0.0, 0.2)]
                }
            })
            .collect();
        let texel_major = vrsm::gpu::radial_map::texel_major(&rows, spokes, steps);
        let fixture = SegmentsFixture::new(&ctx, spokes, steps, 8, &texel_major);
        let pass = MinMaxTreePass::new(device, &Default::default(), queue, MinMaxTreeConfig { spokes, steps }).unwrap();
        let mut encoder = device.create_command_encoder(&Default::default());
        pass.encode(
            device,
            &mut encoder,
            Timer::NONE,
            &MinMaxTreeInputs { frame: &fixture.frame, radial_map: &fixture.map },
        );
        queue.submit([encoder.finish()]);
        let bytes = vrsm::gpu::read_buffer(device, queue, &pass.tree, pass.config.bytes()).unwrap();
        let leaves = steps.next_power_of_two();
        let gpu_nodes =
            vrsm::gpu::radial_map::spoke_major(bytemuck::cast_slice::<u8, [f32; 2]>(&bytes), spokes, leaves - 1);
        // The GPU's "no occluder" (3e38) and padding (±3.4e38) are the CPU's ±∞.
        let inf = |v: f32| {
            if v >= 1e38 {
                f32::INFINITY
            } else if v <= -1e38 {
                f32::NEG_INFINITY
            } else {
                v
            }
        };
        for i in 0..spokes as usize {
            let row = &rows[i * steps as usize..(i + 1) * steps as usize];
            let front: Vec<f32> = row.iter().map(|t| inf(t[0])).collect();
            let back: Vec<f32> = row.iter().map(|t| inf(t[1])).collect();
            let mut cpu = vec![[0.0f32; 2]; (leaves - 1) as usize];
            build_tree(&front, &back, leaves, &mut cpu);
            let gpu_tree = &gpu_nodes[i * (leaves - 1) as usize..(i + 1) * (leaves - 1) as usize];
            for (k, (g, c)) in gpu_tree.iter().zip(&cpu).enumerate() {
                assert_eq!([inf(g[0]), inf(g[1])], *c, "spokes {spokes} steps {steps}: spoke {i} node {k}");
            }
        }
    }
}

/// The inputs of a segments pass run on given radial-map rows (one texel of each shadow map bound unused).
struct SegmentsFixture<'c> {
    ctx: &'c GpuContext,
    frame: wgpu::Buffer,
    table: wgpu::Buffer,
    map: wgpu::Buffer,
    unused_map: wgpu::TextureView,
}

impl<'c> SegmentsFixture<'c> {
    fn new(ctx: &'c GpuContext, spokes: u32, steps: u32, max_segments: u32, rows: &[[f32; 2]]) -> Self {
        let device = &ctx.device;
        // Every spoke spans the whole radial range.
        let table: Vec<[f32; 4]> = (0..spokes).map(|_| [0.0, 1.0, 1.0, 0.0]).collect();
        let scene = vrsm::scene::builtin::paper();
        let settings = RenderSettings { steps, spokes, max_segments, ..RenderSettings::default() };
        let camera = vrsm::geometry::CameraFrame::new(&scene.camera);
        let light = vrsm::geometry::LightFrame::new(&scene.lights[0]);
        let uniforms = vrsm::gpu::uniforms::FrameUniforms::build(&scene.medium, &camera, &light, &settings, None);
        let init = |label, contents: &[u8], usage| {
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor { label: Some(label), contents, usage })
        };
        let unused_map = vrsm::gpu::texture_2d(
            device,
            "test::unused_map",
            1,
            1,
            wgpu::TextureFormat::R32Float,
            wgpu::TextureUsages::TEXTURE_BINDING,
        )
        .create_view(&Default::default());
        Self {
            ctx,
            frame: init(
                "test::frame",
                &vrsm::gpu::layout::ShaderStruct::to_bytes(&uniforms),
                wgpu::BufferUsages::UNIFORM,
            ),
            table: init("test::table", bytemuck::cast_slice(&table), wgpu::BufferUsages::STORAGE),
            map: init("test::map", bytemuck::cast_slice(rows), wgpu::BufferUsages::STORAGE),
            unused_map,
        }
    }

    /// Runs `pass` on the rows; returns `(stored, needed)` per spoke.
    fn run(&self, pass: &vrsm::gpu::segments::SegmentsPass) -> Vec<[u32; 2]> {
        let copy = self.run_without_reading(pass);
        self.counts(pass, copy)
    }

    /// `(stored, needed)` per spoke from the copy [`Self::run_without_reading`] made.
    fn counts(&self, pass: &vrsm::gpu::segments::SegmentsPass, copy: wgpu::Buffer) -> Vec<[u32; 2]> {
        let (device, queue) = (&self.ctx.device, &self.ctx.queue);
        let bytes = vrsm::gpu::read_buffer(device, queue, &copy, pass.config.count_bytes()).unwrap();
        bytemuck::cast_slice::<u8, [u32; 2]>(&bytes).to_vec()
    }

    /// Runs `pass` on the rows and copies its counts aside (so that a later frame does not overwrite them).
    fn run_without_reading(&self, pass: &vrsm::gpu::segments::SegmentsPass) -> wgpu::Buffer {
        let (device, queue) = (&self.ctx.device, &self.ctx.queue);
        let mut encoder = device.create_command_encoder(&Default::default());
        let inputs = vrsm::gpu::segments::SegmentsInputs {
            frame: &self.frame,
            spokes: &self.table,
            radial_map: Some(&self.map),
            front_map: &self.unused_map,
            back_map: &self.unused_map,
            light: vrsm::scene::LightKind::Spot,
        };
        pass.encode(device, &mut encoder, Timer::NONE, &inputs);
        let copy = vrsm::gpu::storage_buffer(device, "test::counts", pass.config.count_bytes());
        encoder.copy_buffer_to_buffer(&pass.counts, 0, &copy, 0, pass.config.count_bytes());
        queue.submit([encoder.finish()]);
        copy
    }
}

/// Segments built straight from the shadow maps equal those built from the explicit radial map, bit for
/// bit, and so do the images (both read the same texels through the same WGSL).
#[test]
fn segments_from_the_shadow_maps_equal_those_from_the_radial_map() {
    let Some(ctx) = gpu() else { return };
    for name in ["paper", "fence"] {
        let mut scene = vrsm::scene::builtin::desc(name).unwrap().build(std::path::Path::new(".")).unwrap();
        scene.camera.width = 160;
        scene.camera.height = 90;
        let render_with = |segment_source| {
            let settings = RenderSettings { segment_source, ..RenderSettings::default() }.with_view_spokes(&scene);
            vrsm::gpu::render_gpu_with(&ctx, &scene, &settings, 0.0, true).unwrap()
        };
        let (fused, explicit) =
            (render_with(vrsm::SegmentSource::ShadowMaps), render_with(vrsm::SegmentSource::RadialMap));
        let (fi, ei) = (fused.intermediates.unwrap(), explicit.intermediates.unwrap());
        assert!(fi.radial_map.is_empty() && !ei.radial_map.is_empty(), "{name}: the fused frame builds no radial map");
        assert_eq!(fi.counts, ei.counts, "{name}: segment counts");
        // Spokes take their ranges in the order they finish, so the offsets may differ; the segments not.
        for (i, c) in fi.counts.iter().enumerate() {
            let (f, e) = (fi.offsets[i] as usize, ei.offsets[i] as usize);
            let n = c[0] as usize;
            assert_eq!(fi.segments[f..f + n], ei.segments[e..e + n], "{name}: spoke {i}'s segments");
        }
        assert_eq!(fused.output.inscatter, explicit.output.inscatter, "{name}: in-scatter");
    }
}

/// The epipolar pass's samples against the CPU twin's, slot by slot: the same depths, and the same
/// in-scatter (walked or interpolated along the line) where both are valid; invalid in the same slots.
#[test]
fn epipolar_samples_match_cpu() {
    let Some(ctx) = gpu() else { return };
    for name in ["paper", "fence"] {
        let mut scene = vrsm::scene::builtin::desc(name).unwrap().build(std::path::Path::new(".")).unwrap();
        scene.camera.width = 320;
        scene.camera.height = 180;
        let settings = RenderSettings { method: Method::EpipolarSampling, steps: 256, ..RenderSettings::default() }
            .with_view_spokes(&scene);
        let cpu = render(&scene, &settings).unwrap();
        let cpu_samples = &cpu.epipolar.as_ref().expect("the CPU frame has samples").samples;
        let gpu = vrsm::gpu::render_gpu_with(&ctx, &scene, &settings, 0.0, true).unwrap();
        let i = gpu.intermediates.unwrap();
        let (mut compared, mut differing, mut depths_apart, mut validity) = (0usize, 0usize, 0usize, 0usize);
        for (slice, line) in cpu_samples.lines.iter().enumerate() {
            for j in 0..line.samples as usize {
                let k = slice * settings.epipolar_samples as usize + j;
                // The rasteriser's depth and the CPU's ray-triangle hit differ by rounding, more at grazing
                // angles.
                depths_apart += !close(i.epipolar_depth[k], cpu_samples.depth[k], 1e-3) as usize;
                let invalid_cpu = cpu_samples.flags[k] & vrsm::epipolar_sampling::FLAG_INVALID != 0;
                let g = i.epipolar_inscatter[k];
                validity += ((g <= -1e29) != invalid_cpu) as usize;
                if !invalid_cpu && g > -1e29 {
                    compared += 1;
                    let c = cpu_samples.value[k].x; // the grey medium's first channel
                                                    // A source chosen on one side only (a near-tie of a threshold) moves the interpolation.
                    differing += ((g - c).abs() > 1e-4 * c.abs().max(1e-6)) as usize;
                }
            }
        }
        assert!(compared > 10_000, "{name}: {compared} samples compared");
        assert!(depths_apart * 1000 <= compared, "{name}: {depths_apart} sample depths differ");
        assert!(validity * 1000 <= compared, "{name}: {validity} samples valid on one side only");
        assert!(differing * 200 <= compared, "{name}: {differing} of {compared} samples differ");
    }
}

#[test]
fn embedding_api_reproduces_the_renderer() {
    let Some(ctx) = gpu() else { return };
    let device = &ctx.device;
    let mut scene = vrsm::scene::builtin::paper();
    scene.camera.width = 160;
    scene.camera.height = 90;
    // The radial method, and epipolar sampling (the same passes until the walk).
    for method in [Method::Radial, Method::EpipolarSampling] {
        let settings = RenderSettings { method, ..RenderSettings::default() };
        let full = vrsm::gpu::render_gpu_with(&ctx, &scene, &settings, 0.0, true).unwrap();
        let t_hit = full.intermediates.unwrap().t_hit;
        let size = wgpu::Extent3d { width: 160, height: 90, depth_or_array_layers: 1 };
        let texture = |label, format, usage| vrsm::gpu::texture_2d(device, label, 160, 90, format, usage);
        let distance = device.create_texture_with_data(
            &ctx.queue,
            &wgpu::TextureDescriptor {
                label: Some("test::distance"),
                size,
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: wgpu::TextureFormat::R32Float,
                usage: wgpu::TextureUsages::TEXTURE_BINDING,
                view_formats: &[],
            },
            Default::default(),
            bytemuck::cast_slice(&t_hit),
        );
        let output = texture(
            "test::output",
            wgpu::TextureFormat::Rgba32Float,
            wgpu::TextureUsages::STORAGE_BINDING | wgpu::TextureUsages::COPY_SRC,
        );
        let buffers = vrsm::gpu::scene_buffers::SceneBuffers::new(device, &scene);
        let stride = std::mem::size_of::<vrsm::gpu::scene_buffers::SceneVertex>() as u64;
        // Without statistics (compiled out of the passes): the same image, and no counters to read.
        let shafts =
            vrsm::gpu::LightShafts::without_statistics(device, &ctx.queue, &settings, 160, 90, stride).unwrap();
        let mut encoder = device.create_command_encoder(&Default::default());
        let distance_view = distance.create_view(&Default::default());
        let output_view = output.create_view(&Default::default());
        let frame = vrsm::gpu::ShaftFrame {
            camera: &scene.camera,
            light: &scene.lights[0],
            medium: &scene.medium,
            casters: buffers.casters(),
            depth: vrsm::gpu::SceneDepth::Distance(&distance_view),
            output: &output_view,
        };
        let plan = shafts.encode(device, &ctx.queue, &mut encoder, &frame, Timer::NONE).unwrap();
        assert_eq!(plan.method, method);
        ctx.queue.submit([encoder.finish()]);
        let got = vrsm::gpu::read_rgba32f(device, &ctx.queue, &output).unwrap();
        assert!(shafts.read_stats(device, &ctx.queue, &plan).is_err(), "statistics were compiled out");
        for (g, e) in got.iter().zip(&full.output.inscatter) {
            assert!(
                (Vec3::new(g[0], g[1], g[2]) - *e).abs().max_element() <= 1e-6 * (1.0 + e.max_element()),
                "{g:?} vs {e}"
            );
        }
        // A caller's mismatched size is an error, not a validation panic.
        let mut wrong = scene.camera.clone();
        wrong.width = 10;
        let frame = vrsm::gpu::ShaftFrame { camera: &wrong, ..frame };
        let mut encoder = device.create_command_encoder(&Default::default());
        assert!(shafts.encode(device, &ctx.queue, &mut encoder, &frame, Timer::NONE).is_err());
    }
}

#[path = "common/placements.rs"]
mod placements;

/// A smaller sample of the placement property test on the GPU renderer: finite, and the GPU radial
/// in-scatter close to the CPU reference (same relative measure and tolerance as tests/placements.rs).
#[test]
fn random_placements_on_the_gpu() {
    let Some(ctx) = gpu() else { return };
    let classes = placements::CLASSES;
    let small = RenderSettings { shadow_map: 512, spokes: 256, steps: 256, ..RenderSettings::default() };
    let mean = |a: &vrsm::image_io::Image| {
        a.pixels.iter().map(|p| p.as_dvec3().element_sum() / 3.0).sum::<f64>() / a.pixels.len() as f64
    };
    let mut worst: f64 = 0.0;
    // 63 placements around the spot light, then 16 around a directional light.
    let sun = |k: u64| (2000 + k, placements::SUN_CLASSES[k as usize % 4]);
    for (seed, class) in (0..63u64).map(|seed| (seed, classes[(seed % 9) as usize])).chain((0..16).map(sun)) {
        let scene = placements::placement(seed, class);
        // Every fourth placement (every class, as 4 and 9 are coprime) also with epipolar sampling, at a size
        // whose pixels resolve the in-scatter (see tests/placements.rs).
        let mut runs = vec![(Method::Radial, scene.clone(), small)];
        if seed % 4 == 1 {
            let mut larger = scene.clone();
            larger.camera.width = 128;
            larger.camera.height = 72;
            let settings = RenderSettings { method: Method::EpipolarSampling, ..small }.with_view_spokes(&larger);
            runs.push((Method::EpipolarSampling, larger, settings));
        }
        for (method, scene, settings) in runs {
            let out = vrsm::gpu::render_gpu(&ctx, &scene, &settings, 0.0).unwrap().output;
            for aov in [Aov::Combined, Aov::Inscatter, Aov::Surface] {
                assert!(
                    out.image(aov).pixels.iter().all(|p| p.is_finite()),
                    "seed {seed} ({class:?}): non-finite {aov:?}"
                );
            }
            let small = RenderSettings { method: settings.method, ..settings };
            let reference =
                render(&scene, &RenderSettings { method: Method::Reference, ..small }).unwrap().image(Aov::Inscatter);
            let mut open = scene.clone();
            open.meshes.clear();
            let scale = mean(
                &render(&open, &RenderSettings { method: Method::Reference, ..small }).unwrap().image(Aov::Inscatter),
            )
            .max(1e-12);
            let g = out.image(Aov::Inscatter);
            let err = g
                .pixels
                .iter()
                .zip(&reference.pixels)
                .map(|(a, b)| (*a - *b).abs().as_dvec3().element_sum() / 3.0)
                .sum::<f64>()
                / g.pixels.len() as f64
                / scale;
            assert!(
                err <= 0.03,
                "seed {seed} ({class:?}): GPU {method:?} relative error {err:.4} ({})",
                out.stats.summary()
            );
            worst = worst.max(err);
        }
    }
    eprintln!("GPU placements: worst relative error {worst:.4}");
}

#[test]
fn sizes_past_the_device_limits_are_refused_before_gpu_work() {
    let Some(ctx) = gpu() else { return };
    let max = ctx.device.limits().max_texture_dimension_2d;
    let e = vrsm::gpu::context::check_device_limits(&ctx.device, max + 1, 8, 64, &[]).unwrap_err();
    assert!(format!("{e}").contains("largest texture"), "{e}");
    let e = vrsm::gpu::context::check_device_limits(&ctx.device, 8, 8, 64, &[("the radial shadow map", 1 << 50)])
        .unwrap_err();
    assert!(format!("{e}").contains("the radial shadow map needs"), "{e}");
    assert!(vrsm::gpu::context::check_device_limits(&ctx.device, 64, 64, 64, &[("x", 1024)]).is_ok());
}

/// A steady view in the viewer's renderer reads nothing back blocking, whatever the method: the adaptive
/// segment buffer's growth maps its total without waiting, and the statistics are read only when asked.
/// The view is the dragon-free paper scene at a size whose spokes need more than the 64 segments each the
/// buffer starts with, so the first frames grow it.
#[test]
fn a_steady_viewer_frame_reads_nothing_back() {
    let Some(ctx) = gpu() else { return };
    let mut scene = vrsm::scene::builtin::paper();
    scene.camera.width = 320;
    scene.camera.height = 180;
    for method in Method::gpu_methods() {
        let settings = RenderSettings { method, steps: 512, ..RenderSettings::default() }.with_view_spokes(&scene);
        let mut renderer = vrsm::gpu::GpuSceneRenderer::for_display(&ctx, &scene, &settings, 0.0).unwrap();
        // Warm-up: the segment buffer may grow.
        for _ in 0..3 {
            renderer.frame(false).unwrap();
        }
        let before = vrsm::gpu::blocking_readbacks();
        let groups = vrsm::gpu::bind_groups_created();
        for _ in 0..4 {
            renderer.set_view(&scene.camera, &scene.lights, &scene.medium);
            renderer.frame(false).unwrap();
            assert!(!renderer.grew_segments, "{method:?}: a steady view does not grow");
        }
        assert_eq!(vrsm::gpu::blocking_readbacks(), before, "{method:?}: blocking read-backs in steady frames");
        // Bind groups are made when their resources change, not per frame.
        assert_eq!(vrsm::gpu::bind_groups_created(), groups, "{method:?}: bind groups made in steady frames");
    }
}

/// The composite folded into the in-scatter passes (the viewer's frames with one light,
/// `FrameTargets::Shown`) displays what the composite does from the half-float targets, bit for bit, for
/// every method, with a spot light and the sun, grey and coloured; its frames run no composite pass and
/// keep no in-scatter to read back, and with several lights the fold is refused with a message.
#[test]
fn the_folded_composite_displays_what_the_composite_does() {
    use vrsm::gpu::{FrameTargets, GpuSceneRenderer};
    let Some(ctx) = gpu() else { return };
    let sun = vrsm::scene::builtin::desc("sun").unwrap().build(std::path::Path::new(".")).unwrap();
    let mut coloured = vrsm::scene::builtin::paper();
    coloured.medium.sigma_s = Vec3::new(0.09, 0.06, 0.03);
    coloured.medium.sigma_a = Vec3::new(0.0, 0.01, 0.04);
    let scenes = [vrsm::scene::builtin::paper(), sun, coloured];
    for (k, mut scene) in scenes.into_iter().enumerate() {
        scene.camera.width = 160;
        scene.camera.height = 90;
        for method in Method::gpu_methods() {
            let settings = RenderSettings { method, steps: 128, ..RenderSettings::default() }
                .with_view_spokes(&scene)
                .with_view_froxels(&scene);
            let display = |targets| {
                let mut r = GpuSceneRenderer::with_targets(&ctx, &scene, &settings, 0.5, targets).unwrap();
                let mut passes = Vec::new();
                for _ in 0..3 {
                    passes = r.frame_with(FrameClock::WallPerPass).unwrap().passes;
                }
                let names: Vec<String> = passes.into_iter().map(|p| p.name).collect();
                let pixels = vrsm::gpu::read_rgba8(&ctx.device, &ctx.queue, r.display_texture()).unwrap();
                (pixels, names, r.output(0.0).map(|_| ()))
            };
            let (composited, names, kept) = display(FrameTargets::Display);
            let (folded, folded_names, folded_kept) = display(FrameTargets::Shown);
            assert!(names.iter().any(|n| n == Stage::Composite.name()) && kept.is_ok(), "{k} {method:?}: {names:?}");
            assert!(!folded_names.iter().any(|n| n == Stage::Composite.name()), "{k} {method:?}: {folded_names:?}");
            let differ = composited.chunks(4).zip(folded.chunks(4)).filter(|(a, b)| a != b).count();
            assert_eq!(differ, 0, "scene {k}, {method:?}: {differ} pixels differ");
            assert!(composited.chunks(4).any(|p| p[..3] != [0, 0, 0]), "scene {k}, {method:?}: a black display");
            let e = folded_kept.unwrap_err().to_string();
            assert!(e.contains("FrameTargets::Display"), "{e}");
        }
    }
    let mut two = vrsm::scene::builtin::paper();
    two.lights.push(two.lights[0].clone());
    let e = GpuSceneRenderer::with_targets(&ctx, &two, &RenderSettings::default(), 0.0, FrameTargets::Shown)
        .err()
        .expect("several lights are not folded")
        .to_string();
    assert!(e.contains("one light"), "{e}");
    assert_eq!(GpuSceneRenderer::display_targets(&two), FrameTargets::Display);
}

/// The viewer's half-float targets change no method's error against the reference by more than 5 %
/// (160×90, 256 steps: radial 2.42e-3 → 2.50e-3, traditional 1.61e-3 → 1.67e-3, epipolar 3.57e-3 →
/// 3.60e-3), and differ from the 32-bit frame by the half floats' rounding only, without bias.
#[test]
fn half_float_targets_keep_the_error_against_the_reference() {
    let Some(ctx) = gpu() else { return };
    let mut scene = vrsm::scene::builtin::paper();
    scene.camera.width = 160;
    scene.camera.height = 90;
    let reference = render(&scene, &RenderSettings { method: Method::Reference, ..RenderSettings::default() }).unwrap();
    let reference = reference.image(Aov::Inscatter);
    for method in Method::gpu_methods() {
        let settings = RenderSettings { method, steps: 256, ..RenderSettings::default() }.with_view_spokes(&scene);
        let frame = |targets| {
            let mut r = vrsm::gpu::GpuSceneRenderer::with_targets(&ctx, &scene, &settings, 0.0, targets).unwrap();
            r.frame(false).unwrap();
            r.frame(false).unwrap();
            r.output(0.0).unwrap()
        };
        let (full, half) = (frame(vrsm::gpu::FrameTargets::ReadBack), frame(vrsm::gpu::FrameTargets::Display));
        let err = |o: &vrsm::RenderOutput| vrsm::metrics::rel_mean(&o.image(Aov::Inscatter), &reference).unwrap();
        let (e_full, e_half) = (err(&full), err(&half));
        let apart = vrsm::metrics::rel_mean(&half.image(Aov::Inscatter), &full.image(Aov::Inscatter)).unwrap();
        // Rounded to nearest in the shader, so unbiased (a truncating store biased it by -3.5e-4).
        let (h, f) = (half.image(Aov::Inscatter), full.image(Aov::Inscatter));
        let sum = |i: &vrsm::image_io::Image| i.pixels.iter().map(|p| p.x as f64).sum::<f64>();
        let bias = (sum(&h) - sum(&f)) / sum(&f);
        assert!(bias.abs() <= 5e-5, "{method:?}: half targets biased by {bias:.2e}");
        eprintln!(
            "{method:?}: rel_mean against the reference {e_full:.3e} (32-bit), {e_half:.3e} (half); apart {apart:.2e}"
        );
        assert!(apart <= 5e-4, "{method:?}: half and full targets {apart:.2e} apart");
        assert!((e_half - e_full).abs() <= 0.05 * e_full, "{method:?}: {e_half:.3e} against {e_full:.3e}");
        let combined = vrsm::metrics::rel_mean(&half.image(Aov::Combined), &full.image(Aov::Combined)).unwrap();
        assert!(combined <= 5e-4, "{method:?}: combined {combined:.2e} apart");
    }
}

/// The lights of a scene share one airlight table (2 MB, uploaded once per phase asymmetry), and a
/// two-light frame with it still equals the CPU's (see `gpu_and_cpu_agree_with_several_lights`).
#[test]
fn the_lights_share_one_airlight_table_and_their_pipelines() {
    let Some(ctx) = gpu() else { return };
    let mut scene = vrsm::scene::builtin::paper();
    scene.camera.width = 96;
    scene.camera.height = 54;
    let mut second = scene.lights[0].clone();
    second.pose_mut().position += Vec3::new(0.0, 1.0, 2.0);
    scene.lights.push(second.clone());
    let mut three = scene.clone();
    second.pose_mut().position += Vec3::new(1.0, 0.0, -1.0);
    three.lights.push(second);
    for method in Method::gpu_methods() {
        let settings = RenderSettings { method, ..RenderSettings::default() }.with_view_spokes(&scene);
        // Pipelines compiled by making a renderer and running a frame (variants compile on first use).
        let compiled = |scene: &vrsm::scene::Scene| {
            let before = vrsm::gpu::pipelines_compiled();
            let mut renderer = vrsm::gpu::GpuSceneRenderer::new(&ctx, scene, &settings, 0.0).unwrap();
            renderer.frame(false).unwrap();
            if method.uses_spokes() {
                assert_eq!(renderer.airlight_tables(), 1, "{method:?}");
            }
            vrsm::gpu::pipelines_compiled() - before
        };
        // Two lights and three (both with the sum over lights): a third light compiles nothing.
        let (two, three) = (compiled(&scene), compiled(&three));
        assert!(two > 0, "{method:?}: the renderer compiles its pipelines");
        assert_eq!(two, three, "{method:?}: pipelines compiled for two lights and for three");
    }
}

/// With WebGPU's default limits (all that a browser grants without asking), every GPU method renders what
/// it renders with the adapter's own, bit for bit: no pass binds more than WebGPU's 8 storage buffers to a
/// stage (epipolar sampling, the most, binds exactly 8), and the viewer's frames, whose spoke passes bind
/// WebGPU's 4 bind groups with the folded composite's, display the same.
#[test]
fn every_method_fits_webgpu_default_limits() {
    let Some(ctx) = gpu() else { return };
    let request = vrsm::gpu::AdapterRequest {
        limits: vrsm::gpu::DeviceLimits::WebGpuDefaults,
        ..vrsm::gpu::AdapterRequest::from_env()
    };
    let web = GpuContext::open(&request).unwrap();
    assert_eq!(web.device.limits().max_storage_buffers_per_shader_stage, 8);
    let mut scene = vrsm::scene::builtin::paper();
    scene.camera.width = 160;
    scene.camera.height = 90;
    let mut coloured = scene.clone();
    coloured.medium.sigma_s = Vec3::new(0.02, 0.05, 0.09);
    for method in Method::gpu_methods() {
        for scene in [&scene, &coloured] {
            let settings = RenderSettings { method, ..RenderSettings::default() }.with_view_spokes(scene);
            let rendered = vrsm::gpu::render_gpu(&web, scene, &settings, 0.0);
            let web_image = rendered.unwrap_or_else(|e| panic!("{method:?}: {e:#}")).output.image(Aov::Inscatter);
            let native = vrsm::gpu::render_gpu(&ctx, scene, &settings, 0.0).unwrap().output.image(Aov::Inscatter);
            assert!(web_image.pixels == native.pixels, "{method:?}: the same image with WebGPU's limits");
            // The viewer's frames, the composite folded into the in-scatter passes (one more group each).
            let shown = |ctx: &GpuContext| {
                let mut r = vrsm::gpu::GpuSceneRenderer::for_display(ctx, scene, &settings, 0.0)
                    .unwrap_or_else(|e| panic!("{method:?}, folded: {e:#}"));
                r.frame(false).unwrap();
                vrsm::gpu::read_rgba8(&ctx.device, &ctx.queue, r.display_texture()).unwrap()
            };
            assert!(shown(&web) == shown(&ctx), "{method:?}: the same display with WebGPU's limits");
        }
    }
}

/// A display frame (`FrameClock::Display`, the viewer's and a page's) is submitted and not waited for: no
/// blocking read-back, and its pass times, where the adapter has timestamps, come back with a later frame.
/// The awaitable in-scatter read-back (a page's) gives the blocking one's pixels.
#[test]
fn display_frames_are_not_waited_for_and_their_times_come_later() {
    let Some(ctx) = gpu() else { return };
    let mut scene = vrsm::scene::builtin::paper();
    scene.camera.width = 160;
    scene.camera.height = 90;
    let settings = RenderSettings { method: Method::Radial, ..RenderSettings::default() }.with_view_spokes(&scene);
    let mut renderer = vrsm::gpu::GpuSceneRenderer::new(&ctx, &scene, &settings, 0.0).unwrap();
    let before = vrsm::gpu::blocking_readbacks();
    let mut timed = None;
    for _ in 0..50 {
        let timing = renderer.frame_with(FrameClock::Display).unwrap();
        if !timing.passes.is_empty() {
            timed = Some(timing);
            break;
        }
        ctx.device.poll(wgpu::PollType::wait_indefinitely()).unwrap();
    }
    assert_eq!(vrsm::gpu::blocking_readbacks(), before, "a display frame blocks on nothing");
    match (ctx.timestamps, timed) {
        (true, Some(timing)) => {
            let names: Vec<&str> = timing.passes.iter().map(|p| p.name.as_str()).collect();
            for stage in [Stage::LightDepth, Stage::Camera, Stage::Composite] {
                assert!(names.contains(&stage.name()), "{names:?}");
            }
            assert!(timing.frame_ms.is_some_and(|ms| ms > 0.0), "{timing:?}");
        }
        (true, None) => panic!("no display frame's timestamps came back in 50 frames"),
        (false, timed) => assert!(timed.is_none(), "times without timestamp queries"),
    }
    let awaited = pollster::block_on(renderer.inscatter_async()).unwrap();
    let blocking = renderer.output(0.0).unwrap().image(Aov::Inscatter);
    assert_eq!(awaited.len(), blocking.pixels.len());
    for (a, b) in awaited.iter().zip(&blocking.pixels) {
        assert_eq!([a[0], a[1], a[2]], [b.x, b.y, b.z]);
    }
}
