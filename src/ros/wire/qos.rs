/*!
The QoS of every topic the node reads or writes, as the ROS tools it talks to expect them:
reliable keep-last 10 (rclpy's default), latched (tf2's static broadcaster), `/tf` as tf2's
listener reads it, `/clock` matching rclcpp's `ClockQoS`, and the cloud's choice ([`CloudQos`]).
*/

use std::time::Duration;

use ros2_client::qos::{Durability, History, WhenFull};
use ros2_client::QosProfile;

/// QoS choice of the cloud (and the camera's topics).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum CloudQos {
    /// Best effort, keep last 5.
    Sensor,
    /// Reliable, keep last 10.
    #[default]
    Reliable,
}

impl std::str::FromStr for CloudQos {
    type Err = crate::params::ChoiceError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        crate::params::by_name(s, &[("sensor", Self::Sensor), ("reliable", Self::Reliable)])
    }
}

/// The cloud's QoS (also the camera topics').
pub fn cloud_qos(q: CloudQos) -> QosProfile {
    match q {
        CloudQos::Sensor => QosProfile::subscription_default().durability(Durability::Volatile).history(History::KeepLast { depth: 5 }),
        CloudQos::Reliable => QosProfile::publisher_default()
            .reliability_reliable(WhenFull::Fail)
            .durability(Durability::Volatile)
            .history(History::KeepLast { depth: 10 }),
    }
}

/// `/clock`: reliable, volatile, keep last 1, so that rclcpp's `ClockQoS` (best effort, keep
/// last 1, what a `use_sim_time` node subscribes with) and reliable subscribers both match.
pub fn clock() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::Wait(Duration::from_millis(10)))
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 1 })
}

/// Latched: reliable, transient local, keep last 1 (`/tf_static`, as tf2's static broadcaster
/// writes it), so a late subscriber gets the last message.
pub fn latched() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::Wait(Duration::from_millis(10)))
        .durability(Durability::TransientLocal)
        .history(History::KeepLast { depth: 1 })
}

/// A reader of latched topics (`/tf_static`): reliable, transient local, keep last 100.
pub fn latched_reader() -> QosProfile {
    latched().history(History::KeepLast { depth: 100 })
}

/// `/tf` as tf2's listener reads it: reliable, volatile, keep last 100.
pub fn tf() -> QosProfile {
    reliable().history(History::KeepLast { depth: 100 })
}

/// Best effort, keep last 10: a reader that matches reliable and best-effort writers alike
/// (`collider/pose`).
pub fn best_effort() -> QosProfile {
    QosProfile::subscription_default().durability(Durability::Volatile).history(History::KeepLast { depth: 10 })
}

/// rclpy's default: reliable, volatile, keep last 10 (inputs and stats).
pub fn reliable() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::Wait(Duration::from_millis(10)))
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 10 })
}
