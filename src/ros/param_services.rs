/*!
The six rcl_interfaces parameter services, served by the node loop instead of ros2-client's
built-in ones so that `describe_parameters` carries each parameter's description, unit and range
(ros2-client 0.12 answers with the type only). Values live in ros2-client's parameter store;
every change goes through `Node::set_parameter`, i.e. the same validator and set action as the
parameter topics.
*/

use std::sync::Mutex;

use ros2_client::parameters::{raw, NumericRange, ParameterDescriptor, ParameterType, ParameterValue};
use ros2_client::qos::{Durability, History, WhenFull};
use ros2_client::rcl_interfaces as rcl;
use ros2_client::{Name, Node, QosProfile, Server, ServiceMapping, ServiceTypeName};

use super::params::{self as rp};
use super::NodeError;
use crate::params::{ParamKind, SimParams, PARAMS};

/// The servers of one node.
pub struct ParamServices {
    get: Server<rcl::GetParametersRequest, rcl::GetParametersResponse>,
    types: Server<rcl::GetParameterTypesRequest, rcl::GetParameterTypesResponse>,
    set: Server<rcl::SetParametersRequest, rcl::SetParametersResponse>,
    set_atomic: Server<rcl::SetParametersRequest, rcl::SetParametersAtomicallyResponse>,
    list: Server<rcl::ListParametersRequest, rcl::ListParametersResponse>,
    describe: Server<rcl::DescribeParametersRequest, rcl::DescribeParametersResponse>,
}

fn err(e: impl std::fmt::Debug) -> NodeError {
    NodeError::Ros(format!("parameter services: {e:?}"))
}

impl ParamServices {
    /// Creates the services under the node's fully qualified name.
    pub fn new(node: &mut Node) -> Result<Self, NodeError> {
        let fq = node.fully_qualified_name();
        let qos = QosProfile::publisher_default()
            .reliability_reliable(WhenFull::Wait(std::time::Duration::from_millis(10)))
            .durability(Durability::Volatile)
            .history(History::KeepLast { depth: 10 });
        macro_rules! server {
            ($name:literal, $ty:literal) => {
                node.create_server(
                    ServiceMapping::Enhanced,
                    &Name::new(&fq, $name).map_err(err)?,
                    &ServiceTypeName::new("rcl_interfaces", $ty),
                    qos.clone(),
                    qos.clone(),
                )
                .map_err(err)?
            };
        }
        Ok(Self {
            get: server!("get_parameters", "GetParameters"),
            types: server!("get_parameter_types", "GetParameterTypes"),
            set: server!("set_parameters", "SetParameters"),
            set_atomic: server!("set_parameters_atomically", "SetParametersAtomically"),
            list: server!("list_parameters", "ListParameters"),
            describe: server!("describe_parameters", "DescribeParameters"),
        })
    }

    /// Answers every waiting request (never blocks).
    pub fn serve(&self, node: &Node, accepted: &Mutex<SimParams>) {
        let value = |n: &str| node.get_parameter(n).unwrap_or(ParameterValue::NotSet);
        while let Ok(Some((id, req))) = self.get.receive_request() {
            let values = req.names.iter().map(|n| raw::ParameterValue::from(value(n))).collect();
            let _ = self.get.send_response(id, rcl::GetParametersResponse { values });
        }
        while let Ok(Some((id, req))) = self.types.receive_request() {
            let values = req.names.iter().map(|n| value(n).to_parameter_type() as u8).collect();
            let _ = self.types.send_response(id, rcl::GetParameterTypesResponse { values });
        }
        while let Ok(Some((id, req))) = self.set.receive_request() {
            let results = req.parameter.into_iter().map(|p| result(node.set_parameter(&p.name, p.value.into()))).collect();
            let _ = self.set.send_response(id, rcl::SetParametersResponse { results });
        }
        while let Ok(Some((id, req))) = self.set_atomic.receive_request() {
            // All checked before any is set.
            let check: Result<(), String> = req.parameter.iter().try_for_each(|p| {
                let v: ParameterValue = p.value.clone().into();
                if !node.has_parameter(&p.name) {
                    return Err(format!("unknown parameter '{}'", p.name));
                }
                rp::validate(accepted, &p.name, &v).map(|_| ())
            });
            let outcome = check.and_then(|_| req.parameter.into_iter().try_for_each(|p| node.set_parameter(&p.name, p.value.into())));
            let _ = self.set_atomic.send_response(id, rcl::SetParametersAtomicallyResponse { result: result(outcome) });
        }
        while let Ok(Some((id, req))) = self.list.receive_request() {
            let all = node.list_parameters();
            let (names, prefixes) = rp::list_names(all.iter().map(String::as_str), &req.prefixes, req.depth);
            let _ = self.list.send_response(id, rcl::ListParametersResponse { result: rcl::ListParametersResult { names, prefixes } });
        }
        while let Ok(Some((id, req))) = self.describe.receive_request() {
            let values = req.names.iter().map(|n| raw::ParameterDescriptor::from(describe(n, &value(n)))).collect();
            let _ = self.describe.send_response(id, rcl::DescribeParametersResponse { values });
        }
    }
}

fn result(r: Result<(), String>) -> raw::SetParametersResult {
    match r {
        Ok(()) => raw::SetParametersResult { successful: true, reason: String::new() },
        Err(reason) => raw::SetParametersResult { successful: false, reason },
    }
}

/// Description, unit and range of a parameter (model parameters from [`PARAMS`]).
pub fn describe(name: &str, value: &ParameterValue) -> ParameterDescriptor {
    let mut d = ParameterDescriptor::from_value(name, value);
    if let Some(spec) = PARAMS.iter().find(|s| s.name == name) {
        d.description = format!("{} [{}]", spec.description, spec.unit);
        let bounds = format!("{}{}, {}]", if spec.min_exclusive { "(" } else { "[" }, spec.min, spec.max);
        match spec.kind {
            ParamKind::Scalar => {
                d.range = NumericRange::FloatingPointRange { from_value: spec.min as f64, to_value: spec.max as f64, step: 0.0 };
                if spec.min_exclusive {
                    d.additional_constraints = format!("{bounds}: the lower bound itself is excluded");
                }
            }
            ParamKind::Vec3 => d.additional_constraints = format!("3 values x, y, z, each in {bounds}"),
        }
        d.additional_constraints += " (relations between parameters are checked too: see `particle_sim params`)";
        return d;
    }
    let (description, constraints, read_only) = match name {
        rp::PUBLISH_RATE => ("rate of the particles cloud [Hz]", format!("(0, {}]", rp::MAX_PUBLISH_RATE), false),
        rp::REALTIME_FACTOR => ("simulated seconds per wall-clock second", format!("(0, {}]", rp::MAX_REALTIME_FACTOR), false),
        rp::QOS => {
            ("QoS of the cloud: sensor (best effort, keep last 5) or reliable (keep last 10)", "fixed at start (--qos)".into(), true)
        }
        rp::FRAME_ID => ("frame_id of the cloud", "letters, digits, _ / - .".into(), false),
        rp::FIELDS => ("extra cloud fields: '', 'speed', 'rgb' or 'speed,rgb'", String::new(), false),
        rp::BALL_RADIUS => ("radius of the drop_ball ball [particles]", format!("[1, {}]", crate::scene::MAX_BALL_RADIUS), false),
        rp::IMAGE_RATE => ("rate of the image and camera_info topics [Hz], 0: off", format!("[0, {}]", rp::MAX_PUBLISH_RATE), false),
        _ => return ParameterDescriptor::unknown(name),
    };
    d.description = description.into();
    d.additional_constraints = constraints;
    d.read_only = read_only;
    if value.to_parameter_type() == ParameterType::Double && name != rp::QOS {
        let max = if name == rp::REALTIME_FACTOR { rp::MAX_REALTIME_FACTOR } else { rp::MAX_PUBLISH_RATE };
        d.range = NumericRange::FloatingPointRange { from_value: 0.0, to_value: max, step: 0.0 };
    }
    d
}
