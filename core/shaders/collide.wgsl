// Stage collide (+ integrate): DEM contacts over the 27 neighbour cells plus the collider spheres,
// then the Euler step of the particle with its new velocity. Reads pos/vel, writes pos_out/vel_out
// (never in place: neighbours still read pos/vel), each particle's id carried in pos.w. Two
// grids: sorted (cell i spans cell_start[i] .. cell_start[i + 1]) or the atomic grid's slots.
// The sorted collide also does the next step's hash stage (count + rank), so a sorted step is
// scan, reorder, collide.
// Rust: core/src/stages/collide.rs. CPU twins: core/src/cpu/collide.rs, then core/src/cpu/integrate.rs.

// Threads per workgroup of the one-thread-per-particle collides (64 unless the Rust side asks
// otherwise): small workgroups spread over more multiprocessors at small counts.
override WG_COLLIDE: u32 = 64u;

// Whether range_force first marks the touching candidates of up to 32 at a time in a bit mask,
// then computes the marked contacts: a warp then runs the contact code as often as its lane with
// the most contacts in the chunk, not at nearly every candidate. The same sum in the same order
// either way; the Rust side turns it on for the one-thread collide (measured faster there).
override CONTACT_MASK: bool = false;

@group(0) @binding(1) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> vel: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> counts: array<u32>;
@group(0) @binding(4) var<storage, read> cell_start: array<u32>;
@group(0) @binding(5) var<storage, read> slots: array<u32>;
@group(0) @binding(6) var<storage, read_write> pos_out: array<vec4<f32>>;
@group(0) @binding(7) var<storage, read_write> vel_out: array<vec4<f32>>;
// Sorted grid only: the next step's count + block total (the rank goes into vel_out's w).
@group(0) @binding(8) var<storage, read_write> next_counts: array<atomic<u32>>;
@group(0) @binding(11) var<storage, read_write> next_block_totals: array<atomic<u32>>;
// The collider spheres, and the broad-phase table: per cell its first entry (cells + 1
// starts), then the entries (sphere indices). Mirror: bodies::Bodies.
@group(0) @binding(12) var<storage, read> spheres: array<Collider>;
@group(0) @binding(13) var<storage, read> broad: array<u32>;

fn collide_index(gid: vec3<u32>, nwg: vec3<u32>) -> u32 {
    return gid.x + gid.y * nwg.x * WG_COLLIDE;
}

// The contact of the particle at p (velocity v) with particle j.
fn contact_force(j: u32, p: vec3<f32>, v: vec3<f32>) -> vec3<f32> {
    return collide_spheres(p, pos[j].xyz, v, vel[j].xyz, params.particle_radius, params.particle_radius,
                           params.attraction);
}

// The touching candidates among particles first..last (at most 32) of the particle at p (itself
// excluded: distance zero): bit j - first for candidate j.
fn mark(first: u32, last: u32, p: vec3<f32>) -> u32 {
    let cd = 2.0 * params.particle_radius;
    let cd2 = cd * cd;
    var mask = 0u;
    for (var j = first; j < last; j++) {
        let rel = pos[j].xyz - p;
        let d2 = dot(rel, rel);
        if (d2 < cd2 && d2 > 0.0) {
            mask |= 1u << (j - first);
        }
    }
    return mask;
}

// Adds the contacts with particles first..last to *f (the particle itself is among them: its zero
// distance gives no force). A neighbour's velocity is read only for a contact: most candidates
// are not touching. One running sum in candidate order.
fn range_force(first: u32, last: u32, p: vec3<f32>, v: vec3<f32>, f: ptr<function, vec3<f32>>) {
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
    let cd = 2.0 * params.particle_radius;
    for (var j = first; j < last; j++) {
        let rel = pos[j].xyz - p;
        if (dot(rel, rel) < cd * cd) {
            *f += contact_force(j, p, v);
        }
    }
}

// Whether the cells x-1, x, x+1 of each row of wrapped cell c's neighbourhood are one range of
// the sorted particles: the rows do not wrap.
fn rows_contiguous(c: vec3<i32>) -> bool {
    return c.x >= 1 && c.x + 1 < i32(params.grid_size.x);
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

// Contacts with part `part` of `parts` (1, 3 or 9) equal parts of the 9 rows (z, then y), summed
// in candidate order.
fn part_force(c: vec3<i32>, part: u32, parts: u32, p: vec3<f32>, v: vec3<f32>) -> vec3<f32> {
    let rows = 9u / parts;
    var f = vec3<f32>(0.0);
    for (var r = part * rows; r < (part + 1u) * rows; r++) {
        row_force(c, i32(r % 3u) - 1, i32(r / 3u) - 1, p, v, &f);
    }
    return f;
}

// The velocity of sphere s's surface at the point towards a particle at p (its centre's, with
// no root taken, when its body does not turn: every candidate sphere of every particle asks).
// Twin: cpu::collide::velocity_towards.
fn velocity_towards(s: Collider, p: vec3<f32>) -> vec3<f32> {
    if (all(s.spin == vec3<f32>(0.0))) {
        return s.velocity;
    }
    return surface_velocity(s, arm_towards(s, p));
}

// The colliders' acceleration of the particle at p (velocity v): the spheres its broad-phase
// cell lists, in sphere order (CPU twin cpu::collide::collider_force), each met at the point of
// its surface towards the particle (whose velocity its body's spin adds to).
fn collider_force(p: vec3<f32>, v: vec3<f32>) -> vec3<f32> {
    var f = vec3<f32>(0.0);
    let h = broad_cell(p);
    let cells = params.broad_size.x * params.broad_size.y * params.broad_size.z;
    if (h >= cells) {
        return f;
    }
    for (var k = broad[h]; k < broad[h + 1u]; k++) {
        let c = spheres[broad[k]];
        f += collide_spheres(p, c.center, v, velocity_towards(c, p), params.particle_radius, c.radius, 0.0);
    }
    return f;
}

// The particle after the step: the contacts' acceleration `f` plus the colliders', then the
// Euler step.
fn advance(p: vec3<f32>, v: vec3<f32>, f: vec3<f32>) -> Body {
    return integrate_body(p, v + params.dt * (f + collider_force(p, v)));
}

// The next step's block totals are counted in workgroup memory first, for the BLOCK_WINDOW
// blocks from the one before the workgroup's first particle's: sorted particles move little
// in a step, so nearly all of a workgroup's land there, and one atomic per block and workgroup
// replaces one per particle on the same few addresses (at 4M on an H100 the per-particle
// atomics took 520 us a step). The others count directly.
const BLOCK_WINDOW: u32 = 4u;
var<workgroup> window_totals: array<atomic<u32>, BLOCK_WINDOW>;

// The first block of the window of the workgroup whose first particle is `first`.
fn window_base(first: u32) -> u32 {
    let h = cell_hash(cell_coord(pos[min(first, params.num_particles - 1u)].xyz));
    return max(h / SCAN_BLOCK, 1u) - 1u;
}

// Empties the window (every thread of the workgroup calls it, before any finish_sorted).
fn window_begin(lid: u32) {
    if (lid < BLOCK_WINDOW) {
        atomicStore(&window_totals[lid], 0u);
    }
    workgroupBarrier();
}

// Adds the window to the block totals (every thread calls it, after every finish_sorted).
fn window_end(lid: u32, base: u32) {
    workgroupBarrier();
    if (lid < BLOCK_WINDOW) {
        let c = atomicLoad(&window_totals[lid]);
        if (c > 0u) {
            atomicAdd(&next_block_totals[base + lid], c);
        }
    }
}

// The end of the sorted collide: the Euler step, then the next step's hash stage (this particle
// stays at index i), its block counted in the window from `base`; `id` is pos[i].w.
fn finish_sorted(i: u32, p: vec3<f32>, v: vec3<f32>, f: vec3<f32>, id: f32, base: u32) {
    let b = advance(p, v, f);
    let h = cell_hash(cell_coord(b.p));
    let rank = atomicAdd(&next_counts[h], 1u);
    let k = h / SCAN_BLOCK - base;
    if (k < BLOCK_WINDOW) {
        atomicAdd(&window_totals[k], 1u);
    } else {
        atomicAdd(&next_block_totals[h / SCAN_BLOCK], 1u);
    }
    pos_out[i] = vec4<f32>(b.p, id);
    vel_out[i] = vec4<f32>(b.v, tag(rank));
}

// One thread per particle.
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
// row ranges lie side by side in memory (rows collide 17% faster at 65,536 than particle-major
// lanes), and the finishing threads are the first per_group.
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

// The atomic grid: the 27 cells' slots, one thread per particle.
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
                    f += contact_force(slots[h * m + k], p, v);
                }
            }
        }
    }
    let b = advance(p, v, f);
    pos_out[i] = vec4<f32>(b.p, p4.w);
    vel_out[i] = vec4<f32>(b.v, 0.0);
}
