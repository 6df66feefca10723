/*!
Rust side of `shaders/hash.wgsl`: clearing the cells, and the two grid builds.
*/

use crate::gpu::resources::{self, slot, Bind, Table};
use crate::gpu::shaders;
use crate::gpu::state::SimBuffers;
use crate::grid::GridStrategy;
use crate::stages::Tuning;

/// The hash stage's bindings: clearing, the counting sort's count, the atomic grid's slots.
pub const TABLES: &[Table] = &[
    Table {
        entries: &["clear_cells"],
        slots: &[
            slot(0, "params", Bind::Uniform),
            slot(2, "counts", Bind::ReadWrite),
            slot(6, "overflow", Bind::ReadWrite),
            slot(7, "block_totals", Bind::ReadWrite),
        ],
    },
    Table {
        entries: &["hash_count"],
        slots: &[
            slot(0, "params", Bind::Uniform),
            slot(1, "pos", Bind::Read),
            slot(2, "counts", Bind::ReadWrite),
            slot(4, "vel", Bind::ReadWrite),
            slot(7, "block_totals", Bind::ReadWrite),
        ],
    },
    Table {
        entries: &["hash_slots"],
        slots: &[
            slot(0, "params", Bind::Uniform),
            slot(1, "pos", Bind::Read),
            slot(2, "counts", Bind::ReadWrite),
            slot(5, "slots", Bind::ReadWrite),
            slot(6, "overflow", Bind::ReadWrite),
        ],
    },
];
const CLEAR: &Table = &TABLES[0];
const COUNT: &Table = &TABLES[1];
const SLOTS: &Table = &TABLES[2];

/// The hash stage: `clear_cells`, then `hash_count` (sort: also the scan's block totals) or
/// `hash_slots` (atomic).
pub struct Hash {
    clear: wgpu::ComputePipeline,
    count: wgpu::ComputePipeline,
    slots: wgpu::ComputePipeline,
    clear_bgl: wgpu::BindGroupLayout,
    count_bgl: wgpu::BindGroupLayout,
    slots_bgl: wgpu::BindGroupLayout,
}

/// Bind groups of the hash stage for one state.
pub struct HashBindings {
    clear: wgpu::BindGroup,
    build: wgpu::BindGroup,
}

impl Hash {
    /// Compiles the stage.
    pub fn new(device: &wgpu::Device, tuning: &Tuning) -> Self {
        let m = shaders::module(device, "hash", tuning.loop_bounds);
        let (clear_bgl, count_bgl, slots_bgl) = (CLEAR.layout(device), COUNT.layout(device), SLOTS.layout(device));
        Self {
            clear: resources::pipeline(device, &m, "clear_cells", &clear_bgl),
            count: resources::pipeline(device, &m, "hash_count", &count_bgl),
            slots: resources::pipeline(device, &m, "hash_slots", &slots_bgl),
            clear_bgl,
            count_bgl,
            slots_bgl,
        }
    }

    /// Bind groups for the state in `pos[p]`, `vel[p]` (the counting sort's ranks go into the
    /// velocities' w).
    pub fn bind(&self, device: &wgpu::Device, b: &SimBuffers, p: usize) -> HashBindings {
        let clear = CLEAR.bind(device, &self.clear_bgl, &[b.uniforms(), b.counts.bind(), b.overflow.bind(), b.block_totals().bind()]);
        let build = match b.grid.strategy {
            GridStrategy::Sort => COUNT.bind(
                device,
                &self.count_bgl,
                &[b.uniforms(), b.pos[p].bind(), b.counts.bind(), b.vel[p].bind(), b.block_totals().bind()],
            ),
            GridStrategy::Atomic => {
                SLOTS.bind(device, &self.slots_bgl, &[b.uniforms(), b.pos[p].bind(), b.counts.bind(), b.slots.bind(), b.overflow.bind()])
            }
        };
        HashBindings { clear, build }
    }

    /// Records clear + build. (The counting sort runs this only when the counts collide made
    /// for the next step are stale: after a load, a write or new uniforms.)
    pub fn encode(&self, pass: &mut wgpu::ComputePass, bg: &HashBindings, b: &SimBuffers) {
        pass.set_pipeline(&self.clear);
        pass.set_bind_group(0, &bg.clear, &[]);
        let (x, y) = resources::groups(b.grid.num_cells() as u64, 256);
        pass.dispatch_workgroups(x, y, 1);
        pass.set_pipeline(match b.grid.strategy {
            GridStrategy::Sort => &self.count,
            GridStrategy::Atomic => &self.slots,
        });
        pass.set_bind_group(0, &bg.build, &[]);
        let (x, y) = resources::groups(b.n as u64, 256);
        pass.dispatch_workgroups(x, y, 1);
    }
}
