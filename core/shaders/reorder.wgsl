// Stage reorder: the counting sort's scatter. Each particle moves to cell_start[hash] + rank,
// carrying its position (w: its id) and velocity (w: the rank; common.wgsl's tag): the state
// ends in cell order. The hash is computed again from the position (the same bits as the stage
// that ranked it: the same position, uniforms and function), which costs less than storing it
// there and loading it here. The cell's first particle (rank 0) also zeroes the cell's counter for the next step
// (every non-empty cell has one; the scan has read the counts already, and collide uses
// cell_start[h + 1] as the end), so no pass clears all cells, and one plain store per cell
// replaces an atomic store per particle; the first threads zero the block totals (the dispatch
// covers max(particles, blocks) threads).
// Rust: core/src/stages/reorder.rs. CPU twin: core/src/cpu/reorder.rs.

@group(0) @binding(3) var<storage, read> cell_start: array<u32>;
@group(0) @binding(4) var<storage, read> pos_in: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read> vel_in: array<vec4<f32>>;
@group(0) @binding(7) var<storage, read_write> pos_out: array<vec4<f32>>;
@group(0) @binding(8) var<storage, read_write> vel_out: array<vec4<f32>>;
@group(0) @binding(10) var<storage, read_write> counts: array<u32>;
@group(0) @binding(11) var<storage, read_write> block_totals: array<u32>;

@compute @workgroup_size(WG)
fn reorder(@builtin(global_invocation_id) gid: vec3<u32>,
           @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = flat_index(gid, nwg);
    if (i < arrayLength(&block_totals)) {
        block_totals[i] = 0u;
    }
    if (i >= params.num_particles) {
        return;
    }
    let p = pos_in[i];
    let v = vel_in[i];
    let h = cell_hash(cell_coord(p.xyz));
    let rank = untag(v.w);
    let dst = cell_start[h] + rank;
    pos_out[dst] = p;
    vel_out[dst] = v;
    if (rank == 0u) {
        counts[h] = 0u;
    }
}
