//! Built-in scenes, by name.
//!
//! * `paper` — the paper's test scene (Section 4): a cube and a rectangular cuboid with a hole under a spot
//!   light, seen from the side so that the shaft through the hole and the cube's shadow volume are visible.
//! * `dragon` — the Stanford dragon (the paper's Figure 9) standing in the shaft; its model is fetched by
//!   `scripts/fetch-dragon.sh` into `assets/stanford-dragon/`.
//! * `sun` — a colonnade under a low sun (a directional light): parallel shafts between the pillars,
//!   converging on screen towards the sun's vanishing point.

use std::path::Path;

use anyhow::{bail, Result};

use super::{
    CameraDesc, Coefficient, DirectionalLightDesc, DirectionalTag, LightDesc, LightsDesc, MediumDesc, MeshDesc, Scene,
    SceneDesc, Shape, SpotLightDesc,
};

pub const NAMES: [&str; 4] = ["paper", "dragon", "fence", "sun"];

/// One-line descriptions for `vrsm scenes`.
pub fn summary(name: &str) -> &'static str {
    match name {
        "paper" => "the paper's test scene: a cube and a cuboid with a hole in a light shaft (no files needed)",
        "dragon" => "the Stanford dragon in a light shaft (run scripts/fetch-dragon.sh first)",
        "fence" => "a picket fence across the shaft: spokes need far more than 32 segments (tests overflow)",
        "sun" => "a colonnade under a low sun: a directional light's parallel shafts (no files needed)",
        _ => "",
    }
}

/// Path of the dragon model used by the `dragon` scene.
pub const DRAGON_MODEL: &str = "@assets/stanford-dragon/dragon.ply.gz";

fn mesh(shape: Shape, name: &str) -> MeshDesc {
    MeshDesc {
        name: Some(name.to_string()),
        shape,
        size: None,
        hole: None,
        path: None,
        fit: None,
        position: [0.0; 3],
        rotation_deg: [0.0; 3],
        scale: [1.0; 3],
        albedo: [0.8, 0.8, 0.8],
        closed: None,
    }
}

/// The ground is a closed slab rather than an open plane: light rays then run inside it between its top
/// and bottom faces, which gives the radial method's segments slack (an open plane would need a segment
/// per texel wherever it is seen). It is large and deep enough that no light ray inside the light frustum
/// leaves it through a side.
fn ground() -> MeshDesc {
    MeshDesc {
        size: Some(vec![80.0, 10.0, 80.0]),
        position: [0.0, -5.0, 0.0],
        albedo: [0.6, 0.6, 0.6],
        ..mesh(Shape::Box, "ground")
    }
}

fn stage() -> (CameraDesc, LightDesc, MediumDesc) {
    (
        CameraDesc {
            position: [6.0, 2.2, 7.5],
            target: [0.5, 1.5, -0.5],
            up: [0.0, 1.0, 0.0],
            fov_y_deg: 50.0,
            far: 100.0,
            width: 1920,
            height: 1080,
        },
        LightDesc::Spot(SpotLightDesc {
            position: [-8.0, 5.5, -1.0],
            target: [1.0, 0.4, 0.5],
            up: [0.0, 1.0, 0.0],
            fov_y_deg: 46.0,
            aspect: 1.0,
            near: 0.5,
            far: 30.0,
            intensity: [420.0, 400.0, 360.0],
            cone_outer_deg: None,
            cone_inner_deg: None,
            range: None,
        }),
        MediumDesc { sigma_s: Coefficient::Grey(0.06), sigma_a: Coefficient::Grey(0.01), g: 0.3 },
    )
}

/// The description of a built-in scene.
pub fn desc(name: &str) -> Result<SceneDesc> {
    let (mut camera, mut light, medium) = stage();
    let meshes = match name {
        "paper" => vec![
            ground(),
            MeshDesc {
                size: Some(vec![2.6, 2.6, 1.0]),
                hole: Some([0.9, 0.9]),
                position: [-4.2, 3.2, -0.45],
                rotation_deg: [0.0, 90.0, 30.0],
                albedo: [0.75, 0.7, 0.65],
                ..mesh(Shape::BoxWithHole, "cuboid with hole")
            },
            MeshDesc {
                size: Some(vec![1.3, 1.3, 1.3]),
                position: [-0.8, 0.65, 2.1],
                rotation_deg: [0.0, 25.0, 0.0],
                albedo: [0.7, 0.72, 0.8],
                ..mesh(Shape::Box, "cube")
            },
        ],
        "dragon" => vec![
            ground(),
            MeshDesc {
                path: Some(DRAGON_MODEL.to_string()),
                fit: Some(4.0),
                position: [-0.5, 0.0, 0.8],
                rotation_deg: [0.0, 200.0, 0.0],
                albedo: [0.8, 0.75, 0.6],
                ..mesh(Shape::File, "dragon")
            },
        ],
        "fence" => {
            let mut meshes = vec![ground()];
            // Thin slats, perpendicular to the light's direction, across the beam.
            for k in 0..28 {
                let z = -3.4 + k as f64 * 0.25;
                meshes.push(MeshDesc {
                    size: Some(vec![0.12, 3.2, 0.1]),
                    position: [-3.0, 1.6, z],
                    albedo: [0.7, 0.6, 0.5],
                    ..mesh(Shape::Box, &format!("slat {k}"))
                });
            }
            meshes
        }
        "sun" => {
            (camera, light) = sun_view();
            colonnade()
        }
        other => bail!("unknown built-in scene '{other}' (built-ins: {})", NAMES.join(", ")),
    };
    Ok(SceneDesc {
        import: None,
        camera: Some(camera),
        light: Some(LightsDesc::One(light)),
        medium: Some(medium),
        meshes,
    })
}

/// The `sun` scene's camera and light: the sun 17° above the horizon behind a colonnade, the camera on the
/// other side looking back along it, so that the sun's vanishing point lies just beyond the right edge of
/// the view and the shafts fan out across the image.
fn sun_view() -> (CameraDesc, LightDesc) {
    let camera = CameraDesc {
        position: [7.0, 1.5, -4.5],
        target: [-1.0, 2.6, 0.5],
        up: [0.0, 1.0, 0.0],
        fov_y_deg: 55.0,
        far: 100.0,
        width: 1920,
        height: 1080,
    };
    let sun = LightDesc::Directional(DirectionalLightDesc {
        kind: DirectionalTag::Directional,
        direction: [0.75, -0.31, -0.58],
        target: [1.0, 2.0, 0.0],
        up: [0.0, 1.0, 0.0],
        width: 44.0,
        height: 30.0,
        depth: 50.0,
        irradiance: [6.0, 5.3, 4.3],
    });
    (camera, sun)
}

/// Pillars along the z axis under an architrave, on the ground slab.
fn colonnade() -> Vec<MeshDesc> {
    let stone = [0.78, 0.74, 0.68];
    let mut meshes = vec![ground()];
    for k in 0..9 {
        let z = -6.0 + k as f64 * 1.5;
        meshes.push(MeshDesc {
            size: Some(vec![0.55, 4.0, 0.55]),
            position: [0.0, 2.0, z],
            albedo: stone,
            ..mesh(Shape::Box, &format!("pillar {k}"))
        });
    }
    meshes.push(MeshDesc {
        size: Some(vec![1.1, 0.5, 13.6]),
        position: [0.0, 4.25, 0.0],
        albedo: stone,
        ..mesh(Shape::Box, "architrave")
    });
    meshes
}

/// The paper scene, built (needs no files).
pub fn paper() -> Scene {
    desc("paper").and_then(|d| d.build(Path::new("."))).expect("the built-in paper scene is valid")
}

/// The default set-up around a user's mesh file: the paper's stage with the mesh fitted into the shaft.
pub fn with_mesh(path: &Path) -> Result<SceneDesc> {
    let mut d = desc("dragon")?;
    let path = std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf());
    d.meshes[1].path = Some(path.display().to_string());
    d.meshes[1].name = Some(path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default());
    d.meshes[1].rotation_deg = [0.0; 3];
    Ok(d)
}
