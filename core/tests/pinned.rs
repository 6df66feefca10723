//! The default path, pinned bit for bit: fixed scenes stepped on the CPU reference and on the
//! software adapter (Mesa lavapipe, one thread so that its atomics run in a fixed order) must
//! give exactly the state recorded before the tuning experiments were removed (commit e7e1d2a).
//! A change that moves any bit of any particle fails here; a deliberate change of the physics
//! records new hashes and says why in its commit.
//!
//! The GPU hashes hold for the lavapipe of Debian 12 (Mesa 22.3, as CI installs it); another
//! driver or compiler may round differently. The CPU hashes hold on x86-64.

use glam::Vec3;

use particle_sim_core::cpu::CpuEngine;
use particle_sim_core::engine::Engine;
use particle_sim_core::gpu::context::GpuContext;
use particle_sim_core::gpu::engine::GpuEngine;
use particle_sim_core::grid::{GridStrategy, REFIT_STEPS};
use particle_sim_core::params::{Preset, SimParams};
use particle_sim_core::particles::Particles;
use particle_sim_core::sim::{GridOptions, Simulation};
use particle_sim_core::stages::collide::CollideThreads;
use particle_sim_core::stages::Tuning;

/// FNV-1a over the bits of every position and velocity (xyz, by particle id), then the step.
fn fingerprint(p: &Particles, step: u64) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |bytes: &[u8]| {
        for b in bytes {
            h ^= *b as u64;
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    };
    for v in p.pos.iter().chain(&p.vel) {
        for c in v.truncate().to_array() {
            eat(&c.to_bits().to_le_bytes());
        }
    }
    eat(&step.to_le_bytes());
    h
}

/// The cuda-sample block with the collider in its path (many contacts, some at the sphere).
fn cuda_scene() -> SimParams {
    let mut p = Preset::CudaSample.params();
    p.collider_center = Vec3::new(-0.75, -0.95, -0.75);
    p
}

fn run(engine: Box<dyn Engine>, p: SimParams, n: u32, grid: GridOptions, steps: u32) -> u64 {
    let mut sim = Simulation::new(engine, p, n, grid, 5).unwrap();
    // In two calls, so that a batch boundary is inside the run.
    sim.step(steps / 2).unwrap();
    sim.step(steps - steps / 2).unwrap();
    let snap = sim.snapshot().unwrap();
    fingerprint(&snap.by_id(), snap.step)
}

fn gpu(threads: Option<CollideThreads>, mask: Option<bool>) -> Box<dyn Engine> {
    // Lavapipe reads this when the device is made: one thread runs the workgroups in order, so
    // the atomics that rank particles within a cell (and so the sums' order) repeat exactly.
    std::env::set_var("LP_NUM_THREADS", "1");
    let ctx = GpuContext::for_tests().expect("a wgpu adapter: CI installs Mesa lavapipe (mesa-vulkan-drivers)");
    assert_eq!(ctx.info.device_type, wgpu::DeviceType::Cpu, "the pinned hashes are lavapipe's");
    Box::new(GpuEngine::with_tuning(ctx, Tuning { threads, contact_mask: mask, ..Tuning::default() }).unwrap())
}

const SORT: GridOptions = GridOptions { strategy: GridStrategy::Sort, max_per_cell: 8, refit_steps: REFIT_STEPS };

#[test]
fn cpu_reference_is_pinned() {
    let atomic = GridOptions { strategy: GridStrategy::Atomic, ..SORT };
    let got = [
        run(Box::new(CpuEngine::new()), cuda_scene(), 4096, SORT, 200),
        run(Box::new(CpuEngine::new()), cuda_scene(), 4096, atomic, 200),
        // The default scene's box is folded: the grid is fitted and refitted every 100 steps.
        run(Box::new(CpuEngine::new()), Preset::Default.params(), 4096, SORT, 300),
    ];
    assert_eq!(got.map(|h| format!("{h:016x}")), CPU);
}

#[test]
fn gpu_default_path_is_pinned() {
    use CollideThreads::*;
    let got = [
        // Lavapipe's own default: one thread per particle, plain contact loop.
        run(gpu(None, None), cuda_scene(), 4096, SORT, 200),
        // The hardware defaults by count: rows, slabs, one thread with the contact mask.
        run(gpu(Some(Rows), None), cuda_scene(), 4096, SORT, 200),
        run(gpu(Some(Slabs), None), cuda_scene(), 4096, SORT, 200),
        run(gpu(Some(One), Some(true)), cuda_scene(), 4096, SORT, 200),
        run(gpu(None, None), Preset::Default.params(), 4096, SORT, 300),
    ];
    assert_eq!(got.map(|h| format!("{h:016x}")), GPU);
}

const CPU: [&str; 3] = ["397a39dbdfc9d618", "abeb61b733342c07", "a5dea654392862d5"];
const GPU: [&str; 5] = ["89d841bdc7e741cd", "d6f6433535251056", "8d0d36784b88b7c6", "89d841bdc7e741cd", "1f0e71e7d54f38c5"];
