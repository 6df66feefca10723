/*!
CPU twin of `shaders/granular.wgsl`'s collide (and of `sphere_wrench_granular` in
`shaders/wrench.wgsl`): the granular laws' collide and integrate (`contact_model` linear or
hertz_mindlin; `contact.rs` derives the law's constants, `granular_law` in `common.wgsl` is
`law`'s twin): per particle, its contacts with the 27 neighbour cells' particles, the box's six
walls and the collider spheres, each a normal spring-dashpot, a tangential spring from the
particle's contact slots capped at `mu |Fn|` (Cundall–Strack) and a rolling-resistance torque;
then the Euler step of the position, the velocity and the angular velocity. The slots were
scattered with the particle by the sort, and only the contacts of this step are written back.

Each particle sums its own contacts (no pair is shared), as a shader thread does: the state is
read from the sorted buffers and written to the others.
*/

use glam::{Quat, Vec3, Vec4};
use rayon::prelude::*;

use super::collide::{for_neighbour_ranges, surface_velocity};
use crate::bodies::Bodies;
use crate::contact::ContactModel;
use crate::layout::{ContactHistory, ContactSlot, SimUniforms, Wrench, COLLIDER_KEY, CONTACT_SLOTS, WALL_KEY};

/// The sorted state a step reads.
pub struct Sorted<'a> {
    /// Positions.
    pub pos: &'a [Vec4],
    /// Velocities.
    pub vel: &'a [Vec4],
    /// Angular velocities and radii.
    pub spin: &'a [Vec4],
    /// Contact slots.
    pub history: &'a [ContactHistory],
    /// Particle ids.
    pub ids: &'a [u32],
    /// Cell starts of the sorted grid.
    pub starts: &'a [u32],
}

/// Where the step writes the state after it.
pub struct Next<'a> {
    /// Positions.
    pub pos: &'a mut [Vec4],
    /// Velocities.
    pub vel: &'a mut [Vec4],
    /// Angular velocities and radii.
    pub spin: &'a mut [Vec4],
    /// Contact slots.
    pub history: &'a mut [ContactHistory],
}

/// What a step gives besides the state: contacts that found no slot, and each link's force and
/// torque (about its origin, world axes, N and N m) when asked.
#[derive(Default)]
pub struct Outcome {
    /// Contacts past [`CONTACT_SLOTS`] (computed without history).
    pub overflow: u32,
    /// Per link: the particles' force and torque on it.
    pub links: Vec<Wrench>,
}

/// One contact as the law sees it, from particle i's side.
struct Contact {
    /// Overlap, m.
    delta: f32,
    /// Unit normal from i towards the other body.
    n: Vec3,
    /// Velocity of the other body's contact point relative to i's.
    vc: Vec3,
    /// Effective mass, kg; radius, m; moment of inertia, kg m^2.
    m: f32,
    r: f32,
    inertia: f32,
    /// i's angular velocity relative to the other body's.
    w_rel: Vec3,
    /// i's lever to the contact point, m.
    lever: f32,
    /// Coulomb coefficient.
    mu: f32,
}

/// The force on i, its torque on i (tangential and rolling), and the new tangential spring.
fn law(u: &SimUniforms, c: &Contact, spring: Vec3) -> (Vec3, Vec3, Vec3) {
    let (sn, elastic) = match ContactModel::from_code(u.contact_model) {
        ContactModel::HertzMindlin => {
            let sn = 2.0 * u.normal_stiffness * (c.r * c.delta).sqrt();
            (sn, 2.0 / 3.0 * sn * c.delta)
        }
        _ => (u.normal_stiffness, u.normal_stiffness * c.delta),
    };
    let st = u.tangential_ratio * sn;
    let (gn, gt) = (u.damping_coef * (c.m * sn).sqrt(), u.damping_coef * (c.m * st).sqrt());
    let vn = c.vc.dot(c.n);
    let fn_mag = elastic - gn * vn;
    let vt = c.vc - vn * c.n;
    // The old spring turned into today's tangent plane, its length kept.
    let mut xi = spring - spring.dot(c.n) * c.n;
    let l = xi.length();
    if l > 0.0 {
        xi *= spring.length() / l;
    }
    xi += vt * u.dt;
    let mut ft = st * xi + gt * vt;
    let cap = c.mu * fn_mag.max(0.0);
    let ft_len = ft.length();
    if ft_len > cap {
        ft *= cap / ft_len;
        xi = if st > 0.0 { (ft - gt * vt) / st } else { Vec3::ZERO };
    }
    let mut torque = (c.lever * c.n).cross(ft);
    let wr = c.w_rel.length();
    if u.rolling_friction > 0.0 && wr > 0.0 {
        // Constant torque against the relative rotation, no larger than stops it in this step.
        let t = (u.rolling_friction * fn_mag.max(0.0) * c.r).min(c.inertia * wr / u.dt);
        torque -= t / wr * c.w_rel;
    }
    (ft - fn_mag * c.n, torque, xi)
}

/// A particle's mass and moment of inertia, from its radius and the density.
fn mass(u: &SimUniforms, r: f32) -> (f32, f32) {
    let m = u.particle_density * (4.0 / 3.0 * std::f32::consts::PI) * r * r * r;
    (m, 0.4 * m * r * r)
}

fn harmonic(a: f32, b: f32) -> f32 {
    a * b / (a + b)
}

/// Particle i's contacts, summed, and its slots after them.
struct Sums<'s> {
    u: &'s SimUniforms,
    old: &'s ContactHistory,
    /// Where the next search of `old` starts.
    cursor: usize,
    new: ContactHistory,
    used: usize,
    overflow: u32,
    force: Vec3,
    torque: Vec3,
}

impl Sums<'_> {
    /// The spring of the old slot with `key` (zero: a new contact). The contacts come in the
    /// order they were written last step, so the search starts after the last one found.
    fn spring(&mut self, key: u32) -> Vec3 {
        let at = self.cursor;
        let found = self.old[at..].iter().position(|s| s.key == key).map(|k| at + k);
        match found.or_else(|| self.old[..at].iter().position(|s| s.key == key)) {
            Some(k) => {
                self.cursor = k + 1;
                self.old[k].spring
            }
            None => Vec3::ZERO,
        }
    }

    fn add(&mut self, key: u32, c: &Contact) -> (Vec3, Vec3) {
        let spring = self.spring(key);
        let (f, t, xi) = law(self.u, c, spring);
        if self.used < CONTACT_SLOTS {
            self.new[self.used] = ContactSlot { spring: xi, key };
            self.used += 1;
        } else {
            self.overflow += 1;
        }
        self.force += f;
        self.torque += t;
        (f, t)
    }
}

/// The particle whose contacts are summed.
struct Me {
    i: usize,
    p: Vec3,
    v: Vec3,
    w: Vec3,
    r: f32,
    m: f32,
    inertia: f32,
}

/// Its contacts with the particles of the 27 neighbour cells.
fn particle_contacts(u: &SimUniforms, s: &Sorted, me: &Me, sums: &mut Sums) {
    let reach = me.r + u.particle_radius;
    for_neighbour_ranges(u, me.p, s.starts, false, |a, b| {
        for j in a..b {
            let d = s.pos[j].truncate() - me.p;
            let d2 = d.length_squared();
            // Most candidates are out of reach of the largest radius: their spin is not read.
            if j == me.i || d2 >= reach * reach || d2 == 0.0 {
                continue;
            }
            let sj = s.spin[j];
            let rs = me.r + sj.w;
            if d2 >= rs * rs {
                continue;
            }
            let dist = d2.sqrt();
            let (n, delta) = (d / dist, rs - dist);
            let (ci, cj) = (me.r - 0.5 * delta, sj.w - 0.5 * delta);
            let (mj, ij) = mass(u, sj.w);
            let wj = sj.truncate();
            let vc = s.vel[j].truncate() - me.v - (ci * me.w + cj * wj).cross(n);
            let (m, r, inertia) = (harmonic(me.m, mj), harmonic(me.r, sj.w), harmonic(me.inertia, ij));
            let c = Contact { delta, n, vc, m, r, inertia, w_rel: me.w - wj, lever: ci, mu: u.friction };
            sums.add(s.ids[j] + 1, &c);
        }
    });
}

/// Its contacts with the box's faces: -x, +x, -y, +y, -z, +z.
fn wall_contacts(u: &SimUniforms, me: &Me, sums: &mut Sums) {
    for face in 0..6u32 {
        let (a, upper) = ((face / 2) as usize, face % 2 == 1);
        let gap = if upper { u.world_max[a] - me.p[a] } else { me.p[a] - u.world_min[a] };
        if gap >= me.r {
            continue;
        }
        let delta = me.r - gap.max(0.0);
        let n = Vec3::AXES[a] * if upper { 1.0 } else { -1.0 };
        let lever = me.r - 0.5 * delta;
        let vc = -me.v - (lever * me.w).cross(n);
        let c = Contact { delta, n, vc, m: me.m, r: me.r, inertia: me.inertia, w_rel: me.w, lever, mu: u.wall_friction };
        sums.add(WALL_KEY + face, &c);
    }
}

/// Its contacts with the collider spheres near it; with `links`, their reactions on each link.
fn collider_contacts(u: &SimUniforms, bodies: &Bodies, me: &Me, sums: &mut Sums, mut links: Option<&mut [Wrench]>) {
    for &k in bodies.near(me.p) {
        let sphere = &bodies.spheres[k as usize];
        let d = sphere.center - me.p;
        let (d2, rs) = (d.length_squared(), me.r + sphere.radius);
        if sphere.radius <= 0.0 || d2 >= rs * rs || d2 == 0.0 {
            continue;
        }
        let dist = d2.sqrt();
        let (n, delta) = (d / dist, rs - dist);
        let lever = me.r - 0.5 * delta;
        let vc = surface_velocity(sphere, -n * (sphere.radius - 0.5 * delta)) - me.v - (lever * me.w).cross(n);
        let r = harmonic(me.r, sphere.radius);
        let c = Contact { delta, n, vc, m: me.m, r, inertia: me.inertia, w_rel: me.w - sphere.spin, lever, mu: u.wall_friction };
        let (f, t) = sums.add(COLLIDER_KEY + k, &c);
        if let Some(acc) = links.as_deref_mut() {
            // The reaction: -f at the contact point, and the rolling torque's opposite.
            let link = &mut acc[sphere.link as usize];
            let arm = me.p + lever * n - bodies.links[sphere.link as usize].origin;
            link.force -= f;
            link.torque -= arm.cross(f) + (t - (lever * n).cross(f - f.dot(n) * n));
        }
    }
}

/// Particle i's state after the step, its overflow, and (when `links` is given) its force and
/// torque on each collider's link added there.
fn advance(
    u: &SimUniforms,
    bodies: &Bodies,
    s: &Sorted,
    i: usize,
    links: Option<&mut [Wrench]>,
) -> (Vec4, Vec4, Vec4, ContactHistory, u32) {
    let w4 = s.spin[i];
    let (m, inertia) = mass(u, w4.w);
    let me = Me { i, p: s.pos[i].truncate(), v: s.vel[i].truncate(), w: w4.truncate(), r: w4.w, m, inertia };
    let new = [ContactSlot::default(); CONTACT_SLOTS];
    let mut sums = Sums { u, old: &s.history[i], cursor: 0, new, used: 0, overflow: 0, force: Vec3::ZERO, torque: Vec3::ZERO };
    particle_contacts(u, s, &me, &mut sums);
    wall_contacts(u, &me, &mut sums);
    collider_contacts(u, bodies, &me, &mut sums, links);
    let vel = (me.v + u.dt * (sums.force / m + u.gravity)) * u.drag_factor;
    let spin = me.w + u.dt * sums.torque / inertia;
    let moved = me.p + vel * u.dt;
    // A centre past a wall (a fast particle) is put back on it, its outward speed taken.
    let pos = moved.clamp(u.world_min, u.world_max);
    let vel = Vec3::select(pos.cmpne(moved), Vec3::ZERO, vel);
    (pos.extend(0.0), vel.extend(0.0), spin.extend(me.r), sums.new, sums.overflow)
}

/// One step of every particle from `s` into `out`; with `measure`, each link's force and torque.
/// Chunks of 256 particles go to the threads; a single chunk runs on the caller's thread
/// (handing it to the pool and waiting cost more than a few hundred particles' step).
pub fn step(u: &SimUniforms, bodies: &Bodies, s: &Sorted, out: Next, measure: bool) -> Outcome {
    let links = if measure && !bodies.spheres.is_empty() { bodies.links.len() } else { 0 };
    let Next { pos, vel, spin, history } = out;
    let chunk = |c: usize, pos: &mut [Vec4], vel: &mut [Vec4], spin: &mut [Vec4], history: &mut [ContactHistory]| {
        let mut o = Outcome { overflow: 0, links: vec![Wrench::default(); links] };
        for k in 0..pos.len() {
            let acc = if links > 0 { Some(o.links.as_mut_slice()) } else { None };
            let (p, v, w, h, over) = advance(u, bodies, s, c * CHUNK + k, acc);
            (pos[k], vel[k], spin[k], history[k]) = (p, v, w, h);
            o.overflow += over;
        }
        o
    };
    if pos.len() <= CHUNK {
        return chunk(0, pos, vel, spin, history);
    }
    let chunks =
        pos.par_chunks_mut(CHUNK).zip(vel.par_chunks_mut(CHUNK)).zip(spin.par_chunks_mut(CHUNK)).zip(history.par_chunks_mut(CHUNK));
    chunks.enumerate().map(|(c, (((pos, vel), spin), history))| chunk(c, pos, vel, spin, history)).reduce(
        || Outcome { overflow: 0, links: vec![Wrench::default(); links] },
        |mut a, b| {
            a.overflow += b.overflow;
            a.links.iter_mut().zip(&b.links).for_each(|(x, y)| {
                x.force += y.force;
                x.torque += y.torque;
            });
            a
        },
    )
}

/// Particles a thread steps at a time.
const CHUNK: usize = 256;

/// Adds one step's link forces (world axes, N) to the impulses, in each link's axes.
pub fn accumulate(u: &SimUniforms, bodies: &Bodies, links: &[Wrench], acc: &mut [Wrench]) {
    for ((l, w), a) in bodies.links.iter().zip(links).zip(acc.iter_mut()) {
        let back = Quat::from_vec4(l.rotation).conjugate();
        a.force += u.dt * (back * w.force);
        a.torque += u.dt * (back * w.torque);
    }
}
