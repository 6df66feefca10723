//! What the entity tests share: a ball entity, the node's default pile settled, and room made in
//! it for balls started inside.

use glam::{Quat, Vec3, Vec4};
use particle_sim_core::cpu::CpuEngine;
use particle_sim_core::entities::{BodyState, Entity, Motion, Shape};
use particle_sim_core::params::{Preset, SimParams};
use particle_sim_core::particles::Particles;
use particle_sim_core::sim::{GridOptions, Simulation};

/// A dynamic ball of radius `r` and density `rho` at rest at `at`.
pub fn ball(name: &str, r: f32, rho: f32, at: Vec3) -> Entity {
    Entity::new(name.into(), Motion::Dynamic, Shape::ball(r, rho), BodyState::at(at, Quat::IDENTITY))
}

/// The node's default scene (16,384 particles, seed law) after 1.5 s: a settled pile.
pub fn settled_pile() -> (SimParams, Particles) {
    let mut p = Preset::Default.params();
    p.collider_radius = 0.0;
    let mut sim = Simulation::new(Box::new(CpuEngine::new()), p, 16_384, GridOptions::default(), 3).unwrap();
    sim.step(3000).unwrap();
    (p, sim.snapshot().unwrap().by_id())
}

/// `state` with the particles inside each ball (centre, radius) moved onto a lattice near the
/// box's top, from where they fall back onto the pile.
pub fn with_ball_room(p: &SimParams, mut state: Particles, balls: &[(Vec3, f32)]) -> Particles {
    let d = 2.0 * p.particle_radius;
    let across = ((p.world_max.x - p.world_min.x) / d) as usize - 1;
    let mut next = 0usize;
    for (x, v) in state.pos.iter_mut().zip(state.vel.iter_mut()) {
        if balls.iter().any(|(c, r)| x.truncate().distance(*c) < r + p.particle_radius) {
            let (i, j) = (next % across, next / across);
            let at = Vec3::new(
                p.world_min.x + d * (i as f32 + 1.0),
                0.5 * (p.world_min.y + p.world_max.y) + d * (j % 8) as f32,
                p.world_max.z - d * (1.0 + (j / 8) as f32),
            );
            *x = at.extend(x.w);
            *v = Vec4::new(0.0, 0.0, 0.0, v.w);
            next += 1;
        }
    }
    state
}
