// Stage granular: the granular laws' step (contact_model linear or hertz_mindlin; the law is
// granular_law in common.wgsl). `scatter` moves each particle's spin and contact slots with it
// into cell order (beside reorder, from the same hash and rank); `collide_granular` sums each
// particle's contacts with the 27 neighbour cells, the box's faces and the collider spheres,
// writes the slots of this step's contacts, and integrates position, velocity and angular
// velocity. Reads the sorted state, writes the other.
// Rust: core/src/stages/granular.rs. CPU twins: core/src/cpu/reorder.rs (scatter),
// core/src/cpu/granular.rs (collide).

@group(0) @binding(1) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> vel: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> spin: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> history: array<ContactSlot>;
@group(0) @binding(5) var<storage, read> cell_start: array<u32>;
@group(0) @binding(6) var<storage, read_write> spin_out: array<vec4<f32>>;
@group(0) @binding(7) var<storage, read_write> history_out: array<ContactSlot>;
@group(0) @binding(8) var<storage, read_write> pos_out: array<vec4<f32>>;
@group(0) @binding(9) var<storage, read_write> vel_out: array<vec4<f32>>;
@group(0) @binding(10) var<storage, read_write> contact_overflow: array<atomic<u32>>;
@group(0) @binding(12) var<storage, read> spheres: array<Collider>;
@group(0) @binding(13) var<storage, read> broad: array<u32>;

// Each particle's spin and slots to cell_start[hash] + rank (reorder moves the rest).
@compute @workgroup_size(WG)
fn scatter(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = flat_index(gid, nwg);
    if (i >= params.num_particles) {
        return;
    }
    let h = cell_hash(cell_coord(pos[i].xyz));
    let dst = cell_start[h] + untag(vel[i].w);
    spin_out[dst] = spin[i];
    for (var k = 0u; k < CONTACT_SLOTS; k++) {
        history_out[slot_at(dst, k)] = history[slot_at(i, k)];
    }
}

// Particle i's sums and its new slots.
struct Sums {
    f: vec3<f32>,
    t: vec3<f32>,
    used: u32,
    overflow: u32,
}

// The contact `c` with `key`: its old spring from i's slots, the law, the new slot.
fn add_contact(i: u32, key: u32, c: Contact, s: ptr<function, Sums>) {
    var spring = vec3<f32>(0.0);
    for (var k = 0u; k < CONTACT_SLOTS; k++) {
        let old = history[slot_at(i, k)];
        if (old.key == key) {
            spring = old.spring;
            break;
        }
    }
    let o = granular_law(c, spring);
    if ((*s).used < CONTACT_SLOTS) {
        history_out[slot_at(i, (*s).used)] = ContactSlot(o.xi, key);
        (*s).used += 1u;
    } else {
        (*s).overflow += 1u;
    }
    (*s).f += o.f;
    (*s).t += o.t;
}

// The contacts with particles first..last.
fn range_contacts(i: u32, first: u32, last: u32, p: vec3<f32>, v: vec3<f32>, w: vec3<f32>, ri: f32, mi: f32, ii: f32,
                  s: ptr<function, Sums>) {
    let reach = ri + params.particle_radius;
    for (var j = first; j < last; j++) {
        let q = pos[j];
        let d = q.xyz - p;
        let d2 = dot(d, d);
        // Most candidates are out of reach of the largest radius: their spin is not read.
        if (j == i || d2 >= reach * reach || d2 == 0.0) {
            continue;
        }
        let sj = spin[j];
        let rs = ri + sj.w;
        if (d2 >= rs * rs) {
            continue;
        }
        let dist = sqrt(d2);
        let n = d / dist;
        let delta = rs - dist;
        let ci = ri - 0.5 * delta;
        let cj = sj.w - 0.5 * delta;
        let mj = granular_mass(sj.w);
        let vc = vel[j].xyz - v - cross(ci * w + cj * sj.xyz, n);
        let c = Contact(delta, n, vc, harmonic(mi, mj.x), harmonic(ri, sj.w), harmonic(ii, mj.y), w - sj.xyz, ci, params.friction);
        add_contact(i, untag(q.w) + 1u, c, s);
    }
}

// The contact with the face `face` at distance `gap` (outward normal n), if it touches.
fn wall_contact(i: u32, face: u32, gap: f32, n: vec3<f32>, v: vec3<f32>, w: vec3<f32>, ri: f32, mass: vec2<f32>, s: ptr<function, Sums>) {
    if (gap >= ri) {
        return;
    }
    let delta = ri - max(gap, 0.0);
    let lever = ri - 0.5 * delta;
    add_contact(i, WALL_KEY + face, Contact(delta, n, -v - cross(lever * w, n), mass.x, ri, mass.y, w, lever, params.wall_friction), s);
}

@compute @workgroup_size(64)
fn collide_granular(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = gid.x + gid.y * nwg.x * 64u;
    if (i >= params.num_particles) {
        return;
    }
    let p4 = pos[i];
    let p = p4.xyz;
    let v = vel[i].xyz;
    let w4 = spin[i];
    let w = w4.xyz;
    let ri = w4.w;
    let mass = granular_mass(ri);
    var s = Sums(vec3<f32>(0.0), vec3<f32>(0.0), 0u, 0u);
    let c = wrap_cell(cell_coord(p));
    for (var z = -1; z <= 1; z++) {
        for (var y = -1; y <= 1; y++) {
            if (c.x >= 1 && c.x + 1 < i32(params.grid_size.x)) {
                let first = near_hash(c, vec3<i32>(-1, y, z));
                range_contacts(i, cell_start[first], cell_start[first + 3u], p, v, w, ri, mass.x, mass.y, &s);
            } else {
                for (var x = -1; x <= 1; x++) {
                    let h = near_hash(c, vec3<i32>(x, y, z));
                    range_contacts(i, cell_start[h], cell_start[h + 1u], p, v, w, ri, mass.x, mass.y, &s);
                }
            }
        }
    }
    // The box's faces: -x, +x, -y, +y, -z, +z, each with constant indices (a loop over the axes
    // indexing p[a] compiles to local memory on NVIDIA: see integrate_body).
    let lo = p - params.world_min;
    let hi = params.world_max - p;
    wall_contact(i, 0u, lo.x, vec3<f32>(-1.0, 0.0, 0.0), v, w, ri, mass, &s);
    wall_contact(i, 1u, hi.x, vec3<f32>(1.0, 0.0, 0.0), v, w, ri, mass, &s);
    wall_contact(i, 2u, lo.y, vec3<f32>(0.0, -1.0, 0.0), v, w, ri, mass, &s);
    wall_contact(i, 3u, hi.y, vec3<f32>(0.0, 1.0, 0.0), v, w, ri, mass, &s);
    wall_contact(i, 4u, lo.z, vec3<f32>(0.0, 0.0, -1.0), v, w, ri, mass, &s);
    wall_contact(i, 5u, hi.z, vec3<f32>(0.0, 0.0, 1.0), v, w, ri, mass, &s);
    let h = broad_cell(p);
    if (h < params.broad_size.x * params.broad_size.y * params.broad_size.z) {
        for (var k = broad[h]; k < broad[h + 1u]; k++) {
            let sphere = broad[k];
            let ct = sphere_contact(spheres[sphere], p, v, w, ri, mass.x, mass.y);
            if (ct.delta > 0.0) {
                add_contact(i, COLLIDER_KEY + sphere, ct, &s);
            }
        }
    }
    for (var k = s.used; k < CONTACT_SLOTS; k++) {
        history_out[slot_at(i, k)] = ContactSlot(vec3<f32>(0.0), 0u);
    }
    if (s.overflow > 0u) {
        atomicAdd(&contact_overflow[0], s.overflow);
    }
    let vn = (v + params.dt * (s.f / mass.x + params.gravity)) * params.drag_factor;
    let wn = w + params.dt * s.t / mass.y;
    let moved = p + vn * params.dt;
    let pn = clamp(moved, params.world_min, params.world_max);
    pos_out[i] = vec4<f32>(pn, p4.w);
    vel_out[i] = vec4<f32>(select(vn, vec3<f32>(0.0), pn != moved), 0.0);
    spin_out[i] = vec4<f32>(wn, ri);
}
