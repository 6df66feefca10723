/*!
TF: the `tf2_msgs/TFMessage` wire types; the node's own frames on `/tf_static` (the camera of
the `image` topic, an optical frame: x right, y down, z forward, as RViz's Camera display and
`image_geometry` expect, relative to the cloud's frame); and [`TfBuffer`], what `/tf` and
`/tf_static` said, to place collider spheres on a robot's frames.
*/

use std::collections::{HashMap, VecDeque};

use glam::{Mat3, Quat, Vec3};
use ros2_client::Message;
use serde::{Deserialize, Serialize};

use super::msgs::{Header, Quaternion, Time, Typed, Vector3};
use crate::render::Camera;

/// geometry_msgs/Transform.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Transform {
    /// Translation, m.
    pub translation: Vector3,
    /// Rotation.
    pub rotation: Quaternion,
}

/// geometry_msgs/TransformStamped: `child_frame_id`'s pose in `header.frame_id`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TransformStamped {
    /// Stamp and parent frame.
    pub header: Header,
    /// Child frame.
    pub child_frame_id: String,
    /// The child's pose in the parent.
    pub transform: Transform,
}

/// tf2_msgs/TFMessage.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TfMessage {
    /// The transforms.
    pub transforms: Vec<TransformStamped>,
}

impl Message for TfMessage {}
impl Typed for TfMessage {
    const TYPE: (&'static str, &'static str) = ("tf2_msgs", "TFMessage");
}

/// The optical frame of `camera` (x right, y down, z along the view) in the scene's frame.
pub fn camera_transform(camera: &Camera, parent: &str, child: &str, stamp: Time) -> TransformStamped {
    let z = (camera.target - camera.eye).normalize_or(Vec3::X);
    let x = z.cross(camera.up).normalize_or(z.any_orthonormal_vector());
    let y = z.cross(x);
    let q = Quat::from_mat3(&Mat3::from_cols(x, y, z)).normalize();
    TransformStamped {
        header: Header { stamp, frame_id: parent.to_string() },
        child_frame_id: child.to_string(),
        transform: Transform {
            translation: camera.eye.into(),
            rotation: Quaternion { x: q.x as f64, y: q.y as f64, z: q.z as f64, w: q.w as f64 },
        },
    }
}

/// The frame of collider sphere `k` on `/tf` (0: the parameter's `collider_center` sphere).
pub fn collider_frame(k: usize) -> String {
    if k == 0 {
        "particle_sim_collider".into()
    } else {
        format!("particle_sim_collider_{k}")
    }
}

/// The spheres' centres (the parameter's first) as transforms from `parent`, at `stamp`.
pub fn collider_transforms(centers: &[Vec3], parent: &str, stamp: Time) -> TfMessage {
    let transforms = centers
        .iter()
        .enumerate()
        .map(|(k, c)| TransformStamped {
            header: Header { stamp, frame_id: parent.to_string() },
            child_frame_id: collider_frame(k),
            transform: Transform { translation: (*c).into(), rotation: Quaternion { w: 1.0, ..Quaternion::default() } },
        })
        .collect();
    TfMessage { transforms }
}

/// Frames a [`TfBuffer`] keeps (a TF tree of a robot has tens).
pub const MAX_FRAMES: usize = 1024;
/// Transforms kept per moving frame (at 100 Hz, the last 0.64 s).
pub const HISTORY: usize = 64;
/// How far past its newest (or before its oldest) transform a frame may be looked up, s.
pub const STALE: f64 = 0.5;
/// Deepest chain of frames followed.
const MAX_DEPTH: usize = 32;

/// One parent-to-child transform.
#[derive(Clone, Debug, PartialEq)]
struct Edge {
    parent: String,
    translation: Vec3,
    rotation: Quat,
}

/// The TF tree as `/tf` (moving, with a history) and `/tf_static` (fixed) describe it.
#[derive(Default)]
pub struct TfBuffer {
    moving: HashMap<String, VecDeque<(f64, Edge)>>,
    fixed: HashMap<String, Edge>,
}

impl TfBuffer {
    /// Takes the transforms of a TF message (`fixed`: from `/tf_static`); a transform that is
    /// not finite, has an empty or self-referencing frame, or comes beyond [`MAX_FRAMES`] is
    /// skipped. Returns how many were skipped.
    pub fn insert(&mut self, m: &TfMessage, fixed: bool) -> usize {
        let mut skipped = 0;
        for t in &m.transforms {
            let (tr, q) = (t.transform.translation, t.transform.rotation);
            let translation = Vec3::new(tr.x as f32, tr.y as f32, tr.z as f32);
            let rotation = Quat::from_xyzw(q.x as f32, q.y as f32, q.z as f32, q.w as f32);
            let (child, parent) = (t.child_frame_id.trim_start_matches('/'), t.header.frame_id.trim_start_matches('/'));
            let known = self.moving.contains_key(child) || self.fixed.contains_key(child);
            if !translation.is_finite()
                || !rotation.is_finite()
                || rotation.length() < 1e-6
                || child.is_empty()
                || parent.is_empty()
                || child == parent
                || child.len() > 256
                || parent.len() > 256
                || (!known && self.moving.len() + self.fixed.len() >= MAX_FRAMES)
            {
                skipped += 1;
                continue;
            }
            let edge = Edge { parent: parent.to_string(), translation, rotation: rotation.normalize() };
            if fixed {
                self.fixed.insert(child.to_string(), edge);
            } else {
                let h = self.moving.entry(child.to_string()).or_default();
                let stamp = t.header.stamp.as_secs();
                // Kept in stamp order; an older stamp than the newest goes in its place.
                let at = h.iter().rposition(|(s, _)| *s <= stamp).map_or(0, |i| i + 1);
                h.insert(at, (stamp, edge));
                while h.len() > HISTORY {
                    h.pop_front();
                }
            }
        }
        skipped
    }

    /// The point `offset` of `frame` in `target` at time `at` (s, the stamps' clock): each moving
    /// transform on the way interpolated between the stamps around `at` (translation linearly,
    /// rotation by slerp), or its nearest one within [`STALE`] s; an error names what is missing.
    pub fn point_in(&self, frame: &str, offset: Vec3, target: &str, at: f64) -> Result<Vec3, String> {
        let (mut p, mut f) = (offset, frame.trim_start_matches('/').to_string());
        let target = target.trim_start_matches('/');
        for _ in 0..MAX_DEPTH {
            if f == target {
                return Ok(p);
            }
            let edge = match (self.fixed.get(&f), self.moving.get(&f)) {
                (Some(e), _) => e.clone(),
                (None, Some(h)) => Self::at(h, at).map_err(|e| format!("frame '{f}': {e}"))?,
                (None, None) => return Err(format!("frame '{f}' is not on /tf or /tf_static (no path to '{target}')")),
            };
            p = edge.rotation * p + edge.translation;
            f = edge.parent;
        }
        Err(format!("no path from '{frame}' to '{target}' within {MAX_DEPTH} frames"))
    }

    fn at(h: &VecDeque<(f64, Edge)>, at: f64) -> Result<Edge, String> {
        let (first, last) = (h.front().ok_or("no transform")?, h.back().ok_or("no transform")?);
        if at >= last.0 {
            return if at - last.0 <= STALE {
                Ok(last.1.clone())
            } else {
                Err(format!("stale: its newest transform is {:.2} s old", at - last.0))
            };
        }
        if at <= first.0 {
            return if first.0 - at <= STALE {
                Ok(first.1.clone())
            } else {
                Err(format!("its oldest transform is {:.2} s newer than asked", first.0 - at))
            };
        }
        let i = h.iter().position(|(s, _)| *s > at).unwrap_or(h.len() - 1);
        let ((t0, a), (t1, b)) = (&h[i - 1], &h[i]);
        let w = if t1 > t0 { ((at - t0) / (t1 - t0)) as f32 } else { 1.0 };
        Ok(Edge { parent: b.parent.clone(), translation: a.translation.lerp(b.translation, w), rotation: a.rotation.slerp(b.rotation, w) })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tf(parent: &str, child: &str, t: f64, xyz: [f64; 3], yaw: f32) -> TransformStamped {
        let q = Quat::from_rotation_z(yaw);
        TransformStamped {
            header: Header { stamp: Time::from_secs(t), frame_id: parent.into() },
            child_frame_id: child.into(),
            transform: Transform {
                translation: Vector3 { x: xyz[0], y: xyz[1], z: xyz[2] },
                rotation: Quaternion { x: q.x as f64, y: q.y as f64, z: q.z as f64, w: q.w as f64 },
            },
        }
    }

    #[test]
    fn a_chain_is_followed_and_a_moving_frame_interpolated() {
        let mut b = TfBuffer::default();
        // world -> base (fixed, 1 m up), base -> link (moving: x 0 -> 1 m between t 1 and 2).
        b.insert(&TfMessage { transforms: vec![tf("world", "base", 0.0, [0.0, 0.0, 1.0], 0.0)] }, true);
        b.insert(
            &TfMessage { transforms: vec![tf("base", "link", 2.0, [1.0, 0.0, 0.0], 0.0), tf("base", "link", 1.0, [0.0, 0.0, 0.0], 0.0)] },
            false,
        );
        let p = b.point_in("link", Vec3::ZERO, "world", 1.5).unwrap();
        assert!((p - Vec3::new(0.5, 0.0, 1.0)).length() < 1e-6, "{p}");
        // An offset in the link's frame turns with it: base rotated a quarter turn.
        b.insert(&TfMessage { transforms: vec![tf("world", "base", 0.0, [0.0, 0.0, 1.0], std::f32::consts::FRAC_PI_2)] }, true);
        let p = b.point_in("link", Vec3::new(0.1, 0.0, 0.0), "world", 2.0).unwrap();
        assert!((p - Vec3::new(0.0, 1.1, 1.0)).length() < 1e-5, "{p}");
        // Newest within STALE is used, beyond it is stale; unknown frames are named.
        assert!(b.point_in("link", Vec3::ZERO, "world", 2.0 + STALE * 0.5).is_ok());
        assert!(b.point_in("link", Vec3::ZERO, "world", 2.0 + STALE * 2.0).unwrap_err().contains("stale"));
        assert!(b.point_in("gripper", Vec3::ZERO, "world", 2.0).unwrap_err().contains("'gripper'"));
        assert!(b.point_in("link", Vec3::ZERO, "map", 2.0).unwrap_err().contains("'world'"));
    }

    #[test]
    fn bad_transforms_are_skipped() {
        let mut b = TfBuffer::default();
        let mut nan = tf("world", "a", 0.0, [f64::NAN, 0.0, 0.0], 0.0);
        let looped = tf("a", "a", 0.0, [0.0; 3], 0.0);
        let mut zero = tf("world", "b", 0.0, [0.0; 3], 0.0);
        zero.transform.rotation = Quaternion::default();
        assert_eq!(b.insert(&TfMessage { transforms: vec![nan.clone(), looped, zero] }, false), 3);
        nan.transform.translation.x = 1.0;
        assert_eq!(b.insert(&TfMessage { transforms: vec![nan] }, false), 0);
        for i in 0..HISTORY + 10 {
            b.insert(&TfMessage { transforms: vec![tf("world", "a", i as f64, [0.0; 3], 0.0)] }, false);
        }
        assert_eq!(b.moving["a"].len(), HISTORY);
    }

    #[test]
    fn the_optical_frame_looks_along_z_with_y_down() {
        let camera =
            Camera { eye: Vec3::new(2.0, 0.0, 1.0), target: Vec3::new(0.0, 0.0, 1.0), up: Vec3::Z, fov_y_deg: 45.0, width: 64, height: 48 };
        let t = camera_transform(&camera, "world", "cam", Time::default());
        let r = t.transform.rotation;
        let q = Quat::from_xyzw(r.x as f32, r.y as f32, r.z as f32, r.w as f32);
        // Forward (+z) points at the target (-x here), down (+y) is -z of the world, right is +y.
        assert!((q * Vec3::Z - Vec3::NEG_X).length() < 1e-5);
        assert!((q * Vec3::Y - Vec3::NEG_Z).length() < 1e-5);
        assert!((q * Vec3::X - Vec3::Y).length() < 1e-5);
        assert_eq!((t.header.frame_id.as_str(), t.child_frame_id.as_str()), ("world", "cam"));
        assert_eq!(t.transform.translation, Vector3 { x: 2.0, y: 0.0, z: 1.0 });
    }
}
