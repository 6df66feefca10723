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

fn collide_index(gid: vec3<u32>, nwg: vec3<u32>) -> u32 {
    return gid.x + gid.y * nwg.x * WG_COLLIDE;
}

// How range_force goes through its candidates (the Rust side's `ContactLoop`; BENCHMARKS.md,
// seventh and ninth rounds). 0: one loop, the contact code in its branch, which a warp runs
// whenever one of its lanes touches. 1: marks the touching candidates of up to 32 at a time in a
// bit mask, then computes the marked contacts: a warp runs the contact code as often as its lane
// with the most contacts in the chunk. 2: lists the touching candidates of all the rows in
// workgroup memory, then computes them two at a time: a warp runs the contact code as often as
// its lane with the most contacts in its whole neighbourhood, with two contacts' loads in
// flight. 3: the list, the candidates read two at a time. The same sums in the same order,
// whichever.
override CONTACTS: u32 = 0u;

// The contact list: slot k of the thread at k * list_stride + list_thread; a thread that fills
// its LIST_SLOTS / list_stride slots computes them before it goes on.
const LIST_SLOTS: u32 = 1024u;
var<workgroup> contact_list: array<u32, LIST_SLOTS>;
var<private> list_thread: u32;
var<private> list_stride: u32;
var<private> list_len: u32;

fn contact(p: vec3<f32>, v: vec3<f32>, q: vec3<f32>, w: vec3<f32>) -> vec3<f32> {
    return collide_spheres(p, q, v, w, params.particle_radius, params.particle_radius, params.attraction);
}

// Adds the listed contacts to *f, in list order, and empties the list.
fn list_flush(p: vec3<f32>, v: vec3<f32>, f: ptr<function, vec3<f32>>) {
    var k = 0u;
    for (; k + 1u < list_len; k += 2u) {
        let a = contact_list[k * list_stride + list_thread];
        let b = contact_list[(k + 1u) * list_stride + list_thread];
        let qa = pos[a].xyz;
        let qb = pos[b].xyz;
        let wa = vel[a].xyz;
        let wb = vel[b].xyz;
        *f += contact(p, v, qa, wa);
        *f += contact(p, v, qb, wb);
    }
    if (k < list_len) {
        let a = contact_list[k * list_stride + list_thread];
        *f += contact(p, v, pos[a].xyz, vel[a].xyz);
    }
    list_len = 0u;
}

// Lists candidate j at squared distance d2 if it touches (computing the list first when full).
fn list_push(j: u32, d2: f32, p: vec3<f32>, v: vec3<f32>, f: ptr<function, vec3<f32>>) {
    let cd = 2.0 * params.particle_radius;
    if (d2 < cd * cd && d2 > 0.0) {
        if (list_len == LIST_SLOTS / list_stride) {
            list_flush(p, v, f);
        }
        contact_list[list_len * list_stride + list_thread] = j;
        list_len += 1u;
    }
}

// Adds the contacts with particles first..last to *f (the particle itself is among them: its zero
// distance gives no force), or lists them (CONTACTS 2, 3). A neighbour's velocity is read only for a
// contact: most candidates are not touching.
fn range_force(first: u32, last: u32, p: vec3<f32>, v: vec3<f32>, f: ptr<function, vec3<f32>>) {
    let cd = 2.0 * params.particle_radius;
    if (CONTACTS >= 2u) {
        var j = first;
        if (CONTACTS == 3u) {
            for (; j + 1u < last; j += 2u) {
                let ra = pos[j].xyz - p;
                let rb = pos[j + 1u].xyz - p;
                list_push(j, dot(ra, ra), p, v, f);
                list_push(j + 1u, dot(rb, rb), p, v, f);
            }
        }
        for (; j < last; j++) {
            let rel = pos[j].xyz - p;
            list_push(j, dot(rel, rel), p, v, f);
        }
        return;
    }
    if (CONTACTS == 1u) {
        for (var base = first; base < last; base += 32u) {
            var mask = 0u;
            for (var j = base; j < min(last, base + 32u); j++) {
                let rel = pos[j].xyz - p;
                let d2 = dot(rel, rel);
                if (d2 < cd * cd && d2 > 0.0) {
                    mask |= 1u << (j - base);
                }
            }
            while (mask != 0u) {
                let j = base + firstTrailingBit(mask);
                mask &= mask - 1u;
                *f += contact(p, v, pos[j].xyz, vel[j].xyz);
            }
        }
        return;
    }
    for (var j = first; j < last; j++) {
        let q = pos[j].xyz;
        let rel = q - p;
        if (dot(rel, rel) < cd * cd) {
            *f += contact(p, v, q, vel[j].xyz);
        }
    }
}

fn finish(i: u32, p: vec3<f32>, v: vec3<f32>, f: vec3<f32>) -> vec3<f32> {
    let fc = collide_spheres(p, params.collider_center, v, params.collider_velocity,
                             params.particle_radius, params.collider_radius, 0.0);
    let b = integrate_body(p, v + params.dt * (f + fc));
    pos_out[i] = vec4<f32>(b.p, 0.0);
    vel_out[i] = vec4<f32>(b.v, 0.0);
    return b.p;
}

// Adds the contacts with the cells x-1, x, x+1 of row (y, z) of the neighbourhood of cell c to
// *f. In linear order the three cells are one range of the sorted particles unless the row wraps.
fn row_force(c: vec3<i32>, y: i32, z: i32, p: vec3<f32>, v: vec3<f32>, f: ptr<function, vec3<f32>>) {
    if (params.cell_order == 0u && c.x >= 1 && c.x + 1 < i32(params.grid_size.x)) {
        let first = cell_hash(c + vec3<i32>(-1, y, z));
        range_force(cell_start[first], cell_start[first + 3u], p, v, f);
        return;
    }
    for (var x = -1; x <= 1; x++) {
        let h = cell_hash(c + vec3<i32>(x, y, z));
        range_force(cell_start[h], cell_start[h + 1u], p, v, f);
    }
}

// Contacts with part `part` of `parts` (1, 3 or 9) equal parts of the 9 rows (z, then y), summed
// in candidate order (the caller has set list_thread and list_stride).
fn part_force(c: vec3<i32>, part: u32, parts: u32, p: vec3<f32>, v: vec3<f32>) -> vec3<f32> {
    let rows = 9u / parts;
    var f = vec3<f32>(0.0);
    list_len = 0u;
    for (var r = part * rows; r < (part + 1u) * rows; r++) {
        row_force(c, i32(r % 3u) - 1, i32(r / 3u) - 1, p, v, &f);
    }
    if (CONTACTS >= 2u) {
        list_flush(p, v, &f);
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
                  @builtin(local_invocation_index) lid: u32,
                  @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = collide_index(gid, nwg);
    if (i >= params.num_particles) {
        return;
    }
    list_thread = lid;
    list_stride = WG_COLLIDE;
    let p = pos[i].xyz;
    let v = vel[i].xyz;
    finish_sorted(i, p, v, part_force(cell_coord(p), 0u, 1u, p, v));
}

// The same with `parts` threads per particle, each summing a part of the neighbourhood, added up
// in workgroup memory: more threads in flight and shorter chains of dependent loads, for counts
// too small to fill the GPU. The threads are part-major (thread = part * per_group + slot): the
// lanes of a warp take neighbouring particles at the same part of their neighbourhoods, whose
// row ranges lie side by side in memory, and the finishing threads are the first per_group
// (BENCHMARKS.md, sixth round: rows collide -17% at 65,536 against particle-major lanes).
var<workgroup> part_sums: array<vec3<f32>, 256>;

fn collide_split(lid: u32, wid: vec3<u32>, nwg: vec3<u32>, parts: u32, per_group: u32) {
    let slot = lid % per_group;
    let part = lid / per_group;
    let i = (wid.x + wid.y * nwg.x) * per_group + slot;
    let valid = part < parts && i < params.num_particles;
    list_thread = lid;
    list_stride = parts * per_group;
    var p = vec3<f32>(0.0);
    var v = vec3<f32>(0.0);
    var f = vec3<f32>(0.0);
    if (valid) {
        p = pos[i].xyz;
        v = vel[i].xyz;
        f = part_force(cell_coord(p), part, parts, p, v);
    }
    part_sums[lid] = f;
    workgroupBarrier();
    if (valid && part == 0u) {
        var total = vec3<f32>(0.0);
        for (var k = 0u; k < parts; k++) {
            total += part_sums[k * per_group + slot];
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
                    f += contact(p, v, pos[j].xyz, vel[j].xyz);
                }
            }
        }
    }
    finish(i, p, v, f);
}
