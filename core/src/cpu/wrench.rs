/*!
CPU twin of `shaders/wrench.wgsl`: the force and torque the particles exert on each collider
sphere (visiting the grid cells the sphere reaches, as the shader does), then each link's sum
turned into its frame and added, as an impulse, to the link's accumulator.
*/

use glam::{IVec3, Quat, Vec3, Vec4};
use rayon::prelude::*;

use super::collide::{arm_towards, collide_spheres, surface_velocity};
use super::hash::{cell_coord, cell_hash};
use crate::bodies::Bodies;
use crate::layout::{Collider, SimUniforms, Wrench};

/// The grid the particles of a step are found in.
#[derive(Clone, Copy)]
pub enum Cells<'a> {
    /// Counting sort: cell `h` spans `starts[h]..starts[h + 1]` of the sorted state.
    Sorted(&'a [u32]),
    /// Atomic grid: at most `max_per_cell` slots per cell.
    Slots {
        /// Particles per cell (may exceed the slots).
        counts: &'a [u32],
        /// The slots.
        slots: &'a [u32],
    },
}

impl Cells<'_> {
    /// Calls `f` with every particle of cell `h`.
    fn each(&self, u: &SimUniforms, h: u32, f: &mut impl FnMut(usize)) {
        match *self {
            Cells::Sorted(starts) => (starts[h as usize]..starts[h as usize + 1]).for_each(|j| f(j as usize)),
            Cells::Slots { counts, slots } => {
                let m = u.max_per_cell;
                (0..counts[h as usize].min(m)).for_each(|k| f(slots[(h * m + k) as usize] as usize));
            }
        }
    }
}

/// The cells (unwrapped, inclusive) where a particle touching sphere `s` can be: its reach
/// clipped to the world box, at most one grid's width per axis (so that no wrapped cell is
/// visited twice). Twin: `sphere_cells` in wrench.wgsl.
pub fn sphere_cells(u: &SimUniforms, s: &Collider) -> (IVec3, IVec3) {
    let r = s.radius + u.particle_radius * 1.001;
    let lo = cell_coord(u, (s.center - r).clamp(u.world_min, u.world_max));
    let hi = cell_coord(u, (s.center + r).clamp(u.world_min, u.world_max));
    (lo, hi.min(lo + u.grid_size.as_ivec3() - 1))
}

/// The force and torque (about its link's origin) that the particles exert on sphere `s`, in
/// the model's units (acceleration: multiply by the particle mass), world axes. The lever of
/// each contact is the point of the sphere's surface towards the particle. A sphere of radius 0
/// is none (the particles do not see it either).
pub fn sphere_wrench(u: &SimUniforms, bodies: &Bodies, s: &Collider, pos: &[Vec4], vel: &[Vec4], cells: Cells) -> Wrench {
    if s.radius <= 0.0 {
        return Wrench::default();
    }
    let o = bodies.links[s.link as usize].origin;
    let (lo, hi) = sphere_cells(u, s);
    let (mut f, mut t) = (Vec3::ZERO, Vec3::ZERO);
    let reach2 = (s.radius + u.particle_radius).powi(2);
    let mut visit = |j: usize| {
        let p = pos[j].truncate();
        let d = p - s.center;
        let l2 = d.length_squared();
        if l2 < reach2 && l2 > 0.0 {
            let arm = arm_towards(s, p);
            let a = collide_spheres(u, p, s.center, vel[j].truncate(), surface_velocity(s, arm), u.particle_radius, s.radius, 0.0);
            let lever = s.center + arm - o;
            f -= a;
            t -= lever.cross(a);
        }
    };
    for z in lo.z..=hi.z {
        for y in lo.y..=hi.y {
            for x in lo.x..=hi.x {
                cells.each(u, cell_hash(u, IVec3::new(x, y, z)), &mut visit);
            }
        }
    }
    Wrench { force: f, torque: t, ..Wrench::default() }
}

/// One step's wrenches: every sphere's, then each link's sum in its own axes, times the
/// particle mass and dt, added to `acc` (one impulse per link). `pos`/`vel` are the state the
/// step's collide read.
pub fn accumulate(u: &SimUniforms, bodies: &Bodies, pos: &[Vec4], vel: &[Vec4], cells: Cells, acc: &mut [Wrench]) {
    let sums: Vec<Wrench> = bodies.spheres.par_iter().map(|s| sphere_wrench(u, bodies, s, pos, vel, cells)).collect();
    let links: Vec<(Vec3, Vec3)> = bodies
        .links
        .iter()
        .map(|l| {
            sums[l.first as usize..(l.first + l.count) as usize]
                .iter()
                .fold((Vec3::ZERO, Vec3::ZERO), |(f, t), w| (f + w.force, t + w.torque))
        })
        .collect();
    add_links(u, bodies, &links, acc);
}

/// Each link's force and torque of one step (world axes, per unit particle mass) into its
/// frame's axes, times the particle mass and dt, added to `acc`: the wrench stage's last part,
/// which the sorted collide's fused sums ([`super::collide::collide_sorted`]) share.
pub fn add_links(u: &SimUniforms, bodies: &Bodies, links: &[(Vec3, Vec3)], acc: &mut [Wrench]) {
    let k = u.particle_mass * u.dt;
    for ((l, (f, t)), a) in bodies.links.iter().zip(links).zip(acc.iter_mut()) {
        let back = Quat::from_vec4(l.rotation).conjugate();
        a.force += k * (back * *f);
        a.torque += k * (back * *t);
    }
}
