/*!
The ROS command-line arguments after `--ros-args` (up to `--` or the end), as rclcpp reads them,
so that `ros2 run`/`launch_ros` can start the node: `-r`/`--remap` `from:=to` (topics, `__ns`,
`__node`; `node:from:=to` for this node only), `-p`/`--param` `name:=value`, `--params-file FILE`
(read by `ros::params::file`; several apply in order, `-p` after them), `--log-level LEVEL`.
`--enclave` is refused with the reason.
*/

use ros2_client::ParameterValue as RosValue;

use crate::params::short;

/// What `--ros-args` asked for.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RosArgs {
    /// `__ns:=`.
    pub namespace: Option<String>,
    /// `__node:=` (or `__name:=`).
    pub node_name: Option<String>,
    /// Topic remappings `(from, to)`, in order (the first match wins).
    pub remaps: Vec<(String, String)>,
    /// `-p name:=value`, in order.
    pub params: Vec<(String, RosValue)>,
    /// `--params-file FILE`, in order.
    pub params_files: Vec<std::path::PathBuf>,
    /// `--log-level`.
    pub log_level: Option<String>,
}

/// A `--ros-args` part of the command line that was refused (what it echoes is shortened).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum RosArgsError {
    /// A flag at the end without its value.
    #[error("--ros-args: {0} needs a value")]
    NeedsValue(String),
    /// `-p` without `:=`.
    #[error("--ros-args -p '{0}': expected name:=value")]
    Param(String),
    /// `-r` without `:=`.
    #[error("--ros-args -r '{0}': expected from:=to")]
    Remap(String),
    /// `-r` with an empty side.
    #[error("--ros-args -r '{0}': empty name")]
    EmptyName(String),
    /// `--enclave`.
    #[error("--ros-args --enclave: security enclaves are not supported")]
    Enclave,
    /// Any other flag.
    #[error("--ros-args: unknown argument '{0}'")]
    Unknown(String),
    /// `--log-level NAME:=LEVEL`.
    #[error("--ros-args --log-level '{0}': per-logger levels are not supported")]
    PerLogger(String),
    /// A level rcl does not know.
    #[error("--ros-args --log-level '{0}': expected debug, info, warn, error or fatal")]
    LogLevel(String),
}

/// Splits the command line into the program's own arguments and the ROS ones.
pub fn split(args: impl IntoIterator<Item = String>) -> Result<(Vec<String>, RosArgs), RosArgsError> {
    let (mut own, mut ros, mut ros_args) = (Vec::new(), Vec::new(), false);
    for a in args {
        match a.as_str() {
            "--ros-args" => ros_args = true,
            "--" if ros_args => ros_args = false,
            _ if ros_args => ros.push(a),
            _ => own.push(a),
        }
    }
    let mut out = RosArgs::default();
    let mut it = ros.into_iter();
    while let Some(flag) = it.next() {
        let mut value = || it.next().ok_or_else(|| RosArgsError::NeedsValue(short(&flag)));
        match flag.as_str() {
            "-r" | "--remap" => remap(&mut out, &value()?)?,
            "-p" | "--param" => {
                let v = value()?;
                let (name, val) = v.split_once(":=").ok_or_else(|| RosArgsError::Param(short(&v)))?;
                out.params.push((name.to_string(), parse_value(val)));
            }
            "--log-level" => out.log_level = Some(log_level(&value()?)?),
            "--params-file" => out.params_files.push(value()?.into()),
            "-e" | "--enclave" => return Err(RosArgsError::Enclave),
            other => return Err(RosArgsError::Unknown(short(other))),
        }
    }
    Ok((own, out))
}

/// `--log-level LEVEL` as rcl takes it (`debug`, `info`, `warn`, `error`, `fatal`, any case),
/// as the filter of the log (`fatal` is `error` there). rcl's `NAME:=LEVEL` for one logger is
/// refused with the reason rather than taken for a level.
pub fn log_level(text: &str) -> Result<String, RosArgsError> {
    match text.to_ascii_lowercase().as_str() {
        l @ ("debug" | "info" | "warn" | "error") => Ok(l.to_string()),
        "warning" => Ok("warn".into()),
        "fatal" => Ok("error".into()),
        _ if text.contains(":=") => Err(RosArgsError::PerLogger(short(text))),
        _ => Err(RosArgsError::LogLevel(short(text))),
    }
}

fn remap(out: &mut RosArgs, rule: &str) -> Result<(), RosArgsError> {
    let (from, to) = rule.split_once(":=").ok_or_else(|| RosArgsError::Remap(short(rule)))?;
    // `node:from:=to` applies to node `node` only ([`RosArgs::remap_topic`] checks it).
    let name = from.split_once(':').map_or(from, |(_, f)| f);
    if name.is_empty() || to.is_empty() {
        return Err(RosArgsError::EmptyName(short(rule)));
    }
    match from {
        "__ns" => out.namespace = Some(if to.starts_with('/') { to.to_string() } else { format!("/{to}") }),
        "__node" | "__name" => out.node_name = Some(to.to_string()),
        _ => out.remaps.push((from.to_string(), to.to_string())),
    }
    Ok(())
}

/// A parameter value as `ros2 run ... -p` writes it (YAML scalars and flat lists).
fn parse_value(s: &str) -> RosValue {
    let s = s.trim();
    if let Some(inner) = s.strip_prefix('[').and_then(|r| r.strip_suffix(']')) {
        let items: Vec<&str> = inner.split(',').map(str::trim).filter(|x| !x.is_empty()).collect();
        if let Ok(v) = items.iter().map(|x| x.parse::<f64>()).collect::<Result<Vec<_>, _>>() {
            return RosValue::DoubleArray(v);
        }
        return RosValue::StringArray(items.iter().map(|x| x.trim_matches(['"', '\'']).to_string()).collect());
    }
    match s {
        "true" | "True" => return RosValue::Boolean(true),
        "false" | "False" => return RosValue::Boolean(false),
        _ => {}
    }
    if let Ok(i) = s.parse::<i64>() {
        return RosValue::Integer(i);
    }
    if let Ok(f) = s.parse::<f64>() {
        return RosValue::Double(f);
    }
    RosValue::String(s.trim_matches(['"', '\'']).to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(s: &str) -> Vec<String> {
        s.split_whitespace().map(String::from).collect()
    }

    #[test]
    fn splits_and_parses_what_launch_ros_passes() {
        let (own, r) = split(args(
            "particle_sim run --particles 10 --ros-args -r __node:=sim -r __ns:=demo -r particles:=/cloud \
             -p publish_rate:=10 -p gravity:=[0,0,-9.81] -p qos:=reliable --params-file /tmp/a.yaml --log-level debug \
             --params-file b.yaml -- --fields rgb",
        ))
        .unwrap();
        assert_eq!(own, args("particle_sim run --particles 10 --fields rgb"));
        assert_eq!((r.node_name.as_deref(), r.namespace.as_deref()), (Some("sim"), Some("/demo")));
        assert_eq!(r.remaps, vec![("particles".to_string(), "/cloud".to_string())]);
        assert_eq!(r.params[0], ("publish_rate".into(), RosValue::Integer(10)));
        assert_eq!(r.params[1], ("gravity".into(), RosValue::DoubleArray(vec![0.0, 0.0, -9.81])));
        assert_eq!(r.params[2], ("qos".into(), RosValue::String("reliable".into())));
        assert_eq!(r.log_level.as_deref(), Some("debug"));
        assert_eq!(log_level("FATAL").unwrap(), "error");
        assert_eq!(r.params_files, vec![std::path::PathBuf::from("/tmp/a.yaml"), "b.yaml".into()]);
    }

    #[test]
    fn remaps_resolve_like_rclcpp() {
        let (_, r) = split(args("x --ros-args -r particles:=cloud -r other:stats:=/s -r sim:collider/pose:=~/pose")).unwrap();
        use crate::ros::wire::names::remap;
        assert_eq!(remap(&r.remaps, "/demo", "sim", "/demo/particles"), "/demo/cloud");
        assert_eq!(remap(&r.remaps, "/demo", "sim", "/demo/stats"), "/demo/stats", "rule for another node");
        assert_eq!(remap(&r.remaps, "/demo", "sim", "/demo/collider/pose"), "/demo/sim/pose");
        assert_eq!(remap(&r.remaps, "/", "sim", "/particles"), "/cloud");
    }

    #[test]
    fn bad_ros_args_are_refused_with_the_reason() {
        use RosArgsError as E;
        for (a, want) in [
            ("x --ros-args -r particles", E::Remap("particles".into())),
            ("x --ros-args -p dt", E::Param("dt".into())),
            ("x --ros-args -p", E::NeedsValue("-p".into())),
            ("x --ros-args --params-file", E::NeedsValue("--params-file".into())),
            ("x --ros-args --enclave e", E::Enclave),
            ("x --ros-args --bogus", E::Unknown("--bogus".into())),
            ("x --ros-args -r :=b", E::EmptyName(":=b".into())),
            ("x --ros-args --log-level bogus", E::LogLevel("bogus".into())),
            ("x --ros-args --log-level rcl:=debug", E::PerLogger("rcl:=debug".into())),
        ] {
            assert_eq!(split(args(a)).unwrap_err(), want, "{a}");
        }
    }
}
