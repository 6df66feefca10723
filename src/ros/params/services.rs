/*!
The six rcl_interfaces parameter services, served by the node loop instead of ros2-client's
built-in ones: values come from the one store (the simulation and the node settings), every
change goes through [`params::apply`] (a set validated as one, all or nothing), and
`describe_parameters` carries each parameter's description, unit and range from its one
row ([`params::spec`]). ros2-client's parameter store is fed by [`params::apply`] alone, so
that each accepted change goes out on `/parameter_events`. A set that names a sphere file or a
robot description is answered once the [`Loader`] has read it (off the loop; the latest such set
wins); a robot description on its topic (robot_state_publisher's) is such a set of
`robot_description`, its outcome logged.
*/

use ros2_client::parameters::{raw, NumericRange, ParameterDescriptor, ParameterType, ParameterValue};
use ros2_client::rcl_interfaces as rcl;
use ros2_client::{Name, Node, Server};

use ros2_client::service::RmwRequestId;

use crate::registry::{Kind, MAX_RATE, MIN_RATE};
use crate::robot::mesh::MeshResolver;
use crate::ros::params::loader::Loader;
use crate::ros::params::settings::NodeSettings;
use crate::ros::params::{self, reason, Loaded, SetError};
use crate::ros::wire::names::{EndpointError, Names};
use crate::sim::Simulation;
use crate::textfile::Access;

/// Who waits for a set's answer.
#[derive(Clone, Copy, Debug)]
enum ReplyTo {
    /// `set_parameters`: a result for each change, each applied alone.
    Set(RmwRequestId),
    /// `set_parameters_atomically`: one result, the changes as one.
    Atomic(RmwRequestId),
    /// A robot description from the topic: the log.
    Topic,
}

/// A set waiting for its sphere file or robot fit: who waits, and its changes.
pub struct Pending {
    to: ReplyTo,
    changes: Vec<(String, ParameterValue)>,
}

/// The servers of one node.
pub struct ParamServices {
    get: Server<rcl::GetParametersRequest, rcl::GetParametersResponse>,
    types: Server<rcl::GetParameterTypesRequest, rcl::GetParameterTypesResponse>,
    set: Server<rcl::SetParametersRequest, rcl::SetParametersResponse>,
    set_atomic: Server<rcl::SetParametersRequest, rcl::SetParametersAtomicallyResponse>,
    list: Server<rcl::ListParametersRequest, rcl::ListParametersResponse>,
    describe: Server<rcl::DescribeParametersRequest, rcl::DescribeParametersResponse>,
    /// The sphere files and robot fits of sets on their way.
    loader: Loader<Pending>,
    /// The robot description topic (robot_state_publisher's), if any.
    description: Option<(String, ros2_client::Subscription<crate::ros::wire::StringMsg>)>,
}

fn err(e: impl std::fmt::Debug) -> EndpointError {
    EndpointError(format!("parameter services: {e:?}"))
}

/// The rcl_interfaces service `name` under the node's fully qualified name `fq`.
fn rcl<Req, Resp>(node: &mut Node, fq: &str, name: &str, ty: &str) -> Result<Server<Req, Resp>, EndpointError>
where
    Req: ros2_client::Message + Clone + 'static,
    Resp: ros2_client::Message + 'static,
{
    crate::ros::wire::names::server(node, &Name::new(fq, name).map_err(err)?, "rcl_interfaces", ty)
}

impl ParamServices {
    /// Creates the services under the node's fully qualified name, and the subscription to
    /// `topic` (its URDF becomes `robot_description`; '': none); sets read sphere files where
    /// `access` allows, meshes where `meshes` does.
    pub fn new(node: &mut Node, names: &Names, topic: &str, access: Access, meshes: MeshResolver) -> Result<Self, EndpointError> {
        let fq = node.fully_qualified_name();
        let description = match topic {
            "" => None,
            t => Some((names.topic("", t)?.to_string(), names.sub(node, "", t, &crate::ros::wire::qos::latched_reader())?)),
        };
        Ok(Self {
            get: rcl(node, &fq, "get_parameters", "GetParameters")?,
            types: rcl(node, &fq, "get_parameter_types", "GetParameterTypes")?,
            set: rcl(node, &fq, "set_parameters", "SetParameters")?,
            set_atomic: rcl(node, &fq, "set_parameters_atomically", "SetParametersAtomically")?,
            list: rcl(node, &fq, "list_parameters", "ListParameters")?,
            describe: rcl(node, &fq, "describe_parameters", "DescribeParameters")?,
            loader: Loader::new(access, meshes).map_err(|e| EndpointError(format!("the set reader: {e}")))?,
            description,
        })
    }

    /// Answers every waiting request (never blocks), and the sets whose sphere file has been
    /// read. Returns the refusals, for the log.
    pub fn serve(&mut self, node: &Node, sim: &mut Simulation, current: &mut NodeSettings) -> Vec<String> {
        self.serve_reads(node, sim, current);
        let mut refused = self.finish_reads(node, sim, current);
        while let Ok(Some((id, req))) = self.set.receive_request() {
            let changes: Vec<_> = req.parameter.into_iter().map(|p| (p.name, ParameterValue::from(p.value))).collect();
            // Each on its own, in order (rclcpp's set_parameters); one naming a file waits for it.
            if changes.iter().any(|c| !params::to_read(std::slice::from_ref(c), current).is_empty()) {
                self.defer(Pending { to: ReplyTo::Set(id), changes }, current, &mut refused);
                continue;
            }
            let results =
                changes.into_iter().map(|c| result(set_one(node, sim, current, &[c], &Loaded::default(), &mut refused))).collect();
            let _ = self.set.send_response(id, rcl::SetParametersResponse { results });
        }
        while let Ok(Some((id, req))) = self.set_atomic.receive_request() {
            let changes: Vec<_> = req.parameter.into_iter().map(|p| (p.name, ParameterValue::from(p.value))).collect();
            if !params::to_read(&changes, current).is_empty() {
                self.defer(Pending { to: ReplyTo::Atomic(id), changes }, current, &mut refused);
                continue;
            }
            let r = set_one(node, sim, current, &changes, &Loaded::default(), &mut refused);
            let _ = self.set_atomic.send_response(id, rcl::SetParametersAtomicallyResponse { result: result(r) });
        }
        self.take_descriptions(current, &mut refused);
        refused
    }

    /// A robot description from the topic: a set of `robot_description` like any other (a
    /// text already in force is not fitted again).
    fn take_descriptions(&mut self, current: &NodeSettings, refused: &mut Vec<String>) {
        let mut latest = None;
        if let Some((_, sub)) = &self.description {
            while let Ok(Some((m, _))) = sub.take() {
                latest = Some(m.data);
            }
        }
        if let Some(text) = latest.filter(|t| **t != *current.robot_description.text) {
            self.defer(
                Pending { to: ReplyTo::Topic, changes: vec![("robot_description".into(), ParameterValue::String(text))] },
                current,
                refused,
            );
        }
    }

    /// The requests that only read: get, types, list, describe.
    fn serve_reads(&self, node: &Node, sim: &Simulation, current: &NodeSettings) {
        // The store's value; names it does not hold (ros2-client's own `use_sim_time`) from
        // ros2-client.
        let value = |n: &str| match params::value_of(sim.params(), current, n) {
            ParameterValue::NotSet => node.get_parameter(n).unwrap_or(ParameterValue::NotSet),
            v => v,
        };
        while let Ok(Some((id, req))) = self.get.receive_request() {
            let values = req.names.iter().map(|n| raw::ParameterValue::from(value(n))).collect();
            let _ = self.get.send_response(id, rcl::GetParametersResponse { values });
        }
        while let Ok(Some((id, req))) = self.types.receive_request() {
            let values = req.names.iter().map(|n| value(n).to_parameter_type() as u8).collect();
            let _ = self.types.send_response(id, rcl::GetParameterTypesResponse { values });
        }
        while let Ok(Some((id, req))) = self.list.receive_request() {
            let all = node.list_parameters();
            let (names, prefixes) = params::list_names(all.iter().map(String::as_str), &req.prefixes, req.depth);
            let _ = self.list.send_response(id, rcl::ListParametersResponse { result: rcl::ListParametersResult { names, prefixes } });
        }
        while let Ok(Some((id, req))) = self.describe.receive_request() {
            let values = req.names.iter().map(|n| raw::ParameterDescriptor::from(describe(n, &value(n)))).collect();
            let _ = self.describe.send_response(id, rcl::DescribeParametersResponse { values });
        }
    }

    /// Hands what a set reads to the reader; a set it supersedes is refused.
    fn defer(&mut self, pending: Pending, current: &NodeSettings, refused: &mut Vec<String>) {
        let jobs = match pending.to {
            ReplyTo::Atomic(_) => params::to_read(&pending.changes, current),
            _ => pending.changes.iter().flat_map(|c| params::to_read(std::slice::from_ref(c), current)).collect(),
        };
        if let Some(old) = self.loader.submit(pending, jobs) {
            let why = SetError::Superseded;
            refused.push(format!("{} refused: {}", self.origin(old.to), reason(&why)));
            self.reply(old, Err(why));
        }
    }

    /// Who a set came from, for the log.
    fn origin(&self, to: ReplyTo) -> String {
        match (to, &self.description) {
            (ReplyTo::Topic, Some((topic, _))) => format!("robot_description from {topic}"),
            _ => "set_parameters".into(),
        }
    }

    /// Applies (and answers) every set whose reads are done.
    fn finish_reads(&mut self, node: &Node, sim: &mut Simulation, current: &mut NodeSettings) -> Vec<String> {
        let mut refused = Vec::new();
        while let Some((pending, reads)) = self.loader.poll() {
            let loaded: Result<Vec<_>, SetError> = reads.into_iter().map(|(job, r)| r.map(|set| (job, set))).collect();
            let mut said = Vec::new();
            let r = loaded.map(Loaded).map(|l| match pending.to {
                ReplyTo::Atomic(_) => vec![set_one(node, sim, current, &pending.changes, &l, &mut said)],
                _ => pending.changes.iter().map(|c| set_one(node, sim, current, std::slice::from_ref(c), &l, &mut said)).collect(),
            });
            let origin = self.origin(pending.to);
            refused.extend(said.into_iter().map(|m| m.replace("set_parameters", &origin)));
            match r {
                Err(e) => {
                    refused.push(format!("{origin} refused: {}", reason(&e)));
                    self.reply(pending, Err(e));
                }
                Ok(results) => self.reply_each(pending, results),
            }
        }
        refused
    }

    /// Answers a deferred set with one result for each of its changes (the atomic: one).
    fn reply_each(&self, p: Pending, results: Vec<Result<(), SetError>>) {
        match p.to {
            ReplyTo::Atomic(id) => {
                let r = results.into_iter().next().unwrap_or(Ok(()));
                let _ = self.set_atomic.send_response(id, rcl::SetParametersAtomicallyResponse { result: result(r) });
            }
            ReplyTo::Set(id) => {
                let results = results.into_iter().map(result).collect();
                let _ = self.set.send_response(id, rcl::SetParametersResponse { results });
            }
            // (Its refusals are in the log already.)
            ReplyTo::Topic => {}
        }
    }

    /// Answers a deferred set with one outcome for all of its changes.
    fn reply(&self, p: Pending, r: Result<(), SetError>) {
        let n = if matches!(p.to, ReplyTo::Atomic(_)) { 1 } else { p.changes.len() };
        self.reply_each(p, vec![r; n]);
    }
}

/// One set applied (all or nothing), its refusal rendered once for the reply and the log.
fn set_one(
    node: &Node,
    sim: &mut Simulation,
    current: &mut NodeSettings,
    changes: &[(String, ParameterValue)],
    loaded: &Loaded,
    refused: &mut Vec<String>,
) -> Result<(), SetError> {
    params::apply(node, sim, current, changes, loaded)
        .map(|_| ())
        .inspect_err(|e| refused.push(format!("set_parameters refused: {}", reason(e))))
}

/// A set's outcome as the reply carries it: the refusal's reason rendered by [`reason`].
fn result(r: Result<(), SetError>) -> raw::SetParametersResult {
    match r {
        Ok(()) => raw::SetParametersResult { successful: true, reason: String::new() },
        Err(e) => raw::SetParametersResult { successful: false, reason: reason(&e) },
    }
}

/// Description, unit and range of a parameter, from its one row.
pub fn describe(name: &str, value: &ParameterValue) -> ParameterDescriptor {
    let Some((row, table)) = params::spec(name) else {
        return ParameterDescriptor::unknown(name);
    };
    let mut d = ParameterDescriptor::from_value(name, value);
    d.description = row.describe();
    d.additional_constraints = row.constraints();
    d.read_only = row.read_only;
    let double = value.to_parameter_type() == ParameterType::Double;
    match row.kind {
        Kind::Double { min, max, open_min } if double => {
            d.range = NumericRange::FloatingPointRange { from_value: min, to_value: max, step: 0.0 };
            if open_min {
                d.additional_constraints += ": the lower bound itself is excluded";
            }
        }
        Kind::Rate { off } if double => {
            let from_value = if off { 0.0 } else { MIN_RATE };
            d.range = NumericRange::FloatingPointRange { from_value, to_value: MAX_RATE, step: 0.0 };
        }
        Kind::Integer { min, max } => d.range = NumericRange::IntegerRange { from_value: min, to_value: max, step: 1 },
        _ => {}
    }
    if table == params::Table::Model {
        d.additional_constraints += " (relations between parameters are checked too: see `particle_sim params`)";
    }
    d
}
