/*!
The node's own commands as services, each replying only once the change is in the simulation (so
the next published cloud shows it): `reset_grid` and `reset_random` (std_srvs/Trigger),
`drop_ball` (particle_sim_msgs/DropBall) and `set_particle_count`
(particle_sim_msgs/SetParticleCount). The topics of the same commands stay, fire-and-forget,
and call the same functions ([`reset`], [`drop_ball`], [`set_count`]).
*/

use ros2_client::{Node, Server};

use crate::ros::params::short;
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

/// Resets the particles (count kept). The one implementation behind the `reset` topic and the
/// `reset_grid`/`reset_random` services.
pub fn reset(sim: &mut Simulation, kind: ResetKind, out: &mut Effects) -> Result<String, String> {
    sim.reset(kind).map_err(|e| e.to_string())?;
    out.publish_now = true;
    Ok(format!("reset {kind:?}"))
}

/// Drops a ball of `ball_radius` particles at `center`; returns the message and how many.
pub fn drop_ball(sim: &mut Simulation, center: [f32; 3], ball_radius: u32, out: &mut Effects) -> Result<(String, u32), String> {
    let k = sim.drop_ball(center, ball_radius).map_err(|e| short(&e.to_string()))?;
    out.publish_now = true;
    Ok((format!("dropped a ball of {k} particles"), k as u32))
}

/// Longest one step may take in the node: inputs and signals are served between steps.
pub const MAX_STEP_SECONDS: f64 = 0.25;

/// Re-allocates for `count` particles from the grid reset; refused when one step would take
/// longer than [`MAX_STEP_SECONDS`] at the speed measured lately (`out.step_cost`).
pub fn set_count(sim: &mut Simulation, count: u32, out: &mut Effects) -> Result<String, String> {
    let step = count as f64 * out.step_cost;
    if step > MAX_STEP_SECONDS {
        return Err(format!(
            "{count} particles: one step would take about {step:.2} s at the speed measured on {} (the node serves inputs and \
             signals between steps, so it allows {MAX_STEP_SECONDS} s; the `simulate` command has no such limit)",
            sim.backend_name()
        ));
    }
    sim.set_particle_count(count).map_err(|e| e.to_string())?;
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
        fn reply(what: &str, r: Result<String, String>, out: &mut Effects) -> TriggerResponse {
            let success = r.is_ok();
            let message = r.unwrap_or_else(|e| {
                out.refused.push(format!("{what} refused: {e}"));
                e
            });
            TriggerResponse { success, message }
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
            let particles = r.as_ref().map_or(0, |(_, k)| *k);
            let t = reply("drop_ball", r.map(|(m, _)| m), out);
            let _ = self.drop_ball.send_response(id, DropBallResponse { success: t.success, message: t.message, particles });
        }
        while let Ok(Some((id, req))) = self.count.receive_request() {
            let r = set_count(sim, req.count, out);
            let _ = self.count.send_response(id, reply("set_particle_count", r, out));
        }
    }
}
