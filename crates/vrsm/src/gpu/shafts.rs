//! The embeddable light-shaft renderer: [`LightShafts`] chains vrsm's light-depth and in-scatter passes
//! inside another wgpu application. It is created from the application's `wgpu::Device` and documented
//! settings ([`RenderSettings`]); each frame it is given the camera, light and medium, the application's
//! shadow casters (a vertex buffer of positions) and its scene depth, encodes its passes into the
//! application's command encoder, and writes the in-scattered radiance into a texture the application owns.
//!
//! ```ignore
//! let mut shafts = LightShafts::new(&device, &queue, &RenderSettings::default(), width, height, 12)?;
//! // every frame:
//! shafts.encode(&device, &queue, &mut encoder, &ShaftFrame {
//!     camera: &camera, light: &light, medium: &medium,
//!     casters: Casters { buffer: &vertices, stride: 12, closed: 0..n, open: 0..0 },
//!     depth: SceneDepth::Depth { view: &depth_view, world_from_camera_clip },
//!     output: &inscatter_view, // Rgba32Float, STORAGE_BINDING
//! }, Timer::NONE)?;
//! // after the frame's submission (adaptive segment storage grows to what the view needs; never waits):
//! shafts.grow_segments_if_needed(&device, &queue)?;
//! ```

use std::sync::Arc;

use anyhow::{bail, Result};
use glam::Mat4;

use super::depth_to_distance::{DepthToDistanceConfig, DepthToDistanceInputs, DepthToDistancePass};
use super::epipolar_sampling::{EpipolarSamplingConfig, EpipolarSamplingInputs, EpipolarSamplingPass};
use super::fallback_march::{FallbackMarchConfig, FallbackMarchInputs, FallbackMarchPass};
use super::froxel::{FroxelConfig, FroxelInputs, FroxelPass};
use super::layout::ShaderStruct;
use super::light_depth::{Casters, LightDepthConfig, LightDepthInputs, LightDepthPass};
use super::radial_map::{RadialMapConfig, RadialMapInputs, RadialMapPass};
use super::spoke_data::{SpokeBuildInputs, SpokeDataPass, SpokePassContext};
use super::spoke_inscatter::AirlightTexture;
use super::spoke_inscatter::{SpokeInscatterConfig, SpokeInscatterPass, SpokeWalkInputs};
use super::traditional::{TraditionalConfig, TraditionalInputs, TraditionalPass};
use super::uniforms::FrameUniforms;
use super::FrameTargets;
use super::Timer;
use crate::epipolar_sampling::{screen_epipole, slice_lines};
use crate::geometry::spoke_geometry::SpokeGeometry;
use crate::geometry::{CameraFrame, LightFrame};
use crate::medium::Medium;
use crate::method::{MarchStart, Method, Plan, Stage, WalkAt};
use crate::scene::{Camera, Light};
use crate::settings::{Choice, RenderSettings, SegmentSource};
use crate::spokes::angular_range::{angular_range, AngularRange};
use crate::stats::{PixelCounts, SegmentStats};
use crate::traditional::Spacing;

/// The application's scene depth.
pub enum SceneDepth<'a> {
    /// R32Float distance along each pixel's ray to the nearest surface (camera far where empty).
    Distance(&'a wgpu::TextureView),
    /// A depth buffer (`Depth32Float`, z in [0, 1], cleared to 1) made with `world_from_camera_clip`'s
    /// inverse.
    Depth { view: &'a wgpu::TextureView, world_from_camera_clip: Mat4 },
}

pub struct ShaftFrame<'a> {
    pub camera: &'a Camera,
    pub light: &'a Light,
    pub medium: &'a Medium,
    pub casters: Casters<'a>,
    pub depth: SceneDepth<'a>,
    /// Receives the in-scattered radiance: `Rgba32Float` with `STORAGE_BINDING`, the camera's size.
    pub output: &'a wgpu::TextureView,
}

/// What a frame did.
#[derive(Clone, Debug)]
pub struct FramePlan {
    pub method: Method,
    /// Why the frame used the traditional march although a spoke method was asked for.
    pub fallback: Option<String>,
    /// The passes' compiled variant: the light's kind, and whether they integrate a soft spot cone's
    /// falloff and every channel of a coloured medium.
    pub variant: super::VariantKey,
}

/// What the lights of one renderer share, however many there are: the compiled pipelines (one per pass,
/// entry point and variant) and the airlight table (one per phase asymmetry g: the lights see one medium).
/// Each light owns only its maps, segments, lists and uniforms.
#[derive(Clone)]
pub struct SharedByLights {
    pub pipelines: super::PipelineCache,
    pub airlight: Arc<AirlightTexture>,
}

impl SharedByLights {
    pub fn new(device: &wgpu::Device) -> Self {
        Self { pipelines: Default::default(), airlight: Arc::new(AirlightTexture::new(device, "shafts")) }
    }
}

/// The passes of a method that walks spokes (made only when the settings ask for one), as its
/// [`Plan::Spokes`] says: what it builds per spoke, and where it walks.
pub struct SpokePasses {
    /// The explicit radial map ([`Plan::explicit_radial_map`]).
    pub map: Option<RadialMapPass>,
    /// What the plan builds per spoke ([`crate::method::SpokeData::kind`]'s pass).
    pub data: Box<dyn SpokeDataPass>,
    /// [`WalkAt::Pixels`]: the walk at every pixel.
    pub inscatter: Option<SpokeInscatterPass>,
    /// [`WalkAt::EpipolarSamples`]: the walk at the samples, and the interpolation.
    pub epipolar: Option<EpipolarSamplingPass>,
    pub march: FallbackMarchPass,
}

pub struct LightShafts {
    pub settings: RenderSettings,
    pub width: u32,
    pub height: u32,
    /// The per-frame uniforms ([`FrameUniforms`]), written by [`LightShafts::prepare`].
    pub frame: wgpu::Buffer,
    /// Per spoke `[r_min, r_max, direction]` (Section 3.2), written by [`LightShafts::prepare`].
    pub spokes: wgpu::Buffer,
    pub light_depth: LightDepthPass,
    depth_to_distance: DepthToDistancePass,
    /// A spoke method's passes.
    pub spoke_passes: Option<SpokePasses>,
    /// Also a spoke method's whole-frame fallback (then with equiangular steps).
    pub traditional: TraditionalPass,
    /// The froxel method's pass.
    pub froxel: Option<FroxelPass>,
    /// The passes count their statistics.
    pub statistics: bool,
    /// Where the passes fold the composite ([`FrameTargets::Shown`]; [`LightShafts::fold_composite_into`]).
    fold: Option<super::composite::FoldTargets>,
}

impl LightShafts {
    /// Creates the passes and their buffers for images of `width × height` and shadow casters with
    /// `caster_stride` bytes per vertex; checks the sizes against the device's limits first. The passes
    /// count their statistics ([`LightShafts::read_stats`]); [`LightShafts::without_statistics`] compiles
    /// the counting out.
    pub fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        settings: &RenderSettings,
        width: u32,
        height: u32,
        caster_stride: u64,
    ) -> Result<Self> {
        Self::with_options(device, queue, settings, width, height, caster_stride, true, FrameTargets::ReadBack, None)
    }

    /// [`LightShafts::new`] with the statistics counters compiled out of the in-scatter passes, for an
    /// application that never reads them; [`LightShafts::read_stats`] then fails.
    pub fn without_statistics(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        settings: &RenderSettings,
        width: u32,
        height: u32,
        caster_stride: u64,
    ) -> Result<Self> {
        Self::with_options(device, queue, settings, width, height, caster_stride, false, FrameTargets::ReadBack, None)
    }

    /// The passes with the statistics counters compiled out (`statistics` false) or in, writing in-scatter
    /// targets of the format `targets` gives (half floats for frames that are only shown), and with the
    /// pipelines and airlight table of `shared` when given (a renderer's lights share them; by default the
    /// light makes its own).
    #[allow(clippy::too_many_arguments)]
    pub fn with_options(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        settings: &RenderSettings,
        width: u32,
        height: u32,
        caster_stride: u64,
        statistics: bool,
        targets: FrameTargets,
        shared: Option<&SharedByLights>,
    ) -> Result<Self> {
        settings.validate()?;
        let shared = shared.cloned().unwrap_or_else(|| SharedByLights::new(device));
        let (cache, airlight) = (&shared.pipelines, &shared.airlight);
        crate::scene::validate_image_size(width, height)?;
        settings.method.check_gpu()?;
        let plan = settings.method.plan();
        let explicit_map = plan.explicit_radial_map(settings.segment_source == SegmentSource::RadialMap);
        let (data, at, start) = match plan {
            Plan::Spokes { data, at } => (Some(data), Some(at), MarchStart::Midpoint),
            Plan::March(start) => (None, None, start),
            Plan::Froxels => (None, None, MarchStart::Midpoint),
            Plan::Exact => unreachable!("check_gpu refuses the plans the GPU does not run"),
        };
        let epipolar_config = EpipolarSamplingConfig {
            width,
            height,
            slices: settings.spokes,
            samples_per_slice: settings.epipolar_samples,
            step: settings.epipolar_step,
            depth_threshold: settings.epipolar_depth_threshold,
            bend_threshold: settings.epipolar_bend_threshold,
            integrator: settings.integrator,
            statistics,
            targets,
        };
        // The min-max trees read the map texel-major, the segments pass spoke-major.
        let texel_major = data.is_some_and(|d| d.reads_radial_map_texel_major());
        let map_config = RadialMapConfig { spokes: settings.spokes, steps: settings.steps, texel_major };
        let froxel_config = FroxelConfig { width, height, size: settings.froxel_grid, targets };
        let froxels = plan == Plan::Froxels;
        let sized = |needed: bool, bytes: u64| if needed { bytes } else { 0 };
        // What the plan builds per spoke (its own description says its size) and where it walks.
        let spoke_data = data.map_or(("no spoke data", 0), |d| d.kind().largest_buffer(settings));
        let walk = match at {
            Some(WalkAt::EpipolarSamples) => [
                ("the epipolar samples", epipolar_config.sample_bytes()),
                ("the epipolar lists", epipolar_config.list_bytes()),
            ],
            Some(WalkAt::Pixels) | None => [("no walk data", 0); 2],
        };
        super::context::check_device_limits(
            device,
            width,
            height,
            settings.shadow_map,
            &[
                ("the radial shadow map", sized(explicit_map, map_config.bytes())),
                spoke_data,
                walk[0],
                walk[1],
                ("the froxel grid", sized(froxels, froxel_config.bytes())),
            ],
        )?;
        let spoke_passes = match (data, at) {
            (Some(data), Some(at)) => {
                let gpu = SpokePassContext { device, queue, cache, settings, explicit_radial_map: explicit_map };
                let data = data.kind().gpu_pass(&gpu)?;
                let inscatter_config =
                    SpokeInscatterConfig { width, height, integrator: settings.integrator, statistics, targets };
                Some(SpokePasses {
                    map: if explicit_map { Some(RadialMapPass::new(device, cache, map_config)?) } else { None },
                    inscatter: match at {
                        WalkAt::Pixels => Some(SpokeInscatterPass::with_airlight(
                            device,
                            cache,
                            inscatter_config,
                            &*data,
                            airlight.clone(),
                        )?),
                        WalkAt::EpipolarSamples => None,
                    },
                    epipolar: match at {
                        WalkAt::EpipolarSamples => Some(EpipolarSamplingPass::with_airlight(
                            device,
                            cache,
                            epipolar_config,
                            &*data,
                            airlight.clone(),
                        )?),
                        WalkAt::Pixels => None,
                    },
                    march: FallbackMarchPass::new(device, cache, FallbackMarchConfig { width, height, targets })?,
                    data,
                })
            }
            _ => None,
        };
        Ok(Self {
            settings: *settings,
            width,
            height,
            frame: super::uniform_buffer(device, "shafts::frame", FrameUniforms::size() as u64),
            spokes: super::storage_buffer(device, "shafts::spokes", settings.spokes as u64 * 16),
            light_depth: LightDepthPass::new(
                device,
                cache,
                &LightDepthConfig { resolution: settings.shadow_map, caster_stride },
            )?,
            depth_to_distance: DepthToDistancePass::new(device, cache, DepthToDistanceConfig { width, height })?,
            spoke_passes,
            traditional: TraditionalPass::new(
                device,
                cache,
                TraditionalConfig {
                    width,
                    height,
                    statistics,
                    spacing: if settings.method.uses_spokes() { Spacing::Equiangular } else { Spacing::Uniform },
                    start,
                    targets,
                },
            )?,
            froxel: if froxels { Some(FroxelPass::new(device, cache, froxel_config)?) } else { None },
            statistics,
            fold: None,
        })
    }

    /// For passes made for [`FrameTargets::Shown`], which fold the composite into the passes that write
    /// the in-scatter: the surface light they add to, the display they write and its exposure, until set
    /// again. It must be called before their first frame.
    pub fn fold_composite_into(&mut self, targets: super::composite::FoldTargets) {
        self.fold = Some(targets);
    }

    /// The per-frame CPU work (Sections 3.1–3.2 and the uniforms), written through `queue`.
    pub fn prepare(&self, queue: &wgpu::Queue, camera: &Camera, light: &Light, medium: &Medium) -> FramePlan {
        let camera = CameraFrame::new(camera);
        // The spoke methods tilt the maps' projection for a camera in the light's plane.
        let light = match self.settings.method.uses_spokes() {
            true => LightFrame::for_spokes(light, camera.position),
            false => LightFrame::new(light),
        };
        let epi = SpokeGeometry::new(camera.position, &light);
        let variant = super::VariantKey {
            light: light.kind,
            soft_cone: light.cone.is_some_and(|c| c.is_soft()),
            coloured: !medium.is_grey(),
        };
        let mut plan = FramePlan { method: self.settings.method, fallback: None, variant };
        if plan.method.uses_spokes() {
            if let Some(d) = epi.degeneracy(&light) {
                plan.fallback = Some(format!("{}: rendered with the traditional march", d.describe()));
                plan.method = Method::Traditional;
            }
        }
        let range = angular_range(&camera, &light, &epi).unwrap_or(AngularRange::FULL);
        let uniforms = FrameUniforms::build(medium, &camera, &light, &self.settings, Some((&epi, range)));
        queue.write_buffer(&self.frame, 0, &uniforms.to_bytes());
        let table = crate::spokes::radial_map::spoke_table(&epi, &range, self.settings.spokes);
        queue.write_buffer(&self.spokes, 0, bytemuck::cast_slice(&table));
        if let Some(froxel) = &self.froxel {
            froxel.set_grid(queue, &crate::froxel::FroxelGrid::fit(&camera, &light, self.settings.froxel_grid));
        }
        if let Some(passes) = &self.spoke_passes {
            if let Some(inscatter) = &passes.inscatter {
                inscatter.set_phase(queue, medium.g);
            }
            if let Some(epipolar) = &passes.epipolar {
                epipolar.airlight.set_phase(queue, medium.g);
                let lines =
                    slice_lines(&camera, &light, &epi, &range, self.settings.spokes, self.settings.epipolar_samples);
                epipolar.set_frame(queue, &lines, screen_epipole(&camera, &light));
            }
        }
        plan
    }

    /// Encodes the light depth pass (front and back shadow maps) for `plan`'s light.
    pub fn encode_light_depth(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        timer: Timer,
        plan: &FramePlan,
        casters: &Casters,
    ) {
        let inputs = LightDepthInputs { frame: &self.frame, casters, light: plan.variant.light };
        self.light_depth.encode(device, encoder, timer, &inputs);
    }

    /// Encodes the in-scatter passes of `plan.method` reading `t_hit` (R32Float) into `output`.
    pub fn encode_inscatter(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        timer: Timer,
        plan: &FramePlan,
        t_hit: &wgpu::TextureView,
        output: &wgpu::TextureView,
    ) {
        for step in self.inscatter_steps(plan) {
            self.encode_step(device, encoder, timer, plan, step, t_hit, output);
        }
    }

    /// The in-scatter passes `plan` runs, in order ([`Plan::inscatter_stages`]).
    pub fn inscatter_steps(&self, plan: &FramePlan) -> Vec<Stage> {
        plan.method.plan().inscatter_stages(self.settings.segment_source == SegmentSource::RadialMap)
    }

    /// Encodes one in-scatter pass of [`LightShafts::inscatter_steps`]. Panics, naming the pass, for a
    /// stage these passes were not created for (a `plan` that [`LightShafts::prepare`] did not make).
    #[allow(clippy::too_many_arguments)]
    pub fn encode_step(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        timer: Timer,
        plan: &FramePlan,
        step: Stage,
        t_hit: &wgpu::TextureView,
        output: &wgpu::TextureView,
    ) {
        let front_map = self.light_depth.front.view.clone();
        let (frame, fold) = (&self.frame, self.fold.as_ref());
        let light = plan.variant.light;
        let missing = || -> ! { panic!("LightShafts for {} has no {} pass", self.settings.method.name(), step.name()) };
        let passes = || self.spoke_passes.as_ref().unwrap_or_else(|| missing());

        match step {
            Stage::RadialMap => {
                let map = passes().map.as_ref().unwrap_or_else(|| missing());
                let back_map = self.light_depth.back.view.clone();
                let inputs =
                    RadialMapInputs { frame, front_map: &front_map, back_map: &back_map, spokes: &self.spokes, light };
                map.encode(device, encoder, timer, &inputs);
            }
            Stage::SpokeBuild(_) => {
                let passes = passes();
                let back_map = self.light_depth.back.view.clone();
                let inputs = SpokeBuildInputs {
                    frame,
                    spokes: &self.spokes,
                    radial_map: passes.map.as_ref().map(|m| &m.radial_map),
                    front_map: &front_map,
                    back_map: &back_map,
                    light,
                };
                passes.data.encode(device, encoder, timer, &inputs);
            }
            Stage::SpokeWalk => {
                let passes = passes();
                let inscatter = passes.inscatter.as_ref().unwrap_or_else(|| missing());
                inscatter.encode(device, encoder, timer, &self.walk_inputs(passes, plan, t_hit, output));
            }
            Stage::EpipolarSampling => {
                let passes = passes();
                let epipolar = passes.epipolar.as_ref().unwrap_or_else(|| missing());
                let walk = self.walk_inputs(passes, plan, t_hit, output);
                let inputs = EpipolarSamplingInputs { walk, front_map: &front_map };
                epipolar.encode(device, encoder, timer, &inputs);
            }
            Stage::FallbackMarch => {
                let inputs =
                    FallbackMarchInputs { frame, front_map: &front_map, t_hit, output, fold, variant: plan.variant };
                passes().march.encode(device, encoder, timer, &inputs);
            }
            Stage::March => {
                let inputs =
                    TraditionalInputs { frame, front_map: &front_map, t_hit, output, fold, variant: plan.variant };
                self.traditional.encode(device, encoder, timer, &inputs);
            }
            Stage::Froxels => {
                let froxel = self.froxel.as_ref().unwrap_or_else(|| missing());
                let inputs = FroxelInputs { frame, front_map: &front_map, t_hit, output, fold, variant: plan.variant };
                froxel.encode(device, encoder, timer, &inputs);
            }
            Stage::Exact
            | Stage::Bvh
            | Stage::Camera
            | Stage::LightDepth
            | Stage::Surface
            | Stage::Accumulate
            | Stage::Composite => missing(),
        }
    }

    /// What both passes that walk spokes read in a frame of `plan`.
    fn walk_inputs<'a>(
        &'a self,
        passes: &'a SpokePasses,
        plan: &FramePlan,
        t_hit: &'a wgpu::TextureView,
        output: &'a wgpu::TextureView,
    ) -> SpokeWalkInputs<'a> {
        SpokeWalkInputs {
            frame: &self.frame,
            t_hit,
            spokes: &self.spokes,
            data: &*passes.data,
            radial_map: passes.map.as_ref().map(|m| &m.radial_map),
            output,
            march_list: &passes.march.march_list,
            fold: self.fold.as_ref(),
            variant: plan.variant,
        }
    }

    /// Everything for one frame of an embedding application: uniforms, light depth, depth conversion and
    /// in-scatter, encoded into `encoder`.
    pub fn encode(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        frame: &ShaftFrame,
        timer: Timer,
    ) -> Result<FramePlan> {
        if frame.casters.stride != self.light_depth.caster_stride {
            bail!(
                "caster stride {} differs from the {} this LightShafts was created for",
                frame.casters.stride,
                self.light_depth.caster_stride
            );
        }
        if (frame.camera.width, frame.camera.height) != (self.width, self.height) {
            bail!(
                "camera size {}x{} differs from the {}x{} this LightShafts was created for",
                frame.camera.width,
                frame.camera.height,
                self.width,
                self.height
            );
        }
        let plan = self.prepare(queue, frame.camera, frame.light, frame.medium);
        self.encode_light_depth(device, encoder, timer, &plan, &frame.casters);
        let converted;
        let t_hit = match &frame.depth {
            SceneDepth::Distance(view) => *view,
            SceneDepth::Depth { view, world_from_camera_clip } => {
                self.depth_to_distance.set_projection(queue, *world_from_camera_clip);
                let inputs = DepthToDistanceInputs { frame: &self.frame, depth: view };
                self.depth_to_distance.encode(device, encoder, timer, &inputs);
                converted = self.depth_to_distance.distance.view.clone();
                &converted
            }
        };
        self.encode_inscatter(device, encoder, timer, &plan, t_hit, frame.output);
        Ok(plan)
    }

    /// The per-pixel counts and segment statistics of the last frame encoded with `plan` (blocking).
    pub fn read_stats(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        plan: &FramePlan,
    ) -> Result<(PixelCounts, Option<SegmentStats>)> {
        if !self.statistics {
            bail!("the statistics were compiled out of these passes (LightShafts::without_statistics)");
        }
        // The frame's own plan: a spoke method's frame that fell back to the march read the march's counts.
        match plan.method.plan() {
            Plan::Froxels => {
                let cells = self.settings.froxel_grid.iter().map(|&n| n as u64).product();
                Ok((PixelCounts { froxel_cells: cells, ..Default::default() }, None))
            }
            Plan::March(_) => {
                let marched = self.traditional.read_rays_marched(device, queue)?;
                Ok((PixelCounts { rays_marched: marched as u64, ..Default::default() }, None))
            }
            Plan::Spokes { data, at } => {
                let passes = self.spoke_passes.as_ref().expect("spoke passes are made for a spoke plan");
                let marched = passes.march.read_rays_marched(device, queue)? as u64;
                let mut counts = PixelCounts { rays_marched: marched, ..Default::default() };
                // The walks' shadow reads: segments (radial, epipolar) or tree nodes (min-max).
                let reads = match at {
                    WalkAt::Pixels => {
                        let inscatter = passes.inscatter.as_ref().expect("a per-pixel walk has its pass");
                        inscatter.read_shadow_reads(device, queue)? as u64
                    }
                    WalkAt::EpipolarSamples => {
                        let epipolar = passes.epipolar.as_ref().expect("an epipolar walk has its pass");
                        let c = epipolar.read_counts(device, queue)?;
                        counts.epipolar_sources = c.sources;
                        counts.direct_pixels = c.direct_pixels;
                        c.source_segments + c.direct_segments
                    }
                };
                counts.add_spoke_reads(data, reads);
                // Statistics of the segments, where the data is segments.
                let stats = match passes.data.segments() {
                    Some(segments) => {
                        let spoke_counts = self.read_segment_counts(device, queue)?;
                        Some(SegmentStats::from_counts(
                            spoke_counts.iter().map(|c| (c[0], c[1])),
                            segments.config.shape.segment_bytes(),
                            marched,
                        ))
                    }
                    None => None,
                };
                Ok((counts, stats))
            }
            Plan::Exact => unreachable!("check_gpu refuses the plans the GPU does not run"),
        }
    }

    /// After a frame has been submitted: grows the adaptive segment buffer when an earlier frame needed
    /// more than it holds (that frame marched the spokes that did not fit). It never waits for the GPU: the
    /// total comes back by a mapping that a later call finds done
    /// ([`super::segments::SegmentsPass::grow_if_needed`]). Call it between frames; it returns whether the
    /// buffer grew.
    pub fn grow_segments_if_needed(&mut self, device: &wgpu::Device, queue: &wgpu::Queue) -> Result<bool> {
        match &mut self.spoke_passes {
            Some(passes) => passes.data.grow_if_needed(device, queue),
            None => Ok(false),
        }
    }

    /// The airlight table the spoke passes read (none for the march).
    pub fn airlight(&self) -> Option<&Arc<AirlightTexture>> {
        let passes = self.spoke_passes.as_ref()?;
        passes.inscatter.as_ref().map(|p| p.airlight()).or(passes.epipolar.as_ref().map(|e| &e.airlight))
    }

    /// `(stored, needed)` per spoke of the last spoke frame (blocking; empty without a segments pass).
    pub fn read_segment_counts(&self, device: &wgpu::Device, queue: &wgpu::Queue) -> Result<Vec<[u32; 2]>> {
        let Some(segments) = self.spoke_passes.as_ref().and_then(|p| p.data.segments()) else { return Ok(Vec::new()) };
        let bytes = segments.config.count_bytes();
        Ok(bytemuck::cast_slice(&super::read_buffer(device, queue, &segments.counts, bytes)?).to_vec())
    }
}
