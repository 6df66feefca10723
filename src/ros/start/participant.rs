/*!
The participant's environment, as rclcpp reads it: the domain (`ROS_DOMAIN_ID`) and the
discovery range (`ROS_AUTOMATIC_DISCOVERY_RANGE`, or the older `ROS_LOCALHOST_ONLY`).
*/

use crate::ros::NodeError;

/// Domain id from `ROS_DOMAIN_ID` (0 when unset), as rclcpp reads it.
pub fn domain_id() -> Result<u16, NodeError> {
    match std::env::var("ROS_DOMAIN_ID") {
        Ok(s) if !s.trim().is_empty() => {
            s.trim().parse::<u16>().ok().filter(|d| *d <= 232).ok_or_else(|| NodeError::Domain(crate::ros::params::short(&s)))
        }
        _ => Ok(0),
    }
}

/// Whether discovery stays on this host: `ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST` (or `OFF`),
/// or the older `ROS_LOCALHOST_ONLY=1`.
pub fn localhost_only() -> bool {
    let range = std::env::var("ROS_AUTOMATIC_DISCOVERY_RANGE").unwrap_or_default().to_uppercase();
    range == "LOCALHOST" || range == "OFF" || std::env::var("ROS_LOCALHOST_ONLY").map(|v| v == "1").unwrap_or(false)
}
