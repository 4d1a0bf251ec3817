//! What every method that walks spokes shares (paper Section 3): angular range (3.1), radial ranges (3.2),
//! radial shadow map (3.3); then what its plan ([`crate::method::Plan::Spokes`]) builds per spoke: the
//! radial method's shadow segments (3.4) and segment walk (3.5), or the `minmax` rival's min-max trees and
//! their descent ([`minmax`]). Epipolar sampling walks the same segments at its samples.
//!
//! [`SpokeFrame::prepare`] runs the per-frame passes once; [`SpokeFrame::inscatter`] evaluates one ray:
//! the set-up shared by every spoke method (spoke, radial range, clipped range, versine, tail), then the
//! walk.

pub mod angular_range;
pub mod minmax;
pub mod radial_map;
pub mod segments;
pub mod walk;

use crate::geometry::spoke_geometry::{near_epipole, Degeneracy, SpokeGeometry};
use crate::geometry::{CameraFrame, LightFrame, PrimaryRay};
use std::sync::Arc;

use glam::Vec3;

use crate::airlight::AirlightTable;
use crate::gpu::spoke_data::{SpokeDataPass, SpokePassContext};
use crate::gpu::traffic::FrameCounts;
use crate::gpu::wgsl::Piece;
use crate::light::tail_ray;
use crate::medium::Medium;
use crate::method::{Plan, SpokeData, Stage, WalkAt};
use crate::settings::{Choice, Integrator, RenderSettings};
use crate::shadow_map::ShadowMaps;
use crate::spot_cone::cone_tail;
use crate::stats::PixelCounts;
use crate::traditional;

use angular_range::angular_range;
use radial_map::RadialShadowMap;
use segments::SpokeSegments;

/// One [`SpokeData`] case, described once in its own module: how the CPU builds and walks it, its GPU
/// pass, its largest buffer, the bytes its pass writes and where its walks' reads are counted. A new case
/// implements this and gets its arm in [`SpokeData::kind`]; nothing else in either renderer, the bench or
/// the tests dispatches on the case.
pub trait SpokeDataKind: Sync {
    /// Every spoke's data built from the radial map (what its GPU pass builds, readably).
    fn build(&self, map: &RadialShadowMap, settings: &RenderSettings) -> Box<dyn SpokeStructure>;
    /// Its GPU pass, made for `gpu.settings` (it builds the data every frame and says how the walks read it).
    fn gpu_pass(&self, gpu: &SpokePassContext) -> anyhow::Result<Box<dyn SpokeDataPass>>;
    /// Its largest GPU buffer, named, for the check against the device's limits.
    fn largest_buffer(&self, settings: &RenderSettings) -> (&'static str, u64);
    /// Bytes its GPU pass writes in a frame of `lights` lights that stored what `counts` says.
    fn bytes_written(&self, settings: &RenderSettings, lights: u64, counts: &FrameCounts) -> u64;
    /// Counts `reads` shadow reads of walks over it (segments walked, tree nodes visited).
    fn add_reads(&self, counts: &mut PixelCounts, reads: u64);
    /// The WGSL pieces declared in its own module (for the check that every WGSL file is a piece).
    fn wgsl_pieces(&self) -> &'static [&'static Piece] {
        &[]
    }
}

/// One frame's per-spoke data on the CPU, as a ray's walk reads it.
pub trait SpokeStructure: Send + Sync {
    /// Walks spoke `i` of `map` over `[u0, u1]` for a ray of versine `q`, calling `boundary(u)` at every
    /// lit/shadow change; `None` where the ray must be marched instead (`settings` say how a capped spoke
    /// is treated).
    #[allow(clippy::too_many_arguments)]
    fn walk(
        &self,
        map: &RadialShadowMap,
        i: u32,
        u0: f32,
        u1: f32,
        q: f32,
        settings: &RenderSettings,
        boundary: &mut dyn FnMut(f32) -> Vec3,
    ) -> Option<walk::Walk<Vec3>>;

    /// The shadow segments, for what reads them beside the walk (statistics, debug views); `None` for
    /// data that is not segments.
    fn segments(&self) -> Option<&SpokeSegments> {
        None
    }
}

/// Per-frame state of a spoke method.
pub struct SpokeFrame {
    pub epi: SpokeGeometry,
    /// What the plan builds per spoke.
    pub data: SpokeData,
    /// Where the plan walks.
    pub walk_at: WalkAt,
    pub map: Option<RadialShadowMap>,
    /// The data built from `map` (none without a map).
    pub built: Option<Box<dyn SpokeStructure>>,
    pub settings: RenderSettings,
    /// The tabulated interval integral for the medium's phase function.
    pub airlight: Arc<AirlightTable>,
}

/// Result of one pixel.
#[derive(Clone, Copy, Debug, Default)]
pub struct PixelInscatter {
    /// In-scatter per unit emission (the light's intensity or irradiance), per medium channel.
    pub value: Vec3,
    /// Segments read by the walk (the radial method's shadow-information reads), or tree nodes visited by
    /// the descent (min-max).
    pub reads: u32,
    /// The ray could not use its spoke (it runs along the baseline, its spoke misses the map after
    /// angular quantisation, or its spoke overflowed) and was marched instead.
    pub fell_back: bool,
}

impl SpokeFrame {
    /// Runs Sections 3.1–3.4 for this frame (what `settings.method`'s plan builds per spoke), reporting
    /// each stage to `lap` as it ends; `Err` when the camera placement makes the spoke parametrisation
    /// unusable. Panics for a method that does not walk spokes.
    pub fn prepare(
        camera: &CameraFrame,
        light: &LightFrame,
        maps: &ShadowMaps,
        medium: &Medium,
        settings: &RenderSettings,
        lap: &mut dyn FnMut(Stage),
    ) -> Result<Self, Degeneracy> {
        let Plan::Spokes { data, at: walk_at } = settings.method.plan() else {
            panic!("SpokeFrame::prepare for {}, which does not walk spokes", settings.method.name())
        };
        let epi = SpokeGeometry::new(camera.position, light);
        if let Some(d) = epi.degeneracy(light) {
            return Err(d);
        }
        let mut built = None;
        let map = angular_range(camera, light, &epi).map(|range| {
            let map = RadialShadowMap::build(light, &epi, maps, range, settings.spokes, settings.steps);
            lap(Stage::RadialMap);
            built = Some(data.kind().build(&map, settings));
            lap(Stage::SpokeBuild(data));
            map
        });
        let airlight = AirlightTable::shared(medium.g);
        Ok(Self { epi, data, walk_at, map, built, settings: *settings, airlight })
    }

    /// The shadow segments, when the plan builds them.
    pub fn segments(&self) -> Option<&SpokeSegments> {
        self.built.as_ref()?.segments()
    }

    /// In-scatter per unit emission along one primary ray (Section 3.5).
    /// WGSL twin: `inscatter` in spoke_inscatter.wgsl.
    pub fn inscatter(&self, maps: &ShadowMaps, medium: &Medium, ray: &PrimaryRay) -> PixelInscatter {
        let Some((t_min, t_max)) = ray.interval else { return PixelInscatter::default() };
        let Some(map) = &self.map else { return PixelInscatter::default() };
        let fallback = || PixelInscatter {
            value: traditional::march(maps, medium, ray, self.settings.steps, traditional::Spacing::Equiangular, 0.5),
            reads: 0,
            fell_back: true,
        };
        let Some(spoke) = self.epi.ray_spoke(ray.dir_clip) else { return fallback() };
        let i = map.angular.spoke_index(spoke.angle, map.spokes);
        let (r_min, r_max) = map.radial_ranges[i as usize];
        let span = r_max - r_min;
        if !(span > 0.0) {
            return fallback();
        }
        let (r_a, r_b) = (spoke.radial_from_t(t_min), spoke.radial_from_t(t_max));
        if near_epipole(r_a, r_b, span, map.steps) {
            return fallback();
        }
        let t_of = |u: f32| spoke.t_from_radial(r_min + u * span);
        let (ua, ub) = ((r_a - r_min) / span, (r_b - r_min) / span);
        let (u0, u1) = (ua.min(ub), ua.max(ub));
        let q = self.epi.ray_versine(ray.dir);
        // The walk over the spoke's segments or its tree, with `boundary(u)` at every lit/shadow change.
        let built = self.built.as_ref().expect("prepare builds the data of every spoke plan with a map");
        let walk = |boundary: &mut dyn FnMut(f32) -> Vec3| built.walk(map, i, u0, u1, q, &self.settings, boundary);
        // A lit range [a, b] is boundary(a) − boundary(b): the tail of the in-scatter from t(a) on. Where t
        // decreases with u (camera behind the light's plane) the difference has the other sign.
        let walked = match self.settings.integrator {
            Integrator::Exact => {
                let table = &self.airlight.values;
                let sign = if spoke.w_eye >= 0.0 { 1.0 } else { -1.0 };
                // One tail ray per channel that per_channel evaluates: only the first for a grey medium.
                let first = tail_ray(&medium.channel(0), &ray.light);
                let tails = match medium.is_grey() {
                    true => [first; 3],
                    false => {
                        [first, tail_ray(&medium.channel(1), &ray.light), tail_ray(&medium.channel(2), &ray.light)]
                    }
                };
                walk(&mut |u| {
                    let t = t_of(u).clamp(t_min, t_max);
                    medium.per_channel(|c, m| cone_tail(table, &tails[c], m, ray, t))
                })
                .map(|w| walk::Walk { value: sign * w.value, ..w })
            }
            Integrator::Paper => {
                let weight = medium.sigma_s * span * 2.0;
                walk(&mut |u| -weight * u)
            }
        };
        match walked {
            Some(w) => PixelInscatter { value: w.value, reads: w.reads, fell_back: false },
            None => fallback(),
        }
    }
}
