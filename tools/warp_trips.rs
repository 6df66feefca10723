//! How much of the one-thread collide's work a warp of 32 consecutive (cell-sorted) particles runs
//! in lockstep, on the CPU twin's state of the bench scene at given steps: per row (what the
//! collide does now: each of the 9 row loops runs as long as its lane with the longest range)
//! against flattened (one loop over a lane's 9 rows back to back: as long as its lane with the
//! most candidates in all), and the same for the contacts (per row, per z slab, per
//! neighbourhood: `PARTICLE_SIM_DEFER` 0, 1, 2):
//!     cargo run --release -p particle_sim_tools --bin warp_trips -- N STEP[,STEP...]
//! The CUDA twin (`bench/cuda/collide_probe.cu`) prints the per-row figures on the GPU's state.
use particle_sim::bench::cuda_scene;
use particle_sim::cpu::hash::{cell_coord, cell_hash, hash_count};
use particle_sim::cpu::scan::exclusive_scan;
use particle_sim::cpu::CpuEngine;
use particle_sim::sim::{GridOptions, Simulation};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    if args.len() != 3 {
        return Err("usage: warp_trips N STEP[,STEP...]".into());
    }
    let n: u32 = args[1].parse()?;
    let mut sim = Simulation::new(Box::new(CpuEngine::new()), cuda_scene(n), n, GridOptions::default(), 42)?;
    let mut done = 0;
    for t in args[2].split(',') {
        let t: u32 = t.parse()?;
        sim.step(t.saturating_sub(done))?;
        done = done.max(t);
        let u = sim.uniforms();
        let snap = sim.snapshot()?;
        // The next step's sorted order, as the CPU twin's stages build it (hash and rank, scan,
        // reorder).
        let pos = &snap.particles.pos;
        let (mut hashes, mut ranks) = (vec![0u32; pos.len()], vec![0u32; pos.len()]);
        let mut counts = vec![0u32; u.num_cells as usize];
        hash_count(&u, pos, &mut hashes, &mut ranks, &mut counts);
        let mut start = vec![0u32; u.num_cells as usize + 1];
        start[u.num_cells as usize] = exclusive_scan(&counts, &mut start);
        let mut sorted = vec![glam::Vec4::ZERO; pos.len()];
        for ((q, &h), &r) in pos.iter().zip(&hashes).zip(&ranks) {
            sorted[(start[h as usize] + r) as usize] = *q;
        }
        let cd2 = 4.0 * u.particle_radius * u.particle_radius;
        let (mut cand, mut cont, mut row_c, mut flat_c) = (0u64, 0u64, 0u64, 0u64);
        let (mut row_k, mut slab_k, mut hood_k) = (0u64, 0u64, 0u64);
        for w in sorted.chunks(32) {
            // Per lane and row: range length and contacts.
            let mut len = [[0u32; 9]; 32];
            let mut k = [[0u32; 9]; 32];
            for (l, q) in w.iter().enumerate() {
                let c = cell_coord(&u, q.truncate());
                for r in 0..9 {
                    for x in -1..=1 {
                        let h = cell_hash(&u, c + glam::IVec3::new(x, r % 3 - 1, r / 3 - 1)) as usize;
                        len[l][r as usize] += start[h + 1] - start[h];
                        for o in &sorted[start[h] as usize..start[h + 1] as usize] {
                            let d2 = (o.truncate() - q.truncate()).length_squared();
                            k[l][r as usize] += (d2 < cd2 && d2 > 0.0) as u32;
                        }
                    }
                }
            }
            let lanes = w.len();
            let sum = |a: &[u32; 9]| a.iter().sum::<u32>() as u64;
            cand += len[..lanes].iter().map(sum).sum::<u64>();
            cont += k[..lanes].iter().map(sum).sum::<u64>();
            let per_row = |m: &[[u32; 9]; 32]| (0..9).map(|r| m[..lanes].iter().map(|a| a[r]).max().unwrap() as u64).sum::<u64>();
            row_c += per_row(&len) * lanes as u64;
            row_k += per_row(&k) * lanes as u64;
            flat_c += len[..lanes].iter().map(sum).max().unwrap() * lanes as u64;
            hood_k += k[..lanes].iter().map(sum).max().unwrap() * lanes as u64;
            let slab = |a: &[u32; 9], z: usize| (a[3 * z] + a[3 * z + 1] + a[3 * z + 2]) as u64;
            slab_k += (0..3).map(|z| k[..lanes].iter().map(|a| slab(a, z)).max().unwrap()).sum::<u64>() * lanes as u64;
        }
        let per = |x: u64| x as f64 / n as f64;
        println!(
            "n {n} step {t} grid {:?}: {:.2} candidates, {:.2} contacts per particle; lockstep trips per particle: candidates per row {:.2}, flattened {:.2}; contacts per row {:.2}, per slab {:.2}, per neighbourhood {:.2}",
            sim.grid().size,
            per(cand),
            per(cont),
            per(row_c),
            per(flat_c),
            per(row_k),
            per(slab_k),
            per(hood_k)
        );
    }
    Ok(())
}
