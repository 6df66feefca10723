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

fn finish(i: u32, p: vec3<f32>, v: vec3<f32>, f: vec3<f32>) {
    let fc = collide_spheres(p, params.collider_center, v, params.collider_velocity,
                             params.particle_radius, params.collider_radius, 0.0);
    let b = integrate_body(p, v + params.dt * (f + fc));
    pos_out[i] = vec4<f32>(b.p, 0.0);
    vel_out[i] = vec4<f32>(b.v, 0.0);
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
    // Linear order: the cells x-1, x, x+1 of a row are adjacent in sorted order unless the row
    // wraps, so each of the 9 rows is one range.
    let rows = params.cell_order == 0u && c.x >= 1 && c.x + 1 < i32(params.grid_size.x);
    for (var z = -1; z <= 1; z++) {
        for (var y = -1; y <= 1; y++) {
            if (rows) {
                let h = cell_hash(c + vec3<i32>(-1, y, z));
                f += range_force(cell_start[h], cell_start[h + 3u], p, v);
            } else {
                for (var x = -1; x <= 1; x++) {
                    let h = cell_hash(c + vec3<i32>(x, y, z));
                    f += range_force(cell_start[h], cell_start[h + 1u], p, v);
                }
            }
        }
    }
    finish(i, p, v, f);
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
