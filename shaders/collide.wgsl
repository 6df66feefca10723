// Stage collide (+ integrate): DEM contacts over the 27 neighbour cells plus the collider sphere,
// then the Euler step of the particle with its new velocity. Reads pos/vel, writes pos_out/vel_out
// (never in place: neighbours still read pos/vel). Two grids: sorted (cell i spans
// cell_start[i] .. cell_start[i + 1]) or the atomic grid's slots.
// Rust: src/stages/collide.rs. CPU twins: src/cpu/collide.rs, then src/cpu/integrate.rs.

// Threads per workgroup of the one-thread-per-particle collides, a pipeline constant (64 unless
// the Rust side asks otherwise): small workgroups spread over more multiprocessors at small counts.
override WG_COLLIDE: u32 = 64u;
// Whether the sorted collide also does the next step's hash stage (count + rank); when false the
// hash stage runs on its own each step.
override NEXT_HASH: bool = true;

@group(0) @binding(1) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> vel: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> counts: array<u32>;
@group(0) @binding(4) var<storage, read> cell_start: array<u32>;
@group(0) @binding(5) var<storage, read> slots: array<u32>;
@group(0) @binding(6) var<storage, read_write> pos_out: array<vec4<f32>>;
@group(0) @binding(7) var<storage, read_write> vel_out: array<vec4<f32>>;
// Sorted grid only: the next step's count + rank + block total (the hash stage fused into
// collide).
@group(0) @binding(8) var<storage, read_write> next_counts: array<atomic<u32>>;
@group(0) @binding(9) var<storage, read_write> next_hashes: array<u32>;
@group(0) @binding(10) var<storage, read_write> next_ranks: array<u32>;
@group(0) @binding(11) var<storage, read_write> next_block_totals: array<atomic<u32>>;

// The neighbour tile of the sorted collide in linear order (0: none). A workgroup's particles
// span cells a..b in the sorted order, so the 9 neighbour rows (dy, dz) of all of them lie in the
// cells a-1..b+1 shifted by dy*gx + dz*gx*gy: the workgroup copies the positions of those 9
// ranges, up to TILE particles each, into workgroup memory once, coalesced, and a row range
// that lies inside its copy is read from there instead of from `pos` (any other range, e.g.
// one that wraps, from `pos`: the result is the same either way).
override TILE: u32 = 0u;
// Test hook: false skips the ranges outside the tile, so a test can see what the tile covers.
override TILE_FALLBACK: bool = true;
// (Named: naga 30 cannot specialise an unnamed override-expression array size.)
override TILE_SLOTS: u32 = 9u * TILE + 1u;
var<workgroup> tile: array<vec4<f32>, TILE_SLOTS>;
// Row r = (dz + 1) * 3 + (dy + 1) of the tile: first particle, number held.
var<workgroup> tile_rows: array<vec2<u32>, 9>;


fn collide_index(gid: vec3<u32>, nwg: vec3<u32>) -> u32 {
    return gid.x + gid.y * nwg.x * WG_COLLIDE;
}

// Fills the tile for the workgroup's particles first..first+count (see TILE); every thread of
// the workgroup calls it (it has barriers).
fn load_tile(lid: u32, threads: u32, first: u32, count: u32) {
    if (lid < 9u) {
        var row = vec2<u32>(0u);
        if (params.cell_order == 0u && count > 0u) {
            let a = i32(cell_hash(cell_coord(pos[first].xyz)));
            let b = i32(cell_hash(cell_coord(pos[first + count - 1u].xyz)));
            let gx = i32(params.grid_size.x);
            let shift = (i32(lid % 3u) - 1) * gx + (i32(lid / 3u) - 1) * gx * i32(params.grid_size.y);
            let cells = i32(params.num_cells);
            let s = cell_start[clamp(a + shift - 1, 0, cells)];
            let e = cell_start[clamp(b + shift + 2, 0, cells)];
            row = vec2<u32>(s, min(e - s, TILE));
        }
        tile_rows[lid] = row;
    }
    workgroupBarrier();
    for (var r = 0u; r < 9u; r++) {
        let row = tile_rows[r];
        for (var t = lid; t < row.y; t += threads) {
            tile[r * TILE + t] = pos[row.x + t];
        }
    }
    workgroupBarrier();
}

// Contacts with particles first..last of neighbour row r (the particle itself is among them: its
// zero distance gives no force).
fn range_force(first: u32, last: u32, r: u32, p: vec3<f32>, v: vec3<f32>) -> vec3<f32> {
    var f = vec3<f32>(0.0);
    let cd = 2.0 * params.particle_radius;
    if (TILE > 0u) {
        let row = tile_rows[r];
        if (first >= row.x && last <= row.x + row.y) {
            let base = r * TILE - row.x;
            for (var j = first; j < last; j++) {
                let q = tile[base + j].xyz;
                let rel = q - p;
                if (dot(rel, rel) < cd * cd) {
                    f += collide_spheres(p, q, v, vel[j].xyz, params.particle_radius,
                                         params.particle_radius, params.attraction);
                }
            }
            return f;
        }
        if (!TILE_FALLBACK) {
            return f;
        }
    }
    for (var j = first; j < last; j++) {
        // The neighbour's velocity is read only for a contact: most candidates are not touching.
        let q = pos[j].xyz;
        let rel = q - p;
        if (dot(rel, rel) < cd * cd) {
            f += collide_spheres(p, q, v, vel[j].xyz, params.particle_radius, params.particle_radius,
                                 params.attraction);
        }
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

// Contacts with the 3 cells x-1, x, x+1 of row (y, z) of the neighbourhood. Linear order: they
// are adjacent in sorted order unless the row wraps, so the row is one range.
fn row_force(c: vec3<i32>, y: i32, z: i32, p: vec3<f32>, v: vec3<f32>) -> vec3<f32> {
    let r = u32((z + 1) * 3 + y + 1);
    if (params.cell_order == 0u && c.x >= 1 && c.x + 1 < i32(params.grid_size.x)) {
        let h = cell_hash(c + vec3<i32>(-1, y, z));
        return range_force(cell_start[h], cell_start[h + 3u], r, p, v);
    }
    var f = vec3<f32>(0.0);
    for (var x = -1; x <= 1; x++) {
        let h = cell_hash(c + vec3<i32>(x, y, z));
        f += range_force(cell_start[h], cell_start[h + 1u], r, p, v);
    }
    return f;
}

// Contacts with part `part` of `parts` (1, 3 or 9) equal parts of the 9 rows (z, then y).
fn part_force(c: vec3<i32>, part: u32, parts: u32, p: vec3<f32>, v: vec3<f32>) -> vec3<f32> {
    let rows = 9u / parts;
    var f = vec3<f32>(0.0);
    for (var r = part * rows; r < (part + 1u) * rows; r++) {
        f += row_force(c, i32(r % 3u) - 1, i32(r / 3u) - 1, p, v);
    }
    return f;
}

// The end of the sorted collide: the Euler step, then the next step's hash stage (this particle
// stays at index i).
fn finish_sorted(i: u32, p: vec3<f32>, v: vec3<f32>, f: vec3<f32>) {
    let q = finish(i, p, v, f);
    if (NEXT_HASH) {
        let h = cell_hash(cell_coord(q));
        next_hashes[i] = h;
        next_ranks[i] = atomicAdd(&next_counts[h], 1u);
        atomicAdd(&next_block_totals[h / SCAN_BLOCK], 1u);
    }
}

// The particles of workgroup `wid` with `per_group` particles each: first, count.
fn group_particles(wid: vec3<u32>, nwg: vec3<u32>, per_group: u32) -> vec2<u32> {
    let first = (wid.x + wid.y * nwg.x) * per_group;
    return vec2<u32>(first, min(per_group, max(params.num_particles, first) - first));
}

@compute @workgroup_size(WG_COLLIDE)
fn collide_sorted(@builtin(local_invocation_index) lid: u32,
                  @builtin(workgroup_id) wid: vec3<u32>,
                  @builtin(num_workgroups) nwg: vec3<u32>) {
    let g = group_particles(wid, nwg, WG_COLLIDE);
    if (TILE > 0u) {
        load_tile(lid, WG_COLLIDE, g.x, g.y);
    }
    if (lid >= g.y) {
        return;
    }
    let i = g.x + lid;
    let p = pos[i].xyz;
    let v = vel[i].xyz;
    finish_sorted(i, p, v, part_force(cell_coord(p), 0u, 1u, p, v));
}

// The same with `parts` threads per particle, each summing a part of the neighbourhood, added up
// in workgroup memory: more threads in flight and shorter chains of dependent loads, for counts
// too small to fill the GPU.
var<workgroup> part_sums: array<vec3<f32>, 256>;

fn collide_split(lid: u32, wid: vec3<u32>, nwg: vec3<u32>, parts: u32, per_group: u32) {
    let g = group_particles(wid, nwg, per_group);
    if (TILE > 0u) {
        load_tile(lid, parts * per_group, g.x, g.y);
    }
    let slot = lid / parts;
    let i = g.x + slot;
    let valid = slot < g.y;
    var p = vec3<f32>(0.0);
    var v = vec3<f32>(0.0);
    var f = vec3<f32>(0.0);
    if (valid) {
        p = pos[i].xyz;
        v = vel[i].xyz;
        f = part_force(cell_coord(p), lid % parts, parts, p, v);
    }
    part_sums[lid] = f;
    workgroupBarrier();
    if (valid && lid % parts == 0u) {
        var total = vec3<f32>(0.0);
        for (var k = 0u; k < parts; k++) {
            total += part_sums[lid + k];
        }
        finish_sorted(i, p, v, total);
    }
}

// Three threads per particle, one per z slab: 64 particles per workgroup.
@compute @workgroup_size(192)
fn collide_slabs(@builtin(local_invocation_index) lid: u32,
                 @builtin(workgroup_id) wid: vec3<u32>,
                 @builtin(num_workgroups) nwg: vec3<u32>) {
    collide_split(lid, wid, nwg, 3u, 64u);
}

// Nine threads per particle, one per row: 28 particles per workgroup.
@compute @workgroup_size(252)
fn collide_rows(@builtin(local_invocation_index) lid: u32,
                @builtin(workgroup_id) wid: vec3<u32>,
                @builtin(num_workgroups) nwg: vec3<u32>) {
    collide_split(lid, wid, nwg, 9u, 28u);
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
