/*!
How a [`super::Simulation`] is opened: the backend choice, the engine and grid options, the
scene a front end asks for, and the engine's count check.
*/

use log::info;

use super::Simulation;
use super::Tuning;
use crate::cpu::CpuEngine;
use crate::engine::Engine;
use crate::error::SimError;
use crate::gpu::engine::GpuEngine;
use crate::grid::{GridConfig, GridStrategy, DEFAULT_MAX_PER_CELL, REFIT_STEPS};
use crate::params::SimParams;

/// Which backend to run on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum BackendChoice {
    /// A hardware GPU if there is one, else the CPU (saying so; a software adapter such as
    /// lavapipe is slower than the CPU backend, so `auto` leaves it to `--backend gpu`).
    #[default]
    Auto,
    /// wgpu; an error if there is no adapter.
    Gpu,
    /// The CPU reference.
    Cpu,
}

impl std::str::FromStr for BackendChoice {
    type Err = crate::params::ChoiceError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        crate::params::by_name(s, &[("auto", Self::Auto), ("gpu", Self::Gpu), ("cpu", Self::Cpu)])
    }
}

/// How to open the engine: the backend, the GPU kernels' tuning, and which adapter.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct EngineOptions {
    /// Backend.
    pub backend: BackendChoice,
    /// Kernel choices of the GPU engine (the defaults are the measured fastest).
    pub tuning: Tuning,
    /// The GPU adapter whose name contains this (any case); `None`: the best one.
    pub adapter: Option<String>,
}

/// Grid build options.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridOptions {
    /// Sort or atomic.
    pub strategy: GridStrategy,
    /// Slots per cell of the atomic grid.
    pub max_per_cell: u32,
    /// Steps between refits of a folded grid ([`REFIT_STEPS`]).
    pub refit_steps: u64,
}

impl Default for GridOptions {
    fn default() -> Self {
        Self { strategy: GridStrategy::Sort, max_per_cell: DEFAULT_MAX_PER_CELL, refit_steps: REFIT_STEPS }
    }
}

/// A validated scene: parameters, count, backend and grid options.
#[derive(Clone, Debug)]
pub struct SceneConfig {
    /// Parameters.
    pub params: SimParams,
    /// Particle count.
    pub particles: u32,
    /// Whether the count was asked for (else it is the preset's, and the node may take fewer on
    /// the CPU backend: [`SceneConfig::open_realtime`]).
    pub particles_given: bool,
    /// Backend (the default tuning) and adapter.
    pub engine: EngineOptions,
    /// Grid options.
    pub grid: GridOptions,
    /// Seed.
    pub seed: u64,
}

/// Refuses a particle count of 0 or beyond what `engine` can hold on `grid`, with the reason.
pub(super) fn check_count(engine: &dyn Engine, n: u64, grid: &GridConfig) -> Result<(), SimError> {
    let crate::engine::Capacity { max: limit, why } = engine.max_particles(grid);
    if n == 0 {
        return Err(crate::error::SceneError::NoParticles { limit }.into());
    }
    if n > limit {
        return Err(SimError::TooLarge { what: "particle count", value: n, limit, why });
    }
    Ok(())
}

/// Opens the engine these options ask for.
pub fn open_engine(o: &EngineOptions) -> Result<Box<dyn Engine>, SimError> {
    open_engine_kind(o).map(|(e, _)| e)
}

/// What [`open_engine`] opened.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EngineKind {
    /// The CPU reference.
    Cpu,
    /// The GPU engine on a software adapter (Mesa lavapipe): slower than the CPU reference.
    SoftwareGpu,
    /// The GPU engine on a GPU.
    Gpu,
}

/// [`open_engine`], and what it opened.
pub fn open_engine_kind(o: &EngineOptions) -> Result<(Box<dyn Engine>, EngineKind), SimError> {
    let gpu = || GpuEngine::new(o.tuning, o.adapter.as_deref());
    let cpu = || -> Result<(Box<dyn Engine>, EngineKind), SimError> { Ok((Box::new(CpuEngine::new()), EngineKind::Cpu)) };
    let kind =
        |e: &GpuEngine| if e.context().info.device_type == wgpu::DeviceType::Cpu { EngineKind::SoftwareGpu } else { EngineKind::Gpu };
    match o.backend {
        BackendChoice::Cpu => cpu(),
        BackendChoice::Gpu => {
            let e = gpu()?;
            let k = kind(&e);
            Ok((Box::new(e), k))
        }
        BackendChoice::Auto => match gpu() {
            // A software rasterizer (Mesa llvmpipe) runs this several times slower than the CPU
            // reference on the same cores (BENCHMARKS.md): take the CPU then.
            // The normal state of a machine without a GPU: said, not warned about.
            Ok(e) if e.context().info.device_type == wgpu::DeviceType::Cpu => {
                info!(
                    "only a software GPU adapter ({}); running on the CPU backend, which is faster (--backend gpu to use it)",
                    e.context().info.name
                );
                cpu()
            }
            Ok(e) => Ok((Box::new(e), EngineKind::Gpu)),
            Err(e) => {
                info!("no usable GPU ({e}); running on the CPU backend");
                cpu()
            }
        },
    }
}

impl SceneConfig {
    /// Opens the engine and a simulation of this scene: `n` particles (a loaded state's count)
    /// if given, else the scene's count.
    pub fn open(&self, n: Option<u32>) -> Result<Simulation, SimError> {
        let (engine, _) = open_engine_kind(&self.engine)?;
        Simulation::new(engine, self.params, n.unwrap_or(self.particles), self.grid, self.seed)
    }
}
