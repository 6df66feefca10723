/*!
What the node subscribes to, and what each message does: the collider pose, the `params`
topics (through the same atomic apply as the parameter services), resets, ball drops and the
particle count ([`Inputs`]); the collider spheres on TF frames and pose topics ([`colliders`]),
the kinematic entities' pose topics ([`entity_poses`]),
placed through the TF buffer ([`tf_buffer`]). Every refusal is logged and sent to `/rosout`;
nothing is applied in part.
*/

pub mod colliders;
pub mod entity_poses;
pub mod tf_buffer;

use std::time::{Duration, Instant};

use glam::{Quat, Vec3};
use log::info;
use ros2_client::{Node, ParameterValue as RosValue, QosProfile, Subscription};

use crate::params::PARAMS;
use crate::registry::Kind;
use crate::ros::params::settings::NodeSettings;
use crate::ros::params::{self, short};
use crate::ros::services::commands;
use crate::ros::wire;
use crate::ros::wire::names::Names;
use crate::ros::{Effects, NodeError};
use crate::scene::ResetKind;
use crate::sim::Simulation;

/// The velocity of a sphere now at `c` that was at `last` (centre, simulated time): its motion
/// since then, or `otherwise` when there is none to measure; bounded to half a particle radius
/// per step, so that it cannot tunnel. (`collider/pose` and the spheres on TF frames and topics.)
pub fn motion_velocity(sim: &Simulation, c: Vec3, last: Option<(Vec3, f64)>, otherwise: Vec3) -> Vec3 {
    let v = match last {
        Some((l, t)) if sim.sim_time() > t => (c - l) / (sim.sim_time() - t) as f32,
        _ => otherwise,
    };
    let vmax = 0.5 * sim.params().particle_radius / sim.params().dt;
    if v.length() > vmax {
        v.normalize() * vmax
    } else {
        v
    }
}

/// The angular velocity of a frame now turned `q` that was turned `last` (rotation, simulated
/// time): its turn since then (the shorter way) over that time, or `otherwise` when there is
/// none to measure; bounded as [`motion_velocity`] for a point `reach` from the centre it turns
/// about, and 0 where it is not finite. (The spheres on TF frames, the kinematic entities.)
pub fn turn_velocity(sim: &Simulation, q: Quat, last: Option<(Quat, f64)>, otherwise: Vec3, reach: f32) -> Vec3 {
    let w = match last {
        Some((q0, t)) if sim.sim_time() > t => {
            let mut turn = q * q0.inverse();
            if turn.w < 0.0 {
                turn = -turn;
            }
            let (axis, angle) = turn.to_axis_angle();
            axis * angle / (sim.sim_time() - t) as f32
        }
        _ => otherwise,
    };
    let p = sim.params();
    let wmax = 0.5 * p.particle_radius / p.dt / reach.max(p.particle_radius);
    let w = if w.length() > wmax { w.normalize() * wmax } else { w };
    if w.is_finite() {
        w
    } else {
        Vec3::ZERO
    }
}

/// A collider that got no pose for this long stops moving.
pub const POSE_TIMEOUT: Duration = Duration::from_millis(250);

/// The subscriptions.
pub struct Inputs {
    pose: Subscription<wire::Pose>,
    scalars: Vec<(&'static str, Subscription<wire::Float32>)>,
    vectors: Vec<(&'static str, Subscription<wire::Vector3>)>,
    all: Subscription<wire::SimParams>,
    reset: Subscription<wire::StringMsg>,
    drop_ball: Subscription<wire::Point>,
    count: Subscription<wire::UInt32>,
    /// The last accepted pose: where, at which simulated time, when.
    last_pose: Option<(Vec3, f64, Instant)>,
}

impl Inputs {
    /// Subscribes to every input topic with `qos`.
    pub fn new(names: &Names, node: &mut Node, qos: &QosProfile) -> Result<Self, NodeError> {
        let mut scalars = Vec::new();
        let mut vectors = Vec::new();
        for spec in PARAMS {
            match spec.kind {
                Kind::Vec3 { .. } => vectors.push((spec.name, names.sub(node, "params", spec.name, qos)?)),
                _ => scalars.push((spec.name, names.sub(node, "params", spec.name, qos)?)),
            }
        }
        Ok(Self {
            // Best effort: a reader that matches best-effort and reliable pose publishers.
            pose: names.sub(node, "collider", "pose", &crate::ros::wire::qos::best_effort())?,
            scalars,
            vectors,
            all: names.sub(node, "", "params", qos)?,
            reset: names.sub(node, "", "reset", qos)?,
            drop_ball: names.sub(node, "", "drop_ball", qos)?,
            count: names.sub(node, "", "particle_count", qos)?,
            last_pose: None,
        })
    }
}

impl Inputs {
    /// Applies every message that arrived to the one store (`sim`, `settings`; `node` announces
    /// accepted parameter changes).
    pub fn drain(&mut self, node: &Node, sim: &mut Simulation, settings: &mut NodeSettings, out: &mut Effects) {
        while let Ok(Some((m, _))) = self.pose.take() {
            if let Err(e) = self.on_pose(m, sim) {
                out.refused.push(e);
            }
        }
        let mut sets: Vec<(String, Vec<(String, RosValue)>)> = Vec::new();
        for (name, s) in &self.scalars {
            while let Ok(Some((m, _))) = s.take() {
                sets.push((format!("params/{name}"), vec![(name.to_string(), RosValue::Double(m.data as f64))]));
            }
        }
        for (name, s) in &self.vectors {
            while let Ok(Some((m, _))) = s.take() {
                sets.push((format!("params/{name}"), vec![(name.to_string(), RosValue::DoubleArray(m.to_array().to_vec()))]));
            }
        }
        while let Ok(Some((m, _))) = self.all.take() {
            sets.push(("params".into(), m.values().into_iter().map(|(n, v)| (n.to_string(), params::to_ros(v))).collect()));
        }
        for (via, changes) in sets {
            // All of a message or none of it, through the same apply as the services.
            if let Err(e) = params::apply(node, sim, settings, &changes, &params::Loaded::default()) {
                out.refused.push(format!("{via} rejected: {}", params::reason(&e)));
            }
        }
        let done = |what: &str, r: Result<String, String>, out: &mut Effects| match r {
            Ok(m) => info!("{m}"),
            Err(e) => out.refused.push(format!("{what} rejected: {e}")),
        };
        let why = |e: &dyn std::error::Error| params::reason(e);
        while let Ok(Some((m, _))) = self.reset.take() {
            let r = match m.data.parse::<ResetKind>() {
                Ok(k) => commands::reset(sim, k, out).map_err(|e| why(&e)),
                Err(e) => Err(why(&e)),
            };
            done(&format!("reset '{}'", short(&m.data)), r, out);
        }
        while let Ok(Some((m, _))) = self.drop_ball.take() {
            let r = commands::drop_ball(sim, [m.x as f32, m.y as f32, m.z as f32], settings.ball_radius, out);
            done("drop_ball", r.map(|d| d.to_string()).map_err(|e| why(&e)), out);
        }
        while let Ok(Some((m, _))) = self.count.take() {
            done("particle_count", commands::set_count(sim, m.data, out).map_err(|e| why(&e)), out);
        }
        self.stop_a_stale_collider(sim);
    }

    fn on_pose(&mut self, m: wire::Pose, sim: &mut Simulation) -> Result<(), String> {
        let p = m.position;
        if ![p.x, p.y, p.z].iter().all(|v| v.is_finite() && v.abs() < f32::MAX as f64) {
            return Err("collider/pose rejected: position must be finite".into());
        }
        let c = Vec3::new(p.x as f32, p.y as f32, p.z as f32);
        let now_sim = sim.sim_time();
        let v = motion_velocity(sim, c, self.last_pose.map(|(l, t, _)| (l, t)), sim.collider_velocity());
        sim.set_collider(c, v).map_err(|e| format!("collider/pose rejected: {e}"))?;
        // An input, not a parameter change: get_parameters reads the sphere where it is, and
        // /parameter_events carries only changes made as parameters (one event per pose at
        // 1 kHz would flood it).
        self.last_pose = Some((c, now_sim, Instant::now()));
        Ok(())
    }

    /// A collider whose poses stopped coming stops moving (its velocity enters the contacts).
    fn stop_a_stale_collider(&self, sim: &mut Simulation) {
        if let Some((_, _, wall)) = self.last_pose {
            if wall.elapsed() > POSE_TIMEOUT && sim.collider_velocity() != Vec3::ZERO {
                let c = sim.params().collider_center;
                let _ = sim.set_collider(c, Vec3::ZERO);
            }
        }
    }
}
