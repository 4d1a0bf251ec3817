// airlight.wgsl — the tabulated tail of the in-scatter (twin of airlight.rs; its module docs derive it).
// The including shader declares `airlight: array<f32>`, AIRLIGHT_ROWS rows of AIRLIGHT_COLUMNS values
// written from AirlightTable; the AIRLIGHT_* constants are prepended from the Rust constants.

// One bilinear lookup at fractional column fc (kept within columns lo..=hi) and row variable rv (u or z).
fn airlight_lookup(fc_in: f32, lo: u32, hi: u32, rv: f32) -> f32 {
    let sr = sqrt(rv);
    let last_row = f32(AIRLIGHT_ROWS - 1u);
    let fr = clamp(sr / (1.0 + sr) * last_row, 0.0, last_row);
    let fc = clamp(fc_in, f32(lo), f32(hi));
    let i = clamp(u32(fc), lo, hi - 1u);
    let j = min(u32(fr), AIRLIGHT_ROWS - 2u);
    let ac = fc - f32(i);
    let ar = fr - f32(j);
    let r0 = j * AIRLIGHT_COLUMNS + i;
    let r1 = r0 + AIRLIGHT_COLUMNS;
    let a = airlight[r0] + ac * (airlight[r0 + 1u] - airlight[r0]);
    let b = airlight[r1] + ac * (airlight[r1 + 1u] - airlight[r1]);
    return a + ar * (b - a);
}

// K(u, phi) at s = tan(phi); e0 = s + sqrt(1 + s^2).
fn airlight_tail(u_in: f32, s: f32, e0: f32) -> f32 {
    let u = max(u_in, 0.0);
    let half = f32(AIRLIGHT_HALF);
    if (s <= 0.0) {
        let x = s / (1.0 - s);
        return airlight_lookup((1.0 + x) * half, 0u, AIRLIGHT_HALF, u) / (1.0 + u);
    }
    let xi = 1.0 - 1.0 / sqrt(e0);
    let z = u * e0;
    return airlight_lookup(half + xi * half, AIRLIGHT_HALF, AIRLIGHT_COLUMNS - 1u, z) / (e0 * (1.0 + z));
}

// G(t): the unoccluded in-scatter per unit intensity from ray distance t on; ray = (t_c, h).
fn inscatter_tail(m: Medium, ray: vec2<f32>, t: f32) -> f32 {
    let sigma_t = m.sigma_s + m.sigma_a;
    let s = (t - ray.x) / ray.y;
    let root = sqrt(1.0 + s * s);
    let e0 = select(1.0 / (root - s), s + root, s > 0.0);
    let k = airlight_tail(sigma_t * ray.y, s, e0);
    return m.sigma_s / ray.y * k * exp(-sigma_t * (t + ray.y * root));
}
