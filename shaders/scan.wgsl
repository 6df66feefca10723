// Stage scan: exclusive prefix sum of the cell counts = each cell's start in sorted order
// (its end is the next cell's start). Multi-level: each workgroup scans a block of SCAN_BLOCK
// (= WG * SCAN_PER_THREAD) elements and writes the block's total; the totals are scanned the same
// way and added back, except into the bottom level: its consumers (reorder, collide) add the
// block's offset themselves, which saves a pass over every cell.
// Rust: src/stages/scan.rs. CPU twin: src/cpu/scan.rs.

const SCAN_PER_THREAD: u32 = 4u;

@group(0) @binding(1) var<storage, read> scan_in: array<u32>;
@group(0) @binding(2) var<storage, read_write> scan_out: array<u32>;
@group(0) @binding(3) var<storage, read_write> block_sums: array<u32>;

var<workgroup> partial: array<u32, WG>;

@compute @workgroup_size(WG)
fn scan_blocks(@builtin(local_invocation_index) lid: u32,
               @builtin(workgroup_id) wid: vec3<u32>,
               @builtin(num_workgroups) nwg: vec3<u32>) {
    let n = arrayLength(&scan_in);
    let block = wid.x + wid.y * nwg.x;
    let base = block * SCAN_BLOCK + lid * SCAN_PER_THREAD;
    var v: array<u32, 4>;
    var run = 0u;
    for (var k = 0u; k < SCAN_PER_THREAD; k++) {
        let x = select(0u, scan_in[min(base + k, n - 1u)], base + k < n);
        v[k] = run;
        run += x;
    }
    partial[lid] = run;
    workgroupBarrier();
    // Hillis-Steele inclusive scan of the per-thread totals.
    for (var off = 1u; off < WG; off <<= 1u) {
        let t = select(0u, partial[lid - min(off, lid)], lid >= off);
        workgroupBarrier();
        partial[lid] += t;
        workgroupBarrier();
    }
    let excl = partial[lid] - run;
    for (var k = 0u; k < SCAN_PER_THREAD; k++) {
        if (base + k < n) {
            scan_out[base + k] = excl + v[k];
        }
    }
    if (lid == WG - 1u && block < arrayLength(&block_sums)) {
        block_sums[block] = partial[lid];
    }
}

@group(0) @binding(4) var<storage, read> block_offsets: array<u32>;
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
