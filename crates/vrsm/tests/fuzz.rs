//! Bounded property-based fuzzing of the mesh, glTF and scene parsers: valid files are truncated, bytes are
//! flipped or overwritten, counts are inflated and numbers replaced by NaN, and every result must be a
//! clean `Ok` or `Err` — never a panic, a hang or a non-finite mesh. Fixed seeds keep it reproducible; the
//! whole test is bounded to a few thousand cases.

use std::path::Path;

use vrsm::rng::SplitMix64;
use vrsm::scene::gltf_io::{parse_gltf, to_glb, to_gltf};
use vrsm::scene::mesh_io::{parse_obj, parse_ply};
use vrsm::scene::{builtin, LightDesc, SceneDesc};

const PLY: &str = "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n\
element face 4\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n";
const OBJ: &str = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";

fn binary_ply() -> Vec<u8> {
    let mut b = b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar uint vertex_indices\nend_header\n".to_vec();
    for c in [0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0] {
        b.extend_from_slice(&c.to_le_bytes());
    }
    b.push(3);
    for i in [0u32, 1, 2] {
        b.extend_from_slice(&i.to_le_bytes());
    }
    b
}

/// A mutated copy of `data`.
fn mutate(rng: &mut SplitMix64, data: &[u8]) -> Vec<u8> {
    let mut d = data.to_vec();
    match rng.next_u64() % 6 {
        0 => d.truncate((rng.next_u64() as usize) % (d.len() + 1)),
        1 => {
            for _ in 0..1 + rng.next_u64() % 8 {
                if !d.is_empty() {
                    let i = (rng.next_u64() as usize) % d.len();
                    d[i] ^= 1 << (rng.next_u64() % 8);
                }
            }
        }
        2 => {
            let i = (rng.next_u64() as usize) % (d.len() + 1);
            let junk: Vec<u8> = (0..1 + rng.next_u64() % 16).map(|_| rng.next_u64() as u8).collect();
            d.splice(i..i, junk);
        }
        3 => {
            let s = String::from_utf8_lossy(&d).replace(" 4\n", " 4000000000\n").replace(" 3\n", " 99999\n");
            d = s.into_bytes();
        }
        4 => {
            let s = String::from_utf8_lossy(&d).replacen('1', "nan", 1 + (rng.next_u64() % 3) as usize);
            d = s.into_bytes();
        }
        _ => {
            let s = String::from_utf8_lossy(&d).replacen("0", "-1", 1);
            d = s.into_bytes();
        }
    }
    d
}

#[test]
fn mesh_parsers_never_panic() {
    let mut rng = SplitMix64::new(4242);
    let seeds: [(&str, Vec<u8>); 3] =
        [("t.ply", PLY.as_bytes().to_vec()), ("b.ply", binary_ply()), ("t.obj", OBJ.as_bytes().to_vec())];
    let mut errors = 0;
    for case in 0..3000 {
        let (name, base) = &seeds[case % 3];
        let data = mutate(&mut rng, base);
        let result = std::panic::catch_unwind(|| {
            if name.ends_with(".obj") {
                parse_obj(&data, name)
            } else {
                parse_ply(&data, name)
            }
        });
        match result {
            Err(_) => panic!("case {case} ({name}) panicked on {:?}", String::from_utf8_lossy(&data)),
            Ok(Ok(mesh)) => {
                assert!(mesh.positions.iter().all(|p| p.is_finite()), "case {case}: non-finite vertex accepted");
                assert!(!mesh.triangles().is_empty());
            }
            Ok(Err(e)) => {
                errors += 1;
                assert!(format!("{e:#}").contains(name), "case {case}: error does not name the file: {e:#}");
            }
        }
    }
    assert!(errors > 300, "the mutations should break many files ({errors} errors)");
}

#[test]
fn scene_parser_never_panics() {
    let mut rng = SplitMix64::new(99);
    // The paper scene (a spot light) and the sun scene (a directional light), alternately.
    let good = [builtin::desc("paper").unwrap().to_toml(), builtin::desc("sun").unwrap().to_toml()];
    let mut rejected = 0;
    for case in 0..1500 {
        let data = mutate(&mut rng, good[case % 2].as_bytes());
        let text = String::from_utf8_lossy(&data).into_owned();
        let result =
            std::panic::catch_unwind(|| SceneDesc::from_toml(&text, "fuzz.toml").and_then(|d| d.build(Path::new("."))));
        match result {
            Err(_) => panic!("case {case} panicked on:\n{text}"),
            Ok(Ok(scene)) => {
                let c = &scene.camera;
                assert!(
                    c.position.is_finite() && c.fov_y_deg > 0.0 && c.fov_y_deg < 180.0 && c.width > 0,
                    "case {case}: accepted an invalid camera"
                );
                for l in &scene.lights {
                    let frame = vrsm::geometry::LightFrame::new(l);
                    let finite = frame.light_clip_from_world.is_finite() && frame.world_from_light_clip.is_finite();
                    assert!(finite && l.emission().is_finite(), "case {case}: accepted an invalid light {l:?}");
                }
            }
            Ok(Err(_)) => rejected += 1,
        }
    }
    assert!(rejected > 200, "the mutations should break many scenes ({rejected} rejected)");
}

/// `data` with one run of digits replaced by an extreme number: counts, offsets, lengths and indices.
fn mutate_number(rng: &mut SplitMix64, data: &[u8]) -> Vec<u8> {
    let digits: Vec<usize> = (0..data.len()).filter(|&i| data[i].is_ascii_digit()).collect();
    let mut start = digits[(rng.next_u64() as usize) % digits.len()];
    let mut end = start;
    while start > 0 && data[start - 1].is_ascii_digit() {
        start -= 1;
    }
    while end < data.len() && data[end].is_ascii_digit() {
        end += 1;
    }
    let replacement = ["4294967295", "18446744073709551615", "-1", "0", "1e39", "99999999", "7", "65536"];
    let mut d = data[..start].to_vec();
    d.extend_from_slice(replacement[(rng.next_u64() as usize) % replacement.len()].as_bytes());
    d.extend_from_slice(&data[end..]);
    d
}

#[test]
fn gltf_parser_never_panics() {
    let mut rng = SplitMix64::new(std::env::var("VRSM_FUZZ_SEED").ok().and_then(|s| s.parse().ok()).unwrap_or(2024));
    let mut scene = builtin::paper();
    scene.meshes.truncate(2);
    let seeds: [(&str, Vec<u8>); 2] = [("f.gltf", to_gltf(&scene).into_bytes()), ("f.glb", to_glb(&scene))];
    let dir = tempfile::tempdir().unwrap();
    let mut errors = 0;
    let cases: usize = std::env::var("VRSM_FUZZ_CASES").ok().and_then(|s| s.parse().ok()).unwrap_or(2000);
    for case in 0..cases {
        let (name, base) = &seeds[case % 2];
        let data = if case % 4 < 2 { mutate(&mut rng, base) } else { mutate_number(&mut rng, base) };
        match std::panic::catch_unwind(|| parse_gltf(&data, None, name)) {
            Err(_) => panic!("case {case} ({name}) panicked on {:?}", String::from_utf8_lossy(&data)),
            Ok(Ok(g)) => {
                let vertices = g.meshes.iter().flat_map(|m| m.triangles.iter().flatten());
                assert!(vertices.clone().all(|v| v.is_finite()), "case {case}: non-finite vertex accepted");
                assert!(vertices.count() > 0);
                // What the scene builder makes of it is checked too: a clean Ok or Err.
                let mut notes = Vec::new();
                for light in g.lights_desc(&mut notes).lights() {
                    let points: Vec<f64> = match light {
                        LightDesc::Spot(l) => l.position.iter().chain(&l.target).copied().collect(),
                        LightDesc::Directional(l) => l.direction.iter().chain(&l.target).copied().collect(),
                    };
                    assert!(points.iter().all(|v| v.is_finite()), "case {case}");
                }
                // The whole import, with vrsm's checks of the camera and light it derives.
                let path = dir.path().join(name);
                std::fs::write(&path, &data).unwrap();
                match std::panic::catch_unwind(|| SceneDesc::load(&path)) {
                    Err(_) => panic!("case {case} ({name}): the import panicked"),
                    Ok(Ok((_, scene))) => assert!(scene.camera.position.is_finite() && scene.lights[0].reach() > 0.0),
                    Ok(Err(_)) => {}
                }
            }
            Ok(Err(e)) => {
                errors += 1;
                assert!(format!("{e:#}").contains(name), "case {case}: error does not name the file: {e:#}");
            }
        }
    }
    eprintln!("{errors} of {cases} mutated glTF files rejected");
    assert!(errors > cases / 5, "the mutations should break many files ({errors} errors)");
}
