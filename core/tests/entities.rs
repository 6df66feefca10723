//! Free bodies in the pile (CPU reference; `gpu_entities.rs` runs them against the GPU): a heavy
//! ball carried by the pile, floating and sinking by density, momentum through a block of
//! particles, walls and other bodies.

mod common;

use common::entities::{ball, settled_pile, with_ball_room};
use glam::{Quat, Vec3};
use particle_sim_core::cpu::CpuEngine;
use particle_sim_core::entities::{BodyState, Entity, Motion, Shape};
use particle_sim_core::params::{Preset, SimParams};
use particle_sim_core::sim::{GridOptions, Simulation};

#[test]
fn a_heavy_ball_dropped_on_the_pile_comes_to_rest_carried_at_its_weight() {
    let (p, state) = settled_pile();
    let mut sim = Simulation::new(Box::new(CpuEngine::new()), p, state.len() as u32, GridOptions::default(), 1).unwrap();
    sim.load(state).unwrap();
    // 0.1 m radius, twice the particles' density, dropped from above the pile.
    let top = sim.snapshot().unwrap().particles.pos.iter().map(|q| q.z).fold(0.0f32, f32::max);
    sim.spawn(ball("ball", 0.1, 2.0 * p.particle_density, Vec3::new(0.0, 0.0, top + 0.3))).unwrap();
    sim.step(3000).unwrap();
    sim.take_entity_contacts();
    let steps = (1.0 / p.dt).round() as u32;
    sim.step(steps).unwrap();
    let (f, _, over) = sim.take_entity_contacts()[0];
    let e = &sim.entities()[0];
    let weight = e.shape.mass * 9.81;
    eprintln!(
        "ball at z {:.3} (pile top {top:.3}), speed {:.2e}; contact {f} over {over:.3} s, weight {weight:.2} N",
        e.com().z,
        e.state.velocity.length()
    );
    assert!((over - 1.0).abs() < 1e-3);
    assert!((f.z / weight - 1.0).abs() < 0.05, "mean contact force {} N vs weight {weight} N", f.z);
    assert!(f.truncate().length() < 0.05 * weight, "sideways {f}");
    // It came in at over 2 m/s; in the seed's frictionless pile it may still creep.
    assert!(e.state.velocity.length() < 0.05, "no longer falling: {}", e.state.velocity);
}

#[test]
fn a_light_ball_rises_above_a_heavy_one_started_at_the_same_depth() {
    let (p, state) = settled_pile();
    let top = state.pos.iter().map(|q| q.z).fold(0.0f32, f32::max);
    let depth = 0.45 * top;
    let (light, heavy) = (Vec3::new(-0.4, 0.0, depth), Vec3::new(0.4, 0.0, depth));
    let state = with_ball_room(&p, state, &[(light, 0.1), (heavy, 0.1)]);
    let mut sim = Simulation::new(Box::new(CpuEngine::new()), p, state.len() as u32, GridOptions::default(), 1).unwrap();
    sim.load(state).unwrap();
    // The settled pile's bulk density is about 60% of the particles'.
    sim.spawn(ball("light", 0.1, 0.1 * p.particle_density, light)).unwrap();
    sim.spawn(ball("heavy", 0.1, 3.0 * p.particle_density, heavy)).unwrap();
    sim.step(6000).unwrap();
    let (zl, zh) = (sim.entity("light").unwrap().com().z, sim.entity("heavy").unwrap().com().z);
    eprintln!("started at z {depth:.3} in a pile {top:.3} deep: light at {zl:.3}, heavy at {zh:.3}");
    assert!(zl > depth - 0.01 && zh < depth - 0.03, "light {zl}, heavy {zh}, from {depth}");
    assert!(zl - zh > 0.05, "light {zl} vs heavy {zh}");
}

/// Gravity and drag off, a still block of particles far from the walls, a ball thrown through
/// it at `offset` from the block's centre line: momentum and angular momentum, particles and
/// ball, at the start and after the passage.
fn through_a_block(model: &str, offset: f32) -> ((Vec3, Vec3), (Vec3, Vec3)) {
    let mut p: SimParams = Preset::Default.params();
    // (linear: a dt within its contact time's 1/20)
    p.dt = if model == "cuda_sample" { 5e-4 } else { 2.5e-4 };
    p.set_str("contact_model", model).unwrap();
    p.gravity = Vec3::ZERO;
    p.drag = 0.0;
    p.collider_radius = 0.0;
    // Particles leave the ball at up to twice its speed: within 1.3 s they reach no wall.
    p.world_min = Vec3::splat(-3.0);
    p.world_max = Vec3::splat(3.0);
    let r = p.particle_radius;
    // A slab 3 particles thick across the ball's way, 14 x 14 wide.
    let mut pos = Vec::new();
    for i in 0..3 {
        for j in 0..14 {
            for k in 0..14 {
                let q = (Vec3::new(i as f32 - 1.0, j as f32 - 6.5, k as f32 - 6.5)) * 2.0 * r;
                pos.push(q.extend(1.0));
            }
        }
    }
    let n = pos.len();
    let state = particle_sim_core::particles::Particles::new(pos, vec![glam::Vec4::ZERO; n]);
    let mut sim = Simulation::new(Box::new(CpuEngine::new()), p, n as u32, GridOptions::default(), 1).unwrap();
    sim.load(state).unwrap();
    // Heavier than the slab and slow enough that no particle passes into it.
    let mut b = ball("ball", 0.1, 4.0 * p.particle_density, Vec3::new(-0.25, offset, 0.0));
    b.state.velocity = Vec3::new(1.5, 0.0, 0.0);
    sim.spawn(b).unwrap();
    let before = momenta(&mut sim);
    sim.step((0.65 / p.dt) as u32).unwrap();
    let after = momenta(&mut sim);
    let e = &sim.entities()[0];
    eprintln!("{model}: the ball at {} leaves at {} m/s", e.com(), e.state.velocity);
    assert!(e.com().x > 0.2, "the ball went through: {}", e.com());
    assert!(e.state.velocity.x < 1.4, "it gave the block momentum: {}", e.state.velocity);
    (before, after)
}

/// Total momentum and angular momentum about the origin (the system's centre at the start is
/// near it; both are conserved about any fixed point) of particles (with their spin under a
/// granular law) and entities.
fn momenta(sim: &mut Simulation) -> (Vec3, Vec3) {
    let p = *sim.params();
    let s = sim.snapshot().unwrap().particles;
    let m = p.particle_mass();
    let (mut lin, mut ang) = (Vec3::ZERO, Vec3::ZERO);
    for (k, (x, v)) in s.pos.iter().zip(&s.vel).enumerate() {
        let (x, v) = (x.truncate(), v.truncate());
        lin += m * v;
        ang += m * x.cross(v);
        if let Some(w) = s.spin.get(k) {
            ang += 0.4 * m * w.w * w.w * w.truncate();
        }
    }
    for e in sim.entities() {
        lin += e.shape.mass * e.state.velocity;
        ang += e.shape.mass * e.com().cross(e.state.velocity) + e.inertia_world() * e.state.spin;
    }
    (lin, ang)
}

#[test]
fn momentum_passes_from_the_ball_to_the_particles_exactly() {
    for model in ["cuda_sample", "linear"] {
        let ((p0, _), (p1, _)) = through_a_block(model, 0.0);
        eprintln!("{model}: momentum {p0} -> {p1}");
        assert!((p1 - p0).length() < 0.01 * p0.length(), "{model}: {p0} -> {p1}");
    }
}

/// Under a granular law, where particles spin (the seed's do not: the couple of its shear
/// force at the contact leaves the system, 2.6% of this hit's).
#[test]
fn angular_momentum_of_an_off_centre_hit_is_kept() {
    let ((_, l0), (_, l1)) = through_a_block("linear", 0.1);
    eprintln!("linear: angular momentum {l0} -> {l1}");
    assert!(l0.length() > 1e-3);
    assert!((l1 - l0).length() < 0.02 * l0.length(), "{l0} -> {l1}");
}

#[test]
fn bodies_bounce_off_the_walls_and_each_other_and_a_static_one_stays() {
    let mut p = Preset::Default.params();
    p.collider_radius = 0.0;
    let mut sim = Simulation::new(Box::new(CpuEngine::new()), p, 1, GridOptions::default(), 1).unwrap();
    let mut a = ball("a", 0.1, 1000.0, Vec3::new(-0.4, 0.0, 0.5));
    a.state.velocity = Vec3::new(2.0, 0.0, 0.0);
    sim.spawn(a).unwrap();
    sim.spawn(ball("b", 0.1, 1000.0, Vec3::new(0.0, 0.0, 0.5))).unwrap();
    let rock =
        Entity::new("rock".into(), Motion::Static, Shape::ball(0.1, 1000.0), BodyState::at(Vec3::new(0.5, 0.5, 0.3), Quat::IDENTITY));
    sim.spawn(rock).unwrap();
    sim.step(400).unwrap();
    let (ea, eb) = (sim.entity("a").unwrap(), sim.entity("b").unwrap());
    eprintln!("a {} v {}, b {} v {}", ea.com(), ea.state.velocity, eb.com(), eb.state.velocity);
    // The hit passed a's momentum (restitution 0.5 between bodies) to b, which is rolling away.
    assert!(eb.state.velocity.x > 0.3 && ea.state.velocity.x < eb.state.velocity.x);
    sim.step(4000).unwrap();
    for e in sim.entities() {
        let c = e.com();
        assert!(c.z > 0.09 && c.z < 0.2 || e.motion == Motion::Static, "{} on the floor: {c}", e.name);
        assert!((c - p.world_min).min_element() > 0.09 && (p.world_max - c).min_element() > 0.09, "{} inside: {c}", e.name);
    }
    assert_eq!(sim.entity("rock").unwrap().com(), Vec3::new(0.5, 0.5, 0.3));
}

#[test]
fn past_the_entity_bound_a_spawn_is_refused_and_nothing_changes() {
    let p = Preset::Default.params();
    let mut sim = Simulation::new(Box::new(CpuEngine::new()), p, 1, GridOptions::default(), 1).unwrap();
    for k in 0..particle_sim_core::entities::MAX_ENTITIES {
        sim.spawn(ball(&format!("b{k}"), 0.01, 1000.0, Vec3::new(0.0, 0.0, 0.5))).unwrap();
    }
    let before = sim.packed_bodies().clone();
    let e = sim.spawn(ball("one_more", 0.01, 1000.0, Vec3::new(0.0, 0.0, 0.5))).unwrap_err();
    assert!(e.to_string().contains("no more can be spawned"), "{e}");
    assert_eq!(sim.packed_bodies(), &before);
    sim.delete_entity("b1").unwrap();
    let after_delete = sim.packed_bodies().clone();
    assert!(sim.spawn(ball("b0", 0.01, 1000.0, Vec3::ZERO)).is_err(), "a taken name");
    assert!(sim.spawn(ball("nan", 0.01, 1000.0, Vec3::new(f32::NAN, 0.0, 0.5))).is_err(), "a pose that is not finite");
    assert_eq!(sim.entities().len(), particle_sim_core::entities::MAX_ENTITIES - 1);
    assert_eq!(sim.packed_bodies(), &after_delete);
}

/// A ball turning about the vertical in a bed of particles: the particles meet its turning
/// surface, so their friction (the seed's shear dashpot, the granular laws' Coulomb spring)
/// brakes it and turns them with it. About the vertical the floor's point contact gives no
/// torque: the particles alone stop it. Returns the particles' angular momentum about its axis
/// after 0.02 s, and the ball's spin after 0.2 s, from 20 rad/s.
fn spun_in_a_bed(preset: Preset) -> (f32, f32) {
    let mut p = preset.params();
    p.collider_radius = 0.0;
    (p.world_min, p.world_max) = (Vec3::new(-0.25, -0.25, 0.0), Vec3::new(0.25, 0.25, 1.0));
    let mut sim = Simulation::new(Box::new(CpuEngine::new()), p, 2048, GridOptions::default(), 1).unwrap();
    sim.step((1.0 / p.dt) as u32).unwrap();
    let at = Vec3::new(0.0, 0.0, 0.1);
    let state = with_ball_room(&p, sim.snapshot().unwrap().by_id(), &[(at, 0.1)]);
    sim.load(state).unwrap();
    let mut b = ball("spun", 0.1, 2.0 * p.particle_density, at);
    b.state.spin = Vec3::new(0.0, 0.0, 20.0);
    sim.spawn(b).unwrap();
    sim.step((0.02 / p.dt) as u32).unwrap();
    let s = sim.snapshot().unwrap().particles;
    let (m, axis) = (p.particle_mass(), sim.entities()[0].com());
    let l: f32 = s.pos.iter().zip(&s.vel).map(|(x, v)| m * (x.truncate() - axis).cross(v.truncate()).z).sum();
    sim.step((0.18 / p.dt) as u32).unwrap();
    let spin = sim.entities()[0].state.spin;
    eprintln!("{preset:?}: the particles' angular momentum about the ball {l:.3e} after 0.02 s; its spin {spin} rad/s after 0.2 s");
    (l, spin.z)
}

#[test]
fn a_spinning_ball_is_braked_by_the_particles_it_turns() {
    for preset in [Preset::Pile, Preset::Default] {
        let (l, spin) = spun_in_a_bed(preset);
        assert!(l > 0.0, "{preset:?}: the particles turn the other way: {l}");
        // Drag alone (0.5/s) would leave 19.8 rad/s.
        assert!(spin.abs() < 10.0, "{preset:?}: still {spin} rad/s");
    }
}
