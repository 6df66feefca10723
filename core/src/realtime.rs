/*!
The node's particle count on the CPU reference: with no count given, the largest of a few that
steps fast enough here, measured at start (2 cores run the preset's 16,384 at a fraction of real
time; a fixed smaller default had no head-room under ordinary load). Offline commands
(`simulate`, `render`, `bench`) keep the scene's count.
*/

use log::info;

use crate::cpu::CpuEngine;
use crate::error::SimError;
use crate::scene::ResetKind;
use crate::sim::{open_engine_kind, EngineKind, SceneConfig, Simulation};

/// Counts the node tries on the CPU reference when none was given, largest first (the presets'
/// 16,384 ran at 0.14-0.26x real time on 2 cores, BENCHMARKS.md "CPU").
pub const CPU_PROBE_COUNTS: [u32; 5] = [16_384, 8_192, 4_096, 2_048, 1_024];
/// Counts tried after those under a granular law (its steps cost 3-4x the seed's here and a
/// material's dt asks 2.5x the steps: glass beads' 1,024 stepped 2,417 of the 5,000 steps/s).
pub const GRANULAR_PROBE_COUNTS: [u32; 2] = [512, 256];
/// Head-room a probed count must leave: its measured step rate at least this many times the rate
/// asked (the node's other threads and the machine's other load take their share).
pub const REALTIME_MARGIN: f64 = 1.25;
/// How much slower the pile steps than the fresh block the probe times (the grid reset falls and
/// spreads into a pile with more contacts): under the seed's law the fastest probes 1.26-1.28x,
/// the slowest 1.08-1.29x, at 4,096 particles here; glass beads' pile steps about the block's
/// rate (256: 7,727-11,326 against 7,941-12,137 steps/s; 512: 6,049-7,965 against 5,597-8,853;
/// `probe_state --preset pile`, BENCHMARKS.md).
/// A count is kept when it would keep [`REALTIME_MARGIN`] as a pile.
pub const PILE_SLOWDOWN: f64 = 1.25;
/// Wall time of one probe.
const PROBE_TIME: std::time::Duration = std::time::Duration::from_millis(150);

impl SceneConfig {
    /// [`Self::open`] for a run that must keep up with `steps_per_second` (the node): on the CPU
    /// reference, with no count given, the largest of [`CPU_PROBE_COUNTS`] (up to the scene's)
    /// whose measured step rate here has [`REALTIME_MARGIN`] times [`PILE_SLOWDOWN`] (else the
    /// smallest), said in the log with the figures.
    pub fn open_realtime(&self, steps_per_second: f64) -> Result<Simulation, SimError> {
        let (engine, kind) = open_engine_kind(&self.engine)?;
        let granular = if self.params.contact_model.granular() { &GRANULAR_PROBE_COUNTS[..] } else { &[] };
        let counts: Vec<u32> = CPU_PROBE_COUNTS.iter().chain(granular).copied().filter(|&n| n <= self.particles).collect();
        if kind != EngineKind::Cpu || self.particles_given || counts.is_empty() {
            return Simulation::new(engine, self.params, self.particles, self.grid, self.seed);
        }
        let mut sim = Simulation::new(engine, self.params, counts[0], self.grid, self.seed)?;
        let (mut measured, mut fast) = (Vec::new(), false);
        for (k, &n) in counts.iter().enumerate() {
            if k > 0 {
                sim = Simulation::new(Box::new(CpuEngine::new()), self.params, n, self.grid, self.seed)?;
            }
            let rate = probe_rate(&mut sim, PROBE_TIME)?;
            measured.push(format!("{n}: {rate:.0}"));
            fast = rate >= REALTIME_MARGIN * PILE_SLOWDOWN * steps_per_second;
            if fast {
                break;
            }
        }
        let why = if fast {
            format!(
                "the largest count measured here to step {REALTIME_MARGIN}x the {steps_per_second:.0} steps/s real time asks, \
                 {PILE_SLOWDOWN}x more for the pile it becomes"
            )
        } else {
            format!("the smallest tried; none steps the {steps_per_second:.0} steps/s real time asks here, so it runs slower")
        };
        info!(
            "CPU backend: {} particles (the preset has {}), {why} (steps/s by count: {}; --particles to choose)",
            sim.len(),
            self.particles,
            measured.join(", ")
        );
        sim.reset(ResetKind::Grid)?;
        sim.restart_time();
        Ok(sim)
    }
}

/// Steps per second for about `time` of stepping from the state now (after a short warm-up).
pub fn probe_rate(sim: &mut Simulation, time: std::time::Duration) -> Result<f64, SimError> {
    sim.step(4)?;
    sim.sync()?;
    let (t0, mut steps) = (std::time::Instant::now(), 0u64);
    while t0.elapsed() < time {
        sim.step(4)?;
        steps += 4;
    }
    sim.sync()?;
    Ok(steps as f64 / t0.elapsed().as_secs_f64())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Preset;
    use crate::sim::{BackendChoice, EngineOptions, GridOptions};

    #[test]
    fn the_pile_takes_a_count_of_the_granular_probes_and_starts_from_its_block() {
        let scene = SceneConfig {
            params: Preset::Pile.params(),
            particles: 16_384,
            particles_given: false,
            engine: EngineOptions { backend: BackendChoice::Cpu, ..EngineOptions::default() },
            grid: GridOptions::default(),
            seed: 1,
        };
        // An hour a simulated second: every count is fast enough, the largest is taken.
        let mut sim = scene.open_realtime(1.0 / 3600.0).unwrap();
        assert_eq!((sim.len(), sim.step_count()), (16_384, 0));
        // More than any machine steps: none is, the smallest (a granular one) is taken.
        let mut sim_slow = scene.open_realtime(1.0e9).unwrap();
        assert_eq!(sim_slow.len(), *GRANULAR_PROBE_COUNTS.last().unwrap());
        // Both start from the grid reset's block (a cube from the corner, the probed state),
        // its beads of their radius (a reset once left them at 0: NaN spins, all in one corner).
        for s in [&mut sim, &mut sim_slow] {
            let p = s.snapshot().unwrap().by_id();
            let r = s.params().particle_radius;
            let first = p.pos[0].truncate() - s.params().world_min;
            assert!((first - glam::Vec3::splat(r)).abs().max_element() < 0.02 * r, "{first}");
            s.step(50).unwrap();
            let p = s.snapshot().unwrap().by_id();
            assert!(p.spin.iter().all(|w| w.is_finite() && w.w == r) && p.pos.iter().all(|q| q.is_finite()));
            assert!(p.pos[0] != p.pos[1], "the beads apart");
        }
    }

    #[test]
    fn a_reset_gives_a_granular_law_its_radii() {
        let mut p = Preset::Pile.params();
        p.set_str("material", "dry_sand").unwrap();
        let opts = EngineOptions { backend: BackendChoice::Cpu, ..EngineOptions::default() };
        let mut sim = Simulation::new(crate::sim::open_engine(&opts).unwrap(), p, 500, GridOptions::default(), 3).unwrap();
        for kind in [ResetKind::Grid, ResetKind::Random] {
            sim.reset(kind).unwrap();
            sim.step(20).unwrap();
            let s = sim.snapshot().unwrap().by_id();
            let radii: Vec<f32> = s.spin.iter().map(|w| w.w).collect();
            assert!(radii.iter().all(|&r| (p.radius_min..=p.particle_radius).contains(&r)), "{kind:?}: {radii:?}");
            assert!(radii.iter().any(|&r| r < p.particle_radius * 0.9), "{kind:?}: polydisperse");
            assert!(s.spin.iter().chain(&s.pos).all(|v| v.is_finite()), "{kind:?}");
        }
    }
}
