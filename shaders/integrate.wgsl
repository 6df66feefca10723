// Stage integrate: Euler step with gravity, drag and the box walls, in place.
// Rust: src/stages/integrate.rs. CPU twin: src/cpu/integrate.rs.

@group(0) @binding(1) var<storage, read_write> pos: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read_write> vel: array<vec4<f32>>;

@compute @workgroup_size(WG)
fn integrate(@builtin(global_invocation_id) gid: vec3<u32>,
             @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = flat_index(gid, nwg);
    if (i >= params.num_particles) {
        return;
    }
    var v = vel[i].xyz + params.gravity * params.dt;
    v *= params.drag_factor;
    var p = pos[i].xyz + v * params.dt;
    let lo = params.world_min + vec3<f32>(params.particle_radius);
    let hi = params.world_max - vec3<f32>(params.particle_radius);
    for (var a = 0; a < 3; a++) {
        if (p[a] > hi[a]) {
            p[a] = hi[a];
            v[a] *= -params.wall_restitution;
        }
        if (p[a] < lo[a]) {
            p[a] = lo[a];
            v[a] *= -params.wall_restitution;
        }
    }
    pos[i] = vec4<f32>(p, 0.0);
    vel[i] = vec4<f32>(v, 0.0);
}
