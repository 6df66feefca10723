/*!
The CPU reference: the same stages as the shaders, one Rust file per shader (same stem), run in
the same order on the same buffer layout, multi-threaded with rayon where a stage is per particle.
*/

pub mod collide;
pub mod granular;
pub mod hash;
pub mod integrate;
pub mod pack;
pub mod reorder;
pub mod scan;
pub mod stats;
pub mod wrench;

use std::collections::VecDeque;

use glam::Vec4;

use crate::bodies::Bodies;
use crate::engine::{Capacity, Engine, Sample};
use crate::error::SimError;
use crate::grid::{GridConfig, GridStrategy};
use crate::layout::{ContactHistory, SimUniforms, Wrench};
use crate::particles::{Particles, Snapshot};
use crate::pointcloud::{CloudRequest, PackedCloud};

/// Largest particle count of the CPU backend (64 Mi: about 3 GiB of state and scratch).
pub const MAX_PARTICLES: u64 = 1 << 26;

/// Host memory one particle takes, bytes, with everything around the engine: state and scratch
/// (pos, vel, spin twice: 96), ids, hashes, ranks (16), the contact slots twice (384), up to 4
/// cells of counts and starts (32), the reset it was loaded from and the snapshots in flight (48
/// each, up to 4).
pub const BYTES_PER_PARTICLE: u64 = 720;

/// Memory this process can still get, bytes: what the system has (`MemAvailable`), within the
/// process's address-space limit (`ulimit -v`, `prlimit --as`) less what it maps already;
/// `None` where neither says.
fn memory_available() -> Option<u64> {
    let kb_field = |text: &str, key: &str| -> Option<u64> {
        let line = text.lines().find(|l| l.starts_with(key))?;
        line.split_whitespace().nth(1)?.parse::<u64>().ok().map(|kb| kb * 1024)
    };
    let system = std::fs::read_to_string("/proc/meminfo").ok().and_then(|t| kb_field(&t, "MemAvailable:"));
    let limited = (|| {
        let limits = std::fs::read_to_string("/proc/self/limits").ok()?;
        let soft = limits.lines().find(|l| l.starts_with("Max address space"))?.split_whitespace().nth(3)?.parse::<u64>().ok()?;
        let mapped = kb_field(&std::fs::read_to_string("/proc/self/status").ok()?, "VmSize:")?;
        Some(soft.saturating_sub(mapped))
    })();
    match (system, limited) {
        (Some(a), Some(b)) => Some(a.min(b)),
        (a, b) => a.or(b),
    }
}

/// CPU engine: state plus the scratch buffers of the grid build.
#[derive(Default)]
pub struct CpuEngine {
    grid: Option<GridConfig>,
    pos: Vec<Vec4>,
    vel: Vec<Vec4>,
    ids: Vec<u32>,
    /// Angular velocities and radii (the granular laws').
    spin: Vec<Vec4>,
    /// Contact slots (the granular laws'; zero, untouched, under the seed's).
    history: Vec<ContactHistory>,
    /// Whether the last step ran a granular law (its snapshots carry the spins).
    granular: bool,
    /// Contacts that found no slot, since the load.
    contact_overflow: u32,
    // Scratch, reused every step.
    spin_b: Vec<Vec4>,
    history_b: Vec<ContactHistory>,
    pos_b: Vec<Vec4>,
    vel_b: Vec<Vec4>,
    ids_b: Vec<u32>,
    hashes: Vec<u32>,
    ranks: Vec<u32>,
    counts: Vec<u32>,
    starts: Vec<u32>,
    /// The occupied cells of a sparse scan.
    firsts: Vec<u32>,
    slots: Vec<u32>,
    overflow: u32,
    pending: VecDeque<Snapshot>,
    /// Clouds packed and not yet taken (at most 2).
    clouds: VecDeque<Result<PackedCloud, SimError>>,
    /// Statistics computed and not yet taken (at most 2).
    stats: VecDeque<crate::stats::StateStats>,
    /// The collider spheres and their links.
    bodies: Bodies,
    /// Each link's impulse since the last take.
    impulses: Vec<Wrench>,
}

impl CpuEngine {
    /// An empty engine; call [`Engine::load`].
    pub fn new() -> Self {
        Self::default()
    }

    /// The counting sort: hash, scan, reorder into `pos_b`/`vel_b` (and, for a granular law,
    /// the spins and contact slots into `spin_b`/`history_b`), the ids following. `counts` is all
    /// zero before: zeroed at load and by each reorder.
    fn sort(&mut self, u: &SimUniforms) {
        hash::hash_count(u, &self.pos, &mut self.hashes, &mut self.ranks, &mut self.counts);
        let cells = self.counts.len();
        if cells > scan::SPARSE_CELLS_PER_PARTICLE * self.pos.len() {
            // A few particles in a large box: the starts from the occupied cells.
            let firsts = self.hashes.iter().zip(&self.ranks).filter(|(_, &r)| r == 0).map(|(&h, _)| h);
            self.firsts.clear();
            self.firsts.extend(firsts);
            scan::sparse_scan(&self.counts, &mut self.firsts, &mut self.starts[..cells]);
        } else {
            scan::exclusive_scan(&self.counts, &mut self.starts[..cells]);
        }
        let src = reorder::Unsorted {
            hashes: &self.hashes,
            ranks: &self.ranks,
            starts: &self.starts,
            pos: &self.pos,
            vel: &self.vel,
            ids: &self.ids,
        };
        if self.granular {
            reorder::scatter(&src, &self.spin, &mut self.spin_b);
            reorder::scatter(&src, &self.history, &mut self.history_b);
        }
        reorder::reorder(&src, &mut self.counts, &mut self.pos_b, &mut self.vel_b, &mut self.ids_b);
        std::mem::swap(&mut self.ids, &mut self.ids_b);
    }

    /// One step of a granular law (sorted grid only: `Simulation` refuses the atomic one):
    /// the sort, then collide and integrate at once.
    fn step_granular(&mut self, u: &SimUniforms) {
        self.sort(u);
        let sorted = granular::Sorted {
            pos: &self.pos_b,
            vel: &self.vel_b,
            spin: &self.spin_b,
            history: &self.history_b,
            ids: &self.ids,
            starts: &self.starts,
        };
        let next = granular::Next { pos: &mut self.pos, vel: &mut self.vel, spin: &mut self.spin, history: &mut self.history };
        let out = granular::step(u, &self.bodies, &sorted, next, self.bodies.measured);
        if !out.links.is_empty() {
            self.impulses.resize(self.bodies.links.len(), Wrench::default());
            granular::accumulate(u, &self.bodies, &out.links, &mut self.impulses);
        }
        self.contact_overflow += out.overflow;
        self.overflow = 0;
    }

    /// One whole step, in the shaders' order: hash, (scan, reorder,) collide, integrate.
    fn step_once(&mut self, u: &SimUniforms, strategy: GridStrategy) {
        self.granular = u.contact_model != 0;
        if self.granular {
            return self.step_granular(u);
        }
        match strategy {
            GridStrategy::Sort => {
                self.sort(u);
                // Sorted state in pos_b/vel_b; collide writes new velocities, integrate positions.
                // (The links' wrench comes with the contacts: no second pass over the spheres' cells.)
                if let Some(links) = collide::collide_sorted(u, &self.bodies, &self.pos_b, &self.vel_b, &self.starts, &mut self.vel) {
                    self.impulses.resize(self.bodies.links.len(), Wrench::default());
                    wrench::add_links(u, &self.bodies, &links, &mut self.impulses);
                }
                integrate::integrate_into(u, &self.pos_b, &mut self.pos, &mut self.vel);
                self.overflow = 0;
            }
            GridStrategy::Atomic => {
                self.counts.fill(0);
                self.overflow = hash::hash_slots(u, &self.pos, &mut self.counts, &mut self.slots);
                collide::collide_slots(u, &self.bodies, &self.pos, &self.vel, &self.counts, &self.slots, &mut self.vel_b);
                if self.bodies.measured && !self.bodies.spheres.is_empty() {
                    self.impulses.resize(self.bodies.links.len(), Wrench::default());
                    let cells = wrench::Cells::Slots { counts: &self.counts, slots: &self.slots };
                    wrench::accumulate(u, &self.bodies, &self.pos, &self.vel, cells, &mut self.impulses);
                }
                integrate::integrate_into(u, &self.pos, &mut self.pos_b, &mut self.vel_b);
                std::mem::swap(&mut self.pos, &mut self.pos_b);
                std::mem::swap(&mut self.vel, &mut self.vel_b);
            }
        }
    }

    fn copy(&self, tag: (u64, f64)) -> Snapshot {
        let spin = if self.granular { self.spin.clone() } else { Vec::new() };
        Snapshot {
            particles: Particles { pos: self.pos.clone(), vel: self.vel.clone(), spin },
            ids: self.ids.clone(),
            grid_overflow: self.overflow,
            step: tag.0,
            sim_time: tag.1,
        }
    }
}

impl Engine for CpuEngine {
    fn name(&self) -> String {
        format!("cpu ({} threads)", rayon::current_num_threads())
    }

    fn max_particles(&self, _grid: &GridConfig) -> Capacity {
        // What is loaded now is freed by a reload: count it as available.
        let held = self.pos.len() as u64 * BYTES_PER_PARTICLE;
        match memory_available() {
            Some(free) if (free + held) / BYTES_PER_PARTICLE < MAX_PARTICLES => Capacity {
                max: (free + held) / BYTES_PER_PARTICLE,
                why: format!(
                    "about {BYTES_PER_PARTICLE} B per particle, {:.1} GiB of memory available",
                    (free + held) as f64 / (1u64 << 30) as f64
                ),
            },
            _ => Capacity { max: MAX_PARTICLES, why: "the CPU backend's limit".into() },
        }
    }

    fn load(&mut self, grid: &GridConfig, particles: &Particles) -> Result<(), SimError> {
        grid.check()?;
        let n = particles.len();
        let cells = grid.num_cells() as usize;
        self.grid = Some(*grid);
        self.pos = particles.pos.clone();
        self.vel = particles.vel.clone();
        self.spin = (0..n).map(|i| particles.spin_of(i, 0.0)).collect();
        self.spin_b = vec![Vec4::ZERO; n];
        self.history = vec![ContactHistory::default(); n];
        self.history_b = vec![ContactHistory::default(); n];
        // A loaded granular state is one until a step says otherwise (its snapshots carry spins).
        self.granular = !particles.spin.is_empty();
        self.contact_overflow = 0;
        self.ids = (0..n as u32).collect();
        self.pos_b = vec![Vec4::ZERO; n];
        self.vel_b = vec![Vec4::ZERO; n];
        self.ids_b = vec![0; n];
        self.hashes = vec![0; n];
        self.ranks = vec![0; n];
        self.counts = vec![0; cells];
        self.starts = vec![0; cells + 1];
        self.starts[cells] = n as u32;
        self.slots = match grid.strategy {
            GridStrategy::Atomic => vec![0; cells * grid.max_per_cell as usize],
            GridStrategy::Sort => Vec::new(),
        };
        self.overflow = 0;
        self.pending.clear();
        self.clouds.clear();
        self.stats.clear();
        self.impulses.clear();
        Ok(())
    }

    fn write(&mut self, start: usize, particles: &Particles) -> Result<(), SimError> {
        let end = start + particles.len();
        if end > self.pos.len() {
            return Err(SimError::State(format!("write of {end} particles into {}", self.pos.len())));
        }
        self.pos[start..end].copy_from_slice(&particles.pos);
        self.vel[start..end].copy_from_slice(&particles.vel);
        // New particles: no spin (their slot's radius kept unless given), no contacts.
        for (k, s) in self.spin[start..end].iter_mut().enumerate() {
            *s = particles.spin_of(k, s.w);
        }
        self.history[start..end].fill(ContactHistory::default());
        Ok(())
    }

    fn step(&mut self, u: &SimUniforms, steps: u32) -> Result<(), SimError> {
        let strategy = self.grid.ok_or_else(|| SimError::State("engine not loaded".into()))?.strategy;
        for _ in 0..steps {
            self.step_once(u, strategy);
        }
        Ok(())
    }

    fn sample(&mut self, max: usize) -> Result<Sample, SimError> {
        let stride = crate::engine::sample_stride(self.pos.len(), max);
        let every = |v: &[glam::Vec4]| v.iter().step_by(stride).copied().collect();
        Ok(Sample::ready(Particles::new(every(&self.pos), every(&self.vel))))
    }

    fn regrid(&mut self, grid: &GridConfig) -> Result<(), SimError> {
        // Each step rebuilds the grid from scratch; only the cell arrays follow the cell count.
        grid.check()?;
        let cells = grid.num_cells() as usize;
        self.grid = Some(*grid);
        self.counts = vec![0; cells];
        self.starts = vec![0; cells + 1];
        self.starts[cells] = self.pos.len() as u32;
        if grid.strategy == GridStrategy::Atomic {
            self.slots = vec![0; cells * grid.max_per_cell as usize];
        }
        Ok(())
    }

    fn request_snapshot(&mut self, tag: (u64, f64)) -> Result<bool, SimError> {
        if self.pending.len() >= 2 {
            return Ok(false);
        }
        let s = self.copy(tag);
        self.pending.push_back(s);
        Ok(true)
    }

    fn poll_snapshot(&mut self) -> Result<Option<Snapshot>, SimError> {
        Ok(self.pending.pop_front())
    }

    fn snapshot(&mut self, tag: (u64, f64)) -> Result<Snapshot, SimError> {
        Ok(self.copy(tag))
    }

    fn request_cloud(&mut self, request: CloudRequest, tag: (u64, f64)) -> Result<bool, SimError> {
        if self.clouds.len() >= 2 {
            return Ok(false);
        }
        let spin: &[Vec4] = if self.granular { &self.spin } else { &[] };
        let c = pack::pack((&self.pos, &self.vel, spin), &self.ids, request, tag).map_err(|e| SimError::State(e.to_string()));
        self.clouds.push_back(c);
        Ok(true)
    }

    fn poll_cloud(&mut self) -> Result<Option<PackedCloud>, SimError> {
        self.clouds.pop_front().transpose()
    }

    fn request_stats(&mut self) -> Result<bool, SimError> {
        if self.stats.len() >= 2 {
            return Ok(false);
        }
        let stats = stats::state_stats(&self.pos, &self.vel);
        let (grid_overflow, contact_overflow) = (self.overflow, self.contact_overflow);
        self.stats.push_back(crate::stats::StateStats { stats, grid_overflow, contact_overflow });
        Ok(true)
    }

    fn poll_stats(&mut self) -> Result<Option<crate::stats::StateStats>, SimError> {
        Ok(self.stats.pop_front())
    }

    fn set_bodies(&mut self, bodies: &Bodies) -> Result<(), SimError> {
        if bodies.links.len() != self.bodies.links.len() {
            self.impulses.clear();
        }
        self.bodies.clone_from(bodies);
        Ok(())
    }

    fn take_impulses(&mut self) -> Result<Vec<Wrench>, SimError> {
        let mut out = std::mem::take(&mut self.impulses);
        out.resize(self.bodies.links.len(), Wrench::default());
        Ok(out)
    }

    fn as_any_mut(&mut self) -> &mut dyn std::any::Any {
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Preset;

    #[test]
    fn a_grid_the_hash_cannot_index_is_refused_and_changes_nothing() {
        let g = GridConfig::new(&Preset::CudaSample.params(), 16384, GridStrategy::Sort, 8);
        let thin = GridConfig { size: glam::UVec3::new(3, 64, 64), ..g };
        let mut e = CpuEngine::new();
        let p = Particles::new(vec![Vec4::ZERO; 4], vec![Vec4::ZERO; 4]);
        e.load(&g, &p).unwrap();
        assert!(e.regrid(&thin).is_err());
        assert!(e.load(&thin, &p).is_err());
        assert_eq!(e.snapshot((0, 0.0)).unwrap().by_id().pos.len(), 4);
    }

    #[test]
    fn the_statistics_asked_for_are_those_of_a_copy() {
        let p = Preset::CudaSample.params();
        let mut sim = crate::sim::Simulation::new(Box::new(CpuEngine::new()), p, 4096, Default::default(), 3).unwrap();
        sim.step(40).unwrap();
        assert!(sim.request_stats().unwrap());
        let crate::stats::StateStats { stats, grid_overflow: overflow, .. } =
            sim.poll_stats().unwrap().expect("the CPU engine has them at once");
        let copy = sim.snapshot().unwrap();
        assert_eq!((stats, overflow), (crate::stats::Stats::of(&copy.particles), copy.grid_overflow));
        assert!(stats.ke_per_particle > 0.0 && stats.finite, "a falling block: {stats:?}");
    }
}
