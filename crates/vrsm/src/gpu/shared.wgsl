// shared.wgsl — the math every vrsm pass shares. A function with a CPU twin
// (src/medium.rs, src/geometry/*, src/spokes/angular_range.rs, src/image_io.rs) has a marker naming the
// twin's Rust path right above it; tests/twins.rs checks the markers and runs both on the same inputs or
// names the tests that compare them. Prepended to every pass's shader source.

// `FrameUniforms`, the per-frame uniforms, is declared once in Rust (src/gpu/uniforms.rs); its WGSL
// declaration is generated from it and prepended to every pass's source before this file.

// cone_cos_outer of a light without a cone (uniforms::NO_CONE).
const NO_CONE: f32 = -2.0;
// light_range of a light without a range (uniforms::NO_RANGE).
const NO_RANGE: f32 = -1.0;

// Whether a soft spot cone's band is described by primary_ray and integrated with its falloff. A pass whose
// walk would carry the band's integrals in its inner loop compiles a variant without it for the frames
// whose light has no soft cone (most of them); a hard cone's clip is a uniform branch either way.
override SOFT_CONE: bool = true;

// Whether the medium's channels differ, so that each is integrated (the walks' boundaries, the marches'
// samples); off, the first channel's value stands for all three. Like SOFT_CONE, a pass that integrates
// compiles a variant without it for the frames whose medium is grey (most of them).
override COLOURED_MEDIUM: bool = true;

// Stored where a light ray meets no occluder (the CPU uses +inf).
const NO_OCCLUDER: f32 = 3.0e38;
const PI: f32 = 3.14159265358979;
const TAU: f32 = 6.28318530717959;
// Below this distance of the light from a ray's line the 1/d^2 singularity is cut off.
const MIN_LIGHT_DISTANCE: f32 = 1e-4;

struct Channel {
    sigma_s: f32,
    sigma_a: f32,
    g: f32,
}

// twin: crate::medium::phase_hg
fn phase_hg(cos_theta: f32, g: f32) -> f32 {
    let denom = 1.0 + g * g - 2.0 * g * cos_theta;
    return (1.0 - g * g) / (4.0 * PI * denom * sqrt(denom));
}

// twin: crate::medium::transmittance
fn transmittance(sigma_t: f32, distance: f32) -> f32 {
    return exp(-sigma_t * distance);
}

// The ray's closest approach to the light: (t_c, h).
// twin: crate::light::point::ray_light
fn ray_light(eye: vec3<f32>, dir: vec3<f32>, light: vec3<f32>) -> vec2<f32> {
    let to_light = light - eye;
    let t_c = dot(to_light, dir);
    let h = max(length(to_light - t_c * dir), MIN_LIGHT_DISTANCE);
    return vec2<f32>(t_c, h);
}

// (1 - e^-x) / x, 1 at 0: a Taylor series below 0.1, where the quotient cancels .
// twin: crate::medium::exp_ratio
fn exp_ratio(x: f32) -> f32 {
    if (abs(x) < 0.1) {
        let y = -x;
        return 1.0 + y / 2.0 * (1.0 + y / 3.0 * (1.0 + y / 4.0 * (1.0 + y / 5.0 * (1.0 + y / 6.0 * (1.0 + y / 7.0)))));
    }
    return (1.0 - exp(-x)) / x;
}

// Liang-Barsky clip of eye_clip + t dir_clip to the lit pyramid (no near bound: the medium before the
// near plane is lit; a directional light's box has one, near_bound) within [t_lo, t_hi]: (t_min, t_max, 1)
// or (_, _, 0) when empty.
// twin: crate::geometry::clip::clip_ray_to_light_frustum
fn clip_ray_to_light_frustum(e: vec4<f32>, d: vec4<f32>, t_lo: f32, t_hi: f32, near_bound: bool) -> vec3<f32> {
    // The five bounds written out (a private array indexed in a loop is slow on some drivers).
    var r = vec3<f32>(t_lo, t_hi, 1.0);
    r = clip_bound(r, e.w + e.x, d.w + d.x);
    r = clip_bound(r, e.w - e.x, d.w - d.x);
    r = clip_bound(r, e.w + e.y, d.w + d.y);
    r = clip_bound(r, e.w - e.y, d.w - d.y);
    r = clip_bound(r, e.w - e.z, d.w - d.z);
    if (near_bound) {
        r = clip_bound(r, e.z, d.z);
    }
    return vec3<f32>(r.x, r.y, select(0.0, 1.0, r.z > 0.0 && r.x < r.y));
}

// One Liang-Barsky bound a + t b >= 0 applied to (t_min, t_max, still_valid).
fn clip_bound(r: vec3<f32>, a: f32, b: f32) -> vec3<f32> {
    if (b == 0.0) {
        return vec3<f32>(r.x, r.y, select(r.z, 0.0, a < 0.0));
    }
    let t = -a / b;
    if (b > 0.0) {
        return vec3<f32>(max(r.x, t), r.y, r.z);
    }
    return vec3<f32>(r.x, min(r.y, t), r.z);
}

// 1 - dot(a, b) for unit vectors, as |a - b|^2 / 2.
// twin: crate::geometry::spoke_geometry::versine
fn versine(a: vec3<f32>, b: vec3<f32>) -> f32 {
    let d = a - b;
    return 0.5 * dot(d, d);
}

struct RaySpoke {
    direction: vec2<f32>,
    angle: f32,
    k: f32,
    w_eye: f32,
    w_dir: f32,
    valid: bool,
}

// Lists walked by an indirect dispatch (the radial march's, epipolar sampling's): workgroups of
// LIST_GROUP invocations, laid out x × y within the per-dimension limit.
const LIST_GROUP: u32 = 64u;
const MAX_GROUPS_X: u32 = 65535u;

// The workgroups that cover a list of `count` entries. A list carries its consumer's indirect dispatch in
// its header (`groups`, after `count`), written by the pass that fills it: each workgroup that appends
// entries [first, first + n) raises each component to list_workgroups(first + n) with atomicMax. Every
// component grows with the length, so the maximum over the workgroups is the whole list's (the workgroup
// whose block is last holds the end), and no one-invocation dispatch sizes the consumer.
fn list_workgroups(count: u32) -> vec3<u32> {
    let groups = (count + LIST_GROUP - 1u) / LIST_GROUP;
    return vec3<u32>(min(groups, MAX_GROUPS_X), (groups + MAX_GROUPS_X - 1u) / MAX_GROUPS_X, 1u);
}

// The list entry of an invocation of such a dispatch.
fn list_index(wg: vec3<u32>, local: u32) -> u32 {
    return (wg.y * MAX_GROUPS_X + wg.x) * LIST_GROUP + local;
}

// twin: crate::geometry::spoke_geometry::SpokeGeometry::ray_spoke
fn ray_spoke(eye_clip: vec4<f32>, epipole: vec2<f32>, dir_clip: vec4<f32>) -> RaySpoke {
    var s: RaySpoke;
    let v = dir_clip.xy - dir_clip.w * epipole;
    s.k = length(v);
    s.valid = s.k > 1e-12;
    s.direction = v / max(s.k, 1e-30);
    s.angle = atan2(s.direction.y, s.direction.x);
    s.w_eye = eye_clip.w;
    s.w_dir = dir_clip.w;
    return s;
}

// Whether a ray's image (radial distances r_a to r_b) stays within NEAR_EPIPOLE_TEXELS radial texels of
// the epipole, where the radial map cannot resolve it: it is marched.
const NEAR_EPIPOLE_TEXELS: f32 = 8.0;

// twin: crate::geometry::spoke_geometry::near_epipole
fn near_epipole(r_a: f32, r_b: f32, span: f32, steps: u32) -> bool {
    return max(r_a, r_b) < NEAR_EPIPOLE_TEXELS * span / f32(steps);
}

// twin: crate::geometry::spoke_geometry::RaySpoke::radial_from_t
fn radial_from_t(s: RaySpoke, t: f32) -> f32 {
    return s.k * t / (s.w_eye + t * s.w_dir);
}

// twin: crate::geometry::spoke_geometry::RaySpoke::t_from_radial
fn t_from_radial(s: RaySpoke, r: f32) -> f32 {
    return r * s.w_eye / (s.k - r * s.w_dir);
}

// Position of `angle` in the arc [start, start + width] as a fraction; outside clamps to the nearer end.
// twin: crate::spokes::angular_range::AngularRange::angular_fraction
fn angular_fraction(start: f32, width: f32, angle: f32) -> f32 {
    var o = angle - start;
    o = o - floor(o / TAU) * TAU;
    if (o >= TAU) {
        o = 0.0;
    }
    if (o <= width) {
        return o / width;
    }
    return select(0.0, 1.0, o - width < TAU - o);
}

// twin: crate::spokes::angular_range::AngularRange::spoke_index
fn spoke_index(start: f32, width: f32, angle: f32, spokes: u32) -> u32 {
    return min(u32(angular_fraction(start, width, angle) * f32(spokes)), spokes - 1u);
}

// Texel (column, row) containing NDC point p, with z = 1 when inside the map.
// twin: crate::geometry::TexelGrid::texel_of_ndc
fn texel_of_ndc(p: vec2<f32>, resolution: u32) -> vec3<i32> {
    let res = f32(resolution);
    let u = (p.x * 0.5 + 0.5) * res;
    let v = (0.5 - p.y * 0.5) * res;
    let inside = u >= 0.0 && v >= 0.0 && u <= res && v <= res;
    let last = i32(resolution) - 1;
    return vec3<i32>(min(i32(max(u, 0.0)), last), min(i32(max(v, 0.0)), last), select(0, 1, inside));
}

// Unit direction through the film point (x, y) in pixel units.
// twin: crate::geometry::CameraFrame::ray_through
fn ray_through(u: FrameUniforms, x: f32, y: f32) -> vec3<f32> {
    let ndc_x = 2.0 * x / f32(u.width) - 1.0;
    let ndc_y = 1.0 - 2.0 * y / f32(u.height);
    let tan_half = u.tan_half_fov_y;
    return normalize(u.camera_forward + u.camera_right * (ndc_x * tan_half * u.aspect)
        + u.camera_up * (ndc_y * tan_half));
}

// A soft spot cone along a ray that reaches into its band (twin of geometry::ConeBand).
struct ConeBand {
    // the part of the interval inside the inner angle, if has_core
    core: vec2<f32>,
    has_core: bool,
    // the ray's origin relative to the light, its direction, the cone's axis
    rel: vec3<f32>,
    dir: vec3<f32>,
    axis: vec3<f32>,
    cos_outer: f32,
    cos_inner: f32,
}

// A primary ray, clipped to the light frustum (and its cone) and to the surface it hits (twin of
// geometry::primary_ray).
struct PrimaryRay {
    dir: vec3<f32>,
    dir_clip: vec4<f32>,
    // (t_c, h): the ray's closest approach to the light; a directional light's (s_eye, cos_travel)
    light: vec2<f32>,
    t_min: f32,
    t_max: f32,
    // false when no part of the ray is inside the light frustum before the hit
    valid: bool,
    // whether the interval reaches into a soft cone's band, and the band
    in_band: bool,
    band: ConeBand,
}

// The intensity factor at cosine cos_axis from the cone's axis.
// twin: crate::geometry::Cone::falloff
fn cone_falloff(cos_axis: f32, cos_outer: f32, cos_inner: f32) -> f32 {
    if (cos_axis < cos_outer) {
        return 0.0;
    }
    let band = cos_inner - cos_outer;
    if (!(band > 0.0) || cos_axis >= cos_inner) {
        return 1.0;
    }
    let x = (cos_axis - cos_outer) / band;
    return x * x;
}

// The cone's factor at ray parameter t.
// twin: crate::geometry::ConeBand::falloff
fn band_falloff(b: ConeBand, t: f32) -> f32 {
    return cone_falloff(cos_to_axis(b.rel + t * b.dir, b.axis), b.cos_outer, b.cos_inner);
}

// Cosine of the angle between v (from the light) and the unit axis; 1 at the light.
// twin: crate::geometry::cos_to_axis
fn cos_to_axis(v: vec3<f32>, axis: vec3<f32>) -> f32 {
    let len = length(v);
    return select(1.0, dot(v, axis) / len, len > 0.0);
}

// The cone's factor at a world point, 1 without a cone.
// twin: crate::geometry::LightFrame::falloff
fn light_falloff(u: FrameUniforms, point: vec3<f32>) -> f32 {
    if (u.cone_cos_outer == NO_CONE) {
        return 1.0;
    }
    return cone_falloff(cos_to_axis(point - u.light_position, u.light_forward), u.cone_cos_outer, u.cone_cos_inner);
}

// The part of rel + t dir inside the solid cone of half-angle acos(cos_half) around axis, within
// [t_lo, t_hi]: (t_min, t_max, 1) or (_, _, 0) (the CPU twin's documentation derives it).
// twin: crate::geometry::clip::clip_ray_to_cone
fn clip_ray_to_cone(rel: vec3<f32>, dir: vec3<f32>, axis: vec3<f32>, cos_half: f32, t_lo: f32, t_hi: f32) -> vec3<f32> {
    // In tau = t - t_s from the ray's closest approach to the apex, where the discriminant does not cancel.
    let t_s = -dot(rel, dir);
    let near = rel + t_s * dir;
    let alpha = dot(near, axis);
    let beta = dot(dir, axis);
    let c2 = cos_half * cos_half;
    let h2 = dot(near, near);
    let a = beta * beta - c2;
    let b = 2.0 * alpha * beta;
    let c = alpha * alpha - c2 * h2;
    var r0: f32;
    var r1: f32;
    if (abs(a) <= 1e-6 * c2) {
        if (b == 0.0) {
            return vec3<f32>(0.0);
        }
        r0 = -c / b;
        r1 = r0;
    } else {
        let quarter_disc = c2 * (alpha * alpha + a * h2);
        if (quarter_disc < 0.0 && abs(beta) <= cos_half) {
            return vec3<f32>(0.0);
        }
        let q = -(0.5 * b + select(-1.0, 1.0, b >= 0.0) * sqrt(max(quarter_disc, 0.0)));
        let x = q / a;
        let y = select(x, c / q, q != 0.0);
        r0 = min(x, y);
        r1 = max(x, y);
    }
    let front_root = select(r1, r0, alpha + r0 * beta >= alpha + r1 * beta);
    var lo = front_root + t_s;
    var hi = t_hi;
    if (beta <= -cos_half) {
        lo = t_lo;
        hi = front_root + t_s;
    } else if (beta < cos_half) {
        if (alpha + 0.5 * (r0 + r1) * beta < 0.0) {
            return vec3<f32>(0.0);
        }
        lo = r0 + t_s;
        hi = r1 + t_s;
    }
    lo = max(lo, t_lo);
    hi = min(hi, t_hi);
    return vec3<f32>(lo, hi, select(0.0, 1.0, lo < hi));
}

// The part of the ray within distance `range` of the light, within [t_lo, t_hi], from its closest approach
// (t_c, h): (t_min, t_max, 1) or (_, _, 0).
// twin: crate::geometry::clip::clip_ray_to_sphere
fn clip_ray_to_sphere(t_c: f32, h: f32, range: f32, t_lo: f32, t_hi: f32) -> vec3<f32> {
    if (!(h < range)) {
        return vec3<f32>(0.0);
    }
    let half = sqrt((range - h) * (range + h));
    let lo = max(t_c - half, t_lo);
    let hi = min(t_c + half, t_hi);
    return vec3<f32>(lo, hi, select(0.0, 1.0, lo < hi));
}

// Whether a world point is within the light's range.
// twin: crate::geometry::LightFrame::in_range
fn in_range(u: FrameUniforms, point: vec3<f32>) -> bool {
    let d = point - u.light_position;
    return u.light_range == NO_RANGE || dot(d, d) <= u.light_range * u.light_range;
}

// Unit direction through the centre of a pixel.
// twin: crate::geometry::CameraFrame::pixel_ray
fn pixel_ray(u: FrameUniforms, pixel: vec2<u32>) -> vec3<f32> {
    return ray_through(u, f32(pixel.x) + 0.5, f32(pixel.y) + 0.5);
}

// twin: crate::geometry::primary_ray
fn primary_ray(u: FrameUniforms, dir: vec3<f32>, t_hit: f32) -> PrimaryRay {
    var r: PrimaryRay;
    r.dir = dir;
    r.dir_clip = u.light_clip_from_world * vec4<f32>(r.dir, 0.0);
    // The lit frustum bounds the interval; the projection's coordinates serve the maps and the spokes.
    // A uniform branch: untilted, the two are the same (and the second product cost the march 15 %).
    var clip: vec3<f32>;
    if (u.tilted != 0.0) {
        let lit_dir = u.lit_clip_from_world * vec4<f32>(r.dir, 0.0);
        clip = clip_ray_to_light_frustum(u.lit_eye_clip, lit_dir, 0.0, t_hit, light_lit_from_near_face());
    } else {
        clip = clip_ray_to_light_frustum(u.eye_clip, r.dir_clip, 0.0, t_hit, light_lit_from_near_face());
    }
    r.light = ray_light_of(u, r.dir);
    r.t_min = clip.x;
    r.t_max = clip.y;
    r.valid = clip.z > 0.0;
    r.in_band = false;
    // A uniform branch: the whole frame's light has a range or not.
    if (light_has_range() && u.light_range != NO_RANGE && r.valid) {
        let sphere = clip_ray_to_sphere(r.light.x, r.light.y, u.light_range, r.t_min, r.t_max);
        r.t_min = sphere.x;
        r.t_max = sphere.y;
        r.valid = sphere.z > 0.0;
    }
    // A uniform branch: the whole frame has a cone or not.
    if (u.cone_cos_outer != NO_CONE && r.valid) {
        let rel = u.eye - u.light_position;
        let outer = clip_ray_to_cone(rel, r.dir, u.light_forward, u.cone_cos_outer, r.t_min, r.t_max);
        r.t_min = outer.x;
        r.t_max = outer.y;
        r.valid = outer.z > 0.0;
        if (SOFT_CONE && r.valid && u.cone_cos_inner > u.cone_cos_outer) {
            let core = clip_ray_to_cone(rel, r.dir, u.light_forward, u.cone_cos_inner, r.t_min, r.t_max);
            let has_core = core.z > 0.0;
            r.in_band = !has_core || core.x != r.t_min || core.y != r.t_max;
            r.band = ConeBand(core.xy, has_core, rel, r.dir, u.light_forward, u.cone_cos_outer, u.cone_cos_inner);
        }
    }
    return r;
}

// twin: crate::image_io::aces_filmic
fn aces_filmic(x_in: f32) -> f32 {
    let x = max(x_in, 0.0);
    return clamp(x * (2.51 * x + 0.03) / (x * (2.43 * x + 0.59) + 0.14), 0.0, 1.0);
}

// twin: crate::image_io::encode_srgb
fn encode_srgb(x: f32) -> f32 {
    if (x <= 0.0031308) {
        return 12.92 * x;
    }
    return 1.055 * pow(x, 1.0 / 2.4) - 0.055;
}

// Channel c (0 red, 1 green, 2 blue) of the frame's medium.
// twin: crate::medium::Medium::channel
fn frame_channel(u: FrameUniforms, c: u32) -> Channel {
    return Channel(u.sigma_s[c], u.sigma_a[c], u.g);
}

// Per-channel transmittance exp(-sigma_t s) of the frame's medium.
// twin: crate::medium::Medium::transmittance
fn frame_transmittance(u: FrameUniforms, distance: f32) -> vec3<f32> {
    return exp(-(u.sigma_s + u.sigma_a) * distance);
}

// No slot in a workgroup's share of an append list.
const NO_SLOT: u32 = 0xffffffffu;

// The display transform of a linear radiance (composite.wgsl, composite_fold.wgsl): exposure, ACES
// filmic and sRGB per channel, as crate::image_io's display image.
fn display_texel(linear: vec3<f32>, exposure_scale: f32) -> vec4<f32> {
    let x = linear * exposure_scale;
    return vec4<f32>(encode_srgb(aces_filmic(x.r)), encode_srgb(aces_filmic(x.g)), encode_srgb(aces_filmic(x.b)), 1.0);
}

// The render targets are half floats (gpu::FrameTargets::Display; wgsl::for_targets sets this).
const HALF_TARGETS: bool = false;

// A render target's texel: with half-float targets, rounded to the nearest half (ties to even) here, so
// that the store's conversion is exact on every GPU (a conversion may truncate instead: lavapipe's does,
// which biased the in-scatter by -3.5e-4). Values below the halves' normal range keep 10 bits, which the
// store may round either way.
// twin: crate::gpu::round_to_half
fn target_texel(v: vec3<f32>) -> vec4<f32> {
    if (!HALF_TARGETS) {
        return vec4<f32>(v, 1.0);
    }
    let bits = bitcast<vec3<u32>>(v);
    let odd = (bits >> vec3<u32>(13u)) & vec3<u32>(1u);
    let rounded = (bits + vec3<u32>(0x0fffu) + odd) & vec3<u32>(0xffffe000u);
    return vec4<f32>(bitcast<vec3<f32>>(rounded), 1.0);
}

// The three channels' values, or the first one's in all three for a grey medium (COLOURED_MEDIUM off).
fn channels_or_first(v: vec3<f32>) -> vec3<f32> {
    return select(vec3<f32>(v.x), v, COLOURED_MEDIUM);
}

// The frame medium's three channels, read once per ray or pass: inner loops take these, not the whole
// uniform block (passing it by value per sample made lavapipe's traditional march 45 % slower).
struct Medium {
    r: Channel,
    g: Channel,
    b: Channel,
}

fn frame_medium(u: FrameUniforms) -> Medium {
    return Medium(frame_channel(u, 0u), frame_channel(u, 1u), frame_channel(u, 2u));
}

// The in-scatter density of every channel (as Medium::per_channel over inscatter_density).
fn inscatter_density_rgb(m: Medium, ray: vec2<f32>, t: f32) -> vec3<f32> {
    var v = vec3<f32>(inscatter_density(m.r, ray, t), 0.0, 0.0);
    if (COLOURED_MEDIUM) {
        v.y = inscatter_density(m.g, ray, t);
        v.z = inscatter_density(m.b, ray, t);
    }
    return channels_or_first(v);
}

// Where a jittered march puts pixel `pixel`'s samples within their steps (a fraction in [0, 1)):
// interleaved gradient noise (Jimenez 2014).
// twin: crate::traditional::march_jitter
fn march_jitter(pixel: vec2<u32>) -> f32 {
    let p = vec2<f32>(pixel);
    let f = fract(0.06711056 * p.x + 0.00583715 * p.y);
    return fract(52.982918 * f);
}
