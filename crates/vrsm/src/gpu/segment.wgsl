// segment.wgsl — one shadow segment in the segment buffer (paper Section 3.4; twin of
// spokes::segments::Segment): its end (fraction of the radial range), its versine at the end (NO_OCCLUDER:
// lit) and, for two-angle segments, the change of versine per unit of the fraction. Segment k takes words
// [k * segment_words(), (k + 1) * segment_words()) of the buffer. The including shader declares
// `segments: array<f32>`.

// Two-angle segments (a versine at both ends, interpolated) instead of constant ones.
override TWO_ANGLE: bool = true;

struct Segment {
    end: f32,
    versine: f32,
    slope: f32,
}

fn segment_words() -> u32 {
    return select(2u, 3u, TWO_ANGLE);
}

fn segment_end_at(k: u32) -> f32 {
    return segments[k * segment_words()];
}

fn load_segment(k: u32) -> Segment {
    let at = k * segment_words();
    var s = Segment(segments[at], segments[at + 1u], 0.0);
    if (TWO_ANGLE) {
        s.slope = segments[at + 2u];
    }
    return s;
}

// The versine of a segment at u, held constant beyond [0, end].
// twin: crate::spokes::segments::segment_versine
fn segment_versine(end: f32, versine: f32, slope: f32, u: f32) -> f32 {
    if (slope == 0.0) {
        return versine;
    }
    return versine + slope * (clamp(u, 0.0, end) - end);
}
