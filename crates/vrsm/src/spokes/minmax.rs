//! 1D min-max trees over the spokes of the radial shadow map: the rival method `minmax` (Chen, Baran,
//! Durand and Jarosz, *Real-time volumetric shadows using 1D min-max mipmaps*, I3D 2011), on the same radial
//! map, spoke mapping, clipping and interval integral as the radial method, so that a comparison isolates
//! the shadow data structure.
//!
//! Every spoke gets a binary tree over its texels (padded to a power of two). A node stores the largest
//! front versine and the smallest back versine of its texels. A camera ray of versine `q` is shadowed at
//! texel `j` iff `q > f_j`, and between `f_j` and `b_j` it is inside a solid, which the camera cannot see
//! (the slack of Section 3.4). So over a node the ray may be taken as lit when `q <= min b` (every texel
//! lights it or hides it) and as shadowed when `q > max f`. The descent starts at the leaf under the ray's
//! start, climbs while the node above is still decided, jumps to that node's end and integrates each lit
//! span with the same tail difference as the segment walk. Padding texels decide nothing (`max f = −∞`,
//! `min b = +∞`), and a lit texel has `f = b = +∞`.

use rayon::prelude::*;

use glam::Vec3;

use super::radial_map::RadialShadowMap;
use super::walk::{LitRanges, Value, Walk};
use super::{SpokeDataKind, SpokeStructure};
use crate::gpu::minmax_tree::{MinMaxTreeConfig, MinMaxTreePass};
use crate::gpu::spoke_data::{SpokeDataPass, SpokePassContext};
use crate::gpu::traffic::FrameCounts;
use crate::gpu::wgsl::Piece;
use crate::settings::RenderSettings;
use crate::stats::PixelCounts;

/// The `minmax` method's [`SpokeData::Trees`](crate::method::SpokeData::Trees): a min-max tree per spoke,
/// built here on the CPU and by [`crate::gpu::minmax_tree`] on the GPU, descended by [`walk_tree`].
pub struct TreeData;

/// [`TreeData`]'s one instance ([`crate::method::SpokeData::kind`]).
pub static TREE_DATA: TreeData = TreeData;

impl SpokeDataKind for TreeData {
    fn build(&self, map: &RadialShadowMap, _settings: &RenderSettings) -> Box<dyn SpokeStructure> {
        Box::new(MinMaxTrees::build(map))
    }

    fn gpu_pass(&self, gpu: &SpokePassContext) -> anyhow::Result<Box<dyn SpokeDataPass>> {
        let config = MinMaxTreeConfig { spokes: gpu.settings.spokes, steps: gpu.settings.steps };
        Ok(Box::new(MinMaxTreePass::new(gpu.device, gpu.cache, gpu.queue, config)?))
    }

    fn largest_buffer(&self, settings: &RenderSettings) -> (&'static str, u64) {
        ("the min-max trees", MinMaxTreeConfig { spokes: settings.spokes, steps: settings.steps }.bytes())
    }

    /// Every tree, every frame.
    fn bytes_written(&self, settings: &RenderSettings, lights: u64, _counts: &FrameCounts) -> u64 {
        lights * MinMaxTreeConfig { spokes: settings.spokes, steps: settings.steps }.bytes()
    }

    fn add_reads(&self, counts: &mut PixelCounts, reads: u64) {
        counts.tree_nodes += reads;
    }

    fn wgsl_pieces(&self) -> &'static [&'static Piece] {
        crate::gpu::minmax_tree::PIECES
    }
}

impl SpokeStructure for MinMaxTrees {
    fn walk(
        &self,
        map: &RadialShadowMap,
        i: u32,
        u0: f32,
        u1: f32,
        q: f32,
        _settings: &RenderSettings,
        boundary: &mut dyn FnMut(f32) -> Vec3,
    ) -> Option<Walk<Vec3>> {
        let (front, back) = map.row(i);
        Some(walk_tree(front, back, self.tree(i), self.leaves, u0, u1, q, boundary))
    }
}

/// The trees of all spokes. Leaves are the radial map's texels; the nodes above them are stored here.
pub struct MinMaxTrees {
    pub spokes: u32,
    pub steps: u32,
    /// Leaves per tree: `steps` rounded up to a power of two.
    pub leaves: u32,
    /// `[max front, min back]` of levels 1 ..= log2(leaves) of every spoke, `leaves − 1` nodes a spoke;
    /// level `l` starts at [`level_offset`]`(leaves, l)`.
    pub nodes: Vec<[f32; 2]>,
}

/// Where level `l >= 1` of a tree with `leaves` leaves starts among its `leaves − 1` stored nodes (levels
/// 1, 2, … follow each other, halving).
/// WGSL twin: `level_offset` in tree_layout.wgsl.
pub fn level_offset(leaves: u32, level: u32) -> u32 {
    leaves - (leaves >> (level - 1))
}

/// A leaf of the padded tree: the texel's `[front, back]`, or nothing decided past the spoke's end.
/// WGSL twin: `leaf` in minmax_tree.wgsl.
fn leaf(front: &[f32], back: &[f32], j: usize) -> [f32; 2] {
    if j < front.len() {
        [front[j], back[j]]
    } else {
        [f32::NEG_INFINITY, f32::INFINITY]
    }
}

impl MinMaxTrees {
    pub fn build(map: &RadialShadowMap) -> Self {
        let leaves = map.steps.next_power_of_two();
        let per_spoke = (leaves - 1) as usize;
        let mut nodes = vec![[0.0f32; 2]; map.spokes as usize * per_spoke];
        if per_spoke > 0 {
            nodes.par_chunks_mut(per_spoke).enumerate().for_each(|(i, tree)| {
                let (front, back) = map.row(i as u32);
                build_tree(front, back, leaves, tree);
            });
        }
        Self { spokes: map.spokes, steps: map.steps, leaves, nodes }
    }

    /// The stored nodes of spoke `i`.
    pub fn tree(&self, i: u32) -> &[[f32; 2]] {
        let per_spoke = (self.leaves - 1) as usize;
        &self.nodes[i as usize * per_spoke..(i as usize + 1) * per_spoke]
    }
}

/// Fills `tree` (levels 1 ..= log2(leaves)) from a spoke's texels.
pub fn build_tree(front: &[f32], back: &[f32], leaves: u32, tree: &mut [[f32; 2]]) {
    let combine = |a: [f32; 2], b: [f32; 2]| [a[0].max(b[0]), a[1].min(b[1])];
    let mut level = 1;
    while (leaves >> level) > 0 {
        // Level 1 combines leaves, which are not stored; only higher levels read the level below.
        let offset = level_offset(leaves, level) as usize;
        let below = if level > 1 { level_offset(leaves, level - 1) as usize } else { 0 };
        for k in 0..(leaves >> level) as usize {
            tree[offset + k] = if level == 1 {
                combine(leaf(front, back, 2 * k), leaf(front, back, 2 * k + 1))
            } else {
                combine(tree[below + 2 * k], tree[below + 2 * k + 1])
            };
        }
        level += 1;
    }
}

/// Whether a node of `[max front, min back]` lets a ray of versine `q` be taken as lit (`Some(true)`), as
/// shadowed (`Some(false)`), or neither. Where both would do (every texel hides the ray), the ray keeps
/// its state `lit`, which saves a boundary.
/// WGSL twin: `node_decides` in tree_walk.wgsl.
pub fn node_decides(node: [f32; 2], q: f32, lit: bool) -> Option<bool> {
    match (q <= node[1], q > node[0]) {
        (true, true) => Some(lit),
        (true, false) => Some(true),
        (false, true) => Some(false),
        (false, false) => None,
    }
}

/// Descends the tree of one spoke (`front`, `back`: its texels; `tree`: its stored nodes) over `[u0, u1]`
/// (`u0 <= u1`) for a ray of versine `q`. The first texel extends below 0 and the last above 1, as the
/// first and last segments do. `reads` counts the nodes visited, leaves included. Its arguments
/// mirror its WGSL twin's.
/// WGSL twin: `walk_tree` in tree_walk.wgsl.
#[allow(clippy::too_many_arguments)]
pub fn walk_tree<V: Value>(
    front: &[f32],
    back: &[f32],
    tree: &[[f32; 2]],
    leaves: u32,
    u0: f32,
    u1: f32,
    q: f32,
    mut boundary: impl FnMut(f32) -> V,
) -> Walk<V> {
    let steps = front.len();
    let mut reads = 0u32;
    let mut ranges = LitRanges::new(&mut boundary);
    let mut p = u0;
    if steps > 0 {
        // The texel under p, tracked as an index (recomputing it from p could round back a texel).
        let mut j = ((u0 * steps as f32).floor().max(0.0) as usize).min(steps - 1);
        loop {
            reads += 1;
            let mut lit = node_decides(leaf(front, back, j), q, ranges.lit).expect("a texel always decides");
            // Climb while the node above is decided; it then decides everything up to its end.
            let mut level = 0u32;
            while (leaves >> (level + 1)) > 0 {
                let index = (j >> (level + 1)) as u32;
                reads += 1;
                let node = tree[(level_offset(leaves, level + 1) + index) as usize];
                match node_decides(node, q, ranges.lit) {
                    Some(state) => {
                        lit = state;
                        level += 1;
                    }
                    None => break,
                }
            }
            ranges.set(p, lit);
            let end_texel = ((j >> level) + 1) << level;
            if end_texel >= steps {
                break; // the last texel extends past 1
            }
            let end = end_texel as f32 / steps as f32;
            if end >= u1 {
                break;
            }
            p = end;
            j = end_texel;
        }
    }
    ranges.set(u1, false);
    Walk { value: ranges.value, reads }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;
    use crate::settings::SegmentShape;
    use crate::spokes::segments::{build_spoke_segments, Segment};
    use crate::spokes::walk::walk_segments;

    /// Random runs of occluders (with slack up to `slack`) and lit gaps.
    fn random_row(rng: &mut SplitMix64, steps: usize, slack: f32) -> (Vec<f32>, Vec<f32>) {
        let mut front = vec![f32::INFINITY; steps];
        let mut back = front.clone();
        let mut j = 0;
        while j < steps {
            let len = 1 + (rng.next_u64() % 16) as usize;
            if rng.next_f32() < 0.6 {
                let base = rng.range(0.0, 0.5);
                for k in j..(j + len).min(steps) {
                    front[k] = base + rng.range(0.0, 0.05);
                    back[k] = front[k] + rng.range(0.0, slack);
                }
            }
            j += len;
        }
        (front, back)
    }

    /// The tree of one row: its leaf count and stored nodes.
    fn tree_of(front: &[f32], back: &[f32]) -> (u32, Vec<[f32; 2]>) {
        let leaves = (front.len() as u32).next_power_of_two();
        let mut tree = vec![[0.0; 2]; (leaves - 1) as usize];
        build_tree(front, back, leaves, &mut tree);
        (leaves, tree)
    }

    #[test]
    fn nodes_hold_the_extremes_of_their_texels() {
        let mut rng = SplitMix64::new(3);
        let (front, back) = random_row(&mut rng, 100, 0.2);
        let leaves = 128;
        let mut tree = vec![[0.0; 2]; 127];
        build_tree(&front, &back, leaves, &mut tree);
        for level in 1..=7u32 {
            for k in 0..(leaves >> level) as usize {
                let texels = (k << level)..((k + 1) << level).min(100);
                let max_front = texels.clone().map(|j| front[j]).fold(f32::NEG_INFINITY, f32::max);
                let min_back = texels.map(|j| back[j]).fold(f32::INFINITY, f32::min);
                assert_eq!(
                    tree[(level_offset(leaves, level) as usize) + k],
                    [max_front, min_back],
                    "level {level} node {k}"
                );
            }
        }
    }

    /// Without slack the descent finds the lit ranges of the constant segments' walk (both answer as the
    /// texels do and change state only at texel edges) on random spokes and ranges.
    #[test]
    fn descent_matches_the_segment_walk() {
        let mut rng = SplitMix64::new(11);
        for trial in 0..400 {
            let steps = 1 + (rng.next_u64() % 300) as usize;
            let (front, back) = random_row(&mut rng, steps, 0.0);
            let (leaves, tree) = tree_of(&front, &back);
            let mut segments = vec![Segment::EMPTY; steps];
            let (n, _) = build_spoke_segments(&front, &back, SegmentShape::Constant, &mut segments);
            let segments = &segments[..n as usize];
            let u0 = rng.range(-0.2, 1.1);
            let u1 = u0 + rng.range(0.0, 0.7);
            let q = rng.range(0.0, 0.6);
            let tree_walk = walk_tree(&front, &back, &tree, leaves, u0, u1, q, |u| u * u + 0.3 * u);
            let segment_walk = walk_segments(segments, false, u0, u1, q, |u| u * u + 0.3 * u);
            assert!(
                (tree_walk.value - segment_walk.value).abs() <= 1e-5,
                "trial {trial}: {tree_walk:?} vs {segment_walk:?} (steps {steps}, [{u0}, {u1}], q {q})"
            );
            // The descent reads at most a leaf and a climb per decided span.
            assert!(tree_walk.reads >= 1 && tree_walk.reads <= (steps as u32 + 1) * (leaves.trailing_zeros() + 1));
        }
    }

    /// With slack, the lit length lies between that of the texels that surely light the ray (`q <= f`) and
    /// that of the texels that may (`q <= b`: lit, or hidden inside a solid).
    #[test]
    fn descent_lights_what_the_texels_light() {
        let mut rng = SplitMix64::new(12);
        for trial in 0..400 {
            let steps = 1 + (rng.next_u64() % 300) as usize;
            let (front, back) = random_row(&mut rng, steps, 0.2);
            let (leaves, tree) = tree_of(&front, &back);
            let (u0, u1) = (0.0, 1.0);
            let q = rng.range(0.0, 0.6);
            let lit = walk_tree(&front, &back, &tree, leaves, u0, u1, q, |u| -u).value;
            let measure = |f: &dyn Fn(usize) -> bool| (0..steps).filter(|&j| f(j)).count() as f32 / steps as f32;
            let (surely, maybe) = (measure(&|j| q <= front[j]), measure(&|j| q <= back[j]));
            assert!(lit >= surely - 1e-5 && lit <= maybe + 1e-5, "trial {trial}: {lit} not in [{surely}, {maybe}]");
        }
    }

    #[test]
    fn a_lit_spoke_is_one_climb() {
        let (front, back) = (vec![f32::INFINITY; 1024], vec![f32::INFINITY; 1024]);
        let mut tree = vec![[0.0; 2]; 1023];
        build_tree(&front, &back, 1024, &mut tree);
        let w = walk_tree(&front, &back, &tree, 1024, 0.0, 1.0, 0.3, |u| -u);
        assert_eq!(w.value, 1.0);
        assert_eq!(w.reads, 11, "the leaf and its ten ancestors");
    }
}
