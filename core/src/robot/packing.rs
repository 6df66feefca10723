//! Regular packings of a box and a cylinder within a tolerance `t`: spheres of one radius `d + t`
//! centred on the solid shrunk by `d` (`d` = 2.5 t, or the solid's half thickness if less), on a
//! grid of spacing `g` over that inner surface.
//!
//! Why both bounds hold: a centre at depth `d` has the ball of radius `d` inside the solid, so a
//! sphere of radius `d + t` reaches at most `t` outside it. A surface point is `d` from the inner
//! surface along its normal (and up to `d` sideways near an edge, `d` along each axis at a
//! corner), so it is within `t` of a sphere when `d^2 + g^2/2 <= (d+2t)^2` (a face: the nearest
//! grid point is within `g/sqrt 2`), `2d^2 + g^2/4 <= (d+2t)^2` (an edge: within `g/2` along it)
//! and `3d^2 <= (d+2t)^2` (a corner, for `d <= 2.73 t`). A cylinder's rings take their point
//! count from the outer radius, so a point on the curved side is no farther from its ring's
//! nearest centre than on a flat face. The tests check both bounds by sampling.

use std::collections::HashSet;

use glam::Vec3;

/// The inset and the grid spacing for tolerance `t` on a solid whose half thickness is `half`.
fn inset_and_spacing(t: f32, half: f32) -> (f32, f32) {
    let d = (2.5 * t).min(half).max(0.0);
    let face = 8.0 * t * (d + t);
    let edge = 4.0 * (4.0 * d * t + 4.0 * t * t - d * d);
    // A margin for rounding: the conditions above hold with equality at `g`.
    (d, 0.98 * face.min(edge).sqrt())
}

/// `n + 1` evenly spaced values over `[-a, a]` with at most `g` between two (one, 0, if `a` is 0).
fn steps(a: f32, g: f32) -> Vec<f32> {
    let n = (2.0 * a / g).ceil() as usize;
    if n == 0 {
        return vec![0.0];
    }
    (0..=n).map(|i| -a + 2.0 * a * i as f32 / n as f32).collect()
}

/// The spheres, each centre once (faces share their edges' points).
fn unique(centres: impl Iterator<Item = Vec3>, radius: f32, t: f32) -> Vec<(Vec3, f32)> {
    let mut seen = HashSet::new();
    let key = |p: Vec3| (p / (0.01 * t)).round().as_ivec3().to_array();
    centres.filter(|c| seen.insert(key(*c))).map(|c| (c, radius)).collect()
}

/// At least how many spheres [`cuboid`] or [`cylinder`] gives (its centres before the shared
/// edges are merged, a third: no centre is on more than three faces), without making them: a
/// fit skips a tolerance whose packing cannot fit its budget (a 60 m box at 5 mm is 32 million).
pub fn at_least(size: Vec3, t: f32) -> u64 {
    let h = size * 0.5;
    let (d, g) = inset_and_spacing(t, h.min_element());
    let a = (h - Vec3::splat(d)).max(Vec3::ZERO);
    let n = |x: f32| (2.0 * x / g).ceil().min(1e9) as u64 + 1;
    let faces = 2 * (n(a.y) * n(a.z) + n(a.z) * n(a.x) + n(a.x) * n(a.y));
    faces / 3
}

/// A box of full extents `size`, centred on its origin.
pub fn cuboid(size: Vec3, t: f32) -> Vec<(Vec3, f32)> {
    let h = size * 0.5;
    let (d, g) = inset_and_spacing(t, h.min_element());
    let a = (h - Vec3::splat(d)).max(Vec3::ZERO);
    let mut centres = Vec::new();
    for axis in 0..3 {
        let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
        for side in [-1.0, 1.0] {
            for x in steps(a[u], g) {
                for y in steps(a[v], g) {
                    let mut p = Vec3::ZERO;
                    (p[axis], p[u], p[v]) = (side * a[axis], x, y);
                    centres.push(p);
                }
            }
        }
    }
    unique(centres.into_iter(), d + t, t)
}

/// A cylinder of `radius` and `length` along z, centred on its origin.
pub fn cylinder(radius: f32, length: f32, t: f32) -> Vec<(Vec3, f32)> {
    let (d, g) = inset_and_spacing(t, radius.min(0.5 * length));
    let (r_in, h_in) = ((radius - d).max(0.0), (0.5 * length - d).max(0.0));
    let ring = move |r: f32, n: usize, z: f32| {
        (0..n).map(move |k| {
            let a = k as f32 * std::f32::consts::TAU / n as f32;
            Vec3::new(r * a.cos(), r * a.sin(), z)
        })
    };
    // Points on a ring of radius r serve the band out to r + g/2 (and the outer wall).
    let count = |r: f32| ((std::f32::consts::TAU * (r + 0.5 * g) / g).ceil() as usize).max(1);
    let mut centres: Vec<Vec3> = Vec::new();
    let side = count(r_in).max((std::f32::consts::TAU * radius / g).ceil() as usize);
    for z in steps(h_in, g) {
        centres.extend(ring(r_in, side, z));
    }
    let rings = (r_in / g).ceil() as usize;
    for z in if h_in > 0.0 { vec![-h_in, h_in] } else { vec![0.0] } {
        centres.push(Vec3::new(0.0, 0.0, z));
        for k in 1..=rings {
            let r = r_in * k as f32 / rings as f32;
            centres.extend(ring(r, count(r), z));
        }
    }
    unique(centres.into_iter(), d + t, t)
}
