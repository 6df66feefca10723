/*!
The loose uniform grid: cell size, dimensions, cell order and build strategy.

The cell is one particle diameter. Dimensions are powers of two per axis and cell coordinates wrap
with `& (size-1)`, as in the CUDA sample, so the grid need not cover the box: when the box spans
more cells than [`GridConfig::cell_cap`] allows, the longest axes are halved and far-apart cells
share a hash. Collisions stay correct (distances are checked), only the candidate lists grow.
An axis is never smaller than 4 cells, so the 27 neighbours of a cell are distinct.
*/

use glam::UVec3;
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
    /// Grid for these parameters and `n` particles.
    pub fn new(p: &SimParams, n: u32, strategy: GridStrategy, order: CellOrder, max_per_cell: u32) -> Self {
        let cell_size = 2.0 * p.particle_radius;
        let cells = ((p.world_max - p.world_min) / cell_size).ceil();
        let mut size = UVec3::new(pow2(cells.x), pow2(cells.y), pow2(cells.z));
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
}
