// Stage scan: exclusive prefix sum of the cell counts = each cell's start in sorted order (its end
// is the next cell's start). Reduce-then-scan with the reduction done by the hash: the stage that
// counts particles per cell also counts them per block of SCAN_BLOCK cells (block_totals). Each
// workgroup of scan_cells then scans one block and adds the total of the blocks before it, which
// it sums itself when there are at most FEW_BLOCKS blocks (the whole scan is one dispatch), or
// reads from an exclusive scan of the totals (scan_blocks + add_offsets, multi-level) when there
// are more.
// Rust: src/stages/scan.rs. CPU twin: src/cpu/scan.rs.

// Cells per thread, a pipeline constant: 4 (one SCAN_BLOCK per workgroup) in scan_blocks; 4, 8 or
// 16 in scan_cells, whose workgroups then scan 1, 2 or 4 consecutive blocks at once (more bytes
// in flight per round of barriers, fewer workgroups).
override SCAN_RUN: u32 = 4u;

// Up to this many blocks each workgroup sums the totals before its block itself (at most
// FEW_BLOCKS / WG loads per thread). Mirror: stages::scan::FEW_BLOCKS.
const FEW_BLOCKS: u32 = 4096u;

@group(0) @binding(1) var<storage, read> scan_in: array<u32>;
@group(0) @binding(2) var<storage, read_write> scan_out: array<u32>;
@group(0) @binding(3) var<storage, read_write> block_sums: array<u32>;
// scan_cells: the per-block totals (few blocks) or their exclusive scan (many).
@group(0) @binding(4) var<storage, read> block_offsets: array<u32>;

// (sum of the totals before the block, thread's run) per thread, scanned.
var<workgroup> partial: array<vec2<u32>, WG>;

// The most cells per thread (SCAN_RUN's largest value).
const MAX_RUN: u32 = 16u;

// The thread's run of `group` (WG * SCAN_RUN elements of `scan_in`), zero past the end. Kept in
// registers: every loop over it has a fixed trip count, which the driver unrolls (without
// naga's loop counter, the default; BENCHMARKS.md, ninth round).
fn load_run(lid: u32, group: u32, v: ptr<function, array<u32, MAX_RUN>>) {
    let n = arrayLength(&scan_in);
    let base = group * WG * SCAN_RUN + lid * SCAN_RUN;
    for (var k = 0u; k < SCAN_RUN; k++) {
        (*v)[k] = select(0u, scan_in[min(base + k, n - 1u)], base + k < n);
    }
}

// Scans the runs `v` of `group` into `scan_out`, plus `offset_part` (each thread's share of the
// group's offset, summed over the workgroup). Returns the group's total.
fn scan_block(lid: u32, group: u32, offset_part: u32, v: ptr<function, array<u32, MAX_RUN>>) -> u32 {
    let n = arrayLength(&scan_in);
    let base = group * WG * SCAN_RUN + lid * SCAN_RUN;
    var run = 0u;
    for (var k = 0u; k < SCAN_RUN; k++) {
        run += (*v)[k];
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
        }
        excl += (*v)[k];
    }
    return partial[WG - 1u].y;
}

// The cell starts, absolute, in one pass over the counts.
@compute @workgroup_size(WG)
fn scan_cells(@builtin(local_invocation_index) lid: u32,
              @builtin(workgroup_id) wid: vec3<u32>,
              @builtin(num_workgroups) nwg: vec3<u32>) {
    let group = wid.x + wid.y * nwg.x;
    // The counts first: their loads are in flight while the offset is summed.
    var v: array<u32, MAX_RUN>;
    load_run(lid, group, &v);
    // The first block of the workgroup's run.
    let block = group * WG * SCAN_RUN / SCAN_BLOCK;
    let blocks = arrayLength(&block_offsets);
    var part = 0u;
    if (blocks <= FEW_BLOCKS) {
        // block_offsets holds the totals: sum those before this block (a fixed number of
        // rounds, unrolled, every load independent).
        let before = min(block, blocks);
        for (var r = 0u; r < FEW_BLOCKS / WG; r++) {
            let k = lid + r * WG;
            if (k < before) {
                part += block_offsets[k];
            }
        }
    } else if (lid == 0u && block < blocks) {
        part = block_offsets[block];
    }
    scan_block(lid, group, part, &v);
}

// One level of the totals' scan: block-local scan, and each block's total into block_sums.
@compute @workgroup_size(WG)
fn scan_blocks(@builtin(local_invocation_index) lid: u32,
               @builtin(workgroup_id) wid: vec3<u32>,
               @builtin(num_workgroups) nwg: vec3<u32>) {
    let block = wid.x + wid.y * nwg.x;
    var v: array<u32, MAX_RUN>;
    load_run(lid, block, &v);
    let total = scan_block(lid, block, 0u, &v);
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
