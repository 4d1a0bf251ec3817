// march.wgsl — the traditional frustum-clipped ray march (twin of traditional::march). The including
// shader declares `frame` and `front_map`.

// Equal steps in the angle phi seen from the light (t - t_c = h tan phi) instead of in t: the radial
// method's fallbacks (traditional::Spacing::Equiangular); the traditional method steps in t.
// A directional light's integrand has no peak: it steps in t either way.
override MARCH_EQUIANGULAR: bool = false;

// In-scatter per unit intensity per channel (COLOURED_MEDIUM) along the ray.
// twin: crate::traditional::march
fn march(r: PrimaryRay, steps: u32) -> vec3<f32> {
    let m = frame_medium(frame);
    let ray = r.light;
    var s_range = vec2<f32>(r.t_min, r.t_max);
    if (MARCH_EQUIANGULAR && light_peaks_at_closest_approach()) {
        s_range = atan((s_range - ray.x) / ray.y);
    }
    let ds = (s_range.y - s_range.x) / f32(steps);
    var sum = vec3<f32>(0.0);
    for (var k = 0u; k < steps; k++) {
        let s = s_range.x + (f32(k) + 0.5) * ds;
        // The sample's t and dt/ds.
        var t = s;
        var dt_ds = 1.0;
        if (MARCH_EQUIANGULAR && light_peaks_at_closest_approach()) {
            let offset = ray.y * tan(s);
            t = ray.x + offset;
            dt_ds = (ray.y * ray.y + offset * offset) / ray.y;
        }
        let c = frame.eye_clip + t * r.dir_clip;
        let texel = texel_of_ndc(c.xy / c.w, frame.shadow_map);
        if (texel.z == 0) {
            continue;
        }
        if (light_distance(ray, t) <= textureLoad(front_map, texel.xy, 0).r) {
            var falloff = 1.0;
            if (r.in_band) {
                falloff = band_falloff(r.band, t);
            }
            // A grey medium sums one channel (a vec3 sum in this loop cost lavapipe's march 30 %).
            if (COLOURED_MEDIUM) {
                sum += inscatter_density_rgb(m, ray, t) * (dt_ds * falloff);
            } else {
                sum.x += inscatter_density(m.r, ray, t) * dt_ds * falloff;
            }
        }
    }
    return channels_or_first(sum) * ds;
}
