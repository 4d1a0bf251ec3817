//! What every GPU pass is made of: a declared bind-group layout (each binding named and typed, so that a
//! shader that disagrees fails when the pass is created, naming the pass and the binding), a pipeline
//! created inside an error scope, and a timer scope with a debug group around its work.

use anyhow::{bail, Result};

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
            Binding::StorageTexture(format) => wgpu::BindingType::StorageTexture {
                access: wgpu::StorageTextureAccess::WriteOnly,
                format,
                view_dimension: wgpu::TextureViewDimension::D2,
            },
        };
        wgpu::BindGroupLayoutEntry { binding: index, visibility, ty, count: None }
    }
}

/// The declared bind-group layout of a pass: the table it was made from and the wgpu layout.
#[derive(Clone)]
pub struct DeclaredLayout {
    pub owner: &'static str,
    pub bindings: &'static [BindingDecl],
    pub layout: wgpu::BindGroupLayout,
}

impl DeclaredLayout {
    pub fn new(
        device: &wgpu::Device,
        owner: &'static str,
        visibility: wgpu::ShaderStages,
        bindings: &'static [BindingDecl],
    ) -> Self {
        let entries: Vec<_> = bindings.iter().enumerate().map(|(i, b)| b.layout_entry(i as u32, visibility)).collect();
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some(&format!("{owner}::layout")),
            entries: &entries,
        });
        Self { owner, bindings, layout }
    }

    /// A bind group with `resources` in the order of the declared table.
    pub fn bind(&self, device: &wgpu::Device, resources: &[wgpu::BindingResource]) -> wgpu::BindGroup {
        assert_eq!(
            resources.len(),
            self.bindings.len(),
            "{}: {} resources for {} declared bindings",
            self.owner,
            resources.len(),
            self.bindings.len()
        );
        let entries: Vec<wgpu::BindGroupEntry> = resources
            .iter()
            .enumerate()
            .map(|(i, r)| wgpu::BindGroupEntry { binding: i as u32, resource: r.clone() })
            .collect();
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(&format!("{}::bind_group", self.owner)),
            layout: &self.layout,
            entries: &entries,
        })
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

/// The shader module of `owner`: the shared WGSL followed by `parts`.
pub fn shader_module(device: &wgpu::Device, owner: &str, parts: &[&str]) -> wgpu::ShaderModule {
    device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(&format!("{owner}::shader")),
        source: wgpu::ShaderSource::Wgsl(super::shader_source(parts).into()),
    })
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
/// `layouts` (group 0, 1, ...) and pipeline-overridable `constants`.
pub fn compute_pipeline(
    device: &wgpu::Device,
    owner: &'static str,
    layouts: &[&DeclaredLayout],
    parts: &[&str],
    constants: &[(&str, f64)],
) -> Result<wgpu::ComputePipeline> {
    let groups: Vec<Option<&DeclaredLayout>> = layouts.iter().map(|l| Some(*l)).collect();
    compute_pipeline_at(device, owner, "main", &groups, parts, constants)
}

/// [`compute_pipeline`] for entry point `entry`, with groups that may be left out (`None`).
pub fn compute_pipeline_at(
    device: &wgpu::Device,
    owner: &'static str,
    entry: &str,
    layouts: &[Option<&DeclaredLayout>],
    parts: &[&str],
    constants: &[(&str, f64)],
) -> Result<wgpu::ComputePipeline> {
    let declared: Vec<&DeclaredLayout> = layouts.iter().flatten().copied().collect();
    checked(device, owner, &declared, || {
        let module = shader_module(device, owner, parts);
        let layout = pipeline_layout(device, owner, layouts);
        device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some(&format!("{owner}::{entry}")),
            layout: Some(&layout),
            module: &module,
            entry_point: Some(entry),
            compilation_options: wgpu::PipelineCompilationOptions { constants, ..Default::default() },
            cache: None,
        })
    })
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
    pipeline: &wgpu::ComputePipeline,
    bind_groups: &[&wgpu::BindGroup],
    workgroups: Workgroups,
) {
    let groups: Vec<(u32, &wgpu::BindGroup)> = bind_groups.iter().enumerate().map(|(i, g)| (i as u32, *g)).collect();
    dispatch_steps(encoder, timer, owner, &[(pipeline, &groups, workgroups)]);
}

/// One dispatch of a multi-step pass: its pipeline, its bind groups by group index, its workgroups.
pub type DispatchStep<'a> = (&'a wgpu::ComputePipeline, &'a [(u32, &'a wgpu::BindGroup)], Workgroups<'a>);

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
        pass.set_pipeline(pipeline);
        for (i, group) in groups.iter() {
            pass.set_bind_group(*i, *group, &[]);
        }
        match workgroups {
            Workgroups::Direct([x, y, z]) => pass.dispatch_workgroups(*x, *y, *z),
            Workgroups::Indirect { buffer, offset } => pass.dispatch_workgroups_indirect(buffer, *offset),
        }
    }
    timer.end(encoder, query);
}
