/*!
CPU twin of `shaders/pack.wgsl`: the PointCloud2 payload of the state, written once, in
parallel, straight into the buffer of the message that carries it ([`crate::pointcloud`] has the
layout). The points are the particles in storage order, or the subset
[`crate::pointcloud::subset_id`] picks, in id order.
*/

use glam::Vec4;
use rayon::prelude::*;

use crate::pointcloud::{self, CloudFields, CloudRequest, NonFinite, PackedCloud};

/// Points per parallel task (a few hundred kB of payload each).
const CHUNK: usize = 16_384;

/// Points from which a cloud is packed on every core.
const PARALLEL_FROM: usize = 1 << 18;

/// The storage slot of each point of a subset of `max` of the particles whose slots hold `ids`.
fn subset_slots(ids: &[u32], max: usize) -> Vec<u32> {
    let n = ids.len();
    let mut slot_of = vec![0u32; n];
    for (slot, &id) in ids.iter().enumerate() {
        slot_of[id as usize] = slot as u32;
    }
    (0..max).into_par_iter().map(|k| slot_of[pointcloud::subset_id(k, n, max)]).collect()
}

/// The words of one point: x y z, then the fields asked for; how many.
#[inline(always)]
fn point_words(p: Vec4, v: Vec4, w: Vec4, f: CloudFields, max_speed: f32, out: &mut [f32; 12]) -> usize {
    out[..3].copy_from_slice(&[p.x, p.y, p.z]);
    let mut k = 3;
    let speed = if f.speed || f.rgb { v.truncate().length() } else { 0.0 };
    if f.speed {
        out[k] = speed;
        k += 1;
    }
    if f.rgb {
        let t = if max_speed > 0.0 { speed / max_speed } else { 0.0 };
        out[k] = f32::from_bits(pointcloud::colormap(t));
        k += 1;
    }
    if f.velocity {
        out[k..k + 3].copy_from_slice(&[v.x, v.y, v.z]);
        k += 3;
    }
    if f.spin {
        out[k..k + 3].copy_from_slice(&[w.x, w.y, w.z]);
        k += 3;
    }
    if f.radius {
        out[k] = w.w;
        k += 1;
    }
    k
}

/// `words` as little-endian bytes into `out` (a cast where the host is little endian).
fn put_le<const W: usize>(words: &[f32; W], out: &mut [u8]) {
    if cfg!(target_endian = "little") {
        out.copy_from_slice(bytemuck::cast_slice(words));
    } else {
        for (w, b) in words.iter().zip(out.chunks_exact_mut(4)) {
            b.copy_from_slice(&w.to_le_bytes());
        }
    }
}

/// What every chunk of a pack reads: the state, the request, the subset's slots, the speed
/// `rgb` is scaled by.
struct Source<'a> {
    pos: &'a [Vec4],
    vel: &'a [Vec4],
    /// Angular velocities and radii (empty: none, every radius `radius`).
    spin: &'a [Vec4],
    radius: f32,
    fields: CloudFields,
    slots: Option<Vec<u32>>,
    max_speed: f32,
}

impl Source<'_> {
    fn slot(&self, k: usize) -> usize {
        self.slots.as_ref().map_or(k, |s| s[k] as usize)
    }

    fn spin(&self, i: usize) -> Vec4 {
        self.spin.get(i).copied().unwrap_or(Vec4::new(0.0, 0.0, 0.0, self.radius))
    }

    /// Whether slot `i`'s published values are finite: its position, and its velocity when a
    /// field comes from it.
    fn finite(&self, i: usize) -> bool {
        let f = self.fields;
        self.pos[i].truncate().is_finite()
            && (!(f.speed || f.rgb || f.velocity) || self.vel[i].truncate().is_finite())
            && (!(f.spin || f.radius) || self.spin(i).is_finite())
    }

    /// Points `first..` into `bytes`, `W` words each (a constant, so each point is a few
    /// stores, not a call); the first slot with a non-finite published value, if any.
    fn chunk<const W: usize>(&self, first: usize, bytes: &mut [u8]) -> Option<usize> {
        let mut words = [0f32; 12];
        // x * 0 is 0 for a finite x and NaN otherwise: one sum tells whether the whole chunk
        // was finite without a branch a point.
        let mut check = Vec4::ZERO;
        let points = bytes.chunks_exact_mut(4 * W).enumerate();
        if self.fields == CloudFields::default() {
            // x y z only (the default): the velocities are not read at all.
            for (j, point) in points {
                let p = self.pos[self.slot(first + j)];
                check += p * 0.0;
                put_le(&[p.x, p.y, p.z], point);
            }
        } else {
            for (j, point) in points {
                let i = self.slot(first + j);
                let (p, v, s) = (self.pos[i], self.vel[i], self.spin(i));
                check += p * 0.0 + v * 0.0 + s * 0.0;
                point_words(p, v, s, self.fields, self.max_speed, &mut words);
                let w: &[f32; W] = words[..W].try_into().expect("W <= 12");
                put_le(w, point);
            }
        }
        if check.truncate() == glam::Vec3::ZERO {
            return None;
        }
        let n = bytes.len() / (4 * W);
        (first..first + n).map(|k| self.slot(k)).filter(|&i| !self.finite(i)).min()
    }
}

/// Packs the particles (`pos`, `vel`, `ids` in storage order) into `out`, at most `max_points`
/// (0: all) with `fields`, exactly `width * point_step` bytes; refuses a non-finite value that
/// would be published (a position, or a velocity when a field comes from it: the smallest such
/// storage slot). A non-finite velocity alone makes the position non-finite a step later.
pub fn pack_into(
    (pos, vel, spin): (&[Vec4], &[Vec4], &[Vec4]),
    ids: &[u32],
    (fields, max_points, radius): (CloudFields, usize, f32),
    out: &mut [u8],
) -> Result<(), NonFinite> {
    let n = pos.len();
    let width = pointcloud::width(n, max_points);
    let step = pointcloud::point_step(fields) as usize;
    assert_eq!(out.len(), width * step, "payload size");
    let slots = (width < n).then(|| subset_slots(ids, width));
    let mut src = Source { pos, vel, spin, radius, fields, slots, max_speed: 0.0 };
    if fields.rgb {
        src.max_speed = (0..width).into_par_iter().map(|k| vel[src.slot(k)].truncate().length()).reduce(|| 0.0, f32::max);
    }
    let chunk = |(c, bytes): (usize, &mut [u8])| match step / 4 {
        3 => src.chunk::<3>(c * CHUNK, bytes),
        4 => src.chunk::<4>(c * CHUNK, bytes),
        5 => src.chunk::<5>(c * CHUNK, bytes),
        6 => src.chunk::<6>(c * CHUNK, bytes),
        7 => src.chunk::<7>(c * CHUNK, bytes),
        8 => src.chunk::<8>(c * CHUNK, bytes),
        9 => src.chunk::<9>(c * CHUNK, bytes),
        10 => src.chunk::<10>(c * CHUNK, bytes),
        11 => src.chunk::<11>(c * CHUNK, bytes),
        _ => src.chunk::<12>(c * CHUNK, bytes),
    };
    // A small cloud on this thread: waking the pool for it cost more than the packing (at
    // 65,536 points and 1,000 Hz the workers' wake-ups and spinning took a fifth of a core).
    let bad = if width < PARALLEL_FROM {
        out.chunks_mut(CHUNK * step).enumerate().filter_map(chunk).min()
    } else {
        out.par_chunks_mut(CHUNK * step).enumerate().filter_map(chunk).min()
    };
    bad.map_or(Ok(()), |index| Err(NonFinite { index }))
}

/// The cloud of these particles (`spin` empty when they have none) asked by `req`, between its
/// head and tail; `tag`: (step, simulated time) of the state.
pub fn pack(state: (&[Vec4], &[Vec4], &[Vec4]), ids: &[u32], req: CloudRequest, tag: (u64, f64)) -> Result<PackedCloud, NonFinite> {
    let width = pointcloud::width(state.0.len(), req.max_points);
    let asked = (req.fields, req.max_points, req.radius);
    PackedCloud::build(req, tag, width, |out| pack_into(state, ids, asked, out))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pointcloud::colormap;

    fn cloud(pos: &[Vec4], vel: &[Vec4], fields: &str) -> PackedCloud {
        let ids: Vec<u32> = (0..pos.len() as u32).collect();
        let req = CloudRequest { fields: fields.parse().unwrap(), ..Default::default() };
        pack((pos, vel, &[]), &ids, req, (0, 0.0)).unwrap()
    }

    fn word(c: &PackedCloud, i: usize) -> f32 {
        f32::from_le_bytes(c.payload()[4 * i..4 * i + 4].try_into().unwrap())
    }

    #[test]
    fn xyz_bytes_between_the_callers_room() {
        let pos = [Vec4::new(1.0, -2.0, 0.5, 0.0), Vec4::new(0.25, 0.0, 3.0, 9.0)];
        let ids = [0, 1];
        let req = CloudRequest { head: vec![9; 7], tail: vec![8; 3], ..Default::default() };
        let c = pack((&pos, &[Vec4::ZERO; 2], &[]), &ids, req, (5, 0.5)).unwrap();
        assert_eq!((c.width, c.point_step(), c.step, c.sim_time), (2, 12, 5, 0.5));
        assert_eq!((&c.buffer[..7], &c.buffer[31..]), (&[9u8; 7][..], &[8u8; 3][..]));
        let want: Vec<u8> = [1.0f32, -2.0, 0.5, 0.25, 0.0, 3.0].iter().flat_map(|x| x.to_le_bytes()).collect();
        assert_eq!(c.payload(), &want[..]);
        let names: Vec<_> = pointcloud::fields(CloudFields::default()).iter().map(|f| (f.name, f.offset, f.datatype, f.count)).collect();
        assert_eq!(names, vec![("x", 0, 7, 1), ("y", 4, 7, 1), ("z", 8, 7, 1)]);
    }

    #[test]
    fn speed_and_rgb() {
        let c = cloud(&[Vec4::ZERO, Vec4::ONE], &[Vec4::new(3.0, 4.0, 0.0, 0.0), Vec4::ZERO], "speed, rgb");
        assert_eq!(c.point_step(), 20);
        let f = pointcloud::fields(c.fields);
        assert_eq!((f[3].name, f[4].offset), ("speed", 16));
        assert_eq!(word(&c, 3), 5.0);
        assert_eq!(word(&c, 4).to_bits(), colormap(1.0));
        assert_eq!(word(&c, 9).to_bits(), colormap(0.0));
        assert_ne!(colormap(0.0), colormap(1.0));
        assert!("speed,bogus".parse::<CloudFields>().is_err());
        assert_eq!(c.fields.to_string(), "speed,rgb");
    }

    #[test]
    fn velocity_follows_the_others() {
        let vel = [Vec4::new(3.0, 4.0, -1.5, 7.0), Vec4::new(0.0, 0.0, 2.0, 0.0)];
        let c = cloud(&[Vec4::ZERO, Vec4::ONE], &vel, "velocity,speed");
        let names: Vec<_> = pointcloud::fields(c.fields).iter().map(|f| (f.name, f.offset)).collect();
        assert_eq!(names, [("x", 0), ("y", 4), ("z", 8), ("speed", 12), ("vx", 16), ("vy", 20), ("vz", 24)]);
        assert_eq!(c.point_step(), 28);
        assert_eq!([word(&c, 4), word(&c, 5), word(&c, 6)], [3.0, 4.0, -1.5], "the velocity, not its w");
        assert_eq!([word(&c, 7 + 4), word(&c, 7 + 5), word(&c, 7 + 6)], [0.0, 0.0, 2.0]);
        assert_eq!(word(&c, 3), (3.0f32 * 3.0 + 16.0 + 2.25).sqrt());
        assert_eq!(pointcloud::point_step("rgb,velocity,speed".parse().unwrap()), 32);
        assert_eq!("speed,vel".parse::<CloudFields>().unwrap_err().accepted, "speed, rgb, velocity, spin, radius");
        // The spin and the radius follow, whatever order they are asked in.
        let spun = "radius,spin,velocity".parse().unwrap();
        let names: Vec<_> = pointcloud::fields(spun).iter().map(|f| f.name).skip(3).collect();
        assert_eq!(names, ["vx", "vy", "vz", "wx", "wy", "wz", "radius"]);
    }

    #[test]
    fn non_finite_is_refused_with_the_first_bad_slot() {
        // Below and above the size packed on every core.
        for n in [40_000, PARALLEL_FROM + 40_000] {
            let ids: Vec<u32> = (0..n as u32).collect();
            let mut pos = vec![Vec4::ZERO; n];
            pos[n - 1_000].y = f32::NAN;
            pos[20_000].x = f32::INFINITY;
            let req = CloudRequest::default();
            assert_eq!(pack((&pos, &vec![Vec4::ZERO; n], &[]), &ids, req.clone(), (0, 0.0)), Err(NonFinite { index: 20_000 }));
            let mut vel = vec![Vec4::ZERO; n];
            vel[3].z = f32::NAN;
            let pos: Vec<Vec4> = (0..n).map(|i| Vec4::new(i as f32, 0.0, 0.0, 0.0)).collect();
            let c = pack((&pos, &vel, &[]), &ids, req, (0, 0.0)).expect("x y z only: the velocity is not published");
            assert!((0..n).all(|i| word(&c, 3 * i) == i as f32), "every point in its place");
            let speed = CloudRequest { fields: "speed".parse().unwrap(), ..Default::default() };
            assert_eq!(pack((&pos, &vel, &[]), &ids, speed, (0, 0.0)), Err(NonFinite { index: 3 }));
        }
    }

    #[test]
    fn a_subset_is_the_same_evenly_spread_ids_whatever_the_storage_order() {
        // Particle id i sits at x = i, wherever it is stored; a chunk boundary inside.
        let n = 50_000u32;
        let packed = |ids: Vec<u32>, max: usize| {
            let pos: Vec<Vec4> = ids.iter().map(|&i| Vec4::new(i as f32, 0.0, 0.0, 0.0)).collect();
            let req = CloudRequest { max_points: max, ..Default::default() };
            let c = pack((&pos, &vec![Vec4::ZERO; ids.len()], &[]), &ids, req, (0, 0.0)).unwrap();
            (0..c.width as usize).map(|k| word(&c, 3 * k) as u32).collect::<Vec<u32>>()
        };
        let (a, b) = (packed((0..n).collect(), 20_000), packed((0..n).rev().collect(), 20_000));
        assert_eq!(a.len(), 20_000);
        assert_eq!(a, b, "the same particles, in the same order");
        assert_eq!(a[..4], [0, 2, 5, 7], "floor(k n / max)");
        assert_eq!(packed((0..10).collect(), 3), [0, 3, 6]);
        // 0 or at least n: every particle, as stored.
        let rev: Vec<u32> = (0..10).rev().collect();
        assert_eq!(packed(rev.clone(), 0), rev);
        assert_eq!(packed(rev.clone(), 5000), rev);
    }
}
