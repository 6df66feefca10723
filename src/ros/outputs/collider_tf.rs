/*!
The simulation's moving frames on `/tf` in the cloud's frame at the cloud's rate (and whenever a
reply promised a change), stamped as the state: each entity's frame (`<entity>`, always), and
with `collider_tf` each collider sphere's pose: the parameter's sphere (`particle_sim_collider`)
and each one-sphere body's (`particle_sim_collider_1..16`; a robot's links have frames of their
own).
*/

use ros2_client::Publisher;

use crate::ros::inputs::colliders::BodySource;
use crate::ros::outputs::frames::collider_transforms;
use crate::ros::outputs::{Output, Setup, Turn};
use crate::ros::params::settings::NodeSettings;
use crate::ros::wire::qos;
use crate::ros::wire::{Header, TfMessage, Transform, TransformStamped};
use crate::ros::NodeError;

/// The `/tf` publisher.
pub struct ColliderTf {
    publisher: Publisher<TfMessage>,
}

impl ColliderTf {
    /// `/tf` as tf2's listener reads it.
    pub fn new(s: &mut Setup) -> Result<Self, NodeError> {
        Ok(Self { publisher: s.names.publisher(s.node, "/tf", &qos::tf())? })
    }
}

impl Output for ColliderTf {
    fn rate(&self, s: &NodeSettings) -> f64 {
        s.publish_rate
    }

    fn follows_changes(&self) -> bool {
        true
    }

    fn due(&mut self, t: &mut Turn) {
        let mut msg = TfMessage::default();
        if t.settings.collider_tf {
            let singles = t.colliders.sources().zip(t.sim.bodies()).filter(|(s, _)| !matches!(s, BodySource::Link { .. }));
            let centers: Vec<glam::Vec3> = std::iter::once(t.sim.params().collider_center)
                .chain(singles.filter_map(|(_, b)| b.spheres.first().map(|s| s.center)))
                .collect();
            msg = collider_transforms(&centers, &t.settings.frame_id, t.stamp);
        }
        msg.transforms.extend(t.sim.entities().iter().map(|e| {
            let q = e.state.orientation;
            TransformStamped {
                header: Header { stamp: t.stamp, frame_id: t.settings.frame_id.clone() },
                child_frame_id: e.name.clone(),
                transform: Transform {
                    translation: e.state.position.into(),
                    rotation: q.into(),
                },
            }
        }));
        if msg.transforms.is_empty() {
            return;
        }
        if let Err(e) = self.publisher.publish(msg) {
            log::debug!("tf not written: {e:?}");
        }
    }
}
