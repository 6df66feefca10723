// Stage hash: clear the cell counters, then hash each particle into its cell and build the grid:
// count + rank (counting sort) or fixed slots (atomic grid).
// Rust: core/src/stages/hash.rs. CPU twin: core/src/cpu/hash.rs.

@group(0) @binding(1) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read_write> counts: array<atomic<u32>>;
// Counting sort: the rank goes into the velocity's w (see common.wgsl's state layout).
@group(0) @binding(4) var<storage, read_write> vel: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read_write> slots: array<u32>;
@group(0) @binding(6) var<storage, read_write> overflow: atomic<u32>;
// Counting sort: particles per block of SCAN_BLOCK cells, the scan's reduction (scan.wgsl).
@group(0) @binding(7) var<storage, read_write> block_totals: array<atomic<u32>>;

// Zero every cell counter, block total and the overflow counter.
@compute @workgroup_size(WG)
fn clear_cells(@builtin(global_invocation_id) gid: vec3<u32>,
               @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = flat_index(gid, nwg);
    if (i < params.num_cells) {
        atomicStore(&counts[i], 0u);
    }
    if (i < arrayLength(&block_totals)) {
        atomicStore(&block_totals[i], 0u);
    }
    if (i == 0u) {
        atomicStore(&overflow, 0u);
    }
}

// Counting sort, pass 1: each particle's rank within its cell (reorder computes the hash again).
@compute @workgroup_size(WG)
fn hash_count(@builtin(global_invocation_id) gid: vec3<u32>,
              @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = flat_index(gid, nwg);
    if (i >= params.num_particles) {
        return;
    }
    let h = cell_hash(cell_coord(pos[i].xyz));
    vel[i].w = tag(atomicAdd(&counts[h], 1u));
    atomicAdd(&block_totals[h / SCAN_BLOCK], 1u);
}

// Atomic grid: take the next slot of the cell; a full cell counts an overflow, writes nothing.
@compute @workgroup_size(WG)
fn hash_slots(@builtin(global_invocation_id) gid: vec3<u32>,
              @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = flat_index(gid, nwg);
    if (i >= params.num_particles) {
        return;
    }
    let h = cell_hash(cell_coord(pos[i].xyz));
    let r = atomicAdd(&counts[h], 1u);
    if (r < params.max_per_cell) {
        slots[h * params.max_per_cell + r] = i;
    } else {
        atomicAdd(&overflow, 1u);
    }
}
