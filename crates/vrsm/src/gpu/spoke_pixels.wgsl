// spoke_pixels.wgsl — the spoke methods' per-pixel pass (gpu/spoke_inscatter.rs): each pixel's ray walks
// its spoke (inscatter() of spoke_inscatter.wgsl); the rays that must be marched are appended to
// `march_list`, one global atomic per workgroup, and the walks' shadow reads are counted in `stats`.

// Count the segments read (the statistics); off where nobody reads them (the viewer).
override COUNT_STATS: bool = true;

// shadow reads of the walks (segments or tree nodes)
@group(2) @binding(0) var<storage, read_write> stats: array<atomic<u32>, 1>;

// Per-workgroup statistics, added to the global counter once per workgroup (not once per pixel).
var<workgroup> group_reads: atomic<u32>;
// The workgroup's pixels to march, appended to the list with one global atomic per workgroup.
var<workgroup> group_marched: atomic<u32>;
var<workgroup> group_first: u32;

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(local_invocation_index) local: u32) {
    if (local == 0u) {
        atomicStore(&group_reads, 0u);
        atomicStore(&group_marched, 0u);
    }
    workgroupBarrier();
    var slot = NO_SLOT;
    if (gid.x < frame.width && gid.y < frame.height) {
        let r = primary_ray(frame, pixel_ray(frame, gid.xy), textureLoad(t_hit_map, vec2<i32>(gid.xy), 0).r);
        let p = inscatter(r);
        if (p.fell_back) {
            slot = atomicAdd(&group_marched, 1u);
        } else {
            store_inscatter(vec2<i32>(gid.xy), p.value * frame.light_intensity);
        }
        if (COUNT_STATS) {
            atomicAdd(&group_reads, p.reads);
        }
    }
    workgroupBarrier();
    if (local == 0u) {
        let marched = atomicLoad(&group_marched);
        if (marched > 0u) {
            group_first = atomicAdd(&march_list.count, marched);
            let groups = list_workgroups(group_first + marched);
            atomicMax(&march_list.groups[0], groups.x);
            atomicMax(&march_list.groups[1], groups.y);
            atomicMax(&march_list.groups[2], groups.z);
        }
        if (COUNT_STATS) {
            atomicAdd(&stats[0], atomicLoad(&group_reads));
        }
    }
    workgroupBarrier();
    if (slot != NO_SLOT) {
        march_list.pixels[group_first + slot] = gid.x | (gid.y << 16u);
    }
}
