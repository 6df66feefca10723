//! How much slower the pile steps than the fresh block the CPU start-up probe times
//! (`particle_sim_core::realtime::PILE_SLOWDOWN`): the grid reset's block, a face-centred cubic
//! lattice of touching particles on the floor (as dense as a pile or denser: it stepped no
//! slower than the block, so the probe does not use it), and the pile the block becomes
//! (stepped 1.5 s), each probed as the node's start does (150 ms), taking turns ROUNDS times so
//! that a drifting machine slows all alike.
//!
//!     cargo run --release -p particle_sim_bench --bin probe_state -- [--preset NAME] [COUNT...]

use particle_sim::params::Preset;
use particle_sim::realtime::probe_rate;
use particle_sim::scene::ResetKind;
use particle_sim::sim::{open_engine, BackendChoice, EngineOptions, GridOptions, Simulation};

const ROUNDS: usize = 5;

fn main() {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let mut preset = Preset::Default;
    if args.first().map(String::as_str) == Some("--preset") {
        preset = args[1].parse().expect("--preset default|pile|cuda-sample");
        args.drain(..2);
    }
    let counts: Vec<u32> = args.iter().map(|a| a.parse().expect("a count")).collect();
    let counts = if counts.is_empty() { vec![2048, 4096] } else { counts };
    println!("{:>10} {:>16} {:>16} {:>16}", "particles", "fresh block", "fcc lattice", "settled pile");
    for n in counts {
        let p = preset.params_for(n);
        let opts = EngineOptions { backend: BackendChoice::Cpu, ..Default::default() };
        let open = || Simulation::new(open_engine(&opts).expect("an engine"), p, n, GridOptions::default(), 42).expect("a simulation");
        let mut pile = open();
        pile.step((1.5 / p.dt) as u32).expect("steps");
        let settled = pile.snapshot().expect("a snapshot").by_id();
        let mut rates = [Vec::new(), Vec::new(), Vec::new()];
        for _ in 0..ROUNDS {
            for (k, rate) in rates.iter_mut().enumerate() {
                let mut sim = open();
                match k {
                    0 => sim.reset(ResetKind::Grid).expect("a reset"),
                    1 => sim.load(fcc_on_the_floor(&p, n as usize)).expect("a load"),
                    _ => sim.load(settled.clone()).expect("a load"),
                }
                rate.push(probe_rate(&mut sim, std::time::Duration::from_millis(150)).expect("a probe"));
            }
        }
        let span = |v: &[f64]| {
            let (lo, hi) = v.iter().fold((f64::MAX, 0.0f64), |(a, b), &x| (a.min(x), b.max(x)));
            format!("{lo:.0}-{hi:.0}")
        };
        println!("{n:>10} {:>16} {:>16} {:>16}   steps/s (CPU), {ROUNDS} probes each", span(&rates[0]), span(&rates[1]), span(&rates[2]));
    }
}

/// `n` particles at rest, face-centred cubic with neighbours touching, from the box's floor up.
fn fcc_on_the_floor(p: &particle_sim::params::SimParams, n: usize) -> particle_sim::particles::Particles {
    use glam::{Vec3, Vec4};
    let r = p.particle_radius;
    let a = 2.0 * r * std::f32::consts::SQRT_2;
    let cells = ((p.world_max - p.world_min - Vec3::splat(2.0 * r)) / a).floor().max(Vec3::ONE).as_uvec3();
    let basis = [Vec3::ZERO, Vec3::new(0.5, 0.5, 0.0), Vec3::new(0.5, 0.0, 0.5), Vec3::new(0.0, 0.5, 0.5)];
    let pos = (0..n as u32)
        .map(|i| {
            let c = i / 4;
            let (x, y, z) = (c % cells.x, (c / cells.x) % cells.y, c / (cells.x * cells.y));
            let at = Vec3::new(x as f32, y as f32, z as f32) + basis[(i % 4) as usize];
            (p.world_min + Vec3::splat(r) + a * at).min(p.world_max - r).extend(0.0)
        })
        .collect();
    particle_sim::particles::Particles::new(pos, vec![Vec4::ZERO; n])
}
