//! Heaps for the angle of repose (the test `repose.rs` and the program `bench/src/repose.rs`):
//! a column of particles settled inside a tube of collider spheres, the tube lifted, the heap
//! left to rest; then its profile and angle.
#![allow(dead_code)]

use glam::{Vec3, Vec4};
use particle_sim_core::bodies::{Body, Sphere};
use particle_sim_core::cpu::CpuEngine;
use particle_sim_core::params::{Preset, SimParams, Value};
use particle_sim_core::particles::Particles;
use particle_sim_core::sim::{GridOptions, Simulation};

/// One heap experiment.
#[derive(Clone, Debug)]
pub struct Column {
    /// Material name, and parameters that override it.
    pub material: &'static str,
    pub overrides: Vec<(&'static str, f64)>,
    /// Particle radius, m (the material's size scaled: the angle depends on ratios only).
    pub radius: f32,
    /// Tube radius, m, and the column's particles.
    pub tube_radius: f32,
    pub particles: usize,
    /// Lift speed of the tube, m/s (0: taken away at once).
    pub lift_speed: f32,
}

/// The heap: its surface height per ring of the floor (ring centre, m; height, m), its angle
/// (degrees), height and outer radius (m).
#[derive(Clone, Debug)]
pub struct Heap {
    pub profile: Vec<(f32, f32)>,
    pub angle: f32,
    pub height: f32,
    pub width: f32,
}

/// The collapsed column of the friction test: glass beads of friction `mu` on a floor of the
/// same friction (the glued beads are the same material), their rolling strongly resisted (0.6,
/// as grains that are not round roll little) so that the heap's surface fails by sliding, which
/// friction sets; 4,000 particles in a 0.4 m tube (a column about 1.6 times as tall as its
/// radius) lifted at 1 m/s. (With rolling 0.1 the surface fails by rolling once sliding is
/// held, and friction past 0.3 hardly matters: docs/journal/granular-materials.md.)
pub fn collapsed_column(mu: f64) -> Column {
    let overrides = vec![("friction", mu), ("wall_friction", mu), ("rolling_friction", 0.6)];
    Column { material: "glass_beads", overrides, radius: 0.02, tube_radius: 0.4, particles: 4000, lift_speed: 1.0 }
}

pub fn params(c: &Column) -> SimParams {
    let mut p = Preset::Default.params();
    p.set_str("material", c.material).unwrap();
    let mut v: Vec<(&str, Value)> = vec![
        ("particle_radius", Value::Double(c.radius as f64)),
        ("collider_radius", Value::Double(0.0)),
        ("drag", Value::Double(0.0)),
        ("world_min", Value::Vec3([-1.0, -1.0, 0.0])),
        ("world_max", Value::Vec3([1.0, 1.0, 1.5])),
    ];
    if p.radius_min > 0.0 {
        v.push(("radius_min", Value::Double((c.radius * p.radius_min / p.particle_radius) as f64)));
    }
    v.extend(c.overrides.iter().map(|(n, x)| (*n, Value::Double(*x))));
    // The dt of the scaled size: the material's dt scales with the radius.
    let scaled = p.dt * c.radius / p.particle_radius;
    v.push(("dt", Value::Double(scaled.min(p.dt) as f64)));
    p.set_many(&v).unwrap();
    p
}

/// The tube: rings of spheres of radius `r` around the z axis, their surfaces at `radius`.
fn tube(radius: f32, height: f32, r: f32, lift: f32, speed: f32) -> Body {
    let ring = radius + r;
    let per_ring = (std::f32::consts::TAU * ring / (1.2 * r)).ceil() as usize;
    let rings = (height / (1.2 * r)).ceil() as usize + 1;
    let mut spheres = Vec::new();
    for k in 0..rings {
        for j in 0..per_ring {
            let a = std::f32::consts::TAU * j as f32 / per_ring as f32;
            let center = Vec3::new(ring * a.cos(), ring * a.sin(), lift + r + k as f32 * 1.2 * r);
            spheres.push(Sphere { center, radius: r, velocity: Vec3::new(0.0, 0.0, speed) });
        }
    }
    Body { origin: Vec3::new(0.0, 0.0, lift), rotation: glam::Quat::IDENTITY, spheres, spin: Vec3::ZERO }
}

/// A rough floor, as experiments glue a layer of particles to their base: fixed spheres of the
/// particles' radius on a square lattice of one diameter, their tops at `r / 2`, out to `reach`.
fn floor(r: f32, reach: f32) -> Body {
    let s = 2.0 * r;
    let k = (reach / s).ceil() as i32;
    let spheres = (-k..=k)
        .flat_map(|i| (-k..=k).map(move |j| Vec3::new(i as f32 * s, j as f32 * s, -0.5 * r)))
        .filter(|c| c.truncate().length() <= reach)
        .map(|center| Sphere { center, radius: r, velocity: Vec3::ZERO })
        .collect();
    Body { origin: Vec3::ZERO, rotation: glam::Quat::IDENTITY, spheres, spin: Vec3::ZERO }
}

/// The column's particles on a jittered lattice inside the tube.
fn fill(c: &Column) -> (Particles, f32) {
    let s = 2.05 * c.radius;
    let inner = c.tube_radius - c.radius;
    let per_layer: Vec<(f32, f32)> = {
        let k = (inner / s).floor() as i32;
        (-k..=k).flat_map(|i| (-k..=k).map(move |j| (i as f32 * s, j as f32 * s))).filter(|(x, y)| x * x + y * y <= inner * inner).collect()
    };
    let mut pos = Vec::with_capacity(c.particles);
    let mut layer = 0;
    while pos.len() < c.particles {
        for (i, (x, y)) in per_layer.iter().enumerate() {
            if pos.len() == c.particles {
                break;
            }
            let jitter = 0.02 * c.radius * (((i * 7 + layer * 13) % 11) as f32 / 5.0 - 1.0);
            pos.push(Vec4::new(x + jitter, y - jitter, 2.0 * c.radius + layer as f32 * s, 0.0));
        }
        layer += 1;
    }
    let height = layer as f32 * s + 2.0 * c.radius;
    let n = pos.len();
    (Particles::new(pos, vec![Vec4::ZERO; n]), height)
}

/// Runs the experiment: settle in the tube, lift it away, let the heap rest.
pub fn run(c: &Column) -> Heap {
    let p = params(c);
    let (state, height) = fill(c);
    let mut sim = Simulation::new(Box::new(CpuEngine::new()), p, state.len() as u32, GridOptions::default(), 1).unwrap();
    sim.load(state).unwrap();
    let r = 1.5 * c.radius;
    let base = floor(c.radius, 0.95);
    sim.set_bodies(vec![base.clone(), tube(c.tube_radius, height, r, 0.0, 0.0)]).unwrap();
    let steps = |t: f32| (t / p.dt).ceil() as u32;
    sim.step(steps(0.4)).unwrap();
    if c.lift_speed > 0.0 {
        // Lifted in short strides, each sphere's velocity in its dashpot.
        let stride = 10;
        let mut lift = 0.0;
        while lift < height + 2.0 * r {
            sim.set_bodies(vec![base.clone(), tube(c.tube_radius, height, r, lift, c.lift_speed)]).unwrap();
            sim.step(stride).unwrap();
            lift += c.lift_speed * p.dt * stride as f32;
        }
    }
    sim.set_bodies(vec![base]).unwrap();
    // At rest: at most 1% of the particles faster than 1 cm/s (the odd rattler or slip of the
    // surface), within 3 s.
    for _ in 0..12 {
        sim.step(steps(0.25)).unwrap();
        let s = sim.snapshot().unwrap();
        if s.particles.vel.iter().filter(|v| v.length() >= 1e-2).count() * 100 <= s.particles.len() {
            break;
        }
    }
    heap(&sim.snapshot().unwrap().by_id(), c.radius)
}

/// The heap's surface: per ring of width 2r about the z axis, the highest particle top.
pub fn heap(s: &Particles, r: f32) -> Heap {
    let w = 2.0 * r;
    let mut top = vec![0.0f32; 64];
    let mut outer = Vec::new();
    for (q, spin) in s.pos.iter().zip(&s.spin) {
        let rho = q.truncate().truncate().length();
        let k = (rho / w) as usize;
        if k < top.len() {
            top[k] = top[k].max(q.z + spin.w);
        }
        outer.push(rho);
    }
    outer.sort_by(f32::total_cmp);
    let width = outer[(outer.len() as f32 * 0.98) as usize - 1];
    let profile: Vec<(f32, f32)> =
        top.iter().enumerate().map(|(k, h)| ((k as f32 + 0.5) * w, *h)).filter(|(rho, _)| *rho <= width).collect();
    let height = profile.iter().map(|p| p.1).fold(0.0, f32::max);
    // The flank: the rings between 25% and 85% of the height, a least-squares line.
    let flank: Vec<(f64, f64)> =
        profile.iter().filter(|(_, h)| *h > 0.25 * height && *h < 0.85 * height).map(|(a, b)| (*a as f64, *b as f64)).collect();
    let n = flank.len() as f64;
    let (mx, my) = (flank.iter().map(|f| f.0).sum::<f64>() / n, flank.iter().map(|f| f.1).sum::<f64>() / n);
    let slope = flank.iter().map(|f| (f.0 - mx) * (f.1 - my)).sum::<f64>() / flank.iter().map(|f| (f.0 - mx).powi(2)).sum::<f64>();
    Heap { profile, angle: (-slope).atan().to_degrees() as f32, height, width }
}
