/*!
[`TfBuffer`]: what `/tf` and `/tf_static` said, to place collider spheres on a robot's frames.
*/

use std::cell::Cell;
use std::collections::{HashMap, VecDeque};
use std::time::{Duration, Instant};

use glam::{Quat, Vec3};

use crate::ros::wire::{TfMessage, TransformStamped};

/// Frames a [`TfBuffer`] keeps (a TF tree of a robot has tens); past it the least recently
/// updated frame that no lookup used lately makes room.
pub const MAX_FRAMES: usize = 1024;
/// Transforms kept per moving frame (at 100 Hz, the last 0.64 s).
pub const HISTORY: usize = 64;
/// How far past its newest (or before its oldest) transform a frame may be looked up, s.
pub const STALE: f64 = 0.5;
/// A transform stamped further than this ahead of the node's clock is refused, s: kept, it would
/// stay the frame's newest for good and hide every later one.
pub const FUTURE: f64 = 10.0;
/// A transform stamped this much before its frame's newest means the sender's clock went back
/// (a restarted robot, a reset simulation): the frame's history starts again from it, s.
pub const JUMP_BACK: f64 = 10.0;
/// Largest translation taken, m (no sphere could use a frame further away; larger values lose
/// every digit of an f32 position).
pub const MAX_TRANSLATION: f64 = 1.0e6;
/// A frame a lookup used within this long is never evicted for a new one.
const PINNED_FOR: Duration = Duration::from_secs(10);
/// Deepest chain of frames followed.
const MAX_DEPTH: usize = 32;

/// One parent-to-child transform.
#[derive(Clone, Debug, PartialEq)]
struct Edge {
    parent: String,
    translation: Vec3,
    rotation: Quat,
}

/// One child frame: its fixed transform (`/tf_static`) or its moving history (`/tf`).
#[derive(Debug, Default)]
struct Frame {
    fixed: Option<Edge>,
    moving: VecDeque<(f64, Edge)>,
    /// Order of the last update (a counter over every insert).
    updated: u64,
    /// When a lookup last went through it.
    used: Cell<Option<Instant>>,
}

/// Why a lookup found no pose (what it names is a frame id a client sent, shortened).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum TfError {
    /// A frame on the way that TF never gave.
    #[error("frame '{frame}' is not on /tf or /tf_static (no path to '{target}')")]
    NotOnTf {
        /// The missing frame.
        frame: String,
        /// The frame looked up in.
        target: String,
    },
    /// A moving frame whose newest transform is older than [`STALE`].
    #[error("frame '{frame}': stale: its newest transform is {age:.2} s old")]
    Stale {
        /// The frame.
        frame: String,
        /// How old.
        age: f64,
    },
    /// A moving frame whose oldest transform is newer than asked, by more than [`STALE`].
    #[error("frame '{frame}': its oldest transform is {by:.2} s newer than asked")]
    TooNew {
        /// The frame.
        frame: String,
        /// By how much.
        by: f64,
    },
    /// No path within `MAX_DEPTH` frames.
    #[error("no path from '{frame}' to '{target}' within {max} frames")]
    NoPath {
        /// The frame looked up.
        frame: String,
        /// The frame looked up in.
        target: String,
        /// The bound.
        max: usize,
    },
}

/// A frame's pose in another: its origin and orientation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// The origin, m.
    pub origin: Vec3,
    /// The orientation (frame to target).
    pub rotation: Quat,
}

/// Which TF topic a message came on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stream {
    /// `/tf`: moving frames, kept with a history.
    Moving,
    /// `/tf_static`: fixed frames.
    Static,
}

/// What one [`TfBuffer::insert`] did beyond storing transforms.
#[derive(Debug, Default, PartialEq)]
pub struct Inserted {
    /// Transforms refused (not finite, too far, empty or looping frame names, stamped too far
    /// ahead, no room).
    pub skipped: usize,
    /// One refusal in words (the first), for a log that says it once.
    pub why: Option<String>,
    /// Frames evicted to make room for new ones.
    pub evicted: usize,
}

/// The TF tree as `/tf` (moving, with a history) and `/tf_static` (fixed) describe it.
#[derive(Default)]
pub struct TfBuffer {
    frames: HashMap<String, Frame>,
    updates: u64,
}

impl TfBuffer {
    /// Takes the transforms of a TF message (`fixed`: from `/tf_static`), `now` being the node's
    /// clock on the stamps' time line. A transform that is not finite, is further than
    /// [`MAX_TRANSLATION`], has an empty, overlong or self-referencing frame, or (moving) is
    /// stamped more than [`FUTURE`] s ahead of `now` is skipped; a new frame past
    /// [`MAX_FRAMES`] evicts the least recently updated one that no lookup used lately.
    pub fn insert(&mut self, m: &TfMessage, stream: Stream, now: f64) -> Inserted {
        let fixed = stream == Stream::Static;
        let mut out = Inserted::default();
        for t in &m.transforms {
            let (child, parent) = (t.child_frame_id.trim_start_matches('/'), t.header.frame_id.trim_start_matches('/'));
            let stamp = t.header.stamp.as_secs();
            let refused = match edge(t, parent) {
                Err(why) => Some(why),
                Ok(_) if child.is_empty() || child == parent || child.len() > 256 => Some("empty, overlong or looping frame names".into()),
                Ok(_) if !fixed && stamp > now + FUTURE => {
                    Some(format!("stamped {:.1} s ahead of the node's clock (more than {FUTURE} s)", stamp - now))
                }
                Ok(_) if !self.frames.contains_key(child) && !self.make_room(&mut out) => {
                    Some(format!("no room ({MAX_FRAMES} frames in use)"))
                }
                Ok(e) => {
                    self.updates += 1;
                    let f = self.frames.entry(child.to_string()).or_default();
                    f.updated = self.updates;
                    if fixed {
                        f.fixed = Some(e);
                    } else {
                        push_stamped(&mut f.moving, stamp, e);
                    }
                    None
                }
            };
            if let Some(why) = refused {
                out.skipped += 1;
                out.why.get_or_insert_with(|| format!("a transform of '{}' skipped: {why}", crate::ros::params::short(child)));
            }
        }
        out
    }

    /// Evicts the least recently updated frame that no lookup used within [`PINNED_FOR`] when
    /// the buffer is full; false when every frame is in use.
    fn make_room(&mut self, out: &mut Inserted) -> bool {
        if self.frames.len() < MAX_FRAMES {
            return true;
        }
        let pinned = |f: &Frame| f.used.get().is_some_and(|t| t.elapsed() < PINNED_FOR);
        let victim = self.frames.iter().filter(|(_, f)| !pinned(f)).min_by_key(|(_, f)| f.updated).map(|(k, _)| k.clone());
        match victim {
            Some(k) => {
                self.frames.remove(&k);
                out.evicted += 1;
                true
            }
            None => false,
        }
    }

    /// Frames held.
    pub fn len(&self) -> usize {
        self.frames.len()
    }

    /// Whether no frame is held.
    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }

    /// The point `offset` of `frame` in `target` at time `at` (s, the stamps' clock): each moving
    /// transform on the way interpolated between the stamps around `at` (translation linearly,
    /// rotation by slerp), or its nearest one within [`STALE`] s; an error names what is missing.
    pub fn point_in(&self, frame: &str, offset: Vec3, target: &str, at: f64) -> Result<Vec3, TfError> {
        self.pose_in(frame, target, at).map(|p| p.rotation * offset + p.origin)
    }

    /// The pose of `frame` in `target` at time `at` (its origin and orientation), looked up as
    /// [`Self::point_in`] does.
    pub fn pose_in(&self, frame: &str, target: &str, at: f64) -> Result<Pose, TfError> {
        let (mut t, mut q, mut f) = (Vec3::ZERO, Quat::IDENTITY, frame.trim_start_matches('/').to_string());
        let target = target.trim_start_matches('/');
        let short = crate::ros::params::short;
        for _ in 0..MAX_DEPTH {
            if f == target {
                return Ok(Pose { origin: t, rotation: q.normalize() });
            }
            let Some(node) = self.frames.get(&f) else {
                return Err(TfError::NotOnTf { frame: short(&f), target: short(target) });
            };
            node.used.set(Some(Instant::now()));
            let edge = match &node.fixed {
                Some(e) => e.clone(),
                None => Self::at(&node.moving, at, &f)?,
            };
            t = edge.rotation * t + edge.translation;
            q = edge.rotation * q;
            f = edge.parent;
        }
        Err(TfError::NoPath { frame: short(frame), target: short(target), max: MAX_DEPTH })
    }

    /// The transform of moving frame `frame` (history `h`) at `at`.
    fn at(h: &VecDeque<(f64, Edge)>, at: f64, frame: &str) -> Result<Edge, TfError> {
        let frame = || crate::ros::params::short(frame);
        let (Some(first), Some(last)) = (h.front(), h.back()) else {
            return Err(TfError::NotOnTf { frame: frame(), target: String::new() });
        };
        if at >= last.0 {
            return if at - last.0 <= STALE { Ok(last.1.clone()) } else { Err(TfError::Stale { frame: frame(), age: at - last.0 }) };
        }
        if at <= first.0 {
            return if first.0 - at <= STALE { Ok(first.1.clone()) } else { Err(TfError::TooNew { frame: frame(), by: first.0 - at }) };
        }
        let i = h.iter().position(|(s, _)| *s > at).unwrap_or(h.len() - 1);
        let ((t0, a), (t1, b)) = (&h[i - 1], &h[i]);
        let w = if t1 > t0 { ((at - t0) / (t1 - t0)) as f32 } else { 1.0 };
        Ok(Edge { parent: b.parent.clone(), translation: a.translation.lerp(b.translation, w), rotation: a.rotation.slerp(b.rotation, w) })
    }
}

/// The edge of a transform: its translation within [`MAX_TRANSLATION`], its rotation normalised
/// in f64 (huge but finite components overflow an f32 norm).
fn edge(t: &TransformStamped, parent: &str) -> Result<Edge, String> {
    let (tr, q) = (t.transform.translation, t.transform.rotation);
    if ![tr.x, tr.y, tr.z].iter().all(|v| v.is_finite() && v.abs() <= MAX_TRANSLATION) {
        return Err(format!("translation must be finite and within {MAX_TRANSLATION:e} m"));
    }
    if parent.is_empty() || parent.len() > 256 {
        return Err("empty or overlong parent frame".into());
    }
    let c = [q.x, q.y, q.z, q.w];
    let scale = c.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if !scale.is_finite() || scale == 0.0 {
        return Err("rotation must be a finite, non-zero quaternion".into());
    }
    let s = c.map(|v| v / scale);
    let n = s.iter().map(|v| v * v).sum::<f64>().sqrt();
    let rotation = Quat::from_xyzw((s[0] / n) as f32, (s[1] / n) as f32, (s[2] / n) as f32, (s[3] / n) as f32);
    Ok(Edge { parent: parent.to_string(), translation: Vec3::new(tr.x as f32, tr.y as f32, tr.z as f32), rotation })
}

/// Puts `(stamp, e)` into a history kept in stamp order (an older stamp than the newest goes in
/// its place), at most [`HISTORY`] long; a stamp [`JUMP_BACK`] before the newest starts it anew.
fn push_stamped(h: &mut VecDeque<(f64, Edge)>, stamp: f64, e: Edge) {
    if h.back().is_some_and(|(newest, _)| stamp < newest - JUMP_BACK) {
        h.clear();
    }
    let at = h.iter().rposition(|(s, _)| *s <= stamp).map_or(0, |i| i + 1);
    h.insert(at, (stamp, e));
    while h.len() > HISTORY {
        h.pop_front();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros::wire::{Header, Quaternion, Time, Transform, Vector3};

    fn tf(parent: &str, child: &str, t: f64, xyz: [f64; 3], yaw: f32) -> TransformStamped {
        let q = Quat::from_rotation_z(yaw);
        TransformStamped {
            header: Header { stamp: Time::from_secs(t), frame_id: parent.into() },
            child_frame_id: child.into(),
            transform: Transform { translation: Vector3 { x: xyz[0], y: xyz[1], z: xyz[2] }, rotation: q.into() },
        }
    }

    #[test]
    fn a_chain_is_followed_and_a_moving_frame_interpolated() {
        let mut b = TfBuffer::default();
        // world -> base (fixed, 1 m up), base -> link (moving: x 0 -> 1 m between t 1 and 2).
        b.insert(&TfMessage { transforms: vec![tf("world", "base", 0.0, [0.0, 0.0, 1.0], 0.0)] }, Stream::Static, 0.0);
        b.insert(
            &TfMessage { transforms: vec![tf("base", "link", 2.0, [1.0, 0.0, 0.0], 0.0), tf("base", "link", 1.0, [0.0, 0.0, 0.0], 0.0)] },
            Stream::Moving,
            1.0,
        );
        let p = b.point_in("link", Vec3::ZERO, "world", 1.5).unwrap();
        assert!((p - Vec3::new(0.5, 0.0, 1.0)).length() < 1e-6, "{p}");
        // An offset in the link's frame turns with it: base rotated a quarter turn.
        b.insert(
            &TfMessage { transforms: vec![tf("world", "base", 0.0, [0.0, 0.0, 1.0], std::f32::consts::FRAC_PI_2)] },
            Stream::Static,
            0.0,
        );
        let p = b.point_in("link", Vec3::new(0.1, 0.0, 0.0), "world", 2.0).unwrap();
        assert!((p - Vec3::new(0.0, 1.1, 1.0)).length() < 1e-5, "{p}");
        // Newest within STALE is used, beyond it is stale; unknown frames are named.
        assert!(b.point_in("link", Vec3::ZERO, "world", 2.0 + STALE * 0.5).is_ok());
        assert!(matches!(b.point_in("link", Vec3::ZERO, "world", 2.0 + STALE * 2.0), Err(TfError::Stale { .. })));
        assert!(matches!(b.point_in("gripper", Vec3::ZERO, "world", 2.0), Err(TfError::NotOnTf { frame, .. }) if frame == "gripper"));
        assert!(matches!(b.point_in("link", Vec3::ZERO, "map", 2.0), Err(TfError::NotOnTf { frame, .. }) if frame == "world"));
    }

    #[test]
    fn bad_transforms_are_skipped() {
        let mut b = TfBuffer::default();
        let mut nan = tf("world", "a", 0.0, [f64::NAN, 0.0, 0.0], 0.0);
        let looped = tf("a", "a", 0.0, [0.0; 3], 0.0);
        let mut zero = tf("world", "b", 0.0, [0.0; 3], 0.0);
        zero.transform.rotation = Quaternion::default();
        assert_eq!(b.insert(&TfMessage { transforms: vec![nan.clone(), looped, zero] }, Stream::Moving, 0.0).skipped, 3);
        nan.transform.translation.x = 1.0;
        assert_eq!(b.insert(&TfMessage { transforms: vec![nan] }, Stream::Moving, 0.0).skipped, 0);
        for i in 0..HISTORY + 10 {
            b.insert(&TfMessage { transforms: vec![tf("world", "a", i as f64, [0.0; 3], 0.0)] }, Stream::Moving, i as f64);
        }
        assert_eq!(b.frames["a"].moving.len(), HISTORY);
    }

    #[test]
    fn a_far_future_or_far_away_transform_never_captures_its_frame() {
        let mut b = TfBuffer::default();
        // Stamped 2^31-1 s with x = 3e38: refused, so the normal stream after it places the frame.
        let mut wild = tf("world", "c", i32::MAX as f64, [3e38, 0.0, 0.0], 0.0);
        let r = b.insert(&TfMessage { transforms: vec![wild.clone()] }, Stream::Moving, 100.0);
        assert_eq!(r.skipped, 1);
        assert!(r.why.unwrap().contains("'c'"));
        wild.transform.translation.x = 0.2;
        assert_eq!(b.insert(&TfMessage { transforms: vec![wild] }, Stream::Moving, 100.0).skipped, 1, "still too far ahead");
        let far = tf("world", "c", 100.0, [2e6, 0.0, 0.0], 0.0);
        assert_eq!(b.insert(&TfMessage { transforms: vec![far] }, Stream::Moving, 100.0).skipped, 1, "too far away");
        for k in 0..5 {
            b.insert(
                &TfMessage { transforms: vec![tf("world", "c", 100.0 + k as f64 * 0.1, [0.2, 0.0, 0.4], 0.0)] },
                Stream::Moving,
                100.0,
            );
        }
        let p = b.point_in("c", Vec3::ZERO, "world", 100.4).unwrap();
        assert!((p - Vec3::new(0.2, 0.0, 0.4)).length() < 1e-6, "{p}");
        // A sender whose clock went back (a restart): its history starts again.
        b.insert(&TfMessage { transforms: vec![tf("world", "c", 50.0, [0.5, 0.0, 0.0], 0.0)] }, Stream::Moving, 100.0);
        assert_eq!(b.frames["c"].moving.len(), 1);
    }

    #[test]
    fn a_flood_of_frames_evicts_the_unused_ones_and_keeps_those_in_use() {
        let mut b = TfBuffer::default();
        b.insert(&TfMessage { transforms: vec![tf("world", "arm", 1.0, [1.0, 0.0, 0.0], 0.0)] }, Stream::Static, 1.0);
        assert!(b.point_in("arm", Vec3::ZERO, "world", 1.0).is_ok());
        let junk: Vec<_> = (0..10_000).map(|k| tf("world", &format!("junk{k}"), 1.0, [0.0; 3], 0.0)).collect();
        let r = b.insert(&TfMessage { transforms: junk }, Stream::Moving, 1.0);
        assert_eq!((r.skipped, b.len()), (0, MAX_FRAMES));
        assert_eq!(r.evicted, 10_000 + 1 - MAX_FRAMES);
        // A new collider frame still gets in, and the frame in use stayed.
        assert_eq!(b.insert(&TfMessage { transforms: vec![tf("world", "d", 1.0, [0.0, 2.0, 0.0], 0.0)] }, Stream::Moving, 1.0).skipped, 0);
        assert!(b.point_in("d", Vec3::ZERO, "world", 1.0).is_ok());
        assert!(b.point_in("arm", Vec3::ZERO, "world", 1.0).is_ok());
    }

    #[test]
    fn huge_finite_quaternions_are_normalised_in_f64() {
        let mut b = TfBuffer::default();
        let mut t = tf("world", "c", 0.0, [0.1, 0.0, 0.3], 0.0);
        t.transform.rotation = Quaternion { x: 0.0, y: 0.0, z: 3e19, w: 3e19 };
        assert_eq!(b.insert(&TfMessage { transforms: vec![t] }, Stream::Static, 0.0).skipped, 0);
        // A quarter turn about z: the child's (0.2, 0, 0) lands at (0.1, 0.2, 0.3).
        let p = b.point_in("c", Vec3::new(0.2, 0.0, 0.0), "world", 0.0).unwrap();
        assert!((p - Vec3::new(0.1, 0.2, 0.3)).length() < 1e-6, "{p}");
        let mut inf = tf("world", "e", 0.0, [0.0; 3], 0.0);
        inf.transform.rotation = Quaternion { x: 0.0, y: 0.0, z: f64::MAX, w: f64::MAX };
        assert_eq!(b.insert(&TfMessage { transforms: vec![inf] }, Stream::Static, 0.0).skipped, 0, "f64::MAX components still normalise");
    }
}
