//! `--ros-args --params-file FILE`, as rcl reads it and launch_ros writes it: a YAML mapping from
//! node names to `ros__parameters`. A node key is a fully qualified name (`/ns/node`), a name
//! without a leading slash (`node`, taken from the root: `/node`), or nested keys that join with `/`
//! (`ns: {node: {ros__parameters: ...}}`); `*` matches one name token and `**` any number, so
//! launch_ros's `/**` applies to every node. Names nested under `ros__parameters` join with `.`.
//! Entries for other nodes are skipped. Values keep their YAML type (an integer stays an integer,
//! as rcl keeps it; the parameters take it where they take a double).

use std::path::Path;

use ros2_client::ParameterValue as RosValue;
use serde_yaml_ng::Value;

/// Largest parameters file read, bytes: far above any real one, and a bound on a file that
/// never ends (`/dev/zero`).
pub const MAX_FILE_BYTES: u64 = 1 << 20;

/// Deepest nesting of mappings followed.
pub const MAX_DEPTH: usize = 32;

/// One parameter of the file for this node: its name, value, and where it came from.
#[derive(Clone, Debug, PartialEq)]
pub struct Entry {
    /// Parameter name (dotted when nested).
    pub name: String,
    /// Value.
    pub value: RosValue,
    /// `FILE: node key`, for errors.
    pub origin: String,
}

/// The parameters that `path` gives node `fq_name` (`/ns/node`), in file order.
pub fn read(path: &Path, fq_name: &str) -> Result<Vec<Entry>, String> {
    let text = crate::textfile::read_bounded(path, MAX_FILE_BYTES, MAX_DEPTH).map_err(|e| format!("--params-file {e}"))?;
    parse(&text, fq_name).map_err(|e| format!("--params-file {}: {e}", path.display()))
}

/// The parameters that the YAML `text` gives node `fq_name`.
pub fn parse(text: &str, fq_name: &str) -> Result<Vec<Entry>, String> {
    if crate::textfile::nesting(text) > MAX_DEPTH {
        return Err(format!("nested deeper than {MAX_DEPTH} levels"));
    }
    let doc: Value = serde_yaml_ng::from_str(text).map_err(|e| format!("not YAML: {e}"))?;
    let Value::Mapping(top) = doc else {
        return Err("expected a mapping of node names to ros__parameters".into());
    };
    let mut out = Vec::new();
    for (k, v) in &top {
        nodes(&key(k)?, v, fq_name, &mut out, 1)?;
    }
    Ok(out)
}

fn key(k: &Value) -> Result<String, String> {
    match k {
        Value::String(s) => Ok(s.clone()),
        other => Err(format!("a key must be a string, not {}", kind(other))),
    }
}

/// Walks the node keys down to `ros__parameters`.
fn nodes(path: &str, v: &Value, fq_name: &str, out: &mut Vec<Entry>, depth: usize) -> Result<(), String> {
    if depth > MAX_DEPTH {
        return Err(format!("'{path}': nested deeper than {MAX_DEPTH}"));
    }
    let Value::Mapping(m) = v else {
        return Err(format!("'{path}': expected a mapping (a node name, then ros__parameters)"));
    };
    for (k, v) in m {
        let k = key(k)?;
        if k == "ros__parameters" {
            if matches(path, fq_name) {
                params(path, "", v, out, depth + 1)?;
            }
        } else {
            nodes(&format!("{}/{k}", path.trim_end_matches('/')), v, fq_name, out, depth + 1)?;
        }
    }
    Ok(())
}

/// Collects `ros__parameters` (nested names joined with `.`).
fn params(node: &str, prefix: &str, v: &Value, out: &mut Vec<Entry>, depth: usize) -> Result<(), String> {
    if depth > MAX_DEPTH {
        return Err(format!("'{node}': parameters nested deeper than {MAX_DEPTH}"));
    }
    let Value::Mapping(m) = v else {
        return Err(format!("'{node}': ros__parameters must be a mapping of names to values"));
    };
    for (k, v) in m {
        let name = if prefix.is_empty() { key(k)? } else { format!("{prefix}.{}", key(k)?) };
        if let Value::Mapping(_) = v {
            params(node, &name, v, out, depth + 1)?;
            continue;
        }
        let value = value(v).map_err(|e| format!("'{node}' parameter '{}': {e}", crate::ros::params::short(&name)))?;
        out.push(Entry { name, value, origin: format!("node key '{node}'") });
    }
    Ok(())
}

/// A YAML value as a parameter value: scalars keep their type; a sequence is an array of one
/// type (integers among doubles count as doubles).
fn value(v: &Value) -> Result<RosValue, String> {
    match v {
        Value::Bool(b) => Ok(RosValue::Boolean(*b)),
        Value::Number(n) => match n.as_i64() {
            Some(i) => Ok(RosValue::Integer(i)),
            None => n.as_f64().map(RosValue::Double).ok_or_else(|| format!("the number {n} is out of range")),
        },
        Value::String(s) => Ok(RosValue::String(s.clone())),
        Value::Sequence(items) => {
            if items.iter().all(|x| matches!(x, Value::Bool(_))) && !items.is_empty() {
                Ok(RosValue::BooleanArray(items.iter().filter_map(Value::as_bool).collect()))
            } else if items.iter().all(|x| x.as_i64().is_some()) && !items.is_empty() {
                Ok(RosValue::IntegerArray(items.iter().filter_map(Value::as_i64).collect()))
            } else if items.iter().all(|x| x.as_f64().is_some()) {
                Ok(RosValue::DoubleArray(items.iter().filter_map(Value::as_f64).collect()))
            } else if items.iter().all(|x| x.is_string()) {
                Ok(RosValue::StringArray(items.iter().filter_map(|x| x.as_str().map(str::to_string)).collect()))
            } else {
                Err("an array must hold one type (bools, numbers or strings)".into())
            }
        }
        Value::Null => Err("no value (null)".into()),
        other => Err(format!("unsupported value ({})", kind(other))),
    }
}

/// What kind of YAML value `v` is, for an error (never the value itself: it can be megabytes).
fn kind(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a bool",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Sequence(_) => "a sequence",
        Value::Mapping(_) => "a mapping",
        Value::Tagged(_) => "a tagged value",
    }
}

/// Whether node key `pattern` (`/**`, `node`, `/ns/*/node`, ...) names node `fq_name`.
pub fn matches(pattern: &str, fq_name: &str) -> bool {
    let tokens = |s: &str| -> Vec<String> { s.split('/').filter(|t| !t.is_empty()).map(str::to_string).collect() };
    let (p, n) = (tokens(pattern), tokens(fq_name));
    fn go(p: &[String], n: &[String]) -> bool {
        match p.first().map(String::as_str) {
            None => n.is_empty(),
            Some("**") => (0..=n.len()).any(|k| go(&p[1..], &n[k..])),
            Some("*") => !n.is_empty() && go(&p[1..], &n[1..]),
            Some(t) => n.first().is_some_and(|x| x == t) && go(&p[1..], &n[1..]),
        }
    }
    go(&p, &n)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// What launch_ros's `Node(parameters=[{...}])` writes: `yaml.dump({'/**':
    /// {'ros__parameters': params}}, default_flow_style=False)`, keys sorted.
    const LAUNCH_ROS: &str = include_str!("../../../tests/fixtures/launch_ros_params.yaml");

    #[test]
    fn reads_the_file_launch_ros_writes() {
        let e = parse(LAUNCH_ROS, "/demo/sim").unwrap();
        let got: Vec<(&str, &RosValue)> = e.iter().map(|e| (e.name.as_str(), &e.value)).collect();
        assert_eq!(
            got,
            vec![
                ("ball_radius", &RosValue::Integer(4)),
                ("frame_id", &RosValue::String("map".into())),
                ("gravity", &RosValue::DoubleArray(vec![0.0, 0.0, -9.81])),
                ("publish_rate", &RosValue::Double(12.5)),
                ("use_sim_time", &RosValue::Boolean(true)),
            ]
        );
    }

    #[test]
    fn node_keys_select_the_node() {
        let text = "/**:\n  ros__parameters:\n    a: 1\nsim:\n  ros__parameters:\n    b: 2\n/demo/sim:\n  ros__parameters:\n    c: 3\n\
                    demo:\n  sim:\n    ros__parameters:\n      d: 4\n/other:\n  ros__parameters:\n    e: 5\n/*/sim:\n  ros__parameters:\n    f: 6\n";
        let names = |fq: &str| parse(text, fq).unwrap().into_iter().map(|e| e.name).collect::<Vec<_>>();
        assert_eq!(names("/demo/sim"), ["a", "c", "d", "f"]);
        assert_eq!(names("/sim"), ["a", "b"]);
        assert_eq!(names("/other"), ["a", "e"]);
        for (p, n, m) in [("/**", "/a/b/c", true), ("/**/c", "/c", true), ("/a/**", "/a", true), ("/*", "/a/b", false), ("x", "/x", true)] {
            assert_eq!(matches(p, n), m, "{p} {n}");
        }
    }

    #[test]
    fn nested_names_join_with_dots_and_bad_values_name_their_key() {
        let e = parse("/**:\n  ros__parameters:\n    cam:\n      lens:\n        fov: 40.0\n", "/n").unwrap();
        assert_eq!(e[0].name, "cam.lens.fov");
        for (text, needle) in [
            ("[1, 2]", "expected a mapping"),
            ("/**: 3", "expected a mapping"),
            ("/**:\n  ros__parameters: 3", "must be a mapping"),
            ("/**:\n  ros__parameters:\n    x: [1, a]", "parameter 'x': an array must hold one type"),
            ("/**:\n  ros__parameters:\n    x:", "parameter 'x': no value"),
            ("{{{", "not YAML"),
        ] {
            let err = parse(text, "/n").unwrap_err();
            assert!(err.contains(needle), "{text}: {err}");
        }
        let deep = format!("/**:\n  ros__parameters:\n{}", (0..40).map(|k| format!("{}k{k}:\n", "  ".repeat(k + 2))).collect::<String>());
        assert!(parse(&deep, "/n").unwrap_err().contains("deeper"));
        // Huge keys and tagged values are named by kind, never echoed.
        let big = "x".repeat(500_000);
        for text in
            [format!("/**:\n  ros__parameters:\n    ? [{big}]\n    : 1\n"), format!("/**:\n  ros__parameters:\n    x: !tag {big}\n")]
        {
            let err = parse(&text, "/n").unwrap_err();
            assert!(err.len() < 200, "{} bytes: {}", err.len(), &err[..100]);
        }
    }

    #[test]
    fn a_file_that_never_ends_is_refused_without_reading_it_all() {
        let err = read(Path::new("/dev/zero"), "/n").unwrap_err();
        assert!(err.contains("larger than") || err.contains("UTF-8") || err.contains("stream"), "{err}");
        assert!(read(Path::new("/nonexistent/p.yaml"), "/n").unwrap_err().contains("/nonexistent/p.yaml"));
    }
}
