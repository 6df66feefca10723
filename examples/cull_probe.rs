//! Counts, per particle, the candidates of the 27 neighbour cells (aliases of the folded grid
//! included), those left when the cells out of contact reach are skipped (the `CULL` pipeline
//! constant of shaders/collide.wgsl), the rows of 3 cells left, and the contacts, along a CPU run
//! of the cuda-sample scene. BENCHMARKS.md (fifth round) quotes its output,
//! `bench/results/cull_probe.txt`:
//!     cargo run --release --example cull_probe -- 65536 1000
use glam::{IVec3, UVec3, Vec3};
use particle_sim::bench::cuda_scene;
use particle_sim::cpu::CpuEngine;
use particle_sim::sim::{GridOptions, Simulation};
use std::collections::HashMap;

fn main() {
    let n: u32 = std::env::args().nth(1).unwrap().parse().unwrap();
    let last: u32 = std::env::args().nth(2).unwrap().parse().unwrap();
    let p = cuda_scene(n);
    let mut sim = Simulation::new(Box::new(CpuEngine::new()), p, n, GridOptions::default(), 42).unwrap();
    let mut done = 0;
    for t in [0u32, 300, 1000, 2000, 4000] {
        if t > last {
            break;
        }
        sim.step(t - done).unwrap();
        done = t;
        let g = *sim.grid();
        let s = sim.snapshot().unwrap();
        let pos: Vec<Vec3> = s.by_id().pos.iter().map(|q| q.truncate()).collect();
        let inv = 1.0 / g.cell_size;
        let size = g.size;
        let wrap = |c: IVec3| -> u64 {
            let w = c.as_uvec3() & (size - UVec3::ONE);
            ((w.z as u64 * size.y as u64) + w.y as u64) * size.x as u64 + w.x as u64
        };
        let mut cells: HashMap<u64, Vec<u32>> = HashMap::new();
        for (i, q) in pos.iter().enumerate() {
            cells.entry(wrap(((*q - p.world_min) * inv).floor().as_ivec3())).or_default().push(i as u32);
        }
        let reach = 2.0 * p.particle_radius * inv;
        let (mut all, mut kept, mut rows, mut contacts) = (0u64, 0u64, 0u64, 0u64);
        for q in &pos {
            let sc = (*q - p.world_min) * inv;
            let f = sc.floor();
            let u = sc - f;
            let gap = |o: IVec3| {
                let e = Vec3::select(o.cmplt(IVec3::ZERO), u, Vec3::ZERO) + Vec3::select(o.cmpgt(IVec3::ZERO), Vec3::ONE - u, Vec3::ZERO);
                e.length_squared()
            };
            for dz in -1..=1 {
                for dy in -1..=1 {
                    rows += (gap(IVec3::new(0, dy, dz)) < reach * reach) as u64;
                    for dx in -1..=1 {
                        let o = IVec3::new(dx, dy, dz);
                        let Some(js) = cells.get(&wrap(f.as_ivec3() + o)) else { continue };
                        all += js.len() as u64;
                        if gap(o) < reach * reach {
                            kept += js.len() as u64;
                        }
                        let d = 2.0 * p.particle_radius;
                        contacts += js
                            .iter()
                            .filter(|&&j| {
                                let r = pos[j as usize] - *q;
                                r != Vec3::ZERO && r.length_squared() < d * d
                            })
                            .count() as u64;
                    }
                }
            }
        }
        let per = |x: u64| x as f64 / n as f64;
        println!(
            "n {n} step {t} grid {:?}: candidates {:.1}, within reach {:.1} ({:.0}%), rows {:.2} of 9, contacts {:.1}",
            size.to_array(),
            per(all),
            per(kept),
            100.0 * kept as f64 / all as f64,
            per(rows),
            per(contacts)
        );
    }
}
