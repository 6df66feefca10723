//! Host time of each stage a cloud goes through in the node before DDS takes it, on the CPU
//! backend or (`--backend gpu`, on a GPU machine) the GPU's (the profile behind BENCHMARKS.md,
//! "Large clouds"): the message's framing (header, stamp, layout: the CDR bytes around the data),
//! the engine's pack of the payload into the message's buffer (request and poll: the whole
//! cloud, ready to write), reused as the node reuses it and fresh, with x y z only and with every
//! field; and, once per stats period, the copy of the state and its statistics, or (the CPU
//! engine) the statistics where the state is. Median of 15 at each size. On the GPU the pack is
//! the pack pass, the copy of the payload to a staging buffer, its map and the one host copy into
//! the message's buffer.
//!     cargo run --release -p particle_sim_bench --bin cloud_cost [-- --backend gpu]
use std::time::Instant;

use particle_sim::pointcloud::CloudFields;
use particle_sim::ros::outputs::cloud::Cloud;
use particle_sim::ros::wire::Time;
use particle_sim::sim::{BackendChoice, EngineOptions, GridOptions, SceneConfig, Simulation};
use particle_sim::stats::Stats;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

/// (framing, pack) ms of one cloud with `fields` into `buffer` (the last one's, as the node
/// reuses them, or a fresh one), and the message's buffer.
fn cloud(sim: &mut Simulation, fields: CloudFields, buffer: Vec<u8>) -> Result<(f64, f64, Vec<u8>), Box<dyn std::error::Error>> {
    let t = Instant::now();
    let req = Cloud::request(sim, Time { sec: 1, nanosec: 2 }, "world", (fields, 0), buffer)?;
    let framing = ms(t);
    let t = Instant::now();
    sim.request_cloud(req)?;
    let c = loop {
        if let Some(c) = sim.poll_cloud()? {
            break c;
        }
    };
    Ok((framing, ms(t), c.buffer))
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let backend = match args.iter().position(|a| a == "--backend").and_then(|i| args.get(i + 1)) {
        Some(b) => b.parse::<BackendChoice>()?,
        None => BackendChoice::Cpu,
    };
    for n in [65_536u32, 1 << 20, 1 << 22] {
        let scene = SceneConfig {
            params: particle_sim::params::Preset::CudaSample.params(),
            particles: n,
            particles_given: true,
            engine: EngineOptions { backend, ..EngineOptions::default() },
            grid: GridOptions::default(),
            seed: 1,
        };
        let mut sim = scene.open(None)?;
        let all: CloudFields = "speed,rgb,velocity".parse()?;
        let (mut framing, mut fresh, mut xyz, mut every, mut snap, mut stats) = (vec![], vec![], vec![], vec![], vec![], vec![]);
        let (mut reused, mut reused_all, mut in_place) = (Vec::new(), Vec::new(), Vec::new());
        for _ in 0..15 {
            fresh.push(cloud(&mut sim, CloudFields::default(), Vec::new())?.1);
            let (f, p, b) = cloud(&mut sim, CloudFields::default(), std::mem::take(&mut reused))?;
            reused = b;
            framing.push(f);
            xyz.push(p);
            let (_, p, b) = cloud(&mut sim, all, std::mem::take(&mut reused_all))?;
            reused_all = b;
            every.push(p);
            let t = Instant::now();
            let s = sim.snapshot()?;
            snap.push(ms(t));
            let t = Instant::now();
            std::hint::black_box(Stats::of(&s.particles));
            stats.push(ms(t));
            let t = Instant::now();
            sim.request_stats()?;
            sim.sync()?;
            std::hint::black_box(sim.poll_stats()?);
            in_place.push(ms(t));
        }
        println!(
            "{} {n:>8} points ({:.1} MB): framing {:.3} ms, pack x y z {:.2} ms (into a fresh buffer {:.2} ms), pack every field ({:.1} MB) {:.2} ms; per stats period: snapshot {:.2} ms + stats {:.2} ms, or where the state is (request_stats, reduced on the GPU) {:.2} ms",
            sim.backend_name(),
            n as f64 * 12.0 / 1e6,
            median(framing),
            median(xyz),
            median(fresh),
            n as f64 * 32.0 / 1e6,
            median(every),
            median(snap),
            median(stats),
            median(in_place)
        );
    }
    Ok(())
}
