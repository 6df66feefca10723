/*!
Wire types: serde structs whose field order is the `.msg` field order (CDR is positional).
Standard types mirror sensor_msgs, geometry_msgs, std_msgs and builtin_interfaces; the custom
ones mirror the files in `msg/msg/` (checked byte for byte against rclpy's serializer in tests/e2e).
*/

use ros2_client::{Message, MessageTypeName};
use serde::{Deserialize, Serialize};

use crate::pointcloud::CloudFields;
use crate::ros::wire::sim_msgs::{SimParams, SimStats};

/// builtin_interfaces/Time.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Time {
    /// Seconds since the epoch.
    pub sec: i32,
    /// Nanoseconds.
    pub nanosec: u32,
}

impl Time {
    /// From wall-clock time.
    pub fn from_system(t: std::time::SystemTime) -> Self {
        let d = t.duration_since(std::time::UNIX_EPOCH).unwrap_or_default();
        Self { sec: d.as_secs() as i32, nanosec: d.subsec_nanos() }
    }

    /// From seconds since the start of the simulation (0 for a negative or non-finite time).
    pub fn from_secs(t: f64) -> Self {
        let d = std::time::Duration::try_from_secs_f64(t).unwrap_or_default();
        Self { sec: d.as_secs().min(i32::MAX as u64) as i32, nanosec: d.subsec_nanos() }
    }

    /// As seconds.
    pub fn as_secs(self) -> f64 {
        self.sec as f64 + self.nanosec as f64 * 1e-9
    }
}

/// rosgraph_msgs/Clock: the simulation time, on `/clock`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Clock {
    /// The time.
    pub clock: Time,
}

/// std_msgs/Header.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// Stamp.
    pub stamp: Time,
    /// Frame.
    pub frame_id: String,
}

/// sensor_msgs/PointField.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PointField {
    /// Name.
    pub name: String,
    /// Byte offset.
    pub offset: u32,
    /// Datatype code.
    pub datatype: u8,
    /// Elements.
    pub count: u32,
}

/// sensor_msgs/PointCloud2.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PointCloud2 {
    /// Header.
    pub header: Header,
    /// Rows.
    pub height: u32,
    /// Points per row.
    pub width: u32,
    /// Fields.
    pub fields: Vec<PointField>,
    /// Byte order.
    pub is_bigendian: bool,
    /// Bytes per point.
    pub point_step: u32,
    /// Bytes per row.
    pub row_step: u32,
    /// Point data (serialized in one piece).
    #[serde(with = "serde_bytes")]
    pub data: Vec<u8>,
    /// No invalid points.
    pub is_dense: bool,
}

/// sensor_msgs/Image.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Image {
    /// Header.
    pub header: Header,
    /// Rows.
    pub height: u32,
    /// Columns.
    pub width: u32,
    /// Pixel encoding (`rgb8`).
    pub encoding: String,
    /// Byte order.
    pub is_bigendian: u8,
    /// Bytes per row.
    pub step: u32,
    /// Pixels.
    #[serde(with = "serde_bytes")]
    pub data: Vec<u8>,
}

/// sensor_msgs/RegionOfInterest.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RegionOfInterest {
    /// x offset.
    pub x_offset: u32,
    /// y offset.
    pub y_offset: u32,
    /// Height.
    pub height: u32,
    /// Width.
    pub width: u32,
    /// Rectify.
    pub do_rectify: bool,
}

/// sensor_msgs/CameraInfo.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CameraInfo {
    /// Header.
    pub header: Header,
    /// Rows.
    pub height: u32,
    /// Columns.
    pub width: u32,
    /// Distortion model.
    pub distortion_model: String,
    /// Distortion coefficients.
    pub d: Vec<f64>,
    /// Intrinsic matrix, row major.
    pub k: [f64; 9],
    /// Rectification.
    pub r: [f64; 9],
    /// Projection, row major.
    pub p: [f64; 12],
    /// Binning x.
    pub binning_x: u32,
    /// Binning y.
    pub binning_y: u32,
    /// Region of interest.
    pub roi: RegionOfInterest,
}

/// A message of three f64 components (geometry_msgs/Point and /Vector3: the same layout, two
/// DDS types).
macro_rules! xyz_message {
    ($(#[$doc:meta])* $name:ident) => {
        $(#[$doc])*
        #[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
        pub struct $name {
            /// x.
            pub x: f64,
            /// y.
            pub y: f64,
            /// z.
            pub z: f64,
        }

        impl From<glam::Vec3> for $name {
            fn from(v: glam::Vec3) -> Self {
                Self { x: v.x as f64, y: v.y as f64, z: v.z as f64 }
            }
        }

        impl $name {
            /// As f64 components.
            pub fn to_array(self) -> [f64; 3] {
                [self.x, self.y, self.z]
            }
        }
    };
}

xyz_message!(
    /// geometry_msgs/Point.
    Point
);
xyz_message!(
    /// geometry_msgs/Vector3.
    Vector3
);

/// geometry_msgs/Quaternion.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w.
    pub w: f64,
}

impl From<glam::Quat> for Quaternion {
    fn from(q: glam::Quat) -> Self {
        Self { x: q.x as f64, y: q.y as f64, z: q.z as f64, w: q.w as f64 }
    }
}

/// geometry_msgs/Pose.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// Position.
    pub position: Point,
    /// Orientation (ignored for the collider sphere).
    pub orientation: Quaternion,
}

/// geometry_msgs/PoseStamped.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PoseStamped {
    /// Stamp and the pose's frame.
    pub header: Header,
    /// The pose.
    pub pose: Pose,
}

/// geometry_msgs/Wrench.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Wrench {
    /// Force, N.
    pub force: Vector3,
    /// Torque, N m.
    pub torque: Vector3,
}

/// geometry_msgs/WrenchStamped.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct WrenchStamped {
    /// Stamp and the frame the wrench is expressed in (and taken about the origin of).
    pub header: Header,
    /// The wrench.
    pub wrench: Wrench,
}

/// std_msgs/Float32.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Float32 {
    /// Value.
    pub data: f32,
}

/// std_msgs/UInt32.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct UInt32 {
    /// Value.
    pub data: u32,
}

/// std_msgs/String.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StringMsg {
    /// Value.
    pub data: String,
}

/// Package of the custom messages.
pub const MSG_PACKAGE: &str = "particle_sim_msgs";

/// A message with its ROS 2 type (package, name): the DDS type name comes from the Rust type, so a
/// topic cannot be created with another message's name.
pub trait Typed: Message {
    /// (package, message name).
    const TYPE: (&'static str, &'static str);

    /// The DDS type name.
    fn type_name() -> MessageTypeName {
        MessageTypeName::new(Self::TYPE.0, Self::TYPE.1)
    }
}

macro_rules! typed {
    ($($t:ty => $pkg:expr, $name:literal;)*) => {
        $(
            impl Message for $t {}
            impl Typed for $t {
                const TYPE: (&'static str, &'static str) = ($pkg, $name);
            }
        )*
    };
}

typed! {
    PointCloud2 => "sensor_msgs", "PointCloud2";
    Image => "sensor_msgs", "Image";
    CameraInfo => "sensor_msgs", "CameraInfo";
    Point => "geometry_msgs", "Point";
    Vector3 => "geometry_msgs", "Vector3";
    Pose => "geometry_msgs", "Pose";
    PoseStamped => "geometry_msgs", "PoseStamped";
    WrenchStamped => "geometry_msgs", "WrenchStamped";
    Float32 => "std_msgs", "Float32";
    UInt32 => "std_msgs", "UInt32";
    StringMsg => "std_msgs", "String";
    Clock => "rosgraph_msgs", "Clock";
    SimStats => MSG_PACKAGE, "SimStats";
    SimParams => MSG_PACKAGE, "SimParams";
}

impl PointCloud2 {
    /// The CDR body (little endian, without the encapsulation header) of a dense one-row cloud
    /// of `width` points with `fields`, less its data: what goes before the data (the header with
    /// its stamp and frame, the layout, the data's length) and after it (`is_dense`). An engine
    /// packs the data between them ([`crate::pointcloud::CloudRequest`]).
    pub fn framing(header: Header, fields: CloudFields, width: usize) -> Result<(Vec<u8>, Vec<u8>), FramingError> {
        let step = crate::pointcloud::point_step(fields);
        let bytes = u32::try_from(width as u64 * step as u64).map_err(|_| FramingError::TooLarge { width, step })?;
        let msg = Self {
            header,
            height: 1,
            width: width as u32,
            fields: crate::pointcloud::fields(fields).iter().map(PointField::from).collect(),
            is_bigendian: false,
            point_step: step,
            row_step: bytes,
            data: Vec::new(),
            is_dense: true,
        };
        // The message less its 4-byte encapsulation header (DDS writes its own), which ends
        // [data length: u32 = 0][is_dense: u8]; the data goes between them.
        let mut head = to_cdr(&msg)?.split_off(4);
        let tail = head.split_off(head.len() - 1);
        let at = head.len() - 4;
        head[at..].copy_from_slice(&bytes.to_le_bytes());
        Ok((head, tail))
    }
}

impl PointCloud2 {
    /// An organised cloud of `width` x `height` points of x y z rgb (FLOAT32 each, 16 bytes a
    /// point), some invalid (NaN): a depth camera's registered cloud.
    pub fn organised_xyzrgb(header: Header, width: u32, height: u32, data: Vec<u8>) -> Self {
        let field = |name: &str, offset| PointField { name: name.into(), offset, datatype: 7, count: 1 };
        Self {
            header,
            height,
            width,
            fields: vec![field("x", 0), field("y", 4), field("z", 8), field("rgb", 12)],
            is_bigendian: false,
            point_step: 16,
            row_step: 16 * width,
            data,
            is_dense: false,
        }
    }
}

impl From<&crate::pointcloud::Field> for PointField {
    fn from(f: &crate::pointcloud::Field) -> Self {
        Self { name: f.name.to_string(), offset: f.offset, datatype: f.datatype, count: f.count }
    }
}

impl Image {
    /// An `rgb8` image of a rendered frame's colours.
    pub fn rgb8(header: Header, f: &crate::render::Frame) -> Self {
        Self { header, height: f.height, width: f.width, encoding: "rgb8".into(), is_bigendian: 0, step: 3 * f.width, data: f.rgb.clone() }
    }

    /// A `32FC1` depth image (REP 118: metres, z in the optical frame, NaN where no surface) of
    /// a rendered frame, little-endian.
    pub fn depth32(header: Header, f: &crate::render::Frame) -> Self {
        let data = f.depth.iter().flat_map(|d| d.to_le_bytes()).collect();
        Self { header, height: f.height, width: f.width, encoding: "32FC1".into(), is_bigendian: 0, step: 4 * f.width, data }
    }
}

impl CameraInfo {
    /// The pinhole model of a camera (no distortion; rectified = raw).
    pub fn of(header: Header, c: &crate::render::Camera) -> Self {
        let (fx, fy, cx, cy) = c.intrinsics();
        Self {
            header,
            height: c.height,
            width: c.width,
            distortion_model: "plumb_bob".into(),
            d: vec![0.0; 5],
            k: [fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0],
            r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
            p: [fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0],
            binning_x: 0,
            binning_y: 0,
            roi: RegionOfInterest::default(),
        }
    }
}

/// A message as a subscriber receives it: the 4-byte CDR little-endian encapsulation header and
/// the CDR body (zero padding). tests/wire.rs compares this with rclpy's serializer.
pub fn to_cdr<M: Serialize>(m: &M) -> Result<Vec<u8>, FramingError> {
    use ros2_client::dds::rustdds::serialization::{to_writer_with_rep_id, RepresentationIdentifier};
    let mut out = vec![0x00, 0x01, 0x00, 0x00];
    to_writer_with_rep_id(&mut out, m, RepresentationIdentifier::CDR_LE).map_err(|e| FramingError::Cdr(e.to_string()))?;
    Ok(out)
}

/// A message that could not be written as CDR.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum FramingError {
    /// A cloud whose data would not fit PointCloud2's 32-bit sizes.
    #[error("a cloud of {width} points of {step} bytes exceeds 4 GiB")]
    TooLarge {
        /// Points.
        width: usize,
        /// Bytes a point.
        step: u32,
    },
    /// The serializer's refusal.
    #[error("CDR: {0}")]
    Cdr(String),
}
