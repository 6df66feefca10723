/*!
Summary statistics of a state (the `--stats` CSV and the ROS `stats` message).
*/

use glam::Vec3;

use crate::particles::Particles;

/// Column names of the stats CSV.
pub const CSV_HEADER: &str = "step,sim_time,com_x,com_y,com_z,min_x,min_y,min_z,max_x,max_y,max_z,ke_per_particle,max_speed";

/// Statistics of one state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stats {
    /// Mean position.
    pub com: Vec3,
    /// Smallest coordinate per axis.
    pub min: Vec3,
    /// Largest coordinate per axis.
    pub max: Vec3,
    /// Mean of 0.5*|v|^2.
    pub ke_per_particle: f64,
    /// Largest |v|.
    pub max_speed: f32,
    /// Whether every value is finite.
    pub finite: bool,
}

impl Default for Stats {
    /// The statistics of no particles.
    fn default() -> Self {
        Self { com: Vec3::ZERO, min: Vec3::ZERO, max: Vec3::ZERO, ke_per_particle: 0.0, max_speed: 0.0, finite: true }
    }
}

impl Stats {
    /// Computes the statistics (in f64 sums).
    pub fn of(p: &Particles) -> Self {
        crate::cpu::stats::state_stats(&p.pos, &p.vel)
    }

    /// One CSV row (matches [`CSV_HEADER`]).
    pub fn csv_row(&self, step: u64, sim_time: f64) -> String {
        let (c, lo, hi) = (self.com, self.min, self.max);
        format!(
            "{step},{sim_time},{},{},{},{},{},{},{},{},{},{},{}",
            c.x, c.y, c.z, lo.x, lo.y, lo.z, hi.x, hi.y, hi.z, self.ke_per_particle, self.max_speed
        )
    }
}

/// The statistics of a state and its grid overflow.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StateStats {
    /// Energy, speed, finiteness.
    pub stats: Stats,
    /// Particles the atomic grid had no slot for.
    pub grid_overflow: u32,
    /// Contacts of a granular law that found no contact slot (acting without history for
    /// that step), summed over the steps since the state was loaded.
    pub contact_overflow: u32,
}
