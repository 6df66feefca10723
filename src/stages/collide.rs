/*!
Rust side of `shaders/collide.wgsl`: contacts on the sorted grid or the atomic slots, then the
Euler step (integrate is fused into collide).
*/

use crate::gpu::buffer::{self, Bind};
use crate::gpu::buffers::SimBuffers;
use crate::gpu::shaders;
use crate::grid::GridStrategy;

/// Threads per workgroup of collide (`WG_COLLIDE` in `shaders/collide.wgsl`).
pub const WG_COLLIDE: u64 = 64;

/// Particles per workgroup of `collide_sorted_split` (`SPLIT_PARTICLES`, 3 threads each).
pub const SPLIT_PARTICLES: u64 = 64;

/// Counts up to this use the split collide by default (measured in BENCHMARKS.md).
pub const SPLIT_MAX_PARTICLES: u32 = 1 << 18;

/// The collide stage.
pub struct Collide {
    sorted: wgpu::ComputePipeline,
    sorted_split: wgpu::ComputePipeline,
    slots: wgpu::ComputePipeline,
    sorted_bgl: wgpu::BindGroupLayout,
    slots_bgl: wgpu::BindGroupLayout,
}

impl Collide {
    /// Compiles the stage.
    pub fn new(device: &wgpu::Device) -> Self {
        let m = shaders::module(device, "collide");
        let sorted_bgl = buffer::layout(
            device,
            "collide_sorted",
            &[
                (0, Bind::Uniform),
                (1, Bind::Read),
                (2, Bind::Read),
                (4, Bind::Read),
                (6, Bind::ReadWrite),
                (7, Bind::ReadWrite),
                (8, Bind::ReadWrite),
                (9, Bind::ReadWrite),
                (10, Bind::ReadWrite),
                (11, Bind::Read),
            ],
        );
        let slots_bgl = buffer::layout(
            device,
            "collide_slots",
            &[
                (0, Bind::Uniform),
                (1, Bind::Read),
                (2, Bind::Read),
                (3, Bind::Read),
                (5, Bind::Read),
                (6, Bind::ReadWrite),
                (7, Bind::ReadWrite),
            ],
        );
        Self {
            sorted: buffer::pipeline(device, &m, "collide_sorted", &sorted_bgl),
            sorted_split: buffer::pipeline(device, &m, "collide_sorted_split", &sorted_bgl),
            slots: buffer::pipeline(device, &m, "collide_slots", &slots_bgl),
            sorted_bgl,
            slots_bgl,
        }
    }

    /// Bind group reading `pos[p]`, `vel[v]` and writing `pos[1-p]`, `vel[1-v]`.
    pub fn bind(&self, device: &wgpu::Device, b: &SimBuffers, p: usize, v: usize) -> wgpu::BindGroup {
        match b.grid.strategy {
            GridStrategy::Sort => buffer::bind_group(
                device,
                "collide_sorted",
                &self.sorted_bgl,
                &[
                    (0, b.uniforms()),
                    (1, b.pos[p].bind()),
                    (2, b.vel[v].bind()),
                    (4, b.starts.bind()),
                    (6, b.pos[1 - p].bind()),
                    (7, b.vel[1 - v].bind()),
                    (8, b.counts.bind()),
                    (9, b.hashes.bind()),
                    (10, b.ranks.bind()),
                    (11, b.scan_levels[0].scanned.bind()),
                ],
            ),
            GridStrategy::Atomic => buffer::bind_group(
                device,
                "collide_slots",
                &self.slots_bgl,
                &[
                    (0, b.uniforms()),
                    (1, b.pos[p].bind()),
                    (2, b.vel[v].bind()),
                    (3, b.counts.bind()),
                    (5, b.slots.bind()),
                    (6, b.pos[1 - p].bind()),
                    (7, b.vel[1 - v].bind()),
                ],
            ),
        }
    }

    /// Records the dispatch; `split` picks three threads per particle (sorted grid only).
    pub fn encode(&self, pass: &mut wgpu::ComputePass, bg: &wgpu::BindGroup, b: &SimBuffers, split: bool) {
        pass.set_bind_group(0, bg, &[]);
        let (x, y) = match b.grid.strategy {
            GridStrategy::Sort if split => {
                pass.set_pipeline(&self.sorted_split);
                buffer::groups(b.n as u64, SPLIT_PARTICLES)
            }
            GridStrategy::Sort => {
                pass.set_pipeline(&self.sorted);
                buffer::groups(b.n as u64, WG_COLLIDE)
            }
            GridStrategy::Atomic => {
                pass.set_pipeline(&self.slots);
                buffer::groups(b.n as u64, WG_COLLIDE)
            }
        };
        pass.dispatch_workgroups(x, y, 1);
    }
}
