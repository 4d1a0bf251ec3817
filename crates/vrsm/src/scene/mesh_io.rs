//! Triangle meshes from OBJ and PLY files (ASCII or binary PLY; either optionally gzipped).
//!
//! Every loader returns an [`IndexedMesh`] that has been checked: finite coordinates, indices in range, at
//! least one non-degenerate triangle. Malformed input of any kind is an error naming the file, never a panic.
//! A PLY file is streamed (gzip included) and read no further than its header declares: an ASCII entry
//! longer than its element's properties can be fails at once, naming the element and the entry. An OBJ file
//! is streamed too, and counted before it is stored. Both take what they hold from a [`LoadBudget`].

use std::collections::HashMap;
use std::io::{BufRead, BufReader, Cursor};
use std::path::Path;

use anyhow::{anyhow, bail, Context, Result};
use glam::Vec3;
use ply_rs::parser::Parser;
use ply_rs::ply::{DefaultElement, Property, PropertyAccess};

/// Bytes charged to the [`LoadBudget`] for each entry of a PLY element vrsm does not use, per property (what
/// the parser keeps of it, roughly).
const PLY_OTHER_ENTRY_BYTES: u64 = 32;

#[derive(Clone, Debug, Default, PartialEq)]
pub struct IndexedMesh {
    pub positions: Vec<Vec3>,
    pub faces: Vec<[u32; 3]>,
}

impl IndexedMesh {
    /// Welds a triangle soup by exact vertex position.
    pub fn from_triangles(tris: &[[Vec3; 3]]) -> Self {
        let mut index: HashMap<[u32; 3], u32> = HashMap::new();
        let mut mesh = IndexedMesh::default();
        for t in tris {
            let face = t.map(|v| {
                *index.entry(v.to_array().map(f32::to_bits)).or_insert_with(|| {
                    mesh.positions.push(v);
                    mesh.positions.len() as u32 - 1
                })
            });
            mesh.faces.push(face);
        }
        mesh
    }

    /// Closed and consistently oriented: every edge is used exactly twice, once in each direction.
    pub fn is_closed(&self) -> bool {
        let mut directed: HashMap<(u32, u32), u32> = HashMap::with_capacity(self.faces.len() * 3);
        for f in &self.faces {
            for (a, b) in [(f[0], f[1]), (f[1], f[2]), (f[2], f[0])] {
                *directed.entry((a, b)).or_default() += 1;
            }
        }
        !directed.is_empty() && directed.iter().all(|(&(a, b), &n)| n == 1 && directed.get(&(b, a)) == Some(&1))
    }

    /// The non-degenerate triangles as vertex triples.
    pub fn triangles(&self) -> Vec<[Vec3; 3]> {
        self.faces
            .iter()
            .map(|f| f.map(|i| self.positions[i as usize]))
            .filter(|t| (t[1] - t[0]).cross(t[2] - t[0]).length_squared() > 0.0)
            .collect()
    }

    fn check(self, origin: &str) -> Result<Self> {
        if let Some(i) = self.positions.iter().position(|p| !p.is_finite()) {
            bail!("{origin}: vertex {i} has a non-finite coordinate {}", self.positions[i]);
        }
        let n = self.positions.len() as u32;
        if let Some(i) = self.faces.iter().position(|f| f.iter().any(|&v| v >= n)) {
            bail!("{origin}: face {i} refers to vertex {:?}, but the file has {n} vertices", self.faces[i]);
        }
        if self.triangles().is_empty() {
            bail!("{origin}: the mesh has no triangles with non-zero area");
        }
        Ok(self)
    }
}

/// What loading one scene may take, over all its files together: triangles instanced and bytes of geometry
/// read (glTF buffers, and 12 bytes per OBJ or PLY vertex). A file that would take more fails before it is
/// read further, naming the budget and what asked for more; [`Default`] is 20 million triangles and 1 GiB,
/// and `vrsm --max-triangles N --load-budget-mib M` raises it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LoadBudget {
    pub max_triangles: u64,
    pub max_bytes: u64,
    triangles: u64,
    bytes: u64,
}

impl Default for LoadBudget {
    fn default() -> Self {
        Self::new(Self::DEFAULT_TRIANGLES, Self::DEFAULT_MIB << 20)
    }
}

impl LoadBudget {
    pub const DEFAULT_TRIANGLES: u64 = 20_000_000;
    pub const DEFAULT_MIB: u64 = 1024;

    pub fn new(max_triangles: u64, max_bytes: u64) -> Self {
        Self { max_triangles, max_bytes, triangles: 0, bytes: 0 }
    }

    /// Triangles and bytes taken so far.
    pub fn used(&self) -> (u64, u64) {
        (self.triangles, self.bytes)
    }

    /// Takes `n` triangles for `what`, or fails naming it and the budget.
    pub fn take_triangles(&mut self, n: u64, what: &str) -> Result<()> {
        match self.triangles.checked_add(n) {
            Some(total) if total <= self.max_triangles => {
                self.triangles = total;
                Ok(())
            }
            _ => bail!(
                "{what} asks for {n} triangles, more than the load budget has left ({} of at most {} triangles \
                 taken; raise it with --max-triangles or LoadBudget::max_triangles)",
                self.triangles,
                self.max_triangles
            ),
        }
    }

    /// Takes `n` bytes for `what`, or fails naming it and the budget.
    pub fn take_bytes(&mut self, n: u64, what: &str) -> Result<()> {
        match self.bytes.checked_add(n) {
            Some(total) if total <= self.max_bytes => {
                self.bytes = total;
                Ok(())
            }
            _ => bail!(
                "{what} asks for {n} bytes, more than the load budget has left ({} of at most {} bytes taken; \
                 raise it with --load-budget-mib or LoadBudget::max_bytes)",
                self.bytes,
                self.max_bytes
            ),
        }
    }
}

/// Loads an OBJ or PLY mesh, gzipped or not (chosen by extension: `.obj`, `.ply`, optionally `.gz`), within
/// the default [`LoadBudget`].
pub fn load_mesh(path: &Path) -> Result<IndexedMesh> {
    load_mesh_within(path, &mut LoadBudget::default())
}

/// A mesh file opened as a stream, gunzipped when it starts with gzip's magic.
fn open_stream(path: &Path, origin: &str) -> Result<Box<dyn BufRead>> {
    let file = BufReader::new(std::fs::File::open(path).with_context(|| format!("cannot read mesh file {origin}"))?);
    gunzipped(file, origin)
}

/// `reader`, gunzipped when it starts with gzip's magic.
fn gunzipped<'a>(mut reader: impl BufRead + 'a, origin: &str) -> Result<Box<dyn BufRead + 'a>> {
    let gzipped =
        reader.fill_buf().with_context(|| format!("cannot read mesh file {origin}"))?.starts_with(&[0x1f, 0x8b]);
    Ok(if gzipped {
        Box::new(BufReader::with_capacity(1 << 16, flate2::bufread::MultiGzDecoder::new(reader)))
    } else {
        Box::new(reader)
    })
}

/// [`load_mesh`], taking what the mesh needs from `budget`. Both formats are streamed (gzip included), so
/// that memory is bounded by the budget, never by what a file inflates to.
pub fn load_mesh_within(path: &Path, budget: &mut LoadBudget) -> Result<IndexedMesh> {
    let origin = path.display().to_string();
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or_default();
    read_mesh(name, &origin, budget, || open_stream(path, &origin))
}

/// A mesh file's bytes (a page's dropped file): OBJ or PLY by `name`'s extension, optionally `.gz`, within
/// `budget`, as [`load_mesh_within`] reads a path.
pub fn parse_mesh_within(name: &str, data: &[u8], budget: &mut LoadBudget) -> Result<IndexedMesh> {
    read_mesh(name, name, budget, || gunzipped(data, name))
}

/// The mesh in the file `name` (whose extension gives its format), read from the streams `open` gives.
fn read_mesh<'a>(
    name: &str,
    origin: &str,
    budget: &mut LoadBudget,
    open: impl Fn() -> Result<Box<dyn BufRead + 'a>>,
) -> Result<IndexedMesh> {
    let name = name.to_ascii_lowercase();
    let stem = name.strip_suffix(".gz").unwrap_or(&name);
    if stem.ends_with(".ply") {
        // Read no more than the header declares (see `LineLimit`).
        parse_ply_within(open()?, origin, budget)
    } else if stem.ends_with(".obj") {
        // An OBJ declares nothing: a first pass counts what it holds against the budget in constant memory,
        // the second reads it into buffers of exactly that size.
        let counts = count_obj(open()?, origin, budget)?;
        read_obj(open()?, origin, counts)
    } else {
        bail!("{origin}: unknown mesh format (expected .obj, .ply, .obj.gz or .ply.gz)")
    }
}

pub fn parse_obj(data: &[u8], origin: &str) -> Result<IndexedMesh> {
    parse_obj_within(data, origin, &mut LoadBudget::default())
}

pub fn parse_obj_within(data: &[u8], origin: &str, budget: &mut LoadBudget) -> Result<IndexedMesh> {
    let counts = count_obj(data, origin, budget)?;
    read_obj(data, origin, counts)
}

/// Longest OBJ line accepted (a polygon of a few thousand corners with texture and normal indices).
const MAX_OBJ_LINE: usize = 1 << 16;

/// Reads the next line into `line` (without its end), at most [`MAX_OBJ_LINE`] bytes; `false` at the end.
fn next_line(reader: &mut impl BufRead, line: &mut Vec<u8>, number: usize, origin: &str) -> Result<bool> {
    line.clear();
    loop {
        let available = reader.fill_buf().with_context(|| format!("{origin}: cannot read line {number}"))?;
        if available.is_empty() {
            return Ok(!line.is_empty());
        }
        let (take, done) = match available.iter().position(|&b| b == b'\n') {
            Some(end) => (end, true),
            None => (available.len(), false),
        };
        if line.len() + take > MAX_OBJ_LINE {
            bail!("{origin}: line {number} is longer than {MAX_OBJ_LINE} bytes");
        }
        line.extend_from_slice(&available[..take]);
        reader.consume(take + done as usize);
        if done {
            if line.last() == Some(&b'\r') {
                line.pop();
            }
            return Ok(true);
        }
    }
}

/// The vertices and triangles an OBJ file holds.
#[derive(Clone, Copy, Debug)]
struct ObjCounts {
    vertices: usize,
    triangles: usize,
}

/// Whether an OBJ byte separates tokens: spaces, tabs and every other control character (one cheap test,
/// shared by both passes so that they count alike).
fn is_space(b: &u8) -> bool {
    *b <= b' '
}

/// A line's keyword and the rest.
fn obj_keyword(line: &[u8]) -> (&[u8], &[u8]) {
    let start = line.iter().position(|b| !is_space(b)).unwrap_or(line.len());
    let line = &line[start..];
    let end = line.iter().position(is_space).unwrap_or(line.len());
    (&line[..end], &line[end..])
}

/// The tokens of the rest of a line.
fn obj_tokens(rest: &[u8]) -> impl Iterator<Item = &[u8]> {
    rest.split(is_space).filter(|t| !t.is_empty())
}

/// The vertices (0 or 1) and triangles an OBJ line adds.
#[inline]
fn obj_line_counts(line: &[u8]) -> (usize, usize) {
    // The common lines, `v x y z` and `f a b c`, without the general split.
    let (keyword, rest) = match line {
        [b'v', s, ..] if is_space(s) => (b'v', &[][..]),
        [b'f', s, rest @ ..] if is_space(s) => (b'f', rest),
        _ => match obj_keyword(line) {
            (b"v", _) => (b'v', &[][..]),
            (b"f", rest) => (b'f', rest),
            _ => (0, &[][..]),
        },
    };
    match keyword {
        b'v' => (1, 0),
        b'f' => {
            // Corners: where a token starts.
            let mut corners = 0;
            let mut gap = true;
            for b in rest {
                let space = is_space(b);
                corners += (gap && !space) as usize;
                gap = space;
            }
            (0, corners.saturating_sub(2))
        }
        _ => (0, 0),
    }
}

/// Counts the vertices and triangles of an OBJ stream, failing as soon as they exceed the budget. It looks
/// at each line in the reader's buffer where it lies (a line split across two buffers excepted), since this
/// pass is what a file of a hundred million faces costs before it is refused.
fn count_obj(mut reader: impl BufRead, origin: &str, budget: &mut LoadBudget) -> Result<ObjCounts> {
    let (max_triangles, max_bytes) = (budget.max_triangles - budget.triangles, budget.max_bytes - budget.bytes);
    let mut counts = ObjCounts { vertices: 0, triangles: 0 };
    let mut number = 0;
    let mut count = |line: &[u8], number: usize, budget: &mut LoadBudget| -> Result<()> {
        let (vertices, triangles) = obj_line_counts(line);
        counts.vertices += vertices;
        counts.triangles += triangles;
        if counts.vertices as u64 * 12 > max_bytes {
            budget.take_bytes(counts.vertices as u64 * 12, &format!("{origin}, by line {number},"))?;
        }
        if counts.triangles as u64 > max_triangles {
            budget.take_triangles(counts.triangles as u64, &format!("{origin}, by line {number},"))?;
        }
        Ok(())
    };
    // The start of a line that the reader's buffer ended within.
    let mut carry: Vec<u8> = Vec::new();
    loop {
        let chunk = reader.fill_buf().with_context(|| format!("{origin}: cannot read line {}", number + 1))?;
        if chunk.is_empty() {
            break;
        }
        let length = chunk.len();
        let mut rest = chunk;
        while let Some(end) = rest.iter().position(|&b| b == b'\n') {
            number += 1;
            if carry.is_empty() {
                count(&rest[..end], number, budget)?;
            } else {
                carry.extend_from_slice(&rest[..end]);
                count(&carry, number, budget)?;
                carry.clear();
            }
            rest = &rest[end + 1..];
        }
        if carry.len() + rest.len() > MAX_OBJ_LINE {
            bail!("{origin}: line {} is longer than {MAX_OBJ_LINE} bytes", number + 1);
        }
        carry.extend_from_slice(rest);
        reader.consume(length);
    }
    if !carry.is_empty() {
        count(&carry, number + 1, budget)?;
    }
    if counts.vertices > u32::MAX as usize {
        bail!("{origin}: {} vertices is more than 32-bit indices address", counts.vertices);
    }
    budget.take_triangles(counts.triangles as u64, origin)?;
    budget.take_bytes(counts.vertices as u64 * 12, origin)?;
    Ok(counts)
}

/// Reads the `v` and `f` lines of an OBJ stream that [`count_obj`] has counted; polygons are fan-triangulated
/// and every other statement (normals, texture coordinates, groups, materials) is ignored.
fn read_obj(mut reader: impl BufRead, origin: &str, counts: ObjCounts) -> Result<IndexedMesh> {
    let mut mesh =
        IndexedMesh { positions: Vec::with_capacity(counts.vertices), faces: Vec::with_capacity(counts.triangles) };
    let mut line = Vec::new();
    let mut corners: Vec<u32> = Vec::new();
    let mut number = 0;
    while next_line(&mut reader, &mut line, number + 1, origin)? {
        number += 1;
        let bad = |what: &str| anyhow!("{origin}: line {number}: {what}: '{}'", String::from_utf8_lossy(&line));
        let (keyword, rest) = obj_keyword(&line);
        let mut tokens = obj_tokens(rest);
        match keyword {
            b"v" => {
                let mut p = [0.0f32; 3];
                for c in &mut p {
                    let token = tokens.next().ok_or_else(|| bad("a vertex needs three coordinates"))?;
                    *c = std::str::from_utf8(token)
                        .ok()
                        .and_then(|t| t.parse().ok())
                        .ok_or_else(|| bad("a vertex coordinate is not a number"))?;
                }
                if mesh.positions.len() == counts.vertices {
                    bail!("{origin}: the file changed while it was read");
                }
                mesh.positions.push(Vec3::from(p));
            }
            b"f" => {
                corners.clear();
                for token in tokens {
                    // `v`, `v/vt`, `v//vn` or `v/vt/vn`: only the vertex matters here.
                    let vertex = token.split(|&b| b == b'/').next().unwrap_or_default();
                    let index: i64 = std::str::from_utf8(vertex)
                        .ok()
                        .and_then(|t| t.parse().ok())
                        .ok_or_else(|| bad("a face corner is not a vertex index"))?;
                    // 1-based, or negative: counted back from the last vertex so far.
                    let resolved = match index {
                        i if i > 0 => i - 1,
                        i if i < 0 => mesh.positions.len() as i64 + i,
                        _ => return Err(bad("vertex index 0 (OBJ indices start at 1)")),
                    };
                    if resolved < 0 || resolved > u32::MAX as i64 {
                        return Err(bad("a face corner refers to no vertex"));
                    }
                    corners.push(resolved as u32);
                }
                if corners.len() < 3 {
                    return Err(bad("a face needs at least three corners"));
                }
                if mesh.faces.len() + corners.len() - 2 > counts.triangles {
                    bail!("{origin}: the file changed while it was read");
                }
                mesh.faces.extend((1..corners.len() - 1).map(|k| [corners[0], corners[k], corners[k + 1]]));
            }
            _ => {}
        }
    }
    mesh.check(origin)
}

#[derive(Default)]
struct PlyVertex(Vec3);

impl PropertyAccess for PlyVertex {
    fn new() -> Self {
        Self::default()
    }
    fn set_property(&mut self, name: String, property: Property) {
        let axis = match name.as_str() {
            "x" => 0,
            "y" => 1,
            "z" => 2,
            _ => return,
        };
        self.0[axis] = match property {
            Property::Float(v) => v,
            Property::Double(v) => v as f32,
            Property::Int(v) => v as f32,
            Property::UInt(v) => v as f32,
            Property::Short(v) => v as f32,
            Property::UShort(v) => v as f32,
            Property::Char(v) => v as f32,
            Property::UChar(v) => v as f32,
            _ => f32::NAN,
        };
    }
}

#[derive(Default)]
struct PlyFace(Vec<i64>);

impl PropertyAccess for PlyFace {
    fn new() -> Self {
        Self::default()
    }
    fn set_property(&mut self, name: String, property: Property) {
        if name != "vertex_indices" && name != "vertex_index" {
            return;
        }
        self.0 = match property {
            Property::ListInt(v) => v.into_iter().map(i64::from).collect(),
            Property::ListUInt(v) => v.into_iter().map(i64::from).collect(),
            Property::ListShort(v) => v.into_iter().map(i64::from).collect(),
            Property::ListUShort(v) => v.into_iter().map(i64::from).collect(),
            Property::ListChar(v) => v.into_iter().map(i64::from).collect(),
            Property::ListUChar(v) => v.into_iter().map(i64::from).collect(),
            _ => vec![-1],
        };
    }
}

pub fn parse_ply(data: &[u8], origin: &str) -> Result<IndexedMesh> {
    parse_ply_within(Cursor::new(data), origin, &mut LoadBudget::default())
}

/// Parses a PLY stream, reading no more of it than its header declares, and taking what the header declares
/// from `budget` before the body is read.
pub fn parse_ply_within<R: BufRead>(reader: R, origin: &str, budget: &mut LoadBudget) -> Result<IndexedMesh> {
    // ply-rs panics on some malformed payloads; turn that into an error.
    let parsed = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| parse_ply_inner(reader, origin, budget)));
    match parsed {
        Ok(result) => result,
        Err(_) => bail!("{origin}: malformed PLY (the parser rejected the data)"),
    }
}

fn parse_ply_inner<R: BufRead>(reader: R, origin: &str, budget: &mut LoadBudget) -> Result<IndexedMesh> {
    let mut reader = LineLimit::new(reader);
    let vertex_parser = Parser::<PlyVertex>::new();
    let face_parser = Parser::<PlyFace>::new();
    let other_parser = Parser::<DefaultElement>::new();
    let header = vertex_parser.read_header(&mut reader).map_err(|e| anyhow!("{origin}: malformed PLY header: {e}"))?;
    let mut vertices = None;
    let mut faces = None;
    for (_, element) in &header.elements {
        let (count, what) = (element.count as u64, format!("{origin}: PLY element '{}'", element.name));
        if count > u32::MAX as u64 {
            bail!("{what} declares {count} entries, more than 32-bit indices address");
        }
        match element.name.as_str() {
            "vertex" => budget.take_bytes(count * 12, &what)?,
            // At least one triangle a face; polygons take the rest once they are read.
            "face" => budget.take_triangles(count, &what)?,
            _ => budget.take_bytes(count * PLY_OTHER_ENTRY_BYTES * element.properties.len().max(1) as u64, &what)?,
        }
    }
    if header.encoding == ply_rs::ply::Encoding::Ascii {
        reader.start_body(header.elements.values().map(EntryBound::of).collect());
    } else {
        reader.start_body(Vec::new());
    }
    for (_, element) in &header.elements {
        let err = |e: std::io::Error| anyhow!("{origin}: malformed PLY data in element '{}': {e}", element.name);
        match element.name.as_str() {
            "vertex" => {
                vertices = Some(vertex_parser.read_payload_for_element(&mut reader, element, &header).map_err(err)?)
            }
            "face" => faces = Some(face_parser.read_payload_for_element(&mut reader, element, &header).map_err(err)?),
            _ => {
                other_parser.read_payload_for_element(&mut reader, element, &header).map_err(err)?;
            }
        }
    }
    let vertices = vertices.ok_or_else(|| anyhow!("{origin}: PLY file has no 'vertex' element"))?;
    let faces = faces.ok_or_else(|| anyhow!("{origin}: PLY file has no 'face' element"))?;
    let mut mesh = IndexedMesh { positions: vertices.into_iter().map(|v| v.0).collect(), faces: Vec::new() };
    let n = mesh.positions.len() as i64;
    for (i, face) in faces.iter().enumerate() {
        if face.0.len() < 3 || face.0.iter().any(|&v| v < 0 || v >= n) {
            bail!("{origin}: face {i} has invalid vertex indices {:?} ({} vertices)", face.0, n);
        }
        // Fan-triangulate polygons; the budget holds one triangle a face already.
        if face.0.len() > 3 {
            budget.take_triangles(face.0.len() as u64 - 3, &format!("{origin}: face {i}"))?;
        }
        for k in 1..face.0.len() - 1 {
            mesh.faces.push([face.0[0] as u32, face.0[k] as u32, face.0[k + 1] as u32]);
        }
    }
    mesh.check(origin)
}

/// Widest ASCII number accepted in a PLY entry, separator included.
const MAX_ASCII_VALUE: usize = 64;
/// Most values accepted in one ASCII PLY list (a face of this many vertices is already absurd).
const MAX_LIST_VALUES: usize = 4096;
/// Longest header line accepted.
const MAX_HEADER_LINE: usize = 4096;

/// How many entries of one element a body holds, and the longest line an ASCII one can take.
struct EntryBound {
    count: usize,
    properties: usize,
    bytes: usize,
}

impl EntryBound {
    fn of(element: &ply_rs::ply::ElementDef) -> Self {
        let values: usize = element
            .properties
            .values()
            .map(|p| match p.data_type {
                ply_rs::ply::PropertyType::Scalar(_) => 1,
                ply_rs::ply::PropertyType::List(..) => 1 + MAX_LIST_VALUES,
            })
            .sum();
        EntryBound {
            count: element.count,
            properties: element.properties.len(),
            bytes: (values.max(1)) * MAX_ASCII_VALUE + 2,
        }
    }
}

/// Caps the lines a PLY parser reads: header lines at [`MAX_HEADER_LINE`], and each ASCII entry at what its
/// element's properties can take. A file that holds more than its header declares (a vertex line of 200
/// million numbers) therefore fails at its first overlong line, naming the element, instead of being read
/// into memory whole. Binary payloads are read exactly as declared and are not capped here.
struct LineLimit<R> {
    inner: R,
    /// Lines read so far, and the bytes of the current one.
    line: usize,
    current: usize,
    /// `None` while reading the header; then the line the body starts at and its elements (empty for a
    /// binary body).
    body: Option<(usize, Vec<EntryBound>)>,
}

impl<R: BufRead> LineLimit<R> {
    fn new(inner: R) -> Self {
        Self { inner, line: 0, current: 0, body: None }
    }

    fn start_body(&mut self, elements: Vec<EntryBound>) {
        self.body = Some((self.line, elements));
    }

    /// The element entry the current body line is, with its bound.
    fn entry(&self) -> Option<(usize, &EntryBound)> {
        let (start, elements) = self.body.as_ref()?;
        let mut entry = self.line - start;
        for e in elements {
            if entry < e.count {
                return Some((entry, e));
            }
            entry -= e.count;
        }
        None
    }

    /// The longest the current line may be (`None`: not capped).
    fn bound(&self) -> Option<usize> {
        match &self.body {
            None => Some(MAX_HEADER_LINE),
            Some(_) => self.entry().map(|(_, e)| e.bytes),
        }
    }

    /// What to say of an overlong current line.
    fn overlong(&self) -> String {
        match self.entry() {
            None => format!("header line {} is longer than {MAX_HEADER_LINE} bytes", self.line + 1),
            Some((entry, e)) => format!(
                "entry {} of {} holds more than its {} properties can ({} bytes): the file holds more data \
                 than its header declares",
                entry + 1,
                e.count,
                e.properties,
                e.bytes
            ),
        }
    }
}

impl<R: BufRead> std::io::Read for LineLimit<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let available = self.fill_buf()?;
        let n = available.len().min(buf.len());
        buf[..n].copy_from_slice(&available[..n]);
        self.consume(n);
        Ok(n)
    }
}

impl<R: BufRead> BufRead for LineLimit<R> {
    fn fill_buf(&mut self) -> std::io::Result<&[u8]> {
        let bound = self.bound();
        if bound.is_some_and(|bytes| self.current > bytes) {
            return Err(std::io::Error::new(std::io::ErrorKind::InvalidData, self.overlong()));
        }
        let available = self.inner.fill_buf()?;
        match bound {
            None => Ok(available),
            Some(bytes) => {
                // No more than one byte past the bound at a time, so a reader that takes whole buffers
                // (a line from an in-memory file) comes back here before the line is over.
                Ok(&available[..available.len().min(bytes - self.current + 1)])
            }
        }
    }

    fn consume(&mut self, amount: usize) {
        if self.bound().is_some() {
            // The bytes being consumed are those fill_buf handed out (BufRead's contract).
            let consumed = self.inner.fill_buf().map(|b| &b[..amount.min(b.len())]).unwrap_or(&[]);
            for &byte in consumed {
                if byte == b'\n' {
                    self.line += 1;
                    self.current = 0;
                } else {
                    self.current += 1;
                }
            }
        }
        self.inner.consume(amount);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TETRA_PLY: &str = "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n\
element face 4\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n";

    #[test]
    fn ascii_ply_tetrahedron_is_closed() {
        let m = parse_ply(TETRA_PLY.as_bytes(), "t.ply").unwrap();
        assert_eq!(m.positions.len(), 4);
        assert_eq!(m.faces.len(), 4);
        assert!(m.is_closed());
    }

    #[test]
    fn non_manifold_and_flipped_meshes_are_open() {
        let tet = parse_ply(TETRA_PLY.as_bytes(), "t.ply").unwrap();
        // Two tetrahedra sharing edge 0-1: that edge is used four times.
        let mut two = tet.clone();
        let offset = two.positions.len() as u32;
        two.positions.extend([glam::Vec3::new(0.0, -1.0, 0.0), glam::Vec3::new(0.0, 0.0, -1.0)]);
        two.faces.extend([[0, 1, offset], [0, offset + 1, 1], [1, offset + 1, offset], [0, offset, offset + 1]]);
        assert!(!two.is_closed());
        // One face flipped: edges no longer pair up in opposite directions.
        let mut flipped = tet.clone();
        flipped.faces[0].swap(1, 2);
        assert!(!flipped.is_closed());
    }

    #[test]
    fn binary_ply_and_gzip_load() {
        let dir = tempfile::tempdir().unwrap();
        let mut bin = b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar uint vertex_indices\nend_header\n".to_vec();
        for v in [[0.0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]] {
            for c in v {
                bin.extend_from_slice(&c.to_le_bytes());
            }
        }
        bin.push(3);
        for i in [0u32, 1, 2] {
            bin.extend_from_slice(&i.to_le_bytes());
        }
        let path = dir.path().join("tri.ply");
        std::fs::write(&path, &bin).unwrap();
        let m = load_mesh(&path).unwrap();
        assert_eq!(m.faces, vec![[0, 1, 2]]);
        assert!(!m.is_closed());
        let gz_path = dir.path().join("tet.ply.gz");
        let mut enc = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
        std::io::Write::write_all(&mut enc, TETRA_PLY.as_bytes()).unwrap();
        std::fs::write(&gz_path, enc.finish().unwrap()).unwrap();
        assert_eq!(load_mesh(&gz_path).unwrap().faces.len(), 4);
    }

    #[test]
    fn obj_quads_are_triangulated() {
        let obj = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n";
        let m = parse_obj(obj.as_bytes(), "q.obj").unwrap();
        assert_eq!(m.faces.len(), 2);
    }

    #[test]
    fn malformed_meshes_are_errors_not_panics() {
        let cases: Vec<(&str, Vec<u8>)> = vec![
            ("empty.ply", vec![]),
            ("garbage.ply", b"\x00\x01garbage\xff".to_vec()),
            ("truncated.ply", TETRA_PLY.as_bytes()[..TETRA_PLY.len() - 20].to_vec()),
            ("huge.ply", TETRA_PLY.replace("element vertex 4", "element vertex 99999999999").into_bytes()),
            ("badindex.ply", TETRA_PLY.replace("3 1 2 3", "3 1 2 9").into_bytes()),
            ("nan.ply", TETRA_PLY.replace("0 0 1\n", "0 nan 1\n").into_bytes()),
            ("degenerate.obj", b"v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n".to_vec()),
            ("badindex.obj", b"v 0 0 0\nv 1 0 0\nf 1 2 7\n".to_vec()),
            ("nan.obj", b"v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n".to_vec()),
            ("empty.obj", b"".to_vec()),
        ];
        let dir = tempfile::tempdir().unwrap();
        for (name, data) in cases {
            let path = dir.path().join(name);
            std::fs::write(&path, &data).unwrap();
            let e = load_mesh(&path).expect_err(name);
            assert!(format!("{e:#}").contains(name), "{name}: {e:#}");
        }
        let e = load_mesh(&dir.path().join("missing.ply")).unwrap_err();
        assert!(format!("{e:#}").contains("cannot read mesh file"));
        std::fs::write(dir.path().join("x.stl"), b"solid").unwrap();
        assert!(format!("{:#}", load_mesh(&dir.path().join("x.stl")).unwrap_err()).contains("unknown mesh format"));
    }

    /// A file that holds far more than its header declares fails at its first overlong entry, naming the
    /// element, without reading the rest: a gzipped PLY whose one vertex line holds 20 million numbers
    /// (40 MB unpacked, 40 KB packed) is refused after a few hundred bytes of its body.
    #[test]
    fn ply_bodies_are_bounded_by_their_headers() {
        use std::io::Write;
        let header = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n\
                      element face 1\nproperty list uchar int vertex_indices\nend_header\n";
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("bomb.ply.gz");
        let mut gz = flate2::write::GzEncoder::new(std::fs::File::create(&path).unwrap(), flate2::Compression::fast());
        gz.write_all(header.as_bytes()).unwrap();
        let chunk = "1 ".repeat(1 << 20);
        for _ in 0..20 {
            gz.write_all(chunk.as_bytes()).unwrap();
        }
        gz.write_all(b"\n0 1 0\n0 0 1\n3 0 1 2\n").unwrap();
        gz.finish().unwrap();
        let e = format!("{:#}", load_mesh(&path).unwrap_err());
        assert!(e.contains("element 'vertex'") && e.contains("entry 1 of 3"), "{e}");
        assert!(e.contains("more data than its header declares"), "{e}");
        // The same in memory, and an overlong face line; well-formed files are untouched.
        let face = format!("{header}0 0 0\n1 0 0\n0 1 0\n3 0 1 2{}\n", " 1".repeat(300_000));
        let e = format!("{:#}", parse_ply(face.as_bytes(), "face.ply").unwrap_err());
        assert!(e.contains("element 'face'") && e.contains("entry 1 of 1"), "{e}");
        let long_comment = format!("ply\ncomment {}\n", "x".repeat(10_000));
        assert!(format!("{:#}", parse_ply(long_comment.as_bytes(), "c.ply").unwrap_err()).contains("header line 2"));
        assert!(parse_ply(TETRA_PLY.as_bytes(), "t.ply").is_ok());
    }
}
