//! The granular laws against analytic results (CPU reference): a sphere sliding then rolling on
//! the floor, the restitution of head-on pairs, Hertz's contact time.

use glam::{Vec3, Vec4};

use particle_sim_core::contact::ContactModel;
use particle_sim_core::cpu::CpuEngine;
use particle_sim_core::params::{Preset, SimParams, Value};
use particle_sim_core::particles::Particles;
use particle_sim_core::sim::{GridOptions, Simulation};

const G: f32 = 9.81;

/// Glass beads (2 cm, Hertz–Mindlin) in a 2 m box, no drag, no collider.
fn beads() -> SimParams {
    let mut p = Preset::Default.params();
    p.set_str("material", "glass_beads").unwrap();
    p.set_many(&[
        ("drag", Value::Double(0.0)),
        ("collider_radius", Value::Double(0.0)),
        ("world_min", Value::Vec3([-1.0, -1.0, 0.0])),
        ("world_max", Value::Vec3([1.0, 1.0, 2.0])),
    ])
    .unwrap();
    p
}

fn sim_of(p: SimParams, state: Particles) -> Simulation {
    let mut sim = Simulation::new(Box::new(CpuEngine::new()), p, state.len() as u32, GridOptions::default(), 1).unwrap();
    sim.load(state).unwrap();
    sim
}

fn one(p: Vec3, v: Vec3) -> Particles {
    Particles::new(vec![p.extend(0.0)], vec![v.extend(0.0)])
}

/// A bead left to settle on the floor, then launched along x at `v0` without spin: (time,
/// vx, omega_y, x) after each step, until `t_end`.
fn launch(p: SimParams, v0: f32, t_end: f32) -> Vec<(f32, f32, f32, f32)> {
    let r = p.particle_radius;
    let mut sim = sim_of(p, one(Vec3::new(-0.9, 0.0, r), Vec3::ZERO));
    sim.step((0.3 / p.dt) as u32).unwrap();
    let mut rest = sim.snapshot().unwrap().by_id();
    assert!(rest.vel[0].length() < 1e-3, "settled: {:?}", rest.vel[0]);
    rest.vel[0].x = v0;
    rest.spin[0] = Vec4::new(0.0, 0.0, 0.0, r);
    sim.load(rest).unwrap();
    let mut out = Vec::new();
    while (out.len() as f32) * p.dt < t_end {
        sim.step(1).unwrap();
        let s = sim.snapshot().unwrap().by_id();
        out.push((out.len() as f32 * p.dt + p.dt, s.vel[0].x, s.spin[0].y, s.pos[0].x));
    }
    out
}

/// Least-squares slope of vx over the samples with t in [a, b].
fn slope(samples: &[(f32, f32, f32, f32)], a: f32, b: f32) -> f32 {
    let w: Vec<(f64, f64)> = samples.iter().filter(|s| s.0 >= a && s.0 <= b).map(|s| (s.0 as f64, s.1 as f64)).collect();
    let n = w.len() as f64;
    let (mt, mv) = (w.iter().map(|s| s.0).sum::<f64>() / n, w.iter().map(|s| s.1).sum::<f64>() / n);
    let cov: f64 = w.iter().map(|s| (s.0 - mt) * (s.1 - mv)).sum();
    let var: f64 = w.iter().map(|s| (s.0 - mt).powi(2)).sum();
    (cov / var) as f32
}

#[test]
fn a_launched_sphere_slides_at_mu_g_then_rolls_at_five_sevenths() {
    let (v0, mu) = (1.0f32, 0.3f32);
    let mut p = beads();
    p.set_many(&[("wall_friction", Value::Double(mu as f64)), ("rolling_friction", Value::Double(0.0))]).unwrap();
    let t_roll = 2.0 * v0 / (7.0 * mu * G);
    let run = launch(p, v0, 3.0 * t_roll);
    // Sliding: v decreases at mu g; halfway through, the slope over the middle half of the slide.
    let a = -slope(&run, 0.25 * t_roll, 0.75 * t_roll);
    eprintln!("sliding: deceleration {a} m/s^2 (mu g {}), then {:?}", mu * G, run[run.len() - 1]);
    assert!((a / (mu * G) - 1.0).abs() < 0.03, "deceleration {a} against mu g {}", mu * G);
    // Rolling: 5/7 v0, and omega r = v (omega_y = v / r for +x with z up).
    let (_, v, w, _) = run[run.len() - 1];
    assert!((v / (5.0 / 7.0 * v0) - 1.0).abs() < 0.03, "rolls at {v} against {}", 5.0 / 7.0 * v0);
    assert!((w * p.particle_radius / v - 1.0).abs() < 0.03, "omega r {} against v {v}", w * p.particle_radius);
}

#[test]
fn rolling_resistance_stops_a_rolling_sphere_in_the_distance_of_its_law() {
    let (v0, mu, mu_r) = (1.0f32, 0.3f32, 0.1f32);
    let mut p = beads();
    p.set_many(&[("wall_friction", Value::Double(mu as f64)), ("rolling_friction", Value::Double(mu_r as f64))]).unwrap();
    // Sliding: v' = -mu g, omega' r = 5/2 (mu - mu_r) g, until v = omega r; then rolling with
    // the torque mu_r m g r against it: v' = -5/7 mu_r g.
    let t1 = v0 / (G * (mu + 2.5 * (mu - mu_r)));
    let v1 = v0 - mu * G * t1;
    let distance = v0 * t1 - 0.5 * mu * G * t1 * t1 + v1 * v1 / (2.0 * 5.0 / 7.0 * mu_r * G);
    let stop = t1 + v1 / (5.0 / 7.0 * mu_r * G);
    let run = launch(p, v0, stop * 1.3);
    let x0 = -0.9f32;
    let stopped = run.iter().position(|s| s.1.abs() < 1e-3).expect("it stops");
    let travelled = run[stopped].3 - x0;
    eprintln!("rolling: stopped after {travelled} m at {} s (law: {distance} m at {stop} s)", run[stopped].0);
    assert!((travelled / distance - 1.0).abs() < 0.03, "stopped after {travelled} m against {distance} m");
    assert!((run[stopped].0 / stop - 1.0).abs() < 0.05, "at {} s against {stop} s", run[stopped].0);
    // And stays: no creep in the rest of the run.
    let last = run[run.len() - 1];
    assert!((last.3 - run[stopped].3).abs() < 1e-3 && last.1.abs() < 1e-3, "{last:?}");
}

/// Two beads approaching head-on at 1 m/s in free space: (speed after / before, steps in contact).
fn head_on(model: ContactModel, e: f32) -> (f32, u32) {
    let mut p = beads();
    p.set_many(&[
        ("gravity", Value::Vec3([0.0, 0.0, 0.0])),
        ("contact_model", Value::Text(model.name().into())),
        ("restitution", Value::Double(e as f64)),
        ("stiffness", Value::Double(2.0e5)),
        ("dt", Value::Double(5.0e-5)),
    ])
    .unwrap();
    let r = p.particle_radius;
    let (a, b) = (Vec3::new(-1.5 * r, 0.0, 1.0), Vec3::new(1.5 * r, 0.0, 1.0));
    let mut sim =
        sim_of(p, Particles::new(vec![a.extend(0.0), b.extend(0.0)], vec![Vec4::new(0.5, 0.0, 0.0, 0.0), Vec4::new(-0.5, 0.0, 0.0, 0.0)]));
    let mut touching = 0;
    for _ in 0..4000 {
        sim.step(1).unwrap();
        let s = sim.snapshot().unwrap().by_id();
        if (s.pos[1] - s.pos[0]).length() < 2.0 * r {
            touching += 1;
        } else if touching > 0 {
            let rel = s.vel[1].x - s.vel[0].x;
            return (rel / 1.0, touching);
        }
    }
    panic!("no separation after {touching} steps touching");
}

#[test]
fn head_on_pairs_leave_at_the_restitution() {
    for model in [ContactModel::Linear, ContactModel::HertzMindlin] {
        for e in [0.3f32, 0.6, 0.9] {
            let (got, steps) = head_on(model, e);
            eprintln!("{model:?} e {e}: left at {got} after {steps} steps");
            assert!((got / e - 1.0).abs() < 0.02, "{model:?} e {e}: left at {got}");
        }
    }
}

#[test]
fn a_hertz_contact_lasts_its_analytic_time() {
    let p = beads();
    let (_, steps) = head_on(ContactModel::HertzMindlin, 1.0);
    // m* = m/2, R* = r/2, E* = E/(2(1-nu^2)), v = 1 m/s.
    let (m, r) = (p.particle_mass() as f64, p.particle_radius as f64);
    let e_star = p.youngs_modulus as f64 / (2.0 * (1.0 - (p.poisson_ratio as f64).powi(2)));
    let t = 2.868 * ((m / 2.0).powi(2) / (r / 2.0 * e_star * e_star * 1.0)).powf(0.2);
    let got = steps as f64 * 5.0e-5;
    eprintln!("Hertz contact: {got} s against {t} s");
    assert!((got / t - 1.0).abs() < 0.05, "contact lasted {got} s against {t} s");
}

#[test]
fn the_granular_laws_are_refused_where_they_cannot_run() {
    let mut p = beads();
    // A dt that does not resolve the contact: refused with the bound, nothing changed.
    let before = p;
    let err = p.set_str("dt", "0.01").unwrap_err().to_string();
    assert!(err.contains("stable") && err.contains("e-4"), "{err}");
    assert_eq!(p, before);
    // Polydisperse radii need a granular law, and a ratio of at most 2.
    let mut seed = Preset::Default.params();
    assert!(seed.set_str("radius_min", "0.015").unwrap_err().to_string().contains("granular"));
    assert!(p.set_str("radius_min", "0.005").unwrap_err().to_string().contains("particle_radius/2"));
    // The atomic grid keeps no order for the contact slots to follow.
    let atomic = GridOptions { strategy: particle_sim_core::grid::GridStrategy::Atomic, ..GridOptions::default() };
    let err = Simulation::new(Box::new(CpuEngine::new()), p, 64, atomic, 1).err().expect("refused").to_string();
    assert!(err.contains("sorted grid"), "{err}");
}

#[test]
fn polydisperse_radii_follow_the_particles_and_every_contact_sees_them() {
    let mut p = beads();
    p.set_str("radius_min", "0.012").unwrap();
    let mut sim = Simulation::new(Box::new(CpuEngine::new()), p, 2000, GridOptions::default(), 3).unwrap();
    sim.step(6000).unwrap();
    let s = sim.snapshot().unwrap().by_id();
    let radii: Vec<f32> = s.spin.iter().map(|w| w.w).collect();
    assert!(radii.iter().all(|r| (0.012..=0.02).contains(r)), "radii within the bounds");
    let (lo, hi) = radii.iter().fold((1.0f32, 0.0f32), |(a, b), r| (a.min(*r), b.max(*r)));
    assert!(lo < 0.013 && hi > 0.019, "spread over the range: {lo}..{hi}");
    // Each particle kept its own radius through the sorts.
    for (id, r) in radii.iter().enumerate() {
        assert_eq!(*r, particle_sim_core::scene::radius_of(&p, id as u32));
    }
    // Settled: no pair overlaps by more than a few percent of the smaller radius; nobody in
    // the floor.
    for i in 0..s.pos.len() {
        assert!(s.pos[i].z >= radii[i] * 0.9, "particle {i} in the floor");
        for j in i + 1..s.pos.len() {
            let d = (s.pos[i] - s.pos[j]).truncate().length();
            assert!(d > (radii[i] + radii[j]) - 0.05 * radii[i].min(radii[j]), "{i} and {j} overlap: {d}");
        }
    }
}

#[test]
fn a_loaded_radius_past_the_cell_or_below_zero_is_refused_and_changes_nothing() {
    let p = beads();
    let two = |r0: f32, r1: f32| {
        let mut state = Particles::new(vec![Vec4::new(0.0, 0.0, 0.3, 0.0), Vec4::new(0.1, 0.0, 0.3, 0.0)], vec![Vec4::ZERO; 2]);
        state.spin = vec![Vec4::new(0.0, 0.0, 0.0, r0), Vec4::new(0.0, 0.0, 0.0, r1)];
        state
    };
    let mut sim = sim_of(p, two(0.015, 0.012));
    let before = sim.snapshot().unwrap().by_id();
    for (state, index, r) in [(two(0.015, 0.021), 1, 0.021), (two(-0.01, 0.015), 0, -0.01)] {
        let err = sim.load(state).unwrap_err().to_string();
        assert!(err.contains(&format!("particle {index} has radius {r}")) && err.contains("at most particle_radius 0.02"), "{err}");
        let now = sim.snapshot().unwrap().by_id();
        assert_eq!((now.pos, now.spin), (before.pos.clone(), before.spin.clone()), "a refused load changed the state");
    }
    // Zero (negative zero too) is no radius: the law gives it its own.
    sim.load(two(-0.0, 0.015)).unwrap();
    let radii: Vec<f32> = sim.snapshot().unwrap().by_id().spin.iter().map(|w| w.w).collect();
    assert_eq!(radii, [particle_sim_core::scene::radius_of(&p, 0), 0.015]);
}
