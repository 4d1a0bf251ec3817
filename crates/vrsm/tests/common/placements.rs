//! Random camera placements of every class in the geometry notes, shared by the CPU property test
//! (tests/placements.rs) and its GPU sample (tests/gpu.rs). The `Sun*` classes replace the paper's spot
//! light by a directional light through the same stage, whose epipole is always finite: inside its box,
//! before its near face (rays enter the light there), looking towards the sun, and looking across the
//! light (the sun's vanishing point at infinity on screen, parallel shafts). `AcrossNearPlane` moves the
//! spot light's near plane into the cuboid with the hole, so that the plane cuts a solid. Every fifth spot
//! placement gives the light a range (a sphere around it), drawn from a stream of its own so that the
//! other draws stay as they were.

use glam::Vec3;
use vrsm::geometry::LightFrame;
use vrsm::rng::SplitMix64;
use vrsm::scene::{builtin, DirectionalLight, Light, LightPose, Scene};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Class {
    InsideFrustum,
    BesideFrustum,
    BehindLightPlane,
    InLightPlane,
    AtLight,
    LookingIntoLight,
    LookingAway,
    LightContainsCamera,
    CameraContainsLight,
    SunInsideBox,
    SunBeforeNearFace,
    SunLookingAtSun,
    SunAcross,
    AcrossNearPlane,
}

impl Class {
    /// Whether the placement's light is directional.
    pub fn is_directional(self) -> bool {
        matches!(self, Class::SunInsideBox | Class::SunBeforeNearFace | Class::SunLookingAtSun | Class::SunAcross)
    }
}

/// The classes of the paper's spot light.
pub const CLASSES: [Class; 9] = [
    Class::InsideFrustum,
    Class::BesideFrustum,
    Class::BehindLightPlane,
    Class::InLightPlane,
    Class::AtLight,
    Class::LookingIntoLight,
    Class::LookingAway,
    Class::LightContainsCamera,
    Class::CameraContainsLight,
];

/// The spot light's classes with `AcrossNearPlane` first, as the placement test also draws them: most seeds
/// land in another class than under [`CLASSES`] (seed 613 in `BehindLightPlane`, for example).
#[allow(dead_code)] // the GPU sample draws from CLASSES alone
pub const RESHUFFLED_CLASSES: [Class; 10] = {
    let mut classes = [Class::AcrossNearPlane; 10];
    let mut i = 0;
    while i < CLASSES.len() {
        classes[i + 1] = CLASSES[i];
        i += 1;
    }
    classes
};

/// The classes of a directional light.
pub const SUN_CLASSES: [Class; 4] =
    [Class::SunInsideBox, Class::SunBeforeNearFace, Class::SunLookingAtSun, Class::SunAcross];

/// The paper stage's spot light made directional: along the same axis, through a 14 × 14 × 30 box centred
/// on the spot's target.
pub fn directional_light(spot: &Light) -> Light {
    let pose = spot.pose();
    let direction = (pose.target - pose.position).normalize();
    box_light(spot, pose.target - direction * 15.0, 30.0)
}

/// The spot light made directional through a 14 × 14 × 20 box whose near face runs through the cuboid with
/// the hole (its centre lies about 4.4 along the spot's axis), so that the near face cuts a solid.
#[allow(dead_code)] // not every test binary that includes this module uses it
pub fn directional_light_cutting_the_cuboid(spot: &Light) -> Light {
    let pose = spot.pose();
    let direction = (pose.target - pose.position).normalize();
    box_light(spot, pose.position + direction * 4.4, 20.0)
}

/// A 14 × 14 box along the spot light's axis with its near face centred at `near_face`, `depth` deep.
fn box_light(spot: &Light, near_face: Vec3, depth: f32) -> Light {
    let pose = spot.pose();
    let direction = (pose.target - pose.position).normalize();
    Light::Directional(DirectionalLight {
        pose: LightPose { position: near_face, target: near_face + direction * (0.5 * depth), up: pose.up },
        width: 14.0,
        height: 14.0,
        depth,
        irradiance: spot.emission() / 40.0,
    })
}

/// Whether `p` lies inside a closed mesh of `scene`.
pub fn inside_solid(scene: &Scene, p: Vec3) -> bool {
    scene.closed_mesh_containing(p).is_some()
}

/// A random placement of class `class` from `seed`, with the camera outside every solid (the method's
/// premise; docs/usage.md, "Guarantees and limits"): placements inside one are drawn again from the next seed of the stream.
pub fn placement(seed: u64, class: Class) -> Scene {
    for attempt in 0..64u64 {
        let scene = raw_placement(seed.wrapping_add(attempt << 32), class);
        if !inside_solid(&scene, scene.camera.position) {
            return scene;
        }
    }
    panic!("seed {seed}: no placement of {class:?} outside the solids");
}

fn raw_placement(seed: u64, class: Class) -> Scene {
    let mut rng = SplitMix64::new(seed);
    let mut scene = builtin::paper();
    scene.camera.width = 32;
    scene.camera.height = 18;
    if class.is_directional() {
        scene.lights[0] = directional_light(&scene.lights[0]);
    }
    if !class.is_directional() && seed % 5 == 2 {
        let mut range_rng = SplitMix64::new(seed ^ 0x5eed_5a1d_0f00_0001);
        let spot = scene.lights[0].as_spot_mut().expect("a spot light's class");
        spot.range = Some((spot.pose.target - spot.pose.position).length() * range_rng.range(0.6, 1.3));
    }
    if class == Class::AcrossNearPlane {
        // The cuboid with the hole spans depths of about 3.1 to 5.6 from the light.
        scene.lights[0].as_spot_mut().expect("a spot light's class").near = rng.range(3.3, 5.0);
    }
    let frame = LightFrame::new(&scene.lights[0]);
    let l = *scene.lights[0].pose();
    let fwd = frame.forward;
    let side = fwd.cross(Vec3::Y).normalize();
    let up = side.cross(fwd);
    let jitter = |rng: &mut SplitMix64, s: f32| Vec3::new(rng.range(-s, s), rng.range(-s, s), rng.range(-s, s));
    let cam = &mut scene.camera;
    cam.fov_y_deg = rng.range(25.0, 90.0);
    match class {
        Class::InsideFrustum => {
            cam.position = l.position + fwd * rng.range(2.0, 12.0) + jitter(&mut rng, 0.5);
            cam.target = cam.position + rng.unit_vector();
        }
        Class::AcrossNearPlane => {
            // Beside the frustum or inside it, looking at the cut solid and the shafts behind it.
            let beside = if rng.next_f32() < 0.5 { rng.range(4.0, 10.0) } else { rng.range(-1.0, 1.0) };
            cam.position = l.position + fwd * rng.range(2.0, 9.0) + side * beside + up * rng.range(-1.0, 3.0);
            cam.target = l.position + fwd * rng.range(4.0, 10.0) + jitter(&mut rng, 2.0);
        }
        Class::BesideFrustum => {
            cam.position = l.position
                + fwd * rng.range(1.0, 10.0)
                + side * rng.range(6.0, 12.0) * if rng.next_f32() < 0.5 { 1.0 } else { -1.0 }
                + up * rng.range(-2.0, 4.0);
            cam.target = l.position + fwd * rng.range(3.0, 10.0) + jitter(&mut rng, 2.0);
        }
        Class::BehindLightPlane => {
            cam.position =
                l.position - fwd * rng.range(0.5, 6.0) + side * rng.range(-4.0, 4.0) + up * rng.range(-1.0, 3.0);
            cam.target = cam.position + (fwd + jitter(&mut rng, 0.8)).normalize();
        }
        Class::InLightPlane => {
            cam.position =
                l.position + side * rng.range(-8.0, 8.0) + up * rng.range(-3.0, 3.0) + fwd * rng.range(-1e-4, 1e-4);
            cam.target = l.position + fwd * rng.range(3.0, 10.0);
        }
        Class::AtLight => {
            cam.position = l.position + jitter(&mut rng, 0.02);
            cam.target = cam.position + (fwd + jitter(&mut rng, 0.5)).normalize();
        }
        Class::LookingIntoLight => {
            cam.position = l.position + fwd * rng.range(3.0, 12.0) + jitter(&mut rng, 2.0);
            cam.target = l.position + jitter(&mut rng, 0.3);
        }
        Class::LookingAway => {
            cam.position = l.position + fwd * rng.range(3.0, 12.0) + jitter(&mut rng, 2.0);
            cam.target = cam.position + (cam.position - l.position).normalize() + jitter(&mut rng, 0.2);
        }
        Class::LightContainsCamera => {
            cam.position = l.position + fwd * rng.range(2.0, 6.0) + jitter(&mut rng, 0.2);
            cam.target = cam.position + fwd;
            cam.fov_y_deg = rng.range(5.0, 20.0);
        }
        Class::CameraContainsLight => {
            cam.position =
                l.position + fwd * rng.range(8.0, 15.0) + side * rng.range(10.0, 25.0) + up * rng.range(2.0, 8.0);
            cam.target = l.position + fwd * 8.0;
            cam.fov_y_deg = rng.range(90.0, 140.0);
        }
        // `l.position` is the box's near-face centre, `l.target` its centre.
        Class::SunInsideBox => {
            cam.position =
                l.target + fwd * rng.range(-6.0, 6.0) + side * rng.range(-5.0, 5.0) + up * rng.range(0.5, 5.0);
            cam.target = cam.position + rng.unit_vector();
        }
        Class::SunBeforeNearFace => {
            cam.position =
                l.position - fwd * rng.range(0.5, 8.0) + side * rng.range(-4.0, 4.0) + up * rng.range(-2.0, 4.0);
            cam.target = l.target + jitter(&mut rng, 3.0);
        }
        Class::SunLookingAtSun => {
            cam.position =
                l.target + fwd * rng.range(-2.0, 8.0) + side * rng.range(-4.0, 4.0) + up * rng.range(0.3, 3.0);
            cam.target = cam.position - fwd + jitter(&mut rng, 0.3);
        }
        Class::SunAcross => {
            cam.position =
                l.target + fwd * rng.range(-6.0, 6.0) + side * rng.range(4.0, 9.0) + up * rng.range(0.3, 4.0);
            // Perpendicular to the light's direction: the vanishing point at infinity on screen.
            let across = -side * rng.range(0.5, 1.0) + up * rng.range(-0.3, 0.3);
            cam.target = cam.position + (across - across.dot(fwd) * fwd).normalize();
        }
    }
    // Keep the up vector valid for near-vertical views.
    let view = (cam.target - cam.position).normalize();
    if view.cross(cam.up).length() < 0.05 {
        cam.up = Vec3::X;
    }
    scene
}
