//! The per-frame uniform block shared by every GPU pass. Its layout has one source of truth, this struct
//! (`shader_struct!`): the shaders include the WGSL declaration made from it, and the upload bytes are
//! laid out by WGSL's rules. [`FrameUniforms::build`] is the one function that fills it from the scene and the user's settings.
//! Every slot has a name: settings that choose a code path (integrator, overflow) are not uniforms but
//! pipeline-overridable constants of the passes that use them.

use super::layout::shader_struct;

use crate::geometry::spoke_geometry::SpokeGeometry;
use crate::geometry::{CameraFrame, LightFrame};
use crate::medium::Medium;
use crate::settings::RenderSettings;
use crate::spokes::angular_range::AngularRange;

shader_struct! {
/// The per-frame uniforms (`frame` in every pass).
pub struct FrameUniforms {
    pub camera_clip_from_world: [[f32; 4]; 4],
    pub light_clip_from_world: [[f32; 4]; 4],
    pub world_from_light_clip: [[f32; 4]; 4],
    pub light_depth_clip_from_world: [[f32; 4]; 4],
    pub eye: [f32; 3],
    pub camera_far: f32,
    pub camera_forward: [f32; 3],
    pub tan_half_fov_y: f32,
    pub camera_right: [f32; 3],
    pub aspect: f32,
    pub camera_up: [f32; 3],
    /// A spot light's range (no light farther from it), [`NO_RANGE`] without one.
    pub light_range: f32,
    /// A spot light's apex; a directional light's box's near-face centre, with `light_forward` its
    /// direction and `light_far` its depth. The kind itself is no uniform: it selects the pipelines
    /// ([`super::VariantKey`]).
    pub light_position: [f32; 3],
    pub light_far: f32,
    pub light_forward: [f32; 3],
    pub tan_half_light_fov: f32,
    /// The light's emission in its kind's unit (a spot light's intensity, the sun's irradiance), RGB.
    pub light_intensity: [f32; 3],
    pub eye_clip: [f32; 4],
    pub baseline: [f32; 3],
    /// A directional light's box across (the larger of its width and height), 0 for a spot light: the
    /// surface shadow test's texel size.
    pub light_box_extent: f32,
    pub epipole: [f32; 2],
    pub angular_start: f32,
    pub angular_width: f32,
    pub width: u32,
    pub height: u32,
    pub shadow_map: u32,
    pub steps: u32,
    pub spokes: u32,
    pub max_segments: u32,
    /// Cosines of the spot cone's outer and inner half-angles; [`NO_CONE`] for a light without a cone.
    pub cone_cos_outer: f32,
    pub cone_cos_inner: f32,
    /// The medium per channel: σ_s (RGB) with the phase function's g, and σ_a (RGB).
    pub sigma_s: [f32; 3],
    pub g: f32,
    pub sigma_a: [f32; 3],
    /// 1 where the maps' projection is tilted from the lit frustum (`lit_clip_from_world` differs), else 0.
    pub tilted: f32,
    /// The lit frustum (the light shines inside it) and the camera in its clip space; `light_clip_from_world`
    /// is the maps' and spokes' projection, tilted from it for a camera in the light's plane.
    pub lit_clip_from_world: [[f32; 4]; 4],
    pub lit_eye_clip: [f32; 4],
}
}

/// `cone_cos_outer` of a light without a cone (below every cosine).
pub const NO_CONE: f32 = -2.0;

/// `light_range` of a light without a range.
pub const NO_RANGE: f32 = -1.0;

/// Near plane of the camera's rasterisation projection, as a fraction of its far distance.
pub const CAMERA_NEAR_FRACTION: f32 = 1e-5;

impl FrameUniforms {
    /// Fills the uniforms for one frame from the camera, light and medium. `radial` carries the spoke geometry and angular range when a
    /// spoke method runs.
    pub fn build(
        medium: &Medium,
        camera: &CameraFrame,
        light: &LightFrame,
        settings: &RenderSettings,
        radial: Option<(&SpokeGeometry, AngularRange)>,
    ) -> Self {
        let view = glam::camera::rh::view::look_at_mat4(camera.position, camera.position + camera.forward, camera.up);
        let proj = glam::camera::rh::proj::directx::perspective(
            camera.fov_y,
            camera.aspect,
            camera.far * CAMERA_NEAR_FRACTION,
            camera.far,
        );
        let epi_fallback;
        let (epi, range) = match radial {
            Some((epi, range)) => (epi, range),
            None => {
                epi_fallback = SpokeGeometry::new(camera.position, light);
                (&epi_fallback, AngularRange::FULL)
            }
        };
        let m = medium;
        Self {
            camera_clip_from_world: (proj * view).to_cols_array_2d(),
            light_clip_from_world: light.light_clip_from_world.to_cols_array_2d(),
            world_from_light_clip: light.world_from_light_clip.to_cols_array_2d(),
            light_depth_clip_from_world: light.depth_clip_from_world().to_cols_array_2d(),
            eye: camera.position.to_array(),
            camera_far: camera.far,
            camera_forward: camera.forward.to_array(),
            tan_half_fov_y: camera.tan_half_fov_y,
            camera_right: camera.right.to_array(),
            aspect: camera.aspect,
            camera_up: camera.up.to_array(),
            light_range: light.range.unwrap_or(NO_RANGE),
            light_position: light.position.to_array(),
            light_far: light.far,
            light_forward: light.forward.to_array(),
            tan_half_light_fov: light.tan_half_fov_y(),
            light_intensity: light.emission.to_array(),
            eye_clip: epi.eye_clip.to_array(),
            baseline: epi.baseline.to_array(),
            light_box_extent: light.box_size.max_element(),
            epipole: epi.epipole.to_array(),
            angular_start: range.start,
            angular_width: range.width,
            width: camera.width,
            height: camera.height,
            shadow_map: settings.shadow_map,
            steps: settings.steps,
            spokes: settings.spokes,
            max_segments: settings.max_segments,
            cone_cos_outer: light.cone.map_or(NO_CONE, |c| c.cos_outer),
            cone_cos_inner: light.cone.map_or(NO_CONE, |c| c.cos_inner),
            sigma_s: m.sigma_s.to_array(),
            g: m.g,
            sigma_a: m.sigma_a.to_array(),
            tilted: light.is_tilted() as u32 as f32,
            lit_clip_from_world: light.lit_clip_from_world.to_cols_array_2d(),
            lit_eye_clip: light.lit_clip_of_point(camera.position).to_array(),
        }
    }
}
