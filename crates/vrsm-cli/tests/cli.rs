//! The command line: defaults, round trips, and every kind of bad input (message, non-zero exit, no
//! output file, no panic).

use std::path::Path;
use std::process::{Command, Output};

fn vrsm(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_vrsm")).args(args).current_dir(dir).output().expect("run vrsm")
}

fn text(out: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr))
}

/// Asserts failure with a message containing `needle`, no panic, and an empty output directory apart from
/// the files listed in `keep`.
fn assert_rejected(dir: &Path, args: &[&str], needle: &str, keep: &[&str]) {
    let out = vrsm(dir, args);
    let msg = text(&out);
    assert!(!out.status.success(), "{args:?} should fail:\n{msg}");
    assert!(msg.contains(needle), "{args:?}: message should mention '{needle}':\n{msg}");
    assert!(!msg.contains("panicked"), "{args:?} panicked:\n{msg}");
    let left: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| !keep.contains(&n.as_str()))
        .collect();
    assert!(left.is_empty(), "{args:?} left files behind: {left:?}");
}

fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

#[test]
fn default_render_writes_vrsm_png_with_summary() {
    let dir = tmp();
    let out = vrsm(dir.path(), &["render"]);
    let msg = text(&out);
    assert!(out.status.success(), "{msg}");
    assert!(msg.contains("radial 1920x1080") && msg.contains("segments per spoke"), "{msg}");
    // The spoke count comes from the image: thousands at 1080p, not the fixed 1024.
    let spokes: u32 = msg
        .split(" spokes")
        .next()
        .and_then(|s| s.rsplit(' ').next())
        .and_then(|n| n.parse().ok())
        .expect("spoke count in the summary");
    assert!(spokes > 4096 && spokes.is_multiple_of(64), "{msg}");
    let png = image::open(dir.path().join("vrsm.png")).expect("vrsm.png").to_rgb8();
    assert_eq!(png.dimensions(), (1920, 1080));
    let distinct: std::collections::HashSet<_> = png.pixels().map(|p| p.0).collect();
    assert!(distinct.len() > 100, "the image should not be flat");
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1, "only vrsm.png is written");
}

#[test]
fn dumped_scene_renders_identically() {
    let dir = tmp();
    let dump = vrsm(dir.path(), &["scenes", "--dump", "paper"]);
    assert!(dump.status.success());
    std::fs::write(dir.path().join("paper.toml"), &dump.stdout).unwrap();
    let a = vrsm(dir.path(), &["render", "--size", "96x54", "--out", "a.pfm"]);
    let b = vrsm(dir.path(), &["render", "--scene", "paper.toml", "--size", "96x54", "--out", "b.pfm"]);
    assert!(a.status.success() && b.status.success(), "{}{}", text(&a), text(&b));
    assert_eq!(std::fs::read(dir.path().join("a.pfm")).unwrap(), std::fs::read(dir.path().join("b.pfm")).unwrap());
    let list = text(&vrsm(dir.path(), &["scenes"]));
    assert!(list.contains("paper") && list.contains("dragon"));
}

#[test]
fn compare_prints_json_metrics() {
    let dir = tmp();
    for (name, method) in [("r.exr", "radial"), ("t.exr", "traditional")] {
        let out =
            vrsm(dir.path(), &["render", "--size", "64x36", "--aov", "inscatter", "--method", method, "--out", name]);
        assert!(out.status.success(), "{}", text(&out));
    }
    let out = vrsm(dir.path(), &["compare", "r.exr", "t.exr", "--json"]);
    assert!(out.status.success(), "{}", text(&out));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
    for key in ["psnr_db", "psnr_peak_db", "mae", "max_abs", "flip_mean", "rel_mean", "rel_p99"] {
        assert!(v[key].is_number(), "{key} missing in {v}");
    }
    assert!(v["rel_mean"].as_f64().unwrap() > 0.0 && v["rel_p99"].as_f64().unwrap() >= 0.0);
    assert!(v["psnr_db"].as_f64().unwrap() > 20.0);
    let out = vrsm(dir.path(), &["render", "--size", "32x18", "--out", "small.exr"]);
    assert!(out.status.success());
    let out = vrsm(dir.path(), &["compare", "r.exr", "small.exr"]);
    assert!(!out.status.success() && text(&out).contains("differ in size"));
    let out = vrsm(dir.path(), &["compare", "r.exr", "missing.exr"]);
    assert!(!out.status.success() && text(&out).contains("missing.exr"));
}

#[test]
fn bad_command_line_values_are_rejected() {
    let dir = tmp();
    let d = dir.path();
    let r = |extra: &[&str]| {
        let mut v = vec!["render", "--out", "x.png"];
        if !extra.contains(&"--size") {
            v.extend(["--size", "32x18"]);
        }
        v.extend_from_slice(extra);
        v.into_iter().map(String::from).collect::<Vec<_>>()
    };
    let cases: Vec<(Vec<String>, &str)> = vec![
        (r(&["--size", "0x10"]), "at least 1"),
        (r(&["--size", "100000x100000"]), "too large"),
        (r(&["--size", "wide"]), "WIDTHxHEIGHT"),
        (r(&["--size", "12x-3"]), "not a whole number"),
        (r(&["--steps", "0"]), "--steps"),
        (r(&["--steps", "9999999"]), "--steps"),
        (r(&["--spokes", "0"]), "--spokes"),
        (r(&["--spokes", "many"]), "`auto`"),
        (r(&["--shadow-map", "100000"]), "--shadow-map"),
        (r(&["--max-segments", "0"]), "--max-segments"),
        (r(&["--segment-budget", "0"]), "--segment-budget"),
        (r(&["--segment-budget", "100000"]), "--segment-budget"),
        (r(&["--segment-storage", "elastic"]), "adaptive"),
        (r(&["--steps=-4"]), "--steps"),
        (r(&["--exposure", "NaN"]), "--exposure"),
        (r(&["--scene", "nosuch"]), "no built-in scene or file"),
        (r(&["--mesh", "missing.obj"]), "missing.obj"),
        (r(&["--spokes", "65535", "--steps", "65536"]), "radial texels"),
        (r(&["--epipolar-step", "0"]), "--epipolar-step"),
        (r(&["--epipolar-step", "64"]), "between 1 and 32"),
        (r(&["--epipolar-samples", "1"]), "at least 2 samples"),
        (r(&["--epipolar-depth-threshold", "NaN"]), "--epipolar-depth-threshold"),
        (r(&["--epipolar-bend-threshold", "-1"]), "--epipolar-bend-threshold"),
        (r(&["--method", "froxel", "--froxel-grid", "160x90"]), "COLUMNSxROWSxSLICES"),
        (r(&["--method", "froxel", "--froxel-grid", "160x0x64"]), "--froxel-grid 160x0x64"),
        (r(&["--method", "froxel", "--froxel-grid", "2048x2048x64"]), "cells exceeds the limit"),
        (r(&["--method", "epipolar", "--spokes", "65535", "--epipolar-samples", "8192"]), "samples exceeds"),
    ];
    for (args, needle) in cases {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        assert_rejected(d, &args, needle, &[]);
    }
}

#[test]
fn unwritable_outputs_are_rejected_before_rendering() {
    let dir = tmp();
    let d = dir.path();
    assert_rejected(d, &["render", "--size", "8x8", "--out", "no/such/dir/x.png"], "cannot write output", &[]);
    assert_rejected(d, &["render", "--size", "8x8", "--out", "x.bmp"], "unsupported image format", &[]);
    std::fs::create_dir(d.join("adir.png")).unwrap();
    assert_rejected(d, &["render", "--size", "8x8", "--out", "adir.png"], "directory", &["adir.png"]);
}

#[test]
fn bad_scene_and_mesh_files_are_rejected() {
    let dir = tmp();
    let d = dir.path();
    let good = String::from_utf8(vrsm(d, &["scenes", "--dump", "paper"]).stdout).unwrap();
    let files: Vec<(&str, String, &str)> = vec![
        ("syntax.toml", "[camera\nposition = [1,2".to_string(), "syntax.toml"),
        ("unknown.toml", good.replacen("fov_y_deg", "fov", 1), "unknown field"),
        ("fov.toml", good.replacen("fov_y_deg = 50.0", "fov_y_deg = 0.0", 1), "camera.fov_y_deg"),
        ("nearfar.toml", good.replacen("near = 0.5", "near = 40.0", 1), "light.far"),
        ("nan.toml", good.replacen("sigma_s = 0.06", "sigma_s = nan", 1), "medium.sigma_s"),
        ("size.toml", good.replacen("width = 1920", "width = 0", 1), "at least 1"),
        ("up.toml", good.replacen("up = [0.0, 1.0, 0.0]", "up = [0.0, 0.0, 0.0]", 1), "camera.up"),
        ("mesh.toml", format!("{good}\n[[mesh]]\nshape = \"file\"\npath = \"broken.ply\"\n"), "broken.ply"),
        ("missing.toml", format!("{good}\n[[mesh]]\nshape = \"file\"\npath = \"nothere.obj\"\n"), "nothere.obj"),
    ];
    std::fs::write(d.join("broken.ply"), b"ply\nformat ascii 1.0\nelement vertex 3\nend_header\n1 2\n").unwrap();
    std::fs::write(d.join("garbage.obj"), b"v 1 2\nf 1 2 3\n").unwrap();
    let mut keep: Vec<&str> = files.iter().map(|f| f.0).collect();
    keep.extend(["broken.ply", "garbage.obj"]);
    for (name, body, _) in &files {
        std::fs::write(d.join(name), body).unwrap();
    }
    for (name, _, needle) in &files {
        assert_rejected(d, &["render", "--scene", name, "--size", "8x8", "--out", "x.exr"], needle, &keep);
    }
    assert_rejected(d, &["render", "--mesh", "broken.ply", "--size", "8x8"], "broken.ply", &keep);
    assert_rejected(d, &["render", "--mesh", "garbage.obj", "--size", "8x8"], "garbage.obj", &keep);
}

#[test]
fn user_mesh_renders_in_the_default_setup() {
    let dir = tmp();
    let obj = "v -1 0 -1\nv 1 0 -1\nv 0 0 1\nv 0 2 0\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 3 1 4\n";
    std::fs::write(dir.path().join("tet.obj"), obj).unwrap();
    let out = vrsm(dir.path(), &["render", "--mesh", "tet.obj", "--size", "64x36", "--out", "tet.png"]);
    assert!(out.status.success(), "{}", text(&out));
    assert!(dir.path().join("tet.png").is_file());
}

#[test]
fn the_load_budget_is_named_and_can_be_raised() {
    let dir = tmp();
    let d = dir.path();
    let obj = "v -1 0 -1\nv 1 0 -1\nv 0 0 1\nv 0 2 0\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 3 1 4\n";
    std::fs::write(d.join("tet.obj"), obj).unwrap();
    let args = ["render", "--mesh", "tet.obj", "--size", "16x9", "--out", "tet.png"];
    let keep = ["tet.obj"];
    assert_rejected(d, &[&args[..], &["--max-triangles", "3"]].concat(), "--max-triangles", &keep);
    assert_rejected(d, &[&args[..], &["--max-triangles", "3"]].concat(), "tet.obj", &keep);
    assert_rejected(d, &[&args[..], &["--load-budget-mib", "0"]].concat(), "--load-budget-mib", &keep);
    let out = vrsm(d, &[&args[..], &["--max-triangles", "4"]].concat());
    assert!(out.status.success(), "{}", text(&out));
    // The same for a glTF scene.
    let export = vrsm(d, &["scenes", "--export", "paper.glb"]);
    assert!(export.status.success(), "{}", text(&export));
    let keep = ["tet.obj", "tet.png", "paper.glb"];
    let render = ["render", "--scene", "paper.glb", "--size", "16x9", "--out", "p.png", "--max-triangles", "10"];
    assert_rejected(d, &render, "asks for", &keep);
}

#[test]
fn missing_dragon_model_names_the_fetch_script() {
    let dir = tmp();
    let out = Command::new(env!("CARGO_BIN_EXE_vrsm"))
        .args(["render", "--scene", "dragon", "--size", "8x8", "--out", "d.png"])
        .env("VRSM_ASSETS", dir.path().join("empty"))
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(text(&out).contains("scripts/fetch-dragon.sh"), "{}", text(&out));
    assert!(!dir.path().join("d.png").exists());
}

#[test]
fn gpu_renderer_names_its_adapter_and_times_passes() {
    let dir = tmp();
    let out = vrsm(dir.path(), &["render", "--renderer", "gpu", "--size", "64x36", "--timings", "--out", "g.png"]);
    let msg = text(&out);
    if !out.status.success() {
        assert!(std::env::var_os("CI").is_none(), "CI must provide a GPU adapter (lavapipe):\n{msg}");
        assert!(msg.contains("no GPU adapter") || msg.contains("cannot run"), "{msg}");
        assert!(!dir.path().join("g.png").exists());
        eprintln!("skipping: {msg}");
        return;
    }
    assert!(msg.contains("renderer: gpu,") && msg.contains("gpu: "), "{msg}");
    assert!(["Vulkan", "Metal", "Dx12", "Gl"].iter().any(|b| msg.contains(b)), "backend named: {msg}");
    assert!(msg.contains("pass timings") && msg.contains("light_depth") && msg.contains("spoke_inscatter"), "{msg}");
    assert!(dir.path().join("g.png").is_file());
    assert_rejected(
        dir.path(),
        &["render", "--renderer", "gpu", "--method", "reference", "--size", "8x8", "--out", "r.png"],
        "CPU renderer only",
        &["g.png"],
    );
}

#[test]
fn small_bench_writes_every_field() {
    let dir = tmp();
    let args = [
        "bench",
        "--size",
        "64x36",
        "--steps",
        "16,64",
        "--frames",
        "2",
        "--warmup",
        "1",
        "--warmup-seconds",
        "0.1",
        "--renderer",
        "auto",
        "--json",
        "b.json",
        "--csv",
        "b.csv",
        "--markdown",
        "b.md",
        "--plot",
        "b.png",
        "--cache-dir",
        "cache",
    ];
    let out = vrsm(dir.path(), &args);
    let msg = text(&out);
    assert!(out.status.success(), "{msg}");
    assert!(msg.contains("Step resolution") && msg.contains("Trad/Radial"), "{msg}");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("b.json")).unwrap()).unwrap();
    for key in [
        "adapter",
        "device_type",
        "driver",
        "driver_info",
        "backend",
        "renderer",
        "timing",
        "scene",
        "width",
        "height",
        "shadow_map",
        "spokes",
        "max_segments",
        "warmup_frames",
        "warmup_seconds",
        "rows",
    ] {
        assert!(!v[key].is_null(), "missing {key} in {v}");
    }
    // The adapter is printed before the first frame and recorded with its kind.
    let gpu = v["renderer"] == "gpu";
    if gpu {
        let adapter = v["adapter"].as_str().unwrap();
        assert!(msg.contains(&format!("bench adapter: {adapter}")), "{msg}");
        let kinds = ["DiscreteGpu", "IntegratedGpu", "VirtualGpu", "Cpu", "Other"];
        assert!(kinds.contains(&v["device_type"].as_str().unwrap()), "{v}");
    }
    assert_eq!(v["width"], 64);
    let rows = v["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 4);
    for row in rows {
        for key in [
            "method",
            "steps",
            "ms",
            "ms_min",
            "ms_max",
            "ms_passes",
            "ms_wall",
            "passes",
            "psnr_db",
            "psnr_peak_db",
            "flip_mean",
            "rel_mean",
            "rel_p99",
            "reads_per_pixel",
            "walks_per_pixel",
        ] {
            assert!(!row[key].is_null(), "missing {key} in {row}");
        }
        assert!(row["ms_min"].as_f64().unwrap() <= row["ms"].as_f64().unwrap());
        assert!(row["ms"].as_f64().unwrap() <= row["ms_max"].as_f64().unwrap());
        assert!(row["passes"].as_object().is_some_and(|p| !p.is_empty()));
        // The frame's own timestamp scope encloses every pass scope, so no frame is shorter than its
        // passes' sum, nor the median frame than the median sum.
        if gpu && v["timing"].as_str().unwrap().starts_with("GPU timestamps") {
            let (ms, passes) = (row["ms"].as_f64().unwrap(), row["ms_passes"].as_f64().unwrap());
            assert!(passes > 0.0 && passes <= ms + 1e-3, "passes {passes} ms within the frame's {ms} ms: {row}");
        }
        if row["method"] == "radial" {
            for key in ["segments_mean", "segments_max", "segment_mib", "capped_spokes", "marched_pixels"] {
                assert!(row[key].is_number(), "missing {key} in {row}");
            }
        }
        // The shape of the work: per compute pass, its dispatches and invocations (GPU rows).
        if gpu {
            let work = row["work"].as_object().unwrap();
            let dispatches: u64 = work.values().map(|w| w["dispatches"].as_u64().unwrap()).sum();
            assert_eq!(row["dispatches"].as_u64().unwrap(), dispatches, "{row}");
            let pixels = 64 * v["height"].as_u64().unwrap();
            // The timed frames fold the composite into the pass that writes every pixel's in-scatter.
            assert!(!work.contains_key("composite"), "{row}");
            let walk = if row["method"] == "traditional" { "traditional" } else { "spoke_inscatter" };
            assert!(work[walk]["invocations"].as_u64().unwrap() >= pixels, "{walk} covers every pixel: {row}");
            // Every pixel's displayed texel (4 B) and surface light (half floats, 8 B) are written.
            assert!(row["bytes_written"].as_u64().unwrap() >= pixels * 12, "{row}");
            assert!(work["camera"]["bytes_written"].as_u64().unwrap() > 0, "the passes that draw: {row}");
            if row["method"] == "radial" {
                assert!(work["segments"]["invocations"].as_u64().unwrap() > 0, "{row}");
                assert!(work["spoke_inscatter"]["invocations"].as_u64().unwrap() >= pixels, "{row}");
            }
        }
    }
    let csv = std::fs::read_to_string(dir.path().join("b.csv")).unwrap();
    assert_eq!(csv.lines().count(), 5);
    assert!(
        csv.lines()
            .next()
            .is_some_and(|header| header.ends_with(",walks_per_pixel,dispatches,invocations,bytes_written")),
        "{csv}"
    );
    assert!(image::open(dir.path().join("b.png")).is_ok());
    let md = std::fs::read_to_string(dir.path().join("b.md")).unwrap();
    assert!(md.contains(v["adapter"].as_str().unwrap()), "{md}");
    assert_eq!(md.lines().filter(|l| l.starts_with("| paper |")).count(), 4, "{md}");
    // The reference is cached: a second run renders no new one.
    let cached = std::fs::read_dir(dir.path().join("cache")).unwrap().count();
    let again = vrsm(
        dir.path(),
        &[
            "bench",
            "--size",
            "64x36",
            "--steps",
            "16",
            "--frames",
            "1",
            "--warmup",
            "0",
            "--warmup-seconds",
            "0",
            "--renderer",
            "auto",
            "--timing",
            "wall",
            "--cache-dir",
            "cache",
        ],
    );
    assert!(again.status.success() && !text(&again).contains("rendering the reference"), "{}", text(&again));
    assert_eq!(std::fs::read_dir(dir.path().join("cache")).unwrap().count(), cached);
}

#[test]
fn a_named_adapter_that_does_not_exist_is_an_error_naming_it() {
    let dir = tmp();
    let d = dir.path();
    // By the environment: `auto` does not fall back to the CPU when a named adapter is missing.
    let out = Command::new(env!("CARGO_BIN_EXE_vrsm"))
        .args(["render", "--size", "8x8", "--out", "x.png"])
        .env("WGPU_ADAPTER_NAME", "no-such-adapter-42")
        .current_dir(d)
        .output()
        .unwrap();
    let msg = text(&out);
    assert!(!out.status.success(), "{msg}");
    assert!(msg.contains("\"no-such-adapter-42\"") && msg.contains("the adapters here:"), "{msg}");
    assert!(!msg.contains("panicked") && !d.join("x.png").exists(), "{msg}");
    // By the option, for render and bench.
    let render = ["render", "--renderer", "gpu", "--adapter", "no-such-adapter-42", "--size", "8x8", "--out", "x.png"];
    assert_rejected(d, &render, "no-such-adapter-42", &[]);
    let bench = ["bench", "--adapter", "no-such-adapter-42", "--size", "8x8", "--steps", "16", "--cache-dir", "c"];
    assert_rejected(d, &bench, "no-such-adapter-42", &[]);
}

/// The adapter `vrsm bench` would use here: `(name, device type)` from a tiny bench that allows any, or
/// `None` without an adapter.
fn bench_adapter(dir: &Path) -> Option<(String, String)> {
    let args = ["bench", "--allow-software", "--size", "8x8", "--steps", "8", "--methods", "traditional"];
    let more = ["--frames", "1", "--warmup-seconds", "0", "--cache-dir", "c", "--json", "a.json"];
    let out = vrsm(dir, &[&args[..], &more[..]].concat());
    if !out.status.success() {
        assert!(std::env::var_os("CI").is_none(), "CI must provide a GPU adapter (lavapipe):\n{}", text(&out));
        return None;
    }
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("a.json")).unwrap()).unwrap();
    Some((v["adapter"].as_str()?.to_string(), v["device_type"].as_str()?.to_string()))
}

#[test]
fn a_software_adapter_is_refused_for_the_gpu_table_unless_allowed() {
    let dir = tmp();
    let d = dir.path();
    let Some((adapter, device_type)) = bench_adapter(d) else {
        eprintln!("skipping: no GPU adapter");
        return;
    };
    if device_type != "Cpu" {
        eprintln!("skipping: {adapter} is a hardware adapter ({device_type})");
        return;
    }
    let bench = ["bench", "--require-hardware", "--size", "8x8", "--steps", "8", "--cache-dir", "c"];
    let out = vrsm(d, &bench);
    let msg = text(&out);
    assert!(!out.status.success() && !msg.contains("panicked"), "{msg}");
    assert!(msg.contains(&adapter) && msg.contains("software adapter") && msg.contains("--allow-software"), "{msg}");
    // The script refuses it before it renders anything, naming it.
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scripts/gpu-table1.sh");
    let out = Command::new("bash")
        .arg(&script)
        .args(["--no-build", "--quick", "--out"])
        .arg(d.join("table"))
        .env("VRSM_BIN", env!("CARGO_BIN_EXE_vrsm"))
        .env("VRSM_CACHE", d.join("c"))
        .output()
        .unwrap();
    let msg = text(&out);
    assert_eq!(out.status.code(), Some(3), "{msg}");
    assert!(msg.contains(&format!("the adapter {adapter}")) && msg.contains("--allow-software"), "{msg}");
    assert!(!d.join("table/paper.json").exists(), "{msg}");
}

#[test]
fn bench_rejects_bad_options() {
    let dir = tmp();
    assert_rejected(dir.path(), &["bench", "--frames", "0", "--size", "8x8", "--renderer", "cpu"], "--frames", &[]);
    assert_rejected(dir.path(), &["bench", "--json", "no/dir/b.json", "--renderer", "cpu"], "no such directory", &[]);
    assert_rejected(dir.path(), &["bench", "--steps", "0", "--renderer", "cpu"], "--steps", &[]);
    let warmup = ["bench", "--warmup-seconds", "-1", "--size", "8x8", "--renderer", "cpu", "--cache-dir", "c"];
    assert_rejected(dir.path(), &warmup, "--warmup-seconds", &["c"]);
    assert_rejected(
        dir.path(),
        &["bench", "--methods", "reference", "--size", "8x8", "--renderer", "cpu", "--cache-dir", "c"],
        "reference",
        &["c"],
    );
}

/// The points of `method` that no point of `among` beats: at most as slow and as wrong, better in one.
fn naive_pareto(points: &[serde_json::Value], i: usize, among: impl Fn(&serde_json::Value) -> bool) -> bool {
    let (t, e) = (points[i]["ms"].as_f64().unwrap(), points[i]["rel_mean"].as_f64().unwrap());
    !points.iter().filter(|q| among(q)).any(|q| {
        let (qt, qe) = (q["ms"].as_f64().unwrap(), q["rel_mean"].as_f64().unwrap());
        qt <= t && qe <= e && (qt < t || qe < e)
    })
}

#[test]
fn tiny_frontier_writes_every_field_and_marks_its_pareto_points() {
    let dir = tmp();
    let args = [
        "bench",
        "--frontier",
        "--size",
        "32x18",
        "--shadow-map",
        "128",
        "--methods",
        "traditional,radial,minmax,epipolar",
        "--frames",
        "1",
        "--warmup",
        "0",
        "--warmup-seconds",
        "0",
        "--renderer",
        "auto",
        "--timing",
        "wall",
        "--json",
        "f.json",
        "--csv",
        "f.csv",
        "--plot",
        "f.png",
        "--cache-dir",
        "cache",
    ];
    let out = vrsm(dir.path(), &args);
    let msg = text(&out);
    assert!(out.status.success(), "{msg}");
    assert!(msg.contains("vrsm bench --frontier") && msg.contains("fastest at each error level"), "{msg}");
    for level in ["10%", "3%", "1%", "0.3%", "0.1%"] {
        assert!(msg.contains(&format!("rel_mean <= {level:>6}:")), "{level}: {msg}");
    }
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("f.json")).unwrap()).unwrap();
    for key in ["adapter", "device_type", "renderer", "timing", "scene", "width", "height", "spokes", "epipolar_spokes"]
    {
        assert!(!v[key].is_null(), "missing {key} in {v}");
    }
    let (spokes, epipolar_spokes) = (v["spokes"].as_u64().unwrap(), v["epipolar_spokes"].as_u64().unwrap());
    let points = v["points"].as_array().unwrap();
    // The sweep: 7 march steps, 3 spoke counts × 5 steps for radial and minmax, 3 slice counts × 4 sample
    // counts for epipolar.
    let count = |m: &str| points.iter().filter(|p| p["method"] == m).count();
    assert_eq!([count("traditional"), count("minmax"), count("radial"), count("epipolar")], [7, 15, 15, 12]);
    // In the reports' order, method by method.
    let order: Vec<&str> = points.iter().map(|p| p["method"].as_str().unwrap()).collect();
    let mut sorted = order.clone();
    sorted.dedup();
    assert_eq!(sorted, ["traditional", "minmax", "radial", "epipolar"]);
    for p in points {
        for key in [
            "ms",
            "ms_mean",
            "ms_min",
            "ms_max",
            "ms_wall",
            "ms_wall_mean",
            "psnr_db",
            "flip_mean",
            "rel_mean",
            "rel_p99",
            "reads_per_pixel",
            "walks_per_pixel",
        ] {
            assert!(p[key].is_number(), "missing {key} in {p}");
        }
        assert!(p["pareto_method"].is_boolean() && p["pareto_overall"].is_boolean(), "{p}");
        assert!(p["ms_min"].as_f64().unwrap() <= p["ms"].as_f64().unwrap(), "{p}");
        assert!(p["ms"].as_f64().unwrap() <= p["ms_max"].as_f64().unwrap(), "{p}");
        let knobs = p["knobs"].as_object().unwrap();
        let names: Vec<&str> = knobs.keys().map(String::as_str).collect();
        match p["method"].as_str().unwrap() {
            "traditional" => assert_eq!(names, ["steps"]),
            "radial" | "minmax" => {
                assert_eq!(names, ["spokes", "steps"]);
                let s = knobs["spokes"].as_u64().unwrap();
                assert!([spokes, spokes / 2, spokes / 4].contains(&s), "{p}");
            }
            "epipolar" => {
                assert_eq!(names, ["epipolar_samples", "spokes", "steps"]);
                assert_eq!(knobs["steps"], 512);
                let s = knobs["spokes"].as_u64().unwrap();
                assert!([epipolar_spokes / 2, epipolar_spokes, epipolar_spokes * 2].contains(&s), "{p}");
            }
            m => panic!("unexpected method {m}"),
        }
    }
    // The flags, checked against the definition on the produced points.
    for (i, p) in points.iter().enumerate() {
        let own = naive_pareto(points, i, |q| q["method"] == p["method"]);
        assert_eq!(p["pareto_method"].as_bool().unwrap(), own, "pareto within the method: {p}");
        assert_eq!(p["pareto_overall"].as_bool().unwrap(), naive_pareto(points, i, |_| true), "overall: {p}");
        // Optimal over all methods implies optimal within its own.
        assert!(!p["pareto_overall"].as_bool().unwrap() || own, "{p}");
    }
    for m in ["traditional", "minmax", "radial", "epipolar"] {
        assert!(points.iter().any(|p| p["method"] == m && p["pareto_method"] == true), "{m} has a frontier");
    }
    // The fastest point at each level is the fastest of those at or below it.
    let fastest = v["fastest"].as_array().unwrap();
    assert_eq!(fastest.len(), 5);
    for f in fastest {
        let level = f["rel_mean_at_most"].as_f64().unwrap();
        let best = (points.iter().enumerate())
            .filter(|(_, p)| p["rel_mean"].as_f64().unwrap() <= level)
            .map(|(_, p)| p["ms"].as_f64().unwrap())
            .fold(f64::INFINITY, f64::min);
        match f["point"].as_u64() {
            Some(i) => assert_eq!(points[i as usize]["ms"].as_f64().unwrap(), best, "{f}"),
            None => assert!(best.is_infinite(), "{f}"),
        }
        assert_eq!(f["per_method"].as_object().unwrap().len(), 4, "{f}");
    }
    let csv = std::fs::read_to_string(dir.path().join("f.csv")).unwrap();
    assert_eq!(csv.lines().count(), points.len() + 1);
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    assert_eq!(header[..4], ["method", "steps", "spokes", "epipolar_samples"]);
    assert_eq!(header[header.len() - 2..], ["pareto_method", "pareto_overall"]);
    for (line, p) in csv.lines().skip(1).zip(points) {
        let cells: Vec<&str> = line.split(',').collect();
        assert_eq!(cells.len(), header.len(), "{line}");
        assert_eq!(cells[0], p["method"].as_str().unwrap());
        assert_eq!(cells[cells.len() - 2], p["pareto_method"].to_string(), "{line}");
        assert_eq!(cells[cells.len() - 1], p["pareto_overall"].to_string(), "{line}");
        // A method without a spoke knob leaves its cell empty.
        assert_eq!(cells[2].is_empty(), p["method"] == "traditional", "{line}");
    }
    let png = image::open(dir.path().join("f.png")).unwrap();
    assert_eq!((png.width(), png.height()), (1200, 540));
}

#[test]
fn frontier_rejects_what_it_sweeps_and_the_reference() {
    let dir = tmp();
    let d = dir.path();
    let base = ["bench", "--frontier", "--size", "8x8", "--renderer", "cpu", "--cache-dir", "c"];
    for (extra, needle) in [
        (&["--steps", "64"][..], "--steps"),
        (&["--epipolar-samples", "64"][..], "--epipolar-samples"),
        (&["--markdown", "f.md"][..], "--markdown"),
    ] {
        let args = [&base[..], extra].concat();
        assert_rejected(d, &args, needle, &[]);
        assert_rejected(d, &args, "--frontier", &[]);
    }
    assert_rejected(d, &[&base[..], &["--methods", "radial,reference"]].concat(), "reference", &["c"]);
    assert_rejected(d, &[&base[..], &["--frames", "0"]].concat(), "--frames", &["c"]);
}

#[test]
fn headless_debug_views_are_written() {
    let dir = tmp();
    for view in ["shadow-map", "back-shadow-map", "radial-map", "segments", "inscatter", "epipolar-samples"] {
        let name = format!("{view}.png");
        let out = vrsm(
            dir.path(),
            &[
                "render",
                "--view",
                view,
                "--shadow-map",
                "128",
                "--spokes",
                "64",
                "--steps",
                "64",
                "--size",
                "64x36",
                "--out",
                &name,
            ],
        );
        assert!(out.status.success(), "{view}: {}", text(&out));
        assert!(image::open(dir.path().join(&name)).is_ok(), "{view}");
    }
    assert_rejected(
        dir.path(),
        &["render", "--view", "segments", "--shadow-map", "4096", "--out", "big.png"],
        "not drawn",
        &[
            "shadow-map.png",
            "back-shadow-map.png",
            "radial-map.png",
            "segments.png",
            "inscatter.png",
            "epipolar-samples.png",
        ],
    );
}

#[test]
fn epipolar_render_reports_its_samples() {
    let dir = tmp();
    for renderer in ["cpu", "auto"] {
        let out = vrsm(
            dir.path(),
            &["render", "--method", "epipolar", "--renderer", renderer, "--size", "96x54", "--out", "e.png"],
        );
        let msg = text(&out);
        assert!(out.status.success(), "{renderer}: {msg}");
        assert!(msg.contains("epipolar 96x54") && msg.contains("epipolar samples walked"), "{renderer}: {msg}");
        assert!(image::open(dir.path().join("e.png")).is_ok());
    }
}

#[test]
fn viewer_runs_under_xvfb_and_screenshots_the_scene() {
    let dir = tmp();
    let has_xvfb = Command::new("sh").args(["-c", "command -v xvfb-run"]).output().is_ok_and(|o| o.status.success());
    if !has_xvfb {
        assert!(std::env::var_os("CI").is_none(), "CI must install xvfb (xvfb-run) for the viewer test");
        eprintln!("skipping: xvfb-run not installed");
        return;
    }
    let out = Command::new("xvfb-run")
        .args([
            "-a",
            "-s",
            "-screen 0 1400x900x24",
            env!("CARGO_BIN_EXE_vrsm"),
            "view",
            "--frames",
            "3",
            "--size",
            "320x180",
            "--screenshot",
            "shot.png",
        ])
        .current_dir(dir.path())
        .output()
        .unwrap();
    let msg = text(&out);
    assert!(out.status.success(), "{msg}");
    let png = image::open(dir.path().join("shot.png")).expect("screenshot").to_rgb8();
    let distinct: std::collections::HashSet<_> = png.pixels().map(|p| p.0).collect();
    assert!(
        distinct.len() > 50,
        "the screenshot should show the scene, not a flat colour ({} colours)",
        distinct.len()
    );
}

#[test]
fn viewer_without_a_display_says_so() {
    let dir = tmp();
    let out = Command::new(env!("CARGO_BIN_EXE_vrsm"))
        .args(["view", "--frames", "1", "--screenshot", "s.png"])
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(text(&out).contains("needs a display"), "{}", text(&out));
    assert!(!dir.path().join("s.png").exists());
}
