/*!
[`Simulation`]: the one entry point for the CLI and the ROS node. It owns the parameters, the grid
settings, the step counter and the scene logic, and drives an [`Engine`] (GPU or CPU).
Every setter validates first and changes nothing on error.
*/

use glam::Vec3;
use log::{info, warn};

use crate::cpu::CpuEngine;
use crate::engine::{Engine, Particles, Snapshot};
use crate::error::SimError;
use crate::gpu::engine::GpuEngine;
use crate::grid::{CellOrder, GridConfig, GridStrategy, DEFAULT_MAX_PER_CELL};
use crate::layout::SimUniforms;
use crate::params::SimParams;
use crate::scene::{self, ResetKind, SceneRng};

/// Which backend to run on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, Default)]
pub enum BackendChoice {
    /// A hardware GPU if there is one, else the CPU (saying so; a software adapter such as
    /// lavapipe is slower than the CPU backend, so `auto` leaves it to `--backend gpu`).
    #[default]
    Auto,
    /// wgpu; an error if there is no adapter.
    Gpu,
    /// The CPU reference.
    Cpu,
}

/// Grid build options.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridOptions {
    /// Sort or atomic.
    pub strategy: GridStrategy,
    /// Linear or Morton.
    pub order: CellOrder,
    /// Slots per cell of the atomic grid.
    pub max_per_cell: u32,
}

impl Default for GridOptions {
    fn default() -> Self {
        Self { strategy: GridStrategy::Sort, order: CellOrder::Linear, max_per_cell: DEFAULT_MAX_PER_CELL }
    }
}

/// Opens the engine for a backend choice.
pub fn open_engine(choice: BackendChoice) -> Result<Box<dyn Engine>, SimError> {
    match choice {
        BackendChoice::Cpu => Ok(Box::new(CpuEngine::new())),
        BackendChoice::Gpu => Ok(Box::new(GpuEngine::new()?)),
        BackendChoice::Auto => match GpuEngine::new() {
            // A software rasterizer (Mesa llvmpipe) runs this several times slower than the CPU
            // reference on the same cores (BENCHMARKS.md): take the CPU then.
            Ok(e) if e.context().info.device_type == wgpu::DeviceType::Cpu => {
                warn!(
                    "only a software GPU adapter ({}); running on the CPU backend, which is faster (--backend gpu to use it)",
                    e.context().info.name
                );
                Ok(Box::new(CpuEngine::new()))
            }
            Ok(e) => Ok(Box::new(e)),
            Err(e) => {
                warn!("no usable GPU ({e}); running on the CPU backend");
                Ok(Box::new(CpuEngine::new()))
            }
        },
    }
}

/// A running simulation.
pub struct Simulation {
    params: SimParams,
    grid_opts: GridOptions,
    grid: GridConfig,
    engine: Box<dyn Engine>,
    n: u32,
    step: u64,
    sim_time: f64,
    collider_velocity: Vec3,
    rng: SceneRng,
    /// Step of the last refit of a folded grid.
    fitted_at: u64,
    /// Steps between refits ([`REFIT_STEPS`], or `PARTICLE_SIM_REFIT_STEPS` for benchmarks).
    refit_steps: u64,
    /// A cell's weight in a fit (none, or `PARTICLE_SIM_CELL_COST` for benchmarks).
    cell_cost: f64,
}

/// A folded grid is refitted to the particles every this many steps. 250 until session 11:
/// the CPU twin's 4M run (`examples/fold_probe.rs`, BENCHMARKS.md eleventh round) stacked 52
/// candidates per particle at step 400 with 250, 41 with 100, while the collapse changes the
/// best fold every ~100 steps.
pub const REFIT_STEPS: u64 = 100;

/// [`REFIT_STEPS`], or `PARTICLE_SIM_REFIT_STEPS` (looked up by `var`) when it is a count >= 1.
fn refit_steps(var: &dyn Fn(&str) -> Option<String>) -> u64 {
    crate::stages::knob(var, "PARTICLE_SIM_REFIT_STEPS", "a step count >= 1", |s| s.parse().ok().filter(|&k: &u64| k >= 1))
        .unwrap_or(REFIT_STEPS)
}

/// The weight of a cell per particle in the simulation's fits: none (candidates only), or
/// `PARTICLE_SIM_CELL_COST` (looked up by `var`; [`crate::grid::CELL_COST`] is what a cell
/// costs) when it is a number in 0..=100. Off until a GPU measures it: on the CPU twin's runs
/// of the bench scene at 1M and 4M it changed neither the grids' candidates nor, past the
/// refit gain's margin, their cells (BENCHMARKS.md, twelfth round; a first version, whose
/// estimate from a sample took about one candidate per particle, folded the 4M collapse into
/// grids it outgrew).
pub fn cell_cost(var: &dyn Fn(&str) -> Option<String>) -> f64 {
    crate::stages::knob(var, "PARTICLE_SIM_CELL_COST", "a number in 0..=100", |s| {
        s.parse().ok().filter(|c: &f64| (0.0..=100.0).contains(c))
    })
    .unwrap_or(0.0)
}

/// How far ahead a fit looks for parameters `p` when refits come every `refit_steps`, s: until
/// the grid it picks is refitted (the sample is [`REFIT_LAG`] steps old when it is used).
pub fn fit_horizon(refit_steps: u64, p: &SimParams) -> f32 {
    (refit_steps + REFIT_LAG) as f32 * p.dt
}

/// Particles a refit samples.
pub const REFIT_SAMPLE: usize = 1 << 16;

/// Steps that run while a refit's sample comes back and the fold is chosen (the GPU would idle
/// otherwise; BENCHMARKS.md, ninth round): the new grid applies this many steps after the
/// positions it was chosen for.
pub const REFIT_LAG: u64 = 16;

impl Simulation {
    /// A simulation of `n` particles in the `grid` reset.
    pub fn new(engine: Box<dyn Engine>, params: SimParams, n: u32, grid_opts: GridOptions, seed: u64) -> Result<Self, SimError> {
        params.validate()?;
        let grid = GridConfig::new(&params, n, grid_opts.strategy, grid_opts.order, grid_opts.max_per_cell);
        let mut sim = Self {
            params,
            grid_opts,
            grid,
            engine,
            n: 0,
            step: 0,
            sim_time: 0.0,
            collider_velocity: Vec3::ZERO,
            rng: SceneRng::new(seed),
            fitted_at: 0,
            refit_steps: refit_steps(&|k| std::env::var(k).ok()),
            cell_cost: cell_cost(&|k| std::env::var(k).ok()),
        };
        let state = scene::reset(ResetKind::Grid, &sim.params, n as usize, &mut sim.rng);
        sim.load(state)?;
        let g = sim.grid;
        info!("simulation: {n} particles on {}, grid {:?} {:?} {:?}", sim.engine.name(), g.size, g.strategy, g.order);
        Ok(sim)
    }

    /// Parameters in force.
    pub fn params(&self) -> &SimParams {
        &self.params
    }

    /// Grid in force.
    pub fn grid(&self) -> &GridConfig {
        &self.grid
    }

    /// Particle count.
    pub fn len(&self) -> u32 {
        self.n
    }

    /// Whether there are no particles.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// Steps done.
    pub fn step_count(&self) -> u64 {
        self.step
    }

    /// Simulated time, s.
    pub fn sim_time(&self) -> f64 {
        self.sim_time
    }

    /// Backend and adapter name.
    pub fn backend_name(&self) -> String {
        self.engine.name()
    }

    /// The engine (benchmarks and tests).
    pub fn engine_mut(&mut self) -> &mut dyn Engine {
        self.engine.as_mut()
    }

    /// The uniforms the next step uses.
    pub fn uniforms(&self) -> SimUniforms {
        SimUniforms::new(&self.params, &self.grid, self.collider_velocity, self.n)
    }

    /// Largest particle count the engine can hold with the current grid settings.
    pub fn max_particles(&self) -> (u64, String) {
        self.engine.max_particles(&self.grid)
    }

    fn check_count(&self, n: u64, grid: &GridConfig) -> Result<(), SimError> {
        let (limit, why) = self.engine.max_particles(grid);
        if n == 0 || n > limit {
            return Err(SimError::TooLarge { what: "particle count", value: n, limit, why: format!("must be 1..={limit}: {why}") });
        }
        Ok(())
    }

    /// The grid for parameters `p` fitted to `particles` (where they are and where they go
    /// before the next refit).
    fn fitted_grid(&self, p: &SimParams, particles: &Particles) -> GridConfig {
        let o = &self.grid_opts;
        let points = crate::grid::fit_points(p, particles, self.fit_horizon(p));
        GridConfig::fitted(p, particles.len() as u32, o.strategy, o.order, o.max_per_cell, self.cell_cost, &points)
    }

    /// How far ahead a fit for parameters `p` looks, s: until the grid it picks is refitted.
    pub fn fit_horizon(&self, p: &SimParams) -> f32 {
        fit_horizon(self.refit_steps, p)
    }

    /// Replaces the whole state (particle count from `state`).
    pub fn load(&mut self, state: Particles) -> Result<(), SimError> {
        state.check()?;
        let n = state.len() as u64;
        let grid = self.fitted_grid(&self.params, &state);
        self.check_count(n, &grid)?;
        self.engine.load(&grid, &state)?;
        self.grid = grid;
        self.n = n as u32;
        self.fitted_at = self.step;
        Ok(())
    }

    /// Sets every parameter at once; a new radius or box re-derives the grid (particles and their
    /// ids kept).
    pub fn set_params(&mut self, next: SimParams) -> Result<(), SimError> {
        let mut p = self.params;
        p.replace(next)?;
        let o = self.grid_opts;
        let unfitted = |q: &SimParams| GridConfig::new(q, self.n, o.strategy, o.order, o.max_per_cell);
        if unfitted(&p) != unfitted(&self.params) {
            let state = self.snapshot()?.by_id();
            let grid = self.fitted_grid(&p, &state);
            self.check_count(self.n as u64, &grid)?;
            self.engine.load(&grid, &state)?;
            self.grid = grid;
            self.fitted_at = self.step;
        }
        self.params = p;
        Ok(())
    }

    /// Refits a folded grid to where the particles were at `sample` ([`GridConfig::refitted`],
    /// on [`REFIT_SAMPLE`] particles, where they were and where they go), moving them onto the
    /// new grid if it gains enough.
    fn refit(&mut self, sample: crate::engine::Sample) -> Result<(), SimError> {
        let points = crate::grid::fit_points(&self.params, &sample.wait()?, self.fit_horizon(&self.params));
        if let Some((grid, was, now)) = self.grid.refitted(&self.params, self.n, self.cell_cost, &points) {
            info!("step {}: grid {:?} -> {:?} (score {was:.1} -> {now:.1} candidates per particle)", self.step, self.grid.size, grid.size);
            self.engine.regrid(&grid)?;
            self.grid = grid;
        }
        Ok(())
    }

    /// Sets one parameter by name.
    pub fn set_param(&mut self, name: &str, value: crate::params::ParamValue) -> Result<(), SimError> {
        let mut p = self.params;
        p.set(name, value)?;
        self.set_params(p)
    }

    /// Moves the collider (its velocity enters the contact).
    pub fn set_collider(&mut self, center: Vec3, velocity: Vec3) -> Result<(), SimError> {
        if !center.is_finite() || !velocity.is_finite() {
            return Err(SimError::Param(crate::error::ParamError::NotFinite { name: "collider_center" }));
        }
        let mut p = self.params;
        p.collider_center = center;
        p.validate()?;
        self.params = p;
        self.collider_velocity = velocity;
        Ok(())
    }

    /// Collider velocity in force.
    pub fn collider_velocity(&self) -> Vec3 {
        self.collider_velocity
    }

    /// Resets the particles (count kept).
    pub fn reset(&mut self, kind: ResetKind) -> Result<(), SimError> {
        let state = scene::reset(kind, &self.params, self.n as usize, &mut self.rng);
        self.engine.load(&self.grid, &state)
    }

    /// Changes the particle count (re-allocating) and starts again from the `grid` reset.
    pub fn set_particle_count(&mut self, n: u32) -> Result<(), SimError> {
        let grid = GridConfig::new(&self.params, n, self.grid_opts.strategy, self.grid_opts.order, self.grid_opts.max_per_cell);
        self.check_count(n as u64, &grid)?;
        let state = scene::reset(ResetKind::Grid, &self.params, n as usize, &mut self.rng);
        self.load(state)
    }

    /// Drops a ball of radius `ball_radius` particles; NaN coordinates are chosen as in the
    /// sample. Overwrites particles from storage index 0; returns how many.
    pub fn drop_ball(&mut self, center: [f32; 3], ball_radius: u32) -> Result<usize, SimError> {
        let ball = scene::drop_ball(&self.params, center, ball_radius, self.n as usize, &mut self.rng)?;
        self.engine.write(0, &ball)?;
        Ok(ball.len())
    }

    /// Runs `steps` steps; a folded grid is refitted every [`REFIT_STEPS`] (or
    /// `PARTICLE_SIM_REFIT_STEPS`; on the positions [`REFIT_LAG`] steps before).
    pub fn step(&mut self, steps: u32) -> Result<(), SimError> {
        let mut left = steps as u64;
        // A refit's sample, asked for REFIT_LAG steps before it is used.
        let mut sample = None;
        while left > 0 {
            let folded = self.grid.is_folded(&self.params);
            let k = if sample.is_some() {
                left.min(REFIT_LAG)
            } else if folded {
                left.min((self.fitted_at + self.refit_steps).saturating_sub(self.step).max(1))
            } else {
                left
            };
            let u = self.uniforms();
            self.engine.step(&u, k as u32)?;
            self.step += k;
            self.sim_time += k as f64 * self.params.dt as f64;
            left -= k;
            if let Some(s) = sample.take() {
                self.refit(s)?;
            } else if folded && self.step >= self.fitted_at + self.refit_steps {
                self.fitted_at = self.step;
                sample = Some(self.engine.sample(REFIT_SAMPLE)?);
            }
        }
        if let Some(s) = sample {
            self.refit(s)?;
        }
        Ok(())
    }

    /// What a frame shows besides the particles; `color_by_speed` maps 0 to
    /// [`crate::render::speed_scale`] onto the colour map.
    fn scene_view(&self, color_by_speed: bool) -> crate::render::SceneView {
        crate::render::SceneView::of(&self.params, color_by_speed.then(|| crate::render::speed_scale(&self.params)))
    }

    /// Renders the current state, waiting for the image.
    pub fn render(&mut self, cam: &crate::render::Camera, color_by_speed: bool) -> Result<crate::render::Frame, SimError> {
        let view = self.scene_view(color_by_speed);
        self.engine.render(cam, &view)
    }

    /// Submits a frame of the current state; poll the result, it never blocks the stepping.
    pub fn render_submit(&mut self, cam: &crate::render::Camera, color_by_speed: bool) -> Result<crate::render::PendingFrame, SimError> {
        let view = self.scene_view(color_by_speed);
        self.engine.render_submit(cam, &view)
    }

    /// Copies the current state out, waiting for it.
    pub fn snapshot(&mut self) -> Result<Snapshot, SimError> {
        self.engine.snapshot((self.step, self.sim_time))
    }

    /// Starts an asynchronous copy of the current state; false if both buffers are busy.
    pub fn request_snapshot(&mut self) -> Result<bool, SimError> {
        self.engine.request_snapshot((self.step, self.sim_time))
    }

    /// A finished asynchronous copy, if any.
    pub fn poll_snapshot(&mut self) -> Result<Option<Snapshot>, SimError> {
        self.engine.poll_snapshot()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_refit_knob_takes_counts_and_ignores_bad_ones() {
        let with = |v: &'static str| refit_steps(&move |k| (k == "PARTICLE_SIM_REFIT_STEPS").then(|| v.to_string()));
        assert_eq!(refit_steps(&|_| None), REFIT_STEPS);
        assert_eq!(with("40"), 40);
        assert_eq!(with("0"), REFIT_STEPS);
        assert_eq!(with("-3"), REFIT_STEPS);
        assert_eq!(with("many"), REFIT_STEPS);
    }

    #[test]
    fn the_cell_cost_knob_takes_weights_and_ignores_bad_ones() {
        let with = |v: &'static str| cell_cost(&move |k| (k == "PARTICLE_SIM_CELL_COST").then(|| v.to_string()));
        assert_eq!(cell_cost(&|_| None), 0.0);
        assert_eq!(with("0"), 0.0);
        assert_eq!(with("2.5"), 2.5);
        for bad in ["-1", "101", "NaN", "inf", "heavy"] {
            assert_eq!(with(bad), 0.0, "{bad}");
        }
    }
}
