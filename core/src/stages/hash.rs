/*!
Rust side of `shaders/hash.wgsl`: clearing the cells, and the two grid builds.
*/

use crate::gpu::resources::{self, Bind};
use crate::gpu::shaders;
use crate::gpu::state::SimBuffers;
use crate::grid::GridStrategy;
use crate::stages::Tuning;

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
        let clear_bgl = resources::layout(
            device,
            "clear_cells",
            &[(0, Bind::Uniform), (2, Bind::ReadWrite), (6, Bind::ReadWrite), (7, Bind::ReadWrite)],
        );
        let count_bgl = resources::layout(
            device,
            "hash_count",
            &[(0, Bind::Uniform), (1, Bind::Read), (2, Bind::ReadWrite), (4, Bind::ReadWrite), (7, Bind::ReadWrite)],
        );
        let slots_bgl = resources::layout(
            device,
            "hash_slots",
            &[(0, Bind::Uniform), (1, Bind::Read), (2, Bind::ReadWrite), (5, Bind::ReadWrite), (6, Bind::ReadWrite)],
        );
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
        let clear = resources::bind_group(
            device,
            "clear_cells",
            &self.clear_bgl,
            &[(0, b.uniforms()), (2, b.counts.bind()), (6, b.overflow.bind()), (7, b.block_totals().bind())],
        );
        let build = match b.grid.strategy {
            GridStrategy::Sort => resources::bind_group(
                device,
                "hash_count",
                &self.count_bgl,
                &[(0, b.uniforms()), (1, b.pos[p].bind()), (2, b.counts.bind()), (4, b.vel[p].bind()), (7, b.block_totals().bind())],
            ),
            GridStrategy::Atomic => resources::bind_group(
                device,
                "hash_slots",
                &self.slots_bgl,
                &[(0, b.uniforms()), (1, b.pos[p].bind()), (2, b.counts.bind()), (5, b.slots.bind()), (6, b.overflow.bind())],
            ),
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
