// airlight.wgsl — the tabulated tail of the in-scatter (twin of airlight.rs; its module docs derive it).
// The including shader declares `airlight: texture_2d<f32>`, an R32Float texture AIRLIGHT_COLUMNS wide and
// AIRLIGHT_ROWS high written from AirlightTable (a texture rather than a storage buffer: the lookup's two rows
// are neighbours in a GPU's texture tiling, and a WebGPU stage may bind only 8 storage buffers); the
// AIRLIGHT_* constants are prepended from the Rust constants.

struct TableRow {
    row: u32,
    frac: f32,
}

// The row of row variable rv (u or z) from its square root sr >= 0, at sr / (1 + sr) (the callers have
// the root: sqrt(u) per ray, sqrt(z) from the column's inverse square root).
// twin: crate::airlight::airlight_row
fn airlight_row(sr: f32) -> TableRow {
    let last = f32(AIRLIGHT_ROWS - 1u);
    let fr = clamp(sr / (1.0 + sr) * last, 0.0, last);
    let row = min(u32(fr), AIRLIGHT_ROWS - 2u);
    return TableRow(row, fr - f32(row));
}

// One bilinear lookup at fractional column fc, kept within columns lo..=hi.
// twin: crate::airlight::airlight_lookup
fn airlight_lookup(fc_in: f32, lo: u32, hi: u32, r: TableRow) -> f32 {
    let fc = clamp(fc_in, f32(lo), f32(hi));
    let i = clamp(u32(fc), lo, hi - 1u);
    let ac = fc - f32(i);
    let a0 = textureLoad(airlight, vec2<u32>(i, r.row), 0).r;
    let a1 = textureLoad(airlight, vec2<u32>(i + 1u, r.row), 0).r;
    let b0 = textureLoad(airlight, vec2<u32>(i, r.row + 1u), 0).r;
    let b1 = textureLoad(airlight, vec2<u32>(i + 1u, r.row + 1u), 0).r;
    let a = a0 + ac * (a1 - a0);
    let b = b0 + ac * (b1 - b0);
    return a + r.frac * (b - a);
}

// The per-ray constants of inscatter_tail (twin of light::TailRay): the table's, or the closed form's of a
// kind whose tail has one (light_tail_is_closed_form, light_kind.wgsl).
struct TailRay {
    t_c: f32,
    h: f32,
    inv_h: f32,
    sigma_t: f32,
    // sigma_s / h
    scale: f32,
    // sigma_t h
    u: f32,
    row: TableRow,
    inv_1pu: f32,
    // sqrt(u), for the second half's row
    sqrt_u: f32,
    closed: ClosedTail,
}

// twin: crate::light::tail_ray
fn tail_ray(m: Channel, ray: vec2<f32>) -> TailRay {
    if (light_tail_is_closed_form()) {
        return TailRay(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, TableRow(0u, 0.0), 0.0, 0.0, closed_tail(m, ray));
    }
    let sigma_t = m.sigma_s + m.sigma_a;
    let u = max(sigma_t * ray.y, 0.0);
    let sqrt_u = sqrt(u);
    let row = airlight_row(sqrt_u);
    return TailRay(ray.x, ray.y, 1.0 / ray.y, sigma_t, m.sigma_s / ray.y, u, row, 1.0 / (1.0 + u), sqrt_u, ClosedTail(0.0, 0.0, 0.0));
}

// G(t): the unoccluded in-scatter per unit intensity from ray distance t on.
// twin: crate::light::inscatter_tail
fn inscatter_tail(ray: TailRay, t: f32) -> f32 {
    if (light_tail_is_closed_form()) {
        return closed_tail_value(ray.closed, t);
    }
    let s = (t - ray.t_c) * ray.inv_h;
    let root = sqrt(1.0 + s * s);
    let half = f32(AIRLIGHT_HALF);
    var k: f32;
    if (s <= 0.0) {
        let x = s / (1.0 - s);
        k = airlight_lookup((1.0 + x) * half, 0u, AIRLIGHT_HALF, ray.row) * ray.inv_1pu;
    } else {
        let e0 = s + root;
        let z = ray.u * e0;
        // One inverse square root gives the column (1 - 1/sqrt(e0)) and the row's sqrt(z) = sqrt(u) e0 / sqrt(e0).
        let inv_sqrt_e0 = inverseSqrt(e0);
        let xi = 1.0 - inv_sqrt_e0;
        let row = airlight_row(ray.sqrt_u * e0 * inv_sqrt_e0);
        k = airlight_lookup(half + xi * half, AIRLIGHT_HALF, AIRLIGHT_COLUMNS - 1u, row) / (e0 * (1.0 + z));
    }
    return ray.scale * k * exp(-ray.sigma_t * (t + ray.h * root));
}
