//! The scene model: camera, lights (a frustum-confined point light or the sun, up to [`MAX_LIGHTS`]),
//! homogeneous medium and solid meshes.
//!
//! Scenes come from TOML files (docs/usage.md, "Scene files", gives the format), glTF 2.0 files ([`gltf_io`]) or the built-ins
//! in [`builtin`]. A file is parsed into a [`SceneDesc`], which mirrors the file exactly (so `vrsm scenes
//! --dump` round-trips), then validated field by field and built into a [`Scene`] of world-space triangles.
//! A glTF file is a [`SceneDesc`] that imports it and overrides nothing; a TOML scene may import one and
//! override its camera, light and medium.

pub mod builtin;
pub mod gltf_io;
pub mod mesh_io;
pub mod primitives;

pub use mesh_io::LoadBudget;

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use glam::{EulerRot, Mat4, Quat, Vec3};
use serde::{Deserialize, Serialize};

use crate::bvh::Triangle;
pub use crate::medium::Medium;

/// Largest image side and pixel count accepted anywhere (buffers of this size still fit in memory).
pub const MAX_IMAGE_SIDE: u32 = 16384;
pub const MAX_IMAGE_PIXELS: u64 = 64 * 1024 * 1024;

/// A pinhole camera.
#[derive(Clone, Debug, PartialEq)]
pub struct Camera {
    pub position: Vec3,
    pub target: Vec3,
    pub up: Vec3,
    pub fov_y_deg: f32,
    /// Distance at which rays that hit nothing end.
    pub far: f32,
    pub width: u32,
    pub height: u32,
}

/// A light of one of the kinds vrsm renders. Each kind is its own type with only its own fields, and its
/// emission in its own unit: a spot light's radiant intensity, the sun's irradiance.
///
/// Adding a kind: its type and variant here (with its arms in [`Light`]'s accessors), its table in the
/// scene file ([`LightDesc`]), its [`LightKind`], the projection and light path of
/// [`crate::geometry::LightFrame`], and the places the compiler then points to; on the GPU, its
/// `LIGHT_KIND_*` constant and its arms of the per-kind functions in `gpu/light_kind.wgsl`. The files, and
/// which of them the compiler does not point to, are listed in docs/design.md, "Adding a light kind".
#[derive(Clone, Debug, PartialEq)]
pub enum Light {
    Spot(SpotLight),
    Directional(DirectionalLight),
}

/// The kinds of [`Light`], without their fields: what selects a kind's code on both renderers (on the GPU,
/// the `LIGHT_KIND` override constant of every pipeline that depends on it).
///
/// Each kind's discriminant is its value of `LIGHT_KIND` (`gpu::light_kind_constant`; the test
/// `light_kind_constants_match_wgsl` checks them against `light_kind.wgsl`'s `LIGHT_KIND_*`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
#[repr(u32)]
pub enum LightKind {
    #[default]
    Spot = 0,
    Directional = 1,
}

impl LightKind {
    /// Whether the lit volume starts at the light's near face (the directional box), so that a camera ray
    /// is clipped there too; a spot light lights the medium before its near plane.
    pub const fn lit_from_near_face(self) -> bool {
        match self {
            LightKind::Spot => false,
            LightKind::Directional => true,
        }
    }

    /// The name of the kind's emission ([`Light::emission`]): a spot light's radiant intensity, a
    /// directional light's irradiance.
    pub const fn emission_name(self) -> &'static str {
        match self {
            LightKind::Spot => "intensity",
            LightKind::Directional => "irradiance",
        }
    }

    /// Whether the light's rays are parallel (the directional light's, from infinity), so that a
    /// triangle's shadow volume is a prism, not a frustum from the light's position.
    pub const fn has_parallel_rays(self) -> bool {
        match self {
            LightKind::Spot => false,
            LightKind::Directional => true,
        }
    }
}

/// Where a light is and where it faces, for every kind.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightPose {
    /// A spot light's apex; a directional light's box's near-face centre.
    pub position: Vec3,
    /// A point on the light's axis: the axis is `target − position`.
    pub target: Vec3,
    /// The maps' up direction (normalised).
    pub up: Vec3,
}

/// A point light at `pose.position` confined to the perspective frustum towards `pose.target`, with
/// radiant intensity uniform inside it (or inside its spot cone).
#[derive(Clone, Debug, PartialEq)]
pub struct SpotLight {
    pub pose: LightPose,
    pub fov_y_deg: f32,
    pub aspect: f32,
    pub near: f32,
    pub far: f32,
    /// Radiant intensity I (W/sr per channel) on the light's axis.
    pub intensity: Vec3,
    /// A spot cone around the axis: no light outside it. `None`: the whole frustum is lit.
    pub cone: Option<SpotCone>,
    /// No light farther than this from the light (a sphere around it, as KHR_lights_punctual's `range`).
    /// `None`: the far plane alone bounds the light.
    pub range: Option<f32>,
}

/// The sun: parallel light travelling along `pose.target − pose.position`, confined to a box `width ×
/// height` across (`pose.up` along its height) whose near face is centred at `pose.position` and which
/// reaches `depth` along the direction; the light enters the medium at the near face.
#[derive(Clone, Debug, PartialEq)]
pub struct DirectionalLight {
    pub pose: LightPose,
    pub width: f32,
    pub height: f32,
    pub depth: f32,
    /// Irradiance E (W/m² per channel) across the box, on a surface facing the light.
    pub irradiance: Vec3,
}

impl Light {
    /// The light's kind.
    pub fn kind(&self) -> LightKind {
        match self {
            Light::Spot(_) => LightKind::Spot,
            Light::Directional(_) => LightKind::Directional,
        }
    }

    /// Where the light is and where it faces.
    pub fn pose(&self) -> &LightPose {
        match self {
            Light::Spot(l) => &l.pose,
            Light::Directional(l) => &l.pose,
        }
    }

    /// [`Light::pose`], to move the light.
    pub fn pose_mut(&mut self) -> &mut LightPose {
        match self {
            Light::Spot(l) => &mut l.pose,
            Light::Directional(l) => &mut l.pose,
        }
    }

    /// The emission, in the kind's unit: a spot light's intensity (W/sr), a directional light's
    /// irradiance (W/m²). The renderers multiply it by the kind's spreading ([`crate::geometry::LightFrame::spreading`]).
    pub fn emission(&self) -> Vec3 {
        match self {
            Light::Spot(l) => l.intensity,
            Light::Directional(l) => l.irradiance,
        }
    }

    /// [`Light::emission`], to change it.
    pub fn emission_mut(&mut self) -> &mut Vec3 {
        match self {
            Light::Spot(l) => &mut l.intensity,
            Light::Directional(l) => &mut l.irradiance,
        }
    }

    /// The spot light, if this is one.
    pub fn as_spot(&self) -> Option<&SpotLight> {
        match self {
            Light::Spot(l) => Some(l),
            Light::Directional(_) => None,
        }
    }

    /// [`Light::as_spot`], to change it.
    pub fn as_spot_mut(&mut self) -> Option<&mut SpotLight> {
        match self {
            Light::Spot(l) => Some(l),
            Light::Directional(_) => None,
        }
    }

    /// The directional light, if this is one.
    pub fn as_directional(&self) -> Option<&DirectionalLight> {
        match self {
            Light::Directional(l) => Some(l),
            Light::Spot(_) => None,
        }
    }

    /// The spot cone, if the light is a spot light with one.
    pub fn cone(&self) -> Option<SpotCone> {
        self.as_spot().and_then(|l| l.cone)
    }

    /// How far along its axis the light reaches: a spot light's far plane, a directional light's depth.
    pub fn reach(&self) -> f32 {
        match self {
            Light::Spot(l) => l.far,
            Light::Directional(l) => l.depth,
        }
    }
}

/// A spot light's cone around its axis (`target − position`), in degrees from the axis. The intensity is
/// `I · f`, with `f = 1` within `inner_deg`, `0` beyond `outer_deg`, and between them
/// `f = clamp((cos θ − cos outer) / (cos inner − cos outer), 0, 1)²` (the falloff of glTF's
/// KHR_lights_punctual). `inner_deg == outer_deg` is a hard edge.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpotCone {
    pub inner_deg: f32,
    pub outer_deg: f32,
}

/// A solid (or open) triangle mesh in world space with a Lambertian albedo.
#[derive(Clone, Debug, PartialEq)]
pub struct Mesh {
    pub name: String,
    pub triangles: Vec<[Vec3; 3]>,
    pub albedo: Vec3,
    /// Closed, consistently oriented surface: light rays run inside it between a front and a back face.
    /// Open meshes give the radial method no slack between front and back depths.
    pub closed: bool,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    pub camera: Camera,
    /// One or more lights; their in-scatter and surface light add up.
    pub lights: Vec<Light>,
    pub medium: Medium,
    pub meshes: Vec<Mesh>,
    /// What an import read but does not render (a directional light, further lights), for the summary.
    pub notes: Vec<String>,
}

impl Scene {
    /// All triangles tagged with their mesh index, for the BVH and the shadow-map rasteriser.
    pub fn triangles(&self) -> Vec<Triangle> {
        self.meshes
            .iter()
            .enumerate()
            .flat_map(|(m, mesh)| mesh.triangles.iter().map(move |&v| Triangle { v, mesh: m as u32 }))
            .collect()
    }

    /// The first closed mesh containing `p` (odd number of crossings along a fixed ray), if any. The
    /// radial method assumes the camera is outside every solid.
    pub fn closed_mesh_containing(&self, p: Vec3) -> Option<&Mesh> {
        let dir = Vec3::new(0.5773, 0.5774, 0.5775).normalize();
        self.meshes.iter().filter(|m| m.closed).find(|m| {
            let crossings = m
                .triangles
                .iter()
                .filter(|t| crate::bvh::ray_triangle(p, dir, &Triangle { v: **t, mesh: 0 }).is_some())
                .count();
            crossings % 2 == 1
        })
    }

    /// Warnings about set-ups outside the methods' premises, for the render summary.
    pub fn warnings(&self) -> Vec<String> {
        let mut w = self.notes.clone();
        if let Some(m) = self.closed_mesh_containing(self.camera.position) {
            w.push(format!(
                "the camera is inside the closed mesh '{}'; the radial method assumes it is outside every solid",
                m.name
            ));
        }
        w
    }
}

// ---------------------------------------------------------------------------------------------------------
// The file format.

fn default_up() -> [f64; 3] {
    [0.0, 1.0, 0.0]
}
fn default_camera_far() -> f64 {
    100.0
}
fn default_width() -> u32 {
    1920
}
fn default_height() -> u32 {
    1080
}
fn default_aspect() -> f64 {
    1.0
}
fn default_albedo() -> [f64; 3] {
    [0.8, 0.8, 0.8]
}
fn default_scale() -> [f64; 3] {
    [1.0, 1.0, 1.0]
}

/// `[camera]`: pinhole camera and image size.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraDesc {
    pub position: [f64; 3],
    pub target: [f64; 3],
    #[serde(default = "default_up")]
    pub up: [f64; 3],
    /// Vertical field of view in degrees, in (0, 180).
    pub fov_y_deg: f64,
    /// Where rays that hit nothing end (default 100).
    #[serde(default = "default_camera_far")]
    pub far: f64,
    #[serde(default = "default_width")]
    pub width: u32,
    #[serde(default = "default_height")]
    pub height: u32,
}

/// `[light]` (or one `[[light]]`): a spot light (`kind = "spot"`, the default) or a directional light
/// (`kind = "directional"`).
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(untagged)]
pub enum LightDesc {
    Spot(SpotLightDesc),
    Directional(DirectionalLightDesc),
}

/// A spot light's table: the frustum-confined point light.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpotLightDesc {
    pub position: [f64; 3],
    pub target: [f64; 3],
    #[serde(default = "default_up")]
    pub up: [f64; 3],
    pub fov_y_deg: f64,
    #[serde(default = "default_aspect")]
    pub aspect: f64,
    pub near: f64,
    pub far: f64,
    /// Radiant intensity I per RGB channel.
    pub intensity: [f64; 3],
    /// Half-angle of the spot cone (degrees from the axis); no light beyond it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cone_outer_deg: Option<f64>,
    /// Half-angle within which the cone is at full intensity (default: `cone_outer_deg`, a hard edge).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cone_inner_deg: Option<f64>,
    /// No light farther than this from the light's position: a sphere around it (glTF's `range`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub range: Option<f64>,
}

/// `kind = "directional"`, the tag of a directional light's table.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DirectionalTag {
    Directional,
}

/// A directional light's table: light of uniform irradiance travelling along `direction`, confined to the
/// box centred at `target` that is `width × height` across (`up` along its height) and `depth` long
/// along the direction. Light enters the medium at the box's near face.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DirectionalLightDesc {
    pub kind: DirectionalTag,
    /// The direction the light travels in (any length but zero).
    pub direction: [f64; 3],
    /// The centre of the box.
    pub target: [f64; 3],
    #[serde(default = "default_up")]
    pub up: [f64; 3],
    pub width: f64,
    pub height: f64,
    pub depth: f64,
    /// Irradiance E per RGB channel across the near face (W/m² per channel).
    pub irradiance: [f64; 3],
}

/// A medium coefficient: one value for every channel, or one per RGB channel.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged, expecting = "a number, or an array [r, g, b] of numbers")]
pub enum Coefficient {
    Grey(f64),
    Rgb([f64; 3]),
}

impl Default for Coefficient {
    fn default() -> Self {
        Coefficient::Grey(0.0)
    }
}

impl Coefficient {
    /// The value per channel.
    pub fn rgb(self) -> [f64; 3] {
        match self {
            Coefficient::Grey(v) => [v; 3],
            Coefficient::Rgb(rgb) => rgb,
        }
    }
}

/// `[medium]`: homogeneous participating medium.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MediumDesc {
    /// Scattering coefficient, grey or per RGB channel.
    pub sigma_s: Coefficient,
    /// Absorption coefficient, grey or per RGB channel (default 0).
    #[serde(default)]
    pub sigma_a: Coefficient,
    #[serde(default)]
    pub g: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Shape {
    /// Axis-aligned box centred at the origin; `size = [x, y, z]` full extents.
    Box,
    /// A box with a rectangular hole through it along its local z axis; `size` as for `box`,
    /// `hole = [x, y]`.
    BoxWithHole,
    /// A ground quad in the local xz plane facing +y; `size = [x, z]`.
    Plane,
    /// A triangle mesh file (OBJ or PLY, optionally gzipped); `path`, and optionally `fit`.
    File,
}

/// `[[mesh]]`: one object.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshDesc {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    pub shape: Shape,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub size: Option<Vec<f64>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hole: Option<[f64; 2]>,
    /// Mesh file; relative paths are relative to the scene file, `@assets/...` to vrsm's asset folder.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub path: Option<String>,
    /// Scale a file mesh uniformly so its largest extent is `fit`, centred on x and z and resting on y = 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fit: Option<f64>,
    #[serde(default)]
    pub position: [f64; 3],
    /// Rotation in degrees, `R = Rx(x) · Ry(y) · Rz(z)`, applied after scaling and before translation.
    #[serde(default)]
    pub rotation_deg: [f64; 3],
    #[serde(default = "default_scale")]
    pub scale: [f64; 3],
    #[serde(default = "default_albedo")]
    pub albedo: [f64; 3],
    /// Override the closedness detected for the mesh (primitives: box kinds closed, plane open).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub closed: Option<bool>,
}

/// Most lights a scene may have (each has its own maps, spokes and segments).
pub const MAX_LIGHTS: usize = 16;

/// `[light]` (one table) or `[[light]]` (an array of tables).
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(untagged)]
pub enum LightsDesc {
    One(LightDesc),
    Many(Vec<LightDesc>),
}

impl<'de> Deserialize<'de> for LightsDesc {
    /// By hand, so that an error inside a light names the light and the field (an untagged enum would only
    /// say that nothing matched).
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> std::result::Result<Self, D::Error> {
        use serde::de::Error;
        match toml::Value::deserialize(deserializer)? {
            toml::Value::Table(table) => LightDesc::from_table(table, "light").map(LightsDesc::One),
            toml::Value::Array(items) => items
                .into_iter()
                .enumerate()
                .map(|(i, item)| match item {
                    toml::Value::Table(table) => LightDesc::from_table(table, &format!("light[{i}]")),
                    other => Err(format!("light[{i}]: expected a table, got {}", other.type_str())),
                })
                .collect::<std::result::Result<Vec<_>, _>>()
                .map(LightsDesc::Many),
            other => Err(format!("light: expected a [light] table or [[light]] tables, got {}", other.type_str())),
        }
        .map_err(D::Error::custom)
    }
}

impl LightDesc {
    /// A light's table: its `kind` (default `"spot"`) picks the fields it takes.
    fn from_table(mut table: toml::Table, field: &str) -> std::result::Result<Self, String> {
        let kind = match table.get("kind") {
            None => "spot".to_string(),
            Some(toml::Value::String(kind)) => kind.clone(),
            Some(other) => return Err(format!("{field}.kind: expected a string, got {}", other.type_str())),
        };
        let named = |e: toml::de::Error| format!("{field}: {}", e.message());
        match kind.as_str() {
            "spot" => {
                table.remove("kind");
                toml::Value::Table(table).try_into().map(LightDesc::Spot).map_err(named)
            }
            "directional" => toml::Value::Table(table).try_into().map(LightDesc::Directional).map_err(named),
            other => Err(format!("{field}.kind: \"{other}\" is not a light kind; use \"spot\" or \"directional\"")),
        }
    }

    /// The spot light's table, if it is one.
    pub fn as_spot(&self) -> Option<&SpotLightDesc> {
        match self {
            LightDesc::Spot(spot) => Some(spot),
            LightDesc::Directional(_) => None,
        }
    }

    /// Checks every value; `field` names the light in errors (`light`, or `light[1]` of several).
    fn validate_as(&self, field: &str) -> Result<()> {
        match self {
            LightDesc::Spot(spot) => spot.validate_as(field),
            LightDesc::Directional(directional) => directional.validate_as(field),
        }
    }

    /// The light it describes (validated).
    fn build(&self) -> Light {
        match self {
            LightDesc::Spot(spot) => spot.build(),
            LightDesc::Directional(directional) => directional.build(),
        }
    }
}

/// A scene file, field for field.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneDesc {
    /// A glTF 2.0 file (`.gltf` or `.glb`, path as for a mesh file) whose meshes the scene adds to its own,
    /// and whose camera and light it uses where `[camera]` or `[light]` is absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub import: Option<String>,
    /// Required unless the scene imports a glTF file.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub camera: Option<CameraDesc>,
    /// One `[light]` table or several `[[light]]` tables; required unless the scene imports a glTF file.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub light: Option<LightsDesc>,
    /// Required unless the scene imports a glTF file (whose default medium is scaled to its bounds).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub medium: Option<MediumDesc>,
    #[serde(default, rename = "mesh")]
    pub meshes: Vec<MeshDesc>,
}

/// Where `@assets/` paths point: `$VRSM_ASSETS`, else the `assets` folder at the root of this source tree
/// (where `scripts/fetch-dragon.sh` puts the dragon), else `./assets`.
pub fn assets_dir() -> PathBuf {
    if let Some(dir) = std::env::var_os("VRSM_ASSETS") {
        return PathBuf::from(dir);
    }
    let built = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets");
    if built.is_dir() {
        built
    } else {
        PathBuf::from("assets")
    }
}

fn v3(a: [f64; 3]) -> Vec3 {
    Vec3::new(a[0] as f32, a[1] as f32, a[2] as f32)
}

/// Collects the first validation failure with the path of the offending field.
struct Check<'a> {
    field: &'a str,
}

impl Check<'_> {
    fn finite(&self, name: &str, values: &[f64]) -> Result<()> {
        if let Some(v) = values.iter().find(|v| !v.is_finite()) {
            bail!("{}.{name}: must be a finite number, got {v}", self.field);
        }
        Ok(())
    }

    fn range(&self, name: &str, v: f64, lo: f64, hi: f64, what: &str) -> Result<()> {
        self.finite(name, &[v])?;
        if !(v > lo && v < hi) {
            bail!("{}.{name}: must be {what}, got {v}", self.field);
        }
        Ok(())
    }

    fn view(&self, position: [f64; 3], target: [f64; 3], up: [f64; 3]) -> Result<()> {
        self.finite("position", &position)?;
        self.finite("target", &target)?;
        self.finite("up", &up)?;
        let (p, t, u) = (v3(position), v3(target), v3(up));
        let forward = t - p;
        if forward.length() < 1e-6 {
            bail!("{}: position and target coincide ({p}); the view direction is undefined", self.field);
        }
        if u.length() < 1e-9 {
            bail!("{}.up: must not be the zero vector", self.field);
        }
        if forward.normalize().cross(u.normalize()).length() < 1e-4 {
            bail!(
                "{}.up: {u} is parallel to the view direction {}; choose another up vector",
                self.field,
                forward.normalize()
            );
        }
        Ok(())
    }
}

/// Checks an image size against the global limits.
pub fn validate_image_size(width: u32, height: u32) -> Result<()> {
    if width == 0 || height == 0 {
        bail!("image size {width}x{height}: width and height must be at least 1");
    }
    if width > MAX_IMAGE_SIDE || height > MAX_IMAGE_SIDE || (width as u64 * height as u64) > MAX_IMAGE_PIXELS {
        bail!(
            "image size {width}x{height} is too large: at most {MAX_IMAGE_SIDE} per side and {} megapixels",
            MAX_IMAGE_PIXELS / (1024 * 1024)
        );
    }
    Ok(())
}

impl SceneDesc {
    /// Parses a scene file's text; `origin` names it in errors.
    pub fn from_toml(text: &str, origin: &str) -> Result<Self> {
        toml::from_str(text).map_err(|e| anyhow::anyhow!("{origin}: {}", e.to_string().trim_end()))
    }

    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("scene descriptions always serialise")
    }

    /// Checks every value: finite, in range, consistent.
    pub fn validate(&self) -> Result<()> {
        if self.import.is_none() {
            for (table, present) in
                [("camera", self.camera.is_some()), ("light", self.light.is_some()), ("medium", self.medium.is_some())]
            {
                if !present {
                    bail!("[{table}] is missing: a scene needs one unless it imports a glTF file (import = \"FILE\")");
                }
            }
        }
        if let Some(import) = &self.import {
            let lower = import.to_ascii_lowercase();
            if !(lower.ends_with(".gltf") || lower.ends_with(".glb")) {
                bail!("import: '{import}' must be a glTF 2.0 file (.gltf or .glb)");
            }
        }
        if let Some(c) = &self.camera {
            c.validate()?;
        }
        if let Some(l) = &self.light {
            l.validate()?;
        }
        if let Some(m) = &self.medium {
            m.validate()?;
        }
        for (i, mesh) in self.meshes.iter().enumerate() {
            let field = format!("mesh[{i}]{}", mesh.name.as_ref().map(|n| format!(" ({n})")).unwrap_or_default());
            mesh.validate(&field)?;
        }
        Ok(())
    }

    /// Validates and builds the scene; relative mesh and import paths resolve against `base_dir`.
    pub fn build(&self, base_dir: &Path) -> Result<Scene> {
        self.build_within(base_dir, LoadBudget::default())
    }

    /// [`SceneDesc::build`], the files it reads sharing `budget`.
    pub fn build_within(&self, base_dir: &Path, mut budget: LoadBudget) -> Result<Scene> {
        self.validate()?;
        let import_path = self.import.as_ref().map(|import| resolve_path(import, base_dir));
        let imported = match &import_path {
            Some(path) => Some((gltf_io::load_gltf_within(path, &mut budget)?, path.display().to_string())),
            None => None,
        };
        let mut load_mesh = |path: &str, budget: &mut LoadBudget| {
            let resolved = resolve_path(path, base_dir);
            if !resolved.exists() && path == builtin::DRAGON_MODEL {
                bail!(
                    "the Stanford dragon model is missing ({}); fetch it with scripts/fetch-dragon.sh",
                    resolved.display()
                );
            }
            mesh_io::load_mesh_within(&resolved, budget)
        };
        self.assemble(imported, &mut budget, &mut load_mesh)
    }

    /// The scene that a file given as bytes describes, read without a file system (a page's dropped or
    /// picked file), within the default [`LoadBudget`]: a glTF or GLB file (`.gltf`, `.glb`) imported as
    /// [`SceneDesc::load`] imports one (its buffers inside it: the files beside it cannot be read), or an
    /// OBJ or PLY mesh (`.obj`, `.ply`, optionally `.gz`) on the paper's stage, as `--mesh` places one.
    /// `name` is the file's name: its extension gives the format, and errors name it.
    pub fn scene_from_bytes(name: &str, data: &[u8]) -> Result<Scene> {
        let mut budget = LoadBudget::default();
        if Self::is_gltf_path(Path::new(name)) {
            let imported = gltf_io::parse_gltf_within(data, None, name, &mut budget)?;
            let desc = Self::importing(name);
            desc.validate()?;
            let mut no_files = |path: &str, _: &mut LoadBudget| -> Result<mesh_io::IndexedMesh> {
                bail!("{name} refers to the file {path}, which cannot be read here")
            };
            return desc.assemble(Some((imported, name.to_string())), &mut budget, &mut no_files);
        }
        let mut mesh = Some(mesh_io::parse_mesh_within(name, data, &mut budget)?);
        let mut desc = builtin::desc("dragon")?;
        desc.meshes[1].path = Some(name.to_string());
        desc.meshes[1].name = Some(name.to_string());
        desc.meshes[1].rotation_deg = [0.0; 3];
        desc.validate()?;
        let mut the_file = |_: &str, _: &mut LoadBudget| mesh.take().context("the scene reads one mesh file");
        desc.assemble(None, &mut budget, &mut the_file)
    }

    /// Builds the validated scene from its glTF import (with the path that names it) and its meshes, whose
    /// files `load_mesh` reads.
    fn assemble(
        &self,
        imported: Option<(gltf_io::GltfScene, String)>,
        budget: &mut LoadBudget,
        load_mesh: &mut dyn FnMut(&str, &mut LoadBudget) -> Result<mesh_io::IndexedMesh>,
    ) -> Result<Scene> {
        let mut notes = Vec::new();
        let (imported, import_path) = match imported {
            Some((g, path)) => (Some(g), path),
            None => (None, String::new()),
        };
        let from_import = |what: &str| format!("the {what} of the imported glTF file {import_path}");
        let c = match (&self.camera, &imported) {
            (Some(c), _) => c.clone(),
            (None, Some(g)) => {
                let c = g.camera_desc();
                c.validate().with_context(|| from_import("camera"))?;
                c
            }
            (None, None) => unreachable!("validate requires [camera] without an import"),
        };
        let lights = match (&self.light, &imported) {
            (Some(l), _) => l.clone(),
            (None, Some(g)) => {
                let l = g.lights_desc(&mut notes);
                l.validate().with_context(|| from_import("lights"))?;
                l
            }
            (None, None) => unreachable!("validate requires [light] without an import"),
        };
        let m = match (&self.medium, &imported) {
            (Some(m), _) => m.clone(),
            (None, Some(g)) => g.default_medium(v3(c.position)),
            (None, None) => unreachable!("validate requires [medium] without an import"),
        };
        let mut meshes = Vec::new();
        if let Some(g) = imported {
            notes.extend(g.notes);
            meshes.extend(g.meshes);
        }
        for (i, desc) in self.meshes.iter().enumerate() {
            meshes.push(desc.build(i, budget, load_mesh)?);
        }
        Ok(Scene {
            camera: Camera {
                position: v3(c.position),
                target: v3(c.target),
                up: v3(c.up).normalize(),
                fov_y_deg: c.fov_y_deg as f32,
                far: c.far as f32,
                width: c.width,
                height: c.height,
            },
            lights: lights.lights().iter().map(LightDesc::build).collect(),
            medium: Medium { sigma_s: v3(m.sigma_s.rgb()), sigma_a: v3(m.sigma_a.rgb()), g: m.g as f32 },
            meshes,
            notes,
        })
    }

    /// The description of a glTF file given as a scene: it imports the file and overrides nothing.
    pub fn importing(path: &str) -> Self {
        SceneDesc { import: Some(path.to_string()), camera: None, light: None, medium: None, meshes: Vec::new() }
    }

    /// Whether a path names a glTF file (by extension), which [`SceneDesc::load`] imports.
    pub fn is_gltf_path(path: &Path) -> bool {
        let ext = path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase());
        matches!(ext.as_deref(), Some("gltf" | "glb"))
    }

    /// Reads, validates and builds a scene file: TOML, or a glTF 2.0 file (`.gltf`, `.glb`) with its own
    /// camera and light and the default medium.
    pub fn load(path: &Path) -> Result<(SceneDesc, Scene)> {
        Self::load_within(path, LoadBudget::default())
    }

    /// [`SceneDesc::load`], the files it reads sharing `budget`.
    pub fn load_within(path: &Path, budget: LoadBudget) -> Result<(SceneDesc, Scene)> {
        let origin = path.display().to_string();
        let base = path.parent().unwrap_or(Path::new("."));
        if Self::is_gltf_path(path) {
            let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
            let desc = Self::importing(&name);
            return Ok((desc.clone(), desc.build_within(base, budget)?));
        }
        let text =
            std::fs::read_to_string(path).with_context(|| format!("cannot read scene file {}", path.display()))?;
        let desc = Self::from_toml(&text, &origin)?;
        let scene = desc.build_within(base, budget).with_context(|| format!("in scene file {origin}"))?;
        Ok((desc, scene))
    }
}

/// A path in a scene file: relative to the scene file's folder, or `@assets/...` under [`assets_dir`].
fn resolve_path(path: &str, base_dir: &Path) -> PathBuf {
    if let Some(rest) = path.strip_prefix("@assets/") {
        assets_dir().join(rest)
    } else if Path::new(path).is_absolute() {
        PathBuf::from(path)
    } else {
        base_dir.join(path)
    }
}

impl CameraDesc {
    fn validate(&self) -> Result<()> {
        let c = self;
        let check = Check { field: "camera" };
        check.view(c.position, c.target, c.up)?;
        check.range("fov_y_deg", c.fov_y_deg, 0.0, 180.0, "in (0, 180) degrees")?;
        check.range("far", c.far, 0.0, f64::INFINITY, "positive")?;
        validate_image_size(c.width, c.height).context("camera.width/height")?;
        Ok(())
    }
}

impl SpotLightDesc {
    /// Checks every value; `field` names the light in errors (`light`, or `light[1]` of several).
    fn validate_as(&self, field: &str) -> Result<()> {
        let l = self;
        let check = Check { field };
        check.view(l.position, l.target, l.up)?;
        check.range("fov_y_deg", l.fov_y_deg, 0.0, 180.0, "in (0, 180) degrees")?;
        check.range("aspect", l.aspect, 0.0, 1000.0, "positive (and at most 1000)")?;
        check.range("near", l.near, 0.0, f64::INFINITY, "positive")?;
        check.range("far", l.far, 0.0, f64::INFINITY, "positive")?;
        if l.far <= l.near * (1.0 + 1e-6) {
            bail!("{field}.far ({}) must be greater than {field}.near ({})", l.far, l.near);
        }
        check.finite("intensity", &l.intensity)?;
        if l.intensity.iter().any(|&i| i < 0.0) {
            bail!("{field}.intensity: components must be non-negative, got {:?}", l.intensity);
        }
        match (l.cone_outer_deg, l.cone_inner_deg) {
            (None, Some(_)) => bail!("{field}.cone_inner_deg needs {field}.cone_outer_deg"),
            (Some(outer), inner) => {
                // Below 90°, so that the cone is convex and a ray's part inside it is one interval.
                check.range("cone_outer_deg", outer, 0.0, 90.0, "in (0, 90) degrees")?;
                if let Some(inner) = inner {
                    check.range("cone_inner_deg", inner, 0.0, 90.0, "in (0, 90) degrees")?;
                    if inner > outer {
                        bail!("{field}.cone_inner_deg ({inner}) must not exceed {field}.cone_outer_deg ({outer})");
                    }
                }
            }
            (None, None) => {}
        }
        if let Some(range) = l.range {
            check.range("range", range, 0.0, f64::INFINITY, "positive")?;
        }
        Ok(())
    }

    /// The light it describes (validated).
    fn build(&self) -> Light {
        let l = self;
        Light::Spot(SpotLight {
            pose: LightPose { position: v3(l.position), target: v3(l.target), up: v3(l.up).normalize() },
            fov_y_deg: l.fov_y_deg as f32,
            aspect: l.aspect as f32,
            near: l.near as f32,
            far: l.far as f32,
            intensity: v3(l.intensity),
            cone: l
                .cone_outer_deg
                .map(|outer| SpotCone { inner_deg: l.cone_inner_deg.unwrap_or(outer) as f32, outer_deg: outer as f32 }),
            range: l.range.map(|r| r as f32),
        })
    }
}

impl DirectionalLightDesc {
    /// Checks every value; `field` names the light in errors.
    fn validate_as(&self, field: &str) -> Result<()> {
        let l = self;
        let check = Check { field };
        check.finite("direction", &l.direction)?;
        if v3(l.direction).length() < 1e-9 {
            bail!("{field}.direction: must not be the zero vector");
        }
        // The box's frame: `up` must not be parallel to the direction.
        let behind = [0, 1, 2].map(|i| l.target[i] - l.direction[i]);
        check.view(behind, l.target, l.up)?;
        for (name, v) in [("width", l.width), ("height", l.height), ("depth", l.depth)] {
            check.range(name, v, 0.0, f64::INFINITY, "positive")?;
        }
        if l.width / l.height > 1000.0 || l.height / l.width > 1000.0 {
            bail!("{field}: width / height ({} / {}) must be within 1/1000 and 1000", l.width, l.height);
        }
        check.finite("irradiance", &l.irradiance)?;
        if l.irradiance.iter().any(|&i| i < 0.0) {
            bail!("{field}.irradiance: components must be non-negative, got {:?}", l.irradiance);
        }
        Ok(())
    }

    /// The light it describes (validated): its near face is centred half the depth before `target`.
    fn build(&self) -> Light {
        let l = self;
        let direction = v3(l.direction).normalize();
        let target = v3(l.target);
        Light::Directional(DirectionalLight {
            pose: LightPose { position: target - direction * (0.5 * l.depth as f32), target, up: v3(l.up).normalize() },
            width: l.width as f32,
            height: l.height as f32,
            depth: l.depth as f32,
            irradiance: v3(l.irradiance),
        })
    }
}

impl LightsDesc {
    /// The lights in order.
    pub fn lights(&self) -> &[LightDesc] {
        match self {
            LightsDesc::One(l) => std::slice::from_ref(l),
            LightsDesc::Many(ls) => ls,
        }
    }

    fn validate(&self) -> Result<()> {
        match self {
            LightsDesc::One(l) => l.validate_as("light"),
            LightsDesc::Many(ls) => {
                if ls.is_empty() {
                    bail!("[[light]]: a scene needs at least one light");
                }
                if ls.len() > MAX_LIGHTS {
                    bail!("[[light]]: {} lights; at most {MAX_LIGHTS}", ls.len());
                }
                ls.iter().enumerate().try_for_each(|(i, l)| l.validate_as(&format!("light[{i}]")))
            }
        }
    }
}

impl MediumDesc {
    fn validate(&self) -> Result<()> {
        let m = self;
        let check = Check { field: "medium" };
        for (name, value) in [("sigma_s", m.sigma_s), ("sigma_a", m.sigma_a)] {
            for v in value.rgb() {
                check.range(name, v, -f64::MIN_POSITIVE, f64::INFINITY, "non-negative")?;
            }
        }
        check.range("g", m.g, -0.99 - 1e-12, 0.99 + 1e-12, "in [-0.99, 0.99]")?;
        Ok(())
    }
}

impl MeshDesc {
    fn validate(&self, field: &str) -> Result<()> {
        let check = Check { field };
        check.finite("position", &self.position)?;
        check.finite("rotation_deg", &self.rotation_deg)?;
        check.finite("scale", &self.scale)?;
        if self.scale.iter().any(|&s| !(s > 0.0)) {
            bail!("{field}.scale: components must be positive, got {:?}", self.scale);
        }
        check.finite("albedo", &self.albedo)?;
        if self.albedo.iter().any(|&a| !(0.0..=1.0).contains(&a)) {
            bail!("{field}.albedo: components must be in [0, 1], got {:?}", self.albedo);
        }
        let size_len = match self.shape {
            Shape::Box | Shape::BoxWithHole => Some(3),
            Shape::Plane => Some(2),
            Shape::File => None,
        };
        match (size_len, &self.size) {
            (Some(n), Some(size)) => {
                if size.len() != n {
                    bail!("{field}.size: a {:?} needs {n} values, got {}", self.shape, size.len());
                }
                check.finite("size", size)?;
                if size.iter().any(|&s| !(s > 0.0)) {
                    bail!("{field}.size: extents must be positive, got {size:?}");
                }
            }
            (Some(_), None) => bail!("{field}.size: required for shape {:?}", self.shape),
            (None, Some(_)) => bail!("{field}.size: not used by shape \"file\" (use scale or fit)"),
            (None, None) => {}
        }
        match (self.shape, self.hole) {
            (Shape::BoxWithHole, Some(hole)) => {
                check.finite("hole", &hole)?;
                let size = self.size.as_ref().expect("checked above");
                if !(hole[0] > 0.0 && hole[1] > 0.0 && hole[0] < size[0] && hole[1] < size[1]) {
                    bail!("{field}.hole: {hole:?} must be positive and smaller than size[0..2] {:?}", &size[..2]);
                }
            }
            (Shape::BoxWithHole, None) => bail!("{field}.hole: required for shape box_with_hole"),
            (_, Some(_)) => bail!("{field}.hole: only used by shape box_with_hole"),
            _ => {}
        }
        match (self.shape, &self.path) {
            (Shape::File, None) => bail!("{field}.path: required for shape \"file\""),
            (Shape::File, Some(_)) => {}
            (_, Some(_)) => bail!("{field}.path: only used by shape \"file\""),
            _ => {}
        }
        if let Some(fit) = self.fit {
            if self.shape != Shape::File {
                bail!("{field}.fit: only used by shape \"file\"");
            }
            check.range("fit", fit, 0.0, f64::INFINITY, "positive")?;
        }
        Ok(())
    }

    fn build(
        &self,
        index: usize,
        budget: &mut LoadBudget,
        load_mesh: &mut dyn FnMut(&str, &mut LoadBudget) -> Result<mesh_io::IndexedMesh>,
    ) -> Result<Mesh> {
        let name = self.name.clone().unwrap_or_else(|| format!("mesh[{index}]"));
        let (local, detected_closed) = match self.shape {
            Shape::Box => {
                let s = self.size.as_ref().expect("validated");
                (primitives::cuboid(Vec3::new(s[0] as f32, s[1] as f32, s[2] as f32)), true)
            }
            Shape::BoxWithHole => {
                let s = self.size.as_ref().expect("validated");
                let h = self.hole.expect("validated");
                let size = Vec3::new(s[0] as f32, s[1] as f32, s[2] as f32);
                (primitives::cuboid_with_hole(size, h[0] as f32, h[1] as f32), true)
            }
            Shape::Plane => {
                let s = self.size.as_ref().expect("validated");
                (primitives::plane(s[0] as f32, s[1] as f32), false)
            }
            Shape::File => {
                let path = self.path.as_deref().unwrap_or_default();
                let indexed = load_mesh(path, budget).with_context(|| format!("mesh {name}"))?;
                let mut tris = indexed.triangles();
                // Closed as rendered: the non-degenerate triangles with equal positions welded, as a glTF
                // import decides it (a PLY whose seams repeat vertices is still a solid).
                let closed = mesh_io::IndexedMesh::from_triangles(&tris).is_closed();
                if let Some(fit) = self.fit {
                    primitives::fit_to_ground(&mut tris, fit as f32);
                }
                (tris, closed)
            }
        };
        let r = self.rotation_deg;
        let rotation = Quat::from_euler(
            EulerRot::XYZ,
            (r[0] as f32).to_radians(),
            (r[1] as f32).to_radians(),
            (r[2] as f32).to_radians(),
        );
        let world_from_local = Mat4::from_scale_rotation_translation(v3(self.scale), rotation, v3(self.position));
        let triangles = local.iter().map(|t| t.map(|v| world_from_local.transform_point3(v))).collect();
        Ok(Mesh { name, triangles, albedo: v3(self.albedo), closed: self.closed.unwrap_or(detected_closed) })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtins_round_trip_through_toml() {
        for name in builtin::NAMES {
            let desc = builtin::desc(name).unwrap();
            let text = desc.to_toml();
            let back = SceneDesc::from_toml(&text, "dump").unwrap();
            assert_eq!(desc, back, "{name} does not round-trip:\n{text}");
        }
        // The built scene is identical too (the paper scene needs no external files).
        let desc = builtin::desc("paper").unwrap();
        let back = SceneDesc::from_toml(&desc.to_toml(), "dump").unwrap();
        assert_eq!(desc.build(Path::new(".")).unwrap(), back.build(Path::new(".")).unwrap());
    }

    /// The paper scene's tables, unwrapped for editing.
    struct Parts {
        camera: CameraDesc,
        light: SpotLightDesc,
        medium: MediumDesc,
        meshes: Vec<MeshDesc>,
    }

    fn paper_with(edit: impl FnOnce(&mut Parts)) -> Result<Scene> {
        let d = builtin::desc("paper").unwrap();
        let mut p = Parts {
            camera: d.camera.unwrap(),
            light: d.light.unwrap().lights()[0].as_spot().expect("the paper's light is a spot light").clone(),
            medium: d.medium.unwrap(),
            meshes: d.meshes,
        };
        edit(&mut p);
        let (camera, light, medium) = (Some(p.camera), Some(LightsDesc::One(LightDesc::Spot(p.light))), Some(p.medium));
        SceneDesc { import: None, camera, light, medium, meshes: p.meshes }.build(Path::new("."))
    }

    fn err(r: Result<Scene>) -> String {
        format!("{:#}", r.expect_err("should be rejected"))
    }

    #[test]
    fn invalid_values_name_their_field() {
        assert!(err(paper_with(|d| d.camera.fov_y_deg = 190.0)).contains("camera.fov_y_deg"));
        assert!(err(paper_with(|d| d.camera.fov_y_deg = f64::NAN)).contains("camera.fov_y_deg"));
        assert!(err(paper_with(|d| d.light.far = d.light.near)).contains("light.far"));
        let up = paper_with(|d| {
            d.camera.up = [0.0, 1.0, 0.0];
            d.camera.target = [d.camera.position[0], d.camera.position[1] + 3.0, d.camera.position[2]];
        });
        assert!(err(up).contains("camera.up"));
        assert!(err(paper_with(|d| d.camera.target = d.camera.position)).contains("coincide"));
        assert!(err(paper_with(|d| d.camera.width = 0)).contains("at least 1"));
        assert!(err(paper_with(|d| d.medium.g = 1.0)).contains("medium.g"));
        assert!(err(paper_with(|d| d.medium.sigma_s = Coefficient::Grey(-0.1))).contains("medium.sigma_s"));
        assert!(err(paper_with(|d| d.light.intensity = [1.0, -1.0, 0.0])).contains("light.intensity"));
        assert!(err(paper_with(|d| d.meshes[0].size = Some(vec![1.0, 0.0]))).contains("size"));
        assert!(err(paper_with(|d| d.meshes[1].hole = Some([9.0, 0.5]))).contains("hole"));
        assert!(err(paper_with(|d| d.meshes[2].scale = [1.0, 0.0, 1.0])).contains("scale"));
        assert!(err(paper_with(|d| d.light.cone_inner_deg = Some(5.0))).contains("needs light.cone_outer_deg"));
        assert!(err(paper_with(|d| d.light.cone_outer_deg = Some(90.0))).contains("light.cone_outer_deg"));
        assert!(err(paper_with(|d| d.light.cone_outer_deg = Some(f64::NAN))).contains("light.cone_outer_deg"));
        let inverted = paper_with(|d| (d.light.cone_outer_deg, d.light.cone_inner_deg) = (Some(10.0), Some(20.0)));
        assert!(err(inverted).contains("must not exceed"));
        let hard = paper_with(|d| d.light.cone_outer_deg = Some(20.0)).unwrap();
        assert_eq!(hard.lights[0].cone(), Some(SpotCone { inner_deg: 20.0, outer_deg: 20.0 }));
    }

    #[test]
    fn medium_coefficients_are_grey_or_per_channel() {
        let text = builtin::desc("paper").unwrap().to_toml();
        assert!(text.contains("sigma_s = 0.06"), "a grey coefficient is written as a number:\n{text}");
        let coloured =
            text.replace("sigma_s = 0.06", "sigma_s = [0.08, 0.06, 0.04]").replace("sigma_a = 0.01", "sigma_a = 0");
        let desc = SceneDesc::from_toml(&coloured, "c.toml").unwrap();
        let medium = desc.medium.as_ref().unwrap();
        assert_eq!(medium.sigma_s, Coefficient::Rgb([0.08, 0.06, 0.04]));
        assert_eq!(medium.sigma_a, Coefficient::Grey(0.0), "an integer is a number too");
        assert_eq!(SceneDesc::from_toml(&desc.to_toml(), "back").unwrap(), desc, "round trip");
        let scene = desc.build(Path::new(".")).unwrap();
        assert_eq!(scene.medium.sigma_s, Vec3::new(0.08, 0.06, 0.04));
        assert!(!scene.medium.is_grey() && builtin::paper().medium.is_grey());
        for (bad, expect) in [
            ("sigma_s = [0.08, 0.06]", "a number, or an array [r, g, b]"),
            ("sigma_s = \"blue\"", "a number, or an array [r, g, b]"),
            ("sigma_s = [0.08, -0.06, 0.04]", "medium.sigma_s: must be non-negative"),
        ] {
            let text = text.replace("sigma_s = 0.06", bad);
            let e = SceneDesc::from_toml(&text, "bad.toml").and_then(|d| d.build(Path::new(".")));
            let e = format!("{:#}", e.unwrap_err());
            assert!(e.contains(expect) && (e.contains("sigma_s") || e.contains("bad.toml")), "{bad}: {e}");
        }
    }

    /// A directional light's table: built into its box, and every mistake named (field and light).
    #[test]
    fn a_directional_light_is_read_and_checked() {
        let paper = builtin::desc("paper").unwrap().to_toml();
        let start = paper.find("[light]").unwrap();
        let end = start + paper[start..].find("\n\n").unwrap();
        let with = |light: &str| paper[..start].to_string() + light + &paper[end..];
        let sun = "[light]\nkind = \"directional\"\ndirection = [0.0, -2.0, 0.0]\ntarget = [1.0, 2.0, 3.0]\n\
                   up = [0.0, 0.0, 1.0]\nwidth = 8.0\nheight = 4.0\ndepth = 10.0\nirradiance = [1.0, 2.0, 3.0]";
        let desc = SceneDesc::from_toml(&with(sun), "sun.toml").unwrap();
        let scene = desc.build(Path::new(".")).unwrap();
        let l = scene.lights[0].as_directional().expect("a directional light");
        assert_eq!((l.width, l.height), (8.0, 4.0));
        // The near face is half the depth before the centre, against the (normalised) direction.
        assert!((l.pose.position - Vec3::new(1.0, 7.0, 3.0)).length() < 1e-6 && l.depth == 10.0);
        assert_eq!(l.irradiance, Vec3::new(1.0, 2.0, 3.0));
        // It round-trips, and `kind = "spot"` is the default.
        assert_eq!(SceneDesc::from_toml(&desc.to_toml(), "dump").unwrap(), desc);
        assert!(desc.to_toml().contains("kind = \"directional\"") && !paper.contains("kind"));
        let spot = paper[start..end].replacen("[light]", "[light]\nkind = \"spot\"", 1);
        assert_eq!(SceneDesc::from_toml(&with(&spot), "s").unwrap(), builtin::desc("paper").unwrap());
        let parse_err = |light: &str| format!("{:#}", SceneDesc::from_toml(&with(light), "bad.toml").unwrap_err());
        let build_err = |light: &str| {
            let desc = SceneDesc::from_toml(&with(light), "bad.toml").expect("parses");
            format!("{:#}", desc.build(Path::new(".")).unwrap_err())
        };
        assert!(parse_err(&sun.replace("depth = 10.0\n", "")).contains("light: missing field `depth`"));
        assert!(parse_err(&sun.replace("width", "fov_y_deg")).contains("light: unknown field `fov_y_deg`"));
        assert!(parse_err(&sun.replace("directional", "area")).contains("\"area\" is not a light kind"));
        assert!(parse_err(&paper[start..end].replace("near", "nar")).contains("light: unknown field `nar`"));
        assert!(build_err(&sun.replace("[0.0, -2.0, 0.0]", "[0.0, 0.0, 0.0]")).contains("light.direction"));
        assert!(build_err(&sun.replace("[0.0, 0.0, 1.0]", "[0.0, 1.0, 0.0]")).contains("light.up"));
        assert!(build_err(&sun.replace("width = 8.0", "width = -8.0")).contains("light.width"));
        assert!(build_err(&sun.replace("depth = 10.0", "depth = nan")).contains("light.depth"));
        assert!(
            build_err(&sun.replace("irradiance = [1.0, 2.0", "irradiance = [1.0, -2.0")).contains("light.irradiance")
        );
        // Among several lights the error names the light.
        let two = with(&format!("[[light]]\n{}\n\n[[light]]\n{}", &paper[start + 8..end], &sun[8..]));
        assert!(SceneDesc::from_toml(&two, "two").unwrap().build(Path::new(".")).is_ok());
        assert!(format!("{:#}", SceneDesc::from_toml(&two.replace("width = 8.0", "wide = 8.0"), "t").unwrap_err())
            .contains("light[1]: unknown field `wide`"));
    }

    #[test]
    fn a_scene_has_one_light_or_several() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/two-lights.toml");
        let (desc, scene) = SceneDesc::load(&path).expect("scenes/two-lights.toml is valid");
        assert_eq!(scene.lights.len(), 2);
        assert!(matches!(desc.light, Some(LightsDesc::Many(_))));
        let text = desc.to_toml();
        assert_eq!(text.matches("[[light]]").count(), 2, "{text}");
        assert_eq!(SceneDesc::from_toml(&text, "back").unwrap(), desc, "round trip");
        // A single [light] table is one light, and is written back as one.
        let paper = builtin::desc("paper").unwrap();
        assert!(paper.to_toml().contains("[light]\n") && !paper.to_toml().contains("[[light]]"));
        // Errors name the light.
        let bad = text.replacen("fov_y_deg = 40.0", "fov_y_deg = 400.0", 1);
        let e = format!("{:#}", SceneDesc::from_toml(&bad, "b.toml").unwrap().build(Path::new(".")).unwrap_err());
        assert!(e.contains("light[1].fov_y_deg"), "{e}");
        let none = SceneDesc { light: Some(LightsDesc::Many(vec![])), ..desc.clone() };
        assert!(format!("{:#}", none.build(Path::new(".")).unwrap_err()).contains("at least one light"));
        let many = SceneDesc {
            light: Some(LightsDesc::Many(vec![desc.light.as_ref().unwrap().lights()[0].clone(); 17])),
            ..desc
        };
        assert!(format!("{:#}", many.build(Path::new(".")).unwrap_err()).contains("at most 16"));
    }

    #[test]
    fn unknown_fields_and_syntax_errors_are_reported() {
        let mut text = builtin::desc("paper").unwrap().to_toml();
        text = text.replacen("fov_y_deg", "fov_deg", 1);
        let e = format!("{:#}", SceneDesc::from_toml(&text, "broken.toml").unwrap_err());
        assert!(e.contains("broken.toml") && e.contains("fov_deg"), "{e}");
        let e = format!("{:#}", SceneDesc::from_toml("[camera\nposition = ", "x.toml").unwrap_err());
        assert!(e.contains("x.toml"), "{e}");
    }
}

#[cfg(test)]
mod example_file {
    use super::*;

    #[test]
    fn example_scene_file_loads() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/example.toml");
        let (desc, scene) = SceneDesc::load(&path).expect("scenes/example.toml is valid");
        assert_eq!(scene.meshes.len(), 4);
        let camera = desc.camera.expect("the example has a camera");
        assert_eq!((camera.width, camera.height), (1280, 720));
        assert!(!scene.meshes[1].triangles.is_empty() && scene.meshes.iter().all(|m| m.closed));
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/spot.toml");
        let (_, spot) = SceneDesc::load(&path).expect("scenes/spot.toml is valid");
        assert_eq!(spot.lights[0].cone(), Some(SpotCone { inner_deg: 8.0, outer_deg: 16.0 }));
        assert_eq!(spot.meshes, scene.meshes);
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/coloured.toml");
        let (_, coloured) = SceneDesc::load(&path).expect("scenes/coloured.toml is valid");
        assert_eq!(coloured.medium.sigma_s, Vec3::new(0.04, 0.06, 0.09));
        assert_eq!(coloured.meshes, builtin::paper().meshes);
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/light-plane.toml");
        let (_, in_plane) = SceneDesc::load(&path).expect("scenes/light-plane.toml is valid");
        let frame = crate::geometry::LightFrame::for_spokes(&in_plane.lights[0], in_plane.camera.position);
        assert!(frame.is_tilted(), "the camera lies in the light's plane");
    }

    #[test]
    fn the_gltf_examples_load_and_are_up_to_date() {
        let scenes = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes");
        let (_, spot) = SceneDesc::load(&scenes.join("spot.toml")).unwrap();
        // scenes/spot.gltf is exactly what `vrsm scenes --export` writes for scenes/spot.toml.
        let shipped = std::fs::read_to_string(scenes.join("spot.gltf")).unwrap();
        assert!(shipped == gltf_io::to_gltf(&spot), "scenes/spot.gltf is stale: re-export it (see spot-import.toml)");
        let (desc, gltf) = SceneDesc::load(&scenes.join("spot.gltf")).unwrap();
        assert_eq!(desc, SceneDesc::importing("spot.gltf"));
        assert_eq!(gltf.meshes.len(), spot.meshes.len());
        assert_eq!(gltf.lights[0].cone().map(|c| (c.inner_deg.round(), c.outer_deg.round())), Some((8.0, 16.0)));
        assert!(gltf.notes.is_empty(), "{:?}", gltf.notes);
        // The TOML import: the file's meshes and light, its own camera, medium and extra mesh.
        let (desc, import) = SceneDesc::load(&scenes.join("spot-import.toml")).unwrap();
        assert_eq!(desc.import.as_deref(), Some("spot.gltf"));
        assert_eq!(import.lights[0], gltf.lights[0]);
        assert_eq!(import.medium, spot.medium);
        assert_eq!(import.camera.position, Vec3::new(4.0, 1.2, 5.0));
        assert_eq!(import.meshes.len(), spot.meshes.len() + 1);
        assert_eq!(import.meshes[..spot.meshes.len()], gltf.meshes[..]);
        // Without [medium], the default one, scaled to the camera's distance from the scene.
        assert!(
            gltf.medium.is_grey() && gltf.medium.sigma_s.x > 0.01 && gltf.medium.sigma_s.x < 0.1,
            "{:?}",
            gltf.medium
        );
    }

    #[test]
    fn imports_are_checked() {
        let mut desc = SceneDesc::importing("model.obj");
        assert!(format!("{:#}", desc.build(Path::new(".")).unwrap_err()).contains("must be a glTF 2.0 file"));
        desc.import = Some("missing.glb".into());
        let e = format!("{:#}", desc.build(Path::new(".")).unwrap_err());
        assert!(e.contains("cannot read glTF file ./missing.glb"), "{e}");
        desc.import = None;
        let e = format!("{:#}", desc.build(Path::new(".")).unwrap_err());
        assert!(e.contains("[camera] is missing"), "{e}");
        let e = format!("{:#}", SceneDesc::from_toml("import = 3", "x.toml").unwrap_err());
        assert!(e.contains("x.toml") && e.contains("import"), "{e}");
    }
}
