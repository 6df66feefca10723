//! Whole steps on the GPU against the CPU reference on the software adapter (Mesa lavapipe in
//! CI), for every grid strategy, collide variant and fold; regrids, writes and colliders.

mod common;

use glam::{Vec3, Vec4};
use particle_sim_core::bodies::{Bodies, Body, Sphere};
use particle_sim_core::cpu::CpuEngine;
use particle_sim_core::engine::Engine;
use particle_sim_core::gpu::context::GpuContext;
use particle_sim_core::gpu::engine::GpuEngine;
use particle_sim_core::gpu::state::unpack_state;
use particle_sim_core::grid::{GridConfig, GridStrategy};
use particle_sim_core::params::{Preset, SimParams};
use particle_sim_core::particles::{Particles, Snapshot};
use particle_sim_core::sim::{GridOptions, Simulation};
use particle_sim_core::stages::collide::CollideThreads;
use particle_sim_core::stages::Tuning;

use common::*;

/// Ten steps from `state` on `grid` by the CPU twin and by a GPU engine with `tuning` agree
/// (positions to 1e-4 of how far they moved, velocities to 1e-3 of the largest); returns the
/// GPU engine and its snapshot.
fn ten_steps_agree(p: &SimParams, grid: &GridConfig, state: &Particles, tuning: Tuning, what: &str) -> (GpuEngine, Snapshot) {
    let u = Bodies::default().uniforms(p, grid, N);
    let mut c = CpuEngine::new();
    c.load(grid, state).unwrap();
    c.step(&u, 10).unwrap();
    let mut g = gpu_tuned(tuning);
    g.load(grid, state).unwrap();
    g.step(&u, 10).unwrap();
    let gs = g.snapshot((10, 0.0)).unwrap();
    let (a, b) = (c.snapshot((10, 0.0)).unwrap().by_id(), gs.by_id());
    let moved = max_diff(&a.pos, &state.pos);
    let d = max_diff(&a.pos, &b.pos);
    assert!(d <= 1e-4 * moved.max(1e-3), "{what}: positions differ by {d} (moved {moved})");
    assert!(max_diff(&a.vel, &b.vel) <= 1e-3 * max_abs(&a.vel), "{what}: velocities");
    (g, gs)
}

#[test]
fn whole_steps_agree_for_every_strategy() {
    let (p, state) = scene();
    // Every strategy, and every kernel choice the bench measures: each collide variant (one,
    // three, nine threads per particle), wide workgroups, the wide
    // scan, the loops with wgpu's iteration counter, the contact mask on and off.
    let t = |threads, wg_collide| Tuning { wg_collide, threads: Some(threads), ..Tuning::default() };
    let (one, slabs, rows) = (CollideThreads::One, CollideThreads::Slabs, CollideThreads::Rows);
    let cases = [
        (GridStrategy::Sort, t(one, 64)),
        (GridStrategy::Sort, t(slabs, 64)),
        (GridStrategy::Sort, t(rows, 64)),
        (GridStrategy::Sort, t(one, 256)),
        (GridStrategy::Sort, t(one, 1024)),
        (GridStrategy::Sort, Tuning { scan_run: Some(16), ..t(one, 64) }),
        (GridStrategy::Sort, Tuning { loop_bounds: true, ..t(rows, 64) }),
        (GridStrategy::Sort, Tuning { loop_bounds: true, contact_mask: Some(false), ..t(one, 64) }),
        (GridStrategy::Sort, Tuning { contact_mask: Some(true), ..t(slabs, 64) }),
        (GridStrategy::Sort, Tuning { contact_mask: Some(true), ..t(one, 64) }),
        (GridStrategy::Atomic, Tuning { loop_bounds: true, ..t(one, 64) }),
        (GridStrategy::Atomic, t(one, 64)),
    ];
    for (strategy, tuning) in cases {
        let grid = GridConfig::new(&p, N, strategy, 8);
        let (mut g, gs) = ten_steps_agree(&p, &grid, &state, tuning, &format!("{strategy:?}/{tuning:?}"));
        let threads = tuning.threads.filter(|_| strategy == GridStrategy::Sort);
        assert_eq!(g.collide_threads(), threads, "the atomic grid has one collide");
        let mut ids = gs.ids.clone();
        ids.sort();
        assert_eq!(ids, (0..N).collect::<Vec<_>>(), "ids stay a permutation");
        // The asynchronous, double-buffered readback gives the same state.
        assert!(g.request_snapshot((10, 0.0)).unwrap());
        let t0 = std::time::Instant::now();
        let snap = loop {
            if let Some(s) = g.poll_snapshot().unwrap() {
                break s;
            }
            assert!(t0.elapsed().as_secs() < 30, "readback never completed");
            std::thread::sleep(std::time::Duration::from_millis(1));
        };
        assert_eq!(snap.particles, gs.particles);
        assert_eq!(snap.ids, gs.ids);
    }
}

#[test]
fn folds_that_are_not_powers_of_two_agree() {
    // Grids smaller than the box on every axis, in sizes that are not powers of two: coordinates
    // wrap modulo, so far cells share hashes and rows wrap inside the box. Whole steps of each
    // collide variant (and the atomic grid) against the CPU twin.
    let (p, state) = scene();
    let t = |threads, mask| Tuning { threads: Some(threads), contact_mask: Some(mask), ..Tuning::default() };
    let (one, slabs, rows) = (CollideThreads::One, CollideThreads::Slabs, CollideThreads::Rows);
    for size in [glam::UVec3::new(40, 13, 24), glam::UVec3::new(5, 61, 7)] {
        for (strategy, tuning) in [
            (GridStrategy::Sort, t(one, true)),
            (GridStrategy::Sort, t(one, false)),
            (GridStrategy::Sort, t(slabs, true)),
            (GridStrategy::Sort, t(rows, true)),
            (GridStrategy::Atomic, t(one, false)),
        ] {
            let mut grid = GridConfig::new(&p, N, strategy, 64);
            grid.size = size;
            assert!(grid.is_folded(&p));
            ten_steps_agree(&p, &grid, &state, tuning, &format!("{size}/{strategy:?}/{tuning:?}"));
        }
    }
}

#[test]
fn a_refused_regrid_changes_nothing() {
    // A grid the hash cannot index (an axis of 3 cells) and one whose cell
    // buffers no storage binding holds (2^27 cells: 512 MiB of starts, 4 GiB of atomic slots)
    // are refused with a clear error; the GPU keeps its grid, its state slot for slot and
    // steps on as before.
    let (p, state) = scene();
    for strategy in [GridStrategy::Sort, GridStrategy::Atomic] {
        let grid = GridConfig::new(&p, N, strategy, 8);
        let mut g = gpu();
        g.load(&grid, &state).unwrap();
        g.step(&Bodies::default().uniforms(&p, &grid, N), 3).unwrap();
        let stored = |e: &GpuEngine| {
            let b = e.buffers().unwrap();
            (b.pos[e.state().0].read(e.context()).unwrap(), b.vel[e.state().0].read(e.context()).unwrap(), b.grid)
        };
        let before = stored(&g);
        let thin = GridConfig { size: glam::UVec3::new(3, 64, 64), ..grid };
        let huge = GridConfig { size: glam::UVec3::new(512, 512, 512), strategy: GridStrategy::Atomic, ..grid };
        for (bad, says) in [(thin, "at least 4"), (huge, "exceeds the limit")] {
            if bad.strategy != strategy {
                continue;
            }
            let err = g.regrid(&bad).unwrap_err().to_string();
            assert!(err.contains(says), "{strategy:?}: {err}");
            assert_eq!(stored(&g), before, "{strategy:?}: kept after {err}");
        }
        let u = Bodies::default().uniforms(&p, &grid, N);
        let mut c = CpuEngine::new();
        c.load(&grid, &state).unwrap();
        c.step(&u, 13).unwrap();
        g.step(&u, 10).unwrap();
        let (a, b) = (c.snapshot((0, 0.0)).unwrap().by_id(), g.snapshot((0, 0.0)).unwrap().by_id());
        let d = max_diff(&a.pos, &b.pos);
        assert!(d <= 1e-4 * max_diff(&a.pos, &state.pos).max(1e-3), "{strategy:?}: positions differ by {d} after a refused regrid");
    }
}

#[test]
fn regrid_keeps_the_particles_and_steps_like_a_fresh_load() {
    // The scene on its grid, moved to another (the refit of a folded grid) of the same cell
    // count, of fewer and of more cells: nothing is lost, the GPU keeps its particles in their
    // slots (no reload through the host: only the cell buffers are replaced), and the next steps
    // match the CPU engine regridded the same way.
    let (p, state) = scene();
    let grid = GridConfig::new(&p, N, GridStrategy::Sort, 8);
    let s = grid.size;
    for size in [glam::UVec3::new(s.x * 2, s.y / 2, s.z), glam::UVec3::new(s.x, s.y / 2 + 3, s.z), glam::UVec3::new(s.x * 2, s.y, s.z)] {
        let other = GridConfig { size, ..grid };
        let u = Bodies::default().uniforms(&p, &other, N);
        let mut c = CpuEngine::new();
        let mut g = gpu();
        for e in [&mut c as &mut dyn Engine, &mut g as &mut dyn Engine] {
            e.load(&grid, &state).unwrap();
            e.step(&Bodies::default().uniforms(&p, &grid, N), 3).unwrap();
            let before = e.snapshot((0, 0.0)).unwrap().by_id();
            e.regrid(&other).unwrap();
            let after = e.snapshot((0, 0.0)).unwrap().by_id();
            assert_eq!(before.pos, after.pos, "{size}, {}: positions by id kept", e.name());
            assert_eq!(before.vel, after.vel, "{size}, {}: velocities by id kept", e.name());
        }
        // The GPU's stored state: sorted by cell, not by id (a reload would store it by id), and
        // kept so; the cell buffers sized for the new grid.
        let mut h = gpu();
        let stored = |e: &GpuEngine| e.buffers().unwrap().pos[e.state().0].read(e.context()).unwrap();
        h.load(&grid, &state).unwrap();
        h.step(&Bodies::default().uniforms(&p, &grid, N), 3).unwrap();
        let slots = stored(&h);
        assert_ne!(unpack_state(&slots, &slots).1, (0..N).collect::<Vec<u32>>(), "{size}: sorted by the steps");
        h.regrid(&other).unwrap();
        assert_eq!(stored(&h), slots, "{size}: the GPU's slots kept");
        let b = h.buffers().unwrap();
        assert_eq!((b.counts.len, b.grid), (other.num_cells() as u64, other), "{size}: cell buffers for the new grid");
        // Each engine samples the storage slots its rule names: every k-th (CPU), runs (GPU).
        let stride: Vec<u64> = (0..N as u64).step_by(particle_sim_core::engine::sample_stride(N as usize, 1000)).collect();
        let runs: Vec<u64> = particle_sim_core::engine::sample_runs(N as u64, 1000).flatten().collect();
        for (e, slots) in [(&mut c as &mut dyn Engine, stride), (&mut g as &mut dyn Engine, runs)] {
            e.step(&u, 10).unwrap();
            let now = e.snapshot((0, 0.0)).unwrap().particles;
            let sample = e.sample(1000).unwrap().wait().unwrap();
            assert!(sample.len() >= 256 && sample.len() <= 1024, "{}: {} sampled", e.name(), sample.len());
            assert_eq!(sample.vel.len(), sample.len(), "{}: a velocity per position", e.name());
            let at = |v: &[Vec4]| slots.iter().map(|&i| v[i as usize].truncate()).collect::<Vec<_>>();
            let xyz = |v: &[Vec4]| v.iter().map(|q| q.truncate()).collect::<Vec<_>>();
            assert_eq!((xyz(&sample.pos), xyz(&sample.vel)), (at(&now.pos), at(&now.vel)), "{}: the slots of its rule", e.name());
        }
        let (a, b) = (c.snapshot((0, 0.0)).unwrap().by_id(), g.snapshot((0, 0.0)).unwrap().by_id());
        let moved = max_diff(&a.pos, &state.pos);
        let d = max_diff(&a.pos, &b.pos);
        assert!(d <= 1e-4 * moved.max(1e-3), "{size}: positions differ by {d} after the regrid (moved {moved})");
        // A sample is of the positions when it was asked for, whatever steps follow.
        for e in [&mut c as &mut dyn Engine, &mut g as &mut dyn Engine] {
            let now = e.snapshot((0, 0.0)).unwrap().particles;
            let sample = e.sample(usize::MAX).unwrap();
            e.step(&u, 5).unwrap();
            let got = sample.wait().unwrap();
            assert_eq!((got.pos, got.vel), (now.pos.clone(), now.vel), "{}: the sample of all particles", e.name());
            assert_ne!(e.snapshot((0, 0.0)).unwrap().particles.pos, now.pos, "{}: the steps moved them", e.name());
        }
    }
}

#[test]
fn new_uniforms_rehash_the_grid() {
    // Shift the box by 1.5 cells after 5 steps: same grid size, other cells. A step that reused the
    // hashes computed under the old uniforms would sort by the old cells and miss contacts.
    let (p, state) = scene();
    for strategy in [GridStrategy::Sort, GridStrategy::Atomic] {
        let grid = GridConfig::new(&p, N, strategy, 8);
        let u = Bodies::default().uniforms(&p, &grid, N);
        let shift = Vec3::splat(-1.5 * grid.cell_size);
        let mut q = p;
        q.world_min += shift;
        q.world_max += shift;
        assert_eq!(GridConfig::new(&q, N, strategy, 8), grid);
        let u2 = Bodies::default().uniforms(&q, &grid, N);
        let mut c = CpuEngine::new();
        c.load(&grid, &state).unwrap();
        let mut g = gpu();
        g.load(&grid, &state).unwrap();
        for e in [&mut c as &mut dyn Engine, &mut g as &mut dyn Engine] {
            e.step(&u, 5).unwrap();
            e.step(&u2, 5).unwrap();
        }
        let (a, b) = (c.snapshot((0, 0.0)).unwrap().by_id(), g.snapshot((0, 0.0)).unwrap().by_id());
        let moved = max_diff(&a.pos, &state.pos);
        let d = max_diff(&a.pos, &b.pos);
        assert!(d <= 1e-4 * moved.max(1e-3), "{strategy:?}: positions differ by {d} after the shift");
    }
}

#[test]
fn oversized_counts_are_refused_with_the_limit() {
    let mut g = gpu();
    let p = Preset::CudaSample.params();
    let grid = GridConfig::new(&p, 16, GridStrategy::Sort, 8);
    let particle_sim_core::engine::Capacity { max: limit, why } = g.max_particles(&grid);
    assert!(limit > 0 && !why.is_empty());
    let mut sim = Simulation::new(Box::new(gpu()), p, 16, GridOptions::default(), 1).unwrap();
    let err = sim.set_particle_count(u32::MAX).unwrap_err().to_string();
    assert!(err.contains(&limit.to_string()), "{err}");
    assert_eq!(sim.len(), 16);
    let _ = g.load(&grid, &Particles::new(vec![Vec4::ZERO; 16], vec![Vec4::ZERO; 16]));
}

#[test]
fn collide_variant_by_adapter_and_count() {
    // A software adapter runs one thread per particle; a GPU picks by count.
    let (p, state) = scene();
    let mut g = gpu();
    g.load(&GridConfig::new(&p, N, GridStrategy::Sort, 8), &state).unwrap();
    let cpu = g.context().info.device_type == wgpu::DeviceType::Cpu;
    let want = if cpu { CollideThreads::One } else { CollideThreads::default_for(N) };
    assert_eq!(g.collide_threads(), Some(want), "on {}", g.context().adapter_name());
    // And the scan's cells per thread by adapter (when PARTICLE_SIM_SCAN_RUN does not force it).
    let run = if cpu { Some(particle_sim_core::stages::scan::CPU_SCAN_RUN) } else { None };
    assert_eq!(g.pipeline().tuning.scan_run, run, "on {}", g.context().adapter_name());
    // And the contact mask: off on a software adapter, by collide variant on a GPU.
    let mask = if cpu { Some(false) } else { None };
    assert_eq!(g.pipeline().tuning.contact_mask, mask, "on {}", g.context().adapter_name());
}

#[test]
fn collide_workgroup_over_the_device_limit_is_refused() {
    let ctx = GpuContext::for_tests().expect("a wgpu adapter");
    let limit = ctx.limits.max_compute_invocations_per_workgroup.min(ctx.limits.max_compute_workgroup_size_x);
    let err = GpuEngine::with_tuning(ctx, Tuning { wg_collide: limit + 1, ..Tuning::default() }).err().expect("refused");
    let text = err.to_string();
    assert!(text.contains("collide workgroup") && text.contains(&limit.to_string()), "{text}");
}

#[test]
fn a_write_keeps_the_ids_of_the_slots_it_overwrites() {
    // The GPU keeps each particle's id in its position's w: a write of positions must not
    // overwrite them (sorted steps have moved the ids away from storage order first).
    let (p, state) = scene();
    let grid = GridConfig::new(&p, N, GridStrategy::Sort, 8);
    let u = Bodies::default().uniforms(&p, &grid, N);
    let mut g = gpu();
    g.load(&grid, &state).unwrap();
    g.step(&u, 3).unwrap();
    let before = g.snapshot((0, 0.0)).unwrap();
    assert_ne!(before.ids, (0..N).collect::<Vec<_>>(), "sorted steps permute the storage order");
    let k = 100;
    let new = Particles::new(state.pos[..k].iter().rev().copied().collect(), state.vel[k..2 * k].to_vec());
    g.write(10, &new).unwrap();
    let after = g.snapshot((0, 0.0)).unwrap();
    assert_eq!(after.ids, before.ids, "ids kept");
    assert_eq!(after.particles.pos[10..10 + k], new.pos[..], "written positions");
    assert_eq!(after.particles.vel[10..10 + k], new.vel[..], "written velocities");
    assert_eq!(after.particles.pos[..10], before.particles.pos[..10], "the rest untouched");
    assert_eq!(after.particles.pos[10 + k..], before.particles.pos[10 + k..], "the rest untouched");
}

#[test]
fn several_moving_colliders_agree_and_push() {
    // Many spheres on a few links among the particles besides the parameter's, moving; the CPU
    // twin and the GPU agree step for step, and the spheres do push (the state differs from a
    // run without them).
    let (p, state) = scene();
    let grid = GridConfig::new(&p, N, GridStrategy::Sort, 8);
    let bodies: Vec<Body> = (0..4)
        .map(|l| Body {
            origin: Vec3::new(-0.8, -0.95, -0.8),
            spheres: (0..64)
                .map(|k| {
                    let a = (l * 64 + k) as f32 * std::f32::consts::TAU / 256.0;
                    let r = 0.1 + 0.001 * k as f32;
                    Sphere {
                        center: Vec3::new(-0.8 + r * a.cos(), -0.95, -0.8 + r * a.sin()),
                        radius: 0.01 + 0.0002 * k as f32,
                        velocity: Vec3::new(0.0, 0.003, 0.0),
                    }
                })
                .collect(),
            ..Body::default()
        })
        .collect();
    let packed = Bodies { measured: true, ..Bodies::pack(&p, Vec3::ZERO, &bodies) };
    let u = packed.uniforms(&p, &grid, N);
    assert_eq!(u.num_spheres, 257);
    let mut c = CpuEngine::new();
    c.set_bodies(&packed).unwrap();
    c.load(&grid, &state).unwrap();
    c.step(&u, 10).unwrap();
    let a = c.snapshot((10, 0.0)).unwrap().by_id();
    let moved = max_diff(&a.pos, &state.pos);
    let wc = c.take_impulses().unwrap();
    let big = wc.iter().map(|w| w.force.length().max(w.torque.length())).fold(0.0, f32::max);
    assert!(big > 0.0, "no contact with the spheres");
    // Every collide variant and the atomic grid: the wrench reads the state each collide read.
    let sorted = CollideThreads::ALL.map(|t| (GridStrategy::Sort, Tuning { threads: Some(t), ..Tuning::default() }));
    for (strategy, tuning) in sorted.into_iter().chain([(GridStrategy::Atomic, Tuning::default())]) {
        let mut g = gpu_tuned(tuning);
        g.set_bodies(&packed).unwrap();
        let grid = GridConfig { strategy, ..grid };
        g.load(&grid, &state).unwrap();
        g.step(&packed.uniforms(&p, &grid, N), 10).unwrap();
        let b = g.snapshot((10, 0.0)).unwrap().by_id();
        let d = max_diff(&a.pos, &b.pos);
        assert!(d <= 1e-4 * moved.max(1e-3), "{strategy:?}/{tuning:?}: positions differ by {d} (moved {moved})");
        assert!(max_diff(&a.vel, &b.vel) <= 1e-3 * max_abs(&a.vel), "{strategy:?}/{tuning:?}: velocities");
        // The wrenches: the same impulses within float tolerance, and not nothing.
        let wg = g.take_impulses().unwrap();
        assert_eq!((wc.len(), wg.len()), (5, 5));
        for (k, (x, y)) in wc.iter().zip(&wg).enumerate() {
            let (df, dt) = ((x.force - y.force).length(), (x.torque - y.torque).length());
            assert!(df <= 1e-3 * big && dt <= 1e-3 * big, "{strategy:?}/{tuning:?} link {k}: cpu {x:?} gpu {y:?}");
        }
    }
    let mut bare = CpuEngine::new();
    bare.load(&grid, &state).unwrap();
    bare.step(&Bodies::default().uniforms(&p, &grid, N), 10).unwrap();
    let without = bare.snapshot((10, 0.0)).unwrap().by_id();
    assert!(max_diff(&a.vel, &without.vel) > 1e-2 * max_abs(&a.vel), "the spheres changed nothing");
}
