/*!
CPU twin of `integrate_body` in `shaders/common.wgsl` (run by the collide shader after the
contacts): Euler step with gravity, drag and the box walls.
*/

use glam::{Vec3, Vec4};
use rayon::prelude::*;

use crate::layout::SimUniforms;

/// One particle: `v += g*dt; v *= exp(-drag*dt); p += v*dt`, then clamp at each wall of the box
/// (minus the radius) and reflect that velocity component with `wall_restitution`.
#[inline]
pub fn integrate_one(u: &SimUniforms, pos: &mut Vec4, vel: &mut Vec4) {
    let mut v = vel.truncate() + u.gravity * u.dt;
    v *= u.drag_factor;
    let mut p = pos.truncate() + v * u.dt;
    let lo = u.world_min + u.particle_radius;
    let hi = u.world_max - u.particle_radius;
    let above = p.cmpgt(hi);
    p = Vec3::select(above, hi, p);
    v = Vec3::select(above, v * -u.wall_restitution, v);
    let below = p.cmplt(lo);
    p = Vec3::select(below, lo, p);
    v = Vec3::select(below, v * -u.wall_restitution, v);
    *pos = p.extend(0.0);
    *vel = v.extend(0.0);
}

/// All particles from `pos_in` into `pos_out`, velocities in place (the collide stage's fused
/// tail: the velocities come from collide).
pub fn integrate_into(u: &SimUniforms, pos_in: &[Vec4], pos_out: &mut [Vec4], vel: &mut [Vec4]) {
    pos_out.par_iter_mut().zip(pos_in).zip(vel.par_iter_mut()).with_min_len(1024).for_each(|((o, p), v)| {
        *o = *p;
        integrate_one(u, o, v);
    });
}
