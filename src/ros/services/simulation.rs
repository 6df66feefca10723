/*!
Simulator control through the ROS 2 standard `simulation_interfaces` services, as Gazebo, Isaac
Sim and O3DE serve them: `get_simulator_features`, `get_simulation_state`,
`set_simulation_state` (playing, paused, stopped, quitting), `reset_simulation` (time, state or
both) and `step_simulation` (N steps while paused; the reply comes when they are done, and the
next cloud shows them). Names are relative to the node's namespace. Every reply carries the
standard's `Result`: OK, or a code and the reason.
*/

use ros2_client::service::RmwRequestId;
use ros2_client::{Node, Server};

use crate::ros::wire::names::{server, Names};
use crate::ros::wire::{
    EmptyRequest, GetSimulationStateResponse, GetSimulatorFeaturesResponse, ResetSimulationRequest, ResultResponse,
    SetSimulationStateRequest, SimResult, SimulationState, SimulatorFeatures, StepSimulationRequest,
};
use crate::ros::{Effects, NodeError};
use crate::scene::ResetKind;
use crate::sim::Simulation;

/// Whether the simulation runs with wall time.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RunState {
    /// Steps at the realtime factor.
    Playing,
    /// Steps only when asked (`step_simulation`).
    Paused,
    /// Paused at the start (reset particles and time).
    Stopped,
}

impl RunState {
    /// Its name, for the log.
    pub fn name(self) -> &'static str {
        match self {
            Self::Playing => "playing",
            Self::Paused => "paused",
            Self::Stopped => "stopped",
        }
    }

    fn code(self) -> u8 {
        match self {
            Self::Playing => SimulationState::PLAYING,
            Self::Paused => SimulationState::PAUSED,
            Self::Stopped => SimulationState::STOPPED,
        }
    }
}

/// Most steps one `step_simulation` call runs (the loop keeps serving inputs meanwhile).
pub const MAX_STEPS: u64 = 10_000_000;

/// What the standard's `SimulatorFeatures` codes this node supports: spawning and deleting
/// entities (0, 1), entity tags (4), bounds and box filters (5, 6), categories (8), spawning
/// from a resource string (9), getting and setting entity states (10, 11), entity information
/// (12); reset (20; time, state, spawned: 21-23), getting and setting the state, pausing (24-26),
/// single and multiple steps (31, 32).
pub const FEATURES: [u16; 19] = [0, 1, 4, 5, 6, 8, 9, 10, 11, 12, 20, 21, 22, 23, 24, 25, 26, 31, 32];

/// Reset scopes (`ResetSimulation.srv`): the bits the standard defines, and all of them.
const SCOPE_TIME: u8 = 1;
const SCOPE_STATE: u8 = 2;
const SCOPE_SPAWNED: u8 = 4;
const SCOPE_ALL: u8 = 255;

/// The servers and the run state.
pub struct Control {
    features: Server<EmptyRequest, GetSimulatorFeaturesResponse>,
    get_state: Server<EmptyRequest, GetSimulationStateResponse>,
    set_state: Server<SetSimulationStateRequest, ResultResponse>,
    reset: Server<ResetSimulationRequest, ResultResponse>,
    step: Server<StepSimulationRequest, ResultResponse>,
    /// Playing, paused or stopped.
    pub state: RunState,
    /// A `step_simulation` in progress: its request and the steps left.
    stepping: Option<(RmwRequestId, u64)>,
}

impl Control {
    /// Creates the services; the simulation starts playing.
    pub fn new(names: &Names, node: &mut Node) -> Result<Self, NodeError> {
        Ok(Self {
            features: server(node, &names.topic("", "get_simulator_features")?, "simulation_interfaces", "GetSimulatorFeatures")?,
            get_state: server(node, &names.topic("", "get_simulation_state")?, "simulation_interfaces", "GetSimulationState")?,
            set_state: server(node, &names.topic("", "set_simulation_state")?, "simulation_interfaces", "SetSimulationState")?,
            reset: server(node, &names.topic("", "reset_simulation")?, "simulation_interfaces", "ResetSimulation")?,
            step: server(node, &names.topic("", "step_simulation")?, "simulation_interfaces", "StepSimulation")?,
            state: RunState::Playing,
            stepping: None,
        })
    }

    /// Whether the simulation steps with wall time now.
    pub fn playing(&self) -> bool {
        self.state == RunState::Playing
    }

    /// Steps of a `step_simulation` in progress to run now, at most `chunk`.
    pub fn steps_due(&self, chunk: u64) -> u64 {
        self.stepping.map_or(0, |(_, left)| left.min(chunk))
    }

    /// Counts `n` steps of the request in progress (or fails it); replies once all are done.
    /// Returns true when it replied (the caller shows the result in the next cloud).
    pub fn stepped(&mut self, sim: &mut Simulation, n: u64, failed: Option<String>) -> bool {
        let Some((id, left)) = self.stepping.take() else { return false };
        let result = match failed {
            Some(why) => SimResult::refused(SimResult::OPERATION_FAILED, why),
            None if left > n => {
                self.stepping = Some((id, left - n));
                return false;
            }
            // Done when the engine has run them, not when they are queued.
            None => match sim.sync() {
                Ok(()) => SimResult::ok(),
                Err(e) => SimResult::refused(SimResult::OPERATION_FAILED, e.to_string()),
            },
        };
        let _ = self.step.send_response(id, ResultResponse { result });
        true
    }

    /// Answers every waiting request (never blocks; a step request is answered when done).
    pub fn serve(&mut self, sim: &mut Simulation, out: &mut Effects) {
        while let Ok(Some((id, _))) = self.features.receive_request() {
            let features = SimulatorFeatures {
                features: FEATURES.to_vec(),
                spawn_formats: vec!["urdf".into()],
                custom_info: "particle_sim: a GPU particle simulation (uniform-grid DEM); entities are URDF bodies of one link (fixed to world: static; another joint to world: kinematic; else dynamic)".into(),
            };
            let _ = self.features.send_response(id, GetSimulatorFeaturesResponse { features });
        }
        while let Ok(Some((id, _))) = self.get_state.receive_request() {
            let reply = GetSimulationStateResponse { state: SimulationState { state: self.state.code() }, result: SimResult::ok() };
            let _ = self.get_state.send_response(id, reply);
        }
        while let Ok(Some((id, req))) = self.set_state.receive_request() {
            let result = self.set(sim, req.state.state, out);
            if result.result != SimResult::OK {
                out.refused.push(format!("set_simulation_state refused: {}", result.error_message));
            }
            let _ = self.set_state.send_response(id, ResultResponse { result });
        }
        while let Ok(Some((id, req))) = self.reset.receive_request() {
            let result = restart(sim, req.scope, out);
            let _ = self.reset.send_response(id, ResultResponse { result });
        }
        while let Ok(Some((id, req))) = self.step.receive_request() {
            let refuse = |code, why: String| Some(SimResult::refused(code, why));
            let refusal = if self.state == RunState::Playing {
                refuse(SimResult::OPERATION_FAILED, "the simulation is playing: pause it first (set_simulation_state)".into())
            } else if self.stepping.is_some() {
                refuse(SimResult::INCORRECT_STATE, "a step_simulation is still running".into())
            } else if req.steps == 0 || req.steps > MAX_STEPS {
                refuse(SimResult::OPERATION_FAILED, format!("steps {}: expected 1..={MAX_STEPS}", req.steps))
            } else {
                None
            };
            match refusal {
                Some(result) => {
                    out.refused.push(format!("step_simulation refused: {}", result.error_message));
                    let _ = self.step.send_response(id, ResultResponse { result });
                }
                None => {
                    // Stepping a stopped simulation starts it paused.
                    self.state = RunState::Paused;
                    self.stepping = Some((id, req.steps));
                }
            }
        }
    }

    /// Moves to state `target`.
    fn set(&mut self, sim: &mut Simulation, target: u8, out: &mut Effects) -> SimResult {
        if target == self.state.code() {
            return SimResult::refused(SimResult::ALREADY_IN_TARGET_STATE, "already in that state");
        }
        if let Some((id, _)) = self.stepping.take() {
            let why = SimResult::refused(SimResult::OPERATION_FAILED, "interrupted by set_simulation_state");
            let _ = self.step.send_response(id, ResultResponse { result: why });
        }
        match target {
            SimulationState::PLAYING => self.state = RunState::Playing,
            SimulationState::PAUSED => self.state = RunState::Paused,
            SimulationState::STOPPED => {
                let r = restart(sim, SCOPE_TIME | SCOPE_STATE, out);
                if r.result != SimResult::OK {
                    return r;
                }
                self.state = RunState::Stopped;
            }
            SimulationState::QUITTING => out.quit = true,
            other => return SimResult::refused(SimResult::INCORRECT_TRANSITION, format!("state {other}: not a state this node takes")),
        }
        SimResult::ok()
    }
}

/// Resets what `scope` names (0 or 255: everything): the state (the particles to the grid
/// reset, the entities to their spawn state), the time to 0, the spawned entities (deleted, as
/// the standard's `SCOPE_SPAWNED` says). A bit the standard does not define is answered
/// `FEATURE_UNSUPPORTED`, and nothing is reset.
fn restart(sim: &mut Simulation, scope: u8, out: &mut Effects) -> SimResult {
    let all = scope == 0 || scope == SCOPE_ALL;
    let unknown = scope & !(SCOPE_TIME | SCOPE_STATE | SCOPE_SPAWNED);
    if !all && unknown != 0 {
        let why =
            format!("reset scope {scope}: bits {unknown:#x} are not defined by ResetSimulation (1 time, 2 state, 4 spawned, 255 all)");
        out.refused.push(format!("reset_simulation refused: {why}"));
        return SimResult::refused(SimResult::FEATURE_UNSUPPORTED, why);
    }
    if all || scope & SCOPE_STATE != 0 {
        if let Err(e) = sim.reset(ResetKind::Grid).and_then(|_| sim.respawn_entities()) {
            return SimResult::refused(SimResult::OPERATION_FAILED, e.to_string());
        }
    }
    if all || scope & SCOPE_SPAWNED != 0 {
        let names: Vec<String> = sim.entities().iter().map(|e| e.name.clone()).collect();
        for name in names {
            if let Err(e) = sim.delete_entity(&name) {
                return SimResult::refused(SimResult::OPERATION_FAILED, e.to_string());
            }
        }
        out.publish_now = true;
    }
    if all || scope & SCOPE_TIME != 0 {
        sim.restart_time();
        out.restarted = true;
    }
    SimResult::ok()
}
