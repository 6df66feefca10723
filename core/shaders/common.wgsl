// Shared by every stage: prepended to each stage's source by core/src/gpu/shaders.rs.
// The one definition of each GPU struct; core/src/layout.rs mirrors it (checked by tests/layout.rs).

// Uniforms of every stage. Mirror: layout::SimUniforms.
struct SimUniforms {
    // Gravity, m/s^2.
    gravity: vec3<f32>,
    // Time step, s.
    dt: f32,
    // Lower corner of the world box (also the grid origin), m.
    world_min: vec3<f32>,
    // Particle radius, m.
    particle_radius: f32,
    // Upper corner of the world box, m.
    world_max: vec3<f32>,
    // exp(-drag*dt), the per-step velocity factor.
    drag_factor: f32,
    // Lower corner of the colliders' broad-phase grid, m.
    broad_min: vec3<f32>,
    // 1 / its cell size, 1/m.
    broad_inv_cell: f32,
    // Its cells per axis (0: no collider sphere reaches a particle).
    broad_size: vec3<u32>,
    // Fraction of the normal speed kept at a wall.
    wall_restitution: f32,
    // Grid cells per axis (>= 4); coordinates wrap modulo.
    grid_size: vec3<u32>,
    // Number of particles.
    num_particles: u32,
    // Total number of cells.
    num_cells: u32,
    // Contact spring, 1/s^2.
    stiffness: f32,
    // Contact dashpot, 1/s.
    damping: f32,
    // Tangential dashpot, 1/s.
    shear: f32,
    // Attraction, 1/s^2.
    attraction: f32,
    // 1 / cell size, 1/m.
    inv_cell_size: f32,
    // Slots per cell of the atomic grid.
    max_per_cell: u32,
    // Collider spheres (`spheres` buffer).
    num_spheres: u32,
    // Links they belong to (`links` buffer).
    num_links: u32,
    // Mass of one particle, kg.
    particle_mass: f32,
    // Padding to 16 bytes.
    _pad0: u32,
    // Padding to 16 bytes.
    _pad1: u32,
    // The contact law (0 the seed's, 1 linear, 2 Hertz–Mindlin; the shaders run the seed's).
    contact_model: u32,
    // Coulomb friction between particles.
    friction: f32,
    // Coulomb friction of the walls and colliders.
    wall_friction: f32,
    // Rolling resistance coefficient.
    rolling_friction: f32,
    // linear: kn, N/m; hertz_mindlin: E*, Pa.
    normal_stiffness: f32,
    // Tangential over normal stiffness.
    tangential_ratio: f32,
    // c of the dashpots gamma = c sqrt(m* S).
    damping_coef: f32,
    // Density of the particles, kg/m^3.
    particle_density: f32,
}

// A collider sphere, placed in the simulation's frame. Mirror: layout::Collider.
struct Collider {
    // Centre, m.
    center: vec3<f32>,
    // Radius, m (0: none).
    radius: f32,
    // Velocity of its centre, m/s.
    velocity: vec3<f32>,
    // Index of its link.
    link: u32,
    // Angular velocity of its body, rad/s: its surface moves at velocity + spin x arm.
    spin: vec3<f32>,
    // Padding to 16 bytes.
    _pad0: u32,
}

// The velocity of sphere s's surface at `arm` from its centre (exactly its centre's velocity
// when its body does not turn). Twin: cpu::collide::surface_velocity.
fn surface_velocity(s: Collider, arm: vec3<f32>) -> vec3<f32> {
    if (all(s.spin == vec3<f32>(0.0))) {
        return s.velocity;
    }
    return s.velocity + cross(s.spin, arm);
}

// The point of sphere s's surface towards a particle at p, from its centre: where the seed's
// law meets it. Twin: cpu::collide::arm_towards.
fn arm_towards(s: Collider, p: vec3<f32>) -> vec3<f32> {
    let d = p - s.center;
    return d * (s.radius / sqrt(max(dot(d, d), 1e-30)));
}

// A link: the frame its wrench is taken about and expressed in, and its spheres
// first..first + count. Mirror: layout::Link.
struct Link {
    // Origin of the link frame, m.
    origin: vec3<f32>,
    // Its first sphere.
    first: u32,
    // Orientation (quaternion x, y, z, w: link to simulation frame).
    rotation: vec4<f32>,
    // Its spheres.
    count: u32,
    // Padding to 16 bytes.
    _pad0: u32,
    // Padding to 16 bytes.
    _pad1: u32,
    // Padding to 16 bytes.
    _pad2: u32,
}

// A force and a torque, or their impulses. Mirror: layout::Wrench.
struct Wrench {
    // Force (N) or impulse (N s).
    force: vec3<f32>,
    // Padding.
    _pad0: f32,
    // Torque (N m) or angular impulse (N m s).
    torque: vec3<f32>,
    // Padding.
    _pad1: f32,
}

// An entity as the GPU steps it: the link frame's pose, the centre of mass's velocity, the
// angular velocity, the mass properties, its link and spheres. Mirror: layout::EntityBody.
struct EntityBody {
    position: vec3<f32>,
    mass: f32,
    orientation: vec4<f32>,
    velocity: vec3<f32>,
    // 0 static, 1 kinematic, 2 dynamic.
    motion: u32,
    spin: vec3<f32>,
    link: u32,
    // Centre of mass in the link frame.
    com: vec3<f32>,
    first: u32,
    // The inertia tensor's columns (about the centre of mass, link axes).
    inertia_x: vec3<f32>,
    count: u32,
    inertia_y: vec3<f32>,
    // The farthest point of its spheres from its centre of mass.
    reach: f32,
    inertia_z: vec3<f32>,
    _pad1: u32,
    accel: vec3<f32>,
    _pad2: u32,
    angular_accel: vec3<f32>,
    _pad3: u32,
}

// The entities' contact laws (stiffness and dashpot per kg, friction) and count. Mirror:
// layout::EntityLaw.
struct EntityLaw {
    walls: vec4<f32>,
    pairs: vec4<f32>,
    count: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

// v turned by unit quaternion q: q v q^-1.
fn rotate(q: vec4<f32>, v: vec3<f32>) -> vec3<f32> {
    return v + 2.0 * cross(q.xyz, cross(q.xyz, v) + q.w * v);
}

// v in the frame rotated by unit quaternion q, expressed back: q^-1 v q.
fn rotate_back(q: vec4<f32>, v: vec3<f32>) -> vec3<f32> {
    return rotate(vec4<f32>(-q.xyz, q.w), v);
}

@group(0) @binding(0) var<uniform> params: SimUniforms;

// The particle state, one vec4<f32> per particle in each of two arrays: pos = (x, y, z, id) and
// vel = (vx, vy, vz, rank), the id and the rank stored by tag(). The id follows the particle
// through every scatter; the rank is its place within its cell for the counting sort's next
// scatter (written by the hash stage or the fused collide, read by reorder). Mirror:
// gpu::buffers::{pack_pos, unpack_state, ranks_of}.

// A u32 below 2^29 as a w component: its bits with bit 30 set, a normal float (exponent 128 to
// 191), so no flushing of subnormals on the way can change it. Mirror: gpu::buffers::TAG_BIT.
const TAG_BIT: u32 = 0x40000000u;

fn tag(x: u32) -> f32 {
    return bitcast<f32>(x | TAG_BIT);
}

fn untag(w: f32) -> u32 {
    return bitcast<u32>(w) & ~TAG_BIT;
}

// Threads per workgroup of every per-element stage.
const WG: u32 = 256u;

// Cells per block of the scan; the hash counts particles per block too (see scan.wgsl).
const SCAN_BLOCK: u32 = 1024u;

// Dispatches are 2D when one dimension would exceed 65535 workgroups.
fn flat_index(gid: vec3<u32>, nwg: vec3<u32>) -> u32 {
    return gid.x + gid.y * nwg.x * WG;
}

// Blue -> cyan -> green -> yellow -> red for t in 0..1, each channel 0..255 (the image's colour
// by speed, the cloud's `rgb`). Twin: pointcloud::colormap.
fn speed_color(t: f32) -> vec3<f32> {
    var stops = array<vec3<f32>, 5>(vec3<f32>(48.0, 18.0, 59.0), vec3<f32>(40.0, 188.0, 235.0),
        vec3<f32>(100.0, 253.0, 106.0), vec3<f32>(249.0, 186.0, 56.0), vec3<f32>(122.0, 4.0, 3.0));
    let x = clamp(t, 0.0, 1.0) * 4.0;
    let i = min(u32(x), 3u);
    let f = x - f32(i);
    return stops[i] + (stops[i + 1u] - stops[i]) * f;
}

// Integer cell of a position (not wrapped). Twin: cpu::hash::cell_coord.
fn cell_coord(p: vec3<f32>) -> vec3<i32> {
    return vec3<i32>(floor((p - params.world_min) * params.inv_cell_size));
}

// A cell's coordinates wrapped into the grid, c mod grid_size per axis (for c >= -grid_size;
// a particle in the box has c >= 0). Twin: cpu::hash::wrap_cell.
fn wrap_cell(c: vec3<i32>) -> vec3<i32> {
    return vec3<i32>(vec3<u32>(c + vec3<i32>(params.grid_size)) % params.grid_size);
}

// The wrapped cell at offset d (components -1, 0 or 1) from wrapped cell w: wrap_cell(w + d)
// without the divisions.
fn near_cell(w: vec3<i32>, d: vec3<i32>) -> vec3<i32> {
    let s = vec3<i32>(params.grid_size);
    let c = w + d;
    return select(select(c, c - s, c >= s), c + s, c < vec3<i32>(0));
}

// Hash of a wrapped cell: the sample's linear index (z*Gy + y)*Gx + x.
fn wrapped_hash(w: vec3<i32>) -> u32 {
    let u = vec3<u32>(w);
    return (u.z * params.grid_size.y + u.y) * params.grid_size.x + u.x;
}

// Hash of a cell. Twin: cpu::hash::cell_hash.
fn cell_hash(c: vec3<i32>) -> u32 {
    return wrapped_hash(wrap_cell(c));
}

// Hash of the cell at offset d from wrapped cell w.
fn near_hash(w: vec3<i32>, d: vec3<i32>) -> u32 {
    return wrapped_hash(near_cell(w, d));
}

// The sample's collideSpheres with time-step-free coefficients: acceleration of A from B.
// Twin: cpu::collide::collide_spheres.
fn collide_spheres(pa: vec3<f32>, pb: vec3<f32>, va: vec3<f32>, vb: vec3<f32>,
                   ra: f32, rb: f32, attraction: f32) -> vec3<f32> {
    let rel = pb - pa;
    let d2 = dot(rel, rel);
    let cd = ra + rb;
    if (d2 >= cd * cd || d2 == 0.0) {
        return vec3<f32>(0.0);
    }
    let dist = sqrt(d2);
    let n = rel / dist;
    let rv = vb - va;
    let tv = rv - dot(rv, n) * n;
    return -params.stiffness * (cd - dist) * n + params.damping * rv + params.shear * tv
        + attraction * rel;
}

// A particle's position and velocity after one Euler step.
struct Body {
    p: vec3<f32>,
    v: vec3<f32>,
}

// Euler step with gravity, drag and the box walls: v += g*dt; v *= exp(-drag*dt); p += v*dt;
// then clamp at each wall (minus the radius) and reflect with wall_restitution.
// Twin: cpu::integrate::integrate_one.
fn integrate_body(p0: vec3<f32>, v0: vec3<f32>) -> Body {
    var v = (v0 + params.gravity * params.dt) * params.drag_factor;
    var p = p0 + v * params.dt;
    let lo = params.world_min + vec3<f32>(params.particle_radius);
    let hi = params.world_max - vec3<f32>(params.particle_radius);
    // Per axis as whole-vector selects: a loop over the axes indexing p[a] compiles, with
    // naga's loop counter, to local memory on NVIDIA (docs/journal.md).
    let above = p > hi;
    p = select(p, hi, above);
    v = select(v, v * -params.wall_restitution, above);
    let below = p < lo;
    p = select(p, lo, below);
    v = select(v, v * -params.wall_restitution, below);
    return Body(p, v);
}

// The colliders' broad-phase cell of p, or a value >= the cell count outside the grid (collide.wgsl,
// granular.wgsl). Twin: bodies::Broad::cell.
fn broad_cell(p: vec3<f32>) -> u32 {
    let c = floor((p - params.broad_min) * params.broad_inv_cell);
    let size = vec3<f32>(params.broad_size);
    if (any(c < vec3<f32>(0.0)) || any(c >= size)) {
        return 0xffffffffu;
    }
    let u = vec3<u32>(c);
    return (u.z * params.broad_size.y + u.y) * params.broad_size.x + u.x;
}

// Whether no component is NaN or infinite (by the exponent bits: no float compare to fold).
fn finite3(v: vec3<f32>) -> bool {
    let e = bitcast<vec3<u32>>(v) & vec3<u32>(0x7f800000u);
    return all(e != vec3<u32>(0x7f800000u));
}

// One workgroup's share of the state's statistics (stats.wgsl). Mirror: layout::StatsPartial.
struct StatsPartial {
    // Sums of x, y, z; w: the sum of 0.5 |v|^2.
    sum: vec4<f32>,
    // Smallest x, y, z; w: particles with a non-finite position or velocity.
    lo: vec4<f32>,
    // Largest x, y, z; w: the largest |v|^2.
    hi: vec4<f32>,
}

// Uniforms of the cloud's pack stage (pack.wgsl). Mirror: layout::PackUniforms.
struct PackUniforms {
    // Particles.
    n: u32,
    // 4-byte words a point.
    words: u32,
    // Fields after x y z: PACK_SPEED | PACK_RGB | PACK_VELOCITY | PACK_SPIN | PACK_RADIUS.
    fields: u32,
    // 1: a subset, each particle at the point `point_of` gives its id; 0: every particle.
    subset: u32,
    // The radius of a particle without a spin of its own, m.
    radius: f32,
    // 1: `spin` holds the particles' spins and radii; 0: none (no spin, `radius`).
    spins: u32,
    // Padding to 16 bytes.
    _pad0: u32,
    // Padding to 16 bytes.
    _pad1: u32,
}

// Uniforms of the renderer (render.wgsl). Mirror: layout::RenderUniforms.
struct RenderUniforms {
    // World to clip space.
    view_proj: mat4x4<f32>,
    // Camera right axis in world space.
    camera_right: vec3<f32>,
    // Particle radius, m.
    radius: f32,
    // Camera up axis in world space.
    camera_up: vec3<f32>,
    // Speed mapped to the top of the colour map, m/s (0: fixed colour).
    max_speed: f32,
    // Camera position, m.
    camera_pos: vec3<f32>,
    // Number of particles.
    num_particles: u32,
    // Direction towards the light (unit).
    light_dir: vec3<f32>,
    // 0: fixed colour, 1: colour by speed.
    color_mode: u32,
    // Lower corner of the box outline, m.
    box_min: vec3<f32>,
    // Collider spheres drawn.
    num_spheres: u32,
    // Upper corner of the box outline, m.
    box_max: vec3<f32>,
    // Padding.
    _pad1: f32,
}

// The granular laws (contact_model linear or hertz_mindlin), shared by granular.wgsl and
// wrench.wgsl. Twin: core/src/cpu/granular.rs (law, mass).

// Contacts a particle remembers. Mirror: layout::CONTACT_SLOTS.
const CONTACT_SLOTS: u32 = 12u;

// Where slot k of particle i is: slot-major (all particles' slot 0, then slot 1, ...), so that
// the threads of a warp, neighbouring particles, read and write neighbouring slots.
fn slot_at(i: u32, k: u32) -> u32 {
    return k * params.num_particles + i;
}
// Keys of the box's faces (+0..6) and of the collider spheres (+ index). Mirror: layout.
const WALL_KEY: u32 = 0xFFFFFFF0u;
const COLLIDER_KEY: u32 = 0x80000000u;

// One remembered contact: its tangential spring and whom it is with (0: empty).
// Mirror: layout::ContactSlot.
struct ContactSlot {
    // Tangential displacement, m.
    spring: vec3<f32>,
    // Particle id + 1, WALL_KEY + face, or COLLIDER_KEY + sphere.
    key: u32,
}

// One contact from particle i's side.
struct Contact {
    // Overlap, m.
    delta: f32,
    // Unit normal from i towards the other body.
    n: vec3<f32>,
    // Velocity of the other body's contact point relative to i's.
    vc: vec3<f32>,
    // Effective mass (kg), radius (m), moment of inertia (kg m^2).
    m: f32,
    r: f32,
    inertia: f32,
    // i's angular velocity relative to the other body's.
    w_rel: vec3<f32>,
    // i's lever to the contact point, m.
    lever: f32,
    // Coulomb coefficient.
    mu: f32,
}

// The force and torque on i and the new tangential spring.
struct LawOut {
    f: vec3<f32>,
    t: vec3<f32>,
    xi: vec3<f32>,
}

// Normal spring-dashpot, tangential spring capped at mu |Fn|, rolling resistance.
fn granular_law(c: Contact, spring: vec3<f32>) -> LawOut {
    var sn = params.normal_stiffness;
    var elastic = sn * c.delta;
    if (params.contact_model == 2u) {
        sn = 2.0 * params.normal_stiffness * sqrt(c.r * c.delta);
        elastic = 2.0 / 3.0 * sn * c.delta;
    }
    let st = params.tangential_ratio * sn;
    let gn = params.damping_coef * sqrt(c.m * sn);
    let gt = params.damping_coef * sqrt(c.m * st);
    let vn = dot(c.vc, c.n);
    let fn_mag = elastic - gn * vn;
    let vt = c.vc - vn * c.n;
    var xi = spring - dot(spring, c.n) * c.n;
    let l = length(xi);
    if (l > 0.0) {
        xi *= length(spring) / l;
    }
    xi += vt * params.dt;
    var ft = st * xi + gt * vt;
    let cap = c.mu * max(fn_mag, 0.0);
    let ft_len = length(ft);
    if (ft_len > cap) {
        ft *= cap / ft_len;
        xi = select(vec3<f32>(0.0), (ft - gt * vt) / st, st > 0.0);
    }
    var torque = cross(c.lever * c.n, ft);
    let wr = length(c.w_rel);
    if (params.rolling_friction > 0.0 && wr > 0.0) {
        let t = min(params.rolling_friction * max(fn_mag, 0.0) * c.r, c.inertia * wr / params.dt);
        torque -= t / wr * c.w_rel;
    }
    return LawOut(ft - fn_mag * c.n, torque, xi);
}

// A particle's mass (x) and moment of inertia (y) from its radius.
fn granular_mass(r: f32) -> vec2<f32> {
    let m = params.particle_density * (4.0 / 3.0 * 3.14159265358979) * r * r * r;
    return vec2<f32>(m, 0.4 * m * r * r);
}

fn harmonic(a: f32, b: f32) -> f32 {
    return a * b / (a + b);
}

// Particle i's contact with collider sphere s (at p, velocity v, angular velocity w, radius ri,
// mass mi, inertia ii), or delta <= 0 when apart.
fn sphere_contact(s: Collider, p: vec3<f32>, v: vec3<f32>, w: vec3<f32>, ri: f32, mi: f32, ii: f32) -> Contact {
    let d = s.center - p;
    let d2 = dot(d, d);
    let rs = ri + s.radius;
    var c = Contact(0.0, vec3<f32>(0.0, 0.0, 1.0), vec3<f32>(0.0), mi, ri, ii, w, ri, params.wall_friction);
    if (s.radius <= 0.0 || d2 >= rs * rs || d2 == 0.0) {
        return c;
    }
    let dist = sqrt(d2);
    c.n = d / dist;
    c.delta = rs - dist;
    c.lever = ri - 0.5 * c.delta;
    c.vc = surface_velocity(s, -c.n * (s.radius - 0.5 * c.delta)) - v - cross(c.lever * w, c.n);
    c.r = harmonic(ri, s.radius);
    c.w_rel = w - s.spin;
    return c;
}
