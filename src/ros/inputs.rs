/*!
What the node subscribes to, and what each message does: the collider pose, the `params`
topics (through the same atomic apply as the parameter services), resets, ball drops and the
particle count. Every refusal is logged and sent to `/rosout`; nothing is applied in part.
*/

use std::time::{Duration, Instant};

use glam::Vec3;
use log::info;
use ros2_client::{Node, ParameterValue as RosValue, QosProfile, Subscription};

use super::msgs;
use super::node::Loop;
use super::param_services::mirror;
use super::params::{self, short};
use super::topics::Names;
use super::NodeError;
use crate::params::{ParamKind, PARAMS};
use crate::scene::ResetKind;

/// A collider that got no pose for this long stops moving.
pub const POSE_TIMEOUT: Duration = Duration::from_millis(250);

/// The subscriptions.
pub struct Inputs {
    pose: Subscription<msgs::Pose>,
    scalars: Vec<(&'static str, Subscription<msgs::Float32>)>,
    vectors: Vec<(&'static str, Subscription<msgs::Vector3>)>,
    all: Subscription<msgs::SimParams>,
    reset: Subscription<msgs::StringMsg>,
    drop_ball: Subscription<msgs::Point>,
    count: Subscription<msgs::UInt32>,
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
                ParamKind::Scalar => scalars.push((spec.name, names.sub(node, "params", spec.name, qos)?)),
                ParamKind::Vec3 => vectors.push((spec.name, names.sub(node, "params", spec.name, qos)?)),
            }
        }
        Ok(Self {
            pose: names.sub(node, "collider", "pose", qos)?,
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

impl Loop {
    /// Applies everything that arrived: parameter requests first, then the topics.
    pub(super) fn drain_inputs(&mut self) {
        for refusal in self.services.serve(&self.node, &mut self.sim, &mut self.settings) {
            self.warn(refusal);
        }
        while let Ok(Some((m, _))) = self.inputs.pose.take() {
            self.on_pose(m);
        }
        let mut sets: Vec<(String, RosValue)> = Vec::new();
        for (name, s) in &self.inputs.scalars {
            while let Ok(Some((m, _))) = s.take() {
                sets.push((name.to_string(), RosValue::Double(m.data as f64)));
            }
        }
        for (name, s) in &self.inputs.vectors {
            while let Ok(Some((m, _))) = s.take() {
                sets.push((name.to_string(), RosValue::DoubleArray(m.to_array().to_vec())));
            }
        }
        for (name, v) in sets {
            self.set_params(&format!("params/{name}"), vec![(name, v)]);
        }
        while let Ok(Some((m, _))) = self.inputs.all.take() {
            let changes = m.values().into_iter().map(|(n, v)| (n.to_string(), params::ros_value(v))).collect();
            self.set_params("params", changes);
        }
        while let Ok(Some((m, _))) = self.inputs.reset.take() {
            match m
                .data
                .parse::<ResetKind>()
                .map_err(|e| e.to_string())
                .and_then(|k| self.sim.reset(k).map(|_| k).map_err(|e| e.to_string()))
            {
                Ok(k) => info!("reset {k:?}"),
                Err(e) => self.warn(format!("reset '{}' rejected: {}", short(&m.data), short(&e))),
            }
        }
        while let Ok(Some((m, _))) = self.inputs.drop_ball.take() {
            let c = [m.x as f32, m.y as f32, m.z as f32];
            match self.sim.drop_ball(c, self.settings.ball_radius()) {
                Ok(k) => info!("dropped a ball of {k} particles"),
                Err(e) => self.warn(format!("drop_ball rejected: {e}")),
            }
        }
        while let Ok(Some((m, _))) = self.inputs.count.take() {
            match self.sim.set_particle_count(m.data) {
                Ok(()) => {
                    self.pending.clear();
                    info!("particle count now {}", m.data);
                }
                Err(e) => self.warn(format!("particle_count rejected: {e}")),
            }
        }
        self.stop_a_stale_collider();
    }

    /// Applies a set of parameter changes as one (the `params` topics).
    fn set_params(&mut self, via: &str, changes: Vec<(String, RosValue)>) {
        match params::apply(&mut self.sim, &mut self.settings, &changes) {
            Ok(changed) => mirror(&self.node, &changed),
            Err(e) => self.warn(format!("{via} rejected: {e}")),
        }
    }

    fn on_pose(&mut self, m: msgs::Pose) {
        let p = m.position;
        if ![p.x, p.y, p.z].iter().all(|v| v.is_finite() && v.abs() < f32::MAX as f64) {
            self.warn("collider/pose rejected: position must be finite".into());
            return;
        }
        let c = Vec3::new(p.x as f32, p.y as f32, p.z as f32);
        let now_sim = self.sim.sim_time();
        let mut v = self.sim.collider_velocity();
        if let Some((last, t, _)) = self.inputs.last_pose {
            let dts = now_sim - t;
            if dts > 0.0 {
                v = (c - last) / dts as f32;
            }
        }
        // Bound the collider's speed: half a particle radius per step, so it cannot tunnel.
        let vmax = 0.5 * self.sim.params().particle_radius / self.sim.params().dt;
        if v.length() > vmax {
            v = v.normalize() * vmax;
        }
        match self.sim.set_collider(c, v) {
            Ok(()) => {
                let center = params::value_of(self.sim.params(), &self.settings, "collider_center");
                mirror(&self.node, &[("collider_center", center)]);
                self.inputs.last_pose = Some((c, now_sim, Instant::now()));
            }
            Err(e) => self.warn(format!("collider/pose rejected: {e}")),
        }
    }

    /// A collider whose poses stopped coming stops moving (its velocity enters the contacts).
    fn stop_a_stale_collider(&mut self) {
        if let Some((_, _, wall)) = self.inputs.last_pose {
            if wall.elapsed() > POSE_TIMEOUT && self.sim.collider_velocity() != Vec3::ZERO {
                let c = self.sim.params().collider_center;
                let _ = self.sim.set_collider(c, Vec3::ZERO);
            }
        }
    }
}
