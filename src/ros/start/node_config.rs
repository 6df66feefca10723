/*!
[`NodeConfig`]: everything the node starts with, validated before anything is opened. The front
end fills it (scene, the settings given on the command line, names, camera); `--ros-args` then
apply on top (`__ns`, `__node`; each `--params-file` in order, then each `-p`, as rcl orders
them), through the same checks as the parameter services. An unknown parameter or a bad value
is refused at start, naming the file, the key and the reason.
*/

use std::path::Path;

use ros2_client::ParameterValue as RosValue;

use crate::render::CameraView;
use crate::robot::mesh::MeshResolver;
use crate::ros::params::settings::{self, NodeSettings};
use crate::ros::params::{self, file as params_file, SetError};
use crate::ros::start::ros_args::RosArgs;
use crate::ros::NodeError;
use crate::sim::SceneConfig;

/// A validated node configuration.
#[derive(Clone, Debug)]
pub struct NodeConfig {
    /// The scene (model parameters after every `-p`).
    pub scene: SceneConfig,
    /// The node settings after the command line and every `-p`.
    pub settings: NodeSettings,
    /// Namespace (`/` or `/a/b`).
    pub namespace: String,
    /// Node name.
    pub node_name: String,
    /// Stop after this many seconds (0: run until SIGINT/SIGTERM).
    pub duration: f64,
    /// The camera of the `image` topic, and whether it colours by speed.
    pub camera: CameraView,
    /// The rest of `--ros-args` (remappings).
    pub ros: RosArgs,
    /// The DDS domain (`ROS_DOMAIN_ID`), checked here so a bad one is refused before the
    /// simulation is allocated.
    pub domain_id: u16,
    /// Where a `collider_spheres` set over the network may read files.
    pub sphere_access: crate::textfile::Access,
    /// Where a robot description's meshes are found, and may be read once the node runs.
    pub meshes: MeshResolver,
}

impl NodeConfig {
    /// Applies the settings given as command-line text (`(name, text)`), then `ros`'s names
    /// and `-p` values, each checked; the first bad one is the error, naming it. A sphere file
    /// named at start is read here (the operator's own command line: from anywhere).
    pub fn new(
        mut scene: SceneConfig,
        given: &[(&'static str, String)],
        namespace: String,
        node_name: String,
        duration: f64,
        camera: CameraView,
        ros: RosArgs,
    ) -> Result<Self, NodeError> {
        let mut s = NodeSettings::default();
        for (name, text) in given {
            let row = settings::setting(name).ok_or_else(|| setting_error("the command line", SetError::Unknown(name.to_string())))?;
            let flag = |e: SetError| setting_error(&format!("--{}", row.flag()), e);
            s.set(name, row.parse_text(text).map_err(|e| flag(e.into()))?, true).map_err(flag)?;
        }
        let namespace = ros.namespace.clone().unwrap_or(namespace);
        let node_name = ros.node_name.clone().unwrap_or(node_name);
        let fq = format!("{}/{node_name}", namespace.trim_end_matches('/'));
        // Each file's entries alone first, so an error names its file and key; then everything
        // (the command line's, the files in order, then -p) as one set.
        let mut all: Vec<(String, RosValue)> = Vec::new();
        for path in &ros.params_files {
            for e in params_file::read(path, &fq)? {
                let origin = format!("--params-file {}: {}", crate::registry::short_path(path), e.origin);
                params::parse(&e.name, &e.value).map_err(|why| setting_error(&origin, why))?;
                all.push((e.name, e.value));
            }
        }
        for (name, v) in &ros.params {
            params::parse(name, v).map_err(|why| setting_error("--ros-args -p", why))?;
            all.push((name.clone(), v.clone()));
        }
        let given = |all: &[(String, RosValue)], name: &str| all.iter().any(|(n, _)| n == name);
        if !given(&all, "collider_spheres") && !s.collider_spheres.path.is_empty() {
            // The command line's `--collider-spheres`: its file, read as the set's would be.
            all.push(("collider_spheres".into(), RosValue::String(s.collider_spheres.path.clone())));
        }
        let file = params::after(&all, &s).robot_description_file;
        if !given(&all, "robot_description") && !file.is_empty() {
            all.push(("robot_description".into(), RosValue::String(read_description(&file)?)));
        } else if !given(&all, "robot_description") && !s.robot_description.text.is_empty() {
            all.push(("robot_description".into(), RosValue::String(s.robot_description.text.to_string())));
        }
        let env = |k: &str| std::env::var(k).unwrap_or_default();
        let (prefixes, package_path) = (env("AMENT_PREFIX_PATH"), env("ROS_PACKAGE_PATH"));
        let base = Path::new(&file).parent().filter(|_| !file.is_empty());
        // At start the operator's own files, read from wherever they are; later sets only where allowed.
        let anywhere = MeshResolver::from_paths(&prefixes, &package_path, base, &[], false);
        let loaded = read_at_start(&params::to_read(&all, &s), &anywhere)?;
        let from = if all.is_empty() { "the command line" } else { "--ros-args" };
        let (p, s, _) = params::validate(&scene.params, &s, &all, true, &loaded).map_err(|e| setting_error(from, e))?;
        scene.params = p;
        if !(duration >= 0.0 && duration.is_finite()) {
            return Err(NodeError::Duration(duration));
        }
        let domain_id = crate::ros::start::participant::domain_id()?;
        let sphere_access = params::loader::access(&s.collider_spheres.path, &prefixes, &s.sphere_file_dirs);
        let meshes = MeshResolver::from_paths(&prefixes, &package_path, base, &s.sphere_file_dirs, true);
        Ok(Self { scene, settings: s, namespace, node_name, duration, camera, ros, domain_id, sphere_access, meshes })
    }
}

fn setting_error(origin: &str, why: SetError) -> NodeError {
    NodeError::Setting { origin: origin.to_string(), why }
}

/// What the start-up set reads (the operator's files: from wherever they are), done before
/// the node starts.
fn read_at_start(jobs: &[params::loader::Job], meshes: &MeshResolver) -> Result<params::Loaded, NodeError> {
    let read = |j: &params::loader::Job| params::loader::run(j, &crate::textfile::Access::anywhere(), meshes).map(|set| (j.clone(), set));
    let loaded = jobs.iter().map(read).collect::<Result<_, _>>().map_err(|e| setting_error("at start", e))?;
    Ok(params::Loaded(loaded))
}

/// The URDF file `robot_description_file` names.
fn read_description(path: &str) -> Result<String, NodeError> {
    let max = crate::robot::MAX_DESCRIPTION_BYTES as u64;
    crate::textfile::read_bounded(Path::new(path), max, &crate::textfile::Access::anywhere())
        .map_err(|e| setting_error("robot_description_file", SetError::from(crate::robot::RobotError::File(e))))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Preset;
    use crate::sim::{EngineOptions, GridOptions};
    use settings::CloudQos;

    fn scene() -> SceneConfig {
        SceneConfig {
            params: Preset::Default.params(),
            particles: 64,
            particles_given: true,
            engine: EngineOptions::default(),
            grid: GridOptions::default(),
            seed: 1,
        }
    }

    fn config(given: &[(&'static str, &str)], ros: RosArgs) -> Result<NodeConfig, NodeError> {
        let given: Vec<(&'static str, String)> = given.iter().map(|(n, t)| (*n, t.to_string())).collect();
        let camera = crate::render::Camera::default_for(&Preset::Default.params(), 16, 16);
        let view = CameraView { camera, coloring: crate::render::Coloring::BySpeed };
        NodeConfig::new(scene(), &given, "/".into(), "particle_sim".into(), 0.0, view, ros)
    }

    #[test]
    fn ros_args_apply_over_the_command_line_through_the_same_checks() {
        let ros = RosArgs {
            namespace: Some("/demo".into()),
            node_name: Some("sim1".into()),
            params: vec![
                ("publish_rate".into(), RosValue::Integer(10)),
                ("qos".into(), RosValue::String("sensor".into())),
                ("gravity".into(), RosValue::DoubleArray(vec![0.0, 0.0, 0.0])),
            ],
            ..RosArgs::default()
        };
        let c = config(&[("publish_rate", "5")], ros).unwrap();
        assert_eq!((c.settings.publish_rate, c.settings.qos), (10.0, CloudQos::Sensor));
        assert_eq!(c.scene.params.gravity, glam::Vec3::ZERO);
        assert_eq!((c.namespace.as_str(), c.node_name.as_str()), ("/demo", "sim1"));
        assert_eq!(config(&[("publish_rate", "5")], RosArgs::default()).unwrap().settings.publish_rate, 5.0);
    }

    #[test]
    fn a_bad_setting_is_refused_naming_where_it_came_from() {
        let origin_and_name = |e: NodeError| match e {
            NodeError::Setting { origin, why } => (origin, why.name().map(str::to_string)),
            other => panic!("{other}"),
        };
        let e = config(&[("publish_rate", "0")], RosArgs::default()).unwrap_err();
        assert_eq!(origin_and_name(e), ("--publish-rate".into(), Some("publish_rate".into())));
        let e = config(&[("publish_rate", "fast")], RosArgs::default()).unwrap_err();
        assert_eq!(origin_and_name(e), ("--publish-rate".into(), Some("publish_rate".into())));
        let ros = RosArgs { params: vec![("bogus".into(), RosValue::Double(1.0))], ..RosArgs::default() };
        assert_eq!(origin_and_name(config(&[], ros).unwrap_err()), ("--ros-args -p".into(), Some("bogus".into())));
        let ros = RosArgs { params: vec![("dt".into(), RosValue::Double(-1.0))], ..RosArgs::default() };
        assert_eq!(origin_and_name(config(&[], ros).unwrap_err()), ("--ros-args -p".into(), Some("dt".into())));
    }
}
