//! The loaders against hostile and unusual files: the bombs of issue 22 fail at once within the load
//! budget, and every scene vrsm ships exports to glTF that the Khronos validator passes without an error or
//! a warning and that imports back as it was.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use glam::Vec3;
use vrsm::scene::gltf_io::{self, to_glb, to_gltf, EXPORTED_CONE_FALLOFF};
use vrsm::scene::{builtin, mesh_io, Light, Scene, SceneDesc};

const FAST: Duration = Duration::from_secs(1);

/// Held by each test: the timed ones must not share the machine's cores with the validator's run.
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn one_at_a_time() -> std::sync::MutexGuard<'static, ()> {
    ONE_AT_A_TIME.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

fn root() -> PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    root.canonicalize().unwrap_or(root)
}

/// A one-triangle glTF file with these nodes (the scene's root is node 0) and `extra` top-level members.
fn triangle_gltf(nodes: &str, extra: &str) -> String {
    use base64::Engine as _;
    let bin: Vec<u8> = [0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0].iter().flat_map(|f| f.to_le_bytes()).collect();
    format!(
        r#"{{"asset": {{"version": "2.0"}}, {extra} "scene": 0, "scenes": [{{"nodes": [0]}}], "nodes": [{nodes}],
        "meshes": [{{"primitives": [{{"attributes": {{"POSITION": 0}}}}]}}],
        "accessors": [{{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                       "min": [0, 0, 0], "max": [1, 1, 0]}}],
        "bufferViews": [{{"buffer": 0, "byteLength": 36}}],
        "buffers": [{{"byteLength": 36, "uri": "data:application/octet-stream;base64,{}"}}]}}"#,
        base64::engine::general_purpose::STANDARD.encode(bin)
    )
}

/// 40 nodes, each listing the next one twice: 2⁴⁰ instances of the mesh at the bottom if it were expanded.
fn doubled_children_gltf() -> String {
    let mut nodes: Vec<String> = (0..39).map(|i| format!(r#"{{"children": [{0}, {0}]}}"#, i + 1)).collect();
    nodes.push(r#"{"mesh": 0}"#.into());
    triangle_gltf(&nodes.join(", "), "")
}

#[test]
fn a_gltf_whose_nodes_list_their_child_twice_fails_at_once() {
    let _turn = one_at_a_time();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("doubled.gltf");
    std::fs::write(&path, doubled_children_gltf()).unwrap();
    let start = Instant::now();
    let e = format!("{:#}", gltf_io::load_gltf(&path).unwrap_err());
    assert!(start.elapsed() < FAST, "{:?}", start.elapsed());
    assert!(e.contains("doubled.gltf") && e.contains("node 0 lists node 1 twice among its children"), "{e}");
}

/// Writes a gzipped OBJ of one triangle repeated `members × lines` times: one gzip member of `lines` faces,
/// repeated (gzip allows several members in one file; gunzip reads them all), so that the test builds a
/// 134-million-triangle file of about a megabyte in a few milliseconds.
fn write_obj_bomb(path: &Path, members: usize, lines: usize) {
    let mut file = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    let mut head = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::best());
    head.write_all(b"v 0 0 0\nv 1 0 0\nv 0 1 0\n").unwrap();
    file.write_all(&head.finish().unwrap()).unwrap();
    let mut faces = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::best());
    faces.write_all(&b"f 1 2 3\n".repeat(lines)).unwrap();
    let member = faces.finish().unwrap();
    for _ in 0..members {
        file.write_all(&member).unwrap();
    }
    file.flush().unwrap();
}

#[test]
fn a_gzipped_obj_of_134_million_triangles_fails_at_once() {
    let _turn = one_at_a_time();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bomb.obj.gz");
    write_obj_bomb(&path, 128, 1 << 20);
    let size = std::fs::metadata(&path).unwrap().len();
    assert!(size < 2 << 20, "{size} bytes");
    let start = Instant::now();
    let e = format!("{:#}", mesh_io::load_mesh(&path).unwrap_err());
    eprintln!("{size}-byte OBJ bomb refused in {:?}", start.elapsed());
    // It must parse the budget's 20M triangles before it can refuse (about 1 s here, more on a loaded
    // machine); reading all 134M would take about seven times as long.
    assert!(start.elapsed() < 3 * FAST, "{:?}", start.elapsed());
    assert!(e.contains("bomb.obj.gz") && e.contains("asks for 20000001 triangles"), "{e}");
    assert!(e.contains("at most 20000000 triangles") && e.contains("--max-triangles"), "{e}");
    // Every member is read: a smaller one within the budget loads whole.
    write_obj_bomb(&path, 3, 1000);
    assert_eq!(mesh_io::load_mesh(&path).unwrap().faces.len(), 3000);
}

#[test]
fn buffers_nothing_uses_are_not_read_and_used_ones_count_against_the_budget() {
    let _turn = one_at_a_time();
    let dir = tempfile::tempdir().unwrap();
    // Eight sparse 1 GiB files: reading any of them would take a second and a gigabyte.
    let mut buffers = vec![r#"{"byteLength": 36, "uri": "tri.bin"}"#.to_string()];
    for i in 0..8 {
        let file = std::fs::File::create(dir.path().join(format!("big{i}.bin"))).unwrap();
        file.set_len(1 << 30).unwrap();
        buffers.push(format!(r#"{{"byteLength": {}, "uri": "big{i}.bin"}}"#, 1u64 << 30));
    }
    let bin: Vec<u8> = [0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0].iter().flat_map(|f| f.to_le_bytes()).collect();
    std::fs::write(dir.path().join("tri.bin"), bin).unwrap();
    // The mesh's two primitives take their positions from buffers `a` and `b`.
    let file = |a: usize, b: usize| {
        format!(
            r#"{{"asset": {{"version": "2.0"}}, "nodes": [{{"mesh": 0}}],
            "meshes": [{{"primitives": [{{"attributes": {{"POSITION": 0}}}}, {{"attributes": {{"POSITION": 1}}}}]}}],
            "accessors": [{{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                           "min": [0, 0, 0], "max": [1, 1, 0]}},
                          {{"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC3",
                           "min": [0, 0, 0], "max": [1, 1, 0]}}],
            "bufferViews": [{{"buffer": {a}, "byteLength": 36}}, {{"buffer": {b}, "byteLength": 36}}],
            "buffers": [{}]}}"#,
            buffers.join(", ")
        )
    };
    let path = dir.path().join("unused.gltf");
    std::fs::write(&path, file(0, 0)).unwrap();
    let start = Instant::now();
    let scene = gltf_io::load_gltf(&path).unwrap();
    assert!(start.elapsed() < FAST, "{:?}", start.elapsed());
    assert_eq!(scene.meshes.len(), 2);
    // Used, two of them are more than the default budget of 1 GiB: refused before either is read.
    std::fs::write(&path, file(1, 2)).unwrap();
    let start = Instant::now();
    let e = format!("{:#}", gltf_io::load_gltf(&path).unwrap_err());
    assert!(start.elapsed() < FAST, "{:?}", start.elapsed());
    assert!(e.contains("unused.gltf") && e.contains("buffers[2] asks for 1073741824 bytes"), "{e}");
}

/// What vrsm derives from an imported file and then checks (here a camera whose sheared node turns its up
/// vector along its axis) is reported with the file's path.
#[test]
fn errors_in_what_an_import_becomes_name_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let file = triangle_gltf(
        r#"{"children": [1, 2]}, {"mesh": 0},
        {"camera": 0, "matrix": [1, 0, 0, 0, 0, 0, -1, 0, 0, 0, -1, 0, 0, 0, 5, 1]}"#,
        r#""cameras": [{"type": "perspective", "perspective": {"yfov": 0.8, "znear": 0.1}}],"#,
    );
    let path = dir.path().join("sheared.gltf");
    std::fs::write(&path, file).unwrap();
    std::fs::write(dir.path().join("s.toml"), "import = \"sheared.gltf\"\n").unwrap();
    for scene in ["sheared.gltf", "s.toml"] {
        let e = format!("{:#}", SceneDesc::load(&dir.path().join(scene)).unwrap_err());
        assert!(e.contains("the camera of the imported glTF file") && e.contains(&path.display().to_string()), "{e}");
        assert!(e.contains("camera.up"), "{e}");
    }
}

/// The built-in scenes (the dragon once its model is fetched) and every scene file in `scenes/`.
fn shipped_scenes() -> Vec<(String, Scene)> {
    let mut out = Vec::new();
    for name in builtin::NAMES {
        let desc = builtin::desc(name).unwrap();
        match desc.build(&root()) {
            Ok(scene) => out.push((name.to_string(), scene)),
            Err(e) if name == "dragon" => eprintln!("dragon skipped: {e:#}"),
            Err(e) => panic!("{name}: {e:#}"),
        }
    }
    let mut files: Vec<PathBuf> =
        std::fs::read_dir(root().join("scenes")).unwrap().map(|e| e.unwrap().path()).collect();
    files.sort();
    for path in files {
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        if name.ends_with(".toml") || SceneDesc::is_gltf_path(&path) {
            out.push((name.replace('.', "-"), SceneDesc::load(&path).unwrap_or_else(|e| panic!("{name}: {e:#}")).1));
        }
    }
    out
}

/// The re-imported scene has the original's meshes, camera and lights, as far as glTF holds them: a cone
/// keeps its angles (a hard edge gains a falloff of [`EXPORTED_CONE_FALLOFF`]), a light without a cone
/// becomes the cone inscribed in its frustum, a directional light keeps its direction and irradiance (an
/// import fits its box to the scene), and the camera keeps its aspect ratio (an import is 1080 pixels high).
fn assert_same_scene(what: &str, a: &Scene, b: &Scene) {
    let close = |p: Vec3, q: Vec3, tolerance: f32| (p - q).length() <= tolerance * (1.0 + p.length());
    assert_eq!(a.meshes.len(), b.meshes.len(), "{what}");
    for (m, n) in a.meshes.iter().zip(&b.meshes) {
        assert_eq!((&m.name, m.albedo, m.closed, m.triangles.len()), (&n.name, n.albedo, n.closed, n.triangles.len()));
        for (s, t) in m.triangles.iter().zip(&n.triangles) {
            assert!(s.iter().zip(t).all(|(p, q)| close(*p, *q, 1e-5)), "{what}: {}: {s:?} against {t:?}", m.name);
        }
    }
    let (c, d) = (&a.camera, &b.camera);
    assert!(close(c.position, d.position, 1e-5), "{what}: camera");
    assert!(close((c.target - c.position).normalize(), (d.target - d.position).normalize(), 1e-5), "{what}");
    assert!((c.fov_y_deg - d.fov_y_deg).abs() < 1e-4 && (c.far - d.far).abs() <= 1e-5 * c.far, "{what}: camera");
    let aspect = |c: &vrsm::scene::Camera| c.width as f32 / c.height as f32;
    assert!((aspect(c) - aspect(d)).abs() < 2e-3, "{what}: {}x{} against {}x{}", c.width, c.height, d.width, d.height);
    assert_eq!(a.lights.len(), b.lights.len(), "{what}");
    for (k, (l, m)) in a.lights.iter().zip(&b.lights).enumerate() {
        let what = format!("{what}: light {k}");
        let axis = |l: &vrsm::scene::Light| (l.pose().target - l.pose().position).normalize();
        assert!(close(axis(l), axis(m), 1e-5), "{what}: {} against {}", axis(l), axis(m));
        assert!(close(l.emission(), m.emission(), 1e-5), "{what}: {} against {}", l.emission(), m.emission());
        assert_eq!(l.kind(), m.kind(), "{what}");
        let (Light::Spot(l), Light::Spot(m)) = (l, m) else { continue };
        assert!(close(l.pose.position, m.pose.position, 1e-5) && (l.far - m.far).abs() <= 1e-5 * l.far, "{what}");
        let cone = m.cone.expect("an exported spot has a cone");
        let (inner, outer) = match l.cone {
            Some(c) => (c.inner_deg, c.outer_deg),
            None => {
                let half = (0.5 * l.fov_y_deg).to_radians().tan();
                let inscribed = half.min(half * l.aspect).atan().to_degrees();
                (inscribed, inscribed)
            }
        };
        assert!((outer - cone.outer_deg).abs() < 1e-4, "{what}: outer {outer} against {}", cone.outer_deg);
        let falloff = EXPORTED_CONE_FALLOFF.to_degrees() + 1e-4;
        assert!(cone.inner_deg <= outer && (inner - cone.inner_deg).abs() < falloff, "{what}: inner {inner}");
    }
}

const VALIDATOR: &str = "gltf-validator@2.0.0-dev.3.10";

/// Where `.ci/run` installs the validator; the test installs it there itself when it is missing.
fn validator_dir() -> PathBuf {
    root().join(".vrsm-cache/gltf-validator")
}

fn ensure_validator() {
    let dir = validator_dir();
    let install = format!("npm install --prefix {} {VALIDATOR}", dir.display());
    if dir.join("node_modules/gltf-validator/package.json").is_file() {
        return;
    }
    eprintln!("installing the Khronos glTF validator: {install}");
    let status =
        Command::new("npm").args(["install", "--no-audit", "--no-fund", "--prefix"]).arg(&dir).arg(VALIDATOR).status();
    match status {
        Ok(s) if s.success() && dir.join("node_modules/gltf-validator/package.json").is_file() => {}
        other => panic!(
            "this test needs the Khronos glTF validator (Node.js and npm) and could not install it ({other:?}); \
             install Node.js 18 or later and run:\n  {install}"
        ),
    }
}

#[test]
fn exports_pass_the_khronos_validator_and_import_as_they_were() {
    let _turn = one_at_a_time();
    ensure_validator();
    let dir = tempfile::tempdir().unwrap();
    let mut files = Vec::new();
    for (name, scene) in shipped_scenes() {
        for (ext, data) in [("gltf", to_gltf(&scene).into_bytes()), ("glb", to_glb(&scene))] {
            let path = dir.path().join(format!("{name}.{ext}"));
            std::fs::write(&path, data).unwrap();
            let (_, back) = SceneDesc::load(&path).unwrap_or_else(|e| panic!("{}: {e:#}", path.display()));
            assert_same_scene(&format!("{name}.{ext}"), &scene, &back);
            files.push(path);
        }
    }
    assert!(files.len() >= 20, "{} files", files.len());
    let out = Command::new("node")
        .arg(root().join("scripts/validate-gltf.mjs"))
        .args(&files)
        .env("GLTF_VALIDATOR_DIR", validator_dir())
        .output()
        .unwrap_or_else(|e| panic!("cannot run node (Node.js 18 or later is needed for this test): {e}"));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.code().is_some_and(|c| c < 2), "{text}{}", String::from_utf8_lossy(&out.stderr));
    let reports: serde_json::Value = serde_json::from_str(&text).unwrap_or_else(|e| panic!("{e}: {text}"));
    let reports = reports.as_array().expect("one report a file");
    assert_eq!(reports.len(), files.len());
    for report in reports {
        assert_eq!((&report["errors"], &report["warnings"]), (&0.into(), &0.into()), "{report:#}");
    }
    eprintln!("{} exported files pass the Khronos glTF validator with no error and no warning", files.len());
}

/// A file given as bytes (a page's dropped file) becomes the scene its path does: a glTF file as `--scene`
/// imports it, an OBJ (gzipped or not) as `--mesh` places it; a bomb is refused within the same budget, and
/// a file vrsm cannot read, or a glTF whose buffer is another file, is named in the error.
#[test]
fn a_file_given_as_bytes_becomes_the_scene_its_path_does() {
    let _turn = one_at_a_time();
    let gltf = root().join("scenes/spot.gltf");
    let (_, from_path) = SceneDesc::load(&gltf).unwrap();
    let from_bytes = SceneDesc::scene_from_bytes("spot.gltf", &std::fs::read(&gltf).unwrap()).unwrap();
    assert_same_scene("spot.gltf", &from_path, &from_bytes);
    assert_eq!(from_path.medium, from_bytes.medium);

    let dir = tempfile::tempdir().unwrap();
    let obj = b"v -1 0 -1\nv 1 0 -1\nv 0 2 0\nv 0 0 1\nf 1 2 3\nf 1 3 4\nf 2 4 3\nf 1 4 2\n";
    let path = dir.path().join("tetra.obj");
    std::fs::write(&path, obj).unwrap();
    let from_path = builtin::with_mesh(&path).unwrap().build(Path::new(".")).unwrap();
    let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
    gz.write_all(obj).unwrap();
    for (name, data) in [("tetra.obj", obj.to_vec()), ("tetra.obj.gz", gz.finish().unwrap())] {
        let from_bytes = SceneDesc::scene_from_bytes(name, &data).unwrap();
        let triangles = |s: &Scene| s.meshes.iter().map(|m| m.triangles.clone()).collect::<Vec<_>>();
        assert_eq!(triangles(&from_path), triangles(&from_bytes), "{name}");
        assert_eq!(from_bytes.meshes[1].name, name);
        assert!(from_bytes.meshes[1].closed, "{name}: a closed mesh is a solid");
    }

    let bomb = dir.path().join("bomb.obj.gz");
    write_obj_bomb(&bomb, 128, 1 << 20);
    let e = format!("{:#}", SceneDesc::scene_from_bytes("bomb.obj.gz", &std::fs::read(&bomb).unwrap()).unwrap_err());
    assert!(e.contains("bomb.obj.gz") && e.contains("at most 20000000 triangles"), "{e}");
    for (name, data, says) in [
        ("broken.obj", &b"v 0 0 0\nv 1 0 0\nf 1 2 7\n"[..], "broken.obj"),
        ("notes.txt", b"hello", "unknown mesh format"),
        ("empty.glb", b"", "empty.glb"),
    ] {
        let e = format!("{:#}", SceneDesc::scene_from_bytes(name, data).unwrap_err());
        assert!(e.contains(says), "{name}: {e}");
    }
    // A buffer in a file of its own cannot be read from bytes.
    let outside = std::fs::read_to_string(&gltf).unwrap();
    let start = outside.find("data:application/octet-stream;base64,").unwrap();
    let end = start + outside[start..].find('"').unwrap();
    let outside = format!("{}beside.bin{}", &outside[..start], &outside[end..]);
    let e = format!("{:#}", SceneDesc::scene_from_bytes("outside.gltf", outside.as_bytes()).unwrap_err());
    assert!(e.contains("outside.gltf") && e.contains("beside.bin"), "{e}");
}
