/*!
The particle data every layer passes around: [`Particles`] (positions and velocities) and
[`Snapshot`] (a copy of an engine's state with the ids of its storage slots). The bottom of the
crate: it imports only the error type.
*/

use glam::Vec4;

use crate::error::SimError;

/// Positions and velocities (xyz, w = 0) of particles, in storage order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Particles {
    /// Positions, m.
    pub pos: Vec<Vec4>,
    /// Velocities, m/s.
    pub vel: Vec<Vec4>,
    /// Angular velocities (xyz, rad/s) and radii (w, m) of the granular laws; empty: no spin,
    /// every radius the parameters' `particle_radius` (the seed's law has neither).
    pub spin: Vec<Vec4>,
}

impl Particles {
    /// Particles without spin (each of the parameters' radius).
    pub fn new(pos: Vec<Vec4>, vel: Vec<Vec4>) -> Self {
        Self { pos, vel, spin: Vec::new() }
    }

    /// The angular velocity and radius of particle `i` (`radius` where there is no spin).
    pub fn spin_of(&self, i: usize, radius: f32) -> Vec4 {
        self.spin.get(i).copied().unwrap_or(Vec4::new(0.0, 0.0, 0.0, radius))
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// Checks lengths and finiteness.
    pub fn check(&self) -> Result<(), SimError> {
        if self.pos.len() != self.vel.len() {
            return Err(SimError::State(format!("{} positions but {} velocities", self.pos.len(), self.vel.len())));
        }
        if !self.spin.is_empty() && self.spin.len() != self.pos.len() {
            return Err(SimError::State(format!("{} positions but {} spins", self.pos.len(), self.spin.len())));
        }
        if let Some(i) = self.pos.iter().chain(&self.vel).chain(&self.spin).position(|v| !v.is_finite()) {
            return Err(SimError::State(format!("particle {} has a non-finite value", i % self.pos.len().max(1))));
        }
        Ok(())
    }
}

/// A copy of the engine's state after some step.
#[derive(Clone, Debug, Default)]
pub struct Snapshot {
    /// The particles, in storage order.
    pub particles: Particles,
    /// Particle id of each storage slot (a permutation of `0..n`).
    pub ids: Vec<u32>,
    /// Particles that found their cell full in the last step (atomic grid only).
    pub grid_overflow: u32,
    /// Steps done when the copy was taken.
    pub step: u64,
    /// Simulated time then, s.
    pub sim_time: f64,
}

impl Snapshot {
    /// The particles ordered by id.
    pub fn by_id(&self) -> Particles {
        let n = self.ids.len();
        let spins = !self.particles.spin.is_empty();
        let mut out = Particles::new(vec![Vec4::ZERO; n], vec![Vec4::ZERO; n]);
        out.spin = if spins { vec![Vec4::ZERO; n] } else { Vec::new() };
        for (slot, &id) in self.ids.iter().enumerate() {
            out.pos[id as usize] = self.particles.pos[slot];
            out.vel[id as usize] = self.particles.vel[slot];
            if spins {
                out.spin[id as usize] = self.particles.spin[slot];
            }
        }
        out
    }
}
