/*!
The node's own commands as services, each replying only once the change is in the simulation (so
the next published cloud shows it): `reset_grid` and `reset_random` (std_srvs/Trigger),
`drop_ball` (particle_sim_msgs/DropBall) and `set_particle_count`
(particle_sim_msgs/SetParticleCount). The topics of the same commands stay, fire-and-forget.
*/

use ros2_client::{Node, Server};

use super::msgs::MSG_PACKAGE;
use super::params::short;
use super::srvs::{DropBallRequest, DropBallResponse, EmptyRequest, SetParticleCountRequest, TriggerResponse};
use super::topics::{server, Names};
use super::NodeError;
use crate::scene::ResetKind;
use crate::sim::Simulation;

/// The servers.
pub struct Commands {
    reset_grid: Server<EmptyRequest, TriggerResponse>,
    reset_random: Server<EmptyRequest, TriggerResponse>,
    drop_ball: Server<DropBallRequest, DropBallResponse>,
    count: Server<SetParticleCountRequest, TriggerResponse>,
}

/// What serving them did.
#[derive(Default)]
pub struct Done {
    /// Refusals, to log.
    pub refused: Vec<String>,
    /// Something changed: publish the next cloud now.
    pub changed: bool,
    /// The particle count changed (snapshots asked for before are of the old state).
    pub recounted: bool,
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
    pub fn serve(&self, sim: &mut Simulation, ball_radius: u32) -> Done {
        let mut out = Done::default();
        let reply = |what: &str, r: Result<String, String>, out: &mut Done| match r {
            Ok(m) => {
                out.changed = true;
                TriggerResponse { success: true, message: m }
            }
            Err(e) => {
                out.refused.push(format!("{what} refused: {e}"));
                TriggerResponse { success: false, message: e }
            }
        };
        for (server, kind) in [(&self.reset_grid, ResetKind::Grid), (&self.reset_random, ResetKind::Random)] {
            while let Ok(Some((id, _))) = server.receive_request() {
                let r = sim.reset(kind).map(|_| format!("reset {kind:?}")).map_err(|e| e.to_string());
                let _ = server.send_response(id, reply("reset", r, &mut out));
            }
        }
        while let Ok(Some((id, req))) = self.drop_ball.receive_request() {
            let c = req.center;
            let r = sim.drop_ball([c.x as f32, c.y as f32, c.z as f32], ball_radius);
            let n = *r.as_ref().unwrap_or(&0) as u32;
            let t = reply("drop_ball", r.map(|k| format!("dropped a ball of {k} particles")).map_err(|e| short(&e.to_string())), &mut out);
            let _ = self.drop_ball.send_response(id, DropBallResponse { success: t.success, message: t.message, particles: n });
        }
        while let Ok(Some((id, req))) = self.count.receive_request() {
            let r = sim.set_particle_count(req.count).map(|_| format!("{} particles", req.count)).map_err(|e| e.to_string());
            out.recounted |= r.is_ok();
            let _ = self.count.send_response(id, reply("set_particle_count", r, &mut out));
        }
        out
    }
}
