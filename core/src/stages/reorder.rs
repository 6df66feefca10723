/*!
Rust side of `shaders/reorder.wgsl`: the counting sort's scatter into cell order.
*/

use crate::gpu::resources::{self, Bind};
use crate::gpu::shaders;
use crate::gpu::state::SimBuffers;
use crate::stages::Tuning;

/// The reorder stage.
pub struct Reorder {
    pipeline: wgpu::ComputePipeline,
    bgl: wgpu::BindGroupLayout,
}

impl Reorder {
    /// Compiles the stage.
    pub fn new(device: &wgpu::Device, tuning: &Tuning) -> Self {
        let m = shaders::module(device, "reorder", tuning.loop_bounds);
        let mut entries = vec![(0, Bind::Uniform)];
        entries.extend([3, 4, 5].map(|i| (i, Bind::Read)));
        entries.extend([7, 8, 10, 11].map(|i| (i, Bind::ReadWrite)));
        let bgl = resources::layout(device, "reorder", &entries);
        Self { pipeline: resources::pipeline(device, &m, "reorder", &bgl), bgl }
    }

    /// Bind group scattering state `i` (`pos[i]`, `vel[i]`) into state `1-i`.
    pub fn bind(&self, device: &wgpu::Device, b: &SimBuffers, i: usize) -> wgpu::BindGroup {
        resources::bind_group(
            device,
            "reorder",
            &self.bgl,
            &[
                (0, b.uniforms()),
                (3, b.starts.bind()),
                (4, b.pos[i].bind()),
                (5, b.vel[i].bind()),
                (7, b.pos[1 - i].bind()),
                (8, b.vel[1 - i].bind()),
                (10, b.counts.bind()),
                (11, b.block_totals().bind()),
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
