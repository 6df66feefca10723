/*!
The loose uniform grid: cell size, dimensions, cell order and build strategy.

The cell is one particle diameter. Dimensions are powers of two per axis and cell coordinates wrap
with `& (size-1)`, as in the CUDA sample, so the grid need not cover the box: when the box spans
more cells than [`GridConfig::cell_cap`] allows, axes are halved and far-apart cells share a hash.
Collisions stay correct (distances are checked), only the candidate lists grow, so which axes to
fold depends on where the particles are: [`GridConfig::fitted`] picks the sizes that stack the
fewest particles onto each other (a settled pile folds along gravity, a falling block across it),
and the simulation refits as the particles move. Without particles the longest axes are halved.
An axis is never smaller than 4 cells, so the 27 neighbours of a cell are distinct.
*/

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
    /// Cells per axis, each a power of two >= 4.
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
    /// the longest axes halved down to the cap.
    pub fn new(p: &SimParams, n: u32, strategy: GridStrategy, order: CellOrder, max_per_cell: u32) -> Self {
        let cell_size = 2.0 * p.particle_radius;
        let mut size = Self::unfolded(p);
        let cap = Self::cell_cap(n);
        while (size.x as u64) * (size.y as u64) * (size.z as u64) > cap {
            let m = size.max_element();
            if m <= 4 {
                break;
            }
            if size.x == m {
                size.x /= 2;
            } else if size.y == m {
                size.y /= 2;
            } else {
                size.z /= 2;
            }
        }
        Self { size, cell_size, order, strategy, max_per_cell: max_per_cell.max(1) }
    }

    /// The grid of [`Self::new`] with the folded axes picked for the particles at `pos`: of the
    /// sizes within the cap whose [`Self::fold_cost`] is within 2 % of the lowest, the default if
    /// it is one, else the one with the most cells (room for the particles to move). A box of
    /// more than 2^20 cells on an axis keeps the default.
    pub fn fitted(p: &SimParams, n: u32, strategy: GridStrategy, order: CellOrder, max_per_cell: u32, pos: &[Vec4]) -> Self {
        let grid = Self::new(p, n, strategy, order, max_per_cell);
        match FoldCosts::for_fit(p, &grid, pos) {
            Some(costs) => grid.best_fold(n, &costs),
            None => grid,
        }
    }

    /// This grid refitted to the particles at `pos` (a sample of the `n`): the [`Self::fitted`]
    /// grid with its estimated cost and this grid's, `(grid, was, now)`, when it would stack at
    /// least [`REFIT_GAIN`] fewer candidates; `None` to keep this one.
    pub fn refitted(&self, p: &SimParams, n: u32, pos: &[Vec4]) -> Option<(Self, f64, f64)> {
        let default = Self::new(p, n, self.strategy, self.order, self.max_per_cell);
        let costs = FoldCosts::for_fit(p, &default, pos)?;
        let grid = default.best_fold(n, &costs);
        let (was, now) = (costs.cost(self.size), costs.cost(grid.size));
        (grid != *self && now < (1.0 - REFIT_GAIN) * was).then_some((grid, was, now))
    }

    /// `self` (the default for `n`) with the fold of lowest cost, see [`Self::fitted`].
    fn best_fold(mut self, n: u32, costs: &FoldCosts) -> Self {
        let full = costs.full;
        let cap = Self::cell_cap(n);
        let bits = |a: u32| 2..=a.trailing_zeros();
        let sizes: Vec<UVec3> = bits(full.x)
            .flat_map(|x| bits(full.y).flat_map(move |y| bits(full.z).map(move |z| UVec3::new(1 << x, 1 << y, 1 << z))))
            .filter(|s| (s.x as u64) * (s.y as u64) * (s.z as u64) <= cap)
            .collect();
        let lowest = sizes.iter().map(|&s| costs.cost(s)).fold(costs.cost(self.size), f64::min);
        if costs.cost(self.size) > 1.02 * lowest {
            let good = sizes.into_iter().filter(|&s| costs.cost(s) <= 1.02 * lowest);
            // Most cells, then the least folded axis largest (balanced folds).
            if let Some(s) = good.max_by_key(|s| (s.x as u64 * s.y as u64 * s.z as u64, s.min_element())) {
                self.size = s;
            }
        }
        self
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
        FoldCosts::of(p, full, pos).cost(self.size)
    }

    /// Whether the grid wraps inside the box (some far-apart cells share a hash).
    pub fn is_folded(&self, p: &SimParams) -> bool {
        self.size != Self::unfolded(p)
    }

    /// Cells per axis (powers of two) of a grid covering the box.
    fn unfolded(p: &SimParams) -> UVec3 {
        let cells = ((p.world_max - p.world_min) / (2.0 * p.particle_radius)).ceil();
        UVec3::new(pow2(cells.x), pow2(cells.y), pow2(cells.z))
    }

    /// Most cells a grid for `n` particles gets: 2^18 (the sample's 64^3) or 4 per particle.
    pub fn cell_cap(n: u32) -> u64 {
        (1u64 << 18).max(4 * (n as u64).next_power_of_two())
    }

    /// Total number of cells.
    pub fn num_cells(&self) -> u32 {
        self.size.x * self.size.y * self.size.z
    }

    /// log2 of the size per axis.
    pub fn bits(&self) -> UVec3 {
        UVec3::new(self.size.x.trailing_zeros(), self.size.y.trailing_zeros(), self.size.z.trailing_zeros())
    }
}

/// A refit moves to another fold only when it stacks at least this fraction fewer candidates.
pub const REFIT_GAIN: f64 = 0.1;

/// Per axis, the fold cost of each power-of-two size: occupancy histogram of the particles over
/// the unfolded cells, folded modulo the size (see [`GridConfig::fold_cost`]).
struct FoldCosts {
    /// The unfolded grid's cells per axis.
    full: UVec3,
    /// `[axis][log2 size]`.
    by_bits: [Vec<f64>; 3],
}

impl FoldCosts {
    /// The costs for fitting `default`'s grid, or `None` when there is nothing to fit: the box is
    /// not folded, there are no positions, or an axis has more than 2^20 cells.
    fn for_fit(p: &SimParams, default: &GridConfig, pos: &[Vec4]) -> Option<Self> {
        let full = GridConfig::unfolded(p);
        (default.size != full && !pos.is_empty() && full.max_element() <= 1 << 20).then(|| Self::of(p, full, pos))
    }

    fn of(p: &SimParams, full: UVec3, pos: &[Vec4]) -> Self {
        let inv = 1.0 / (2.0 * p.particle_radius);
        let by_bits = [0, 1, 2].map(|a| {
            let len = full[a] as usize;
            let mut hist = vec![0f64; len];
            for q in pos {
                let c = ((q[a] - p.world_min[a]) * inv).floor();
                if c.is_finite() {
                    hist[(c.max(0.0) as usize).min(len - 1)] += 1.0;
                }
            }
            // Particles in a cell times those within one cell of it, with the axis wrapped at
            // `hist.len()` cells.
            let pairs = |h: &[f64]| -> f64 {
                let m = h.len();
                (0..m).map(|k| h[k] * (h[(k + m - 1) % m] + h[k] + h[(k + 1) % m])).sum()
            };
            let base = pairs(&hist).max(1.0);
            let mut out = vec![f64::INFINITY; len.trailing_zeros() as usize + 1];
            let mut folded = hist;
            for bits in (0..out.len()).rev() {
                out[bits] = pairs(&folded) / base;
                let half = folded.len() / 2;
                folded = (0..half).map(|k| folded[k] + folded[k + half]).collect();
            }
            out
        });
        Self { full, by_bits }
    }

    fn cost(&self, size: UVec3) -> f64 {
        (0..3).map(|a| self.by_bits[a][size[a].trailing_zeros() as usize]).product()
    }
}

fn pow2(cells: f32) -> u32 {
    (cells.max(4.0).min((1u32 << 30) as f32) as u32).next_power_of_two()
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
        let f = GridConfig::fitted(&p, n, GridStrategy::Sort, CellOrder::Linear, 8, &layer);
        assert_eq!(d.size, UVec3::new(128, 128, 256));
        assert!(f.num_cells() as u64 <= GridConfig::cell_cap(n));
        assert_eq!((f.size.x, f.size.z), (256, 256), "{:?}", f.size);
        assert!((d.fold_cost(&p, &layer) - 2.0).abs() < 0.05, "x folded once doubles the candidates: {}", d.fold_cost(&p, &layer));
        assert!((f.fold_cost(&p, &layer) - 1.0).abs() < 1e-9, "{}", f.fold_cost(&p, &layer));
        assert!(f.is_folded(&p) && d.is_folded(&p));
        // Refitting the default moves to the fitted grid (estimated x2 -> x1); the fitted one stays.
        let (g, was, now) = d.refitted(&p, n, &layer).expect("a refit");
        assert_eq!(g, f);
        assert!((was - 2.0).abs() < 0.05 && (now - 1.0).abs() < 1e-9, "{was} -> {now}");
        assert_eq!(f.refitted(&p, n, &layer), None);
    }

    #[test]
    fn a_corner_block_keeps_the_default_and_an_unfolded_box_is_not_refitted() {
        // The grid reset's block (102 cells a side) at the low corner fits the default 128 x 128
        // x 256 unstacked, so the default stays.
        let p = big_box();
        let n = 1 << 20;
        let block = lattice(glam::Vec3::splat(-4.0), glam::Vec3::splat(-4.0 + 102.0 / 32.0));
        let f = GridConfig::fitted(&p, n, GridStrategy::Sort, CellOrder::Linear, 8, &block);
        assert_eq!(f, GridConfig::new(&p, n, GridStrategy::Sort, CellOrder::Linear, 8));
        assert!((f.fold_cost(&p, &block) - 1.0).abs() < 1e-9);
        // A block twice as tall: folding y to 128 would stack it, x or z does not.
        let tall = lattice(glam::Vec3::splat(-4.0), glam::Vec3::new(-4.0 + 102.0 / 32.0, 4.0, -4.0 + 102.0 / 32.0));
        let f = GridConfig::fitted(&p, n, GridStrategy::Sort, CellOrder::Linear, 8, &tall);
        assert_eq!(f.size.y, 256, "{:?}", f.size);
        assert!((f.fold_cost(&p, &tall) - 1.0).abs() < 1e-9);
        // The sample's box is not folded at all: nothing to fit.
        let q = Preset::CudaSample.params();
        let g = GridConfig::fitted(&q, 16384, GridStrategy::Sort, CellOrder::Linear, 8, &tall);
        assert_eq!(g, GridConfig::new(&q, 16384, GridStrategy::Sort, CellOrder::Linear, 8));
        assert!(!g.is_folded(&q));
    }
}
