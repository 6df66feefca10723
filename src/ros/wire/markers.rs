/*!
`visualization_msgs/MarkerArray` and the types it carries.
*/

use ros2_client::Message;
use serde::{Deserialize, Serialize};

use crate::ros::wire::{Header, Point, Pose, Typed, Vector3};

/// std_msgs/ColorRGBA.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ColorRgba {
    /// Red, 0-1.
    pub r: f32,
    /// Green, 0-1.
    pub g: f32,
    /// Blue, 0-1.
    pub b: f32,
    /// Alpha, 0-1.
    pub a: f32,
}

/// builtin_interfaces/Duration.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Duration {
    /// Seconds.
    pub sec: i32,
    /// Nanoseconds.
    pub nanosec: u32,
}

/// sensor_msgs/CompressedImage (a marker's texture; unused here).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CompressedImage {
    /// Header.
    pub header: Header,
    /// Format.
    pub format: String,
    /// Bytes.
    #[serde(with = "serde_bytes")]
    pub data: Vec<u8>,
}

/// visualization_msgs/UVCoordinate.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct UvCoordinate {
    /// u.
    pub u: f32,
    /// v.
    pub v: f32,
}

/// visualization_msgs/MeshFile.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MeshFile {
    /// File name.
    pub filename: String,
    /// Bytes.
    #[serde(with = "serde_bytes")]
    pub data: Vec<u8>,
}

/// visualization_msgs/Marker (the fields in wire order).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Marker {
    /// Stamp and frame.
    pub header: Header,
    /// Namespace.
    pub ns: String,
    /// Id within `ns`.
    pub id: i32,
    /// Shape ([`Marker::SPHERE`], [`Marker::LINE_LIST`]).
    pub r#type: i32,
    /// [`Marker::ADD`] or [`Marker::DELETE`].
    pub action: i32,
    /// Pose in the frame.
    pub pose: Pose,
    /// Size (a sphere's diameters; a line's width in x).
    pub scale: Vector3,
    /// Colour.
    pub color: ColorRgba,
    /// Lifetime (0: forever).
    pub lifetime: Duration,
    /// Re-transformed every frame.
    pub frame_locked: bool,
    /// Points of a line list.
    pub points: Vec<Point>,
    /// Per-point colours (none).
    pub colors: Vec<ColorRgba>,
    /// Texture (none).
    pub texture_resource: String,
    /// Texture (none).
    pub texture: CompressedImage,
    /// Texture coordinates (none).
    pub uv_coordinates: Vec<UvCoordinate>,
    /// Text (none).
    pub text: String,
    /// Mesh (none).
    pub mesh_resource: String,
    /// Mesh (none).
    pub mesh_file: MeshFile,
    /// Mesh materials.
    pub mesh_use_embedded_materials: bool,
}

impl Marker {
    /// A sphere.
    pub const SPHERE: i32 = 2;
    /// Pairs of points, a segment each.
    pub const LINE_LIST: i32 = 5;
    /// Add or modify.
    pub const ADD: i32 = 0;
    /// Delete this `ns`/`id`.
    pub const DELETE: i32 = 2;
}

/// visualization_msgs/MarkerArray.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MarkerArray {
    /// The markers.
    pub markers: Vec<Marker>,
}

impl Message for MarkerArray {}
impl Typed for MarkerArray {
    const TYPE: (&'static str, &'static str) = ("visualization_msgs", "MarkerArray");
}
