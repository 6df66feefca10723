/*!
The camera: at `image_rate`, `color/image` + `color/camera_info` (and their aliases `image` and
`camera_info`) and `depth/image` + `depth/camera_info`, all of one frame and stamp ([`Images`]);
and the frames they come from ([`Frames`]: through the fixed camera, or the one on the TF frame
`camera_frame`, looked up at the state's time), which `depth/points` shares.
*/

use std::time::Instant;

use ros2_client::Publisher;

use crate::render::{Camera, CameraView, Coloring, Frame, PendingFrame};
use crate::ros::inputs::tf_buffer::{Pose, TfError};
use std::sync::Arc;

use crate::ros::outputs::writer::Writer;
use crate::ros::outputs::{Output, Setup, Turn};
use crate::ros::params::settings::NodeSettings;
use crate::ros::wire::qos;
use crate::ros::wire;
use crate::ros::NodeError;
use crate::sim::Simulation;

/// A frame that came back, with what it was asked for.
pub struct Shot {
    /// The colour and depth image.
    pub frame: Frame,
    /// The header of every message of it.
    pub header: wire::Header,
    /// The camera it was drawn through.
    pub camera: Camera,
    /// Its number (frames count from 1).
    pub seq: u64,
}

/// The camera's frames: one on its way at a time, and the last that came back.
pub struct Frames {
    /// The fixed camera (its pose when `camera_frame` is empty; its size and field of view always).
    fixed: Camera,
    coloring: Coloring,
    pending: Option<(PendingFrame, wire::Header, Camera)>,
    latest: Option<Shot>,
    /// Since when `camera_frame` has not been on TF, and whether that was said.
    lost: Option<(Instant, bool)>,
}

impl Frames {
    /// Frame of the fixed camera (an optical frame: x right, y down, z forward).
    pub const FRAME: &'static str = "particle_sim_camera";

    /// The frames of the fixed camera `camera` (and the colouring).
    pub fn new(view: CameraView) -> Self {
        Self { fixed: view.camera, coloring: view.coloring, pending: None, latest: None, lost: None }
    }

    /// The fixed camera.
    pub fn fixed(&self) -> &Camera {
        &self.fixed
    }

    /// The last frame that came back.
    pub fn latest(&self) -> Option<&Shot> {
        self.latest.as_ref()
    }

    /// The number of the last frame that came back (0: none yet).
    pub fn seq(&self) -> u64 {
        self.latest.as_ref().map_or(0, |s| s.seq)
    }

    /// The camera of a frame of `s`'s size: the fixed one, or the one whose optical frame is at
    /// `optical` (a pose in the cloud's frame).
    pub fn camera_at(&self, optical: Option<Pose>, s: &NodeSettings) -> Camera {
        let fixed = Camera { width: s.image_width, height: s.image_height, fov_y_deg: s.image_fov as f32, ..self.fixed };
        optical.map_or(fixed, |p| fixed.from_optical(p.origin, p.rotation))
    }

    /// Submits a frame of the state now through the camera the settings name (`pose`: where TF
    /// puts `camera_frame`, or why not), stamped `stamp`, unless one is on its way. A frame TF
    /// cannot place gives no image, and a warning to say (once, after the grace a body on TF
    /// gets: the robot's TF comes a little after the node starts).
    pub fn request(
        &mut self,
        sim: &mut Simulation,
        s: &NodeSettings,
        stamp: wire::Time,
        pose: Result<Option<Pose>, TfError>,
    ) -> Result<Option<String>, crate::error::SimError> {
        if self.pending.is_some() {
            return Ok(None);
        }
        let pose = match pose {
            Ok(p) => {
                self.lost = None;
                p
            }
            Err(e) => {
                let since = *self.lost.get_or_insert((Instant::now(), false));
                if !since.1 && since.0.elapsed() >= crate::ros::inputs::colliders::FIRST_PLACED_WITHIN {
                    self.lost = Some((since.0, true));
                    return Ok(Some(format!("camera_frame {}: {e}; no images until it is on TF", s.camera_frame)));
                }
                return Ok(None);
            }
        };
        let frame_id = if s.camera_frame.is_empty() { Self::FRAME.to_string() } else { s.camera_frame.clone() };
        let camera = self.camera_at(pose, s);
        let p = sim.render_submit(&camera, self.coloring)?;
        self.pending = Some((p, wire::Header { stamp, frame_id }, camera));
        Ok(None)
    }

    /// Takes the frame on its way if it has come back; a frame that failed turns the camera
    /// off (`off`), with the reason.
    pub fn poll(&mut self, off: &mut Vec<(&'static str, String)>) {
        let Some((pending, ..)) = &self.pending else { return };
        let frame = pending.poll();
        if matches!(frame, Ok(None)) {
            return;
        }
        let Some((_, header, camera)) = self.pending.take() else { return };
        match frame {
            Ok(Some(frame)) => self.latest = Some(Shot { frame, header, camera, seq: self.seq() + 1 }),
            Ok(None) => {}
            Err(e) => {
                // Both outputs drawn from frames stop: a camera that failed fails again.
                off.push(("image_rate", format!("image not rendered ({e})")));
                off.push(("depth_points_rate", format!("image not rendered ({e})")));
            }
        }
    }
}

/// Asks the camera for a frame of the state now, where `camera_frame` is on TF (for the output
/// whose rate is `setting`: the one turned off if drawing fails).
pub fn draw(t: &mut Turn, setting: &'static str) {
    let s = t.settings;
    let pose = if s.camera_frame.is_empty() { Ok(None) } else { t.colliders.pose_of(&s.camera_frame, &s.frame_id, t.stamp.as_secs()).map(Some) };
    match t.frames.request(t.sim, s, t.stamp, pose) {
        Ok(Some(say)) => t.said.push(say),
        Ok(None) => {}
        Err(e) => t.off.push((setting, format!("image not rendered ({e})"))),
    }
}

/// The colour and depth images with their camera_info, written on a thread of their own.
pub struct Images {
    publishers: Arc<ImagePublishers>,
    writer: Writer,
    /// The last frame published.
    seen: u64,
}

/// The image topics' publishers.
struct ImagePublishers {
    color: [Publisher<wire::Image>; 2],
    color_info: [Publisher<wire::CameraInfo>; 2],
    depth: Publisher<wire::Image>,
    depth_info: Publisher<wire::CameraInfo>,
}

impl ImagePublishers {
    /// Writes one frame's messages (a write error carries the whole message: counted, not
    /// printed).
    fn publish(&self, color: wire::Image, depth: wire::Image, info: wire::CameraInfo) {
        let mut failed = 0;
        for (image, inf) in self.color.iter().zip(&self.color_info) {
            failed += image.publish(color.clone()).is_err() as u32;
            failed += inf.publish(info.clone()).is_err() as u32;
        }
        failed += self.depth.publish(depth).is_err() as u32;
        failed += self.depth_info.publish(info).is_err() as u32;
        if failed > 0 {
            log::debug!("{failed} camera messages not written");
        }
    }
}

impl Images {
    /// The publishers, with the cloud's QoS.
    pub fn new(s: &mut Setup) -> Result<Self, NodeError> {
        let (q, n) = (qos::cloud_qos(s.settings.qos), s.names);
        let publishers = ImagePublishers {
            color: [n.publisher(s.node, "color/image", &q)?, n.publisher(s.node, "image", &q)?],
            color_info: [n.publisher(s.node, "color/camera_info", &q)?, n.publisher(s.node, "camera_info", &q)?],
            depth: n.publisher(s.node, "depth/image", &q)?,
            depth_info: n.publisher(s.node, "depth/camera_info", &q)?,
        };
        Ok(Self { publishers: Arc::new(publishers), writer: Writer::start("image-writer")?, seen: 0 })
    }
}

impl Output for Images {
    fn rate(&self, s: &NodeSettings) -> f64 {
        s.image_rate
    }

    fn due(&mut self, t: &mut Turn) {
        draw(t, "image_rate");
    }

    fn poll(&mut self, t: &mut Turn) {
        let Some(shot) = t.frames.latest().filter(|s| s.seq > self.seen) else { return };
        self.seen = shot.seq;
        let info = wire::CameraInfo::of(shot.header.clone(), &shot.camera);
        let (color, depth) = (wire::Image::rgb8(shot.header.clone(), &shot.frame), wire::Image::depth32(shot.header.clone(), &shot.frame));
        let publishers = self.publishers.clone();
        self.writer.send(move || publishers.publish(color, depth, info));
    }

    fn stop(&mut self) {
        self.writer.stop(std::time::Duration::from_millis(500));
    }
}
