/*!
The six rcl_interfaces parameter services, served by the node loop instead of ros2-client's
built-in ones: values come from the one store (the simulation and the node settings), every
change goes through [`params::apply`] (a set validated as one, all or nothing), and
`describe_parameters` carries each parameter's description, unit and range from its one
row ([`params::spec`]). ros2-client's parameter store is fed by [`params::apply`] alone, so
that each accepted change goes out on `/parameter_events`.
*/

use ros2_client::parameters::{raw, NumericRange, ParameterDescriptor, ParameterType, ParameterValue};
use ros2_client::rcl_interfaces as rcl;
use ros2_client::{Name, Node, Server};

use crate::registry::{Kind, MAX_RATE, MIN_RATE};
use crate::ros::params;
use crate::ros::params::settings::NodeSettings;
use crate::ros::NodeError;
use crate::sim::Simulation;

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

/// The rcl_interfaces service `name` under the node's fully qualified name `fq`.
fn rcl<Req, Resp>(node: &mut Node, fq: &str, name: &str, ty: &str) -> Result<Server<Req, Resp>, NodeError>
where
    Req: ros2_client::Message + Clone + 'static,
    Resp: ros2_client::Message + 'static,
{
    crate::ros::topics::server(node, &Name::new(fq, name).map_err(err)?, "rcl_interfaces", ty)
}

impl ParamServices {
    /// Creates the services under the node's fully qualified name.
    pub fn new(node: &mut Node) -> Result<Self, NodeError> {
        let fq = node.fully_qualified_name();
        Ok(Self {
            get: rcl(node, &fq, "get_parameters", "GetParameters")?,
            types: rcl(node, &fq, "get_parameter_types", "GetParameterTypes")?,
            set: rcl(node, &fq, "set_parameters", "SetParameters")?,
            set_atomic: rcl(node, &fq, "set_parameters_atomically", "SetParametersAtomically")?,
            list: rcl(node, &fq, "list_parameters", "ListParameters")?,
            describe: rcl(node, &fq, "describe_parameters", "DescribeParameters")?,
        })
    }

    /// Answers every waiting request (never blocks). Returns the refusals, for the log.
    pub fn serve(&self, node: &Node, sim: &mut Simulation, current: &mut NodeSettings) -> Vec<String> {
        let mut refused = Vec::new();
        // The store's value; names it does not hold (ros2-client's own `use_sim_time`) from
        // ros2-client.
        let value = |sim: &Simulation, current: &NodeSettings, n: &str| match params::value_of(sim.params(), current, n) {
            ParameterValue::NotSet => node.get_parameter(n).unwrap_or(ParameterValue::NotSet),
            v => v,
        };
        while let Ok(Some((id, req))) = self.get.receive_request() {
            let values = req.names.iter().map(|n| raw::ParameterValue::from(value(sim, current, n))).collect();
            let _ = self.get.send_response(id, rcl::GetParametersResponse { values });
        }
        while let Ok(Some((id, req))) = self.types.receive_request() {
            let values = req.names.iter().map(|n| value(sim, current, n).to_parameter_type() as u8).collect();
            let _ = self.types.send_response(id, rcl::GetParameterTypesResponse { values });
        }
        let mut set = |changes: Vec<(String, ParameterValue)>| -> Result<(), String> {
            match params::apply(node, sim, current, &changes) {
                Ok(_) => Ok(()),
                Err(e) => {
                    refused.push(format!("set_parameters refused: {e}"));
                    Err(e)
                }
            }
        };
        while let Ok(Some((id, req))) = self.set.receive_request() {
            // Each on its own, in order (rclcpp's set_parameters).
            let results = req.parameter.into_iter().map(|p| result(set(vec![(p.name, p.value.into())]))).collect();
            let _ = self.set.send_response(id, rcl::SetParametersResponse { results });
        }
        while let Ok(Some((id, req))) = self.set_atomic.receive_request() {
            let changes = req.parameter.into_iter().map(|p| (p.name, p.value.into())).collect();
            let _ = self.set_atomic.send_response(id, rcl::SetParametersAtomicallyResponse { result: result(set(changes)) });
        }
        while let Ok(Some((id, req))) = self.list.receive_request() {
            let all = node.list_parameters();
            let (names, prefixes) = params::list_names(all.iter().map(String::as_str), &req.prefixes, req.depth);
            let _ = self.list.send_response(id, rcl::ListParametersResponse { result: rcl::ListParametersResult { names, prefixes } });
        }
        while let Ok(Some((id, req))) = self.describe.receive_request() {
            let values = req.names.iter().map(|n| raw::ParameterDescriptor::from(describe(n, &value(sim, current, n)))).collect();
            let _ = self.describe.send_response(id, rcl::DescribeParametersResponse { values });
        }
        refused
    }
}

fn result(r: Result<(), String>) -> raw::SetParametersResult {
    match r {
        Ok(()) => raw::SetParametersResult { successful: true, reason: String::new() },
        Err(reason) => raw::SetParametersResult { successful: false, reason },
    }
}

/// Description, unit and range of a parameter, from its one row.
pub fn describe(name: &str, value: &ParameterValue) -> ParameterDescriptor {
    let Some((row, model)) = params::spec(name) else {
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
    if model {
        d.additional_constraints += " (relations between parameters are checked too: see `particle_sim params`)";
    }
    d
}
