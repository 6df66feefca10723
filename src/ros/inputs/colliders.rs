/*!
Collider bodies on a robot: the links of a `collider_spheres` file (each a set of spheres in its
link's TF frame), then one sphere on each of `collider_frames` and `collider_pose_topics`
(`collider_radii`). `/tf` and `/tf_static` fill a [`TfBuffer`]; every turn each body is placed
in the cloud's frame, its frame looked up at the state's time, or at its topic's last
`PoseStamped` (moved into the cloud's frame through TF when it is in another); each sphere moves
at the velocity of its own motion (so a turning link's spheres move as it turns). A frame that
is unknown or stale, or a pose that cannot be placed, leaves its body where it was, at rest;
after [`LOST_AFTER`] of failing ([`FIRST_PLACED_WITHIN`] before it was ever placed) it is said
lost (at most once per [`SAY_AGAIN`] per source), and found again when it comes back.
*/

use std::collections::{HashMap, HashSet};
use std::sync::Arc;
use std::time::{Duration, Instant};

use glam::{Quat, Vec3};
use ros2_client::{Node, Subscription};

use crate::bodies::{Body, Sphere};
use crate::ros::inputs::tf_buffer::{Inserted, Pose, Stream, TfBuffer, TfError, MAX_FRAMES, MAX_TRANSLATION};
use crate::ros::inputs::{motion_velocity, turn_velocity, POSE_TIMEOUT};
use crate::ros::params::settings::{ColliderSource, NodeSettings};
use crate::ros::wire::names::Names;
use crate::ros::wire::qos;
use crate::ros::wire::PoseStamped;
use crate::ros::wire::TfMessage;
use crate::ros::{Effects, NodeError};
use crate::sim::Simulation;
use crate::sphere_set::SphereSet;

/// Where a body gets its pose.
#[derive(Clone, Debug, PartialEq)]
pub enum BodySource {
    /// A link of the sphere file: its TF frame and its spheres (centre in the link frame, radius).
    Link {
        /// The link's frame.
        frame: String,
        /// Its spheres.
        spheres: Vec<(Vec3, f32)>,
    },
    /// A TF frame carrying one sphere at its origin.
    Frame {
        /// The frame.
        frame: String,
        /// The sphere's radius, m.
        radius: f32,
    },
    /// A `PoseStamped` topic carrying one sphere.
    Topic {
        /// The topic.
        topic: String,
        /// The sphere's radius, m.
        radius: f32,
    },
}

impl BodySource {
    /// How it is named in the log and in its wrench topic.
    pub fn name(&self) -> &str {
        match self {
            Self::Link { frame, .. } | Self::Frame { frame, .. } => frame,
            Self::Topic { topic, .. } => topic,
        }
    }

    /// The frame its wrench is expressed in: its link's, or (a pose topic's sphere) the cloud's.
    pub fn wrench_frame<'a>(&'a self, cloud_frame: &'a str) -> &'a str {
        match self {
            Self::Link { frame, .. } | Self::Frame { frame, .. } => frame,
            Self::Topic { .. } => cloud_frame,
        }
    }

    fn radii(&self) -> Vec<f32> {
        match self {
            Self::Link { spheres, .. } => spheres.iter().map(|(_, r)| *r).collect(),
            Self::Frame { radius, .. } | Self::Topic { radius, .. } => vec![*radius],
        }
    }
}

/// A body's last place: its frame, its spheres' centres, the simulated time, and when its
/// source last spoke.
#[derive(Clone, Debug)]
struct Placed {
    origin: Vec3,
    rotation: Quat,
    centers: Vec<Vec3>,
    sim_time: f64,
    wall: Instant,
}

/// The TF subscriptions, the pose topics, and the bodies they move.
pub struct TfColliders {
    tf: Subscription<TfMessage>,
    tf_static: Subscription<TfMessage>,
    buffer: TfBuffer,
    /// The pose topics (fixed at start) and the newest pose of each.
    poses: Vec<(String, Subscription<PoseStamped>, Option<PoseStamped>)>,
    /// The sphere set in use (the setting's, read once when it was set), said in the log when
    /// it changes.
    file: Option<Arc<SphereSet>>,
    /// When the links not yet on TF were last listed.
    listed: Option<Instant>,
    /// Per body: its source and where it was (None: never placed).
    last: Vec<(BodySource, Option<Placed>)>,
    /// Sources failing now: since when, and when they were last said lost.
    lost: HashMap<String, Lost>,
    /// What TF said that was refused or evicted, once said (said once per run).
    said_tf: (bool, bool),
}

/// A source fails this long before it is said lost: a frame whose stream comes just slower than
/// [`crate::ros::inputs::tf_buffer::STALE`] flaps between stale and found, and says neither.
pub const LOST_AFTER: Duration = Duration::from_secs(1);
/// A source never placed fails this long before it is said lost: at start the robot's TF
/// comes a little after the node's first turns.
pub const FIRST_PLACED_WITHIN: Duration = Duration::from_secs(5);
/// A source lost again within this long of being said lost is not said again.
pub const SAY_AGAIN: Duration = Duration::from_secs(60);
/// While some of a sphere set's links have never been on TF, they are listed this often.
pub const SUMMARY_EVERY: Duration = Duration::from_secs(5);

/// Whether two sphere sets in force are the same one (read by the same set).
fn same(a: &Option<Arc<SphereSet>>, b: &Option<Arc<SphereSet>>) -> bool {
    match (a, b) {
        (Some(a), Some(b)) => Arc::ptr_eq(a, b),
        (None, None) => true,
        _ => false,
    }
}

/// The log's line for a sphere set taken: where it came from (`collider_spheres PATH` or
/// `robot_description`), its links and spheres, and its notes (what of a robot configuration was
/// not used; how a robot was fitted).
pub fn loaded_line(origin: &str, set: &SphereSet) -> String {
    let notes = if set.notes.is_empty() { String::new() } else { format!("; {}", set.notes.join("; ")) };
    format!("{origin}: {} links, {} spheres{notes}", set.links.len(), set.total())
}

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
                let sub = names.sub(node, "", &t, &qos::best_effort())?;
                poses.push((t, sub, None));
            }
        }
        Ok(Self {
            tf: names.sub(node, "", "/tf", &qos::tf())?,
            tf_static: names.sub(node, "", "/tf_static", &qos::latched_reader())?,
            buffer: TfBuffer::default(),
            poses,
            file: None,
            listed: None,
            last: Vec::new(),
            lost: HashMap::new(),
            said_tf: (false, false),
        })
    }

    /// The pose of `frame` in `target` at time `at` from the TF the node has heard (the camera's).
    pub fn pose_of(&self, frame: &str, target: &str, at: f64) -> Result<Pose, TfError> {
        self.buffer.pose_in(frame, target, at)
    }

    /// The bodies' sources, in the order of the simulation's bodies (its links 1..).
    pub fn sources(&self) -> impl Iterator<Item = &BodySource> {
        self.last.iter().map(|(s, _)| s)
    }

    /// Each source and whether its body was ever placed (a frame TF never gave is not in the
    /// world: no wrench topic is made for it).
    pub fn placed(&self) -> impl Iterator<Item = (&BodySource, bool)> {
        self.last.iter().map(|(s, p)| (s, p.is_some()))
    }

    /// The sources `settings` name: the sphere set's links (said in the log when the set is a
    /// new one), then the frames and the topics.
    fn wanted(&mut self, settings: &NodeSettings, out: &mut Effects) -> Vec<BodySource> {
        let in_use = settings.sphere_set();
        let set = in_use.as_ref().map(|(s, _)| (*s).clone());
        if !same(&set, &self.file) {
            self.file = set.clone();
            self.listed = None;
            if let Some((s, origin)) = &in_use {
                let unused = settings.collider_spheres.set.is_some() && settings.robot_description.set.is_some();
                let also = if unused { " (robot_description's spheres are not used while collider_spheres is set)" } else { "" };
                out.said.push(format!("{}{also}", loaded_line(origin, s)));
            }
        }
        let links = set.iter().flat_map(|s| s.links.iter()).map(|l| BodySource::Link { frame: l.name.clone(), spheres: l.spheres.clone() });
        let singles = settings.collider_sources().into_iter().map(|(s, radius)| match s {
            ColliderSource::Frame(frame) => BodySource::Frame { frame, radius },
            ColliderSource::Topic(topic) => BodySource::Topic { topic, radius },
        });
        links.chain(singles).collect()
    }

    /// Every [`SUMMARY_EVERY`] while some of the sphere set's links have not been on TF (after
    /// the start's grace): one line naming them.
    fn list_missing(&mut self, out: &mut Effects) {
        let missing: Vec<&str> = self
            .last
            .iter()
            .filter(|(s, p)| matches!(s, BodySource::Link { .. }) && p.is_none())
            .map(|(s, _)| s.name())
            .filter(|n| self.lost.get(*n).is_some_and(|l| l.since.elapsed() >= FIRST_PLACED_WITHIN))
            .collect();
        if missing.is_empty() || self.listed.is_some_and(|t| t.elapsed() < SUMMARY_EVERY) {
            return;
        }
        self.listed = Some(Instant::now());
        let links = self.last.iter().filter(|(s, _)| matches!(s, BodySource::Link { .. })).count();
        let shown: Vec<String> = missing.iter().take(8).map(|n| crate::params::short(n)).collect();
        let more = if missing.len() > shown.len() { format!(" and {} more", missing.len() - shown.len()) } else { String::new() };
        out.refused.push(format!(
            "sphere-set links: {} of {links} links not on TF yet: {}{more} (they stay out of the pile until TF places them)",
            missing.len(),
            shown.join(", ")
        ));
    }

    /// Takes what TF and the pose topics said and moves the bodies, their frames looked up at
    /// time `at` (the stamps' clock).
    pub fn update(&mut self, sim: &mut Simulation, settings: &NodeSettings, at: f64, out: &mut Effects) {
        let fresh = self.take_inputs(at, out);
        let sources = self.wanted(settings, out);
        if sources.is_empty() && sim.bodies().is_empty() {
            return;
        }
        if self.last.iter().map(|(s, _)| s).ne(sources.iter()) {
            self.last = sources.into_iter().map(|s| (s, None)).collect();
            // Only the sources in use are remembered (ever-new names would grow it without end).
            let names: HashSet<&str> = self.last.iter().map(|(s, _)| s.name()).collect();
            self.lost.retain(|k, _| names.contains(k.as_str()));
        }
        let frame_id = settings.frame_id.as_str();
        let mut bodies = Vec::with_capacity(self.last.len());
        for k in 0..self.last.len() {
            let placed = self.place(&self.last[k].0, &fresh, frame_id, at);
            let previous = sim.bodies().get(k).map(|b| (b.spheres.iter().map(|s| s.velocity).collect::<Vec<_>>(), b.spin));
            bodies.push(self.settle(k, placed, previous, sim, out));
        }
        if let Err(e) = sim.set_bodies(bodies) {
            out.refused.push(format!("colliders: {e}"));
        }
        self.list_missing(out);
    }

    /// Where source `s` is now: Ok(None) when it said nothing new (a topic).
    fn place(&self, s: &BodySource, fresh: &HashSet<String>, frame_id: &str, at: f64) -> Result<Option<Placing>, PlaceError> {
        match s {
            BodySource::Link { frame, spheres } => {
                let p = self.buffer.pose_in(frame, frame_id, at)?;
                Ok(Some((p.origin, p.rotation, spheres.iter().map(|(c, _)| p.origin + p.rotation * *c).collect())))
            }
            BodySource::Frame { frame, .. } => {
                Ok(self.buffer.pose_in(frame, frame_id, at).map(|p| Some((p.origin, p.rotation, vec![p.origin])))?)
            }
            BodySource::Topic { topic, .. } => {
                let newest = self.poses.iter().find(|(n, ..)| n == topic).and_then(|(_, _, m)| m.as_ref());
                match newest {
                    // Nothing yet, or nothing new: the sphere stays (stopping once stale).
                    None => Ok(None),
                    Some(_) if !fresh.contains(topic) => Ok(None),
                    Some(m) => pose_in(&self.buffer, m, frame_id).map(|c| Some((c, Quat::IDENTITY, vec![c]))),
                }
            }
        }
    }

    /// Body `k` from where it was placed (or why not), its spheres' velocities and its spin from
    /// their motion (`previous`: the velocities and spin in force). The spin is the link's: a
    /// turning link's spheres' surfaces move with it, not only their centres.
    fn settle(
        &mut self,
        k: usize,
        placed: Result<Option<Placing>, PlaceError>,
        previous: Option<(Vec<Vec3>, Vec3)>,
        sim: &Simulation,
        out: &mut Effects,
    ) -> Body {
        let (source, last) = &mut self.last[k];
        let radii = source.radii();
        let name = source.name().to_string();
        let (previous, previous_spin) = previous.filter(|(v, _)| v.len() == radii.len()).unzip();
        let reach = radii.iter().fold(0.0f32, |a, r| a.max(*r));
        let body = |origin, rotation, centers: &[Vec3], v: &dyn Fn(usize) -> Vec3, spin, scale: f32| Body {
            origin,
            rotation,
            spheres: centers
                .iter()
                .zip(&radii)
                .enumerate()
                .map(|(i, (c, r))| Sphere { center: *c, radius: r * scale, velocity: v(i) })
                .collect(),
            spin,
        };
        let at_rest = |_: usize| Vec3::ZERO;
        match placed {
            Ok(Some((origin, rotation, centers))) => {
                let was = last.as_ref();
                let spin_now = previous_spin.filter(|_| was.is_some()).unwrap_or(Vec3::ZERO);
                let spin = turn_velocity(sim, rotation, was.map(|w| (w.rotation, w.sim_time)), spin_now, reach);
                let v: Vec<Vec3> = centers
                    .iter()
                    .enumerate()
                    .map(|(i, c)| {
                        // A body placed for the first time is at rest.
                        let current = previous.as_ref().filter(|_| was.is_some()).map_or(Vec3::ZERO, |p| p[i]);
                        motion_velocity(sim, *c, was.map(|w| (w.centers[i], w.sim_time)), current)
                    })
                    .collect();
                if self.lost.remove(&name).is_some_and(|l| l.said.is_some()) {
                    log::info!("collider {name} found again");
                }
                *last = Some(Placed { origin, rotation, centers: centers.clone(), sim_time: sim.sim_time(), wall: Instant::now() });
                body(origin, rotation, &centers, &|i| v[i], spin, 1.0)
            }
            Ok(None) => {
                // A topic that said nothing new: where it was, moving on until it goes quiet.
                let moving = last.as_ref().is_some_and(|p| p.wall.elapsed() < POSE_TIMEOUT);
                let keep = |i: usize| if moving { previous.as_ref().map_or(Vec3::ZERO, |p| p[i]) } else { Vec3::ZERO };
                match last {
                    Some(p) => body(p.origin, p.rotation, &p.centers, &keep, Vec3::ZERO, 1.0),
                    None => body(Vec3::ZERO, Quat::IDENTITY, &vec![Vec3::ZERO; radii.len()], &at_rest, Vec3::ZERO, 0.0),
                }
            }
            Err(e) => {
                let lost = self.lost.entry(name.clone()).or_insert(Lost { since: Instant::now(), said: None });
                let grace = if last.is_some() { LOST_AFTER } else { FIRST_PLACED_WITHIN };
                // A set's link never placed is listed with the others ([`Self::list_missing`]).
                let listed = matches!(source, BodySource::Link { .. }) && last.is_none();
                if !listed && lost.since.elapsed() >= grace && lost.said.is_none_or(|t| t.elapsed() >= SAY_AGAIN) {
                    lost.said = Some(Instant::now());
                    out.refused.push(format!("collider {name}: {e}; it stays where it was"));
                }
                // Where it was, at rest; a body never placed is not there at all.
                match last {
                    Some(p) => body(p.origin, p.rotation, &p.centers, &at_rest, Vec3::ZERO, 1.0),
                    None => body(Vec3::ZERO, Quat::IDENTITY, &vec![Vec3::ZERO; radii.len()], &at_rest, Vec3::ZERO, 0.0),
                }
            }
        }
    }
}

impl TfColliders {
    /// Takes what `/tf`, `/tf_static` and the pose topics said; returns the topics with a new pose.
    fn take_inputs(&mut self, at: f64, out: &mut Effects) -> HashSet<String> {
        while let Ok(Some((m, _))) = self.tf.take() {
            let r = self.buffer.insert(&m, Stream::Moving, at);
            self.say_tf(r, out);
        }
        while let Ok(Some((m, _))) = self.tf_static.take() {
            let r = self.buffer.insert(&m, Stream::Static, at);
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

/// A pose's position in `frame_id`: as it is when it is in that frame (or names none), else
/// through TF at the pose's stamp.
fn pose_in(buffer: &TfBuffer, m: &PoseStamped, frame_id: &str) -> Result<Vec3, PlaceError> {
    let p = m.pose.position;
    let c = Vec3::new(p.x as f32, p.y as f32, p.z as f32);
    if !c.is_finite() || [p.x, p.y, p.z].iter().any(|v| v.abs() > MAX_TRANSLATION) {
        return Err(PlaceError::Position { max: MAX_TRANSLATION });
    }
    let frame = m.header.frame_id.trim_start_matches('/');
    if frame.is_empty() || frame == frame_id.trim_start_matches('/') {
        return Ok(c);
    }
    Ok(buffer.point_in(frame, c, frame_id, m.header.stamp.as_secs())?)
}

/// A body's frame and its spheres' centres, as placed: origin, orientation, centres.
type Placing = (Vec3, Quat, Vec<Vec3>);

/// Why a body could not be placed this turn.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PlaceError {
    /// TF has no pose for its frame.
    #[error(transparent)]
    Tf(#[from] TfError),
    /// A pose topic's position that is not finite or too far.
    #[error("position must be finite (and within {max:e} m)")]
    Position {
        /// The bound, m.
        max: f64,
    },
}
