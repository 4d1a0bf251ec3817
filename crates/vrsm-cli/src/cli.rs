//! The `vrsm` command line: `render`, `scenes` and `compare`.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use clap::builder::{PossibleValue, PossibleValuesParser, TypedValueParser};
use clap::{Parser, Subcommand, ValueEnum};

use crate::progress::TerminalProgress;
use vrsm::cpu::render_with_progress;
use vrsm::debug_views::DebugView;
use vrsm::gpu::{AdapterChoiceError, AdapterRequest, GpuContext, SoftwareAdapters};
use vrsm::image_io::{read_linear, OutputFile};
use vrsm::scene::{builtin, gltf_io, validate_image_size, LoadBudget, Scene, SceneDesc};
use vrsm::{
    Aov, Choice, Integrator, Method, Overflow, RenderSettings, SegmentBuild, SegmentShape, SegmentSource,
    SegmentStorage,
};

/// The library's defaults (the one place they are set).
const DEFAULTS: RenderSettings = RenderSettings::DEFAULT;

/// A parser for one of the library's [`Choice`] settings: its names, with their help, as the values.
fn choice<T: Choice + Clone + Send + Sync>() -> impl TypedValueParser<Value = T> {
    PossibleValuesParser::new(T::ALL.iter().map(|v| PossibleValue::new(v.name()).help(v.help())))
        .map(|name| T::from_name(&name).expect("clap accepts only the listed names"))
}

#[derive(Parser, Debug)]
#[command(
    name = "vrsm",
    version,
    about = "Volumetric Radial Shadow Maps: light shafts by the paper's method, its rivals and the ground truth"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
    /// Most triangles a scene may instance, over all its files; a file that asks for more fails at once.
    #[arg(long = "max-triangles", global = true, default_value_t = LoadBudget::DEFAULT_TRIANGLES)]
    pub max_triangles: u64,
    /// Most mebibytes of geometry a scene may read: glTF buffers, and 12 bytes per OBJ or PLY vertex.
    #[arg(long = "load-budget-mib", global = true, default_value_t = LoadBudget::DEFAULT_MIB)]
    pub load_budget_mib: u64,
}

/// The budget of `--max-triangles` and `--load-budget-mib`, set once by [`run`] for every scene it loads.
static LOAD_BUDGET: std::sync::OnceLock<LoadBudget> = std::sync::OnceLock::new();

fn load_budget() -> LoadBudget {
    LOAD_BUDGET.get().copied().unwrap_or_default()
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Renderer {
    /// A GPU adapter when there is one (software adapters such as lavapipe included), else the CPU.
    Auto,
    Cpu,
    Gpu,
}

/// How `vrsm bench` times GPU passes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Timing {
    Timestamps,
    Wall,
}

#[derive(clap::Args, Debug)]
pub struct RenderArgs {
    /// Built-in scene name (see `vrsm scenes`) or a scene TOML file.
    #[arg(long, default_value = "paper", conflicts_with = "mesh")]
    pub scene: String,
    /// Render a mesh file (OBJ/PLY, optionally .gz) in the default set-up, scaled to fit the shaft.
    #[arg(long)]
    pub mesh: Option<PathBuf>,
    #[arg(long, value_parser = choice::<Method>(), default_value = DEFAULTS.method.name())]
    pub method: Method,
    /// Traditional: samples per ray; radial: texels per spoke.
    #[arg(long, default_value_t = DEFAULTS.steps)]
    pub steps: u32,
    #[command(flatten)]
    pub maps: MapArgs,
    /// Radial: how lit segments become radiance.
    #[arg(long, value_parser = choice::<Integrator>(), default_value = DEFAULTS.integrator.name())]
    pub integrator: Integrator,
    /// Radial: rays of spokes needing more than --max-segments are marched (`march`) or left dark past
    /// the cap as in the paper (`drop`).
    #[arg(long, value_parser = choice::<Overflow>(), default_value = DEFAULTS.overflow.name())]
    pub overflow: Overflow,
    /// Image size WIDTHxHEIGHT (default: the scene's, 1920x1080 for the built-ins).
    #[arg(long)]
    pub size: Option<String>,
    #[arg(long, value_parser = choice::<Aov>(), default_value = Aov::Combined.name())]
    pub aov: Aov,
    #[arg(long, value_enum, default_value_t = Renderer::Auto)]
    pub renderer: Renderer,
    /// GPU: the adapter whose name contains NAME (case-insensitive; default: $WGPU_ADAPTER_NAME, else the
    /// high-performance adapter). An error, listing the adapters, where none matches.
    #[arg(long, value_name = "NAME")]
    pub adapter: Option<String>,
    /// Print per-pass times (GPU timestamps where supported, wall clock otherwise).
    #[arg(long)]
    pub timings: bool,
    /// Exposure in stops for PNG output.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub exposure: f32,
    /// Output image: .png (tone-mapped sRGB), .exr or .pfm (linear float RGB).
    #[arg(long, default_value = "vrsm.png")]
    pub out: PathBuf,
    /// Write a debug view instead of the image (the paper's Figures 4, 5 and 10; CPU passes).
    #[arg(long, value_parser = choice::<DebugView>())]
    pub view: Option<DebugView>,
}

/// The shadow-map, spoke and segment settings that `render` and `bench` share.
#[derive(clap::Args, Debug)]
pub struct MapArgs {
    /// Shadow-map resolution N (N×N).
    #[arg(long = "shadow-map", default_value_t = DEFAULTS.shadow_map)]
    pub shadow_map: u32,
    /// Radial: number of spokes, or `auto`: chosen from the image so that neighbouring spokes are about a
    /// pixel apart where they leave the screen.
    #[arg(long, default_value = "auto", value_parser = parse_spokes)]
    pub spokes: Spokes,
    /// Radial: what a segment stores: one versine (`constant`, the paper's), or a versine at both ends
    /// interpolated linearly (`two-angle`).
    #[arg(long = "segment-shape", value_parser = choice::<SegmentShape>(), default_value = DEFAULTS.segment_shape.name())]
    pub segment_shape: SegmentShape,
    /// Radial: how segments are stored: every spoke all it needs (`adaptive`), or at most --max-segments
    /// per spoke as in the paper (`fixed`).
    #[arg(long = "segment-storage", value_parser = choice::<SegmentStorage>(), default_value = DEFAULTS.segment_storage.name())]
    pub segment_storage: SegmentStorage,
    /// Radial, GPU: build segments straight from the shadow maps (`shadow-maps`) or from an explicit radial
    /// shadow map built first (`radial-map`, the paper's pipeline).
    #[arg(long = "segments-from", value_parser = choice::<SegmentSource>(), default_value = DEFAULTS.segment_source.name())]
    pub segment_source: SegmentSource,
    /// Radial, GPU: build each spoke with a workgroup of 64 scanning its chunks in parallel (`parallel`),
    /// or with one invocation (`invocation`, the paper's); `auto` is parallel on a GPU and invocation on a
    /// software adapter. All give the same segments.
    #[arg(long = "segment-build", value_parser = choice::<SegmentBuild>(), default_value = DEFAULTS.segment_build.name())]
    pub segment_build: SegmentBuild,
    /// Radial, fixed storage: segment capacity per spoke.
    #[arg(long = "max-segments", default_value_t = DEFAULTS.max_segments)]
    pub max_segments: u32,
    /// Radial, adaptive storage: the most memory the segments may take, in MiB.
    #[arg(long = "segment-budget", default_value_t = DEFAULTS.segment_budget_mib)]
    pub segment_budget: u32,
    /// Epipolar: sample slots per slice line (a shorter line gets about one sample per pixel).
    #[arg(long = "epipolar-samples", default_value_t = DEFAULTS.epipolar_samples)]
    pub epipolar_samples: u32,
    /// Epipolar: every this many samples along a line is walked; the others interpolate.
    #[arg(long = "epipolar-step", default_value_t = DEFAULTS.epipolar_step)]
    pub epipolar_step: u32,
    /// Epipolar: relative camera-depth difference that separates two surfaces.
    #[arg(long = "epipolar-depth-threshold", default_value_t = DEFAULTS.epipolar_depth_threshold, allow_negative_numbers = true)]
    pub epipolar_depth_threshold: f32,
    /// Epipolar: walk a sample where the unshadowed in-scatter departs from its neighbours' mean by more
    /// than this fraction.
    #[arg(long = "epipolar-bend-threshold", default_value_t = DEFAULTS.epipolar_bend_threshold, allow_negative_numbers = true)]
    pub epipolar_bend_threshold: f32,
    /// Froxel: the grid, COLUMNSxROWSxSLICES (screen tiles across and down, depth slices), or `auto`: tiles
    /// of 12 pixels and 64 slices (Wronski's 160x90x64 at 1920x1080).
    #[arg(long = "froxel-grid", default_value = "auto", value_parser = parse_froxel_grid)]
    pub froxel_grid: FroxelGrid,
}

impl MapArgs {
    /// `settings` with these shadow-map and segment settings (the spokes apart: see [`Spokes::apply`]).
    fn apply(&self, settings: RenderSettings) -> RenderSettings {
        RenderSettings {
            shadow_map: self.shadow_map,
            segment_shape: self.segment_shape,
            segment_storage: self.segment_storage,
            segment_source: self.segment_source,
            segment_build: self.segment_build,
            max_segments: self.max_segments,
            segment_budget_mib: self.segment_budget,
            epipolar_samples: self.epipolar_samples,
            epipolar_step: self.epipolar_step,
            epipolar_depth_threshold: self.epipolar_depth_threshold,
            epipolar_bend_threshold: self.epipolar_bend_threshold,
            spokes: match self.spokes {
                Spokes::Count(n) => n,
                Spokes::Auto => settings.spokes,
            },
            ..settings
        }
    }
}

#[derive(clap::Args, Debug)]
pub struct BenchArgs {
    /// Built-in scene name or a scene TOML file.
    #[arg(long, default_value = "paper")]
    pub scene: String,
    /// Image size WIDTHxHEIGHT (default: the scene's, 1920x1080 for the built-ins).
    #[arg(long)]
    pub size: Option<String>,
    /// Step counts to measure, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "128,256,512,1024")]
    pub steps: Vec<u32>,
    /// Methods to measure, comma-separated.
    #[arg(long, value_parser = choice::<Method>(), value_delimiter = ',', default_value = "radial,traditional")]
    pub methods: Vec<Method>,
    /// Timed frames per row, after warm-up (the rows of one step count are timed round-robin).
    #[arg(long, default_value_t = 20)]
    pub frames: u32,
    /// The fewest untimed warm-up frames per row.
    #[arg(long, default_value_t = 1)]
    pub warmup: u32,
    /// The least time of back-to-back warm-up frames per row, in seconds (clocks ramp up), round-robin over
    /// the methods; the GPU's warm-up also lasts until its segment buffers stop growing.
    #[arg(long = "warmup-seconds", default_value_t = 1.0, allow_negative_numbers = true)]
    pub warmup_seconds: f64,
    #[arg(long, value_enum, default_value_t = Renderer::Gpu)]
    pub renderer: Renderer,
    /// GPU: the adapter whose name contains NAME (case-insensitive; default: $WGPU_ADAPTER_NAME, else the
    /// high-performance adapter). An error, listing the adapters, where none matches.
    #[arg(long, value_name = "NAME")]
    pub adapter: Option<String>,
    /// Bench a software adapter (lavapipe, llvmpipe, SwiftShader: the CPU emulating a GPU) even where a
    /// hardware adapter exists; without it that is an error.
    #[arg(long = "allow-software", conflicts_with = "require_hardware")]
    pub allow_software: bool,
    /// Refuse a software adapter even where it is the only one (scripts/gpu-table1.sh).
    #[arg(long = "require-hardware")]
    pub require_hardware: bool,
    /// GPU times: `timestamps`, a timestamp scope around the whole frame and one per pass (an error where
    /// the adapter has no timestamp queries or a scope yields none), or `wall`: each frame submitted at once
    /// and timed by the clock, and as many more frames with each pass submitted and waited for on its own
    /// for the per-pass times.
    #[arg(long, value_enum, default_value_t = Timing::Timestamps)]
    pub timing: Timing,
    #[command(flatten)]
    pub maps: MapArgs,
    /// Size WIDTHxHEIGHT at which fidelity against the reference is measured (default: the bench size).
    #[arg(long = "fidelity-size")]
    pub fidelity_size: Option<String>,
    /// Where reference renders are cached (default: $VRSM_CACHE, else .vrsm-cache).
    #[arg(long = "cache-dir")]
    pub cache_dir: Option<PathBuf>,
    /// Write the report as one JSON object.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Write the rows as CSV.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Write the rows as a Markdown table (Table 1's order, with the adapter above it).
    #[arg(long)]
    pub markdown: Option<PathBuf>,
    /// Plot time against steps and error against time into a PNG (with --frontier: error against time,
    /// log-log, rel_mean and FLIP).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Sweep each method's knobs instead of the steps grid and report time against error per point, with
    /// the Pareto-optimal points per method and over all: traditional its steps; radial and minmax steps
    /// × spokes (the --spokes count, a half and a quarter); epipolar its samples per line × slices (its
    /// count, a half and a double) at 512 steps. The knobs are swept, so --steps and --epipolar-samples
    /// are refused with it, and so is --markdown.
    #[arg(long, conflicts_with_all = ["steps", "epipolar_samples", "markdown"])]
    pub frontier: bool,
}

#[derive(clap::Args, Debug)]
pub struct ViewArgs {
    /// Built-in scene name or a scene TOML file.
    #[arg(long, default_value = "paper", conflicts_with = "mesh")]
    pub scene: String,
    /// View a mesh file in the default set-up.
    #[arg(long)]
    pub mesh: Option<PathBuf>,
    #[arg(long, value_parser = choice::<Method>(), default_value = DEFAULTS.method.name())]
    pub method: Method,
    /// Render this many frames, write --screenshot and exit.
    #[arg(long)]
    pub frames: Option<u32>,
    /// Where --frames writes its screenshot (PNG).
    #[arg(long, requires = "frames")]
    pub screenshot: Option<PathBuf>,
    /// Scene view size WIDTHxHEIGHT (default 960x540).
    #[arg(long, default_value = "960x540")]
    pub size: String,
    /// The adapter whose name contains NAME (case-insensitive; default: $WGPU_ADAPTER_NAME, else the
    /// high-performance adapter).
    #[arg(long, value_name = "NAME")]
    pub adapter: Option<String>,
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub exposure: f32,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Open the interactive viewer (needs a display and a GPU adapter; lavapipe works under Xvfb).
    View(Box<ViewArgs>),
    /// Render an image.
    Render(Box<RenderArgs>),
    /// Reproduce the paper's Table 1: time per frame of each method asked for (any but the reference;
    /// radial and traditional by default) against step count, with error against the ground truth.
    Bench(Box<BenchArgs>),
    /// List the built-in scenes, print one as a scene file, or export a scene as glTF 2.0.
    Scenes {
        /// Print the named built-in scene as TOML (readable back with --scene FILE).
        #[arg(long)]
        dump: Option<String>,
        /// Write the scene of --scene as glTF 2.0 (.gltf with the buffer embedded, or .glb): meshes,
        /// camera and lights (KHR_lights_punctual spot and directional lights); glTF has no medium, and a
        /// directional light's box is not kept (an import fits one to the scene).
        #[arg(long, value_name = "FILE.gltf|FILE.glb", conflicts_with = "dump")]
        export: Option<PathBuf>,
        /// The scene to export: a built-in name or a scene file.
        #[arg(long, default_value = "paper", requires = "export")]
        scene: String,
    },
    /// Compare two linear images (EXR or PFM) of equal size: A is tested against reference B.
    Compare {
        a: PathBuf,
        b: PathBuf,
        /// Print one JSON object with psnr_db, psnr_peak_db, mae, max_abs, flip_mean, rel_mean, rel_p99.
        #[arg(long)]
        json: bool,
        /// Exposure (stops) of the display transform under which FLIP is computed.
        #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
        exposure: f32,
    },
}

/// `--spokes`: a count, or chosen from the view.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Spokes {
    Auto,
    Count(u32),
}

impl Spokes {
    /// `settings` with this spoke count (`auto`: from `scene`'s view).
    pub fn apply(self, settings: RenderSettings, scene: &Scene) -> RenderSettings {
        match self {
            Spokes::Auto => settings.with_view_spokes(scene),
            Spokes::Count(spokes) => RenderSettings { spokes, ..settings },
        }
    }
}

fn parse_spokes(s: &str) -> Result<Spokes, String> {
    if s == "auto" {
        return Ok(Spokes::Auto);
    }
    s.parse::<u32>().map(Spokes::Count).map_err(|_| format!("'{s}' is not a whole number or `auto`"))
}

/// `--froxel-grid`: a size, or chosen from the image.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FroxelGrid {
    Auto,
    Size([u32; 3]),
}

impl FroxelGrid {
    /// `settings` with this grid (`auto`: from `scene`'s image).
    pub fn apply(self, settings: RenderSettings, scene: &Scene) -> RenderSettings {
        match self {
            FroxelGrid::Auto => settings.with_view_froxels(scene),
            FroxelGrid::Size(froxel_grid) => RenderSettings { froxel_grid, ..settings },
        }
    }
}

/// Parses `--froxel-grid auto|COLUMNSxROWSxSLICES` (the limits are [`RenderSettings::validate`]'s).
fn parse_froxel_grid(s: &str) -> Result<FroxelGrid, String> {
    if s == "auto" {
        return Ok(FroxelGrid::Auto);
    }
    let parts: Vec<&str> = s.split(['x', 'X']).collect();
    let numbers: Option<Vec<u32>> = parts.iter().map(|p| p.trim().parse::<u32>().ok()).collect();
    match numbers.as_deref() {
        Some(&[columns, rows, slices]) => Ok(FroxelGrid::Size([columns, rows, slices])),
        _ => Err(format!("'{s}': expected `auto` or COLUMNSxROWSxSLICES, three whole numbers such as 160x90x64")),
    }
}

/// Parses `WIDTHxHEIGHT`.
pub fn parse_size(s: &str) -> Result<(u32, u32)> {
    let (w, h) =
        s.split_once(['x', 'X']).with_context(|| format!("--size {s}: expected WIDTHxHEIGHT, e.g. 1920x1080"))?;
    let parse = |v: &str| v.trim().parse::<u32>().with_context(|| format!("--size {s}: '{v}' is not a whole number"));
    let (w, h) = (parse(w)?, parse(h)?);
    validate_image_size(w, h).with_context(|| format!("--size {s}"))?;
    Ok((w, h))
}

/// The scene of `--scene NAME|FILE`, or of `--mesh FILE` placed in the default set-up.
fn scene_or_mesh(scene: &str, mesh: Option<&Path>) -> Result<Scene> {
    match mesh {
        Some(mesh) => {
            if !mesh.is_file() {
                bail!("--mesh {}: no such file", mesh.display());
            }
            builtin::with_mesh(mesh)?.build_within(Path::new("."), load_budget())
        }
        None => load_scene(scene),
    }
}

/// Resolves `--scene`: a built-in name, unless a file of that name exists, else a file path.
pub fn load_scene(name: &str) -> Result<Scene> {
    let path = Path::new(name);
    if builtin::NAMES.contains(&name) && !path.is_file() {
        return builtin::desc(name)?.build_within(Path::new("."), load_budget());
    }
    if !path.exists() {
        bail!("--scene {name}: no built-in scene or file of that name (built-ins: {})", builtin::NAMES.join(", "));
    }
    Ok(SceneDesc::load_within(path, load_budget())?.1)
}

fn run_render(args: &RenderArgs) -> Result<()> {
    let settings = args.maps.apply(RenderSettings {
        method: args.method,
        steps: args.steps,
        integrator: args.integrator,
        overflow: args.overflow,
        ..DEFAULTS
    });
    settings.validate()?;
    if !args.exposure.is_finite() {
        bail!("--exposure {}: must be a finite number", args.exposure);
    }
    let size = args.size.as_deref().map(parse_size).transpose()?;
    let mut scene = scene_or_mesh(&args.scene, args.mesh.as_deref())?;
    if let Some((w, h)) = size {
        scene.camera.width = w;
        scene.camera.height = h;
    }
    let settings = args.maps.froxel_grid.apply(args.maps.spokes.apply(settings, &scene), &scene);
    settings.validate()?;
    // Claim the output before rendering, so an unwritable path fails fast and nothing partial remains.
    let out = OutputFile::create(&args.out)?;
    if let Some(view) = args.view {
        let image = vrsm::debug_views::render_view(&scene, &settings, view)?;
        match vrsm::image_io::Format::from_path(&args.out)? {
            vrsm::image_io::Format::Png => out.commit_srgb8(&image)?,
            _ => out.commit(&image, 0.0)?,
        }
        println!("{view:?} view {}x{} -> {}", image.width, image.height, args.out.display());
        return Ok(());
    }
    let request = AdapterRequest::named(args.adapter.as_deref(), SoftwareAdapters::Allow);
    let gpu = choose_gpu(args.renderer, args.method, &request)?;
    let (output, timings) = match &gpu {
        Some(ctx) => {
            let r = vrsm::gpu::render_gpu(ctx, &scene, &settings, args.exposure)?;
            (r.output, Some((r.timings, r.timing_source)))
        }
        None => {
            let output =
                render_with_progress(&scene, &settings, &TerminalProgress::new(std::io::stderr().is_terminal()))?;
            let stages = output.stats.passes.clone();
            (output, Some((stages, "wall clock of the CPU renderer's stages")))
        }
    };
    out.commit(&output.image(args.aov), args.exposure)?;
    println!("{} -> {}", output.stats.summary(), args.out.display());
    if args.timings {
        if let Some((timings, source)) = timings {
            println!("pass timings ({source}):");
            for t in &timings {
                println!("  {:<18} {:>10.3} ms", t.name, t.ms);
            }
            println!("  {:<18} {:>10.3} ms", "total", timings.iter().map(|t| t.ms).sum::<f64>());
        }
    }
    Ok(())
}

/// Opens the GPU adapter `request` asks for under `--renderer gpu|auto`, or `None` for the CPU renderer;
/// says what it chose. `auto` falls back to the CPU where there is no usable adapter, not where the one asked
/// for by name does not exist or is refused ([`AdapterChoiceError`]).
fn choose_gpu(renderer: Renderer, method: Method, request: &AdapterRequest) -> Result<Option<GpuContext>> {
    match renderer {
        Renderer::Cpu => Ok(None),
        Renderer::Gpu => {
            method.check_gpu().context("--renderer gpu")?;
            let ctx = GpuContext::open(request).context("--renderer gpu")?;
            eprintln!("renderer: gpu, {}", ctx.describe_with_driver());
            Ok(Some(ctx))
        }
        Renderer::Auto if method == Method::Reference => {
            eprintln!("renderer: cpu (auto: the reference method runs on the CPU)");
            Ok(None)
        }
        Renderer::Auto => match GpuContext::open(request) {
            Ok(ctx) => {
                eprintln!("renderer: gpu (auto), {}", ctx.describe_with_driver());
                Ok(Some(ctx))
            }
            Err(e) if e.downcast_ref::<AdapterChoiceError>().is_some() => Err(e),
            Err(e) => {
                eprintln!("renderer: cpu (auto: {e:#})");
                Ok(None)
            }
        },
    }
}

fn run_compare(a: &Path, b: &Path, json: bool, exposure: f32) -> Result<()> {
    let (ia, ib) = (read_linear(a)?, read_linear(b)?);
    let c = crate::flip::compare(&ia, &ib, exposure)
        .with_context(|| format!("comparing {} with {}", a.display(), b.display()))?;
    if json {
        println!("{}", serde_json::to_string(&c)?);
    } else {
        println!(
            "PSNR {:.2} dB (against the peak {:.2} dB)  MAE {:.6}  max |diff| {:.6}  FLIP mean {:.5}  rel_mean {:.3e}  \
             rel_p99 {:.3e}",
            c.psnr_db, c.psnr_peak_db, c.mae, c.max_abs, c.flip_mean, c.rel_mean, c.rel_p99
        );
    }
    Ok(())
}

fn run_view(args: &ViewArgs) -> Result<()> {
    if args.frames == Some(0) {
        bail!("--frames must be at least 1");
    }
    if !args.exposure.is_finite() {
        bail!("--exposure {}: must be a finite number", args.exposure);
    }
    if let Some(path) = &args.screenshot {
        check_writable(path)?;
        if vrsm::image_io::Format::from_path(path)? != vrsm::image_io::Format::Png {
            bail!("--screenshot {}: screenshots are PNG", path.display());
        }
    }
    let (w, h) = parse_size(&args.size)?;
    let mut scene = scene_or_mesh(&args.scene, args.mesh.as_deref())?;
    scene.camera.width = w;
    scene.camera.height = h;
    let settings = RenderSettings { method: args.method, ..RenderSettings::default() }
        .with_view_spokes(&scene)
        .with_view_froxels(&scene);
    vrsm_viewer::run(vrsm_viewer::ViewOptions {
        scene,
        settings,
        exposure: args.exposure,
        frames: args.frames,
        screenshot: args.screenshot.clone(),
        adapter: AdapterRequest::named(args.adapter.as_deref(), SoftwareAdapters::Allow),
        offscreen: false,
    })
}

fn check_writable(path: &Path) -> Result<()> {
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    if !dir.is_dir() {
        bail!("cannot write {}: no such directory {}", path.display(), dir.display());
    }
    if path.is_dir() {
        bail!("cannot write {}: is a directory", path.display());
    }
    Ok(())
}

fn run_bench(args: &BenchArgs) -> Result<()> {
    if args.steps.is_empty() || args.methods.is_empty() {
        bail!("--steps and --methods need at least one value each");
    }
    for path in [&args.json, &args.csv, &args.markdown, &args.plot].into_iter().flatten() {
        check_writable(path)?;
    }
    if let Some(plot) = &args.plot {
        vrsm::image_io::Format::from_path(plot)?;
    }
    let mut scene = load_scene(&args.scene)?;
    if let Some(size) = &args.size {
        let (w, h) = parse_size(size)?;
        scene.camera.width = w;
        scene.camera.height = h;
    }
    let fidelity_size = match &args.fidelity_size {
        Some(s) => parse_size(s).context("--fidelity-size")?,
        None => (scene.camera.width, scene.camera.height),
    };
    let base = args.maps.apply(DEFAULTS);
    base.validate()?;
    let epipolar_spokes =
        args.maps.spokes.apply(RenderSettings { method: Method::EpipolarSampling, ..base }, &scene).spokes;
    let base = args.maps.froxel_grid.apply(args.maps.spokes.apply(base, &scene), &scene);
    if !args.frontier {
        for &steps in &args.steps {
            RenderSettings { steps, ..base }.validate()?;
        }
    }
    let software = match (args.allow_software, args.require_hardware) {
        (true, _) => SoftwareAdapters::Allow,
        (false, true) => SoftwareAdapters::Refuse,
        (false, false) => SoftwareAdapters::RefuseBesideHardware,
    };
    let request = AdapterRequest::named(args.adapter.as_deref(), software);
    let gpu = choose_gpu(args.renderer, Method::Radial, &request).map_err(|e| match software {
        SoftwareAdapters::Allow => e,
        _ if e.downcast_ref::<AdapterChoiceError>().is_some() => {
            e.context("vrsm bench (--allow-software benches a software adapter anyway)")
        }
        _ => e,
    })?;
    if let Some(ctx) = &gpu {
        // Printed before the first frame, so that a wrong adapter is seen at once.
        eprintln!("bench adapter: {}", ctx.describe_with_driver());
        if ctx.is_software() {
            eprintln!(
                "note: {} is a software adapter (the CPU emulating a GPU; no hardware adapter here): its times are \
                 the CPU's",
                ctx.info.name
            );
        }
    }
    let cache_dir = args
        .cache_dir
        .clone()
        .or_else(|| std::env::var_os("VRSM_CACHE").map(PathBuf::from))
        .unwrap_or_else(|| PathBuf::from(".vrsm-cache"));
    let opts = crate::bench::BenchOptions {
        scene_name: args.scene.clone(),
        scene,
        steps: args.steps.clone(),
        methods: args.methods.clone(),
        frames: args.frames,
        warmup: args.warmup,
        warmup_seconds: args.warmup_seconds,
        base,
        epipolar_spokes,
        fidelity_size,
        gpu: gpu.as_ref(),
        cache_dir,
        progress: std::io::stderr().is_terminal(),
        timing: match args.timing {
            Timing::Timestamps => crate::bench::BenchTiming::Timestamps,
            Timing::Wall => crate::bench::BenchTiming::Wall,
        },
    };
    if args.frontier {
        let report = crate::frontier::run(&opts)?;
        print!("{}", crate::frontier::table(&report));
        if let Some(path) = &args.json {
            crate::bench::write_text(path, &serde_json::to_string_pretty(&report)?)?;
        }
        if let Some(path) = &args.csv {
            crate::bench::write_text(path, &crate::frontier::csv(&report))?;
        }
        if let Some(path) = &args.plot {
            crate::frontier::plot(&report, path)?;
        }
        return Ok(());
    }
    let report = crate::bench::run(&opts)?;
    print!("{}", crate::bench::table(&report));
    if let Some(path) = &args.json {
        crate::bench::write_text(path, &serde_json::to_string_pretty(&report)?)?;
    }
    if let Some(path) = &args.csv {
        crate::bench::write_text(path, &crate::bench::csv(&report))?;
    }
    if let Some(path) = &args.markdown {
        crate::bench::write_text(path, &crate::bench::markdown(&report))?;
    }
    if let Some(path) = &args.plot {
        crate::bench::plot(&report, path)?;
    }
    Ok(())
}

/// `vrsm scenes --export`: the scene as glTF, written atomically.
fn export_scene(scene: &str, path: &Path) -> Result<()> {
    let ext = path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase());
    if !matches!(ext.as_deref(), Some("gltf" | "glb")) {
        bail!("--export {}: the file must end in .gltf or .glb", path.display());
    }
    let scene = load_scene(scene)?;
    let bytes =
        if ext.as_deref() == Some("gltf") { gltf_io::to_gltf(&scene).into_bytes() } else { gltf_io::to_glb(&scene) };
    crate::bench::write_file(path, &bytes)?;
    let mut losses: Vec<&str> = scene.lights.iter().filter_map(gltf_io::export_loss).collect();
    losses.sort_unstable();
    losses.dedup();
    let losses: String = losses.iter().map(|loss| format!("; {loss}")).collect();
    println!(
        "wrote {} ({} bytes); glTF has no medium, so an import gets the default one{losses}",
        path.display(),
        bytes.len()
    );
    Ok(())
}

pub fn run(cli: Cli) -> Result<()> {
    let bytes = cli
        .load_budget_mib
        .checked_mul(1 << 20)
        .with_context(|| format!("--load-budget-mib {}: more bytes than a 64-bit count holds", cli.load_budget_mib))?;
    // Set once: `run` is called once a process.
    let _ = LOAD_BUDGET.set(LoadBudget::new(cli.max_triangles, bytes));
    match cli.command {
        Command::Render(args) => run_render(&args),
        Command::Bench(args) => run_bench(&args),
        Command::View(args) => run_view(&args),
        Command::Scenes { dump: None, export: None, .. } => {
            for name in builtin::NAMES {
                println!("{name:10} {}", builtin::summary(name));
            }
            Ok(())
        }
        Command::Scenes { dump: Some(name), .. } => {
            print!("{}", builtin::desc(&name)?.to_toml());
            Ok(())
        }
        Command::Scenes { export: Some(path), scene, .. } => export_scene(&scene, &path),
        Command::Compare { a, b, json, exposure } => run_compare(&a, &b, json, exposure),
    }
}
