//! Physics checks that follow from the model (derived here, not taken from a run).

use glam::{Vec3, Vec4};

use particle_sim_core::bodies::Bodies;
use particle_sim_core::cpu::CpuEngine;
use particle_sim_core::engine::Engine;
use particle_sim_core::gpu::context::GpuContext;
use particle_sim_core::gpu::engine::GpuEngine;
use particle_sim_core::grid::{GridConfig, GridStrategy};
use particle_sim_core::params::{Preset, SimParams};
use particle_sim_core::particles::Particles;
use particle_sim_core::sim::{GridOptions, Simulation};
use particle_sim_core::stats::Stats;

/// No gravity, no drag, collider out of the way, a box far larger than the particles' travel.
fn free_space() -> SimParams {
    let mut p = Preset::CudaSample.params();
    p.gravity = Vec3::ZERO;
    p.collider_radius = 0.0;
    p.collider_center = Vec3::splat(-50.0);
    p
}

fn two(a: Vec3, b: Vec3, va: Vec3, vb: Vec3) -> Particles {
    Particles::new(vec![a.extend(0.0), b.extend(0.0)], vec![va.extend(0.0), vb.extend(0.0)])
}

fn run_cpu(p: &SimParams, state: &Particles, steps: u32) -> Particles {
    let grid = GridConfig::new(p, state.len() as u32, GridStrategy::Sort, 8);
    let u = Bodies::default().uniforms(p, &grid, state.len() as u32);
    let mut e = CpuEngine::new();
    e.load(&grid, state).unwrap();
    e.step(&u, steps).unwrap();
    e.snapshot((0, 0.0)).unwrap().by_id()
}

/// Restitution of a head-on contact of two equal particles.
///
/// With overlap d = 2r - |x_B - x_A| and approach speed u = -(v_B - v_A).n, each particle gets
/// dv = dt*(-k d n + c v_rel): the relative motion obeys d'' + 2c d' + 2k d = 0, a damped
/// oscillator with omega0^2 = 2k and beta = c. Contact lasts t_c = pi/omega,
/// omega = sqrt(2k - c^2), and the separation speed is e = exp(-beta*t_c) of the approach speed.
fn restitution(dt: f32) -> (f32, f32, f32) {
    let mut p = free_space();
    p.stiffness = 1.0;
    p.damping = 0.05;
    p.shear = 0.0;
    p.dt = dt;
    let omega = (2.0 * p.stiffness - p.damping * p.damping).sqrt();
    let t_c = std::f32::consts::PI / omega;
    let e = (-p.damping * t_c).exp();
    let r = p.particle_radius;
    let u = 0.001; // per particle: small overlap (about 5% of r)
    let state = two(Vec3::new(-r - 0.01, 0.0, 0.0), Vec3::new(r + 0.01, 0.0, 0.0), Vec3::X * u, -Vec3::X * u);
    let steps = ((0.02 / u + 4.0 * t_c) / dt) as u32;
    let out = run_cpu(&p, &state, steps);
    let sep = out.vel[1].x - out.vel[0].x;
    (sep / (2.0 * u), e, t_c / dt)
}

#[test]
fn head_on_restitution_matches_the_spring_dashpot() {
    let (e_num, e, steps_per_contact) = restitution(0.05);
    assert!(steps_per_contact >= 40.0, "{steps_per_contact} steps per contact");
    let err = (e_num - e).abs() / e;
    assert!(err < 0.03, "restitution {e_num} vs analytic {e} ({:.2}%)", 100.0 * err);
    // The discrete error shrinks with the step.
    let (e_fine, _, _) = restitution(0.0125);
    assert!((e_fine - e).abs() < (e_num - e).abs(), "dt/4 gives {e_fine}, dt gives {e_num}, analytic {e}");
}

#[test]
fn wall_bounce_keeps_wall_restitution_of_the_normal_speed() {
    for backend in ["cpu", "gpu"] {
        let mut p = free_space();
        p.wall_restitution = 0.5;
        let v = Vec3::new(0.01, -0.003, 0.002);
        let state = two(Vec3::new(0.9, 0.0, 0.0), Vec3::new(-0.5, 0.5, 0.5), v, Vec3::ZERO);
        let grid = GridConfig::new(&p, 2, GridStrategy::Sort, 8);
        let u = Bodies::default().uniforms(&p, &grid, 2);
        let mut e: Box<dyn Engine> = if backend == "cpu" {
            Box::new(CpuEngine::new())
        } else {
            Box::new(GpuEngine::with_tuning(GpuContext::for_tests().unwrap(), Default::default()).unwrap())
        };
        e.load(&grid, &state).unwrap();
        e.step(&u, 100).unwrap();
        let out = e.snapshot((0, 0.0)).unwrap().by_id();
        assert!((out.vel[0].x - (-0.5 * v.x)).abs() < 1e-7, "{backend}: vx after bounce {}", out.vel[0].x);
        assert_eq!(out.vel[0].y, v.y, "{backend}: tangential speed kept");
        assert!(out.pos[0].x <= p.world_max.x - p.particle_radius);
    }
}

#[test]
fn colliding_pairs_conserve_momentum() {
    let p = free_space();
    let r = p.particle_radius;
    // An oblique pair and a random cluster in the middle of the box.
    let mut pos = vec![Vec4::new(0.0, 0.0, 0.0, 0.0), Vec4::new(1.6 * r, 0.7 * r, 0.2 * r, 0.0)];
    let mut vel = vec![Vec4::new(0.002, 0.0, -0.001, 0.0), Vec4::new(-0.003, 0.001, 0.0, 0.0)];
    let mut s = 12345u32;
    let mut rnd = || {
        s = s.wrapping_mul(1664525).wrapping_add(1013904223);
        (s >> 8) as f32 / (1u32 << 24) as f32 - 0.5
    };
    for _ in 0..300 {
        pos.push(Vec4::new(0.4 + rnd() * 0.25, 0.4 + rnd() * 0.25, 0.4 + rnd() * 0.25, 0.0));
        vel.push(Vec4::new(rnd() * 0.002, rnd() * 0.002, rnd() * 0.002, 0.0));
    }
    let state = Particles::new(pos, vel);
    let momentum = |s: &Particles| s.vel.iter().fold(Vec3::ZERO, |a, v| a + v.truncate());
    let before = momentum(&state);
    let out = run_cpu(&p, &state, 25);
    let changed: f32 = out.vel.iter().zip(&state.vel).map(|(a, b)| (*a - *b).length()).sum();
    assert!(changed > 0.01, "particles must collide (total |dv| {changed})");
    // The cluster spreads, but no particle may have reached a wall (walls take momentum).
    assert!(out.pos.iter().all(|q| q.truncate().abs().max_element() < 0.9), "a particle came near a wall");
    let after = momentum(&out);
    assert!((after - before).length() < 1e-6, "momentum {before} -> {after}");
}

fn collapse(sim: &mut Simulation, steps: u32) {
    let p = *sim.params();
    let start = sim.snapshot().unwrap();
    sim.step(steps).unwrap();
    let end = sim.snapshot().unwrap();
    let (s0, s1) = (Stats::of(&start.particles), Stats::of(&end.particles));
    assert!(s1.finite, "NaN or infinity after the collapse");
    let lo = p.world_min + p.particle_radius;
    let hi = p.world_max - p.particle_radius;
    assert!(s1.min.cmpge(lo - 1e-6).all() && s1.max.cmple(hi + 1e-6).all(), "outside the box: {:?}..{:?}", s1.min, s1.max);
    // Collapsed: the top came down and the block spread along the floor.
    assert!(s1.max.y < s0.max.y - 0.2, "top {} -> {}", s0.max.y, s1.max.y);
    assert!(s1.max.x > s0.max.x + 0.1, "spread {} -> {}", s0.max.x, s1.max.x);
    // At rest: rms speed within a few gravity steps (the resting contacts' jitter), far below
    // the speed of the fall (sqrt(2 g h) ~ 0.024).
    let g_dt = p.gravity.length() * p.dt;
    let v_rms = (2.0 * s1.ke_per_particle).sqrt() as f32;
    assert!(v_rms < 3.0 * g_dt, "rms speed {v_rms} vs g*dt {g_dt}");
}

#[test]
fn cuda_sample_block_collapses_and_comes_to_rest_cpu() {
    let p = Preset::CudaSample.params();
    let mut sim = Simulation::new(Box::new(CpuEngine::new()), p, 16_384, GridOptions::default(), 1).unwrap();
    collapse(&mut sim, 2500);
}

#[test]
fn cuda_sample_block_collapses_and_comes_to_rest_gpu() {
    // Fewer particles on the software adapter; the same scene density and box.
    let p = Preset::CudaSample.params();
    let e = GpuEngine::with_tuning(GpuContext::for_tests().unwrap(), Default::default()).unwrap();
    let mut sim = Simulation::new(Box::new(e), p, 4096, GridOptions::default(), 1).unwrap();
    collapse(&mut sim, 2500);
}

#[test]
fn default_scene_settles_within_seconds() {
    let p = Preset::Default.params();
    let mut sim = Simulation::new(Box::new(CpuEngine::new()), p, 4096, GridOptions::default(), 1).unwrap();
    let steps_per_second = (1.0 / p.dt) as u32;
    sim.step(3 * steps_per_second).unwrap();
    let s = Stats::of(&sim.snapshot().unwrap().particles);
    assert!(s.finite);
    // Kinetic energy per particle below 1e-3 of the potential energy of the initial block's
    // centre height (about g * 0.3 m).
    assert!(s.ke_per_particle < 1e-3 * 9.81 * 0.3, "ke/particle {} after 3 s", s.ke_per_particle);
    assert!(s.min.z >= p.world_min.z + p.particle_radius - 1e-6);
}

#[test]
fn a_folded_grid_follows_the_particles() {
    // A column 4 x 4 cells wide and 256 tall in a box of 256 cells a side (cap 2^18 cells): the
    // grid fitted at load keeps the height and folds the floor. The column topples into a floor
    // layer within 1000 steps; the refits fold the height instead.
    let mut p = Preset::CudaSample.params();
    p.world_min = Vec3::splat(-4.0);
    p.world_max = Vec3::splat(4.0);
    let d = 2.0 * p.particle_radius;
    let pos: Vec<Vec4> = (0..4096)
        .map(|i: u32| {
            // A perfect stack would stand; a lateral jitter of up to 0.2 cells topples it.
            let j = |k: u32| ((i.wrapping_mul(2654435761).wrapping_add(k) >> 16) % 1000) as f32 / 1000.0 - 0.5;
            Vec3::new((i % 4) as f32 + 0.4 * j(1), (i / 16) as f32, ((i / 4) % 4) as f32 + 0.4 * j(7)) * d + Vec3::new(0.0, -3.99, 0.0)
        })
        .map(|q| q.extend(0.0))
        .collect();
    let mut sim = Simulation::new(Box::new(CpuEngine::new()), p, 4096, GridOptions::default(), 1).unwrap();
    let n = pos.len();
    sim.load(Particles::new(pos, vec![Vec4::ZERO; n])).unwrap();
    let g0 = *sim.grid();
    assert!(g0.is_folded(&p) && g0.size.y == 256, "fitted to the column: {:?}", g0.size);
    sim.step(1000).unwrap();
    let g1 = *sim.grid();
    let now = sim.snapshot().unwrap().particles.pos;
    assert!(g1.size.y < g0.size.y, "refitted to the layer: {:?} -> {:?}", g0.size, g1.size);
    assert!(g1.fold_cost(&p, &now) < 0.5 * g0.fold_cost(&p, &now), "{} vs {}", g1.fold_cost(&p, &now), g0.fold_cost(&p, &now));
}
