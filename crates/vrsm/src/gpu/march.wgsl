// march.wgsl — the traditional frustum-clipped ray march (twin of traditional::march), its step written for
// its cost: one reciprocal for the projection, a nearest sample of the shadow map (no float-to-int
// conversion: clamp-to-edge addressing does the clamp), one inverseSqrt for the light distance, the phase
// angle and the falloff, one for the phase, and one exp per channel. The including shader declares `frame`,
// `front_map` and `front_sampler` (nearest, clamp to edge).

// Equal steps in the angle phi seen from the light (t - t_c = h tan phi) instead of in t: the radial
// method's fallbacks (traditional::Spacing::Equiangular); the traditional method steps in t.
// A directional light's integrand has no peak: it steps in t either way.
override MARCH_EQUIANGULAR: bool = false;

// In-scatter per unit intensity per channel (COLOURED_MEDIUM) along the ray, each sample at fraction
// `start` of its step (0.5: the midpoint rule).
// twin: crate::traditional::march
fn march(r: PrimaryRay, steps: u32, start: f32) -> vec3<f32> {
    let m = frame_medium(frame);
    let sigma_s = vec3<f32>(m.r.sigma_s, m.g.sigma_s, m.b.sigma_s);
    let sigma_t = sigma_s + vec3<f32>(m.r.sigma_a, m.g.sigma_a, m.b.sigma_a);
    let phase = march_phase(m.r.g);
    let ray = r.light;
    // What of the sample's weight is the same at every sample (a directional light's phase).
    let ray_phase = march_ray_phase(ray, m.r.g);
    var s_range = vec2<f32>(r.t_min, r.t_max);
    if (MARCH_EQUIANGULAR && light_peaks_at_closest_approach()) {
        s_range = atan((s_range - ray.x) / ray.y);
    }
    let ds = (s_range.y - s_range.x) / f32(steps);
    var sum = vec3<f32>(0.0);
    for (var k = 0u; k < steps; k++) {
        let s = s_range.x + (f32(k) + start) * ds;
        // The sample's t and dt/ds.
        var t = s;
        var dt_ds = 1.0;
        if (MARCH_EQUIANGULAR && light_peaks_at_closest_approach()) {
            let offset = ray.y * tan(s);
            t = ray.x + offset;
            dt_ds = (ray.y * ray.y + offset * offset) / ray.y;
        }
        let c = frame.eye_clip + t * r.dir_clip;
        let ndc = c.xy * (1.0 / c.w);
        let uv = vec2<f32>(0.5 + 0.5 * ndc.x, 0.5 - 0.5 * ndc.y);
        // Outside the map (rounding at the clipped frustum's sides) the sample is skipped, as the CPU's.
        if (any(uv < vec2<f32>(0.0)) || any(uv > vec2<f32>(1.0))) {
            continue;
        }
        let front = textureSampleLevel(front_map, front_sampler, uv, 0.0).r;
        let sample = march_sample(ray, t, phase, ray_phase);
        if (sample.x <= front) {
            var w = sample.y * dt_ds;
            if (r.in_band) {
                w *= band_falloff(r.band, t);
            }
            // A grey medium sums one channel (a vec3 sum in this loop cost lavapipe's march 30 %).
            if (COLOURED_MEDIUM) {
                sum += sigma_s * exp(-sigma_t * (t + sample.x)) * w;
            } else {
                sum.x += sigma_s.x * exp(-sigma_t.x * (t + sample.x)) * w;
            }
        }
    }
    return channels_or_first(sum) * ds;
}
