//! The wgpu renderer: the same pipeline as the CPU renderer, as GPU passes a reader of the paper
//! recognises, one module and one WGSL file each:
//!
//! | pass | module | paper |
//! |---|---|---|
//! | light depth: front- and back-face distance maps | [`light_depth`] | 3.3 |
//! | camera: nearest surface distance and its direct light | [`camera`] | — |
//! | angular and radial ranges | CPU, [`crate::radial::angular_range`] | 3.1, 3.2 |
//! | radial shadow map | [`radial_map`] | 3.3 |
//! | shadow segments | [`segments`] | 3.4 |
//! | radial in-scatter (segment walk) | [`radial_inscatter`] | 3.5 |
//! | traditional in-scatter (ray march) | [`traditional`] | 4 |
//! | composite | [`composite`] | — |
//!
//! [`LightShafts`] packages the light-depth and in-scatter passes for embedding in another wgpu
//! application; [`render_gpu`] adds the camera and composite passes around it for `vrsm render`.
//!
//! Every pass is a struct of persistent state made by `new(device, ...)` and run by `encode(...)`, labelled
//! with its owner and wrapped in a debug group and, where the adapter supports timestamps, a timer scope.

pub mod camera;
pub mod composite;
pub mod context;
pub mod light_depth;
pub mod radial_inscatter;
pub mod radial_map;
pub mod renderer;
pub mod segments;
pub mod shafts;
pub mod traditional;
pub mod uniforms;

pub use crate::render::PassTiming;
pub use context::GpuContext;
pub use renderer::{render_gpu, render_gpu_with, FrameTiming, GpuIntermediates, GpuRender, GpuSceneRenderer};
pub use shafts::{Casters, FramePlan, LightShafts, SceneDepth, ShaftFrame};

/// The shared WGSL (uniforms and math) prepended to every pass's shader.
pub const SHARED_WGSL: &str = include_str!("shared.wgsl");
/// The shadow-map march shared by the traditional pass and the radial pass's fallback.
pub const MARCH_WGSL: &str = include_str!("march.wgsl");

/// Builds a shader module from the shared WGSL followed by `parts`.
pub fn shader(device: &wgpu::Device, label: &str, parts: &[&str]) -> wgpu::ShaderModule {
    let mut source = String::from(SHARED_WGSL);
    for p in parts {
        source.push('\n');
        source.push_str(p);
    }
    device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(label),
        source: wgpu::ShaderSource::Wgsl(source.into()),
    })
}

/// Optional per-pass GPU timing through wgpu-profiler's pass timestamp writes.
#[derive(Clone, Copy)]
pub struct Timer<'a> {
    pub profiler: Option<&'a wgpu_profiler::GpuProfiler>,
}

impl Timer<'_> {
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

/// Runs `pass` in a labelled compute pass inside a debug group and timer scope.
pub fn compute_pass(
    encoder: &mut wgpu::CommandEncoder,
    timer: Timer,
    label: &str,
    pass: impl FnOnce(&mut wgpu::ComputePass),
) {
    let query = timer.begin(label, encoder);
    {
        let mut cpass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some(label),
            timestamp_writes: query.as_ref().and_then(|q| q.compute_pass_timestamp_writes()),
        });
        pass(&mut cpass);
    }
    timer.end(encoder, query);
}

/// A single-level 2D texture.
pub fn texture_2d(
    device: &wgpu::Device,
    label: &str,
    width: u32,
    height: u32,
    format: wgpu::TextureFormat,
    usage: wgpu::TextureUsages,
) -> wgpu::Texture {
    device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d { width, height, depth_or_array_layers: 1 },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage,
        view_formats: &[],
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

/// A compute pass: its pipeline (automatic layout, everything in group 0) and its label.
pub struct ComputeKernel {
    pub label: &'static str,
    pub pipeline: wgpu::ComputePipeline,
}

impl ComputeKernel {
    pub fn new(device: &wgpu::Device, label: &'static str, parts: &[&str]) -> Self {
        let module = shader(device, &format!("{label}::shader"), parts);
        let pipeline = compute_pipeline(device, &format!("{label}::pipeline"), &module, "main");
        Self { label, pipeline }
    }

    /// A bind group with `resources` at bindings 0, 1, 2, ... of group 0.
    pub fn bind(&self, device: &wgpu::Device, resources: &[wgpu::BindingResource]) -> wgpu::BindGroup {
        bind_group(device, &format!("{}::bind_group", self.label), &self.pipeline.get_bind_group_layout(0), resources)
    }

    /// Dispatches `workgroups` inside this kernel's debug group and timer scope.
    pub fn encode(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        timer: Timer,
        bind: &wgpu::BindGroup,
        workgroups: [u32; 3],
    ) {
        compute_pass(encoder, timer, self.label, |pass| {
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, bind, &[]);
            pass.dispatch_workgroups(workgroups[0], workgroups[1], workgroups[2]);
        });
    }
}

/// A compute pipeline with an automatic layout.
pub fn compute_pipeline(
    device: &wgpu::Device,
    label: &str,
    module: &wgpu::ShaderModule,
    entry: &str,
) -> wgpu::ComputePipeline {
    device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some(label),
        layout: None,
        module,
        entry_point: Some(entry),
        compilation_options: Default::default(),
        cache: None,
    })
}

/// A bind group for group 0 of `pipeline` with the given resources at bindings 0, 1, 2, ...
pub fn bind_group(
    device: &wgpu::Device,
    label: &str,
    layout: &wgpu::BindGroupLayout,
    resources: &[wgpu::BindingResource],
) -> wgpu::BindGroup {
    let entries: Vec<wgpu::BindGroupEntry> = resources
        .iter()
        .enumerate()
        .map(|(i, r)| wgpu::BindGroupEntry { binding: i as u32, resource: r.clone() })
        .collect();
    device.create_bind_group(&wgpu::BindGroupDescriptor { label: Some(label), layout, entries: &entries })
}

/// Reads a buffer back (blocking).
pub fn read_buffer(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    source: &wgpu::Buffer,
    size: u64,
) -> anyhow::Result<Vec<u8>> {
    let staging = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("readback::staging"),
        size,
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    let mut encoder =
        device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("readback::encoder") });
    encoder.copy_buffer_to_buffer(source, 0, &staging, 0, size);
    queue.submit([encoder.finish()]);
    map_and_read(device, &staging, size)
}

fn map_and_read(device: &wgpu::Device, staging: &wgpu::Buffer, size: u64) -> anyhow::Result<Vec<u8>> {
    let (tx, rx) = std::sync::mpsc::channel();
    staging.map_async(wgpu::MapMode::Read, 0..size, move |r| {
        let _ = tx.send(r);
    });
    device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| anyhow::anyhow!("GPU device lost or timed out while reading back: {e}"))?;
    rx.recv()
        .map_err(|_| anyhow::anyhow!("GPU read-back was cancelled"))?
        .map_err(|e| anyhow::anyhow!("GPU read-back failed: {e}"))?;
    let data = staging.get_mapped_range(0..size).map_err(|e| anyhow::anyhow!("GPU read-back failed: {e:?}"))?.to_vec();
    staging.unmap();
    Ok(data)
}

/// Reads a 2D Rgba32Float texture back as rows of `[f32; 4]`.
pub fn read_rgba32f(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    texture: &wgpu::Texture,
) -> anyhow::Result<Vec<[f32; 4]>> {
    Ok(bytemuck::cast_slice(&read_texture(device, queue, texture, 16)?).to_vec())
}

/// Reads a 2D Rgba8 texture back as tightly packed RGBA bytes.
pub fn read_rgba8(device: &wgpu::Device, queue: &wgpu::Queue, texture: &wgpu::Texture) -> anyhow::Result<Vec<u8>> {
    read_texture(device, queue, texture, 4)
}

/// Reads a 2D R32Float texture back, row-major.
pub fn read_r32f(device: &wgpu::Device, queue: &wgpu::Queue, texture: &wgpu::Texture) -> anyhow::Result<Vec<f32>> {
    Ok(bytemuck::cast_slice(&read_texture(device, queue, texture, 4)?).to_vec())
}

/// Reads a 2D texture with `texel_bytes` per texel back as tightly packed rows.
fn read_texture(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    texture: &wgpu::Texture,
    texel_bytes: u64,
) -> anyhow::Result<Vec<u8>> {
    let (w, h) = (texture.width(), texture.height());
    let row = (w as u64 * texel_bytes).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT as u64)
        * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT as u64;
    let size = row * h as u64;
    let staging = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("readback::texture_staging"),
        size,
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    let mut encoder =
        device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("readback::encoder") });
    encoder.copy_texture_to_buffer(
        texture.as_image_copy(),
        wgpu::TexelCopyBufferInfo {
            buffer: &staging,
            layout: wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(row as u32), rows_per_image: Some(h) },
        },
        wgpu::Extent3d { width: w, height: h, depth_or_array_layers: 1 },
    );
    queue.submit([encoder.finish()]);
    let bytes = map_and_read(device, &staging, size)?;
    let tight = w as usize * texel_bytes as usize;
    let mut out = Vec::with_capacity(tight * h as usize);
    for y in 0..h as usize {
        out.extend_from_slice(&bytes[y * row as usize..y * row as usize + tight]);
    }
    Ok(out)
}
