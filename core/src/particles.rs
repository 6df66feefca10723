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
    /// At most `max` particles (0: all). When there are more, the ones with ids
    /// `floor(k n / max)`, k = 0..max, in id order: spread evenly over the ids and the same
    /// particles every frame, whatever the storage order.
    pub fn subset(&self, max: usize) -> std::borrow::Cow<'_, Particles> {
        let n = self.ids.len();
        if max == 0 || n <= max {
            return std::borrow::Cow::Borrowed(&self.particles);
        }
        let mut slot_of = vec![0u32; n];
        for (slot, &id) in self.ids.iter().enumerate() {
            slot_of[id as usize] = slot as u32;
        }
        let pick = |k: usize| slot_of[(k as u128 * n as u128 / max as u128) as usize] as usize;
        std::borrow::Cow::Owned(Particles {
            pos: (0..max).map(|k| self.particles.pos[pick(k)]).collect(),
            vel: (0..max).map(|k| self.particles.vel[pick(k)]).collect(),
        })
    }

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

#[cfg(test)]
mod tests {
    use super::*;

    fn snapshot(ids: Vec<u32>) -> Snapshot {
        // Particle id i sits at x = i, wherever it is stored.
        let pos = ids.iter().map(|&i| Vec4::new(i as f32, 0.0, 0.0, 0.0)).collect();
        let vel = vec![Vec4::ZERO; ids.len()];
        Snapshot { particles: Particles { pos, vel }, ids, grid_overflow: 0, step: 0, sim_time: 0.0 }
    }

    #[test]
    fn a_subset_is_the_same_evenly_spread_ids_whatever_the_storage_order() {
        let a = snapshot((0..1000).collect());
        let b = snapshot((0..1000).rev().collect());
        let (sa, sb) = (a.subset(100), b.subset(100));
        assert_eq!(sa.len(), 100);
        assert_eq!(sa.pos, sb.pos, "the same particles, in the same order");
        let xs: Vec<u32> = sa.pos.iter().map(|p| p.x as u32).collect();
        assert_eq!(xs, (0..100).map(|k| k * 10).collect::<Vec<_>>());
        // An uneven ratio still spreads them: 3 of 10 are ids 0, 3, 6.
        let xs: Vec<u32> = snapshot((0..10).collect()).subset(3).pos.iter().map(|p| p.x as u32).collect();
        assert_eq!(xs, [0, 3, 6]);
        // 0 or at least n: every particle, as stored.
        assert_eq!(b.subset(0).pos, b.particles.pos);
        assert_eq!(b.subset(5000).pos, b.particles.pos);
    }
}
