//! Host time of each stage a cloud goes through in the node before DDS takes it, on the CPU
//! backend (the profile behind BENCHMARKS.md, "Large clouds"): the engine's snapshot (request and
//! poll: a copy of the state), the statistics pass, the subset (`cloud_max_points`), the
//! PointCloud2 encoding and its CDR serialization. Median of 15 at each size.
//!     cargo run --release -p particle_sim_tools --bin cloud_cost
use std::time::Instant;

use particle_sim::particles::Snapshot;
use particle_sim::pointcloud::{encode, CloudFields};
use particle_sim::ros::wire::{to_cdr, Header, PointCloud2};
use particle_sim::sim::{BackendChoice, EngineOptions, GridOptions, SceneConfig};
use particle_sim::stats::Stats;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    for n in [65_536u32, 1 << 20, 1 << 22] {
        let scene = SceneConfig {
            params: particle_sim::params::Preset::CudaSample.params(),
            particles: n,
            particles_given: true,
            engine: EngineOptions { backend: BackendChoice::Cpu, ..EngineOptions::default() },
            grid: GridOptions::default(),
            seed: 1,
        };
        let mut sim = scene.open(None)?;
        let (mut snap_ms, mut stats_ms, mut subset_ms, mut encode_ms, mut cdr_ms) = (vec![], vec![], vec![], vec![], vec![]);
        for _ in 0..15 {
            let t = Instant::now();
            sim.request_snapshot()?;
            let s: Snapshot = loop {
                if let Some(s) = sim.poll_snapshot()? {
                    break s;
                }
            };
            snap_ms.push(t.elapsed().as_secs_f64() * 1e3);
            let t = Instant::now();
            std::hint::black_box(Stats::of(&s.particles));
            stats_ms.push(t.elapsed().as_secs_f64() * 1e3);
            let t = Instant::now();
            let p = s.subset(0);
            subset_ms.push(t.elapsed().as_secs_f64() * 1e3);
            let t = Instant::now();
            let cloud = encode(&p.pos, &p.vel, CloudFields::default())?;
            encode_ms.push(t.elapsed().as_secs_f64() * 1e3);
            let msg = PointCloud2::new(Header::default(), cloud);
            let t = Instant::now();
            let bytes = to_cdr(&msg)?;
            cdr_ms.push(t.elapsed().as_secs_f64() * 1e3);
            std::hint::black_box(bytes);
        }
        println!(
            "{n:>8} points ({:.1} MB): snapshot {:.2} ms, stats {:.2} ms, subset {:.2} ms, encode {:.2} ms, CDR {:.2} ms",
            n as f64 * 12.0 / 1e6,
            median(snap_ms),
            median(stats_ms),
            median(subset_ms),
            median(encode_ms),
            median(cdr_ms)
        );
    }
    Ok(())
}
