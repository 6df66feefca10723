/*!
Rust side of `shaders/scan.wgsl`: the exclusive scan of the cell counts into absolute cell starts.
The hash stage has counted the particles per block of cells (`SimBuffers::block_totals`); with at
most [`crate::layout::FEW_BLOCKS`] blocks the scan is the one `scan_cells` dispatch, with more the totals are
scanned first (multi-level `scan_blocks` up, `add_offsets` down). On the sorted grid the cells'
pass also runs the step before's entity step (`scan_cells_entities`, `StepPipeline::encode_steps`).
*/

use crate::gpu::resources::{self, slot, Bind, GpuVec, Slot, Table};
use crate::gpu::shaders;
use crate::gpu::state::SimBuffers;
use crate::layout::{FEW_BLOCKS, SCAN_BLOCK};
use crate::stages::{entities, Tuning};

/// Cells per thread of `scan_cells` on a GPU (measured in BENCHMARKS.md: 8 and 16 were slower on
/// the H100).
pub const SCAN_RUN: u32 = 4;

/// Cells per thread of `scan_cells` on a software adapter, where the scan's cost is its rounds of
/// workgroup barriers (lavapipe: 7.1 → 3.0–3.8 ms per scan at 16,384 and 65,536 particles).
pub const CPU_SCAN_RUN: u32 = 16;

/// Threads per workgroup of every scan pass (`WG` in `common.wgsl`).
const WG: u64 = 256;

/// The scan stage.
pub struct Scan {
    cells: wgpu::ComputePipeline,
    cells_entities: wgpu::ComputePipeline,
    blocks: wgpu::ComputePipeline,
    add: wgpu::ComputePipeline,
    cells_bgl: wgpu::BindGroupLayout,
    cells_entities_bgl: wgpu::BindGroupLayout,
    blocks_bgl: wgpu::BindGroupLayout,
    add_bgl: wgpu::BindGroupLayout,
    /// Cells per thread of `scan_cells`.
    run: u32,
}

/// Bind groups of every pass.
pub struct ScanBindings {
    /// (bind group, elements) of each `scan_blocks` pass over the totals, bottom up.
    up: Vec<(wgpu::BindGroup, u64)>,
    /// (bind group, elements) of each `add_offsets` pass, top down.
    down: Vec<(wgpu::BindGroup, u64)>,
    /// (bind group, cells) of `scan_cells`.
    cells: (wgpu::BindGroup, u64),
    /// Of `scan_cells_entities`.
    cells_entities: wgpu::BindGroup,
}

/// The scan's bindings: the cells' pass, the block totals' levels up, their offsets down.
pub const TABLES: &[Table] = &[
    Table { entries: &["scan_cells"], slots: &CELLS_SLOTS },
    Table {
        entries: &["scan_blocks"],
        slots: &[slot(1, "scan_in", Bind::Read), slot(2, "scan_out", Bind::ReadWrite), slot(3, "block_sums", Bind::ReadWrite)],
    },
    Table { entries: &["add_offsets"], slots: &[slot(4, "block_offsets", Bind::Read), slot(5, "scan_data", Bind::ReadWrite)] },
    // The cells' pass with the entities' step: the cells' slots, then the entity stage's.
    Table { entries: &["scan_cells_entities"], slots: &resources::joined::<3, 9, 12>(CELLS_SLOTS, entities::SLOTS) },
];
/// The cells' pass's slots.
const CELLS_SLOTS: [Slot; 3] = [slot(1, "scan_in", Bind::Read), slot(2, "scan_out", Bind::ReadWrite), slot(4, "block_offsets", Bind::Read)];
const CELLS: &Table = &TABLES[0];
const BLOCKS: &Table = &TABLES[1];
const ADD: &Table = &TABLES[2];
const CELLS_ENTITIES: &Table = &TABLES[3];

impl Scan {
    /// Compiles the stage with `tuning`'s loop counter choice; `scan_cells` with
    /// [`crate::stages::Tuning::scan_run`] cells per thread (4, 8 or 16; unset: [`SCAN_RUN`]).
    pub fn new(device: &wgpu::Device, tuning: &Tuning) -> Self {
        let run = tuning.scan_run.unwrap_or(SCAN_RUN);
        let m = shaders::module(device, "scan", tuning.loop_bounds);
        let (cells_bgl, blocks_bgl, add_bgl) = (CELLS.layout(device), BLOCKS.layout(device), ADD.layout(device));
        let cells_entities_bgl = CELLS_ENTITIES.layout(device);
        let constants = [("SCAN_RUN", run as f64)];
        Self {
            cells: resources::pipeline_with(device, &m, "scan_cells", &cells_bgl, &constants),
            cells_entities: resources::pipeline_with(device, &m, "scan_cells_entities", &cells_entities_bgl, &constants),
            cells_entities_bgl,
            run,
            blocks: resources::pipeline(device, &m, "scan_blocks", &blocks_bgl),
            add: resources::pipeline(device, &m, "add_offsets", &add_bgl),
            cells_bgl,
            blocks_bgl,
            add_bgl,
        }
    }

    /// Bind groups scanning `b.counts` into `b.starts` (the sentinel `starts[cells]` is left
    /// alone), with the block totals in `b.scan_levels[0].sums`.
    pub fn bind(&self, device: &wgpu::Device, b: &SimBuffers) -> ScanBindings {
        let (mut up, mut down) = (Vec::new(), Vec::new());
        let levels = &b.scan_levels;
        let blocks = levels[0].sums.len;
        // Few blocks: scan_cells sums the totals itself; many: it reads their scan.
        let offsets = if blocks <= FEW_BLOCKS { &levels[0].sums } else { &levels[0].scanned };
        if blocks > FEW_BLOCKS {
            let (mut src, mut dst): (&GpuVec<u32>, &GpuVec<u32>) = (&levels[0].sums, &levels[0].scanned);
            for level in &levels[1..] {
                let n = src.len;
                up.push((BLOCKS.bind(device, &self.blocks_bgl, &[src.bind(), dst.bind(), level.sums.bind()]), n));
                if level.sums.len <= 1 {
                    break;
                }
                down.push((ADD.bind(device, &self.add_bgl, &[level.scanned.bind(), dst.bind()]), n));
                src = &level.sums;
                dst = &level.scanned;
            }
            down.reverse();
        }
        let cells = b.counts.len;
        let scan = [b.counts.bind(), b.starts.bind_len(cells), offsets.bind()];
        let bg = CELLS.bind(device, &self.cells_bgl, &scan);
        let with: Vec<_> = scan.into_iter().chain(entities::resources(b)).collect();
        let cells_entities = CELLS_ENTITIES.bind(device, &self.cells_entities_bgl, &with);
        ScanBindings { up, down, cells: (bg, cells), cells_entities }
    }

    /// Records every pass; with `entities`, the last one also runs the entities' step (of the
    /// step before) in one more workgroup.
    pub fn encode(&self, pass: &mut wgpu::ComputePass, bg: &ScanBindings, entities: bool) {
        pass.set_pipeline(&self.blocks);
        for (g, len) in &bg.up {
            pass.set_bind_group(0, g, &[]);
            let (x, y) = resources::groups(*len, SCAN_BLOCK);
            pass.dispatch_workgroups(x, y, 1);
        }
        pass.set_pipeline(&self.add);
        for (g, len) in &bg.down {
            pass.set_bind_group(0, g, &[]);
            let (x, y) = resources::groups(*len, WG);
            pass.dispatch_workgroups(x, y, 1);
        }
        let groups = bg.cells.1.div_ceil(WG * self.run as u64);
        if entities {
            pass.set_pipeline(&self.cells_entities);
            pass.set_bind_group(0, &bg.cells_entities, &[]);
        } else {
            pass.set_pipeline(&self.cells);
            pass.set_bind_group(0, &bg.cells.0, &[]);
        }
        let (x, y) = resources::groups(groups + entities as u64, 1);
        pass.dispatch_workgroups(x, y, 1);
    }
}
