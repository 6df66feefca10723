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
}

impl Particles {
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
        if let Some(i) = self.pos.iter().chain(&self.vel).position(|v| !v.is_finite()) {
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
        let mut out = Particles { pos: vec![Vec4::ZERO; n], vel: vec![Vec4::ZERO; n] };
        for (slot, &id) in self.ids.iter().enumerate() {
            out.pos[id as usize] = self.particles.pos[slot];
            out.vel[id as usize] = self.particles.vel[slot];
        }
        out
    }
}
