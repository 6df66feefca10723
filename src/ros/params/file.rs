//! `--ros-args --params-file FILE`, as rcl reads it and launch_ros writes it: a YAML mapping from
//! node names to `ros__parameters`. A node key is a fully qualified name (`/ns/node`), a name
//! without a leading slash (`node`, taken from the root: `/node`), or nested keys that join with `/`
//! (`ns: {node: {ros__parameters: ...}}`); `*` matches one name token and `**` any number, so
//! launch_ros's `/**` applies to every node. Names nested under `ros__parameters` join with `.`.
//! Entries for other nodes are skipped. Values keep their YAML type (an integer stays an integer,
//! as rcl keeps it; the parameters take it where they take a double).

use std::path::Path;

use ros2_client::ParameterValue as RosValue;

use crate::params::short;
use crate::textfile::{read_bounded, Access, TextFileError};
use crate::yaml::{Limits, Mark, Node, Value, YamlError};

/// Largest parameters file read, bytes: far above any real one, and a bound on a file that
/// never ends.
pub const MAX_FILE_BYTES: u64 = 1 << 20;

/// Deepest nesting of mappings followed.
pub const MAX_DEPTH: usize = 32;

/// Bounds of a parameters file's YAML.
const LIMITS: Limits = Limits { depth: MAX_DEPTH, nodes: 100_000 };

/// One parameter of the file for this node: its name, value, and where it came from.
#[derive(Clone, Debug, PartialEq)]
pub struct Entry {
    /// Parameter name (dotted when nested).
    pub name: String,
    /// Value.
    pub value: RosValue,
    /// The node key it came under, and where.
    pub origin: String,
}

/// Why a parameters file was refused: where and what, never its text (but the node keys and
/// parameter names, which say where).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ParamsFileError {
    /// It could not be read.
    #[error("--params-file {0}")]
    File(TextFileError),
    /// Not YAML, or beyond the reader's bounds.
    #[error("--params-file {file}: {why}")]
    Yaml {
        /// The file.
        file: String,
        /// Where and why.
        why: YamlError,
    },
    /// Not laid out as rcl reads it.
    #[error("--params-file {file}: {at}: {what}")]
    Layout {
        /// The file.
        file: String,
        /// Where.
        at: Mark,
        /// What is wrong.
        what: Layout,
    },
}

// (Not `#[from]`: the message holds the file's error already; a source would print it twice.)
impl From<TextFileError> for ParamsFileError {
    fn from(e: TextFileError) -> Self {
        Self::File(e)
    }
}

/// What is wrong with a parameters file's layout.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum Layout {
    /// The top is not a mapping of node names.
    #[error("expected a mapping of node names to ros__parameters")]
    NotNodes,
    /// A key that is not a string.
    #[error("a key must be a string, not {0}")]
    Key(&'static str),
    /// A node key whose value is not a mapping.
    #[error("'{0}': expected a mapping (a node name, then ros__parameters)")]
    NodeValue(String),
    /// `ros__parameters` that is not a mapping.
    #[error("'{0}': ros__parameters must be a mapping of names to values")]
    Parameters(String),
    /// A parameter value rcl does not take.
    #[error("'{node}' parameter '{name}': {why}")]
    Value {
        /// The node key.
        node: String,
        /// The parameter.
        name: String,
        /// Why.
        why: &'static str,
    },
}

/// The parameters that `path` gives node `fq_name` (`/ns/node`), in file order.
pub fn read(path: &Path, fq_name: &str) -> Result<Vec<Entry>, ParamsFileError> {
    let text = read_bounded(path, MAX_FILE_BYTES, &Access::anywhere())?;
    parse(&text, &path.display().to_string(), fq_name)
}

/// The parameters that the YAML `text` (of file `file`) gives node `fq_name`.
pub fn parse(text: &str, file: &str, fq_name: &str) -> Result<Vec<Entry>, ParamsFileError> {
    let file = crate::registry::short_path(Path::new(file));
    let doc = crate::yaml::parse(text, LIMITS).map_err(|why| ParamsFileError::Yaml { file: file.clone(), why })?;
    let layout = |(at, what): (Mark, Layout)| ParamsFileError::Layout { file: file.clone(), at, what };
    let top = doc.as_map().ok_or((doc.at, Layout::NotNodes)).map_err(layout)?;
    let mut out = Vec::new();
    for (k, v) in top {
        let key = key(k).map_err(layout)?;
        nodes(&key, v, fq_name, &mut out).map_err(layout)?;
    }
    Ok(out)
}

fn key(k: &Node) -> Result<String, (Mark, Layout)> {
    k.as_str().map(str::to_string).ok_or((k.at, Layout::Key(k.kind())))
}

/// Walks the node keys down to `ros__parameters`.
fn nodes(path: &str, v: &Node, fq_name: &str, out: &mut Vec<Entry>) -> Result<(), (Mark, Layout)> {
    let m = v.as_map().ok_or((v.at, Layout::NodeValue(short(path))))?;
    for (k, v) in m {
        let k = key(k)?;
        if k == "ros__parameters" {
            if matches(path, fq_name) {
                params(path, "", v, out)?;
            }
        } else {
            nodes(&format!("{}/{k}", path.trim_end_matches('/')), v, fq_name, out)?;
        }
    }
    Ok(())
}

/// Collects `ros__parameters` (nested names joined with `.`).
fn params(node: &str, prefix: &str, v: &Node, out: &mut Vec<Entry>) -> Result<(), (Mark, Layout)> {
    let m = v.as_map().ok_or((v.at, Layout::Parameters(short(node))))?;
    for (k, v) in m {
        let name = if prefix.is_empty() { key(k)? } else { format!("{prefix}.{}", key(k)?) };
        if v.as_map().is_some() {
            params(node, &name, v, out)?;
            continue;
        }
        let value = value(v).map_err(|why| (v.at, Layout::Value { node: short(node), name: short(&name), why }))?;
        out.push(Entry { name, value, origin: format!("node key '{}' ({})", short(node), v.at) });
    }
    Ok(())
}

/// rcl's words for true and false in a plain scalar (YAML 1.1's, which its libyaml reader keeps).
fn rcl_bool(text: &str) -> Option<bool> {
    match text {
        "y" | "Y" | "yes" | "Yes" | "YES" | "on" | "On" | "ON" => Some(true),
        "n" | "N" | "no" | "No" | "NO" | "off" | "Off" | "OFF" => Some(false),
        _ => None,
    }
}

/// A YAML value as a parameter value, as rcl reads it: scalars keep their type; a sequence is an
/// array of one type (integers among doubles count as doubles).
fn value(v: &Node) -> Result<RosValue, &'static str> {
    let scalar = |n: &Node| match &n.value {
        Value::Bool(b) => Some(RosValue::Boolean(*b)),
        Value::Str { text, plain: true } if rcl_bool(text).is_some() => rcl_bool(text).map(RosValue::Boolean),
        Value::Int(i) => Some(RosValue::Integer(*i)),
        Value::Float(x) => Some(RosValue::Double(*x)),
        Value::Str { text, .. } => Some(RosValue::String(text.clone())),
        _ => None,
    };
    match &v.value {
        Value::Null => Err("no value (null)"),
        Value::Seq(items) => array(items.iter().map(scalar).collect::<Option<Vec<_>>>().ok_or("an array of arrays or mappings")?),
        _ => scalar(v).ok_or("unsupported value"),
    }
}

/// An array of one type: bools, integers, doubles (integers among them taken as doubles) or
/// strings; an empty one is an empty double array.
fn array(items: Vec<RosValue>) -> Result<RosValue, &'static str> {
    use RosValue as R;
    let all = |f: fn(&R) -> bool| items.iter().all(f);
    if items.is_empty() {
        return Ok(R::DoubleArray(Vec::new()));
    }
    if all(|x| matches!(x, R::Boolean(_))) {
        return Ok(R::BooleanArray(items.iter().filter_map(|x| if let R::Boolean(b) = x { Some(*b) } else { None }).collect()));
    }
    if all(|x| matches!(x, R::Integer(_))) {
        return Ok(R::IntegerArray(items.iter().filter_map(|x| if let R::Integer(i) = x { Some(*i) } else { None }).collect()));
    }
    if all(|x| matches!(x, R::Integer(_) | R::Double(_))) {
        let d = |x: &R| match x {
            R::Integer(i) => Some(*i as f64),
            R::Double(d) => Some(*d),
            _ => None,
        };
        return Ok(R::DoubleArray(items.iter().filter_map(d).collect()));
    }
    if all(|x| matches!(x, R::String(_))) {
        return Ok(R::StringArray(items.iter().filter_map(|x| if let R::String(s) = x { Some(s.clone()) } else { None }).collect()));
    }
    Err("an array must hold one type (bools, numbers or strings)")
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
        let e = parse(LAUNCH_ROS, "launch.yaml", "/demo/sim").unwrap();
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
        let names = |fq: &str| parse(text, "f", fq).unwrap().into_iter().map(|e| e.name).collect::<Vec<_>>();
        assert_eq!(names("/demo/sim"), ["a", "c", "d", "f"]);
        assert_eq!(names("/sim"), ["a", "b"]);
        assert_eq!(names("/other"), ["a", "e"]);
        for (p, n, m) in [("/**", "/a/b/c", true), ("/**/c", "/c", true), ("/a/**", "/a", true), ("/*", "/a/b", false), ("x", "/x", true)] {
            assert_eq!(matches(p, n), m, "{p} {n}");
        }
    }

    #[test]
    fn nested_names_join_with_dots_and_bad_values_say_where() {
        let e = parse("/**:\n  ros__parameters:\n    cam:\n      lens:\n        fov: 40.0\n", "f", "/n").unwrap();
        assert_eq!(e[0].name, "cam.lens.fov");
        let layout = |text: &str| match parse(text, "f", "/n").unwrap_err() {
            ParamsFileError::Layout { what, at, .. } => (what, at.line),
            other => panic!("{text}: {other}"),
        };
        assert_eq!(layout("[1, 2]"), (Layout::NotNodes, 1));
        assert_eq!(layout("/**: 3"), (Layout::NodeValue("/**".into()), 1));
        assert_eq!(layout("/**:\n  ros__parameters: 3"), (Layout::Parameters("/**".into()), 2));
        let why = |w| Layout::Value { node: "/**".into(), name: "x".into(), why: w };
        assert_eq!(layout("/**:\n  ros__parameters:\n    x: [1, a]"), (why("an array must hold one type (bools, numbers or strings)"), 3));
        assert_eq!(layout("/**:\n  ros__parameters:\n    x:"), (why("no value (null)"), 3));
        assert!(matches!(parse("{{{", "f", "/n"), Err(ParamsFileError::Yaml { .. })));
        let deep = format!("/**:\n  ros__parameters:\n{}", (0..40).map(|k| format!("{}k{k}:\n", "  ".repeat(k + 2))).collect::<String>());
        assert!(matches!(parse(&deep, "f", "/n"), Err(ParamsFileError::Yaml { why: YamlError::TooDeep { .. }, .. })));
        // Huge keys and tagged values are never echoed.
        let big = "x".repeat(500_000);
        for text in
            [format!("/**:\n  ros__parameters:\n    ? [{big}]\n    : 1\n"), format!("/**:\n  ros__parameters:\n    x: !tag {big}\n")]
        {
            let err = parse(&text, "f", "/n").unwrap_err().to_string();
            assert!(err.len() < 200, "{} bytes: {}", err.len(), &err[..100]);
        }
        // rcl's yes/on are booleans, quoted they are strings.
        let e = parse("/**:\n  ros__parameters:\n    a: yes\n    b: 'on'\n", "f", "/n").unwrap();
        assert_eq!((e[0].value.clone(), e[1].value.clone()), (RosValue::Boolean(true), RosValue::String("on".into())));
    }

    #[test]
    fn a_file_that_never_ends_or_blocks_is_refused_without_reading_it() {
        assert!(matches!(read(Path::new("/dev/zero"), "/n"), Err(ParamsFileError::File(TextFileError::NotAFile { .. }))));
        assert!(read(Path::new("/nonexistent/p.yaml"), "/n").unwrap_err().to_string().contains("/nonexistent/p.yaml"));
        let dir = tempfile::tempdir().unwrap();
        let fifo = dir.path().join("fifo");
        assert!(std::process::Command::new("mkfifo").arg(&fifo).status().unwrap().success());
        assert!(matches!(read(&fifo, "/n"), Err(ParamsFileError::File(TextFileError::NotAFile { .. }))));
    }
}
