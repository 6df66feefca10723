/*!
Wire types of the ROS 2 standard `simulation_interfaces` entity services (release 2.1:
SpawnEntity, DeleteEntity, GetEntities, GetEntityState, SetEntityState, GetEntityInfo,
GetEntityBounds) and their messages, in `.msg`/`.srv` field order.
*/

use ros2_client::Message;
use serde::{Deserialize, Serialize};

use crate::ros::wire::{Header, Pose, PoseStamped, SimResult, Vector3};

/// geometry_msgs/Twist.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Twist {
    /// m/s.
    pub linear: Vector3,
    /// rad/s.
    pub angular: Vector3,
}

/// geometry_msgs/Accel.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Accel {
    /// m/s^2.
    pub linear: Vector3,
    /// rad/s^2.
    pub angular: Vector3,
}

/// simulation_interfaces/EntityState.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EntityState {
    /// The frame the rest is in (empty: the world, here the cloud's frame).
    pub header: Header,
    /// The entity frame's pose.
    pub pose: Pose,
    /// Its velocities.
    pub twist: Twist,
    /// Its accelerations.
    pub acceleration: Accel,
}

/// simulation_interfaces/Bounds.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Bounds {
    /// `TYPE_*`.
    pub kind: u8,
    /// Box: the two corners; sphere: the centre, then (radius, 0, 0).
    pub points: Vec<Vector3>,
}

impl Bounds {
    /// No bounds.
    pub const EMPTY: u8 = 0;
    /// An axis-aligned box.
    pub const BOX: u8 = 1;
    /// A convex hull.
    pub const CONVEX_HULL: u8 = 2;
    /// A sphere.
    pub const SPHERE: u8 = 3;
}

/// simulation_interfaces/EntityCategory.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct EntityCategory {
    /// `CATEGORY_*`.
    pub category: u8,
}

impl EntityCategory {
    /// A dynamic object.
    pub const DYNAMIC_OBJECT: u8 = 4;
    /// A static object.
    pub const STATIC_OBJECT: u8 = 5;
}

/// simulation_interfaces/TagsFilter.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TagsFilter {
    /// Tags to match.
    pub tags: Vec<String>,
    /// Any or all.
    pub filter_mode: u8,
}

/// simulation_interfaces/EntityFilters.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EntityFilters {
    /// A POSIX extended regular expression over the names (empty: all).
    pub filter: String,
    /// Categories (empty: all).
    pub categories: Vec<EntityCategory>,
    /// Tags.
    pub tags: TagsFilter,
    /// An overlap filter (empty: none).
    pub bounds: Bounds,
}

/// simulation_interfaces/EntityInfo.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EntityInfo {
    /// Its category.
    pub category: EntityCategory,
    /// Free text.
    pub description: String,
    /// Tags.
    pub tags: Vec<String>,
}

/// simulation_interfaces/Resource.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Resource {
    /// A file or package:// URI.
    pub uri: String,
    /// The description itself, used when `uri` is empty.
    pub resource_string: String,
}

/// SpawnEntity request.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SpawnEntityRequest {
    /// The name asked for.
    pub name: String,
    /// Whether a taken or empty name may be replaced by a new one.
    pub allow_renaming: bool,
    /// The body's description.
    pub entity_resource: Resource,
    /// A namespace for its name.
    pub entity_namespace: String,
    /// Where it starts.
    pub initial_pose: PoseStamped,
}

/// SpawnEntity response.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SpawnEntityResponse {
    /// The outcome.
    pub result: SimResult,
    /// The name it got.
    pub entity_name: String,
}

impl SpawnEntityResponse {
    /// The name is taken and renaming was not allowed.
    pub const NAME_NOT_UNIQUE: u8 = 101;
    /// The name is not one an entity can have.
    pub const NAME_INVALID: u8 = 102;
    /// Not a format this node reads.
    pub const UNSUPPORTED_FORMAT: u8 = 103;
    /// Neither a URI nor a string.
    pub const NO_RESOURCE: u8 = 104;
    /// The namespace is not a ROS namespace.
    pub const NAMESPACE_INVALID: u8 = 105;
    /// The description did not parse (or is not one rigid body).
    pub const RESOURCE_PARSE_ERROR: u8 = 106;
    /// A mesh or file it names was not found.
    pub const MISSING_ASSETS: u8 = 107;
    /// What it names cannot be used (over the sphere budget).
    pub const UNSUPPORTED_ASSETS: u8 = 108;
    /// The initial pose is not finite, not a unit quaternion, or out of reach.
    pub const INVALID_POSE: u8 = 109;
}

/// The request of the services that name one entity (Delete, GetEntityState, GetEntityInfo,
/// GetEntityBounds).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EntityRequest {
    /// The entity's name.
    pub entity: String,
}

/// GetEntities request.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct GetEntitiesRequest {
    /// The filters.
    pub filters: EntityFilters,
}

/// GetEntities response.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct GetEntitiesResponse {
    /// The outcome.
    pub result: SimResult,
    /// The names that pass the filters.
    pub entities: Vec<String>,
}

/// GetEntityState response.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct GetEntityStateResponse {
    /// The outcome.
    pub result: SimResult,
    /// The state.
    pub state: EntityState,
}

/// SetEntityState request.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SetEntityStateRequest {
    /// The entity.
    pub entity: String,
    /// The new state.
    pub state: EntityState,
    /// Whether the pose is set.
    pub set_pose: bool,
    /// Whether the twist is set.
    pub set_twist: bool,
    /// Whether the acceleration is set (this node refuses it: accelerations follow the forces).
    pub set_acceleration: bool,
}

/// SetEntityState: an invalid pose.
pub const SET_INVALID_POSE: u8 = 101;

/// GetEntityInfo response.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct GetEntityInfoResponse {
    /// The outcome.
    pub result: SimResult,
    /// The information.
    pub info: EntityInfo,
}

/// GetEntityBounds response.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct GetEntityBoundsResponse {
    /// The outcome.
    pub result: SimResult,
    /// Its box, in the world frame.
    pub bounds: Bounds,
}

impl Message for SpawnEntityRequest {}
impl Message for SpawnEntityResponse {}
impl Message for EntityRequest {}
impl Message for GetEntitiesRequest {}
impl Message for GetEntitiesResponse {}
impl Message for GetEntityStateResponse {}
impl Message for SetEntityStateRequest {}
impl Message for GetEntityInfoResponse {}
impl Message for GetEntityBoundsResponse {}
