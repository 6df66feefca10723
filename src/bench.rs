/*!
The benchmark driver behind `particle_sim bench`: steps/s and particle-steps/s of one
configuration, per-stage GPU times where the adapter has timestamp queries, and the sweep
(counts x grid strategies x cell orders). Kernel choices other than the defaults come in as
[`EngineOptions::tuning`] and are reported with each result.
*/

use std::time::Instant;

use serde::Serialize;

use crate::error::SimError;
use crate::grid::GridStrategy;
use crate::params::{Preset, SimParams};
use crate::sim::{open_engine, open_engine_kind, CollideThreads, EngineKind, EngineOptions, GridOptions, Simulation, Tuning};

/// What to measure.
#[derive(Clone, Debug)]
pub struct BenchConfig {
    /// Parameters (box and radius decide the density).
    pub params: SimParams,
    /// Particle count.
    pub particles: u32,
    /// Timed steps.
    pub steps: u32,
    /// Untimed steps first.
    pub warmup: u32,
    /// Backend, tuning and adapter.
    pub engine: EngineOptions,
    /// Grid options.
    pub grid: GridOptions,
    /// Collider spheres in the pile besides the parameter's ([`spheres_in_the_pile`]), their
    /// wrenches summed every step.
    pub spheres: u32,
    /// Dynamic bodies on the pile ([`bodies_on_the_pile`]).
    pub bodies: u32,
}

/// One measurement.
#[derive(Clone, Debug, Serialize)]
pub struct BenchResult {
    /// Backend and adapter.
    pub backend: String,
    /// Particle count.
    pub particles: u32,
    /// Grid strategy.
    pub strategy: GridStrategy,
    /// Grid cells per axis.
    pub grid: [u32; 3],
    /// Box edge lengths.
    pub box_size: [f32; 3],
    /// Timed steps.
    pub steps: u32,
    /// Wall time of the timed steps, s.
    pub seconds: f64,
    /// Steps per second.
    pub steps_per_second: f64,
    /// Particle-steps per second.
    pub particle_steps_per_second: f64,
    /// Mean GPU ms per stage of one step (timestamp queries), if available.
    pub stage_ms: Option<Vec<(String, f64)>>,
    /// Bytes of GPU buffers per particle (GPU backend).
    pub bytes_per_particle: f64,
    /// Atomic grid overflow in the last step.
    pub grid_overflow: u32,
    /// GPU sorted grid: threads per particle of collide.
    pub collide_threads: Option<CollideThreads>,
    /// The kernel choices it ran with.
    pub tuning: Tuning,
    /// Steps between refits of a folded grid.
    pub refit_steps: u64,
    /// Collider spheres besides the parameter's.
    pub spheres: u32,
    /// Dynamic bodies.
    pub bodies: u32,
}

/// Runs one configuration from the `grid` reset.
pub fn run(cfg: &BenchConfig) -> Result<BenchResult, SimError> {
    let engine = open_engine(&cfg.engine)?;
    let mut sim = Simulation::new(engine, cfg.params, cfg.particles, cfg.grid, 42)?;
    sim.set_bodies(spheres_in_the_pile(&cfg.params, cfg.spheres))?;
    // A robot's spheres come with their wrenches (the node sums them while someone listens).
    sim.measure_wrenches(cfg.spheres > 0)?;
    for b in bodies_on_the_pile(&cfg.params, cfg.bodies) {
        sim.spawn(b)?;
    }
    sim.step(cfg.warmup)?;
    sim.sync()?;
    let t0 = Instant::now();
    sim.step(cfg.steps)?;
    sim.sync()?;
    let seconds = t0.elapsed().as_secs_f64();
    let u = sim.uniforms();
    let grid = *sim.grid();
    let backend = sim.backend_name();
    let (stage_ms, collide_threads, bytes) = match sim.gpu_mut() {
        Some(g) => {
            let st = g.profile_stages(&u, 20)?.map(|v| v.into_iter().map(|(n, t)| (n.to_string(), t)).collect());
            (st, g.collide_threads(), g.buffer_bytes() as f64)
        }
        None => (None, None, 0.0),
    };
    let snap = sim.snapshot()?;
    let ext = cfg.params.world_max - cfg.params.world_min;
    Ok(BenchResult {
        backend,
        particles: cfg.particles,
        strategy: grid.strategy,
        grid: grid.size.to_array(),
        box_size: ext.to_array(),
        steps: cfg.steps,
        seconds,
        steps_per_second: cfg.steps as f64 / seconds,
        particle_steps_per_second: cfg.steps as f64 * cfg.particles as f64 / seconds,
        stage_ms,
        bytes_per_particle: bytes / cfg.particles as f64,
        grid_overflow: snap.grid_overflow,
        collide_threads,
        tuning: cfg.engine.tuning,
        refit_steps: cfg.grid.refit_steps,
        spheres: cfg.spheres,
        bodies: cfg.bodies,
    })
}

/// `n` dynamic balls of four particle radii and the particles' density, on a square grid
/// across the box a third of the way up, where they fall into the pile.
pub fn bodies_on_the_pile(p: &SimParams, n: u32) -> Vec<crate::entities::Entity> {
    use crate::entities::{BodyState, Entity, Motion, Shape};
    let (up, sign) = p.up_axis();
    let side = (n as f32).sqrt().ceil().max(1.0) as u32;
    let (lo, hi) = (p.world_min, p.world_max);
    let (a, b) = ((up + 1) % 3, (up + 2) % 3);
    (0..n)
        .map(|k| {
            let mut c = (lo + hi) * 0.5;
            c[a] = lo[a] + (hi[a] - lo[a]) * ((k % side) as f32 + 0.5) / side as f32;
            c[b] = lo[b] + (hi[b] - lo[b]) * ((k / side) as f32 + 0.5) / side as f32;
            c[up] = if sign > 0.0 { lo[up] + (hi[up] - lo[up]) / 3.0 } else { hi[up] - (hi[up] - lo[up]) / 3.0 };
            let shape = Shape::ball(4.0 * p.particle_radius, p.particle_density);
            Entity::new(format!("body_{k}"), Motion::Dynamic, shape, BodyState::at(c, glam::Quat::IDENTITY))
        })
        .collect()
}

/// `n` collider spheres where the pile lies, as a robot's links of 64 spheres each: a square
/// grid of spheres 2.5 particle radii wide, 4 radii apart, three radii above the floor,
/// centred on the floor. Every particle near them tests several; their wrenches are summed.
pub fn spheres_in_the_pile(p: &SimParams, n: u32) -> Vec<crate::bodies::Body> {
    use crate::bodies::{Body, Sphere};
    let (up, sign) = p.up_axis();
    let r = p.particle_radius;
    let side = (n as f32).sqrt().ceil() as u32;
    let mut center = (p.world_min + p.world_max) * 0.5;
    center[up] = if sign > 0.0 { p.world_min[up] } else { p.world_max[up] } + sign * 3.0 * r;
    let (a, b) = ((up + 1) % 3, (up + 2) % 3);
    let spheres: Vec<Sphere> = (0..n)
        .map(|k| {
            let mut c = center;
            c[a] += ((k % side) as f32 - 0.5 * (side - 1) as f32) * 4.0 * r;
            c[b] += ((k / side) as f32 - 0.5 * (side - 1) as f32) * 4.0 * r;
            Sphere { center: c, radius: 2.5 * r, velocity: glam::Vec3::ZERO }
        })
        .collect();
    spheres
        .chunks(64)
        .map(|s| Body { origin: s[0].center, rotation: glam::Quat::IDENTITY, spheres: s.to_vec(), spin: glam::Vec3::ZERO })
        .collect()
}

/// Counts of the sweep.
pub const SWEEP_COUNTS: [u32; 6] = [16_384, 65_536, 262_144, 1 << 20, 1 << 22, 1 << 24];

/// The sweep's default largest count on `engine`'s backend: all of [`SWEEP_COUNTS`] on a GPU,
/// up to 262,144 on the CPU or a software adapter.
pub fn default_sweep_max(engine: &EngineOptions) -> Result<u32, SimError> {
    let (_, kind) = open_engine_kind(engine)?;
    Ok(if kind == EngineKind::Gpu { 1 << 24 } else { 262_144 })
}

/// Particle-steps one sweep case runs at most on the CPU or a software adapter (a few seconds
/// each there: the default sweep finishes in about a minute on 2 cores).
pub const SLOW_CASE_PARTICLE_STEPS: f64 = 2.0e7;

/// Every count of `counts` with every strategy and order (or only `base`'s), each result handed
/// to `each` as soon as it is measured (a long sweep's output is never lost to a cut); failures
/// are reported, not fatal. A progress bar (on a terminal) or a log line per case shows where it
/// is.
pub fn sweep(
    base: &BenchConfig,
    counts: std::ops::RangeInclusive<u32>,
    all_grids: bool,
    mut each: impl FnMut(&Result<BenchResult, String>),
) -> Result<Vec<Result<BenchResult, String>>, SimError> {
    let (_, kind) = open_engine_kind(&base.engine)?;
    let mut out = Vec::new();
    let grids: Vec<GridStrategy> = if all_grids { vec![GridStrategy::Sort, GridStrategy::Atomic] } else { vec![base.grid.strategy] };
    let cases = SWEEP_COUNTS.iter().filter(|n| counts.contains(n)).count() * grids.len();
    let bar = indicatif::ProgressBar::new(cases as u64);
    if let Ok(style) = indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} cases, {elapsed}: {msg}") {
        bar.set_style(style);
    }
    for &n in SWEEP_COUNTS.iter().filter(|n| counts.contains(n)) {
        for &strategy in &grids {
            bar.set_message(format!("{n} particles {strategy:?}"));
            if bar.is_hidden() {
                log::info!("sweep case {}/{cases}: {n} particles {strategy:?}", out.len() + 1);
            }
            // Fewer steps for the largest counts (each still runs for seconds on a fast GPU, and
            // for a few seconds on the CPU).
            let budget = if kind == EngineKind::Gpu { 4.0e9 } else { SLOW_CASE_PARTICLE_STEPS };
            let steps = base.steps.min(((budget / n as f64) as u32).max(if kind == EngineKind::Gpu { 200 } else { 20 }));
            let cfg = BenchConfig {
                // The sample's box up to 262,144 (as the sample runs them), then grown to keep
                // its density: the rule every command shares.
                params: Preset::CudaSample.params_for(n),
                particles: n,
                steps,
                warmup: base.warmup.min(steps / 4),
                grid: GridOptions { strategy, ..base.grid },
                engine: base.engine.clone(),
                spheres: base.spheres,
                bodies: base.bodies,
            };
            let r = run(&cfg).map_err(|e| format!("{n} {strategy:?}: {e}"));
            if let Err(e) = &r {
                log::error!("{e}");
            }
            each(&r);
            out.push(r);
            bar.inc(1);
        }
    }
    bar.finish_and_clear();
    Ok(out)
}
