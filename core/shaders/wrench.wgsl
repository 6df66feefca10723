// Stage wrench: the force and torque the particles exert on each collider sphere, then each
// link's sum in its own axes added, as an impulse, to its accumulator. A reduction over the
// grid cells each sphere reaches (one workgroup per sphere), not a readback of contacts; it
// reads the state the step's collide read, so each contact is the one the particle felt. On
// the sorted grid the workgroup deals the particles of the sphere's cells out evenly to its
// threads (a thread per particle, not per row of cells): the pass is latency-bound, and a
// thread walking a row read its cells' starts and particles one after another.
// Rust: core/src/stages/wrench.rs. CPU twin: core/src/cpu/wrench.rs.

@group(0) @binding(1) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> vel: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> counts: array<u32>;
@group(0) @binding(4) var<storage, read> cell_start: array<u32>;
@group(0) @binding(5) var<storage, read> slots: array<u32>;
@group(0) @binding(12) var<storage, read> spheres: array<Collider>;
@group(0) @binding(14) var<storage, read> links: array<Link>;
// Per sphere: its force and torque this step (model units: times the particle mass).
@group(0) @binding(15) var<storage, read_write> sphere_sums: array<Wrench>;
// Per link: its impulse since the host last took it.
@group(0) @binding(16) var<storage, read_write> link_acc: array<Wrench>;
// The granular laws: the spins and contact slots collide read.
@group(0) @binding(17) var<storage, read> spin: array<vec4<f32>>;
@group(0) @binding(18) var<storage, read> history: array<ContactSlot>;

const WG_WRENCH: u32 = 256u;

var<workgroup> red_f: array<vec3<f32>, WG_WRENCH>;
var<workgroup> red_t: array<vec3<f32>, WG_WRENCH>;
// The workgroup's segments of sorted particles: the first of each, and the inclusive prefix
// sum of their lengths; the count of segments of the sphere's box.
var<workgroup> seg_first: array<u32, WG_WRENCH>;
var<workgroup> seg_ends: array<u32, WG_WRENCH>;
var<workgroup> seg_count: u32;

// The cells (unwrapped, inclusive) where a particle touching sphere s can be: its reach
// clipped to the world box, at most one grid's width per axis. Twin: cpu::wrench::sphere_cells.
struct CellBox {
    lo: vec3<i32>,
    hi: vec3<i32>,
}

fn sphere_cells(s: Collider) -> CellBox {
    let r = s.radius + params.particle_radius * 1.001;
    let lo = cell_coord(clamp(s.center - vec3<f32>(r), params.world_min, params.world_max));
    let hi = cell_coord(clamp(s.center + vec3<f32>(r), params.world_min, params.world_max));
    return CellBox(lo, min(hi, lo + vec3<i32>(params.grid_size) - vec3<i32>(1)));
}

// The running sums of one thread.
struct Sums {
    f: vec3<f32>,
    t: vec3<f32>,
}

// Adds particle j's contact with sphere s (lever about o: the sphere's surface point towards
// the particle) to *acc.
fn add_contact(j: u32, s: Collider, o: vec3<f32>, acc: ptr<function, Sums>) {
    let p = pos[j].xyz;
    let d = p - s.center;
    let l2 = dot(d, d);
    let reach = s.radius + params.particle_radius;
    if (l2 < reach * reach && l2 > 0.0) {
        let arm = arm_towards(s, p);
        let a = collide_spheres(p, s.center, vel[j].xyz, surface_velocity(s, arm), params.particle_radius, s.radius, 0.0);
        let lever = s.center + arm - o;
        (*acc).f -= a;
        (*acc).t -= cross(lever, a);
    }
}

// Sums the workgroup's threads and writes sphere s's entry (every thread calls it).
fn finish_sphere(lid: u32, s: u32, acc: Sums) {
    red_f[lid] = acc.f;
    red_t[lid] = acc.t;
    for (var half = WG_WRENCH / 2u; half > 0u; half /= 2u) {
        workgroupBarrier();
        if (lid < half) {
            red_f[lid] += red_f[lid + half];
            red_t[lid] += red_t[lid + half];
        }
    }
    if (lid == 0u && s < params.num_spheres) {
        sphere_sums[s] = Wrench(red_f[0], 0.0, red_t[0], 0.0);
    }
}

// The row (y, z) offsets of a sphere's box of cells: row r of rows.
fn row_of(b: CellBox, r: u32) -> vec2<i32> {
    let ny = u32(b.hi.y - b.lo.y + 1);
    return vec2<i32>(b.lo.y + i32(r % ny), b.lo.z + i32(r / ny));
}

fn rows_in(b: CellBox) -> u32 {
    return u32(b.hi.y - b.lo.y + 1) * u32(b.hi.z - b.lo.z + 1);
}

// Whether sphere k is there (radius 0: none; the particles do not see it either).
fn sphere_there(k: u32) -> bool {
    return k < params.num_spheres && spheres[k].radius > 0.0;
}

// The sorted particles of segment q of box b: row q / 2's cells lo.x..hi.x wrapped into the
// grid are one range of the sorted state (piece 0), or two where the row wraps (piece 1 from
// x = 0). (first, last); empty past the rows.
fn segment(b: CellBox, q: u32) -> vec2<u32> {
    if (q / 2u >= rows_in(b)) {
        return vec2<u32>(0u);
    }
    let yz = row_of(b, q / 2u);
    let w = wrap_cell(vec3<i32>(b.lo.x, yz.x, yz.y));
    let nx = b.hi.x - b.lo.x + 1;
    let head = min(nx, i32(params.grid_size.x) - w.x);
    let x0 = select(w.x, 0, q % 2u == 1u);
    let len = select(head, nx - head, q % 2u == 1u);
    if (len <= 0) {
        return vec2<u32>(0u);
    }
    let h = wrapped_hash(vec3<i32>(x0, w.y, w.z));
    return vec2<u32>(cell_start[h], cell_start[h + u32(len)]);
}

// The number of segments of sphere k's box (0 where there is none), the same for the workgroup.
fn segments_of(lid: u32, k: u32) -> u32 {
    if (lid == 0u) {
        seg_count = select(0u, 2u * rows_in(sphere_cells(spheres[k])), sphere_there(k));
    }
    return workgroupUniformLoad(&seg_count);
}

// Loads segments base.. of box b into workgroup memory, a thread each, and returns how many
// particles they hold (the same for the workgroup).
fn load_segments(lid: u32, b: CellBox, base: u32) -> u32 {
    let r = segment(b, base + lid);
    seg_first[lid] = r.x;
    seg_ends[lid] = r.y - r.x;
    for (var d = 1u; d < WG_WRENCH; d *= 2u) {
        workgroupBarrier();
        var add = 0u;
        if (lid >= d) {
            add = seg_ends[lid - d];
        }
        workgroupBarrier();
        seg_ends[lid] += add;
    }
    return workgroupUniformLoad(&seg_ends[WG_WRENCH - 1u]);
}

// The particle that is the t-th of the loaded segments.
fn particle_at(t: u32) -> u32 {
    var lo = 0u;
    var hi = WG_WRENCH - 1u;
    while (lo < hi) {
        let mid = (lo + hi) / 2u;
        if (seg_ends[mid] > t) {
            hi = mid;
        } else {
            lo = mid + 1u;
        }
    }
    let start = select(0u, seg_ends[lo - 1u], lo > 0u);
    return seg_first[lo] + t - start;
}

// Sorted grid: one workgroup per sphere, its particles dealt out to the threads.
@compute @workgroup_size(WG_WRENCH)
fn sphere_wrench_sorted(@builtin(local_invocation_index) lid: u32,
                        @builtin(workgroup_id) wid: vec3<u32>) {
    let k = wid.x;
    var acc = Sums(vec3<f32>(0.0), vec3<f32>(0.0));
    let segs = segments_of(lid, k);
    let s = spheres[min(k, params.num_spheres - 1u)];
    let o = links[s.link].origin;
    let b = sphere_cells(s);
    for (var base = 0u; base < segs; base += WG_WRENCH) {
        let total = load_segments(lid, b, base);
        for (var t = lid; t < total; t += WG_WRENCH) {
            add_contact(particle_at(t), s, o, &acc);
        }
        workgroupBarrier();
    }
    finish_sphere(lid, k, acc);
}

// Atomic grid: the same over the slots.
@compute @workgroup_size(WG_WRENCH)
fn sphere_wrench_slots(@builtin(local_invocation_index) lid: u32,
                       @builtin(workgroup_id) wid: vec3<u32>) {
    let k = wid.x;
    var acc = Sums(vec3<f32>(0.0), vec3<f32>(0.0));
    if (sphere_there(k)) {
        let s = spheres[k];
        let o = links[s.link].origin;
        let b = sphere_cells(s);
        let m = params.max_per_cell;
        for (var r = lid; r < rows_in(b); r += WG_WRENCH) {
            let yz = row_of(b, r);
            for (var x = b.lo.x; x <= b.hi.x; x++) {
                let h = cell_hash(vec3<i32>(x, yz.x, yz.y));
                let n = min(counts[h], m);
                for (var q = 0u; q < n; q++) {
                    add_contact(slots[h * m + q], s, o, &acc);
                }
            }
        }
    }
    finish_sphere(lid, k, acc);
}

// Adds particle j's granular contact with sphere k (as collide_granular computed it, from the
// same slots) to *acc: the reaction of its force at the contact point, and of its rolling
// torque. Forces in N.
fn add_granular(j: u32, k: u32, s: Collider, o: vec3<f32>, acc: ptr<function, Sums>) {
    let w4 = spin[j];
    let mass = granular_mass(w4.w);
    let p = pos[j].xyz;
    let c = sphere_contact(s, p, vel[j].xyz, w4.xyz, w4.w, mass.x, mass.y);
    if (c.delta <= 0.0) {
        return;
    }
    var spring = vec3<f32>(0.0);
    for (var q = 0u; q < CONTACT_SLOTS; q++) {
        let old = history[slot_at(j, q)];
        if (old.key == COLLIDER_KEY + k) {
            spring = old.spring;
            break;
        }
    }
    let r = granular_law(c, spring);
    let arm = p + c.lever * c.n - o;
    (*acc).f -= r.f;
    (*acc).t -= cross(arm, r.f) + (r.t - cross(c.lever * c.n, r.f - dot(r.f, c.n) * c.n));
}

// The granular laws on the sorted grid: one workgroup per sphere, as sphere_wrench_sorted (the
// loop is repeated: WGSL passes no function to a function, and add_granular reads bindings the
// seed's entry point does not declare).
@compute @workgroup_size(WG_WRENCH)
fn sphere_wrench_granular(@builtin(local_invocation_index) lid: u32,
                          @builtin(workgroup_id) wid: vec3<u32>) {
    let k = wid.x;
    var acc = Sums(vec3<f32>(0.0), vec3<f32>(0.0));
    let segs = segments_of(lid, k);
    let s = spheres[min(k, params.num_spheres - 1u)];
    let o = links[s.link].origin;
    let b = sphere_cells(s);
    for (var base = 0u; base < segs; base += WG_WRENCH) {
        let total = load_segments(lid, b, base);
        for (var t = lid; t < total; t += WG_WRENCH) {
            add_granular(particle_at(t), k, s, o, &acc);
        }
        workgroupBarrier();
    }
    finish_sphere(lid, k, acc);
}

// One thread per link: the sum of its spheres in its own axes, times dt (and the particle mass
// under the seed's law, whose sums are accelerations), added to its impulse.
@compute @workgroup_size(WG_WRENCH)
fn link_wrench(@builtin(global_invocation_id) gid: vec3<u32>) {
    let l = gid.x;
    if (l >= params.num_links) {
        return;
    }
    let link = links[l];
    var f = vec3<f32>(0.0);
    var t = vec3<f32>(0.0);
    for (var k = link.first; k < link.first + link.count; k++) {
        f += sphere_sums[k].force;
        t += sphere_sums[k].torque;
    }
    let m = select(params.particle_mass, 1.0, params.contact_model != 0u) * params.dt;
    link_acc[l].force += m * rotate_back(link.rotation, f);
    link_acc[l].torque += m * rotate_back(link.rotation, t);
}
