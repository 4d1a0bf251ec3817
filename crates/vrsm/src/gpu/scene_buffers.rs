//! The scene's triangles on the GPU for the camera pass, and as shadow casters for the light depth pass.

use bytemuck::{Pod, Zeroable};
use wgpu::util::DeviceExt;

use super::light_depth::Casters;
use crate::scene::Scene;

/// One vertex of the scene's triangle soup (flat normals, per-mesh albedo).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct SceneVertex {
    pub position: [f32; 3],
    pub normal: [f32; 3],
    pub albedo: [f32; 3],
}

pub const SCENE_VERTEX_ATTRIBUTES: [wgpu::VertexAttribute; 3] =
    wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x3];

/// The scene's triangles on the GPU: closed meshes first, then open ones.
pub struct SceneBuffers {
    pub vertices: wgpu::Buffer,
    pub closed_vertices: u32,
    pub open_vertices: u32,
}

impl SceneBuffers {
    pub fn new(device: &wgpu::Device, scene: &Scene) -> Self {
        let mut closed = Vec::new();
        let mut open = Vec::new();
        for mesh in &scene.meshes {
            let out = if mesh.closed { &mut closed } else { &mut open };
            for t in &mesh.triangles {
                let n = (t[1] - t[0]).cross(t[2] - t[0]).normalize_or_zero().to_array();
                for v in t {
                    out.push(SceneVertex { position: v.to_array(), normal: n, albedo: mesh.albedo.to_array() });
                }
            }
        }
        let (closed_vertices, open_vertices) = (closed.len() as u32, open.len() as u32);
        closed.extend(open);
        if closed.is_empty() {
            closed.push(SceneVertex::zeroed()); // a buffer may not be empty; nothing is drawn from it
        }
        let vertices = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("scene::vertices"),
            contents: bytemuck::cast_slice(&closed),
            usage: wgpu::BufferUsages::VERTEX,
        });
        Self { vertices, closed_vertices, open_vertices }
    }

    /// The scene as shadow casters for [`super::light_depth::LightDepthPass`].
    pub fn casters(&self) -> Casters<'_> {
        let end = self.closed_vertices + self.open_vertices;
        Casters {
            buffer: &self.vertices,
            stride: std::mem::size_of::<SceneVertex>() as u64,
            closed: 0..self.closed_vertices,
            open: self.closed_vertices..end,
        }
    }

    pub fn vertex_layout() -> wgpu::VertexBufferLayout<'static> {
        wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<SceneVertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &SCENE_VERTEX_ATTRIBUTES,
        }
    }
}
