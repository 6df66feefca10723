/*!
Topic names and QoS of the node. Names are relative to the node's namespace, then remapped by
`--ros-args -r` (ros2-client joins a relative name to the root namespace with a double slash,
so they are resolved here).
*/

use std::time::Duration;

use ros2_client::qos::{Durability, History, WhenFull};
use ros2_client::{Name, Node, Publisher, QosProfile, Subscription};

use super::msgs::Typed;
use super::ros_args::{self, RosArgs};
use super::settings::CloudQos;
use super::NodeError;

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

/// rclpy's default: reliable, volatile, keep last 10 (inputs and stats).
pub fn reliable() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::Wait(Duration::from_millis(10)))
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 10 })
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
        Name::new(if ns.is_empty() { "/" } else { ns }, base).map_err(ros_err)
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
