/*!
CPU twin of `shaders/collide.wgsl`: DEM contacts over the 27 neighbour cells plus the collider
(the shader then integrates; here [`super::integrate::integrate_into`] does).
*/

use glam::{IVec3, Vec3, Vec3A, Vec4};
use rayon::prelude::*;

use super::hash::{cell_coord, near_cell, wrap_cell, wrapped_hash};
use crate::bodies::Bodies;
use crate::layout::{Collider, SimUniforms};

/// The sample's `collideSpheres` with the time-step-free coefficients: the acceleration of A from
/// its contact with B (multiply by dt for the velocity change). Zero when apart or coincident.
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn collide_spheres(u: &SimUniforms, pa: Vec3, pb: Vec3, va: Vec3, vb: Vec3, ra: f32, rb: f32, attraction: f32) -> Vec3 {
    contact(u, pa.into(), pb.into(), va.into(), vb.into(), ra, rb, attraction).into()
}

/// [`collide_spheres`] on SIMD vectors (the hot loop).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn contact(u: &SimUniforms, pa: Vec3A, pb: Vec3A, va: Vec3A, vb: Vec3A, ra: f32, rb: f32, attraction: f32) -> Vec3A {
    let rel = pb - pa;
    let d2 = rel.dot(rel);
    let cd = ra + rb;
    if d2 >= cd * cd || d2 == 0.0 {
        return Vec3A::ZERO;
    }
    let dist = d2.sqrt();
    let n = rel / dist;
    let rv = vb - va;
    let tv = rv - rv.dot(n) * n;
    -u.stiffness * (cd - dist) * n + u.damping * rv + u.shear * tv + attraction * rel
}

/// The velocity of sphere `s`'s surface at `arm` from its centre (exactly its centre's when its
/// body does not turn). Twin: `surface_velocity` in common.wgsl.
#[inline(always)]
pub fn surface_velocity(s: &Collider, arm: Vec3) -> Vec3 {
    if s.spin == Vec3::ZERO {
        return s.velocity;
    }
    s.velocity + s.spin.cross(arm)
}

/// The point of sphere `c`'s surface towards a particle at `p`, from its centre: where the
/// particle meets it (the seed's law), as collide.wgsl takes it.
#[inline(always)]
pub fn arm_towards(c: &Collider, p: Vec3) -> Vec3 {
    let d = p - c.center;
    d * (c.radius / d.length_squared().max(1e-30).sqrt())
}

/// The velocity of sphere `c`'s surface at [`arm_towards`] `p` (its centre's, with no root taken,
/// when its body does not turn). Twin: `velocity_towards` in collide.wgsl.
#[inline(always)]
pub fn velocity_towards(c: &Collider, p: Vec3) -> Vec3 {
    if c.spin == Vec3::ZERO {
        return c.velocity;
    }
    surface_velocity(c, arm_towards(c, p))
}

/// The acceleration of a particle at `p` (velocity `v`) from sphere `c`.
#[inline(always)]
fn sphere_force(u: &SimUniforms, c: &Collider, p: Vec3, v: Vec3) -> Vec3 {
    collide_spheres(u, p, c.center, v, velocity_towards(c, p), u.particle_radius, c.radius, 0.0)
}

/// The colliders' acceleration of a particle (attraction 0): the spheres the broad phase lists
/// at `p`, in order, as `collider_force` in collide.wgsl sums them. (Inlined: called per
/// particle per step, and most particles have no sphere near.)
#[inline(always)]
pub fn collider_force(u: &SimUniforms, bodies: &Bodies, p: Vec3, v: Vec3) -> Vec3 {
    let mut f = Vec3::ZERO;
    for &k in bodies.near(p) {
        let c = &bodies.spheres[k as usize];
        f += sphere_force(u, c, p, v);
    }
    f
}

/// Visits the 27 neighbour cells of `p`'s cell in the shaders' order (z, then y, then x).
#[inline]
fn for_neighbour_cells(u: &SimUniforms, p: Vec3, mut f: impl FnMut(u32)) {
    let c = wrap_cell(u, cell_coord(u, p));
    for z in -1..=1 {
        for y in -1..=1 {
            for x in -1..=1 {
                f(wrapped_hash(u, near_cell(u, c, IVec3::new(x, y, z))));
            }
        }
    }
}

/// Visits the particles of the 27 neighbour cells of the sorted grid as index ranges, in the
/// shaders' order. The three cells of a row (x-1, x, x+1) are adjacent in sorted order unless
/// the row wraps, so they are one range. `forward_only` may skip rows whose
/// particles all come before the cell's own in sorted order.
#[inline]
pub(crate) fn for_neighbour_ranges(u: &SimUniforms, p: Vec3, starts: &[u32], forward_only: bool, mut f: impl FnMut(usize, usize)) {
    let c = wrap_cell(u, cell_coord(u, p));
    let g = u.grid_size.as_ivec3();
    if c.cmpge(IVec3::ONE).all() && c.cmplt(g - 1).all() {
        // Interior cell: no coordinate wraps, rows are at fixed offsets.
        let base = wrapped_hash(u, c) as usize;
        let (gx, gxy) = (g.x as usize, (g.x * g.y) as usize);
        let rows = [base - gxy - gx, base - gxy, base - gxy + gx, base - gx, base, base + gx, base + gxy - gx, base + gxy, base + gxy + gx];
        // Rows before the particle's own hold only particles before it in sorted order.
        let first = if forward_only { 4 } else { 0 };
        for row in &rows[first..] {
            f(starts[row - 1] as usize, starts[row + 2] as usize);
        }
        return;
    }
    let contiguous = c.x >= 1 && c.x + 1 < g.x;
    for z in -1..=1 {
        for y in -1..=1 {
            if contiguous {
                let l = wrapped_hash(u, near_cell(u, c, IVec3::new(-1, y, z))) as usize;
                f(starts[l] as usize, starts[l + 3] as usize);
            } else {
                for x in -1..=1 {
                    let h = wrapped_hash(u, near_cell(u, c, IVec3::new(x, y, z))) as usize;
                    f(starts[h] as usize, starts[h + 1] as usize);
                }
            }
        }
    }
}

/// The colliders' acceleration of a particle, as [`collider_force`], adding the force and torque
/// each contact exerts on its sphere's link to `links` (world axes, about the link's origin,
/// per unit particle mass: the contacts of `wrench.wgsl`, the lever to the sphere's surface
/// towards the particle).
#[inline(always)]
fn collider_force_felt(u: &SimUniforms, bodies: &Bodies, p: Vec3, v: Vec3, links: &mut [(Vec3, Vec3)]) -> Vec3 {
    let mut f = Vec3::ZERO;
    for &k in bodies.near(p) {
        let c = &bodies.spheres[k as usize];
        let a = sphere_force(u, c, p, v);
        if a != Vec3::ZERO {
            let lever = c.center + arm_towards(c, p) - bodies.links[c.link as usize].origin;
            let l = &mut links[c.link as usize];
            l.0 -= a;
            l.1 -= lever.cross(a);
            f += a;
        }
    }
    f
}

/// Grid built by the counting sort: `pos`/`vel` in cell order, cell `h` spans
/// `starts[h]..starts[h + 1]` (`starts` has the sentinel `starts[cells] = n`). With
/// `bodies.measured`, returns each link's force and torque from this step's contacts (world
/// axes, per unit particle mass), summed where the contacts are found: the wrench stage's sums
/// without its second pass over the spheres' cells.
///
/// Each pair is evaluated once (j > i in sorted order) and applied to both particles: the
/// contact term is exactly antisymmetric in f32, so this equals the shader's full loop up to the
/// order of summation. Each rayon task owns a slice of `i` and a private accumulator.
pub fn collide_sorted(
    u: &SimUniforms,
    bodies: &Bodies,
    pos: &[Vec4],
    vel: &[Vec4],
    starts: &[u32],
    out: &mut [Vec4],
) -> Option<Vec<(Vec3, Vec3)>> {
    let n = pos.len();
    let r = u.particle_radius;
    let cd2 = 4.0 * r * r;
    let tasks = rayon::current_num_threads().clamp(1, n.div_ceil(1024).max(1));
    let per = n.div_ceil(tasks);
    let acc = (0..tasks)
        .into_par_iter()
        .map(|t| {
            let mut acc = vec![Vec3A::ZERO; n];
            for i in t * per..((t + 1) * per).min(n) {
                let (p, v) = (Vec3A::from_vec4(pos[i]), Vec3A::from_vec4(vel[i]));
                let mut f = Vec3A::ZERO;
                for_neighbour_ranges(u, p.into(), starts, true, |s, e| {
                    let s = s.max(i + 1);
                    for j in s..e.max(s) {
                        let q = Vec3A::from_vec4(pos[j]);
                        if (q - p).length_squared() < cd2 {
                            let c = contact(u, p, q, v, Vec3A::from_vec4(vel[j]), r, r, u.attraction);
                            f += c;
                            acc[j] -= c;
                        }
                    }
                });
                acc[i] += f;
            }
            acc
        })
        .reduce_with(|mut a, b| {
            a.iter_mut().zip(&b).for_each(|(x, y)| *x += *y);
            a
        })
        .unwrap_or_default();
    if !bodies.measured || bodies.spheres.is_empty() {
        out.par_iter_mut().with_min_len(1024).enumerate().for_each(|(i, o)| {
            let (p, v) = (pos[i].truncate(), vel[i].truncate());
            let f = Vec3::from(acc[i]) + collider_force(u, bodies, p, v);
            *o = (v + u.dt * f).extend(0.0);
        });
        return None;
    }
    let none = || vec![(Vec3::ZERO, Vec3::ZERO); bodies.links.len()];
    let sums = out
        .par_iter_mut()
        .with_min_len(1024)
        .enumerate()
        .fold(none, |mut links, (i, o)| {
            let (p, v) = (pos[i].truncate(), vel[i].truncate());
            let f = Vec3::from(acc[i]) + collider_force_felt(u, bodies, p, v, &mut links);
            *o = (v + u.dt * f).extend(0.0);
            links
        })
        .reduce(none, |mut a, b| {
            for (x, y) in a.iter_mut().zip(b) {
                x.0 += y.0;
                x.1 += y.1;
            }
            a
        });
    Some(sums)
}

/// Atomic grid: at most `max_per_cell` particle indices per cell.
pub fn collide_slots(u: &SimUniforms, bodies: &Bodies, pos: &[Vec4], vel: &[Vec4], counts: &[u32], slots: &[u32], out: &mut [Vec4]) {
    let (m, r) = (u.max_per_cell, u.particle_radius);
    out.par_iter_mut().with_min_len(256).enumerate().for_each(|(i, o)| {
        let (p, v) = (Vec3A::from_vec4(pos[i]), Vec3A::from_vec4(vel[i]));
        let mut f = Vec3A::ZERO;
        for_neighbour_cells(u, p.into(), |h| {
            for k in 0..counts[h as usize].min(m) {
                let j = slots[(h * m + k) as usize] as usize;
                if j != i {
                    f += contact(u, p, Vec3A::from_vec4(pos[j]), v, Vec3A::from_vec4(vel[j]), r, r, u.attraction);
                }
            }
        });
        let f = Vec3::from(f) + collider_force(u, bodies, p.into(), v.into());
        *o = (Vec3::from(v) + u.dt * f).extend(0.0);
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::{GridConfig, GridStrategy};
    use crate::params::Preset;

    #[test]
    fn contact_is_antisymmetric_without_attraction() {
        let p = Preset::CudaSample.params();
        let g = GridConfig::new(&p, 2, GridStrategy::Sort, 4);
        let u = Bodies::default().uniforms(&p, &g, 2);
        let (a, b) = (Vec3::new(0.0, 0.0, 0.0), Vec3::new(0.02, 0.01, 0.0));
        let (va, vb) = (Vec3::new(0.01, 0.0, 0.003), Vec3::new(-0.02, 0.004, 0.0));
        let r = p.particle_radius;
        let fab = collide_spheres(&u, a, b, va, vb, r, r, 0.0);
        let fba = collide_spheres(&u, b, a, vb, va, r, r, 0.0);
        assert!(fab.length() > 0.0);
        assert!((fab + fba).length() < 1e-7);
        // Apart: nothing. Coincident: nothing (no NaN).
        assert_eq!(collide_spheres(&u, a, a + Vec3::X, va, vb, r, r, 0.0), Vec3::ZERO);
        assert_eq!(collide_spheres(&u, a, a, va, vb, r, r, 0.0), Vec3::ZERO);
    }
}
