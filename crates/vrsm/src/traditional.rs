//! The traditional method (paper Section 4): each camera ray, clipped to the light frustum and to the
//! surface it hits, is marched with a fixed number of steps (midpoint rule), testing every sample against
//! the front-face shadow map.

use glam::Vec4Swizzles;

use crate::geometry::PrimaryRay;
use crate::medium::{inscatter_density, Medium};
use crate::shadow_map::ShadowMaps;

/// In-scatter per unit intensity along `ray`, with `steps` shadow-map samples.
pub fn march(maps: &ShadowMaps, medium: &Medium, ray: &PrimaryRay, steps: u32) -> f32 {
    let Some((t_min, t_max)) = ray.interval else { return 0.0 };
    let dt = (t_max - t_min) / steps as f32;
    let mut sum = 0.0;
    for k in 0..steps {
        let t = t_min + (k as f32 + 0.5) * dt;
        let c = ray.origin_clip + t * ray.dir_clip;
        let Some((front, _)) = maps.sample(c.xy() / c.w) else { continue };
        if ray.light.light_distance(t) <= front {
            sum += inscatter_density(medium, &ray.light, t);
        }
    }
    sum * dt
}
