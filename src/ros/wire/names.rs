/*!
The node's names on the graph: topic and service names relative to the node's namespace, then
remapped by `--ros-args -r` rules ([`resolve`], [`remap`]; ros2-client joins a relative name
to the root namespace with a double slash, so they are resolved here), and the publishers,
subscriptions and servers made under them.
*/

use ros2_client::{Message, Name, Node, Publisher, QosProfile, Server, ServiceMapping, ServiceTypeName, Subscription};

use crate::params::short;
use crate::ros::wire::qos::reliable;
use crate::ros::wire::Typed;

/// An endpoint (topic, publisher, subscription, server) ros2-client would not make: its words.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct EndpointError(pub String);

impl EndpointError {
    /// ros2-client's refusal, in its own (debug) words.
    pub fn of(e: impl std::fmt::Debug) -> Self {
        Self(format!("{e:?}"))
    }
}

/// A service server at `name` of type `pkg/srv/ty`, [`reliable`] both ways (rclpy's default
/// for services).
pub fn server<Req, Resp>(node: &mut Node, name: &Name, pkg: &str, ty: &str) -> Result<Server<Req, Resp>, EndpointError>
where
    Req: Message + Clone + 'static,
    Resp: Message + 'static,
{
    let qos = reliable();
    node.create_server(ServiceMapping::Enhanced, name, &ServiceTypeName::new(pkg, ty), qos.clone(), qos).map_err(EndpointError::of)
}

/// Topic names of this node: `<namespace>/<sub>/<base>` after the remappings.
pub struct Names<'a> {
    /// Namespace.
    pub namespace: &'a str,
    /// Node name.
    pub node: &'a str,
    /// Remappings `(from, to)`, in order (the first match wins), as `--ros-args -r` gave them.
    pub remaps: &'a [(String, String)],
}

impl Names<'_> {
    /// The resolved, remapped name of `sub/base`.
    pub fn topic(&self, sub: &str, base: &str) -> Result<Name, EndpointError> {
        let rel = if sub.is_empty() { base.to_string() } else { format!("{sub}/{base}") };
        let full = remap(self.remaps, self.namespace, self.node, &resolve(self.namespace, self.node, &rel));
        let (ns, base) = full.rsplit_once('/').unwrap_or(("", &full));
        Name::new(if ns.is_empty() { "/" } else { ns }, base)
            .map_err(|e| EndpointError(format!("topic '{}' (from '{}'): {e:?}", short(&full), short(&rel))))
    }

    /// A subscription to `sub/base`.
    pub fn sub<M: Typed + 'static>(
        &self,
        node: &mut Node,
        sub: &str,
        base: &str,
        qos: &QosProfile,
    ) -> Result<Subscription<M>, EndpointError> {
        let topic = node.create_topic(&self.topic(sub, base)?, M::type_name(), qos).map_err(EndpointError::of)?;
        node.create_subscription::<M>(&topic, Some(qos.clone())).map_err(EndpointError::of)
    }

    /// A publisher of `base`.
    pub fn publisher<M: Typed>(&self, node: &mut Node, base: &str, qos: &QosProfile) -> Result<Publisher<M>, EndpointError> {
        let topic = node.create_topic(&self.topic("", base)?, M::type_name(), qos).map_err(EndpointError::of)?;
        node.create_publisher(&topic, Some(qos.clone())).map_err(EndpointError::of)
    }
}

/// Resolves `name` the way rclcpp does: absolute as is, `~/x` under the node, relative under the
/// namespace.
pub fn resolve(namespace: &str, node: &str, name: &str) -> String {
    let ns = namespace.trim_end_matches('/');
    if name.starts_with('/') {
        name.to_string()
    } else if let Some(rest) = name.strip_prefix("~/") {
        format!("{ns}/{node}/{rest}")
    } else {
        format!("{ns}/{name}")
    }
}

/// The topic name `resolved` (absolute) after the `remaps` that apply to node `node`.
pub fn remap(remaps: &[(String, String)], namespace: &str, node: &str, resolved: &str) -> String {
    {
        for (from, to) in remaps {
            let from = match from.split_once(':') {
                Some((n, f)) if n == node => f,
                Some(_) => continue,
                None => from.as_str(),
            };
            if resolve(namespace, node, from) == resolved {
                return resolve(namespace, node, to);
            }
        }
        resolved.to_string()
    }
}
