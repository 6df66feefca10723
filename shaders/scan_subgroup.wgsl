// The scan's workgroup-wide step with subgroup operations (where the device has them): each subgroup scans its lanes in registers, its last lane
// publishes the subgroup's total, and after one barrier each invocation adds the totals of the
// subgroups before its own. Same contract as scan_portable.wgsl.

struct Invocation {
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(subgroup_id) sg: u32,
    @builtin(num_subgroups) sgs: u32,
    @builtin(subgroup_invocation_id) lane: u32,
    @builtin(subgroup_size) lanes: u32,
}

// Subgroup by subgroup, lane by lane (the subgroups of a 256-thread workgroup are full: their
// sizes are powers of two).
fn scan_rank(inv: Invocation) -> u32 {
    return inv.sg * inv.lanes + inv.lane;
}

var<workgroup> subgroup_totals: array<vec2<u32>, WG>;

fn group_scan(inv: Invocation, x: vec2<u32>) -> GroupScan {
    let incl = subgroupInclusiveAdd(x);
    if (inv.lane == inv.lanes - 1u) {
        subgroup_totals[inv.sg] = incl;
    }
    workgroupBarrier();
    var before = vec2<u32>(0u);
    var total = vec2<u32>(0u);
    for (var k = 0u; k < inv.sgs; k++) {
        let t = subgroup_totals[k];
        if (k < inv.sg) {
            before += t;
        }
        total += t;
    }
    return GroupScan(before + incl, total);
}
