/*!
The node's own settings (cloud rate, realtime factor, QoS, frame, ...): each one row of the
table below, made by the core's [`particle_sim_core::parameter_table!`] as the model's parameters are (its
typed field, default, [`Kind`] and range, unit, description, read-only or live), from which
[`NodeSettings`] (the typed values) and [`SETTINGS`] (the rows, the same [`Spec`] as the model's)
come. The command line (`--publish-rate`), `--ros-args -p`, the parameter declarations,
`describe_parameters` and every validation read that row. Adding a setting is one row here,
plus the code that uses its value.
*/

use crate::pointcloud::CloudFields;
use crate::registry::{put_text, Field, Kind, Spec, Table, TextError, Value, MAX_TEXT};
use crate::ros::params::checks::{
    check_camera_frame, check_collider_frames, check_description, check_dirs, check_fields, check_frame_id, check_optional_topic,
    check_path, check_pose_topics, check_radii, MAX_SINGLE_SPHERES,
};
use crate::ros::params::error::{Relation, SetError};
pub use crate::ros::wire::qos::CloudQos;
use crate::scene::MAX_BALL_RADIUS;
use crate::sphere_set::SphereSet;

const fn rate(off: bool) -> Kind {
    Kind::Rate { off }
}

particle_sim_core::parameter_table! {
    /// The value of every node setting, typed; each checked by its row.
    #[derive(Clone, Debug, PartialEq)]
    pub struct NodeSettings;
    rows SETTINGS;
    /// Cloud publish rate, Hz.
    publish_rate: f64 = [30.0], rate(false), "Hz", "rate of the particles cloud", false;
    /// Simulated seconds per wall-clock second.
    realtime_factor: f64 = [1.0], Kind::Double { min: 0.0, max: 1.0e5, open_min: true }, "", "simulated seconds per wall-clock second", false;
    /// QoS of the cloud. Reliable: every common subscriber profile matches it (rclpy's default,
    /// the sensor-data profile, RViz's PointCloud2 default); best effort would match the sensor
    /// profile only.
    qos: CloudQos = [CloudQos::Reliable], Kind::Text { check: check_qos, what: "sensor or reliable", max: MAX_TEXT }, "",
        "QoS of the cloud: reliable (keep last 10; every subscriber profile matches) or sensor (best effort, keep last 5)", true;
    /// Frame of the cloud.
    frame_id: String = ["world".into()], Kind::Text { check: check_frame_id, what: "1-256 characters of letters, digits, _ / - .", max: MAX_TEXT }, "", "frame_id of the cloud", false;
    /// Optional cloud fields.
    fields: CloudFields = [CloudFields::default()], Kind::Text { check: check_fields, what: "any of speed, rgb, velocity, spin, radius, comma-separated ('': none)", max: MAX_TEXT }, "",
        "extra cloud fields after x y z: speed (|v|), rgb (colour by speed), velocity (vx vy vz), spin (wx wy wz, rad/s), radius (m)", false;
    /// Radius of the drop_ball ball, particles.
    ball_radius: u32 = [10], Kind::Integer { min: 1, max: MAX_BALL_RADIUS as i64 }, "particles", "radius of the drop_ball ball", false;
    /// Rate of the camera's topics, Hz (0: off).
    image_rate: f64 = [0.0], rate(true), "Hz",
        "rate of the camera: color/image, depth/image (32FC1, m) and their camera_info (image, camera_info: the colour's aliases), 0: off", false;
    /// The camera's image width, pixels.
    image_width: u32 = [960], Kind::Integer { min: 1, max: 8192 }, "pixels", "width of the camera's images", false;
    /// The camera's image height, pixels.
    image_height: u32 = [540], Kind::Integer { min: 1, max: 8192 }, "pixels", "height of the camera's images", false;
    /// The camera's vertical field of view, degrees.
    image_fov: f64 = [45.0], Kind::Double { min: 1.0, max: 170.0, open_min: false }, "degrees",
        "vertical field of view of the camera (square pixels: K's fx = fy from it)", false;
    /// Rate of the camera's registered cloud, Hz (0: off; with or without the images).
    depth_points_rate: f64 = [0.0], rate(true), "Hz",
        "rate of depth/points (organised PointCloud2 of x y z rgb in the camera's optical frame, NaN where no depth; the camera draws for it with or without image_rate), 0: off", false;
    /// The camera's optical frame on TF (REP 103: z forward, x right, y down).
    camera_frame: String = [String::new()], Kind::Text { check: check_camera_frame, what: "'' or a frame id of 1-256 letters, digits, _ / - .", max: MAX_TEXT }, "",
        "TF frame of the camera (an optical frame: z forward, x right, y down), looked up at the state's time; '': the fixed particle_sim_camera", false;
    /// Stamp with the simulation time (ROS's standard parameter; ros2-client declares it too).
    use_sim_time: bool = [false], Kind::Bool, "", "use the simulation time for stamps, as every ROS node's use_sim_time", false;
    /// TF frames that each carry a collider sphere (comma-separated, or a list in a params file).
    collider_frames: Vec<String> = [Vec::new()], Kind::Text { check: check_collider_frames, what: "up to 16 frame ids, comma-separated", max: MAX_TEXT }, "",
        "TF frames that each carry a collider sphere at their origin, looked up in the cloud's frame at the state's time", false;
    /// geometry_msgs/PoseStamped topics that each carry a collider sphere.
    collider_pose_topics: Vec<String> = [Vec::new()], Kind::Text { check: check_pose_topics, what: "up to 16 topic names, comma-separated", max: MAX_TEXT }, "",
        "geometry_msgs/PoseStamped topics that each carry a collider sphere (after the collider_frames ones; a pose in another frame is moved into the cloud's through TF)", true;
    /// Radii of those spheres, m (one for all, or one per sphere).
    collider_radii: Vec<f32> = [vec![0.05]], Kind::Text { check: check_radii, what: "radii in [0, 1000] m, comma-separated: one for every frame, or one each", max: MAX_TEXT }, "m",
        "radii of the collider_frames spheres", false;
    /// A robot's links as sphere sets: a cuRobo `collision_spheres` file (its path, and the
    /// set read from it, once, before the setting takes it).
    collider_spheres: SphereFile = [SphereFile::default()], Kind::Text { check: check_path, what: "the path of a cuRobo collision_spheres or robot configuration YAML file ('': none)", max: MAX_TEXT }, "",
        "cuRobo collision_spheres file or robot configuration (link name -> spheres in the link frame); each link's spheres follow its TF frame; a set reads the file again", false;
    /// A robot as ROS describes it: its URDF (the text, and the spheres fitted to its collision
    /// geometry, once, off the loop, before the setting takes it).
    robot_description: RobotDescription = [RobotDescription::default()], Kind::Text { check: check_description, what: "a URDF (xacro already run), at most 4 MB ('': none)", max: crate::robot::MAX_DESCRIPTION_BYTES }, "",
        "the robot's URDF; spheres are fitted to every link's collision geometry and follow its TF frame (collider_spheres wins while it is set)", false;
    /// The topic a robot description arrives on (robot_state_publisher's).
    robot_description_topic: String = ["robot_description".into()], Kind::Text { check: check_optional_topic, what: "'' (none) or a topic name", max: MAX_TEXT }, "",
        "std_msgs/String topic (reliable, transient local) whose URDF becomes robot_description", true;
    /// A URDF file read at start into `robot_description`; its directory resolves relative mesh paths.
    robot_description_file: String = [String::new()], Kind::Text { check: check_path, what: "the path of a URDF file ('': none)", max: MAX_TEXT }, "",
        "URDF file read at start into robot_description (relative mesh paths are resolved against its directory)", true;
    /// How closely the fitted spheres follow the collision geometry, m.
    sphere_fit_tolerance: f64 = [crate::robot::DEFAULT_TOLERANCE], Kind::Double { min: crate::robot::TOLERANCE.0, max: crate::robot::TOLERANCE.1, open_min: false }, "m",
        "no point of a link's collision surface farther than this outside its spheres, and no sphere farther than this outside the surface (coarser where the robot would pass 4,079 spheres)", false;
    /// Where a `collider_spheres` set over the network may read files.
    sphere_file_dirs: Vec<String> = [Vec::new()], Kind::Text { check: check_dirs, what: "up to 16 absolute directories, comma-separated", max: MAX_TEXT }, "",
        "directories a collider_spheres set may read files from, besides the start-up file's and the package's share directory", true;
    /// Rate of the contact wrenches, Hz (0: off, and not computed).
    wrench_rate: f64 = [30.0], rate(true), "Hz",
        "rate of the WrenchStamped messages on wrench/<link> and collider/wrench (each the mean since the last; computed only while one has a subscriber), 0: off", false;
    /// Publish the collider spheres' poses on `/tf`.
    collider_tf: bool = [false], Kind::Bool, "",
        "publish each collider sphere's pose on /tf (particle_sim_collider, particle_sim_collider_1..16) with every cloud", false;
    /// Most points a cloud carries (0: every particle). The default, 1,048,576 points (12.6 MB a
    /// cloud), is about what RViz draws interactively and what the loopback transport carries at
    /// tens of Hz here (BENCHMARKS.md, "Large clouds"); a 16 M-particle GPU simulation still
    /// publishes a usable cloud.
    cloud_max_points: u32 = [1_048_576], Kind::Integer { min: 0, max: u32::MAX as i64 }, "points",
        "most points a cloud carries, 0: all; more particles publish the same evenly spread subset (by id) every frame", false;
    /// Rate of `/clock`, Hz (0: off).
    clock_rate: f64 = [100.0], rate(true), "Hz", "rate of /clock (rosgraph_msgs/Clock, the simulation time; also while paused), 0: off", false;
}

impl Default for NodeSettings {
    /// Every row's default (each passes its own row: a unit test says so).
    fn default() -> Self {
        Self::preset_values(0)
    }
}

/// Most pixels of the camera's images: 4K (3840 x 2160). A frame's messages take 7 bytes a
/// pixel (colour 3, depth 4: 58 MB at 4K, each written twice for `image`'s alias) and
/// `depth/points` 16 more; a subscriber's transport must take a message whole (an 8192 x 8192
/// frame's depth image is 268 MB, and none arrived).
pub const MAX_IMAGE_PIXELS: u64 = 3840 * 2160;

/// The row of setting `name`.
pub fn setting(name: &str) -> Option<&'static Spec> {
    NodeSettings::row(name)
}

/// The default of setting `name`, as the command line writes it.
pub fn default_text(name: &str) -> String {
    NodeSettings::default().value(name).map(|v| v.to_string()).unwrap_or_default()
}

/// `qos`: sensor or reliable.
fn check_qos(s: &str) -> Result<(), TextError> {
    s.parse::<CloudQos>().map(|_| ()).map_err(|_| TextError::NotOneOf { text: crate::params::short(s), expected: "sensor or reliable" })
}

/// The `collider_spheres` setting: the path as given, and the sphere set read from it. Taking a
/// path (from any source) leaves the set unread: the set is read once, off the loop, by
/// [`crate::ros::params::loader`] (or at start), and handed to the apply with the change.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SphereFile {
    /// The path ('' for none).
    pub path: String,
    /// The set read from it (None: none, or not read yet).
    pub set: Option<std::sync::Arc<SphereSet>>,
}

impl SphereFile {
    /// The set in force (empty when there is none).
    pub fn links(&self) -> &[crate::sphere_set::LinkSpheres] {
        self.set.as_deref().map_or(&[], |s| &s.links)
    }
}

impl Field for SphereFile {
    fn value(&self) -> Value {
        Value::Text(self.path.clone())
    }
    fn put(&mut self, v: &Value) -> bool {
        put_text(self, v, |s| Some(SphereFile { path: s.to_string(), set: None }))
    }
}

/// The `robot_description` setting: the URDF as given, and the spheres fitted to it. Taking a
/// text (from any source) leaves the set unfitted: the fit runs once, off the loop, by
/// [`crate::ros::params::loader`] (or at start), and is handed to the apply with the change.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RobotDescription {
    /// The URDF ('' for none).
    pub text: std::sync::Arc<str>,
    /// The spheres fitted to it (None: none, or not fitted yet).
    pub set: Option<std::sync::Arc<SphereSet>>,
}

impl Field for RobotDescription {
    fn value(&self) -> Value {
        Value::Text(self.text.to_string())
    }
    fn put(&mut self, v: &Value) -> bool {
        put_text(self, v, |s| Some(RobotDescription { text: s.into(), set: None }))
    }
}

/// Where a collider sphere gets its position.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ColliderSource {
    /// A TF frame's origin.
    Frame(String),
    /// A geometry_msgs/PoseStamped topic.
    Topic(String),
}

impl Field for CloudQos {
    fn value(&self) -> Value {
        Value::Text(match self {
            Self::Sensor => "sensor".into(),
            Self::Reliable => "reliable".into(),
        })
    }
    fn put(&mut self, v: &Value) -> bool {
        put_text(self, v, |s| s.parse().ok())
    }
}

impl NodeSettings {
    /// The value of setting `name`.
    pub fn get(&self, name: &str) -> Option<Value> {
        self.value(name)
    }

    /// Sets `name` after its row's check; an unknown name or a bad value changes nothing.
    /// Read-only settings are refused unless `starting`.
    pub fn set(&mut self, name: &str, v: Value, starting: bool) -> Result<(), SetError> {
        let row = setting(name).ok_or_else(|| SetError::Unknown(crate::params::short(name)))?;
        if row.read_only && !starting {
            return Err(SetError::ReadOnly { name: row.name, flag: row.flag() });
        }
        Ok(self.put_checked(row, v)?)
    }

    /// Checks what one setting alone cannot: the spheres of `collider_frames` and
    /// `collider_pose_topics` together fit their slots, with the `collider_spheres` set's they
    /// fit the engine's, and `collider_radii` gives one radius for all of them or one each.
    pub fn check_relations(&self) -> Result<(), Relation> {
        let (frames, topics) = (self.collider_frames.len(), self.collider_pose_topics.len());
        let (spheres, radii) = (frames + topics, self.collider_radii.len());
        if spheres > MAX_SINGLE_SPHERES {
            return Err(Relation::TooManySingles { frames, topics, max: MAX_SINGLE_SPHERES });
        }
        if let Some((set, _)) = self.sphere_set() {
            let (links, all) = (set.links.len() + spheres, set.total() + spheres);
            if links + 1 > crate::layout::MAX_LINKS || all + 1 > crate::layout::MAX_SPHERES {
                return Err(Relation::TooManyBodies {
                    file_links: set.links.len(),
                    file_spheres: set.total(),
                    links,
                    spheres: all,
                    max_links: crate::layout::MAX_LINKS - 1,
                    max_spheres: crate::layout::MAX_SPHERES - 1,
                });
            }
        }
        if spheres > 0 && radii != 1 && radii != spheres {
            return Err(Relation::Radii { radii, spheres });
        }
        let pixels = self.image_width as u64 * self.image_height as u64;
        if pixels > MAX_IMAGE_PIXELS {
            return Err(Relation::ImageTooLarge { width: self.image_width, height: self.image_height, max: MAX_IMAGE_PIXELS });
        }
        Ok(())
    }

    /// The sphere set the links follow, and what it came from: `collider_spheres` while it is
    /// set, else the spheres fitted to `robot_description`.
    pub fn sphere_set(&self) -> Option<(&std::sync::Arc<SphereSet>, String)> {
        match (&self.collider_spheres.set, &self.robot_description.set) {
            (Some(s), _) => {
                Some((s, format!("collider_spheres {}", crate::registry::short_path(std::path::Path::new(&self.collider_spheres.path)))))
            }
            (None, Some(r)) => Some((r, "robot_description".to_string())),
            (None, None) => None,
        }
    }

    /// The collider spheres: (source, radius) each, the TF frames then the pose topics; a sphere
    /// without its own radius takes the last one given.
    pub fn collider_sources(&self) -> Vec<(ColliderSource, f32)> {
        let radii = &self.collider_radii;
        let frames = self.collider_frames.iter().map(|f| ColliderSource::Frame(f.clone()));
        let topics = self.collider_pose_topics.iter().map(|t| ColliderSource::Topic(t.clone()));
        frames.chain(topics).enumerate().map(|(i, s)| (s, radii.get(i).or(radii.last()).copied().unwrap_or(0.05))).collect()
    }
}

#[cfg(test)]
#[path = "settings_tests.rs"]
mod tests;
