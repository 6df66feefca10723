/*!
`depth/points`: the camera's registered cloud at `depth_points_rate` (an organised PointCloud2 of
x y z rgb in the camera's optical frame, NaN where the ray meets nothing), made from the next
frame the camera draws after it is due: at most one per image, with the images' stamp and frame.
*/

use ros2_client::Publisher;

use crate::ros::outputs::{Output, Setup, Turn};
use crate::ros::params::settings::NodeSettings;
use crate::ros::wire::qos;
use crate::ros::wire;
use crate::ros::NodeError;

/// The registered cloud's publisher, and the frame it waits for.
pub struct DepthPoints {
    publisher: Publisher<wire::PointCloud2>,
    /// Due: the frame after this one goes out (None: not due).
    after: Option<u64>,
}

impl DepthPoints {
    /// The publisher, with the cloud's QoS.
    pub fn new(s: &mut Setup) -> Result<Self, NodeError> {
        Ok(Self { publisher: s.names.publisher(s.node, "depth/points", &qos::cloud_qos(s.settings.qos))?, after: None })
    }
}

impl Output for DepthPoints {
    fn rate(&self, s: &NodeSettings) -> f64 {
        s.depth_points_rate
    }

    fn due(&mut self, t: &mut Turn) {
        self.after.get_or_insert(t.frames.seq());
    }

    fn poll(&mut self, t: &mut Turn) {
        let Some(after) = self.after else { return };
        let Some(shot) = t.frames.latest().filter(|s| s.seq > after) else { return };
        self.after = None;
        let f = &shot.frame;
        let cloud = wire::PointCloud2::organised_xyzrgb(shot.header.clone(), f.width, f.height, f.registered_points(&shot.camera));
        if let Err(e) = self.publisher.publish(cloud) {
            log::debug!("depth/points not written: {e:?}");
        }
    }
}
