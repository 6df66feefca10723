/*!
Rust side of `shaders/scan.wgsl`: the multi-level exclusive scan of the cell counts into the
cell starts. The bottom level is left block-local: the start of cell `h` is
`starts[h] + scan_levels[0].scanned[h / SCAN_BLOCK]`.
*/

use crate::gpu::buffer::{self, Bind, GpuVec};
use crate::gpu::buffers::{SimBuffers, SCAN_BLOCK};
use crate::gpu::shaders;

/// The scan stage.
pub struct Scan {
    blocks: wgpu::ComputePipeline,
    add: wgpu::ComputePipeline,
    blocks_bgl: wgpu::BindGroupLayout,
    add_bgl: wgpu::BindGroupLayout,
}

/// Bind groups of every level, bottom first.
pub struct ScanBindings {
    /// (bind group, elements) of each `scan_blocks` pass, bottom up.
    up: Vec<(wgpu::BindGroup, u64)>,
    /// (bind group, elements) of each `add_offsets` pass, top down.
    down: Vec<(wgpu::BindGroup, u64)>,
}

impl Scan {
    /// Compiles the stage.
    pub fn new(device: &wgpu::Device) -> Self {
        let m = shaders::module(device, "scan");
        let blocks_bgl = buffer::layout(device, "scan_blocks", &[(1, Bind::Read), (2, Bind::ReadWrite), (3, Bind::ReadWrite)]);
        let add_bgl = buffer::layout(device, "add_offsets", &[(4, Bind::Read), (5, Bind::ReadWrite)]);
        Self {
            blocks: buffer::pipeline(device, &m, "scan_blocks", &blocks_bgl),
            add: buffer::pipeline(device, &m, "add_offsets", &add_bgl),
            blocks_bgl,
            add_bgl,
        }
    }

    /// Bind groups scanning `input` into `output` (as many elements as `input` has).
    pub fn bind_arrays(&self, device: &wgpu::Device, input: &GpuVec<u32>, output: &GpuVec<u32>, b: &SimBuffers) -> ScanBindings {
        let mut up = Vec::new();
        let mut down = Vec::new();
        let (mut src, mut dst) = (input, output);
        for level in &b.scan_levels {
            // `output` may be longer than `input` (the starts' sentinel): bind as many as `input`.
            let n = src.len;
            up.push((
                buffer::bind_group(
                    device,
                    "scan_blocks",
                    &self.blocks_bgl,
                    &[(1, src.bind()), (2, dst.bind_len(n)), (3, level.sums.bind())],
                ),
                n,
            ));
            if level.sums.len <= 1 {
                break;
            }
            // The bottom level keeps block-local starts (its consumers add the offsets).
            if !std::ptr::eq(dst, output) {
                down.push((
                    buffer::bind_group(device, "add_offsets", &self.add_bgl, &[(4, level.scanned.bind()), (5, dst.bind_len(n))]),
                    n,
                ));
            }
            src = &level.sums;
            dst = &level.scanned;
        }
        down.reverse();
        ScanBindings { up, down }
    }

    /// Bind groups for counts -> starts (the sentinel `starts[cells]` is left alone).
    pub fn bind(&self, device: &wgpu::Device, b: &SimBuffers) -> ScanBindings {
        self.bind_arrays(device, &b.counts, &b.starts, b)
    }

    /// Records every level.
    pub fn encode(&self, pass: &mut wgpu::ComputePass, bg: &ScanBindings) {
        pass.set_pipeline(&self.blocks);
        for (g, len) in &bg.up {
            pass.set_bind_group(0, g, &[]);
            let (x, y) = buffer::groups(*len, SCAN_BLOCK);
            pass.dispatch_workgroups(x, y, 1);
        }
        pass.set_pipeline(&self.add);
        for (g, len) in &bg.down {
            pass.set_bind_group(0, g, &[]);
            let (x, y) = buffer::groups(*len, 256);
            pass.dispatch_workgroups(x, y, 1);
        }
    }
}
