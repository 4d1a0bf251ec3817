//! The per-frame uniform block shared by every GPU pass. Its layout has one source of truth, this struct,
//! mirrored by `FrameUniforms` in `shared.wgsl`; a test compares every member offset through naga.
//! [`FrameUniforms::build`] is the one function that fills it from the user's settings.

use bytemuck::{Pod, Zeroable};
use glam::{Mat4, Vec4};

use crate::geometry::epipolar::EpipolarFrame;
use crate::geometry::{CameraFrame, LightFrame};
use crate::radial::angular_range::AngularRange;
use crate::radial::{Integrator, Overflow};
use crate::render::RenderSettings;
use crate::scene::Scene;

#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct FrameUniforms {
    pub camera_clip_from_world: [[f32; 4]; 4],
    pub light_clip_from_world: [[f32; 4]; 4],
    pub world_from_light_clip: [[f32; 4]; 4],
    pub light_depth_clip_from_world: [[f32; 4]; 4],
    pub eye: [f32; 4],
    pub camera_forward: [f32; 4],
    pub camera_right: [f32; 4],
    pub camera_up: [f32; 4],
    pub light_position: [f32; 4],
    pub light_forward: [f32; 4],
    pub light_intensity: [f32; 4],
    pub eye_clip: [f32; 4],
    pub baseline: [f32; 4],
    pub epipole_range: [f32; 4],
    pub medium: [f32; 4],
    pub sizes: [u32; 4],
    pub radial: [u32; 4],
}

/// Near plane of the camera's rasterisation projection, as a fraction of its far distance.
pub const CAMERA_NEAR_FRACTION: f32 = 1e-5;

impl FrameUniforms {
    /// Fills the uniforms for one frame. `radial` carries the epipolar frame and angular range when the
    /// radial method runs.
    pub fn build(
        scene: &Scene,
        camera: &CameraFrame,
        light: &LightFrame,
        settings: &RenderSettings,
        radial: Option<(&EpipolarFrame, AngularRange)>,
    ) -> Self {
        let view = glam::camera::rh::view::look_at_mat4(camera.position, camera.position + camera.forward, camera.up);
        let proj = glam::camera::rh::proj::directx::perspective(
            scene.camera.fov_y_deg.to_radians(),
            camera.aspect,
            camera.far * CAMERA_NEAR_FRACTION,
            camera.far,
        );
        let epi_fallback;
        let (epi, range) = match radial {
            Some((epi, range)) => (epi, range),
            None => {
                epi_fallback = EpipolarFrame::new(camera.position, light);
                (&epi_fallback, AngularRange::FULL)
            }
        };
        let m = &scene.medium;
        let v4 = |v: glam::Vec3, w: f32| v.extend(w).to_array();
        Self {
            camera_clip_from_world: (proj * view).to_cols_array_2d(),
            light_clip_from_world: light.light_clip_from_world.to_cols_array_2d(),
            world_from_light_clip: light.world_from_light_clip.to_cols_array_2d(),
            light_depth_clip_from_world: light.depth_clip_from_world().to_cols_array_2d(),
            eye: v4(camera.position, camera.far),
            camera_forward: v4(camera.forward, camera.tan_half_fov_y),
            camera_right: v4(camera.right, camera.aspect),
            camera_up: v4(camera.up, 0.0),
            light_position: v4(light.position, light.near),
            light_forward: v4(light.forward, light.far),
            light_intensity: v4(light.intensity, (scene.light.fov_y_deg.to_radians() * 0.5).tan()),
            eye_clip: epi.eye_clip.to_array(),
            baseline: v4(epi.baseline, 0.0),
            epipole_range: Vec4::new(epi.epipole.x, epi.epipole.y, range.start, range.width).to_array(),
            medium: [m.sigma_s, m.sigma_a, m.g, m.sigma_t()],
            sizes: [camera.width, camera.height, settings.shadow_map, settings.steps],
            radial: [
                settings.spokes,
                settings.max_segments,
                match settings.integrator {
                    Integrator::Exact => 0,
                    Integrator::Paper => 1,
                },
                match settings.overflow {
                    Overflow::March => 0,
                    Overflow::Drop => 1,
                },
            ],
        }
    }

    pub fn camera_clip_from_world(&self) -> Mat4 {
        Mat4::from_cols_array_2d(&self.camera_clip_from_world)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_matches_wgsl() {
        let module = naga::front::wgsl::parse_str(include_str!("shared.wgsl")).expect("shared.wgsl parses");
        let (handle, ty) = module
            .types
            .iter()
            .find(|(_, t)| t.name.as_deref() == Some("FrameUniforms"))
            .expect("FrameUniforms in WGSL");
        let _ = handle;
        let naga::TypeInner::Struct { members, span } = &ty.inner else { panic!("not a struct") };
        assert_eq!(*span as usize, std::mem::size_of::<FrameUniforms>(), "struct size");
        let rust: [(&str, usize); 17] = [
            ("camera_clip_from_world", std::mem::offset_of!(FrameUniforms, camera_clip_from_world)),
            ("light_clip_from_world", std::mem::offset_of!(FrameUniforms, light_clip_from_world)),
            ("world_from_light_clip", std::mem::offset_of!(FrameUniforms, world_from_light_clip)),
            ("light_depth_clip_from_world", std::mem::offset_of!(FrameUniforms, light_depth_clip_from_world)),
            ("eye", std::mem::offset_of!(FrameUniforms, eye)),
            ("camera_forward", std::mem::offset_of!(FrameUniforms, camera_forward)),
            ("camera_right", std::mem::offset_of!(FrameUniforms, camera_right)),
            ("camera_up", std::mem::offset_of!(FrameUniforms, camera_up)),
            ("light_position", std::mem::offset_of!(FrameUniforms, light_position)),
            ("light_forward", std::mem::offset_of!(FrameUniforms, light_forward)),
            ("light_intensity", std::mem::offset_of!(FrameUniforms, light_intensity)),
            ("eye_clip", std::mem::offset_of!(FrameUniforms, eye_clip)),
            ("baseline", std::mem::offset_of!(FrameUniforms, baseline)),
            ("epipole_range", std::mem::offset_of!(FrameUniforms, epipole_range)),
            ("medium", std::mem::offset_of!(FrameUniforms, medium)),
            ("sizes", std::mem::offset_of!(FrameUniforms, sizes)),
            ("radial", std::mem::offset_of!(FrameUniforms, radial)),
        ];
        assert_eq!(members.len(), rust.len(), "member count");
        for (member, (name, offset)) in members.iter().zip(rust) {
            assert_eq!(member.name.as_deref(), Some(name));
            assert_eq!(member.offset as usize, offset, "offset of {name}");
        }
    }
}
