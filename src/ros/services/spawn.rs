/*!
`spawn_entity` (simulation_interfaces/SpawnEntity): a URDF body ([`crate::entities::spawn`]) from
`resource_string`, or from `uri` (a path or `file://`, or `package://` through the ament index),
read only where robot descriptions' meshes may be; its name and namespace checked; placed at
`initial_pose` in the cloud's frame (`world` and an empty frame mean it too). Every refusal is
the standard's code with the reason, and nothing is spawned.
*/

use std::path::PathBuf;

use glam::{Quat, Vec3};

use crate::entities::spawn::{from_urdf, SpawnError};
use crate::entities::{check_pose, BodyState, Entity, MAX_NAME};
use crate::robot::mesh::MeshResolver;
use crate::ros::wire::{SimResult, SpawnEntityRequest, SpawnEntityResponse as R};
use crate::sim::Simulation;

/// Largest body description, bytes (a robot description's bound).
const MAX_RESOURCE: u64 = crate::robot::MAX_DESCRIPTION_BYTES as u64;

/// What the spawn needs from the node: where files may be read, the cloud's frame, the fit.
pub struct SpawnContext<'a> {
    /// Finds `package://` URIs and meshes, and says where they may be read.
    pub resolver: &'a MeshResolver,
    /// The cloud's frame (the world of the poses).
    pub frame_id: &'a str,
    /// The sphere fit's tolerance, m.
    pub tolerance: f32,
}

/// A refusal: the code and the reason.
type Refusal = (u8, String);

/// Spawns what `req` describes; the reply's result and the name it got.
pub fn spawn(sim: &mut Simulation, req: &SpawnEntityRequest, cx: &SpawnContext) -> R {
    match try_spawn(sim, req, cx) {
        Ok(name) => R { result: SimResult::ok(), entity_name: name },
        Err((code, why)) => R { result: SimResult::refused(code, why), entity_name: String::new() },
    }
}

fn try_spawn(sim: &mut Simulation, req: &SpawnEntityRequest, cx: &SpawnContext) -> Result<String, Refusal> {
    let namespace = req.entity_namespace.trim_matches('/');
    if !namespace.is_empty() && !crate::sphere_set::is_frame_id(namespace) || namespace.len() > MAX_NAME {
        return Err((R::NAMESPACE_INVALID, format!("namespace {}: letters, digits, _ - . and / only", crate::params::short(namespace))));
    }
    let pose = initial_pose(req, cx.frame_id)?;
    let text = resource(req, cx.resolver)?;
    if !text.trim_start().starts_with("<?xml") && !text.trim_start().starts_with("<robot") {
        let what = if text.contains("<sdf") { "SDFormat" } else { "not URDF" };
        return Err((R::UNSUPPORTED_FORMAT, format!("{what}: this node spawns URDF bodies (spawn_formats: urdf)")));
    }
    let p = *sim.params();
    let body = from_urdf(&text, cx.resolver, p.particle_density, cx.tolerance, sim.spheres_left()).map_err(|e| match e {
        SpawnError::Parse(m) => (R::RESOURCE_PARSE_ERROR, m),
        SpawnError::MissingAsset(m) => (R::MISSING_ASSETS, m),
        SpawnError::OverBudget(m) => (R::UNSUPPORTED_ASSETS, m),
    })?;
    let name = entity_name(sim, req, namespace, &body.name)?;
    let entity = Entity::new(name.clone(), body.motion, body.shape, BodyState::at(pose.0, pose.1));
    sim.spawn(entity).map_err(|e| (R::UNSUPPORTED_ASSETS, e.to_string()))?;
    Ok(name)
}

/// The initial pose in the cloud's frame, checked.
fn initial_pose(req: &SpawnEntityRequest, frame_id: &str) -> Result<(Vec3, Quat), Refusal> {
    let frame = req.initial_pose.header.frame_id.trim_start_matches('/');
    if !(frame.is_empty() || frame == "world" || frame == frame_id.trim_start_matches('/')) {
        let why = format!("initial_pose frame {}: poses are taken in {frame_id} (or world, or empty)", crate::params::short(frame));
        return Err((R::INVALID_POSE, why));
    }
    let (position, orientation) = pose_of(&req.initial_pose.pose);
    check_pose(position, orientation).map_err(|e| (R::INVALID_POSE, format!("initial_pose: {e}")))?;
    Ok((position, orientation))
}

/// A geometry_msgs/Pose as the simulation's (single precision).
pub fn pose_of(p: &crate::ros::wire::Pose) -> (Vec3, Quat) {
    let (t, q) = (p.position, p.orientation);
    (Vec3::new(t.x as f32, t.y as f32, t.z as f32), Quat::from_xyzw(q.x as f32, q.y as f32, q.z as f32, q.w as f32))
}

/// The description: the string, or the file the URI names (bounded, where it may be read).
fn resource(req: &SpawnEntityRequest, resolver: &MeshResolver) -> Result<String, Refusal> {
    let r = &req.entity_resource;
    if r.uri.is_empty() {
        if r.resource_string.is_empty() {
            return Err((R::NO_RESOURCE, "neither entity_resource.uri nor resource_string is given".into()));
        }
        return Ok(r.resource_string.clone());
    }
    let path: PathBuf = resolver.resolve(&r.uri).map_err(|e| (R::MISSING_ASSETS, format!("uri {}: {e}", crate::params::short(&r.uri))))?;
    crate::textfile::read_bounded(&path, MAX_RESOURCE, &resolver.access).map_err(|e| (R::MISSING_ASSETS, format!("uri: {e}")))
}

/// The name it gets: the asked one (or the description's), in its namespace; a taken or empty
/// one replaced by the first free `<name>_<k>` when renaming is allowed.
fn entity_name(sim: &Simulation, req: &SpawnEntityRequest, namespace: &str, described: &str) -> Result<String, Refusal> {
    let base = if req.name.is_empty() { described } else { req.name.as_str() };
    let base = if base.is_empty() && req.allow_renaming { "entity" } else { base };
    let full = if namespace.is_empty() { base.to_string() } else { format!("{namespace}/{base}") };
    if base.is_empty() || !crate::sphere_set::is_frame_id(&full) || full.len() > MAX_NAME {
        return Err((R::NAME_INVALID, format!("name {}: 1-{MAX_NAME} letters, digits, _ - . or /", crate::params::short(&full))));
    }
    if sim.entity(&full).is_none() {
        return Ok(full);
    }
    if !req.allow_renaming {
        return Err((R::NAME_NOT_UNIQUE, format!("an entity named {full} exists (allow_renaming is false)")));
    }
    Ok((1..).map(|k| format!("{full}_{k}")).find(|n| sim.entity(n).is_none()).unwrap_or(full))
}
