/*!
The loose uniform grid: cell size, dimensions, cell order and build strategy.

The cell is one particle diameter. Cell coordinates wrap modulo the grid's size per axis (the CUDA
sample's `& (size-1)` for its powers of two), so the grid need not cover the box: when the box
spans more cells than [`GridConfig::cell_cap`] allows, axes are shortened and far-apart cells share
a hash. With the linear order a size can be any number of cells (a fold into 101 cells stacks a
pile 101 cells tall onto nothing; the powers of two on each side, 64 and 128, would stack it or
leave another axis folded); the Morton order keeps powers of two.
Collisions stay correct (distances are checked), only the candidate lists grow, so which axes to
fold depends on where the particles are: [`GridConfig::fitted`] picks the sizes that stack the
fewest particles onto each other (a settled pile folds along gravity, a falling block across it),
and the simulation refits as the particles move. Without particles the longest axes are halved.
An axis is never smaller than 4 cells, so the 27 neighbours of a cell are distinct.
*/

use std::collections::HashMap;

use glam::{UVec3, Vec4};
use serde::{Deserialize, Serialize};

use crate::params::SimParams;

/// How the grid is built each step.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum GridStrategy {
    /// Counting sort by cell (count + rank, prefix scan, scatter): particles end in cell order.
    #[default]
    Sort,
    /// The whitepaper's fixed slots per cell, filled with atomics; overflow is counted.
    Atomic,
}

/// Order of cells in memory.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum CellOrder {
    /// `z*Gy*Gx + y*Gx + x`, the sample's hash.
    #[default]
    Linear,
    /// Bit-interleaved (Z-order) cell index.
    Morton,
}

/// Grid settings derived from the parameters and the particle count.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridConfig {
    /// Cells per axis, each >= 4 (powers of two for the Morton order).
    pub size: UVec3,
    /// Edge of a cell (one particle diameter), m.
    pub cell_size: f32,
    /// Cell order.
    pub order: CellOrder,
    /// Build strategy.
    pub strategy: GridStrategy,
    /// Slots per cell for [`GridStrategy::Atomic`].
    pub max_per_cell: u32,
}

/// Default slots per cell of the atomic grid. The sample used 4; a settled pile with overlaps
/// puts up to 5 or 6 particle centres in one cell, so 8 keeps overflow at zero for stable scenes.
pub const DEFAULT_MAX_PER_CELL: u32 = 8;

impl GridConfig {
    /// Grid for these parameters and `n` particles, not knowing where they are: the box's cells,
    /// the longest axes halved (rounded up) down to the cap; with the linear order the last cut
    /// stops at the cap (407^3 cells into 2^24: 204 x 204 x 403).
    pub fn new(p: &SimParams, n: u32, strategy: GridStrategy, order: CellOrder, max_per_cell: u32) -> Self {
        let cell_size = 2.0 * p.particle_radius;
        let mut size = Self::unfolded(p, order);
        let cap = Self::cell_cap(n);
        while (size.x as u64) * (size.y as u64) * (size.z as u64) > cap {
            let m = size.max_element();
            if m <= 4 {
                break;
            }
            let a = if size.x == m {
                0
            } else if size.y == m {
                1
            } else {
                2
            };
            let half = m.div_ceil(2).max(4);
            // The linear order takes the last cut only as far as the cap needs.
            let within = (cap / (size.x as u64 * size.y as u64 * size.z as u64 / m as u64)) as u32;
            size[a] = if order == CellOrder::Linear && within >= half { within } else { half };
        }
        Self { size, cell_size, order, strategy, max_per_cell: max_per_cell.max(1) }
    }

    /// The grid of [`Self::new`] with the folded axes picked for the particles at `pos` (all `n`
    /// of them or a sample). Each size within the cap is scored by its estimated candidates per
    /// particle ([`Self::candidates`]) plus, for the sorted grid, `cell_cost` per cell per
    /// particle ([`CELL_COST`]: the scan reads and writes every cell each step); of the sizes
    /// scoring within 2 % of the lowest, the default if it is one, else the one with the most
    /// cells (room for the particles to move). A box of more than 2^16 cells on an axis keeps
    /// the default.
    pub fn fitted(
        p: &SimParams,
        n: u32,
        strategy: GridStrategy,
        order: CellOrder,
        max_per_cell: u32,
        cell_cost: f64,
        pos: &[Vec4],
    ) -> Self {
        let grid = Self::new(p, n, strategy, order, max_per_cell);
        match FoldCosts::for_fit(p, &grid, n, pos) {
            Some(costs) => grid.best_fold(n, &costs, cell_cost),
            None => grid,
        }
    }

    /// This grid refitted to the particles at `pos` (a sample of the `n`): the [`Self::fitted`]
    /// grid with this grid's score and its own (candidates-equivalent per particle), `(grid,
    /// was, now)`, when it would score at least [`REFIT_GAIN`] lower; `None` to keep this one.
    pub fn refitted(&self, p: &SimParams, n: u32, cell_cost: f64, pos: &[Vec4]) -> Option<(Self, f64, f64)> {
        let default = Self::new(p, n, self.strategy, self.order, self.max_per_cell);
        let costs = FoldCosts::for_fit(p, &default, n, pos)?;
        let grid = default.best_fold(n, &costs, cell_cost);
        let weight = default.cell_weight(cell_cost);
        let (was, now) = (costs.score(self.size, n, weight), costs.score(grid.size, n, weight));
        (grid != *self && now < (1.0 - REFIT_GAIN) * was).then_some((grid, was, now))
    }

    /// `self` (the default for `n`) with the fold of lowest cost, see [`Self::fitted`]. The sizes
    /// tried per axis: the powers of two; with the linear order also the box's cells divided by
    /// 1 to [`FOLD_LAYERS`], rounded up (every fold that stacks the box that many times), and,
    /// given two axes, the third's largest size within the cap.
    fn best_fold(mut self, n: u32, costs: &FoldCosts, cell_cost: f64) -> Self {
        let full = costs.full;
        let weight = self.cell_weight(cell_cost);
        let cap = Self::cell_cap(n);
        let linear = self.order == CellOrder::Linear;
        let top = |a: usize| if linear { full[a] } else { full[a].next_power_of_two() };
        let tried: [Vec<u32>; 3] = [0, 1, 2].map(|a| {
            let mut m: Vec<u32> = (2..=top(a).ilog2()).map(|b| 1 << b).collect();
            if linear {
                m.extend((1..=FOLD_LAYERS).map(|k| full[a].div_ceil(k)));
            }
            m.retain(|&s| s >= 4 && s <= top(a));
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
        if linear {
            for c in 0..3 {
                let (a, b) = ((c + 1) % 3, (c + 2) % 3);
                for &sa in &tried[a] {
                    for &sb in &tried[b] {
                        let mut s = UVec3::ZERO;
                        (s[a], s[b]) = (sa, sb);
                        s[c] = (cap / (sa as u64 * sb as u64)).min(top(c) as u64) as u32;
                        sizes.push(s);
                    }
                }
            }
        }
        sizes.retain(|s| s.min_element() >= 4 && (s.x as u64) * (s.y as u64) * (s.z as u64) <= cap);
        let mut cache: [HashMap<u32, f64>; 3] = Default::default();
        let mut cost = |s: UVec3| -> f64 {
            let rel: f64 = (0..3).map(|a| *cache[a].entry(s[a]).or_insert_with(|| costs.axis(a, s[a]))).product();
            costs.weighted(rel, s, n, weight)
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

    /// The weight of a cell per particle in a fit's score: `cell_cost` for the sorted grid, none
    /// for the atomic grid (its slots overflow where the fold stacks particles).
    fn cell_weight(&self, cell_cost: f64) -> f64 {
        if self.strategy == GridStrategy::Sort {
            cell_cost
        } else {
            0.0
        }
    }

    /// Estimated candidates per particle (particles in the 27 neighbour cells, itself and the
    /// fold's aliases included) of this grid for `n` particles distributed as those at `pos` (all
    /// or a sample): the unfolded grid's, from the occupancy per axis as if the axes were
    /// independent, times [`Self::fold_cost`]. NaN without positions or for a box of more than
    /// 2^20 cells on an axis (which [`Self::fold_cost`] does not histogram either).
    pub fn candidates(&self, p: &SimParams, n: u32, pos: &[Vec4]) -> f64 {
        let full = Self::unfolded(p, CellOrder::Linear);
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
        let full = Self::unfolded(p, CellOrder::Linear);
        if full.max_element() > 1 << 20 {
            return 1.0;
        }
        FoldCosts::of(p, full, pos.len() as u32, pos).cost(self.size)
    }

    /// Whether the grid wraps inside the box (some far-apart cells share a hash).
    pub fn is_folded(&self, p: &SimParams) -> bool {
        self.size.cmplt(Self::unfolded(p, CellOrder::Linear)).any()
    }

    /// Cells per axis of a grid covering the box (at least 4; the Morton order's rounded up to
    /// powers of two).
    fn unfolded(p: &SimParams, order: CellOrder) -> UVec3 {
        let cells = ((p.world_max - p.world_min) / (2.0 * p.particle_radius)).ceil();
        let axis = |c: f32| {
            let c = c.clamp(4.0, (1u32 << 30) as f32) as u32;
            if order == CellOrder::Morton {
                c.next_power_of_two()
            } else {
                c
            }
        };
        UVec3::new(axis(cells.x), axis(cells.y), axis(cells.z))
    }

    /// Most cells a grid for `n` particles gets: 2^18 (the sample's 64^3) or 4 per particle.
    pub fn cell_cap(n: u32) -> u64 {
        (1u64 << 18).max(4 * (n as u64).next_power_of_two())
    }

    /// Refuses a grid the hash cannot index: an axis under 4 cells, a Morton order whose sizes
    /// are not powers of two, or more cells than a u32 counts. (The constructors make none.)
    pub fn check(&self) -> Result<(), crate::error::SimError> {
        let bad = |why: String| Err(crate::error::SimError::State(format!("grid {:?}: {why}", self.size.to_array())));
        if self.size.min_element() < 4 {
            return bad("every axis needs at least 4 cells".into());
        }
        if self.order == CellOrder::Morton && !self.size.to_array().iter().all(|s| s.is_power_of_two()) {
            return bad("the Morton order needs powers of two".into());
        }
        if (self.size.x as u64) * (self.size.y as u64) * (self.size.z as u64) >= u32::MAX as u64 {
            return bad("more cells than a u32 counts".into());
        }
        Ok(())
    }

    /// Total number of cells.
    pub fn num_cells(&self) -> u32 {
        self.size.x * self.size.y * self.size.z
    }

    /// log2 of the size per axis (for the Morton order, whose sizes are powers of two).
    pub fn bits(&self) -> UVec3 {
        UVec3::new(self.size.x.trailing_zeros(), self.size.y.trailing_zeros(), self.size.z.trailing_zeros())
    }
}

/// A refit moves to another fold only when it scores at least this fraction lower.
pub const REFIT_GAIN: f64 = 0.1;

/// What a cell of the sorted grid costs a step, in candidates of the collide, per particle: the
/// scan reads each cell's count and writes its start every step. Session 9 on the H200 (stage
/// times over the work counted on the host): the scan 6.7 ps per cell at 1M and 5.7 at 4M, the
/// collide 4.9 and 2.7 ps per candidate; 1.5 leans to candidates, whose count the fit estimates
/// less surely. A grid of 4 cells per particle then weighs as 6 candidates. The simulation
/// weighs cells only when asked ([`crate::sim::cell_cost`] says why).
pub const CELL_COST: f64 = 1.5;

/// The points a fit looks at for `particles`: each where it is and where it would be `horizon`
/// seconds on at its velocity (kept in the box), so that a grid fitted now leaves room for where
/// the particles go before the next refit (a layer rising off the floor, say). On the bench's
/// 4M scene it changed nothing measurable (the CPU twin's candidates at steps 400-600: 41.2,
/// 28.1, 34.9 against 41.2, 28.1, 35.3 fitted to the positions alone; BENCHMARKS.md, twelfth
/// round): the collapse's particles turn faster than a straight line follows.
pub fn fit_points(p: &SimParams, particles: &crate::engine::Particles, horizon: f32) -> Vec<Vec4> {
    let ahead = particles
        .pos
        .iter()
        .zip(&particles.vel)
        .map(|(q, v)| (q.truncate() + horizon * v.truncate()).clamp(p.world_min, p.world_max).extend(0.0));
    particles.pos.iter().copied().chain(ahead).collect()
}

/// Cells of a grid of `size` cells per axis.
fn cells(size: UVec3) -> f64 {
    size.x as f64 * size.y as f64 * size.z as f64
}

/// The most times a fitted fold of the linear order stacks the box's cells on an axis (its sizes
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
        let full = GridConfig::unfolded(p, CellOrder::Linear);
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

    /// Axis `a` folded to `size` cells: its pairs relative to the unfolded axis's. A size that
    /// is not a power of two and the Morton order's larger powers of two fold the same way,
    /// cell `k` onto `k mod size`.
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

    /// A fit's score of `size` for `n` particles: estimated candidates per particle plus
    /// `weight` per cell per particle.
    fn score(&self, size: UVec3, n: u32, weight: f64) -> f64 {
        self.weighted(self.cost(size), size, n, weight)
    }

    /// The score of `size` whose [`Self::cost`] is `rel`.
    fn weighted(&self, rel: f64, size: UVec3, n: u32, weight: f64) -> f64 {
        self.c0 * rel + weight * cells(size) / n.max(1) as f64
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
    fn cuda_sample_grid_is_64_cubed() {
        let g = GridConfig::new(&Preset::CudaSample.params(), 16384, GridStrategy::Sort, CellOrder::Linear, 8);
        assert_eq!(g.size, UVec3::splat(64));
        assert_eq!(g.cell_size, 1.0 / 32.0);
        assert_eq!(g.bits(), UVec3::splat(6));
    }

    #[test]
    fn large_boxes_are_capped_and_wrap() {
        let mut p = Preset::CudaSample.params();
        p.world_min = glam::Vec3::splat(-8.0);
        p.world_max = glam::Vec3::splat(8.0);
        let g = GridConfig::new(&p, 16384, GridStrategy::Sort, CellOrder::Linear, 8);
        assert!(g.num_cells() as u64 <= GridConfig::cell_cap(16384));
        assert!(g.size.min_element() >= 4);
        assert!(g.size.max_element() < 512);
        // A box of 2^17 cells a side is not fitted (2^16 is): the default stays.
        let pos = vec![Vec4::new(0.0, -1000.0, 0.0, 0.0); 64];
        for (half, fits) in [(2048.0, false), (1024.0, true)] {
            p.world_min = glam::Vec3::splat(-half);
            p.world_max = glam::Vec3::splat(half);
            let d = GridConfig::new(&p, 1 << 20, GridStrategy::Sort, CellOrder::Linear, 8);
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
        let d = GridConfig::new(&p, n, GridStrategy::Sort, CellOrder::Linear, 8);
        let f = GridConfig::fitted(&p, n, GridStrategy::Sort, CellOrder::Linear, 8, 0.0, &layer);
        assert_eq!(d.size, UVec3::new(128, 128, 256));
        assert!(f.num_cells() as u64 <= GridConfig::cell_cap(n));
        assert_eq!((f.size.x, f.size.z), (256, 256), "{:?}", f.size);
        assert!((d.fold_cost(&p, &layer) - 2.0).abs() < 0.05, "x folded once doubles the candidates: {}", d.fold_cost(&p, &layer));
        assert!((f.fold_cost(&p, &layer) - 1.0).abs() < 1e-9, "{}", f.fold_cost(&p, &layer));
        assert!(f.is_folded(&p) && d.is_folded(&p));
        // Refitting the default moves to the fitted grid (estimated x2 -> x1); the fitted one stays.
        let (g, was, now) = d.refitted(&p, n, 0.0, &layer).expect("a refit");
        assert_eq!(g, f);
        assert!((was / now - 2.0).abs() < 0.05, "{was} -> {now}");
        assert_eq!(f.refitted(&p, n, 0.0, &layer), None);
    }

    #[test]
    fn candidates_are_estimated_from_the_occupancy_per_axis() {
        // A lattice block of 20 x 10 x 30 cells: per axis k layers give (3k - 2) / k neighbour
        // layers on average, and a block's candidates are their product (axes independent).
        let p = big_box();
        let block = lattice(glam::Vec3::splat(-4.0), glam::Vec3::splat(-4.0) + glam::Vec3::new(20.0, 10.0, 30.0) / 32.0);
        let s = block.len() as u32;
        assert_eq!(s, 6000);
        let unfolded = GridConfig { size: UVec3::splat(256), ..GridConfig::new(&p, s, GridStrategy::Sort, CellOrder::Linear, 8) };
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
    fn the_sorted_grids_fit_weighs_its_cells() {
        // The settled layer of a_settled_layer_folds_the_vertical_axis (8 cells thick, 256 x 256):
        // candidates alone take the most cells that leave it unstacked (the cap, y 64); with
        // each cell weighed the fit takes fewer cells in y (the scan's work), x and z unfolded,
        // at a few % more candidates (the wrap puts the layer's top next to its bottom) and a
        // lower score. The atomic grid ignores the weight (its slots would overflow).
        let p = big_box();
        let n = 1 << 19;
        let layer = lattice(glam::Vec3::new(-4.0, -4.0, -4.0), glam::Vec3::new(4.0, -3.75, 4.0));
        assert_eq!(layer.len(), n as usize);
        let fit = |strategy, cost| GridConfig::fitted(&p, n, strategy, CellOrder::Linear, 8, cost, &layer);
        let (plain, weighed) = (fit(GridStrategy::Sort, 0.0), fit(GridStrategy::Sort, CELL_COST));
        assert_eq!(plain.num_cells() as u64, GridConfig::cell_cap(n), "{:?}", plain.size);
        assert_eq!((weighed.size.x, weighed.size.z), (256, 256), "{:?}", weighed.size);
        assert!(weighed.size.y >= 8 && weighed.num_cells() <= plain.num_cells() / 2, "{:?}", weighed.size);
        assert!(weighed.fold_cost(&p, &layer) < 1.15, "{}", weighed.fold_cost(&p, &layer));
        let score = |g: &GridConfig| g.candidates(&p, n, &layer) + CELL_COST * g.num_cells() as f64 / n as f64;
        assert!(score(&weighed) < score(&plain), "{} vs {}", score(&weighed), score(&plain));
        assert_eq!(fit(GridStrategy::Atomic, CELL_COST).size, fit(GridStrategy::Atomic, 0.0).size);
        // Refitting the plain fit with the weight moves to the weighed one.
        let (g, was, now) = plain.refitted(&p, n, CELL_COST, &layer).expect("a refit");
        assert_eq!(g, weighed);
        assert!((was - score(&plain)).abs() < 1e-6 && (now - score(&weighed)).abs() < 1e-6, "{was} -> {now}");
    }

    #[test]
    fn a_fit_leaves_room_for_where_the_particles_go() {
        // The settled layer again, every other row of it (in z) rising 40 cells within the
        // horizon. Fitted to where it is, the weighed grid folds y close to the layer's 8 cells,
        // which stacks the risen rows onto the staying ones; fitted to fit_points (where the
        // particles are and where they go), y holds both.
        let p = big_box();
        let n = 1 << 19;
        let layer = lattice(glam::Vec3::new(-4.0, -4.0, -4.0), glam::Vec3::new(4.0, -3.75, 4.0));
        let horizon = 0.5;
        let rise = glam::Vec4::new(0.0, 40.0 / 32.0 / horizon, 0.0, 0.0);
        let odd_row = |q: &Vec4| ((q.z - p.world_min.z) * 32.0) as i32 % 2 == 1;
        let vel: Vec<Vec4> = layer.iter().map(|q| if odd_row(q) { rise } else { Vec4::ZERO }).collect();
        let moving = crate::engine::Particles { pos: layer.clone(), vel: vel.clone() };
        let points = fit_points(&p, &moving, horizon);
        let later: Vec<Vec4> = layer.iter().zip(&vel).map(|(q, v)| *q + *v * horizon).collect();
        assert_eq!((points.len(), &points[layer.len()..]), (2 * layer.len(), &later[..]));
        let fit = |pos: &[Vec4]| GridConfig::fitted(&p, n, GridStrategy::Sort, CellOrder::Linear, 8, CELL_COST, pos);
        let (now, ahead) = (fit(&layer), fit(&points));
        assert!(now.fold_cost(&p, &later) > 1.3, "{:?}: {}", now.size, now.fold_cost(&p, &later));
        assert!(ahead.fold_cost(&p, &later) < 1.1 && ahead.fold_cost(&p, &layer) < 1.1, "{:?}", ahead.size);
        // At rest, the points count each particle twice: the same grid.
        let still = crate::engine::Particles { pos: layer.clone(), vel: vec![Vec4::ZERO; layer.len()] };
        assert_eq!(fit(&fit_points(&p, &still, horizon)), now);
        // Kept in the box.
        let away = crate::engine::Particles { pos: layer.clone(), vel: vec![Vec4::new(0.0, -100.0, 0.0, 0.0); layer.len()] };
        assert!(fit_points(&p, &away, horizon).iter().all(|q| q.y >= p.world_min.y));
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
        let f = GridConfig::fitted(&p, n, GridStrategy::Sort, CellOrder::Linear, 8, 0.0, &pile);
        assert!(f.size.y >= 90 && !f.size.y.is_power_of_two(), "{:?}", f.size);
        assert!(f.num_cells() as u64 <= GridConfig::cell_cap(n));
        assert!(f.fold_cost(&p, &pile) < 1.02, "{:?}: {}", f.size, f.fold_cost(&p, &pile));
        assert_eq!(GridConfig::new(&p, n, GridStrategy::Sort, CellOrder::Linear, 8).size, UVec3::new(204, 204, 403));
        assert_eq!(GridConfig::new(&p, n, GridStrategy::Sort, CellOrder::Morton, 8).size, UVec3::splat(256));
        let exact = GridConfig { size: UVec3::new(407, 101, 407), ..f };
        assert!((exact.fold_cost(&p, &pile) - 1.0).abs() < 1e-9, "{}", exact.fold_cost(&p, &pile));
        for size in [UVec3::new(512, 64, 512), UVec3::new(256, 128, 512)] {
            let g = GridConfig { size, ..f };
            assert!(g.fold_cost(&p, &pile) > 1.3, "{size}: {}", g.fold_cost(&p, &pile));
        }
        // The Morton order keeps powers of two.
        let m = GridConfig::fitted(&p, n, GridStrategy::Sort, CellOrder::Morton, 8, 0.0, &pile);
        assert!(m.size.to_array().iter().all(|s| s.is_power_of_two()), "{:?}", m.size);
    }

    #[test]
    fn grids_the_hash_cannot_index_are_refused() {
        let g = GridConfig::new(&Preset::CudaSample.params(), 16384, GridStrategy::Sort, CellOrder::Linear, 8);
        assert!(g.check().is_ok());
        assert!(GridConfig { size: UVec3::new(5, 7, 6), ..g }.check().is_ok());
        let morton = GridConfig { size: UVec3::new(8, 12, 8), order: CellOrder::Morton, ..g };
        assert!(morton.check().unwrap_err().to_string().contains("powers of two"));
        assert!(GridConfig { size: UVec3::new(3, 64, 64), ..g }.check().unwrap_err().to_string().contains("at least 4"));
        assert!(GridConfig { size: UVec3::splat(1 << 11), ..g }.check().unwrap_err().to_string().contains("u32"));
        // An engine refuses it and keeps what it had.
        let mut e = crate::cpu::CpuEngine::new();
        let p = crate::engine::Particles { pos: vec![glam::Vec4::ZERO; 4], vel: vec![glam::Vec4::ZERO; 4] };
        use crate::engine::Engine;
        e.load(&g, &p).unwrap();
        assert!(e.regrid(&morton).is_err());
        assert!(e.load(&morton, &p).is_err());
        assert_eq!(e.snapshot((0, 0.0)).unwrap().by_id().pos.len(), 4);
    }

    #[test]
    fn a_corner_block_keeps_the_default_and_an_unfolded_box_is_not_refitted() {
        // The grid reset's block (102 cells a side) at the low corner fits the default 128 x 128
        // x 256 unstacked, so the default stays.
        let p = big_box();
        let n = 1 << 20;
        let block = lattice(glam::Vec3::splat(-4.0), glam::Vec3::splat(-4.0 + 102.0 / 32.0));
        let f = GridConfig::fitted(&p, n, GridStrategy::Sort, CellOrder::Linear, 8, 0.0, &block);
        assert_eq!(f, GridConfig::new(&p, n, GridStrategy::Sort, CellOrder::Linear, 8));
        assert!((f.fold_cost(&p, &block) - 1.0).abs() < 1e-9);
        // A block twice as tall: folding y to 128 would stack it, x or z does not.
        let tall = lattice(glam::Vec3::splat(-4.0), glam::Vec3::new(-4.0 + 102.0 / 32.0, 4.0, -4.0 + 102.0 / 32.0));
        let f = GridConfig::fitted(&p, n, GridStrategy::Sort, CellOrder::Linear, 8, 0.0, &tall);
        assert_eq!(f.size.y, 256, "{:?}", f.size);
        assert!((f.fold_cost(&p, &tall) - 1.0).abs() < 1e-9);
        // The sample's box is not folded at all: nothing to fit.
        let q = Preset::CudaSample.params();
        let g = GridConfig::fitted(&q, 16384, GridStrategy::Sort, CellOrder::Linear, 8, 0.0, &tall);
        assert_eq!(g, GridConfig::new(&q, 16384, GridStrategy::Sort, CellOrder::Linear, 8));
        assert!(!g.is_folded(&q));
    }
}
