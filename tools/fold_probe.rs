//! Counts the candidates per particle (particles in the 27 neighbour cells, aliases included) of
//! several grid folds along a CPU run of the cuda-sample scene, next to the fold-cost estimate
//! (`GridConfig::fold_cost`) and the fitted grid. docs/journal.md quotes its output,
//! `bench/results/probes/fold_probe_1m.txt`:
//!     cargo run --release -p particle_sim_tools --bin fold_probe -- 1048576 2300
use glam::UVec3;
use particle_sim::bench::cuda_scene;
use particle_sim::cpu::CpuEngine;
use particle_sim::sim::{GridOptions, Simulation};
use std::collections::HashMap;

fn cands(pos: &[glam::Vec4], min: glam::Vec3, inv: f32, size: UVec3) -> f64 {
    let wrap = |c: glam::IVec3| -> u64 {
        // Modulo, so sizes that are not powers of two can be probed too.
        let w =
            UVec3::new(c.x.rem_euclid(size.x as i32) as u32, c.y.rem_euclid(size.y as i32) as u32, c.z.rem_euclid(size.z as i32) as u32);
        ((w.z as u64 * size.y as u64) + w.y as u64) * size.x as u64 + w.x as u64
    };
    let mut counts: HashMap<u64, u32> = HashMap::new();
    let cell = |p: &glam::Vec4| ((p.truncate() - min) * inv).floor().as_ivec3();
    for p in pos {
        *counts.entry(wrap(cell(p))).or_default() += 1;
    }
    let mut total = 0u64;
    for p in pos {
        let c = cell(p);
        for dz in -1..=1 {
            for dy in -1..=1 {
                for dx in -1..=1 {
                    total += *counts.get(&wrap(c + glam::IVec3::new(dx, dy, dz))).unwrap_or(&0) as u64;
                }
            }
        }
    }
    total as f64 / pos.len() as f64
}

fn main() {
    // RUST_LOG=info shows the simulation's refits.
    env_logger::init();
    let n: u32 = std::env::args().nth(1).unwrap().parse().unwrap();
    let last: u32 = std::env::args().nth(2).unwrap().parse().unwrap();
    let p = cuda_scene(n);
    let mut sim = Simulation::new(Box::new(CpuEngine::new()), p, n, GridOptions::default(), 42).unwrap();
    let g = *sim.grid();
    let inv = 1.0 / g.cell_size;
    let full = ((p.world_max - p.world_min) * inv).ceil().as_uvec3();
    let big = UVec3::new(full.x.next_power_of_two(), full.y.next_power_of_two(), full.z.next_power_of_two());
    let cap = particle_sim::grid::GridConfig::cell_cap(n) as u32;
    println!("n {n} grid {:?} box cells {:?} cap {cap}", g.size, full);
    let mut variants: Vec<(String, UVec3)> = vec![("current".into(), g.size), ("nofold".into(), big * 2)];
    for y in [32u32, 64, 128, 256] {
        if y > big.y {
            continue;
        }
        // fold y to `y`, then x/z longest-first to the cap
        let mut s = UVec3::new(big.x, y, big.z);
        while (s.x as u64 * s.y as u64 * s.z as u64) > cap as u64 {
            if s.x >= s.z {
                s.x /= 2
            } else {
                s.z /= 2
            }
        }
        variants.push((format!("y{y}"), s));
    }
    let mut done = 0;
    // Checkpoints: the third argument (comma-separated steps) or these.
    let steps: Vec<u32> = std::env::args()
        .nth(3)
        .map(|a| a.split(',').map(|t| t.parse().unwrap()).collect())
        .unwrap_or(vec![0, 300, 800, 1300, 1800, 2300, 3300, 5000]);
    for t in steps {
        if t > last {
            break;
        }
        sim.step(t - done).unwrap();
        done = t;
        let s = sim.snapshot().unwrap();
        let state = s.by_id();
        let pos = &state.pos;
        let ymax = pos.iter().map(|q| q.y).fold(f32::MIN, f32::max);
        let g = *sim.grid();
        let fc = g.fold_cost(&p, pos);
        // Fitted as the simulation does, to where they are.
        let fit = particle_sim::grid::GridConfig::fitted(&p, n, g.strategy, 8, pos);
        // Estimated (GridConfig::candidates, on every position) and counted candidates per
        // particle, and cells per particle.
        let per = |g: &particle_sim::grid::GridConfig| g.num_cells() as f64 / n as f64;
        println!(
            "  sim grid {:?} ({:.2} cells/particle) est x{fc:.2} = {:.1} real {:.1}; fitted now {:?} ({:.2} cells/particle) est x{:.2} = {:.1} real {:.1}",
            g.size,
            per(&g),
            g.candidates(&p, n, pos),
            cands(pos, p.world_min, inv, g.size),
            fit.size,
            per(&fit),
            fit.fold_cost(&p, pos),
            fit.candidates(&p, n, pos),
            cands(pos, p.world_min, inv, fit.size)
        );
        // The fit from a refit's sample as each engine takes it from the sorted storage order:
        // every k-th particle (the CPU engine) or runs of 256 consecutive ones (the GPU engine);
        // "est" is the fit's own score on its sample.
        let sorted = &s.particles;
        let (n_all, m) = (sorted.pos.len(), particle_sim::grid::REFIT_SAMPLE);
        let samples: [(&str, Vec<usize>); 2] = [
            ("every-k-th", (0..n_all).step_by(particle_sim::engine::sample_stride(n_all, m)).collect()),
            ("runs-of-256", particle_sim::engine::sample_runs(n_all as u64, m as u64).flatten().map(|i| i as usize).collect()),
        ];
        for (name, idx) in samples {
            let points: Vec<glam::Vec4> = idx.iter().map(|&i| sorted.pos[i]).collect();
            let f = particle_sim::grid::GridConfig::fitted(&p, n, g.strategy, 8, &points);
            println!(
                "  fit on {} {name}: {:?} est {:.1} real {:.1}",
                idx.len(),
                f.size,
                f.candidates(&p, n, &points),
                cands(pos, p.world_min, inv, f.size)
            );
        }
        // Sizes that are not powers of two (wrapped modulo): the box's own cells, and the box's
        // x and z with y cut to the particles' span (plus one cell each side), then to the cap.
        let lo = pos.iter().map(|q| ((q.y - p.world_min.y) * inv).floor() as i32).min().unwrap_or(0);
        let hi = pos.iter().map(|q| ((q.y - p.world_min.y) * inv).floor() as i32).max().unwrap_or(0);
        let span = ((hi - lo + 3) as u32).clamp(4, full.y);
        let capped = UVec3::new(full.x, (cap as u64 / (full.x as u64 * full.z as u64)).max(4) as u32, full.z);
        let mut variants = variants.clone();
        variants.push(("box".into(), full));
        variants.push(("span".into(), UVec3::new(full.x, span, full.z)));
        variants.push(("boxcap".into(), capped));
        variants.push(("spancap".into(), UVec3::new(full.x, span.min(capped.y), full.z)));
        let line: Vec<String> =
            variants.iter().map(|(name, size)| format!("{name}{:?}={:.1}", size.to_array(), cands(pos, p.world_min, inv, *size))).collect();
        println!("step {t} top y {:.2}: {}", ymax - p.world_min.y, line.join(" "));
    }
}
