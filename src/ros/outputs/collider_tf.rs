/*!
With `collider_tf`, each collider sphere's pose on `/tf` in the cloud's frame at the cloud's rate,
stamped as the state: the parameter's sphere (`particle_sim_collider`) and each one-sphere body's
(`particle_sim_collider_1..16`; a robot's links have frames of their own).
*/

use ros2_client::Publisher;

use crate::ros::inputs::colliders::BodySource;
use crate::ros::outputs::frames::collider_transforms;
use crate::ros::outputs::{Output, Setup, Turn};
use crate::ros::params::settings::NodeSettings;
use crate::ros::wire::qos;
use crate::ros::wire::TfMessage;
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
        if s.collider_tf {
            s.publish_rate
        } else {
            0.0
        }
    }

    fn follows_changes(&self) -> bool {
        true
    }

    fn due(&mut self, t: &mut Turn) {
        let singles = t.colliders.sources().zip(t.sim.bodies()).filter(|(s, _)| !matches!(s, BodySource::Link { .. }));
        let centers: Vec<glam::Vec3> = std::iter::once(t.sim.params().collider_center)
            .chain(singles.filter_map(|(_, b)| b.spheres.first().map(|s| s.center)))
            .collect();
        if let Err(e) = self.publisher.publish(collider_transforms(&centers, &t.settings.frame_id, t.stamp)) {
            log::debug!("tf not written: {e:?}");
        }
    }
}
