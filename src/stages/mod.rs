/*!
The GPU step: one Rust wrapper per shader stage (same stem as its `.wgsl`), and
[`StepPipeline`], which owns the compiled stages (no state) and records whole steps.

Order of one step, as in the CUDA sample: integrate, hash (clear + count/slots), scan (cell
starts), reorder (sort strategy only), collide. Many steps go into one compute pass; wgpu puts
the barriers between dispatches.
*/

pub mod collide;
pub mod hash;
pub mod integrate;
pub mod reorder;
pub mod scan;

use crate::gpu::buffers::SimBuffers;
use crate::grid::GridStrategy;

/// Names of the timed stages, in order (per-stage timing in `bench`).
pub const STAGE_NAMES: [&str; 5] = ["integrate", "hash", "scan", "reorder", "collide"];

/// Ping-pong indices of the state: positions in `pos[p]` (and `ids[p]`), velocities in `vel[v]`.
pub type State = (usize, usize);

/// The compiled stages.
pub struct StepPipeline {
    /// Integrate.
    pub integrate: integrate::Integrate,
    /// Hash and grid build.
    pub hash: hash::Hash,
    /// Prefix scan.
    pub scan: scan::Scan,
    /// Scatter into cell order.
    pub reorder: reorder::Reorder,
    /// Contacts.
    pub collide: collide::Collide,
}

/// Bind groups of every stage for every state `(p, v)`.
pub struct StepBindings {
    integrate: [[wgpu::BindGroup; 2]; 2],
    hash: [hash::HashBindings; 2],
    scan: scan::ScanBindings,
    reorder: [[wgpu::BindGroup; 2]; 2],
    collide: [[wgpu::BindGroup; 2]; 2],
}

/// Records one stage into a pass; the profiled path gives each stage its own pass.
type StageFn<'a> = Box<dyn Fn(&mut wgpu::ComputePass) + 'a>;

impl StepPipeline {
    /// Compiles every stage.
    pub fn new(device: &wgpu::Device) -> Self {
        Self {
            integrate: integrate::Integrate::new(device),
            hash: hash::Hash::new(device),
            scan: scan::Scan::new(device),
            reorder: reorder::Reorder::new(device),
            collide: collide::Collide::new(device),
        }
    }

    /// Bind groups for these buffers.
    pub fn bind(&self, device: &wgpu::Device, b: &SimBuffers) -> StepBindings {
        let pv = |f: &dyn Fn(usize, usize) -> wgpu::BindGroup| [[f(0, 0), f(0, 1)], [f(1, 0), f(1, 1)]];
        StepBindings {
            integrate: pv(&|p, v| self.integrate.bind(device, b, p, v)),
            hash: [self.hash.bind(device, b, 0), self.hash.bind(device, b, 1)],
            scan: self.scan.bind(device, b),
            reorder: pv(&|p, v| self.reorder.bind(device, b, p, v)),
            collide: pv(&|p, v| match b.grid.strategy {
                GridStrategy::Sort => self.collide.bind(device, b, 1 - p, 1 - v, v),
                GridStrategy::Atomic => self.collide.bind(device, b, p, v, 1 - v),
            }),
        }
    }

    /// The state after one step from `s`.
    pub fn next_state(strategy: GridStrategy, s: State) -> State {
        match strategy {
            GridStrategy::Sort => (1 - s.0, s.1),
            GridStrategy::Atomic => (s.0, 1 - s.1),
        }
    }

    fn stages<'a>(&'a self, g: &'a StepBindings, b: &'a SimBuffers, (p, v): State) -> Vec<(&'static str, StageFn<'a>)> {
        let mut out: Vec<(&'static str, StageFn<'a>)> = vec![
            ("integrate", Box::new(move |pass| self.integrate.encode(pass, &g.integrate[p][v], b.n))),
            ("hash", Box::new(move |pass| self.hash.encode(pass, &g.hash[p], b))),
        ];
        if b.grid.strategy == GridStrategy::Sort {
            out.push(("scan", Box::new(move |pass| self.scan.encode(pass, &g.scan))));
            out.push(("reorder", Box::new(move |pass| self.reorder.encode(pass, &g.reorder[p][v], b.n))));
        }
        out.push(("collide", Box::new(move |pass| self.collide.encode(pass, &g.collide[p][v], b))));
        out
    }

    /// Records `steps` steps from state `s` into one compute pass; returns the new state.
    pub fn encode_steps(&self, enc: &mut wgpu::CommandEncoder, g: &StepBindings, b: &SimBuffers, mut s: State, steps: u32) -> State {
        let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some("steps"), timestamp_writes: None });
        for _ in 0..steps {
            for (_, f) in self.stages(g, b, s) {
                f(&mut pass);
            }
            s = Self::next_state(b.grid.strategy, s);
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
        queries: &wgpu::QuerySet,
    ) -> State {
        for (name, f) in self.stages(g, b, s) {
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
        Self::next_state(b.grid.strategy, s)
    }
}
