//! What free bodies cost: the default scene (the node's 2 cm particles, fallen into a pile) with
//! and without 16 dynamic balls on it (`particle_sim::bench::bodies_on_the_pile`: 8 cm balls of
//! the particles' density, stepped with the particles and their wrenches summed every step), and
//! with the same balls held where they came to rest as a robot's spheres (their wrenches summed,
//! no bodies' step: the part of the cost that is the particles' contacts with them and their
//! wrench). The first two start from the same settled state, the third from the second's once
//! the balls came to rest; they take turns, CHUNK steps each (led in by LEAD_IN untimed steps),
//! ROUNDS times, so that a machine whose speed drifts (a shared VM) slows all alike; the step time of each is its total over its turns. On a GPU with timestamp
//! queries each then gives the mean GPU time of its stages over 20 profiled steps (each stage in
//! a pass of its own, the bodies' step included): where a difference lies.
//!
//! `--preset` picks the scene's law and material: `pile` (the node's glass beads, the default)
//! or `default` (the seed's law in the same box).
//!
//!     cargo run --release -p particle_sim_bench --bin entity_cost -- [--backend cpu|gpu] [--preset NAME] [COUNT...]

use std::time::Instant;

use glam::Vec3;
use particle_sim::bench::bodies_on_the_pile;
use particle_sim::bodies::Body;
use particle_sim::entities::Entity;
use particle_sim::params::Preset;
use particle_sim::sim::{open_engine, BackendChoice, EngineOptions, GridOptions, Simulation};

const CHUNK: u32 = 100;
/// Untimed steps of a simulation before each of its timed turns, so that a turn does not time
/// what the one before it left the GPU doing.
const LEAD_IN: u32 = 20;
const ROUNDS: u32 = 60;

fn main() {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let mut backend = BackendChoice::Cpu;
    if args.first().map(String::as_str) == Some("--backend") {
        backend = args[1].parse().expect("--backend cpu|gpu");
        args.drain(..2);
    }
    let mut preset = Preset::Pile;
    if args.first().map(String::as_str) == Some("--preset") {
        preset = args[1].parse().expect("--preset pile|default|cuda-sample");
        args.drain(..2);
    }
    let counts: Vec<u32> = if args.is_empty() { vec![4096, 16_384] } else { args.iter().map(|a| a.parse().expect("a count")).collect() };
    let opts = EngineOptions { backend, ..Default::default() };
    println!("preset {preset:?}");
    println!("{:>10} {:>7} {:>12} {:>18}", "particles", "bodies", "us/step", "step time vs none");
    for n in counts {
        let p = preset.params_for(n);
        let open = || Simulation::new(open_engine(&opts).expect("an engine"), p, n, GridOptions::default(), 42).expect("a simulation");
        let mut settle = open();
        settle.step(2000).expect("steps");
        let state = settle.snapshot().expect("a snapshot").by_id();
        let (mut none, mut some) = (open(), open());
        none.load(state.clone()).expect("load");
        some.load(state).expect("load");
        for b in bodies_on_the_pile(&p, 16) {
            some.spawn(b).expect("spawn");
        }
        // The balls fall into the pile before the timing.
        some.step(1000).expect("steps");
        none.step(1000).expect("steps");
        let mut held = open();
        held.load(some.snapshot().expect("a snapshot").by_id()).expect("load");
        held.set_bodies(resting(&some)).expect("spheres");
        held.measure_wrenches(true).expect("wrenches");

        let (reads, steps0) = (some.entity_reads(), some.step_count());
        let mut time = [0.0f64; 3];
        for _ in 0..ROUNDS {
            for (k, sim) in [&mut none, &mut some, &mut held].into_iter().enumerate() {
                sim.step(LEAD_IN).expect("steps");
                sim.sync().expect("sync");
                let t0 = Instant::now();
                sim.step(CHUNK).expect("steps");
                sim.sync().expect("sync");
                time[k] += t0.elapsed().as_secs_f64();
            }
        }
        let per = |t: f64| t / (CHUNK * ROUNDS) as f64 * 1e6;
        println!("{n:>10} {:>7} {:>12.1} {:>17.3}x   on {}", 0, per(time[0]), 1.0, none.backend_name());
        let read = match some.entity_reads() - reads {
            0 => String::new(),
            r => format!("   {:.1} steps per read of the bodies", (some.step_count() - steps0) as f64 / r as f64),
        };
        println!("{n:>10} {:>7} {:>12.1} {:>17.3}x{read}", 16, per(time[1]), time[1] / time[0]);
        println!("{n:>10} {:>7} {:>12.1} {:>17.3}x   held as a robot's spheres", 16, per(time[2]), time[2] / time[0]);
        for (bodies, sim) in [("0", &mut none), ("16", &mut some), ("16 held", &mut held)] {
            if let Some(stages) = stage_times(sim) {
                println!("{:>10} {bodies:>7}   stages, us: {stages}", "");
            }
        }
    }
}

/// `sim`'s entities where they are, as a robot's links (one each, its spheres at rest).
fn resting(sim: &Simulation) -> Vec<Body> {
    let held = |e: &Entity| {
        let mut body = e.body();
        body.spheres.iter_mut().for_each(|s| s.velocity = Vec3::ZERO);
        body
    };
    sim.entities().iter().map(held).collect()
}

/// The mean GPU time of each stage over 20 profiled steps, as text (None off the GPU or without
/// timestamp queries).
fn stage_times(sim: &mut Simulation) -> Option<String> {
    let u = sim.uniforms();
    let times = sim.gpu_mut()?.profile_stages(&u, 20).expect("profiled steps")?;
    Some(times.iter().map(|(name, ms)| format!("{name} {:.1}", ms * 1e3)).collect::<Vec<_>>().join(", "))
}
