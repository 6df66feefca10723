/*!
The fold fit: which axes of a grid capped below the box's cells to fold for where the particles
are ([`GridConfig::fitted`], [`GridConfig::refitted`]), and when the simulation refits
([`RefitSchedule`]). The estimate is per axis: each axis's occupancy histogram folded modulo a
size gives that axis's neighbour pairs, and the axes multiply as if independent.
*/

use std::collections::HashMap;

use glam::{UVec3, Vec4};

use super::{GridConfig, GridStrategy};
use crate::params::SimParams;

/// A folded grid is refitted to the particles every this many steps: the collapse of the bench's
/// 4M block changes its best fold about every 100 steps (on the CPU twin, 52 candidates per
/// particle at step 400 with refits every 250 steps, 41 with 100).
pub const REFIT_STEPS: u64 = 100;

/// Particles a refit samples.
pub const REFIT_SAMPLE: usize = 1 << 16;

/// Steps that run while a refit's sample comes back and the fold is chosen (the GPU would idle
/// otherwise): the new grid applies this many steps after the positions it was chosen for.
pub const REFIT_LAG: u64 = 16;

/// When a folded grid is refitted: every `every` steps a sample is asked for, and used
/// [`REFIT_LAG`] steps later.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RefitSchedule {
    /// Steps between refits (at least 1).
    pub every: u64,
    /// Step of the last fit.
    pub fitted_at: u64,
}

impl RefitSchedule {
    /// Refits every `every` steps (at least 1), the last fit at step 0.
    pub fn new(every: u64) -> Self {
        Self { every: every.max(1), fitted_at: 0 }
    }

    /// Steps to run next, of `left`, from step `step`: up to the lag while a sample is on its
    /// way, up to the next refit of a folded grid, else all.
    pub fn chunk(&self, step: u64, left: u64, folded: bool, sampling: bool) -> u64 {
        if sampling {
            left.min(REFIT_LAG)
        } else if folded {
            left.min((self.fitted_at + self.every).saturating_sub(step).max(1))
        } else {
            left
        }
    }

    /// Whether a folded grid at `step` is due for a sample (then counted as fitted).
    pub fn take_due(&mut self, step: u64, folded: bool) -> bool {
        let due = folded && step >= self.fitted_at + self.every;
        if due {
            self.fitted_at = step;
        }
        due
    }
}

impl GridConfig {
    /// The grid of [`Self::new`] with the folded axes picked for the particles at `pos` (all `n`
    /// of them or a sample). Each size within the cap is scored by its estimated candidates per
    /// particle ([`Self::candidates`]); of the sizes scoring within 2 % of the lowest, the
    /// default if it is one, else the one with the most cells (room for the particles to move).
    /// A box of more than 2^16 cells on an axis keeps the default.
    pub fn fitted(p: &SimParams, n: u32, strategy: GridStrategy, max_per_cell: u32, pos: &[Vec4]) -> Self {
        let grid = Self::new(p, n, strategy, max_per_cell);
        match FoldCosts::for_fit(p, &grid, n, pos) {
            Some(costs) => grid.best_fold(n, &costs),
            None => grid,
        }
    }

    /// This grid refitted to the particles at `pos` (a sample of the `n`): the [`Self::fitted`]
    /// grid with this grid's score and its own (estimated candidates per particle), `(grid,
    /// was, now)`, when it would score at least [`REFIT_GAIN`] lower; `None` to keep this one.
    pub fn refitted(&self, p: &SimParams, n: u32, pos: &[Vec4]) -> Option<(Self, f64, f64)> {
        let default = Self::new(p, n, self.strategy, self.max_per_cell);
        let costs = FoldCosts::for_fit(p, &default, n, pos)?;
        let grid = default.best_fold(n, &costs);
        let (was, now) = (costs.score(self.size), costs.score(grid.size));
        (grid != *self && now < (1.0 - REFIT_GAIN) * was).then_some((grid, was, now))
    }

    /// `self` (the default for `n`) with the fold of lowest cost, see [`Self::fitted`]. The sizes
    /// tried per axis: the powers of two, and the box's cells divided by 1 to [`FOLD_LAYERS`],
    /// rounded up (every fold that stacks the box that many times), and, given two axes, the
    /// third's largest size within the cap.
    fn best_fold(mut self, n: u32, costs: &FoldCosts) -> Self {
        let full = costs.full;
        let cap = Self::cell_cap(n);
        let tried: [Vec<u32>; 3] = [0, 1, 2].map(|a| {
            let mut m: Vec<u32> = (2..=full[a].ilog2()).map(|b| 1 << b).collect();
            m.extend((1..=FOLD_LAYERS).map(|k| full[a].div_ceil(k)));
            m.retain(|&s| s >= 4 && s <= full[a]);
            m.sort_unstable();
            m.dedup();
            m
        });
        let mut sizes = Vec::new();
        for &x in &tried[0] {
            for &y in &tried[1] {
                for &z in &tried[2] {
                    sizes.push(UVec3::new(x, y, z));
                }
            }
        }
        for c in 0..3 {
            let (a, b) = ((c + 1) % 3, (c + 2) % 3);
            for &sa in &tried[a] {
                for &sb in &tried[b] {
                    let mut s = UVec3::ZERO;
                    (s[a], s[b]) = (sa, sb);
                    s[c] = (cap / (sa as u64 * sb as u64)).min(full[c] as u64) as u32;
                    sizes.push(s);
                }
            }
        }
        sizes.retain(|s| s.min_element() >= 4 && (s.x as u64) * (s.y as u64) * (s.z as u64) <= cap);
        let mut cache: [HashMap<u32, f64>; 3] = Default::default();
        let mut cost = |s: UVec3| -> f64 {
            let rel: f64 = (0..3).map(|a| *cache[a].entry(s[a]).or_insert_with(|| costs.axis(a, s[a]))).product();
            costs.c0 * rel
        };
        let now = cost(self.size);
        let scored: Vec<(UVec3, f64)> = sizes.into_iter().map(|s| (s, cost(s))).collect();
        let lowest = scored.iter().map(|s| s.1).fold(now, f64::min);
        if now > 1.02 * lowest {
            let good = scored.into_iter().filter(|s| s.1 <= 1.02 * lowest).map(|s| s.0);
            // Most cells, then the least folded axis largest (balanced folds).
            if let Some(s) = good.max_by_key(|s| (cells(*s) as u64, s.min_element())) {
                self.size = s;
            }
        }
        self
    }

    /// Estimated candidates per particle (particles in the 27 neighbour cells, itself and the
    /// fold's aliases included) of this grid for `n` particles distributed as those at `pos` (all
    /// or a sample): the unfolded grid's, from the occupancy per axis as if the axes were
    /// independent, times [`Self::fold_cost`]. NaN without positions or for a box of more than
    /// 2^20 cells on an axis (which [`Self::fold_cost`] does not histogram either).
    pub fn candidates(&self, p: &SimParams, n: u32, pos: &[Vec4]) -> f64 {
        let full = Self::unfolded(p);
        if full.max_element() > 1 << 20 || pos.is_empty() {
            return f64::NAN;
        }
        let costs = FoldCosts::of(p, full, n, pos);
        costs.c0 * costs.cost(self.size)
    }

    /// Estimated candidates per particle of this grid relative to an unfolded one, for the
    /// particles at `pos` (1: no particles stacked by the wrap). Per axis, the particles in each
    /// cell times those in it and its two neighbours, summed, after and before folding the
    /// axis's occupancy to the grid's size; the axes multiplied (as if independent).
    pub fn fold_cost(&self, p: &SimParams, pos: &[Vec4]) -> f64 {
        let full = Self::unfolded(p);
        if full.max_element() > 1 << 20 {
            return 1.0;
        }
        FoldCosts::of(p, full, pos.len() as u32, pos).cost(self.size)
    }
}

/// A refit moves to another fold only when it scores at least this fraction lower.
pub const REFIT_GAIN: f64 = 0.1;

/// Cells of a grid of `size` cells per axis.
fn cells(size: UVec3) -> f64 {
    size.x as f64 * size.y as f64 * size.z as f64
}

/// The most times a fitted fold stacks the box's cells on an axis (its sizes
/// `ceil(cells / k)`, k up to this, are the ones tried besides the powers of two).
pub const FOLD_LAYERS: u32 = 64;

/// Per axis, the occupancy histogram of the particles over the box's cells, from which the fold
/// cost of any size follows: the histogram folded modulo the size (see [`GridConfig::fold_cost`]).
struct FoldCosts {
    /// The box's cells per axis.
    full: UVec3,
    /// `[axis][cell]`: particles per cell layer.
    hist: [Vec<f64>; 3],
    /// `[axis]`: the unfolded axis's pairs (at least 1).
    base: [f64; 3],
    /// Estimated candidates per particle of the unfolded grid for the `n` particles the
    /// positions stand for.
    c0: f64,
}

impl FoldCosts {
    /// The costs for fitting `default`'s grid, or `None` when there is nothing to fit: the box is
    /// not folded, there are no positions, or an axis has more than 2^16 cells (a fit costs
    /// about `FOLD_LAYERS` passes over each axis's cells; 2^16 cells are 2 km at the sample's
    /// radius).
    fn for_fit(p: &SimParams, default: &GridConfig, n: u32, pos: &[Vec4]) -> Option<Self> {
        let full = GridConfig::unfolded(p);
        (default.is_folded(p) && !pos.is_empty() && full.max_element() <= 1 << 16).then(|| Self::of(p, full, n, pos))
    }

    /// The costs of the box of `full` cells for `n` particles distributed as those at `pos`.
    fn of(p: &SimParams, full: UVec3, n: u32, pos: &[Vec4]) -> Self {
        let inv = 1.0 / (2.0 * p.particle_radius);
        let hist = [0, 1, 2].map(|a| {
            let len = full[a] as usize;
            let mut hist = vec![0f64; len];
            for q in pos {
                let c = ((q[a] - p.world_min[a]) * inv).floor();
                if c.is_finite() {
                    hist[(c.max(0.0) as usize).min(len - 1)] += 1.0;
                }
            }
            hist
        });
        let base = [0, 1, 2].map(|a| pairs(&hist[a]).max(1.0));
        // The candidates per particle of `n` particles distributed as the `s` positions, if the
        // axes were independent (exact for a lattice block of all the particles): `n` times the
        // chance per axis that two of them are within a cell of each other, itself included.
        // Per axis, the `n` pairs of a particle with itself, plus the other pairs the positions
        // have, scaled from the s(s-1) pairs of distinct positions to the n(n-1).
        let s = hist[0].iter().sum::<f64>().max(1.0);
        let nf = (n as f64).max(1.0);
        let chance = |b: f64| (nf + (b - s).max(0.0) * nf * (nf - 1.0) / (s * (s - 1.0)).max(1.0)) / (nf * nf);
        let c0 = nf * base.iter().map(|&b| chance(b)).product::<f64>();
        Self { full, hist, base, c0 }
    }

    /// Axis `a` folded to `size` cells: its pairs relative to the unfolded axis's (cell `k` onto
    /// `k mod size`).
    fn axis(&self, a: usize, size: u32) -> f64 {
        let h = &self.hist[a];
        let m = size as usize;
        if m >= h.len() {
            return pairs(h).max(1.0) / self.base[a];
        }
        let mut folded = vec![0f64; m];
        for (k, &c) in h.iter().enumerate() {
            folded[k % m] += c;
        }
        pairs(&folded) / self.base[a]
    }

    fn cost(&self, size: UVec3) -> f64 {
        (0..3).map(|a| self.axis(a, size[a])).product()
    }

    /// A fit's score of `size`: estimated candidates per particle.
    fn score(&self, size: UVec3) -> f64 {
        self.c0 * self.cost(size)
    }
}

/// Particles in each cell times those within one cell of it, summed, the axis wrapped at
/// `h.len()` cells.
fn pairs(h: &[f64]) -> f64 {
    let m = h.len();
    (0..m).map(|k| h[k] * (h[(k + m - 1) % m] + h[k] + h[(k + 1) % m])).sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Preset;

    #[test]
    fn large_boxes_are_capped_and_wrap() {
        let mut p = Preset::CudaSample.params();
        p.world_min = glam::Vec3::splat(-8.0);
        p.world_max = glam::Vec3::splat(8.0);
        let g = GridConfig::new(&p, 16384, GridStrategy::Sort, 8);
        assert!(g.num_cells() as u64 <= GridConfig::cell_cap(16384));
        assert!(g.size.min_element() >= 4);
        assert!(g.size.max_element() < 512);
        // A box of 2^17 cells a side is not fitted (2^16 is): the default stays.
        let pos = vec![Vec4::new(0.0, -1000.0, 0.0, 0.0); 64];
        for (half, fits) in [(2048.0, false), (1024.0, true)] {
            p.world_min = glam::Vec3::splat(-half);
            p.world_max = glam::Vec3::splat(half);
            let d = GridConfig::new(&p, 1 << 20, GridStrategy::Sort, 8);
            assert!(d.is_folded(&p));
            assert_eq!(FoldCosts::for_fit(&p, &d, 1 << 20, &pos).is_some(), fits, "{half}");
        }
    }

    /// The cuda-sample parameters in a box of 256 cells per axis (8 m).
    fn big_box() -> SimParams {
        let mut p = Preset::CudaSample.params();
        p.world_min = glam::Vec3::splat(-4.0);
        p.world_max = glam::Vec3::splat(4.0);
        p
    }

    /// Particles on a lattice of spacing one cell filling `lo..hi` (m).
    fn lattice(lo: glam::Vec3, hi: glam::Vec3) -> Vec<Vec4> {
        let d = 1.0 / 32.0;
        let k = ((hi - lo) / d).as_uvec3();
        let mut out = Vec::new();
        for z in 0..k.z {
            for y in 0..k.y {
                for x in 0..k.x {
                    out.push((lo + d * (glam::Vec3::new(x as f32, y as f32, z as f32) + 0.5)).extend(0.0));
                }
            }
        }
        out
    }

    #[test]
    fn a_settled_layer_folds_the_vertical_axis() {
        // A floor layer 8 cells thick over the whole 256 x 256 floor. The default halves x and y
        // (the longest axes first), stacking the layer onto itself along x; the fitted grid folds
        // only the empty height.
        let p = big_box();
        let n = 1 << 20;
        let layer = lattice(glam::Vec3::new(-4.0, -4.0, -4.0), glam::Vec3::new(4.0, -3.75, 4.0));
        let d = GridConfig::new(&p, n, GridStrategy::Sort, 8);
        let f = GridConfig::fitted(&p, n, GridStrategy::Sort, 8, &layer);
        assert_eq!(d.size, UVec3::new(128, 128, 256));
        assert!(f.num_cells() as u64 <= GridConfig::cell_cap(n));
        assert_eq!((f.size.x, f.size.z), (256, 256), "{:?}", f.size);
        assert!((d.fold_cost(&p, &layer) - 2.0).abs() < 0.05, "x folded once doubles the candidates: {}", d.fold_cost(&p, &layer));
        assert!((f.fold_cost(&p, &layer) - 1.0).abs() < 1e-9, "{}", f.fold_cost(&p, &layer));
        assert!(f.is_folded(&p) && d.is_folded(&p));
        // Refitting the default moves to the fitted grid (estimated x2 -> x1); the fitted one stays.
        let (g, was, now) = d.refitted(&p, n, &layer).expect("a refit");
        assert_eq!(g, f);
        assert!((was / now - 2.0).abs() < 0.05, "{was} -> {now}");
        assert_eq!(f.refitted(&p, n, &layer), None);
    }

    #[test]
    fn candidates_are_estimated_from_the_occupancy_per_axis() {
        // A lattice block of 20 x 10 x 30 cells: per axis k layers give (3k - 2) / k neighbour
        // layers on average, and a block's candidates are their product (axes independent).
        let p = big_box();
        let block = lattice(glam::Vec3::splat(-4.0), glam::Vec3::splat(-4.0) + glam::Vec3::new(20.0, 10.0, 30.0) / 32.0);
        let s = block.len() as u32;
        assert_eq!(s, 6000);
        let unfolded = GridConfig { size: UVec3::splat(256), ..GridConfig::new(&p, s, GridStrategy::Sort, 8) };
        let exact = (58.0 / 20.0) * (28.0 / 10.0) * (88.0 / 30.0);
        let est = unfolded.candidates(&p, s, &block);
        assert!((est - exact).abs() < 1e-9, "{est} vs {exact}");
        // A random sixteenth of a block 16 times larger (80 x 40 x 30 cells) estimates the
        // block's own candidates to within 5 % (the sample's pairs are 1/256 of the block's).
        let big = lattice(glam::Vec3::splat(-4.0), glam::Vec3::splat(-4.0) + glam::Vec3::new(80.0, 40.0, 30.0) / 32.0);
        let mut seed = 7u32;
        let sample: Vec<Vec4> = big
            .iter()
            .filter(|_| {
                seed = seed.wrapping_mul(1664525).wrapping_add(1013904223);
                seed >> 28 == 0
            })
            .copied()
            .collect();
        assert!((sample.len() as f64 / big.len() as f64 * 16.0 - 1.0).abs() < 0.05, "{}", sample.len());
        let exact_big = (238.0 / 80.0) * (118.0 / 40.0) * (88.0 / 30.0);
        let est = unfolded.candidates(&p, big.len() as u32, &sample);
        assert!((est / exact_big - 1.0).abs() < 0.05, "{est} vs {exact_big}");
        // Folding x onto 10 cells stacks the block twice along x: the fold's cost times as many.
        let folded = GridConfig { size: UVec3::new(10, 256, 256), ..unfolded };
        let f = folded.candidates(&p, s, &block);
        assert!((f - exact * folded.fold_cost(&p, &block)).abs() < 1e-9 && f > 1.9 * exact, "{f}");
    }

    #[test]
    fn a_pile_folds_into_a_size_that_is_not_a_power_of_two() {
        // The bench's 4M box (407 cells per axis, cap 2^24 cells) with a floor pile 90 cells
        // tall. Powers of two within the cap stack it: y 64 folds the pile, y 128 leaves room
        // only for 256 x 512 in x and z. 407 x 101 x 407 (the most y within the cap) holds it
        // unstacked; the fit may take a few more cells that stack it by under 2 %.
        let mut p = Preset::CudaSample.params();
        p.world_min = glam::Vec3::splat(-6.35);
        p.world_max = glam::Vec3::splat(6.35);
        let n = 1 << 22;
        let pile = lattice(glam::Vec3::splat(-6.35), glam::Vec3::new(6.35, -6.35 + 90.0 / 32.0, 6.35));
        let f = GridConfig::fitted(&p, n, GridStrategy::Sort, 8, &pile);
        assert!(f.size.y >= 90 && !f.size.y.is_power_of_two(), "{:?}", f.size);
        assert!(f.num_cells() as u64 <= GridConfig::cell_cap(n));
        assert!(f.fold_cost(&p, &pile) < 1.02, "{:?}: {}", f.size, f.fold_cost(&p, &pile));
        assert_eq!(GridConfig::new(&p, n, GridStrategy::Sort, 8).size, UVec3::new(204, 204, 403));
        let exact = GridConfig { size: UVec3::new(407, 101, 407), ..f };
        assert!((exact.fold_cost(&p, &pile) - 1.0).abs() < 1e-9, "{}", exact.fold_cost(&p, &pile));
        for size in [UVec3::new(512, 64, 512), UVec3::new(256, 128, 512)] {
            let g = GridConfig { size, ..f };
            assert!(g.fold_cost(&p, &pile) > 1.3, "{size}: {}", g.fold_cost(&p, &pile));
        }
    }

    #[test]
    fn a_corner_block_keeps_the_default_and_an_unfolded_box_is_not_refitted() {
        // The grid reset's block (102 cells a side) at the low corner fits the default 128 x 128
        // x 256 unstacked, so the default stays.
        let p = big_box();
        let n = 1 << 20;
        let block = lattice(glam::Vec3::splat(-4.0), glam::Vec3::splat(-4.0 + 102.0 / 32.0));
        let f = GridConfig::fitted(&p, n, GridStrategy::Sort, 8, &block);
        assert_eq!(f, GridConfig::new(&p, n, GridStrategy::Sort, 8));
        assert!((f.fold_cost(&p, &block) - 1.0).abs() < 1e-9);
        // A block twice as tall: folding y to 128 would stack it, x or z does not.
        let tall = lattice(glam::Vec3::splat(-4.0), glam::Vec3::new(-4.0 + 102.0 / 32.0, 4.0, -4.0 + 102.0 / 32.0));
        let f = GridConfig::fitted(&p, n, GridStrategy::Sort, 8, &tall);
        assert_eq!(f.size.y, 256, "{:?}", f.size);
        assert!((f.fold_cost(&p, &tall) - 1.0).abs() < 1e-9);
        // The sample's box is not folded at all: nothing to fit.
        let q = Preset::CudaSample.params();
        let g = GridConfig::fitted(&q, 16384, GridStrategy::Sort, 8, &tall);
        assert_eq!(g, GridConfig::new(&q, 16384, GridStrategy::Sort, 8));
        assert!(!g.is_folded(&q));
    }

    #[test]
    fn refits_come_every_so_many_steps_and_a_sample_runs_the_lag() {
        let mut r = RefitSchedule::new(100);
        // Unfolded: everything at once, never due.
        assert_eq!(r.chunk(0, 1000, false, false), 1000);
        assert!(!r.take_due(500, false));
        // Folded: up to the next refit, then due once.
        assert_eq!(r.chunk(0, 1000, true, false), 100);
        assert_eq!(r.chunk(60, 1000, true, false), 40);
        assert!(!r.take_due(99, true));
        assert!(r.take_due(100, true));
        assert_eq!(r.fitted_at, 100);
        assert!(!r.take_due(100, true));
        // While the sample is on its way: the lag.
        assert_eq!(r.chunk(100, 1000, true, true), REFIT_LAG);
        assert_eq!(r.chunk(100, 5, true, true), 5);
        // Past due (a long chunk): one step, never zero.
        assert_eq!(r.chunk(250, 1000, true, false), 1);
        assert_eq!(RefitSchedule::new(0).every, 1);
    }
}
