//! The granular laws on the GPU (software adapter) against the CPU reference: whole steps of a
//! settling pile with a collider in it (positions, velocities, spins, the collider's wrench),
//! and the sliding bead's deceleration on the GPU.

mod common;

use glam::{Vec3, Vec4};
use particle_sim_core::cpu::CpuEngine;
use particle_sim_core::engine::Engine;
use particle_sim_core::params::{Preset, SimParams, Value};
use particle_sim_core::particles::Particles;
use particle_sim_core::sim::{GridOptions, Simulation};

use common::{max_abs, max_diff};

/// Glass beads, a collider sphere sunk into where the pile forms.
fn beads() -> SimParams {
    let mut p = Preset::Default.params();
    p.set_str("material", "glass_beads").unwrap();
    p.set_many(&[("collider_center", Value::Vec3([-0.5, -0.5, 0.1])), ("collider_radius", Value::Double(0.12))]).unwrap();
    p
}

/// What `poll` gives once it gives something, within 30 s.
fn wait<T>(what: &str, mut poll: impl FnMut() -> Option<T>) -> T {
    let t0 = std::time::Instant::now();
    loop {
        if let Some(x) = poll() {
            return x;
        }
        assert!(t0.elapsed().as_secs() < 30, "no {what} within 30 s");
    }
}

/// A cloud's payload as little-endian floats.
fn floats(c: &particle_sim_core::pointcloud::PackedCloud) -> Vec<f32> {
    c.payload().chunks_exact(4).map(|b| f32::from_le_bytes(b.try_into().unwrap())).collect()
}

/// Polydisperse glass beads (`radius_min` 0.012) and their state after `steps` steps of `n` of
/// them on the CPU reference: a pile whose particles spin and touch.
fn settled_beads(n: u32, steps: u32) -> (SimParams, Particles) {
    let mut p = beads();
    p.set_str("radius_min", "0.012").unwrap();
    let mut cpu = Simulation::new(Box::new(CpuEngine::new()), p, n, GridOptions::default(), 5).unwrap();
    cpu.step(steps).unwrap();
    (p, cpu.snapshot().unwrap().by_id())
}

fn sim(engine: Box<dyn Engine>, p: SimParams, state: &Particles) -> Simulation {
    let mut s = Simulation::new(engine, p, state.len() as u32, GridOptions::default(), 1).unwrap();
    s.load(state.clone()).unwrap();
    s.measure_wrenches(true).unwrap();
    s
}

#[test]
fn a_settling_pile_steps_alike_on_both_engines() {
    let p = beads();
    // The CPU lets the block fall into a pile on the collider: contacts, spin, friction.
    let mut cpu = Simulation::new(Box::new(CpuEngine::new()), p, common::N, GridOptions::default(), 5).unwrap();
    cpu.step(1500).unwrap();
    let start = cpu.snapshot().unwrap().by_id();
    assert!(start.spin.iter().any(|w| w.truncate().length() > 0.1), "spinning particles");
    let mut a = sim(Box::new(CpuEngine::new()), p, &start);
    let mut b = sim(Box::new(common::gpu()), p, &start);
    for (steps, tol) in [(10, 1e-4f32), (40, 1e-3)] {
        a.step(steps).unwrap();
        b.step(steps).unwrap();
        let (x, y) = (a.snapshot().unwrap().by_id(), b.snapshot().unwrap().by_id());
        let moved = max_diff(&x.pos, &start.pos);
        let d = max_diff(&x.pos, &y.pos);
        eprintln!("after {steps} more: positions differ by {d} (moved {moved}), spins by {}", max_diff(&x.spin, &y.spin));
        assert!(d <= tol * moved.max(1e-3) * 10.0, "positions differ by {d} (moved {moved})");
        assert!(max_diff(&x.vel, &y.vel) <= 10.0 * tol * max_abs(&x.vel), "velocities");
        assert!(max_diff(&x.spin, &y.spin) <= 10.0 * tol * max_abs(&x.spin), "spins: {}", max_diff(&x.spin, &y.spin));
        let (wa, wb) = (a.take_impulses().unwrap(), b.take_impulses().unwrap());
        let (fa, fb) = (wa.links[0].force, wb.links[0].force);
        eprintln!("collider impulse: cpu {fa} gpu {fb}");
        assert!(fa.length() > 0.0 && (fa - fb).length() <= 0.01 * fa.length(), "collider impulse {fa} against {fb}");
    }
}

#[test]
fn the_clouds_carry_each_particles_spin_and_radius_on_both_engines() {
    let (p, start) = settled_beads(2048, 600);
    let (mut a, mut b) = (sim(Box::new(CpuEngine::new()), p, &start), sim(Box::new(common::gpu()), p, &start));
    let req = particle_sim_core::pointcloud::CloudRequest { fields: "spin,radius".parse().unwrap(), ..Default::default() };
    let mut clouds = Vec::new();
    for s in [&mut a, &mut b] {
        s.step(5).unwrap();
        assert!(s.request_cloud(req.clone()).unwrap());
        let c = wait("cloud", || s.poll_cloud().unwrap());
        assert_eq!(c.point_step(), 28, "x y z wx wy wz radius");
        // By id: each point's position finds its particle's radius in the snapshot.
        let words = floats(&c);
        let points: Vec<[f32; 7]> = words.chunks_exact(7).map(|w| w.try_into().unwrap()).collect();
        let snap = s.snapshot().unwrap();
        for (point, (q, w)) in points.iter().zip(snap.particles.pos.iter().zip(&snap.particles.spin)) {
            assert_eq!(point[..3], q.to_array()[..3]);
            assert_eq!(point[3..], w.to_array(), "the spin and radius of the particle at that point");
        }
        assert!(points.iter().all(|q| (0.012..=0.02).contains(&q[6])) && points.iter().any(|q| q[3..6].iter().any(|w| w.abs() > 0.1)));
        clouds.push(points);
    }
    // The seed's law has no spin: zero, and the parameters' radius.
    let mut seed = Simulation::new(Box::new(common::gpu()), Preset::Default.params(), 512, GridOptions::default(), 1).unwrap();
    seed.step(3).unwrap();
    assert!(seed.request_cloud(req).unwrap());
    let words = floats(&wait("cloud", || seed.poll_cloud().unwrap()));
    assert!(words.chunks_exact(7).all(|q| q[3..6] == [0.0; 3] && q[6] == 0.02), "seed: no spin, radius 0.02");
}

#[test]
fn contacts_past_the_slots_are_counted_alike() {
    // A bead of 2 cm among 16 of 1 cm touching it: 16 contacts for its 12 slots, 4 without.
    let mut p = beads();
    p.set_many(&[("radius_min", Value::Double(0.01)), ("gravity", Value::Vec3([0.0; 3])), ("collider_radius", Value::Double(0.0))])
        .unwrap();
    let c = Vec3::new(0.0, 0.0, 0.5);
    let mut pos = vec![c.extend(0.0)];
    let mut spin = vec![Vec4::new(0.0, 0.0, 0.0, 0.02)];
    for k in 0..16 {
        // Fibonacci points on the sphere of the contact distance, 1% inside it.
        let z = 1.0 - 2.0 * (k as f32 + 0.5) / 16.0;
        let a = k as f32 * 2.399_963;
        let d = Vec3::new((1.0 - z * z).sqrt() * a.cos(), (1.0 - z * z).sqrt() * a.sin(), z);
        pos.push((c + 0.0297 * d).extend(0.0));
        spin.push(Vec4::new(0.0, 0.0, 0.0, 0.01));
    }
    let state = Particles { vel: vec![Vec4::ZERO; pos.len()], pos, spin };
    let mut got = Vec::new();
    for engine in [Box::new(CpuEngine::new()) as Box<dyn Engine>, Box::new(common::gpu())] {
        let mut s = sim(engine, p, &state);
        s.step(1).unwrap();
        assert!(s.request_stats().unwrap());
        let st = wait("statistics", || s.poll_stats().unwrap());
        got.push(st.contact_overflow);
    }
    assert_eq!(got, [4, 4], "contacts without a slot on the CPU and the GPU");
}

#[test]
fn a_bead_held_by_friction_on_a_collider_weighs_on_it_with_the_tangential_part() {
    // Gravity 5 degrees off the vertical, a bead at rest on a collider sphere 100 m wide (nearly
    // flat) under it: friction holds it, so the collider carries its whole weight, the part
    // along the slope included (a frictionless contact would carry only the normal part).
    let mut p = beads();
    let th = 5f32.to_radians();
    let g = Vec3::new(9.81 * th.sin(), 0.0, -9.81 * th.cos());
    p.set_many(&[
        ("gravity", Value::Vec3([g.x as f64, 0.0, g.z as f64])),
        ("drag", Value::Double(0.0)),
        ("collider_center", Value::Vec3([0.0, 0.0, -99.8])),
        ("collider_radius", Value::Double(100.0)),
        ("world_min", Value::Vec3([-0.5, -0.5, 0.0])),
        ("world_max", Value::Vec3([0.5, 0.5, 1.0])),
    ])
    .unwrap();
    let weight = p.particle_mass() * g;
    for engine in [Box::new(CpuEngine::new()) as Box<dyn Engine>, Box::new(common::gpu())] {
        let start = Particles::new(vec![Vec4::new(0.0, 0.0, 0.22, 0.0)], vec![Vec4::ZERO]);
        let mut s = sim(engine, p, &start);
        s.step((0.5 / p.dt) as u32).unwrap();
        let x0 = s.snapshot().unwrap().by_id().pos[0];
        s.take_impulses().unwrap();
        s.step((0.5 / p.dt) as u32).unwrap();
        let x1 = s.snapshot().unwrap().by_id().pos[0];
        let (f, _) = s.take_impulses().unwrap().mean(0);
        let name = s.backend_name();
        assert!((x1 - x0).length() < 2e-3, "{name}: held, moved {}", (x1 - x0).length());
        // The link's force is in its axes: the parameter's sphere's are the world's.
        assert!((f - weight).length() < 0.02 * weight.length(), "{name}: force {f} against the weight {weight}");
        assert!((f.x / weight.x - 1.0).abs() < 0.05, "{name}: the part along the slope {} against {}", f.x, weight.x);
    }
}

#[test]
fn drop_ball_particles_start_without_spin_or_contacts_on_the_gpu() {
    let mut p = beads();
    p.set_str("radius_min", "0.012").unwrap();
    let mut s = Simulation::new(Box::new(common::gpu()), p, 4096, GridOptions::default(), 5).unwrap();
    s.step(400).unwrap();
    let before = s.snapshot().unwrap().by_id();
    let n = s.drop_ball([0.0, 0.0, 0.8], 3).unwrap();
    let after = s.snapshot().unwrap();
    let by_id = after.by_id();
    // The ball overwrote storage slots 0..n: no spin there, each slot's radius kept.
    for slot in 0..n {
        let id = after.ids[slot] as usize;
        assert_eq!(by_id.spin[id].truncate(), Vec3::ZERO, "slot {slot}: no spin");
        assert_eq!(by_id.spin[id].w, before.spin[id].w, "slot {slot}: its radius kept");
    }
    s.step(200).unwrap();
    let later = s.snapshot().unwrap();
    assert!(later.particles.pos.iter().chain(&later.particles.spin).all(|v| v.is_finite()));
}

#[test]
fn a_granular_law_past_the_gpus_slot_capacity_is_refused_before_allocating() {
    let g = common::gpu();
    let cap = g.max_granular_particles().expect("the GPU's slots have a limit");
    eprintln!("granular capacity: {} ({})", cap.max, cap.why);
    assert!(cap.max > 0 && cap.why.contains("contact slots"), "{cap:?}");
    let n = cap.max + 1;
    if n > 16_000_000 {
        eprintln!("{n} particles would take too long here: the refusal is checked on the capacity only");
        return;
    }
    // The seed's law holds them; the granular law is refused with the limit, nothing changed.
    let p = Preset::Default.params_for(n as u32);
    let mut s = Simulation::new(Box::new(g), p, n as u32, GridOptions::default(), 1).unwrap();
    let mut beads = p;
    beads.set_str("material", "glass_beads").unwrap();
    let err = s.set_params(beads).unwrap_err().to_string();
    assert!(err.contains(&cap.max.to_string()) && err.contains("granular"), "{err}");
    assert_eq!(s.params(), &p);
    s.step(1).unwrap();
}

#[test]
fn a_bead_launched_on_the_gpu_slides_at_mu_g() {
    let mut p = beads();
    p.set_many(&[
        ("drag", Value::Double(0.0)),
        ("collider_radius", Value::Double(0.0)),
        ("wall_friction", Value::Double(0.3)),
        ("rolling_friction", Value::Double(0.0)),
    ])
    .unwrap();
    let r = p.particle_radius;
    // At rest on the floor first (its overlap under its weight), then launched.
    let mut s = Simulation::new(Box::new(common::gpu()), p, 1, GridOptions::default(), 1).unwrap();
    s.load(Particles::new(vec![Vec4::new(-0.6, 0.0, r, 0.0)], vec![Vec4::ZERO])).unwrap();
    s.step((0.3 / p.dt) as u32).unwrap();
    let mut rest = s.snapshot().unwrap().by_id();
    rest.vel[0] = Vec4::new(1.0, 0.0, 0.0, 0.0);
    rest.spin[0] = Vec3::ZERO.extend(r);
    s.load(rest).unwrap();
    let t_roll = 2.0 / (7.0 * 0.3 * 9.81);
    let (t1, t2) = (0.25 * t_roll, 0.75 * t_roll);
    s.step((t1 / p.dt) as u32).unwrap();
    let v1 = s.snapshot().unwrap().by_id().vel[0].x;
    s.step(((t2 - t1) / p.dt) as u32).unwrap();
    let v2 = s.snapshot().unwrap().by_id().vel[0].x;
    let a = (v1 - v2) / (t2 - t1);
    assert!((a / (0.3 * 9.81) - 1.0).abs() < 0.03, "deceleration {a} on the GPU");
    s.step((2.0 * t_roll / p.dt) as u32).unwrap();
    let v = s.snapshot().unwrap().by_id().vel[0].x;
    assert!((v / (5.0 / 7.0) - 1.0).abs() < 0.03, "rolls at {v}");
}

#[test]
fn a_loaded_granular_state_is_saved_whole_before_any_step_on_both_engines() {
    // A paused node that loads a state and saves it steps neither in between.
    let (p, start) = settled_beads(512, 300);
    assert!(start.spin.iter().any(|w| w.truncate().length() > 0.1), "spinning particles");
    for engine in [Box::new(CpuEngine::new()) as Box<dyn Engine>, Box::new(common::gpu())] {
        let mut s = Simulation::new(engine, p, 512, GridOptions::default(), 1).unwrap();
        s.load(start.clone()).unwrap();
        let saved = s.snapshot().unwrap().by_id();
        assert_eq!((saved.pos, saved.spin), (start.pos.clone(), start.spin.clone()), "{}: the loaded spins and radii", s.backend_name());
        // The seed's law has no spins: a load under it keeps none, before a step as after.
        s.set_params(Preset::Default.params()).unwrap();
        s.load(start.clone()).unwrap();
        assert!(s.snapshot().unwrap().particles.spin.is_empty(), "{}: no spins under the seed's law", s.backend_name());
    }
}
