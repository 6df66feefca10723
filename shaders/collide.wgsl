// Stage collide (+ integrate): DEM contacts over the 27 neighbour cells plus the collider sphere,
// then the Euler step of the particle with its new velocity. Reads pos/vel, writes pos_out/vel_out
// (never in place: neighbours still read pos/vel), each particle's id carried in pos.w. Two
// grids: sorted (cell i spans cell_start[i] .. cell_start[i + 1]) or the atomic grid's slots.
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
// Sorted grid only: the next step's count + block total (the hash stage fused into collide; the
// rank goes into vel_out's w).
@group(0) @binding(8) var<storage, read_write> next_counts: array<atomic<u32>>;
@group(0) @binding(11) var<storage, read_write> next_block_totals: array<atomic<u32>>;

fn collide_index(gid: vec3<u32>, nwg: vec3<u32>) -> u32 {
    return gid.x + gid.y * nwg.x * WG_COLLIDE;
}

// Whether range_force first marks the touching candidates of up to 32 at a time in a bit mask,
// then computes the marked contacts (BENCHMARKS.md, seventh round): a warp then runs the contact
// code as often as its lane with the most contacts in the chunk, not at nearly every candidate.
override CONTACT_MASK: bool = false;

// Adds the contacts with particles first..last to *f (the particle itself is among them: its zero
// distance gives no force). A neighbour's velocity is read only for a contact: most candidates
// are not touching. One running sum in candidate order (the same with or without the mask).
fn range_force(first: u32, last: u32, p: vec3<f32>, v: vec3<f32>, f: ptr<function, vec3<f32>>) {
    let cd = 2.0 * params.particle_radius;
    if (CONTACT_MASK) {
        for (var base = first; base < last; base += 32u) {
            var mask = mark(base, min(last, base + 32u), p);
            while (mask != 0u) {
                let j = base + firstTrailingBit(mask);
                mask &= mask - 1u;
                *f += contact_force(j, p, v);
            }
        }
        return;
    }
    for (var j = first; j < last; j++) {
        let q = pos[j].xyz;
        let rel = q - p;
        if (dot(rel, rel) < cd * cd) {
            *f += collide_spheres(p, q, v, vel[j].xyz, params.particle_radius, params.particle_radius,
                                  params.attraction);
        }
    }
}

// Whether mark loads four candidates before it tests them (four loads in flight per thread: the
// collide waits on its candidate loads, BENCHMARKS.md ninth round); the same mask either way.
override MARK_UNROLL: bool = false;

// Whether the particle at q touches the one at p (not itself: distance zero).
fn touches(q: vec4<f32>, p: vec3<f32>, cd2: f32) -> bool {
    let rel = q.xyz - p;
    let d2 = dot(rel, rel);
    return d2 < cd2 && d2 > 0.0;
}

// The touching candidates among particles first..last (at most 32) of the particle at p (itself
// excluded): bit j - first for candidate j.
fn mark(first: u32, last: u32, p: vec3<f32>) -> u32 {
    let cd = 2.0 * params.particle_radius;
    let cd2 = cd * cd;
    var mask = 0u;
    var j = first;
    if (MARK_UNROLL) {
        for (; j + 4u <= last; j += 4u) {
            let a = pos[j];
            let b = pos[j + 1u];
            let c = pos[j + 2u];
            let d = pos[j + 3u];
            let k = j - first;
            mask |= (select(0u, 1u, touches(a, p, cd2)) | select(0u, 2u, touches(b, p, cd2)) |
                     select(0u, 4u, touches(c, p, cd2)) | select(0u, 8u, touches(d, p, cd2))) << k;
        }
    }
    for (; j < last; j++) {
        if (touches(pos[j], p, cd2)) {
            mask |= 1u << (j - first);
        }
    }
    return mask;
}

// The particle after the step: the contacts' acceleration `f` plus the collider's, then the
// Euler step.
fn advance(p: vec3<f32>, v: vec3<f32>, f: vec3<f32>) -> Body {
    let fc = collide_spheres(p, params.collider_center, v, params.collider_velocity,
                             params.particle_radius, params.collider_radius, 0.0);
    return integrate_body(p, v + params.dt * (f + fc));
}

// Adds the contacts with the cells x-1, x, x+1 of row (y, z) of the neighbourhood of wrapped
// cell c to *f.
fn row_force(c: vec3<i32>, y: i32, z: i32, p: vec3<f32>, v: vec3<f32>, f: ptr<function, vec3<f32>>) {
    if (rows_contiguous(c)) {
        let first = near_hash(c, vec3<i32>(-1, y, z));
        range_force(cell_start[first], cell_start[first + 3u], p, v, f);
        return;
    }
    for (var x = -1; x <= 1; x++) {
        let h = near_hash(c, vec3<i32>(x, y, z));
        range_force(cell_start[h], cell_start[h + 1u], p, v, f);
    }
}

// How far the marked contacts wait (needs the contact mask; the same sum in the same order):
// 0 computed after each row's test, as in range_force; 1 after a z slab's three rows are tested
// (slab_force); 2 after all nine rows are (hood_force; the one-thread collide). A warp then runs
// the contact code as often as its lane with the most contacts in the slab or neighbourhood,
// not the sum over the rows of each row's most (BENCHMARKS.md, tenth round).
override CONTACT_DEFER: u32 = 0u;

// The touching candidates of one row, marked: candidate first + k touches when bit k is set.
struct RowMask {
    first: u32,
    mask: u32,
}

// The marks of a z slab's three rows, y = -1, 0, 1.
struct Slab {
    a: RowMask,
    b: RowMask,
    d: RowMask,
}

// Whether the cells x-1, x, x+1 of each row of wrapped cell c's neighbourhood are one range of
// the sorted particles: linear order, and the rows do not wrap.
fn rows_contiguous(c: vec3<i32>) -> bool {
    return params.cell_order == 0u && c.x >= 1 && c.x + 1 < i32(params.grid_size.x);
}

// When row (y, z) of wrapped cell c's neighbourhood is one range of at most 32 candidates, marks
// them into *m and returns true; otherwise does nothing and returns false.
fn row_mask(c: vec3<i32>, y: i32, z: i32, p: vec3<f32>, m: ptr<function, RowMask>) -> bool {
    if (!rows_contiguous(c)) {
        return false;
    }
    let h = near_hash(c, vec3<i32>(-1, y, z));
    let first = cell_start[h];
    let last = cell_start[h + 3u];
    if (last - first > 32u) {
        return false;
    }
    *m = RowMask(first, mark(first, last, p));
    return true;
}

// The first marked contact of *s (rows in order) into *j, its mark cleared; false if none is left.
fn next_contact(s: ptr<function, Slab>, j: ptr<function, u32>) -> bool {
    let a = (*s).a;
    if (a.mask != 0u) {
        *j = a.first + firstTrailingBit(a.mask);
        (*s).a.mask = a.mask & (a.mask - 1u);
        return true;
    }
    let b = (*s).b;
    if (b.mask != 0u) {
        *j = b.first + firstTrailingBit(b.mask);
        (*s).b.mask = b.mask & (b.mask - 1u);
        return true;
    }
    let d = (*s).d;
    if (d.mask != 0u) {
        *j = d.first + firstTrailingBit(d.mask);
        (*s).d.mask = d.mask & (d.mask - 1u);
        return true;
    }
    return false;
}

fn contact_force(j: u32, p: vec3<f32>, v: vec3<f32>) -> vec3<f32> {
    return collide_spheres(p, pos[j].xyz, v, vel[j].xyz, params.particle_radius, params.particle_radius,
                           params.attraction);
}

// Adds the marked contacts of s0, s1, s2 (in that order) to *f, clearing the marks: one loop,
// each lane taking its next contact from the first row with one left.
fn flush(s0: ptr<function, Slab>, s1: ptr<function, Slab>, s2: ptr<function, Slab>, p: vec3<f32>, v: vec3<f32>,
         f: ptr<function, vec3<f32>>) {
    loop {
        var j = 0u;
        if (!next_contact(s0, &j)) {
            if (!next_contact(s1, &j)) {
                if (!next_contact(s2, &j)) {
                    break;
                }
            }
        }
        *f += contact_force(j, p, v);
    }
}

// No marks.
fn no_slab() -> Slab {
    return Slab(RowMask(0u, 0u), RowMask(0u, 0u), RowMask(0u, 0u));
}

// Adds the marked contacts of rows a, b, d (in that order) to *f.
fn flush_rows(a: RowMask, b: RowMask, d: RowMask, p: vec3<f32>, v: vec3<f32>, f: ptr<function, vec3<f32>>) {
    var s = Slab(a, b, d);
    var none0 = no_slab();
    var none1 = no_slab();
    flush(&s, &none0, &none1, p, v, f);
}

// Contacts with the three rows of z slab z, deferred to the slab's end; a row that is not one
// short range (wrapped, Morton order, over 32 candidates) is done at once, after the rows before
// it. (The rows are in their own variables: naga 30's SPIR-V writer panicked on an earlier form
// that passed pointers to a struct's members to row_mask.)
fn slab_force(c: vec3<i32>, z: i32, p: vec3<f32>, v: vec3<f32>, f: ptr<function, vec3<f32>>) {
    let none = RowMask(0u, 0u);
    var a = none;
    var b = none;
    var d = none;
    if (!row_mask(c, -1, z, p, &a)) {
        row_force(c, -1, z, p, v, f);
    }
    if (!row_mask(c, 0, z, p, &b)) {
        flush_rows(a, none, none, p, v, f);
        a = none;
        row_force(c, 0, z, p, v, f);
    }
    if (!row_mask(c, 1, z, p, &d)) {
        flush_rows(a, b, none, p, v, f);
        a = none;
        b = none;
        row_force(c, 1, z, p, v, f);
    }
    flush_rows(a, b, d, p, v, f);
}

// Marks z slab z's three rows into *s when each is one short range; else leaves *s empty.
fn slab_mask(c: vec3<i32>, z: i32, p: vec3<f32>, s: ptr<function, Slab>) -> bool {
    var a = RowMask(0u, 0u);
    var b = a;
    var d = a;
    if (!row_mask(c, -1, z, p, &a)) {
        return false;
    }
    if (!row_mask(c, 0, z, p, &b)) {
        return false;
    }
    if (!row_mask(c, 1, z, p, &d)) {
        return false;
    }
    *s = Slab(a, b, d);
    return true;
}

// Contacts with all nine rows, deferred to the end; a slab with a row that is not one short range
// is done as slab_force does, after the slabs before it.
fn hood_force(c: vec3<i32>, p: vec3<f32>, v: vec3<f32>) -> vec3<f32> {
    var f = vec3<f32>(0.0);
    var s0 = no_slab();
    var s1 = no_slab();
    var s2 = no_slab();
    if (!slab_mask(c, -1, p, &s0)) {
        slab_force(c, -1, p, v, &f);
    }
    if (!slab_mask(c, 0, p, &s1)) {
        flush(&s0, &s1, &s2, p, v, &f);
        slab_force(c, 0, p, v, &f);
    }
    if (!slab_mask(c, 1, p, &s2)) {
        flush(&s0, &s1, &s2, p, v, &f);
        slab_force(c, 1, p, v, &f);
    }
    flush(&s0, &s1, &s2, p, v, &f);
    return f;
}

// Contacts with part `part` of `parts` (1, 3 or 9) equal parts of the 9 rows (z, then y), summed
// in candidate order.
fn part_force(c: vec3<i32>, part: u32, parts: u32, p: vec3<f32>, v: vec3<f32>) -> vec3<f32> {
    let rows = 9u / parts;
    var f = vec3<f32>(0.0);
    if (CONTACT_DEFER == 2u && rows == 9u) {
        return hood_force(c, p, v);
    }
    if (CONTACT_DEFER >= 1u && rows >= 3u) {
        for (var z = part * rows / 3u; z < (part + 1u) * rows / 3u; z++) {
            slab_force(c, i32(z) - 1, p, v, &f);
        }
        return f;
    }
    for (var r = part * rows; r < (part + 1u) * rows; r++) {
        row_force(c, i32(r % 3u) - 1, i32(r / 3u) - 1, p, v, &f);
    }
    return f;
}

// The next step's block totals are counted in workgroup memory first, for the BLOCK_WINDOW
// blocks from the one before the workgroup's first particle's: sorted particles move little
// in a step, so nearly all of a workgroup's land there, and one atomic per block and workgroup
// replaces one per particle on the same few addresses (BENCHMARKS.md, ninth round: the hash
// stage's atomics took 520 us at 4M on an H100). The others count directly.
const BLOCK_WINDOW: u32 = 4u;
var<workgroup> window_totals: array<atomic<u32>, BLOCK_WINDOW>;

// The first block of the window of the workgroup whose first particle is `first`.
fn window_base(first: u32) -> u32 {
    let h = cell_hash(cell_coord(pos[min(first, params.num_particles - 1u)].xyz));
    return max(h / SCAN_BLOCK, 1u) - 1u;
}

// Empties the window (every thread of the workgroup calls it, before any finish_sorted).
fn window_begin(lid: u32) {
    if (NEXT_HASH) {
        if (lid < BLOCK_WINDOW) {
            atomicStore(&window_totals[lid], 0u);
        }
        workgroupBarrier();
    }
}

// Adds the window to the block totals (every thread calls it, after every finish_sorted).
fn window_end(lid: u32, base: u32) {
    if (NEXT_HASH) {
        workgroupBarrier();
        if (lid < BLOCK_WINDOW) {
            let c = atomicLoad(&window_totals[lid]);
            if (c > 0u) {
                atomicAdd(&next_block_totals[base + lid], c);
            }
        }
    }
}

// The end of the sorted collide: the Euler step, then the next step's hash stage (this particle
// stays at index i), its block counted in the window from `base`; `id` is pos[i].w.
fn finish_sorted(i: u32, p: vec3<f32>, v: vec3<f32>, f: vec3<f32>, id: f32, base: u32) {
    let b = advance(p, v, f);
    var rank = 0u;
    if (NEXT_HASH) {
        let h = cell_hash(cell_coord(b.p));
        rank = atomicAdd(&next_counts[h], 1u);
        let k = h / SCAN_BLOCK - base;
        if (k < BLOCK_WINDOW) {
            atomicAdd(&window_totals[k], 1u);
        } else {
            atomicAdd(&next_block_totals[h / SCAN_BLOCK], 1u);
        }
    }
    pos_out[i] = vec4<f32>(b.p, id);
    vel_out[i] = vec4<f32>(b.v, tag(rank));
}

@compute @workgroup_size(WG_COLLIDE)
fn collide_sorted(@builtin(global_invocation_id) gid: vec3<u32>,
                  @builtin(local_invocation_index) lid: u32,
                  @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = collide_index(gid, nwg);
    let base = window_base(i - lid);
    window_begin(lid);
    if (i < params.num_particles) {
        let p4 = pos[i];
        let p = p4.xyz;
        let v = vel[i].xyz;
        finish_sorted(i, p, v, part_force(wrap_cell(cell_coord(p)), 0u, 1u, p, v), p4.w, base);
    }
    window_end(lid, base);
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
    let base = window_base(i - slot);
    window_begin(lid);
    var p4 = vec4<f32>(0.0);
    var p = vec3<f32>(0.0);
    var v = vec3<f32>(0.0);
    var f = vec3<f32>(0.0);
    if (valid) {
        p4 = pos[i];
        p = p4.xyz;
        v = vel[i].xyz;
        f = part_force(wrap_cell(cell_coord(p)), part, parts, p, v);
    }
    part_sums[lid] = f;
    workgroupBarrier();
    if (valid && part == 0u) {
        var total = vec3<f32>(0.0);
        for (var k = 0u; k < parts; k++) {
            total += part_sums[k * per_group + slot];
        }
        finish_sorted(i, p, v, total, p4.w, base);
    }
    window_end(lid, base);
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
    let p4 = pos[i];
    let p = p4.xyz;
    let v = vel[i].xyz;
    let c = wrap_cell(cell_coord(p));
    let m = params.max_per_cell;
    var f = vec3<f32>(0.0);
    for (var z = -1; z <= 1; z++) {
        for (var y = -1; y <= 1; y++) {
            for (var x = -1; x <= 1; x++) {
                let h = near_hash(c, vec3<i32>(x, y, z));
                let k_end = min(counts[h], m);
                for (var k = 0u; k < k_end; k++) {
                    let j = slots[h * m + k];
                    f += collide_spheres(p, pos[j].xyz, v, vel[j].xyz, params.particle_radius,
                                         params.particle_radius, params.attraction);
                }
            }
        }
    }
    let b = advance(p, v, f);
    pos_out[i] = vec4<f32>(b.p, p4.w);
    vel_out[i] = vec4<f32>(b.v, 0.0);
}
