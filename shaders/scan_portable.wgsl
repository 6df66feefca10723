// The scan's workgroup-wide step without subgroup operations: Hillis-Steele over workgroup memory
// (8 rounds of two barriers for 256 threads). Same contract as scan_subgroup.wgsl; the Rust side
// (src/stages/scan.rs) puts one of the two before scan.wgsl.

// An invocation of the scan passes.
struct Invocation {
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
}

// The invocation's place in the order of the workgroup's scan (0..WG).
fn scan_rank(inv: Invocation) -> u32 {
    return inv.lid;
}

var<workgroup> partial: array<vec2<u32>, WG>;

// Inclusive scan of x over the workgroup in scan_rank order, and the workgroup's total.
fn group_scan(inv: Invocation, x: vec2<u32>) -> GroupScan {
    let lid = inv.lid;
    partial[lid] = x;
    workgroupBarrier();
    for (var off = 1u; off < WG; off <<= 1u) {
        let t = select(vec2<u32>(0u), partial[lid - min(off, lid)], lid >= off);
        workgroupBarrier();
        partial[lid] += t;
        workgroupBarrier();
    }
    return GroupScan(partial[lid], partial[WG - 1u]);
}
