/*!
Kinematic entities moved by a pose topic: each kinematic entity reads geometry_msgs/PoseStamped
on `cmd_pose/<entity>` (the name made a topic as its wrench's is), best effort so that any
publisher matches. Each turn the newest pose is its frame's pose (in the cloud's frame; `world`
or an empty frame mean it too; another frame is moved into the cloud's through TF at the
pose's stamp), and its twist is the motion over the last [`TWIST_WINDOW`] of simulated time,
bounded as the collider spheres' is (half a particle radius a step at its farthest sphere), so
the particles feel it move (between poses it moves on at that twist). Poses that stop coming for [`POSE_TIMEOUT`]
leave it at rest at the last pose it was given. A refused pose
(not finite, not a unit quaternion, a frame TF does not know) is said once until one is taken.
*/

use std::collections::{HashMap, VecDeque};
use std::time::Instant;

use glam::{Quat, Vec3};
use ros2_client::{Node, Subscription};

use crate::entities::Motion;
use crate::ros::inputs::colliders::TfColliders;
use crate::ros::inputs::{motion_velocity, turn_velocity, POSE_TIMEOUT};
use crate::ros::outputs::wrench::topic_under;
use crate::ros::services::spawn::pose_of;
use crate::ros::wire::names::Names;
use crate::ros::wire::{qos, PoseStamped};
use crate::ros::Effects;
use crate::sim::{EntityUpdate, Simulation};

/// The twist is the motion over this much simulated time (the poses of a turn come in bursts:
/// over one pose's interval the motion per simulated second jitters with the turns).
pub const TWIST_WINDOW: f64 = 0.1;

/// Poses a twist's window holds at most (a 1 kHz publisher's in a 0.1 s window).
const WINDOW_POSES: usize = 128;

/// One kinematic entity's topic and what it last took.
struct Follow {
    sub: Subscription<PoseStamped>,
    /// The last pose taken: origin, orientation, simulated time, wall time.
    last: Option<(Vec3, Quat, f64, Instant)>,
    /// The poses taken within [`TWIST_WINDOW`] before the last: origin, orientation, simulated time.
    window: VecDeque<(Vec3, Quat, f64)>,
    /// Whether its twist was set to rest after its poses stopped.
    stopped: bool,
    /// Whether a refusal was said since the last pose taken.
    said: bool,
}

/// The pose topics of the kinematic entities, made as they come and dropped as they go.
#[derive(Default)]
pub struct EntityPoses {
    follow: HashMap<String, Follow>,
}

impl EntityPoses {
    /// Follows the kinematic entities' topics: new ones subscribed, gone ones dropped, the
    /// newest pose of each applied.
    pub fn update(&mut self, names: &Names, node: &mut Node, sim: &mut Simulation, tf: &TfColliders, frame_id: &str, out: &mut Effects) {
        let kinematic: Vec<String> = sim.entities().iter().filter(|e| e.motion == Motion::Kinematic).map(|e| e.name.clone()).collect();
        for (_, f) in self.follow.extract_if(|n, _| !kinematic.contains(n)) {
            node.drop_subscription(f.sub);
        }
        for name in kinematic {
            if !self.follow.contains_key(&name) {
                match names.sub(node, "", &topic_under("cmd_pose", &name), &qos::best_effort()) {
                    Ok(sub) => {
                        let window = Default::default();
                        self.follow.insert(name.clone(), Follow { sub, last: None, window, stopped: true, said: false });
                    }
                    Err(e) => {
                        out.refused.push(format!("no pose topic for {}: {e}", crate::params::short(&name)));
                        continue;
                    }
                }
            }
            let Some(f) = self.follow.get_mut(&name) else { continue };
            let mut newest = None;
            while let Ok(Some((m, _))) = f.sub.take() {
                newest = Some(m);
            }
            match newest {
                Some(m) => f.take(&name, &m, sim, tf, frame_id, out),
                None => f.stop_when_quiet(&name, sim),
            }
        }
    }
}

/// Adds a pose taken at simulated time `pose.2` to a twist's window, which keeps the newest pose
/// at least [`TWIST_WINDOW`] old and every later one, at most [`WINDOW_POSES`].
fn push_pose(window: &mut VecDeque<(Vec3, Quat, f64)>, pose: (Vec3, Quat, f64)) {
    let t = pose.2;
    window.push_back(pose);
    while window.len() > WINDOW_POSES || window.get(1).is_some_and(|w| t - w.2 >= TWIST_WINDOW) {
        window.pop_front();
    }
}

impl Follow {
    /// Applies pose `m` to entity `name`, its twist the motion since the last pose.
    fn take(&mut self, name: &str, m: &PoseStamped, sim: &mut Simulation, tf: &TfColliders, frame_id: &str, out: &mut Effects) {
        let placed = in_cloud_frame(m, tf, frame_id).and_then(|(p, q)| {
            let twist = self.twist(name, p, q, sim);
            let update = EntityUpdate { pose: Some((p, q)), twist: Some(twist) };
            sim.set_entity_state(name, update).map(|_| (p, q)).map_err(|e| e.to_string())
        });
        match placed {
            Ok((p, q)) => {
                let t = sim.sim_time();
                self.last = Some((p, q, t, Instant::now()));
                push_pose(&mut self.window, (p, q, t));
                (self.stopped, self.said) = (false, false);
            }
            Err(why) if !self.said => {
                self.said = true;
                out.refused.push(format!("{} rejected: {why} (said once until a pose is taken)", topic_under("cmd_pose", name)));
            }
            Err(_) => {}
        }
    }

    /// The twist of a move to `(p, q)` from the oldest pose of the window, over the simulated
    /// time between them (none passed, paused: at rest), bounded as a collider's motion.
    fn twist(&self, name: &str, p: Vec3, q: Quat, sim: &Simulation) -> (Vec3, Vec3) {
        let Some(&(p0, q0, t0)) = self.window.front().filter(|w| sim.sim_time() > w.2) else { return (Vec3::ZERO, Vec3::ZERO) };
        let v = motion_velocity(sim, p, Some((p0, t0)), Vec3::ZERO);
        let reach = sim.entity(name).map_or(0.0, crate::entities::table::reach);
        (v, turn_velocity(sim, q, Some((q0, t0)), Vec3::ZERO, reach))
    }

    /// No pose for [`POSE_TIMEOUT`]: the entity rests at the last pose it was given (once;
    /// until then it moved on at that pose's twist).
    fn stop_when_quiet(&mut self, name: &str, sim: &mut Simulation) {
        let Some((p, q, _, wall)) = self.last else { return };
        if self.stopped || wall.elapsed() < POSE_TIMEOUT {
            return;
        }
        self.stopped = true;
        self.window.clear();
        let _ = sim.set_entity_state(name, EntityUpdate { pose: Some((p, q)), twist: Some((Vec3::ZERO, Vec3::ZERO)) });
    }
}

/// The pose in the cloud's frame (`world` and an empty frame mean it), else moved there through
/// TF at its stamp.
fn in_cloud_frame(m: &PoseStamped, tf: &TfColliders, frame_id: &str) -> Result<(Vec3, Quat), String> {
    let (p, q) = pose_of(&m.pose);
    if !p.is_finite() || !q.is_finite() {
        return Err("the pose must be finite".into());
    }
    let frame = m.header.frame_id.trim_start_matches('/');
    if frame.is_empty() || frame == "world" || frame == frame_id.trim_start_matches('/') {
        return Ok((p, q));
    }
    let at = tf.pose_of(frame, frame_id, m.header.stamp.as_secs()).map_err(|e| e.to_string())?;
    Ok((at.rotation * p + at.origin, at.rotation * q))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_twists_window_spans_its_time_and_holds_at_most_its_poses() {
        let mut w = VecDeque::new();
        let at = |k: u32, dt: f64| (Vec3::X * k as f32, Quat::IDENTITY, k as f64 * dt);
        // 50 Hz: the window is the poses of the last 0.1 s and the newest one older.
        for k in 0..1000 {
            push_pose(&mut w, at(k, 0.02));
        }
        assert_eq!(w.len(), 6);
        assert!((w.back().unwrap().2 - w.front().unwrap().2 - TWIST_WINDOW).abs() < 1e-9);
        // A flood (10 kHz of simulated time): bounded by the count, the newest kept.
        w.clear();
        for k in 0..100_000 {
            push_pose(&mut w, at(k, 1e-4));
        }
        assert_eq!(w.len(), WINDOW_POSES);
        assert_eq!(w.back().unwrap().2, 99_999.0 * 1e-4);
    }
}
