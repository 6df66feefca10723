// Stage stats: the state's summary for the stats message, reduced where the state is. Each
// workgroup folds a grid-stride share of the particles into one StatsPartial (the sums of the
// positions and of the kinetic energy, the smallest and largest coordinates, the largest squared
// speed, how many particles hold a non-finite value); the host adds the partials in f64. At most
// 1,024 partials of 48 bytes come back, not the state's 32 bytes a particle.
// Rust: core/src/stages/stats.rs. CPU twin: core/src/stats.rs (Stats::of_state).

@group(0) @binding(1) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> vel: array<vec4<f32>>;
@group(0) @binding(24) var<storage, read_write> partials: array<StatsPartial>;

// Beyond any coordinate: the smallest and largest of no particle.
const BIG: f32 = 3.0e38;

var<workgroup> wg_sum: array<vec4<f32>, WG>;
var<workgroup> wg_lo: array<vec4<f32>, WG>;
var<workgroup> wg_hi: array<vec4<f32>, WG>;

// This thread's share: particles li, li + the threads of all groups, ...
fn fold_share(first: u32, stride: u32) -> StatsPartial {
    // (The state's buffers are bound at exactly its particles.)
    let n = arrayLength(&pos);
    var s = StatsPartial(vec4<f32>(0.0), vec4<f32>(BIG, BIG, BIG, 0.0), vec4<f32>(-BIG, -BIG, -BIG, 0.0));
    for (var i = first; i < n; i += stride) {
        let q = pos[i].xyz;
        let v = vel[i].xyz;
        if (!finite3(q) || !finite3(v)) {
            s.lo.w += 1.0;
            continue;
        }
        let s2 = dot(v, v);
        s.sum += vec4<f32>(q, 0.5 * s2);
        s.lo = vec4<f32>(min(s.lo.xyz, q), s.lo.w);
        s.hi = max(s.hi, vec4<f32>(q, s2));
    }
    return s;
}

@compute @workgroup_size(WG)
fn state_stats(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
               @builtin(local_invocation_index) li: u32) {
    let s = fold_share(wid.x * WG + li, nwg.x * WG);
    wg_sum[li] = s.sum;
    wg_lo[li] = s.lo;
    wg_hi[li] = s.hi;
    workgroupBarrier();
    for (var width = WG / 2u; width > 0u; width /= 2u) {
        if (li < width) {
            wg_sum[li] += wg_sum[li + width];
            let a = wg_lo[li];
            let b = wg_lo[li + width];
            wg_lo[li] = vec4<f32>(min(a.xyz, b.xyz), a.w + b.w);
            wg_hi[li] = max(wg_hi[li], wg_hi[li + width]);
        }
        workgroupBarrier();
    }
    if (li == 0u) {
        partials[wid.x] = StatsPartial(wg_sum[0], wg_lo[0], wg_hi[0]);
    }
}
