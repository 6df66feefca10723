//! Free bodies on the GPU (software adapter) against the CPU reference: a heavy ball dropped
//! into a pile, turning, steps alike on both engines (the same wrench, the same body step), under the
//! seed's law and a granular one; a robot link's wrench beside it sums alike.

mod common;

use common::entities::ball;
use glam::{Quat, Vec3};
use particle_sim_core::bodies::{Body, Sphere};
use particle_sim_core::cpu::CpuEngine;
use particle_sim_core::engine::Engine;
use particle_sim_core::entities::Motion;
use particle_sim_core::params::{Preset, SimParams};
use particle_sim_core::particles::Particles;
use particle_sim_core::sim::{GridOptions, Simulation};

/// 4,096 particles of the default scene settled for 1.5 s under `model`.
fn pile(model: &str) -> (SimParams, Particles) {
    let mut p = Preset::Default.params();
    p.collider_radius = 0.0;
    if model != "cuda_sample" {
        p.set_str("material", "glass_beads").unwrap();
    }
    let mut sim = Simulation::new(Box::new(CpuEngine::new()), p, common::N, GridOptions::default(), 3).unwrap();
    sim.step((1.5 / p.dt) as u32).unwrap();
    (p, sim.snapshot().unwrap().by_id())
}

fn with_ball(engine: Box<dyn Engine>, p: SimParams, state: &Particles) -> Simulation {
    let mut s = Simulation::new(engine, p, state.len() as u32, GridOptions::default(), 1).unwrap();
    s.load(state.clone()).unwrap();
    let top = surface(state);
    let mut b =
        ball("ball", 0.08, 2.0 * p.particle_density, (top + Vec3::new(0.005, -0.003, 0.085)).clamp(p.world_min + 0.1, p.world_max - 0.1));
    b.state.velocity = Vec3::new(0.0, 0.0, -1.0);
    // Turning: the particles meet its surface's velocity (the spin's part included).
    b.state.spin = Vec3::new(6.0, -4.0, 10.0);
    // A robot link resting in the pile beside it: its wrench sums go on while the ball moves.
    let c = (top + Vec3::new(0.25, 0.0, -0.05)).clamp(p.world_min + 0.1, p.world_max - 0.1);
    let link = Body {
        origin: c,
        rotation: Quat::IDENTITY,
        spheres: vec![Sphere { center: c, radius: 0.06, velocity: Vec3::ZERO }],
        spin: Vec3::ZERO,
    };
    s.set_bodies(vec![link]).unwrap();
    s.measure_wrenches(true).unwrap();
    s.spawn(b).unwrap();
    s
}

/// The particle below which 99% of the particles are (a frictional heap's top is where its
/// block fell, not the box's centre).
fn surface(state: &Particles) -> Vec3 {
    let mut z: Vec<Vec3> = state.pos.iter().map(|q| q.truncate()).collect();
    z.sort_by(|a, b| a.z.total_cmp(&b.z));
    z[z.len() * 99 / 100]
}

#[test]
fn a_ball_dropped_into_the_pile_steps_alike_on_both_engines() {
    for model in ["cuda_sample", "linear"] {
        let (p, start) = pile(model);
        let mut a = with_ball(Box::new(CpuEngine::new()), p, &start);
        let mut b = with_ball(Box::new(common::gpu()), p, &start);
        let steps = (0.1 / p.dt) as u32;
        a.step(steps).unwrap();
        b.step(steps).unwrap();
        let (ea, eb) = (&a.entities()[0], &b.entities()[0]);
        eprintln!("{model}: surface {}, radius {}", surface(&start), p.particle_radius);
        eprintln!("{model}: after {steps} steps CPU {} v {}, GPU {} v {}", ea.com(), ea.state.velocity, eb.com(), eb.state.velocity);
        // Free fall would be at -1.96 m/s by now.
        assert!(ea.state.velocity.z > -1.6, "{model}: the pile slowed it: {}", ea.state.velocity);
        assert!(ea.com().distance(eb.com()) < 1e-4, "{model}: CPU {} vs GPU {}", ea.com(), eb.com());
        assert!(ea.state.velocity.distance(eb.state.velocity) < 2e-3 * ea.state.velocity.length().max(0.1), "{model}: velocities");
        assert!(ea.state.spin.distance(eb.state.spin) < 1e-2 * ea.state.spin.length().max(0.1), "{model}: spins");
        // The robot link's wrench, summed by the host between single steps on the CPU and by
        // the engine on the GPU, alike.
        let (ia, ib) = (a.take_impulses().unwrap(), b.take_impulses().unwrap());
        let (fa, fb) = (ia.mean(1).0, ib.mean(1).0);
        eprintln!("{model}: robot link force CPU {fa} GPU {fb}");
        assert!(fa.length() > 0.1 && fa.distance(fb) < 1e-2 * fa.length(), "{model}: robot link force CPU {fa} vs GPU {fb}");
        let (x, y) = (a.snapshot().unwrap().by_id(), b.snapshot().unwrap().by_id());
        assert!(common::max_diff(&x.pos, &y.pos) < 1e-3, "{model}: particles {}", common::max_diff(&x.pos, &y.pos));
    }
}

#[test]
fn bodies_hit_each_other_and_the_walls_alike_on_both_engines() {
    // Under the seed's law and a granular one, whose GPU steps run the bodies' step in two
    // halves inside other stages' dispatches.
    for model in ["cuda_sample", "linear"] {
        let mut p = Preset::Default.params();
        p.collider_radius = 0.0;
        if model != "cuda_sample" {
            p.set_str("material", "glass_beads").unwrap();
        }
        bodies_hit_alike(p);
    }
}

/// The walls', the pairs' and a static body's contacts (no particle near: one particle), on
/// both engines.
fn bodies_hit_alike(p: SimParams) {
    let run = |engine: Box<dyn Engine>| {
        let mut sim = Simulation::new(engine, p, 1, GridOptions::default(), 1).unwrap();
        let mut a = ball("a", 0.1, 1000.0, Vec3::new(-0.4, 0.02, 0.5));
        a.state.velocity = Vec3::new(2.0, 0.0, 0.0);
        a.state.spin = Vec3::new(0.0, 3.0, 1.0);
        sim.spawn(a).unwrap();
        sim.spawn(ball("b", 0.1, 1000.0, Vec3::new(0.0, 0.0, 0.5))).unwrap();
        let mut rock = ball("rock", 0.1, 1000.0, Vec3::new(0.5, 0.05, 0.3));
        rock.motion = Motion::Static;
        sim.spawn(rock).unwrap();
        let mut at = Vec::new();
        for _ in 0..3 {
            sim.step((0.1 / p.dt).round() as u32).unwrap();
            at.push(sim.entities().to_vec());
        }
        at
    };
    let (cpu, gpu) = (run(Box::new(CpuEngine::new())), run(Box::new(common::gpu())));
    // After the hit (0.1 s) and the fall onto the floor (0.28 s); later the rolling contacts
    // make their rounding differences grow (3e-8 m at 250 steps, 1e-6 at 750, 1e-4 at 1,500).
    let (cpu, gpu) = (&cpu[2], &gpu[2]);
    for (a, b) in cpu.iter().zip(gpu) {
        eprintln!("{}: CPU {} v {}, GPU {} v {}", a.name, a.com(), a.state.velocity, b.com(), b.state.velocity);
        assert!(a.com().distance(b.com()) < 1e-5, "{}: CPU {} vs GPU {}", a.name, a.com(), b.com());
        assert!(a.state.velocity.distance(b.state.velocity) < 1e-3 * a.state.velocity.length().max(0.1), "{}: velocities", a.name);
        assert!(a.state.spin.distance(b.state.spin) < 1e-3 * a.state.spin.length().max(0.1), "{}: spins", a.name);
    }
    // a hit b (which rolls on at +x) and bounced off the floor (0.5 m free fall would put it at
    // 0.1 m and falling).
    assert!(
        cpu[1].state.velocity.x > 0.3 && cpu[0].com().z < 0.3 && cpu[0].state.velocity.z > 0.0,
        "{:?} {:?}",
        cpu[0].state,
        cpu[1].state
    );
}
