/*!
Rust side of `shaders/reorder.wgsl`: the counting sort's scatter into cell order.
*/

use crate::gpu::resources::{self, slot, Bind, Table};
use crate::gpu::shaders;
use crate::gpu::state::SimBuffers;
use crate::stages::Tuning;

/// The reorder stage's bindings.
pub const TABLES: &[Table] = &[Table {
    entries: &["reorder"],
    slots: &[
        slot(0, "params", Bind::Uniform),
        slot(3, "cell_start", Bind::Read),
        slot(4, "pos_in", Bind::Read),
        slot(5, "vel_in", Bind::Read),
        slot(7, "pos_out", Bind::ReadWrite),
        slot(8, "vel_out", Bind::ReadWrite),
        slot(10, "counts", Bind::ReadWrite),
        slot(11, "block_totals", Bind::ReadWrite),
    ],
}];

/// The reorder stage.
pub struct Reorder {
    pipeline: wgpu::ComputePipeline,
    bgl: wgpu::BindGroupLayout,
}

impl Reorder {
    /// Compiles the stage.
    pub fn new(device: &wgpu::Device, tuning: &Tuning) -> Self {
        let m = shaders::module(device, "reorder", tuning.loop_bounds);
        let bgl = TABLES[0].layout(device);
        Self { pipeline: resources::pipeline(device, &m, "reorder", &bgl), bgl }
    }

    /// Bind group scattering state `i` (`pos[i]`, `vel[i]`) into state `1-i`.
    pub fn bind(&self, device: &wgpu::Device, b: &SimBuffers, i: usize) -> wgpu::BindGroup {
        TABLES[0].bind(
            device,
            &self.bgl,
            &[
                b.uniforms(),
                b.starts.bind(),
                b.pos[i].bind(),
                b.vel[i].bind(),
                b.pos[1 - i].bind(),
                b.vel[1 - i].bind(),
                b.counts.bind(),
                b.block_totals().bind(),
            ],
        )
    }

    /// Records the dispatch: a thread per particle, and at least one per block total (it
    /// zeroes them).
    pub fn encode(&self, pass: &mut wgpu::ComputePass, bg: &wgpu::BindGroup, b: &SimBuffers) {
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, bg, &[]);
        let (x, y) = resources::groups((b.n as u64).max(b.block_totals().len), 256);
        pass.dispatch_workgroups(x, y, 1);
    }
}
