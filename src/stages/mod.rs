/*!
The GPU step: one Rust wrapper per shader stage (same stem as its `.wgsl`), and
[`StepPipeline`], which owns the compiled stages (no state) and records whole steps.

One step of the counting sort: scan (cell starts; one dispatch up to `scan::FEW_BLOCKS` blocks),
reorder (scatter into cell order; zeroes the used counters and the block totals), collide
(contacts, the Euler step, and the next step's count + rank + block total). The hash stage itself runs only for the first step after the positions or the uniforms
changed. One step of the atomic grid: hash (clear, then slots), collide. Integrate is fused into
collide: the sample's order (integrate, hash, sort, reorder, collide) shifted by half a step.
Many steps go into one compute pass; wgpu puts the barriers between dispatches.
*/

pub mod collide;
pub mod hash;
pub mod reorder;
pub mod scan;

use crate::gpu::buffers::SimBuffers;
use crate::grid::GridStrategy;

/// Names of the timed stages, in order (per-stage timing in `bench`).
pub const STAGE_NAMES: [&str; 4] = ["hash", "scan", "reorder", "collide"];

/// Ping-pong index of the state: positions (with the ids) in `pos[i]`, velocities (with the
/// ranks) in `vel[i]`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct State(pub usize);

impl State {
    /// The state after one step of `strategy`.
    pub fn next(self, strategy: GridStrategy) -> Self {
        match strategy {
            // reorder: i -> 1-i; collide: back into i.
            GridStrategy::Sort => self,
            GridStrategy::Atomic => Self(1 - self.0),
        }
    }
}

/// Kernel choices of the GPU step. The defaults are the measured fastest (BENCHMARKS.md);
/// benchmarks override them with `PARTICLE_SIM_WG_COLLIDE=<threads>`, `PARTICLE_SIM_NEXT_HASH=0`,
/// `PARTICLE_SIM_COLLIDE=one|slabs|rows`, `PARTICLE_SIM_SCAN_RUN=4|8|16`,
/// `PARTICLE_SIM_LOOP_BOUNDS=0|1`, `PARTICLE_SIM_MASK=0|1`, `PARTICLE_SIM_DEFER=0|1|2` and
/// `PARTICLE_SIM_UNROLL=0|1` ([`Tuning::from_env`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Tuning {
    /// Threads per workgroup of the one-thread-per-particle collides.
    pub wg_collide: u32,
    /// The sorted collide does the next step's hash (else the hash stage runs every step).
    pub next_hash: bool,
    /// Threads per particle of the sorted collide; `None`: by count
    /// ([`collide::CollideThreads::default_for`]).
    pub threads: Option<collide::CollideThreads>,
    /// Cells per thread of the scan over the cells (4, 8 or 16); `None`: by adapter (see
    /// `GpuEngine::with_tuning`), else [`scan::SCAN_RUN`].
    pub scan_run: Option<u32>,
    /// The stages' loops keep wgpu's iteration counter (see [`crate::gpu::shaders::module`]).
    pub loop_bounds: bool,
    /// The sorted collides mark a chunk's contacts in a bit mask before computing them; `None`:
    /// the one-thread collide does, the split ones do not (measured, BENCHMARKS.md).
    pub contact_mask: Option<bool>,
    /// How long the collides that mask their contacts defer computing them: 0 each row's, 1 a
    /// z slab's until its three rows are tested, 2 the whole neighbourhood's (the one-thread
    /// collide; the slabs collide defers per slab). `CONTACT_DEFER` in `collide.wgsl`.
    pub contact_defer: u32,
    /// The mask's candidate test loads four candidates at a time (`MARK_UNROLL` in
    /// `collide.wgsl`).
    pub mark_unroll: bool,
}

impl Default for Tuning {
    fn default() -> Self {
        Self {
            wg_collide: collide::WG_COLLIDE,
            next_hash: true,
            threads: None,
            scan_run: None,
            loop_bounds: false,
            contact_mask: None,
            contact_defer: 0,
            mark_unroll: false,
        }
    }
}

impl Tuning {
    /// The defaults with the `PARTICLE_SIM_*` overrides that are set (a value that does not
    /// parse is ignored with a warning naming it).
    pub fn from_env() -> Self {
        Self::from_vars(|name| std::env::var(name).ok())
    }

    /// [`Self::from_env`] with the variables looked up by `var`.
    fn from_vars(var: impl Fn(&str) -> Option<String>) -> Self {
        let var = &var;
        let d = Self::default();
        let wg = knob(var, "PARTICLE_SIM_WG_COLLIDE", "1..=1024", |s| s.parse().ok().filter(|w| (1..=1024).contains(w)));
        let flag = |s: &str| match s {
            "0" => Some(false),
            "1" => Some(true),
            _ => None,
        };
        Self {
            wg_collide: wg.unwrap_or(d.wg_collide),
            next_hash: knob(var, "PARTICLE_SIM_NEXT_HASH", "0 or 1", flag).unwrap_or(d.next_hash),
            threads: knob(var, "PARTICLE_SIM_COLLIDE", "one, slabs or rows", collide::CollideThreads::parse),
            scan_run: knob(var, "PARTICLE_SIM_SCAN_RUN", "4, 8 or 16", |s| s.parse().ok().filter(|r| [4, 8, 16].contains(r))),
            loop_bounds: knob(var, "PARTICLE_SIM_LOOP_BOUNDS", "0 or 1", flag).unwrap_or(d.loop_bounds),
            contact_mask: knob(var, "PARTICLE_SIM_MASK", "0 or 1", flag).or(d.contact_mask),
            contact_defer: knob(var, "PARTICLE_SIM_DEFER", "0, 1 or 2", |s| s.parse().ok().filter(|d| *d <= 2)).unwrap_or(d.contact_defer),
            mark_unroll: knob(var, "PARTICLE_SIM_UNROLL", "0 or 1", flag).unwrap_or(d.mark_unroll),
        }
    }
}

/// The value of benchmark knob `name` (looked up by `var`), if set and `parse` takes it; a value it refuses is
/// reported (expecting `what`) and ignored.
pub(crate) fn knob<T>(var: &dyn Fn(&str) -> Option<String>, name: &str, what: &str, parse: impl Fn(&str) -> Option<T>) -> Option<T> {
    let v = var(name)?;
    let out = parse(&v);
    if out.is_none() {
        log::warn!("ignoring {name}='{v}': expected {what}");
    }
    out
}

/// The compiled stages.
pub struct StepPipeline {
    /// Hash and grid build.
    pub hash: hash::Hash,
    /// Prefix scan.
    pub scan: scan::Scan,
    /// Scatter into cell order.
    pub reorder: reorder::Reorder,
    /// Contacts and integration.
    pub collide: collide::Collide,
    /// What they were compiled with.
    pub tuning: Tuning,
}

/// Bind groups of every stage for every state, and the collide variant.
pub struct StepBindings {
    /// Threads per particle of the sorted collide.
    pub threads: collide::CollideThreads,
    hash: [hash::HashBindings; 2],
    scan: scan::ScanBindings,
    /// By state.
    reorder: [wgpu::BindGroup; 2],
    /// By state: reads the buffers the strategy's collide reads in that state.
    collide: [wgpu::BindGroup; 2],
}

/// Records one stage into a pass; the profiled path gives each stage its own pass.
type StageFn<'a> = Box<dyn Fn(&mut wgpu::ComputePass) + 'a>;

impl StepPipeline {
    /// Compiles every stage.
    pub fn new(device: &wgpu::Device, tuning: Tuning) -> Self {
        Self {
            hash: hash::Hash::new(device, &tuning),
            scan: scan::Scan::new(device, &tuning),
            reorder: reorder::Reorder::new(device, &tuning),
            collide: collide::Collide::new(device, &tuning),
            tuning,
        }
    }

    /// Bind groups for these buffers.
    pub fn bind(&self, device: &wgpu::Device, b: &SimBuffers) -> StepBindings {
        let reorder = [0, 1].map(|i| self.reorder.bind(device, b, i));
        let collide = [0, 1].map(|i| match b.grid.strategy {
            // After the scatter the sorted state is in 1-i.
            GridStrategy::Sort => self.collide.bind(device, b, 1 - i),
            GridStrategy::Atomic => self.collide.bind(device, b, i),
        });
        StepBindings {
            threads: self.tuning.threads.unwrap_or(collide::CollideThreads::default_for(b.n)),
            hash: [self.hash.bind(device, b, 0), self.hash.bind(device, b, 1)],
            scan: self.scan.bind(device, b),
            reorder,
            collide,
        }
    }

    /// The dispatches of one step. The counting sort hashes in collide for the next step, so its
    /// hash stage runs only when `hashed` is false (after a load, a write or new uniforms).
    fn stages<'a>(&'a self, g: &'a StepBindings, b: &'a SimBuffers, s: State, hashed: bool) -> Vec<(&'static str, StageFn<'a>)> {
        let mut out: Vec<(&'static str, StageFn<'a>)> = Vec::new();
        if !hashed || b.grid.strategy == GridStrategy::Atomic {
            out.push(("hash", Box::new(move |pass| self.hash.encode(pass, &g.hash[s.0], b))));
        } else if !self.tuning.next_hash {
            out.push(("hash", Box::new(move |pass| self.hash.encode_build(pass, &g.hash[s.0], b))));
        }
        if b.grid.strategy == GridStrategy::Sort {
            out.push(("scan", Box::new(move |pass| self.scan.encode(pass, &g.scan))));
            out.push(("reorder", Box::new(move |pass| self.reorder.encode(pass, &g.reorder[s.0], b))));
        }
        out.push(("collide", Box::new(move |pass| self.collide.encode(pass, &g.collide[s.0], b, g.threads))));
        out
    }

    /// Records `steps` steps from state `s` into one compute pass; returns the new state. After
    /// it, the next step's hash is done (`hashed` for the next call is true).
    pub fn encode_steps(
        &self,
        enc: &mut wgpu::CommandEncoder,
        g: &StepBindings,
        b: &SimBuffers,
        mut s: State,
        steps: u32,
        mut hashed: bool,
    ) -> State {
        let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some("steps"), timestamp_writes: None });
        for _ in 0..steps {
            for (_, f) in self.stages(g, b, s, hashed) {
                f(&mut pass);
            }
            s = s.next(b.grid.strategy);
            hashed = true;
        }
        s
    }

    /// Records one step with each stage in its own pass, timestamps at the start and end of each
    /// (query `2k`, `2k+1` for stage `k` of [`STAGE_NAMES`]; stages a strategy skips are absent).
    pub fn encode_profiled_step(
        &self,
        enc: &mut wgpu::CommandEncoder,
        g: &StepBindings,
        b: &SimBuffers,
        s: State,
        hashed: bool,
        queries: &wgpu::QuerySet,
    ) -> State {
        for (name, f) in self.stages(g, b, s, hashed) {
            let k = STAGE_NAMES.iter().position(|n| *n == name).unwrap_or(0) as u32;
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some(name),
                timestamp_writes: Some(wgpu::ComputePassTimestampWrites {
                    query_set: queries,
                    beginning_of_pass_write_index: Some(2 * k),
                    end_of_pass_write_index: Some(2 * k + 1),
                }),
            });
            f(&mut pass);
        }
        s.next(b.grid.strategy)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tuning(vars: &[(&str, &str)]) -> Tuning {
        Tuning::from_vars(|name| vars.iter().find(|(k, _)| *k == name).map(|(_, v)| v.to_string()))
    }

    #[test]
    fn knobs_take_their_values_and_ignore_bad_ones() {
        assert_eq!(tuning(&[]), Tuning::default());
        let set = tuning(&[
            ("PARTICLE_SIM_WG_COLLIDE", "128"),
            ("PARTICLE_SIM_NEXT_HASH", "0"),
            ("PARTICLE_SIM_COLLIDE", "slabs"),
            ("PARTICLE_SIM_SCAN_RUN", "16"),
            ("PARTICLE_SIM_LOOP_BOUNDS", "1"),
            ("PARTICLE_SIM_MASK", "0"),
            ("PARTICLE_SIM_DEFER", "2"),
            ("PARTICLE_SIM_UNROLL", "1"),
        ]);
        let want = Tuning {
            wg_collide: 128,
            next_hash: false,
            threads: Some(collide::CollideThreads::Slabs),
            scan_run: Some(16),
            loop_bounds: true,
            contact_mask: Some(false),
            contact_defer: 2,
            mark_unroll: true,
        };
        assert_eq!(set, want);
        // Out of range, the wrong kind, empty: each ignored, the default kept.
        let bad = tuning(&[
            ("PARTICLE_SIM_WG_COLLIDE", "0"),
            ("PARTICLE_SIM_NEXT_HASH", "yes"),
            ("PARTICLE_SIM_COLLIDE", "two"),
            ("PARTICLE_SIM_SCAN_RUN", "NaN"),
            ("PARTICLE_SIM_LOOP_BOUNDS", "2"),
            ("PARTICLE_SIM_MASK", "on"),
            ("PARTICLE_SIM_DEFER", "3"),
            ("PARTICLE_SIM_UNROLL", "4"),
        ]);
        assert_eq!(bad, Tuning::default());
        assert_eq!(tuning(&[("PARTICLE_SIM_WG_COLLIDE", "1025"), ("PARTICLE_SIM_SCAN_RUN", "5")]), Tuning::default());
    }
}
