/*!
The loose uniform grid: cell size, dimensions and build strategy; cells in the sample's linear
order (`z*Gy*Gx + y*Gx + x`).

The cell is one particle diameter. Cell coordinates wrap modulo the grid's size per axis (the CUDA
sample's `& (size-1)` for its powers of two), so the grid need not cover the box: when the box
spans more cells than [`GridConfig::cell_cap`] allows, axes are shortened and far-apart cells share
a hash. A size can be any number of cells (a fold into 101 cells stacks a pile 101 cells tall
onto nothing; the powers of two on each side, 64 and 128, would stack it or leave another axis
folded).
Collisions stay correct (distances are checked), only the candidate lists grow, so which axes to
fold depends on where the particles are: [`GridConfig::fitted`] picks the sizes that stack the
fewest particles onto each other (a settled pile folds along gravity, a falling block across it),
and the simulation refits as the particles move (`grid/fit.rs`: the fit and its schedule). Without
particles the longest axes are halved. An axis is never smaller than 4 cells, so the 27
neighbours of a cell are distinct.
*/

mod fit;

pub use fit::{RefitSchedule, FOLD_LAYERS, REFIT_GAIN, REFIT_LAG, REFIT_SAMPLE, REFIT_STEPS};

use glam::UVec3;
use serde::{Deserialize, Serialize};

use crate::params::SimParams;

/// How the grid is built each step.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum GridStrategy {
    /// Counting sort by cell (count + rank, prefix scan, scatter): particles end in cell order.
    #[default]
    Sort,
    /// The whitepaper's fixed slots per cell, filled with atomics; overflow is counted.
    Atomic,
}

impl std::str::FromStr for GridStrategy {
    type Err = crate::params::ChoiceError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        crate::params::by_name(s, &[("sort", Self::Sort), ("atomic", Self::Atomic)])
    }
}

/// Grid settings derived from the parameters and the particle count.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridConfig {
    /// Cells per axis, each >= 4.
    pub size: UVec3,
    /// Edge of a cell (one particle diameter), m.
    pub cell_size: f32,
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
    /// the longest axes halved (rounded up) down to the cap, the last cut only as far as the cap
    /// needs (407^3 cells into 2^24: 204 x 204 x 403).
    pub fn new(p: &SimParams, n: u32, strategy: GridStrategy, max_per_cell: u32) -> Self {
        let cell_size = 2.0 * p.particle_radius;
        let mut size = Self::unfolded(p);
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
            let within = (cap / (size.x as u64 * size.y as u64 * size.z as u64 / m as u64)) as u32;
            size[a] = if within >= half { within } else { half };
        }
        Self { size, cell_size, strategy, max_per_cell: max_per_cell.max(1) }
    }

    /// Whether the grid wraps inside the box (some far-apart cells share a hash).
    pub fn is_folded(&self, p: &SimParams) -> bool {
        self.size.cmplt(Self::unfolded(p)).any()
    }

    /// Cells per axis of a grid covering the box (at least 4).
    pub(crate) fn unfolded(p: &SimParams) -> UVec3 {
        let cells = ((p.world_max - p.world_min) / (2.0 * p.particle_radius)).ceil();
        let axis = |c: f32| c.clamp(4.0, (1u32 << 30) as f32) as u32;
        UVec3::new(axis(cells.x), axis(cells.y), axis(cells.z))
    }

    /// Most cells a grid for `n` particles gets: 2^18 (the sample's 64^3) or 4 per particle.
    pub fn cell_cap(n: u32) -> u64 {
        (1u64 << 18).max(4 * (n as u64).next_power_of_two())
    }

    /// Refuses a grid the hash cannot index: an axis under 4 cells, or more cells than a u32
    /// counts. (The constructors make none.)
    pub fn check(&self) -> Result<(), crate::error::SimError> {
        let bad = |why: String| Err(crate::error::SimError::State(format!("grid {:?}: {why}", self.size.to_array())));
        if self.size.min_element() < 4 {
            return bad("every axis needs at least 4 cells".into());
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
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Preset;

    #[test]
    fn cuda_sample_grid_is_64_cubed() {
        let g = GridConfig::new(&Preset::CudaSample.params(), 16384, GridStrategy::Sort, 8);
        assert_eq!(g.size, UVec3::splat(64));
        assert_eq!(g.cell_size, 1.0 / 32.0);
    }

    #[test]
    fn grids_the_hash_cannot_index_are_refused() {
        let g = GridConfig::new(&Preset::CudaSample.params(), 16384, GridStrategy::Sort, 8);
        assert!(g.check().is_ok());
        assert!(GridConfig { size: UVec3::new(5, 7, 6), ..g }.check().is_ok());
        assert!(GridConfig { size: UVec3::new(3, 64, 64), ..g }.check().unwrap_err().to_string().contains("at least 4"));
        assert!(GridConfig { size: UVec3::splat(1 << 11), ..g }.check().unwrap_err().to_string().contains("u32"));
    }
}
