/*!
CPU twin of `shaders/collide.wgsl`: DEM contacts over the 27 neighbour cells plus the collider.
*/

use glam::{IVec3, Vec3, Vec4};
use rayon::prelude::*;

use super::hash::{cell_coord, cell_hash};
use crate::layout::SimUniforms;

/// The sample's `collideSpheres` with the time-step-free coefficients: the acceleration of A from
/// its contact with B (multiply by dt for the velocity change). Zero when apart or coincident.
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn collide_spheres(u: &SimUniforms, pa: Vec3, pb: Vec3, va: Vec3, vb: Vec3, ra: f32, rb: f32, attraction: f32) -> Vec3 {
    let rel = pb - pa;
    let d2 = rel.dot(rel);
    let cd = ra + rb;
    if d2 >= cd * cd || d2 == 0.0 {
        return Vec3::ZERO;
    }
    let dist = d2.sqrt();
    let n = rel / dist;
    let rv = vb - va;
    let tv = rv - rv.dot(n) * n;
    -u.stiffness * (cd - dist) * n + u.damping * rv + u.shear * tv + attraction * rel
}

/// The collider sphere's acceleration of a particle (attraction 0).
#[inline]
pub fn collider_force(u: &SimUniforms, p: Vec3, v: Vec3) -> Vec3 {
    collide_spheres(u, p, u.collider_center, v, u.collider_velocity, u.particle_radius, u.collider_radius, 0.0)
}

/// Visits the 27 neighbour cells of `p`'s cell in the shaders' order (z, then y, then x).
#[inline]
fn for_neighbour_cells(u: &SimUniforms, p: Vec3, mut f: impl FnMut(u32)) {
    let c = cell_coord(u, p);
    for z in -1..=1 {
        for y in -1..=1 {
            for x in -1..=1 {
                f(cell_hash(u, c + IVec3::new(x, y, z)));
            }
        }
    }
}

/// Grid built by the counting sort: `pos`/`vel` in cell order, cells as start + count.
pub fn collide_sorted(u: &SimUniforms, pos: &[Vec4], vel: &[Vec4], starts: &[u32], counts: &[u32], out: &mut [Vec4]) {
    out.par_iter_mut().with_min_len(256).enumerate().for_each(|(i, o)| {
        let (p, v) = (pos[i].truncate(), vel[i].truncate());
        let mut f = Vec3::ZERO;
        for_neighbour_cells(u, p, |h| {
            let s = starts[h as usize] as usize;
            for j in s..s + counts[h as usize] as usize {
                if j != i {
                    f += collide_spheres(u, p, pos[j].truncate(), v, vel[j].truncate(), u.particle_radius, u.particle_radius, u.attraction);
                }
            }
        });
        f += collider_force(u, p, v);
        *o = (v + u.dt * f).extend(0.0);
    });
}

/// Atomic grid: at most `max_per_cell` particle indices per cell.
pub fn collide_slots(u: &SimUniforms, pos: &[Vec4], vel: &[Vec4], counts: &[u32], slots: &[u32], out: &mut [Vec4]) {
    let m = u.max_per_cell;
    out.par_iter_mut().with_min_len(256).enumerate().for_each(|(i, o)| {
        let (p, v) = (pos[i].truncate(), vel[i].truncate());
        let mut f = Vec3::ZERO;
        for_neighbour_cells(u, p, |h| {
            for k in 0..counts[h as usize].min(m) {
                let j = slots[(h * m + k) as usize] as usize;
                if j != i {
                    f += collide_spheres(u, p, pos[j].truncate(), v, vel[j].truncate(), u.particle_radius, u.particle_radius, u.attraction);
                }
            }
        });
        f += collider_force(u, p, v);
        *o = (v + u.dt * f).extend(0.0);
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::{CellOrder, GridConfig, GridStrategy};
    use crate::params::Preset;

    #[test]
    fn contact_is_antisymmetric_without_attraction() {
        let p = Preset::CudaSample.params();
        let g = GridConfig::new(&p, 2, GridStrategy::Sort, CellOrder::Linear, 4);
        let u = SimUniforms::new(&p, &g, Vec3::ZERO, 2);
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
