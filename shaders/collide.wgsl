// Stage collide (+ integrate): DEM contacts over the 27 neighbour cells plus the collider sphere,
// then the Euler step of the particle with its new velocity. Reads pos/vel, writes pos_out/vel_out
// (never in place: neighbours still read pos/vel). Two grids: sorted (cell i spans
// cell_start[i] .. cell_start[i + 1]) or the atomic grid's slots.
// Rust: src/stages/collide.rs. CPU twins: src/cpu/collide.rs, then src/cpu/integrate.rs.

// Collide runs small workgroups: more of them to spread over the multiprocessors at small counts.
const WG_COLLIDE: u32 = 64u;

@group(0) @binding(1) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> vel: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> counts: array<u32>;
@group(0) @binding(4) var<storage, read> cell_start: array<u32>;
@group(0) @binding(5) var<storage, read> slots: array<u32>;
@group(0) @binding(6) var<storage, read_write> pos_out: array<vec4<f32>>;
@group(0) @binding(7) var<storage, read_write> vel_out: array<vec4<f32>>;
// Sorted grid only: the next step's count + rank (the hash stage fused into collide), and the
// scan's block offsets.
@group(0) @binding(8) var<storage, read_write> next_counts: array<atomic<u32>>;
@group(0) @binding(9) var<storage, read_write> next_hashes: array<u32>;
@group(0) @binding(10) var<storage, read_write> next_ranks: array<u32>;
@group(0) @binding(11) var<storage, read> block_offsets: array<u32>;

// Absolute start of cell h.
fn cell_begin(h: u32) -> u32 {
    return cell_start[h] + block_offsets[h / SCAN_BLOCK];
}

fn collide_index(gid: vec3<u32>, nwg: vec3<u32>) -> u32 {
    return gid.x + gid.y * nwg.x * WG_COLLIDE;
}

// Contacts with particles first..last (the particle itself is among them: its zero distance
// gives no force).
fn range_force(first: u32, last: u32, p: vec3<f32>, v: vec3<f32>) -> vec3<f32> {
    var f = vec3<f32>(0.0);
    for (var j = first; j < last; j++) {
        f += collide_spheres(p, pos[j].xyz, v, vel[j].xyz, params.particle_radius,
                             params.particle_radius, params.attraction);
    }
    return f;
}

fn finish(i: u32, p: vec3<f32>, v: vec3<f32>, f: vec3<f32>) -> vec3<f32> {
    let fc = collide_spheres(p, params.collider_center, v, params.collider_velocity,
                             params.particle_radius, params.collider_radius, 0.0);
    let b = integrate_body(p, v + params.dt * (f + fc));
    pos_out[i] = vec4<f32>(b.p, 0.0);
    vel_out[i] = vec4<f32>(b.v, 0.0);
    return b.p;
}

// Contacts with the 9 cells of the neighbourhood's slab z (-1, 0, 1). Linear order: the cells
// x-1, x, x+1 of a row are adjacent in sorted order unless the row wraps, so each row is one range.
fn slab_force(c: vec3<i32>, z: i32, p: vec3<f32>, v: vec3<f32>) -> vec3<f32> {
    var f = vec3<f32>(0.0);
    let rows = params.cell_order == 0u && c.x >= 1 && c.x + 1 < i32(params.grid_size.x);
    for (var y = -1; y <= 1; y++) {
        if (rows) {
            let h = cell_hash(c + vec3<i32>(-1, y, z));
            f += range_force(cell_begin(h), cell_begin(h + 3u), p, v);
        } else {
            for (var x = -1; x <= 1; x++) {
                let h = cell_hash(c + vec3<i32>(x, y, z));
                f += range_force(cell_begin(h), cell_begin(h + 1u), p, v);
            }
        }
    }
    return f;
}

@compute @workgroup_size(WG_COLLIDE)
fn collide_sorted(@builtin(global_invocation_id) gid: vec3<u32>,
                  @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = collide_index(gid, nwg);
    if (i >= params.num_particles) {
        return;
    }
    let p = pos[i].xyz;
    let v = vel[i].xyz;
    let c = cell_coord(p);
    var f = vec3<f32>(0.0);
    for (var z = -1; z <= 1; z++) {
        f += slab_force(c, z, p, v);
    }
    // The next step's hash stage: this particle stays at index i.
    let h = cell_hash(cell_coord(finish(i, p, v, f)));
    next_hashes[i] = h;
    next_ranks[i] = atomicAdd(&next_counts[h], 1u);
}

// The same with three threads per particle, one for each z slab of the neighbourhood, summed in
// workgroup memory: three times the threads in flight, for counts too small to fill the GPU.
const SPLIT_PARTICLES: u32 = 64u;
var<workgroup> slab_sums: array<vec3<f32>, 192>;

@compute @workgroup_size(192)
fn collide_sorted_split(@builtin(local_invocation_index) lid: u32,
                        @builtin(workgroup_id) wid: vec3<u32>,
                        @builtin(num_workgroups) nwg: vec3<u32>) {
    let slot = lid / 3u;
    let i = (wid.x + wid.y * nwg.x) * SPLIT_PARTICLES + slot;
    let valid = i < params.num_particles;
    var p = vec3<f32>(0.0);
    var v = vec3<f32>(0.0);
    var f = vec3<f32>(0.0);
    if (valid) {
        p = pos[i].xyz;
        v = vel[i].xyz;
        f = slab_force(cell_coord(p), i32(lid % 3u) - 1, p, v);
    }
    slab_sums[lid] = f;
    workgroupBarrier();
    if (valid && lid % 3u == 0u) {
        let total = slab_sums[lid] + slab_sums[lid + 1u] + slab_sums[lid + 2u];
        let h = cell_hash(cell_coord(finish(i, p, v, total)));
        next_hashes[i] = h;
        next_ranks[i] = atomicAdd(&next_counts[h], 1u);
    }
}

@compute @workgroup_size(WG_COLLIDE)
fn collide_slots(@builtin(global_invocation_id) gid: vec3<u32>,
                 @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = collide_index(gid, nwg);
    if (i >= params.num_particles) {
        return;
    }
    let p = pos[i].xyz;
    let v = vel[i].xyz;
    let c = cell_coord(p);
    let m = params.max_per_cell;
    var f = vec3<f32>(0.0);
    for (var z = -1; z <= 1; z++) {
        for (var y = -1; y <= 1; y++) {
            for (var x = -1; x <= 1; x++) {
                let h = cell_hash(c + vec3<i32>(x, y, z));
                let k_end = min(counts[h], m);
                for (var k = 0u; k < k_end; k++) {
                    let j = slots[h * m + k];
                    f += collide_spheres(p, pos[j].xyz, v, vel[j].xyz, params.particle_radius,
                                         params.particle_radius, params.attraction);
                }
            }
        }
    }
    finish(i, p, v, f);
}
