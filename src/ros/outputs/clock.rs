/*!
`/clock` (rosgraph_msgs/Clock) at `clock_rate`: the time of the state the simulation holds,
paused or not, as a simulator publishes it for `use_sim_time` nodes.
*/

use ros2_client::Publisher;

use crate::ros::outputs::{Output, Setup, Turn};
use crate::ros::params::settings::NodeSettings;
use crate::ros::wire::qos;
use crate::ros::wire;
use crate::ros::NodeError;

/// The `/clock` publisher.
pub struct ClockOutput {
    publisher: Publisher<wire::Clock>,
}

impl ClockOutput {
    /// The publisher (its QoS matches rclcpp's `ClockQoS` and reliable readers).
    pub fn new(s: &mut Setup) -> Result<Self, NodeError> {
        Ok(Self { publisher: s.names.publisher(s.node, "/clock", &qos::clock())? })
    }
}

impl Output for ClockOutput {
    fn rate(&self, s: &NodeSettings) -> f64 {
        s.clock_rate
    }

    fn due(&mut self, t: &mut Turn) {
        let clock = wire::Clock { clock: wire::Time::from_secs(t.sim.sim_time()) };
        if let Err(e) = self.publisher.publish(clock) {
            log::debug!("clock not written: {e:?}");
        }
    }
}
