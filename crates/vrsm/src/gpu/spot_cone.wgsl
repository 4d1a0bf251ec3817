// spot_cone.wgsl — a soft spot cone's falloff integrated along a ray (twin of src/spot_cone.rs, which
// explains the split into band pieces and the core). Needs airlight.wgsl.

// A point light's in-scatter per unit intensity over [t0, t1] (only a spot light has a cone) with the
// band's falloff in the integrand: Gauss-Legendre in the angle phi, with the falloff as the weight.
// twin: crate::light::inscatter_interval_weighted
fn inscatter_interval_weighted(m: Channel, ray: vec2<f32>, t0: f32, t1: f32, b: ConeBand) -> f32 {
    if (!(t1 > t0)) {
        return 0.0;
    }
    let phi0 = atan((t0 - ray.x) / ray.y);
    let phi1 = atan((t1 - ray.x) / ray.y);
    let sigma_t = m.sigma_s + m.sigma_a;
    let piece_width = 1.0 - 0.9 * abs(m.g);
    let by_angle = ceil((phi1 - phi0) / piece_width);
    let by_extinction = ceil(2.0 * sigma_t * (t1 - t0));
    let pieces = u32(clamp(max(by_angle, by_extinction), 1.0, 64.0));
    let step = (phi1 - phi0) / f32(pieces);
    let nodes = array<vec2<f32>, 4>(
        vec2<f32>(-0.8611363, 0.34785485),
        vec2<f32>(-0.33998104, 0.65214515),
        vec2<f32>(0.33998104, 0.65214515),
        vec2<f32>(0.8611363, 0.34785485),
    );
    var sum = 0.0;
    for (var piece = 0u; piece < pieces; piece++) {
        let mid = phi0 + (f32(piece) + 0.5) * step;
        for (var k = 0u; k < 4u; k++) {
            let phi = mid + 0.5 * step * nodes[k].x;
            let t = ray.x + ray.y * tan(phi);
            let dist = light_distance(ray, t);
            sum += nodes[k].y * phase_hg(-sin(phi), m.g) * transmittance(sigma_t, t + dist) * band_falloff(b, t);
        }
    }
    return m.sigma_s * sum * 0.5 * step / ray.y;
}

// F(t): the in-scatter with the cone's falloff from t to the end of the ray's interval, the walk's
// boundary function for a ray in a soft cone's band.
// twin: crate::spot_cone::cone_tail
fn cone_tail(m: Channel, r: PrimaryRay, tail: TailRay, t: f32) -> f32 {
    if (!SOFT_CONE || !r.in_band) {
        return inscatter_tail(tail, t);
    }
    let b = r.band;
    if (!b.has_core) {
        return inscatter_interval_weighted(m, r.light, t, r.t_max, b);
    }
    var core = 0.0;
    if (t < b.core.y) {
        core = inscatter_tail(tail, max(t, b.core.x)) - inscatter_tail(tail, b.core.y);
    }
    return inscatter_interval_weighted(m, r.light, t, b.core.x, b) + core
        + inscatter_interval_weighted(m, r.light, max(t, b.core.y), r.t_max, b);
}

// The per-ray constants of every channel of the frame's medium (the first in all three when
// COLOURED_MEDIUM is off).
struct TailRays {
    r: TailRay,
    g: TailRay,
    b: TailRay,
}

fn tail_rays(m: Medium, ray: vec2<f32>) -> TailRays {
    let first = tail_ray(m.r, ray);
    if (!COLOURED_MEDIUM) {
        return TailRays(first, first, first);
    }
    return TailRays(first, tail_ray(m.g, ray), tail_ray(m.b, ray));
}

// inscatter_tail of every channel.
fn inscatter_tail_rgb(tails: TailRays, t: f32) -> vec3<f32> {
    var v = vec3<f32>(inscatter_tail(tails.r, t), 0.0, 0.0);
    if (COLOURED_MEDIUM) {
        v.y = inscatter_tail(tails.g, t);
        v.z = inscatter_tail(tails.b, t);
    }
    return channels_or_first(v);
}

// cone_tail of every channel (as Medium::per_channel over spot_cone::cone_tail).
fn cone_tail_rgb(m: Medium, r: PrimaryRay, tails: TailRays, t: f32) -> vec3<f32> {
    var v = vec3<f32>(cone_tail(m.r, r, tails.r, t), 0.0, 0.0);
    if (COLOURED_MEDIUM) {
        v.y = cone_tail(m.g, r, tails.g, t);
        v.z = cone_tail(m.b, r, tails.b, t);
    }
    return channels_or_first(v);
}
