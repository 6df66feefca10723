/*!
Spheres fitted to a closed triangle mesh within a tolerance `tol`, deterministically: no point of
the surface more than `tol` outside the union of the spheres (coverage), and no point of the
union more than `tol` outside the solid (protrusion).

The rule (a greedy set cover, as sphere-tree builders do over medial candidates):
1. Samples on the surface at most `tol` apart along each triangle (every surface point within
   `E = 0.6 tol` of one).
2. Candidate centres: a grid over the inside (the generalised winding number says inside), and
   every sample. A candidate's radius is its distance to the nearest sample `d` plus `tol - E`:
   the true surface is nearer than `d` by at most `E`, so the sphere protrudes at most `tol`;
   and a sample within the radius plus `tol - E` is covered with every surface point near it.
   (A centre within `0.3 tol` of the surface protrudes at most `tol` inside or out: the winding
   number is asked only of deeper ones.)
3. Greedy: the candidate covering the most uncovered samples, until none is left; ties go to the
   earlier candidate. Each sample's own candidate covers it, so the cover always completes.
*/

use std::collections::{BinaryHeap, HashMap};

use glam::{IVec3, Vec3};
use rayon::prelude::*;

use crate::robot::mesh::TriMesh;

/// How far a surface point may be from its nearest sample, as a fraction of `tol`.
const E: f32 = 0.6;
/// Most inside-grid candidates per mesh (the grid coarsens to stay under it). 20,000 gave 28%
/// fewer spheres on the Panda's meshes in 2.8x the time; none (the samples alone) 14x more
/// spheres (docs/journal/robots-from-urdf.md).
const MAX_GRID: f32 = 4_000.0;

/// Spheres (centre, radius) covering `mesh` within `tol` (m), in the mesh's frame.
pub fn fit_mesh(mesh: &TriMesh, tol: f32) -> Vec<(Vec3, f32)> {
    let samples = surface_samples(mesh, tol);
    if samples.is_empty() {
        return Vec::new();
    }
    let grid = SampleGrid::new(&samples, 2.0 * tol);
    let candidates = candidates(mesh, &samples, &grid, tol);
    cover(&samples, &grid, &candidates, (1.0 - E) * tol)
}

/// Points to check a fit on (tests and the bench): each triangle's corners and edge midpoints,
/// and `per_triangle` random points inside it (a fixed xorshift sequence from `seed`, so a check
/// is repeatable).
pub fn check_points(mesh: &TriMesh, per_triangle: usize, seed: u32) -> Vec<Vec3> {
    let mut state = seed.max(1);
    let mut rand = move || {
        state ^= state << 13;
        state ^= state >> 17;
        state ^= state << 5;
        state as f32 / u32::MAX as f32
    };
    let mut out = Vec::with_capacity(mesh.triangles.len() * (6 + per_triangle));
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|i| mesh.vertices[i as usize]);
        out.extend([a, b, c, (a + b) * 0.5, (b + c) * 0.5, (c + a) * 0.5]);
        for _ in 0..per_triangle {
            let (mut u, mut v) = (rand(), rand());
            if u + v > 1.0 {
                (u, v) = (1.0 - u, 1.0 - v);
            }
            out.push(a + (b - a) * u + (c - a) * v);
        }
    }
    out
}

/// Points on every triangle at most `tol` apart (a barycentric grid), deduplicated.
fn surface_samples(mesh: &TriMesh, tol: f32) -> Vec<Vec3> {
    let mut seen = HashMap::new();
    let key = |p: Vec3| (p / (0.05 * tol)).round().as_ivec3();
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|i| mesh.vertices[i as usize]);
        let longest = (b - a).length().max((c - b).length()).max((a - c).length());
        let n = (longest / tol).ceil().max(1.0) as u32;
        for i in 0..=n {
            for j in 0..=n - i {
                let (u, v) = (i as f32 / n as f32, j as f32 / n as f32);
                let p = a + (b - a) * u + (c - a) * v;
                let next = seen.len();
                seen.entry(key(p)).or_insert((next, p));
            }
        }
    }
    let mut points: Vec<(usize, Vec3)> = seen.into_values().collect();
    points.sort_by_key(|(k, _)| *k);
    points.into_iter().map(|(_, p)| p).collect()
}

/// The samples in the cells of a uniform grid over them (cell starts and indices), for the
/// queries within a radius.
struct SampleGrid {
    lo: Vec3,
    cell: f32,
    dims: IVec3,
    starts: Vec<u32>,
    items: Vec<u32>,
}

impl SampleGrid {
    /// Cells of at least `cell` (coarser where the samples span more than 100,000 of them).
    fn new(samples: &[Vec3], cell: f32) -> Self {
        let (lo, hi) = bounds(samples);
        let size = hi - lo;
        let cell = cell.max((size.x * size.y * size.z / 1e5).cbrt());
        let dims = (size / cell).floor().as_ivec3() + 1;
        let index = |p: Vec3| {
            let q = ((p - lo) / cell).floor().as_ivec3().clamp(IVec3::ZERO, dims - 1);
            (q.x + dims.x * (q.y + dims.y * q.z)) as usize
        };
        let mut starts = vec![0u32; (dims.x * dims.y * dims.z) as usize + 1];
        for p in samples {
            starts[index(*p) + 1] += 1;
        }
        for k in 1..starts.len() {
            starts[k] += starts[k - 1];
        }
        let mut fill = starts.clone();
        let mut items = vec![0u32; samples.len()];
        for (k, p) in samples.iter().enumerate() {
            let c = index(*p);
            items[fill[c] as usize] = k as u32;
            fill[c] += 1;
        }
        Self { lo, cell, dims, starts, items }
    }

    /// Calls `f` with each sample index within `r` of `c` (and some a little beyond).
    fn near(&self, c: Vec3, r: f32, mut f: impl FnMut(u32)) {
        let cell = |p: Vec3| ((p - self.lo) / self.cell).floor().as_ivec3().clamp(IVec3::ZERO, self.dims - 1);
        let (lo, hi) = (cell(c - r), cell(c + r));
        for z in lo.z..=hi.z {
            for y in lo.y..=hi.y {
                let row = (self.dims.x * (y + self.dims.y * z)) as usize;
                let (a, b) = (self.starts[row + lo.x as usize], self.starts[row + hi.x as usize + 1]);
                self.items[a as usize..b as usize].iter().for_each(|&k| f(k));
            }
        }
    }

    /// The distance from `c` to the nearest sample: the search radius doubles until a sample
    /// within it is found (no nearer one is then outside it).
    fn nearest(&self, samples: &[Vec3], c: Vec3) -> f32 {
        let mut r = self.cell;
        loop {
            let mut best = f32::INFINITY;
            self.near(c, r, |k| best = best.min(samples[k as usize].distance(c)));
            if best <= r {
                return best;
            }
            r *= 2.0;
        }
    }
}

/// The smallest and largest corner of points.
fn bounds(points: &[Vec3]) -> (Vec3, Vec3) {
    points.iter().fold((Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)), |(l, h), p| (l.min(*p), h.max(*p)))
}

/// Each candidate's centre and radius: the inside grid's points, then every sample.
fn candidates(mesh: &TriMesh, samples: &[Vec3], grid: &SampleGrid, tol: f32) -> Vec<(Vec3, f32)> {
    let (lo, hi) = bounds(samples);
    let size = (hi - lo).max(Vec3::splat(tol));
    let step = (size.x * size.y * size.z / MAX_GRID).cbrt().max(tol);
    let n = (size / step).ceil().as_uvec3();
    let points: Vec<Vec3> = (0..n.x * n.y * n.z)
        .map(|k| lo + (Vec3::new((k % n.x) as f32, (k / n.x % n.y) as f32, (k / (n.x * n.y)) as f32) + 0.5) * step)
        .collect();
    let grown = |c: Vec3| (c, grid.nearest(samples, c));
    let inside: Vec<(Vec3, f32)> =
        points.into_par_iter().map(grown).filter(|&(c, d)| d <= 0.3 * tol || winding(mesh, c).abs() > 0.5).collect();
    let radius = |(c, d): (Vec3, f32)| (c, d + (1.0 - E) * tol);
    inside.into_iter().map(radius).chain(samples.iter().map(|&p| (p, (1.0 - E) * tol))).collect()
}

/// The generalised winding number of `mesh` about `p`: about ±1 inside a closed mesh, 0 outside.
pub fn winding(mesh: &TriMesh, p: Vec3) -> f32 {
    let mut sum = 0.0f64;
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|i| mesh.vertices[i as usize] - p);
        let (la, lb, lc) = (a.length(), b.length(), c.length());
        let det = a.dot(b.cross(c));
        let div = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
        sum += 2.0 * (det as f64).atan2(div as f64);
    }
    (sum / (4.0 * std::f64::consts::PI)) as f32
}

/// The greedy cover: spheres chosen until every sample is within its radius plus `slack`.
fn cover(samples: &[Vec3], grid: &SampleGrid, candidates: &[(Vec3, f32)], slack: f32) -> Vec<(Vec3, f32)> {
    let mut covered = vec![false; samples.len()];
    let gain = |(c, r): (Vec3, f32), covered: &[bool]| {
        let mut n = 0u32;
        grid.near(c, r + slack, |k| n += (!covered[k as usize] && samples[k as usize].distance(c) <= r + slack) as u32);
        n
    };
    let first: Vec<u32> = candidates.par_iter().map(|&s| gain(s, &covered)).collect();
    // Largest gain first; among equal gains the earlier candidate (a max-heap of (gain, -index)).
    let mut heap: BinaryHeap<(u32, std::cmp::Reverse<usize>)> =
        first.into_iter().enumerate().map(|(k, g)| (g, std::cmp::Reverse(k))).collect();
    let (mut left, mut out) = (samples.len(), Vec::new());
    while left > 0 {
        let Some((g, std::cmp::Reverse(k))) = heap.pop() else { break };
        let now = gain(candidates[k], &covered);
        if now == 0 {
            continue;
        }
        if now < g && heap.peek().is_some_and(|&(next, _)| next > now) {
            heap.push((now, std::cmp::Reverse(k)));
            continue;
        }
        let (c, r) = candidates[k];
        grid.near(c, r + slack, |i| {
            let i = i as usize;
            if !covered[i] && samples[i].distance(c) <= r + slack {
                covered[i] = true;
                left -= 1;
            }
        });
        out.push((c, r));
    }
    out
}

/// The distance from `p` to the nearest point of `mesh` (every triangle: for checks, not fits).
pub fn distance_to_mesh(mesh: &TriMesh, p: Vec3) -> f32 {
    mesh.triangles.iter().map(|t| closest_on_triangle(p, t.map(|i| mesh.vertices[i as usize])).distance(p)).fold(f32::INFINITY, f32::min)
}

/// The point of triangle `[a, b, c]` nearest `p` (by the region of the triangle `p` projects to).
fn closest_on_triangle(p: Vec3, [a, b, c]: [Vec3; 3]) -> Vec3 {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + ab * (d1 / (d1 - d3));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return a + ac * (d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && d4 - d3 >= 0.0 && d5 - d6 >= 0.0 {
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denom = 1.0 / (va + vb + vc);
    a + ab * (vb * denom) + ac * (vc * denom)
}
