/*!
ROS 2 parameters of the node: the model parameters under their model names (vec3 values as
double arrays of 3) and the node settings ([`settings`], the rows; [`checks`], their text
rules). Their one store is what runs: the [`Simulation`]'s parameters and the node's
[`NodeSettings`]. Every path (the parameter services in [`services`], the `params` topics,
`--ros-args -p`, `--params-file` read by [`mod@file`]) goes through [`apply`]: the whole set
validated as one, then applied all or nothing; ros2-client's own parameter store only mirrors
the result so that it announces it on `/parameter_events`.
*/

pub mod checks;
pub mod error;
pub mod file;
pub mod loader;
pub mod services;
pub mod settings;

use std::sync::Arc;

use ros2_client::{Node, ParameterValue as RosValue};

use crate::params::{SimParams, PARAMS};
use crate::registry::{Kind, Spec, Value, ValueError};
use crate::sim::Simulation;
use crate::sphere_set::SphereSet;
pub use error::{reason, SetError};
use settings::{NodeSettings, SETTINGS};

/// A parsed change of one parameter: its row, the value in the row's type, and whether it is a
/// model parameter (the simulation's half of the store) or a node setting.
#[derive(Clone, Debug, PartialEq)]
pub struct Change {
    /// The parameter's name.
    pub name: &'static str,
    /// The value, checked by its row.
    pub value: Value,
    /// A model parameter (else a node setting).
    pub model: bool,
}

/// Which table a parameter's row is in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Table {
    /// The model's (the simulation's half of the store).
    Model,
    /// The node's settings.
    Node,
}

/// The row of any parameter, the model's or the node's, and its table: the one registry, as
/// the node sees it.
pub fn spec(name: &str) -> Option<(&'static Spec, Table)> {
    crate::params::spec_of(name).map(|s| (s, Table::Model)).or_else(|| settings::setting(name).map(|s| (s, Table::Node)))
}

/// Every parameter name: the model's, then the settings'.
pub fn names() -> impl Iterator<Item = &'static str> {
    PARAMS.iter().chain(SETTINGS).map(|s| s.name)
}

/// A ROS value as a typed [`Value`] for row `spec` (not yet checked): the one conversion at the
/// ROS boundary. A list (a params file's YAML list) is its comma-separated text; three numbers
/// are a vector where the row wants one.
pub fn from_ros(spec: &Spec, v: &RosValue) -> Result<Value, ValueError> {
    let vec3 = matches!(spec.kind, Kind::Vec3 { .. });
    let join = |items: Vec<String>| Value::Text(items.join(","));
    Ok(match v {
        RosValue::Double(x) => Value::Double(*x),
        RosValue::Integer(i) => Value::Integer(*i),
        RosValue::Boolean(b) => Value::Bool(*b),
        RosValue::String(s) => Value::Text(s.clone()),
        RosValue::DoubleArray(a) if vec3 && a.len() == 3 => Value::Vec3([a[0], a[1], a[2]]),
        RosValue::IntegerArray(a) if vec3 && a.len() == 3 => Value::Vec3([a[0] as f64, a[1] as f64, a[2] as f64]),
        RosValue::DoubleArray(a) if !vec3 => join(a.iter().map(f64::to_string).collect()),
        RosValue::IntegerArray(a) if !vec3 => join(a.iter().map(i64::to_string).collect()),
        RosValue::StringArray(a) => join(a.clone()),
        _ => return Err(ValueError::WrongType { name: spec.name, expected: spec.kind.expected() }),
    })
}

/// The ROS value of a typed value (a vector is a double array of 3).
pub fn to_ros(v: Value) -> RosValue {
    match v {
        Value::Double(x) => RosValue::Double(x),
        Value::Vec3(a) => RosValue::DoubleArray(a.to_vec()),
        Value::Integer(i) => RosValue::Integer(i),
        Value::Bool(b) => RosValue::Boolean(b),
        Value::Text(s) => RosValue::String(s),
    }
}

/// Parses and checks one value by its row (relations are checked when the whole set is applied).
pub fn parse(name: &str, value: &RosValue) -> Result<Change, SetError> {
    let (spec, table) = spec(name).ok_or_else(|| SetError::Unknown(short(name)))?;
    let value = spec.check(from_ros(spec, value)?)?;
    Ok(Change { name: spec.name, value, model: table == Table::Model })
}

/// What was read for a set, by the job that read it: the sphere set a `collider_spheres` or
/// `robot_description` change takes (read once, off the loop or at start, by [`loader`]).
#[derive(Clone, Debug, Default)]
pub struct Loaded(pub Vec<(loader::Job, Arc<SphereSet>)>);

impl Loaded {
    fn find(&self, job: &loader::Job) -> Option<Arc<SphereSet>> {
        self.0.iter().rev().find(|(j, _)| j == job).map(|(_, s)| s.clone())
    }
}

/// What a set of changes must read before it is applied: the sphere file a non-empty
/// `collider_spheres` names, the robot a non-empty `robot_description` (or a new
/// `sphere_fit_tolerance` for the one in force) describes.
pub fn to_read(changes: &[(String, RosValue)], current: &NodeSettings) -> Vec<loader::Job> {
    let names = |n: &[&str]| changes.iter().any(|(c, _)| n.contains(&c.as_str()));
    let s = after(changes, current);
    let mut jobs = Vec::new();
    if names(&["collider_spheres"]) && !s.collider_spheres.path.is_empty() {
        jobs.push(loader::Job::Spheres(s.collider_spheres.path.clone()));
    }
    if names(&["robot_description", "sphere_fit_tolerance"]) && !s.robot_description.text.is_empty() {
        jobs.push(robot_job(&s));
    }
    jobs
}

/// The settings as `changes` would leave them, each taken alone where it can be (what they
/// name, for [`to_read`] and the start; [`validate`] decides whether they apply).
pub fn after(changes: &[(String, RosValue)], current: &NodeSettings) -> NodeSettings {
    let mut s = current.clone();
    for (name, v) in changes {
        if let Ok(c) = parse(name, v) {
            if !c.model {
                let _ = s.set(c.name, c.value, true);
            }
        }
    }
    s
}

/// The fit of `s`'s robot description at its tolerance.
fn robot_job(s: &NodeSettings) -> loader::Job {
    loader::Job::Robot { text: s.robot_description.text.clone(), tolerance: s.sphere_fit_tolerance }
}

pub use crate::params::short;

/// The model parameters and settings after `changes`, all validated together; `starting` lets
/// read-only settings change; `loaded` holds the sphere file a `collider_spheres` change names.
/// Nothing is applied.
pub fn validate(
    params: &SimParams,
    current: &NodeSettings,
    changes: &[(String, RosValue)],
    starting: bool,
    loaded: &Loaded,
) -> Result<(SimParams, NodeSettings, Vec<Change>), SetError> {
    let mut s = current.clone();
    let mut models = Vec::new();
    let mut parsed = Vec::with_capacity(changes.len());
    for (name, v) in changes {
        let c = parse(name, v)?;
        if c.model {
            models.push((c.name, c.value.clone()));
        } else {
            s.set(c.name, c.value.clone(), starting)?;
        }
        parsed.push(c);
    }
    if parsed.iter().any(|c| c.name == "collider_spheres") {
        let path = s.collider_spheres.path.clone();
        s.collider_spheres.set = match loaded.find(&loader::Job::Spheres(path.clone())) {
            Some(set) => Some(set),
            None if path.is_empty() => None,
            // (A caller that sets a file reads it first: `to_read`.)
            None => return Err(loader::not_read("collider_spheres", &path)),
        };
    }
    if parsed.iter().any(|c| c.name == "robot_description" || c.name == "sphere_fit_tolerance") {
        s.robot_description.set = match loaded.find(&robot_job(&s)) {
            Some(set) => Some(set),
            None if s.robot_description.text.is_empty() => None,
            None => return Err(loader::not_read("robot_description", &s.robot_description.text)),
        };
    }
    s.check_relations()?;
    // The relations of the model's result (the box, the stability).
    let mut p = *params;
    p.set_many(&models)?;
    Ok((p, s, parsed))
}

/// Applies `changes` to the simulation and the settings as one: all, or (with the reason)
/// none. What changed goes to ros2-client's store, which announces it on `/parameter_events`:
/// the one place that store is fed after the declarations. Returns the changed names.
pub fn apply(
    node: &Node,
    sim: &mut Simulation,
    current: &mut NodeSettings,
    changes: &[(String, RosValue)],
    loaded: &Loaded,
) -> Result<Vec<&'static str>, SetError> {
    let (p, s, parsed) = validate(sim.params(), current, changes, false, loaded)?;
    let before = *sim.params();
    if parsed.iter().any(|c| c.model) {
        sim.set_params(p).map_err(|e| match e {
            crate::error::SimError::Param(p) => SetError::Model(p),
            other => SetError::Sim(other),
        })?;
    }
    *current = s;
    // What was set, and what a material set with it.
    let mut names: Vec<&'static str> = parsed.iter().map(|c| c.name).collect();
    let followed =
        crate::params::PARAMS.iter().map(|r| r.name).filter(|n| !names.contains(n) && before.get(n).ok() != sim.params().get(n).ok());
    names.extend(followed.collect::<Vec<_>>());
    for name in &names {
        if let Err(e) = node.set_parameter(name, value_of(sim.params(), current, name)) {
            log::error!("parameter events out of step for {name}: {e}");
        }
    }
    Ok(names)
}

/// The ROS value of a parameter or setting in the store (`NotSet` if there is none).
pub fn value_of(params: &SimParams, current: &NodeSettings, name: &str) -> RosValue {
    params.get(name).ok().or_else(|| current.get(name)).map_or(RosValue::NotSet, to_ros)
}

/// `list_parameters` as rclcpp answers it: with no prefixes, every name with fewer than `depth`
/// separators (`.`; depth 0: all); with prefixes, each name equal to one or below it by fewer than
/// `depth` levels. Returns the names (sorted) and the prefixes of the dotted ones among them.
pub fn list_names<'a>(names: impl IntoIterator<Item = &'a str>, prefixes: &[String], depth: u64) -> (Vec<String>, Vec<String>) {
    let dots = |s: &str| s.matches('.').count() as u64;
    let within = |s: &str| depth == 0 || dots(s) < depth;
    let mut out: Vec<String> = names
        .into_iter()
        .filter(|n| {
            (prefixes.is_empty() && within(n))
                || prefixes.iter().any(|p| *n == p.as_str() || (n.starts_with(&format!("{p}.")) && within(&n[p.len()..])))
        })
        .map(str::to_string)
        .collect();
    out.sort();
    let mut found: Vec<String> = out.iter().filter_map(|n| n.rsplit_once('.').map(|(p, _)| p.to_string())).collect();
    found.dedup();
    (out, found)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Preset;

    fn set(changes: &[(&str, RosValue)]) -> Result<(SimParams, NodeSettings, Vec<Change>), SetError> {
        let changes: Vec<(String, RosValue)> = changes.iter().map(|(n, v)| (n.to_string(), v.clone())).collect();
        validate(&Preset::Default.params(), &NodeSettings::default(), &changes, false, &Loaded::default())
    }

    #[test]
    fn one_parse_for_every_path() {
        assert_eq!(parse("dt", &RosValue::Double(1e-4)).unwrap(), Change { name: "dt", value: Value::Double(1e-4), model: true });
        assert_eq!(
            parse("gravity", &RosValue::DoubleArray(vec![0.0, 0.0, 0.0])).unwrap(),
            Change { name: "gravity", value: Value::Vec3([0.0; 3]), model: true }
        );
        assert_eq!(
            parse("image_rate", &RosValue::Integer(5)).unwrap(),
            Change { name: "image_rate", value: Value::Double(5.0), model: false }
        );
        for (name, v) in [
            ("dt", RosValue::Double(f64::NAN)),
            ("dt", RosValue::Double(-1.0)),
            ("dt", RosValue::String("x".into())),
            ("gravity", RosValue::DoubleArray(vec![0.0, 0.0])),
            ("gravity", RosValue::Double(1.0)),
            ("publish_rate", RosValue::Double(0.0)),
            ("frame_id", RosValue::String("a b".into())),
            ("ball_radius", RosValue::Integer(0)),
            ("qos", RosValue::String("reliable".into())),
            ("bogus", RosValue::Double(1.0)),
        ] {
            let err = set(&[(name, v)]).unwrap_err();
            assert_eq!(err.name(), Some(name), "{name}: {err}");
        }
        // Unstable at the default dt: the relation names the product.
        let err = set(&[("stiffness", RosValue::Double(1e9))]).unwrap_err();
        assert!(matches!(err, SetError::Model(crate::error::ParamError::Relation(crate::error::Relation::UnstableSpring { .. }))), "{err}");
    }

    #[test]
    fn a_set_is_validated_as_one() {
        // Each valid alone, unstable together: refused as a whole.
        assert!(set(&[("dt", RosValue::Double(0.0005))]).is_ok());
        let err = set(&[("dt", RosValue::Double(0.002)), ("stiffness", RosValue::Double(1e6))]).unwrap_err();
        assert!(matches!(err, SetError::Model(crate::error::ParamError::Relation(crate::error::Relation::UnstableSpring { .. }))), "{err}");
        // Valid only together: a box moved as a whole.
        let (p, ..) =
            set(&[("world_min", RosValue::DoubleArray(vec![5.0, 5.0, 5.0])), ("world_max", RosValue::DoubleArray(vec![6.6, 6.6, 6.6]))])
                .unwrap();
        assert_eq!(p.world_min, glam::Vec3::splat(5.0));
        // A good setting with a bad one: neither.
        assert!(set(&[("publish_rate", RosValue::Double(5.0)), ("frame_id", RosValue::String("".into()))]).is_err());
    }

    #[test]
    fn an_unbounded_user_string_is_never_echoed_whole() {
        let name = "n".repeat(1 << 20);
        let err = set(&[(name.as_str(), RosValue::Double(1.0))]).unwrap_err().to_string();
        assert!(err.len() < 200, "{} bytes", err.len());
        let err = set(&[("frame_id", RosValue::String("f".repeat(1 << 20)))]).unwrap_err().to_string();
        assert!(err.len() < 200, "{} bytes", err.len());
    }

    #[test]
    fn sim_params_message_covers_every_parameter() {
        let p = Preset::CudaSample.params();
        let m = crate::ros::wire::SimParams::from(&p);
        let names: Vec<&str> = m.values().iter().map(|(n, _)| *n).collect();
        let all: Vec<&str> = PARAMS.iter().map(|s| s.name).collect();
        assert_eq!(names, all);
        let mut q = Preset::Default.params();
        q.set_many(&m.values()).unwrap();
        assert_eq!(q, p);
    }

    #[test]
    fn list_names_follows_rclcpp() {
        let all = ["dt", "gravity", "cam.eye", "cam.lens.fov"];
        let list = |prefixes: &[&str], depth| list_names(all, &prefixes.iter().map(|s| s.to_string()).collect::<Vec<_>>(), depth);
        assert_eq!(list(&[], 0).0, ["cam.eye", "cam.lens.fov", "dt", "gravity"]);
        assert_eq!(list(&[], 1).0, ["dt", "gravity"]);
        assert_eq!(list(&[], 2), (vec!["cam.eye".into(), "dt".into(), "gravity".into()], vec!["cam".into()]));
        assert_eq!(list(&["cam"], 0).0, ["cam.eye", "cam.lens.fov"]);
        // The prefix's own separator counts, as in rclcpp.
        assert_eq!(list(&["cam"], 2).0, ["cam.eye"]);
        assert_eq!(list(&["dt", "gra"], 0).0, ["dt"]);
    }
}
