/*!
Collider spheres on a robot (`collider_frames`, `collider_pose_topics`, `collider_radii`): `/tf`
and `/tf_static` fill a [`TfBuffer`]; every turn each sphere is placed in the cloud's frame at
its TF frame's origin (at the state's time) or at its topic's last `PoseStamped` (moved into the
cloud's frame through TF when it is in another), with the velocity of its motion. A frame that
is unknown or stale, or a pose that cannot be placed, leaves its sphere where it was, at rest;
after [`LOST_AFTER`] of failing it is said lost (at most once per [`SAY_AGAIN`] per source), and
found again when it comes back.
*/

use std::collections::{HashMap, HashSet};
use std::time::{Duration, Instant};

use glam::Vec3;
use ros2_client::{Node, Subscription};

use crate::layout::{Collider, MAX_COLLIDERS};
use crate::ros::inputs::tf_buffer::{Inserted, TfBuffer, MAX_FRAMES, MAX_TRANSLATION};
use crate::ros::inputs::{motion_velocity, POSE_TIMEOUT};
use crate::ros::params::settings::{ColliderSource, NodeSettings};
use crate::ros::topics::{self, Names};
use crate::ros::wire::PoseStamped;
use crate::ros::wire::TfMessage;
use crate::ros::{Effects, NodeError};
use crate::sim::Simulation;

/// One sphere's last place: centre, simulated time, and when its source last spoke.
type Last = Option<(Vec3, f64, Instant)>;

/// The TF subscriptions, the pose topics, and the spheres they move.
pub struct TfColliders {
    tf: Subscription<TfMessage>,
    tf_static: Subscription<TfMessage>,
    buffer: TfBuffer,
    /// The pose topics (fixed at start) and the newest pose of each.
    poses: Vec<(String, Subscription<PoseStamped>, Option<PoseStamped>)>,
    /// Per sphere: its source and where it was (None: never placed).
    last: Vec<(ColliderSource, Last)>,
    /// Sources failing now: since when, and when they were last said lost.
    lost: HashMap<String, Lost>,
    /// What TF said that was refused or evicted, once said (said once per run).
    said_tf: (bool, bool),
}

/// A source fails this long before it is said lost: a frame whose stream comes just slower than
/// [`crate::ros::inputs::tf_buffer::STALE`] flaps between stale and found, and says neither.
pub const LOST_AFTER: Duration = Duration::from_secs(1);
/// A source lost again within this long of being said lost is not said again.
pub const SAY_AGAIN: Duration = Duration::from_secs(60);

/// A failing source.
#[derive(Clone, Copy, Debug)]
struct Lost {
    since: Instant,
    /// When it was said lost (None: not yet).
    said: Option<Instant>,
}

impl TfColliders {
    /// Subscribes to `/tf` (reliable, keep last 100: tf2's listener), `/tf_static` (latched)
    /// and each of `settings`' pose topics (best effort: any publisher matches).
    pub fn new(names: &Names, node: &mut Node, settings: &NodeSettings) -> Result<Self, NodeError> {
        let mut poses = Vec::new();
        for (source, _) in settings.collider_sources() {
            if let ColliderSource::Topic(t) = source {
                let sub = names.sub(node, "", &t, &topics::best_effort())?;
                poses.push((t, sub, None));
            }
        }
        Ok(Self {
            tf: names.sub(node, "", "/tf", &topics::tf())?,
            tf_static: names.sub(node, "", "/tf_static", &topics::latched_reader())?,
            buffer: TfBuffer::default(),
            poses,
            last: Vec::new(),
            lost: HashMap::new(),
            said_tf: (false, false),
        })
    }

    /// Takes what TF and the pose topics said and moves the spheres, their frames looked up at
    /// time `at` (the stamps' clock).
    pub fn update(&mut self, sim: &mut Simulation, settings: &NodeSettings, at: f64, out: &mut Effects) {
        let fresh = self.take_inputs(at, out);
        let mut sources = settings.collider_sources();
        sources.truncate(MAX_COLLIDERS);
        if sources.is_empty() && sim.colliders().is_empty() {
            return;
        }
        if self.last.iter().map(|(s, _)| s).ne(sources.iter().map(|(s, _)| s)) {
            self.last = sources.iter().map(|(s, _)| (s.clone(), None)).collect();
            // Only the sources in use are remembered (ever-new names would grow it without end).
            let names: HashSet<String> = sources.iter().map(|(s, _)| source_name(s)).collect();
            self.lost.retain(|k, _| names.contains(k));
        }
        let now = sim.sim_time();
        let frame_id = settings.frame_id.as_str();
        let mut spheres = Vec::with_capacity(sources.len());
        for ((source, radius), (_, last)) in sources.iter().zip(&mut self.last) {
            let name = source_name(source);
            let place = match source {
                ColliderSource::Frame(f) => self.buffer.point_in(f, Vec3::ZERO, frame_id, at).map(Some),
                ColliderSource::Topic(t) => {
                    let newest = self.poses.iter().find(|(n, ..)| n == t).and_then(|(_, _, m)| m.as_ref());
                    match newest {
                        // Nothing yet, or nothing new: the sphere stays (stopping once stale).
                        None => Ok(None),
                        Some(_) if !fresh.contains(t) => Ok(None),
                        Some(m) => pose_in(&self.buffer, m, frame_id).map(Some),
                    }
                }
            };
            match place {
                Ok(Some(c)) => {
                    // A sphere placed for the first time is at rest.
                    let current = match last {
                        Some(_) => sim.colliders().get(spheres.len()).map_or(Vec3::ZERO, |s| s.velocity),
                        None => Vec3::ZERO,
                    };
                    let v = motion_velocity(sim, c, last.map(|(l, t, _)| (l, t)), current);
                    if self.lost.remove(&name).is_some_and(|l| l.said.is_some()) {
                        log::info!("collider {name} found again");
                    }
                    *last = Some((c, now, Instant::now()));
                    spheres.push(Collider { center: c, radius: *radius, velocity: v, _pad: 0.0 });
                }
                Ok(None) => {
                    // A topic that said nothing new: where it was, moving on until it goes quiet.
                    let moving = last.is_some_and(|(_, _, w)| w.elapsed() < POSE_TIMEOUT);
                    let v = if moving { sim.colliders().get(spheres.len()).map_or(Vec3::ZERO, |s| s.velocity) } else { Vec3::ZERO };
                    let (c, r) = last.map_or((Vec3::ZERO, 0.0), |(c, ..)| (c, *radius));
                    spheres.push(Collider { center: c, radius: r, velocity: v, _pad: 0.0 });
                }
                Err(e) => {
                    let lost = self.lost.entry(name.clone()).or_insert(Lost { since: Instant::now(), said: None });
                    if lost.since.elapsed() >= LOST_AFTER && lost.said.is_none_or(|t| t.elapsed() >= SAY_AGAIN) {
                        lost.said = Some(Instant::now());
                        out.refused.push(format!("collider {name}: {e}; its sphere stays where it was"));
                    }
                    // Where it was, at rest; a sphere never placed is not there at all.
                    let (c, r) = last.map_or((Vec3::ZERO, 0.0), |(c, ..)| (c, *radius));
                    spheres.push(Collider { center: c, radius: r, velocity: Vec3::ZERO, _pad: 0.0 });
                }
            }
        }
        if let Err(e) = sim.set_colliders(&spheres) {
            out.refused.push(format!("colliders: {e}"));
        }
    }
}

impl TfColliders {
    /// Takes what `/tf`, `/tf_static` and the pose topics said; returns the topics with a new pose.
    fn take_inputs(&mut self, at: f64, out: &mut Effects) -> HashSet<String> {
        while let Ok(Some((m, _))) = self.tf.take() {
            let r = self.buffer.insert(&m, false, at);
            self.say_tf(r, out);
        }
        while let Ok(Some((m, _))) = self.tf_static.take() {
            let r = self.buffer.insert(&m, true, at);
            self.say_tf(r, out);
        }
        let mut fresh = HashSet::new();
        for (topic, sub, newest) in &mut self.poses {
            while let Ok(Some((m, _))) = sub.take() {
                *newest = Some(m);
                fresh.insert(topic.clone());
            }
        }
        fresh
    }

    /// Says once per run that TF transforms were refused, and once that frames were evicted.
    fn say_tf(&mut self, r: Inserted, out: &mut Effects) {
        if let (Some(why), false) = (r.why, self.said_tf.0) {
            self.said_tf.0 = true;
            out.refused.push(format!("TF: {why} (said once; later ones are skipped silently)"));
        }
        if r.evicted > 0 && !self.said_tf.1 {
            self.said_tf.1 = true;
            out.refused.push(format!(
                "TF: more than {MAX_FRAMES} frames; the least recently updated ones that no collider uses are dropped (said once)"
            ));
        }
    }
}

/// How a source is named in the log.
fn source_name(s: &ColliderSource) -> String {
    match s {
        ColliderSource::Frame(f) => f.clone(),
        ColliderSource::Topic(t) => format!("topic {t}"),
    }
}

/// A pose's position in `frame_id`: as it is when it is in that frame (or names none), else
/// through TF at the pose's stamp.
fn pose_in(buffer: &TfBuffer, m: &PoseStamped, frame_id: &str) -> Result<Vec3, String> {
    let p = m.pose.position;
    let c = Vec3::new(p.x as f32, p.y as f32, p.z as f32);
    if !c.is_finite() || [p.x, p.y, p.z].iter().any(|v| v.abs() > MAX_TRANSLATION) {
        return Err(format!("position must be finite (and within {MAX_TRANSLATION:e} m)"));
    }
    let frame = m.header.frame_id.trim_start_matches('/');
    if frame.is_empty() || frame == frame_id.trim_start_matches('/') {
        return Ok(c);
    }
    buffer.point_in(frame, c, frame_id, m.header.stamp.as_secs())
}
