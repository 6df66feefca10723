/*!
The CPU reference: the same stages as the shaders, one Rust file per shader (same stem), run in
the same order on the same buffer layout, multi-threaded with rayon where a stage is per particle.
*/

pub mod collide;
pub mod hash;
pub mod integrate;
pub mod reorder;
pub mod scan;

use std::collections::VecDeque;

use glam::Vec4;

use crate::engine::{Engine, Particles, Sample, Snapshot};
use crate::error::SimError;
use crate::grid::{GridConfig, GridStrategy};
use crate::layout::SimUniforms;

/// Largest particle count of the CPU backend (64 Mi: about 3 GiB of state and scratch).
pub const MAX_PARTICLES: u64 = 1 << 26;

/// CPU engine: state plus the scratch buffers of the grid build.
#[derive(Default)]
pub struct CpuEngine {
    grid: Option<GridConfig>,
    pos: Vec<Vec4>,
    vel: Vec<Vec4>,
    ids: Vec<u32>,
    // Scratch, reused every step.
    pos_b: Vec<Vec4>,
    vel_b: Vec<Vec4>,
    ids_b: Vec<u32>,
    hashes: Vec<u32>,
    ranks: Vec<u32>,
    counts: Vec<u32>,
    starts: Vec<u32>,
    slots: Vec<u32>,
    overflow: u32,
    pending: VecDeque<Snapshot>,
    /// A GPU for rendering, opened on first use.
    renderer: Option<(crate::gpu::context::GpuContext, crate::render::Renderer)>,
}

impl CpuEngine {
    /// An empty engine; call [`Engine::load`].
    pub fn new() -> Self {
        Self::default()
    }

    /// One whole step, in the shaders' order: hash, (scan, reorder,) collide, integrate.
    fn step_once(&mut self, u: &SimUniforms, strategy: GridStrategy) {
        match strategy {
            GridStrategy::Sort => {
                // `counts` is all zero here: zeroed at load and by each reorder.
                hash::hash_count(u, &self.pos, &mut self.hashes, &mut self.ranks, &mut self.counts);
                let cells = self.counts.len();
                scan::exclusive_scan(&self.counts, &mut self.starts[..cells]);
                let src = reorder::Unsorted {
                    hashes: &self.hashes,
                    ranks: &self.ranks,
                    starts: &self.starts,
                    pos: &self.pos,
                    vel: &self.vel,
                    ids: &self.ids,
                };
                reorder::reorder(&src, &mut self.counts, &mut self.pos_b, &mut self.vel_b, &mut self.ids_b);
                std::mem::swap(&mut self.ids, &mut self.ids_b);
                // Sorted state in pos_b/vel_b; collide writes new velocities, integrate positions.
                collide::collide_sorted(u, &self.pos_b, &self.vel_b, &self.starts, &mut self.vel);
                integrate::integrate_into(u, &self.pos_b, &mut self.pos, &mut self.vel);
                self.overflow = 0;
            }
            GridStrategy::Atomic => {
                self.counts.fill(0);
                self.overflow = hash::hash_slots(u, &self.pos, &mut self.counts, &mut self.slots);
                collide::collide_slots(u, &self.pos, &self.vel, &self.counts, &self.slots, &mut self.vel_b);
                integrate::integrate_into(u, &self.pos, &mut self.pos_b, &mut self.vel_b);
                std::mem::swap(&mut self.pos, &mut self.pos_b);
                std::mem::swap(&mut self.vel, &mut self.vel_b);
            }
        }
    }

    fn copy(&self, tag: (u64, f64)) -> Snapshot {
        Snapshot {
            particles: Particles { pos: self.pos.clone(), vel: self.vel.clone() },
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

    fn max_particles(&self, _grid: &GridConfig) -> (u64, String) {
        (MAX_PARTICLES, "the CPU backend's limit".into())
    }

    fn load(&mut self, grid: &GridConfig, particles: &Particles) -> Result<(), SimError> {
        grid.check()?;
        let n = particles.len();
        let cells = grid.num_cells() as usize;
        self.grid = Some(*grid);
        self.pos = particles.pos.clone();
        self.vel = particles.vel.clone();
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
        Ok(())
    }

    fn write(&mut self, start: usize, particles: &Particles) -> Result<(), SimError> {
        let end = start + particles.len();
        if end > self.pos.len() {
            return Err(SimError::State(format!("write of {end} particles into {}", self.pos.len())));
        }
        self.pos[start..end].copy_from_slice(&particles.pos);
        self.vel[start..end].copy_from_slice(&particles.vel);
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
        Ok(Sample::Ready(Particles { pos: every(&self.pos), vel: every(&self.vel) }))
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

    fn render_submit(
        &mut self,
        cam: &crate::render::Camera,
        view: &crate::render::SceneView,
    ) -> Result<crate::render::PendingFrame, SimError> {
        let n = self.pos.len() as u32;
        let (ctx, r, up) = self.upload_for_render()?;
        r.submit(ctx, &up.pos, &up.vel, n, cam, view)
    }
}

impl CpuEngine {
    /// Opens a GPU for rendering on first use and uploads the particles to it.
    #[allow(clippy::type_complexity)]
    fn upload_for_render(
        &mut self,
    ) -> Result<(&crate::gpu::context::GpuContext, &crate::render::Renderer, crate::render::Uploaded), SimError> {
        if self.renderer.is_none() {
            let ctx = crate::gpu::context::GpuContext::new()?;
            let r = crate::render::Renderer::new(&ctx.device);
            self.renderer = Some((ctx, r));
        }
        let (ctx, r) = self.renderer.as_ref().ok_or_else(|| SimError::Gpu("no renderer".into()))?;
        let up = crate::render::Uploaded::new(ctx, &Particles { pos: self.pos.clone(), vel: self.vel.clone() });
        Ok((ctx, r, up))
    }
}
