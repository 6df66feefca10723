/*!
ROS 2 parameters of the node: the model parameters under their model names (vec3 values as
double arrays of 3) plus the node settings. One parse, [`ParamUpdate::try_from`], serves the
parameter validator, the set action and the parameter topics, so every path agrees.
*/

use std::sync::{Arc, Mutex};

use ros2_client::ParameterValue as RosValue;

use crate::params::{ParamKind, ParamValue, SimParams, PARAMS};
use crate::pointcloud::CloudFields;
use crate::scene::MAX_BALL_RADIUS;

/// Node setting: cloud publish rate, Hz.
pub const PUBLISH_RATE: &str = "publish_rate";
/// Node setting: simulated seconds per wall-clock second.
pub const REALTIME_FACTOR: &str = "realtime_factor";
/// Node setting: QoS of the cloud (fixed at start).
pub const QOS: &str = "qos";
/// Node setting: frame of the cloud.
pub const FRAME_ID: &str = "frame_id";
/// Node setting: optional cloud fields.
pub const FIELDS: &str = "fields";
/// Node setting: rate of the `image` and `camera_info` topics, Hz (0: off).
pub const IMAGE_RATE: &str = "image_rate";
/// Node setting: ball radius of `drop_ball`, particles.
pub const BALL_RADIUS: &str = "ball_radius";

/// Largest publish rate, Hz.
pub const MAX_PUBLISH_RATE: f64 = 1000.0;
/// Largest realtime factor.
pub const MAX_REALTIME_FACTOR: f64 = 1.0e5;

/// QoS choice of the cloud.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CloudQos {
    /// Best effort, keep last 5.
    Sensor,
    /// Reliable, keep last 10.
    Reliable,
}

impl std::str::FromStr for CloudQos {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "sensor" => Ok(Self::Sensor),
            "reliable" => Ok(Self::Reliable),
            o => Err(format!("qos: unknown '{o}' (expected sensor or reliable)")),
        }
    }
}

/// A validated change of one parameter.
#[derive(Clone, Debug, PartialEq)]
pub enum ParamUpdate {
    /// A model parameter.
    Model(&'static str, ParamValue),
    /// Cloud rate, Hz.
    PublishRate(f64),
    /// Realtime factor.
    RealtimeFactor(f64),
    /// Cloud frame.
    FrameId(String),
    /// Cloud fields.
    Fields(CloudFields),
    /// Ball radius, particles.
    BallRadius(u32),
    /// Image rate, Hz (0: off).
    ImageRate(f64),
}

/// A double (or an integer, as `-p name:=10` gives) that is finite.
fn number(name: &str, v: &RosValue) -> Result<f64, String> {
    let x = match v {
        RosValue::Double(x) => *x,
        RosValue::Integer(i) => *i as f64,
        _ => return Err(format!("{name}: expected a double")),
    };
    if !x.is_finite() {
        return Err(format!("{name}: value must be finite"));
    }
    Ok(x)
}

fn positive(name: &str, v: &RosValue, max: f64) -> Result<f64, String> {
    let x = number(name, v)?;
    if x <= 0.0 || x > max {
        return Err(format!("{name}: {x} is out of range (0, {max}]"));
    }
    Ok(x)
}

/// Valid frame ids: non-empty, letters, digits, `_`, `/`, `-`, `.`.
pub fn check_frame_id(s: &str) -> Result<(), String> {
    if s.is_empty() || s.len() > 256 || !s.chars().all(|c| c.is_ascii_alphanumeric() || "_/-.".contains(c)) {
        return Err(format!("frame_id: '{s}' must be 1-256 characters of letters, digits, _ / - ."));
    }
    Ok(())
}

impl TryFrom<(&str, &RosValue)> for ParamUpdate {
    type Error = String;

    /// Parses and range-checks one value (relations between model parameters are checked
    /// against the current set by [`validate`]).
    fn try_from((name, value): (&str, &RosValue)) -> Result<Self, String> {
        if let Some(spec) = PARAMS.iter().find(|s| s.name == name) {
            let v = match (spec.kind, value) {
                (ParamKind::Scalar, RosValue::Double(x)) => ParamValue::Scalar(*x),
                (ParamKind::Scalar, RosValue::Integer(i)) => ParamValue::Scalar(*i as f64),
                (ParamKind::Vec3, RosValue::DoubleArray(a)) if a.len() == 3 => ParamValue::Vec3([a[0], a[1], a[2]]),
                (ParamKind::Scalar, _) => return Err(format!("{name}: expected a double")),
                (ParamKind::Vec3, _) => return Err(format!("{name}: expected a double array of 3")),
            };
            return Ok(Self::Model(spec.name, v));
        }
        match name {
            PUBLISH_RATE => Ok(Self::PublishRate(positive(name, value, MAX_PUBLISH_RATE)?)),
            REALTIME_FACTOR => Ok(Self::RealtimeFactor(positive(name, value, MAX_REALTIME_FACTOR)?)),
            FRAME_ID => match value {
                RosValue::String(s) => check_frame_id(s).map(|_| Self::FrameId(s.clone())),
                _ => Err("frame_id: expected a string".into()),
            },
            FIELDS => match value {
                RosValue::String(s) => s.parse().map(Self::Fields).map_err(|e| format!("fields: {e}")),
                _ => Err("fields: expected a string".into()),
            },
            BALL_RADIUS => match value {
                RosValue::Integer(i) if (1..=MAX_BALL_RADIUS as i64).contains(i) => Ok(Self::BallRadius(*i as u32)),
                RosValue::Integer(i) => Err(format!("ball_radius: {i} is out of range [1, {MAX_BALL_RADIUS}]")),
                _ => Err("ball_radius: expected an integer".into()),
            },
            IMAGE_RATE => match number(name, value)? {
                x if (0.0..=MAX_PUBLISH_RATE).contains(&x) => Ok(Self::ImageRate(x)),
                x => Err(format!("image_rate: {x} is out of range [0, {MAX_PUBLISH_RATE}] (0: off)")),
            },
            QOS => Err("qos is fixed when the node starts (use --qos)".into()),
            other => Err(format!("unknown parameter '{other}'")),
        }
    }
}

/// The ROS value of a model parameter.
pub fn ros_value(v: ParamValue) -> RosValue {
    match v {
        ParamValue::Scalar(x) => RosValue::Double(x),
        ParamValue::Vec3(a) => RosValue::DoubleArray(a.to_vec()),
    }
}

/// Checks a change against the accepted model parameters (`accepted`), without applying it.
pub fn validate(accepted: &Mutex<SimParams>, name: &str, value: &RosValue) -> Result<ParamUpdate, String> {
    let update = ParamUpdate::try_from((name, value))?;
    if let ParamUpdate::Model(n, v) = update {
        let mut p = *accepted.lock().map_err(|_| "parameter lock poisoned".to_string())?;
        p.set(n, v).map_err(|e| e.to_string())?;
    }
    Ok(update)
}

/// Applies a validated change to `accepted` (the single source of truth of the model
/// parameters that the simulation loop follows).
pub fn accept(accepted: &Arc<Mutex<SimParams>>, update: &ParamUpdate) -> Result<(), String> {
    if let ParamUpdate::Model(n, v) = update {
        let mut p = accepted.lock().map_err(|_| "parameter lock poisoned".to_string())?;
        p.set(n, *v).map_err(|e| e.to_string())?;
    }
    Ok(())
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

    #[test]
    fn one_parse_for_every_path() {
        let acc = Mutex::new(Preset::Default.params());
        assert_eq!(validate(&acc, "dt", &RosValue::Double(1e-4)).unwrap(), ParamUpdate::Model("dt", ParamValue::Scalar(1e-4)));
        assert_eq!(
            validate(&acc, "gravity", &RosValue::DoubleArray(vec![0.0, 0.0, 0.0])).unwrap(),
            ParamUpdate::Model("gravity", ParamValue::Vec3([0.0; 3]))
        );
        // Integers (as `-p image_rate:=5` gives) count as doubles for every rate.
        assert_eq!(validate(&acc, IMAGE_RATE, &RosValue::Integer(5)).unwrap(), ParamUpdate::ImageRate(5.0));
        assert_eq!(validate(&acc, PUBLISH_RATE, &RosValue::Integer(5)).unwrap(), ParamUpdate::PublishRate(5.0));
        for (name, v) in [
            ("dt", RosValue::Double(f64::NAN)),
            ("dt", RosValue::Double(-1.0)),
            ("dt", RosValue::String("x".into())),
            ("gravity", RosValue::DoubleArray(vec![0.0, 0.0])),
            ("gravity", RosValue::Double(1.0)),
            ("stiffness", RosValue::Double(1e9)), // unstable at the default dt
            (PUBLISH_RATE, RosValue::Double(0.0)),
            (PUBLISH_RATE, RosValue::Double(f64::INFINITY)),
            (REALTIME_FACTOR, RosValue::Double(-2.0)),
            (FRAME_ID, RosValue::String("".into())),
            (FRAME_ID, RosValue::String("a b".into())),
            (FIELDS, RosValue::String("speed,nope".into())),
            (BALL_RADIUS, RosValue::Integer(0)),
            (IMAGE_RATE, RosValue::Double(-1.0)),
            (IMAGE_RATE, RosValue::Double(f64::NAN)),
            (IMAGE_RATE, RosValue::String("5".into())),
            (QOS, RosValue::String("reliable".into())),
            ("bogus", RosValue::Double(1.0)),
        ] {
            let err = validate(&acc, name, &v).unwrap_err();
            assert!(err.contains(name), "{name}: {err}");
        }
        assert_eq!(*acc.lock().unwrap(), Preset::Default.params(), "validation changes nothing");
    }

    #[test]
    fn sim_params_message_covers_every_parameter() {
        let p = Preset::CudaSample.params();
        let m = super::super::msgs::SimParams::from(&p);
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
