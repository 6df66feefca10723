/*!
The interface both backends implement ([`Engine`]), and the refit sample that crosses it.

An engine owns the particle buffers and runs whole steps; [`crate::sim::Simulation`] owns the
parameters and the scene logic and is the only caller. Particles live in the engine in whatever
order its grid build leaves them (cell order for the counting sort); `ids` tells who is who.
The trait names no backend: what only one backend has (GPU stage times, rendering from its
buffers) the facade reaches through [`Engine::as_any_mut`].
*/

use crate::bodies::Bodies;
use crate::error::SimError;
use crate::grid::GridConfig;
use crate::layout::{SimUniforms, Wrench};
use crate::particles::{Particles, Snapshot};
use crate::pointcloud::{CloudRequest, PackedCloud};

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

/// Particles from [`Engine::sample`], read or on their way: opaque, [`Sample::wait`] gives them.
pub struct Sample(Pending);

enum Pending {
    Ready(Particles),
    Later(Box<dyn FnOnce() -> Result<Particles, SimError>>),
}

impl Sample {
    /// Particles at hand.
    pub fn ready(p: Particles) -> Self {
        Self(Pending::Ready(p))
    }

    /// Particles that `wait` produces when they are needed (a copy on its way back).
    pub fn later(wait: impl FnOnce() -> Result<Particles, SimError> + 'static) -> Self {
        Self(Pending::Later(Box::new(wait)))
    }

    /// The particles, waiting for them.
    pub fn wait(self) -> Result<Particles, SimError> {
        match self.0 {
            Pending::Ready(p) => Ok(p),
            Pending::Later(f) => f(),
        }
    }
}

/// The most particles an engine holds, and which limit says so.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Capacity {
    /// The most particles.
    pub max: u64,
    /// The limit, in words (memory, a buffer binding).
    pub why: String,
}

/// A simulation backend.
pub trait Engine: Send {
    /// Backend and adapter, for logs and the stats message.
    fn name(&self) -> String;
    /// Largest particle count this engine can hold with this grid, and why.
    fn max_particles(&self, grid: &GridConfig) -> Capacity;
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
    /// Starts packing the current state into the payload of a cloud (`tag`: step and
    /// simulated time of that state), written once into the buffer of its message. Returns
    /// false, doing nothing, while two are on their way.
    fn request_cloud(&mut self, request: CloudRequest, tag: (u64, f64)) -> Result<bool, SimError>;
    /// A finished cloud, oldest first, if one is ready (never blocks); a state with a
    /// non-finite value gives an error instead.
    fn poll_cloud(&mut self) -> Result<Option<PackedCloud>, SimError>;
    /// About `max` particles spread over the storage order (all of them when there are fewer),
    /// as they are now: enough to see where the particles are and where they go without
    /// copying them all. An asynchronous engine returns at once; steps run meanwhile do not
    /// change the sample.
    fn sample(&mut self, max: usize) -> Result<Sample, SimError>;
    /// Moves the loaded particles (ids kept) onto another grid for the same count.
    fn regrid(&mut self, grid: &GridConfig) -> Result<(), SimError>;
    /// Sets the collider spheres, their links and broad phase the next steps use (kept across
    /// loads). Another number of links starts the impulses again.
    fn set_bodies(&mut self, bodies: &Bodies) -> Result<(), SimError>;
    /// Each link's impulse and angular impulse (link axes) summed over the steps since the last
    /// take, and starts the sums again; one per link of the bodies set.
    fn take_impulses(&mut self) -> Result<Vec<Wrench>, SimError>;
    /// Starts computing the statistics of the current state and the grid overflow where the
    /// state is (the GPU engine reduces them on the GPU and reads a few kB back; the CPU engine
    /// has them at once); false while two are on their way.
    fn request_stats(&mut self) -> Result<bool, SimError>;
    /// The oldest finished statistics asked for, if any.
    fn poll_stats(&mut self) -> Result<Option<crate::stats::StateStats>, SimError>;
    /// The most particles a granular law's state (spins, contact slots) holds on this engine,
    /// and why; `None`: no limit of its own (the particle count's is [`Self::max_particles`]).
    fn max_granular_particles(&self) -> Option<Capacity> {
        None
    }
    /// The contact laws this engine runs (every one, unless it says otherwise).
    fn contact_models(&self) -> &'static [crate::contact::ContactModel] {
        &[crate::contact::ContactModel::CudaSample, crate::contact::ContactModel::Linear, crate::contact::ContactModel::HertzMindlin]
    }
    /// Makes every next step move the entities of `table` after the particles' step, on the
    /// engine, with their spheres and links in the bodies set (true); false: this engine does
    /// not, and the caller steps them between single steps (the CPU reference, whose host is
    /// where they are). An empty table stops them.
    fn set_entities(&mut self, table: &crate::entities::table::EntityTable) -> Result<bool, SimError> {
        let _ = table;
        Ok(false)
    }
    /// The states the steps moved the entities to and each one's contact impulse since the
    /// last read (which starts the sums again), in the table's order.
    fn read_entities(&mut self) -> Result<Vec<(crate::layout::EntityBody, Wrench)>, SimError> {
        Ok(Vec::new())
    }
    /// Waits until all submitted work is done (an engine that runs synchronously has none).
    fn sync(&mut self) -> Result<(), SimError> {
        Ok(())
    }
    /// The engine itself, for what only one backend has (the facade downcasts it).
    fn as_any_mut(&mut self) -> &mut dyn std::any::Any;
}
