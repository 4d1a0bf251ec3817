// light_kind.wgsl — everything that depends on the light's kind, in one place: twins of LightFrame's
// per-kind functions (src/geometry/mod.rs) and of the in-scatter's (src/light/: the ray's relation to the
// light, the density, the march's sample, the glow, a closed-form walk tail). The kind is the
// pipeline-overridable constant LIGHT_KIND, one of the LIGHT_KIND_* constants (scene::LightKind's
// discriminants): every pipeline whose code depends on the kind is compiled for the frame's light
// (gpu::VariantKey), so no pass branches on the kind at run time. A spot light's `light_position` is its
// apex; a directional light's is its box's near-face centre, with `light_forward` its direction and
// `light_far` its depth. The other pieces ask this file's functions and accessors, never LIGHT_KIND.
//
// Every function below that depends on the kind switches on LIGHT_KIND with a case naming each kind (the
// spot light's also takes `default`, which WGSL requires). Adding a kind: its constant here, and its case
// in each switch: WGSL has no exhaustive match, so the test `every_kind_switch_names_every_kind`
// (gpu/mod.rs) lists the switches that miss one, and the twin tests, where their cases cover the kind,
// check the arms.

const LIGHT_KIND_SPOT: u32 = 0u;
const LIGHT_KIND_DIRECTIONAL: u32 = 1u;
override LIGHT_KIND: u32 = LIGHT_KIND_SPOT;

// Whether the lit volume starts at the light's near face (the directional box), so that a camera ray is
// clipped there too; a spot light lights the medium before its near plane (LightKind::lit_from_near_face).
fn light_lit_from_near_face() -> bool {
    switch LIGHT_KIND {
        case LIGHT_KIND_DIRECTIONAL: {
            return true;
        }
        case LIGHT_KIND_SPOT, default: {
            return false;
        }
    }
}

// Whether the light can have a range (a sphere around a point light).
fn light_has_range() -> bool {
    switch LIGHT_KIND {
        case LIGHT_KIND_DIRECTIONAL: {
            return false;
        }
        case LIGHT_KIND_SPOT, default: {
            return true;
        }
    }
}

// Whether the in-scatter along a camera ray peaks where the ray passes closest to the light, so that a march
// steps in equal angles seen from it (traditional::Spacing::Equiangular); a directional light's does not.
fn light_peaks_at_closest_approach() -> bool {
    switch LIGHT_KIND {
        case LIGHT_KIND_DIRECTIONAL: {
            return false;
        }
        case LIGHT_KIND_SPOT, default: {
            return true;
        }
    }
}

// The light path to a point: from the point light, or from the directional light's near face along its
// direction (negative before it).
// twin: crate::geometry::LightFrame::light_path
fn light_path(u: FrameUniforms, point: vec3<f32>) -> f32 {
    switch LIGHT_KIND {
        case LIGHT_KIND_DIRECTIONAL: {
            return dot(point - u.light_position, u.light_forward);
        }
        case LIGHT_KIND_SPOT, default: {
            return length(point - u.light_position);
        }
    }
}

// The light path where the maps' light ray through NDC point `ndc` crosses the projection's near plane:
// the front map's cap over a closed solid that the near plane cuts.
// twin: crate::geometry::LightFrame::near_plane_path
fn near_plane_path(u: FrameUniforms, ndc: vec2<f32>) -> f32 {
    let p = u.world_from_light_clip * vec4<f32>(ndc, 0.0, 1.0);
    return max(light_path(u, p.xyz / p.w), 0.0);
}

// The unit direction from `point` towards the light.
// twin: crate::geometry::LightFrame::to_light
fn to_light(u: FrameUniforms, point: vec3<f32>) -> vec3<f32> {
    switch LIGHT_KIND {
        case LIGHT_KIND_DIRECTIONAL: {
            return -u.light_forward;
        }
        case LIGHT_KIND_SPOT, default: {
            let d = u.light_position - point;
            return d / length(d);
        }
    }
}

// The light reaching `point` per unit emission, before visibility and attenuation: the point light's cone
// falloff / |x - L|^2, or 1 for a directional light.
// twin: crate::geometry::LightFrame::spreading
fn light_spreading(u: FrameUniforms, point: vec3<f32>) -> f32 {
    switch LIGHT_KIND {
        case LIGHT_KIND_DIRECTIONAL: {
            return 1.0;
        }
        case LIGHT_KIND_SPOT, default: {
            let dist = length(u.light_position - point);
            return light_falloff(u, point) / (dist * dist);
        }
    }
}

// The world size of a shadow-map texel at light path `path`.
// twin: crate::geometry::LightFrame::texel_footprint
fn texel_footprint(u: FrameUniforms, path: f32) -> f32 {
    let res = f32(u.shadow_map);
    switch LIGHT_KIND {
        case LIGHT_KIND_DIRECTIONAL: {
            return u.light_box_extent / res;
        }
        case LIGHT_KIND_SPOT, default: {
            return path * 2.0 * u.tan_half_light_fov / res;
        }
    }
}

// The light ray through a shadow-map point: where it starts (the light, or a directional light's near
// face) and its unit direction.
struct LightRay {
    origin: vec3<f32>,
    dir: vec3<f32>,
}

// It takes the three uniforms it reads, not the whole block: the radial texel calls it once per texel, and
// a block passed by value is copied per call on some drivers.
// twin: crate::geometry::LightFrame::light_ray_through_ndc
fn light_ray_through_ndc(world_from_light_clip: mat4x4<f32>, light_position: vec3<f32>, light_forward: vec3<f32>, ndc: vec2<f32>) -> LightRay {
    switch LIGHT_KIND {
        case LIGHT_KIND_DIRECTIONAL: {
            let p = world_from_light_clip * vec4<f32>(ndc, 0.0, 1.0);
            return LightRay(p.xyz / p.w, light_forward);
        }
        case LIGHT_KIND_SPOT, default: {
            let p = world_from_light_clip * vec4<f32>(ndc, 1.0, 1.0);
            return LightRay(light_position, normalize(p.xyz / p.w - light_position));
        }
    }
}

// A camera ray's relation to the light: its closest approach (t_c, h) to the point light, or a directional
// light's (s_eye, cos_travel): the light path at the eye from the box's near face, and the cosine between
// the light's direction and the ray's.
// twin: crate::geometry::LightFrame::ray_light
fn ray_light_of(u: FrameUniforms, dir: vec3<f32>) -> vec2<f32> {
    switch LIGHT_KIND {
        case LIGHT_KIND_DIRECTIONAL: {
            return vec2<f32>(dot(u.eye - u.light_position, u.light_forward), dot(u.light_forward, dir));
        }
        case LIGHT_KIND_SPOT, default: {
            return ray_light(u.eye, dir, u.light_position);
        }
    }
}

// The light path to x(t) from the ray's relation to the light: |x(t) - L|, or a directional light's
// s_eye + t cos_travel.
// twin: crate::light::RayLight::light_distance
fn light_distance(ray: vec2<f32>, t: f32) -> f32 {
    switch LIGHT_KIND {
        case LIGHT_KIND_DIRECTIONAL: {
            return ray.x + t * ray.y;
        }
        case LIGHT_KIND_SPOT, default: {
            return sqrt(ray.y * ray.y + (t - ray.x) * (t - ray.x));
        }
    }
}

// Henyey–Greenstein's phase as scale · (a + b mu)^(-3/2), set once per ray (twin of traditional::MarchPhase).
struct MarchPhase {
    scale: f32,
    a: f32,
    b: f32,
}

fn march_phase(g: f32) -> MarchPhase {
    return MarchPhase((1.0 - g * g) / (4.0 * PI), 1.0 + g * g, -2.0 * g);
}

// What of a march sample's weight is the same at every sample of the ray: a directional light's phase (its
// phase angle is constant), 0 where march_sample computes its own.
// twin: crate::light::march_ray_phase
fn march_ray_phase(ray: vec2<f32>, g: f32) -> f32 {
    switch LIGHT_KIND {
        case LIGHT_KIND_DIRECTIONAL: {
            return phase_hg(-ray.y, g);
        }
        case LIGHT_KIND_SPOT, default: {
            return 0.0;
        }
    }
}

// The light distance at t and the integrand's geometric weight: phase(mu) / |x - L|^2 (point light) or
// `ray_phase` (march_ray_phase).
// twin: crate::light::march_sample
fn march_sample(ray: vec2<f32>, t: f32, phase: MarchPhase, ray_phase: f32) -> vec2<f32> {
    switch LIGHT_KIND {
        case LIGHT_KIND_DIRECTIONAL: {
            return vec2<f32>(ray.x + t * ray.y, ray_phase);
        }
        case LIGHT_KIND_SPOT, default: {
            let offset = t - ray.x;
            let dist2 = ray.y * ray.y + offset * offset;
            let inv_dist = inverseSqrt(dist2);
            let mu = -offset * inv_dist;
            let x = inverseSqrt(phase.a + phase.b * mu);
            return vec2<f32>(dist2 * inv_dist, phase.scale * x * x * x * inv_dist * inv_dist);
        }
    }
}

// T(t) sigma_s p(mu) T_L per unit irradiance for a directional light, `ray` = (s_eye, cos_travel).
// twin: crate::light::directional::directional_density
fn directional_density(m: Channel, ray: vec2<f32>, t: f32) -> f32 {
    return m.sigma_s * phase_hg(-ray.y, m.g) * transmittance(m.sigma_s + m.sigma_a, t + ray.x + t * ray.y);
}

// T(t) sigma_s p(mu) T_L / |x - L|^2 per unit intensity; `ray` = (t_c, h) (directional: see above).
// twin: crate::light::inscatter_density
fn inscatter_density(m: Channel, ray: vec2<f32>, t: f32) -> f32 {
    switch LIGHT_KIND {
        case LIGHT_KIND_DIRECTIONAL: {
            return directional_density(m, ray, t);
        }
        case LIGHT_KIND_SPOT, default: {
            let dist2 = ray.y * ray.y + (t - ray.x) * (t - ray.x);
            let dist = sqrt(dist2);
            let mu = -(t - ray.x) / dist;
            return m.sigma_s * phase_hg(mu, m.g) * transmittance(m.sigma_s + m.sigma_a, t + dist) / dist2;
        }
    }
}

// What epipolar sampling interpolates is the in-scatter times this: the ray's distance h from a point
// light (its glow grows as 1/h), 1 for a light without a glow.
// twin: crate::light::glow_scale
fn glow_scale(ray: vec2<f32>) -> f32 {
    switch LIGHT_KIND {
        case LIGHT_KIND_DIRECTIONAL: {
            return 1.0;
        }
        case LIGHT_KIND_SPOT, default: {
            return ray.y;
        }
    }
}

// Whether the kind's walk tail has a closed form, which needs no table (a directional light's): a TailRay
// (airlight.wgsl) then carries its ClosedTail, and inscatter_tail evaluates closed_tail_value. Otherwise
// the tail is the point light's tabulated airlight function.
fn light_tail_is_closed_form() -> bool {
    switch LIGHT_KIND {
        case LIGHT_KIND_DIRECTIONAL: {
            return true;
        }
        case LIGHT_KIND_SPOT, default: {
            return false;
        }
    }
}

// A closed-form tail's per-ray constants (twin of light::directional::DirectionalTail): G(t) = -scale
// (t - t_anchor) exp_ratio(k (t - t_anchor)).
struct ClosedTail {
    scale: f32,
    t_anchor: f32,
    k: f32,
}

// A directional light's tail constants, `ray` = (s_eye, cos_travel).
// twin: crate::light::directional::directional_tail
fn directional_tail(m: Channel, ray: vec2<f32>) -> ClosedTail {
    let sigma_t = m.sigma_s + m.sigma_a;
    var t_anchor = 0.0;
    if (ray.x < 0.0 && ray.y > 0.0) {
        t_anchor = -ray.x / ray.y;
    }
    let exponent = -sigma_t * (ray.x + (1.0 + ray.y) * t_anchor);
    let scale = m.sigma_s * phase_hg(-ray.y, m.g) * exp(min(exponent, 80.0));
    let k = sigma_t * max(1.0 + ray.y, 0.0);
    return ClosedTail(scale, t_anchor, k);
}

// G(t) of a directional light's tail.
// twin: crate::light::directional::directional_tail_value
fn directional_tail_value(tail: ClosedTail, t: f32) -> f32 {
    let dt = max(t - tail.t_anchor, 0.0);
    return -tail.scale * dt * exp_ratio(tail.k * dt);
}

// The closed-form tail of the frame's kind, where light_tail_is_closed_form.
fn closed_tail(m: Channel, ray: vec2<f32>) -> ClosedTail {
    switch LIGHT_KIND {
        case LIGHT_KIND_DIRECTIONAL: {
            return directional_tail(m, ray);
        }
        // The tabulated tail (airlight.wgsl): never asked for a closed form.
        case LIGHT_KIND_SPOT, default: {
            return ClosedTail(0.0, 0.0, 0.0);
        }
    }
}

fn closed_tail_value(tail: ClosedTail, t: f32) -> f32 {
    switch LIGHT_KIND {
        case LIGHT_KIND_DIRECTIONAL: {
            return directional_tail_value(tail, t);
        }
        case LIGHT_KIND_SPOT, default: {
            return 0.0;
        }
    }
}
