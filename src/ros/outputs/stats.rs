/*!
`stats` (particle_sim_msgs/SimStats) twice a second: the step, simulated time, count, the rates
over the last window (steps/s, clouds/s, the realtime factor achieved), and the kinetic energy,
largest speed and grid overflow of the state: computed where the engine's state is when it can
(the CPU engine), else from a copy of the state on its way while the steps go on.
*/

use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::Instant;

use ros2_client::Publisher;

use crate::ros::outputs::{CloudCounts, Output, Setup, Turn};
use crate::ros::pacing::{Rates, StatsWindow};
use crate::ros::params::settings::NodeSettings;
use crate::ros::wire::qos;
use crate::ros::wire;
use crate::ros::NodeError;
use crate::sim::Simulation;
use crate::stats::StateStats;

/// Stats message rate, Hz.
pub const STATS_RATE: f64 = 2.0;

/// The stats publisher, its window, and the last statistics of the state.
pub struct StatsOutput {
    publisher: Publisher<wire::SimStats>,
    counts: Arc<CloudCounts>,
    window: Option<StatsWindow>,
    /// The last statistics and grid overflow.
    last: Option<StateStats>,
}

impl StatsOutput {
    /// The publisher (rclpy's default QoS).
    pub fn new(s: &mut Setup) -> Result<Self, NodeError> {
        let publisher = s.names.publisher(s.node, "stats", &qos::reliable())?;
        Ok(Self { publisher, counts: s.counts.clone(), window: None, last: None })
    }

    fn published(&self) -> u64 {
        self.counts.published.load(Ordering::Relaxed)
    }
}

impl Output for StatsOutput {
    fn rate(&self, _: &NodeSettings) -> f64 {
        STATS_RATE
    }

    fn due(&mut self, t: &mut Turn) {
        let now = Instant::now();
        let (steps, time, published) = (t.sim.step_count(), t.sim.sim_time(), self.published());
        let window = match &mut self.window {
            Some(w) if !t.restarted => w,
            // The first window (or the first of new particles) starts now; its rates come next.
            _ => {
                self.window = Some(StatsWindow::new(now, steps, time, published));
                return;
            }
        };
        let rates = window.roll(now, steps, time, published);
        log::debug!("stats: {rates:?}");
        let m = stats_message(t.sim, t.stamp, &rates, self.last, self.counts.points.load(Ordering::Relaxed) as u32);
        if let Err(e) = self.publisher.publish(m) {
            log::debug!("stats not written: {e:?}");
        }
        // The next message's statistics, computed where the state is while stepping.
        if let Err(e) = t.sim.request_stats() {
            log::error!("stats: {e}");
        }
    }

    fn poll(&mut self, t: &mut Turn) {
        match t.sim.poll_stats() {
            Ok(Some(s)) => self.last = Some(s),
            Ok(None) => {}
            Err(e) => log::error!("stats: {e}"),
        }
    }
}

/// The stats message of the simulation now, with the window's rates and the last statistics
/// (and grid overflow).
pub fn stats_message(sim: &Simulation, stamp: wire::Time, rates: &Rates, last: Option<StateStats>, points: u32) -> wire::SimStats {
    let StateStats { stats: st, grid_overflow: overflow, contact_overflow } = last.unwrap_or_default();
    wire::SimStats {
        stamp,
        step: sim.step_count(),
        sim_time: sim.sim_time(),
        particle_count: sim.len(),
        published_points: points,
        steps_per_second: rates.steps_per_second,
        publish_rate: rates.clouds_per_second,
        realtime_factor: rates.realtime_factor,
        kinetic_energy: st.ke_per_particle,
        max_speed: st.max_speed as f64,
        grid_overflow: overflow,
        contact_overflow,
        backend: sim.backend_name(),
    }
}
