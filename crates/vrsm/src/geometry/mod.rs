//! Geometry shared by every method: camera and light frames (projection), clipping a camera ray to the
//! light frustum, and the epipolar mapping of a camera ray onto its spoke of the shadow map.
//!
//! Conventions follow wgpu: light clip space has NDC x, y in [-1, 1] (y up) and z in [0, 1]. Shadow-map
//! texel rows run top to bottom, so row 0 is NDC y = +1.

pub mod clip;
pub mod spoke_geometry;

use glam::{Mat4, Quat, Vec2, Vec3, Vec4, Vec4Swizzles};

use crate::light::point::ray_light;
use crate::light::RayLight;
use crate::scene::{Camera, Light, LightKind};

/// A primary ray with everything every method needs: its light-clip direction, its relation to the light,
/// and the part of it inside the light frustum before the surface it hits.
#[derive(Clone, Copy, Debug)]
pub struct PrimaryRay {
    pub origin: Vec3,
    pub dir: Vec3,
    pub origin_clip: Vec4,
    pub dir_clip: Vec4,
    pub light: RayLight,
    /// `[t_min, t_max]` inside the light frustum (and its cone) and before the hit, if non-empty.
    pub interval: Option<(f32, f32)>,
    /// Where the interval reaches into a soft cone's band of partial intensity: the band's description.
    /// `None` for a ray at full intensity all along its interval (no cone, a hard cone, or the core).
    pub band: Option<ConeBand>,
}

/// A soft spot cone along one primary ray whose interval reaches into the band between its angles.
#[derive(Clone, Copy, Debug)]
pub struct ConeBand {
    /// The part of the interval inside the inner angle (full intensity), if any.
    pub core: Option<(f32, f32)>,
    /// The ray's origin relative to the light, its direction, and the cone's axis.
    pub rel: Vec3,
    pub dir: Vec3,
    pub axis: Vec3,
    pub cone: Cone,
}

impl ConeBand {
    /// The cone's factor on the intensity at ray parameter `t`.
    /// WGSL twin: `band_falloff` in shared.wgsl.
    pub fn falloff(&self, t: f32) -> f32 {
        self.cone.falloff(cos_to_axis(self.rel + t * self.dir, self.axis))
    }
}

/// Cosine of the angle between `v` (from the light) and the unit `axis`; 1 for `v = 0`, the light itself.
/// WGSL twin: `cos_to_axis` in shared.wgsl.
pub fn cos_to_axis(v: Vec3, axis: Vec3) -> f32 {
    let length = v.length();
    if length > 0.0 {
        v.dot(axis) / length
    } else {
        1.0
    }
}

/// The primary ray from `origin` (`origin_clip` in light clip space) along unit `dir`, ending at `t_hit`.
/// WGSL twin: `primary_ray` in shared.wgsl.
pub fn primary_ray(light: &LightFrame, origin: Vec3, origin_clip: Vec4, dir: Vec3, t_hit: f32) -> PrimaryRay {
    let dir_clip = light.clip_of_direction(dir);
    // The lit frustum bounds the interval; the projection's coordinates serve the maps and the spokes.
    let near_bound = light.kind.lit_from_near_face();
    let mut interval = if light.is_tilted() {
        let lit_dir = light.lit_clip_from_world * dir.extend(0.0);
        clip::clip_ray_to_light_frustum(light.lit_clip_of_point(origin), lit_dir, 0.0, t_hit, near_bound)
    } else {
        clip::clip_ray_to_light_frustum(origin_clip, dir_clip, 0.0, t_hit, near_bound)
    };
    let ray_light = light.ray_light(origin, dir);
    if let (Some(range), Some((t_min, t_max)), Some((t_c, h))) = (light.range, interval, ray_light.closest_approach()) {
        interval = clip::clip_ray_to_sphere(t_c, h, range, t_min, t_max);
    }
    let mut band = None;
    if let (Some(cone), Some((t_min, t_max))) = (light.cone, interval) {
        let (rel, axis) = (origin - light.position, light.forward);
        interval = clip::clip_ray_to_cone(rel, dir, axis, cone.cos_outer, t_min, t_max);
        if let (true, Some((t0, t1))) = (cone.is_soft(), interval) {
            let core = clip::clip_ray_to_cone(rel, dir, axis, cone.cos_inner, t0, t1);
            if core != interval {
                band = Some(ConeBand { core, rel, dir, axis, cone });
            }
        }
    }
    PrimaryRay { origin, dir, origin_clip, dir_clip, light: ray_light, interval, band }
}

impl PrimaryRay {
    pub fn at(&self, t: f32) -> Vec3 {
        self.origin + t * self.dir
    }
}

/// A pinhole camera prepared for generating primary rays.
#[derive(Clone, Debug)]
pub struct CameraFrame {
    pub position: Vec3,
    pub forward: Vec3,
    pub right: Vec3,
    pub up: Vec3,
    /// Vertical field of view (radians).
    pub fov_y: f32,
    /// tan(fov_y / 2).
    pub tan_half_fov_y: f32,
    pub aspect: f32,
    pub width: u32,
    pub height: u32,
    /// Distance at which a ray that hits nothing ends.
    pub far: f32,
}

impl CameraFrame {
    pub fn new(camera: &Camera) -> Self {
        let forward = (camera.target - camera.position).normalize();
        let right = forward.cross(camera.up).normalize();
        let up = right.cross(forward);
        Self {
            position: camera.position,
            forward,
            right,
            up,
            fov_y: camera.fov_y_deg.to_radians(),
            tan_half_fov_y: (camera.fov_y_deg.to_radians() * 0.5).tan(),
            aspect: camera.width as f32 / camera.height as f32,
            width: camera.width,
            height: camera.height,
            far: camera.far,
        }
    }

    /// Unit direction through the film point `(x, y)` in pixel units (pixel centres at `i + 0.5`).
    /// WGSL twin: `ray_through` in shared.wgsl.
    pub fn ray_through(&self, x: f32, y: f32) -> Vec3 {
        let ndc_x = 2.0 * x / self.width as f32 - 1.0;
        let ndc_y = 1.0 - 2.0 * y / self.height as f32;
        (self.forward
            + self.right * (ndc_x * self.tan_half_fov_y * self.aspect)
            + self.up * (ndc_y * self.tan_half_fov_y))
            .normalize()
    }

    /// Unit direction through the centre of pixel `(px, py)`.
    /// WGSL twin: `pixel_ray` in shared.wgsl.
    pub fn pixel_ray(&self, px: u32, py: u32) -> Vec3 {
        self.ray_through(px as f32 + 0.5, py as f32 + 0.5)
    }

    /// The film point (pixel units) that direction `d` projects to, if it points in front of the camera.
    pub fn pixel_of_direction(&self, d: Vec3) -> Option<Vec2> {
        let depth = d.dot(self.forward);
        if !(depth > 1e-12 * d.length()) {
            return None;
        }
        let ndc_x = d.dot(self.right) / depth / (self.tan_half_fov_y * self.aspect);
        let ndc_y = d.dot(self.up) / depth / self.tan_half_fov_y;
        Some(Vec2::new((ndc_x + 1.0) * 0.5 * self.width as f32, (1.0 - ndc_y) * 0.5 * self.height as f32))
    }

    /// The four edge directions of the view frustum (its corner rays), which generate the whole cone of
    /// primary-ray directions.
    pub fn corner_rays(&self) -> [Vec3; 4] {
        let (w, h) = (self.width as f32, self.height as f32);
        [self.ray_through(0.0, 0.0), self.ray_through(w, 0.0), self.ray_through(w, h), self.ray_through(0.0, h)]
    }
}

/// A light prepared for projection: the frustum-confined point light, or the box-confined directional
/// light, whose projection is orthographic (`kind`; docs/design.md, "The directional light"). For a
/// directional light `position` is the centre of the box's near face, `forward` the direction the light
/// travels in, `near` 0 and `far` the box's depth; light clip space has `w = 1` everywhere, so the epipole
/// is always finite.
///
/// Two frusta from the light's position: the **lit** one, the scene's (`lit_clip_from_world`, which bounds
/// the light), and the **projection** of the shadow maps and the spokes (`light_clip_from_world`, with
/// `map_forward`, `up`, `fov_y` and `aspect`). They are the same except for a camera in the lit frustum's
/// plane, whose epipole is at infinity: [`LightFrame::for_spokes`] then tilts the projection towards the
/// camera so that its epipole is finite, and widens it to hold the lit frustum (docs/design.md, "A camera
/// in the light's plane").
#[derive(Clone, Debug)]
pub struct LightFrame {
    pub kind: LightKind,
    pub position: Vec3,
    /// The projection's up vector, field of view and aspect.
    pub up: Vec3,
    pub fov_y: f32,
    pub aspect: f32,
    /// The light's axis: the lit frustum's and the spot cone's.
    pub forward: Vec3,
    /// The projection's axis (`forward` unless tilted).
    pub map_forward: Vec3,
    pub near: f32,
    pub far: f32,
    /// A directional light's box across (width, height); zero for a spot light.
    pub box_size: Vec2,
    /// The light's emission in its kind's unit ([`Light::emission`]): a spot light's radiant intensity on
    /// the axis (W/sr), a directional light's irradiance (W/m²), per channel.
    pub emission: Vec3,
    /// The spot cone around `forward`, if any.
    pub cone: Option<Cone>,
    /// No light farther than this from `position` (a spot light's range), if any.
    pub range: Option<f32>,
    /// The projection of the shadow maps and the spokes.
    pub light_clip_from_world: Mat4,
    pub world_from_light_clip: Mat4,
    /// The lit frustum: the light shines inside it.
    pub lit_clip_from_world: Mat4,
}

/// How far from the projection's axis a tilted projection leaves the camera (see [`LightFrame::tilted`]):
/// its epipole then lies at `tan(80°) / tan(fov_y / 2)`, a few NDC units away.
pub const TILTED_CAMERA_ANGLE_DEG: f32 = 80.0;

impl LightFrame {
    pub fn new(light: &Light) -> Self {
        let pose = light.pose();
        let forward = (pose.target - pose.position).normalize();
        let up = pose.up.normalize();
        let view = glam::camera::rh::view::look_at_mat4(pose.position, pose.target, up);
        // The projection, and what the rest of the frame needs of the kind.
        let (proj, fov_y, aspect, near, far, box_size, cone, range) = match light {
            Light::Spot(l) => (
                glam::camera::rh::proj::directx::perspective(l.fov_y_deg.to_radians(), l.aspect, l.near, l.far),
                l.fov_y_deg.to_radians(),
                l.aspect,
                l.near,
                l.far,
                Vec2::ZERO,
                l.cone.map(|c| Cone {
                    cos_outer: c.outer_deg.to_radians().cos(),
                    cos_inner: c.inner_deg.to_radians().cos(),
                }),
                l.range,
            ),
            Light::Directional(l) => {
                let (x, y) = (0.5 * l.width, 0.5 * l.height);
                let proj = glam::camera::rh::proj::directx::orthographic(-x, x, -y, y, 0.0, l.depth);
                (proj, 0.0, l.width / l.height, 0.0, l.depth, Vec2::new(l.width, l.height), None, None)
            }
        };
        let light_clip_from_world = proj * view;
        Self {
            kind: light.kind(),
            position: pose.position,
            up,
            fov_y,
            aspect,
            forward,
            map_forward: forward,
            near,
            far,
            box_size,
            emission: light.emission(),
            cone,
            range,
            light_clip_from_world,
            world_from_light_clip: light_clip_from_world.inverse(),
            lit_clip_from_world: light_clip_from_world,
        }
    }

    /// The frame for the spoke methods seen from `eye`: [`LightFrame::new`], or, for a camera in the light's
    /// plane (epipole at infinity), [`LightFrame::tilted`] towards it where that can hold the lit frustum.
    pub fn for_spokes(light: &Light, eye: Vec3) -> Self {
        let frame = Self::new(light);
        let in_plane = spoke_geometry::SpokeGeometry::new(eye, &frame).degeneracy(&frame)
            == Some(spoke_geometry::Degeneracy::CameraInLightPlane);
        if in_plane {
            if let Some(tilted) = frame.tilted(eye) {
                return tilted;
            }
        }
        frame
    }

    /// Whether the projection differs from the lit frustum.
    pub fn is_tilted(&self) -> bool {
        self.map_forward != self.forward
    }

    /// This frame with its projection turned towards `eye` until `eye` is [`TILTED_CAMERA_ANGLE_DEG`] from
    /// its axis, and widened (symmetrically) to hold the lit frustum's four edges. `None` where the lit
    /// frustum is too wide for that (its edges more than 89° from the tilted axis) or `eye` lies on the axis.
    pub fn tilted(&self, eye: Vec3) -> Option<Self> {
        match self.kind {
            LightKind::Directional => return None, // its epipole is always finite
            LightKind::Spot => {}
        }
        let to_eye = (eye - self.position).normalize_or_zero();
        let k = self.forward.cross(to_eye);
        if k.length() < 1e-6 {
            return None;
        }
        let gamma = self.forward.dot(to_eye).clamp(-1.0, 1.0).acos();
        let theta = gamma - TILTED_CAMERA_ANGLE_DEG.to_radians();
        let map_forward = (Quat::from_axis_angle(k.normalize(), theta) * self.forward).normalize();
        let up = (self.up - self.up.dot(map_forward) * map_forward).try_normalize()?;
        let right = map_forward.cross(up);
        // The lit frustum's edges in the tilted basis: all in front, within 89°.
        let (mut tan_x, mut tan_y) = (0.0f32, 0.0f32);
        for (x, y) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
            let d = self.direction_through_ndc(Vec2::new(x, y));
            let z = d.dot(map_forward);
            if !(z > 89f32.to_radians().cos()) {
                return None;
            }
            tan_x = tan_x.max(d.dot(right).abs() / z);
            tan_y = tan_y.max(d.dot(up).abs() / z);
        }
        // A little margin, so that the lit frustum's edges stay inside the maps after rounding.
        let (tan_x, tan_y) = (tan_x * 1.001, tan_y * 1.001);
        let (fov_y, aspect) = (2.0 * tan_y.atan(), tan_x / tan_y);
        let view = glam::camera::rh::view::look_at_mat4(self.position, self.position + map_forward, up);
        let proj = glam::camera::rh::proj::directx::perspective(fov_y, aspect, self.near, self.far);
        let light_clip_from_world = proj * view;
        Some(Self {
            up,
            fov_y,
            aspect,
            map_forward,
            light_clip_from_world,
            world_from_light_clip: light_clip_from_world.inverse(),
            ..self.clone()
        })
    }

    /// The light's projection with the far plane at infinity (same x and y as `light_clip_from_world`):
    /// the depth passes keep faces beyond the far distance, which still bound solids.
    /// A directional light's depth passes reach [`DIRECTIONAL_DEPTH_REACH`] times its depth instead.
    pub fn depth_clip_from_world(&self) -> Mat4 {
        let view = glam::camera::rh::view::look_at_mat4(self.position, self.position + self.map_forward, self.up);
        let proj = match self.kind {
            LightKind::Spot => {
                glam::camera::rh::proj::directx::perspective_infinite(self.fov_y, self.aspect, self.near)
            }
            LightKind::Directional => {
                let (x, y, far) = (0.5 * self.box_size.x, 0.5 * self.box_size.y, self.far * DIRECTIONAL_DEPTH_REACH);
                glam::camera::rh::proj::directx::orthographic(-x, x, -y, y, 0.0, far)
            }
        };
        proj * view
    }

    /// Where the light is seen from `p`: the vector to a point light and its length, or a directional
    /// light's direction reversed with an infinite length (its light comes from infinity). The spokes'
    /// baseline and the screen epipole are the light's direction seen from the eye.
    pub fn towards_light(&self, p: Vec3) -> (Vec3, f32) {
        match self.kind {
            LightKind::Spot => {
                let to_light = self.position - p;
                (to_light, to_light.length())
            }
            LightKind::Directional => (-self.forward, f32::INFINITY),
        }
    }

    /// How far the light ray through a point at light path `path` runs back towards the light: `path`, to a
    /// point light, or to infinity for a directional light. The maps' cap over a solid that the near plane
    /// cuts counts the surfaces that way crosses.
    pub fn reach_back_to_light(&self, path: f32) -> f32 {
        match self.kind {
            LightKind::Spot => path,
            LightKind::Directional => f32::INFINITY,
        }
    }

    /// How far a shadow ray from `point` towards the light can meet an occluder: the length of the part of
    /// the segment that lies beyond the near plane (nearer geometry casts no shadow); 0 when `point` itself
    /// is nearer. For a directional light, the way back to the near face.
    pub fn shadow_ray_reach(&self, point: Vec3) -> f32 {
        match self.kind {
            LightKind::Directional => return self.light_path(point).max(0.0),
            LightKind::Spot => {}
        }
        let to_light = self.position - point;
        let depth = -to_light.dot(self.forward);
        if !(depth > self.near) {
            return 0.0;
        }
        to_light.length() * (1.0 - self.near / depth)
    }

    /// Why the spokes cannot use an epipole this far out: the camera lies in a point light's plane, or far
    /// beside a directional light's box.
    pub fn far_epipole_degeneracy(&self) -> spoke_geometry::Degeneracy {
        match self.kind {
            LightKind::Spot => spoke_geometry::Degeneracy::CameraInLightPlane,
            LightKind::Directional => spoke_geometry::Degeneracy::FarBesideBox,
        }
    }

    /// The distance light travels through the medium to reach `p`: from the point light, or from the
    /// directional light's near face along its direction (negative before it). The shadow maps store it
    /// for the first faces, and the light-path attenuation is `exp(−σ_t · light_path)`.
    /// WGSL twin: `light_path` in light_kind.wgsl.
    pub fn light_path(&self, p: Vec3) -> f32 {
        match self.kind {
            LightKind::Spot => (p - self.position).length(),
            LightKind::Directional => (p - self.position).dot(self.forward),
        }
    }

    /// The light path ([`Self::light_path`]) of the point where the shadow maps' light ray through NDC point
    /// `ndc` crosses the projection's near plane: the front map's value where that ray starts inside a
    /// closed solid the near plane cuts (0 for a directional light, whose near plane is its box's near
    /// face).
    /// WGSL twin: `near_plane_path` in light_kind.wgsl.
    pub fn near_plane_path(&self, ndc: Vec2) -> f32 {
        let p = self.world_from_light_clip * Vec4::new(ndc.x, ndc.y, 0.0, 1.0);
        self.light_path(p.xyz() / p.w).max(0.0)
    }

    /// The unit direction from `p` towards the light.
    /// WGSL twin: `to_light` in light_kind.wgsl.
    pub fn to_light(&self, p: Vec3) -> Vec3 {
        match self.kind {
            LightKind::Spot => (self.position - p).normalize_or_zero(),
            LightKind::Directional => -self.forward,
        }
    }

    /// The light reaching `p` per unit emission, before visibility and attenuation: the point light's
    /// `falloff / |p − L|²`, or 1 (irradiance) for a directional light.
    /// WGSL twin: `light_spreading` in light_kind.wgsl.
    pub fn spreading(&self, p: Vec3) -> f32 {
        match self.kind {
            LightKind::Spot => self.falloff(p) / (p - self.position).length_squared(),
            LightKind::Directional => 1.0,
        }
    }

    /// The world size of a shadow-map texel of `resolution` at light path `path` (its larger side).
    /// WGSL twin: `texel_footprint` in light_kind.wgsl.
    pub fn texel_footprint(&self, path: f32, resolution: u32) -> f32 {
        match self.kind {
            LightKind::Spot => path * 2.0 * self.tan_half_fov_y() / resolution as f32,
            LightKind::Directional => self.box_size.max_element() / resolution as f32,
        }
    }

    /// A camera ray's relation to the light ([`RayLight`]).
    /// WGSL twin: `ray_light_of` in light_kind.wgsl.
    pub fn ray_light(&self, origin: Vec3, dir: Vec3) -> RayLight {
        match self.kind {
            LightKind::Spot => ray_light(origin, dir, self.position),
            LightKind::Directional => {
                RayLight::Directional { s_eye: self.light_path(origin), cos_travel: self.forward.dot(dir) }
            }
        }
    }

    /// Whether homogeneous lit-clip coordinates lie inside the lit volume: the pyramid up to the far
    /// plane, and a directional light's box from its near face on ([`clip_inside_frustum`]).
    pub fn clip_inside(&self, c: Vec4) -> bool {
        clip_inside_frustum(c, self.kind.lit_from_near_face())
    }

    /// Homogeneous coordinates of a world point in the lit frustum's clip space.
    pub fn lit_clip_of_point(&self, p: Vec3) -> Vec4 {
        self.lit_clip_from_world * p.extend(1.0)
    }

    /// Homogeneous light-clip coordinates (the projection's) of a world point.
    pub fn clip_of_point(&self, p: Vec3) -> Vec4 {
        self.light_clip_from_world * p.extend(1.0)
    }

    /// Homogeneous light-clip coordinates of a world direction (w = 0).
    pub fn clip_of_direction(&self, d: Vec3) -> Vec4 {
        self.light_clip_from_world * d.extend(0.0)
    }

    /// tan(fov_y / 2) of the light frustum.
    pub fn tan_half_fov_y(&self) -> f32 {
        (self.fov_y * 0.5).tan()
    }

    /// Whether a world point is lit by the light if nothing occludes it: inside its pyramid up to the far
    /// plane (inclusive bounds) and inside its cone. Points nearer than the near plane are inside.
    pub fn contains(&self, p: Vec3) -> bool {
        self.clip_inside(self.lit_clip_of_point(p)) && self.in_range(p) && self.falloff(p) > 0.0
    }

    /// Whether `p` is within the light's range (always, without one).
    /// WGSL twin: `in_range` in shared.wgsl.
    pub fn in_range(&self, p: Vec3) -> bool {
        self.range.is_none_or(|range| (p - self.position).length_squared() <= range * range)
    }

    /// The cone's factor on the intensity at world point `p`: 1 without a cone.
    /// WGSL twin: `light_falloff` in shared.wgsl.
    pub fn falloff(&self, p: Vec3) -> f32 {
        self.cone.map_or(1.0, |c| c.falloff(cos_to_axis(p - self.position, self.forward)))
    }

    /// Unit world direction of the light ray through NDC point `ndc` of the shadow map.
    pub fn direction_through_ndc(&self, ndc: Vec2) -> Vec3 {
        self.light_ray_through_ndc(ndc).1
    }

    /// The light ray through NDC point `ndc` of the shadow map: where it starts (the point light, or the
    /// point of the directional light's near face) and its unit direction. A point at light path `s` along
    /// it is `origin + s · direction`.
    /// WGSL twin: `light_ray_through_ndc` in light_kind.wgsl.
    pub fn light_ray_through_ndc(&self, ndc: Vec2) -> (Vec3, Vec3) {
        match self.kind {
            LightKind::Spot => {
                let far_point = self.world_from_light_clip * Vec4::new(ndc.x, ndc.y, 1.0, 1.0);
                (self.position, (far_point.xyz() / far_point.w - self.position).normalize())
            }
            LightKind::Directional => {
                let near_point = self.world_from_light_clip * Vec4::new(ndc.x, ndc.y, 0.0, 1.0);
                (near_point.xyz() / near_point.w, self.forward)
            }
        }
    }
}

/// A spot cone prepared for the methods: cosines of its half-angles.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cone {
    pub cos_outer: f32,
    pub cos_inner: f32,
}

impl Cone {
    /// The intensity factor at cosine `cos_axis` from the axis: `clamp((cos − cos_outer) / (cos_inner −
    /// cos_outer), 0, 1)²`, a step at `cos_outer` for a hard cone.
    /// WGSL twin: `cone_falloff` in shared.wgsl.
    pub fn falloff(&self, cos_axis: f32) -> f32 {
        if cos_axis < self.cos_outer {
            return 0.0;
        }
        let band = self.cos_inner - self.cos_outer;
        if !(band > 0.0) || cos_axis >= self.cos_inner {
            return 1.0;
        }
        let x = (cos_axis - self.cos_outer) / band;
        x * x
    }

    /// Whether the cone has a band of partial intensity.
    pub fn is_soft(&self) -> bool {
        self.cos_inner > self.cos_outer
    }
}

/// Whether homogeneous light-clip coordinates lie inside the lit pyramid up to the far plane (inclusive
/// bounds). A point light's volume has no near bound (see [`clip`]); a directional light's box has one,
/// its near face (`near_bound`), where the light enters.
/// WGSL twin: `clip_inside_frustum` in shadow_pcf.wgsl.
pub fn clip_inside_frustum(c: Vec4, near_bound: bool) -> bool {
    c.w > 0.0 && c.x.abs() <= c.w && c.y.abs() <= c.w && c.z <= c.w && (!near_bound || c.z >= 0.0)
}

/// How far beyond a directional light's depth its depth passes keep faces (a back face there still
/// bounds a solid that reaches into the box).
pub const DIRECTIONAL_DEPTH_REACH: f32 = 16.0;

/// Shadow-map texel addressing shared by every pass that reads or writes a light-space map.
#[derive(Clone, Copy, Debug)]
pub struct TexelGrid {
    pub resolution: u32,
}

impl TexelGrid {
    /// Texel index `(column, row)` containing NDC point `ndc`, or `None` outside [-1, 1]².
    /// WGSL twin: `texel_of_ndc` in shared.wgsl.
    pub fn texel_of_ndc(&self, ndc: Vec2) -> Option<(u32, u32)> {
        let res = self.resolution as f32;
        let u = (ndc.x * 0.5 + 0.5) * res;
        let v = (0.5 - ndc.y * 0.5) * res;
        // NaN fails both comparisons and is rejected with the out-of-range values.
        if !(u >= 0.0 && v >= 0.0 && u <= res && v <= res) {
            return None;
        }
        let last = self.resolution - 1;
        Some(((u as u32).min(last), (v as u32).min(last)))
    }

    /// NDC position of the centre of texel `(column, row)`.
    pub fn ndc_of_texel(&self, column: u32, row: u32) -> Vec2 {
        let res = self.resolution as f32;
        Vec2::new((column as f32 + 0.5) / res * 2.0 - 1.0, 1.0 - (row as f32 + 0.5) / res * 2.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::builtin;

    #[test]
    fn texel_round_trip() {
        let grid = TexelGrid { resolution: 64 };
        for row in [0, 7, 63] {
            for column in [0, 31, 63] {
                assert_eq!(grid.texel_of_ndc(grid.ndc_of_texel(column, row)), Some((column, row)));
            }
        }
        assert_eq!(grid.texel_of_ndc(Vec2::new(1.01, 0.0)), None);
        assert_eq!(grid.texel_of_ndc(Vec2::new(f32::NAN, 0.0)), None);
        // Row 0 is the top of the map (NDC y = +1).
        assert_eq!(grid.texel_of_ndc(Vec2::new(-0.99, 0.99)), Some((0, 0)));
    }

    #[test]
    fn light_direction_through_ndc_projects_back() {
        let scene = builtin::paper();
        let light = LightFrame::new(&scene.lights[0]);
        for ndc in [Vec2::ZERO, Vec2::new(0.5, -0.3), Vec2::new(-0.9, 0.9)] {
            let d = light.direction_through_ndc(ndc);
            let c = light.clip_of_point(light.position + d * 5.0);
            assert!((c.xy() / c.w - ndc).length() < 1e-4, "{ndc} -> {:?}", c.xy() / c.w);
        }
        assert!(light.contains(light.position + light.forward * (light.near + 1.0)));
        assert!(light.contains(light.position + light.forward * (0.5 * light.near)), "lit before the near plane");
        assert!(!light.contains(light.position - light.forward));
        assert!(!light.contains(light.position + light.forward * (light.far * 1.01)));
    }

    #[test]
    fn pixel_of_direction_inverts_ray_through() {
        let cam = CameraFrame::new(&builtin::paper().camera);
        for (x, y) in [(0.0, 0.0), (960.5, 540.5), (1919.0, 3.0), (-200.0, 1500.0)] {
            let p = cam.pixel_of_direction(cam.ray_through(x, y)).unwrap();
            assert!((p - Vec2::new(x, y)).length() < 1e-2, "{x},{y} -> {p}");
        }
        assert!(cam.pixel_of_direction(-cam.forward).is_none());
    }

    #[test]
    fn camera_corner_rays_bound_pixel_rays() {
        let scene = builtin::paper();
        let cam = CameraFrame::new(&scene.camera);
        let corners = cam.corner_rays();
        let centre = cam.pixel_ray(cam.width / 2, cam.height / 2);
        assert!(centre.dot(cam.forward) > 0.999);
        for c in corners {
            assert!(c.dot(cam.forward) < centre.dot(cam.forward));
            assert!((c.length() - 1.0).abs() < 1e-5);
        }
    }
}
