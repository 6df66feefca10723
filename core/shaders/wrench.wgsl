// Stage wrench: the force and torque the particles exert on each collider sphere, then each
// link's sum in its own axes added, as an impulse, to its accumulator. A reduction over the
// grid cells each sphere reaches (one workgroup per sphere), not a readback of contacts; it
// reads the state the step's collide read, so each contact is the one the particle felt.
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

const WG_WRENCH: u32 = 64u;

var<workgroup> red_f: array<vec3<f32>, WG_WRENCH>;
var<workgroup> red_t: array<vec3<f32>, WG_WRENCH>;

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
        let a = collide_spheres(p, s.center, vel[j].xyz, s.velocity, params.particle_radius, s.radius, 0.0);
        let lever = s.center + d * (s.radius / sqrt(l2)) - o;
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

// Sorted grid: one workgroup per sphere, its threads over the rows of cells.
@compute @workgroup_size(WG_WRENCH)
fn sphere_wrench_sorted(@builtin(local_invocation_index) lid: u32,
                        @builtin(workgroup_id) wid: vec3<u32>) {
    let k = wid.x;
    var acc = Sums(vec3<f32>(0.0), vec3<f32>(0.0));
    if (sphere_there(k)) {
        let s = spheres[k];
        let o = links[s.link].origin;
        let b = sphere_cells(s);
        for (var r = lid; r < rows_in(b); r += WG_WRENCH) {
            let yz = row_of(b, r);
            for (var x = b.lo.x; x <= b.hi.x; x++) {
                let h = cell_hash(vec3<i32>(x, yz.x, yz.y));
                for (var j = cell_start[h]; j < cell_start[h + 1u]; j++) {
                    add_contact(j, s, o, &acc);
                }
            }
        }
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

// The granular laws on the sorted grid: one workgroup per sphere, as sphere_wrench_sorted.
@compute @workgroup_size(WG_WRENCH)
fn sphere_wrench_granular(@builtin(local_invocation_index) lid: u32,
                          @builtin(workgroup_id) wid: vec3<u32>) {
    let k = wid.x;
    var acc = Sums(vec3<f32>(0.0), vec3<f32>(0.0));
    if (sphere_there(k)) {
        let s = spheres[k];
        let o = links[s.link].origin;
        let b = sphere_cells(s);
        for (var r = lid; r < rows_in(b); r += WG_WRENCH) {
            let yz = row_of(b, r);
            for (var x = b.lo.x; x <= b.hi.x; x++) {
                let h = cell_hash(vec3<i32>(x, yz.x, yz.y));
                for (var j = cell_start[h]; j < cell_start[h + 1u]; j++) {
                    add_granular(j, k, s, o, &acc);
                }
            }
        }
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
