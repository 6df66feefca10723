// Stage collide: DEM contacts over the 27 neighbour cells plus the collider sphere.
// New velocity = v + dt * (sum of contact accelerations), written to vel_out (not in place:
// neighbours still read vel). Two grids: sorted (cell start + count) or atomic slots.
// Rust: src/stages/collide.rs. CPU twin: src/cpu/collide.rs.

@group(0) @binding(1) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> vel: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> counts: array<u32>;
@group(0) @binding(4) var<storage, read> cell_start: array<u32>;
@group(0) @binding(5) var<storage, read> slots: array<u32>;
@group(0) @binding(6) var<storage, read_write> vel_out: array<vec4<f32>>;

fn pair(i: u32, j: u32, p: vec3<f32>, v: vec3<f32>) -> vec3<f32> {
    if (j == i) {
        return vec3<f32>(0.0);
    }
    return collide_spheres(p, pos[j].xyz, v, vel[j].xyz, params.particle_radius,
                           params.particle_radius, params.attraction);
}

fn finish(i: u32, p: vec3<f32>, v: vec3<f32>, f: vec3<f32>) {
    let fc = collide_spheres(p, params.collider_center, v, params.collider_velocity,
                             params.particle_radius, params.collider_radius, 0.0);
    vel_out[i] = vec4<f32>(v + params.dt * (f + fc), 0.0);
}

@compute @workgroup_size(WG)
fn collide_sorted(@builtin(global_invocation_id) gid: vec3<u32>,
                  @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = flat_index(gid, nwg);
    if (i >= params.num_particles) {
        return;
    }
    let p = pos[i].xyz;
    let v = vel[i].xyz;
    let c = cell_coord(p);
    var f = vec3<f32>(0.0);
    for (var z = -1; z <= 1; z++) {
        for (var y = -1; y <= 1; y++) {
            for (var x = -1; x <= 1; x++) {
                let h = cell_hash(c + vec3<i32>(x, y, z));
                let s = cell_start[h];
                let e = s + counts[h];
                for (var j = s; j < e; j++) {
                    f += pair(i, j, p, v);
                }
            }
        }
    }
    finish(i, p, v, f);
}

@compute @workgroup_size(WG)
fn collide_slots(@builtin(global_invocation_id) gid: vec3<u32>,
                 @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = flat_index(gid, nwg);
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
                    f += pair(i, slots[h * m + k], p, v);
                }
            }
        }
    }
    finish(i, p, v, f);
}
