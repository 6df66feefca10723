/*!
The entity services of the ROS 2 standard `simulation_interfaces`, at its names relative to the
node's namespace, as Gazebo serves them: `spawn_entity` ([`super::spawn`]), `delete_entity`,
`get_entities` (name regex, categories, tags, a box or sphere overlap), `get_entity_state`,
`set_entity_state` (pose and twist; the acceleration follows the forces and is not set),
`get_entity_info` (category, a description, the motion as its tag) and `get_entity_bounds` (its
axis-aligned box in the cloud's frame). Poses and twists are in the cloud's frame; the twist is
the entity frame origin's. Unknown names answer `NOT_FOUND`, and a refusal changes nothing.
*/

use glam::Vec3;
use ros2_client::{Node, Server};

use super::spawn::{pose_of, spawn, SpawnContext};
use crate::entities::{Entity, Motion, StateError};
use crate::robot::mesh::MeshResolver;
use crate::ros::params::settings::NodeSettings;
use crate::ros::wire::names::{server, Names};
use crate::ros::wire::*;
use crate::ros::{Effects, NodeError};
use crate::sim::{EntityUpdate, Simulation};

/// Longest `get_entities` name filter, bytes.
const MAX_FILTER: usize = 1024;

/// The servers.
pub struct EntityServices {
    spawn: Server<SpawnEntityRequest, SpawnEntityResponse>,
    delete: Server<EntityRequest, ResultResponse>,
    list: Server<GetEntitiesRequest, GetEntitiesResponse>,
    get_state: Server<EntityRequest, GetEntityStateResponse>,
    set_state: Server<SetEntityStateRequest, ResultResponse>,
    info: Server<EntityRequest, GetEntityInfoResponse>,
    bounds: Server<EntityRequest, GetEntityBoundsResponse>,
    /// Where `package://` URIs and meshes are found and may be read.
    resolver: MeshResolver,
}

impl EntityServices {
    /// Creates the servers.
    pub fn new(names: &Names, node: &mut Node, resolver: MeshResolver) -> Result<Self, NodeError> {
        let si = "simulation_interfaces";
        Ok(Self {
            spawn: server(node, &names.topic("", "spawn_entity")?, si, "SpawnEntity")?,
            delete: server(node, &names.topic("", "delete_entity")?, si, "DeleteEntity")?,
            list: server(node, &names.topic("", "get_entities")?, si, "GetEntities")?,
            get_state: server(node, &names.topic("", "get_entity_state")?, si, "GetEntityState")?,
            set_state: server(node, &names.topic("", "set_entity_state")?, si, "SetEntityState")?,
            info: server(node, &names.topic("", "get_entity_info")?, si, "GetEntityInfo")?,
            bounds: server(node, &names.topic("", "get_entity_bounds")?, si, "GetEntityBounds")?,
            resolver,
        })
    }

    /// Answers every waiting request (never blocks); `stamp` is the state's.
    pub fn serve(&mut self, sim: &mut Simulation, settings: &NodeSettings, stamp: Time, out: &mut Effects) {
        let cx = SpawnContext { resolver: &self.resolver, frame_id: &settings.frame_id, tolerance: settings.sphere_fit_tolerance as f32 };
        while let Ok(Some((id, req))) = self.spawn.receive_request() {
            let reply = spawn(sim, &req, &cx);
            match reply.result.result {
                SimResult::OK => {
                    let e = sim.entity(&reply.entity_name).map_or(String::new(), describe);
                    out.said.push(format!("spawned {}: {e}", reply.entity_name));
                    out.publish_now = true;
                }
                _ => out.refused.push(format!("spawn_entity refused: {}", reply.result.error_message)),
            }
            let _ = self.spawn.send_response(id, reply);
        }
        while let Ok(Some((id, req))) = self.delete.receive_request() {
            let result = match sim.delete_entity(&req.entity) {
                Ok(_) => {
                    out.said.push(format!("deleted {}", crate::params::short(&req.entity)));
                    out.publish_now = true;
                    SimResult::ok()
                }
                Err(e) => refusal(e),
            };
            let _ = self.delete.send_response(id, ResultResponse { result });
        }
        while let Ok(Some((id, req))) = self.list.receive_request() {
            let _ = self.list.send_response(id, list(sim, &req.filters));
        }
        while let Ok(Some((id, req))) = self.get_state.receive_request() {
            let reply = match sim.entity(&req.entity) {
                Some(e) => GetEntityStateResponse { result: SimResult::ok(), state: state_of(e, &settings.frame_id, stamp) },
                None => GetEntityStateResponse { result: refusal(StateError::NotFound(req.entity.clone())), ..Default::default() },
            };
            let _ = self.get_state.send_response(id, reply);
        }
        while let Ok(Some((id, req))) = self.set_state.receive_request() {
            let result = set_state(sim, &req, &settings.frame_id);
            if result.result == SimResult::OK {
                out.publish_now = true;
            } else {
                out.refused.push(format!("set_entity_state refused: {}", result.error_message));
            }
            let _ = self.set_state.send_response(id, ResultResponse { result });
        }
        while let Ok(Some((id, req))) = self.info.receive_request() {
            let reply = match sim.entity(&req.entity) {
                Some(e) => GetEntityInfoResponse { result: SimResult::ok(), info: info_of(e) },
                None => GetEntityInfoResponse { result: refusal(StateError::NotFound(req.entity.clone())), ..Default::default() },
            };
            let _ = self.info.send_response(id, reply);
        }
        while let Ok(Some((id, req))) = self.bounds.receive_request() {
            let reply = match sim.entity(&req.entity) {
                Some(e) => {
                    let (lo, hi) = e.world_bounds();
                    let bounds = Bounds { kind: Bounds::BOX, points: vec![lo.into(), hi.into()] };
                    GetEntityBoundsResponse { result: SimResult::ok(), bounds }
                }
                None => GetEntityBoundsResponse { result: refusal(StateError::NotFound(req.entity.clone())), ..Default::default() },
            };
            let _ = self.bounds.send_response(id, reply);
        }
    }
}

/// The standard's code for a state refusal.
fn refusal(e: StateError) -> SimResult {
    let code = match e {
        StateError::NotFound(_) => SimResult::NOT_FOUND,
        StateError::InvalidPose(_) => SET_INVALID_POSE,
        StateError::Refused(_) => SimResult::OPERATION_FAILED,
    };
    SimResult::refused(code, e.to_string())
}

/// One line about an entity, for the log and `get_entity_info`.
fn describe(e: &Entity) -> String {
    format!("{} body of {} spheres, {:.3} kg", e.motion.name(), e.shape.spheres.len(), e.shape.mass)
}

fn info_of(e: &Entity) -> EntityInfo {
    let category = if e.motion == Motion::Static { EntityCategory::STATIC_OBJECT } else { EntityCategory::DYNAMIC_OBJECT };
    EntityInfo { category: EntityCategory { category }, description: describe(e), tags: vec![e.motion.name().to_string()] }
}

/// Its state as the standard gives it: the frame origin's pose and twist.
fn state_of(e: &Entity, frame_id: &str, stamp: Time) -> EntityState {
    let s = &e.state;
    let (v, w) = (e.velocity_at(s.position), s.spin);
    let q = s.orientation;
    EntityState {
        header: Header { stamp, frame_id: frame_id.to_string() },
        pose: Pose { position: Point::from(s.position), orientation: q.into() },
        twist: Twist { linear: v.into(), angular: w.into() },
        acceleration: Accel { linear: e.acceleration.0.into(), angular: e.acceleration.1.into() },
    }
}

fn set_state(sim: &mut Simulation, req: &SetEntityStateRequest, frame_id: &str) -> SimResult {
    let frame = req.state.header.frame_id.trim_start_matches('/');
    if !(frame.is_empty() || frame == "world" || frame == frame_id.trim_start_matches('/')) {
        let why = format!("state frame {}: states are set in {frame_id} (or world, or empty)", crate::params::short(frame));
        return SimResult::refused(SimResult::OPERATION_FAILED, why);
    }
    let v = |x: &Vector3| Vec3::new(x.x as f32, x.y as f32, x.z as f32);
    let update = EntityUpdate {
        pose: req.set_pose.then(|| pose_of(&req.state.pose)),
        twist: req.set_twist.then(|| (v(&req.state.twist.linear), v(&req.state.twist.angular))),
    };
    match sim.set_entity_state(&req.entity, update) {
        Ok(()) => SimResult::ok(),
        Err(e) => refusal(e),
    }
}

/// The entities that pass every filter, in spawn order.
fn list(sim: &Simulation, f: &EntityFilters) -> GetEntitiesResponse {
    let refuse = |code, why: String| GetEntitiesResponse { result: SimResult::refused(code, why), entities: Vec::new() };
    if f.filter.len() > MAX_FILTER {
        return refuse(SimResult::OPERATION_FAILED, format!("filter: {} bytes, at most {MAX_FILTER}", f.filter.len()));
    }
    let re = match regex::RegexBuilder::new(&f.filter).size_limit(1 << 20).build() {
        Ok(re) => re,
        Err(e) => {
            return refuse(
                SimResult::OPERATION_FAILED,
                format!("filter: not a regular expression ({})", crate::params::short(&e.to_string())),
            )
        }
    };
    let overlap = match overlap_filter(&f.bounds) {
        Ok(o) => o,
        Err(why) => return refuse(SimResult::FEATURE_UNSUPPORTED, why),
    };
    let entities = sim
        .entities()
        .iter()
        .filter(|e| f.filter.is_empty() || re.is_match(&e.name))
        .filter(|e| f.categories.is_empty() || f.categories.contains(&info_of(e).category))
        .filter(|e| tags_match(&f.tags, e.motion.name()))
        .filter(|e| overlap.as_ref().is_none_or(|o| o(e.world_bounds())))
        .map(|e| e.name.clone())
        .collect();
    GetEntitiesResponse { result: SimResult::ok(), entities }
}

/// Whether an entity with the one tag `tag` passes the tags filter.
fn tags_match(t: &TagsFilter, tag: &str) -> bool {
    match t.filter_mode {
        _ if t.tags.is_empty() => true,
        1 => t.tags.iter().all(|x| x == tag),
        _ => t.tags.iter().any(|x| x == tag),
    }
}

/// A box test for `bounds`: None when empty; a sphere or a box; a convex hull is not served.
#[allow(clippy::type_complexity)]
fn overlap_filter(b: &Bounds) -> Result<Option<Box<dyn Fn((Vec3, Vec3)) -> bool>>, String> {
    let v = |x: &Vector3| Vec3::new(x.x as f32, x.y as f32, x.z as f32);
    match (b.kind, b.points.as_slice()) {
        (Bounds::EMPTY, _) => Ok(None),
        (Bounds::BOX, [a, c]) => {
            let (lo, hi) = (v(a).min(v(c)), v(a).max(v(c)));
            Ok(Some(Box::new(move |(l, h): (Vec3, Vec3)| l.cmple(hi).all() && h.cmpge(lo).all())))
        }
        (Bounds::SPHERE, [c, r, ..]) => {
            let (c, r) = (v(c), r.x as f32);
            Ok(Some(Box::new(move |(l, h): (Vec3, Vec3)| c.clamp(l, h).distance(c) <= r)))
        }
        (Bounds::BOX | Bounds::SPHERE, _) => Err("bounds: a box takes two points, a sphere its centre and (radius, 0, 0)".into()),
        (kind, _) => Err(format!("bounds type {kind}: only box (1) and sphere (3) overlap filters are served")),
    }
}
