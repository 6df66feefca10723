/*!
Rust side of `shaders/collide.wgsl`: contacts on the sorted grid or the atomic slots, then the
Euler step (integrate is fused into collide).
*/

use crate::gpu::resources::{self, slot, Bind, Table};
use crate::gpu::shaders;
use crate::gpu::state::SimBuffers;
use crate::grid::GridStrategy;
use crate::stages::Tuning;

/// Default threads per workgroup of the one-thread-per-particle collides (the `WG_COLLIDE`
/// pipeline constant of `shaders/collide.wgsl`).
pub const WG_COLLIDE: u32 = 64;

/// How many threads share one particle's neighbourhood in the sorted collide.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum CollideThreads {
    /// One thread sums all 27 cells (`collide_sorted`).
    One,
    /// Three threads, one per z slab of 9 cells (`collide_slabs`).
    Slabs,
    /// Nine threads, one per row of 3 cells (`collide_rows`).
    Rows,
}

impl CollideThreads {
    /// Every variant.
    pub const ALL: [Self; 3] = [Self::One, Self::Slabs, Self::Rows];

    /// The default for `n` particles (measured in BENCHMARKS.md): split the neighbourhood while
    /// one thread per particle cannot fill the GPU.
    pub fn default_for(n: u32) -> Self {
        if n <= ROWS_MAX_PARTICLES {
            Self::Rows
        } else if n <= SPLIT_MAX_PARTICLES {
            Self::Slabs
        } else {
            Self::One
        }
    }

    /// `one`, `slabs` or `rows`.
    pub fn parse(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|t| t.name() == s)
    }

    /// The name `parse` takes.
    pub fn name(self) -> &'static str {
        match self {
            Self::One => "one",
            Self::Slabs => "slabs",
            Self::Rows => "rows",
        }
    }

    /// Particles per workgroup (`collide_split`'s `per_group`); `wg` is the one-thread size.
    fn particles_per_group(self, wg: u32) -> u32 {
        match self {
            Self::One => wg,
            Self::Slabs => 64,
            Self::Rows => 28,
        }
    }
}

/// Counts up to this split the neighbourhood by default (measured in BENCHMARKS.md).
pub const SPLIT_MAX_PARTICLES: u32 = 1 << 18;

/// Counts up to this split it by rows (nine threads per particle) by default.
pub const ROWS_MAX_PARTICLES: u32 = 1 << 16;

/// Whether variant `t` marks its contacts in a bit mask first: as `tuning` says, else only the
/// one-thread collide (H200: −7…−11% collide at >= 1M there; the split collides gain nothing).
fn contact_mask(tuning: &Tuning, t: CollideThreads) -> bool {
    tuning.contact_mask.unwrap_or(t == CollideThreads::One)
}

/// The collide stage's bindings: the sorted grid's collides (one thread, slabs, rows; they
/// also count the next step's cells) and the atomic grid's.
pub const TABLES: &[Table] = &[
    Table {
        entries: &["collide_sorted", "collide_slabs", "collide_rows"],
        slots: &[
            slot(0, "params", Bind::Uniform),
            slot(1, "pos", Bind::Read),
            slot(2, "vel", Bind::Read),
            slot(4, "cell_start", Bind::Read),
            slot(6, "pos_out", Bind::ReadWrite),
            slot(7, "vel_out", Bind::ReadWrite),
            slot(8, "next_counts", Bind::ReadWrite),
            slot(11, "next_block_totals", Bind::ReadWrite),
            slot(12, "spheres", Bind::Read),
            slot(13, "broad", Bind::Read),
        ],
    },
    Table {
        entries: &["collide_slots"],
        slots: &[
            slot(0, "params", Bind::Uniform),
            slot(1, "pos", Bind::Read),
            slot(2, "vel", Bind::Read),
            slot(3, "counts", Bind::Read),
            slot(5, "slots", Bind::Read),
            slot(6, "pos_out", Bind::ReadWrite),
            slot(7, "vel_out", Bind::ReadWrite),
            slot(12, "spheres", Bind::Read),
            slot(13, "broad", Bind::Read),
        ],
    },
];
const SORTED: &Table = &TABLES[0];
const SLOTS: &Table = &TABLES[1];

/// The collide stage.
pub struct Collide {
    sorted: [wgpu::ComputePipeline; 3],
    slots: wgpu::ComputePipeline,
    sorted_bgl: wgpu::BindGroupLayout,
    slots_bgl: wgpu::BindGroupLayout,
    /// Threads per workgroup of the one-thread collides.
    wg: u32,
}

impl Collide {
    /// Compiles the stage with `tuning`'s pipeline constants.
    pub fn new(device: &wgpu::Device, tuning: &Tuning) -> Self {
        let m = shaders::module(device, "collide", tuning.loop_bounds);
        let (sorted_bgl, slots_bgl) = (SORTED.layout(device), SLOTS.layout(device));
        let wg = ("WG_COLLIDE", tuning.wg_collide as f64);
        let sorted = CollideThreads::ALL.map(|t| {
            let entry = match t {
                CollideThreads::One => "collide_sorted",
                CollideThreads::Slabs => "collide_slabs",
                CollideThreads::Rows => "collide_rows",
            };
            let constants = [wg, ("CONTACT_MASK", contact_mask(tuning, t) as u32 as f64)];
            resources::pipeline_with(device, &m, entry, &sorted_bgl, &constants)
        });
        Self {
            sorted,
            slots: resources::pipeline_with(device, &m, "collide_slots", &slots_bgl, &[wg]),
            sorted_bgl,
            slots_bgl,
            wg: tuning.wg_collide,
        }
    }

    /// Bind group reading state `i` (`pos[i]`, `vel[i]`) and writing state `1-i`.
    pub fn bind(&self, device: &wgpu::Device, b: &SimBuffers, i: usize) -> wgpu::BindGroup {
        let (pos, vel) = (b.pos[i].bind(), b.vel[i].bind());
        let (pos_out, vel_out) = (b.pos[1 - i].bind(), b.vel[1 - i].bind());
        let bodies = [b.bodies.spheres.bind(), b.bodies.broad.bind()];
        match b.grid.strategy {
            GridStrategy::Sort => {
                let grid = [b.starts.bind(), pos_out, vel_out, b.counts.bind(), b.block_totals().bind()];
                let all: Vec<_> = [b.uniforms(), pos, vel].into_iter().chain(grid).chain(bodies).collect();
                SORTED.bind(device, &self.sorted_bgl, &all)
            }
            GridStrategy::Atomic => {
                let grid = [b.counts.bind(), b.slots.bind(), pos_out, vel_out];
                let all: Vec<_> = [b.uniforms(), pos, vel].into_iter().chain(grid).chain(bodies).collect();
                SLOTS.bind(device, &self.slots_bgl, &all)
            }
        }
    }

    /// Records the dispatch; `threads` picks the sorted collide's variant.
    pub fn encode(&self, pass: &mut wgpu::ComputePass, bg: &wgpu::BindGroup, b: &SimBuffers, threads: CollideThreads) {
        pass.set_bind_group(0, bg, &[]);
        let per_group = match b.grid.strategy {
            GridStrategy::Sort => {
                pass.set_pipeline(&self.sorted[threads as usize]);
                threads.particles_per_group(self.wg)
            }
            GridStrategy::Atomic => {
                pass.set_pipeline(&self.slots);
                self.wg
            }
        };
        let (x, y) = resources::groups(b.n as u64, per_group as u64);
        pass.dispatch_workgroups(x, y, 1);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_variant_follows_the_measured_crossovers() {
        // BENCHMARKS.md, H200: rows fastest up to 65,536, slabs at 262,144, one thread above.
        let picks = [16_384, 65_536, 65_537, 262_144, 1 << 20].map(CollideThreads::default_for);
        use CollideThreads::*;
        assert_eq!(picks, [Rows, Rows, Slabs, Slabs, One]);
    }

    #[test]
    fn contact_mask_by_variant_unless_forced() {
        let by_variant = CollideThreads::ALL.map(|t| contact_mask(&Tuning::default(), t));
        assert_eq!(by_variant, [true, false, false]);
        for forced in [false, true] {
            let tuning = Tuning { contact_mask: Some(forced), ..Tuning::default() };
            assert!(CollideThreads::ALL.iter().all(|&t| contact_mask(&tuning, t) == forced));
        }
    }
}
