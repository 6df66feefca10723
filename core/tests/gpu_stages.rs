//! The GPU's stages one by one against their CPU twins on the software adapter (Mesa lavapipe in
//! CI): integer stages exactly (ranks and slots up to ties within a cell), float stages within a
//! stated tolerance.

mod common;

use glam::{Vec3, Vec4};

use common::*;
use particle_sim_core::bodies::Bodies;
use particle_sim_core::cpu;
use particle_sim_core::engine::Engine;
use particle_sim_core::gpu::engine::GpuEngine;
use particle_sim_core::gpu::state::{ranks_of, unpack_state, SimBuffers};
use particle_sim_core::grid::{GridConfig, GridStrategy};
use particle_sim_core::layout::SimUniforms;
use particle_sim_core::params::{Preset, SimParams};
use particle_sim_core::particles::Particles;
use particle_sim_core::stages::collide::{Collide, CollideThreads};
use particle_sim_core::stages::scan::Scan;
use particle_sim_core::stages::{State, Tuning, STAGE_NAMES};

/// A profiled step says which stages it recorded, the hash stage only when the step must hash:
/// the stage times count only those (the others' queries hold an earlier step's stamps).
#[test]
fn a_profiled_step_names_the_stages_it_recorded() {
    let (_, _, _, _, g) = sorted_engine();
    let (ctx, b, pl) = (g.context(), g.buffers().unwrap(), g.pipeline());
    assert!(ctx.timestamps, "the adapter times its passes");
    let bindings = pl.bind(&ctx.device, b);
    let count = 2 * STAGE_NAMES.len() as u32;
    let queries = ctx.device.create_query_set(&wgpu::QuerySetDescriptor { label: None, ty: wgpu::QueryType::Timestamp, count });
    let recorded = |hashed| {
        let mut enc = ctx.device.create_command_encoder(&Default::default());
        let (_, ran) = pl.encode_profiled_step(&mut enc, &bindings, b, State::default(), hashed, 0, &queries);
        ctx.queue.submit([enc.finish()]);
        ctx.take_error().unwrap();
        ran.iter().map(|&k| STAGE_NAMES[k]).collect::<Vec<_>>()
    };
    assert_eq!(recorded(false), ["hash", "scan", "reorder", "collide"]);
    assert_eq!(recorded(true), ["scan", "reorder", "collide"], "the hash is collide's");
}

#[test]
fn sort_stages() {
    let (p, state, u, bodies, mut g) = sorted_engine();
    let sorted = grid_build(&u, &state, &mut g);
    collide_variants(&p, &u, &bodies, &g, &sorted);
}

/// The sorted grid's engine (the plain contact loop in every variant; the mask is checked against
/// it), loaded with the compared block and its uniforms.
fn sorted_engine() -> (SimParams, Particles, SimUniforms, Bodies, GpuEngine) {
    let (p, state) = scene();
    let grid = GridConfig::new(&p, N, GridStrategy::Sort, 8);
    let bodies = Bodies::pack(&p, Vec3::new(0.002, 0.0, 0.0), &[]);
    let u = bodies.uniforms(&p, &grid, N);
    let mut g = gpu_tuned(Tuning { contact_mask: Some(false), ..Tuning::default() });
    g.set_bodies(&bodies).unwrap();
    g.load(&grid, &state).unwrap();
    g.write_uniforms(&u).unwrap();
    (p, state, u, bodies, g)
}

/// The sorted state the GPU's grid build left, with the CPU twin's view of it.
struct Sorted {
    pos: Vec<Vec4>,
    vel: Vec<Vec4>,
    ids: Vec<u32>,
    starts: Vec<u32>,
}

/// hash, scan and reorder on the GPU against their CPU twins; the sorted state.
fn grid_build(u: &SimUniforms, state: &Particles, g: &mut GpuEngine) -> Sorted {
    let (ctx, b, pl) = (g.context(), g.buffers().unwrap(), g.pipeline());
    let cells = b.grid.num_cells() as usize;

    // hash: count + rank
    let hb = pl.hash.bind(&ctx.device, b, 0);
    run(ctx, |pass| pl.hash.encode(pass, &hb, b));
    let (mut hashes, mut ranks, mut counts) = (vec![0; N as usize], vec![0; N as usize], vec![0; cells]);
    cpu::hash::hash_count(u, &state.pos, &mut hashes, &mut ranks, &mut counts);
    // (The ranks live in the velocities' w.)
    let (grank, gcount) = (ranks_of(&b.vel[0].read(ctx).unwrap()), b.counts.read(ctx).unwrap());
    assert_eq!(gcount, counts, "cell counts");
    assert_ranks_permute(&hashes, &grank, &counts);
    assert!(counts.iter().any(|&c| c >= 2), "scene should have shared cells");
    assert_eq!(b.block_totals().read(ctx).unwrap(), block_totals(&counts), "block totals");

    // scan: cell starts, and the sentinel after the last cell
    let sb = pl.scan.bind(&ctx.device, b);
    run(ctx, |pass| pl.scan.encode(pass, &sb, false));
    let mut starts = vec![0; cells + 1];
    assert_eq!(cpu::scan::exclusive_scan(&gcount, &mut starts[..cells]), N);
    starts[cells] = N;
    assert_eq!(b.starts.read(ctx).unwrap(), starts, "cell starts");

    // reorder (the GPU's ranks, so the result is deterministic); it zeroes the used counters
    let rb = pl.reorder.bind(&ctx.device, b, 0);
    run(ctx, |pass| pl.reorder.encode(pass, &rb, b));
    let ids: Vec<u32> = (0..N).collect();
    let src = cpu::reorder::Unsorted { hashes: &hashes, ranks: &grank, starts: &starts, pos: &state.pos, vel: &state.vel, ids: &ids };
    let (mut spos, mut svel, mut sids) = (vec![Vec4::ZERO; N as usize], vec![Vec4::ZERO; N as usize], vec![0; N as usize]);
    let mut ccount = gcount.clone();
    cpu::reorder::reorder(&src, &mut ccount, &mut spos, &mut svel, &mut sids);
    assert!(ccount.iter().all(|&c| c == 0));
    assert!(b.counts.read(ctx).unwrap().iter().all(|&c| c == 0), "reorder zeroes the counters");
    assert!(b.block_totals().read(ctx).unwrap().iter().all(|&c| c == 0), "and the block totals");
    // The ids travel in the positions' w (the ranks in the velocities').
    let (sorted, gids) = unpack_state(&b.pos[1].read(ctx).unwrap(), &b.vel[1].read(ctx).unwrap());
    assert_eq!(sorted.pos, spos, "sorted positions");
    assert_eq!(sorted.vel, svel, "sorted velocities");
    assert_eq!(gids, sids, "sorted ids");
    let sorted_hash: Vec<u32> = sids.iter().map(|&i| hashes[i as usize]).collect();
    assert!(sorted_hash.windows(2).all(|w| w[0] <= w[1]), "in cell order");
    Sorted { pos: spos, vel: svel, ids: sids, starts }
}

/// collide + integrate on the sorted state, writing pos[0], vel[0]; every variant (and the
/// contact mask), the last one's fused hash checked.
fn collide_variants(p: &SimParams, u: &SimUniforms, bodies: &Bodies, g: &GpuEngine, s: &Sorted) {
    let (ctx, b, pl) = (g.context(), g.buffers().unwrap(), g.pipeline());
    let cells = b.grid.num_cells() as usize;
    let (spos, svel, sids, starts) = (&s.pos, &s.vel, &s.ids, &s.starts);
    // collide + integrate on the sorted state, writing pos[0], vel[0]; every variant, the last
    // one's fused hash checked below (each run's counts are cleared before the next).
    let (mut opos, mut ovel) = (vec![Vec4::ZERO; N as usize], vec![Vec4::ZERO; N as usize]);
    let _ = cpu::collide::collide_sorted(u, bodies, spos, svel, starts, &mut ovel);
    let dv: Vec<Vec4> = ovel.iter().zip(svel).map(|(a, b)| *a - *b).collect();
    let run_collide = |t| {
        b.counts.write(ctx, 0, &vec![0u32; cells]);
        b.block_totals().write(ctx, 0, &vec![0u32; b.block_totals().len as usize]);
        let cb = pl.collide.bind(&ctx.device, b, 1);
        run(ctx, |pass| pl.collide.encode(pass, &cb, b, t));
        let (out, ids) = unpack_state(&b.pos[0].read(ctx).unwrap(), &b.vel[0].read(ctx).unwrap());
        assert_eq!(&ids, sids, "{t:?}: collide keeps each particle's id");
        (t, out.pos, out.vel)
    };
    let outs: Vec<_> = CollideThreads::ALL.into_iter().map(run_collide).collect();
    cpu::integrate::integrate_into(u, spos, &mut opos, &mut ovel);
    let changed = dv.iter().filter(|d| d.length() > 0.0).count();
    assert!(changed > N as usize / 4, "only {changed} particles in contact");
    let tol = 1e-5 * max_abs(&dv) + 1e-7 * max_abs(svel) + 1e-9;
    for (t, gpos, gvel) in &outs {
        assert!(max_diff(gvel, &ovel) <= tol, "{t:?} collide velocities: {} > {tol}", max_diff(gvel, &ovel));
        assert!(max_diff(gpos, &opos) <= 1e-6 + tol * p.dt, "{t:?} integrated positions: {}", max_diff(gpos, &opos));
    }
    // The contact mask computes the same contacts in the same order: the same bits, each
    // variant, with and without the loop counter.
    for loop_bounds in [false, true] {
        let tuning = Tuning { contact_mask: Some(true), loop_bounds, ..pl.tuning };
        let other = Collide::new(&ctx.device, &tuning);
        for (t, gpos, gvel) in &outs {
            b.counts.write(ctx, 0, &vec![0u32; cells]);
            b.block_totals().write(ctx, 0, &vec![0u32; b.block_totals().len as usize]);
            let cb = other.bind(&ctx.device, b, 1);
            run(ctx, |pass| other.encode(pass, &cb, b, *t));
            let (out, _) = unpack_state(&b.pos[0].read(ctx).unwrap(), &b.vel[0].read(ctx).unwrap());
            assert_eq!(&out.vel, gvel, "{t:?} {tuning:?}: collide velocities");
            assert_eq!(&out.pos, gpos, "{t:?} {tuning:?}: collide positions");
        }
    }
    let gpos = &outs[outs.len() - 1].1;

    // collide also did the next step's hash stage on its new positions
    let (mut nh, mut nr, mut nc) = (vec![0; N as usize], vec![0; N as usize], vec![0; cells]);
    cpu::hash::hash_count(u, gpos, &mut nh, &mut nr, &mut nc);
    assert_eq!(b.counts.read(ctx).unwrap(), nc, "next counts");
    assert_eq!(b.block_totals().read(ctx).unwrap(), block_totals(&nc), "next block totals");
    assert_ranks_permute(&nh, &ranks_of(&b.vel[0].read(ctx).unwrap()), &nc);
}

#[test]
fn atomic_stages() {
    for m in [8, 1] {
        let (p, state) = scene();
        let grid = GridConfig::new(&p, N, GridStrategy::Atomic, m);
        let u = Bodies::default().uniforms(&p, &grid, N);
        let mut g = gpu();
        g.load(&grid, &state).unwrap();
        g.write_uniforms(&u).unwrap();
        let (ctx, b, pl) = (g.context(), g.buffers().unwrap(), g.pipeline());
        let hb = pl.hash.bind(&ctx.device, b, 0);
        run(ctx, |pass| pl.hash.encode(pass, &hb, b));
        let cells = grid.num_cells() as usize;
        let (mut counts, mut slots) = (vec![0; cells], vec![0; cells * m as usize]);
        let overflow = cpu::hash::hash_slots(&u, &state.pos, &mut counts, &mut slots);
        let (gcount, gslots) = (b.counts.read(ctx).unwrap(), b.slots.read(ctx).unwrap());
        assert_eq!(gcount, counts, "counts (m={m})");
        assert_eq!(b.overflow.read(ctx).unwrap()[0], overflow, "overflow (m={m})");
        if m == 1 {
            assert!(overflow > 0, "one slot per cell must overflow in this scene");
            continue;
        }
        assert_eq!(overflow, 0);
        assert_eq!(cell_sets(&gcount, m, &gslots), cell_sets(&counts, m, &slots), "slots up to order");
        let cb = pl.collide.bind(&ctx.device, b, 0);
        run(ctx, |pass| pl.collide.encode(pass, &cb, b, CollideThreads::One));
        let (mut opos, mut out) = (vec![Vec4::ZERO; N as usize], vec![Vec4::ZERO; N as usize]);
        cpu::collide::collide_slots(&u, &Bodies::default(), &state.pos, &state.vel, &gcount, &gslots, &mut out);
        let dv: Vec<Vec4> = out.iter().zip(&state.vel).map(|(a, b)| *a - *b).collect();
        cpu::integrate::integrate_into(&u, &state.pos, &mut opos, &mut out);
        let tol = 1e-5 * max_abs(&dv) + 1e-7 * max_abs(&state.vel) + 1e-9;
        let (g, ids) = unpack_state(&b.pos[1].read(ctx).unwrap(), &b.vel[1].read(ctx).unwrap());
        assert_eq!(ids, (0..N).collect::<Vec<_>>(), "the atomic grid keeps particles (and ids) in place");
        assert!(max_diff(&g.pos, &opos) <= 1e-6 + tol * p.dt, "collide_slots positions");
        assert!(max_diff(&g.vel, &out) <= tol, "collide_slots: {} > {tol}", max_diff(&g.vel, &out));
    }
}

#[test]
fn scan_few_and_many_blocks() {
    // 2^21 cells: 2048 blocks, one dispatch that sums the totals itself; 2^23 cells: 8192
    // blocks, the totals scanned first in levels (8192 totals, then 8, then 1). Each with 4, 8
    // and 16 cells per thread (1, 2, 4 blocks per workgroup).
    let g = gpu();
    let ctx = g.context();
    for (log2, levels, per_thread) in [(21, 1, 4), (21, 1, 8), (21, 1, 16), (23, 3, 4), (23, 3, 16)] {
        let scan = Scan::new(&ctx.device, &Tuning { scan_run: Some(per_thread), ..Tuning::default() });
        let mut p = Preset::CudaSample.params();
        p.world_min = Vec3::splat(-8.0);
        p.world_max = Vec3::splat(8.0);
        let grid = GridConfig::new(&p, 1 << (log2 - 2), GridStrategy::Sort, 8);
        assert_eq!(grid.num_cells(), 1 << log2);
        let b = SimBuffers::new(ctx, &grid, 1).unwrap();
        assert_eq!(b.scan_levels.len(), levels);
        let counts: Vec<u32> = (0..grid.num_cells()).map(|i| (i.wrapping_mul(2654435761) >> 29) % 5).collect();
        b.counts.write(ctx, 0, &counts);
        b.block_totals().write(ctx, 0, &block_totals(&counts));
        let sb = scan.bind(&ctx.device, &b);
        run(ctx, |pass| scan.encode(pass, &sb, false));
        let mut want = vec![0; counts.len()];
        let total = cpu::scan::exclusive_scan(&counts, &mut want);
        let got = b.starts.read(ctx).unwrap();
        let first_bad = got.iter().zip(&want).position(|(a, b)| a != b);
        assert!(first_bad.is_none(), "2^{log2} cells, {per_thread} per thread: starts differ from element {first_bad:?}");
        assert_eq!(got[want.len()], 1, "the sentinel (one particle) is left alone");
        if levels > 1 {
            assert_eq!(b.scan_levels[levels - 1].sums.read(ctx).unwrap(), vec![total]);
        }
    }
}

/// The statistics the GPU reduces (`stats.wgsl`) and those its CPU twin adds up from a copy of
/// the same state: min and max exactly, the sums within f32 rounding; a non-finite value seen.
#[test]
fn stats_reduced_on_the_gpu_are_the_cpu_twins() {
    use particle_sim_core::stats::Stats;
    let ask = |sim: &mut particle_sim_core::sim::Simulation| {
        assert!(sim.request_stats().unwrap());
        sim.sync().unwrap();
        sim.poll_stats().unwrap().expect("stats after a sync")
    };
    // One particle, one workgroup's worth, and more than every thread of the 1,024 workgroups.
    for n in [1u32, N, 300_000] {
        let p = Preset::CudaSample.params_for(n);
        let mut sim = particle_sim_core::sim::Simulation::new(Box::new(gpu()), p, n, Default::default(), 7).unwrap();
        sim.step(20).unwrap();
        let got = ask(&mut sim);
        let copy = sim.snapshot().unwrap();
        let want = Stats::of(&copy.particles);
        assert_eq!(got.grid_overflow, copy.grid_overflow);
        let (g, w) = (got.stats, want);
        assert!(g.finite && w.finite);
        assert_eq!((g.min, g.max), (w.min, w.max), "{n}");
        assert!((g.com - w.com).abs().max_element() < 1e-5 * (1.0 + w.com.abs().max_element()), "{n}: {g:?} {w:?}");
        assert!((g.ke_per_particle - w.ke_per_particle).abs() <= 1e-5 * w.ke_per_particle.max(1e-12), "{n}: {g:?} {w:?}");
        assert!((g.max_speed - w.max_speed).abs() <= 1e-6 * w.max_speed.max(1e-12), "{n}: {g:?} {w:?}");
    }
    // A NaN written into the engine's state (a load refuses one).
    let (_, _, _, _, mut g) = sorted_engine();
    g.write(100, &Particles::new(vec![Vec4::new(0.0, 0.0, 0.0, 0.0)], vec![Vec4::new(f32::NAN, 0.0, 0.0, 0.0)])).unwrap();
    assert!(g.request_stats().unwrap());
    g.sync().unwrap();
    assert!(!g.poll_stats().unwrap().expect("stats after a sync").stats.finite);
}
