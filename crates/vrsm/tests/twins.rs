//! The WGSL/Rust twins: every WGSL function with real math has a CPU twin, and the registry below lists
//! each twin that is compared on its own once: its name (the WGSL function's), the WGSL file it lives in,
//! the Rust path of its CPU twin, the functions it covers (called by it on both sides), the WGSL that
//! evaluates it from a case's four input vec4s into `out`, and its check (the cases, generated with the
//! project's seeded generator, and the comparison with the CPU twin). Each entry is its own test,
//! `twin_<name>`: `cargo test --test twins twin_phase_hg` runs one, and one failure hides no other. The
//! harness compiles one shader per twin, whose `main` is the entry's WGSL, so no twin has a number.
//!
//! Both sides carry a marker, in one form each: the line right above the WGSL function (above its
//! attributes, for an entry point) is `// twin: crate::medium::phase_hg` (the CPU twin's path), and the
//! CPU twin's documentation has the line ``/// WGSL twin: `phase_hg` in shared.wgsl.``.
//! `twins_are_marked_on_both_sides` (no GPU needed) checks that the markers agree, that each registry entry
//! is marked, and that each marked twin is in the registry or in [`CHECKED_ELSEWHERE`].
//!
//! Without an adapter the GPU tests skip with a message, except when `CI` is set, where they fail.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use glam::{Vec2, Vec3, Vec4, Vec4Swizzles};
use vrsm::gpu::pass::{compute_pipeline, decl, dispatch, Binding, BindingDecl, DeclaredLayout, Workgroups};
use vrsm::gpu::{GpuContext, Timer};
use vrsm::rng::SplitMix64;
use wgpu::util::DeviceExt;

#[path = "common/gpu.rs"]
mod device;
use device::{close, gpu};

/// One twin compared on its own: the test `test` (`twin_` and the WGSL function's name).
struct Twin {
    test: &'static str,
    /// The WGSL file (under src/gpu/) that defines the function.
    wgsl: &'static str,
    /// The path of its CPU twin.
    rust: &'static str,
    /// Twins this one calls on both sides, so that its check covers them: (name, WGSL file, Rust path).
    covers: &'static [(&'static str, &'static str, &'static str)],
    /// WGSL statements that set `out: vec4<f32>` from the case's inputs `a`, `b`, `c`, `d`.
    eval: &'static str,
    /// Generates the cases, evaluates them on the GPU ([`Harness::run`]) and compares with the CPU twin.
    check: fn(&Harness),
}

impl Twin {
    fn name(&self) -> &'static str {
        self.test.strip_prefix("twin_").expect("a twin's test is twin_<name>")
    }
}

/// The registry ([`TWINS`]) and one `#[test]` per entry, named as the entry.
macro_rules! twins {
    ($($test:ident { $($field:ident: $value:expr),* $(,)? }),* $(,)?) => {
        /// Every twin compared on its own, once.
        const TWINS: &[Twin] = &[$(Twin { test: stringify!($test), $($field: $value),* }),*];
        $(
            #[test]
            fn $test() {
                run_twin(stringify!($test));
            }
        )*
    };
}

/// Cases per twin of the math functions.
const N: usize = 256;

/// The generator of the math functions' cases: each twin's start from the same seed, so that they do not
/// depend on which twins come before them.
fn math_rng() -> SplitMix64 {
    SplitMix64::new(2024)
}

fn r4(rng: &mut SplitMix64, lo: f32, hi: f32) -> Vec4 {
    Vec4::new(rng.range(lo, hi), rng.range(lo, hi), rng.range(lo, hi), rng.range(lo, hi))
}

/// A case with only its first input.
fn first(a: Vec4) -> [Vec4; 4] {
    [a, Vec4::ZERO, Vec4::ZERO, Vec4::ZERO]
}

/// One medium channel from a case's `(sigma_s, sigma_a, g)`.
fn channel(m: Vec4) -> vrsm::medium::Channel {
    vrsm::medium::Channel { sigma_s: m.x, sigma_a: m.y, g: m.z }
}

/// A directional light's cases: a medium, `(s_eye, cos_travel, t, x)` with `x` around exp_ratio's series
/// threshold in every other case.
fn directional_cases() -> Vec<[Vec4; 4]> {
    let mut rng = math_rng();
    (0..N)
        .map(|k| {
            let m = Vec4::new(rng.range(0.0, 0.3), rng.range(0.0, 0.1), rng.range(-0.9, 0.9), 0.0);
            let x = if k % 2 == 0 { rng.range(-0.15, 0.15) } else { rng.range(-3.0, 30.0) };
            [
                m,
                Vec4::new(rng.range(-10.0, 20.0), rng.range(-1.0, 1.0), rng.range(0.0, 30.0), x),
                Vec4::ZERO,
                Vec4::ZERO,
            ]
        })
        .collect()
}

/// The paper's light seen from an eye, and rays of random directions with a `t` and an `r` each:
/// `(eye_clip, epipole, dir_clip, (t, r))`.
fn spoke_cases() -> (vrsm::geometry::spoke_geometry::SpokeGeometry, Vec<[Vec4; 4]>) {
    let mut rng = math_rng();
    let light = vrsm::geometry::LightFrame::new(&vrsm::scene::builtin::paper().lights[0]);
    let eye = Vec3::new(6.0, 2.2, 7.5);
    let epi = vrsm::geometry::spoke_geometry::SpokeGeometry::new(eye, &light);
    let cases = (0..N)
        .map(|_| {
            let dc = light.clip_of_direction(rng.unit_vector());
            [
                epi.eye_clip,
                epi.epipole.extend(0.0).extend(0.0),
                dc,
                Vec4::new(rng.range(0.0, 5.0), rng.range(0.0, 1.0), 0.0, 0.0),
            ]
        })
        .collect();
    (epi, cases)
}

/// Arcs and angles: `(start, width, angle, spokes)`.
fn arc_cases() -> Vec<[Vec4; 4]> {
    let mut rng = math_rng();
    let (pi, tau) = (std::f32::consts::PI, std::f32::consts::TAU);
    (0..N).map(|_| first(Vec4::new(rng.range(-3.1, 3.1), rng.range(0.1, tau), rng.range(-pi, pi), 1024.0))).collect()
}

/// Tone values: `(linear for aces_filmic, linear for encode_srgb)`.
fn tone_cases() -> Vec<[Vec4; 4]> {
    let mut rng = math_rng();
    (0..N).map(|_| first(Vec4::new(rng.range(0.0, 8.0), rng.range(0.0, 1.0), 0.0, 0.0))).collect()
}

/// Epipolar sampling's decisions: `(h, _, t_a, t_b)`, `(depth threshold, before, mid, after)`,
/// `(bend threshold, j, step)`.
fn epipolar_cases() -> Vec<[Vec4; 4]> {
    let mut rng = math_rng();
    (0..N)
        .map(|_| {
            let t = rng.range(0.1, 50.0);
            let mid = rng.range(0.0, 1.0);
            [
                Vec4::new(rng.range(0.0, 3.0), rng.range(0.0, 1.0), t, t * rng.range(0.9, 1.1)),
                Vec4::new(0.02, rng.range(0.0, 1.0), mid, rng.range(0.0, 1.0)),
                Vec4::new(
                    rng.range(0.001, 0.5),
                    (rng.next_f32() * 600.0).floor(),
                    [1.0, 4.0, 16.0, 32.0][(rng.next_u64() % 4) as usize],
                    0.0,
                ),
                Vec4::ZERO,
            ]
        })
        .collect()
}

/// `0.0`/`1.0` as a boolean.
fn is_one(x: f32) -> bool {
    x == 1.0
}

twins![
    twin_march_jitter {
        wgsl: "shared.wgsl",
        rust: "crate::traditional::march_jitter",
        covers: &[],
        eval: "out.x = march_jitter(vec2<u32>(a.xy));",
        check: |h| {
            let mut rng = math_rng();
            // Pixels of images up to 8K, and the first rows and columns.
            let cases: Vec<[Vec4; 4]> = (0..N)
                .map(|k| match k % 4 {
                    0 => first(Vec4::new((k / 4) as f32, 0.0, 0.0, 0.0)),
                    1 => first(Vec4::new(0.0, (k / 4) as f32, 0.0, 0.0)),
                    _ => first(Vec4::new(rng.range(0.0, 7680.0).floor(), rng.range(0.0, 4320.0).floor(), 0.0, 0.0)),
                })
                .collect();
            for (c, g) in cases.iter().zip(h.run(&cases)) {
                let cpu = vrsm::traditional::march_jitter(c[0].x as u32, c[0].y as u32);
                // A fused multiply-add on the GPU may move the inner sum by an ulp, which the outer product
                // scales by 53 (and a fraction near 1 may wrap to near 0).
                let ulp = f32::EPSILON * (0.0672 * c[0].x + 0.0059 * c[0].y).max(1.0);
                let d = (g.x - cpu).abs();
                let tol = 2e-5 + 2.0 * 53.0 * ulp;
                assert!(d <= tol || d >= 1.0 - tol, "march_jitter{:?}: {} vs {cpu}", c[0], g.x);
            }
        },
    },
    twin_froxel_depth {
        wgsl: "froxel_math.wgsl",
        rust: "crate::froxel::froxel_depth",
        covers: &[],
        eval: "out.x = froxel_depth(a.x, a.y, u32(a.z), a.w); out.y = froxel_slice(a.x, a.y, u32(a.z), b.x);",
        check: |h| {
            let mut rng = math_rng();
            let cases: Vec<[Vec4; 4]> = (0..N)
                .map(|_| {
                    let (z_min, slices) = (rng.range(0.0, 5.0), rng.range(1.0, 256.0).floor());
                    let z_max = z_min + rng.range(0.1, 100.0);
                    let z = rng.range(z_min - 2.0, z_max + 2.0);
                    [
                        Vec4::new(z_min, z_max, slices, rng.range(0.0, slices)),
                        Vec4::new(z, 0.0, 0.0, 0.0),
                        Vec4::ZERO,
                        Vec4::ZERO,
                    ]
                })
                .collect();
            for (c, g) in cases.iter().zip(h.run(&cases)) {
                let (a, z) = (c[0], c[1].x);
                let depth = vrsm::froxel::froxel_depth(a.x, a.y, a.z as u32, a.w);
                let slice = vrsm::froxel::froxel_slice(a.x, a.y, a.z as u32, z);
                assert!(close(g.x, depth, 1e-5), "froxel_depth{a:?}: {} vs {depth}", g.x);
                assert!((g.y - slice).abs() <= 1e-4 * a.z, "froxel_slice{a:?} {z}: {} vs {slice}", g.y);
            }
        },
    },
    twin_froxel_slice {
        wgsl: "froxel_math.wgsl",
        rust: "crate::froxel::froxel_slice",
        covers: &[],
        eval: "out.x = froxel_depth(a.x, a.y, u32(a.z), froxel_slice(a.x, a.y, u32(a.z), a.w));",
        check: |h| {
            // The slice of a depth inside the range is the inverse of the depth of a slice, on the GPU too.
            let mut rng = math_rng();
            let cases: Vec<[Vec4; 4]> = (0..N)
                .map(|_| {
                    let z_min = rng.range(0.0, 5.0);
                    let z_max = z_min + rng.range(0.1, 100.0);
                    first(Vec4::new(z_min, z_max, 64.0, rng.range(z_min, z_max)))
                })
                .collect();
            for (c, g) in cases.iter().zip(h.run(&cases)) {
                let a = c[0];
                assert!((g.x - a.w).abs() <= 1e-4 * a.y, "froxel_slice{a:?}: depth {} back from {}", g.x, a.w);
            }
        },
    },
    twin_froxel_jitter {
        wgsl: "froxel_math.wgsl",
        rust: "crate::froxel::froxel_jitter",
        covers: &[("march_jitter", "shared.wgsl", "crate::traditional::march_jitter")],
        eval: "out.x = froxel_jitter(u32(a.x), u32(a.y), u32(a.z));",
        check: |h| {
            let mut rng = math_rng();
            let cases: Vec<[Vec4; 4]> = (0..N)
                .map(|_| {
                    first(Vec4::new(
                        rng.range(0.0, 2048.0).floor(),
                        rng.range(0.0, 2048.0).floor(),
                        rng.range(0.0, 512.0).floor(),
                        0.0,
                    ))
                })
                .collect();
            for (c, g) in cases.iter().zip(h.run(&cases)) {
                let a = c[0];
                let cpu = vrsm::froxel::froxel_jitter(a.x as u32, a.y as u32, a.z as u32);
                // As march_jitter's, and the slice's step of 0.618 · 512 loses bits of the fraction.
                let ulp = f32::EPSILON * (0.0672 * a.x + 0.0059 * a.y + 0.618 * a.z).max(1.0);
                let d = (g.x - cpu).abs();
                let tol = 2e-5 + 2.0 * 53.0 * ulp;
                assert!(d <= tol || d >= 1.0 - tol, "froxel_jitter{a:?}: {} vs {cpu}", g.x);
            }
        },
    },
    twin_phase_hg {
        wgsl: "shared.wgsl",
        rust: "crate::medium::phase_hg",
        covers: &[],
        eval: "out.x = phase_hg(a.x, a.y);",
        check: |h| {
            let mut rng = math_rng();
            let cases: Vec<[Vec4; 4]> =
                (0..N).map(|_| first(Vec4::new(rng.range(-1.0, 1.0), rng.range(-0.95, 0.95), 0.0, 0.0))).collect();
            for (c, g) in cases.iter().zip(h.run(&cases)) {
                let cpu = vrsm::medium::phase_hg(c[0].x, c[0].y);
                assert!(close(g.x, cpu, 1e-4), "phase_hg{:?}: {} vs {cpu}", c[0], g.x);
            }
        },
    },
    twin_transmittance {
        wgsl: "shared.wgsl",
        rust: "crate::medium::transmittance",
        covers: &[],
        eval: "out.x = transmittance(a.x, a.y);",
        check: |h| {
            let mut rng = math_rng();
            let cases: Vec<[Vec4; 4]> =
                (0..N).map(|_| first(Vec4::new(rng.range(0.0, 1.0), rng.range(0.0, 20.0), 0.0, 0.0))).collect();
            for (c, g) in cases.iter().zip(h.run(&cases)) {
                let cpu = vrsm::medium::transmittance(c[0].x, c[0].y);
                assert!(close(g.x, cpu, 1e-5), "transmittance{:?}: {} vs {cpu}", c[0], g.x);
            }
        },
    },
    twin_inscatter_density {
        wgsl: "light_kind.wgsl",
        rust: "crate::light::inscatter_density",
        covers: &[],
        eval: "out.x = inscatter_density(Channel(a.x, a.y, a.z), vec2<f32>(b.x, b.y), b.z);",
        check: |h| {
            let mut rng = math_rng();
            let cases: Vec<[Vec4; 4]> = (0..N)
                .map(|_| {
                    let m = Vec4::new(rng.range(0.0, 0.2), rng.range(0.0, 0.1), rng.range(-0.9, 0.9), 0.0);
                    let t0 = rng.range(0.0, 10.0);
                    let ray = Vec4::new(rng.range(-5.0, 15.0), rng.range(0.05, 5.0), t0, t0 + rng.range(0.0, 20.0));
                    [m, ray, Vec4::ZERO, Vec4::ZERO]
                })
                .collect();
            for (c, g) in cases.iter().zip(h.run(&cases)) {
                let ray = vrsm::light::RayLight::Point { t_c: c[1].x, h: c[1].y };
                let cpu = vrsm::light::inscatter_density(&channel(c[0]), &ray, c[1].z);
                assert!(close(g.x, cpu, 1e-4), "inscatter_density {c:?}: {} vs {cpu}", g.x);
            }
        },
    },
    twin_directional_density {
        wgsl: "light_kind.wgsl",
        rust: "crate::light::directional::directional_density",
        covers: &[],
        eval: "out.x = directional_density(Channel(a.x, a.y, a.z), b.xy, b.z);",
        check: |h| {
            let cases = directional_cases();
            for (c, g) in cases.iter().zip(h.run(&cases)) {
                let cpu = vrsm::light::directional::directional_density(&channel(c[0]), c[1].x, c[1].y, c[1].z);
                assert!(close(g.x, cpu, 1e-4), "directional_density {c:?}: {} vs {cpu}", g.x);
            }
        },
    },
    twin_exp_ratio {
        wgsl: "shared.wgsl",
        rust: "crate::medium::exp_ratio",
        covers: &[],
        eval: "out.x = exp_ratio(b.w);",
        check: |h| {
            let cases = directional_cases();
            for (c, g) in cases.iter().zip(h.run(&cases)) {
                let cpu = vrsm::medium::exp_ratio(c[1].w);
                assert!(close(g.x, cpu, 2e-6), "exp_ratio {}: {} vs {cpu}", c[1].w, g.x);
            }
        },
    },
    twin_directional_tail {
        wgsl: "light_kind.wgsl",
        rust: "crate::light::directional::directional_tail",
        covers: &[],
        eval: "let tail = directional_tail(Channel(a.x, a.y, a.z), b.xy);
        out = vec4<f32>(0.0, tail.t_anchor, tail.scale, tail.k);",
        check: |h| {
            let cases = directional_cases();
            for (c, g) in cases.iter().zip(h.run(&cases)) {
                let tail = vrsm::light::directional::directional_tail(&channel(c[0]), c[1].x, c[1].y);
                assert!(
                    close(g.y, tail.t_anchor, 1e-5) && close(g.z, tail.scale, 1e-4) && close(g.w, tail.k, 1e-5),
                    "directional_tail {c:?}: {g} vs {tail:?}"
                );
            }
        },
    },
    twin_directional_tail_value {
        wgsl: "light_kind.wgsl",
        rust: "crate::light::directional::directional_tail_value",
        covers: &[],
        eval: "out.x = directional_tail_value(directional_tail(Channel(a.x, a.y, a.z), b.xy), b.z);",
        check: |h| {
            let cases = directional_cases();
            for (c, g) in cases.iter().zip(h.run(&cases)) {
                let tail = vrsm::light::directional::directional_tail(&channel(c[0]), c[1].x, c[1].y);
                let cpu = vrsm::light::directional::directional_tail_value(&tail, c[1].z);
                assert!(close(g.x, cpu, 1e-4), "directional_tail_value {c:?}: {} vs {cpu}", g.x);
            }
        },
    },
    twin_clip_ray_to_light_frustum {
        wgsl: "shared.wgsl",
        rust: "crate::geometry::clip::clip_ray_to_light_frustum",
        covers: &[],
        eval: "out = vec4<f32>(clip_ray_to_light_frustum(a, b, c.x, c.y, c.z > 0.5), 0.0);",
        check: |h| {
            let mut rng = math_rng();
            let cases: Vec<[Vec4; 4]> = (0..N)
                .map(|k| {
                    let near_bound = (k % 2) as f32;
                    let (e, d) = (r4(&mut rng, -2.0, 2.0), r4(&mut rng, -1.0, 1.0));
                    [e, d, Vec4::new(0.0, rng.range(0.0, 50.0), near_bound, 0.0), Vec4::ZERO]
                })
                .collect();
            for (c, g) in cases.iter().zip(h.run(&cases)) {
                let cpu = vrsm::geometry::clip::clip_ray_to_light_frustum(c[0], c[1], c[2].x, c[2].y, c[2].z > 0.5);
                match cpu {
                    None => assert_eq!(g.z, 0.0, "clip {c:?}: gpu {g}"),
                    Some((a, b)) => {
                        assert_eq!(g.z, 1.0, "clip {c:?}: cpu {a},{b}");
                        assert!(close(g.x, a, 1e-5) && close(g.y, b, 1e-5), "clip {c:?}: {g} vs {a},{b}");
                    }
                }
            }
        },
    },
    twin_clip_ray_to_cone {
        wgsl: "shared.wgsl",
        rust: "crate::geometry::clip::clip_ray_to_cone",
        covers: &[],
        eval: "out = vec4<f32>(clip_ray_to_cone(a.xyz, b.xyz, c.xyz, a.w, c.w, d.x), 0.0);",
        check: |h| {
            // Origins around the apex, some inside the cone (a.w = cos of the half-angle).
            let mut rng = math_rng();
            let cases: Vec<[Vec4; 4]> = (0..N)
                .map(|_| {
                    let axis = rng.unit_vector();
                    let rel = rng.unit_vector() * rng.range(0.1, 5.0) + axis * rng.range(0.0, 2.0);
                    let (t_lo, t_hi) = (rng.range(0.0, 1.0), rng.range(2.0, 30.0));
                    [
                        rel.extend(rng.range(0.05, 0.98)),
                        rng.unit_vector().extend(0.0),
                        axis.extend(t_lo),
                        Vec4::new(t_hi, 0.0, 0.0, 0.0),
                    ]
                })
                .collect();
            let mut nonempty = 0;
            for (c, g) in cases.iter().zip(h.run(&cases)) {
                let (rel, dir, axis) = (c[0].xyz(), c[1].xyz(), c[2].xyz());
                match vrsm::geometry::clip::clip_ray_to_cone(rel, dir, axis, c[0].w, c[2].w, c[3].x) {
                    None => assert_eq!(g.z, 0.0, "cone clip {c:?}: gpu {g}"),
                    Some((a, b)) => {
                        nonempty += 1;
                        assert_eq!(g.z, 1.0, "cone clip {c:?}: cpu {a},{b}");
                        assert!(close(g.x, a, 1e-4) && close(g.y, b, 1e-4), "cone clip {c:?}: {g} vs {a},{b}");
                    }
                }
            }
            assert!(nonempty > N / 10, "cone clips should not be mostly empty ({nonempty} of {N})");
        },
    },
    twin_clip_ray_to_sphere {
        wgsl: "shared.wgsl",
        rust: "crate::geometry::clip::clip_ray_to_sphere",
        covers: &[],
        eval: "out = vec4<f32>(clip_ray_to_sphere(a.x, a.y, a.z, a.w, b.x), 0.0);",
        check: |h| {
            // (t_c, h, range, t_lo), (t_hi)
            let mut rng = math_rng();
            let cases: Vec<[Vec4; 4]> = (0..N)
                .map(|_| {
                    let (t_c, h, range) = (rng.range(-10.0, 20.0), rng.range(1e-4, 6.0), rng.range(0.5, 8.0));
                    [
                        Vec4::new(t_c, h, range, rng.range(0.0, 1.0)),
                        Vec4::new(rng.range(2.0, 30.0), 0.0, 0.0, 0.0),
                        Vec4::ZERO,
                        Vec4::ZERO,
                    ]
                })
                .collect();
            let mut nonempty = 0;
            for (c, g) in cases.iter().zip(h.run(&cases)) {
                match vrsm::geometry::clip::clip_ray_to_sphere(c[0].x, c[0].y, c[0].z, c[0].w, c[1].x) {
                    None => assert_eq!(g.z, 0.0, "sphere clip {c:?}: gpu {g}"),
                    Some((a, b)) => {
                        nonempty += 1;
                        assert_eq!(g.z, 1.0, "sphere clip {c:?}: cpu {a},{b}");
                        assert!(close(g.x, a, 1e-5) && close(g.y, b, 1e-5), "sphere clip {c:?}: {g} vs {a},{b}");
                    }
                }
            }
            assert!(nonempty > N / 10, "sphere clips should not be mostly empty ({nonempty} of {N})");
        },
    },
    twin_cone_falloff {
        wgsl: "shared.wgsl",
        rust: "crate::geometry::Cone::falloff",
        covers: &[],
        eval: "out.x = cone_falloff(a.x, a.y, a.z);",
        check: |h| {
            // Hard cones (every fourth) and soft ones.
            let mut rng = math_rng();
            let cases: Vec<[Vec4; 4]> = (0..N)
                .map(|i| {
                    let outer = rng.range(0.1, 0.95);
                    let inner = if i % 4 == 0 { outer } else { rng.range(outer, 1.0) };
                    first(Vec4::new(rng.range(0.0, 1.0), outer, inner, 0.0))
                })
                .collect();
            for (c, g) in cases.iter().zip(h.run(&cases)) {
                let cpu = vrsm::geometry::Cone { cos_outer: c[0].y, cos_inner: c[0].z }.falloff(c[0].x);
                assert!(close(g.x, cpu, 1e-5), "cone_falloff {c:?}: {} vs {cpu}", g.x);
            }
        },
    },
    twin_versine {
        wgsl: "shared.wgsl",
        rust: "crate::geometry::spoke_geometry::versine",
        covers: &[],
        eval: "out.x = versine(normalize(a.xyz), normalize(b.xyz));",
        check: |h| {
            let mut rng = math_rng();
            let cases: Vec<[Vec4; 4]> = (0..N)
                .map(|_| [rng.unit_vector().extend(0.0), rng.unit_vector().extend(0.0), Vec4::ZERO, Vec4::ZERO])
                .collect();
            for (c, g) in cases.iter().zip(h.run(&cases)) {
                let cpu = vrsm::geometry::spoke_geometry::versine(c[0].truncate(), c[1].truncate());
                assert!(close(g.x, cpu, 1e-5), "versine: {} vs {cpu}", g.x);
            }
        },
    },
    twin_ray_spoke {
        wgsl: "shared.wgsl",
        rust: "crate::geometry::spoke_geometry::SpokeGeometry::ray_spoke",
        covers: &[],
        eval: "let s = ray_spoke(a, b.xy, c);
        out = vec4<f32>(s.angle, s.k, 0.0, 0.0);",
        check: |h| {
            let (epi, cases) = spoke_cases();
            for (c, g) in cases.iter().zip(h.run(&cases)) {
                let s = epi.ray_spoke(c[2]).unwrap();
                assert!(
                    (g.x - s.angle).abs() <= 2e-5 && close(g.y, s.k, 1e-5),
                    "ray_spoke: {g} vs {} {}",
                    s.angle,
                    s.k
                );
            }
        },
    },
    twin_radial_from_t {
        wgsl: "shared.wgsl",
        rust: "crate::geometry::spoke_geometry::RaySpoke::radial_from_t",
        covers: &[],
        eval: "out.x = radial_from_t(ray_spoke(a, b.xy, c), d.x);",
        check: |h| {
            let (epi, cases) = spoke_cases();
            for (c, g) in cases.iter().zip(h.run(&cases)) {
                let r = epi.ray_spoke(c[2]).unwrap().radial_from_t(c[3].x);
                assert!(close(g.x, r, 1e-4), "radial_from_t: {} vs {r}", g.x);
            }
        },
    },
    twin_t_from_radial {
        wgsl: "shared.wgsl",
        rust: "crate::geometry::spoke_geometry::RaySpoke::t_from_radial",
        covers: &[],
        eval: "out.x = t_from_radial(ray_spoke(a, b.xy, c), d.y);",
        check: |h| {
            let (epi, cases) = spoke_cases();
            for (c, g) in cases.iter().zip(h.run(&cases)) {
                let t = epi.ray_spoke(c[2]).unwrap().t_from_radial(c[3].y);
                assert!(close(g.x, t, 1e-3), "t_from_radial: {} vs {t}", g.x);
            }
        },
    },
    twin_angular_fraction {
        wgsl: "shared.wgsl",
        rust: "crate::spokes::angular_range::AngularRange::angular_fraction",
        covers: &[],
        eval: "out.x = angular_fraction(a.x, a.y, a.z);",
        check: |h| {
            let cases = arc_cases();
            for (c, g) in cases.iter().zip(h.run(&cases)) {
                let range = vrsm::spokes::angular_range::AngularRange { start: c[0].x, width: c[0].y };
                let cpu = range.angular_fraction(c[0].z);
                assert!(close(g.x, cpu, 1e-4), "angular_fraction {c:?}: {} vs {cpu}", g.x);
            }
        },
    },
    twin_spoke_index {
        wgsl: "shared.wgsl",
        rust: "crate::spokes::angular_range::AngularRange::spoke_index",
        covers: &[],
        eval: "out.x = f32(spoke_index(a.x, a.y, a.z, u32(a.w)));",
        check: |h| {
            let cases = arc_cases();
            for (c, g) in cases.iter().zip(h.run(&cases)) {
                let range = vrsm::spokes::angular_range::AngularRange { start: c[0].x, width: c[0].y };
                let cpu = range.spoke_index(c[0].z, c[0].w as u32) as f32;
                assert!((g.x - cpu).abs() <= 1.0, "spoke_index {c:?}: {} vs {cpu}", g.x);
            }
        },
    },
    twin_aces_filmic {
        wgsl: "shared.wgsl",
        rust: "crate::image_io::aces_filmic",
        covers: &[],
        eval: "out.x = aces_filmic(a.x);",
        check: |h| {
            let cases = tone_cases();
            for (c, g) in cases.iter().zip(h.run(&cases)) {
                let cpu = vrsm::image_io::aces_filmic(c[0].x);
                assert!(close(g.x, cpu, 1e-5), "aces_filmic {}: {} vs {cpu}", c[0].x, g.x);
            }
        },
    },
    twin_encode_srgb {
        wgsl: "shared.wgsl",
        rust: "crate::image_io::encode_srgb",
        covers: &[],
        eval: "out.x = encode_srgb(a.y);",
        check: |h| {
            let cases = tone_cases();
            for (c, g) in cases.iter().zip(h.run(&cases)) {
                let cpu = vrsm::image_io::encode_srgb(c[0].y);
                assert!(close(g.x, cpu, 1e-4), "encode_srgb {}: {} vs {cpu}", c[0].y, g.x);
            }
        },
    },
    twin_texel_of_ndc {
        wgsl: "shared.wgsl",
        rust: "crate::geometry::TexelGrid::texel_of_ndc",
        covers: &[],
        eval: "out = vec4<f32>(vec3<f32>(texel_of_ndc(a.xy, u32(a.z))), 0.0);",
        check: |h| {
            let mut rng = math_rng();
            let grid = vrsm::geometry::TexelGrid { resolution: 512 };
            let cases: Vec<[Vec4; 4]> =
                (0..N).map(|_| first(Vec4::new(rng.range(-1.1, 1.1), rng.range(-1.1, 1.1), 512.0, 0.0))).collect();
            for (c, g) in cases.iter().zip(h.run(&cases)) {
                match grid.texel_of_ndc(Vec2::new(c[0].x, c[0].y)) {
                    None => assert_eq!(g.z, 0.0, "texel_of_ndc {c:?}: gpu {g}"),
                    Some((col, row)) => assert_eq!((g.x, g.y, g.z), (col as f32, row as f32, 1.0), "{c:?}"),
                }
            }
        },
    },
    twin_glow_scale {
        wgsl: "light_kind.wgsl",
        rust: "crate::light::glow_scale",
        covers: &[],
        eval: "out.x = glow_scale(vec2<f32>(0.0, a.x));",
        check: |h| {
            let cases = epipolar_cases();
            for (c, g) in cases.iter().zip(h.run(&cases)) {
                let ray = vrsm::light::RayLight::Point { t_c: 0.0, h: c[0].x };
                assert!(close(g.x, vrsm::light::glow_scale(&ray), 1e-6), "glow_scale {c:?}: {g}");
            }
        },
    },
    twin_depth_break {
        wgsl: "epipolar_math.wgsl",
        rust: "crate::epipolar_sampling::depth_break",
        covers: &[],
        eval: "out.x = select(0.0, 1.0, depth_break(a.z, a.w, b.x));",
        check: |h| {
            let cases = epipolar_cases();
            for (c, g) in cases.iter().zip(h.run(&cases)) {
                let cpu = vrsm::epipolar_sampling::depth_break(c[0].z, c[0].w, c[1].x);
                assert_eq!(is_one(g.x), cpu, "depth_break {c:?}");
            }
        },
    },
    twin_bends {
        wgsl: "epipolar_math.wgsl",
        rust: "crate::epipolar_sampling::bends",
        covers: &[],
        eval: "out.x = select(0.0, 1.0, bends(b.y, b.z, b.w, c.x));",
        check: |h| {
            let cases = epipolar_cases();
            for (c, g) in cases.iter().zip(h.run(&cases)) {
                let cpu = vrsm::epipolar_sampling::bends(c[1].y, c[1].z, c[1].w, c[2].x);
                assert_eq!(is_one(g.x), cpu, "bends {c:?}");
            }
        },
    },
    twin_refine_half {
        wgsl: "epipolar_math.wgsl",
        rust: "crate::epipolar_sampling::refine_half",
        covers: &[],
        eval: "out.x = f32(refine_half(u32(c.y), u32(c.z)));",
        check: |h| {
            let cases = epipolar_cases();
            for (c, g) in cases.iter().zip(h.run(&cases)) {
                let cpu = vrsm::epipolar_sampling::refine_half(c[2].y as u32, c[2].z as u32);
                assert_eq!(g.x as u32, cpu, "refine_half {c:?}");
            }
        },
    },
    twin_sample_break {
        wgsl: "epipolar_math.wgsl",
        rust: "crate::epipolar_sampling::sample_break",
        covers: &[],
        eval:
            "out.x = select(0.0, 1.0, sample_break(SampleKey(a.x, u32(a.y), 0.0), SampleKey(a.z, u32(a.w), 0.0), b.x));",
        check: |h| {
            // (t, state) of two neighbours, then the depth threshold.
            let mut rng = math_rng();
            let cases: Vec<[Vec4; 4]> = (0..N)
                .map(|_| {
                    let t = rng.range(0.1, 50.0);
                    let states = [(rng.next_f32() * 8.0).floor(), (rng.next_f32() * 8.0).floor()];
                    let keys = Vec4::new(t, states[0], t * rng.range(0.95, 1.05), states[1]);
                    [keys, Vec4::new(0.02, 0.0, 0.0, 0.0), Vec4::ZERO, Vec4::ZERO]
                })
                .collect();
            for (c, g) in cases.iter().zip(h.run(&cases)) {
                use vrsm::epipolar_sampling::{sample_break, SampleKey};
                let key = |t: f32, state: f32| SampleKey { t, state: state as u32, unshadowed: 0.0 };
                let cpu = sample_break(key(c[0].x, c[0].y), key(c[0].z, c[0].w), c[1].x);
                assert_eq!(is_one(g.x), cpu, "sample_break {c:?}");
            }
        },
    },
    twin_inscatter_tail {
        wgsl: "airlight.wgsl",
        rust: "crate::light::inscatter_tail",
        covers: &[
            ("tail_ray", "airlight.wgsl", "crate::light::tail_ray"),
            ("airlight_row", "airlight.wgsl", "crate::airlight::airlight_row"),
            ("airlight_lookup", "airlight.wgsl", "crate::airlight::airlight_lookup"),
        ],
        eval: "out.x = inscatter_tail(tail_ray(Channel(a.x, a.y, a.z), vec2<f32>(b.x, b.y)), b.z);",
        check: |h| {
            // The tabulated tail of the in-scatter (the radial method's interval integral), on rays from
            // h = 1e-3 to 30.
            use vrsm::airlight::AirlightTable;
            use vrsm::light::{inscatter_tail, tail_ray};
            let mut rng = SplitMix64::new(77);
            let g = 0.35;
            let table = AirlightTable::build(g);
            let cases: Vec<[Vec4; 4]> = (0..1024)
                .map(|_| {
                    let m = Vec4::new(rng.range(0.01, 0.3), rng.range(0.0, 0.2), g, 0.0);
                    let h = 10f32.powf(rng.range(-3.0, 1.5));
                    [m, Vec4::new(rng.range(-20.0, 40.0), h, rng.range(0.0, 60.0), 0.0), Vec4::ZERO, Vec4::ZERO]
                })
                .collect();
            let data = TwinData { airlight: &table.values, ..Default::default() };
            for (c, got) in cases.iter().zip(h.run_with(&cases, &data)) {
                let ray = vrsm::light::RayLight::Point { t_c: c[1].x, h: c[1].y };
                let cpu = inscatter_tail(&table.values, &tail_ray(&channel(c[0]), &ray), c[1].z);
                assert!(close(got.x, cpu, 1e-4), "inscatter_tail {c:?}: {} vs {cpu}", got.x);
            }
        },
    },
    twin_walk_segments {
        wgsl: "walk.wgsl",
        rust: "crate::spokes::walk::walk_segments",
        covers: &[
            ("crossing", "walk.wgsl", "crate::spokes::walk::crossing"),
            ("segment_versine", "segment.wgsl", "crate::spokes::segments::segment_versine"),
            ("set_lit", "lit_ranges.wgsl", "crate::spokes::walk::LitRanges::set"),
        ],
        eval: "boundary_calls = 0u;
        let w = walk_segments(u32(a.x), u32(a.y), a.z > 0.5, b.x, b.y, a.w, WalkContext(0.0));
        out = vec4<f32>(w.value.x, f32(w.reads), f32(boundary_calls), 0.0);",
        check: |h| {
            // Random spokes and ray ranges, with constant and with two-angle segments: the same lit ranges
            // (their number, and a value that changes when they are split or merged differently) and the
            // same visits.
            use vrsm::spokes::segments::Segment;
            use vrsm::spokes::walk::walk_segments;
            let mut rng = SplitMix64::new(4242);
            for two_angle in [false, true] {
                let mut spokes: Vec<(u32, Vec<Segment>)> = Vec::new();
                let mut words: Vec<f32> = Vec::new();
                let mut count = 0u32;
                for _ in 0..64 {
                    let n = 1 + (rng.next_u64() % 12) as usize;
                    let mut ends: Vec<f32> = (0..n).map(|_| rng.range(0.0, 1.0)).collect();
                    ends.sort_by(f32::total_cmp);
                    *ends.last_mut().unwrap() = 1.0;
                    let segs: Vec<Segment> = ends
                        .iter()
                        .map(|&end| {
                            if rng.next_f32() < 0.4 {
                                Segment { end, versine: f32::INFINITY, slope: 0.0 }
                            } else {
                                let slope = if two_angle && rng.next_f32() < 0.7 { rng.range(-2.0, 2.0) } else { 0.0 };
                                Segment { end, versine: rng.range(0.0, 0.5), slope }
                            }
                        })
                        .collect();
                    spokes.push((count, segs.clone()));
                    count += segs.len() as u32;
                    for s in &segs {
                        words.extend([s.end, if s.versine.is_finite() { s.versine } else { 3.0e38 }]);
                        if two_angle {
                            words.push(s.slope);
                        }
                    }
                }
                let cases: Vec<([Vec4; 4], usize)> = (0..512)
                    .map(|i| {
                        let k = i % spokes.len();
                        let (base, segs) = &spokes[k];
                        let capped = rng.next_f32() < 0.3;
                        let u0 = rng.range(-0.2, 1.1);
                        let u1 = u0 + rng.range(0.0, 0.8);
                        let q = rng.range(0.0, 0.5);
                        let a = Vec4::new(*base as f32, segs.len() as f32, capped as u32 as f32, q);
                        ([a, Vec4::new(u0, u1, 0.0, 0.0), Vec4::ZERO, Vec4::ZERO], k)
                    })
                    .collect();
                let inputs: Vec<[Vec4; 4]> = cases.iter().map(|c| c.0).collect();
                let data = TwinData { segments: &words, two_angle, ..Default::default() };
                for ((c, k), g) in cases.iter().zip(h.run_with(&inputs, &data)) {
                    let (capped, q, u0, u1) = (c[0].z > 0.5, c[0].w, c[1].x, c[1].y);
                    let mut calls = 0u32;
                    let w = walk_segments(&spokes[*k].1, capped, u0, u1, q, |u| {
                        calls += 1;
                        u * u + 0.3 * u
                    });
                    let what = format!("walk {c:?} (two-angle {two_angle})");
                    assert_eq!((g.y, g.z), (w.reads as f32, calls as f32), "{what}: reads, boundaries");
                    assert!((g.x - w.value).abs() <= 1e-5, "{what}: {} vs {}", g.x, w.value);
                }
            }
        },
    },
    twin_walk_tree {
        wgsl: "tree_walk.wgsl",
        rust: "crate::spokes::minmax::walk_tree",
        covers: &[
            ("node_decides", "tree_walk.wgsl", "crate::spokes::minmax::node_decides"),
            ("level_offset", "tree_layout.wgsl", "crate::spokes::minmax::level_offset"),
            ("set_lit", "lit_ranges.wgsl", "crate::spokes::walk::LitRanges::set"),
        ],
        eval: "boundary_calls = 0u;
        let w = walk_tree(u32(a.x), u32(b.z), u32(a.y), u32(a.z), b.x, b.y, a.w, WalkContext(0.0));
        out = vec4<f32>(w.value.x, f32(w.reads), f32(boundary_calls), 0.0);",
        check: |h| {
            // Random spokes (with slack, lit gaps and a padded tree) and ray ranges: the same value (which
            // changes when lit ranges split or merge differently), the same nodes visited and the same
            // boundary evaluations.
            use vrsm::spokes::minmax::{build_tree, walk_tree};
            let mut rng = SplitMix64::new(808);
            let (spokes, steps) = (24u32, 200u32);
            let leaves = steps.next_power_of_two();
            let mut rows: Vec<[f32; 2]> = Vec::new();
            for _ in 0..spokes * steps {
                let f = rng.range(0.0, 0.5);
                rows.push(if rng.next_f32() < 0.4 { [3.0e38; 2] } else { [f, f + rng.range(0.0, 0.1)] });
            }
            let inf = |v: f32| if v >= 1e38 { f32::INFINITY } else { v };
            let mut nodes: Vec<[f32; 2]> = Vec::new();
            let mut cpu_rows = Vec::new();
            for i in 0..spokes as usize {
                let row = &rows[i * steps as usize..(i + 1) * steps as usize];
                let front: Vec<f32> = row.iter().map(|t| inf(t[0])).collect();
                let back: Vec<f32> = row.iter().map(|t| inf(t[1])).collect();
                let mut tree = vec![[0.0f32; 2]; (leaves - 1) as usize];
                build_tree(&front, &back, leaves, &mut tree);
                // The GPU's "no occluder" and padding values stand for the CPU's ±∞.
                nodes.extend(tree.iter().map(|n| n.map(|v| v.clamp(-3.4e38, 3.0e38))));
                cpu_rows.push((front, back, tree));
            }
            let cases: Vec<[Vec4; 4]> = (0..512)
                .map(|k| {
                    let i = (k % spokes as usize) as f32;
                    let u0 = rng.range(-0.2, 1.1);
                    let u1 = u0 + rng.range(0.0, 0.7);
                    let q = rng.range(0.0, 0.6);
                    let a = Vec4::new(i, steps as f32, leaves as f32, q);
                    [a, Vec4::new(u0, u1, spokes as f32, 0.0), Vec4::ZERO, Vec4::ZERO]
                })
                .collect();
            // The GPU's map and nodes are texel-major (tree_layout.wgsl).
            let leaves_gpu = vrsm::gpu::radial_map::texel_major(&rows, spokes, steps);
            let nodes_gpu = vrsm::gpu::radial_map::texel_major(&nodes, spokes, leaves - 1);
            let data = TwinData { leaves: &leaves_gpu, nodes: &nodes_gpu, ..Default::default() };
            for (c, g) in cases.iter().zip(h.run_with(&cases, &data)) {
                let (front, back, tree) = &cpu_rows[c[0].x as usize];
                let mut calls = 0u32;
                let w = walk_tree(front, back, tree, leaves, c[1].x, c[1].y, c[0].w, |u| {
                    calls += 1;
                    u * u + 0.3 * u
                });
                assert_eq!((g.y, g.z), (w.reads as f32, calls as f32), "descent {c:?}: nodes and boundaries");
                assert!((g.x - w.value).abs() <= 1e-5, "descent {c:?}: {} vs {}", g.x, w.value);
            }
        },
    },
];

/// Marked twins whose WGSL side is not compared on its own but through a whole pass or whole images, by
/// the tests named (in tests/gpu.rs): (tests, twins).
const CHECKED_ELSEWHERE: &[(&[&str], &[&str])] = &[
    // The pixel's ray, the light's relation to it, the march, the walk at a pixel and the surface light,
    // through every method's image and statistics.
    (
        &["gpu_and_cpu_agree_for_each_method", "gpu_and_cpu_report_the_same_statistics"],
        &[
            "ray_through",
            "pixel_ray",
            "primary_ray",
            "ray_light",
            "light_distance",
            "near_epipole",
            "frame_channel",
            "frame_transmittance",
            "march",
            "march_sample",
            "target_texel",
            "inscatter",
            "clip_inside_frustum",
            "light_path",
            "to_light",
            "light_spreading",
            "texel_footprint",
            "surface_visibility",
            "shadow_visibility",
            "froxel_density",
            "froxel_apply",
        ],
    ),
    // A directional light's relation to a ray.
    (&["gpu_and_cpu_agree_with_a_directional_light"], &["ray_light_of", "march_ray_phase"]),
    // A spot light's range, in the surface light.
    (&["gpu_and_cpu_agree_for_a_spot_light_with_a_range"], &["in_range"]),
    // The cap of the front map where the near plane cuts a solid.
    (&["gpu_and_cpu_agree_for_a_solid_cut_by_the_near_plane"], &["near_plane_path"]),
    // A soft cone's falloff, on the surface and integrated along the rays.
    (
        &["gpu_and_cpu_agree_with_a_soft_spot_cone", "gpu_and_cpu_agree_with_a_coloured_medium"],
        &["cos_to_axis", "light_falloff", "band_falloff", "inscatter_interval_weighted", "cone_tail"],
    ),
    // The radial map's texels, read by the segments pass (straight from the shadow maps or from the
    // radial map pass) and by the images.
    (
        &["segments_from_the_shadow_maps_equal_those_from_the_radial_map", "gpu_and_cpu_agree_for_each_method"],
        &["light_ray_through_ndc", "point_versine", "radial_texel"],
    ),
    // The segments pass (both builds) against build_spoke_segments: counts, offsets and segments; the
    // parallel build's pieces against build_spoke_segments_chunked's through it.
    (
        &["segments_pass_matches_cpu", "parallel_build_covers_every_spoke_of_a_large_map"],
        &[
            "build_spoke_segments",
            "start_run",
            "extend_run",
            "fit_texel",
            "two_angle_slope",
            "build_spoke_segments_parallel",
            "chunk_texels",
            "run_identity",
            "chunk_bounds",
            "cross_chunk",
        ],
    ),
    // The min-max tree pass against build_tree, node for node.
    (&["minmax_tree_pass_matches_cpu"], &["leaf"]),
    // The epipolar pass's samples against the CPU's, slot by slot, and its images.
    (
        &["epipolar_samples_match_cpu", "gpu_and_cpu_agree_for_each_method"],
        &[
            "sample_position",
            "end_state",
            "unshadowed",
            "is_source",
            "interpolate",
            "spread_too_far",
            "slice_taps",
            "unwarp_pixel",
        ],
    ),
];

const TWIN_BINDINGS: &[BindingDecl] = &[
    decl("inputs", Binding::Storage),
    decl("outputs", Binding::StorageReadWrite),
    decl("params", Binding::Uniform),
    decl("segments", Binding::Storage),
    decl("airlight", Binding::Texture),
    decl("radial_map", Binding::Storage),
    decl("tree", Binding::Storage),
];

/// The buffers the harness binds: `segments` (words of segment.wgsl, with `TWO_ANGLE` as `two_angle`) feed
/// the segment walk, `airlight` the tabulated integral, `leaves` and `nodes` the tree descent.
#[derive(Default)]
struct TwinData<'a> {
    segments: &'a [f32],
    two_angle: bool,
    airlight: &'a [f32],
    leaves: &'a [[f32; 2]],
    nodes: &'a [[f32; 2]],
}

/// Runs one twin's cases on the GPU.
struct Harness<'a> {
    ctx: &'a GpuContext,
    twin: &'a Twin,
}

impl Harness<'_> {
    fn run(&self, cases: &[[Vec4; 4]]) -> Vec<Vec4> {
        self.run_with(cases, &TwinData::default())
    }

    /// The twin's WGSL on `cases` (four vec4 each) with `data` bound: one `out` per case.
    fn run_with(&self, cases: &[[Vec4; 4]], data: &TwinData) -> Vec<Vec4> {
        let TwinData { segments, two_angle, airlight, leaves, nodes } = *data;
        let device = &self.ctx.device;
        let layout = DeclaredLayout::new(device, "twins", wgpu::ShaderStages::COMPUTE, TWIN_BINDINGS);
        let main = main_wgsl(self.twin.eval);
        use vrsm::gpu::minmax_tree::TREE_WALK;
        use vrsm::gpu::wgsl::{assemble, AIRLIGHT, EPIPOLAR_MATH, FROXEL_MATH, SPOT_CONE, WALK};
        let extra = format!("{}\n{main}", include_str!("twins.wgsl"));
        let source = assemble(&[&AIRLIGHT, &SPOT_CONE, &WALK, &TREE_WALK, &EPIPOLAR_MATH, &FROXEL_MATH], &extra)
            .unwrap_or_else(|e| panic!("{}: {e:#}", self.twin.test));
        let parts = [source.as_str()];
        let constants = [("TWO_ANGLE", two_angle as u32 as f64)];
        let pipeline =
            compute_pipeline(device, &vrsm::gpu::PipelineCache::default(), "twins", &[&layout], &parts, &constants)
                .unwrap_or_else(|e| panic!("{}: {e:#}", self.twin.test));
        let init = |label: &str, contents: &[u8], usage| {
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor { label: Some(label), contents, usage })
        };
        // Every storage buffer gets one value more, so that none is empty.
        let storage = |label: &str, values: &[f32]| {
            let values: Vec<f32> = values.iter().copied().chain([0.0]).collect();
            init(label, bytemuck::cast_slice(&values), wgpu::BufferUsages::STORAGE)
        };
        let pairs = |label: &str, values: &[[f32; 2]]| {
            let values: Vec<[f32; 2]> = values.iter().copied().chain([[0.0; 2]]).collect();
            init(label, bytemuck::cast_slice(&values), wgpu::BufferUsages::STORAGE)
        };
        let segment_buf = storage("twins::segments", segments);
        // The table as the renderers bind it (an R32Float texture), or one texel where a twin reads none.
        let (columns, rows) = match airlight.is_empty() {
            true => (1, 1),
            false => (vrsm::airlight::AIRLIGHT_COLUMNS as u32, vrsm::airlight::AIRLIGHT_ROWS as u32),
        };
        let texels: Vec<f32> = if airlight.is_empty() { vec![0.0] } else { airlight.to_vec() };
        assert_eq!(texels.len(), (columns * rows) as usize, "an airlight table is AIRLIGHT_COLUMNS x AIRLIGHT_ROWS");
        let airlight_texture = device.create_texture_with_data(
            &self.ctx.queue,
            &wgpu::TextureDescriptor {
                label: Some("twins::airlight"),
                size: wgpu::Extent3d { width: columns, height: rows, depth_or_array_layers: 1 },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: wgpu::TextureFormat::R32Float,
                usage: wgpu::TextureUsages::TEXTURE_BINDING,
                view_formats: &[],
            },
            wgpu::util::TextureDataOrder::LayerMajor,
            bytemuck::cast_slice(&texels),
        );
        let airlight_view = airlight_texture.create_view(&Default::default());
        let (leaf_buf, node_buf) = (pairs("twins::leaves", leaves), pairs("twins::nodes", nodes));
        let flat: Vec<[f32; 4]> = cases.iter().flat_map(|c| c.map(|v| v.to_array())).collect();
        let inputs = init("twins::inputs", bytemuck::cast_slice(&flat), wgpu::BufferUsages::STORAGE);
        let size = (cases.len() * 16) as u64;
        let outputs = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("twins::outputs"),
            size,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let params = [cases.len() as u32, 0, 0, 0];
        let params_buf = init("twins::params", bytemuck::cast_slice(&params), wgpu::BufferUsages::UNIFORM);
        let bind = layout.bind(
            device,
            &[
                inputs.as_entire_binding(),
                outputs.as_entire_binding(),
                params_buf.as_entire_binding(),
                segment_buf.as_entire_binding(),
                wgpu::BindingResource::TextureView(&airlight_view),
                leaf_buf.as_entire_binding(),
                node_buf.as_entire_binding(),
            ],
        );
        let mut encoder = device.create_command_encoder(&Default::default());
        let groups = Workgroups::Direct([(cases.len() as u32).div_ceil(64), 1, 1]);
        dispatch(&mut encoder, Timer::NONE, "twins", &pipeline, &[&bind], groups);
        self.ctx.queue.submit([encoder.finish()]);
        let bytes = vrsm::gpu::read_buffer(device, &self.ctx.queue, &outputs, size).unwrap();
        bytemuck::cast_slice::<u8, [f32; 4]>(&bytes).iter().map(|v| Vec4::from_array(*v)).collect()
    }
}

/// The harness's entry point for one twin: `eval` per case, from its inputs `a`, `b`, `c`, `d` into `out`.
fn main_wgsl(eval: &str) -> String {
    format!(
        "@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {{
    let i = gid.x;
    if (i >= params.x) {{
        return;
    }}
    let a = inputs[4u * i];
    let b = inputs[4u * i + 1u];
    let c = inputs[4u * i + 2u];
    let d = inputs[4u * i + 3u];
    var out = vec4<f32>(0.0);
    {eval}
    outputs[i] = out;
}}
"
    )
}

/// The test of registry entry `test`.
fn run_twin(test: &str) {
    let twin = TWINS.iter().find(|t| t.test == test).expect("every twin test has its registry entry");
    let Some(ctx) = gpu() else { return };
    (twin.check)(&Harness { ctx: &ctx, twin });
}

fn crate_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The files under `dir` (recursively) whose name ends in `.{ext}`, sorted.
fn files(dir: &Path, ext: &str) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut dirs = vec![dir.to_path_buf()];
    while let Some(d) = dirs.pop() {
        for entry in std::fs::read_dir(&d).unwrap_or_else(|e| panic!("cannot list {}: {e}", d.display())) {
            let path = entry.expect("directory entry").path();
            if path.is_dir() {
                dirs.push(path);
            } else if path.extension().and_then(|e| e.to_str()) == Some(ext) {
                out.push(path);
            }
        }
    }
    out.sort();
    out
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()))
}

/// One marker: the twin's name (the WGSL function's), its WGSL file's name, the CPU twin's path, and where
/// the marker is.
#[derive(Debug)]
struct Marker {
    name: String,
    wgsl: String,
    rust: String,
    at: String,
}

/// The identifier at the start of `s`.
fn ident(s: &str) -> &str {
    &s[..s.find(|c: char| !(c.is_alphanumeric() || c == '_')).unwrap_or(s.len())]
}

fn is_rust_path(path: &str) -> bool {
    path.starts_with("crate::") && path.split("::").all(|p| !p.is_empty() && ident(p) == p)
}

/// The `// twin: <path>` markers of the WGSL files under `src`; malformed or misplaced markers, and a twin
/// named in prose ("twin of …") right above a function, go to `errors`.
fn wgsl_markers(src: &Path, errors: &mut Vec<String>) -> Vec<Marker> {
    let mut markers = Vec::new();
    for path in files(src, "wgsl") {
        let file = path.file_name().and_then(|n| n.to_str()).expect("UTF-8 file name");
        scan_wgsl(file, &read(&path), &mut markers, errors);
    }
    markers
}

/// [`wgsl_markers`] of one file.
fn scan_wgsl(file: &str, text: &str, markers: &mut Vec<Marker>, errors: &mut Vec<String>) {
    let lines: Vec<&str> = text.lines().collect();
    for (i, line) in lines.iter().enumerate() {
        let at = format!("{file}:{}", i + 1);
        if let Some(rust) = line.strip_prefix("// twin: ") {
            // Right above the function, or above its attributes.
            let next = lines[i + 1..].iter().find(|l| !l.starts_with('@'));
            match next.and_then(|l| l.strip_prefix("fn ")) {
                Some(f) if is_rust_path(rust) => {
                    let (name, wgsl) = (ident(f).to_owned(), file.to_owned());
                    markers.push(Marker { name, wgsl, rust: rust.to_owned(), at: at.clone() });
                }
                Some(_) => errors.push(format!("{at}: `{line}` does not name a Rust path (crate::…)")),
                None => errors.push(format!("{at}: `{line}` is not right above a function")),
            }
        } else if line.trim_start().starts_with("//") && line.contains("twin:") {
            errors.push(format!("{at}: `{line}`: the marker is `// twin: crate::…`, alone on its line"));
        }
        if line.starts_with("fn ") {
            let above = lines[..i].iter().rev().take_while(|l| l.starts_with("//") || l.starts_with('@'));
            for l in above.filter(|l| !l.starts_with("// twin: ") && l.to_lowercase().contains("twin of")) {
                errors.push(format!("{at}: `{l}`: a function's twin is named by its marker only"));
            }
        }
    }
}

/// The Rust module path of a file under `src`.
fn module_path(src: &Path, file: &Path) -> String {
    let rel = file.strip_prefix(src).expect("a file under src").with_extension("");
    let mut parts: Vec<String> = rel.iter().map(|p| p.to_str().expect("UTF-8 path").to_owned()).collect();
    if matches!(parts.last().map(String::as_str), Some("mod" | "lib")) {
        parts.pop();
    }
    std::iter::once("crate".to_owned()).chain(parts).collect::<Vec<_>>().join("::")
}

/// The type of an `impl` line (`impl<T: A> Trait<T> for Name<T> {` gives `Name`).
fn impl_type(line: &str) -> String {
    let mut rest = line.strip_prefix("impl").expect("an impl line");
    if rest.starts_with('<') {
        // Skip the generics (an arrow's `>` closes nothing).
        let (mut depth, mut prev) = (0, ' ');
        for (k, ch) in rest.char_indices() {
            match ch {
                '<' => depth += 1,
                '>' if prev != '-' => depth -= 1,
                _ => {}
            }
            prev = ch;
            if depth == 0 {
                rest = &rest[k + 1..];
                break;
            }
        }
    }
    let rest = rest.rsplit(" for ").next().unwrap_or(rest).trim_start();
    ident(rest.rsplit("::").next().unwrap_or(rest)).to_owned()
}

/// The function an item line defines, if it is one.
fn fn_name(line: &str) -> Option<&str> {
    let mut rest = line.trim_start();
    if let Some(r) = rest.strip_prefix("pub") {
        rest = r.strip_prefix('(').map_or(r, |r| &r[r.find(')').map_or(0, |k| k + 1)..]).trim_start();
    }
    for qualifier in ["const ", "async ", "unsafe "] {
        rest = rest.strip_prefix(qualifier).unwrap_or(rest);
    }
    rest.strip_prefix("fn ").map(ident)
}

/// The ``/// WGSL twin: `name` in file.wgsl.`` markers of the Rust files under `src`, with the path of the
/// function each documents; malformed or misplaced markers, and a twin named in prose ("twin of …") in
/// a function's documentation, go to `errors`.
fn rust_markers(src: &Path, errors: &mut Vec<String>) -> Vec<Marker> {
    let mut markers = Vec::new();
    for path in files(src, "rs") {
        let file = path.strip_prefix(src).expect("a file under src").display().to_string();
        scan_rust(&module_path(src, &path), &file, &read(&path), &mut markers, errors);
    }
    markers
}

/// [`rust_markers`] of one file, of module `module`.
fn scan_rust(module: &str, file: &str, text: &str, markers: &mut Vec<Marker>, errors: &mut Vec<String>) {
    let mut owner: Option<String> = None;
    // The markers and the other twin lines of the documentation being read.
    let (mut pending, mut prose): (Vec<Marker>, Vec<String>) = (Vec::new(), Vec::new());
    for (i, line) in text.lines().enumerate() {
        let at = format!("{file}:{}", i + 1);
        if line.starts_with("impl") {
            owner = Some(impl_type(line));
        } else if line.starts_with('}') {
            owner = None;
        }
        let doc = line.trim_start();
        if let Some(rest) = doc.strip_prefix("/// WGSL twin: ") {
            let parsed = rest
                .strip_prefix('`')
                .and_then(|r| r.split_once("` in "))
                .and_then(|(name, f)| Some((name, f.strip_suffix('.')?)))
                .filter(|(name, f)| ident(name) == *name && f.ends_with(".wgsl") && !f.contains(' '));
            match parsed {
                Some((name, f)) => pending.push(Marker {
                    name: name.to_owned(),
                    wgsl: f.to_owned(),
                    rust: String::new(),
                    at: at.clone(),
                }),
                None => errors.push(format!("{at}: `{doc}`: the marker is ``/// WGSL twin: `name` in file.wgsl.``")),
            }
        } else if doc.starts_with("///") {
            if doc.to_lowercase().contains("twin of") {
                prose.push(format!("{at}: `{doc}`"));
            }
        } else if !doc.starts_with("#[") {
            let name = fn_name(line);
            if let Some(name) = name {
                let indented = line.starts_with(char::is_whitespace);
                let owner = owner.as_deref().filter(|_| indented);
                let item = [Some(module), owner, Some(name)].into_iter().flatten().collect::<Vec<_>>();
                for mut m in pending.drain(..) {
                    m.rust = item.join("::");
                    markers.push(m);
                }
                errors.extend(prose.drain(..).map(|p| format!("{p}: a function's twin is named by its marker only")));
            }
            errors.extend(pending.drain(..).map(|m| format!("{}: a WGSL twin marker not on a function", m.at)));
            prose.clear();
        }
    }
}

/// The markers on both sides agree; every registry entry, and every function it covers, is marked on both
/// sides; every marked twin is in the registry or checked elsewhere (the tests named exist).
#[test]
fn twins_are_marked_on_both_sides() {
    let src = crate_dir().join("src");
    let mut errors = Vec::new();
    let wgsl = wgsl_markers(&src, &mut errors);
    let rust = rust_markers(&src, &mut errors);
    eprintln!("twin markers: {} in WGSL, {} in Rust; {} registry entries", wgsl.len(), rust.len(), TWINS.len());
    let mut by_name: BTreeMap<&str, &Marker> = BTreeMap::new();
    for m in &wgsl {
        if let Some(other) = by_name.insert(&m.name, m) {
            errors.push(format!("{}: `{}` is marked twice (also {})", m.at, m.name, other.at));
        }
    }
    // Each WGSL marker has its Rust marker on the function it names, and the other way round.
    let rust_keys: BTreeSet<(&str, &str, &str)> =
        rust.iter().map(|m| (m.name.as_str(), m.wgsl.as_str(), m.rust.as_str())).collect();
    for m in &wgsl {
        if !rust_keys.contains(&(m.name.as_str(), m.wgsl.as_str(), m.rust.as_str())) {
            let found: Vec<&str> =
                rust.iter().filter(|r| r.name == m.name && r.wgsl == m.wgsl).map(|r| r.rust.as_str()).collect();
            errors.push(format!(
                "{}: `{}` names `{}`, which has no ``/// WGSL twin: `{}` in {}.`` (found on: {found:?})",
                m.at, m.name, m.rust, m.name, m.wgsl
            ));
        }
    }
    for r in &rust {
        if !by_name.get(r.name.as_str()).is_some_and(|m| m.wgsl == r.wgsl && m.rust == r.rust) {
            errors.push(format!(
                "{}: `{}` ({}) has no `// twin: {}` above `fn {}` in {}",
                r.at, r.rust, r.name, r.rust, r.name, r.wgsl
            ));
        }
    }
    // The registry: unique, marked, with its covered twins.
    let mut registered: BTreeSet<&str> = BTreeSet::new();
    for twin in TWINS {
        if !registered.insert(twin.name()) {
            errors.push(format!("the registry lists `{}` twice", twin.name()));
        }
        let own = (twin.name(), twin.wgsl, twin.rust);
        for (name, wgsl_file, rust_path) in std::iter::once(own).chain(twin.covers.iter().copied()) {
            match by_name.get(name) {
                Some(m) if m.wgsl == wgsl_file && m.rust == rust_path => {}
                Some(m) => errors.push(format!(
                    "{}: `{name}` is marked in {} as the twin of `{}`, the registry says {wgsl_file} and `{rust_path}`",
                    twin.test, m.wgsl, m.rust
                )),
                None => errors.push(format!("{}: `{name}` has no `// twin: {rust_path}` in {wgsl_file}", twin.test)),
            }
        }
    }
    let covered: BTreeSet<&str> = TWINS.iter().flat_map(|t| t.covers.iter().map(|c| c.0)).collect();
    // Checked elsewhere: marked, not also registered, by tests that exist.
    let gpu_tests = read(&crate_dir().join("tests").join("gpu.rs"));
    let mut elsewhere: BTreeSet<&str> = BTreeSet::new();
    for (tests, names) in CHECKED_ELSEWHERE {
        for test in *tests {
            if !gpu_tests.contains(&format!("fn {test}()")) {
                errors.push(format!("CHECKED_ELSEWHERE names `{test}`, which tests/gpu.rs does not define"));
            }
        }
        for name in *names {
            if !by_name.contains_key(name) {
                errors.push(format!("CHECKED_ELSEWHERE lists `{name}`, which no WGSL function is marked as"));
            }
            if registered.contains(name) || covered.contains(name) || !elsewhere.insert(name) {
                errors.push(format!("CHECKED_ELSEWHERE lists `{name}` again"));
            }
        }
    }
    for m in &wgsl {
        let name = m.name.as_str();
        if !registered.contains(name) && !covered.contains(name) && !elsewhere.contains(name) {
            errors.push(format!("{}: `{name}` is neither in the registry nor in CHECKED_ELSEWHERE", m.at));
        }
    }
    assert!(errors.is_empty(), "twin markers:\n  {}", errors.join("\n  "));
    assert!(wgsl.len() >= TWINS.len(), "the scan found only {} WGSL markers", wgsl.len());
}

/// Every registry entry's test is `twin_` and its name.
#[test]
fn the_registry_names_its_tests() {
    let tests: BTreeSet<&str> = TWINS.iter().map(|t| t.test).collect();
    assert_eq!(tests.len(), TWINS.len(), "a test is listed twice");
    for twin in TWINS {
        assert!(!twin.name().is_empty() && ident(twin.name()) == twin.name(), "{}", twin.test);
    }
}

/// The scanners read the forms they are meant to.
#[test]
fn the_marker_scanners_read_their_forms() {
    assert_eq!(impl_type("impl Segment {"), "Segment");
    assert_eq!(impl_type("impl<'b, V: Value, B: FnMut(f32) -> V> LitRanges<'b, V, B> {"), "LitRanges");
    assert_eq!(impl_type("impl std::fmt::Display for Method {"), "Method");
    assert_eq!(fn_name("    pub fn versine_at(&self, u: f32) -> f32 {"), Some("versine_at"));
    assert_eq!(fn_name("pub(crate) const fn level_offset(leaves: u32) -> u32 {"), Some("level_offset"));
    assert_eq!(fn_name("pub struct Segment {"), None);
    let src = Path::new("/x/src");
    assert_eq!(module_path(src, Path::new("/x/src/geometry/mod.rs")), "crate::geometry");
    assert_eq!(module_path(src, Path::new("/x/src/spokes/walk.rs")), "crate::spokes::walk");
    assert!(is_rust_path("crate::medium::phase_hg") && !is_rust_path("medium::phase_hg"));
    // One marked pair, and the forms that fail: a path outside the crate, prose, a marker above nothing.
    let (mut markers, mut errors) = (Vec::new(), Vec::new());
    let wgsl = "// Doc.\n// twin: crate::m::T::f\n@compute @workgroup_size(1)\nfn f() {}\n// twin: m::g\nfn g() {}\n\
                // The h (twin of m::h).\nfn h() {}\n// twin: crate::m::k\n\nfn k() {}\n";
    scan_wgsl("x.wgsl", wgsl, &mut markers, &mut errors);
    let found: Vec<(&str, &str, &str)> =
        markers.iter().map(|m| (m.name.as_str(), m.wgsl.as_str(), m.rust.as_str())).collect();
    assert_eq!(found, [("f", "x.wgsl", "crate::m::T::f")]);
    assert_eq!(errors.len(), 3, "{errors:?}");
    // The same on the Rust side: a marker without its full stop, prose, a marker on a struct.
    let (mut markers, mut errors) = (Vec::new(), Vec::new());
    let rust = "impl T {\n    /// Doc.\n    /// WGSL twin: `f` in x.wgsl.\n    #[inline]\n    pub fn f(&self) {}\n}\n\
                /// WGSL twin: `g` in x.wgsl\nfn g() {}\n/// Twin of WGSL `h`.\nfn h() {}\n\
                /// WGSL twin: `s` in x.wgsl.\nstruct S;\n";
    scan_rust("crate::m", "m.rs", rust, &mut markers, &mut errors);
    let found: Vec<(&str, &str, &str)> =
        markers.iter().map(|m| (m.name.as_str(), m.wgsl.as_str(), m.rust.as_str())).collect();
    assert_eq!(found, [("f", "x.wgsl", "crate::m::T::f")]);
    assert_eq!(errors.len(), 3, "{errors:?}");
}
