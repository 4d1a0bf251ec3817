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
//! // after the frame has completed (adaptive segment storage grows to what the view needs):
//! shafts.grow_segments_if_needed(&device, &queue)?;
//! ```

use anyhow::{bail, Result};
use glam::Mat4;

use super::depth_to_distance::{DepthToDistanceConfig, DepthToDistanceInputs, DepthToDistancePass};
use super::epipolar_sampling::{EpipolarSamplingConfig, EpipolarSamplingInputs, EpipolarSamplingPass};
use super::light_depth::{Casters, LightDepthConfig, LightDepthInputs, LightDepthPass};
use super::minmax_tree::{MinMaxTreeConfig, MinMaxTreeInputs, MinMaxTreePass};
use super::radial_inscatter::{
    RadialInscatterConfig, RadialInscatterInputs, RadialInscatterPass, SpokeShadow, SpokeWalker,
};
use super::radial_map::{RadialMapConfig, RadialMapInputs, RadialMapPass};
use super::radial_march::{RadialMarchConfig, RadialMarchInputs, RadialMarchPass};
use super::segments::{SegmentsConfig, SegmentsInputs, SegmentsPass};
use super::traditional::{TraditionalConfig, TraditionalInputs, TraditionalPass};
use super::uniforms::FrameUniforms;
use super::Timer;
use crate::epipolar_sampling::{screen_epipole, slice_lines};
use crate::geometry::epipolar::EpipolarFrame;
use crate::geometry::{CameraFrame, LightFrame};
use crate::medium::Medium;
use crate::radial::angular_range::{angular_range, AngularRange};
use crate::scene::{Camera, Light};
use crate::settings::{Method, RenderSettings, SegmentSource};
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
    /// Why the frame used the traditional march although the radial method was asked for.
    pub fallback: Option<String>,
    /// The passes' compiled variant: whether they integrate a soft spot cone's falloff and every channel
    /// of a coloured medium.
    pub variant: super::Variant,
}

/// One in-scatter pass, so that a caller may submit (and time) them one by one.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InscatterStep {
    RadialMap,
    Segments,
    /// The min-max trees (method `minmax`).
    Tree,
    Walk,
    /// The epipolar samples, their walks and the unwarp to pixels (method `epipolar`).
    Epipolar,
    March,
    Traditional,
}

impl InscatterStep {
    /// The pass's name, as its timer scope is labelled.
    pub fn name(self) -> &'static str {
        match self {
            InscatterStep::RadialMap => "radial_map",
            InscatterStep::Segments => "segments",
            InscatterStep::Tree => "minmax_tree",
            InscatterStep::Walk => "radial_inscatter",
            InscatterStep::Epipolar => "epipolar_sampling",
            InscatterStep::March => "radial_march",
            InscatterStep::Traditional => "traditional",
        }
    }
}

/// The passes of the methods that walk spokes (made only when the settings ask for one): the radial
/// method's segments, or the min-max method's trees over the explicit radial map.
pub struct RadialPasses {
    /// The explicit radial map (`SegmentSource::RadialMap`, and always for min-max).
    pub map: Option<RadialMapPass>,
    /// Radial and epipolar.
    pub segments: Option<SegmentsPass>,
    /// Min-max only.
    pub tree: Option<MinMaxTreePass>,
    /// Radial and min-max: the walk at every pixel.
    pub inscatter: Option<RadialInscatterPass>,
    /// Epipolar only: the walk at the samples, and the unwarp.
    pub epipolar: Option<EpipolarSamplingPass>,
    pub march: RadialMarchPass,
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
    pub radial: Option<RadialPasses>,
    /// Also the radial method's whole-frame fallback (then with equiangular steps).
    pub traditional: TraditionalPass,
    /// The passes count their statistics.
    pub statistics: bool,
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
        Self::create(device, queue, settings, width, height, caster_stride, true)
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
        Self::create(device, queue, settings, width, height, caster_stride, false)
    }

    fn create(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        settings: &RenderSettings,
        width: u32,
        height: u32,
        caster_stride: u64,
        statistics: bool,
    ) -> Result<Self> {
        settings.validate()?;
        crate::scene::validate_image_size(width, height)?;
        settings.method.check_gpu()?;
        let radial = settings.method.uses_spokes();
        let minmax = settings.method == Method::MinMax;
        let epipolar = settings.method == Method::Epipolar;
        let epipolar_config = EpipolarSamplingConfig {
            width,
            height,
            slices: settings.spokes,
            samples_per_slice: settings.epipolar_samples,
            step: settings.epipolar_step,
            depth_threshold: settings.epipolar_depth_threshold,
            bend_threshold: settings.epipolar_bend_threshold,
            integrator: settings.integrator,
            shape: settings.segment_shape,
            overflow: settings.overflow,
            statistics,
        };
        let map_config = RadialMapConfig { spokes: settings.spokes, steps: settings.steps };
        let tree_config = MinMaxTreeConfig { spokes: settings.spokes, steps: settings.steps };
        let explicit_map = minmax || settings.segment_source == SegmentSource::RadialMap;
        let segments_config = SegmentsConfig {
            spokes: settings.spokes,
            steps: settings.steps,
            shape: settings.segment_shape,
            capacity: crate::radial::segments::SegmentCapacity::of(settings),
            from_shadow_maps: !explicit_map,
            build: settings.segment_build,
        };
        if radial {
            super::context::check_device_limits(
                device,
                width,
                height,
                settings.shadow_map,
                &[
                    ("the radial shadow map", if explicit_map { map_config.bytes() } else { 0 }),
                    ("the segment buffer", if minmax { 0 } else { segments_config.max_bytes() }),
                    ("the min-max trees", if minmax { tree_config.bytes() } else { 0 }),
                    ("the epipolar samples", if epipolar { epipolar_config.bytes() } else { 0 }),
                ],
            )?;
        } else {
            super::context::check_device_limits(device, width, height, settings.shadow_map, &[])?;
        }
        let radial = if radial {
            Some(RadialPasses {
                map: if explicit_map { Some(RadialMapPass::new(device, map_config)?) } else { None },
                segments: if minmax { None } else { Some(SegmentsPass::new(device, queue, segments_config)?) },
                tree: if minmax { Some(MinMaxTreePass::new(device, queue, tree_config)?) } else { None },
                inscatter: if epipolar {
                    None
                } else {
                    Some(RadialInscatterPass::new(
                        device,
                        RadialInscatterConfig {
                            width,
                            height,
                            integrator: settings.integrator,
                            walker: if minmax {
                                SpokeWalker::Tree
                            } else {
                                SpokeWalker::Segments { shape: settings.segment_shape, overflow: settings.overflow }
                            },
                            statistics,
                        },
                    )?)
                },
                epipolar: if epipolar { Some(EpipolarSamplingPass::new(device, epipolar_config)?) } else { None },
                march: RadialMarchPass::new(device, RadialMarchConfig { width, height })?,
            })
        } else {
            None
        };
        Ok(Self {
            settings: *settings,
            width,
            height,
            frame: super::uniform_buffer(device, "shafts::frame", std::mem::size_of::<FrameUniforms>() as u64),
            spokes: super::storage_buffer(device, "shafts::spokes", settings.spokes as u64 * 16),
            light_depth: LightDepthPass::new(
                device,
                &LightDepthConfig { resolution: settings.shadow_map, caster_stride },
            )?,
            depth_to_distance: DepthToDistancePass::new(device, DepthToDistanceConfig { width, height })?,
            radial,
            traditional: TraditionalPass::new(
                device,
                TraditionalConfig {
                    width,
                    height,
                    statistics,
                    spacing: if settings.method.uses_spokes() { Spacing::Equiangular } else { Spacing::Uniform },
                },
            )?,
            statistics,
        })
    }

    /// The per-frame CPU work (Sections 3.1–3.2 and the uniforms), written through `queue`.
    pub fn prepare(&self, queue: &wgpu::Queue, camera: &Camera, light: &Light, medium: &Medium) -> FramePlan {
        let camera = CameraFrame::new(camera);
        // The spoke methods tilt the maps' projection for a camera in the light's plane.
        let light = match self.settings.method.uses_spokes() {
            true => LightFrame::for_spokes(light, camera.position),
            false => LightFrame::new(light),
        };
        let epi = EpipolarFrame::new(camera.position, &light);
        let variant = super::Variant {
            soft_cone: light.cone.is_some_and(|c| c.is_soft()),
            coloured: !medium.is_grey(),
            directional: light.is_directional(),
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
        queue.write_buffer(&self.frame, 0, bytemuck::bytes_of(&uniforms));
        let table = crate::radial::radial_map::spoke_table(&epi, &range, self.settings.spokes);
        queue.write_buffer(&self.spokes, 0, bytemuck::cast_slice(&table));
        if let Some(radial) = &self.radial {
            if let Some(inscatter) = &radial.inscatter {
                inscatter.set_phase(queue, medium.g);
            }
            if let Some(epipolar) = &radial.epipolar {
                epipolar.airlight.set_phase(queue, medium.g);
                let lines =
                    slice_lines(&camera, &light, &epi, &range, self.settings.spokes, self.settings.epipolar_samples);
                epipolar.set_frame(queue, &lines, screen_epipole(&camera, &light));
            }
        }
        plan
    }

    /// Encodes the light depth pass (front and back shadow maps).
    pub fn encode_light_depth(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        timer: Timer,
        casters: &Casters,
    ) {
        self.light_depth.encode(device, encoder, timer, &LightDepthInputs { frame: &self.frame, casters });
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
        for &step in self.inscatter_steps(plan) {
            self.encode_step(device, encoder, timer, plan, step, t_hit, output);
        }
    }

    /// The in-scatter passes `plan` runs, in order.
    pub fn inscatter_steps(&self, plan: &FramePlan) -> &'static [InscatterStep] {
        match (&self.radial, plan.method) {
            (Some(_), Method::MinMax) => {
                &[InscatterStep::RadialMap, InscatterStep::Tree, InscatterStep::Walk, InscatterStep::March]
            }
            (Some(RadialPasses { map: Some(_), .. }), Method::Radial) => {
                &[InscatterStep::RadialMap, InscatterStep::Segments, InscatterStep::Walk, InscatterStep::March]
            }
            (Some(_), Method::Radial) => &[InscatterStep::Segments, InscatterStep::Walk, InscatterStep::March],
            (Some(RadialPasses { map: Some(_), .. }), Method::Epipolar) => {
                &[InscatterStep::RadialMap, InscatterStep::Segments, InscatterStep::Epipolar, InscatterStep::March]
            }
            (Some(_), Method::Epipolar) => &[InscatterStep::Segments, InscatterStep::Epipolar, InscatterStep::March],
            _ => &[InscatterStep::Traditional],
        }
    }

    /// Encodes one in-scatter pass (see [`LightShafts::inscatter_steps`]); a radial step does nothing
    /// without the radial passes.
    pub fn encode_step(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        timer: Timer,
        plan: &FramePlan,
        step: InscatterStep,
        t_hit: &wgpu::TextureView,
        output: &wgpu::TextureView,
    ) {
        let front_map = self.light_depth.front.create_view(&Default::default());
        let frame = &self.frame;
        let Some(radial) = &self.radial else {
            if step == InscatterStep::Traditional {
                let inputs = TraditionalInputs { frame, front_map: &front_map, t_hit, output, variant: plan.variant };
                self.traditional.encode(device, encoder, timer, &inputs);
            }
            return;
        };
        match step {
            InscatterStep::RadialMap => {
                if let Some(map) = &radial.map {
                    let back_map = self.light_depth.back.create_view(&Default::default());
                    let inputs =
                        RadialMapInputs { frame, front_map: &front_map, back_map: &back_map, spokes: &self.spokes };
                    map.encode(device, encoder, timer, &inputs);
                }
            }
            InscatterStep::Segments => {
                if let Some(segments) = &radial.segments {
                    let back_map = self.light_depth.back.create_view(&Default::default());
                    let inputs = SegmentsInputs {
                        frame,
                        spokes: &self.spokes,
                        radial_map: radial.map.as_ref().map(|m| &m.radial_map),
                        front_map: &front_map,
                        back_map: &back_map,
                    };
                    segments.encode(device, encoder, timer, &inputs);
                }
            }
            InscatterStep::Tree => {
                if let (Some(tree), Some(map)) = (&radial.tree, &radial.map) {
                    tree.encode(device, encoder, timer, &MinMaxTreeInputs { frame, radial_map: &map.radial_map });
                }
            }
            InscatterStep::Walk => {
                let shadow = match (&radial.segments, &radial.tree, &radial.map) {
                    (Some(s), _, _) => {
                        SpokeShadow::Segments { segments: &s.segments, counts: &s.counts, offsets: &s.offsets }
                    }
                    (None, Some(tree), Some(map)) => {
                        SpokeShadow::Tree { radial_map: &map.radial_map, tree: &tree.tree, params: &tree.params }
                    }
                    _ => unreachable!("the radial passes hold segments, or a tree and its radial map"),
                };
                let inputs = RadialInscatterInputs {
                    frame,
                    t_hit,
                    spokes: &self.spokes,
                    shadow,
                    output,
                    march_list: &radial.march.march_list,
                    variant: plan.variant,
                };
                if let Some(inscatter) = &radial.inscatter {
                    inscatter.encode(device, encoder, timer, &inputs);
                }
            }
            InscatterStep::Epipolar => {
                if let (Some(epipolar), Some(s)) = (&radial.epipolar, &radial.segments) {
                    let inputs = EpipolarSamplingInputs {
                        frame,
                        t_hit,
                        front_map: &front_map,
                        spokes: &self.spokes,
                        segments: &s.segments,
                        counts: &s.counts,
                        offsets: &s.offsets,
                        output,
                        march_list: &radial.march.march_list,
                        variant: plan.variant,
                    };
                    epipolar.encode(device, encoder, timer, &inputs);
                }
            }
            InscatterStep::March => {
                let inputs = RadialMarchInputs { frame, front_map: &front_map, t_hit, output, variant: plan.variant };
                radial.march.encode(device, encoder, timer, &inputs);
            }
            InscatterStep::Traditional => {
                let inputs = TraditionalInputs { frame, front_map: &front_map, t_hit, output, variant: plan.variant };
                self.traditional.encode(device, encoder, timer, &inputs);
            }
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
        self.encode_light_depth(device, encoder, timer, &frame.casters);
        let converted;
        let t_hit = match &frame.depth {
            SceneDepth::Distance(view) => *view,
            SceneDepth::Depth { view, world_from_camera_clip } => {
                self.depth_to_distance.set_projection(queue, *world_from_camera_clip);
                let inputs = DepthToDistanceInputs { frame: &self.frame, depth: view };
                self.depth_to_distance.encode(device, encoder, timer, &inputs);
                converted = self.depth_to_distance.distance.create_view(&Default::default());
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
        match (&self.radial, plan.method) {
            (Some(radial), method) if method.uses_spokes() => {
                let marched = radial.march.read_rays_marched(device, queue)? as u64;
                let pixel = match (&radial.inscatter, &radial.epipolar) {
                    (_, Some(epipolar)) => {
                        let c = epipolar.read_counts(device, queue)?;
                        PixelCounts {
                            segments_walked: c.source_segments + c.direct_segments,
                            rays_marched: marched,
                            epipolar_sources: c.sources,
                            direct_pixels: c.direct_pixels,
                            ..Default::default()
                        }
                    }
                    (Some(inscatter), None) => {
                        // The walks' shadow reads: segments (radial) or tree nodes (min-max).
                        let reads = inscatter.read_shadow_reads(device, queue)? as u64;
                        if radial.segments.is_none() {
                            let counts = PixelCounts { tree_nodes: reads, rays_marched: marched, ..Default::default() };
                            return Ok((counts, None));
                        }
                        PixelCounts { segments_walked: reads, rays_marched: marched, ..Default::default() }
                    }
                    (None, None) => unreachable!("the radial passes walk per pixel or at epipolar samples"),
                };
                let Some(segments) = &radial.segments else { unreachable!("min-max returned above") };
                let counts = self.read_segment_counts(device, queue)?;
                let stats = SegmentStats::from_counts(
                    counts.iter().map(|c| (c[0], c[1])),
                    segments.config.shape.segment_bytes(),
                    marched,
                );
                Ok((pixel, Some(stats)))
            }
            _ => {
                let marched = self.traditional.read_rays_marched(device, queue)?;
                Ok((PixelCounts { rays_marched: marched as u64, ..Default::default() }, None))
            }
        }
    }

    /// After a frame has completed: grows the adaptive segment buffer when that frame needed more than it
    /// holds (the frame marched the spokes that did not fit; see [`SegmentsPass::grow_if_needed`]). Call
    /// it between frames; it returns whether the buffer grew.
    pub fn grow_segments_if_needed(&mut self, device: &wgpu::Device, queue: &wgpu::Queue) -> Result<bool> {
        match &mut self.radial {
            Some(RadialPasses { segments: Some(segments), .. }) => segments.grow_if_needed(device, queue),
            _ => Ok(false),
        }
    }

    /// `(stored, needed)` per spoke of the last radial frame (blocking; empty without the radial passes).
    pub fn read_segment_counts(&self, device: &wgpu::Device, queue: &wgpu::Queue) -> Result<Vec<[u32; 2]>> {
        let Some(RadialPasses { segments: Some(segments), .. }) = &self.radial else { return Ok(Vec::new()) };
        let bytes = segments.config.count_bytes();
        Ok(bytemuck::cast_slice(&super::read_buffer(device, queue, &segments.counts, bytes)?).to_vec())
    }
}
