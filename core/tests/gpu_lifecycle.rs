//! An engine gives its device back when it is dropped: a process that opens and drops a hundred
//! (a test binary, a node that re-opens its engine) ends with what it had after the first few.
//! On the NVIDIA driver the thirteenth engine of one test binary found no adapter while the
//! earlier ones were still held.

use particle_sim_core::engine::Engine;
use particle_sim_core::gpu::context::GpuContext;
use particle_sim_core::gpu::engine::GpuEngine;
use particle_sim_core::grid::{GridConfig, GridStrategy};
use particle_sim_core::params::Preset;
use particle_sim_core::pointcloud::{CloudFields, CloudRequest};
use particle_sim_core::scene::{self, ResetKind, SceneRng};

/// Threads and open files of this process (a device left open keeps lavapipe's worker threads
/// and the driver's files).
fn held() -> (usize, usize) {
    let count = |d: &str| std::fs::read_dir(d).map(|r| r.count()).unwrap_or(0);
    (count("/proc/self/task"), count("/proc/self/fd"))
}

/// Opens an engine, loads and steps it, leaves a snapshot and a cloud on their way, and drops it.
fn open_use_drop(n: u32) {
    let p = Preset::CudaSample.params();
    let ctx = GpuContext::for_tests().expect("a wgpu adapter: CI installs Mesa lavapipe (mesa-vulkan-drivers)");
    let mut e = GpuEngine::with_tuning(ctx, Default::default()).expect("an engine");
    let grid = GridConfig::new(&p, n, GridStrategy::Sort, 8);
    let state = scene::reset(ResetKind::Grid, &p, n as usize, &mut SceneRng::new(1));
    e.load(&grid, &state).unwrap();
    let u = particle_sim_core::bodies::Bodies::pack(&p, glam::Vec3::ZERO, &[]).uniforms(&p, &grid, n);
    e.step(&u, 2).unwrap();
    assert!(e.request_snapshot((2, 1.0)).unwrap());
    let cloud =
        CloudRequest { fields: CloudFields::default(), max_points: 0, head: vec![0; 8], tail: vec![0; 4], buffer: Vec::new(), radius: 0.0 };
    assert!(e.request_cloud(cloud, (2, 1.0)).unwrap());
}

#[test]
fn a_hundred_engines_opened_and_dropped_hold_nothing() {
    for _ in 0..3 {
        open_use_drop(512);
    }
    let (threads, files) = held();
    for k in 0..100 {
        open_use_drop(512 + k);
    }
    let (threads_after, files_after) = held();
    assert!(threads_after <= threads + 2, "threads {threads} -> {threads_after} after 100 engines");
    assert!(files_after <= files + 2, "open files {files} -> {files_after} after 100 engines");
}
