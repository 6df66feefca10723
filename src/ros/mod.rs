/*!
The ROS 2 node (ros2-client, pure-Rust DDS). The only module that knows ros2-client and wire
types: [`msgs`] mirrors the messages, [`params`] the node's parameters, [`ros_args`] the
`--ros-args` command line, `node` runs the loop.
*/

pub mod msgs;
mod node;
pub mod param_services;
pub mod params;
pub mod ros_args;

pub use node::run;

/// Errors that stop the node at start (in the loop, errors are logged and the node goes on).
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    /// The scene or the simulation could not start.
    #[error(transparent)]
    Sim(#[from] crate::error::SimError),
    /// ROS setup failed (context, names, topics).
    #[error("ROS setup: {0}")]
    Ros(String),
    /// A bad node setting.
    #[error("{0}")]
    Setting(String),
}
