/*!
Rust side of `shaders/integrate.wgsl`.
*/

use crate::gpu::buffer::{self, Bind};
use crate::gpu::buffers::SimBuffers;
use crate::gpu::shaders;

/// The integrate stage.
pub struct Integrate {
    pipeline: wgpu::ComputePipeline,
    bgl: wgpu::BindGroupLayout,
}

impl Integrate {
    /// Compiles the stage.
    pub fn new(device: &wgpu::Device) -> Self {
        let m = shaders::module(device, "integrate");
        let bgl = buffer::layout(device, "integrate", &[(0, Bind::Uniform), (1, Bind::ReadWrite), (2, Bind::ReadWrite)]);
        Self { pipeline: buffer::pipeline(device, &m, "integrate", &bgl), bgl }
    }

    /// Bind group for state `(p, v)`.
    pub fn bind(&self, device: &wgpu::Device, b: &SimBuffers, p: usize, v: usize) -> wgpu::BindGroup {
        buffer::bind_group(device, "integrate", &self.bgl, &[(0, b.uniforms()), (1, b.pos[p].bind()), (2, b.vel[v].bind())])
    }

    /// Records the dispatch over `n` particles.
    pub fn encode(&self, pass: &mut wgpu::ComputePass, bg: &wgpu::BindGroup, n: u32) {
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, bg, &[]);
        let (x, y) = buffer::groups(n as u64, 256);
        pass.dispatch_workgroups(x, y, 1);
    }
}
