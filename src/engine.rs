/*!
The interface both backends implement ([`Engine`]), and the particle data that crosses it.

An engine owns the particle buffers and runs whole steps; [`crate::sim::Simulation`] owns the
parameters and the scene logic and is the only caller. Particles live in the engine in whatever
order its grid build leaves them (cell order for the counting sort); `ids` tells who is who.
*/

use glam::Vec4;

use crate::error::SimError;
use crate::grid::GridConfig;
use crate::layout::SimUniforms;

/// Positions and velocities (xyz, w = 0) of particles, in storage order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Particles {
    /// Positions, m.
    pub pos: Vec<Vec4>,
    /// Velocities, m/s.
    pub vel: Vec<Vec4>,
}

impl Particles {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// Checks lengths and finiteness.
    pub fn check(&self) -> Result<(), SimError> {
        if self.pos.len() != self.vel.len() {
            return Err(SimError::State(format!("{} positions but {} velocities", self.pos.len(), self.vel.len())));
        }
        if let Some(i) = self.pos.iter().chain(&self.vel).position(|v| !v.is_finite()) {
            return Err(SimError::State(format!("particle {} has a non-finite value", i % self.pos.len().max(1))));
        }
        Ok(())
    }
}

/// A copy of the engine's state after some step.
#[derive(Clone, Debug, Default)]
pub struct Snapshot {
    /// The particles, in storage order.
    pub particles: Particles,
    /// Particle id of each storage slot (a permutation of `0..n`).
    pub ids: Vec<u32>,
    /// Particles that found their cell full in the last step (atomic grid only).
    pub grid_overflow: u32,
    /// Steps done when the copy was taken.
    pub step: u64,
    /// Simulated time then, s.
    pub sim_time: f64,
}

/// The storage slots of a refit sample of up to `max` of `n` particles as the CPU engine takes
/// it: every k-th.
pub fn sample_stride(n: usize, max: usize) -> usize {
    n.div_ceil(max.max(1)).max(1)
}

/// Consecutive particles per run of the GPU engine's refit sample.
pub const SAMPLE_RUN: u64 = 256;

/// The storage slots of a refit sample of up to `max` of `n` particles as the GPU engine takes
/// it (one buffer copy per run, no gather pass): up to `max / SAMPLE_RUN` runs of `SAMPLE_RUN`
/// consecutive particles, evenly spaced.
pub fn sample_runs(n: u64, max: u64) -> impl Iterator<Item = std::ops::Range<u64>> {
    let runs = (max / SAMPLE_RUN).max(1).min(n.div_ceil(SAMPLE_RUN));
    let len = SAMPLE_RUN.min(n);
    (0..runs).map(move |r| {
        let start = (r * n / runs).min(n - len);
        start..start + len
    })
}

/// Particles from [`Engine::sample`], read or on their way.
pub enum Sample {
    /// Read.
    Ready(Particles),
    /// Being copied back from the GPU: the positions, then the velocities.
    Pending(crate::gpu::buffer::PendingRead),
}

impl Sample {
    /// The particles, waiting for them.
    pub fn wait(self) -> Result<Particles, SimError> {
        match self {
            Self::Ready(p) => Ok(p),
            // (Collected, not cast: a Vec<u8> need not be aligned for Vec4. The GPU's w holds
            // the id or rank: cleared.)
            Self::Pending(read) => {
                let mut pos = crate::gpu::buffers::without_w(&bytemuck::pod_collect_to_vec(&read.wait()?));
                let vel = pos.split_off(pos.len() / 2);
                Ok(Particles { pos, vel })
            }
        }
    }
}

impl Snapshot {
    /// The particles ordered by id.
    pub fn by_id(&self) -> Particles {
        let n = self.ids.len();
        let mut out = Particles { pos: vec![Vec4::ZERO; n], vel: vec![Vec4::ZERO; n] };
        for (slot, &id) in self.ids.iter().enumerate() {
            out.pos[id as usize] = self.particles.pos[slot];
            out.vel[id as usize] = self.particles.vel[slot];
        }
        out
    }
}

/// A simulation backend.
pub trait Engine: Send {
    /// Backend and adapter, for logs and the stats message.
    fn name(&self) -> String;
    /// Largest particle count this engine can hold with this grid, and why.
    fn max_particles(&self, grid: &GridConfig) -> (u64, String);
    /// (Re)allocates for this grid and these particles (ids reset to storage order).
    fn load(&mut self, grid: &GridConfig, particles: &Particles) -> Result<(), SimError>;
    /// Overwrites particles `start..start+len` of the storage order.
    fn write(&mut self, start: usize, particles: &Particles) -> Result<(), SimError>;
    /// Runs `steps` whole steps with these uniforms.
    fn step(&mut self, u: &SimUniforms, steps: u32) -> Result<(), SimError>;
    /// Starts copying the current state out; `tag` is (step, sim_time) of that state. Returns
    /// false, doing nothing, while both readback buffers are busy.
    fn request_snapshot(&mut self, tag: (u64, f64)) -> Result<bool, SimError>;
    /// A finished copy, if one is ready (never blocks).
    fn poll_snapshot(&mut self) -> Result<Option<Snapshot>, SimError>;
    /// Copies the current state out, waiting for it.
    fn snapshot(&mut self, tag: (u64, f64)) -> Result<Snapshot, SimError>;
    /// About `max` particles spread over the storage order (all of them when there are fewer),
    /// as they are now: enough to see where the particles are and where they go without
    /// copying them all. The GPU engine returns at once; steps run meanwhile do not change the
    /// sample.
    fn sample(&mut self, max: usize) -> Result<Sample, SimError>;
    /// Moves the loaded particles (ids kept) onto another grid for the same count.
    fn regrid(&mut self, grid: &GridConfig) -> Result<(), SimError>;
    /// Renders the current state (the GPU engine straight from its buffers; the CPU engine
    /// uploads the particles to a GPU first, so it needs an adapter too).
    fn render(&mut self, cam: &crate::render::Camera, view: &crate::render::SceneView) -> Result<crate::render::Frame, SimError> {
        self.render_submit(cam, view)?.wait()
    }
    /// Submits a frame of the current state without waiting for it.
    fn render_submit(
        &mut self,
        cam: &crate::render::Camera,
        view: &crate::render::SceneView,
    ) -> Result<crate::render::PendingFrame, SimError>;
    /// Threads per particle of the sorted collide (GPU sorted grid only).
    fn collide_threads(&self) -> Option<crate::stages::collide::CollideThreads> {
        None
    }
    /// Waits until all submitted work is done (benchmarks).
    fn sync(&mut self) -> Result<(), SimError> {
        Ok(())
    }
    /// Mean GPU time per stage over `iterations` profiled steps, where the adapter has
    /// timestamp queries.
    fn profile_stages(&mut self, _u: &SimUniforms, _iterations: u32) -> Result<Option<Vec<(&'static str, f64)>>, SimError> {
        Ok(None)
    }
}
