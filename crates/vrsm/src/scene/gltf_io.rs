//! glTF 2.0 scenes: `.gltf` (buffers in files beside it or in `data:` URIs) and `.glb`.
//!
//! [`parse_gltf`] reads every triangle primitive of the default scene (or of every root node, when the file
//! names no scene) in world space, through the node hierarchy and its transforms; the first perspective
//! camera met in that traversal; and the KHR_lights_punctual lights, each placed by its node. Turning those
//! into vrsm's camera and light (a frustum around a spot cone, a frustum around the scene for a point light)
//! is [`super::SceneDesc::build`]'s job, since an override from a TOML scene may replace them.
//!
//! The JSON is parsed and validated by the `gltf` crate, then checked here as glTF 2.0 defines it, with
//! errors naming the object and field: GLB headers, node trees, unit rotations, cameras and lights. Every
//! buffer, view and accessor range is checked against what the file declares before anything is read, the
//! scene's triangles and the buffers it uses are taken from a [`LoadBudget`] before any is read, and buffers
//! nothing uses are not read. So memory is bounded by the file's declarations and the budget, and malformed
//! files are errors naming the problem, never panics.

use std::io::Read;
use std::path::Path;

use anyhow::{anyhow, bail, Context, Result};
use base64::Engine as _;
use glam::{Mat3, Mat4, Vec3};
use gltf::accessor::{DataType, Dimensions};
use gltf::mesh::Mode;

use super::mesh_io::{IndexedMesh, LoadBudget};
use super::{
    CameraDesc, Coefficient, DirectionalLightDesc, DirectionalTag, Light, LightDesc, LightsDesc, MediumDesc, Mesh,
    Scene, SpotLightDesc, MAX_IMAGE_SIDE, MAX_LIGHTS,
};

/// A perspective camera from the file, in world space.
#[derive(Clone, Debug, PartialEq)]
pub struct GltfCamera {
    pub name: String,
    pub position: Vec3,
    /// The camera's −z axis.
    pub forward: Vec3,
    /// The camera's +y axis.
    pub up: Vec3,
    pub yfov_deg: f32,
    pub aspect_ratio: Option<f32>,
    pub zfar: Option<f32>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum GltfLightKind {
    Point,
    /// Cone half-angles from the axis, in degrees.
    Spot {
        inner_deg: f32,
        outer_deg: f32,
    },
    Directional,
}

/// A KHR_lights_punctual light, placed by its node.
#[derive(Clone, Debug, PartialEq)]
pub struct GltfLight {
    pub name: String,
    pub kind: GltfLightKind,
    pub position: Vec3,
    /// The node's −z axis: where a spot or directional light shines.
    pub direction: Vec3,
    /// The node's +y axis.
    pub up: Vec3,
    /// `color · intensity` (candela for point and spot lights, lux for directional ones).
    pub intensity: Vec3,
    pub range: Option<f32>,
}

/// What a glTF file holds that vrsm renders.
#[derive(Clone, Debug, PartialEq)]
pub struct GltfScene {
    /// One mesh per triangle primitive instance, in world space, with its material's base colour as albedo.
    pub meshes: Vec<Mesh>,
    /// The first perspective camera of the traversal.
    pub camera: Option<GltfCamera>,
    /// Every light of the traversal, in order.
    pub lights: Vec<GltfLight>,
    /// What was read but not rendered (points, lines, orthographic cameras, skins), for the summary.
    pub notes: Vec<String>,
}

impl GltfScene {
    /// The axis-aligned bounds of every mesh.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        let mut lo = Vec3::splat(f32::INFINITY);
        let mut hi = Vec3::splat(f32::NEG_INFINITY);
        for v in self.meshes.iter().flat_map(|m| m.triangles.iter().flatten()) {
            lo = lo.min(*v);
            hi = hi.max(*v);
        }
        (lo, hi)
    }
}

/// Reads a `.gltf` or `.glb` file within the default [`LoadBudget`]; buffers in other files resolve against
/// the file's folder.
pub fn load_gltf(path: &Path) -> Result<GltfScene> {
    load_gltf_within(path, &mut LoadBudget::default())
}

/// [`load_gltf`], taking the scene's triangles and the buffers it reads from `budget`.
pub fn load_gltf_within(path: &Path, budget: &mut LoadBudget) -> Result<GltfScene> {
    let origin = path.display().to_string();
    let data = std::fs::read(path).with_context(|| format!("cannot read glTF file {origin}"))?;
    let base = path.parent().unwrap_or(Path::new("."));
    parse_gltf_within(&data, Some(base), &origin, budget)
}

/// Parses a glTF or GLB file's bytes within the default [`LoadBudget`]. `base_dir` resolves buffers stored in
/// other files (`None`: such a buffer is an error). `origin` names the file in errors; one ending in `.glb`
/// must be a GLB.
pub fn parse_gltf(data: &[u8], base_dir: Option<&Path>, origin: &str) -> Result<GltfScene> {
    parse_gltf_within(data, base_dir, origin, &mut LoadBudget::default())
}

/// [`parse_gltf`], taking the scene's triangles and the buffers it reads from `budget`.
pub fn parse_gltf_within(
    data: &[u8],
    base_dir: Option<&Path>,
    origin: &str,
    budget: &mut LoadBudget,
) -> Result<GltfScene> {
    let glb = origin.to_ascii_lowercase().ends_with(".glb");
    parse_inner(data, base_dir, glb, budget).with_context(|| format!("glTF file {origin}"))
}

/// Extensions vrsm reads; any other in `extensionsRequired` is refused as unsupported.
const SUPPORTED_EXTENSIONS: [&str; 2] = ["KHR_lights_punctual", "KHR_mesh_quantization"];
/// How far a rotation's length may be from 1 and still be normalised (a file's rounding); beyond it the
/// quaternion is an error, as glTF requires unit quaternions.
pub const ROTATION_TOLERANCE: f32 = 1e-3;
/// The aspect ratios vrsm renders: the image is [`IMPORTED_HEIGHT`] pixels high, at least 8 wide and at
/// most [`MAX_IMAGE_SIDE`].
const MIN_ASPECT_RATIO: f32 = 8.0 / IMPORTED_HEIGHT as f32;
const MAX_ASPECT_RATIO: f32 = MAX_IMAGE_SIDE as f32 / IMPORTED_HEIGHT as f32;

/// `kind index ('name')`, or `kind index` for an object without a name.
fn named(kind: &str, index: usize, name: Option<&str>) -> String {
    match name {
        Some(name) => format!("{kind} {index} ('{name}')"),
        None => format!("{kind} {index}"),
    }
}

/// `array[index] ('name')`: an object as a JSON path, to put a field after.
fn path(array: &str, index: usize, name: Option<&str>) -> String {
    format!("{array}[{index}]{}", name.map(|n| format!(" ('{n}')")).unwrap_or_default())
}

/// Checks a GLB's 12-byte header and chunk table (glTF 2.0, section 4.4) so that a bad one is named as such,
/// not as a JSON error.
fn check_glb(data: &[u8]) -> Result<()> {
    let word = |at: usize| data.get(at..at + 4).map(|b| u32::from_le_bytes(b.try_into().expect("4 bytes")));
    let magic = data.get(..4).unwrap_or(data);
    if magic != b"glTF" {
        bail!("GLB header: the magic is {:?}, not \"glTF\"", String::from_utf8_lossy(magic));
    }
    let (Some(version), Some(length)) = (word(4), word(8)) else {
        bail!("GLB header: the file ends within its 12-byte header ({} bytes)", data.len())
    };
    if version != 2 {
        bail!("GLB header: version {version}; vrsm reads glTF 2.0 (version 2)");
    }
    if length as usize != data.len() {
        bail!("GLB header: length says {length} bytes, but the file has {}", data.len());
    }
    let mut at = 12;
    let mut chunk = 0;
    while at < data.len() {
        let (Some(size), Some(kind)) = (word(at), data.get(at + 4..at + 8)) else {
            bail!("GLB chunk {chunk}: its header runs past the file's end");
        };
        let end = (at + 8).checked_add(size as usize).filter(|&end| end <= data.len());
        let Some(end) = end else {
            bail!("GLB chunk {chunk}: its length ({size} bytes from byte {}) runs past the file's end", at + 8);
        };
        if chunk == 0 && kind != b"JSON" {
            bail!("GLB chunk 0 is {:?}; the first chunk must be JSON", String::from_utf8_lossy(kind));
        }
        at = end;
        chunk += 1;
    }
    if chunk == 0 {
        bail!("GLB: the file has no JSON chunk");
    }
    Ok(())
}

fn parse_inner(data: &[u8], base_dir: Option<&Path>, glb: bool, budget: &mut LoadBudget) -> Result<GltfScene> {
    if glb || data.starts_with(b"glTF") {
        check_glb(data)?;
    }
    let invalid = |e: gltf::Error| anyhow!("not a valid glTF 2.0 file: {e}");
    let raw = gltf::Gltf::from_slice_without_validation(data).map_err(invalid)?;
    let mut json = raw.document.into_json();
    for (i, ext) in json.extensions_required.iter().enumerate() {
        if !SUPPORTED_EXTENSIONS.contains(&ext.as_str()) {
            bail!(
                "extensionsRequired[{i}]: the file requires {ext}, which vrsm does not support (it reads {})",
                SUPPORTED_EXTENSIONS.join(" and ")
            );
        }
    }
    let quantized = json.extensions_used.iter().any(|e| e == "KHR_mesh_quantization");
    // gltf-json 1.4 knows no KHR_mesh_quantization and would refuse it as unsupported; vrsm reads it (see
    // `positions`).
    json.extensions_required.retain(|e| e != "KHR_mesh_quantization");
    // gltf-json 1.4.1's validation indexes the accessors by each POSITION attribute before it checks that
    // index, and panics on a bad one; so that one check comes first.
    let accessors = json.accessors.len();
    for (m, mesh) in json.meshes.iter().enumerate() {
        for (p, primitive) in mesh.primitives.iter().enumerate() {
            let position = gltf::json::validation::Checked::Valid(gltf::json::mesh::Semantic::Positions);
            if let Some(index) = primitive.attributes.get(&position) {
                if index.value() >= accessors {
                    bail!(
                        "not a valid glTF 2.0 file: meshes[{m}].primitives[{p}] takes POSITION from accessor {}, \
                         but the file has {accessors}",
                        index.value()
                    );
                }
            }
        }
    }
    let document = gltf::Document::from_json(json).map_err(invalid)?;
    check_cameras(&document)?;
    check_lights(&document)?;
    let roots = check_hierarchy(&document)?;

    // Every node the scene instances, with its world transform, before any buffer is read: so the scene's
    // triangles (as the accessors declare them) are taken from the budget at once, and only the buffers
    // those triangles use are read.
    let mut instances: Vec<(gltf::Node, Mat4)> = Vec::new();
    let mut stack: Vec<(gltf::Node, Mat4)> = roots.into_iter().rev().map(|n| (n, Mat4::IDENTITY)).collect();
    let mut used = vec![false; document.buffers().len()];
    while let Some((node, parent)) = stack.pop() {
        let world = parent * local_transform(&node)?;
        if let Some(mesh) = node.mesh() {
            let mut triangles = 0u64;
            for primitive in mesh.primitives() {
                let Some(count) = declared_triangles(&primitive) else { continue };
                triangles += count;
                let accessors = primitive.get(&gltf::Semantic::Positions).into_iter().chain(primitive.indices());
                for view in accessors.filter_map(|a| a.view()) {
                    used[view.buffer().index()] = true;
                }
            }
            let what = format!(
                "{} (instancing {})",
                named("node", node.index(), node.name()),
                named("mesh", mesh.index(), mesh.name())
            );
            budget.take_triangles(triangles, &what)?;
        }
        // Children reversed onto the stack, so that they are visited in the file's order.
        for child in node.children().collect::<Vec<_>>().into_iter().rev() {
            stack.push((child, world));
        }
        instances.push((node, world));
    }
    let buffers = load_buffers(&document, raw.blob, base_dir, &used, budget)?;
    let mut out = GltfScene { meshes: Vec::new(), camera: None, lights: Vec::new(), notes: Vec::new() };
    for (node, world) in &instances {
        visit_node(node, *world, &buffers, quantized, &mut out)?;
    }
    if out.meshes.is_empty() {
        bail!("the scene has no triangles with non-zero area");
    }
    Ok(out)
}

/// The triangles a primitive's accessors declare, or `None` for points and lines.
fn declared_triangles(primitive: &gltf::Primitive) -> Option<u64> {
    let corners = match primitive.indices() {
        Some(indices) => indices.count(),
        None => primitive.get(&gltf::Semantic::Positions).map_or(0, |a| a.count()),
    } as u64;
    match primitive.mode() {
        Mode::Triangles => Some(corners / 3),
        Mode::TriangleStrip | Mode::TriangleFan => Some(corners.saturating_sub(2)),
        _ => None,
    }
}

/// A node's transform, its rotation checked: finite and of unit length within [`ROTATION_TOLERANCE`]
/// (then normalised), as glTF 2.0, section 5.25, requires.
fn local_transform(node: &gltf::Node) -> Result<Mat4> {
    let what = path("nodes", node.index(), node.name());
    let local = match node.transform() {
        gltf::scene::Transform::Matrix { matrix } => Mat4::from_cols_array_2d(&matrix),
        gltf::scene::Transform::Decomposed { translation, rotation, scale } => {
            let q = glam::Vec4::from(rotation);
            let length = q.length();
            if !q.is_finite() || (length - 1.0).abs() > ROTATION_TOLERANCE {
                bail!("{what}.rotation: {rotation:?} is not a unit quaternion (length {length}); glTF requires one");
            }
            let (t, s) = (Vec3::from(translation), Vec3::from(scale));
            if !t.is_finite() || !s.is_finite() {
                bail!("{what}: its translation or scale has a non-finite value");
            }
            Mat4::from_scale_rotation_translation(s, glam::Quat::from_vec4(q / length), t)
        }
    };
    if !local.is_finite() {
        bail!("{what}: its transform has a non-finite value");
    }
    Ok(local)
}

/// The node graph is a forest, as glTF 2.0, section 3.5.3, requires: no node is listed twice as a child or
/// has two parents, no cycle, and a scene lists only roots, each once. Returns the roots of the scene to
/// render (the default scene, else the first, else every node without a parent).
fn check_hierarchy(document: &gltf::Document) -> Result<Vec<gltf::Node<'_>>> {
    let nodes: Vec<gltf::Node> = document.nodes().collect();
    let name = |i: usize| named("node", i, nodes[i].name());
    let mut parent: Vec<Option<usize>> = vec![None; nodes.len()];
    for node in &nodes {
        let mut seen = std::collections::HashSet::new();
        for child in node.children() {
            let c = child.index();
            if !seen.insert(c) {
                bail!("{} lists {} twice among its children", name(node.index()), name(c));
            }
            if let Some(p) = parent[c] {
                bail!(
                    "{} has two parents, {} and {}: a glTF node hierarchy must be a tree",
                    name(c),
                    name(p),
                    name(node.index())
                );
            }
            parent[c] = Some(node.index());
        }
    }
    // With one parent each, a node that no parentless node reaches lies on a cycle.
    let mut reached = vec![false; nodes.len()];
    let mut stack: Vec<usize> = (0..nodes.len()).filter(|&i| parent[i].is_none()).collect();
    while let Some(i) = stack.pop() {
        reached[i] = true;
        stack.extend(nodes[i].children().map(|c| c.index()));
    }
    if let Some(start) = reached.iter().position(|r| !r) {
        let mut cycle = vec![start];
        let mut at = parent[start].expect("a node no root reaches has a parent");
        while at != start && cycle.len() <= nodes.len() {
            cycle.push(at);
            at = parent[at].expect("on the cycle");
        }
        let names: Vec<String> = cycle.iter().rev().map(|&i| name(i)).collect();
        bail!("the node hierarchy has a cycle: {} (each is its own ancestor)", names.join(" → "));
    }
    let scene = document.default_scene().or_else(|| document.scenes().next());
    let Some(scene) = scene else {
        return Ok(nodes.into_iter().filter(|n| parent[n.index()].is_none()).collect());
    };
    let mut seen = std::collections::HashSet::new();
    for node in scene.nodes() {
        let what = format!("scenes[{}].nodes", scene.index());
        if !seen.insert(node.index()) {
            bail!("{what} lists {} twice", name(node.index()));
        }
        if let Some(p) = parent[node.index()] {
            bail!("{what} lists {}, a child of {}: a scene's nodes must be roots", name(node.index()), name(p));
        }
    }
    Ok(scene.nodes().collect())
}

/// Every camera's projection, as glTF 2.0, section 5.12, defines it, and an aspect ratio vrsm can render.
fn check_cameras(document: &gltf::Document) -> Result<()> {
    for camera in document.cameras() {
        let what = path("cameras", camera.index(), camera.name());
        match camera.projection() {
            gltf::camera::Projection::Perspective(p) => {
                let field = |f: &str| format!("{what}.perspective.{f}");
                let yfov = p.yfov();
                if !(yfov.is_finite() && yfov > 0.0 && yfov < std::f32::consts::PI) {
                    bail!("{}: {yfov} must be a finite angle in (0, π) radians", field("yfov"));
                }
                let znear = p.znear();
                if !(znear.is_finite() && znear > 0.0) {
                    bail!("{}: {znear} must be a finite positive distance", field("znear"));
                }
                if let Some(zfar) = p.zfar() {
                    if !(zfar.is_finite() && zfar > znear) {
                        bail!("{}: {zfar} must be finite and greater than znear ({znear})", field("zfar"));
                    }
                }
                if let Some(ar) = p.aspect_ratio() {
                    if !(ar.is_finite() && ar > 0.0) {
                        bail!("{}: {ar} must be a finite positive number", field("aspectRatio"));
                    }
                    if !(MIN_ASPECT_RATIO..=MAX_ASPECT_RATIO).contains(&ar) {
                        bail!(
                            "{}: {ar} is outside what vrsm renders ({MIN_ASPECT_RATIO:.4} to {MAX_ASPECT_RATIO:.2}, \
                             for an image {IMPORTED_HEIGHT} pixels high)",
                            field("aspectRatio")
                        );
                    }
                }
            }
            gltf::camera::Projection::Orthographic(o) => {
                let field = |f: &str| format!("{what}.orthographic.{f}");
                for (name, v) in [("xmag", o.xmag()), ("ymag", o.ymag())] {
                    if !(v.is_finite() && v != 0.0) {
                        bail!("{}: {v} must be finite and non-zero", field(name));
                    }
                }
                let (znear, zfar) = (o.znear(), o.zfar());
                if !(znear.is_finite() && znear >= 0.0) {
                    bail!("{}: {znear} must be finite and non-negative", field("znear"));
                }
                if !(zfar.is_finite() && zfar > znear) {
                    bail!("{}: {zfar} must be finite and greater than znear ({znear})", field("zfar"));
                }
            }
        }
    }
    Ok(())
}

/// Every KHR_lights_punctual light as the extension defines it: colour in [0, 1], intensity non-negative,
/// range positive, and `0 ≤ innerConeAngle < outerConeAngle ≤ π/2`.
fn check_lights(document: &gltf::Document) -> Result<()> {
    for light in document.lights().into_iter().flatten() {
        let what = path("KHR_lights_punctual.lights", light.index(), light.name());
        let color = light.color();
        if !color.iter().all(|c| (0.0..=1.0).contains(c)) {
            bail!("{what}.color: {color:?} must be in [0, 1]");
        }
        let intensity = light.intensity();
        if !(intensity.is_finite() && intensity >= 0.0) {
            bail!("{what}.intensity: {intensity} must be finite and non-negative");
        }
        if let Some(range) = light.range() {
            if !(range.is_finite() && range > 0.0) {
                bail!("{what}.range: {range} must be a finite positive distance");
            }
        }
        if let gltf::khr_lights_punctual::Kind::Spot { inner_cone_angle: inner, outer_cone_angle: outer } = light.kind()
        {
            if !(inner.is_finite() && inner >= 0.0) {
                bail!("{what}.spot.innerConeAngle: {inner} must be at least 0");
            }
            if !(outer.is_finite() && outer > inner && outer <= std::f32::consts::FRAC_PI_2) {
                bail!(
                    "{what}.spot.outerConeAngle: {outer} must be greater than innerConeAngle ({inner}) and at most \
                     π/2"
                );
            }
        }
    }
    Ok(())
}

fn node_name(node: &gltf::Node) -> String {
    node.name().map(str::to_string).unwrap_or_else(|| format!("node {}", node.index()))
}

fn visit_node(node: &gltf::Node, world: Mat4, buffers: &[Vec<u8>], quantized: bool, out: &mut GltfScene) -> Result<()> {
    let position = world.transform_point3(Vec3::ZERO);
    let axis = |v: Vec3| world.transform_vector3(v).normalize_or_zero();
    let (forward, up) = (axis(Vec3::NEG_Z), axis(Vec3::Y));
    if let Some(camera) = node.camera() {
        match camera.projection() {
            gltf::camera::Projection::Perspective(p) if out.camera.is_none() => {
                if forward == Vec3::ZERO || up == Vec3::ZERO {
                    bail!("camera node {}: its transform is singular", node_name(node));
                }
                out.camera = Some(GltfCamera {
                    name: camera.name().map(str::to_string).unwrap_or_else(|| node_name(node)),
                    position,
                    forward,
                    up,
                    yfov_deg: p.yfov().to_degrees(),
                    aspect_ratio: p.aspect_ratio(),
                    zfar: p.zfar(),
                });
            }
            gltf::camera::Projection::Perspective(_) => {}
            gltf::camera::Projection::Orthographic(_) => {
                out.notes.push(format!("orthographic camera at {} skipped: vrsm has pinhole cameras", node_name(node)))
            }
        }
    }
    if let Some(light) = node.light() {
        if forward == Vec3::ZERO || up == Vec3::ZERO {
            bail!("light node {}: its transform is singular", node_name(node));
        }
        let kind = match light.kind() {
            gltf::khr_lights_punctual::Kind::Point => GltfLightKind::Point,
            gltf::khr_lights_punctual::Kind::Directional => GltfLightKind::Directional,
            gltf::khr_lights_punctual::Kind::Spot { inner_cone_angle, outer_cone_angle } => GltfLightKind::Spot {
                inner_deg: inner_cone_angle.to_degrees(),
                outer_deg: outer_cone_angle.to_degrees(),
            },
        };
        let color = Vec3::from(light.color());
        out.lights.push(GltfLight {
            name: light.name().map(str::to_string).unwrap_or_else(|| node_name(node)),
            kind,
            position,
            direction: forward,
            up,
            intensity: color * light.intensity(),
            range: light.range(),
        });
    }
    let Some(mesh) = node.mesh() else { return Ok(()) };
    if node.skin().is_some() {
        out.notes.push(format!("{}: the skin is ignored; the mesh is rendered in its bind pose", node_name(node)));
    }
    // A transform that mirrors reverses the winding (glTF 2.0, section 3.7.4), and closedness depends on it.
    let mirrored = Mat3::from_mat4(world).determinant() < 0.0;
    let primitives = mesh.primitives().len();
    let mesh_name = mesh.name().map(str::to_string).unwrap_or_else(|| format!("mesh {}", mesh.index()));
    for primitive in mesh.primitives() {
        let name = if primitives > 1 { format!("{mesh_name}/{}", primitive.index()) } else { mesh_name.clone() };
        let what = format!("mesh '{mesh_name}' primitive {}", primitive.index());
        let Some(triangles) = primitive_triangles(&primitive, buffers, quantized, &what)? else {
            out.notes.push(format!("{what}: {:?} primitives are not surfaces; skipped", primitive.mode()));
            continue;
        };
        let mut world_triangles: Vec<[Vec3; 3]> =
            triangles.iter().map(|t| t.map(|v| world.transform_point3(v))).collect();
        if let Some(v) = world_triangles.iter().flatten().find(|v| !v.is_finite()) {
            bail!("{what}: a vertex is not finite in world space ({v})");
        }
        world_triangles.retain(|t| (t[1] - t[0]).cross(t[2] - t[0]).length_squared() > 0.0);
        if mirrored {
            world_triangles.iter_mut().for_each(|t| t.swap(1, 2));
        }
        if world_triangles.is_empty() {
            continue;
        }
        let base = primitive.material().pbr_metallic_roughness().base_color_factor();
        let albedo = Vec3::new(base[0], base[1], base[2]);
        if !albedo.is_finite() {
            bail!("{what}: its material's baseColorFactor is not finite");
        }
        let closed = IndexedMesh::from_triangles(&world_triangles).is_closed();
        out.meshes.push(Mesh { name, triangles: world_triangles, albedo: albedo.clamp(Vec3::ZERO, Vec3::ONE), closed });
    }
    Ok(())
}

/// A primitive's triangles in its mesh's space, or `None` for points and lines.
fn primitive_triangles(
    primitive: &gltf::Primitive,
    buffers: &[Vec<u8>],
    quantized: bool,
    what: &str,
) -> Result<Option<Vec<[Vec3; 3]>>> {
    let mode = primitive.mode();
    if !matches!(mode, Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan) {
        return Ok(None);
    }
    let accessor =
        primitive.get(&gltf::Semantic::Positions).ok_or_else(|| anyhow!("{what}: it has no POSITION attribute"))?;
    let positions = positions(&accessor, buffers, quantized, what)?;
    let indices: Vec<u32> = match primitive.indices() {
        None => (0..positions.len() as u32).collect(),
        Some(acc) => {
            if acc.dimensions() != Dimensions::Scalar {
                bail!("{what}: its indices are {:?}, not SCALAR", acc.dimensions());
            }
            let read: fn(&[u8]) -> u32 = match acc.data_type() {
                DataType::U8 => |e| e[0] as u32,
                DataType::U16 => |e| u16::from_le_bytes([e[0], e[1]]) as u32,
                DataType::U32 => |e| u32::from_le_bytes([e[0], e[1], e[2], e[3]]),
                other => bail!("{what}: its indices are {other:?}; glTF allows unsigned bytes, shorts and ints"),
            };
            accessor_bytes(&acc, buffers, &format!("{what} indices"))?.iter().map(|e| read(e)).collect()
        }
    };
    if let Some(&i) = indices.iter().find(|&&i| i as usize >= positions.len()) {
        bail!("{what}: index {i} is out of range ({} vertices)", positions.len());
    }
    let vertex = |i: usize| positions[indices[i] as usize];
    let n = indices.len();
    let triangles = match mode {
        Mode::Triangles => (0..n / 3).map(|k| [vertex(3 * k), vertex(3 * k + 1), vertex(3 * k + 2)]).collect(),
        // glTF 2.0, section 3.7.2.1: strips alternate their winding, fans share the first vertex.
        Mode::TriangleStrip => (0..n.saturating_sub(2))
            .map(|i| {
                if i % 2 == 0 {
                    [vertex(i), vertex(i + 1), vertex(i + 2)]
                } else {
                    [vertex(i + 1), vertex(i), vertex(i + 2)]
                }
            })
            .collect(),
        Mode::TriangleFan => (1..n.saturating_sub(1)).map(|i| [vertex(i), vertex(i + 1), vertex(0)]).collect(),
        _ => unreachable!("filtered above"),
    };
    Ok(Some(triangles))
}

/// A POSITION accessor's vertices: float, or with KHR_mesh_quantization signed or unsigned bytes or shorts,
/// normalised or not, dequantised as the extension specifies (the node's transform then scales them).
fn positions(accessor: &gltf::Accessor, buffers: &[Vec<u8>], quantized: bool, what: &str) -> Result<Vec<Vec3>> {
    let (kind, normalized) = (accessor.data_type(), accessor.normalized());
    let field = format!("{}.componentType", path("accessors", accessor.index(), accessor.name()));
    if accessor.dimensions() != Dimensions::Vec3 {
        bail!("{what}: POSITION {field}: the accessor is {:?}; glTF positions are VEC3", accessor.dimensions());
    }
    let read: fn(&[u8]) -> f32 = match (kind, normalized) {
        (DataType::F32, false) => |e| f32::from_le_bytes(e[..4].try_into().expect("4 bytes")),
        (DataType::F32, true) => bail!("{what}: POSITION {field}: a float accessor cannot be normalized"),
        _ if !quantized => bail!(
            "{what}: POSITION {field}: {kind:?} positions need KHR_mesh_quantization, which the file does not list              in extensionsUsed"
        ),
        (DataType::U32, _) => bail!("{what}: POSITION {field}: KHR_mesh_quantization has no unsigned int positions"),
        (DataType::I8, true) => |e| (e[0] as i8 as f32 / 127.0).max(-1.0),
        (DataType::U8, true) => |e| e[0] as f32 / 255.0,
        (DataType::I16, true) => |e| (i16::from_le_bytes([e[0], e[1]]) as f32 / 32767.0).max(-1.0),
        (DataType::U16, true) => |e| u16::from_le_bytes([e[0], e[1]]) as f32 / 65535.0,
        (DataType::I8, false) => |e| e[0] as i8 as f32,
        (DataType::U8, false) => |e| e[0] as f32,
        (DataType::I16, false) => |e| i16::from_le_bytes([e[0], e[1]]) as f32,
        (DataType::U16, false) => |e| u16::from_le_bytes([e[0], e[1]]) as f32,
    };
    let size = kind.size();
    let elements = accessor_bytes(accessor, buffers, what)?;
    Ok(elements.iter().map(|e| Vec3::new(read(e), read(&e[size..]), read(&e[2 * size..]))).collect())
}

/// The bytes of each element of an accessor, after checking that all of them lie inside its view and the
/// view inside its buffer.
fn accessor_bytes<'b>(accessor: &gltf::Accessor, buffers: &'b [Vec<u8>], what: &str) -> Result<Vec<&'b [u8]>> {
    let index = path("accessors", accessor.index(), accessor.name());
    if accessor.sparse().is_some() {
        bail!("{what}: {index} is sparse, which vrsm does not read");
    }
    // Bounded by the view's length, itself bounded by its buffer's (checked below).
    let count = accessor.count();
    let element = accessor.size();
    let Some(view) = accessor.view() else {
        bail!("{what}: {index} has no bufferView (an all-zero accessor has no surface to render)");
    };
    let buffer = &buffers[view.buffer().index()];
    let view_end = view.offset().checked_add(view.length());
    if view_end.is_none_or(|end| end > buffer.len()) {
        bail!(
            "{what}: bufferView {} (offset {}, length {}) runs past its buffer's {} bytes",
            view.index(),
            view.offset(),
            view.length(),
            buffer.len()
        );
    }
    let stride = view.stride().unwrap_or(element);
    if stride < element {
        bail!("{what}: bufferView {} has byteStride {stride}, less than the {element}-byte element", view.index());
    }
    let last_end = (count.max(1) - 1)
        .checked_mul(stride)
        .and_then(|s| s.checked_add(accessor.offset()))
        .and_then(|s| s.checked_add(element));
    if count > 0 && last_end.is_none_or(|end| end > view.length()) {
        bail!(
            "{what}: {index} ({count} elements of {element} bytes, stride {stride}, offset {}) runs past \
             bufferView {}'s {} bytes",
            accessor.offset(),
            view.index(),
            view.length()
        );
    }
    let start = view.offset() + accessor.offset();
    Ok((0..count).map(|i| &buffer[start + i * stride..start + i * stride + element]).collect())
}

/// The bytes of every buffer that `used` marks, exactly its declared `byteLength`, each taken from `budget`
/// before it is read; the others are left empty, unread.
fn load_buffers(
    document: &gltf::Document,
    mut blob: Option<Vec<u8>>,
    base_dir: Option<&Path>,
    used: &[bool],
    budget: &mut LoadBudget,
) -> Result<Vec<Vec<u8>>> {
    // All of them taken first, so that a file over the budget fails before anything is read.
    for buffer in document.buffers().filter(|b| used[b.index()]) {
        budget.take_bytes(buffer.length() as u64, &path("buffers", buffer.index(), buffer.name()))?;
    }
    let mut out = Vec::new();
    for buffer in document.buffers() {
        let (index, length) = (buffer.index(), buffer.length());
        if !used[index] {
            out.push(Vec::new());
            continue;
        }
        let mut data = match buffer.source() {
            gltf::buffer::Source::Bin => {
                blob.take().ok_or_else(|| anyhow!("buffer {index} refers to the GLB binary chunk, which is missing"))?
            }
            gltf::buffer::Source::Uri(uri) if uri.starts_with("data:") => {
                let (_, payload) = uri
                    .split_once(";base64,")
                    .ok_or_else(|| anyhow!("buffer {index}: a data URI must be base64 (';base64,')"))?;
                // Decode nothing that could not fit the declared length.
                if payload.len() > length.div_ceil(3) * 4 + 4 {
                    bail!(
                        "buffer {index}: its data URI holds {} characters, more than {length} bytes need",
                        payload.len()
                    );
                }
                base64::engine::general_purpose::STANDARD
                    .decode(payload.trim_end())
                    .map_err(|e| anyhow!("buffer {index}: its data URI is not valid base64: {e}"))?
            }
            gltf::buffer::Source::Uri(uri) => {
                if uri.contains("://") {
                    bail!("buffer {index}: '{uri}' is not a relative file path (vrsm reads no network URIs)");
                }
                let dir = base_dir
                    .ok_or_else(|| anyhow!("buffer {index} is in the file '{uri}', but no folder was given"))?;
                let path = dir.join(percent_decode(uri));
                let file = std::fs::File::open(&path)
                    .with_context(|| format!("buffer {index}: cannot open {}", path.display()))?;
                // Nothing is allocated for a file shorter than the buffer it claims to hold.
                let size = file.metadata().map(|m| m.len()).unwrap_or(0);
                if size < length as u64 {
                    bail!("buffer {index} declares {length} bytes but holds {size} ({})", path.display());
                }
                let mut data = Vec::with_capacity(length);
                file.take(length as u64)
                    .read_to_end(&mut data)
                    .with_context(|| format!("buffer {index}: cannot read {}", path.display()))?;
                data
            }
        };
        if data.len() < length {
            bail!("buffer {index} declares {length} bytes but holds {}", data.len());
        }
        data.truncate(length);
        out.push(data);
    }
    Ok(out)
}

/// `%20` and friends in a relative URI (glTF URIs are RFC 3986 references).
fn percent_decode(uri: &str) -> String {
    let bytes = uri.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        let hex = |b: u8| (b as char).to_digit(16);
        if bytes[i] == b'%' && i + 2 < bytes.len() {
            if let (Some(h), Some(l)) = (hex(bytes[i + 1]), hex(bytes[i + 2])) {
                out.push((h * 16 + l) as u8);
                i += 3;
                continue;
            }
        }
        out.push(bytes[i]);
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

// ---------------------------------------------------------------------------------------------------------
// vrsm's camera, light and medium for an imported scene.

/// Image height for a glTF camera's `aspectRatio`.
const IMPORTED_HEIGHT: u32 = 1080;
/// Widest spot cone confined to a frustum (the frustum's field of view must stay below 180°).
pub const MAX_SPOT_OUTER_DEG: f32 = 88.0;
/// Narrowest inner cone: vrsm's falloff band needs `inner > 0`, glTF allows `innerConeAngle = 0`.
const MIN_SPOT_INNER_DEG: f32 = 0.01;

fn a3(v: Vec3) -> [f64; 3] {
    [v.x as f64, v.y as f64, v.z as f64]
}

/// An up vector not parallel to `forward`.
fn up_for(forward: Vec3) -> Vec3 {
    if forward.normalize_or_zero().y.abs() > 0.99 {
        Vec3::Z
    } else {
        Vec3::Y
    }
}

impl GltfScene {
    /// The centre and radius of the bounds' enclosing sphere.
    pub fn bounding_sphere(&self) -> (Vec3, f32) {
        let (lo, hi) = self.bounds();
        ((lo + hi) * 0.5, ((hi - lo).length() * 0.5).max(1e-3))
    }

    /// The file's first perspective camera, or one that frames the whole scene from above and in front.
    pub fn camera_desc(&self) -> CameraDesc {
        let (centre, radius) = self.bounding_sphere();
        match &self.camera {
            Some(c) => {
                let (width, height) = match c.aspect_ratio {
                    Some(ar) if ar.is_finite() && ar > 0.0 => {
                        let w = (IMPORTED_HEIGHT as f32 * ar).round().clamp(1.0, MAX_IMAGE_SIDE as f32) as u32;
                        (w, IMPORTED_HEIGHT)
                    }
                    _ => (1920, 1080),
                };
                // An infinite projection (no zfar) still needs somewhere for rays that hit nothing to end.
                let far = c.zfar.unwrap_or(((c.position - centre).length() + radius) * 1.5);
                CameraDesc {
                    position: a3(c.position),
                    target: a3(c.position + c.forward * radius),
                    up: a3(c.up),
                    fov_y_deg: c.yfov_deg as f64,
                    far: far as f64,
                    width,
                    height,
                }
            }
            None => {
                let fov_y_deg = 45.0f32;
                let distance = radius / (0.5 * fov_y_deg).to_radians().sin() * 1.05;
                let position = centre + Vec3::new(0.45, 0.35, 1.0).normalize() * distance;
                CameraDesc {
                    position: a3(position),
                    target: a3(centre),
                    up: [0.0, 1.0, 0.0],
                    fov_y_deg: fov_y_deg as f64,
                    far: ((distance + radius) * 1.5) as f64,
                    width: 1920,
                    height: 1080,
                }
            }
        }
    }

    /// vrsm's lights for the file: every spot, point and directional light, or, when it has none, one light
    /// placed to frame the scene. What cannot be rendered as it is (cones too wide for a frustum) is said
    /// in `notes`.
    pub fn lights_desc(&self, notes: &mut Vec<String>) -> LightsDesc {
        let mut usable: Vec<&GltfLight> = self.lights.iter().collect();
        if usable.len() > MAX_LIGHTS {
            let skipped: Vec<&str> = usable[MAX_LIGHTS..].iter().map(|l| l.name.as_str()).collect();
            notes.push(format!("vrsm renders at most {MAX_LIGHTS} lights: {} skipped", skipped.join(", ")));
            usable.truncate(MAX_LIGHTS);
        }
        let mut lights: Vec<LightDesc> = usable.iter().map(|l| self.light_desc(l, notes)).collect();
        if lights.is_empty() {
            notes.push("the file has no light: vrsm adds a point light that frames the scene".into());
            lights.push(self.framing_light());
        }
        if lights.len() == 1 {
            LightsDesc::One(lights.remove(0))
        } else {
            LightsDesc::Many(lights)
        }
    }

    /// A frustum from `position` that holds the whole bounding sphere (or 120° of it, from inside): its
    /// target, up vector, field of view, and whether `position` is inside.
    fn aimed_at_scene(&self, position: Vec3) -> (Vec3, Vec3, f32, bool) {
        let (centre, radius) = self.bounding_sphere();
        let to_centre = centre - position;
        let distance = to_centre.length();
        let inside = distance <= radius * 1.02;
        let half_deg = if inside { 60.0 } else { (radius / distance).asin().to_degrees() + 1.0 };
        let forward = if distance > 1e-6 { to_centre } else { Vec3::NEG_Y };
        (position + forward, up_for(forward), (2.0 * half_deg).min(150.0), inside)
    }

    /// The light of a file without one: a point light above and to the side that frames the scene.
    fn framing_light(&self) -> LightDesc {
        let (centre, radius) = self.bounding_sphere();
        let distance = 2.5 * radius;
        let position = centre + Vec3::new(-0.55, 0.75, 0.35).normalize() * distance;
        let (target, up, fov, _) = self.aimed_at_scene(position);
        LightDesc::Spot(SpotLightDesc {
            position: a3(position),
            target: a3(target),
            up: a3(up),
            fov_y_deg: fov as f64,
            aspect: 1.0,
            near: (distance * 1e-3) as f64,
            far: ((distance + radius) * 1.05) as f64,
            intensity: a3(Vec3::new(1.0, 0.95, 0.85) * 4.0 * distance * distance),
            cone_outer_deg: None,
            cone_inner_deg: None,
            range: None,
        })
    }

    /// vrsm's light for a light of the file. A directional light's box is fitted to the scene: centred on
    /// its bounding sphere and as wide, high and deep as the sphere's diameter (and 2 % more).
    fn light_desc(&self, light: &GltfLight, notes: &mut Vec<String>) -> LightDesc {
        let (centre, radius) = self.bounding_sphere();
        if light.kind == GltfLightKind::Directional {
            let side = (2.0 * radius * 1.02) as f64;
            let up = if light.up.cross(light.direction).length() > 1e-3 { light.up } else { up_for(light.direction) };
            return LightDesc::Directional(DirectionalLightDesc {
                kind: DirectionalTag::Directional,
                direction: a3(light.direction),
                target: a3(centre),
                up: a3(up),
                width: side,
                height: side,
                depth: side,
                irradiance: a3(light.intensity),
            });
        }
        // `range` is a sphere around the light (the light's own clip); the far plane need not reach past it.
        let fitted = ((light.position - centre).length() + radius) * 1.05;
        // (A range that is not positive keeps the fitted far plane, so that validation names `range`.)
        let far = match light.range {
            Some(range) if range > 0.0 => range.min(fitted),
            _ => fitted,
        };
        let (target, up, fov, cone) = match light.kind {
            GltfLightKind::Spot { inner_deg, outer_deg } => {
                let mut outer = outer_deg;
                if outer > MAX_SPOT_OUTER_DEG {
                    notes.push(format!(
                        "spot light '{}': its {outer_deg:.1}° cone is narrowed to {MAX_SPOT_OUTER_DEG}° to fit a frustum",
                        light.name
                    ));
                    outer = MAX_SPOT_OUTER_DEG;
                }
                // Not `clamp`: a file's outer angle may be 0 or negative, which the light's validation reports.
                let inner = inner_deg.max(MIN_SPOT_INNER_DEG).min(outer);
                // The square frustum's inscribed circle is the cone; a degree more keeps its edge inside.
                let fov = (2.0 * outer + 1.0).min(179.0);
                let up =
                    if light.up.cross(light.direction).length() > 1e-3 { light.up } else { up_for(light.direction) };
                (light.position + light.direction, up, fov, Some((inner as f64, outer as f64)))
            }
            _ => {
                let (target, up, fov, inside) = self.aimed_at_scene(light.position);
                if inside {
                    notes.push(format!(
                        "point light '{}' is inside the scene's bounds: vrsm confines it to a {fov}° frustum towards their centre",
                        light.name
                    ));
                }
                (target, up, fov, None)
            }
        };
        LightDesc::Spot(SpotLightDesc {
            position: a3(light.position),
            target: a3(target),
            up: a3(up),
            fov_y_deg: fov as f64,
            aspect: 1.0,
            near: (far * 1e-3) as f64,
            far: far as f64,
            intensity: a3(light.intensity),
            cone_outer_deg: cone.map(|c| c.1),
            cone_inner_deg: cone.map(|c| c.0),
            range: light.range.map(f64::from),
        })
    }

    /// The default medium of an imported scene, seen from `camera`: scattering optical depth 0.6 and
    /// absorption 0.1 over the camera's distance to the scene's centre (as the paper stage's σ_s = 0.06
    /// and σ_a = 0.01 over about 10 units), forward scattering `g = 0.3`. The distance, not the bounds,
    /// sets the scale, so that a large ground plane does not thin the medium out; it is at least a quarter
    /// of the bounds' radius, for a camera inside the scene.
    pub fn default_medium(&self, camera: Vec3) -> MediumDesc {
        let (centre, radius) = self.bounding_sphere();
        let distance = (camera - centre).length().max(0.25 * radius) as f64;
        MediumDesc { sigma_s: Coefficient::Grey(0.6 / distance), sigma_a: Coefficient::Grey(0.1 / distance), g: 0.3 }
    }
}

// ---------------------------------------------------------------------------------------------------------
// Export: a built scene as glTF 2.0, so that it opens in modelling tools and other renderers.

/// glTF's component type and target codes (glTF 2.0, section 5.1.3 and 5.11.4).
const FLOAT: u32 = 5126;
const UNSIGNED_INT: u32 = 5125;
const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;
/// The narrowest falloff band exported, in radians: a cone with a hard edge is written with its inner angle
/// this much inside the outer one.
pub const EXPORTED_CONE_FALLOFF: f32 = 1e-5;

/// The scene's document and its one buffer. Each mesh becomes a node with one triangle primitive (welded
/// positions, `u32` indices) and a material whose base colour is the albedo; the camera and the light get a
/// node each. A light with a cone is a KHR_lights_punctual spot light with the same cone; a light without
/// one becomes the cone inscribed in its frustum (glTF has no frustum lights), with a hard edge: its inner angle
/// [`EXPORTED_CONE_FALLOFF`] inside the outer one, since the extension requires inner < outer. The medium has no
/// glTF counterpart and is not written.
fn document(scene: &Scene, buffer_uri: Option<String>) -> (serde_json::Value, Vec<u8>) {
    use serde_json::json;
    let mut bin: Vec<u8> = Vec::new();
    let (mut views, mut accessors, mut meshes, mut materials, mut nodes) = (vec![], vec![], vec![], vec![], vec![]);
    for mesh in &scene.meshes {
        let indexed = IndexedMesh::from_triangles(&mesh.triangles);
        let (lo, hi) = indexed
            .positions
            .iter()
            .fold((Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)), |(lo, hi), p| (lo.min(*p), hi.max(*p)));
        let position_offset = bin.len();
        bin.extend(indexed.positions.iter().flat_map(|p| p.to_array()).flat_map(f32::to_le_bytes));
        let index_offset = bin.len();
        bin.extend(indexed.faces.iter().flatten().flat_map(|i| i.to_le_bytes()));
        let views_before = views.len();
        views.push(json!({"buffer": 0, "byteOffset": position_offset, "byteLength": index_offset - position_offset,
                          "target": ARRAY_BUFFER}));
        views.push(json!({"buffer": 0, "byteOffset": index_offset, "byteLength": bin.len() - index_offset,
                          "target": ELEMENT_ARRAY_BUFFER}));
        accessors.push(json!({"bufferView": views_before, "componentType": FLOAT, "count": indexed.positions.len(),
                              "type": "VEC3", "min": lo.to_array(), "max": hi.to_array()}));
        accessors.push(json!({"bufferView": views_before + 1, "componentType": UNSIGNED_INT,
                              "count": indexed.faces.len() * 3, "type": "SCALAR"}));
        materials.push(json!({"name": mesh.name, "pbrMetallicRoughness": {
            "baseColorFactor": [mesh.albedo.x, mesh.albedo.y, mesh.albedo.z, 1.0], "metallicFactor": 0.0}}));
        meshes.push(json!({"name": mesh.name, "primitives": [{"attributes": {"POSITION": accessors.len() - 2},
            "indices": accessors.len() - 1, "material": materials.len() - 1}]}));
        nodes.push(json!({"name": mesh.name, "mesh": meshes.len() - 1}));
    }
    // A node looking down its −z axis with +y up, as glTF's cameras and lights do.
    let looking = |position: Vec3, target: Vec3, up: Vec3| {
        let forward = (target - position).normalize();
        let right = forward.cross(up).normalize();
        let up = right.cross(forward);
        Mat4::from_cols(right.extend(0.0), up.extend(0.0), (-forward).extend(0.0), position.extend(1.0))
            .to_cols_array()
            .to_vec()
    };
    let c = &scene.camera;
    nodes.push(json!({"name": "camera", "camera": 0, "matrix": looking(c.position, c.target, c.up)}));
    let camera = json!({"type": "perspective", "perspective": {"yfov": c.fov_y_deg.to_radians(),
        "aspectRatio": c.width as f32 / c.height as f32, "znear": 0.01f32.min(c.far * 1e-3), "zfar": c.far}});
    let mut lights = Vec::new();
    for (k, l) in scene.lights.iter().enumerate() {
        let name = if scene.lights.len() == 1 { "light".to_string() } else { format!("light {k}") };
        let peak = l.emission().max_element().max(f32::MIN_POSITIVE);
        let colour = (l.emission() / peak).to_array();
        let pose = l.pose();
        nodes.push(json!({"name": name, "matrix": looking(pose.position, pose.target, pose.up),
                          "extensions": {"KHR_lights_punctual": {"light": k}}}));
        let spot = match l {
            // KHR_lights_punctual has no box: an import fits one to the scene.
            Light::Directional(_) => {
                lights.push(json!({"name": name, "type": "directional", "color": colour, "intensity": peak}));
                continue;
            }
            Light::Spot(spot) => spot,
        };
        let (inner, outer) = match spot.cone {
            Some(cone) => (cone.inner_deg.to_radians(), cone.outer_deg.to_radians()),
            None => {
                let half = (0.5 * spot.fov_y_deg).to_radians().tan();
                let inscribed = half.min(half * spot.aspect).atan();
                (inscribed, inscribed)
            }
        };
        // KHR_lights_punctual requires inner < outer; vrsm's hard edge (inner = outer) keeps a sliver of falloff.
        let inner = inner.min(outer - EXPORTED_CONE_FALLOFF).max(0.0);
        lights.push(json!({"name": name, "type": "spot", "color": colour, "intensity": peak,
            // glTF has no far plane: a light without a range is bounded by a sphere of its far distance.
            "range": spot.range.unwrap_or(spot.far), "spot": {"innerConeAngle": inner, "outerConeAngle": outer}}));
    }
    let mut buffer = json!({"byteLength": bin.len()});
    if let Some(uri) = buffer_uri {
        buffer["uri"] = json!(uri);
    }
    let doc = json!({
        "asset": {"version": "2.0", "generator": concat!("vrsm ", env!("CARGO_PKG_VERSION"))},
        "extensionsUsed": ["KHR_lights_punctual"],
        "extensions": {"KHR_lights_punctual": {"lights": lights}},
        "scene": 0,
        "scenes": [{"nodes": (0..nodes.len()).collect::<Vec<_>>()}],
        "nodes": nodes, "meshes": meshes, "materials": materials, "cameras": [camera],
        "accessors": accessors, "bufferViews": views, "buffers": [buffer],
    });
    (doc, bin)
}

/// What a glTF export of `light` does not keep, if anything (`vrsm scenes --export` says so).
pub fn export_loss(light: &Light) -> Option<&'static str> {
    match light {
        // KHR_lights_punctual has no box.
        Light::Directional(_) => Some("a directional light's box is not kept (an import fits one to the scene)"),
        Light::Spot(_) => None,
    }
}

/// The scene as a `.gltf` file, its buffer embedded as a base64 `data:` URI.
pub fn to_gltf(scene: &Scene) -> String {
    let (_, bin) = document(scene, None);
    let uri =
        format!("data:application/octet-stream;base64,{}", base64::engine::general_purpose::STANDARD.encode(&bin));
    let (doc, _) = document(scene, Some(uri));
    serde_json::to_string_pretty(&doc).expect("a JSON value always serialises")
}

/// The scene as a `.glb` file: the JSON chunk, then the binary chunk (glTF 2.0, section 4.4).
pub fn to_glb(scene: &Scene) -> Vec<u8> {
    let (doc, mut bin) = document(scene, None);
    let mut json = serde_json::to_vec(&doc).expect("a JSON value always serialises");
    json.resize(json.len().next_multiple_of(4), b' ');
    bin.resize(bin.len().next_multiple_of(4), 0);
    let total = 12 + 8 + json.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    for (chunk, kind) in [(&json, b"JSON"), (&bin, b"BIN\0")] {
        out.extend_from_slice(&(chunk.len() as u32).to_le_bytes());
        out.extend_from_slice(kind);
        out.extend_from_slice(chunk);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{builtin, SceneDesc};

    fn spot_stage() -> Scene {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/spot.toml");
        SceneDesc::load(&path).expect("scenes/spot.toml is valid").1
    }

    fn same_triangles(a: &Mesh, b: &Mesh) {
        assert_eq!(a.triangles.len(), b.triangles.len(), "{}", a.name);
        for (s, t) in a.triangles.iter().zip(&b.triangles) {
            for (p, q) in s.iter().zip(t) {
                assert!((*p - *q).length() < 1e-5, "{}: {p} against {q}", a.name);
            }
        }
    }

    /// A `.gltf` whose JSON is `json` with `"BUFFER"` replaced by a data URI of `bin`.
    fn gltf_with(json: &str, bin: &[u8]) -> Vec<u8> {
        let uri =
            format!("data:application/octet-stream;base64,{}", base64::engine::general_purpose::STANDARD.encode(bin));
        json.replace("BUFFER", &uri).into_bytes()
    }

    /// Positions of a unit triangle then u16 indices `0 1 2`, and a JSON for one mesh instanced by `nodes`.
    fn triangle_file(nodes: &str, mode: u32, indices: &[u16], positions: &[[f32; 3]]) -> Vec<u8> {
        let mut bin: Vec<u8> = positions.iter().flatten().flat_map(|f| f.to_le_bytes()).collect();
        let index_offset = bin.len();
        bin.extend(indices.iter().flat_map(|i| i.to_le_bytes()));
        let (lo, hi) = (
            [0, 1, 2].map(|k| positions.iter().map(|p| p[k]).fold(f32::INFINITY, f32::min)),
            [0, 1, 2].map(|k| positions.iter().map(|p| p[k]).fold(f32::NEG_INFINITY, f32::max)),
        );
        let json = format!(
            r#"{{"asset": {{"version": "2.0"}}, "scene": 0, "scenes": [{{"nodes": [0]}}], "nodes": {nodes},
            "meshes": [{{"primitives": [{{"attributes": {{"POSITION": 0}}, "indices": 1, "mode": {mode}}}]}}],
            "accessors": [{{"bufferView": 0, "componentType": 5126, "count": {}, "type": "VEC3", "min": {lo:?},
                            "max": {hi:?}}},
                          {{"bufferView": 1, "componentType": 5123, "count": {}, "type": "SCALAR"}}],
            "bufferViews": [{{"buffer": 0, "byteOffset": 0, "byteLength": {index_offset}}},
                            {{"buffer": 0, "byteOffset": {index_offset}, "byteLength": {}}}],
            "buffers": [{{"byteLength": {}, "uri": "BUFFER"}}]}}"#,
            positions.len(),
            indices.len(),
            bin.len() - index_offset,
            bin.len()
        );
        gltf_with(&json, &bin)
    }

    const TRIANGLE: [[f32; 3]; 3] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];

    fn err(data: &[u8]) -> String {
        format!("{:#}", parse_gltf(data, None, "bad.gltf").expect_err(&String::from_utf8_lossy(data)))
    }

    #[test]
    fn exported_scenes_import_as_they_were() {
        let scene = spot_stage();
        let text = to_gltf(&scene);
        for (what, data) in [("gltf", text.into_bytes()), ("glb", to_glb(&scene))] {
            let back = parse_gltf(&data, None, what).unwrap();
            assert_eq!(back.meshes.len(), scene.meshes.len(), "{what}");
            for (a, b) in scene.meshes.iter().zip(&back.meshes) {
                same_triangles(a, b);
                assert_eq!((&a.name, a.albedo, a.closed), (&b.name, b.albedo, b.closed), "{what}");
            }
            let desc = back.camera_desc();
            let c = &scene.camera;
            assert!((v3(desc.position) - c.position).length() < 1e-5);
            let forward = (v3(desc.target) - v3(desc.position)).normalize();
            assert!(forward.dot((c.target - c.position).normalize()) > 1.0 - 1e-6);
            assert!(((desc.fov_y_deg as f32) - c.fov_y_deg).abs() < 1e-4);
            // 16:9 at the imported height.
            assert_eq!((desc.width, desc.height), (1920, 1080));
            let mut notes = Vec::new();
            let lights = back.lights_desc(&mut notes);
            let l = lights.lights()[0].as_spot().expect("a spot light");
            assert!(notes.is_empty(), "{notes:?}");
            assert!((l.cone_inner_deg.unwrap() as f32 - 8.0).abs() < 1e-4);
            assert!((l.cone_outer_deg.unwrap() as f32 - 16.0).abs() < 1e-4);
            let spot = scene.lights[0].as_spot().expect("the scene's light is a spot light");
            assert!((v3(l.intensity) - spot.intensity).length() < 1e-3);
            assert!((v3(l.position) - spot.pose.position).length() < 1e-5);
            assert!((l.far as f32 - spot.far).abs() < 1e-4);
        }
    }

    fn v3(a: [f64; 3]) -> Vec3 {
        super::super::v3(a)
    }

    #[test]
    fn a_light_without_a_cone_exports_as_the_cone_inscribed_in_its_frustum() {
        let scene = builtin::paper();
        let back = parse_gltf(to_gltf(&scene).as_bytes(), None, "paper.gltf").unwrap();
        let lights = back.lights_desc(&mut Vec::new());
        let l = lights.lights()[0].as_spot().expect("a spot light");
        let half = scene.lights[0].as_spot().expect("the paper's light is a spot light").fov_y_deg as f64 / 2.0;
        assert!((l.cone_outer_deg.unwrap() - half).abs() < 1e-3 && (l.cone_inner_deg.unwrap() - half).abs() < 1e-3);
        // The frustum around the cone holds it, with a degree to spare.
        assert!((l.fov_y_deg - (2.0 * half + 1.0)).abs() < 1e-3);
    }

    #[test]
    fn node_transforms_compose_and_mirrors_keep_the_winding() {
        // A parent translated by +10 x with a child scaled by −1 in x and rotated 90° about z: a mirror.
        let s = std::f32::consts::FRAC_1_SQRT_2;
        let nodes = format!(
            r#"[{{"translation": [10, 0, 0], "children": [1]}},
               {{"scale": [-1, 1, 1], "rotation": [0, 0, {s}, {s}], "mesh": 0}}]"#
        );
        let scene = parse_gltf(&triangle_file(&nodes, 4, &[0, 1, 2], &TRIANGLE), None, "t.gltf").unwrap();
        let t = scene.meshes[0].triangles[0];
        // Rz(90°)·S(−1,1,1): (1,0,0) → (−1,0,0) → (0,−1,0); (0,1,0) → (0,1,0) → (−1,0,0); then +10 x.
        let expected = [Vec3::new(10.0, 0.0, 0.0), Vec3::new(9.0, 0.0, 0.0), Vec3::new(10.0, -1.0, 0.0)];
        // The mirror swaps the last two vertices, so the normal keeps pointing where the file meant.
        for (p, q) in t.iter().zip(expected) {
            assert!((*p - q).length() < 1e-5, "{t:?}");
        }
    }

    #[test]
    fn strips_and_fans_are_triangulated_as_the_spec_says() {
        let quad = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]];
        let strip = parse_gltf(&triangle_file("[{\"mesh\": 0}]", 5, &[0, 1, 2, 3], &quad), None, "s").unwrap();
        let fan = parse_gltf(&triangle_file("[{\"mesh\": 0}]", 6, &[0, 1, 3, 2], &quad), None, "f").unwrap();
        for scene in [strip, fan] {
            let tris = &scene.meshes[0].triangles;
            assert_eq!(tris.len(), 2);
            // Both triangles face +z: the strip's alternate winding is undone.
            for t in tris {
                assert!((t[1] - t[0]).cross(t[2] - t[0]).z > 0.0, "{tris:?}");
            }
        }
        let points = triangle_file("[{\"mesh\": 0}]", 0, &[0, 1, 2], &TRIANGLE);
        assert!(err(&points).contains("no triangles"));
    }

    #[test]
    fn buffers_in_files_beside_the_gltf_are_read() {
        let dir = tempfile::tempdir().unwrap();
        let bin: Vec<u8> = TRIANGLE.iter().flatten().flat_map(|f| f.to_le_bytes()).collect();
        std::fs::write(dir.path().join("tri angle.bin"), &bin).unwrap();
        let json = String::from(
            r#"{"asset": {"version": "2.0"}, "nodes": [{"mesh": 0}],
            "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
            "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                           "min": [0, 0, 0], "max": [1, 1, 0]}],
            "bufferViews": [{"buffer": 0, "byteLength": 36}],
            "buffers": [{"byteLength": 36, "uri": "tri%20angle.bin"}]}"#,
        );
        let path = dir.path().join("t.gltf");
        std::fs::write(&path, &json).unwrap();
        let scene = load_gltf(&path).unwrap();
        assert_eq!(scene.meshes[0].triangles.len(), 1);
        // No scene in the file: the root nodes are used. No camera and no light: vrsm frames the scene.
        assert!(scene.camera.is_none() && scene.lights.is_empty());
        let mut notes = Vec::new();
        let lights = scene.lights_desc(&mut notes);
        let light = lights.lights()[0].as_spot().expect("a point light");
        assert!(notes[0].contains("no light"), "{notes:?}");
        let desc = SceneDesc::importing("t.gltf");
        let built = desc.build(dir.path()).unwrap();
        assert_eq!(built.lights[0].pose().position, v3(light.position));
        assert!(built.warnings().iter().any(|w| w.contains("no light")));
        // The file is shorter than it says.
        std::fs::write(dir.path().join("tri angle.bin"), &bin[..30]).unwrap();
        let e = format!("{:#}", load_gltf(&path).unwrap_err());
        assert!(e.contains("declares 36 bytes but holds 30") && e.contains("t.gltf"), "{e}");
        let e = err(json.as_bytes());
        assert!(e.contains("no folder"), "{e}");
    }

    #[test]
    fn lights_are_placed_by_their_nodes_and_the_rest_is_noted() {
        let nodes = r#"[{"mesh": 0, "children": [1, 2, 3]},
            {"translation": [0, 5, 0], "rotation": [-0.7071068, 0, 0, 0.7071068],
             "extensions": {"KHR_lights_punctual": {"light": 0}}},
            {"extensions": {"KHR_lights_punctual": {"light": 1}}},
            {"translation": [0, 0, 5], "extensions": {"KHR_lights_punctual": {"light": 2}}}]"#;
        let mut data = String::from_utf8(triangle_file(nodes, 4, &[0, 1, 2], &TRIANGLE)).unwrap();
        data = data.replacen(
            r#""asset": {"version": "2.0"},"#,
            r#""asset": {"version": "2.0"}, "extensionsUsed": ["KHR_lights_punctual"],
            "extensions": {"KHR_lights_punctual": {"lights": [
                {"name": "lamp", "type": "spot", "color": [1, 0.5, 0.25], "intensity": 8,
                 "spot": {"outerConeAngle": 0.5}},
                {"name": "sun", "type": "directional"},
                {"name": "bulb", "type": "point"}]}},"#,
            1,
        );
        let scene = parse_gltf(data.as_bytes(), None, "l.gltf").unwrap();
        assert_eq!(scene.lights.len(), 3);
        let lamp = &scene.lights[0];
        // Rotated −90° about x, the node's −z axis points down.
        assert!((lamp.position - Vec3::new(0.0, 5.0, 0.0)).length() < 1e-5);
        assert!((lamp.direction - Vec3::NEG_Y).length() < 1e-5, "{}", lamp.direction);
        assert_eq!(lamp.intensity, Vec3::new(8.0, 4.0, 2.0));
        let mut notes = Vec::new();
        let lights = scene.lights_desc(&mut notes);
        // The spot, the directional and the point light.
        assert_eq!(lights.lights().len(), 3);
        let l = lights.lights()[0].as_spot().expect("a spot light");
        assert!((l.cone_outer_deg.unwrap() - 0.5f64.to_degrees()).abs() < 1e-3);
        assert_eq!(l.cone_inner_deg, Some(MIN_SPOT_INNER_DEG as f64), "glTF's default inner angle is 0");
        // The sun's node has no rotation: it shines along −z, through a box fitted to the scene's bounds.
        let LightDesc::Directional(sun) = &lights.lights()[1] else { panic!("the sun is directional") };
        let (centre, radius) = scene.bounding_sphere();
        assert!((v3(sun.direction) - Vec3::NEG_Z).length() < 1e-5 && (v3(sun.target) - centre).length() < 1e-5);
        assert!(sun.width >= 2.0 * radius as f64 && sun.depth == sun.width && sun.height == sun.width);
        assert_eq!(sun.irradiance, [1.0; 3]);
        let bulb = lights.lights()[2].as_spot().expect("a point light");
        assert!(bulb.cone_outer_deg.is_none() && (v3(bulb.position) - Vec3::new(0.0, 0.0, 5.0)).length() < 1e-5);
        assert!(notes.is_empty(), "{notes:?}");
    }

    #[test]
    fn malformed_files_name_the_problem() {
        let good = triangle_file("[{\"mesh\": 0}]", 4, &[0, 1, 2], &TRIANGLE);
        assert!(parse_gltf(&good, None, "good.gltf").is_ok());
        let text = String::from_utf8(good.clone()).unwrap();
        let with = |from: &str, to: &str| {
            assert!(text.contains(from), "{from}");
            text.replacen(from, to, 1).into_bytes()
        };
        assert!(err(b"{ not json").contains("not a valid glTF"));
        assert!(err(b"{ not json").contains("bad.gltf"));
        // An accessor longer than its view, a view beyond its buffer, an index past the vertices.
        assert!(err(&with("\"count\": 3,", "\"count\": 4,")).contains("runs past bufferView 0"));
        assert!(err(&with("\"byteLength\": 6}", "\"byteLength\": 10}")).contains("runs past its buffer"));
        let bad_index = triangle_file("[{\"mesh\": 0}]", 4, &[0, 1, 7], &TRIANGLE);
        assert!(err(&bad_index).contains("index 7 is out of range"));
        // A buffer that declares more than its data URI holds, or far less.
        assert!(err(&with("\"byteLength\": 42,", "\"byteLength\": 48,")).contains("declares 48 bytes but holds 42"));
        assert!(err(&with("\"byteLength\": 42,", "\"byteLength\": 4,")).contains("more than 4 bytes need"));
        assert!(err(&with("\"byteLength\": 42,", "\"byteLength\": 4000000000000,")).contains("at most"));
        // Unsupported encodings.
        assert!(err(&with("\"componentType\": 5126", "\"componentType\": 5123")).contains("need KHR_mesh_quantization"));
        assert!(
            err(&with("\"nodes\": [{\"mesh\": 0}]", "\"nodes\": [{\"mesh\": 0, \"children\": [0]}]")).contains("cycle")
        );
        assert!(err(&with("\"nodes\": [{\"mesh\": 0}]", "\"nodes\": [{\"mesh\": 3}]")).contains("not a valid glTF"));
        let huge = triangle_file(
            "[{\"mesh\": 0, \"scale\": [1e30, 1, 1]}]",
            4,
            &[0, 1, 2],
            &[[0.0, 0.0, 0.0], [1e30, 0.0, 0.0], [0.0, 1.0, 0.0]],
        );
        assert!(err(&huge).contains("not finite in world space"));
        assert!(err(&with("\"uri\": \"data:", "\"uri\": \"https://example.invalid/x.bin#")).contains("network"));
    }

    /// The one-triangle file with `extra` (top-level members, each followed by a comma) after its asset.
    fn file_with(nodes: &str, extra: &str) -> Vec<u8> {
        let text = String::from_utf8(triangle_file(nodes, 4, &[0, 1, 2], &TRIANGLE)).unwrap();
        let asset = r#""asset": {"version": "2.0"},"#;
        text.replacen(asset, &format!("{asset} {extra}"), 1).into_bytes()
    }

    /// The one-triangle file with one light (its JSON) on a node of its own.
    fn light_file(light: &str) -> Vec<u8> {
        file_with(
            r#"[{"mesh": 0, "children": [1]}, {"translation": [0, 0, 5], "extensions": {"KHR_lights_punctual": {"light": 0}}}]"#,
            &format!(
                r#""extensionsUsed": ["KHR_lights_punctual"], "extensions": {{"KHR_lights_punctual": {{"lights": [{light}]}}}},"#
            ),
        )
    }

    /// The one-triangle file with one perspective camera (its JSON) on a node of its own.
    fn camera_file(perspective: &str) -> Vec<u8> {
        file_with(
            r#"[{"mesh": 0, "children": [1]}, {"translation": [0, 0, 5], "camera": 0}]"#,
            &format!(r#""cameras": [{{"name": "eye", "type": "perspective", "perspective": {{{perspective}}}}}],"#),
        )
    }

    fn assert_err(data: &[u8], needles: &[&str]) {
        let e = err(data);
        for needle in needles {
            assert!(e.contains(needle), "'{needle}' not in: {e}");
        }
        assert!(e.contains("bad.gltf"), "the file is not named: {e}");
    }

    #[test]
    fn invalid_files_name_the_object_and_the_field() {
        // Rotations: zero, not unit, not finite.
        let rotated = |q: &str| file_with(&format!(r#"[{{"name": "arm", "mesh": 0, "rotation": {q}}}]"#), "");
        assert_err(&rotated("[0, 0, 0, 0]"), &["nodes[0] ('arm').rotation", "not a unit quaternion"]);
        assert_err(&rotated("[0, 0, 0, 2]"), &["nodes[0] ('arm').rotation", "length 2"]);
        assert_err(&rotated("[0, 0, 0, 1e39]"), &["nodes[0] ('arm').rotation"]);
        // Spot cones: inner > outer, inner = outer, inner < 0, outer > π/2; range and intensity.
        let spot = |inner: f32, outer: f32| {
            light_file(&format!(
                r#"{{"name": "lamp", "type": "spot", "spot": {{"innerConeAngle": {inner}, "outerConeAngle": {outer}}}}}"#
            ))
        };
        let lamp = "KHR_lights_punctual.lights[0] ('lamp').spot";
        assert_err(&spot(0.5, 0.4), &[&format!("{lamp}.outerConeAngle"), "greater than innerConeAngle"]);
        assert_err(&spot(0.4, 0.4), &[&format!("{lamp}.outerConeAngle")]);
        assert_err(&spot(-0.1, 0.4), &[&format!("{lamp}.innerConeAngle"), "at least 0"]);
        assert_err(&spot(0.1, 1.6), &[&format!("{lamp}.outerConeAngle"), "π/2"]);
        assert_err(&spot(0.1, -0.4), &[&format!("{lamp}.outerConeAngle")]);
        assert!(parse_gltf(&spot(0.0, std::f32::consts::FRAC_PI_2), None, "ok.gltf").is_ok());
        assert_err(
            &light_file(r#"{"type": "point", "range": 0}"#),
            &["KHR_lights_punctual.lights[0].range", "positive"],
        );
        assert_err(&light_file(r#"{"type": "point", "intensity": -1}"#), &["lights[0].intensity"]);
        assert_err(&light_file(r#"{"type": "point", "color": [2, 0, 0]}"#), &["lights[0].color"]);
        // Cameras: aspect ratios that overflow or that vrsm cannot render, zfar before znear.
        let eye = "cameras[0] ('eye').perspective";
        assert_err(
            &camera_file(r#""yfov": 0.8, "znear": 0.1, "aspectRatio": 1e39"#),
            &[&format!("{eye}.aspectRatio"), "finite positive"],
        );
        assert_err(
            &camera_file(r#""yfov": 0.8, "znear": 0.1, "aspectRatio": 1e-4"#),
            &[&format!("{eye}.aspectRatio"), "outside what vrsm renders"],
        );
        assert_err(
            &camera_file(r#""yfov": 0.8, "znear": 1, "zfar": 0.5"#),
            &[&format!("{eye}.zfar"), "greater than znear"],
        );
        assert_err(&camera_file(r#""yfov": 0.8, "znear": 0"#), &[&format!("{eye}.znear")]);
        assert_err(&camera_file(r#""yfov": 4, "znear": 0.1"#), &[&format!("{eye}.yfov")]);
        // Node graphs that are not trees.
        assert_err(
            &file_with(r#"[{"name": "a", "children": [1, 1]}, {"name": "b", "mesh": 0}]"#, ""),
            &["node 0 ('a') lists node 1 ('b') twice"],
        );
        assert_err(
            &file_with(r#"[{"children": [1, 2]}, {"children": [3]}, {"children": [3]}, {"mesh": 0}]"#, ""),
            &["node 3 has two parents, node 1 and node 2"],
        );
        assert_err(
            &file_with(r#"[{"mesh": 0}, {"name": "x", "children": [2]}, {"name": "y", "children": [1]}]"#, ""),
            &["cycle", "node 1 ('x')", "node 2 ('y')"],
        );
        // A scene that lists a child, or a root twice.
        let text = String::from_utf8(file_with(r#"[{"mesh": 0, "children": [1]}, {"mesh": 0}]"#, "")).unwrap();
        assert_err(
            &text.replacen(r#""nodes": [0]"#, r#""nodes": [0, 1]"#, 1).into_bytes(),
            &["scenes[0].nodes", "child of node 0"],
        );
        assert_err(
            &text.replacen(r#""nodes": [0]"#, r#""nodes": [0, 0]"#, 1).into_bytes(),
            &["scenes[0].nodes lists node 0 twice"],
        );
        // An extension vrsm lacks is unsupported, not invalid.
        let required = file_with(
            r#"[{"mesh": 0}]"#,
            r#""extensionsUsed": ["EXT_meshopt_compression"], "extensionsRequired": ["EXT_meshopt_compression"],"#,
        );
        let e = err(&required);
        assert!(
            e.contains("extensionsRequired[0]") && e.contains("EXT_meshopt_compression, which vrsm does not support"),
            "{e}"
        );
        assert!(!e.contains("not a valid"), "{e}");
    }

    #[test]
    fn glb_headers_are_checked() {
        let glb = to_glb(&spot_stage());
        assert!(parse_gltf(&glb, None, "ok.glb").is_ok());
        let e = |data: &[u8]| format!("{:#}", parse_gltf(data, None, "bad.glb").unwrap_err());
        let mut bad = glb.clone();
        bad[..4].copy_from_slice(b"gLTF");
        assert!(e(&bad).contains("GLB header: the magic is \"gLTF\"") && e(&bad).contains("bad.glb"), "{}", e(&bad));
        let mut bad = glb.clone();
        bad[4] = 1;
        assert!(e(&bad).contains("GLB header: version 1"), "{}", e(&bad));
        let mut bad = glb.clone();
        bad.extend_from_slice(&[0; 4]);
        assert!(e(&bad).contains("GLB header: length says"), "{}", e(&bad));
        assert!(e(&glb[..8]).contains("within its 12-byte header"));
        let mut bad = glb.clone();
        bad[12] = 0xff;
        bad[13] = 0xff;
        assert!(e(&bad).contains("GLB chunk 0"), "{}", e(&bad));
        // A text file named .glb is not taken for JSON.
        assert!(e(to_gltf(&spot_stage()).as_bytes()).contains("GLB header: the magic is \"{"));
    }

    /// One triangle, quantised: each position's three components of `component_type`, padded to a 4-byte
    /// stride, as KHR_mesh_quantization requires of vertex attributes, and normals of normalised bytes.
    fn quantized_file(
        component_type: u32,
        normalized: bool,
        values: &[[i32; 3]; 3],
        scale: f32,
        listed: bool,
    ) -> Vec<u8> {
        let size: usize = match component_type {
            5120 | 5121 => 1,
            _ => 2,
        };
        let stride = (3 * size).next_multiple_of(4);
        let mut bin = Vec::new();
        for v in values {
            for &c in v {
                bin.extend_from_slice(&(c as i16).to_le_bytes()[..size]);
            }
            bin.resize(bin.len().next_multiple_of(4), 0);
        }
        let positions = bin.len();
        bin.extend_from_slice(&[0, 0, 127, 0].repeat(3));
        let lo = [0, 1, 2].map(|k| values.iter().map(|v| v[k]).min().unwrap());
        let hi = [0, 1, 2].map(|k| values.iter().map(|v| v[k]).max().unwrap());
        let ext = if listed {
            r#""extensionsUsed": ["KHR_mesh_quantization"], "extensionsRequired": ["KHR_mesh_quantization"],"#
        } else {
            ""
        };
        let json = format!(
            r#"{{"asset": {{"version": "2.0"}}, {ext} "scene": 0, "scenes": [{{"nodes": [0]}}],
            "nodes": [{{"mesh": 0, "scale": [{scale}, {scale}, {scale}]}}],
            "meshes": [{{"primitives": [{{"attributes": {{"POSITION": 0, "NORMAL": 1}}}}]}}],
            "accessors": [{{"bufferView": 0, "componentType": {component_type}, "normalized": {normalized},
                           "count": 3, "type": "VEC3", "min": {lo:?}, "max": {hi:?}}},
                          {{"bufferView": 1, "componentType": 5120, "normalized": true, "count": 3,
                           "type": "VEC3"}}],
            "bufferViews": [{{"buffer": 0, "byteLength": {positions}, "byteStride": {stride}, "target": 34962}},
                            {{"buffer": 0, "byteOffset": {positions}, "byteLength": 12, "byteStride": 4,
                             "target": 34962}}],
            "buffers": [{{"byteLength": {}, "uri": "BUFFER"}}]}}"#,
            bin.len()
        );
        gltf_with(&json, &bin)
    }

    #[test]
    fn what_the_spec_allows_loads_like_its_plain_equivalent() {
        // KHR_mesh_quantization: each integer type, normalised or not, against float positions that are the
        // dequantised values, under the same node scale.
        for (component_type, divisor, values) in [
            (5120, 127.0, [[0, 0, 0], [-100, 0, 0], [0, 127, -127]]),
            (5121, 255.0, [[0, 0, 0], [200, 0, 0], [0, 255, 9]]),
            (5122, 32767.0, [[0, 0, 0], [-30000, 0, 0], [0, 32767, -32767]]),
            (5123, 65535.0, [[0, 0, 0], [60000, 0, 0], [0, 65535, 7]]),
        ] {
            for normalized in [true, false] {
                let scale = if normalized { 3.0 } else { 0.01 };
                let q = parse_gltf(&quantized_file(component_type, normalized, &values, scale, true), None, "q.gltf")
                    .unwrap_or_else(|e| panic!("{component_type} {normalized}: {e:#}"));
                let float: Vec<[f32; 3]> = values
                    .iter()
                    .map(|v| v.map(|c| if normalized { (c as f32 / divisor).max(-1.0) } else { c as f32 }))
                    .collect();
                let nodes = format!(r#"[{{"mesh": 0, "scale": [{scale}, {scale}, {scale}]}}]"#);
                let plain = parse_gltf(&triangle_file(&nodes, 4, &[0, 1, 2], &float), None, "f.gltf").unwrap();
                same_triangles(&plain.meshes[0], &q.meshes[0]);
            }
            let unlisted = quantized_file(component_type, true, &values, 1.0, false);
            assert!(err(&unlisted).contains("need KHR_mesh_quantization"), "{}", err(&unlisted));
        }
        // `extras` of every JSON type, on the asset, a node, a mesh and the root.
        for extras in ["5", "\"text\"", "[1, 2]", "null", "true", "{\"a\": [1]}"] {
            let text = String::from_utf8(file_with(&format!(r#"[{{"mesh": 0, "extras": {extras}}}]"#), "")).unwrap();
            let text = text
                .replacen(r#""version": "2.0""#, &format!(r#""version": "2.0", "extras": {extras}"#), 1)
                .replacen(r#""primitives""#, &format!(r#""extras": {extras}, "primitives""#), 1)
                .replacen(r#""scene": 0"#, &format!(r#""extras": {extras}, "scene": 0"#), 1);
            let scene = parse_gltf(text.as_bytes(), None, "x.gltf").unwrap_or_else(|e| panic!("{extras}: {e:#}"));
            assert_eq!(scene.meshes[0].triangles.len(), 1);
        }
        // A rotation a little off unit length is normalised: it places the triangle as the exact one does.
        let s = std::f32::consts::FRAC_1_SQRT_2;
        let rotated = |q: [f32; 4]| {
            let nodes = format!(r#"[{{"mesh": 0, "rotation": {q:?}}}]"#);
            parse_gltf(&triangle_file(&nodes, 4, &[0, 1, 2], &TRIANGLE), None, "r.gltf").unwrap()
        };
        let near = 1.0 + 0.5 * ROTATION_TOLERANCE;
        same_triangles(&rotated([0.0, 0.0, s, s]).meshes[0], &rotated([0.0, 0.0, s * near, s * near]).meshes[0]);
    }

    #[test]
    fn the_budget_bounds_what_is_read() {
        // Eight 1 GiB buffers that nothing uses are not read: their files need not even exist.
        let text = String::from_utf8(file_with(r#"[{"mesh": 0}]"#, "")).unwrap();
        let unused = (0..8).map(|i| format!(r#", {{"byteLength": 1073741824, "uri": "missing{i}.bin"}}"#));
        let text = text.replacen("\"}]}", &format!("\"}}{}]}}", unused.collect::<String>()), 1);
        let mut budget = LoadBudget::default();
        let scene = parse_gltf_within(text.as_bytes(), None, "unused.gltf", &mut budget).unwrap();
        assert_eq!((scene.meshes.len(), budget.used()), (1, (1, 42)));
        // One more triangle than the budget: refused before any buffer is read, naming the node and mesh.
        let instanced = file_with(r#"[{"name": "a", "mesh": 0, "children": [1]}, {"name": "b", "mesh": 0}]"#, "");
        let e = format!(
            "{:#}",
            parse_gltf_within(&instanced, None, "i.gltf", &mut LoadBudget::new(1, 1 << 20)).unwrap_err()
        );
        assert!(
            e.contains("node 1 ('b') (instancing mesh 0) asks for 1 triangles") && e.contains("--max-triangles"),
            "{e}"
        );
        let e =
            format!("{:#}", parse_gltf_within(&instanced, None, "i.gltf", &mut LoadBudget::new(10, 41)).unwrap_err());
        assert!(e.contains("buffers[0] asks for 42 bytes") && e.contains("--load-budget-mib"), "{e}");
    }

    /// The new checks and readers meet extreme numbers without a panic: every run of digits in quantised,
    /// lit and camera files is replaced, one at a time, by a value from the edges of each type.
    #[test]
    fn quantised_lit_and_camera_files_survive_extreme_numbers() {
        let values = [[0, 0, 0], [-100, 0, 0], [0, 127, -127]];
        let seeds = [
            quantized_file(5120, true, &values, 3.0, true),
            quantized_file(5123, false, &values.map(|v| v.map(i32::abs)), 0.01, true),
            light_file(r#"{"type": "spot", "range": 9, "spot": {"innerConeAngle": 0.1, "outerConeAngle": 0.5}}"#),
            camera_file(r#""yfov": 0.8, "znear": 0.1, "zfar": 100, "aspectRatio": 1.5"#),
        ];
        let extremes = ["0", "-1", "1e39", "-1e39", "4294967295", "65535", "128", "3"];
        let mut cases = 0;
        for seed in &seeds {
            let text = String::from_utf8_lossy(seed);
            // The JSON only: the base64 payload's digits are not numbers.
            let json_end = text.find("data:").unwrap_or(text.len());
            let mut start = 0;
            while let Some(offset) = text[start..json_end].find(|c: char| c.is_ascii_digit()) {
                let begin = start + offset;
                let end = begin + text[begin..].find(|c: char| !c.is_ascii_digit()).unwrap_or(0);
                for value in extremes {
                    let data = format!("{}{value}{}", &text[..begin], &text[end..]);
                    let result = std::panic::catch_unwind(|| parse_gltf(data.as_bytes(), None, "x.gltf"));
                    let scene = result.unwrap_or_else(|_| panic!("panicked on {data}"));
                    if let Ok(scene) = scene {
                        assert!(scene.meshes.iter().flat_map(|m| m.triangles.iter().flatten()).all(|v| v.is_finite()));
                    }
                    cases += 1;
                }
                start = end.max(begin + 1);
            }
        }
        assert!(cases > 500, "{cases} cases");
    }
}
