/*!
The ROS 2 node (ros2-client, pure-Rust DDS). The only module that knows ros2-client and wire
types: [`msgs`] mirrors the messages; [`settings`] defines each node setting once and
[`params`] applies parameter changes (model and settings) to their one store; [`config`] is the
validated start configuration, [`ros_args`] the `--ros-args` command line; `node` sets up and
runs the loop, with [`pacing`] (realtime clock, stats window), `publish` (cloud thread, camera,
stats), `inputs` (subscriptions), `topics` (names, QoS), [`param_services`] and [`tf`] (the
node's frames on `/tf_static`), [`markers`] (the collider and the box for RViz).
*/

mod colliders;
mod commands;
pub mod config;
pub mod control;
mod inputs;
pub mod log_limit;
pub mod markers;
pub mod msgs;
mod node;
pub mod pacing;
pub mod param_services;
pub mod params;
pub mod params_file;
mod publish;
pub mod ros_args;
pub mod settings;
pub mod srvs;
pub mod text_checks;
pub mod tf;
pub(crate) mod topics;

pub use config::NodeConfig;
pub use node::run;

/// What serving the node's inputs (topics, services) did, for the loop to act on.
#[derive(Debug, Default)]
pub struct Effects {
    /// Refusals, to log and send to `/rosout`.
    pub refused: Vec<String>,
    /// The particles were replaced or the time went back: snapshots asked for before are of the
    /// old state.
    pub restarted: bool,
    /// A reply promised a change: publish the next cloud now.
    pub publish_now: bool,
    /// `STATE_QUITTING` was asked for: shut down.
    pub quit: bool,
    /// In: wall seconds one particle's step took lately (0: unknown), to refuse a count whose
    /// step would stall the loop.
    pub step_cost: f64,
}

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
