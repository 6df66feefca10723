/*!
The GPU step: one Rust wrapper per shader stage (same stem as its `.wgsl`), and
[`StepPipeline`], which owns the compiled stages (no state) and records whole steps.

One step of the counting sort: scan (cell starts; one dispatch up to `layout::FEW_BLOCKS` blocks),
reorder (scatter into cell order; zeroes the used counters and the block totals), collide
(contacts, the Euler step, and the next step's count + rank + block total). With entities
each step's entity step runs in the next step's scan dispatch (`encode_steps`): a dispatch fewer
a step, where at 16,384 particles a step is a few dispatches' latency. The hash stage
itself runs only for the first step after the positions or the uniforms changed. One step of the atomic grid: hash (clear, then slots), collide. Integrate is fused into
collide: the sample's order (integrate, hash, sort, reorder, collide) shifted by half a step.
Many steps go into one compute pass; wgpu puts the barriers between dispatches.
*/

pub mod collide;
pub mod entities;
pub mod granular;
pub mod hash;
pub mod pack;
pub mod reorder;
pub mod scan;
pub mod stats;
pub mod wrench;

use crate::gpu::state::SimBuffers;
use crate::grid::GridStrategy;

/// Each shader of a compute stage with its binding tables (`tests/shaders.rs` holds every
/// table to what its shader declares and its entry points use).
pub const SHADER_TABLES: &[(&str, &[crate::gpu::resources::Table])] = &[
    ("hash", hash::TABLES),
    ("scan", scan::TABLES),
    ("reorder", reorder::TABLES),
    ("collide", collide::TABLES),
    ("granular", granular::TABLES),
    ("wrench", wrench::TABLES),
    ("pack", pack::TABLES),
    ("stats", stats::TABLES),
    ("entities", entities::TABLES),
];

/// Names of the timed stages, in order (per-stage timing in `bench`).
pub const STAGE_NAMES: [&str; 6] = ["hash", "scan", "reorder", "collide", "wrench", "entities"];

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

/// Kernel choices of the GPU step, passed by the caller (`GpuEngine::with_tuning`); the
/// defaults are the measured fastest (BENCHMARKS.md says where each was measured). Only the
/// bench front end sets others (`bench --tuning name=value`, [`Tuning::set`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub struct Tuning {
    /// Threads per workgroup of the one-thread-per-particle collides.
    pub wg_collide: u32,
    /// Threads per particle of the sorted collide; `None`: by count
    /// ([`collide::CollideThreads::default_for`]).
    pub threads: Option<collide::CollideThreads>,
    /// Cells per thread of the scan over the cells (4, 8 or 16); `None`: by adapter (see
    /// `GpuEngine::with_tuning`), else [`scan::SCAN_RUN`].
    pub scan_run: Option<u32>,
    /// The stages' loops keep wgpu's iteration counter (see [`crate::gpu::shaders::module`]).
    pub loop_bounds: bool,
    /// The sorted collides mark a chunk's contacts in a bit mask before computing them
    /// (`CONTACT_MASK` in `collide.wgsl`); `None`: the one-thread collide does, the split ones
    /// do not.
    pub contact_mask: Option<bool>,
}

impl Default for Tuning {
    fn default() -> Self {
        Self { wg_collide: collide::WG_COLLIDE, threads: None, scan_run: None, loop_bounds: false, contact_mask: None }
    }
}

impl Tuning {
    /// The names [`Self::set`] takes, with the values each accepts.
    pub const NAMES: [(&'static str, &'static str); 5] = [
        ("wg_collide", "1..=1024"),
        ("threads", "one, slabs or rows"),
        ("scan_run", "4, 8 or 16"),
        ("loop_bounds", "true or false"),
        ("contact_mask", "true or false"),
    ];

    /// Sets one choice by name from text; an unknown name or a value out of range is refused
    /// with what it takes, changing nothing.
    pub fn set(&mut self, name: &str, value: &str) -> Result<(), TuningError> {
        let what = Self::NAMES.iter().find(|(n, _)| *n == name).map(|(_, w)| *w);
        let Some(what) = what else {
            let names: Vec<&str> = Self::NAMES.iter().map(|(n, _)| *n).collect();
            return Err(TuningError::Unknown { name: crate::params::short(name), known: names.join(", ") });
        };
        let bad = || TuningError::Value { name: crate::params::short(name), value: crate::params::short(value), expected: what };
        let flag = || value.parse::<bool>().map_err(|_| bad());
        match name {
            "wg_collide" => self.wg_collide = value.parse().ok().filter(|w| (1..=1024).contains(w)).ok_or_else(bad)?,
            "threads" => self.threads = Some(collide::CollideThreads::parse(value).ok_or_else(bad)?),
            "scan_run" => self.scan_run = Some(value.parse().ok().filter(|r| [4, 8, 16].contains(r)).ok_or_else(bad)?),
            "loop_bounds" => self.loop_bounds = flag()?,
            _ => self.contact_mask = Some(flag()?),
        }
        Ok(())
    }
}

/// A kernel choice refused by [`Tuning::set`].
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum TuningError {
    /// No choice of that name.
    #[error("unknown tuning '{name}' (known: {known})")]
    Unknown {
        /// The name given.
        name: String,
        /// The names known.
        known: String,
    },
    /// A value the choice does not take.
    #[error("tuning {name}='{value}': expected {expected}")]
    Value {
        /// The choice.
        name: String,
        /// The value given.
        value: String,
        /// What it takes.
        expected: &'static str,
    },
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
    /// The colliders' wrenches.
    pub wrench: wrench::WrenchStage,
    /// The granular laws' scatter and collide.
    pub granular: granular::Granular,
    /// The entities' step.
    pub entities: entities::EntityStage,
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
    /// By state: reads what collide reads.
    wrench: [wgpu::BindGroup; 2],
    /// The granular laws' (once their buffers exist): the stage's, and the wrench's by state.
    granular: Option<(granular::GranularBindings, [wgpu::BindGroup; 2])>,
    /// The entities' step.
    entities: wgpu::BindGroup,
}

/// Records one stage into a pass; the profiled path gives each stage its own pass.
type StageFn<'a> = Box<dyn Fn(&mut wgpu::ComputePass) + 'a>;

/// Where a step's entity step runs when the steps move entities: by default in its own dispatch
/// after the step.
#[derive(Clone, Copy, Debug, Default)]
struct EntitySteps {
    /// The step before's runs in this step's scan dispatch.
    owed: bool,
    /// This step's runs later (the next step's scan, or after the batch).
    deferred: bool,
}

impl StepPipeline {
    /// Compiles every stage.
    pub fn new(device: &wgpu::Device, tuning: Tuning) -> Self {
        Self {
            hash: hash::Hash::new(device, &tuning),
            scan: scan::Scan::new(device, &tuning),
            reorder: reorder::Reorder::new(device, &tuning),
            collide: collide::Collide::new(device, &tuning),
            wrench: wrench::WrenchStage::new(device, &tuning),
            granular: granular::Granular::new(device, &tuning),
            entities: entities::EntityStage::new(device, &tuning),
            tuning,
        }
    }

    /// Bind groups for these buffers.
    pub fn bind(&self, device: &wgpu::Device, b: &SimBuffers) -> StepBindings {
        let reorder = [0, 1].map(|i| self.reorder.bind(device, b, i));
        // After the scatter the sorted state is in 1-i.
        let read = |i: usize| if b.grid.strategy == GridStrategy::Sort { 1 - i } else { i };
        let collide = [0, 1].map(|i| self.collide.bind(device, b, read(i)));
        let wrench = [0, 1].map(|i| self.wrench.bind(device, b, read(i)));
        let granular = b
            .granular
            .as_ref()
            .map(|gb| (self.granular.bind(device, b, gb), [0, 1].map(|i| self.wrench.bind_granular(device, b, gb, 1 - i))));
        StepBindings {
            granular,
            threads: self.tuning.threads.unwrap_or(collide::CollideThreads::default_for(b.n)),
            hash: [self.hash.bind(device, b, 0), self.hash.bind(device, b, 1)],
            scan: self.scan.bind(device, b),
            reorder,
            collide,
            wrench,
            entities: self.entities.bind(device, b),
        }
    }

    /// The dispatches of one step. The counting sort hashes in collide for the next step, so its
    /// hash stage runs only when `hashed` is false (after a load, a write or new uniforms); the
    /// wrench stage runs when there are collider spheres, then the entities' step when the
    /// steps move entities, unless `entities` says it runs elsewhere.
    fn stages<'a>(
        &'a self,
        g: &'a StepBindings,
        b: &'a SimBuffers,
        s: State,
        hashed: bool,
        spheres: u32,
        entities: EntitySteps,
    ) -> Vec<(&'static str, StageFn<'a>)> {
        let owed = entities.owed;
        let mut out = match g.granular.as_ref().filter(|_| b.granular_law) {
            Some(gr) => self.granular_stages(g, gr, b, s, spheres, owed),
            None => self.seed_stages(g, b, s, hashed, spheres, owed),
        };
        if b.entity_count > 0 && !entities.deferred {
            out.push(("entities", Box::new(move |pass| self.entities.encode(pass, &g.entities))));
        }
        out
    }

    /// The dispatches of one step of the seed's law.
    fn seed_stages<'a>(
        &'a self,
        g: &'a StepBindings,
        b: &'a SimBuffers,
        s: State,
        hashed: bool,
        spheres: u32,
        owed: bool,
    ) -> Vec<(&'static str, StageFn<'a>)> {
        let mut out: Vec<(&'static str, StageFn<'a>)> = Vec::new();
        if !hashed || b.grid.strategy == GridStrategy::Atomic {
            out.push(("hash", Box::new(move |pass| self.hash.encode(pass, &g.hash[s.0], b))));
        }
        if b.grid.strategy == GridStrategy::Sort {
            out.push(("scan", Box::new(move |pass| self.scan.encode(pass, &g.scan, owed))));
            out.push(("reorder", Box::new(move |pass| self.reorder.encode(pass, &g.reorder[s.0], b))));
        }
        out.push(("collide", Box::new(move |pass| self.collide.encode(pass, &g.collide[s.0], b, g.threads))));
        if spheres > 0 {
            let links = b.entity_count == 0;
            out.push(("wrench", Box::new(move |pass| self.wrench.encode(pass, &g.wrench[s.0], b, spheres, links))));
        }
        out
    }

    /// The dispatches of one step of a granular law: hash (every step: its collide counts no
    /// cells), scan, reorder and the scatter of the spins and slots, collide, the wrench.
    fn granular_stages<'a>(
        &'a self,
        g: &'a StepBindings,
        (gg, gw): &'a (granular::GranularBindings, [wgpu::BindGroup; 2]),
        b: &'a SimBuffers,
        s: State,
        spheres: u32,
        owed: bool,
    ) -> Vec<(&'static str, StageFn<'a>)> {
        let mut out: Vec<(&'static str, StageFn<'a>)> = vec![
            ("hash", Box::new(move |pass| self.hash.encode(pass, &g.hash[s.0], b))),
            ("scan", Box::new(move |pass| self.scan.encode(pass, &g.scan, owed))),
            (
                "reorder",
                Box::new(move |pass| {
                    self.reorder.encode(pass, &g.reorder[s.0], b);
                    self.granular.encode_scatter(pass, gg, s.0, b.n);
                }),
            ),
            ("collide", Box::new(move |pass| self.granular.encode_collide(pass, gg, s.0, b.n))),
        ];
        if spheres > 0 {
            let links = b.entity_count == 0;
            out.push(("wrench", Box::new(move |pass| self.wrench.encode_granular(pass, &gw[s.0], spheres, links))));
        }
        out
    }

    /// Records `steps` steps from state `s` with `spheres` collider spheres into one compute
    /// pass; returns the new state. After it, the next step's hash is done (`hashed` for the
    /// next call is true).
    #[allow(clippy::too_many_arguments)]
    pub fn encode_steps(
        &self,
        enc: &mut wgpu::CommandEncoder,
        g: &StepBindings,
        b: &SimBuffers,
        mut s: State,
        steps: u32,
        mut hashed: bool,
        spheres: u32,
    ) -> State {
        let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some("steps"), timestamp_writes: None });
        // On the sorted grid each step's entity step runs in the next step's scan dispatch, the
        // last one on its own.
        let deferred = b.entity_count > 0 && b.grid.strategy == GridStrategy::Sort;
        for k in 0..steps {
            for (_, f) in self.stages(g, b, s, hashed, spheres, EntitySteps { owed: deferred && k > 0, deferred }) {
                f(&mut pass);
            }
            s = s.next(b.grid.strategy);
            hashed = true;
        }
        if deferred && steps > 0 {
            self.entities.encode(&mut pass, &g.entities);
        }
        s
    }

    /// Records one step with each stage in its own pass, timestamps at the start and end of each
    /// (query `2k`, `2k+1` for stage `k` of [`STAGE_NAMES`]); returns the new state and the `k` of
    /// each stage it recorded (the others' queries are not written).
    #[allow(clippy::too_many_arguments)]
    pub fn encode_profiled_step(
        &self,
        enc: &mut wgpu::CommandEncoder,
        g: &StepBindings,
        b: &SimBuffers,
        s: State,
        hashed: bool,
        spheres: u32,
        queries: &wgpu::QuerySet,
    ) -> (State, Vec<usize>) {
        let mut ran = Vec::new();
        for (name, f) in self.stages(g, b, s, hashed, spheres, EntitySteps::default()) {
            let k = STAGE_NAMES.iter().position(|n| *n == name).expect("a stage of STAGE_NAMES");
            ran.push(k);
            let k = k as u32;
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
        (s.next(b.grid.strategy), ran)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tuning_takes_its_values_by_name_and_refuses_bad_ones() {
        let mut t = Tuning::default();
        for (k, v) in [("wg_collide", "128"), ("threads", "slabs"), ("scan_run", "16"), ("loop_bounds", "true"), ("contact_mask", "false")]
        {
            t.set(k, v).unwrap();
        }
        let want = Tuning {
            wg_collide: 128,
            threads: Some(collide::CollideThreads::Slabs),
            scan_run: Some(16),
            loop_bounds: true,
            contact_mask: Some(false),
        };
        assert_eq!(t, want);
        // Out of range, the wrong kind, unknown: each refused with its name, nothing changed.
        for (k, v) in [
            ("wg_collide", "0"),
            ("wg_collide", "1025"),
            ("threads", "two"),
            ("scan_run", "5"),
            ("loop_bounds", "2"),
            ("contact_mask", "on"),
            ("defer", "1"),
        ] {
            let e = t.set(k, v).unwrap_err();
            assert!(matches!(&e, TuningError::Unknown { name, .. } | TuningError::Value { name, .. } if name == k), "{k}={v}: {e}");
            assert_eq!(t, want);
        }
    }
}
