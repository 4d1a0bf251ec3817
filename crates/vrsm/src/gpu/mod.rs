//! The wgpu renderer: the same pipeline as the CPU renderer, as GPU passes a reader of the paper
//! recognises, one Rust module and one WGSL file each. The passes, with the paper's section and the CPU
//! module each one twins, are listed once, in the pipeline table of `docs/design.md` ("2. The pipeline");
//! which of them a method runs, and in what order, is its plan ([`crate::method::Plan::inscatter_stages`]),
//! and a stage's [`crate::method::Stage::name`] is its pass's module.
//!
//! Every pass is one struct that owns what it creates (its pipeline or its [`Variants`], its declared
//! bind-group layout, its own buffers and textures), made by `new(device, cache, config)` (its pipelines
//! compiled through a [`PipelineCache`] that a renderer's lights share) and run by
//! `encode(&self, device, encoder, timer, &Inputs)` with a named inputs struct from which it fills the bind
//! group that its `bind_group!` declares ([`pass`]; the bind group is made again only when a resource
//! changes). Its WGSL sits beside it. Each pass runs in a debug group
//! and, where the adapter has timestamp queries, a timer scope. [`LightShafts`] chains the light-depth and
//! in-scatter passes for embedding in another wgpu application; [`GpuSceneRenderer`] adds the camera,
//! accumulate and composite passes around it for `vrsm render` (docs/design.md, "How a GPU pass is built").

pub mod accumulate;
pub mod camera;
pub mod composite;
pub mod context;
pub mod depth_to_distance;
pub mod epipolar_sampling;
pub mod fallback_march;
pub mod froxel;
pub mod layout;
pub mod light_depth;
pub mod minmax_tree;
pub mod pass;
pub mod radial_map;
pub mod readback;
pub mod renderer;
pub mod scene_buffers;
pub mod segments;
pub mod shafts;
pub mod spoke_data;
pub mod spoke_inscatter;
pub mod traditional;
pub mod traffic;
pub mod uniforms;
pub mod wgsl;

use crate::scene::LightKind;

pub use context::{AdapterChoiceError, AdapterRequest, DeviceLimits, GpuContext, SoftwareAdapters, UNNAMED_ADAPTER};
pub use light_depth::Casters;
pub use pass::{bind_groups_created, pipelines_compiled, PassWork, PipelineCache, Timer};
pub use readback::{blocking_readbacks, read_buffer, read_r32f, read_rgba32f, read_rgba8, read_texture_async};
pub use renderer::{
    render_gpu, render_gpu_with, FrameClock, FrameTiming, GpuIntermediates, GpuRender, GpuSceneRenderer, FRAME_SCOPE,
};
pub use shafts::{FramePlan, LightShafts, SceneDepth, ShaftFrame};

/// Which compiled variant of a pipeline a frame runs, as a key: the light's kind (the `LIGHT_KIND` override
/// of `light_kind.wgsl`, which every pipeline whose code depends on the kind is compiled for), and for the
/// passes that integrate, a soft spot cone and a coloured medium (`SOFT_CONE`, `COLOURED_MEDIUM` of
/// `shared.wgsl`). A soft cone's falloff, or two more channels, in a walk's boundary function or a march's
/// inner loop would slow every other frame (measured on lavapipe for the cone: `spoke_inscatter` 191 →
/// 779 ms, the traditional march 12 %), so they are compiled out of them. Each is its own variant: with
/// the falloff compiled into the coloured walk too, the paper scene's `spoke_inscatter` in a coloured
/// medium took 2110–2993 ms on lavapipe instead of 200–260 grey.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct VariantKey {
    /// The light's kind.
    pub light: LightKind,
    /// The light has a soft spot cone.
    pub soft_cone: bool,
    /// The medium's channels differ.
    pub coloured: bool,
}

impl VariantKey {
    /// The override constants that select this variant of an integrating pass.
    pub fn constants(self) -> [(&'static str, f64); 3] {
        [
            light_kind_constant(self.light),
            ("SOFT_CONE", self.soft_cone as u32 as f64),
            ("COLOURED_MEDIUM", self.coloured as u32 as f64),
        ]
    }
}

/// The `LIGHT_KIND` override constant of `kind`: its discriminant (`LIGHT_KIND_SPOT`,
/// `LIGHT_KIND_DIRECTIONAL` in `light_kind.wgsl`; the test `light_kind_constants_match_wgsl` checks them).
pub const fn light_kind_constant(kind: LightKind) -> (&'static str, f64) {
    ("LIGHT_KIND", kind as u32 as f64)
}

/// Pipelines of one pass, one per key (a [`VariantKey`], or a [`LightKind`] for a pass that depends on the
/// kind alone), each compiled when a frame first needs it. The first key's is compiled at once, which also
/// checks the shader against the pass's layouts; the variants differ only in override constants, so they
/// compile as it did. Compiling every variant up front doubled the renderer's start-up on lavapipe (0.38 →
/// 0.77 s for `radial`, 0.50 → 1.16 s for `epipolar`), for variants most frames never use.
pub struct Variants<K, P> {
    owner: &'static str,
    compiled: std::sync::Mutex<std::collections::HashMap<K, P>>,
    #[allow(clippy::type_complexity)]
    build: Box<dyn Fn(&wgpu::Device, K) -> anyhow::Result<P> + Send + Sync>,
}

impl<K: Copy + Eq + std::hash::Hash + std::fmt::Debug, P: Clone> Variants<K, P> {
    /// The variants `build` compiles, with `first`'s compiled now.
    pub fn new(
        device: &wgpu::Device,
        owner: &'static str,
        first: K,
        build: impl Fn(&wgpu::Device, K) -> anyhow::Result<P> + Send + Sync + 'static,
    ) -> anyhow::Result<Self> {
        let made = build(device, first)?;
        let compiled = std::sync::Mutex::new(std::collections::HashMap::from([(first, made)]));
        Ok(Self { owner, compiled, build: Box::new(build) })
    }

    /// The pipeline(s) of `key`, compiled now if this is its first frame.
    pub fn get(&self, device: &wgpu::Device, key: K) -> P {
        let mut compiled = self.compiled.lock().expect("a variant's compilation does not panic");
        compiled
            .entry(key)
            .or_insert_with(|| {
                (self.build)(device, key).unwrap_or_else(|e| {
                    panic!(
                        "{}: variant {key:?} compiles as the first one did (only override constants differ): {e:#}",
                        self.owner
                    )
                })
            })
            .clone()
    }
}

impl<K: Copy + Eq + std::hash::Hash + std::fmt::Debug + Send + Sync + 'static> Variants<K, pass::ComputePipeline> {
    /// The compute pipelines of `entry` with `constants` and each key's (`key_constants`), `first`'s now.
    #[allow(clippy::too_many_arguments)] // the two public constructors' arguments and their key
    fn compute_keyed(
        device: &wgpu::Device,
        cache: &pass::PipelineCache,
        owner: &'static str,
        entry: &str,
        layouts: &[Option<&pass::DeclaredLayout>],
        parts: &[&str],
        constants: &[(&str, f64)],
        first: K,
        key_constants: fn(K) -> Vec<(&'static str, f64)>,
    ) -> anyhow::Result<Self> {
        let entry = entry.to_string();
        let layouts: Vec<Option<pass::DeclaredLayout>> = layouts.iter().map(|l| l.cloned()).collect();
        let parts: Vec<String> = parts.iter().map(|p| p.to_string()).collect();
        let constants: Vec<(String, f64)> = constants.iter().map(|(k, v)| (k.to_string(), *v)).collect();
        let cache = cache.clone();
        Self::new(device, owner, first, move |device, key| {
            let mut all: Vec<(&str, f64)> = constants.iter().map(|(k, v)| (k.as_str(), *v)).collect();
            all.extend(key_constants(key));
            let layouts: Vec<Option<&pass::DeclaredLayout>> = layouts.iter().map(Option::as_ref).collect();
            let parts: Vec<&str> = parts.iter().map(String::as_str).collect();
            pass::compute_pipeline_at(device, &cache, owner, &entry, &layouts, &parts, &all)
        })
    }
}

/// One compute entry point of a pass in its [`VariantKey`]s.
pub type VariantPipelines = Variants<VariantKey, pass::ComputePipeline>;

impl VariantPipelines {
    /// The compute pipelines of `entry` with `constants` and a variant's, compiled once per `cache`.
    pub fn compute(
        device: &wgpu::Device,
        cache: &pass::PipelineCache,
        owner: &'static str,
        entry: &str,
        layouts: &[Option<&pass::DeclaredLayout>],
        parts: &[&str],
        constants: &[(&str, f64)],
    ) -> anyhow::Result<Self> {
        let key_constants = |key: VariantKey| key.constants().to_vec();
        Self::compute_keyed(
            device,
            cache,
            owner,
            entry,
            layouts,
            parts,
            constants,
            VariantKey::default(),
            key_constants,
        )
    }
}

/// One compute entry point of a pass that depends on the light's kind alone, per kind.
pub type KindPipelines = Variants<LightKind, pass::ComputePipeline>;

impl KindPipelines {
    /// The compute pipelines of `entry` with `constants` and a kind's, compiled once per `cache`.
    pub fn compute_per_kind(
        device: &wgpu::Device,
        cache: &pass::PipelineCache,
        owner: &'static str,
        entry: &str,
        layouts: &[Option<&pass::DeclaredLayout>],
        parts: &[&str],
        constants: &[(&str, f64)],
    ) -> anyhow::Result<Self> {
        let key_constants = |kind: LightKind| vec![light_kind_constant(kind)];
        Self::compute_keyed(device, cache, owner, entry, layouts, parts, constants, LightKind::default(), key_constants)
    }
}

/// The WGSL source of a shader made of `parts` (each usually [`wgsl::assemble`]d from its pieces).
pub fn shader_source(parts: &[&str]) -> String {
    parts.join("\n")
}

/// A texture and its whole view, made once: a bind group that holds the view stays valid frame after
/// frame ([`pass::DeclaredLayout::bind`] keeps it), where a view made per frame would make a new one.
/// It dereferences to the texture.
#[derive(Clone, Debug)]
pub struct ViewedTexture {
    pub texture: wgpu::Texture,
    pub view: wgpu::TextureView,
}

impl std::ops::Deref for ViewedTexture {
    type Target = wgpu::Texture;
    fn deref(&self) -> &wgpu::Texture {
        &self.texture
    }
}

/// Bytes of the header of a list walked by an indirect dispatch (the fallback march's, epipolar
/// sampling's): its length, then the walk's workgroups x, y, z, which the filling pass writes
/// (`list_workgroups` in `shared.wgsl`); the entries follow.
pub const LIST_HEADER: u64 = 16;
/// Where a list's workgroups (the walk's indirect arguments) start in its header.
pub const LIST_GROUPS: u64 = 4;

/// A single-level 2D texture with its view.
pub fn texture_2d(
    device: &wgpu::Device,
    label: &str,
    width: u32,
    height: u32,
    format: wgpu::TextureFormat,
    usage: wgpu::TextureUsages,
) -> ViewedTexture {
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d { width, height, depth_or_array_layers: 1 },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage,
        view_formats: &[],
    });
    let view = texture.create_view(&Default::default());
    ViewedTexture { texture, view }
}

/// A storage buffer of `size` bytes (at least 16: wgpu refuses empty bindings) that can be copied from
/// and written to.
pub fn storage_buffer(device: &wgpu::Device, label: &str, size: u64) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: size.max(16),
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

/// What a renderer's frames are for, which decides the formats of its render targets (the surface light,
/// the in-scatter, the lights' sums) and whether the linear combined image is written (docs/design.md,
/// "Render targets and traffic").
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum FrameTargets {
    /// Read back after the frame (images written to files, fidelity measured against the reference):
    /// 32-bit float targets and the combined image.
    #[default]
    ReadBack,
    /// Shown only: half-float targets, 8 bytes a pixel instead of 16, and no combined image; the display
    /// transform reads the sum directly. Half floats keep 11 significant bits (a relative rounding of at
    /// most 2^-11, below the methods' own error) and values up to 65504.
    Display,
    /// Shown only, as `Display`, with the composite folded into the passes that write a pixel's in-scatter
    /// (the viewer's frames with one light): each adds the in-scatter, rounded as a half-float target
    /// would hold it, to the surface light and writes the displayed texel (`composite_fold.wgsl`), so the
    /// in-scatter is neither stored nor read again and the composite pass does not run. The display is
    /// `Display`'s bit for bit; the in-scatter cannot be read back.
    Shown,
}

impl FrameTargets {
    /// The format of the surface, in-scatter and sum targets.
    pub fn format(self) -> wgpu::TextureFormat {
        match self {
            FrameTargets::ReadBack => wgpu::TextureFormat::Rgba32Float,
            FrameTargets::Display | FrameTargets::Shown => wgpu::TextureFormat::Rgba16Float,
        }
    }

    /// The composite writes the linear combined image.
    pub fn writes_combined(self) -> bool {
        self == FrameTargets::ReadBack
    }

    /// The passes that write the in-scatter write the displayed texel instead, and no composite runs.
    pub fn folds_composite(self) -> bool {
        self == FrameTargets::Shown
    }
}

/// `x` rounded to the nearest half float's value (ties to even) by clearing 13 of its 23 mantissa bits:
/// exact for the halves' normal range (from 2^-14 to 65504), 10 bits of mantissa below it.
/// WGSL twin: `target_texel` in shared.wgsl.
pub fn round_to_half(x: f32) -> f32 {
    let bits = x.to_bits();
    let odd = (bits >> 13) & 1;
    f32::from_bits(bits.wrapping_add(0x0fff + odd) & 0xffff_e000)
}

/// A nearest, clamp-to-edge sampler: the march's shadow-map fetch (the addressing clamps, so the shader
/// converts no coordinate to an integer).
pub fn nearest_sampler(device: &wgpu::Device, label: &str) -> wgpu::Sampler {
    device.create_sampler(&wgpu::SamplerDescriptor {
        label: Some(label),
        address_mode_u: wgpu::AddressMode::ClampToEdge,
        address_mode_v: wgpu::AddressMode::ClampToEdge,
        mag_filter: wgpu::FilterMode::Nearest,
        min_filter: wgpu::FilterMode::Nearest,
        ..Default::default()
    })
}

/// A uniform buffer of `size` bytes, written with `queue.write_buffer`.
pub fn uniform_buffer(device: &wgpu::Device, label: &str, size: u64) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size,
        usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

/// The depth state of vrsm's rasterising passes.
pub fn depth_state(format: wgpu::TextureFormat) -> wgpu::DepthStencilState {
    wgpu::DepthStencilState {
        format,
        depth_write_enabled: Some(true),
        depth_compare: Some(wgpu::CompareFunction::Less),
        stencil: Default::default(),
        bias: Default::default(),
    }
}

/// Workgroups needed to cover `n` items in groups of `size`.
pub fn groups(n: u32, size: u32) -> u32 {
    n.div_ceil(size)
}

/// Workgroups of the 8×8 per-pixel compute passes over a `width × height` image.
pub fn pixel_workgroups(width: u32, height: u32) -> [u32; 3] {
    [groups(width, 8), groups(height, 8), 1]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each kind's `LIGHT_KIND` value is its named constant in light_kind.wgsl, and the kinds' values differ.
    #[test]
    fn light_kind_constants_match_wgsl() {
        let source = wgsl::assemble(&[], "").expect("the prelude assembles");
        let module = naga::front::wgsl::parse_str(&source).expect("the prelude parses");
        let value = |name: &str| -> f64 {
            let (_, c) = module.constants.iter().find(|(_, c)| c.name.as_deref() == Some(name)).expect(name);
            match module.global_expressions[c.init] {
                naga::Expression::Literal(naga::Literal::U32(v)) => v as f64,
                ref e => panic!("{name}: {e:?}"),
            }
        };
        let kinds = [(LightKind::Spot, "LIGHT_KIND_SPOT"), (LightKind::Directional, "LIGHT_KIND_DIRECTIONAL")];
        for (kind, name) in kinds {
            assert_eq!(light_kind_constant(kind), ("LIGHT_KIND", value(name)), "{kind:?}");
        }
        assert_ne!(light_kind_constant(LightKind::Spot).1, light_kind_constant(LightKind::Directional).1);
    }

    /// WGSL has no exhaustive match: every `switch LIGHT_KIND` of light_kind.wgsl names each `LIGHT_KIND_*`
    /// constant in a case, so a new kind's missing arm fails here instead of taking the `default` (the spot
    /// light's) silently; and nothing else reads `LIGHT_KIND`, there or in another piece.
    #[test]
    fn every_kind_switch_names_every_kind() {
        let source = include_str!("light_kind.wgsl");
        let code: String = source.lines().map(|l| l.split("//").next().unwrap_or("")).collect::<Vec<_>>().join("\n");
        let kinds: Vec<&str> = code
            .split("const ")
            .skip(1)
            .filter_map(|rest| rest.split(':').next().map(str::trim))
            .filter(|name| name.starts_with("LIGHT_KIND_"))
            .collect();
        assert!(kinds.len() >= 2, "the kinds' constants: {kinds:?}");
        let mut missing = Vec::new();
        let mut switches = 0;
        let mut rest = code.as_str();
        while let Some(at) = rest.find("switch LIGHT_KIND {") {
            let function = rest[..at].rsplit("fn ").next().and_then(|f| f.split('(').next()).unwrap_or("?");
            // The switch's body, to its closing brace.
            let body = &rest[at..];
            let (mut depth, mut end) = (0i32, body.len());
            for (i, c) in body.char_indices() {
                depth += match c {
                    '{' => 1,
                    '}' => -1,
                    _ => 0,
                };
                if c == '}' && depth == 0 {
                    end = i;
                    break;
                }
            }
            let body = &body[..end];
            let cases: Vec<&str> = body.split("case ").skip(1).map(|c| c.split(':').next().unwrap_or("")).collect();
            for kind in &kinds {
                if !cases.iter().any(|c| c.split(',').any(|k| k.trim() == *kind)) {
                    missing.push(format!("{function}: {kind}"));
                }
            }
            switches += 1;
            rest = &rest[at + end..];
        }
        assert!(switches >= 15, "only {switches} switches on LIGHT_KIND found");
        assert!(missing.is_empty(), "switches on LIGHT_KIND without a case for a kind: {missing:?}");
        // LIGHT_KIND is read only by those switches.
        let reads = code.matches("LIGHT_KIND").count() - code.matches("LIGHT_KIND_").count();
        assert_eq!(reads, switches + 1, "LIGHT_KIND is read outside `switch LIGHT_KIND` (1: its declaration)");
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("src").join("gpu");
        for entry in std::fs::read_dir(&dir).expect("src/gpu is readable") {
            let path = entry.expect("an entry of src/gpu").path();
            if path.extension().is_some_and(|e| e == "wgsl") && !path.ends_with("light_kind.wgsl") {
                let text = std::fs::read_to_string(&path).expect("a WGSL file is readable");
                assert!(!text.contains("LIGHT_KIND"), "{}: names LIGHT_KIND; ask light_kind.wgsl", path.display());
            }
        }
    }
}
