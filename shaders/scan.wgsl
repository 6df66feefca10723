// Stage scan: exclusive prefix sum of the cell counts = each cell's start in sorted order (its end
// is the next cell's start), in one dispatch. Reduce-then-scan with the reduction done by the
// hash: the stage that counts particles per cell also counts them per block of SCAN_BLOCK cells
// and per super-block of SUPER_BLOCK blocks (the totals array: the blocks', then the
// super-blocks'). Each workgroup scans one block (or SCAN_RUN / 4 consecutive ones) and adds the
// particles before it: the super-blocks before its own plus the blocks before it in its own,
// which it sums itself (at most a few loads per thread for up to 2^30 cells).
// Rust: src/stages/scan.rs. CPU twin: src/cpu/scan.rs.

// Cells per thread, a pipeline constant: 4, 8 or 16, so a workgroup scans 1, 2 or 4 consecutive
// blocks at once (more bytes in flight per round of barriers, fewer workgroups).
override SCAN_RUN: u32 = 4u;

@group(0) @binding(1) var<storage, read> scan_in: array<u32>;
@group(0) @binding(2) var<storage, read_write> scan_out: array<u32>;
// The particles per block, then per super-block (see above).
@group(0) @binding(4) var<storage, read> totals: array<u32>;

// (sum of the totals before the block, thread's run) per thread, scanned.
var<workgroup> partial: array<vec2<u32>, WG>;

// Run `group` (WG * SCAN_RUN elements) of `scan_in` into `scan_out`, plus `offset_part` (each
// thread's share of the run's offset, summed over the workgroup).
fn scan_block(lid: u32, group: u32, offset_part: u32) {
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
}

// The cell starts, absolute, in one pass over the counts.
@compute @workgroup_size(WG)
fn scan_cells(@builtin(local_invocation_index) lid: u32,
              @builtin(workgroup_id) wid: vec3<u32>,
              @builtin(num_workgroups) nwg: vec3<u32>) {
    let group = wid.x + wid.y * nwg.x;
    // The first block of the workgroup's run, and the blocks (the totals' first part).
    let block = group * WG * SCAN_RUN / SCAN_BLOCK;
    let blocks = arrayLength(&scan_in) / SCAN_BLOCK;
    let first = block - block % SUPER_BLOCK;
    var part = 0u;
    for (var k = lid; k < block / SUPER_BLOCK; k += WG) {
        part += totals[blocks + k];
    }
    for (var k = first + lid; k < block; k += WG) {
        part += totals[k];
    }
    scan_block(lid, group, part);
}
