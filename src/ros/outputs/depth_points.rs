/*!
`depth/points`: the camera's registered cloud at `depth_points_rate` (an organised PointCloud2 of
x y z rgb in the camera's optical frame, NaN where the ray meets nothing), made from the next
frame the camera draws after it is due (it asks the camera for one: it runs without the images),
with the images' stamp and frame; a frame drawn for both serves both.
*/

use std::sync::Arc;

use ros2_client::Publisher;

use crate::ros::outputs::writer::Writer;

use crate::ros::outputs::{Output, Setup, Turn};
use crate::ros::params::settings::NodeSettings;
use crate::ros::wire::qos;
use crate::ros::wire;
use crate::ros::NodeError;

/// The registered cloud's publisher (written on a thread of its own), and the frame it waits for.
pub struct DepthPoints {
    publisher: Arc<Publisher<wire::PointCloud2>>,
    writer: Writer,
    /// Due: the frame after this one goes out (None: not due).
    after: Option<u64>,
}

impl DepthPoints {
    /// The publisher, with the cloud's QoS.
    pub fn new(s: &mut Setup) -> Result<Self, NodeError> {
        let publisher = Arc::new(s.names.publisher(s.node, "depth/points", &qos::cloud_qos(s.settings.qos))?);
        Ok(Self { publisher, writer: Writer::start("points-writer")?, after: None })
    }
}

impl Output for DepthPoints {
    fn rate(&self, s: &NodeSettings) -> f64 {
        s.depth_points_rate
    }

    fn due(&mut self, t: &mut Turn) {
        self.after.get_or_insert(t.frames.seq());
        crate::ros::outputs::camera::draw(t, "depth_points_rate");
    }

    fn poll(&mut self, t: &mut Turn) {
        let Some(after) = self.after else { return };
        let Some(shot) = t.frames.latest().filter(|s| s.seq > after) else { return };
        self.after = None;
        let f = &shot.frame;
        let cloud = wire::PointCloud2::organised_xyzrgb(shot.header.clone(), f.width, f.height, f.registered_points(&shot.camera));
        let publisher = self.publisher.clone();
        self.writer.send(move || {
            if let Err(e) = publisher.publish(cloud) {
                log::debug!("depth/points not written: {e:?}");
            }
        });
    }

    fn stop(&mut self) {
        self.writer.stop(std::time::Duration::from_millis(500));
    }
}
