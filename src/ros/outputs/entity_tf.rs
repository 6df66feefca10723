/*!
The entities' frames on `/tf`: child `<entity>` under the cloud's frame, stamped as the state, at
the cloud's rate and whenever one changed (their spheres are colliders: the markers and the depth
camera show them with the others; their wrenches are `entity_wrench`'s).
*/

use ros2_client::Publisher;

use crate::ros::outputs::{Output, Setup, Turn};
use crate::ros::params::settings::NodeSettings;
use crate::ros::wire::qos;
use crate::ros::wire::{Header, Quaternion, TfMessage, Transform, TransformStamped};
use crate::ros::NodeError;

/// The entities' frames on `/tf`.
pub struct EntityTf {
    publisher: Publisher<TfMessage>,
}

impl EntityTf {
    /// `/tf` as tf2's listener reads it.
    pub fn new(s: &mut Setup) -> Result<Self, NodeError> {
        Ok(Self { publisher: s.names.publisher(s.node, "/tf", &qos::tf())? })
    }
}

impl Output for EntityTf {
    fn rate(&self, s: &NodeSettings) -> f64 {
        s.publish_rate
    }

    fn follows_changes(&self) -> bool {
        true
    }

    fn due(&mut self, t: &mut Turn) {
        let transforms: Vec<TransformStamped> = t
            .sim
            .entities()
            .iter()
            .map(|e| {
                let q = e.state.orientation;
                TransformStamped {
                    header: Header { stamp: t.stamp, frame_id: t.settings.frame_id.clone() },
                    child_frame_id: e.name.clone(),
                    transform: Transform {
                        translation: e.state.position.into(),
                        rotation: Quaternion { x: q.x as f64, y: q.y as f64, z: q.z as f64, w: q.w as f64 },
                    },
                }
            })
            .collect();
        if transforms.is_empty() {
            return;
        }
        if let Err(e) = self.publisher.publish(TfMessage { transforms }) {
            log::debug!("tf not written: {e:?}");
        }
    }
}
