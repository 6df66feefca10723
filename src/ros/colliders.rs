/*!
Collider spheres on a robot's TF frames (`collider_frames`, `collider_radii`): `/tf` and
`/tf_static` fill a [`TfBuffer`]; every turn each sphere is placed at its frame's origin in the
cloud's frame at the state's time, with the velocity of its motion. A frame that is unknown or
stale leaves its sphere where it was, at rest, and says so once (until it is found again).
*/

use std::collections::HashSet;

use glam::Vec3;
use ros2_client::{Node, Subscription};

use super::settings::NodeSettings;
use super::tf::{TfBuffer, TfMessage};
use super::topics::{self, Names};
use super::{Effects, NodeError};
use crate::layout::Collider;
use crate::sim::Simulation;

/// The TF subscriptions and the spheres they move.
pub struct TfColliders {
    tf: Subscription<TfMessage>,
    tf_static: Subscription<TfMessage>,
    buffer: TfBuffer,
    /// Per sphere: frame, where it was and at which simulated time (None: never found).
    last: Vec<(String, Option<(Vec3, f64)>)>,
    /// Frames said to be missing (said once).
    missing: HashSet<String>,
}

impl TfColliders {
    /// Subscribes to `/tf` (reliable, keep last 100: tf2's listener) and `/tf_static` (latched).
    pub fn new(names: &Names, node: &mut Node) -> Result<Self, NodeError> {
        Ok(Self {
            tf: names.sub(node, "", "/tf", &topics::tf())?,
            tf_static: names.sub(node, "", "/tf_static", &topics::latched_reader())?,
            buffer: TfBuffer::default(),
            last: Vec::new(),
            missing: HashSet::new(),
        })
    }

    /// Takes what TF said and moves the spheres to their frames at time `at` (the stamps' clock).
    pub fn update(&mut self, sim: &mut Simulation, settings: &NodeSettings, at: f64, out: &mut Effects) {
        let mut skipped = 0;
        while let Ok(Some((m, _))) = self.tf.take() {
            skipped += self.buffer.insert(&m, false);
        }
        while let Ok(Some((m, _))) = self.tf_static.take() {
            skipped += self.buffer.insert(&m, true);
        }
        if skipped > 0 {
            log::debug!("{skipped} TF transforms skipped (not finite, looped or too many frames)");
        }
        let frames = settings.collider_frames();
        if frames.is_empty() && sim.colliders().is_empty() {
            return;
        }
        if self.last.iter().map(|(f, _)| f.as_str()).ne(frames.iter().map(|(f, _)| f.as_str())) {
            self.last = frames.iter().map(|(f, _)| (f.clone(), None)).collect();
        }
        let (now, p) = (sim.sim_time(), sim.params());
        let vmax = 0.5 * p.particle_radius / p.dt;
        let mut spheres = Vec::with_capacity(frames.len());
        for ((frame, radius), (_, last)) in frames.iter().zip(&mut self.last) {
            match self.buffer.point_in(frame, Vec3::ZERO, settings.frame_id(), at) {
                Ok(c) => {
                    let mut v = match *last {
                        Some((l, t)) if now > t => (c - l) / (now - t) as f32,
                        Some(_) => spheres_velocity(sim.colliders(), spheres.len()),
                        None => Vec3::ZERO,
                    };
                    if v.length() > vmax {
                        v = v.normalize() * vmax;
                    }
                    if self.missing.remove(frame) {
                        log::info!("collider frame '{frame}' found again");
                    }
                    *last = Some((c, now));
                    spheres.push(Collider { center: c, radius: *radius, velocity: v, _pad: 0.0 });
                }
                Err(e) => {
                    if self.missing.insert(frame.clone()) {
                        out.refused.push(format!("collider frame: {e}; its sphere stays where it was"));
                    }
                    // Where it was, at rest; a sphere never found is not there at all.
                    let (c, r) = last.map_or((Vec3::ZERO, 0.0), |(c, _)| (c, *radius));
                    spheres.push(Collider { center: c, radius: r, velocity: Vec3::ZERO, _pad: 0.0 });
                }
            }
        }
        if let Err(e) = sim.set_colliders(&spheres) {
            out.refused.push(format!("collider frames: {e}"));
        }
    }
}

/// The velocity sphere `i` has now (zero if none).
fn spheres_velocity(spheres: &[Collider], i: usize) -> Vec3 {
    spheres.get(i).map_or(Vec3::ZERO, |c| c.velocity)
}
