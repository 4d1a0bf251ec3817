//! `vrsm bench --frontier`: each method's time against its error as its knobs are swept.
//!
//! Every method has settings that trade time for error: the march's samples per ray, the radial map's
//! texels per spoke and its spokes, epipolar sampling's samples per slice line and its slices. The
//! frontier times each method at every combination of its knobs' values ([`knobs`], the one place that
//! says which knobs a method has), with the bench's own machinery ([`crate::bench::time_points`]: warm-up,
//! round-robin timed frames, the cached reference and the fidelity columns), and marks the points that
//! no other point beats in both time and error ([`pareto`]): within the method, and over all methods.

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::{bail, Context, Result};
use serde::Serialize;

use crate::bench::{
    adapter_line, check_options, fidelity_reference, method_colour, ticks_per_point, time_points, BenchOptions,
    BenchSetup,
};
use crate::progress::Progress;
use vrsm::method::{MarchStart, Plan, WalkAt};
use vrsm::{Choice, Method, RenderSettings};

/// A setting that trades a method's time for its error.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Knob {
    /// Samples per ray (traditional), texels per spoke of the radial map (the spoke methods).
    Steps,
    /// Spokes of the radial map; epipolar sampling's slices.
    Spokes,
    /// Epipolar: sample slots per slice line.
    EpipolarSamples,
    /// Froxel: the grid's depth slices, its tiles across and down scaled with them from the base grid
    /// (`--froxel-grid`, by default the image's: 12-pixel tiles at 64 slices; [`scaled_froxel_grid`]).
    FroxelSlices,
}

impl Knob {
    /// Every knob, in the order of the table's and the CSV's columns.
    pub const ALL: [Knob; 4] = [Knob::Steps, Knob::Spokes, Knob::EpipolarSamples, Knob::FroxelSlices];

    /// The knob's name in the JSON and the CSV.
    pub const fn name(self) -> &'static str {
        match self {
            Knob::Steps => "steps",
            Knob::Spokes => "spokes",
            Knob::EpipolarSamples => "epipolar_samples",
            Knob::FroxelSlices => "froxel_slices",
        }
    }

    /// The knob's column heading in the text table.
    const fn heading(self) -> &'static str {
        match self {
            Knob::Steps => "steps",
            Knob::Spokes => "spokes",
            Knob::EpipolarSamples => "samples",
            Knob::FroxelSlices => "slices",
        }
    }

    fn get(self, s: &RenderSettings) -> u32 {
        match self {
            Knob::Steps => s.steps,
            Knob::Spokes => s.spokes,
            Knob::EpipolarSamples => s.epipolar_samples,
            Knob::FroxelSlices => s.froxel_grid[2],
        }
    }

    fn set(self, s: RenderSettings, v: u32) -> RenderSettings {
        match self {
            Knob::Steps => RenderSettings { steps: v, ..s },
            Knob::Spokes => RenderSettings { spokes: v, ..s },
            Knob::EpipolarSamples => RenderSettings { epipolar_samples: v, ..s },
            Knob::FroxelSlices => RenderSettings { froxel_grid: scaled_froxel_grid(s.froxel_grid, v), ..s },
        }
    }
}

/// The traditional march's samples per ray.
pub const TRADITIONAL_STEPS: [u32; 7] = [16, 32, 64, 128, 256, 512, 1024];
/// The radial map's texels per spoke, for `radial` and `minmax`.
pub const SPOKE_STEPS: [u32; 5] = [64, 128, 256, 512, 1024];
/// Epipolar sampling's texels per spoke, fixed: its time hardly depends on them (docs/bench.md), and at
/// 512 they leave its error to its samples and slices.
pub const EPIPOLAR_STEPS: u32 = 512;
/// Epipolar sampling's sample slots per slice line (a line shorter than that in pixels gets about one
/// sample per pixel, so at small sizes the largest ones coincide).
pub const EPIPOLAR_SAMPLES: [u32; 4] = [128, 256, 512, 1024];

/// The jittered march's samples per ray: engines march a few dozen.
pub const JITTERED_STEPS: [u32; 5] = [8, 16, 32, 64, 128];
/// The froxel grid's depth slices (the image's grid has 64: from 24-pixel tiles at 32 to 6-pixel ones at
/// 128).
pub const FROXEL_SLICES: [u32; 5] = [32, 48, 64, 96, 128];

/// Grid `base` scaled to `slices` slices, its tiles across and down in proportion (at 1080p, 160 × 90 ×
/// 64 becomes 80 × 45 × 32 to 320 × 180 × 128).
pub fn scaled_froxel_grid(base: [u32; 3], slices: u32) -> [u32; 3] {
    let scale = |n: u32| ((n as u64 * slices as u64).div_ceil(base[2] as u64) as u32).max(1);
    [scale(base[0]), scale(base[1]), slices]
}

/// `n` times each of `factors` (halves and doubles), at least 1 and at most [`vrsm::settings::MAX_SPOKES`],
/// in increasing order without repeats.
fn scaled(n: u32, factors: &[f64]) -> Vec<u32> {
    let mut v: Vec<u32> =
        factors.iter().map(|f| ((n as f64 * f).round() as u32).clamp(1, vrsm::settings::MAX_SPOKES)).collect();
    v.sort();
    v.dedup();
    v
}

/// The knobs of `method` and the values the frontier sweeps them over (a knob with one value is fixed);
/// its points are every combination, the last knob varying fastest. `spokes` is the centre of the
/// spoke sweep of the methods that walk spokes at every pixel (`radial`, `minmax`; the view's count under
/// `--spokes auto`), `epipolar_spokes` that of epipolar sampling's slices. `None` for the reference, the
/// ground truth the errors are measured against.
///
/// The knobs follow the method's plan, so a method with a plan of its own does not compile until it gets
/// its arm here, and one with a new `SpokeData` sweeps as the other spoke methods do.
pub fn knobs(method: Method, spokes: u32, epipolar_spokes: u32) -> Option<Vec<(Knob, Vec<u32>)>> {
    match method.plan() {
        Plan::March(MarchStart::Midpoint) => Some(vec![(Knob::Steps, TRADITIONAL_STEPS.to_vec())]),
        Plan::March(MarchStart::Jittered) => Some(vec![(Knob::Steps, JITTERED_STEPS.to_vec())]),
        Plan::Froxels => Some(vec![(Knob::FroxelSlices, FROXEL_SLICES.to_vec())]),
        Plan::Spokes { at: WalkAt::Pixels, .. } => {
            Some(vec![(Knob::Spokes, scaled(spokes, &[0.25, 0.5, 1.0])), (Knob::Steps, SPOKE_STEPS.to_vec())])
        }
        Plan::Spokes { at: WalkAt::EpipolarSamples, .. } => Some(vec![
            (Knob::Steps, vec![EPIPOLAR_STEPS]),
            (Knob::Spokes, scaled(epipolar_spokes, &[0.5, 1.0, 2.0])),
            (Knob::EpipolarSamples, EPIPOLAR_SAMPLES.to_vec()),
        ]),
        Plan::Exact => None,
    }
}

/// Every combination of `knobs`' values applied to `base`, the last knob varying fastest.
fn combinations(base: RenderSettings, knobs: &[(Knob, Vec<u32>)]) -> Vec<RenderSettings> {
    knobs.iter().fold(vec![base], |points, (knob, values)| {
        points.iter().flat_map(|&p| values.iter().map(move |&v| knob.set(p, v))).collect()
    })
}

/// Which of `points` (time, error) are Pareto-optimal: those that no other point dominates, where `q`
/// dominates `p` when it is at most as slow and at most as wrong and strictly better in one of the two
/// (so of two points with equal times the less wrong one dominates, and two points equal in both keep
/// each other). A point with a time or an error that is not a number is never optimal and dominates
/// nothing.
pub fn pareto(points: &[(f64, f64)]) -> Vec<bool> {
    let valid = |p: &(f64, f64)| p.0.is_finite() && p.1.is_finite();
    points
        .iter()
        .map(|p| valid(p) && !points.iter().any(|q| valid(q) && q.0 <= p.0 && q.1 <= p.1 && (q.0 < p.0 || q.1 < p.1)))
        .collect()
}

/// One point of the frontier: a method at one setting of its knobs, timed and measured.
#[derive(Clone, Debug, Serialize)]
pub struct FrontierPoint {
    pub method: Method,
    /// The values of the method's knobs at this point, by [`Knob::name`] (fixed ones included).
    pub knobs: BTreeMap<&'static str, u32>,
    /// Median frame time (ms), as [`crate::bench::BenchRow::ms`]: the time the Pareto flags use.
    pub ms: f64,
    /// Mean frame time (ms).
    pub ms_mean: f64,
    pub ms_min: f64,
    pub ms_max: f64,
    /// Median and mean wall-clock time per frame (ms).
    pub ms_wall: f64,
    pub ms_wall_mean: f64,
    pub psnr_db: f64,
    pub flip_mean: f64,
    /// `mean |a − b| / mean b` of the in-scatter against the reference: the error the Pareto flags use.
    pub rel_mean: f64,
    pub rel_p99: f64,
    pub reads_per_pixel: f64,
    pub walks_per_pixel: f64,
    /// Set when the frame fell back to another method.
    pub fallback: Option<String>,
    /// No other point of the same method is at most as slow and at most as wrong (by `rel_mean`), and
    /// better in one ([`pareto`]).
    pub pareto_method: bool,
    /// The same over the points of every method.
    pub pareto_overall: bool,
}

/// The fastest points at or below one error level.
#[derive(Clone, Debug, Serialize)]
pub struct FastestAt {
    /// The error level: `rel_mean` at most this.
    pub rel_mean_at_most: f64,
    /// The fastest point of any method at the level (its index in [`FrontierReport::points`]), `None`
    /// where no point reaches it.
    pub point: Option<usize>,
    /// Each method's fastest point at the level, by method name.
    pub per_method: BTreeMap<&'static str, Option<usize>>,
}

#[derive(Clone, Debug, Serialize)]
pub struct FrontierReport {
    #[serde(flatten)]
    pub setup: BenchSetup,
    /// The points, method by method in the reports' order, each method's in its sweep's order.
    pub points: Vec<FrontierPoint>,
    /// The fastest points at each of [`ERROR_LEVELS`].
    pub fastest: Vec<FastestAt>,
}

/// The error levels (`rel_mean`) at which the table and the JSON name the fastest point: 10 % to 0.1 %.
pub const ERROR_LEVELS: [f64; 5] = [0.1, 0.03, 0.01, 0.003, 0.001];

/// The fastest of `candidates` (indices into `points`) with `rel_mean` at most `level`; of equal times,
/// the less wrong.
fn fastest(points: &[FrontierPoint], candidates: impl Iterator<Item = usize>, level: f64) -> Option<usize> {
    candidates
        .filter(|&i| points[i].rel_mean <= level && points[i].ms.is_finite())
        .min_by(|&a, &b| points[a].ms.total_cmp(&points[b].ms).then(points[a].rel_mean.total_cmp(&points[b].rel_mean)))
}

/// Sweeps each of `opts.methods` over its [`knobs`] and times every point. The points are timed in
/// groups like the bench's rows of one step count: the k-th point of each method together (warm-up and
/// timed frames round-robin over them), so that the methods share the machine's state as in the bench.
/// `opts.steps` is not read.
pub fn run(opts: &BenchOptions) -> Result<FrontierReport> {
    check_options(opts)?;
    let mut methods: Vec<Method> = Vec::new();
    for &m in &opts.methods {
        if !methods.contains(&m) {
            methods.push(m);
        }
    }
    methods.sort_by_key(|m| m.report_rank());
    let mut sweeps: Vec<Vec<RenderSettings>> = Vec::new();
    for &method in &methods {
        let spokes = if method == Method::EpipolarSampling { opts.epipolar_spokes } else { opts.base.spokes };
        let knobs = knobs(method, opts.base.spokes, opts.epipolar_spokes)
            .with_context(|| format!("--frontier: the {} method has no knobs to sweep", method.name()))?;
        let points = combinations(RenderSettings { method, spokes, ..opts.base }, &knobs);
        for p in &points {
            p.validate().with_context(|| format!("--frontier: {} at {}", method.name(), knob_text(p, &knobs)))?;
        }
        sweeps.push(points);
    }
    let reference = fidelity_reference(opts)?;
    let count: usize = sweeps.iter().map(Vec::len).sum();
    let progress = Progress::new("frontier", count as u64 * ticks_per_point(opts), opts.progress);
    let mut timed: Vec<Vec<Option<crate::bench::TimedRow>>> =
        sweeps.iter().map(|s| (0..s.len()).map(|_| None).collect()).collect();
    let groups = sweeps.iter().map(Vec::len).max().unwrap_or(0);
    for g in 0..groups {
        let members: Vec<usize> = (0..sweeps.len()).filter(|&m| g < sweeps[m].len()).collect();
        let points: Vec<RenderSettings> = members.iter().map(|&m| sweeps[m][g]).collect();
        for (&m, row) in members.iter().zip(time_points(opts, &points, &reference, &progress)?) {
            timed[m][g] = Some(row);
        }
    }
    progress.finish();
    let mut points = Vec::with_capacity(count);
    for ((&method, sweep), rows) in methods.iter().zip(&sweeps).zip(timed) {
        let knobs = knobs(method, opts.base.spokes, opts.epipolar_spokes).expect("checked above");
        for (settings, row) in sweep.iter().zip(rows) {
            let t = row.expect("every point is timed");
            let r = t.row;
            points.push(FrontierPoint {
                method,
                knobs: knobs.iter().map(|(k, _)| (k.name(), k.get(settings))).collect(),
                ms: r.ms,
                ms_mean: t.ms_mean,
                ms_min: r.ms_min,
                ms_max: r.ms_max,
                ms_wall: r.ms_wall,
                ms_wall_mean: t.ms_wall_mean,
                psnr_db: r.psnr_db,
                flip_mean: r.flip_mean,
                rel_mean: r.rel_mean,
                rel_p99: r.rel_p99,
                reads_per_pixel: r.reads_per_pixel,
                walks_per_pixel: r.walks_per_pixel,
                fallback: r.fallback,
                pareto_method: false,
                pareto_overall: false,
            });
        }
    }
    mark_pareto(&mut points);
    let fastest = ERROR_LEVELS
        .iter()
        .map(|&level| FastestAt {
            rel_mean_at_most: level,
            point: fastest(&points, 0..points.len(), level),
            per_method: methods
                .iter()
                .map(|&m| (m.name(), fastest(&points, (0..points.len()).filter(|&i| points[i].method == m), level)))
                .collect(),
        })
        .collect();
    Ok(FrontierReport { setup: crate::bench::setup(opts), points, fastest })
}

/// Sets the points' Pareto flags by (`ms`, `rel_mean`): within each method, and over all of them.
pub fn mark_pareto(points: &mut [FrontierPoint]) {
    let all: Vec<(f64, f64)> = points.iter().map(|p| (p.ms, p.rel_mean)).collect();
    for (p, overall) in points.iter_mut().zip(pareto(&all)) {
        p.pareto_overall = overall;
    }
    let mut methods: Vec<Method> = points.iter().map(|p| p.method).collect();
    methods.dedup();
    for m in methods {
        let idx: Vec<usize> = (0..points.len()).filter(|&i| points[i].method == m).collect();
        let own: Vec<(f64, f64)> = idx.iter().map(|&i| all[i]).collect();
        for (&i, flag) in idx.iter().zip(pareto(&own)) {
            points[i].pareto_method = flag;
        }
    }
}

/// "steps 256, spokes 1120": the knobs of `settings`.
fn knob_text(settings: &RenderSettings, knobs: &[(Knob, Vec<u32>)]) -> String {
    knobs.iter().map(|(k, _)| format!("{} {}", k.heading(), k.get(settings))).collect::<Vec<_>>().join(", ")
}

/// "steps 256, spokes 1120": a point's knobs.
fn point_knobs(p: &FrontierPoint) -> String {
    (Knob::ALL.iter())
        .filter_map(|k| p.knobs.get(k.name()).map(|v| format!("{} {v}", k.heading())))
        .collect::<Vec<_>>()
        .join(", ")
}

/// An error level as a percentage ("0.3%").
fn percent(level: f64) -> String {
    let s = format!("{:.3}", level * 100.0);
    format!("{}%", s.trim_end_matches('0').trim_end_matches('.'))
}

/// The frontier as text: each method's points with their knobs, times, errors and Pareto flags, then the
/// fastest point at each error level.
pub fn table(report: &FrontierReport) -> String {
    let setup = &report.setup;
    let mut s = format!(
        "vrsm bench --frontier: scene {}, {}x{}, shadow map {}², {} segments, {} frames per point after a warm-up of {} frames and {} s, the k-th points of the methods interleaved\nadapter: {}, renderer {}, timing: {}\nfidelity against the reference at {}x{}; ms = median frame time; pareto (by ms and rel_mean): method = no point of the same method is at most as slow and at most as wrong, all = no point of any method is\n",
        setup.scene,
        setup.width,
        setup.height,
        setup.shadow_map,
        setup.segment_shape,
        setup.frames,
        setup.warmup_frames,
        setup.warmup_seconds,
        adapter_line(setup),
        setup.renderer,
        setup.timing,
        setup.fidelity_width,
        setup.fidelity_height
    );
    let mut methods: Vec<Method> = report.points.iter().map(|p| p.method).collect();
    methods.dedup();
    let knob_cols: String = Knob::ALL.iter().map(|k| format!("{:>7}", k.heading())).collect::<Vec<_>>().join(" ");
    for m in &methods {
        let swept: Vec<&str> = Knob::ALL
            .iter()
            .filter(|k| {
                let mut v: Vec<u32> = report
                    .points
                    .iter()
                    .filter(|p| p.method == *m)
                    .filter_map(|p| p.knobs.get(k.name()).copied())
                    .collect();
                v.dedup();
                v.len() > 1
            })
            .map(|k| k.heading())
            .collect();
        s += &format!("\n{} (swept: {}):\n", m.name(), swept.join(" × "));
        s += &format!("  {knob_cols} | ms median |  ms mean | rel_mean |  rel_p99 |   FLIP | pareto\n");
        for p in report.points.iter().filter(|p| p.method == *m) {
            let knobs: String = Knob::ALL
                .iter()
                .map(|k| format!("{:>7}", p.knobs.get(k.name()).map_or("-".to_string(), |v| v.to_string())))
                .collect::<Vec<_>>()
                .join(" ");
            let flags = match (p.pareto_method, p.pareto_overall) {
                (true, true) => "method, all",
                (true, false) => "method",
                (false, true) => "all",
                (false, false) => "",
            };
            let fallback = p.fallback.as_ref().map_or(String::new(), |f| format!(" (fell back: {f})"));
            s += &format!(
                "  {knobs} | {:9.2} | {:8.2} | {:8.2e} | {:8.2e} | {:.4} | {flags}{fallback}\n",
                p.ms, p.ms_mean, p.rel_mean, p.rel_p99, p.flip_mean
            );
        }
    }
    s += "\nfastest at each error level (rel_mean at most the level; median frame ms):\n";
    for f in &report.fastest {
        let best = f.point.map_or("no point reaches it".to_string(), |i| {
            let p = &report.points[i];
            format!("{} ({}) {:.2} ms, rel_mean {:.2e}", p.method.name(), point_knobs(p), p.ms, p.rel_mean)
        });
        let per: Vec<String> = methods
            .iter()
            .map(|m| {
                let i = f.per_method.get(m.name()).copied().flatten();
                format!("{} {}", m.name(), i.map_or("-".to_string(), |i| format!("{:.2}", report.points[i].ms)))
            })
            .collect();
        s +=
            &format!("  rel_mean <= {:>6}: {best}; per method (ms): {}\n", percent(f.rel_mean_at_most), per.join(", "));
    }
    s
}

/// One CSV line per point: its method, a column per [`Knob`] (empty where the method has no such knob),
/// its times, errors and Pareto flags.
pub fn csv(report: &FrontierReport) -> String {
    let knobs: Vec<&str> = Knob::ALL.iter().map(|k| k.name()).collect();
    let mut s = format!(
        "method,{},ms,ms_mean,ms_min,ms_max,ms_wall,ms_wall_mean,psnr_db,flip_mean,rel_mean,rel_p99,reads_per_pixel,walks_per_pixel,pareto_method,pareto_overall\n",
        knobs.join(",")
    );
    for p in &report.points {
        let values: Vec<String> =
            knobs.iter().map(|k| p.knobs.get(k).map_or(String::new(), |v| v.to_string())).collect();
        s += &format!(
            "{},{},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.3},{:.5},{:.4e},{:.4e},{:.3},{:.4},{},{}\n",
            p.method.name(),
            values.join(","),
            p.ms,
            p.ms_mean,
            p.ms_min,
            p.ms_max,
            p.ms_wall,
            p.ms_wall_mean,
            p.psnr_db,
            p.flip_mean,
            p.rel_mean,
            p.rel_p99,
            p.reads_per_pixel,
            p.walks_per_pixel,
            p.pareto_method,
            p.pareto_overall,
        );
    }
    s
}

/// A point's error in one panel of the plot.
type ErrorOf = fn(&FrontierPoint) -> f64;

/// The frontier as a PNG: log-log, error against median frame time, `rel_mean` on the left and FLIP on the
/// right. Each method in its colour: its Pareto points (by that panel's error) joined and marked with
/// squares, its other points as dots; the points Pareto-optimal over all methods ringed.
pub fn plot(report: &FrontierReport, path: &Path) -> Result<()> {
    use crate::plot::{Canvas, Chart, Scale, Series};
    if report.points.is_empty() {
        bail!("--plot: the frontier has no points");
    }
    let mut canvas = Canvas::new(1200, 540);
    let mut methods: Vec<Method> = report.points.iter().map(|p| p.method).collect();
    methods.dedup();
    let title =
        format!("{} {}x{} on {}", report.setup.scene, report.setup.width, report.setup.height, report.setup.adapter);
    let panels: [(u32, &str, &str, ErrorOf); 2] =
        [(0, title.as_str(), "rel_mean", |p| p.rel_mean), (600, "flip against time", "flip mean", |p| p.flip_mean)];
    for (x0, title, y_label, error) in panels {
        let all: Vec<(f64, f64)> = report.points.iter().map(|p| (p.ms, error(p))).collect();
        let overall = pareto(&all);
        let series: Vec<Series> = methods
            .iter()
            .map(|&m| {
                let idx: Vec<usize> = (0..all.len()).filter(|&i| report.points[i].method == m).collect();
                let own: Vec<(f64, f64)> = idx.iter().map(|&i| all[i]).collect();
                let flags = pareto(&own);
                let pick = |keep: bool| own.iter().zip(&flags).filter(|(_, &f)| f == keep).map(|(p, _)| *p).collect();
                Series {
                    label: m.name(),
                    color: method_colour(m),
                    points: pick(true),
                    dots: pick(false),
                    ringed: idx.iter().filter(|&&i| overall[i]).map(|&i| all[i]).collect(),
                }
            })
            .collect();
        let chart = Chart {
            x0,
            y0: 0,
            width: 600,
            height: 510,
            title,
            x_label: "ms per frame (median)",
            y_label,
            x_scale: Scale::LogDecades,
            y_scale: Scale::LogDecades,
        };
        canvas.chart(&chart, &series);
    }
    canvas.text(
        70,
        518,
        "squares joined: pareto per method (by the error of the panel). ringed: pareto over all methods. dots: the other points",
        [30, 30, 30],
    );
    canvas.save(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pareto_flags_hand_made_points() {
        // (ms, error)
        let points = [
            (1.0, 0.10),          // fastest: optimal
            (2.0, 0.05),          // optimal
            (2.0, 0.07),          // as fast as the one before and more wrong: dominated
            (3.0, 0.05),          // slower and as wrong as (2, 0.05): dominated
            (4.0, 0.01),          // optimal
            (4.0, 0.01),          // an exact tie with the one before: both optimal
            (5.0, 0.02),          // slower and more wrong than (4, 0.01): dominated
            (0.5, f64::NAN),      // no error: never optimal, dominates nothing
            (f64::INFINITY, 0.0), // no time: the same
        ];
        let flags = pareto(&points);
        assert_eq!(flags, [true, true, false, false, true, true, false, false, false]);
        assert_eq!(pareto(&[]), Vec::<bool>::new());
        assert_eq!(pareto(&[(3.0, 0.5)]), [true]);
        // Equal errors: only the fastest stays; equal times: only the least wrong.
        assert_eq!(pareto(&[(2.0, 0.1), (1.0, 0.1), (3.0, 0.1)]), [false, true, false]);
        assert_eq!(pareto(&[(1.0, 0.2), (1.0, 0.1), (1.0, 0.3)]), [false, true, false]);
    }

    fn point(method: Method, ms: f64, rel_mean: f64) -> FrontierPoint {
        FrontierPoint {
            method,
            knobs: BTreeMap::new(),
            ms,
            ms_mean: ms,
            ms_min: ms,
            ms_max: ms,
            ms_wall: ms,
            ms_wall_mean: ms,
            psnr_db: 0.0,
            flip_mean: 0.0,
            rel_mean,
            rel_p99: 0.0,
            reads_per_pixel: 0.0,
            walks_per_pixel: 1.0,
            fallback: None,
            pareto_method: false,
            pareto_overall: false,
        }
    }

    #[test]
    fn pareto_within_each_method_and_over_all() {
        let mut points = vec![
            point(Method::Traditional, 1.0, 0.1),
            point(Method::Traditional, 4.0, 0.01),
            point(Method::Radial, 2.0, 0.02),
            point(Method::Radial, 3.0, 0.03),
        ];
        mark_pareto(&mut points);
        let flags: Vec<(bool, bool)> = points.iter().map(|p| (p.pareto_method, p.pareto_overall)).collect();
        assert_eq!(flags, [(true, true), (true, true), (true, true), (false, false)]);
        assert_eq!(fastest(&points, 0..4, 0.05), Some(2));
        assert_eq!(fastest(&points, 0..2, 0.05), Some(1));
        assert_eq!(fastest(&points, 0..4, 0.001), None);
    }

    #[test]
    fn every_method_but_the_reference_has_knobs() {
        for m in Method::ALL {
            let k = knobs(m, 1000, 256);
            assert_eq!(k.is_none(), m == Method::Reference, "{m:?}");
            for (knob, values) in k.into_iter().flatten() {
                assert!(!values.is_empty() && values.windows(2).all(|w| w[0] < w[1]), "{m:?} {knob:?}: {values:?}");
            }
        }
        assert_eq!(scaled(1000, &[0.25, 0.5, 1.0]), [250, 500, 1000]);
        assert_eq!(scaled(256, &[0.5, 1.0, 2.0]), [128, 256, 512]);
        assert_eq!(scaled(1, &[0.25, 0.5, 1.0]), [1]);
        let radial = knobs(Method::Radial, 1000, 256).unwrap();
        let points = combinations(RenderSettings { method: Method::Radial, ..RenderSettings::DEFAULT }, &radial);
        assert_eq!(points.len(), 3 * SPOKE_STEPS.len());
        assert_eq!((points[0].spokes, points[0].steps), (250, 64));
        assert_eq!((points[1].spokes, points[1].steps), (250, 128));
        assert_eq!(points.last().map(|p| (p.spokes, p.steps)), Some((1000, 1024)));
        assert_eq!(percent(0.003), "0.3%");
        assert_eq!(percent(0.1), "10%");
    }

    #[test]
    fn the_froxel_sweep_scales_the_tiles_with_the_slices() {
        let base = [160, 90, 64];
        assert_eq!(scaled_froxel_grid(base, 64), base);
        assert_eq!(scaled_froxel_grid(base, 32), [80, 45, 32]);
        assert_eq!(scaled_froxel_grid(base, 128), [320, 180, 128]);
        assert_eq!(scaled_froxel_grid([40, 23, 64], 32), [20, 12, 32]);
        let froxel = knobs(Method::Froxel, 1000, 256).unwrap();
        let start = RenderSettings { method: Method::Froxel, froxel_grid: [40, 23, 64], ..RenderSettings::DEFAULT };
        let points = combinations(start, &froxel);
        assert_eq!(points.len(), FROXEL_SLICES.len());
        assert!(points.iter().all(|p| p.validate().is_ok()));
        assert_eq!(points.iter().map(|p| Knob::FroxelSlices.get(p)).collect::<Vec<_>>(), FROXEL_SLICES);
    }
}
