/*!
The node's status in its log: at start, what it publishes and listens to (each topic as
resolved: namespace, then `--ros-args -r` remappings); then every [`STATUS_EVERY`] the rates of
that window, the realtime factor achieved and asked, the cloud's subscribers, and the run state
when not playing.
*/

use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::{Duration, Instant};

use crate::ros::outputs::{CloudCounts, Output, Setup, Turn};
use crate::ros::pacing::{Rates, StatsWindow};
use crate::ros::params::settings::NodeSettings;
use crate::ros::wire::names::Names;
use crate::ros::NodeError;
use crate::sim::Simulation;

/// A status line goes to the log this often.
pub const STATUS_EVERY: Duration = Duration::from_secs(5);

/// The status line's window.
pub struct Status {
    counts: Arc<CloudCounts>,
    window: Option<StatsWindow>,
}

impl Status {
    /// The status of the node `s` sets up.
    pub fn new(s: &mut Setup) -> Result<Self, NodeError> {
        Ok(Self { counts: s.counts.clone(), window: None })
    }
}

impl Output for Status {
    fn rate(&self, _: &NodeSettings) -> f64 {
        1.0 / STATUS_EVERY.as_secs_f64()
    }

    fn due(&mut self, t: &mut Turn) {
        let (now, published) = (Instant::now(), self.counts.published.load(Ordering::Relaxed));
        let (steps, time) = (t.sim.step_count(), t.sim.sim_time());
        let Some(w) = &mut self.window else {
            self.window = Some(StatsWindow::new(now, steps, time, published));
            return;
        };
        let r = w.roll(now, steps, time, published);
        let state = t.state;
        let subscribers = self.counts.subscribers.load(Ordering::Relaxed) as usize;
        log::info!("{}", status_report(&r, t.settings.realtime_factor, subscribers, state));
    }
}

/// What the node publishes and listens to, in one line, each topic as resolved.
pub fn status_line(names: &Names, fq: &str, s: &NodeSettings, sim: &Simulation) -> String {
    let topic = |base: &str| names.topic("", base).map_or_else(|_| base.to_string(), |n| n.to_string());
    let inputs: Vec<String> = ["collider/pose", "params", "reset", "drop_ball", "particle_count"].iter().map(|b| topic(b)).collect();
    format!(
        "{}: {} particles on {}; publishing {} (PointCloud2, {:?} QoS, {} Hz, frame '{}') and {}; subscribed to {}",
        fq,
        sim.len(),
        sim.backend_name(),
        topic("particles"),
        s.qos,
        s.publish_rate,
        s.frame_id,
        topic("stats"),
        inputs.join(", ")
    )
}

/// The periodic status line: rates over its window, the realtime factor achieved and asked, and
/// the run state when not playing.
pub fn status_report(r: &Rates, asked: f64, subscribers: usize, state: Option<&str>) -> String {
    let state = state.map(|s| format!(" ({s})")).unwrap_or_default();
    format!(
        "{:.1} steps/s, realtime factor {:.2} (asked {asked}), {:.1} clouds/s to {subscribers} subscriber{}{state}",
        r.steps_per_second,
        r.realtime_factor,
        r.clouds_per_second,
        if subscribers == 1 { "" } else { "s" }
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_status_line_says_rates_factor_and_state() {
        let r = Rates { steps_per_second: 1.0, clouds_per_second: 30.0, realtime_factor: 0.5 };
        assert_eq!(status_report(&r, 1.0, 2, None), "1.0 steps/s, realtime factor 0.50 (asked 1), 30.0 clouds/s to 2 subscribers");
        assert!(status_report(&r, 1.0, 1, None).ends_with("to 1 subscriber"));
        assert!(status_report(&r, 1.0, 0, Some("paused")).ends_with("0 subscribers (paused)"));
    }
}
