/*!
CPU twin of `shaders/hash.wgsl`: the cell of each particle, its wrapped hash, and the two grid
builds (count + rank for the counting sort; fixed slots for the atomic grid).
*/

use glam::{IVec3, UVec3, Vec3, Vec4};
use rayon::prelude::*;

use crate::layout::SimUniforms;

/// Integer cell of a position (not wrapped): `floor((p - world_min) / cell_size)`.
#[inline]
pub fn cell_coord(u: &SimUniforms, p: Vec3) -> IVec3 {
    floor_i32((p - u.world_min) * u.inv_cell_size)
}

/// `x.floor().as_ivec3()` without the floor: the truncation, one less where it rounded up (a
/// negative fraction). Where the target has no SSE4.1 rounding, `floor` is a libm call per
/// lane, and the step does three per particle per stage.
#[inline]
pub fn floor_i32(x: Vec3) -> IVec3 {
    let t = x.as_ivec3();
    t - IVec3::select(t.as_vec3().cmpgt(x), IVec3::ONE, IVec3::ZERO)
}

/// A cell's coordinates wrapped into the grid: `c mod size` per axis, for `c >= -size` (a
/// particle in the box has `c >= 0`; below that the result is still a cell of the grid). A
/// coordinate inside the grid (the common case: an unfolded axis) costs no division.
#[inline]
pub fn wrap_cell(u: &SimUniforms, c: IVec3) -> IVec3 {
    let s = u.grid_size;
    let wrap = |c: i32, s: u32| if (c as u32) < s { c as u32 } else { (c.wrapping_add(s as i32) as u32) % s };
    UVec3::new(wrap(c.x, s.x), wrap(c.y, s.y), wrap(c.z, s.z)).as_ivec3()
}

/// The wrapped cell at offset `d` (components -1, 0 or 1) from wrapped cell `w`:
/// [`wrap_cell`] of `w + d` without its divisions. Twin: `near_cell` in common.wgsl.
#[inline]
pub fn near_cell(u: &SimUniforms, w: IVec3, d: IVec3) -> IVec3 {
    let s = u.grid_size.as_ivec3();
    let c = w + d;
    IVec3::select(c.cmplt(IVec3::ZERO), c + s, IVec3::select(c.cmpge(s), c - s, c))
}

/// Hash of a wrapped cell: the sample's linear index `(z*Gy + y)*Gx + x`.
#[inline]
pub fn wrapped_hash(u: &SimUniforms, w: IVec3) -> u32 {
    let w = w.as_uvec3();
    (w.z * u.grid_size.y + w.y) * u.grid_size.x + w.x
}

/// Hash of a cell: its coordinates wrapped ([`wrap_cell`]), then [`wrapped_hash`].
#[inline]
pub fn cell_hash(u: &SimUniforms, c: IVec3) -> u32 {
    wrapped_hash(u, wrap_cell(u, c))
}

/// Counting-sort pass 1: hash of each particle, and its rank among the particles of its cell
/// (here in index order; the GPU's atomics give some order, so ranks match up to ties).
/// `counts` must be zero on entry.
pub fn hash_count(u: &SimUniforms, pos: &[Vec4], hashes: &mut [u32], ranks: &mut [u32], counts: &mut [u32]) {
    let hash = |(h, p): (&mut u32, &Vec4)| *h = cell_hash(u, cell_coord(u, p.truncate()));
    // Below one job's worth, on the caller's thread (no hand-off to the pool and back).
    const JOB: usize = 4096;
    if pos.len() < JOB {
        hashes.iter_mut().zip(pos).for_each(hash);
    } else {
        hashes.par_iter_mut().zip(pos).with_min_len(JOB).for_each(hash);
    }
    for (&h, r) in hashes.iter().zip(ranks.iter_mut()) {
        *r = counts[h as usize];
        counts[h as usize] += 1;
    }
}

/// Atomic grid build: each particle takes the next of `max_per_cell` slots of its cell; those
/// that find the cell full are counted in the returned overflow, never written.
/// `counts` must be zero on entry; it ends with the true (unclamped) count per cell.
pub fn hash_slots(u: &SimUniforms, pos: &[Vec4], counts: &mut [u32], slots: &mut [u32]) -> u32 {
    let m = u.max_per_cell;
    let mut overflow = 0;
    for (i, p) in pos.iter().enumerate() {
        let h = cell_hash(u, cell_coord(u, p.truncate()));
        let r = counts[h as usize];
        counts[h as usize] += 1;
        if r < m {
            slots[(h * m + r) as usize] = i as u32;
        } else {
            overflow += 1;
        }
    }
    overflow
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::{GridConfig, GridStrategy};
    use crate::params::Preset;

    fn uniforms() -> SimUniforms {
        let p = Preset::CudaSample.params();
        let g = GridConfig::new(&p, 16384, GridStrategy::Sort, 4);
        crate::bodies::Bodies::default().uniforms(&p, &g, 4)
    }

    #[test]
    fn floor_without_libm_is_the_floor() {
        for x in [0.0f32, 0.5, 1.0, 63.999, -0.0, -0.25, -1.0, -1.5, 1e7, -1e7, 2.0f32.powi(24) + 2.0] {
            let v = Vec3::new(x, -x, x * 0.5);
            assert_eq!(floor_i32(v), v.floor().as_ivec3(), "{x}");
        }
    }

    #[test]
    fn the_samples_linear_hash_wraps() {
        let u = uniforms();
        assert_eq!(cell_hash(&u, IVec3::new(1, 2, 3)), 3 * 64 * 64 + 2 * 64 + 1);
        assert_eq!(cell_hash(&u, IVec3::new(-1, 64, 0)), 63);
        assert_eq!(cell_coord(&u, Vec3::new(-1.0, -1.0 + 1.5 / 32.0, 0.99)), IVec3::new(0, 1, 63));
    }

    #[test]
    fn sizes_that_are_not_powers_of_two_wrap_modulo() {
        let mut u = uniforms();
        u.grid_size = UVec3::new(5, 7, 6);
        assert_eq!(wrap_cell(&u, IVec3::new(-1, 7, 13)), IVec3::new(4, 0, 1));
        assert_eq!(wrap_cell(&u, IVec3::new(-5, 20, 0)), IVec3::new(0, 6, 0));
        assert_eq!(cell_hash(&u, IVec3::new(6, -1, 5)), (5 * 7 + 6) * 5 + 1);
        // Every cell of the grid is one hash of 0..cells.
        let mut seen = [false; 5 * 7 * 6];
        for z in 0..6 {
            for y in 0..7 {
                for x in 0..5 {
                    let h = cell_hash(&u, IVec3::new(x + 5, y - 7, z + 12)) as usize;
                    assert!(!seen[h]);
                    seen[h] = true;
                }
            }
        }
    }

    #[test]
    fn counts_and_slots() {
        let mut u = uniforms();
        u.max_per_cell = 2;
        // Three particles in one cell, one in another.
        let pos = [Vec3::splat(0.001), Vec3::splat(0.002), Vec3::splat(0.003), Vec3::splat(0.5)].map(|p| p.extend(0.0));
        let n = u.num_cells as usize;
        let (mut h, mut r, mut c) = (vec![0; 4], vec![0; 4], vec![0; n]);
        hash_count(&u, &pos, &mut h, &mut r, &mut c);
        assert_eq!(r, vec![0, 1, 2, 0]);
        assert_eq!(c[h[0] as usize], 3);
        assert_eq!(c.iter().sum::<u32>(), 4);
        let (mut c2, mut slots) = (vec![0; n], vec![u32::MAX; n * 2]);
        let overflow = hash_slots(&u, &pos, &mut c2, &mut slots);
        assert_eq!(overflow, 1);
        assert_eq!(&slots[h[0] as usize * 2..h[0] as usize * 2 + 2], &[0, 1]);
        assert_eq!(c2, c);
    }
}
