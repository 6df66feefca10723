//! What the GPU-vs-CPU tests share: engines on the software adapter, the collapsing block they
//! compare on, and the comparisons.
#![allow(dead_code)]

use glam::{Vec3, Vec4};
use particle_sim_core::cpu::CpuEngine;
use particle_sim_core::gpu::context::GpuContext;
use particle_sim_core::gpu::engine::GpuEngine;
use particle_sim_core::layout::SCAN_BLOCK;
use particle_sim_core::params::{Preset, SimParams};
use particle_sim_core::particles::Particles;
use particle_sim_core::sim::{GridOptions, Simulation};
use particle_sim_core::stages::Tuning;

pub mod entities;

/// Particles of the compared scene.
pub const N: u32 = 4096;

pub fn gpu() -> GpuEngine {
    gpu_tuned(Tuning::default())
}

pub fn gpu_tuned(tuning: Tuning) -> GpuEngine {
    let ctx = GpuContext::for_tests().expect("a wgpu adapter: CI installs Mesa lavapipe (mesa-vulkan-drivers)");
    eprintln!("adapter: {}", ctx.adapter_name());
    GpuEngine::with_tuning(ctx, tuning).unwrap()
}

/// The cuda-sample block after 150 CPU steps: collapsing, many contacts, some at the collider.
pub fn scene() -> (SimParams, Particles) {
    let mut p = Preset::CudaSample.params();
    p.collider_center = Vec3::new(-0.75, -0.95, -0.75);
    let mut sim = Simulation::new(Box::new(CpuEngine::new()), p, N, GridOptions::default(), 5).unwrap();
    sim.step(150).unwrap();
    (p, sim.snapshot().unwrap().by_id())
}

pub fn run(ctx: &GpuContext, f: impl FnOnce(&mut wgpu::ComputePass)) {
    let mut enc = ctx.device.create_command_encoder(&Default::default());
    {
        let mut pass = enc.begin_compute_pass(&Default::default());
        f(&mut pass);
    }
    ctx.queue.submit([enc.finish()]);
    ctx.take_error().unwrap();
}

/// Ranks: within each cell a permutation of 0..count (atomics order ties arbitrarily).
pub fn assert_ranks_permute(hashes: &[u32], ranks: &[u32], counts: &[u32]) {
    let mut seen = vec![Vec::new(); counts.len()];
    for (h, r) in hashes.iter().zip(ranks) {
        seen[*h as usize].push(*r);
    }
    for (h, mut r) in seen.into_iter().enumerate() {
        r.sort();
        assert_eq!(r, (0..counts[h]).collect::<Vec<_>>(), "ranks of cell {h}");
    }
}

/// Particles per block of cells, as the hash counts them for the scan.
pub fn block_totals(counts: &[u32]) -> Vec<u32> {
    counts.chunks(SCAN_BLOCK as usize).map(|c| c.iter().sum()).collect()
}

pub fn max_diff(a: &[Vec4], b: &[Vec4]) -> f32 {
    a.iter().zip(b).map(|(x, y)| (*x - *y).abs().max_element()).fold(0.0, f32::max)
}

pub fn max_abs(a: &[Vec4]) -> f32 {
    a.iter().map(|x| x.abs().max_element()).fold(0.0, f32::max)
}

/// Sorted per-cell lists of `slots` (atomic grid) or of ranks' owners (counting sort).
pub fn cell_sets(counts: &[u32], m: u32, slots: &[u32]) -> Vec<Vec<u32>> {
    counts
        .iter()
        .enumerate()
        .map(|(h, &c)| {
            let mut v = slots[h * m as usize..h * m as usize + c.min(m) as usize].to_vec();
            v.sort();
            v
        })
        .collect()
}
