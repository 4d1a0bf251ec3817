//! `vrsm bench`: the paper's Table 1 (time of each method asked for, any but the reference, against step
//! count) on the machine at hand, with work counts and fidelity against the ground truth.
//!
//! Every (method, steps) row is timed over `frames` frames on one renderer and adapter in one run: the
//! median, minimum and maximum frame time (a GPU timestamp scope around the whole frame, gaps and clears
//! included, or the wall clock of a frame submitted at once), the sum of the pass scopes beside it, per-pass
//! medians, shadow reads per pixel, segment statistics, and the in-scatter's PSNR and FLIP against the
//! reference, which is rendered once per scene and size and cached on disk.
//!
//! So that clocks and caches favour no method, the rows of one step count are run together: first a
//! warm-up of back-to-back frames, round-robin over the methods, until each has run at least `warmup`
//! frames and `warmup_seconds` seconds of frames (and its segment buffer has stopped growing); then the
//! timed frames, round-robin again, each round starting one method later. Timed GPU frames have the
//! statistics counters compiled out; a row's counts and its image come from one extra untimed frame of a
//! renderer with them. A timed frame holds no read-back: the segment buffers' growth check runs after its
//! clock stops, and so do the timestamps' read-back.
//!
//! [`time_points`] times any group of (method, settings) points so; the bench's rows are the steps grid
//! over it, and `vrsm bench --frontier` (`crate::frontier`) each method's knobs.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use serde::Serialize;

use crate::flip::flip_mean;
use crate::progress::{Progress, TerminalProgress};
use vrsm::cpu::{render, render_with_progress};
use vrsm::gpu::{FrameClock, GpuContext, GpuSceneRenderer};
use vrsm::image_io::{read_linear, Image, OutputFile};
use vrsm::metrics::image_errors;
use vrsm::scene::Scene;
use vrsm::{Aov, Choice, Method, RenderOutput, RenderSettings};

/// Median, minimum and maximum of a set of timings.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct TimingStats {
    pub median: f64,
    pub min: f64,
    pub max: f64,
}

impl TimingStats {
    /// `None` for an empty set; the median of an even count is the mean of the middle two.
    pub fn of(samples: &[f64]) -> Option<Self> {
        if samples.is_empty() {
            return None;
        }
        let mut s = samples.to_vec();
        s.sort_by(f64::total_cmp);
        let n = s.len();
        let median = if n % 2 == 1 { s[n / 2] } else { 0.5 * (s[n / 2 - 1] + s[n / 2]) };
        Some(Self { median, min: s[0], max: s[n - 1] })
    }
}

#[derive(Clone, Debug, Serialize)]
pub struct BenchRow {
    pub method: Method,
    pub steps: u32,
    /// Median time per frame (ms): the GPU timestamp scope around the whole frame (gaps between passes and
    /// clears included), the wall clock of a frame submitted at once (`--timing wall`), or the CPU
    /// renderer's time.
    pub ms: f64,
    pub ms_min: f64,
    pub ms_max: f64,
    /// Median over the frames of the sum of the pass times (ms); `ms − ms_passes` is what lies between
    /// the passes.
    pub ms_passes: f64,
    /// Median wall-clock time per frame (ms), per-frame CPU work and synchronisation included.
    pub ms_wall: f64,
    /// Median time per pass (ms).
    pub passes: BTreeMap<String, f64>,
    /// PSNR of the in-scatter against the reference's robust peak ([`vrsm::metrics::psnr`]).
    pub psnr_db: f64,
    /// PSNR against the reference's largest value, the glow's ([`vrsm::metrics::psnr_peak`]).
    pub psnr_peak_db: f64,
    pub flip_mean: f64,
    /// `mean |a − b| / mean b` of the in-scatter against the reference.
    pub rel_mean: f64,
    /// The 99th percentile of per-pixel relative error over the pixels above 1 % of the reference's mean
    /// ([`vrsm::metrics::rel_p99`]).
    pub rel_p99: f64,
    pub reads_per_pixel: f64,
    pub segments_mean: Option<f64>,
    pub segments_max: Option<u32>,
    pub capped_spokes: Option<u32>,
    /// Memory the stored segments take (MiB).
    pub segment_mib: Option<f64>,
    /// Pixels whose ray was marched instead of walked (radial).
    pub marched_pixels: Option<u64>,
    /// Set when the frame fell back to another method.
    pub fallback: Option<String>,
    /// Per pass (GPU rows; the timed renderer's frame, run once more untimed): compute dispatches and
    /// invocations launched, the indirect ones as the GPU sized them, and the bytes written to targets and
    /// buffers (from the counts of the read-back frame, [`vrsm::gpu::traffic`]). The shape of the work,
    /// comparable without a GPU.
    pub work: BTreeMap<String, vrsm::gpu::PassWork>,
    /// Compute dispatches per frame (the sum of `work`).
    pub dispatches: u32,
    /// Compute invocations per frame (the sum of `work`).
    pub invocations: u64,
    /// Bytes written per frame (the sum of `work`).
    pub bytes_written: u64,
    /// Rays walked (or marched, or integrated) per pixel: 1 for the per-pixel methods; for epipolar, its
    /// walked samples and directly walked pixels over the pixels.
    pub walks_per_pixel: f64,
}

/// What a bench run says about itself: the adapter, the timing and the settings its rows share (the
/// head of the JSON of `vrsm bench` and of `vrsm bench --frontier`).
#[derive(Clone, Debug, Serialize)]
pub struct BenchSetup {
    /// The adapter's name (`cpu, N threads` for the CPU renderer).
    pub adapter: String,
    /// wgpu's device type: `DiscreteGpu`, `IntegratedGpu`, `VirtualGpu`, `Cpu` (a software adapter such as
    /// lavapipe), `Other`; `cpu` for the CPU renderer.
    pub device_type: String,
    /// The driver's name and its version information, as the adapter reports them.
    pub driver: String,
    pub driver_info: String,
    pub backend: String,
    pub renderer: String,
    pub timing: String,
    pub scene: String,
    pub width: u32,
    pub height: u32,
    pub fidelity_width: u32,
    pub fidelity_height: u32,
    pub shadow_map: u32,
    pub spokes: u32,
    /// The spokes (slices) of the epipolar rows.
    pub epipolar_spokes: u32,
    /// `constant` or `two-angle`.
    pub segment_shape: &'static str,
    /// `adaptive` or `fixed`.
    pub segment_storage: &'static str,
    pub max_segments: u32,
    pub segment_budget_mib: u32,
    pub frames: u32,
    /// The warm-up per row: at least this many frames and this many seconds of them.
    pub warmup_frames: u32,
    pub warmup_seconds: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct BenchReport {
    #[serde(flatten)]
    pub setup: BenchSetup,
    pub rows: Vec<BenchRow>,
}

pub struct BenchOptions<'a> {
    pub scene_name: String,
    pub scene: Scene,
    pub steps: Vec<u32>,
    pub methods: Vec<Method>,
    pub frames: u32,
    /// The fewest warm-up frames per row.
    pub warmup: u32,
    /// The least time of back-to-back warm-up frames per row, in seconds.
    pub warmup_seconds: f64,
    pub base: RenderSettings,
    /// The spoke count of the epipolar rows (`--spokes auto` chooses fewer for them).
    pub epipolar_spokes: u32,
    /// Size at which fidelity is measured (the bench size by default).
    pub fidelity_size: (u32, u32),
    pub gpu: Option<&'a GpuContext>,
    pub cache_dir: PathBuf,
    pub progress: bool,
    /// How GPU frames are timed.
    pub timing: BenchTiming,
}

/// How `vrsm bench` times GPU frames.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BenchTiming {
    /// GPU timestamps: the frame's own scope is the frame time, the pass scopes its parts. An adapter without
    /// timestamp queries, or a scope without a timestamp, is an error.
    Timestamps,
    /// The clock: each timed frame is submitted at once and timed from submission to completion (the same
    /// for every method); the per-pass times come from as many more frames, each pass submitted and waited
    /// for on its own.
    Wall,
}

/// A stable 64-bit FNV-1a hash.
fn fnv1a(hash: &mut u64, bytes: &[u8]) {
    for b in bytes {
        *hash ^= *b as u64;
        *hash = hash.wrapping_mul(0x0100_0000_01b3);
    }
}

/// Cache key of the reference in-scatter of `scene` at `width × height`: every scene value (every light's),
/// the size, the crate version and the reference's [`vrsm::reference::MODEL_REVISION`] (either may change
/// the reference).
pub fn reference_key(scene: &Scene, width: u32, height: u32) -> String {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    let header = format!(
        "{}|r{}|{:?}|{:?}|{:?}|{width}x{height}",
        env!("CARGO_PKG_VERSION"),
        vrsm::reference::MODEL_REVISION,
        scene.camera,
        scene.lights,
        scene.medium
    );
    fnv1a(&mut h, header.as_bytes());
    for mesh in &scene.meshes {
        fnv1a(&mut h, format!("{:?}{}", mesh.albedo, mesh.closed).as_bytes());
        for t in &mesh.triangles {
            for v in t {
                for c in v.to_array() {
                    fnv1a(&mut h, &c.to_bits().to_le_bytes());
                }
            }
        }
    }
    format!("{h:016x}")
}

/// The reference in-scatter of `scene` at the given size, from the cache or rendered (and cached).
pub fn reference_inscatter(scene: &Scene, width: u32, height: u32, cache_dir: &Path, progress: bool) -> Result<Image> {
    let mut scene = scene.clone();
    scene.camera.width = width;
    scene.camera.height = height;
    let path = cache_dir.join(format!("reference-{}.exr", reference_key(&scene, width, height)));
    if let Ok(image) = read_linear(&path) {
        if (image.width, image.height) == (width, height) {
            return Ok(image);
        }
    }
    eprintln!("rendering the reference in-scatter at {width}x{height} for fidelity (cached in {})", path.display());
    let settings = RenderSettings { method: Method::Reference, ..RenderSettings::default() };
    let image = render_with_progress(&scene, &settings, &TerminalProgress::new(progress))?.image(Aov::Inscatter);
    std::fs::create_dir_all(cache_dir)
        .with_context(|| format!("cannot create the cache folder {}", cache_dir.display()))?;
    OutputFile::create(&path)?.commit(&image, 0.0)?;
    Ok(image)
}

fn render_once(gpu: Option<&GpuContext>, scene: &Scene, settings: &RenderSettings) -> Result<RenderOutput> {
    match gpu {
        Some(ctx) => Ok(vrsm::gpu::render_gpu(ctx, scene, settings, 0.0)?.output),
        None => render(scene, settings),
    }
}

/// One frame's times.
struct Sample {
    /// The frame time ([`BenchRow::ms`]).
    frame_ms: f64,
    wall_ms: f64,
    passes: Vec<vrsm::PassTiming>,
    /// The frame grew a segment buffer: the next frame differs (warm-up goes on).
    grew: bool,
}

/// One method's renderer at one step count, run frame after frame.
enum Runner<'a> {
    /// The viewer's frames ([`GpuSceneRenderer::for_display`]): statistics counters compiled out, and the
    /// display's render targets ([`GpuSceneRenderer::display_targets`]: with one light the composite is
    /// folded into the in-scatter passes); the row's counts and image come from
    /// a read-back frame of [`vrsm::gpu::render_gpu`].
    Gpu(Box<GpuSceneRenderer<'a>>),
    /// The CPU renderer, whose statistics cost nothing worth compiling out; its last output is the row's.
    Cpu { scene: &'a Scene, settings: RenderSettings, last: Option<Box<RenderOutput>> },
}

impl Runner<'_> {
    /// A frame timed as `clock` says (the CPU renderer ignores it).
    fn frame(&mut self, clock: FrameClock) -> Result<Sample> {
        match self {
            Runner::Gpu(r) => {
                let t = r.frame_with(clock)?;
                let grew = r.grew_segments;
                let sum: f64 = t.passes.iter().map(|p| p.ms).sum();
                let frame_ms = match clock {
                    FrameClock::Timestamps => {
                        if !t.untimed.is_empty() {
                            bail!(
                                "--timing timestamps: {} yielded no GPU timestamp on this adapter; use --timing wall",
                                t.untimed.join(", ")
                            );
                        }
                        t.frame_ms.context("--timing timestamps: the frame yielded no GPU timestamp")?
                    }
                    FrameClock::Wall => t.frame_ms.context("a wall-clock frame without its time")?,
                    FrameClock::WallPerPass => sum,
                    FrameClock::Display => {
                        bail!("the bench times its frames; a display frame reports an earlier one's")
                    }
                };
                Ok(Sample { frame_ms, wall_ms: t.wall_ms, passes: t.passes, grew })
            }
            Runner::Cpu { scene, settings, last } => {
                let out = render(scene, settings)?;
                let ms = out.stats.seconds * 1e3;
                let passes = out.stats.passes.clone();
                *last = Some(Box::new(out));
                Ok(Sample { frame_ms: ms, wall_ms: ms, passes, grew: false })
            }
        }
    }
}

/// The times of one row's timed frames.
#[derive(Default)]
struct RowTimes {
    frame: Vec<f64>,
    wall: Vec<f64>,
    pass_sums: Vec<f64>,
    passes: BTreeMap<String, Vec<f64>>,
    work: WorkShape,
}

/// Dispatches and invocations per compute pass ([`BenchRow::work`]).
type WorkShape = BTreeMap<String, vrsm::gpu::PassWork>;

impl RowTimes {
    fn add_frame(&mut self, s: &Sample) {
        self.frame.push(s.frame_ms);
        self.wall.push(s.wall_ms);
    }

    fn add_passes(&mut self, s: Sample) {
        self.pass_sums.push(s.passes.iter().map(|p| p.ms).sum());
        for p in s.passes {
            self.passes.entry(p.name).or_default().push(p.ms);
        }
    }
}

/// Warm-up frames a runner may take beyond its frames and seconds while its segment buffer still grows.
const MAX_GROWTH_FRAMES: u32 = 32;

/// Refuses options no bench can run with: no timed frames, a warm-up out of range, the reference among the
/// methods, GPU timestamps on an adapter without them.
pub(crate) fn check_options(opts: &BenchOptions) -> Result<()> {
    if opts.frames == 0 {
        bail!("--frames must be at least 1");
    }
    if !(opts.warmup_seconds >= 0.0 && opts.warmup_seconds <= 600.0) {
        bail!("--warmup-seconds {}: must be between 0 and 600", opts.warmup_seconds);
    }
    if opts.methods.contains(&Method::Reference) {
        bail!("--methods: the reference is the ground truth of the fidelity columns, not a benchmarked method");
    }
    if let (Some(ctx), BenchTiming::Timestamps) = (opts.gpu, opts.timing) {
        if !ctx.timestamps {
            bail!("--timing timestamps: adapter {} has no timestamp queries; use --timing wall", ctx.describe());
        }
    }
    Ok(())
}

/// The reference in-scatter at the fidelity size, from the cache or rendered.
pub(crate) fn fidelity_reference(opts: &BenchOptions) -> Result<Image> {
    let (fw, fh) = opts.fidelity_size;
    reference_inscatter(&opts.scene, fw, fh, &opts.cache_dir, opts.progress)
}

/// Progress steps one timed point takes: its timed frames (twice as many under `--timing wall`, whose
/// per-pass times come from frames of their own) and its read-back frame.
pub(crate) fn ticks_per_point(opts: &BenchOptions) -> u64 {
    opts.frames as u64 * if opts.timing == BenchTiming::Wall { 2 } else { 1 } + 1
}

/// One timed point: its row, and the means of its frame times beside the row's medians.
pub(crate) struct TimedRow {
    pub row: BenchRow,
    /// Mean frame time (ms) of the timed frames ([`BenchRow::ms`] is their median).
    pub ms_mean: f64,
    /// Mean wall-clock time (ms) of the timed frames ([`BenchRow::ms_wall`] is their median).
    pub ms_wall_mean: f64,
}

/// Times `points` (each a method with its settings) together, as one group, and measures each: a warm-up
/// of back-to-back frames, round-robin over the points not yet warm, until each has run `opts.warmup`
/// frames and `opts.warmup_seconds` seconds of them (a GPU runner also until its segment buffers stop
/// growing); then `opts.frames` timed frames each, round-robin, each round starting one point later; then
/// the counts, the work's shape and the fidelity from untimed frames. The rows come back in the order of
/// `points`.
pub(crate) fn time_points(
    opts: &BenchOptions,
    points: &[RenderSettings],
    reference: &Image,
    progress: &Progress,
) -> Result<Vec<TimedRow>> {
    let (frame_clock, pass_clock) = match opts.timing {
        BenchTiming::Timestamps => (FrameClock::Timestamps, None),
        BenchTiming::Wall => (FrameClock::Wall, Some(FrameClock::WallPerPass)),
    };
    for s in points {
        s.validate()?;
    }
    let mut runners = Vec::with_capacity(points.len());
    for s in points {
        runners.push(match opts.gpu {
            Some(ctx) => Runner::Gpu(Box::new(GpuSceneRenderer::for_display(ctx, &opts.scene, s, 0.0)?)),
            None => Runner::Cpu { scene: &opts.scene, settings: *s, last: None },
        });
    }
    // Warm-up: back-to-back frames, round-robin over the points not yet warm.
    let n = runners.len();
    // (frames, seconds, grew): a GPU runner warms until its segment buffers have stopped growing.
    let mut warm: Vec<(u32, f64, bool)> = runners.iter().map(|r| (0, 0.0, matches!(r, Runner::Gpu(_)))).collect();
    loop {
        let mut cold = 0;
        for (runner, (frames, seconds, grew)) in runners.iter_mut().zip(&mut warm) {
            let growing = *grew && *frames < opts.warmup.max(1) + MAX_GROWTH_FRAMES;
            if *frames >= opts.warmup && *seconds >= opts.warmup_seconds && !growing {
                continue;
            }
            cold += 1;
            let s = runner.frame(frame_clock)?;
            *frames += 1;
            *seconds += s.wall_ms / 1e3;
            *grew = s.grew;
        }
        if cold == 0 {
            break;
        }
    }
    // Timed frames, round-robin, each round starting one point later.
    let mut times: Vec<RowTimes> = (0..n).map(|_| RowTimes::default()).collect();
    for f in 0..opts.frames as usize {
        for i in 0..n {
            let j = (f + i) % n;
            let s = runners[j].frame(frame_clock)?;
            times[j].add_frame(&s);
            progress.inc(1);
            match pass_clock {
                None => times[j].add_passes(s),
                Some(clock) => {
                    times[j].add_passes(runners[j].frame(clock)?);
                    progress.inc(1);
                }
            }
        }
    }
    // The counts and the image: one untimed frame with the statistics compiled in, renderer by renderer;
    // the work's shape from one more untimed frame of the timed renderer.
    let mut lasts: Vec<(Option<Box<RenderOutput>>, WorkShape)> = Vec::new();
    for runner in runners {
        lasts.push(match runner {
            Runner::Cpu { last, .. } => (last, WorkShape::default()),
            Runner::Gpu(mut r) => (None, r.frame_work()?),
        });
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
    let mut rows = Vec::with_capacity(n);
    for ((settings, mut times), (last, work)) in points.iter().zip(times).zip(lasts) {
        times.work = work;
        let output = match (last, opts.gpu) {
            (Some(output), _) => *output,
            (None, Some(ctx)) => vrsm::gpu::render_gpu(ctx, &opts.scene, settings, 0.0)?.output,
            (None, None) => render(&opts.scene, settings)?,
        };
        progress.inc(1);
        if !times.work.is_empty() {
            // The timed frames' targets are the viewer's.
            let counts = vrsm::gpu::traffic::FrameCounts::of(&output.stats);
            let targets = GpuSceneRenderer::display_targets(&opts.scene);
            for (pass, bytes) in vrsm::gpu::traffic::bytes_written(&opts.scene, settings, targets, &counts) {
                times.work.entry(pass.to_string()).or_default().bytes_written = bytes;
            }
        }
        let (ms_mean, ms_wall_mean) = (mean(&times.frame), mean(&times.wall));
        rows.push(TimedRow { row: row(opts, settings, &output, times, reference)?, ms_mean, ms_wall_mean });
    }
    Ok(rows)
}

/// Runs the benchmark: for each step count, every method at it, timed together ([`time_points`]).
pub fn run(opts: &BenchOptions) -> Result<BenchReport> {
    check_options(opts)?;
    let reference = fidelity_reference(opts)?;
    let total = (opts.methods.len() * opts.steps.len()) as u64 * ticks_per_point(opts);
    let progress = Progress::new("bench", total, opts.progress);
    let settings_of = |method: Method, steps: u32| {
        let spokes = if method == Method::EpipolarSampling { opts.epipolar_spokes } else { opts.base.spokes };
        let settings = RenderSettings { method, steps, spokes, ..opts.base };
        settings.validate().map(|()| settings)
    };
    // (method's place, step's place, row): sorted method by method at the end, as the reports list them.
    let mut rows = Vec::new();
    for (si, &steps) in opts.steps.iter().enumerate() {
        let settings: Vec<RenderSettings> =
            opts.methods.iter().map(|&m| settings_of(m, steps)).collect::<Result<_>>()?;
        for (mi, timed) in time_points(opts, &settings, &reference, &progress)?.into_iter().enumerate() {
            rows.push((mi, si, timed.row));
        }
    }
    progress.finish();
    rows.sort_by_key(|(mi, si, _)| (*mi, *si));
    let rows = rows.into_iter().map(|(_, _, r)| r).collect();
    Ok(BenchReport { setup: setup(opts), rows })
}

/// The adapter, the timing and the shared settings of a run with `opts`.
pub(crate) fn setup(opts: &BenchOptions) -> BenchSetup {
    let timing = match (opts.gpu, opts.timing) {
        (None, _) => "wall clock (CPU renderer)".to_string(),
        (Some(_), BenchTiming::Timestamps) => {
            "GPU timestamps (frame: one scope around the whole frame; passes: a scope each)".to_string()
        }
        (Some(_), BenchTiming::Wall) => {
            "wall clock (frame: submitted at once, submission to completion; passes: each submitted and waited \
             for on its own, in as many more frames)"
                .to_string()
        }
    };
    let (adapter, device_type, driver, driver_info, backend, renderer) = match opts.gpu {
        Some(ctx) => (
            ctx.info.name.clone(),
            format!("{:?}", ctx.info.device_type),
            ctx.info.driver.clone(),
            ctx.info.driver_info.clone(),
            format!("{:?}", ctx.info.backend),
            "gpu".to_string(),
        ),
        None => (
            format!("cpu, {} threads", rayon::current_num_threads()),
            "cpu".to_string(),
            String::new(),
            String::new(),
            "cpu".to_string(),
            "cpu".to_string(),
        ),
    };
    let (fidelity_width, fidelity_height) = opts.fidelity_size;
    BenchSetup {
        adapter,
        device_type,
        driver,
        driver_info,
        backend,
        renderer,
        timing,
        scene: opts.scene_name.clone(),
        width: opts.scene.camera.width,
        height: opts.scene.camera.height,
        fidelity_width,
        fidelity_height,
        shadow_map: opts.base.shadow_map,
        spokes: opts.base.spokes,
        epipolar_spokes: opts.epipolar_spokes,
        segment_shape: opts.base.segment_shape.name(),
        segment_storage: opts.base.segment_storage.name(),
        max_segments: opts.base.max_segments,
        segment_budget_mib: opts.base.segment_budget_mib,
        frames: opts.frames,
        warmup_frames: opts.warmup,
        warmup_seconds: opts.warmup_seconds,
    }
}

/// One row: its times, and the counts and fidelity of `output` (the untimed frame's).
fn row(
    opts: &BenchOptions,
    settings: &RenderSettings,
    output: &RenderOutput,
    times: RowTimes,
    reference: &Image,
) -> Result<BenchRow> {
    let (fw, fh) = opts.fidelity_size;
    // Fidelity at the fidelity size (the counted output when the sizes agree).
    let image = if (output.width, output.height) == (fw, fh) {
        output.image(Aov::Inscatter)
    } else {
        let mut small = opts.scene.clone();
        small.camera.width = fw;
        small.camera.height = fh;
        render_once(opts.gpu, &small, settings)?.image(Aov::Inscatter)
    };
    let t = TimingStats::of(&times.frame).expect("frames > 0");
    let median = |v: &[f64]| TimingStats::of(v).map_or(0.0, |t| t.median);
    let seg = output.stats.segments.clone();
    let errors = image_errors(&image, reference)?;
    Ok(BenchRow {
        method: output.stats.method,
        steps: settings.steps,
        ms: t.median,
        ms_min: t.min,
        ms_max: t.max,
        ms_passes: median(&times.pass_sums),
        ms_wall: median(&times.wall),
        passes: times.passes.into_iter().map(|(k, v)| (k, median(&v))).collect(),
        psnr_db: errors.psnr_db,
        psnr_peak_db: errors.psnr_peak_db,
        flip_mean: flip_mean(&image, reference, 0.0)?,
        rel_mean: errors.rel_mean,
        rel_p99: errors.rel_p99,
        reads_per_pixel: output.stats.reads_per_pixel,
        segments_mean: seg.as_ref().map(|s| s.segments_mean),
        segments_max: seg.as_ref().map(|s| s.segments_max),
        capped_spokes: seg.as_ref().map(|s| s.capped_spokes),
        segment_mib: seg.as_ref().map(|s| s.bytes as f64 / (1u64 << 20) as f64),
        marched_pixels: seg.as_ref().map(|s| s.fallback_pixels),
        fallback: output.stats.fallback.clone(),
        dispatches: times.work.values().map(|w| w.dispatches).sum(),
        invocations: times.work.values().map(|w| w.invocations).sum(),
        bytes_written: times.work.values().map(|w| w.bytes_written).sum(),
        work: times.work,
        walks_per_pixel: if output.stats.method == Method::EpipolarSampling {
            let c = &output.stats.counts;
            (c.epipolar_sources + c.direct_pixels) as f64 / (output.width as f64 * output.height as f64)
        } else {
            1.0
        },
    })
}

/// "name (backend, device type, driver driver_info)", or the CPU renderer's "cpu, N threads".
pub(crate) fn adapter_line(setup: &BenchSetup) -> String {
    if setup.renderer == "cpu" {
        return setup.adapter.clone();
    }
    let driver: Vec<&str> =
        [setup.driver.trim(), setup.driver_info.trim()].into_iter().filter(|s| !s.is_empty()).collect();
    let driver = if driver.is_empty() { String::new() } else { format!(", driver {}", driver.join(" ")) };
    format!("{} ({}, {}{driver})", setup.adapter, setup.backend, setup.device_type)
}

fn find(report: &BenchReport, method: Method, steps: u32) -> Option<&BenchRow> {
    report.rows.iter().find(|r| r.method == method && r.steps == steps)
}

/// The report as a table laid out like the paper's Table 1, with ratio and error columns added.
pub fn table(report: &BenchReport) -> String {
    let mut s = format!(
        "vrsm bench: scene {}, {}x{}, shadow map {}², {} spokes{}, {} segments, {}, {} frames after a warm-up of {} frames and {} s per row, methods interleaved\nadapter: {}, renderer {}, timing: {}\nfidelity against the reference at {}x{}: PSNR against the reference's 99.9th-percentile peak, rel_p99 over the pixels above 1 % of its mean\n\n",
        report.setup.scene,
        report.setup.width,
        report.setup.height,
        report.setup.shadow_map,
        report.setup.spokes,
        if report.rows.iter().any(|r| r.method == Method::EpipolarSampling) {
            format!(" ({} slices for epipolar)", report.setup.epipolar_spokes)
        } else {
            String::new()
        },
        report.setup.segment_shape,
        if report.setup.segment_storage == "fixed" {
            format!("max {} segments per spoke", report.setup.max_segments)
        } else {
            format!("adaptive segments within {} MiB", report.setup.segment_budget_mib)
        },
        report.setup.frames,
        report.setup.warmup_frames,
        report.setup.warmup_seconds,
        adapter_line(&report.setup),
        report.setup.renderer,
        report.setup.timing,
        report.setup.fidelity_width,
        report.setup.fidelity_height
    );
    s += "Step resolution | Traditional ms (min-max)  | Radial ms (min-max)       | Trad/Radial | wall ms trad/radial | wall ratio | PSNR trad/radial dB | FLIP trad/radial | rel_mean trad/radial | rel_p99 trad/radial | reads/px trad/radial | segments mean/max, MiB, capped, marched px\n";
    s += "----------------|---------------------------|---------------------------|-------------|---------------------|------------|---------------------|------------------|----------------------|---------------------|----------------------|-------------------------------------------\n";
    let mut steps: Vec<u32> = report.rows.iter().map(|r| r.steps).collect();
    steps.sort();
    steps.dedup();
    let fmt_t =
        |r: Option<&BenchRow>| r.map_or("-".to_string(), |r| format!("{:8.2} ({:.2}-{:.2})", r.ms, r.ms_min, r.ms_max));
    for st in steps {
        let (t, r) = (find(report, Method::Traditional, st), find(report, Method::Radial, st));
        let ratio = match (t, r) {
            (Some(t), Some(r)) => format!("{:.2}x", t.ms / r.ms),
            _ => "-".into(),
        };
        let wall_ratio = match (t, r) {
            (Some(t), Some(r)) => format!("{:.2}x", t.ms_wall / r.ms_wall),
            _ => "-".into(),
        };
        let pair =
            |f: &dyn Fn(&BenchRow) -> String| format!("{} / {}", t.map_or("-".into(), f), r.map_or("-".into(), f));
        let seg = r.map_or("-".into(), |r| match (r.segments_mean, r.segments_max, r.capped_spokes) {
            (Some(m), Some(x), Some(c)) => {
                format!("{m:.2}/{x}, {:.2}, {c}, {}", r.segment_mib.unwrap_or(0.0), r.marched_pixels.unwrap_or(0))
            }
            _ => r.fallback.clone().unwrap_or("-".into()),
        });
        s += &format!(
            "{st:15} | {:25} | {:25} | {ratio:>11} | {:>19} | {wall_ratio:>10} | {:>19} | {:>16} | {:>20} | {:>19} | {:>20} | {seg}\n",
            fmt_t(t),
            fmt_t(r),
            pair(&|x| format!("{:.1}", x.ms_wall)),
            pair(&|x| format!("{:.1}", x.psnr_db)),
            pair(&|x| format!("{:.4}", x.flip_mean)),
            pair(&|x| format!("{:.2e}", x.rel_mean)),
            pair(&|x| format!("{:.2e}", x.rel_p99)),
            pair(&|x| format!("{:.1}", x.reads_per_pixel)),
        );
    }
    if report.rows.iter().any(|r| !matches!(r.method, Method::Traditional | Method::Radial)) {
        s += &methods_table(report);
    }
    let mut names: Vec<&String> = report.rows.iter().flat_map(|r| r.passes.keys()).collect();
    names.sort();
    names.dedup();
    if !names.is_empty() {
        s += "\nper-pass medians (ms; frame = the whole frame, passes = their sum):\n";
        for r in &report.rows {
            let parts: Vec<String> =
                names.iter().filter_map(|n| r.passes.get(*n).map(|v| format!("{n} {v:.2}"))).collect();
            s += &format!(
                "  {:11} {:5}: frame {:.2}, passes {:.2}: {}\n",
                r.method.name(),
                r.steps,
                r.ms,
                r.ms_passes,
                parts.join(", ")
            );
        }
        if report.rows.iter().any(|r| !r.work.is_empty()) {
            s += "\nper-pass work (compute dispatches, invocations launched (indirect ones as the GPU sized them), MB written):\n";
            for r in report.rows.iter().filter(|r| !r.work.is_empty()) {
                let parts: Vec<String> = (r.work.iter())
                    .map(|(n, w)| {
                        format!("{n} {}/{}/{:.1}", w.dispatches, w.invocations, w.bytes_written as f64 * 1e-6)
                    })
                    .collect();
                s += &format!(
                    "  {:11} {:5}: {} dispatches, {:.2} M invocations, {:.1} MB written: {}\n",
                    r.method.name(),
                    r.steps,
                    r.dispatches,
                    r.invocations as f64 * 1e-6,
                    r.bytes_written as f64 * 1e-6,
                    parts.join(", ")
                );
            }
        }
        // Several lights: their passes carry the light's index ("light_depth[1]"); the sum per light.
        let per_light = |r: &BenchRow| {
            let mut sums: BTreeMap<usize, f64> = BTreeMap::new();
            for (name, ms) in &r.passes {
                let index = name.strip_suffix(']').and_then(|n| n.rsplit_once('[')).and_then(|(_, k)| k.parse().ok());
                if let Some(k) = index {
                    *sums.entry(k).or_default() += ms;
                }
            }
            sums
        };
        if report.rows.iter().any(|r| !per_light(r).is_empty()) {
            s += "\nper light (ms, the medians of its passes summed):\n";
            for r in &report.rows {
                let parts: Vec<String> = per_light(r).iter().map(|(k, ms)| format!("light {k} {ms:.2}")).collect();
                s += &format!("  {:11} {:5}: {}\n", r.method.name(), r.steps, parts.join(", "));
            }
        }
    }
    s
}

/// Every measured method side by side, one line per method and step count, with its ratio to the
/// traditional march at the same steps (wall clock) and its shadow reads per pixel (segments walked, tree
/// nodes visited, or march samples).
fn methods_table(report: &BenchReport) -> String {
    let mut s = String::from("\nall methods (wall ms; ratio = traditional / method at the same steps):\n");
    s += "method      | steps | wall ms  | ratio   | rel_mean | rel_p99  | FLIP   | reads/px | walks/px\n";
    s += "------------|-------|----------|---------|----------|----------|--------|----------|---------\n";
    let mut rows: Vec<&BenchRow> = report.rows.iter().collect();
    rows.sort_by_key(|r| (r.steps, r.method.report_rank()));
    for r in rows {
        let ratio =
            find(report, Method::Traditional, r.steps).map_or("-".into(), |t| format!("{:.2}x", t.ms_wall / r.ms_wall));
        s += &format!(
            "{:11} | {:5} | {:8.1} | {:>7} | {:8.2e} | {:8.2e} | {:.4} | {:8.1} | {:.3}\n",
            r.method.name(),
            r.steps,
            r.ms_wall,
            ratio,
            r.rel_mean,
            r.rel_p99,
            r.flip_mean,
            r.reads_per_pixel,
            r.walks_per_pixel
        );
    }
    s
}

/// The rows as a Markdown table in the paper's Table 1 order (steps, then method), with the frame time,
/// the sum of the passes, the ratio to the traditional march and the error; headed by the scene, size and
/// adapter, so that rows from several runs can be pasted one under the other.
pub fn markdown(report: &BenchReport) -> String {
    let mut s = format!(
        "{} {}x{} on {}; timing: {}\n\n",
        report.setup.scene,
        report.setup.width,
        report.setup.height,
        adapter_line(&report.setup),
        report.setup.timing
    );
    s += "| scene | method | steps | frame ms (min–max) | passes ms | trad / method | rel_mean | FLIP | reads/px | dispatches | M invocations | MB written |\n";
    s += "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
    let mut rows: Vec<&BenchRow> = report.rows.iter().collect();
    rows.sort_by_key(|r| (r.steps, r.method.report_rank()));
    for r in rows {
        let ratio = find(report, Method::Traditional, r.steps).map_or("-".into(), |t| format!("{:.2}×", t.ms / r.ms));
        let work = match r.work.is_empty() {
            true => "- | - | -".to_string(),
            false => {
                format!("{} | {:.2} | {:.1}", r.dispatches, r.invocations as f64 * 1e-6, r.bytes_written as f64 * 1e-6)
            }
        };
        s += &format!(
            "| {} | {} | {} | {:.3} ({:.3}–{:.3}) | {:.3} | {ratio} | {:.2e} | {:.4} | {:.1} | {work} |\n",
            report.setup.scene,
            r.method.name(),
            r.steps,
            r.ms,
            r.ms_min,
            r.ms_max,
            r.ms_passes,
            r.rel_mean,
            r.flip_mean,
            r.reads_per_pixel,
        );
    }
    s
}

/// One CSV line per row.
pub fn csv(report: &BenchReport) -> String {
    let mut s = String::from("method,steps,ms,ms_min,ms_max,ms_passes,ms_wall,psnr_db,psnr_peak_db,flip_mean,rel_mean,rel_p99,reads_per_pixel,segments_mean,segments_max,segment_mib,capped_spokes,marched_pixels,walks_per_pixel,dispatches,invocations,bytes_written\n");
    let opt = |v: Option<String>| v.unwrap_or_default();
    for r in &report.rows {
        s += &format!(
            "{},{},{:.4},{:.4},{:.4},{:.4},{:.4},{:.3},{:.3},{:.5},{:.4e},{:.4e},{:.3},{},{},{},{},{},{:.4},{},{},{}\n",
            r.method.name(),
            r.steps,
            r.ms,
            r.ms_min,
            r.ms_max,
            r.ms_passes,
            r.ms_wall,
            r.psnr_db,
            r.psnr_peak_db,
            r.flip_mean,
            r.rel_mean,
            r.rel_p99,
            r.reads_per_pixel,
            opt(r.segments_mean.map(|v| format!("{v:.3}"))),
            opt(r.segments_max.map(|v| v.to_string())),
            opt(r.segment_mib.map(|v| format!("{v:.4}"))),
            opt(r.capped_spokes.map(|v| v.to_string())),
            opt(r.marched_pixels.map(|v| v.to_string())),
            r.walks_per_pixel,
            r.dispatches,
            r.invocations,
            r.bytes_written,
        );
    }
    s
}

/// Writes `text` to `path` atomically.
pub fn write_text(path: &Path, text: &str) -> Result<()> {
    write_file(path, text.as_bytes())
}

/// Writes `bytes` to `path` atomically: a temporary file beside it, then a rename.
pub fn write_file(path: &Path, text: &[u8]) -> Result<()> {
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let name = path.file_name().with_context(|| format!("{}: not a file path", path.display()))?;
    let temp = dir.join(format!(".{}.{}.partial", name.to_string_lossy(), std::process::id()));
    std::fs::write(&temp, text).with_context(|| format!("cannot write {}", path.display()))?;
    std::fs::rename(&temp, path).with_context(|| format!("cannot write {}", path.display()))
}

/// A method's colour in the plots, by its place in the reports ([`Method::report_rank`]).
pub(crate) fn method_colour(m: Method) -> [u8; 3] {
    const PALETTE: [[u8; 3]; 6] =
        [[40, 110, 200], [60, 160, 90], [214, 96, 40], [150, 60, 180], [90, 90, 90], [200, 170, 40]];
    PALETTE[m.report_rank() as usize % PALETTE.len()]
}

/// Time against steps for each method, and error (PSNR) against time, side by side.
pub fn plot(report: &BenchReport, path: &Path) -> Result<()> {
    use crate::plot::{Canvas, Chart, Scale, Series};
    let mut canvas = Canvas::new(1200, 480);
    let colours = method_colour;
    let mut methods: Vec<Method> =
        Method::ALL.into_iter().filter(|&m| report.rows.iter().any(|r| r.method == m)).collect();
    methods.sort_by_key(|&m| m.report_rank());
    let by_steps: Vec<Series> = methods
        .iter()
        .map(|&m| {
            let points = report.rows.iter().filter(|r| r.method == m).map(|r| (r.steps as f64, r.ms)).collect();
            Series::line(m.name(), colours(m), points)
        })
        .collect();
    let title =
        format!("{} {}x{} on {}", report.setup.scene, report.setup.width, report.setup.height, report.setup.adapter);
    canvas.chart(
        &Chart {
            x0: 0,
            y0: 0,
            width: 600,
            height: 480,
            title: &title,
            x_label: "steps",
            y_label: "ms per frame",
            x_scale: Scale::LogAtData,
            y_scale: Scale::Linear,
        },
        &by_steps,
    );
    let by_time: Vec<Series> = methods
        .iter()
        .map(|&m| {
            // Joined in time order, so that a line never doubles back.
            let mut points: Vec<(f64, f64)> = report
                .rows
                .iter()
                .filter(|r| r.method == m && r.psnr_db.is_finite())
                .map(|r| (r.ms, r.psnr_db))
                .collect();
            points.sort_by(|a, b| a.0.total_cmp(&b.0));
            Series::line(m.name(), colours(m), points)
        })
        .collect();
    canvas.chart(
        &Chart {
            x0: 600,
            y0: 0,
            width: 600,
            height: 480,
            title: "error against time",
            x_label: "ms per frame",
            y_label: "psnr db",
            x_scale: Scale::Linear,
            y_scale: Scale::Linear,
        },
        &by_time,
    );
    canvas.save(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn timing_statistics() {
        assert_eq!(TimingStats::of(&[]), None);
        assert_eq!(TimingStats::of(&[3.0, 1.0, 2.0]), Some(TimingStats { median: 2.0, min: 1.0, max: 3.0 }));
        assert_eq!(TimingStats::of(&[4.0, 1.0, 2.0, 3.0]).unwrap().median, 2.5);
    }

    #[test]
    fn reference_key_changes_with_every_setting() {
        let scene = vrsm::scene::builtin::paper();
        let base = reference_key(&scene, 64, 36);
        assert_eq!(base, reference_key(&scene.clone(), 64, 36), "deterministic");
        assert_ne!(base, reference_key(&scene, 64, 37));
        let mut s = scene.clone();
        s.medium.g = 0.31;
        assert_ne!(base, reference_key(&s, 64, 36));
        let mut s = scene.clone();
        s.lights[0].pose_mut().position.x += 1e-3;
        assert_ne!(base, reference_key(&s, 64, 36));
        let mut s = scene.clone();
        s.meshes[2].triangles[0][0].y += 1e-4;
        assert_ne!(base, reference_key(&s, 64, 36));
        // A second light (the first light alone was hashed, so scenes/spots-and-sun.toml reused the
        // reference of scenes/spot.toml, whose light is its first); and a range.
        let mut s = scene.clone();
        s.lights.push(s.lights[0].clone());
        assert_ne!(base, reference_key(&s, 64, 36));
        let mut s = scene.clone();
        s.lights[0].as_spot_mut().expect("the paper's light is a spot light").range = Some(12.0);
        assert_ne!(base, reference_key(&s, 64, 36));
    }

    #[test]
    fn reference_cache_is_reused_and_invalidated() {
        let dir = tempfile::tempdir().unwrap();
        let scene = vrsm::scene::builtin::paper();
        let a = reference_inscatter(&scene, 32, 18, dir.path(), false).unwrap();
        let files = |d: &Path| std::fs::read_dir(d).unwrap().count();
        assert_eq!(files(dir.path()), 1);
        // A cached file is read back, not re-rendered: replace it with a marker image of the same size.
        let path = std::fs::read_dir(dir.path()).unwrap().next().unwrap().unwrap().path();
        let marker = Image::new(32, 18, vec![glam::Vec3::splat(7.0); 32 * 18]);
        OutputFile::create(&path).unwrap().commit(&marker, 0.0).unwrap();
        assert_eq!(reference_inscatter(&scene, 32, 18, dir.path(), false).unwrap(), marker);
        // A changed setting misses the cache.
        let mut other = scene.clone();
        other.medium.sigma_s *= 2.0;
        let b = reference_inscatter(&other, 32, 18, dir.path(), false).unwrap();
        assert_eq!(files(dir.path()), 2);
        assert_ne!(a, b);
    }
}
