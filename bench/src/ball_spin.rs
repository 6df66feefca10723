//! Whether free balls in a pile keep still: the scene settled (2,000 steps), 16 balls dropped on
//! it (`particle_sim::bench::bodies_on_the_pile`), then every 250 steps the fastest ball's speed
//! and spin and the balls' mean height. A ball at rest in a pile should stop turning; one whose
//! contacts do not see its spin turns ever faster. CPU reference.
//!
//!     cargo run --release -p particle_sim_bench --bin ball_spin -- [COUNT] [PRESET]

use particle_sim::bench::bodies_on_the_pile;
use particle_sim::params::Preset;
use particle_sim::sim::{open_engine, BackendChoice, EngineOptions, GridOptions, Simulation};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let n: u32 = args.first().map_or(16_384, |a| a.parse().expect("a count"));
    let preset: Preset = args.get(1).map_or(Preset::Pile, |a| a.parse().expect("pile|default|cuda-sample"));
    let opts = EngineOptions { backend: BackendChoice::Cpu, ..Default::default() };
    let p = preset.params_for(n);
    let mut sim = Simulation::new(open_engine(&opts).expect("an engine"), p, n, GridOptions::default(), 42).expect("a simulation");
    sim.step(2000).expect("steps");
    for b in bodies_on_the_pile(&p, 16) {
        sim.spawn(b).expect("spawn");
    }
    println!("{n} particles ({preset:?}), 16 balls dropped at step 2000");
    for round in 1..=12 {
        sim.step(250).expect("steps");
        let e = sim.entities();
        let v = e.iter().map(|e| e.state.velocity.length()).fold(0.0f32, f32::max);
        let w = e.iter().map(|e| e.state.spin.length()).fold(0.0f32, f32::max);
        let z = e.iter().map(|e| e.com().z).sum::<f32>() / e.len() as f32;
        let t = 250.0 * round as f32 * p.dt;
        println!("{t:.2} s after the drop: fastest {v:.3} m/s, spin up to {w:.2} rad/s, mean height {z:.3} m");
    }
}
