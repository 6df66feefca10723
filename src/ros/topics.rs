/*!
The node's place in the DDS graph: the participant's environment (`ROS_DOMAIN_ID`, the discovery
range), the spinner thread, and topic names and QoS. Names are relative to the node's namespace, then remapped by
`--ros-args -r` (ros2-client joins a relative name to the root namespace with a double slash,
so they are resolved here).
*/

use std::time::Duration;

use log::error;
use ros2_client::qos::{Durability, History, WhenFull};
use ros2_client::{Message, Name, Node, Publisher, QosProfile, Server, ServiceMapping, ServiceTypeName, Subscription};

use crate::ros::params::settings::CloudQos;
use crate::ros::start::ros_args::{self, RosArgs};
use crate::ros::wire::Typed;
use crate::ros::NodeError;

/// A ros2-client error as a set-up error.
pub fn ros_err(e: impl std::fmt::Debug) -> NodeError {
    NodeError::Ros(format!("{e:?}"))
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

/// A service server at `name` of type `pkg/srv/ty`, [`reliable`] both ways (rclpy's default
/// for services).
pub fn server<Req, Resp>(node: &mut Node, name: &Name, pkg: &str, ty: &str) -> Result<Server<Req, Resp>, NodeError>
where
    Req: Message + Clone + 'static,
    Resp: Message + 'static,
{
    let qos = reliable();
    node.create_server(ServiceMapping::Enhanced, name, &ServiceTypeName::new(pkg, ty), qos.clone(), qos).map_err(ros_err)
}

/// Topic names of this node: `<namespace>/<sub>/<base>` after the remappings.
pub struct Names<'a> {
    /// Namespace.
    pub namespace: &'a str,
    /// Node name.
    pub node: &'a str,
    /// Remappings.
    pub ros: &'a RosArgs,
}

impl Names<'_> {
    /// The resolved, remapped name of `sub/base`.
    pub fn topic(&self, sub: &str, base: &str) -> Result<Name, NodeError> {
        let rel = if sub.is_empty() { base.to_string() } else { format!("{sub}/{base}") };
        let full = self.ros.remap_topic(self.namespace, self.node, &ros_args::resolve(self.namespace, self.node, &rel));
        let (ns, base) = full.rsplit_once('/').unwrap_or(("", &full));
        Name::new(if ns.is_empty() { "/" } else { ns }, base).map_err(|e| {
            NodeError::Ros(format!("topic '{}' (from '{}'): {e:?}", crate::ros::params::short(&full), crate::ros::params::short(&rel)))
        })
    }

    /// A subscription to `sub/base`.
    pub fn sub<M: Typed + 'static>(&self, node: &mut Node, sub: &str, base: &str, qos: &QosProfile) -> Result<Subscription<M>, NodeError> {
        let topic = node.create_topic(&self.topic(sub, base)?, M::type_name(), qos).map_err(ros_err)?;
        node.create_subscription::<M>(&topic, Some(qos.clone())).map_err(ros_err)
    }

    /// A publisher of `base`.
    pub fn publisher<M: Typed>(&self, node: &mut Node, base: &str, qos: &QosProfile) -> Result<Publisher<M>, NodeError> {
        let topic = node.create_topic(&self.topic("", base)?, M::type_name(), qos).map_err(ros_err)?;
        node.create_publisher(&topic, Some(qos.clone())).map_err(ros_err)
    }
}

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

/// Runs discovery and parameter events on a thread of their own.
pub fn spawn_spinner(node: &mut Node) -> Result<(), NodeError> {
    let spinner = node.spinner().map_err(ros_err)?;
    std::thread::Builder::new()
        .name("ros-spinner".into())
        .spawn(move || {
            if let Err(e) = smol::block_on(spinner.spin()) {
                error!("ROS spinner stopped: {e:?}");
            }
        })
        .map(|_| ())
        .map_err(|e| NodeError::Ros(e.to_string()))
}
