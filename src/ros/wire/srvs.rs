/*!
Wire types of the services the node serves beyond the parameters: the ROS 2 standard
`simulation_interfaces` (`ros::control`), std_srvs/Trigger and particle_sim_msgs's own
(`msg/srv/`, `ros::commands`). Serde structs in `.srv` field order, like `msgs`.
*/

use ros2_client::Message;
use serde::{Deserialize, Serialize};

use crate::ros::wire::Point;

/// simulation_interfaces/Result: the outcome of a simulator-control call.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SimResult {
    /// [`SimResult::OK`] or one of the codes.
    pub result: u8,
    /// Why, when not OK.
    pub error_message: String,
}

impl SimResult {
    /// The feature is not supported.
    pub const FEATURE_UNSUPPORTED: u8 = 0;
    /// Done.
    pub const OK: u8 = 1;
    /// No entity of that name.
    pub const NOT_FOUND: u8 = 2;
    /// The simulator is in the wrong state for the call (e.g. stepping while playing).
    pub const INCORRECT_STATE: u8 = 3;
    /// Supported and well-formed, but it failed: see the message.
    pub const OPERATION_FAILED: u8 = 4;
    /// SetSimulationState: already in the target state.
    pub const ALREADY_IN_TARGET_STATE: u8 = 101;
    /// SetSimulationState: a transition the simulator does not make.
    pub const INCORRECT_TRANSITION: u8 = 103;

    /// Success.
    pub fn ok() -> Self {
        Self { result: Self::OK, error_message: String::new() }
    }

    /// A refusal with its code and reason.
    pub fn refused(result: u8, why: impl Into<String>) -> Self {
        Self { result, error_message: why.into() }
    }
}

/// simulation_interfaces/SimulationState.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SimulationState {
    /// One of the `STATE_*` codes.
    pub state: u8,
}

impl SimulationState {
    /// Stopped: paused at the start.
    pub const STOPPED: u8 = 0;
    /// Playing.
    pub const PLAYING: u8 = 1;
    /// Paused.
    pub const PAUSED: u8 = 2;
    /// Quitting (the node shuts down).
    pub const QUITTING: u8 = 3;
}

/// simulation_interfaces/SimulatorFeatures.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SimulatorFeatures {
    /// The `SimulatorFeatures` codes supported.
    pub features: Vec<u16>,
    /// Spawn formats (`urdf`).
    pub spawn_formats: Vec<String>,
    /// Free text.
    pub custom_info: String,
}

/// A request with no fields (rosidl gives an empty struct one `uint8` member).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EmptyRequest {
    /// Unused.
    pub structure_needs_at_least_one_member: u8,
}

/// GetSimulatorFeatures response.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct GetSimulatorFeaturesResponse {
    /// What the node supports.
    pub features: SimulatorFeatures,
}

/// GetSimulationState response.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct GetSimulationStateResponse {
    /// The state now.
    pub state: SimulationState,
    /// Always OK.
    pub result: SimResult,
}

/// SetSimulationState request.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SetSimulationStateRequest {
    /// The state asked for.
    pub state: SimulationState,
}

/// ResetSimulation request.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ResetSimulationRequest {
    /// `SCOPE_*` bits (0 or 255: everything).
    pub scope: u8,
}

/// StepSimulation request.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StepSimulationRequest {
    /// Steps to run while paused.
    pub steps: u64,
}

/// The response of SetSimulationState, ResetSimulation and StepSimulation: a result alone.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ResultResponse {
    /// The outcome.
    pub result: SimResult,
}

/// std_srvs/Trigger response (also the shape of the node's own replies).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TriggerResponse {
    /// Done.
    pub success: bool,
    /// What happened, or why not.
    pub message: String,
}

/// particle_sim_msgs/DropBall request (`msg/srv/DropBall.srv`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DropBallRequest {
    /// Centre of the ball (NaN coordinates are chosen as the sample does).
    pub center: Point,
}

/// particle_sim_msgs/DropBall response.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DropBallResponse {
    /// Done.
    pub success: bool,
    /// What happened, or why not.
    pub message: String,
    /// Particles the ball took.
    pub particles: u32,
}

/// particle_sim_msgs/SetParticleCount request (`msg/srv/SetParticleCount.srv`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SetParticleCountRequest {
    /// The new count.
    pub count: u32,
}

impl Message for TriggerResponse {}
impl Message for DropBallRequest {}
impl Message for DropBallResponse {}
impl Message for SetParticleCountRequest {}
impl Message for SimResult {}
impl Message for EmptyRequest {}
impl Message for GetSimulatorFeaturesResponse {}
impl Message for GetSimulationStateResponse {}
impl Message for SetSimulationStateRequest {}
impl Message for ResetSimulationRequest {}
impl Message for StepSimulationRequest {}
impl Message for ResultResponse {}
