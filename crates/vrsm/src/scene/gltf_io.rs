//! glTF 2.0 scenes: `.gltf` (buffers in files beside it or in `data:` URIs) and `.glb`.
//!
//! [`parse_gltf`] reads every triangle primitive of the default scene (or of every root node, when the file
//! names no scene) in world space, through the node hierarchy and its transforms; the first perspective
//! camera met in that traversal; and the KHR_lights_punctual lights, each placed by its node. Turning those
//! into vrsm's camera and light (a frustum around a spot cone, a frustum around the scene for a point light)
//! is [`super::SceneDesc::build`]'s job, since an override from a TOML scene may replace them.
//!
//! The JSON is parsed and validated by the `gltf` crate. Every buffer, view and accessor range is checked
//! here, against what the file declares, before anything is read: a buffer is read no further than its
//! declared `byteLength` (at most [`MAX_BUFFER_BYTES`]), a `data:` URI is decoded only if its text fits the
//! declared length, and an accessor whose elements do not fit its view is an error naming it. So memory is
//! bounded by the file's declarations, and malformed files are errors naming the problem, never panics.

use std::io::Read;
use std::path::Path;

use anyhow::{anyhow, bail, Context, Result};
use base64::Engine as _;
use glam::{Mat3, Mat4, Vec3};
use gltf::accessor::{DataType, Dimensions};
use gltf::mesh::Mode;

use super::mesh_io::{IndexedMesh, MAX_ELEMENTS};
use super::{
    CameraDesc, Coefficient, DirectionalLightDesc, DirectionalTag, LightDesc, LightsDesc, MediumDesc, Mesh, Scene,
    SpotLightDesc, MAX_IMAGE_SIDE, MAX_LIGHTS,
};

/// Largest `byteLength` accepted for one buffer.
pub const MAX_BUFFER_BYTES: usize = 1 << 30;
/// Deepest node hierarchy accepted (a deeper one is almost certainly a cycle or a corrupt file).
pub const MAX_NODE_DEPTH: usize = 1024;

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

/// Reads a `.gltf` or `.glb` file; buffers in other files resolve against the file's folder.
pub fn load_gltf(path: &Path) -> Result<GltfScene> {
    let origin = path.display().to_string();
    let data = std::fs::read(path).with_context(|| format!("cannot read glTF file {origin}"))?;
    let base = path.parent().unwrap_or(Path::new("."));
    parse_gltf(&data, Some(base), &origin)
}

/// Parses a glTF or GLB file's bytes. `base_dir` resolves buffers stored in other files (`None`: such a
/// buffer is an error). `origin` names the file in errors.
pub fn parse_gltf(data: &[u8], base_dir: Option<&Path>, origin: &str) -> Result<GltfScene> {
    parse_inner(data, base_dir).with_context(|| format!("glTF file {origin}"))
}

fn parse_inner(data: &[u8], base_dir: Option<&Path>) -> Result<GltfScene> {
    let invalid = |e: gltf::Error| anyhow!("not a valid glTF 2.0 file: {e}");
    let raw = gltf::Gltf::from_slice_without_validation(data).map_err(invalid)?;
    let json = raw.document.into_json();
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
    let buffers = load_buffers(&document, raw.blob, base_dir)?;
    let gltf = gltf::Gltf { document, blob: None };
    let mut out = GltfScene { meshes: Vec::new(), camera: None, lights: Vec::new(), notes: Vec::new() };

    let roots: Vec<gltf::Node> = match gltf.document.default_scene().or_else(|| gltf.document.scenes().next()) {
        Some(scene) => scene.nodes().collect(),
        None => {
            // No scene: every node that is nobody's child is a root.
            let mut is_child = vec![false; gltf.document.nodes().len()];
            for node in gltf.document.nodes() {
                for child in node.children() {
                    is_child[child.index()] = true;
                }
            }
            gltf.document.nodes().filter(|n| !is_child[n.index()]).collect()
        }
    };
    // Depth-first, with each node's ancestors on the stack so that a cycle is an error, not a hang.
    let mut stack: Vec<(gltf::Node, Mat4, Vec<usize>)> =
        roots.into_iter().rev().map(|n| (n, Mat4::IDENTITY, Vec::new())).collect();
    let mut visits = 0usize;
    while let Some((node, parent, mut path)) = stack.pop() {
        if path.contains(&node.index()) {
            bail!("node {} is its own ancestor: the node hierarchy has a cycle", node.index());
        }
        if path.len() >= MAX_NODE_DEPTH {
            bail!("the node hierarchy is deeper than {MAX_NODE_DEPTH} levels");
        }
        visits += 1;
        if visits > MAX_ELEMENTS {
            bail!("the scene instantiates more than {MAX_ELEMENTS} nodes");
        }
        let local = Mat4::from_cols_array_2d(&node.transform().matrix());
        if !local.is_finite() {
            bail!("node {}: its transform has a non-finite value", node.index());
        }
        let world = parent * local;
        visit_node(&node, world, &buffers, &mut out)?;
        path.push(node.index());
        for child in node.children().collect::<Vec<_>>().into_iter().rev() {
            stack.push((child, world, path.clone()));
        }
    }
    if out.meshes.is_empty() {
        bail!("the scene has no triangles with non-zero area");
    }
    Ok(out)
}

fn node_name(node: &gltf::Node) -> String {
    node.name().map(str::to_string).unwrap_or_else(|| format!("node {}", node.index()))
}

fn visit_node(node: &gltf::Node, world: Mat4, buffers: &[Vec<u8>], out: &mut GltfScene) -> Result<()> {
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
        let Some(triangles) = primitive_triangles(&primitive, buffers, &what)? else {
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
fn primitive_triangles(primitive: &gltf::Primitive, buffers: &[Vec<u8>], what: &str) -> Result<Option<Vec<[Vec3; 3]>>> {
    let mode = primitive.mode();
    if !matches!(mode, Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan) {
        return Ok(None);
    }
    let accessor =
        primitive.get(&gltf::Semantic::Positions).ok_or_else(|| anyhow!("{what}: it has no POSITION attribute"))?;
    if (accessor.data_type(), accessor.dimensions()) != (DataType::F32, Dimensions::Vec3) || accessor.normalized() {
        bail!(
            "{what}: POSITION is {:?} {:?}; vrsm reads float VEC3 positions (no KHR_mesh_quantization)",
            accessor.dimensions(),
            accessor.data_type()
        );
    }
    let bytes = accessor_bytes(&accessor, buffers, what)?;
    let positions: Vec<Vec3> = bytes
        .iter()
        .map(|e| {
            let f = |i: usize| f32::from_le_bytes(e[4 * i..4 * i + 4].try_into().expect("12-byte element"));
            Vec3::new(f(0), f(1), f(2))
        })
        .collect();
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

/// The bytes of each element of an accessor, after checking that all of them lie inside its view and the
/// view inside its buffer.
fn accessor_bytes<'b>(accessor: &gltf::Accessor, buffers: &'b [Vec<u8>], what: &str) -> Result<Vec<&'b [u8]>> {
    let index = accessor.index();
    if accessor.sparse().is_some() {
        bail!("{what}: accessor {index} is sparse, which vrsm does not read");
    }
    let count = accessor.count();
    if count > MAX_ELEMENTS {
        bail!("{what}: accessor {index} declares {count} elements (at most {MAX_ELEMENTS})");
    }
    let element = accessor.size();
    let Some(view) = accessor.view() else {
        bail!("{what}: accessor {index} has no bufferView (an all-zero accessor has no surface to render)");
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
            "{what}: accessor {index} ({count} elements of {element} bytes, stride {stride}, offset {}) runs past \
             bufferView {}'s {} bytes",
            accessor.offset(),
            view.index(),
            view.length()
        );
    }
    let start = view.offset() + accessor.offset();
    Ok((0..count).map(|i| &buffer[start + i * stride..start + i * stride + element]).collect())
}

/// Every buffer's bytes, exactly its declared `byteLength`.
fn load_buffers(document: &gltf::Document, mut blob: Option<Vec<u8>>, base_dir: Option<&Path>) -> Result<Vec<Vec<u8>>> {
    let mut out = Vec::new();
    for buffer in document.buffers() {
        let (index, length) = (buffer.index(), buffer.length());
        if length > MAX_BUFFER_BYTES {
            bail!("buffer {index} declares {length} bytes (at most {MAX_BUFFER_BYTES})");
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

/// The scene's document and its one buffer. Each mesh becomes a node with one triangle primitive (welded
/// positions, `u32` indices) and a material whose base colour is the albedo; the camera and the light get a
/// node each. A light with a cone is a KHR_lights_punctual spot light with the same cone; a light without
/// one becomes the hard-edged cone inscribed in its frustum (glTF has no frustum lights). The medium has no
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
        let peak = l.intensity.max_element().max(f32::MIN_POSITIVE);
        if l.is_directional() {
            // KHR_lights_punctual has no box: an import fits one to the scene.
            lights.push(json!({"name": name, "type": "directional", "color": (l.intensity / peak).to_array(),
                "intensity": peak}));
            nodes.push(json!({"name": name, "matrix": looking(l.position, l.target, l.up),
                              "extensions": {"KHR_lights_punctual": {"light": k}}}));
            continue;
        }
        let (inner, outer) = match l.cone {
            Some(cone) => (cone.inner_deg, cone.outer_deg),
            None => {
                let half = (0.5 * l.fov_y_deg).to_radians().tan();
                let inscribed = half.min(half * l.aspect).atan().to_degrees();
                (inscribed, inscribed)
            }
        };
        lights.push(json!({"name": name, "type": "spot", "color": (l.intensity / peak).to_array(), "intensity": peak,
            "range": l.range.unwrap_or(l.far), "spot": {"innerConeAngle": inner.to_radians(), "outerConeAngle": outer.to_radians()}}));
        nodes.push(json!({"name": name, "matrix": looking(l.position, l.target, l.up),
                          "extensions": {"KHR_lights_punctual": {"light": k}}}));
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
            assert_eq!((l.cone_inner_deg.unwrap() as f32 - 8.0).abs() < 1e-4, true);
            assert_eq!((l.cone_outer_deg.unwrap() as f32 - 16.0).abs() < 1e-4, true);
            assert!((v3(l.intensity) - scene.lights[0].intensity).length() < 1e-3);
            assert!((v3(l.position) - scene.lights[0].position).length() < 1e-5);
            assert!((l.far as f32 - scene.lights[0].far).abs() < 1e-4);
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
        let half = scene.lights[0].fov_y_deg as f64 / 2.0;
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
        let json = format!(
            r#"{{"asset": {{"version": "2.0"}}, "nodes": [{{"mesh": 0}}],
            "meshes": [{{"primitives": [{{"attributes": {{"POSITION": 0}}}}]}}],
            "accessors": [{{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                           "min": [0, 0, 0], "max": [1, 1, 0]}}],
            "bufferViews": [{{"buffer": 0, "byteLength": 36}}],
            "buffers": [{{"byteLength": 36, "uri": "tri%20angle.bin"}}]}}"#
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
        assert_eq!(built.lights[0].position, v3(light.position));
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
        assert!(err(&with("\"componentType\": 5126", "\"componentType\": 5123")).contains("float VEC3"));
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
}
