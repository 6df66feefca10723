// Stage pack: the PointCloud2 payload of the state, written once (layout in pointcloud.rs):
// little-endian words x y z and the fields asked for, a point per particle in storage order or,
// for a subset, at the point `point_of` gives the particle's id. A non-finite value that would
// be published (the position; the velocity when a field comes from it) marks the smallest such
// slot in status[1] instead (the host refuses the cloud);
// `max_speed` first finds the largest speed the `rgb` field is scaled by.
// Rust: core/src/stages/pack.rs. CPU twin: core/src/cpu/pack.rs.

@group(0) @binding(1) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> vel: array<vec4<f32>>;
@group(0) @binding(20) var<uniform> pk: PackUniforms;
@group(0) @binding(21) var<storage, read_write> cloud: array<u32>;
// [0]: the largest speed's bits (a speed >= 0 orders as its bits); [1]: the smallest slot with
// a non-finite value, 0xffffffff for none. Written before each pack by the host.
@group(0) @binding(22) var<storage, read_write> status: array<atomic<u32>, 2>;
// Per particle id: its point in the subset, or NO_POINT.
@group(0) @binding(23) var<storage, read> point_of: array<u32>;
// The granular laws' spins and radii (read only when pk.spins is 1).
@group(0) @binding(24) var<storage, read> spin: array<vec4<f32>>;

const NO_POINT: u32 = 0xffffffffu;
const PACK_SPEED: u32 = 1u;
const PACK_RGB: u32 = 2u;
const PACK_VELOCITY: u32 = 4u;
const PACK_SPIN: u32 = 8u;
const PACK_RADIUS: u32 = 16u;

var<workgroup> wg_max: atomic<u32>;

// The point slot i goes to, or NO_POINT.
fn point_index(i: u32) -> u32 {
    if (pk.subset == 0u) {
        return i;
    }
    return point_of[untag(pos[i].w)];
}

@compute @workgroup_size(WG)
fn max_speed(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
             @builtin(local_invocation_index) li: u32) {
    if (li == 0u) {
        atomicStore(&wg_max, 0u);
    }
    workgroupBarrier();
    let i = flat_index(gid, nwg);
    if (i < pk.n && point_index(i) != NO_POINT) {
        let s = length(vel[i].xyz);
        if (finite3(vec3<f32>(s))) {
            atomicMax(&wg_max, bitcast<u32>(s));
        }
    }
    workgroupBarrier();
    if (li == 0u) {
        atomicMax(&status[0], atomicLoad(&wg_max));
    }
}

@compute @workgroup_size(WG)
fn pack_points(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = flat_index(gid, nwg);
    if (i >= pk.n) {
        return;
    }
    let k = point_index(i);
    if (k == NO_POINT) {
        return;
    }
    let p = pos[i].xyz;
    // The velocity is read (and checked) only when a field comes from it.
    var v = vec3<f32>(0.0);
    if ((pk.fields & (PACK_SPEED | PACK_RGB | PACK_VELOCITY)) != 0u) {
        v = vel[i].xyz;
    }
    var sr = vec4<f32>(0.0, 0.0, 0.0, pk.radius);
    if ((pk.fields & (PACK_SPIN | PACK_RADIUS)) != 0u && pk.spins == 1u) {
        sr = spin[i];
    }
    if (!finite3(p) || !finite3(v) || !finite3(sr.xyz) || !finite3(vec3<f32>(sr.w))) {
        atomicMin(&status[1], i);
        return;
    }
    var w = k * pk.words;
    cloud[w] = bitcast<u32>(p.x);
    cloud[w + 1u] = bitcast<u32>(p.y);
    cloud[w + 2u] = bitcast<u32>(p.z);
    w += 3u;
    let speed = length(v);
    if ((pk.fields & PACK_SPEED) != 0u) {
        cloud[w] = bitcast<u32>(speed);
        w += 1u;
    }
    if ((pk.fields & PACK_RGB) != 0u) {
        let top = bitcast<f32>(atomicLoad(&status[0]));
        var t = 0.0;
        if (top > 0.0) {
            t = speed / top;
        }
        let c = vec3<u32>(floor(speed_color(t) + vec3<f32>(0.5)));
        cloud[w] = (c.x << 16u) | (c.y << 8u) | c.z;
        w += 1u;
    }
    if ((pk.fields & PACK_VELOCITY) != 0u) {
        cloud[w] = bitcast<u32>(v.x);
        cloud[w + 1u] = bitcast<u32>(v.y);
        cloud[w + 2u] = bitcast<u32>(v.z);
        w += 3u;
    }
    if ((pk.fields & PACK_SPIN) != 0u) {
        cloud[w] = bitcast<u32>(sr.x);
        cloud[w + 1u] = bitcast<u32>(sr.y);
        cloud[w + 2u] = bitcast<u32>(sr.z);
        w += 3u;
    }
    if ((pk.fields & PACK_RADIUS) != 0u) {
        cloud[w] = bitcast<u32>(sr.w);
    }
}
