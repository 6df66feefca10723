/*!
The node's own frames: the fixed camera on `/tf_static` (an optical frame: x right, y down, z
forward, as RViz's Camera display and `image_geometry` expect, relative to the cloud's frame;
written again when `frame_id` changes, [`StaticFrames`]), and the transforms of the collider
spheres that `collider_tf` puts on `/tf` ([`collider_transforms`]).
*/

use glam::{Mat3, Quat, Vec3};
use ros2_client::Publisher;

use crate::render::Camera;
use crate::ros::outputs::camera::Frames;
use crate::ros::outputs::{Output, Setup, Turn};
use crate::ros::params::settings::NodeSettings;
use crate::ros::wire::qos;
use crate::ros::wire::{Header, Quaternion, TfMessage, Time, Transform, TransformStamped};
use crate::ros::NodeError;

/// How often the cloud's frame is looked at for a change, Hz.
const CHECK_RATE: f64 = 10.0;

/// `/tf_static`: the fixed camera in the cloud's frame, and the frame it was written in.
pub struct StaticFrames {
    publisher: Publisher<TfMessage>,
    parent: Option<String>,
}

impl StaticFrames {
    /// The latched publisher (as tf2's static broadcaster writes it).
    pub fn new(s: &mut Setup) -> Result<Self, NodeError> {
        Ok(Self { publisher: s.names.publisher(s.node, "/tf_static", &qos::latched())?, parent: None })
    }
}

impl Output for StaticFrames {
    fn rate(&self, _: &NodeSettings) -> f64 {
        CHECK_RATE
    }

    fn due(&mut self, t: &mut Turn) {
        if self.parent.as_deref() == Some(t.settings.frame_id.as_str()) {
            return;
        }
        let m = TfMessage { transforms: vec![camera_transform(t.frames.fixed(), &t.settings.frame_id, Frames::FRAME, t.stamp)] };
        if let Err(e) = self.publisher.publish(m) {
            log::debug!("tf_static not written: {e:?}");
        }
        self.parent = Some(t.settings.frame_id.clone());
    }
}

/// The optical frame of `camera` (x right, y down, z along the view) in the scene's frame.
pub fn camera_transform(camera: &Camera, parent: &str, child: &str, stamp: Time) -> TransformStamped {
    let z = (camera.target - camera.eye).normalize_or(Vec3::X);
    let x = z.cross(camera.up).normalize_or(z.any_orthonormal_vector());
    let y = z.cross(x);
    let q = Quat::from_mat3(&Mat3::from_cols(x, y, z)).normalize();
    TransformStamped {
        header: Header { stamp, frame_id: parent.to_string() },
        child_frame_id: child.to_string(),
        transform: Transform {
            translation: camera.eye.into(),
            rotation: q.into(),
        },
    }
}

/// The frame of collider sphere `k` on `/tf` (0: the parameter's `collider_center` sphere).
pub fn collider_frame(k: usize) -> String {
    if k == 0 {
        "particle_sim_collider".into()
    } else {
        format!("particle_sim_collider_{k}")
    }
}

/// The spheres' centres (the parameter's first) as transforms from `parent`, at `stamp`.
pub fn collider_transforms(centers: &[Vec3], parent: &str, stamp: Time) -> TfMessage {
    let transforms = centers
        .iter()
        .enumerate()
        .map(|(k, c)| TransformStamped {
            header: Header { stamp, frame_id: parent.to_string() },
            child_frame_id: collider_frame(k),
            transform: Transform { translation: (*c).into(), rotation: Quaternion { w: 1.0, ..Quaternion::default() } },
        })
        .collect();
    TfMessage { transforms }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros::wire::Vector3;

    #[test]
    fn the_optical_frame_looks_along_z_with_y_down() {
        let camera =
            Camera { eye: Vec3::new(2.0, 0.0, 1.0), target: Vec3::new(0.0, 0.0, 1.0), up: Vec3::Z, fov_y_deg: 45.0, width: 64, height: 48 };
        let t = camera_transform(&camera, "world", "cam", Time::default());
        let r = t.transform.rotation;
        let q = Quat::from_xyzw(r.x as f32, r.y as f32, r.z as f32, r.w as f32);
        // Forward (+z) points at the target (-x here), down (+y) is -z of the world, right is +y.
        assert!((q * Vec3::Z - Vec3::NEG_X).length() < 1e-5);
        assert!((q * Vec3::Y - Vec3::NEG_Z).length() < 1e-5);
        assert!((q * Vec3::X - Vec3::Y).length() < 1e-5);
        assert_eq!((t.header.frame_id.as_str(), t.child_frame_id.as_str()), ("world", "cam"));
        assert_eq!(t.transform.translation, Vector3 { x: 2.0, y: 0.0, z: 1.0 });
    }
}
