/*!
The node's own commands as services, each replying only once the change is in the simulation (so
the next published cloud shows it): `reset_grid` and `reset_random` (std_srvs/Trigger),
`drop_ball` (particle_sim_msgs/DropBall) and `set_particle_count`
(particle_sim_msgs/SetParticleCount). The topics of the same commands stay, fire-and-forget,
and call the same functions ([`reset`], [`drop_ball`], [`set_count`]).
*/

use ros2_client::{Node, Server};

use crate::ros::wire::names::{server, Names};
use crate::ros::wire::MSG_PACKAGE;
use crate::ros::wire::{DropBallRequest, DropBallResponse, EmptyRequest, SetParticleCountRequest, TriggerResponse};
use crate::ros::{Effects, NodeError};
use crate::scene::ResetKind;
use crate::sim::Simulation;

/// The servers.
pub struct Commands {
    reset_grid: Server<EmptyRequest, TriggerResponse>,
    reset_random: Server<EmptyRequest, TriggerResponse>,
    drop_ball: Server<DropBallRequest, DropBallResponse>,
    count: Server<SetParticleCountRequest, TriggerResponse>,
}

/// A command that was refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum CommandError {
    /// The simulation refused it (a ball outside the box, a count it cannot hold).
    #[error(transparent)]
    Sim(#[from] crate::error::SimError),
    /// A count whose step would stall the loop.
    #[error(
        "{count} particles: one step would take about {seconds:.2} s at the speed measured on {backend} (the node serves inputs \
         and signals between steps, so it allows {max} s; the `simulate` command has no such limit)"
    )]
    TooSlow {
        /// The count asked for.
        count: u32,
        /// Its step's estimated time.
        seconds: f64,
        /// The engine it was measured on.
        backend: String,
        /// The bound ([`MAX_STEP_SECONDS`]).
        max: f64,
    },
}

/// Resets the particles (count kept). The one implementation behind the `reset` topic and the
/// `reset_grid`/`reset_random` services.
pub fn reset(sim: &mut Simulation, kind: ResetKind, out: &mut Effects) -> Result<String, CommandError> {
    sim.reset(kind)?;
    out.publish_now = true;
    Ok(format!("reset {kind:?}"))
}

/// A ball dropped: how many particles it took.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Dropped {
    /// Particles overwritten by the ball.
    pub particles: u32,
}

impl std::fmt::Display for Dropped {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "dropped a ball of {} particles", self.particles)
    }
}

/// Drops a ball of `ball_radius` particles at `center`.
pub fn drop_ball(sim: &mut Simulation, center: [f32; 3], ball_radius: u32, out: &mut Effects) -> Result<Dropped, CommandError> {
    let k = sim.drop_ball(center, ball_radius)?;
    out.publish_now = true;
    Ok(Dropped { particles: k as u32 })
}

/// Longest one step may take in the node: inputs and signals are served between steps.
pub const MAX_STEP_SECONDS: f64 = 0.25;

/// Re-allocates for `count` particles from the grid reset; refused when one step would take
/// longer than [`MAX_STEP_SECONDS`] at the speed measured lately (`out.step_cost`).
pub fn set_count(sim: &mut Simulation, count: u32, out: &mut Effects) -> Result<String, CommandError> {
    let seconds = count as f64 * out.step_cost;
    if seconds > MAX_STEP_SECONDS {
        return Err(CommandError::TooSlow { count, seconds, backend: sim.backend_name(), max: MAX_STEP_SECONDS });
    }
    sim.set_particle_count(count)?;
    (out.publish_now, out.restarted) = (true, true);
    Ok(format!("particle count now {count}"))
}

impl Commands {
    /// Creates the services under the node's namespace.
    pub fn new(names: &Names, node: &mut Node) -> Result<Self, NodeError> {
        Ok(Self {
            reset_grid: server(node, &names.topic("", "reset_grid")?, "std_srvs", "Trigger")?,
            reset_random: server(node, &names.topic("", "reset_random")?, "std_srvs", "Trigger")?,
            drop_ball: server(node, &names.topic("", "drop_ball")?, MSG_PACKAGE, "DropBall")?,
            count: server(node, &names.topic("", "set_particle_count")?, MSG_PACKAGE, "SetParticleCount")?,
        })
    }

    /// Answers every waiting request (never blocks); `ball_radius` is the node setting.
    pub fn serve(&self, sim: &mut Simulation, ball_radius: u32, out: &mut Effects) {
        fn reply(what: &str, r: Result<String, CommandError>, out: &mut Effects) -> TriggerResponse {
            match r {
                Ok(message) => TriggerResponse { success: true, message },
                Err(e) => {
                    let message = crate::ros::params::reason(&e);
                    out.refused.push(format!("{what} refused: {message}"));
                    TriggerResponse { success: false, message }
                }
            }
        }
        for (server, kind) in [(&self.reset_grid, ResetKind::Grid), (&self.reset_random, ResetKind::Random)] {
            while let Ok(Some((id, _))) = server.receive_request() {
                let r = reset(sim, kind, out);
                let _ = server.send_response(id, reply("reset", r, out));
            }
        }
        while let Ok(Some((id, req))) = self.drop_ball.receive_request() {
            let c = req.center;
            let r = drop_ball(sim, [c.x as f32, c.y as f32, c.z as f32], ball_radius, out);
            let particles = r.as_ref().map_or(0, |d| d.particles);
            let t = reply("drop_ball", r.map(|d| d.to_string()), out);
            let _ = self.drop_ball.send_response(id, DropBallResponse { success: t.success, message: t.message, particles });
        }
        while let Ok(Some((id, req))) = self.count.receive_request() {
            let r = set_count(sim, req.count, out);
            let _ = self.count.send_response(id, reply("set_particle_count", r, out));
        }
    }
}
