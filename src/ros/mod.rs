/*!
The ROS 2 node (ros2-client, pure-Rust DDS): the only module that knows ros2-client and wire
types. Its rooms, each importing only those listed before it:

- [`wire`]: every message, service and TF type on the wire (serde mirrors, no logic), each
  topic's QoS, and the node's names after namespace and remapping.
- [`params`]: the node settings' rows, the one atomic apply of any set of changes (model and
  settings) to their one store, the refusals and their reply text, `--params-file`, the sphere
  file reader, and the parameter services.
- [`start`]: `--ros-args`, the participant's environment, and the validated start
  configuration.
- [`services`]: simulation_interfaces and the node's own commands.
- [`inputs`]: subscriptions (collider pose, `params` topics, resets, drops, count), the collider
  spheres on TF frames and pose topics, and the TF buffer they are placed through.
- [`outputs`]: every periodic output, one file each, and the one timer rule that serves them.
- [`node`]: sets the rooms up and runs the loop, paced by [`pacing`]; [`log_limit`]: the
  warnings' rate bound.
*/

pub mod inputs;
pub mod log_limit;
pub mod node;
pub mod outputs;
pub mod pacing;
pub mod params;
pub mod services;
pub mod start;
pub mod wire;

/// What serving the node's inputs (topics, services) did, for the loop to act on.
#[derive(Debug, Default)]
pub struct Effects {
    /// Refusals, to log and send to `/rosout` (warnings).
    pub refused: Vec<String>,
    /// What changed that a user watching the log wants to know (a robot loaded), to log and
    /// send to `/rosout` (information).
    pub said: Vec<String>,
    /// The particles were replaced or the time went back: the step rate measured before is not
    /// theirs. (A cloud asked before carries its own state's stamp in its header.)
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
    /// ROS setup failed (context, names, topics): ros2-client's words.
    #[error("ROS setup: {0}")]
    Ros(String),
    /// A topic, publisher, subscription or server could not be made.
    #[error("ROS setup: {0}")]
    Endpoint(#[from] crate::ros::wire::names::EndpointError),
    /// A setting refused, and where it came from (`--publish-rate`, a params file's key, `-p`).
    #[error("{origin}: {why}")]
    Setting {
        /// Where the value came from.
        origin: String,
        /// Why it was refused.
        why: crate::ros::params::SetError,
    },
    /// A `--params-file` that could not be read.
    #[error(transparent)]
    ParamsFile(#[from] crate::ros::params::file::ParamsFileError),
    /// `ROS_DOMAIN_ID` is not a domain.
    #[error("ROS_DOMAIN_ID '{0}' must be an integer 0..=232")]
    Domain(String),
    /// `--duration` is not a time.
    #[error("--duration {0}: expected seconds >= 0")]
    Duration(f64),
}
