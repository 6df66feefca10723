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
pub mod file;
pub mod services;
pub mod settings;

use ros2_client::ParameterValue as RosValue;

use crate::params::{ParamKind, ParamValue, SimParams, PARAMS};
use crate::sim::Simulation;
use settings::NodeSettings;

/// A parsed change of one parameter.
#[derive(Clone, Debug, PartialEq)]
pub enum Change {
    /// A model parameter.
    Model(&'static str, ParamValue),
    /// A node setting (checked by its row, in the row's type).
    Setting(&'static str, RosValue),
}

impl Change {
    /// The name it changes.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Model(n, _) | Self::Setting(n, _) => n,
        }
    }
}

/// Parses and range-checks one value (relations between model parameters are checked when the
/// whole set is applied).
pub fn parse(name: &str, value: &RosValue) -> Result<Change, String> {
    if let Some(spec) = PARAMS.iter().find(|s| s.name == name) {
        let v = match (spec.kind, value) {
            (ParamKind::Scalar, RosValue::Double(x)) => ParamValue::Scalar(*x),
            (ParamKind::Scalar, RosValue::Integer(i)) => ParamValue::Scalar(*i as f64),
            (ParamKind::Vec3, RosValue::DoubleArray(a)) if a.len() == 3 => ParamValue::Vec3([a[0], a[1], a[2]]),
            (ParamKind::Vec3, RosValue::IntegerArray(a)) if a.len() == 3 => ParamValue::Vec3([a[0] as f64, a[1] as f64, a[2] as f64]),
            (ParamKind::Scalar, _) => return Err(format!("{name}: expected a double (an integer such as 1 is written 1.0)")),
            (ParamKind::Vec3, _) => return Err(format!("{name}: expected a double array of 3")),
        };
        return Ok(Change::Model(spec.name, v));
    }
    let row = settings::setting(name).ok_or_else(|| format!("unknown parameter '{}'", short(name)))?;
    Ok(Change::Setting(row.name, row.check(value)?))
}

pub use crate::params::short;

/// The model parameters and settings after `changes`, all validated together; `starting` lets
/// read-only settings change. Nothing is applied.
pub fn validate(
    params: &SimParams,
    current: &NodeSettings,
    changes: &[(String, RosValue)],
    starting: bool,
) -> Result<(SimParams, NodeSettings, Vec<Change>), String> {
    let mut s = current.clone();
    let mut models = Vec::new();
    let mut parsed = Vec::with_capacity(changes.len());
    for (name, v) in changes {
        let c = parse(name, v)?;
        match &c {
            Change::Model(n, v) => models.push((*n, *v)),
            Change::Setting(n, v) => s.set(n, v, starting)?,
        }
        parsed.push(c);
    }
    s.check_relations()?;
    // Each value's range, then the relations of the result (the box, the stability).
    let mut p = *params;
    p.set_many(&models).map_err(|e| e.to_string())?;
    Ok((p, s, parsed))
}

/// Applies `changes` to the simulation and the settings as one: all, or (with the reason)
/// none. Returns what changed, each name with its value as the store now has it.
pub fn apply(
    sim: &mut Simulation,
    current: &mut NodeSettings,
    changes: &[(String, RosValue)],
) -> Result<Vec<(&'static str, RosValue)>, String> {
    let (p, s, parsed) = validate(sim.params(), current, changes, false)?;
    if parsed.iter().any(|c| matches!(c, Change::Model(..))) {
        sim.set_params(p).map_err(|e| e.to_string())?;
    }
    *current = s;
    Ok(parsed.iter().map(|c| (c.name(), value_of(sim.params(), current, c.name()))).collect())
}

/// The ROS value of a parameter or setting in the store (`NotSet` if there is none).
pub fn value_of(params: &SimParams, current: &NodeSettings, name: &str) -> RosValue {
    match params.get(name) {
        Ok(v) => ros_value(v),
        Err(_) => current.get(name).cloned().unwrap_or(RosValue::NotSet),
    }
}

/// Every parameter name: the model's, then the settings'.
pub fn names() -> impl Iterator<Item = &'static str> {
    PARAMS.iter().map(|s| s.name).chain(settings::SETTINGS.iter().map(|s| s.name))
}

/// The ROS value of a model parameter.
pub fn ros_value(v: ParamValue) -> RosValue {
    match v {
        ParamValue::Scalar(x) => RosValue::Double(x),
        ParamValue::Vec3(a) => RosValue::DoubleArray(a.to_vec()),
    }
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
    use settings::{BALL_RADIUS, FRAME_ID, IMAGE_RATE, PUBLISH_RATE, QOS};

    fn set(changes: &[(&str, RosValue)]) -> Result<(SimParams, NodeSettings, Vec<Change>), String> {
        let changes: Vec<(String, RosValue)> = changes.iter().map(|(n, v)| (n.to_string(), v.clone())).collect();
        validate(&Preset::Default.params(), &NodeSettings::default(), &changes, false)
    }

    #[test]
    fn one_parse_for_every_path() {
        assert_eq!(parse("dt", &RosValue::Double(1e-4)).unwrap(), Change::Model("dt", ParamValue::Scalar(1e-4)));
        assert_eq!(
            parse("gravity", &RosValue::DoubleArray(vec![0.0, 0.0, 0.0])).unwrap(),
            Change::Model("gravity", ParamValue::Vec3([0.0; 3]))
        );
        assert_eq!(parse(IMAGE_RATE, &RosValue::Integer(5)).unwrap(), Change::Setting(IMAGE_RATE, RosValue::Double(5.0)));
        for (name, v) in [
            ("dt", RosValue::Double(f64::NAN)),
            ("dt", RosValue::Double(-1.0)),
            ("dt", RosValue::String("x".into())),
            ("gravity", RosValue::DoubleArray(vec![0.0, 0.0])),
            ("gravity", RosValue::Double(1.0)),
            ("stiffness", RosValue::Double(1e9)), // unstable at the default dt
            (PUBLISH_RATE, RosValue::Double(0.0)),
            (FRAME_ID, RosValue::String("a b".into())),
            (BALL_RADIUS, RosValue::Integer(0)),
            (QOS, RosValue::String("reliable".into())),
            ("bogus", RosValue::Double(1.0)),
        ] {
            let err = set(&[(name, v)]).unwrap_err();
            assert!(err.contains(name), "{name}: {err}");
        }
    }

    #[test]
    fn a_set_is_validated_as_one() {
        // Each valid alone, unstable together: refused as a whole.
        assert!(set(&[("dt", RosValue::Double(0.0005))]).is_ok());
        let err = set(&[("dt", RosValue::Double(0.002)), ("stiffness", RosValue::Double(1e6))]).unwrap_err();
        assert!(err.contains("dt") || err.contains("stiffness"), "{err}");
        // Valid only together: a box moved as a whole.
        let (p, ..) =
            set(&[("world_min", RosValue::DoubleArray(vec![5.0, 5.0, 5.0])), ("world_max", RosValue::DoubleArray(vec![6.6, 6.6, 6.6]))])
                .unwrap();
        assert_eq!(p.world_min, glam::Vec3::splat(5.0));
        // A good setting with a bad one: neither.
        assert!(set(&[(PUBLISH_RATE, RosValue::Double(5.0)), (FRAME_ID, RosValue::String("".into()))]).is_err());
    }

    #[test]
    fn an_unbounded_user_string_is_never_echoed_whole() {
        let name = "n".repeat(1 << 20);
        let err = set(&[(name.as_str(), RosValue::Double(1.0))]).unwrap_err();
        assert!(err.len() < 200, "{} bytes", err.len());
        let err = set(&[(FRAME_ID, RosValue::String("f".repeat(1 << 20)))]).unwrap_err();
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
