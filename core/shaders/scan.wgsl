// Stage scan: exclusive prefix sum of the cell counts = each cell's start in sorted order (its end
// is the next cell's start). Reduce-then-scan with the reduction done by the hash: the stage that
// counts particles per cell also counts them per block of SCAN_BLOCK cells (block_totals). Each
// workgroup of scan_cells then scans one block and adds the total of the blocks before it, which
// it sums itself when there are at most FEW_BLOCKS blocks (the whole scan is one dispatch), or
// reads from an exclusive scan of the totals (scan_blocks + add_offsets, multi-level) when there
// are more.
// Rust: core/src/stages/scan.rs. CPU twin: core/src/cpu/scan.rs.

// Cells per thread, a pipeline constant: 4 (one SCAN_BLOCK per workgroup) in scan_blocks; 4, 8 or
// 16 in scan_cells, whose workgroups then scan 1, 2 or 4 consecutive blocks at once (more bytes
// in flight per round of barriers, fewer workgroups).
override SCAN_RUN: u32 = 4u;

// Up to this many blocks each workgroup sums the totals before its block itself (at most
// FEW_BLOCKS / WG loads per thread). Mirror: layout::FEW_BLOCKS (core/src/layout.rs).
const FEW_BLOCKS: u32 = 4096u;

@group(0) @binding(1) var<storage, read> scan_in: array<u32>;
@group(0) @binding(2) var<storage, read_write> scan_out: array<u32>;
@group(0) @binding(3) var<storage, read_write> block_sums: array<u32>;
// scan_cells: the per-block totals (few blocks) or their exclusive scan (many).
@group(0) @binding(4) var<storage, read> block_offsets: array<u32>;

// (sum of the totals before the block, thread's run) per thread, scanned.
var<workgroup> partial: array<vec2<u32>, WG>;

// Run `group` (WG * SCAN_RUN elements) of `scan_in` into `scan_out`, plus `offset_part` (each
// thread's share of the run's offset, summed over the workgroup). Returns the run's total.
fn scan_block(lid: u32, group: u32, offset_part: u32) -> u32 {
    let n = arrayLength(&scan_in);
    let base = group * WG * SCAN_RUN + lid * SCAN_RUN;
    // The thread's run: kept in registers when it is 4 long; a longer run is read again below
    // (a private array indexed in a loop may live in slow local memory).
    var v: array<u32, 4>;
    var run = 0u;
    for (var k = 0u; k < SCAN_RUN; k++) {
        let x = select(0u, scan_in[min(base + k, n - 1u)], base + k < n);
        if (SCAN_RUN == 4u) {
            v[k & 3u] = x;
        }
        run += x;
    }
    partial[lid] = vec2<u32>(offset_part, run);
    workgroupBarrier();
    // Hillis-Steele inclusive scan of the per-thread values.
    for (var off = 1u; off < WG; off <<= 1u) {
        let t = select(vec2<u32>(0u), partial[lid - min(off, lid)], lid >= off);
        workgroupBarrier();
        partial[lid] += t;
        workgroupBarrier();
    }
    var excl = partial[WG - 1u].x + partial[lid].y - run;
    for (var k = 0u; k < SCAN_RUN; k++) {
        if (base + k < n) {
            scan_out[base + k] = excl;
            if (SCAN_RUN == 4u) {
                excl += v[k & 3u];
            } else {
                excl += scan_in[base + k];
            }
        }
    }
    return partial[WG - 1u].y;
}

// The cell starts, absolute, in one pass over the counts.
@compute @workgroup_size(WG)
fn scan_cells(@builtin(local_invocation_index) lid: u32,
              @builtin(workgroup_id) wid: vec3<u32>,
              @builtin(num_workgroups) nwg: vec3<u32>) {
    scan_cells_group(lid, wid.x + wid.y * nwg.x);
}

// The same, and the step before's entity step (entities.wgsl) in the first workgroup, before the
// cells' (the scan touches nothing it does): one dispatch fewer a step on the sorted grid. First,
// because workgroups start in about the order of their index: as the last one the entity step,
// longer than a workgroup of the scan, began only as the scan's last wave did and outlasted it.
@compute @workgroup_size(WG)
fn scan_cells_entities(@builtin(local_invocation_index) lid: u32,
                       @builtin(workgroup_id) wid: vec3<u32>,
                       @builtin(num_workgroups) nwg: vec3<u32>) {
    let group = wid.x + wid.y * nwg.x;
    if (group == 0u) {
        step_entities(lid, WG);
        return;
    }
    scan_cells_group(lid, group - 1u);
}

// Workgroup `group` of scan_cells.
fn scan_cells_group(lid: u32, group: u32) {
    // The first block of the workgroup's run.
    let block = group * WG * SCAN_RUN / SCAN_BLOCK;
    let blocks = arrayLength(&block_offsets);
    var part = 0u;
    if (blocks <= FEW_BLOCKS) {
        // block_offsets holds the totals: sum those before this block.
        for (var k = lid; k < min(block, blocks); k += WG) {
            part += block_offsets[k];
        }
    } else if (lid == 0u && block < blocks) {
        part = block_offsets[block];
    }
    scan_block(lid, group, part);
}

// One level of the totals' scan: block-local scan, and each block's total into block_sums.
@compute @workgroup_size(WG)
fn scan_blocks(@builtin(local_invocation_index) lid: u32,
               @builtin(workgroup_id) wid: vec3<u32>,
               @builtin(num_workgroups) nwg: vec3<u32>) {
    let block = wid.x + wid.y * nwg.x;
    let total = scan_block(lid, block, 0u);
    if (lid == 0u && block < arrayLength(&block_sums)) {
        block_sums[block] = total;
    }
}

@group(0) @binding(5) var<storage, read_write> scan_data: array<u32>;

// Adds the scanned total of the blocks before each element's block.
@compute @workgroup_size(WG)
fn add_offsets(@builtin(global_invocation_id) gid: vec3<u32>,
               @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = flat_index(gid, nwg);
    if (i < arrayLength(&scan_data)) {
        scan_data[i] += block_offsets[i / SCAN_BLOCK];
    }
}
