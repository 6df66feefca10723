// One step of the entities after the particles' step, on the GPU (Rust side:
// stages/entities.rs; CPU twin: entities::dynamics, whose rule this is): one workgroup, a
// thread per entity; a part of the scan stage too, which runs it in one more workgroup. It
// first does the wrench stage's link pass for every link (`link_wrench`: one dispatch fewer a
// step), then every thread sums the walls' and the other bodies' pushes
// on its entity from the state the step started from; after the barrier each takes its
// link's particle impulse (and clears it), steps its velocities and pose, adds to its contact
// sums, and places its spheres and link where it moved to.

const WG_ENTITIES: u32 = 64u;

@group(0) @binding(12) var<storage, read_write> spheres: array<Collider>;
@group(0) @binding(14) var<storage, read_write> links: array<Link>;
@group(0) @binding(15) var<storage, read> sphere_sums: array<Wrench>;
@group(0) @binding(16) var<storage, read_write> link_acc: array<Wrench>;
@group(0) @binding(24) var<storage, read_write> bodies: array<EntityBody>;
// Per packed sphere: its centre in its entity's link frame (xyz) and radius (w).
@group(0) @binding(25) var<storage, read> local_spheres: array<vec4<f32>>;
@group(0) @binding(26) var<storage, read_write> contact: array<Wrench>;
@group(0) @binding(27) var<storage, read> law: EntityLaw;

// Each entity's centre of mass (xyz) and reach (w) at the step's start: a pair farther apart
// than their reaches, or a wall beyond an entity's, reads none of their spheres.
var<workgroup> near: array<vec4<f32>, WG_ENTITIES>;

fn qmul(a: vec4<f32>, b: vec4<f32>) -> vec4<f32> {
    return vec4<f32>(a.w * b.xyz + b.w * a.xyz + cross(a.xyz, b.xyz), a.w * b.w - dot(a.xyz, b.xyz));
}

// The rotation matrix of unit quaternion q.
fn quat_mat(q: vec4<f32>) -> mat3x3<f32> {
    let x2 = q.xyz + q.xyz;
    let xx = q.x * x2.x;
    let xy = q.x * x2.y;
    let xz = q.x * x2.z;
    let yy = q.y * x2.y;
    let yz = q.y * x2.z;
    let zz = q.z * x2.z;
    let w = q.w * x2;
    return mat3x3<f32>(
        vec3<f32>(1.0 - (yy + zz), xy + w.z, xz - w.y),
        vec3<f32>(xy - w.z, 1.0 - (xx + zz), yz + w.x),
        vec3<f32>(xz + w.y, yz - w.x, 1.0 - (xx + yy)),
    );
}

fn inverse3(m: mat3x3<f32>) -> mat3x3<f32> {
    let c0 = cross(m[1], m[2]);
    let c1 = cross(m[2], m[0]);
    let c2 = cross(m[0], m[1]);
    return transpose(mat3x3<f32>(c0, c1, c2)) * (1.0 / dot(m[2], c2));
}

fn com_of(e: EntityBody) -> vec3<f32> {
    return e.position + rotate(e.orientation, e.com);
}

fn velocity_at(e: EntityBody, p: vec3<f32>) -> vec3<f32> {
    return e.velocity + cross(e.spin, p - com_of(e));
}

// The penalty force on a body of (reduced) mass m at overlap depth along n (into the body),
// its contact point moving at v: `l` = (stiffness per kg, dashpot per kg, friction).
fn penalty(l: vec4<f32>, m: f32, depth: f32, n: vec3<f32>, v: vec3<f32>) -> vec3<f32> {
    let vn = dot(v, n);
    let fn_ = max(m * (l.x * depth - l.y * vn), 0.0);
    let vt = v - vn * n;
    let speed = length(vt);
    var ft = vec3<f32>(0.0);
    if (speed > 1e-9) {
        ft = -vt / speed * min(l.z * fn_, m * speed / params.dt);
    }
    return fn_ * n + ft;
}

// Force and torque (about the centre of mass) on dynamic entity i from the walls and the other
// bodies: the force in xyz of the first, the torque of the second.
fn pushes(i: u32, e: EntityBody) -> array<vec3<f32>, 2> {
    var out = array<vec3<f32>, 2>(vec3<f32>(0.0), vec3<f32>(0.0));
    if (e.motion != 2u) {
        return out;
    }
    let com = com_of(e);
    let at_wall = any(com - e.reach <= params.world_min) || any(com + e.reach >= params.world_max);
    for (var k = e.first; k < e.first + select(0u, e.count, at_wall); k++) {
        let c = spheres[k].center;
        let r = spheres[k].radius;
        for (var axis = 0u; axis < 3u; axis++) {
            for (var side = 0u; side < 2u; side++) {
                let sign = select(-1.0, 1.0, side == 0u);
                let wall = select(params.world_max[axis], params.world_min[axis], side == 0u);
                let depth = r - sign * (c[axis] - wall);
                if (depth > 0.0) {
                    var n = vec3<f32>(0.0);
                    n[axis] = sign;
                    let at = c - n * r;
                    let f = penalty(law.walls, e.mass, depth, n, velocity_at(e, at));
                    out[0] += f;
                    out[1] += cross(at - com, f);
                }
            }
        }
    }
    for (var j = 0u; j < law.count; j++) {
        if (j == i || distance(near[i].xyz, near[j].xyz) >= near[i].w + near[j].w) {
            continue;
        }
        let o = bodies[j];
        // A partner that does not move under forces is of infinite mass.
        let m = select(e.mass, e.mass * o.mass / (e.mass + o.mass), o.motion == 2u);
        for (var k = e.first; k < e.first + e.count; k++) {
            let a = spheres[k].center;
            let ra = spheres[k].radius;
            for (var q = o.first; q < o.first + o.count; q++) {
                let d = a - spheres[q].center;
                let l = length(d);
                let rb = spheres[q].radius;
                if (l >= ra + rb || l <= 1e-9) {
                    continue;
                }
                let n = d / l;
                let at = a - n * ra;
                let f = penalty(law.pairs, m, ra + rb - l, n, velocity_at(e, at) - velocity_at(o, at));
                out[0] += f;
                out[1] += cross(at - com, f);
            }
        }
    }
    return out;
}

// Entity i (state e0 at the step's start, contact sums c0) stepped on its pushes `p`, then its
// spheres and link placed where it moved to.
fn advance(i: u32, e0: EntityBody, c0: Wrench, p: array<vec3<f32>, 2>) {
    let dt = params.dt;
    var e = e0;
    let q = e.orientation;
    // The particles' impulse in the simulation's axes, then the walls' and bodies'.
    let w = link_acc[e.link];
    link_acc[e.link] = Wrench(vec3<f32>(0.0), 0.0, vec3<f32>(0.0), 0.0);
    let jv = rotate(q, w.force) + p[0] * dt;
    let h = rotate(q, w.torque) + p[1] * dt;
    if (e.motion == 2u) {
        let v0 = e.velocity;
        let w0 = e.spin;
        let r = quat_mat(q);
        let inertia = r * mat3x3<f32>(e.inertia_x, e.inertia_y, e.inertia_z) * transpose(r);
        e.velocity = (e.velocity + jv / e.mass + params.gravity * dt) * params.drag_factor;
        // Euler's equations in the simulation's axes (the gyroscopic term explicit).
        let gyro = cross(w0, inertia * w0) * dt;
        e.spin = (w0 + inverse3(inertia) * (h - gyro)) * params.drag_factor;
        e.accel = (e.velocity - v0) / dt;
        e.angular_accel = (e.spin - w0) / dt;
    }
    contact[i] = Wrench(c0.force + jv, 0.0, c0.torque + h, 0.0);
    if (e.motion != 0u) {
        // The centre of mass along its velocity, the frame turned about it.
        let com = com_of(e) + e.velocity * dt;
        let angle = length(e.spin) * dt;
        if (angle > 0.0) {
            let turn = vec4<f32>(normalize(e.spin) * sin(0.5 * angle), cos(0.5 * angle));
            e.orientation = normalize(qmul(turn, e.orientation));
        }
        e.position = com - rotate(e.orientation, e.com);
    }
    bodies[i] = e;
    let com = com_of(e);
    for (var k = e.first; k < e.first + e.count; k++) {
        let c = e.position + rotate(e.orientation, local_spheres[k].xyz);
        spheres[k].center = c;
        spheres[k].velocity = e.velocity + cross(e.spin, c - com);
        spheres[k].spin = e.spin;
    }
    links[e.link].origin = com;
    links[e.link].rotation = e.orientation;
}

// The step by the workgroup's w threads (every thread calls it). The pass is latency-bound: each
// thread reads its entity and its contact sums once, at the start, beside the link pass's reads.
fn step_entities(i: u32, w: u32) {
    let mine = i < law.count;
    var e: EntityBody;
    var c0: Wrench;
    if (mine) {
        e = bodies[i];
        c0 = contact[i];
    }
    // The links' impulses, as `link_wrench` adds them.
    let m = select(params.particle_mass, 1.0, params.contact_model != 0u) * params.dt;
    for (var l = i; l < params.num_links; l += w) {
        let link = links[l];
        var f = vec3<f32>(0.0);
        var t = vec3<f32>(0.0);
        for (var k = link.first; k < link.first + link.count; k++) {
            f += sphere_sums[k].force;
            t += sphere_sums[k].torque;
        }
        link_acc[l].force += m * rotate_back(link.rotation, f);
        link_acc[l].torque += m * rotate_back(link.rotation, t);
    }
    if (mine) {
        near[i] = vec4<f32>(com_of(e), e.reach);
    }
    storageBarrier();
    workgroupBarrier();
    var p = array<vec3<f32>, 2>(vec3<f32>(0.0), vec3<f32>(0.0));
    if (mine) {
        p = pushes(i, e);
    }
    // Every push read the state the step started from before any entity moves.
    storageBarrier();
    workgroupBarrier();
    if (mine) {
        advance(i, e, c0, p);
    }
}

// The step as its own dispatch (the atomic grid's steps, a batch's last step, the profiled step);
// the sorted grid's other steps run it in the next step's scan (scan.wgsl).
@compute @workgroup_size(WG_ENTITIES)
fn entity_step(@builtin(local_invocation_id) lid: vec3<u32>) {
    step_entities(lid.x, WG_ENTITIES);
}
