/*!
[`Simulation`]: the one entry point for the CLI and the ROS node. It owns the parameters, the grid
settings, the step counter and the scene logic, and drives an [`Engine`] (GPU or CPU).
Every setter validates first and changes nothing on error.
*/

use glam::Vec3;
use log::info;

use crate::bodies::{self, Bodies, Body, Impulses};
use crate::engine::Engine;
use crate::error::SimError;
use crate::gpu::engine::GpuEngine;
use crate::grid::{GridConfig, RefitSchedule, REFIT_SAMPLE};
use crate::layout::SimUniforms;
use crate::params::SimParams;
use crate::particles::{Particles, Snapshot};
use crate::pointcloud::{CloudRequest, PackedCloud};
use crate::render::{Camera, Coloring, Frame, HostRenderer, PendingFrame, Renderer, SceneView};
use crate::scene::{self, ResetKind, SceneRng};
pub use crate::stages::collide::CollideThreads;
pub use crate::stages::Tuning;

mod entities;
pub use entities::EntityUpdate;
mod open;
pub use open::*;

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
    /// Collider bodies besides the parameter's sphere (robot links).
    bodies: Vec<Body>,
    /// The free bodies, packed after the robot's links ([`crate::entities`]).
    entities: Vec<crate::entities::Entity>,
    /// Impulses taken from the engine by the entities' steps, kept for [`Self::take_impulses`].
    held: Vec<crate::layout::Wrench>,
    /// Whether the engine steps moving entities itself ([`Engine::set_entities`]: asked once).
    engine_steps_entities: bool,
    /// Whether it steps them now.
    entities_on_engine: bool,
    /// Whether an entity was said to have outrun its broad-phase margin.
    said_overrun: bool,
    /// Reads of the entities' states from the engine.
    entity_reads: u64,
    /// Those and the parameter's sphere, packed for the engine (kept current by every setter).
    packed: Bodies,
    /// Simulated time the engine's impulses are summed from.
    impulses_since: f64,
    /// Whether the engine sums the wrenches.
    measured: bool,
    rng: SceneRng,
    refits: RefitSchedule,
    /// Draws the GPU engine's buffers (made on first use).
    renderer: Option<Renderer>,
    /// Draws another engine's particles from host memory (opened on first use).
    host_renderer: Option<HostRenderer>,
}

impl Simulation {
    /// A simulation of `n` particles in the `grid` reset (the count checked against the engine
    /// before anything is allocated for it).
    pub fn new(engine: Box<dyn Engine>, params: SimParams, n: u32, grid_opts: GridOptions, seed: u64) -> Result<Self, SimError> {
        params.validate()?;
        let grid = GridConfig::new(&params, n, grid_opts.strategy, grid_opts.max_per_cell);
        check_count(engine.as_ref(), n as u64, &grid)?;
        let mut sim = Self {
            params,
            grid_opts,
            grid,
            engine,
            n: 0,
            step: 0,
            sim_time: 0.0,
            collider_velocity: Vec3::ZERO,
            bodies: Vec::new(),
            entities: Vec::new(),
            held: Vec::new(),
            engine_steps_entities: false,
            entities_on_engine: false,
            said_overrun: false,
            entity_reads: 0,
            packed: Bodies::pack(&params, Vec3::ZERO, &[]),
            impulses_since: 0.0,
            measured: false,
            rng: SceneRng::new(seed),
            refits: RefitSchedule::new(grid_opts.refit_steps),
            renderer: None,
            host_renderer: None,
        };
        sim.check_model(&sim.params)?;
        let state = scene::reset(ResetKind::Grid, &sim.params, n as usize, &mut sim.rng);
        sim.engine.set_bodies(&sim.packed)?;
        sim.engine_steps_entities = sim.engine.set_entities(&crate::entities::table::EntityTable::default())?;
        sim.load(state)?;
        let g = sim.grid;
        info!("simulation: {n} particles on {}, grid {:?} {:?}", sim.engine.name(), g.size, g.strategy);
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

    /// The GPU engine, when this runs on one: for what only it has (stage times, the collide
    /// variant, buffer sizes), which the bench reports.
    pub fn gpu_mut(&mut self) -> Option<&mut GpuEngine> {
        self.engine.as_any_mut().downcast_mut::<GpuEngine>()
    }

    /// Waits until the engine has done all the steps asked of it (timing).
    pub fn sync(&mut self) -> Result<(), SimError> {
        self.engine.sync()
    }

    /// The uniforms the next step uses.
    pub fn uniforms(&self) -> SimUniforms {
        self.packed.uniforms(&self.params, &self.grid, self.n)
    }

    /// Largest particle count the engine can hold with the current grid settings.
    pub fn max_particles(&self) -> crate::engine::Capacity {
        self.engine.max_particles(&self.grid)
    }

    fn check_count(&self, n: u64, grid: &GridConfig) -> Result<(), SimError> {
        check_count(self.engine.as_ref(), n, grid)?;
        self.check_granular_count(&self.params, n)
    }

    /// The grid for parameters `p` fitted to where `particles` are.
    fn fitted_grid(&self, p: &SimParams, particles: &Particles) -> GridConfig {
        let o = &self.grid_opts;
        GridConfig::fitted(p, particles.len() as u32, o.strategy, o.max_per_cell, &particles.pos)
    }

    /// Refuses a contact law the engine or the grid does not run.
    fn check_model(&self, p: &SimParams) -> Result<(), SimError> {
        let model = p.contact_model;
        if !self.engine.contact_models().contains(&model) {
            return Err(SimError::Unsupported { model: model.name(), why: "is not run by this engine" });
        }
        if model.granular() && self.grid_opts.strategy != crate::grid::GridStrategy::Sort {
            return Err(SimError::Unsupported {
                model: model.name(),
                why: "needs the sorted grid (grid sort): its contacts follow the particles through the sort",
            });
        }
        self.check_granular_count(p, self.n.max(1) as u64)
    }

    /// Refuses `n` particles under `p`'s granular law where the engine cannot hold its state
    /// (checked before anything is allocated for it).
    fn check_granular_count(&self, p: &SimParams, n: u64) -> Result<(), SimError> {
        match self.engine.max_granular_particles() {
            Some(c) if p.contact_model.granular() && n > c.max => {
                Err(SimError::TooLarge { what: "particle count under a granular contact_model", value: n, limit: c.max, why: c.why })
            }
            _ => Ok(()),
        }
    }

    /// Replaces the whole state (particle count from `state`); under a granular law, a particle
    /// without a radius gets one ([`scene::radius_of`]) and a snapshot taken before the next
    /// step carries the spins.
    pub fn load(&mut self, state: Particles) -> Result<(), SimError> {
        state.check()?;
        let state = scene::with_radii(&self.params, state, false)?;
        let n = state.len() as u64;
        let grid = self.fitted_grid(&self.params, &state);
        self.check_count(n, &grid)?;
        self.engine.load(&grid, &state)?;
        self.grid = grid;
        self.n = n as u32;
        self.refits.fitted_at = self.step;
        self.impulses_since = self.sim_time;
        Ok(())
    }

    /// Sets every parameter at once; a new radius or box re-derives the grid (particles and their
    /// ids kept).
    pub fn set_params(&mut self, next: SimParams) -> Result<(), SimError> {
        let mut p = self.params;
        p.replace(next)?;
        self.check_model(&p)?;
        let o = self.grid_opts;
        let unfitted = |q: &SimParams| GridConfig::new(q, self.n, o.strategy, o.max_per_cell);
        let radii = p.contact_model.granular()
            && (!self.params.contact_model.granular()
                || (p.particle_radius, p.radius_min) != (self.params.particle_radius, self.params.radius_min));
        if unfitted(&p) != unfitted(&self.params) || radii {
            let state = scene::with_radii(&p, self.snapshot()?.by_id(), radii)?;
            let grid = self.fitted_grid(&p, &state);
            self.check_count(self.n as u64, &grid)?;
            self.engine.load(&grid, &state)?;
            self.grid = grid;
            self.refits.fitted_at = self.step;
            self.impulses_since = self.sim_time;
        }
        self.params = p;
        self.repack()
    }

    /// Refits a folded grid to where the particles were at `sample` ([`GridConfig::refitted`],
    /// on [`REFIT_SAMPLE`] particles), moving them onto the new grid if it gains enough.
    fn refit(&mut self, sample: crate::engine::Sample) -> Result<(), SimError> {
        if let Some((grid, was, now)) = self.grid.refitted(&self.params, self.n, &sample.wait()?.pos) {
            info!("step {}: grid {:?} -> {:?} (score {was:.1} -> {now:.1} candidates per particle)", self.step, self.grid.size, grid.size);
            self.engine.regrid(&grid)?;
            self.grid = grid;
        }
        Ok(())
    }

    /// Moves the collider (its velocity enters the contact).
    pub fn set_collider(&mut self, center: Vec3, velocity: Vec3) -> Result<(), SimError> {
        if !center.is_finite() || !velocity.is_finite() {
            return Err(crate::error::SceneError::NotFinite("collider_center").into());
        }
        let mut p = self.params;
        p.collider_center = center;
        p.validate()?;
        self.params = p;
        self.collider_velocity = velocity;
        self.repack()
    }

    /// Collider velocity in force.
    pub fn collider_velocity(&self) -> Vec3 {
        self.collider_velocity
    }

    /// Sets the collider bodies besides the parameter's sphere (robot links, each a set of
    /// spheres with its frame); refused (nothing changed) when [`bodies::check`] refuses them.
    pub fn set_bodies(&mut self, bodies: Vec<Body>) -> Result<(), SimError> {
        bodies::check(&self.colliders(&bodies, None))?;
        self.bodies = bodies;
        self.repack()
    }

    /// The collider bodies besides the parameter's sphere.
    pub fn bodies(&self) -> &[Body] {
        &self.bodies
    }

    /// The parameter's sphere and the bodies, as the engine has them.
    pub fn packed_bodies(&self) -> &Bodies {
        &self.packed
    }

    /// Packs the bodies again for the parameters in force and hands them to the engine.
    fn repack(&mut self) -> Result<(), SimError> {
        let margin = if self.entities_on_engine { self.entity_margin() } else { 0.0 };
        let colliders = self.colliders(&self.bodies, None);
        let mut packed = Bodies::pack_with_margin(&self.params, self.collider_velocity, &colliders, self.bodies.len(), margin);
        packed.measured = self.measured || self.entities_move();
        if packed != self.packed {
            let restart = packed.links.len() != self.packed.links.len() || packed.measured != self.packed.measured;
            self.engine.set_bodies(&packed)?;
            if restart {
                // Sums of other links, or over steps that summed nothing, are not the new ones'.
                let _ = self.engine.take_impulses();
                self.held.clear();
                self.impulses_since = self.sim_time;
            }
            self.packed = packed;
        }
        Ok(())
    }

    /// Whether the steps sum the colliders' wrenches (a pass per step; off until a caller
    /// asks: the step computes only what someone reads).
    pub fn measures_wrenches(&self) -> bool {
        self.measured
    }

    /// Makes the steps sum the colliders' wrenches, or stop (each start begins the sums again).
    pub fn measure_wrenches(&mut self, on: bool) -> Result<(), SimError> {
        if self.measured == on {
            return Ok(());
        }
        self.measured = on;
        self.repack()
    }

    /// Each link's impulse since the last take (0: the parameter's sphere, then the bodies),
    /// in the link's axes and about its origin, and the simulated time it was summed over.
    pub fn take_impulses(&mut self) -> Result<Impulses, SimError> {
        let mut links = self.engine.take_impulses()?;
        for (a, h) in links.iter_mut().zip(std::mem::take(&mut self.held)) {
            a.force += h.force;
            a.torque += h.torque;
        }
        let elapsed = self.sim_time - self.impulses_since;
        self.impulses_since = self.sim_time;
        Ok(Impulses { links, elapsed })
    }

    /// Resets the particles (count kept).
    pub fn reset(&mut self, kind: ResetKind) -> Result<(), SimError> {
        let state = scene::reset(kind, &self.params, self.n as usize, &mut self.rng);
        // A granular law's particles get their radii, as every load gives them.
        let state = scene::with_radii(&self.params, state, false)?;
        self.engine.load(&self.grid, &state)?;
        self.impulses_since = self.sim_time;
        Ok(())
    }

    /// Sets the step count and the simulated time back to 0 (the particles stay).
    pub fn restart_time(&mut self) {
        self.step = 0;
        self.sim_time = 0.0;
        // Impulses summed before now would be divided by the new clock's time: dropped.
        let _ = self.engine.take_impulses();
        self.held.clear();
        self.impulses_since = 0.0;
        self.refits.fitted_at = 0;
    }

    /// Changes the particle count (re-allocating) and starts again from the `grid` reset.
    pub fn set_particle_count(&mut self, n: u32) -> Result<(), SimError> {
        let grid = GridConfig::new(&self.params, n, self.grid_opts.strategy, self.grid_opts.max_per_cell);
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

    /// Runs `steps` steps; a folded grid is refitted as [`RefitSchedule`] says (on the positions
    /// [`crate::grid::REFIT_LAG`] steps before).
    pub fn step(&mut self, steps: u32) -> Result<(), SimError> {
        let mut left = steps as u64;
        // A refit's sample, asked for REFIT_LAG steps before it is used.
        let mut sample = None;
        while left > 0 {
            let folded = self.grid.is_folded(&self.params);
            // Moving entities step with the particles: in batches on an engine that steps them,
            // else one step at a time.
            let moving = self.entities_move();
            let k = match self.entity_batch(left)? {
                Some(k) => k.min(self.refits.chunk(self.step, left, folded, sample.is_some())),
                None => self.refits.chunk(self.step, left, folded, sample.is_some()),
            };
            let u = self.uniforms();
            self.engine.step(&u, k as u32)?;
            match (moving, self.entities_on_engine) {
                (true, true) => self.read_entities(k)?,
                (true, false) => self.step_entities()?,
                _ => {}
            }
            self.step += k;
            self.sim_time += k as f64 * self.params.dt as f64;
            left -= k;
            if let Some(s) = sample.take() {
                self.refit(s)?;
            } else if self.refits.take_due(self.step, folded) {
                sample = Some(self.engine.sample(REFIT_SAMPLE)?);
            }
        }
        if let Some(s) = sample {
            self.refit(s)?;
        }
        Ok(())
    }

    /// Renders the current state, waiting for the image; [`Coloring::BySpeed`] maps 0 to
    /// [`crate::render::speed_scale`] onto the colour map.
    pub fn render(&mut self, cam: &Camera, coloring: Coloring) -> Result<Frame, SimError> {
        self.render_submit(cam, coloring)?.wait()
    }

    /// Submits a frame of the current state; poll the result, it never blocks the stepping. The
    /// GPU engine's frame is drawn from its buffers; another engine's particles are copied to a
    /// renderer of their own (which needs a GPU driver all the same).
    pub fn render_submit(&mut self, cam: &Camera, coloring: Coloring) -> Result<PendingFrame, SimError> {
        let by_speed = coloring == Coloring::BySpeed;
        let view = SceneView::of(&self.params, by_speed.then(|| crate::render::speed_scale(&self.params)));
        if let Some(g) = self.engine.as_any_mut().downcast_mut::<GpuEngine>() {
            let (ctx, src) = g.render_source()?;
            let r = self.renderer.get_or_insert_with(|| Renderer::new(&ctx.device));
            let f = r.submit(ctx, &src, cam, &view)?;
            ctx.take_error()?;
            return Ok(f);
        }
        let particles = self.snapshot()?.particles;
        if self.host_renderer.is_none() {
            self.host_renderer = Some(HostRenderer::open()?);
        }
        match &self.host_renderer {
            Some(r) => r.submit(&particles, &self.packed.spheres, cam, &view),
            None => Err(SimError::NoAdapter("no renderer".into())),
        }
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

    /// Starts computing the statistics of the current state and the grid overflow where the
    /// state is; false while two are on their way.
    pub fn request_stats(&mut self) -> Result<bool, SimError> {
        self.engine.request_stats()
    }

    /// The oldest finished statistics asked for, if any.
    pub fn poll_stats(&mut self) -> Result<Option<crate::stats::StateStats>, SimError> {
        self.engine.poll_stats()
    }

    /// Starts packing the current state into a cloud's payload (in place in its message's
    /// buffer; the request's stamp comes back with it); false while two are on their way.
    pub fn request_cloud(&mut self, mut request: CloudRequest) -> Result<bool, SimError> {
        request.radius = self.params.particle_radius;
        self.engine.request_cloud(request, (self.step, self.sim_time))
    }

    /// A finished cloud, if any; an error for a state with a non-finite value.
    pub fn poll_cloud(&mut self) -> Result<Option<PackedCloud>, SimError> {
        self.engine.poll_cloud()
    }
}
