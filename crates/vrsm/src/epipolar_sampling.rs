//! Epipolar sampling on radial segments (method `epipolar`): the radial walk evaluated at a few samples
//! along each spoke's screen line instead of at every pixel, then interpolated to the pixels.
//!
//! The paper (Section 2) notes that epipolar sampling (Engelhardt & Dachsbacher 2010) reduces the number of
//! rays evaluated while radial shadow maps make each evaluation cheap, and that the two are orthogonal. The
//! screen's epipolar lines and the shadow map's spokes are the same epipolar planes seen from the camera and
//! from the light, so a **slice is a spoke**: slice `i` is the screen image of spoke `i`'s half-plane, and each
//! of its samples walks spoke `i`'s segments with the radial method's own function
//! ([`SpokeFrame::inscatter`]). The stages, each a GPU pass (`gpu/epipolar_sampling.rs`):
//!
//! 1. [`slice_lines`] (CPU, per frame): the line of each slice, clipped to the pixel centres.
//! 2. *Sources*, the samples the walk evaluates ([`is_source`]): every `epipolar_step`-th sample, a line's
//!    last, both samples around every break, and samples where the unshadowed in-scatter [`bends`]. A break
//!    is a depth break ([`depth_break`]) or a change of the ray's [`end_state`] (lit, shadowed, cut by the
//!    frustum), so no interpolation crosses a depth edge or a shadow's end.
//! 3. *Interpolation along the line*: every other sample interpolates linearly between its nearest sources
//!    ([`interpolate_along_line`]), and is unusable where they differ by more than [`MAX_TAP_SPREAD`]. What
//!    is interpolated is the in-scatter times [`glow_scale`].
//! 4. *Unwarp* ([`unwarp_taps`], [`EpipolarSamples::unwarp`]): a pixel interpolates between the two nearest
//!    slices and the two bracketing samples of each, with bilateral weights that drop samples of another
//!    depth or end state. A pixel walks its spoke itself when no sample is usable, when the usable ones
//!    differ by more than [`MAX_TAP_SPREAD`], when it dropped samples that differ from the rest by as much
//!    (it would extrapolate), or within [`EPIPOLE_DIRECT_RADIUS`] of the screen epipole; the statistics
//!    count it.
//!
//! The design notes (docs/design.md, "Epipolar sampling") give the geometry of step 1.

use glam::{DVec2, DVec3, Vec2, Vec3, Vec4Swizzles};
use rayon::prelude::*;

use crate::geometry::spoke_geometry::SpokeGeometry;
use crate::geometry::{primary_ray, CameraFrame, LightFrame, PrimaryRay};
use crate::light::{glow_scale, inscatter_tail, tail_ray};
use crate::medium::Medium;
use crate::settings::RenderSettings;
use crate::shadow_map::ShadowMaps;
use crate::spokes::angular_range::AngularRange;
use crate::spokes::SpokeFrame;
use crate::spot_cone::cone_tail;

crate::gpu::layout::shader_struct! {
    /// One slice's screen line: samples `j = 0..samples` at `start + j/(samples − 1) · (end − start)`, in
    /// pixel units (pixel centres at `i + ½`), within the rectangle of the pixel centres. `samples == 0`
    /// marks a slice whose line misses the screen. Shared with the GPU (its WGSL declaration is generated).
    #[derive(Default)]
    pub struct SliceLine {
        pub start: [f32; 2],
        pub end: [f32; 2],
        pub samples: u32,
    }
}

impl SliceLine {
    pub const EMPTY: SliceLine = SliceLine { start: [0.0; 2], end: [0.0; 2], samples: 0 };

    /// Screen position of sample `j`.
    /// WGSL twin: `sample_position` in epipolar_sampling.wgsl.
    pub fn sample_position(&self, j: u32) -> Vec2 {
        let (a, b) = (Vec2::from(self.start), Vec2::from(self.end));
        a + (b - a) * (j as f32 / (self.samples - 1).max(1) as f32)
    }
}

/// The screen lines of the `spokes` slices: slice `i` is spoke `i`'s epipolar half-plane (its centre angle
/// in `range`), seen by the camera and clipped to the image; `max_samples` samples at most per line, about a
/// pixel apart on shorter lines.
///
/// The spoke vector of a world direction `d` is linear in it, `v(d) = M d` (rows of `light_clip_from_world`
/// less the epipole times its `w` row). With `a = (cos α, sin α)` and `b = (−sin α, cos α)`, the directions
/// whose spoke has angle α are those with `(Mᵀb)·d = 0` and `(Mᵀa)·d > 0`. A pixel's ray is affine in the
/// pixel position, so the first condition is a screen line and the second a half-plane whose border
/// passes through the screen epipole (or the anti-epipole). The line runs away from that border.
pub fn slice_lines(
    camera: &CameraFrame,
    light: &LightFrame,
    epi: &SpokeGeometry,
    range: &AngularRange,
    spokes: u32,
    max_samples: u32,
) -> Vec<SliceLine> {
    let m = light.light_clip_from_world.as_dmat4();
    let row = |r: usize| DVec3::new(m.col(0)[r], m.col(1)[r], m.col(2)[r]);
    let e = epi.epipole.as_dvec2();
    let (mx, my) = (row(0) - e.x * row(3), row(1) - e.y * row(3));
    let (w, h) = (camera.width as f64, camera.height as f64);
    let th = camera.tan_half_fov_y as f64;
    let (f, r, u) = (camera.forward.as_dvec3(), camera.right.as_dvec3(), camera.up.as_dvec3());
    let asp = camera.aspect as f64;
    // n·D(x, y) for the unnormalised pixel ray D = F + R (2x/W − 1) th asp + U (1 − 2y/H) th, as
    // (coefficient of x, of y, constant).
    let affine = |n: DVec3| {
        let (nr, nu) = (n.dot(r) * th * asp, n.dot(u) * th);
        (DVec2::new(2.0 * nr / w, -2.0 * nu / h), n.dot(f) - nr + nu)
    };
    (0..spokes)
        .map(|i| {
            let alpha = range.spoke_angle(i, spokes) as f64;
            let (a, b) = (DVec2::new(alpha.cos(), alpha.sin()), DVec2::new(-alpha.sin(), alpha.cos()));
            let (line_n, line_c) = affine(b.x * mx + b.y * my);
            let (side_n, side_c) = affine(a.x * mx + a.y * my);
            clip_line(line_n, line_c, side_n, side_c, w, h, max_samples)
        })
        .collect()
}

/// The part of the line `n·p + c = 0` inside `[½, w − ½] × [½, h − ½]` (the pixel centres) and the
/// half-plane `side_n·p + side_c ≥ 0`, directed along increasing `side_n·p`.
fn clip_line(n: DVec2, c: f64, side_n: DVec2, side_c: f64, w: f64, h: f64, max_samples: u32) -> SliceLine {
    let norm2 = n.length_squared();
    if !(norm2 > 1e-24) {
        return SliceLine::EMPTY;
    }
    let centre = DVec2::new(0.5 * w, 0.5 * h);
    let origin = centre - (n.dot(centre) + c) / norm2 * n;
    let mut dir = DVec2::new(-n.y, n.x) / norm2.sqrt();
    if side_n.dot(dir) < 0.0 {
        dir = -dir;
    }
    let (mut s0, mut s1) = (f64::NEG_INFINITY, f64::INFINITY);
    let mut starts_at_epipole = false;
    // Each constraint is `a + s·b ≥ 0`; the last is the half-plane, whose border holds the epipole.
    // The rectangle of pixel centres, so that a line's end samples are where the border pixels are.
    let constraints = [
        (origin.x - 0.5, dir.x),
        (w - 0.5 - origin.x, -dir.x),
        (origin.y - 0.5, dir.y),
        (h - 0.5 - origin.y, -dir.y),
        (side_n.dot(origin) + side_c, side_n.dot(dir)),
    ];
    for (k, (a, b)) in constraints.into_iter().enumerate() {
        if b.abs() < 1e-15 {
            if a < 0.0 {
                return SliceLine::EMPTY;
            }
        } else if b > 0.0 {
            if -a / b > s0 {
                s0 = -a / b;
                starts_at_epipole = k == 4;
            }
        } else {
            s1 = s1.min(-a / b);
        }
    }
    if starts_at_epipole {
        // The ray through the epipole runs along the baseline and has no spoke.
        s0 += EPIPOLE_GAP as f64;
    }
    if !(s1 > s0) || !s0.is_finite() || !s1.is_finite() {
        return SliceLine::EMPTY;
    }
    let (start, end) = (origin + s0 * dir, origin + s1 * dir);
    let samples = ((s1 - s0).ceil() as u32 + 1).clamp(2, max_samples.max(2));
    SliceLine { start: start.as_vec2().to_array(), end: end.as_vec2().to_array(), samples }
}

/// How far (pixels) a line that starts at the screen epipole starts from it.
pub const EPIPOLE_GAP: f32 = 0.5;

/// Whether two camera depths belong to different surfaces: they differ by more than `threshold` times
/// the nearer one.
/// WGSL twin: `depth_break` in epipolar_math.wgsl.
pub fn depth_break(t_a: f32, t_b: f32, threshold: f32) -> bool {
    (t_a - t_b).abs() > threshold * t_a.min(t_b)
}

/// What a sample's ray ends in, for finding where the in-scatter along a line bends: 0 when no part of
/// the ray is inside the light frustum before its hit; otherwise 1, plus 2 when the end point is lit by
/// the front shadow map, plus 4 when the frustum (not the surface) ends the ray. Where it changes between
/// neighbouring samples the ray's end crosses a shadow or frustum boundary.
/// WGSL twin: `end_state` in epipolar_sampling.wgsl.
pub fn end_state(maps: &ShadowMaps, ray: &PrimaryRay, t_hit: f32) -> u32 {
    let Some((t_min, t_max)) = ray.interval else { return 0 };
    // Just inside the interval, so that an end on the frustum's border samples the map inside it.
    let t_end = t_max - END_INSET * (t_max - t_min);
    let c = ray.origin_clip + t_end * ray.dir_clip;
    let lit = match maps.sample(c.xy() / c.w) {
        Some((front, _)) => ray.light.light_distance(t_end) <= front * (1.0 + END_LIT_BIAS),
        None => false,
    };
    1 + 2 * lit as u32 + 4 * (t_max < t_hit * (1.0 - 1e-4)) as u32
}

/// Relative bias of [`end_state`]'s shadow test, so that the lit surface a ray ends on counts as lit.
pub const END_LIT_BIAS: f32 = 0.01;
/// Where [`end_state`] tests the end: this fraction of the frustum interval before its end.
pub const END_INSET: f32 = 1e-3;

/// A sample's key for source selection: its camera depth, [`end_state`], and its unshadowed in-scatter
/// ([`unshadowed`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SampleKey {
    pub t: f32,
    pub state: u32,
    pub unshadowed: f32,
}

/// The in-scatter of the sample's ray as if nothing cast shadows, frustum-clipped (two tabulated tails),
/// summed over the medium's channels, times [`glow_scale`]: it carries the glow and the frustum's cut-offs,
/// the parts of the in-scatter that bend along a line without any break in depth or shadow.
/// WGSL twin: `unshadowed` in epipolar_sampling.wgsl.
pub fn unshadowed(table: &[f32], medium: &Medium, ray: &PrimaryRay) -> f32 {
    let Some((t_min, t_max)) = ray.interval else { return 0.0 };
    let value = medium.per_channel(|_, m| {
        let tail = tail_ray(m, &ray.light);
        match ray.band {
            Some(_) => cone_tail(table, &tail, m, ray, t_min),
            None => inscatter_tail(table, &tail, t_min) - inscatter_tail(table, &tail, t_max),
        }
    });
    value.element_sum() * glow_scale(&ray.light)
}

/// Whether the unshadowed in-scatter at `mid` departs from the line between its neighbours a level up by
/// more than `threshold` of its value: linear interpolation there would miss a bend.
/// WGSL twin: `bends` in epipolar_math.wgsl.
pub fn bends(before: f32, mid: f32, after: f32, threshold: f32) -> bool {
    (mid - 0.5 * (before + after)).abs() > threshold * mid.abs()
}

/// Whether the in-scatter may bend or jump between two neighbouring samples: a depth break or a change of
/// end state.
/// WGSL twin: `sample_break` in epipolar_math.wgsl.
pub fn sample_break(a: SampleKey, b: SampleKey, threshold: f32) -> bool {
    a.state != b.state || depth_break(a.t, b.t, threshold)
}

/// The half-width of sample `j`'s refinement interval: its largest power-of-two divisor below `step`
/// (samples `j ± refine_half(j)` are its neighbours a level up), or 0 for samples on the step grid.
/// WGSL twin: `refine_half` in epipolar_math.wgsl.
pub fn refine_half(j: u32, step: u32) -> u32 {
    if j.is_multiple_of(step) {
        return 0;
    }
    1 << j.trailing_zeros()
}

/// The settings that choose the sources.
#[derive(Clone, Copy, Debug)]
pub struct SourceRule {
    pub step: u32,
    pub depth_threshold: f32,
    pub bend_threshold: f32,
}

/// Whether sample `j` of `samples` is a source (evaluated by the walk): every `step`-th sample, the last,
/// the samples on both sides of a break ([`sample_break`]), and a sample where the unshadowed in-scatter
/// [`bends`] between its neighbours a level up (`before`/`after`, at `j ∓ refine_half(j)`, the latter
/// clamped to the last sample), so that the sources thicken by bisection where the glow or the frustum
/// bends the in-scatter. `prev`/`next` are the adjacent samples' keys (ignored at the ends).
/// WGSL twin: `is_source` in epipolar_sampling.wgsl.
pub fn is_source(j: u32, samples: u32, rule: &SourceRule, neighbours: [SampleKey; 5]) -> bool {
    let [before, prev, key, next, after] = neighbours;
    j.is_multiple_of(rule.step)
        || j + 1 == samples
        || (j > 0 && sample_break(prev, key, rule.depth_threshold))
        || (j + 1 < samples && sample_break(key, next, rule.depth_threshold))
        || bends(before.unshadowed, key.unshadowed, after.unshadowed, rule.bend_threshold)
}

/// Sample flags.
pub const FLAG_SOURCE: u32 = 1;
/// The sample's value is unusable: its walk fell back (no usable spoke, a capped spoke), or it interpolates
/// from such a source.
pub const FLAG_INVALID: u32 = 2;
/// The sample's [`end_state`] is stored in the flags' bits from here on.
pub const STATE_SHIFT: u32 = 2;

/// A sample a pixel reads: its index in the sample arrays and its bilinear weight.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Tap {
    pub index: u32,
    pub weight: f32,
}

/// The four samples pixel position `pixel` interpolates from (weight 0 where a slice or sample does not
/// exist): the two slices nearest to its spoke angle fraction `fraction` (in `[0, 1]` of the angular
/// range), and on each the two samples bracketing the pixel's projection onto the slice's line. A pixel
/// more than one sample beyond a line's end gets nothing from that slice. `full` wraps the last slice
/// round to the first.
/// WGSL twin: `slice_taps` in epipolar_sampling.wgsl.
pub fn unwarp_taps(lines: &[SliceLine], samples_per_slice: u32, fraction: f32, full: bool, pixel: Vec2) -> [Tap; 4] {
    let spokes = lines.len() as i32;
    let f = fraction * spokes as f32 - 0.5;
    let i0 = f.floor();
    let phi = f - i0;
    let mut taps = [Tap::default(); 4];
    for (k, (slice, slice_weight)) in [(i0 as i32, 1.0 - phi), (i0 as i32 + 1, phi)].into_iter().enumerate() {
        let slice = if full { slice.rem_euclid(spokes) } else { slice };
        if slice < 0 || slice >= spokes {
            continue;
        }
        let line = &lines[slice as usize];
        if line.samples < 2 {
            continue;
        }
        let (a, b) = (Vec2::from(line.start), Vec2::from(line.end));
        let ab = b - a;
        let last = (line.samples - 1) as f32;
        let s = (pixel - a).dot(ab) / ab.length_squared().max(1e-12) * last;
        if !(s >= -1.0 && s <= last + 1.0) {
            continue;
        }
        let s = s.clamp(0.0, last);
        let j0 = (s.floor() as u32).min(line.samples - 2);
        let psi = s - j0 as f32;
        let base = slice as u32 * samples_per_slice + j0;
        taps[2 * k] = Tap { index: base, weight: slice_weight * (1.0 - psi) };
        taps[2 * k + 1] = Tap { index: base + 1, weight: slice_weight * psi };
    }
    taps
}

/// Pixels nearer than this (pixels) to the screen epipole walk their spoke themselves: the slices meet
/// there, and the glow around a light in view can change by several times from one pixel to the next,
/// faster than samples half a pixel away on two slices can follow.
pub const EPIPOLE_DIRECT_RADIUS: f32 = 2.0;

/// Where the slices meet on screen (pixel units): the light's image if it lies in front of the camera,
/// else the image of the point opposite it (the anti-epipole), else nowhere (parallel slices). Far
/// off-screen positions are returned as they are.
/// A directional light's is the image of its direction reversed (the sun's vanishing point).
pub fn screen_epipole(camera: &CameraFrame, light: &LightFrame) -> Option<Vec2> {
    let (to_light, _) = light.towards_light(camera.position);
    camera.pixel_of_direction(to_light).or_else(|| camera.pixel_of_direction(-to_light)).filter(|p| p.is_finite())
}

/// A pixel whose usable samples differ by more than this fraction of the largest walks its spoke itself:
/// the in-scatter changes faster there than the samples resolve (a shaft's edge between two slices, the
/// glow of a light in view).
pub const MAX_TAP_SPREAD: f32 = 0.25;

/// Whether samples ranging over `[lo, hi]` are too far apart to interpolate ([`MAX_TAP_SPREAD`]).
/// WGSL twin: `spread_too_far` in epipolar_math.wgsl.
pub fn spread_too_far(lo: f32, hi: f32) -> bool {
    hi - lo > MAX_TAP_SPREAD * hi
}

/// Below this total weight of valid samples a pixel evaluates the walk itself.
pub const MIN_UNWARP_WEIGHT: f32 = 1e-3;

/// The samples of one frame: every slice's samples, their depths, flags and in-scatter.
pub struct EpipolarSamples {
    pub lines: Vec<SliceLine>,
    /// Slots per slice (the `epipolar_samples` setting); slice `i`'s samples are at `i · samples_per_slice`.
    pub samples_per_slice: u32,
    pub depth: Vec<f32>,
    pub flags: Vec<u32>,
    /// In-scatter per unit emission (per medium channel) times [`glow_scale`] of the ray. A pixel divides by
    /// its own.
    pub value: Vec<Vec3>,
    /// Sources evaluated, and the segments their walks read.
    pub sources: u64,
    pub source_segments: u64,
    pub angular: AngularRange,
    /// [`screen_epipole`].
    pub screen_epipole: Option<Vec2>,
    /// The settings' depth threshold.
    pub depth_threshold: f32,
    /// The medium's channels differ: the spread of a pixel's samples is judged on their sum, else on the
    /// first channel (as the GPU, which then stores only that one).
    pub coloured: bool,
}

impl EpipolarSamples {
    /// Stages 1–3 for one frame: lines, sources, their walks and the interpolation along the lines.
    /// `t_hit` is the camera's depth per pixel (row-major, `camera.width × camera.height`).
    pub fn build(
        camera: &CameraFrame,
        light: &LightFrame,
        frame: &SpokeFrame,
        maps: &ShadowMaps,
        medium: &Medium,
        t_hit: &[f32],
        settings: &RenderSettings,
    ) -> Self {
        let angular = frame.map.as_ref().map_or(AngularRange::FULL, |m| m.angular);
        let per = settings.epipolar_samples;
        let lines = slice_lines(camera, light, &frame.epi, &angular, settings.spokes, per);
        let rule = SourceRule {
            step: settings.epipolar_step,
            depth_threshold: settings.epipolar_depth_threshold,
            bend_threshold: settings.epipolar_bend_threshold,
        };
        let table = &frame.airlight.values;
        let eye_clip = light.clip_of_point(camera.position);
        let n = lines.len() * per as usize;
        let (mut depth, mut flags, mut value) = (vec![0.0f32; n], vec![0u32; n], vec![Vec3::ZERO; n]);
        let counts: Vec<(u64, u64)> = depth
            .par_chunks_mut(per as usize)
            .zip(flags.par_chunks_mut(per as usize))
            .zip(value.par_chunks_mut(per as usize))
            .zip(lines.par_iter())
            .map(|(((depth, flags), value), line)| {
                let samples = line.samples;
                let ray_of = |j: u32| {
                    let p = line.sample_position(j);
                    let t = sample_depth(t_hit, camera.width, camera.height, p);
                    (primary_ray(light, camera.position, eye_clip, camera.ray_through(p.x, p.y), t), t)
                };
                let keys: Vec<SampleKey> = (0..samples)
                    .map(|j| {
                        let (ray, t) = ray_of(j);
                        SampleKey { t, state: end_state(maps, &ray, t), unshadowed: unshadowed(table, medium, &ray) }
                    })
                    .collect();
                let (mut sources, mut segments) = (0u64, 0u64);
                for j in 0..samples as usize {
                    depth[j] = keys[j].t;
                    flags[j] = keys[j].state << STATE_SHIFT;
                    let last = samples as usize - 1;
                    let half = refine_half(j as u32, rule.step) as usize;
                    let (before, after) =
                        if half == 0 { (keys[j], keys[j]) } else { (keys[j - half], keys[(j + half).min(last)]) };
                    let neighbours = [before, keys[j.saturating_sub(1)], keys[j], keys[(j + 1).min(last)], after];
                    if !is_source(j as u32, samples, &rule, neighbours) {
                        continue;
                    }
                    let (ray, _) = ray_of(j as u32);
                    let walked = frame.inscatter(maps, medium, &ray);
                    value[j] = walked.value * glow_scale(&ray.light);
                    flags[j] |= FLAG_SOURCE | if walked.fell_back { FLAG_INVALID } else { 0 };
                    sources += 1;
                    segments += walked.reads as u64;
                }
                for j in 0..samples as usize {
                    if flags[j] & FLAG_SOURCE == 0 {
                        let key = |v: Vec3| if medium.is_grey() { v.x } else { v.element_sum() };
                        let (v, invalid) = interpolate_along_line(value, flags, j, key);
                        value[j] = v;
                        flags[j] |= invalid;
                    }
                }
                (sources, segments)
            })
            .collect();
        let (sources, source_segments) = counts.iter().fold((0, 0), |(a, b), (c, d)| (a + c, b + d));
        let screen_epipole = screen_epipole(camera, light);
        Self {
            lines,
            samples_per_slice: per,
            depth,
            flags,
            value,
            sources,
            source_segments,
            angular,
            screen_epipole,
            depth_threshold: rule.depth_threshold,
            coloured: !medium.is_grey(),
        }
    }

    /// Stage 4 for one pixel (its centre `pixel`, its ray, its depth): the in-scatter interpolated from the
    /// samples, or `None` when the pixel must walk its spoke itself: no usable sample near it, samples that
    /// differ by more than [`MAX_TAP_SPREAD`] (the usable ones, or all valid ones where some were dropped),
    /// or the pixel within [`EPIPOLE_DIRECT_RADIUS`] of the screen epipole.
    /// WGSL twin: `unwarp_pixel` in epipolar_sampling.wgsl.
    pub fn unwarp(
        &self,
        frame: &SpokeFrame,
        maps: &ShadowMaps,
        pixel: Vec2,
        ray: &PrimaryRay,
        t_pixel: f32,
    ) -> Option<Vec3> {
        let threshold = self.depth_threshold;
        if self
            .screen_epipole
            .is_some_and(|e| (pixel - e).length_squared() < EPIPOLE_DIRECT_RADIUS * EPIPOLE_DIRECT_RADIUS)
        {
            return None;
        }
        let spoke = frame.epi.ray_spoke(ray.dir_clip)?;
        let fraction = self.angular.angular_fraction(spoke.angle);
        let taps = unwarp_taps(&self.lines, self.samples_per_slice, fraction, self.angular.is_full(), pixel);
        // A sample counts if it is valid, sees the pixel's surface, and its ray ends as the pixel's does: a
        // jump of the in-scatter that no depth shows (the frustum's side seen edge-on) changes the end state.
        // The pixel's own end state costs a shadow-map lookup, so it is found only where the samples'
        // states differ; where they agree, the pixel between them shares it.
        let usable = |i: usize| self.flags[i] & FLAG_INVALID == 0 && !depth_break(self.depth[i], t_pixel, threshold);
        let states = taps.iter().filter(|t| t.weight > 0.0 && usable(t.index as usize));
        let (first, mixed) = states.fold((None, false), |(first, mixed), t| {
            let state = self.flags[t.index as usize] >> STATE_SHIFT;
            (first.or(Some(state)), mixed || first.is_some_and(|f| f != state))
        });
        let state = if mixed { end_state(maps, ray, t_pixel) } else { first.unwrap_or(0) };
        let (mut sum, mut total) = (Vec3::ZERO, 0.0f32);
        let (mut lo, mut hi) = (f32::INFINITY, 0.0f32);
        // The spread of every valid tap, those of another depth or end state too.
        let (mut lo_all, mut hi_all, mut dropped) = (f32::INFINITY, 0.0f32, false);
        for tap in taps {
            let i = tap.index as usize;
            if tap.weight > 0.0 && self.flags[i] & FLAG_INVALID == 0 {
                let key = if self.coloured { self.value[i].element_sum() } else { self.value[i].x };
                lo_all = lo_all.min(key);
                hi_all = hi_all.max(key);
                dropped |= !usable(i) || self.flags[i] >> STATE_SHIFT != state;
            }
            if tap.weight > 0.0 && usable(i) && self.flags[i] >> STATE_SHIFT == state {
                sum += tap.weight * self.value[i];
                total += tap.weight;
                let key = if self.coloured { self.value[i].element_sum() } else { self.value[i].x };
                lo = lo.min(key);
                hi = hi.max(key);
            }
        }
        // Taps left out (another depth, a surface seen at a grazing angle too; another end state) whose values
        // differ from the rest beyond the spread: what is left lies on one side of the pixel, and copying it
        // would extrapolate a ramp that may be steep there (a shaft's end on a grazing floor).
        let one_sided = dropped && spread_too_far(lo_all, hi_all);
        (total >= MIN_UNWARP_WEIGHT && !one_sided && !spread_too_far(lo, hi))
            .then(|| sum / (total * glow_scale(&ray.light)))
    }
}

/// What the epipolar debug view draws: a frame's samples and the pixels walked directly.
pub struct EpipolarFrameSamples {
    pub samples: EpipolarSamples,
    /// Row-major indices of the pixels that had no valid sample.
    pub direct: Vec<u32>,
}

/// The camera depth a sample at screen position `p` sees: that of the pixel containing it.
pub fn sample_depth(t_hit: &[f32], width: u32, height: u32, p: Vec2) -> f32 {
    let x = (p.x.max(0.0) as u32).min(width - 1);
    let y = (p.y.max(0.0) as u32).min(height - 1);
    t_hit[(y * width + x) as usize]
}

/// Value and flags of non-source sample `j` of one slice: linear between its nearest sources on either
/// side (no depth break lies between them, since both sides of every break are sources). The value is
/// [`FLAG_INVALID`] where the sources' `key`s (the value, or its channel sum for a coloured medium) differ
/// by more than [`MAX_TAP_SPREAD`]: the in-scatter changes faster there than the sources resolve (a steep
/// ramp inside a shaft, where the line between them would overshoot), so the pixels that would read the
/// sample walk their spokes themselves.
/// WGSL twin: `interpolate` in epipolar_sampling.wgsl.
pub fn interpolate_along_line<
    V: Copy + std::ops::Add<Output = V> + std::ops::Sub<Output = V> + std::ops::Mul<f32, Output = V>,
>(
    value: &[V],
    flags: &[u32],
    j: usize,
    key: impl Fn(V) -> f32,
) -> (V, u32) {
    let left = (0..j).rev().find(|&i| flags[i] & FLAG_SOURCE != 0).expect("sample 0 is a source");
    let right = (j + 1..flags.len()).find(|&i| flags[i] & FLAG_SOURCE != 0).expect("the last sample is a source");
    let w = (j - left) as f32 / (right - left) as f32;
    let (a, b) = (key(value[left]), key(value[right]));
    let steep = if spread_too_far(a.min(b), a.max(b)) { FLAG_INVALID } else { 0 };
    let invalid = ((flags[left] | flags[right]) & FLAG_INVALID) | steep;
    (value[left] + (value[right] - value[left]) * w, invalid)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;
    use crate::scene::builtin;
    use crate::spokes::angular_range::angular_range;

    fn paper_frames(width: u32, height: u32) -> (CameraFrame, LightFrame, SpokeGeometry, AngularRange) {
        let mut scene = builtin::paper();
        scene.camera.width = width;
        scene.camera.height = height;
        let camera = CameraFrame::new(&scene.camera);
        let light = LightFrame::new(&scene.lights[0]);
        let epi = SpokeGeometry::new(camera.position, &light);
        let range = angular_range(&camera, &light, &epi).expect("the paper view meets the frustum");
        (camera, light, epi, range)
    }

    /// Every point of slice `i`'s line is a pixel position whose ray has spoke angle `i + ½` of the range
    /// (the slice is the spoke seen by the camera), and the line lies on the screen.
    #[test]
    fn slice_lines_are_the_spokes_seen_on_screen() {
        for (width, height) in [(320, 180), (1920, 1080)] {
            let (camera, light, epi, range) = paper_frames(width, height);
            let spokes = 512;
            let lines = slice_lines(&camera, &light, &epi, &range, spokes, 512);
            let mut checked = 0;
            for (i, line) in lines.iter().enumerate() {
                if line.samples == 0 {
                    continue;
                }
                assert!(line.samples >= 2 && line.samples <= 512);
                for j in [0, line.samples / 3, line.samples - 1] {
                    let p = line.sample_position(j);
                    let slack = 1e-2 * width as f32;
                    assert!(
                        p.x >= -slack && p.y >= -slack && p.x <= width as f32 + slack && p.y <= height as f32 + slack
                    );
                    let spoke = epi.ray_spoke(light.clip_of_direction(camera.ray_through(p.x, p.y))).expect("a spoke");
                    let f = range.angular_fraction(spoke.angle) * spokes as f32;
                    // Half a pixel from the epipole (sample 0 of a line that starts there) the pixel ray is
                    // nearly the baseline, and f32 rounding moves its angle a little more.
                    let tolerance = if j == 0 { 0.05 } else { 0.02 };
                    assert!((f - (i as f32 + 0.5)).abs() < tolerance, "{width}x{height} slice {i} sample {j}: {f}");
                    checked += 1;
                }
            }
            assert!(checked > 300, "{checked} points checked");
        }
    }

    /// Random depth profiles: every interpolated sample lies between sources with no break between them,
    /// and no further from them than a step.
    #[test]
    fn no_interpolation_crosses_a_break() {
        let mut rng = SplitMix64::new(12);
        for _ in 0..200 {
            let samples = 2 + (rng.next_u64() % 300) as u32;
            let step = [1, 2, 8, 16, 32][(rng.next_u64() % 5) as usize];
            let rule = SourceRule { step, depth_threshold: 0.02, bend_threshold: 0.01 };
            let mut t = 5.0f32;
            let keys: Vec<SampleKey> = (0..samples)
                .map(|_| {
                    t = if rng.next_f32() < 0.05 { rng.range(1.0, 20.0) } else { t * rng.range(0.995, 1.005) };
                    SampleKey { t, state: (rng.next_f32() < 0.02) as u32, unshadowed: rng.range(0.9, 1.0) }
                })
                .collect();
            let last = samples as usize - 1;
            let flags: Vec<u32> = (0..samples as usize)
                .map(|j| {
                    let half = refine_half(j as u32, step) as usize;
                    let (before, after) =
                        if half == 0 { (keys[j], keys[j]) } else { (keys[j - half], keys[(j + half).min(last)]) };
                    let n = [before, keys[j.saturating_sub(1)], keys[j], keys[(j + 1).min(last)], after];
                    if is_source(j as u32, samples, &rule, n) {
                        FLAG_SOURCE
                    } else {
                        0
                    }
                })
                .collect();
            let value: Vec<f32> = (0..samples).map(|j| j as f32).collect();
            for j in 0..samples as usize {
                if flags[j] & FLAG_SOURCE != 0 {
                    continue;
                }
                let left = (0..j).rev().find(|&i| flags[i] & FLAG_SOURCE != 0).unwrap();
                let right = (j + 1..samples as usize).find(|&i| flags[i] & FLAG_SOURCE != 0).unwrap();
                assert!(right - left <= step as usize, "sources {left}..{right} further apart than step {step}");
                for k in left..right {
                    assert!(
                        !sample_break(keys[k], keys[k + 1], 0.02),
                        "a break between {k} and {} inside {left}..{right}",
                        k + 1
                    );
                }
                // Linear values interpolate exactly (judged by a constant key, so that none is too steep); by
                // their own values, sources more than MAX_TAP_SPREAD apart invalidate the samples between.
                let (v, f) = interpolate_along_line(&value, &flags, j, |_| 1.0);
                assert!((v - j as f32).abs() < 1e-4 && f == 0, "sample {j}: {v}");
                let (_, f) = interpolate_along_line(&value, &flags, j, |v| v);
                let steep = spread_too_far(left as f32, right as f32);
                assert_eq!(f == FLAG_INVALID, steep, "sample {j} between sources {left} and {right}");
            }
        }
    }

    /// A pixel on a slice's line, at one of its samples, reads that sample alone; one between two slices
    /// reads both, and the weights sum to one.
    #[test]
    fn taps_read_the_nearest_slices_and_samples() {
        let (camera, light, epi, range) = paper_frames(320, 180);
        let spokes = 256;
        let per = 128;
        let lines = slice_lines(&camera, &light, &epi, &range, spokes, per);
        let (i, line) = lines.iter().enumerate().find(|(_, l)| l.samples > 10).expect("a line");
        let j = line.samples / 2;
        let fraction = (i as f32 + 0.5) / spokes as f32;
        let taps = unwarp_taps(&lines, per, fraction, range.is_full(), line.sample_position(j));
        let k = i as u32 * per + j;
        let on = taps.iter().filter(|t| t.index == k).map(|t| t.weight).sum::<f32>();
        assert!(on > 0.999, "{taps:?}");
        let between =
            unwarp_taps(&lines, per, (i as f32 + 1.0) / spokes as f32, range.is_full(), line.sample_position(j));
        let total: f32 = between.iter().map(|t| t.weight).sum();
        assert!((total - 1.0).abs() < 1e-5 && between.iter().filter(|t| t.weight > 0.2).count() >= 2, "{between:?}");
    }
}
