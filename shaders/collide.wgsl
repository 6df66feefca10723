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

// Candidates per iteration of the contact loop, 1 or 4: with 4 their position loads issue back to
// back, one wait for four (the sums keep their order, so the result is the same bits).
override BATCH: u32 = 1u;
// Whether a thread loads the bounds of all its rows before the first contact (independent loads
// in flight together) instead of row by row.
override PREFETCH: bool = false;
// Whether the neighbour cells a contact cannot reach are skipped: with cells one diameter wide,
// the contact sphere around a particle misses on average 6.4 of its 27 cells (the far parts of the
// 12 edge and 8 corner cells), whose particles cost a load and a test each and add exactly zero.
override CULL: bool = false;

// A particle's cell and where it lies in it (0..1 per axis, in cells), and how far its contacts
// reach (squared, in cells, with a margin for the rounding of positions into cells).
struct Home {
    c: vec3<i32>,
    u: vec3<f32>,
    reach2: f32,
}

fn home(p: vec3<f32>) -> Home {
    let s = (p - params.world_min) * params.inv_cell_size;
    let f = floor(s);
    // 1e-6 of the box in cells is ~8 ulp of the largest cell coordinate.
    let extent = (params.world_max - params.world_min) * params.inv_cell_size;
    let reach = 2.0 * params.particle_radius * params.inv_cell_size + 1e-4
        + 1e-6 * max(extent.x, max(extent.y, extent.z));
    return Home(vec3<i32>(f), s - f, reach * reach);
}

// Whether the neighbour cell at offset o (each -1, 0 or 1) is within the contact reach: the
// squared distance from the particle to that cell's box.
fn reaches(h: Home, o: vec3<i32>) -> bool {
    if (!CULL) {
        return true;
    }
    let zero = vec3<i32>(0);
    let e = select(vec3<f32>(0.0), h.u, o < zero) + select(vec3<f32>(0.0), 1.0 - h.u, o > zero);
    return dot(e, e) < h.reach2;
}


fn collide_index(gid: vec3<u32>, nwg: vec3<u32>) -> u32 {
    return gid.x + gid.y * nwg.x * WG_COLLIDE;
}

// Whether a thread first lists its contacts (the cheap distance test over all candidates) and then
// computes their forces in a loop of its own: in a warp the contact branch runs whenever one lane
// touches, which with ~8 contacts among ~30 candidates is nearly every candidate; listed, the
// force loop runs as often as the lane with the most contacts. Same sums in the same order.
// LIST is the list's capacity (0: no list; at most 16): a full list is added up early, in order.
override LIST: u32 = 0u;
var<private> listed: array<u32, 16>;
var<private> num_listed: u32;

// Adds the contacts with particles first..last to *f (the particle itself is among them: its zero
// distance gives no force).
fn range_force(first: u32, last: u32, p: vec3<f32>, v: vec3<f32>, f: ptr<function, vec3<f32>>) {
    var j = first;
    if (BATCH == 4u) {
        for (; j + 4u <= last; j += 4u) {
            let q0 = pos[j].xyz;
            let q1 = pos[j + 1u].xyz;
            let q2 = pos[j + 2u].xyz;
            let q3 = pos[j + 3u].xyz;
            contact(p, v, q0, j, f);
            contact(p, v, q1, j + 1u, f);
            contact(p, v, q2, j + 2u, f);
            contact(p, v, q3, j + 3u, f);
        }
    }
    for (; j < last; j++) {
        contact(p, v, pos[j].xyz, j, f);
    }
}

// The contact with particle j at q, if they touch: its force added to *f, or j listed. Its
// velocity is read only for a contact: most candidates are not touching.
fn contact(p: vec3<f32>, v: vec3<f32>, q: vec3<f32>, j: u32, f: ptr<function, vec3<f32>>) {
    let rel = q - p;
    let cd = 2.0 * params.particle_radius;
    if (dot(rel, rel) < cd * cd) {
        if (LIST > 0u) {
            if (num_listed >= LIST) {
                add_listed(p, v, f);
            }
            listed[num_listed] = j;
            num_listed++;
        } else {
            *f += collide_spheres(p, q, v, vel[j].xyz, params.particle_radius, params.particle_radius,
                                  params.attraction);
        }
    }
}

// Adds the forces of the listed contacts to *f, in the order listed, and empties the list.
fn add_listed(p: vec3<f32>, v: vec3<f32>, f: ptr<function, vec3<f32>>) {
    for (var k = 0u; k < num_listed; k++) {
        let j = listed[k];
        *f += collide_spheres(p, pos[j].xyz, v, vel[j].xyz, params.particle_radius,
                              params.particle_radius, params.attraction);
    }
    num_listed = 0u;
}

fn finish(i: u32, p: vec3<f32>, v: vec3<f32>, f: vec3<f32>) -> vec3<f32> {
    let fc = collide_spheres(p, params.collider_center, v, params.collider_velocity,
                             params.particle_radius, params.collider_radius, 0.0);
    let b = integrate_body(p, v + params.dt * (f + fc));
    pos_out[i] = vec4<f32>(b.p, 0.0);
    vel_out[i] = vec4<f32>(b.v, 0.0);
    return b.p;
}

// Whether row (y, z) of the neighbourhood of cell c is one range: in linear order the 3 cells
// x-1, x, x+1 are adjacent in sorted order unless the row wraps.
fn row_is_range(c: vec3<i32>) -> bool {
    return params.cell_order == 0u && c.x >= 1 && c.x + 1 < i32(params.grid_size.x);
}

// That range: the particles of cells x-1 .. x+1 of row (y, z), without an end cell out of reach
// (empty when the whole row is).
fn row_range(h: Home, y: i32, z: i32) -> vec2<u32> {
    if (!reaches(h, vec3<i32>(0, y, z))) {
        return vec2<u32>(0u);
    }
    let first = cell_hash(h.c + vec3<i32>(-1, y, z));
    let lo = first + select(1u, 0u, reaches(h, vec3<i32>(-1, y, z)));
    let hi = first + select(2u, 3u, reaches(h, vec3<i32>(1, y, z)));
    return vec2<u32>(cell_start[lo], cell_start[hi]);
}

// Adds the contacts with the cells x-1, x, x+1 of row (y, z) of the neighbourhood that are within
// reach to *f.
fn row_force(h: Home, y: i32, z: i32, p: vec3<f32>, v: vec3<f32>, f: ptr<function, vec3<f32>>) {
    if (row_is_range(h.c)) {
        let b = row_range(h, y, z);
        range_force(b.x, b.y, p, v, f);
        return;
    }
    for (var x = -1; x <= 1; x++) {
        if (reaches(h, vec3<i32>(x, y, z))) {
            let c = cell_hash(h.c + vec3<i32>(x, y, z));
            range_force(cell_start[c], cell_start[c + 1u], p, v, f);
        }
    }
}

// Contacts with part `part` of `parts` (1, 3 or 9) equal parts of the 9 rows (z, then y), summed
// in candidate order.
fn part_force(h: Home, part: u32, parts: u32, p: vec3<f32>, v: vec3<f32>) -> vec3<f32> {
    let rows = 9u / parts;
    var f = vec3<f32>(0.0);
    if (PREFETCH && rows > 1u && row_is_range(h.c)) {
        var bounds: array<vec2<u32>, 9>;
        for (var k = 0u; k < rows; k++) {
            let r = part * rows + k;
            bounds[k] = row_range(h, i32(r % 3u) - 1, i32(r / 3u) - 1);
        }
        for (var k = 0u; k < rows; k++) {
            range_force(bounds[k].x, bounds[k].y, p, v, &f);
        }
    } else {
        for (var r = part * rows; r < (part + 1u) * rows; r++) {
            row_force(h, i32(r % 3u) - 1, i32(r / 3u) - 1, p, v, &f);
        }
    }
    if (LIST > 0u) {
        add_listed(p, v, &f);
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

@compute @workgroup_size(WG_COLLIDE)
fn collide_sorted(@builtin(global_invocation_id) gid: vec3<u32>,
                  @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = collide_index(gid, nwg);
    if (i >= params.num_particles) {
        return;
    }
    let p = pos[i].xyz;
    let v = vel[i].xyz;
    finish_sorted(i, p, v, part_force(home(p), 0u, 1u, p, v));
}

// The same with `parts` threads per particle, each summing a part of the neighbourhood, added up
// in workgroup memory: more threads in flight and shorter chains of dependent loads, for counts
// too small to fill the GPU.
var<workgroup> part_sums: array<vec3<f32>, 256>;

// Whether a split collide's threads are part-major (thread = part * per_group + slot: the lanes
// of a warp take neighbouring particles at the same part of their neighbourhoods, whose row
// ranges lie side by side in memory, and the finishing threads are the first per_group) instead
// of particle-major (thread = slot * parts + part). The same sums in the same order either way.
override PART_MAJOR: bool = false;

// Where part `part` of the particle in slot `slot` sums (its thread and its part_sums entry).
fn part_thread(slot: u32, part: u32, parts: u32, per_group: u32) -> u32 {
    return select(slot * parts + part, part * per_group + slot, PART_MAJOR);
}

fn collide_split(lid: u32, wid: vec3<u32>, nwg: vec3<u32>, parts: u32, per_group: u32) {
    let slot = select(lid / parts, lid % per_group, PART_MAJOR);
    let part = select(lid % parts, lid / per_group, PART_MAJOR);
    let i = (wid.x + wid.y * nwg.x) * per_group + slot;
    let valid = part < parts && slot < per_group && i < params.num_particles;
    var p = vec3<f32>(0.0);
    var v = vec3<f32>(0.0);
    var f = vec3<f32>(0.0);
    if (valid) {
        p = pos[i].xyz;
        v = vel[i].xyz;
        f = part_force(home(p), part, parts, p, v);
    }
    part_sums[lid] = f;
    workgroupBarrier();
    if (valid && part == 0u) {
        var total = vec3<f32>(0.0);
        for (var k = 0u; k < parts; k++) {
            total += part_sums[part_thread(slot, k, parts, per_group)];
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
    let at = home(p);
    let m = params.max_per_cell;
    var f = vec3<f32>(0.0);
    for (var z = -1; z <= 1; z++) {
        for (var y = -1; y <= 1; y++) {
            for (var x = -1; x <= 1; x++) {
                if (!reaches(at, vec3<i32>(x, y, z))) {
                    continue;
                }
                let h = cell_hash(at.c + vec3<i32>(x, y, z));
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
