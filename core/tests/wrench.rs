//! The contact wrench on the colliders, proved by physics rather than by construction: momentum
//! balance (what the particles gain, the spheres lose), the torque of an offset sphere, and the
//! weight a sphere carries; on the CPU twin and the GPU (Mesa lavapipe in CI), for both grids.

use glam::{Quat, Vec3, Vec4};

use particle_sim_core::bodies::{Body, Sphere};
use particle_sim_core::cpu::CpuEngine;
use particle_sim_core::engine::Engine;
use particle_sim_core::gpu::context::GpuContext;
use particle_sim_core::gpu::engine::GpuEngine;
use particle_sim_core::grid::GridStrategy;
use particle_sim_core::params::{Preset, SimParams};
use particle_sim_core::particles::Particles;
use particle_sim_core::sim::{GridOptions, Simulation};

fn engine(gpu: bool) -> Box<dyn Engine> {
    if gpu {
        let ctx = GpuContext::for_tests().expect("a wgpu adapter: CI installs Mesa lavapipe (mesa-vulkan-drivers)");
        Box::new(GpuEngine::with_tuning(ctx, Default::default()).unwrap())
    } else {
        Box::new(CpuEngine::new())
    }
}

/// A simulation that sums the colliders' wrenches.
fn open(p: SimParams, n: u32, gpu: bool, strategy: GridStrategy) -> Simulation {
    let mut sim = Simulation::new(engine(gpu), p, n, GridOptions { strategy, ..GridOptions::default() }, 1).unwrap();
    sim.measure_wrenches(true).unwrap();
    sim
}

/// The particles' total momentum, kg m/s (f64 sums).
fn momentum(sim: &mut Simulation) -> glam::DVec3 {
    let m = sim.params().particle_mass() as f64;
    sim.snapshot().unwrap().particles.vel.iter().map(|v| v.truncate().as_dvec3() * m).sum()
}

/// A 16^3 block of touching particles at rest around the origin.
fn block(r: f32) -> Particles {
    let pos: Vec<Vec4> = (0..4096)
        .map(|i| (Vec3::new((i % 16) as f32, ((i / 16) % 16) as f32, (i / 256) as f32) - 7.5) * 2.0 * r)
        .map(|q| q.extend(0.0))
        .collect();
    let n = pos.len();
    Particles::new(pos, vec![Vec4::ZERO; n])
}

/// Momentum balance: gravity and drag off, walls far away, a sphere driven through a block at
/// 1 m/s. The particles' momentum gained equals minus the impulse on the sphere.
fn momentum_balance(gpu: bool, strategy: GridStrategy) {
    let mut p = Preset::Default.params();
    (p.gravity, p.drag, p.collider_radius) = (Vec3::ZERO, 0.0, 0.0);
    (p.world_min, p.world_max) = (Vec3::splat(-3.0), Vec3::splat(3.0));
    let mut sim = open(p, 4096, gpu, strategy);
    sim.load(block(p.particle_radius)).unwrap();
    let v = Vec3::new(1.0, 0.0, 0.0);
    let (start, o) = (Vec3::new(-0.5, 0.03, -0.02), Vec3::new(0.0, 0.2, 0.0));
    let before = momentum(&mut sim);
    let mut impulse = Vec3::ZERO;
    let steps = 1600;
    // A sphere of radius 0 1 cm from a particle is none: it pushes nothing, nor reports.
    let none = Body::sphere(Sphere { center: Vec3::new(0.03, 0.02, 0.02), radius: 0.0, velocity: Vec3::ZERO });
    for k in 0..steps {
        let c = start + v * (k as f32 * p.dt);
        let sphere = Sphere { center: c, radius: 0.1, velocity: v };
        sim.set_bodies(vec![Body { origin: c + o, rotation: Quat::IDENTITY, spheres: vec![sphere], spin: Vec3::ZERO }, none.clone()])
            .unwrap();
        sim.step(1).unwrap();
        if k % 100 == 99 {
            let w = sim.take_impulses().unwrap();
            impulse += w.links[1].force;
            assert_eq!(w.links[2], Default::default(), "the radius-0 sphere reported a contact");
        }
    }
    let gained = (momentum(&mut sim) - before).as_vec3();
    assert!(gained.x > 1.0, "the sphere pushed little: {gained}");
    let err = (gained + impulse).length() / gained.length();
    assert!(err < 0.01, "particles gained {gained}, the sphere's impulse {impulse} ({:.2}% off)", 100.0 * err);
}

#[test]
fn momentum_balance_cpu() {
    momentum_balance(false, GridStrategy::Sort);
}

#[test]
fn momentum_balance_cpu_atomic_grid() {
    momentum_balance(false, GridStrategy::Atomic);
}

#[test]
fn momentum_balance_gpu() {
    momentum_balance(true, GridStrategy::Sort);
}

#[test]
fn momentum_balance_gpu_atomic_grid() {
    momentum_balance(true, GridStrategy::Atomic);
}

/// A pile settled in a narrow box on a huge sphere (its top, 0.1 m above the floor, is the
/// pile's floor; the box's walls hold no weight, they only clamp), around a small sphere held
/// still inside it on a link whose origin is offset from the sphere's centre. Returns the mean
/// wrenches over 0.2 s: (floor force, small force, small torque, centre - origin, weight).
fn settled(gpu: bool) -> (Vec3, Vec3, Vec3, Vec3, f32) {
    let mut p = Preset::Default.params();
    (p.world_min, p.world_max, p.collider_radius) = (Vec3::new(-0.32, -0.32, 0.0), Vec3::new(0.32, 0.32, 1.2), 0.0);
    // More air drag than the default's settles the frictionless pile sooner (at rest it
    // changes no contact force).
    p.drag = 20.0;
    let mut sim = open(p, 4096, gpu, GridStrategy::Sort);
    // A lattice above the floor sphere's top, less where the small sphere is.
    let (d, c) = (2.0 * p.particle_radius, Vec3::new(0.0, 0.0, 0.45));
    let pos: Vec<Vec4> = (0..4096)
        .map(|i| Vec3::new((i % 16) as f32 * d - 0.3, ((i / 16) % 16) as f32 * d - 0.3, (i / 256) as f32 * d + 0.15))
        .filter(|q| q.distance(c) > 0.06 + d)
        .map(|q| q.extend(0.0))
        .collect();
    let n = pos.len();
    sim.load(Particles::new(pos, vec![Vec4::ZERO; n])).unwrap();
    let floor = Body::sphere(Sphere { center: Vec3::new(0.0, 0.0, 0.1 - 50.0), radius: 50.0, velocity: Vec3::ZERO });
    // A lever about as long as an arm link's.
    let offset = Vec3::new(-0.4, 0.25, 0.15);
    let held = Body {
        origin: c + offset,
        rotation: Quat::IDENTITY,
        spheres: vec![Sphere { center: c, radius: 0.06, velocity: Vec3::ZERO }],
        spin: Vec3::ZERO,
    };
    sim.set_bodies(vec![floor, held]).unwrap();
    sim.step(4000).unwrap();
    sim.take_impulses().unwrap();
    sim.step(400).unwrap();
    let w = sim.take_impulses().unwrap();
    assert!((w.elapsed - 400.0 * p.dt as f64).abs() < 1e-9, "elapsed {}", w.elapsed);
    let ((floor_f, _), (f, t)) = (w.mean(1), w.mean(2));
    let weight = n as f32 * p.particle_mass() * p.gravity.length();
    (floor_f, f, t, -offset, weight)
}

fn statics_and_torque(gpu: bool) {
    let (floor, f, t, r, weight) = settled(gpu);
    // Statics: the particles push the floor sphere down with the pile's weight and with what the
    // small sphere holds down (the pile pushes that one up).
    let carried = -floor.z;
    let want = weight + f.z;
    assert!((carried - want).abs() < 0.1 * want, "the floor carries {carried} N, the pile weighs {weight} N and is pressed with {} N", f.z);
    assert!(floor.truncate().length() < 0.05 * weight, "a level floor pushes sideways: {floor}");
    // Torque: the small sphere's about its link's origin is that offset times its force.
    assert!(f.length() > 2.0, "the pile hardly pushes the small sphere: {f}");
    let want = r.cross(f);
    assert!((t - want).length() < 0.05 * want.length(), "torque {t}, r x F = {want}");
}

#[test]
fn statics_and_torque_cpu() {
    statics_and_torque(false);
}

#[test]
fn statics_and_torque_gpu() {
    statics_and_torque(true);
}

#[test]
fn a_rotated_link_reports_in_its_own_axes() {
    // The same contact seen from a link turned 90 degrees about z: its force and torque are the
    // unturned ones turned back.
    let mut p = Preset::Default.params();
    (p.gravity, p.drag, p.collider_radius) = (Vec3::ZERO, 0.0, 0.0);
    let run = |q: Quat| {
        let mut sim = open(p, 4096, false, GridStrategy::Sort);
        sim.load(block(p.particle_radius)).unwrap();
        let c = Vec3::new(-0.38, 0.05, 0.03);
        let s = Sphere { center: c, radius: 0.1, velocity: Vec3::new(0.5, 0.1, 0.0) };
        sim.set_bodies(vec![Body { origin: c + Vec3::new(0.0, 0.1, 0.0), rotation: q, spheres: vec![s], spin: Vec3::ZERO }]).unwrap();
        sim.step(50).unwrap();
        sim.take_impulses().unwrap().mean(1)
    };
    let q = Quat::from_rotation_z(std::f32::consts::FRAC_PI_2);
    let ((f0, t0), (f1, t1)) = (run(Quat::IDENTITY), run(q));
    assert!(f0.length() > 1.0 && t0.length() > 0.05, "{f0} {t0}");
    assert!((f1 - q.inverse() * f0).length() < 1e-4 * f0.length(), "{f1} vs {}", q.inverse() * f0);
    assert!((t1 - q.inverse() * t0).length() < 1e-4 * t0.length(), "{t1} vs {}", q.inverse() * t0);
}
