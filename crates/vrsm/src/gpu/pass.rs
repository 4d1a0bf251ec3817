//! What every GPU pass is made of: a declared bind-group layout (each binding named and typed, so that a
//! shader that disagrees fails when the pass is created, naming the pass and the binding), a pipeline
//! created inside an error scope, and a timer scope with a debug group around its work. Pipelines are
//! compiled once per [`PipelineCache`] (a renderer's lights share one), and a layout's bind groups are
//! made again only when their resources change ([`DeclaredLayout::bind`]).

use std::any::Any;
use std::cell::{Cell, RefCell};
use std::collections::{HashMap, VecDeque};
use std::sync::{Arc, Mutex};

use anyhow::{bail, Result};

thread_local! {
    /// Bind groups this thread has created: a steady frame that makes one shows here.
    static BIND_GROUPS_CREATED: Cell<u64> = const { Cell::new(0) };
    /// Pipelines (or sets of them) this thread has compiled.
    static PIPELINES_COMPILED: Cell<u64> = const { Cell::new(0) };
    /// The dispatches encoded while [`record_work`] runs.
    static WORK: RefCell<Option<Vec<DispatchWork>>> = const { RefCell::new(None) };
}

/// One compute dispatch as it was encoded: its pass's scope, its workgroup size and its workgroups.
#[derive(Clone, Debug)]
pub struct DispatchWork {
    pub scope: String,
    pub workgroup_size: [u32; 3],
    pub workgroups: WorkgroupCount,
}

/// A dispatch's workgroups: known when encoded, or on the GPU (indirect), read once the frame is done.
#[derive(Clone, Debug)]
pub enum WorkgroupCount {
    Direct([u32; 3]),
    Indirect { buffer: wgpu::Buffer, offset: u64 },
}

/// The shape of one pass's work in a frame: its compute dispatches and the invocations they launched
/// (none for the passes that draw), and the bytes it writes to its targets and buffers
/// ([`super::traffic::bytes_written`]).
#[derive(Clone, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct PassWork {
    pub dispatches: u32,
    pub invocations: u64,
    pub bytes_written: u64,
}

/// Runs `encode` and returns the compute dispatches it encoded on this thread, in order.
pub fn record_work<T>(encode: impl FnOnce() -> T) -> (T, Vec<DispatchWork>) {
    let outer = WORK.with(|w| w.replace(Some(Vec::new())));
    let made = encode();
    let work = WORK.with(|w| w.replace(outer)).expect("recording");
    (made, work)
}

/// `work`'s dispatches and invocations per pass scope, the indirect dispatches' workgroups read back
/// (blocking: run it on a frame that is not timed, after its submission).
pub fn resolve_work(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    work: &[DispatchWork],
) -> Result<std::collections::BTreeMap<String, PassWork>> {
    let mut passes = std::collections::BTreeMap::<String, PassWork>::new();
    for d in work {
        let [x, y, z] = match &d.workgroups {
            WorkgroupCount::Direct(groups) => *groups,
            WorkgroupCount::Indirect { buffer, offset } => {
                let bytes = super::readback::read_buffer_at(device, queue, buffer, *offset, 12)?;
                let groups: &[u32] = bytemuck::cast_slice(&bytes);
                [groups[0], groups[1], groups[2]]
            }
        };
        let [sx, sy, sz] = d.workgroup_size;
        let pass = passes.entry(d.scope.clone()).or_default();
        pass.dispatches += 1;
        pass.invocations += [x, y, z, sx, sy, sz].iter().map(|&n| n as u64).product::<u64>();
    }
    Ok(passes)
}

/// A compute pipeline and its entry point's workgroup size (from the WGSL), so that a dispatch knows
/// how many invocations it launches.
#[derive(Clone, Debug)]
pub struct ComputePipeline {
    pub pipeline: wgpu::ComputePipeline,
    pub workgroup_size: [u32; 3],
}

/// How many bind groups this thread has created so far; tests take the difference over frames whose
/// resources did not change (per thread, so that other tests' passes do not count).
pub fn bind_groups_created() -> u64 {
    BIND_GROUPS_CREATED.with(Cell::get)
}

/// How many pipelines (or sets of pipelines made together) this thread has compiled so far, through any
/// [`PipelineCache`].
pub fn pipelines_compiled() -> u64 {
    PIPELINES_COMPILED.with(Cell::get)
}

/// What a compiled pipeline is made from: its pass, entry point, WGSL, override constants and layouts,
/// plus any other input of its descriptor (`extra`: a light-depth pipeline's vertex stride). Equal keys
/// give interchangeable pipelines.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct PipelineKey {
    owner: &'static str,
    entry: String,
    source: String,
    /// Name and bits of each override constant.
    constants: Vec<(String, u64)>,
    layouts: Vec<Option<Vec<wgpu::BindGroupLayoutEntry>>>,
    extra: u64,
}

impl PipelineKey {
    pub fn new(
        owner: &'static str,
        entry: &str,
        source: String,
        constants: &[(&str, f64)],
        layouts: &[Option<&DeclaredLayout>],
        extra: u64,
    ) -> Self {
        Self {
            owner,
            entry: entry.to_string(),
            source,
            constants: constants.iter().map(|(name, value)| (name.to_string(), value.to_bits())).collect(),
            layouts: layouts.iter().map(|l| l.map(|l| l.entries.clone())).collect(),
            extra,
        }
    }
}

/// Compiled pipelines, each made once per [`PipelineKey`] and shared by every pass that asks for it: a
/// renderer gives one cache to all its lights' passes (docs/design.md, "Shared per settings, owned per
/// light"), so a scene with several lights compiles what a scene with one does. Cloning shares the cache.
#[derive(Clone, Default)]
pub struct PipelineCache {
    compiled: Arc<Mutex<HashMap<PipelineKey, Box<dyn Any + Send + Sync>>>>,
}

impl PipelineCache {
    /// The pipeline(s) of `key`, made by `create` if no pass asked for them before.
    pub fn get_or_create<P: Clone + Send + Sync + 'static>(
        &self,
        key: PipelineKey,
        create: impl FnOnce() -> Result<P>,
    ) -> Result<P> {
        let mut compiled = self.compiled.lock().expect("a pipeline's creation does not panic");
        if let Some(made) = compiled.get(&key) {
            let made = made.downcast_ref::<P>().expect("one key names one kind of pipeline");
            return Ok(made.clone());
        }
        let made = create()?;
        PIPELINES_COMPILED.with(|n| n.set(n.get() + 1));
        compiled.insert(key, Box::new(made.clone()));
        Ok(made)
    }
}

/// How a pass binds one resource.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Binding {
    /// A uniform buffer.
    Uniform,
    /// A non-filterable float texture read with `textureLoad`.
    Texture,
    /// A depth texture read with `textureLoad`.
    DepthTexture,
    /// A read-only storage buffer.
    Storage,
    /// A read-write storage buffer.
    StorageReadWrite,
    /// A write-only storage texture.
    StorageTexture(wgpu::TextureFormat),
    /// A non-filtering sampler (nearest fetches of non-filterable float textures).
    Sampler,
}

/// One named binding of a pass; its position in the pass's table is its binding number.
#[derive(Clone, Copy, Debug)]
pub struct BindingDecl {
    pub name: &'static str,
    pub binding: Binding,
}

/// Shorthand for a table entry.
pub const fn decl(name: &'static str, binding: Binding) -> BindingDecl {
    BindingDecl { name, binding }
}

impl BindingDecl {
    fn layout_entry(&self, index: u32, visibility: wgpu::ShaderStages) -> wgpu::BindGroupLayoutEntry {
        let buffer = |ty| wgpu::BindingType::Buffer { ty, has_dynamic_offset: false, min_binding_size: None };
        let texture = |sample_type| wgpu::BindingType::Texture {
            sample_type,
            view_dimension: wgpu::TextureViewDimension::D2,
            multisampled: false,
        };
        let ty = match self.binding {
            Binding::Uniform => buffer(wgpu::BufferBindingType::Uniform),
            Binding::Storage => buffer(wgpu::BufferBindingType::Storage { read_only: true }),
            Binding::StorageReadWrite => buffer(wgpu::BufferBindingType::Storage { read_only: false }),
            Binding::Texture => texture(wgpu::TextureSampleType::Float { filterable: false }),
            Binding::DepthTexture => texture(wgpu::TextureSampleType::Depth),
            Binding::Sampler => wgpu::BindingType::Sampler(wgpu::SamplerBindingType::NonFiltering),
            Binding::StorageTexture(format) => wgpu::BindingType::StorageTexture {
                access: wgpu::StorageTextureAccess::WriteOnly,
                format,
                view_dimension: wgpu::TextureViewDimension::D2,
            },
        };
        wgpu::BindGroupLayoutEntry { binding: index, visibility, ty, count: None }
    }
}

/// A resource a bind group holds: a whole buffer, a texture view or a sampler.
pub trait Resource<'a> {
    fn resource(self) -> wgpu::BindingResource<'a>;
}

impl<'a> Resource<'a> for &'a wgpu::Buffer {
    fn resource(self) -> wgpu::BindingResource<'a> {
        self.as_entire_binding()
    }
}

impl<'a> Resource<'a> for &'a wgpu::TextureView {
    fn resource(self) -> wgpu::BindingResource<'a> {
        wgpu::BindingResource::TextureView(self)
    }
}

impl<'a> Resource<'a> for &'a wgpu::Sampler {
    fn resource(self) -> wgpu::BindingResource<'a> {
        wgpu::BindingResource::Sampler(self)
    }
}

/// A bind group declared once by `bind_group!`: its table and its resources in table order.
pub trait BindGroupDecl<'a> {
    /// The declared table: a name and a kind per binding, numbered by position.
    const BINDINGS: &'static [BindingDecl];
    /// The resources, in the table's order.
    fn resources(&self) -> Vec<wgpu::BindingResource<'a>>;
}

/// Declares one bind group of a pass, once: a struct with one named field per binding (a buffer or a
/// texture view, by its kind), in binding order. It yields the declared table ([`BindGroupDecl::BINDINGS`],
/// from which [`DeclaredLayout::new`] makes the layout, and whose names [`shader_module`] checks against
/// the WGSL's globals) and the bind-group entries in order ([`DeclaredLayout::bind`]). A pass fills the
/// struct by name, so two resources of one type cannot be swapped by position.
macro_rules! bind_group {
    (
        $(#[$meta:meta])*
        $vis:vis struct $name:ident {
            $($(#[$field_meta:meta])* $field:ident : $kind:ident $(($arg:expr))?),+ $(,)?
        }
    ) => {
        $(#[$meta])*
        $vis struct $name<'a> {
            $($(#[$field_meta])* pub $field: $crate::gpu::pass::bind_group!(@resource 'a $kind)),+
        }

        impl<'a> $crate::gpu::pass::BindGroupDecl<'a> for $name<'a> {
            const BINDINGS: &'static [$crate::gpu::pass::BindingDecl] = &[
                $($crate::gpu::pass::decl(stringify!($field), $crate::gpu::pass::Binding::$kind $(($arg))?)),+
            ];
            fn resources(&self) -> Vec<wgpu::BindingResource<'a>> {
                vec![$($crate::gpu::pass::Resource::resource(self.$field)),+]
            }
        }
    };
    (@resource $lt:lifetime Uniform) => { &$lt wgpu::Buffer };
    (@resource $lt:lifetime Storage) => { &$lt wgpu::Buffer };
    (@resource $lt:lifetime StorageReadWrite) => { &$lt wgpu::Buffer };
    (@resource $lt:lifetime Texture) => { &$lt wgpu::TextureView };
    (@resource $lt:lifetime DepthTexture) => { &$lt wgpu::TextureView };
    (@resource $lt:lifetime StorageTexture) => { &$lt wgpu::TextureView };
    (@resource $lt:lifetime Sampler) => { &$lt wgpu::Sampler };
}
pub(crate) use bind_group;

/// Checks that every resource global of `source` (`@group(g) @binding(b) var name`) in a group the
/// pipeline declares has the name its declared table gives binding `b` of group `g`, and that every
/// declared binding is in the shader: so a pass whose table and WGSL disagree, even on names alone, fails
/// when it is created. Groups the pipeline leaves out (`None`, or past the tables) belong to other entry
/// points of the same module.
pub fn check_binding_names(owner: &str, tables: &[Option<&[BindingDecl]>], source: &str) -> Result<()> {
    let module = match naga::front::wgsl::parse_str(source) {
        Ok(module) => module,
        // wgpu reports a shader that does not parse, with its location, when the module is created.
        Err(_) => return Ok(()),
    };
    let mut found = std::collections::HashSet::new();
    for (_, global) in module.global_variables.iter() {
        let (Some(binding), Some(name)) = (&global.binding, &global.name) else { continue };
        // A group this pipeline leaves out belongs to another entry point of the module.
        let Some(table) = tables.get(binding.group as usize).copied().flatten() else { continue };
        let declared = table.get(binding.binding as usize);
        match declared {
            Some(d) if d.name == name => {
                found.insert((binding.group, binding.binding));
            }
            Some(d) => bail!(
                "{owner}: @group({}) @binding({}) is `{name}` in the shader but `{}` in the declared table",
                binding.group,
                binding.binding,
                d.name
            ),
            None => bail!(
                "{owner}: the shader's `{name}` (@group({}) @binding({})) is not in the declared table",
                binding.group,
                binding.binding
            ),
        }
    }
    for (g, table) in tables.iter().enumerate() {
        let Some(table) = table else { continue };
        for (b, d) in table.iter().enumerate() {
            if !found.contains(&(g as u32, b as u32)) {
                bail!("{owner}: the declared `{}` (@group({g}) @binding({b})) is not in the shader", d.name);
            }
        }
    }
    Ok(())
}

/// The declared bind-group layout of a pass: the table it was made from and the wgpu layout, and the bind
/// groups made with it, so that a frame whose resources did not change makes none.
#[derive(Clone)]
pub struct DeclaredLayout {
    pub owner: &'static str,
    pub bindings: &'static [BindingDecl],
    pub layout: wgpu::BindGroupLayout,
    /// The wgpu entries (part of its pipelines' [`PipelineKey`]).
    entries: Vec<wgpu::BindGroupLayoutEntry>,
    /// The most recently used bind groups, newest first, with the resources they hold.
    bind_groups: Arc<Mutex<VecDeque<KeptBindGroup>>>,
}

/// A bind group and the resources it was made with.
type KeptBindGroup = (Vec<Bound>, wgpu::BindGroup);

/// How many bind groups a layout keeps: enough for a layout bound with a few sets of resources per frame
/// (one per light, or per list), few enough that the resources an old group holds (a segment buffer before
/// it grew, an application's depth texture before a resize) are let go soon.
const KEPT_BIND_GROUPS: usize = 4;

/// One resource of a bind group, as its cache key (a clone of the handle: wgpu compares handles by identity,
/// and holding one keeps its identity from being reused).
#[derive(Clone, PartialEq)]
enum Bound {
    Buffer { buffer: wgpu::Buffer, offset: u64, size: Option<wgpu::BufferSize> },
    View(wgpu::TextureView),
    Sampler(wgpu::Sampler),
}

impl Bound {
    fn of(resource: &wgpu::BindingResource) -> Self {
        match resource {
            wgpu::BindingResource::Buffer(b) => {
                Bound::Buffer { buffer: b.buffer.clone(), offset: b.offset, size: b.size }
            }
            wgpu::BindingResource::TextureView(view) => Bound::View((*view).clone()),
            wgpu::BindingResource::Sampler(sampler) => Bound::Sampler((*sampler).clone()),
            _ => unreachable!("a declared binding is a whole buffer, a texture view or a sampler"),
        }
    }
}

impl DeclaredLayout {
    pub fn new(
        device: &wgpu::Device,
        owner: &'static str,
        visibility: wgpu::ShaderStages,
        bindings: &'static [BindingDecl],
    ) -> Self {
        // The table as declared: its Rgba32Float storage textures stay 32-bit.
        Self::with_targets(device, owner, visibility, bindings, super::FrameTargets::ReadBack)
    }

    /// [`DeclaredLayout::new`] for a pass that writes render targets: its `Rgba32Float` storage textures
    /// take the format of `targets` (the WGSL's, by [`super::wgsl::for_targets`]).
    pub fn with_targets(
        device: &wgpu::Device,
        owner: &'static str,
        visibility: wgpu::ShaderStages,
        bindings: &'static [BindingDecl],
        targets: super::FrameTargets,
    ) -> Self {
        let entries: Vec<_> = (bindings.iter().enumerate())
            .map(|(i, b)| {
                let binding = match b.binding {
                    Binding::StorageTexture(wgpu::TextureFormat::Rgba32Float) => {
                        Binding::StorageTexture(targets.format())
                    }
                    other => other,
                };
                BindingDecl { binding, ..*b }.layout_entry(i as u32, visibility)
            })
            .collect();
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some(&format!("{owner}::layout")),
            entries: &entries,
        });
        Self { owner, bindings, layout, entries, bind_groups: Default::default() }
    }

    /// The bind group of `group`'s resources (its declaration must be this layout's table).
    pub fn bind_group<'a, G: BindGroupDecl<'a>>(&self, device: &wgpu::Device, group: &G) -> wgpu::BindGroup {
        debug_assert!(
            G::BINDINGS.iter().map(|b| b.name).eq(self.bindings.iter().map(|b| b.name)),
            "{}: bound with another declaration",
            self.owner
        );
        self.bind(device, &group.resources())
    }

    /// A bind group with `resources` in the order of the declared table: the one made before if these
    /// resources were bound recently (the layout keeps its last four), else a new one.
    pub fn bind(&self, device: &wgpu::Device, resources: &[wgpu::BindingResource]) -> wgpu::BindGroup {
        assert_eq!(
            resources.len(),
            self.bindings.len(),
            "{}: {} resources for {} declared bindings",
            self.owner,
            resources.len(),
            self.bindings.len()
        );
        let key: Vec<Bound> = resources.iter().map(Bound::of).collect();
        let mut kept = self.bind_groups.lock().expect("a bind group's creation does not panic");
        if let Some(at) = kept.iter().position(|(bound, _)| *bound == key) {
            let entry = kept.remove(at).expect("the position is in the list");
            let group = entry.1.clone();
            kept.push_front(entry);
            return group;
        }
        let entries: Vec<wgpu::BindGroupEntry> = resources
            .iter()
            .enumerate()
            .map(|(i, r)| wgpu::BindGroupEntry { binding: i as u32, resource: r.clone() })
            .collect();
        let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(&format!("{}::bind_group", self.owner)),
            layout: &self.layout,
            entries: &entries,
        });
        BIND_GROUPS_CREATED.with(|n| n.set(n.get() + 1));
        kept.push_front((key, group.clone()));
        kept.truncate(KEPT_BIND_GROUPS);
        group
    }

    /// "0 frame, 1 front_map, ..." for error messages.
    pub fn describe(&self) -> String {
        let names: Vec<String> = self.bindings.iter().enumerate().map(|(i, b)| format!("{i} {}", b.name)).collect();
        names.join(", ")
    }
}

/// Runs `create` inside a validation error scope: a shader that does not compile or does not match its
/// declared layouts becomes an error that names `owner` and the bindings it declared.
pub fn checked<T>(
    device: &wgpu::Device,
    owner: &str,
    layouts: &[&DeclaredLayout],
    create: impl FnOnce() -> T,
) -> Result<T> {
    check_stage_limits(device, owner, layouts)?;
    // A page cannot wait for an error scope (WebGPU's popErrorScope is a promise). There a pass that fails
    // validation is an uncaptured error, which the next `GpuContext::check_errors` reports (and the
    // browser's console shows), without the declared bindings.
    if cfg!(target_arch = "wasm32") {
        return Ok(create());
    }
    let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
    let made = create();
    if let Some(e) = pollster::block_on(scope.pop()) {
        let declared: Vec<String> =
            layouts.iter().enumerate().map(|(g, l)| format!("group {g}: {}", l.describe())).collect();
        let text: Vec<String> =
            format!("{e}").lines().map(|l| l.trim().to_string()).filter(|l| !l.is_empty()).collect();
        bail!(
            "{owner}: the pass could not be created ({}); declared bindings: {}",
            text.join(" / "),
            declared.join("; ")
        );
    }
    Ok(made)
}

/// Fails, naming `owner` and the limit, where its layouts bind more storage buffers or storage textures
/// to one shader stage than `device` allows: said before wgpu is asked, so that a page (where wgpu's own
/// error arrives later, uncaptured) fails as clearly as a native run.
fn check_stage_limits(device: &wgpu::Device, owner: &str, layouts: &[&DeclaredLayout]) -> Result<()> {
    let limits = device.limits();
    let entries = || layouts.iter().flat_map(|l| l.entries.iter());
    for (stage, name) in [
        (wgpu::ShaderStages::VERTEX, "vertex"),
        (wgpu::ShaderStages::FRAGMENT, "fragment"),
        (wgpu::ShaderStages::COMPUTE, "compute"),
    ] {
        let count = |is: fn(&wgpu::BindingType) -> bool| {
            entries().filter(|e| e.visibility.contains(stage) && is(&e.ty)).count() as u32
        };
        let buffers =
            count(|t| matches!(t, wgpu::BindingType::Buffer { ty: wgpu::BufferBindingType::Storage { .. }, .. }));
        let textures = count(|t| matches!(t, wgpu::BindingType::StorageTexture { .. }));
        let web = wgpu::Limits::default();
        for (used, max, web, limit) in [
            (
                buffers,
                limits.max_storage_buffers_per_shader_stage,
                web.max_storage_buffers_per_shader_stage,
                "max_storage_buffers_per_shader_stage",
            ),
            (
                textures,
                limits.max_storage_textures_per_shader_stage,
                web.max_storage_textures_per_shader_stage,
                "max_storage_textures_per_shader_stage",
            ),
        ] {
            if used > max {
                bail!(
                    "{owner}: its {name} stage binds {used} where this device allows {max} ({limit}; WebGPU's \
                     default, all that a browser must grant, is {web})"
                );
            }
        }
    }
    Ok(())
}

/// The shader module of `owner`: the shared WGSL followed by `parts`, its binding names checked against
/// the declared `layouts` ([`check_binding_names`]).
pub fn shader_module(
    device: &wgpu::Device,
    owner: &str,
    layouts: &[Option<&DeclaredLayout>],
    parts: &[&str],
) -> Result<wgpu::ShaderModule> {
    let source = super::shader_source(parts);
    let tables: Vec<Option<&[BindingDecl]>> = layouts.iter().map(|l| l.map(|l| l.bindings)).collect();
    check_binding_names(owner, &tables, &source)?;
    Ok(device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(&format!("{owner}::shader")),
        source: wgpu::ShaderSource::Wgsl(source.into()),
    }))
}

/// The pipeline layout of `owner` from its declared layouts (group 0, 1, ...; `None` leaves a group out).
pub fn pipeline_layout(
    device: &wgpu::Device,
    owner: &str,
    layouts: &[Option<&DeclaredLayout>],
) -> wgpu::PipelineLayout {
    let groups: Vec<Option<&wgpu::BindGroupLayout>> = layouts.iter().map(|l| l.map(|l| &l.layout)).collect();
    device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some(&format!("{owner}::pipeline_layout")),
        bind_group_layouts: &groups,
        immediate_size: 0,
    })
}

/// A compute pipeline for `owner` from the shared WGSL and `parts`, entry point `main`, with the declared
/// `layouts` (group 0, 1, ...) and pipeline-overridable `constants`, compiled once per `cache`.
pub fn compute_pipeline(
    device: &wgpu::Device,
    cache: &PipelineCache,
    owner: &'static str,
    layouts: &[&DeclaredLayout],
    parts: &[&str],
    constants: &[(&str, f64)],
) -> Result<ComputePipeline> {
    let groups: Vec<Option<&DeclaredLayout>> = layouts.iter().map(|l| Some(*l)).collect();
    compute_pipeline_at(device, cache, owner, "main", &groups, parts, constants)
}

/// [`compute_pipeline`] for entry point `entry`, with groups that may be left out (`None`).
pub fn compute_pipeline_at(
    device: &wgpu::Device,
    cache: &PipelineCache,
    owner: &'static str,
    entry: &str,
    layouts: &[Option<&DeclaredLayout>],
    parts: &[&str],
    constants: &[(&str, f64)],
) -> Result<ComputePipeline> {
    let source = super::shader_source(parts);
    let key = PipelineKey::new(owner, entry, source.clone(), constants, layouts, 0);
    cache.get_or_create(key, || {
        let declared: Vec<&DeclaredLayout> = layouts.iter().flatten().copied().collect();
        let module = shader_module(device, owner, layouts, parts)?;
        let pipeline = checked(device, owner, &declared, || {
            let layout = pipeline_layout(device, owner, layouts);
            device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(&format!("{owner}::{entry}")),
                layout: Some(&layout),
                module: &module,
                entry_point: Some(entry),
                compilation_options: wgpu::PipelineCompilationOptions { constants, ..Default::default() },
                cache: None,
            })
        })?;
        // After the checked creation, which reports a shader that does not parse with its location.
        Ok(ComputePipeline { pipeline, workgroup_size: workgroup_size(owner, entry, &source)? })
    })
}

/// The workgroup size of compute entry point `entry` of `source`.
fn workgroup_size(owner: &str, entry: &str, source: &str) -> Result<[u32; 3]> {
    let module =
        naga::front::wgsl::parse_str(source).map_err(|e| anyhow::anyhow!("{owner}: {}", e.emit_to_string(source)))?;
    match module.entry_points.iter().find(|e| e.name == entry) {
        Some(e) => Ok(e.workgroup_size),
        None => bail!("{owner}: the shader has no entry point `{entry}`"),
    }
}

/// Optional per-pass GPU timing through wgpu-profiler's pass timestamp writes.
#[derive(Clone, Copy, Default)]
pub struct Timer<'a> {
    pub profiler: Option<&'a wgpu_profiler::GpuProfiler>,
}

impl Timer<'_> {
    /// No timing (debug groups only).
    pub const NONE: Timer<'static> = Timer { profiler: None };

    pub fn begin(&self, label: &str, encoder: &mut wgpu::CommandEncoder) -> Option<wgpu_profiler::GpuProfilerQuery> {
        encoder.push_debug_group(label);
        self.profiler.map(|p| p.begin_pass_query(label, encoder))
    }

    pub fn end(&self, encoder: &mut wgpu::CommandEncoder, query: Option<wgpu_profiler::GpuProfilerQuery>) {
        if let (Some(p), Some(q)) = (self.profiler, query) {
            p.end_query(encoder, q);
        }
        encoder.pop_debug_group();
    }
}

/// What a compute pass dispatches.
#[derive(Clone, Copy)]
pub enum Workgroups<'a> {
    Direct([u32; 3]),
    /// Sized on the GPU: three `u32` at `offset` of `buffer`.
    Indirect {
        buffer: &'a wgpu::Buffer,
        offset: u64,
    },
}

/// Runs `pipeline` with `bind_groups` (groups 0, 1, ...) in a compute pass labelled `owner`, inside its
/// debug group and timer scope.
pub fn dispatch(
    encoder: &mut wgpu::CommandEncoder,
    timer: Timer,
    owner: &str,
    pipeline: &ComputePipeline,
    bind_groups: &[&wgpu::BindGroup],
    workgroups: Workgroups,
) {
    let groups: Vec<(u32, &wgpu::BindGroup)> = bind_groups.iter().enumerate().map(|(i, g)| (i as u32, *g)).collect();
    dispatch_steps(encoder, timer, owner, &[(pipeline, &groups, workgroups)]);
}

/// One dispatch of a multi-step pass: its pipeline, its bind groups by group index, its workgroups.
pub type DispatchStep<'a> = (&'a ComputePipeline, &'a [(u32, &'a wgpu::BindGroup)], Workgroups<'a>);

/// Runs several dispatches as one pass `owner`: each in its own compute pass (so that one may read what
/// the one before wrote, e.g. its indirect arguments), all inside one debug group and timer scope.
pub fn dispatch_steps(encoder: &mut wgpu::CommandEncoder, timer: Timer, owner: &str, steps: &[DispatchStep]) {
    let query = timer.begin(owner, encoder);
    // The scope starts with the first compute pass and ends with the last.
    let writes = query.as_ref().and_then(|q| q.compute_pass_timestamp_writes());
    let last = steps.len().saturating_sub(1);
    for (n, (pipeline, groups, workgroups)) in steps.iter().enumerate() {
        let timestamp_writes = writes.as_ref().and_then(|w| {
            let begin = if n == 0 { w.beginning_of_pass_write_index } else { None };
            let end = if n == last { w.end_of_pass_write_index } else { None };
            (begin.is_some() || end.is_some()).then_some(wgpu::ComputePassTimestampWrites {
                query_set: w.query_set,
                beginning_of_pass_write_index: begin,
                end_of_pass_write_index: end,
            })
        });
        let mut pass =
            encoder.begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some(owner), timestamp_writes });
        pass.set_pipeline(&pipeline.pipeline);
        for (i, group) in groups.iter() {
            pass.set_bind_group(*i, *group, &[]);
        }
        WORK.with(|w| {
            if let Some(work) = w.borrow_mut().as_mut() {
                work.push(DispatchWork {
                    scope: owner.to_string(),
                    workgroup_size: pipeline.workgroup_size,
                    workgroups: match workgroups {
                        Workgroups::Direct(groups) => WorkgroupCount::Direct(*groups),
                        Workgroups::Indirect { buffer, offset } => {
                            WorkgroupCount::Indirect { buffer: (*buffer).clone(), offset: *offset }
                        }
                    },
                });
            }
        });
        match workgroups {
            Workgroups::Direct([x, y, z]) => pass.dispatch_workgroups(*x, *y, *z),
            Workgroups::Indirect { buffer, offset } => pass.dispatch_workgroups_indirect(buffer, *offset),
        }
    }
    timer.end(encoder, query);
}

#[cfg(test)]
mod tests {
    use super::*;

    bind_group! {
        /// A test group.
        struct TestBindings {
            frame: Uniform,
            t_hit_map: Texture,
            inscatter_out: StorageTexture(wgpu::TextureFormat::Rgba32Float),
        }
    }

    const SHADER: &str = "@group(0) @binding(0) var<uniform> frame: vec4<f32>;
        @group(0) @binding(1) var t_hit_map: texture_2d<f32>;
        @group(0) @binding(2) var inscatter_out: texture_storage_2d<rgba32float, write>;";

    #[test]
    fn a_declared_group_yields_its_table_in_field_order() {
        let names: Vec<&str> = TestBindings::BINDINGS.iter().map(|b| b.name).collect();
        assert_eq!(names, ["frame", "t_hit_map", "inscatter_out"]);
        assert_eq!(TestBindings::BINDINGS[2].binding, Binding::StorageTexture(wgpu::TextureFormat::Rgba32Float));
        check_binding_names("test", &[Some(TestBindings::BINDINGS)], SHADER).expect("the names agree");
    }

    #[test]
    fn binding_names_that_disagree_with_the_shader_are_refused() {
        let renamed = SHADER.replace("var t_hit_map", "var t_hit");
        let e = check_binding_names("test", &[Some(TestBindings::BINDINGS)], &renamed).unwrap_err().to_string();
        assert!(e.contains("`t_hit` in the shader but `t_hit_map` in the declared table"), "{e}");
        let missing =
            SHADER.replace("@group(0) @binding(2) var inscatter_out", "var<private> inscatter_out_unbound: i32; //");
        let e = check_binding_names("test", &[Some(TestBindings::BINDINGS)], &missing).unwrap_err().to_string();
        assert!(e.contains("the declared `inscatter_out` (@group(0) @binding(2)) is not in the shader"), "{e}");
        let extra = format!("{SHADER}\n@group(0) @binding(3) var<storage> more: array<f32>;");
        let e = check_binding_names("test", &[Some(TestBindings::BINDINGS)], &extra).unwrap_err().to_string();
        assert!(e.contains("`more` (@group(0) @binding(3)) is not in the declared table"), "{e}");
        // Another entry point's group.
        let other = format!("{SHADER}\n@group(1) @binding(0) var<storage> more: array<f32>;");
        check_binding_names("test", &[Some(TestBindings::BINDINGS)], &other).expect("group 1 is not this pipeline's");
    }
}
