/*!
The GPU engine: [`SimBuffers`] + [`StepPipeline`] behind the [`Engine`] interface, with an
asynchronous, double-buffered readback so a consumer never stalls the stepping.
*/

use glam::Vec4;

use crate::bodies::Bodies;
use crate::engine::{Capacity, Engine, Sample};
use crate::entities::table::EntityTable;
use crate::error::SimError;
use crate::gpu::cloud::Clouds;
use crate::gpu::context::GpuContext;
use crate::gpu::readback::{self, staging, Slots};
use crate::gpu::resources;
use crate::gpu::state::{self, SimBuffers};
use crate::grid::GridConfig;
use crate::layout::{EntityBody, SimUniforms, Wrench};
use crate::particles::{Particles, Snapshot};
use crate::pointcloud::{CloudRequest, PackedCloud};
use crate::stages::collide::CollideThreads;
use crate::stages::{State, StepBindings, StepPipeline, Tuning};

mod profile;

/// Steps recorded per submission (bounds the command buffer size).
const STEPS_PER_SUBMIT: u32 = 512;

/// Steps of the first submission when the GPU has none queued; each next one doubles, up to
/// [`STEPS_PER_SUBMIT`]: the GPU starts after a few steps' recording, not after 512 steps'
/// (BENCHMARKS.md, "Why each default").
const FIRST_SUBMIT: u32 = 4;

/// Step submissions queued at most; the next waits for the oldest.
const QUEUED_SUBMITS: usize = 2;

/// Simulation on a wgpu device.
pub struct GpuEngine {
    ctx: GpuContext,
    pipeline: StepPipeline,
    bufs: Option<(SimBuffers, StepBindings)>,
    state: State,
    /// Copies of the state on their way: (step, simulated time) and particle count with each.
    snapshots: Slots<((u64, f64), u64, bool)>,
    /// Clouds on their way.
    clouds: Clouds,
    /// The statistics stage (compiled when first asked) and its readbacks.
    stats: Option<crate::stages::stats::StatsStage>,
    /// The queued step submissions, oldest first (at most [`QUEUED_SUBMITS`]).
    in_flight: std::collections::VecDeque<wgpu::SubmissionIndex>,
    /// Whether the ranks and counts are those of the current positions and uniforms (the
    /// sorted grid's collide computes them for the next step).
    hashed: bool,
    /// Uniforms last written.
    uniforms: Option<SimUniforms>,
    /// The collider bodies (written again into new buffers at a load).
    bodies: Bodies,
    /// The spins of the last load, in its storage order: the granular buffers start from them.
    spins: Vec<Vec4>,
    /// The entities the steps move (written again into new buffers at a load).
    entities: EntityTable,
    /// Whether the steps moved entities' spheres since the bodies were last written (the copy
    /// in `bodies` is not what the GPU has).
    moved_bodies: bool,
}

impl GpuEngine {
    /// Opens the best adapter (or the one whose name contains `adapter`) and compiles the
    /// stages with `tuning`.
    pub fn new(tuning: Tuning, adapter: Option<&str>) -> Result<Self, SimError> {
        Self::with_tuning(GpuContext::new(adapter)?, tuning)
    }

    /// Uses an open context and these kernel choices. A software adapter (lavapipe) gets one
    /// thread per particle, 16 cells per scan thread and the plain contact loop unless told
    /// otherwise: its "threads" are SIMD lanes of the same few cores, so splitting a particle's
    /// neighbourhood only adds work, each round of workgroup barriers is expensive, and the
    /// contact mask measured 5–22% slower there (BENCHMARKS.md).
    pub fn with_tuning(ctx: GpuContext, mut tuning: Tuning) -> Result<Self, SimError> {
        // `Tuning::set` allows up to 1024; a device may allow fewer (and the driver
        // may not say so at pipeline creation).
        let limit = ctx.limits.max_compute_invocations_per_workgroup.min(ctx.limits.max_compute_workgroup_size_x);
        if tuning.wg_collide > limit {
            let why = format!("threads per workgroup on {}", ctx.adapter_name());
            return Err(SimError::TooLarge { what: "collide workgroup", value: tuning.wg_collide.into(), limit: limit.into(), why });
        }
        if ctx.info.device_type == wgpu::DeviceType::Cpu {
            tuning.threads = tuning.threads.or(Some(CollideThreads::One));
            tuning.scan_run = tuning.scan_run.or(Some(crate::stages::scan::CPU_SCAN_RUN));
            tuning.contact_mask = tuning.contact_mask.or(Some(false));
        }
        let pipeline = StepPipeline::new(&ctx.device, tuning);
        ctx.take_error()?;
        Ok(Self {
            ctx,
            pipeline,
            bufs: None,
            state: State::default(),
            snapshots: Slots::default(),
            clouds: Clouds::default(),
            stats: None,
            in_flight: Default::default(),
            hashed: false,
            uniforms: None,
            bodies: Bodies::default(),
            spins: Vec::new(),
            entities: EntityTable::default(),
            moved_bodies: false,
        })
    }

    /// The spheres whose wrenches the steps sum (0: none, or not measured).
    fn measured(&self, u: &SimUniforms) -> u32 {
        if self.bodies.measured {
            u.num_spheres
        } else {
            0
        }
    }

    /// The device context.
    pub fn context(&self) -> &GpuContext {
        &self.ctx
    }

    /// The buffers (tests compare them stage by stage with the CPU twin).
    pub fn buffers(&self) -> Option<&SimBuffers> {
        self.bufs.as_ref().map(|(b, _)| b)
    }

    /// The compiled stages.
    pub fn pipeline(&self) -> &StepPipeline {
        &self.pipeline
    }

    /// Current ping-pong state.
    pub fn state(&self) -> State {
        self.state
    }

    fn loaded(&self) -> Result<&(SimBuffers, StepBindings), SimError> {
        self.bufs.as_ref().ok_or_else(|| SimError::State("engine not loaded".into()))
    }

    /// Writes the uniforms the next steps use (new uniforms invalidate the precomputed hashes).
    pub fn write_uniforms(&mut self, u: &SimUniforms) -> Result<(), SimError> {
        let (b, _) = self.loaded()?;
        if self.uniforms.as_ref() != Some(u) {
            self.ctx.queue.write_buffer(&b.uniforms, 0, bytemuck::bytes_of(u));
            self.uniforms = Some(*u);
            self.hashed = false;
        }
        Ok(())
    }

    /// Records copies of the state into `dst` (layout: pos, vel, overflow, and under a granular
    /// law the spins; `snapshot_bytes`). Returns the count and whether the spins are there.
    fn encode_copy(&self, enc: &mut wgpu::CommandEncoder, dst: &wgpu::Buffer) -> Result<(u64, bool), SimError> {
        let (b, _) = self.loaded()?;
        let n = b.n as u64;
        let s = self.state;
        enc.copy_buffer_to_buffer(&b.pos[s.0].buffer, 0, dst, 0, 16 * n);
        enc.copy_buffer_to_buffer(&b.vel[s.0].buffer, 0, dst, 16 * n, 16 * n);
        enc.copy_buffer_to_buffer(&b.overflow.buffer, 0, dst, 32 * n, 4);
        let spins = b.granular.as_ref().filter(|_| b.granular_law);
        if let Some(g) = spins {
            enc.copy_buffer_to_buffer(&g.spin[s.0].buffer, 0, dst, 32 * n + 4, 16 * n);
        }
        Ok((n, spins.is_some()))
    }

    /// The granular laws' buffers, made (from the spins of the last load) on the first step
    /// of one, and bound.
    fn ensure_granular(&mut self, granular: bool) -> Result<(), SimError> {
        let (b, g) = self.bufs.as_mut().ok_or_else(|| SimError::State("engine not loaded".into()))?;
        b.granular_law = granular;
        if granular && b.granular.is_none() {
            b.granular = Some(crate::stages::granular::GranularBuffers::new(&self.ctx, &self.spins, self.state.0)?);
            *g = self.pipeline.bind(&self.ctx.device, b);
            self.ctx.take_error()?;
        }
        Ok(())
    }
}

/// A snapshot of `n` particles from the bytes `encode_copy` wrote (with the spins if `spins`).
fn decode(bytes: &[u8], n: u64, tag: (u64, f64), spins: bool) -> Snapshot {
    let n = n as usize;
    // (Collected, not cast: a Vec<u8> need not be aligned for Vec4.)
    let pos: Vec<Vec4> = bytemuck::pod_collect_to_vec(&bytes[..16 * n]);
    let vel: Vec<Vec4> = bytemuck::pod_collect_to_vec(&bytes[16 * n..32 * n]);
    let overflow = readback::u32_at(bytes, 32 * n);
    let (mut particles, ids) = state::unpack_state(&pos, &vel);
    if spins {
        particles.spin = bytemuck::pod_collect_to_vec(&bytes[32 * n + 4..48 * n + 4]);
    }
    Snapshot { particles, ids, grid_overflow: overflow, step: tag.0, sim_time: tag.1 }
}

/// Bytes of a snapshot's staging buffer for `n` particles (see `encode_copy`).
fn snapshot_bytes(n: u64, spins: bool) -> u64 {
    32 * n + 4 + if spins { 16 * n } else { 0 }
}

impl Engine for GpuEngine {
    fn name(&self) -> String {
        format!("gpu: {}", self.ctx.adapter_name())
    }

    fn max_particles(&self, grid: &GridConfig) -> Capacity {
        let per_buffer = self.ctx.max_binding() / 16;
        let fits = |n: u64| SimBuffers::bytes_for(n, grid) <= self.ctx.limits.max_buffer_size.saturating_mul(16);
        let max = if fits(per_buffer) { per_buffer } else { per_buffer / 2 };
        Capacity { max, why: format!("{} bytes per storage buffer on {}", self.ctx.max_binding(), self.ctx.info.name) }
    }

    fn load(&mut self, grid: &GridConfig, particles: &Particles) -> Result<(), SimError> {
        grid.check()?;
        let n = particles.len() as u64;
        let Capacity { max: limit, why } = self.max_particles(grid);
        if n > limit {
            return Err(SimError::TooLarge { what: "particle count", value: n, limit, why });
        }
        self.bufs = None;
        let mut b = SimBuffers::new(&self.ctx, grid, n as u32)?;
        let ids: Vec<u32> = (0..n as u32).collect();
        b.pos[0].write(&self.ctx, 0, &state::pack_pos(&particles.pos, &ids));
        b.vel[0].write(&self.ctx, 0, &particles.vel);
        b.bodies.write(&self.ctx, &self.bodies);
        b.entities.write(&self.ctx, &self.entities);
        b.entity_count = self.entities.law.count;
        self.spins = (0..n as usize).map(|i| particles.spin_of(i, 0.0)).collect();
        let g = self.pipeline.bind(&self.ctx.device, &b);
        self.ctx.take_error()?;
        self.bufs = Some((b, g));
        self.state = State::default();
        self.hashed = false;
        self.uniforms = None;
        self.snapshots.clear();
        self.clouds.clear();
        if let Some(s) = &mut self.stats {
            s.clear();
        }
        // A loaded granular state is one until a step says otherwise (its snapshots carry spins).
        self.ensure_granular(!particles.spin.is_empty())
    }

    fn write(&mut self, start: usize, particles: &Particles) -> Result<(), SimError> {
        let (b, _) = self.loaded()?;
        if start + particles.len() > b.n as usize {
            return Err(SimError::State(format!("write of {} particles into {}", start + particles.len(), b.n)));
        }
        // The slots keep their ids: read them (in the positions' w) first.
        let pos = &b.pos[self.state.0];
        let ids = state::ids_of(&pos.read_range(&self.ctx, start as u64, particles.len() as u64)?);
        pos.write(&self.ctx, start as u64, &state::pack_pos(&particles.pos, &ids));
        b.vel[self.state.0].write(&self.ctx, start as u64, &particles.vel);
        if let Some(g) = &b.granular {
            g.write(&self.ctx, self.state.0, start, particles, b.n)?;
        }
        self.hashed = false;
        Ok(())
    }

    fn step(&mut self, u: &SimUniforms, steps: u32) -> Result<(), SimError> {
        self.write_uniforms(u)?;
        self.ensure_granular(u.contact_model != 0)?;
        if self.ctx.device.poll(wgpu::PollType::Poll).map(|s| s.is_queue_empty()).unwrap_or(false) {
            self.in_flight.clear();
        }
        // An idle GPU gets a short first submission, a busy one full ones.
        let mut chunk = if self.in_flight.is_empty() { FIRST_SUBMIT } else { STEPS_PER_SUBMIT };
        let mut left = steps;
        while left > 0 {
            let n = left.min(chunk);
            let (b, g) = self.loaded()?;
            let mut enc = self.ctx.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("steps") });
            let s = self.pipeline.encode_steps(&mut enc, g, b, self.state, n, self.hashed, self.measured(u));
            let moved = b.entity_count > 0;
            self.hashed = true;
            if self.in_flight.len() >= QUEUED_SUBMITS {
                let oldest = self.in_flight.pop_front();
                self.ctx
                    .device
                    .poll(wgpu::PollType::Wait { submission_index: oldest, timeout: None })
                    .map_err(|e| SimError::Gpu(e.to_string()))?;
            }
            self.in_flight.push_back(self.ctx.queue.submit([enc.finish()]));
            self.moved_bodies |= moved;
            self.state = s;
            left -= n;
            chunk = (chunk * 2).min(STEPS_PER_SUBMIT);
        }
        self.ctx.take_error()
    }

    fn request_snapshot(&mut self, tag: (u64, f64)) -> Result<bool, SimError> {
        let b = &self.loaded()?.0;
        let (n, spins) = (b.n as u64, b.granular.is_some() && b.granular_law);
        let size = snapshot_bytes(n, spins);
        let Some((k, dst)) = self.snapshots.free(&self.ctx.device, size) else { return Ok(false) };
        let mut enc = self.ctx.device.create_command_encoder(&Default::default());
        self.encode_copy(&mut enc, &dst)?;
        self.ctx.queue.submit([enc.finish()]);
        self.snapshots.start(k, size, (tag, n, spins))?;
        Ok(true)
    }

    fn poll_snapshot(&mut self) -> Result<Option<Snapshot>, SimError> {
        self.ctx.device.poll(wgpu::PollType::Poll).map_err(|e| SimError::Gpu(e.to_string()))?;
        self.snapshots.take(|bytes, (tag, n, spins)| decode(bytes, n, tag, spins))
    }

    fn request_cloud(&mut self, request: CloudRequest, tag: (u64, f64)) -> Result<bool, SimError> {
        let (b, _) = self.bufs.as_ref().ok_or_else(|| SimError::State("engine not loaded".into()))?;
        self.clouds.request(&self.ctx, b, self.state, self.pipeline.tuning.loop_bounds, request, tag)
    }

    fn poll_cloud(&mut self) -> Result<Option<PackedCloud>, SimError> {
        self.clouds.poll(&self.ctx)
    }

    fn request_stats(&mut self) -> Result<bool, SimError> {
        let (b, _) = self.bufs.as_ref().ok_or_else(|| SimError::State("engine not loaded".into()))?;
        if self.stats.is_none() {
            self.stats = Some(crate::stages::stats::StatsStage::new(&self.ctx, self.pipeline.tuning.loop_bounds)?);
        }
        let stage = self.stats.as_mut().ok_or_else(|| SimError::State("no stats stage".into()))?;
        stage.request(&self.ctx, b, self.state)
    }

    fn poll_stats(&mut self) -> Result<Option<crate::stats::StateStats>, SimError> {
        let Some(stage) = &mut self.stats else { return Ok(None) };
        self.ctx.device.poll(wgpu::PollType::Poll).map_err(|e| SimError::Gpu(e.to_string()))?;
        stage.poll()
    }

    fn sync(&mut self) -> Result<(), SimError> {
        self.ctx.device.poll(wgpu::PollType::wait_indefinitely()).map_err(|e| SimError::Gpu(e.to_string()))?;
        self.ctx.take_error()
    }

    fn sample(&mut self, max: usize) -> Result<Sample, SimError> {
        // The runs of `engine::sample_runs`: their positions, then their velocities.
        let (b, _) = self.loaded()?;
        let runs: Vec<_> = crate::engine::sample_runs(b.n as u64, max as u64).collect();
        let half = runs.iter().map(|r| r.end - r.start).sum::<u64>() * 16;
        let dst = staging(&self.ctx.device, 2 * half);
        let mut enc = self.ctx.device.create_command_encoder(&Default::default());
        let mut at = 0;
        for run in runs {
            let len = (run.end - run.start) * 16;
            for (k, src) in [&b.pos[self.state.0], &b.vel[self.state.0]].into_iter().enumerate() {
                enc.copy_buffer_to_buffer(&src.buffer, run.start * 16, &dst, k as u64 * half + at, len);
            }
            at += len;
        }
        let copied = self.ctx.queue.submit([enc.finish()]);
        let read = resources::PendingRead::new(&self.ctx, dst, copied);
        Ok(Sample::later(move || {
            // (Collected, not cast: a Vec<u8> need not be aligned for Vec4. The w holds the id
            // or the rank: cleared.)
            let mut pos = state::without_w(&bytemuck::pod_collect_to_vec(&read.wait()?));
            let vel = pos.split_off(pos.len() / 2);
            Ok(Particles::new(pos, vel))
        }))
    }

    fn regrid(&mut self, grid: &GridConfig) -> Result<(), SimError> {
        // Same strategy: the particles stay where they are, the cell buffers are replaced when
        // the cell count changes (and bound again), and the new uniforms make the next step hash
        // again. Another strategy goes through a copy and a reload.
        grid.check()?;
        let Capacity { max: limit, why } = self.max_particles(grid);
        let (b, bindings) = self.bufs.as_mut().ok_or_else(|| SimError::State("engine not loaded".into()))?;
        let g = b.grid;
        if grid.strategy == g.strategy && grid.max_per_cell == g.max_per_cell {
            if b.n as u64 > limit {
                return Err(SimError::TooLarge { what: "particle count", value: b.n.into(), limit, why });
            }
            if grid.num_cells() != g.num_cells() {
                b.regrid(&self.ctx, grid)?;
                *bindings = self.pipeline.bind(&self.ctx.device, b);
                self.ctx.take_error()?;
            }
            b.grid = *grid;
            self.hashed = false;
            return Ok(());
        }
        let state = self.snapshot((0, 0.0))?.by_id();
        self.load(grid, &state)
    }

    fn snapshot(&mut self, tag: (u64, f64)) -> Result<Snapshot, SimError> {
        let b = &self.loaded()?.0;
        let spins = b.granular.is_some() && b.granular_law;
        let dst = staging(&self.ctx.device, snapshot_bytes(b.n as u64, spins));
        let mut enc = self.ctx.device.create_command_encoder(&Default::default());
        let (n, spins) = self.encode_copy(&mut enc, &dst)?;
        let copied = self.ctx.queue.submit([enc.finish()]);
        let bytes = resources::map_blocking(&self.ctx, dst, copied)?;
        Ok(decode(&bytes, n, tag, spins))
    }

    fn set_bodies(&mut self, bodies: &Bodies) -> Result<(), SimError> {
        if bodies == &self.bodies && !self.moved_bodies {
            return Ok(());
        }
        self.moved_bodies = false;
        if let Some((b, _)) = &self.bufs {
            if bodies.links.len() != self.bodies.links.len() {
                let mut enc = self.ctx.device.create_command_encoder(&Default::default());
                enc.clear_buffer(&b.bodies.impulses.buffer, 0, None);
                self.ctx.queue.submit([enc.finish()]);
            }
            b.bodies.write(&self.ctx, bodies);
        }
        self.bodies.clone_from(bodies);
        Ok(())
    }

    fn take_impulses(&mut self) -> Result<Vec<Wrench>, SimError> {
        let (b, _) = self.loaded()?;
        let n = self.bodies.links.len() as u64;
        if n == 0 {
            return Ok(Vec::new());
        }
        // The copy and the clear in one submission: no step falls between them.
        let bytes = n * std::mem::size_of::<Wrench>() as u64;
        let dst = staging(&self.ctx.device, bytes);
        let mut enc = self.ctx.device.create_command_encoder(&Default::default());
        enc.copy_buffer_to_buffer(&b.bodies.impulses.buffer, 0, &dst, 0, bytes);
        enc.clear_buffer(&b.bodies.impulses.buffer, 0, None);
        let copied = self.ctx.queue.submit([enc.finish()]);
        Ok(bytemuck::pod_collect_to_vec(&resources::map_blocking(&self.ctx, dst, copied)?))
    }

    fn set_entities(&mut self, table: &EntityTable) -> Result<bool, SimError> {
        if let Some((b, _)) = &mut self.bufs {
            b.entities.write(&self.ctx, table);
            b.entity_count = table.law.count;
        }
        self.entities.clone_from(table);
        Ok(true)
    }

    fn read_entities(&mut self) -> Result<Vec<(EntityBody, Wrench)>, SimError> {
        let (b, _) = self.loaded()?;
        b.entities.read(&self.ctx, b.entity_count as u64)
    }

    fn max_granular_particles(&self) -> Option<Capacity> {
        Some(crate::stages::granular::GranularBuffers::capacity(&self.ctx))
    }

    fn as_any_mut(&mut self) -> &mut dyn std::any::Any {
        self
    }
}

impl GpuEngine {
    /// The device and the current state's buffers (positions with ids, velocities, collider
    /// spheres), for a renderer that draws straight from them.
    pub fn render_source(&self) -> Result<(&GpuContext, crate::render::Drawn<'_>), SimError> {
        let (b, _) = self.loaded()?;
        let drawn = crate::render::Drawn {
            pos: &b.pos[self.state.0].buffer,
            vel: &b.vel[self.state.0].buffer,
            n: b.n,
            spheres: &b.bodies.spheres.buffer,
            spheres_len: self.bodies.spheres.len() as u32,
        };
        Ok((&self.ctx, drawn))
    }

    /// Threads per particle of the sorted collide (sorted grid only).
    pub fn collide_threads(&self) -> Option<CollideThreads> {
        self.bufs.as_ref().filter(|(b, _)| b.grid.strategy == crate::grid::GridStrategy::Sort).map(|(_, g)| g.threads)
    }

    /// Bytes of the GPU buffers the loaded state takes (0 before a load).
    pub fn buffer_bytes(&self) -> u64 {
        self.bufs.as_ref().map_or(0, |(b, _)| SimBuffers::bytes_for(b.n as u64, &b.grid))
    }
}
