//! Embedding vrsm's light shafts in a minimal wgpu program that has its own geometry and depth pass and
//! uses none of vrsm's scene code. It draws a floor and a wall with a window, renders its own depth
//! buffer, lets `vrsm::gpu::LightShafts` add the shafts, and writes `embed.png` (in-scatter only).
//!
//!     cargo run --release --example embed

use glam::{Mat4, Vec3};
use vrsm::gpu::{Casters, LightShafts, SceneDepth, ShaftFrame, Timer};
use vrsm::medium::Medium;
use vrsm::scene::{Camera, Light, LightPose, SpotLight};
use vrsm::RenderSettings;
use wgpu::util::DeviceExt;

/// Axis-aligned box as 12 counter-clockwise (outward) triangles.
fn cuboid(lo: Vec3, hi: Vec3, out: &mut Vec<[f32; 3]>) {
    let c = |x: bool, y: bool, z: bool| {
        Vec3::new(if x { hi.x } else { lo.x }, if y { hi.y } else { lo.y }, if z { hi.z } else { lo.z })
    };
    let faces = [
        [c(true, false, false), c(true, true, false), c(true, true, true), c(true, false, true)],
        [c(false, false, false), c(false, false, true), c(false, true, true), c(false, true, false)],
        [c(false, true, false), c(false, true, true), c(true, true, true), c(true, true, false)],
        [c(false, false, false), c(true, false, false), c(true, false, true), c(false, false, true)],
        [c(false, false, true), c(true, false, true), c(true, true, true), c(false, true, true)],
        [c(false, false, false), c(false, true, false), c(true, true, false), c(true, false, false)],
    ];
    for q in faces {
        for v in [q[0], q[1], q[2], q[0], q[2], q[3]] {
            out.push(v.to_array());
        }
    }
}

fn main() -> anyhow::Result<()> {
    let (width, height) = (640u32, 360u32);
    let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
    let adapter = pollster::block_on(wgpu::util::initialize_adapter_from_env_or_default(&instance, None))?;
    let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor::default()))?;
    println!("adapter: {}", adapter.get_info().name);

    // The application's own scene: a floor slab and a wall with a square window (four boxes).
    let mut vertices: Vec<[f32; 3]> = Vec::new();
    cuboid(Vec3::new(-20.0, -5.0, -20.0), Vec3::new(20.0, 0.0, 20.0), &mut vertices);
    for (lo, hi) in [
        (Vec3::new(-3.0, 0.0, -2.0), Vec3::new(-2.5, 1.2, 2.0)),
        (Vec3::new(-3.0, 2.2, -2.0), Vec3::new(-2.5, 3.5, 2.0)),
        (Vec3::new(-3.0, 1.2, -2.0), Vec3::new(-2.5, 2.2, -0.5)),
        (Vec3::new(-3.0, 1.2, 0.5), Vec3::new(-2.5, 2.2, 2.0)),
    ] {
        cuboid(lo, hi, &mut vertices);
    }
    let vertex_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("app::vertices"),
        contents: bytemuck::cast_slice(&vertices),
        usage: wgpu::BufferUsages::VERTEX,
    });

    let camera = Camera {
        position: Vec3::new(5.0, 2.0, 7.0),
        target: Vec3::new(-1.0, 1.5, 0.0),
        up: Vec3::Y,
        fov_y_deg: 55.0,
        far: 60.0,
        width,
        height,
    };
    let light = Light::Spot(SpotLight {
        pose: LightPose { position: Vec3::new(-9.0, 4.0, 0.0), target: Vec3::new(0.0, 1.0, 0.0), up: Vec3::Y },
        fov_y_deg: 40.0,
        aspect: 1.0,
        near: 0.5,
        far: 30.0,
        intensity: Vec3::splat(400.0),
        cone: None,
        range: None,
    });
    let medium = Medium::grey(0.08, 0.01, 0.3);

    // The application's depth pass with its own projection.
    let clip_from_world = glam::camera::rh::proj::directx::perspective(
        camera.fov_y_deg.to_radians(),
        width as f32 / height as f32,
        0.05,
        camera.far,
    ) * glam::camera::rh::view::look_at_mat4(camera.position, camera.target, camera.up);
    let depth = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("app::depth"),
        size: wgpu::Extent3d { width, height, depth_or_array_layers: 1 },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::Depth32Float,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
        view_formats: &[],
    });
    let depth_view = depth.create_view(&Default::default());
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("app::depth_shader"),
        source: wgpu::ShaderSource::Wgsl(
            "@group(0) @binding(0) var<uniform> m: mat4x4<f32>;
             @vertex fn vs(@location(0) p: vec3<f32>) -> @builtin(position) vec4<f32> { return m * vec4<f32>(p, 1.0); }"
                .into(),
        ),
    });
    let matrix = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("app::matrix"),
        contents: bytemuck::cast_slice(&clip_from_world.to_cols_array()),
        usage: wgpu::BufferUsages::UNIFORM,
    });
    let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some("app::depth_pipeline"),
        layout: None,
        vertex: wgpu::VertexState {
            module: &module,
            entry_point: Some("vs"),
            compilation_options: Default::default(),
            buffers: &[Some(wgpu::VertexBufferLayout {
                array_stride: 12,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: &wgpu::vertex_attr_array![0 => Float32x3],
            })],
        },
        primitive: Default::default(),
        depth_stencil: Some(wgpu::DepthStencilState {
            format: wgpu::TextureFormat::Depth32Float,
            depth_write_enabled: Some(true),
            depth_compare: Some(wgpu::CompareFunction::Less),
            stencil: Default::default(),
            bias: Default::default(),
        }),
        multisample: Default::default(),
        fragment: None,
        multiview_mask: None,
        cache: None,
    });
    let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("app::bind"),
        layout: &pipeline.get_bind_group_layout(0),
        entries: &[wgpu::BindGroupEntry { binding: 0, resource: matrix.as_entire_binding() }],
    });

    // The texture that receives the shafts.
    let output = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("app::inscatter"),
        size: wgpu::Extent3d { width, height, depth_or_array_layers: 1 },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::Rgba32Float,
        usage: wgpu::TextureUsages::STORAGE_BINDING | wgpu::TextureUsages::COPY_SRC,
        view_formats: &[],
    });
    let output_view = output.create_view(&Default::default());

    // vrsm: create once, encode every frame.
    let mut shafts = LightShafts::new(&device, &queue, &RenderSettings::default(), width, height, 12)?;
    let mut encoder = device.create_command_encoder(&Default::default());
    {
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("app::depth_pass"),
            color_attachments: &[],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &depth_view,
                depth_ops: Some(wgpu::Operations { load: wgpu::LoadOp::Clear(1.0), store: wgpu::StoreOp::Store }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, &bind, &[]);
        pass.set_vertex_buffer(0, vertex_buffer.slice(..));
        pass.draw(0..vertices.len() as u32, 0..1);
    }
    let plan = shafts.encode(
        &device,
        &queue,
        &mut encoder,
        &ShaftFrame {
            camera: &camera,
            light: &light,
            medium: &medium,
            casters: Casters { buffer: &vertex_buffer, stride: 12, closed: 0..vertices.len() as u32, open: 0..0 },
            depth: SceneDepth::Depth { view: &depth_view, world_from_camera_clip: Mat4::inverse(&clip_from_world) },
            output: &output_view,
        },
        Timer::NONE,
    )?;
    queue.submit([encoder.finish()]);
    println!("method: {:?}{}", plan.method, plan.fallback.map(|f| format!(" ({f})")).unwrap_or_default());
    // Between frames: the adaptive segment buffer grows to what the view needs (an application calls this
    // after each submission; it never waits, so a frame's growth shows a frame or two later, and a frame
    // that needed more marched the spokes that did not fit).
    if shafts.grow_segments_if_needed(&device, &queue)? {
        println!("the segment buffer grew for the next frame");
    }

    let pixels = vrsm::gpu::read_rgba32f(&device, &queue, &output)?;
    let image = vrsm::image_io::Image::new(width, height, pixels.iter().map(|p| Vec3::new(p[0], p[1], p[2])).collect());
    vrsm::image_io::OutputFile::create(std::path::Path::new("embed.png"))?.commit(&image, 1.0)?;
    let mean = image.pixels.iter().map(|p| p.x as f64).sum::<f64>() / image.pixels.len() as f64;
    println!("wrote embed.png (mean in-scatter {mean:.5})");
    Ok(())
}
