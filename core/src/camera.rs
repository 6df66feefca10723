/*!
The pinhole camera the renderer draws through: its pose, field of view and image size, and the
view and projection it implies.
*/

use glam::{Mat4, Vec3};

use crate::error::SimError;
use crate::params::SimParams;

/// A pinhole camera.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Position, m.
    pub eye: Vec3,
    /// Point looked at, m.
    pub target: Vec3,
    /// Up direction.
    pub up: Vec3,
    /// Vertical field of view, degrees.
    pub fov_y_deg: f32,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
}

impl Camera {
    /// A view of the whole box from above one corner, up against gravity.
    pub fn default_for(p: &SimParams, width: u32, height: u32) -> Self {
        let center = (p.world_min + p.world_max) * 0.5;
        let ext = p.world_max - p.world_min;
        let (a, sign) = p.up_axis();
        let mut up = Vec3::ZERO;
        up[a] = sign;
        let mut dir = Vec3::ZERO;
        dir[(a + 1) % 3] = 1.0;
        dir[(a + 2) % 3] = -1.4;
        dir[a] = 0.9 * sign;
        let eye = center + dir.normalize() * ext.length() * 1.25;
        Self { eye, target: center, up, fov_y_deg: 45.0, width, height }
    }

    /// Checks the sizes and the geometry.
    pub fn check(&self, max_dim: u32) -> Result<(), SimError> {
        for (what, v) in [("image width", self.width), ("image height", self.height)] {
            if v == 0 || v > max_dim {
                return Err(SimError::TooLarge {
                    what,
                    value: v as u64,
                    limit: max_dim as u64,
                    why: "must be 1..= the device's largest 2D texture".into(),
                });
            }
        }
        let f = self.target - self.eye;
        if !self.eye.is_finite()
            || !self.target.is_finite()
            || f.length() < 1e-6
            || f.normalize().cross(self.up.normalize_or_zero()).length() < 1e-4
        {
            return Err(SimError::State("camera: eye and target must differ and not lie along up".into()));
        }
        if !(1.0..=170.0).contains(&self.fov_y_deg) {
            return Err(SimError::State(format!("camera: fov {} must be within [1, 170] degrees", self.fov_y_deg)));
        }
        Ok(())
    }

    fn near_far(&self) -> (f32, f32) {
        let d = (self.target - self.eye).length();
        (d * 0.01, d * 20.0)
    }

    /// World to clip space (depth 0..1).
    pub fn view_proj(&self) -> Mat4 {
        let (near, far) = self.near_far();
        Mat4::perspective_rh(self.fov_y_deg.to_radians(), self.width as f32 / self.height as f32, near, far)
            * Mat4::look_at_rh(self.eye, self.target, self.up)
    }

    /// Focal lengths and principal point in pixels (fx, fy, cx, cy), for CameraInfo: square
    /// pixels, the vertical field of view, the centre between the middle pixels (ROS's pixel
    /// coordinates put pixel u's centre at u, the rasterizer's at u + 0.5).
    pub fn intrinsics(&self) -> (f64, f64, f64, f64) {
        let fy = self.height as f64 * 0.5 / (self.fov_y_deg as f64 * 0.5).to_radians().tan();
        (fy, fy, (self.width as f64 - 1.0) * 0.5, (self.height as f64 - 1.0) * 0.5)
    }

    /// The camera whose optical frame (REP 103: x right, y down, z forward) is at `origin`
    /// turned by `rotation` (optical to world), with this one's image size and field of view.
    pub fn from_optical(&self, origin: Vec3, rotation: glam::Quat) -> Self {
        let forward = rotation * Vec3::Z;
        Self { eye: origin, target: origin + forward, up: -(rotation * Vec3::Y), ..*self }
    }

    /// The pixel (column, row; pixel centres at whole numbers, as ROS has them) and the depth (z
    /// in the optical frame, m) a world point projects to, through [`Self::intrinsics`].
    pub fn pixel_of(&self, p: Vec3) -> Option<(f64, f64, f64)> {
        let (right, up) = self.axes();
        let forward = (self.target - self.eye).normalize();
        let d = p - self.eye;
        let (x, y, z) = (d.dot(right) as f64, -d.dot(up) as f64, d.dot(forward) as f64);
        if z <= 0.0 {
            return None;
        }
        let (fx, fy, cx, cy) = self.intrinsics();
        Some((fx * x / z + cx, fy * y / z + cy, z))
    }

    /// Pixel (column, row from the top) a world point projects to, if in front of the camera.
    pub fn project(&self, p: Vec3) -> Option<(f32, f32)> {
        let c = self.view_proj() * p.extend(1.0);
        if c.w <= 0.0 {
            return None;
        }
        let ndc = c.truncate() / c.w;
        Some(((ndc.x + 1.0) * 0.5 * self.width as f32, (1.0 - ndc.y) * 0.5 * self.height as f32))
    }

    pub(crate) fn axes(&self) -> (Vec3, Vec3) {
        let f = (self.target - self.eye).normalize();
        let right = f.cross(self.up).normalize();
        (right, right.cross(f))
    }
}

/// How particles are coloured in an image.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Coloring {
    /// By speed, 0 to [`crate::render::speed_scale`] over the colour map.
    #[default]
    BySpeed,
    /// One fixed colour.
    Fixed,
}

/// A camera and how it colours: what a caller draws through.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraView {
    /// The camera.
    pub camera: Camera,
    /// The colouring.
    pub coloring: Coloring,
}
