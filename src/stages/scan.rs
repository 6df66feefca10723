/*!
Rust side of `shaders/scan.wgsl`: the exclusive scan of the cell counts into absolute cell starts,
one `scan_cells` dispatch. The hash stage has counted the particles per block of cells and per
super-block (`SimBuffers::totals`); each workgroup sums those before its block itself.
*/

use crate::gpu::buffer::{self, Bind};
use crate::gpu::buffers::SimBuffers;
use crate::gpu::shaders;
use crate::stages::Tuning;

/// Cells per thread of `scan_cells` on a GPU (measured in BENCHMARKS.md: 8 and 16 were slower on
/// the H100).
pub const SCAN_RUN: u32 = 4;

/// Cells per thread of `scan_cells` on a software adapter, where the scan's cost is its rounds of
/// workgroup barriers (lavapipe: 7.1 → 3.0–3.8 ms per scan at 16,384 and 65,536 particles).
pub const CPU_SCAN_RUN: u32 = 16;

/// Threads per workgroup of the scan (`WG` in `common.wgsl`).
const WG: u64 = 256;

/// The scan stage.
pub struct Scan {
    cells: wgpu::ComputePipeline,
    bgl: wgpu::BindGroupLayout,
    /// Cells per thread of `scan_cells`.
    run: u32,
}

/// The bind group of `scan_cells` and the number of cells it scans.
pub struct ScanBindings {
    group: wgpu::BindGroup,
    cells: u64,
}

impl Scan {
    /// Compiles the stage with `tuning`'s loop counter choice and
    /// [`crate::stages::Tuning::scan_run`] cells per thread (4, 8 or 16; unset: [`SCAN_RUN`]).
    pub fn new(device: &wgpu::Device, tuning: &Tuning) -> Self {
        let run = tuning.scan_run.unwrap_or(SCAN_RUN);
        let m = shaders::module(device, "scan", tuning.loop_bounds);
        let bgl = buffer::layout(device, "scan_cells", &[(1, Bind::Read), (2, Bind::ReadWrite), (4, Bind::Read)]);
        Self { cells: buffer::pipeline_with(device, &m, "scan_cells", &bgl, &[("SCAN_RUN", run as f64)]), bgl, run }
    }

    /// The bind group scanning `b.counts` into `b.starts` (the sentinel `starts[cells]` is left
    /// alone) with the totals in `b.totals`.
    pub fn bind(&self, device: &wgpu::Device, b: &SimBuffers) -> ScanBindings {
        let cells = b.counts.len;
        let group = buffer::bind_group(
            device,
            "scan_cells",
            &self.bgl,
            &[(1, b.counts.bind()), (2, b.starts.bind_len(cells)), (4, b.totals.bind())],
        );
        ScanBindings { group, cells }
    }

    /// Records the dispatch.
    pub fn encode(&self, pass: &mut wgpu::ComputePass, bg: &ScanBindings) {
        pass.set_pipeline(&self.cells);
        pass.set_bind_group(0, &bg.group, &[]);
        let (x, y) = buffer::groups(bg.cells, WG * self.run as u64);
        pass.dispatch_workgroups(x, y, 1);
    }
}
