/*!
The node's own settings (cloud rate, realtime factor, QoS, frame, ...): each defined once, in
[`SETTINGS`], with its name, type, range, default, unit, description and whether it is
read-only. The command line (`--publish-rate`), `--ros-args -p`, the parameter declarations,
`describe_parameters` and every validation read that row; [`NodeSettings`] holds the values.
Adding a setting is one row here, plus the code that uses its value.
*/

use ros2_client::ParameterValue as RosValue;

use crate::pointcloud::CloudFields;
use crate::ros::params::checks::{check_collider_frames, check_fields, check_frame_id, check_pose_topics, check_qos, check_radii, list};
use crate::scene::MAX_BALL_RADIUS;

/// Cloud publish rate, Hz.
pub const PUBLISH_RATE: &str = "publish_rate";
/// Simulated seconds per wall-clock second.
pub const REALTIME_FACTOR: &str = "realtime_factor";
/// QoS of the cloud (fixed at start).
pub const QOS: &str = "qos";
/// Frame of the cloud.
pub const FRAME_ID: &str = "frame_id";
/// Optional cloud fields.
pub const FIELDS: &str = "fields";
/// Ball radius of `drop_ball`, particles.
pub const BALL_RADIUS: &str = "ball_radius";
/// Rate of the `image` and `camera_info` topics, Hz (0: off).
pub const IMAGE_RATE: &str = "image_rate";
/// Stamp with the simulation time (ROS's standard parameter; ros2-client declares it too).
pub const USE_SIM_TIME: &str = "use_sim_time";
/// Rate of `/clock`, Hz (0: off).
pub const CLOCK_RATE: &str = "clock_rate";
/// TF frames that each carry a collider sphere (comma-separated, or a list in a params file).
pub const COLLIDER_FRAMES: &str = "collider_frames";
/// geometry_msgs/PoseStamped topics that each carry a collider sphere (fixed at start).
pub const COLLIDER_POSE_TOPICS: &str = "collider_pose_topics";
/// Radii of those spheres, m (one for all, or one per frame).
pub const COLLIDER_RADII: &str = "collider_radii";
/// Publish the collider spheres' poses on `/tf`.
pub const COLLIDER_TF: &str = "collider_tf";
/// Most points a cloud carries (0: every particle).
pub const CLOUD_MAX_POINTS: &str = "cloud_max_points";
/// Default of [`CLOUD_MAX_POINTS`]: 1,048,576 points (12.6 MB a cloud), about what RViz draws
/// interactively and what the loopback transport carries at tens of Hz here (BENCHMARKS.md,
/// "Large clouds"); a 16 M-particle GPU simulation still publishes a usable cloud.
pub const DEFAULT_CLOUD_MAX_POINTS: &str = "1048576";

/// The type and range of a setting.
#[derive(Clone, Copy, Debug)]
pub enum Kind {
    /// A finite double in `min..=max` (`min` itself excluded when `open_min`).
    Double {
        /// Lower bound.
        min: f64,
        /// Upper bound.
        max: f64,
        /// Whether `min` itself is refused.
        open_min: bool,
    },
    /// An integer in `min..=max`.
    Integer {
        /// Lower bound.
        min: i64,
        /// Upper bound.
        max: i64,
    },
    /// A rate in Hz: 0 (off) when `off`, else within [`MIN_RATE`]..=[`MAX_RATE`] (a rate below
    /// it, a denormal say, would be a period of years that looks valid).
    Rate {
        /// Whether 0 turns the output off.
        off: bool,
    },
    /// `true` or `false`.
    Bool,
    /// A string that `check` accepts; `what` says which.
    Text {
        /// Refuses a bad value with the reason.
        check: fn(&str) -> Result<(), String>,
        /// The accepted values, for the description.
        what: &'static str,
    },
}

/// One node setting.
#[derive(Clone, Copy, Debug)]
pub struct Setting {
    /// Parameter name (`--` + the name with `-` for `_` on the command line).
    pub name: &'static str,
    /// Type and range.
    pub kind: Kind,
    /// Default, as the command line writes it.
    pub default: &'static str,
    /// Unit ("" if none).
    pub unit: &'static str,
    /// What it does.
    pub description: &'static str,
    /// Fixed once the node runs.
    pub read_only: bool,
}

/// Largest publish and image rate, Hz.
pub const MAX_RATE: f64 = 1000.0;
/// Smallest rate other than 0 (off), Hz: one message every 1,000 s.
pub const MIN_RATE: f64 = 1.0e-3;
/// Longest text a setting takes, bytes (16 frame names of 256 characters fit).
pub const MAX_TEXT: usize = 16 * 1024;

/// Every node setting.
pub const SETTINGS: &[Setting] = &[
    Setting {
        name: PUBLISH_RATE,
        kind: Kind::Rate { off: false },
        default: "30",
        unit: "Hz",
        description: "rate of the particles cloud",
        read_only: false,
    },
    Setting {
        name: REALTIME_FACTOR,
        kind: Kind::Double { min: 0.0, max: 1.0e5, open_min: true },
        default: "1",
        unit: "",
        description: "simulated seconds per wall-clock second",
        read_only: false,
    },
    Setting {
        name: QOS,
        kind: Kind::Text { check: check_qos, what: "sensor or reliable" },
        // Reliable: every common subscriber profile matches it (rclpy's default, the sensor-data
        // profile, RViz's PointCloud2 default); best effort would match the sensor profile only.
        default: "reliable",
        unit: "",
        description: "QoS of the cloud: reliable (keep last 10; every subscriber profile matches) or sensor (best effort, keep last 5)",
        read_only: true,
    },
    Setting {
        name: FRAME_ID,
        kind: Kind::Text { check: check_frame_id, what: "1-256 characters of letters, digits, _ / - ." },
        default: "world",
        unit: "",
        description: "frame_id of the cloud",
        read_only: false,
    },
    Setting {
        name: FIELDS,
        kind: Kind::Text { check: check_fields, what: "'', 'speed', 'rgb' or 'speed,rgb'" },
        default: "",
        unit: "",
        description: "extra cloud fields",
        read_only: false,
    },
    Setting {
        name: BALL_RADIUS,
        kind: Kind::Integer { min: 1, max: MAX_BALL_RADIUS as i64 },
        default: "10",
        unit: "particles",
        description: "radius of the drop_ball ball",
        read_only: false,
    },
    Setting {
        name: IMAGE_RATE,
        kind: Kind::Rate { off: true },
        default: "0",
        unit: "Hz",
        description: "rate of the image and camera_info topics, 0: off",
        read_only: false,
    },
    Setting {
        name: USE_SIM_TIME,
        kind: Kind::Bool,
        default: "false",
        unit: "",
        description: "use the simulation time for stamps, as every ROS node's use_sim_time",
        read_only: false,
    },
    Setting {
        name: COLLIDER_FRAMES,
        kind: Kind::Text { check: check_collider_frames, what: "up to 16 frame ids, comma-separated" },
        default: "",
        unit: "",
        description: "TF frames that each carry a collider sphere at their origin, looked up in the cloud's frame at the state's time",
        read_only: false,
    },
    Setting {
        name: COLLIDER_POSE_TOPICS,
        kind: Kind::Text { check: check_pose_topics, what: "up to 16 topic names, comma-separated" },
        default: "",
        unit: "",
        description: "geometry_msgs/PoseStamped topics that each carry a collider sphere (after the collider_frames ones; a pose in another frame is moved into the cloud's through TF)",
        read_only: true,
    },
    Setting {
        name: COLLIDER_RADII,
        kind: Kind::Text { check: check_radii, what: "radii in [0, 1000] m, comma-separated: one for every frame, or one each" },
        default: "0.05",
        unit: "m",
        description: "radii of the collider_frames spheres",
        read_only: false,
    },
    Setting {
        name: COLLIDER_TF,
        kind: Kind::Bool,
        default: "false",
        unit: "",
        description: "publish each collider sphere's pose on /tf (particle_sim_collider, particle_sim_collider_1..16) with every cloud",
        read_only: false,
    },
    Setting {
        name: CLOUD_MAX_POINTS,
        kind: Kind::Integer { min: 0, max: u32::MAX as i64 },
        default: DEFAULT_CLOUD_MAX_POINTS,
        unit: "points",
        description: "most points a cloud carries, 0: all; more particles publish the same evenly spread subset (by id) every frame",
        read_only: false,
    },
    Setting {
        name: CLOCK_RATE,
        kind: Kind::Rate { off: true },
        default: "100",
        unit: "Hz",
        description: "rate of /clock (rosgraph_msgs/Clock, the simulation time; also while paused), 0: off",
        read_only: false,
    },
];

/// The row of setting `name`.
pub fn setting(name: &str) -> Option<&'static Setting> {
    SETTINGS.iter().find(|s| s.name == name)
}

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
            o => Err(format!("unknown '{o}' (expected sensor or reliable)")),
        }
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

impl Setting {
    /// Checks a value against the row (an integer is taken for a double, as `-p rate:=10`
    /// gives it) and returns it in the row's own type; errors name the setting.
    pub fn check(&self, v: &RosValue) -> Result<RosValue, String> {
        let name = self.name;
        let number = match v {
            RosValue::Integer(i) => Some(*i as f64),
            RosValue::Double(x) => Some(*x),
            _ => None,
        };
        match (self.kind, number, v) {
            (Kind::Double { min, max, open_min }, Some(x), _) => {
                let low = if open_min { x <= min } else { x < min };
                if !x.is_finite() || low || x > max {
                    let open = if open_min { "(" } else { "[" };
                    return Err(format!("{name}: {x} is not a finite value in {open}{min}, {max}]"));
                }
                Ok(RosValue::Double(x))
            }
            (Kind::Rate { off }, Some(x), _) => {
                if (off && x == 0.0) || (MIN_RATE..=MAX_RATE).contains(&x) {
                    return Ok(RosValue::Double(x));
                }
                Err(format!("{name}: {x} Hz is {}in [{MIN_RATE}, {MAX_RATE}]", if off { "neither 0 (off) nor " } else { "not " }))
            }
            (Kind::Integer { min, max }, _, RosValue::Integer(i)) => {
                if !(min..=max).contains(i) {
                    return Err(format!("{name}: {i} is out of range [{min}, {max}]"));
                }
                Ok(RosValue::Integer(*i))
            }
            (Kind::Text { check, .. }, _, RosValue::String(_) | RosValue::StringArray(_) | RosValue::DoubleArray(_)) => {
                // A list (a params file's YAML list) is its comma-separated text.
                let text = match v {
                    RosValue::StringArray(a) => a.join(","),
                    RosValue::DoubleArray(a) => a.iter().map(|x| x.to_string()).collect::<Vec<_>>().join(","),
                    RosValue::String(s) => s.clone(),
                    _ => String::new(),
                };
                if text.len() > MAX_TEXT {
                    return Err(format!("{name}: a value of {} bytes (at most {MAX_TEXT})", text.len()));
                }
                check(&text).map(|_| RosValue::String(text)).map_err(|e| format!("{name}: {e}"))
            }
            (Kind::Bool, _, RosValue::Boolean(b)) => Ok(RosValue::Boolean(*b)),
            (Kind::Bool, ..) => Err(format!("{name}: expected a bool (true or false)")),
            (Kind::Double { .. } | Kind::Rate { .. }, ..) => Err(format!("{name}: expected a double")),
            (Kind::Integer { .. }, ..) => Err(format!("{name}: expected an integer")),
            (Kind::Text { .. }, ..) => Err(format!("{name}: expected a string")),
        }
    }

    /// The value of command-line text in the row's type (not yet range-checked).
    pub fn parse(&self, text: &str) -> Result<RosValue, String> {
        let bad = |what: &str| format!("--{}: '{text}' is not {what}", self.flag());
        match self.kind {
            Kind::Double { .. } | Kind::Rate { .. } => text.trim().parse().map(RosValue::Double).map_err(|_| bad("a number")),
            Kind::Integer { .. } => text.trim().parse().map(RosValue::Integer).map_err(|_| bad("an integer")),
            Kind::Text { .. } => Ok(RosValue::String(text.to_string())),
            Kind::Bool => text.trim().parse().map(RosValue::Boolean).map_err(|_| bad("true or false")),
        }
    }

    /// The command-line flag, without the dashes.
    pub fn flag(&self) -> String {
        self.name.replace('_', "-")
    }

    /// Description with the unit, for `--help` and `describe_parameters`.
    pub fn describe(&self) -> String {
        if self.unit.is_empty() {
            self.description.to_string()
        } else {
            format!("{} [{}]", self.description, self.unit)
        }
    }

    /// The accepted values in words.
    pub fn constraints(&self) -> String {
        let fixed = if self.read_only { " (fixed when the node starts)" } else { "" };
        let range = match self.kind {
            Kind::Double { min, max, open_min } => format!("{}{min}, {max}]", if open_min { "(" } else { "[" }),
            Kind::Integer { min, max } => format!("[{min}, {max}]"),
            Kind::Rate { off: true } => format!("0 (off) or [{MIN_RATE}, {MAX_RATE}]"),
            Kind::Rate { off: false } => format!("[{MIN_RATE}, {MAX_RATE}]"),
            Kind::Text { what, .. } => what.to_string(),
            Kind::Bool => "true or false".to_string(),
        };
        range + fixed
    }
}

/// The values of every setting, in [`SETTINGS`] order, each checked by its row.
#[derive(Clone, Debug, PartialEq)]
pub struct NodeSettings {
    values: Vec<RosValue>,
}

impl Default for NodeSettings {
    /// Every default (each row's default passes its own check: a unit test says so).
    fn default() -> Self {
        let values = SETTINGS.iter().map(|s| s.parse(s.default).and_then(|v| s.check(&v)).unwrap_or(RosValue::NotSet)).collect();
        Self { values }
    }
}

impl NodeSettings {
    /// The value of setting `name`.
    pub fn get(&self, name: &str) -> Option<&RosValue> {
        SETTINGS.iter().position(|s| s.name == name).map(|k| &self.values[k])
    }

    /// Sets `name` after its row's check; an unknown name or a bad value changes nothing.
    /// Read-only settings are refused unless `starting`.
    pub fn set(&mut self, name: &str, v: &RosValue, starting: bool) -> Result<(), String> {
        let k = SETTINGS.iter().position(|s| s.name == name).ok_or_else(|| format!("unknown parameter '{name}'"))?;
        let row = &SETTINGS[k];
        if row.read_only && !starting {
            return Err(format!("{name} is fixed when the node starts (--{} or -p {name}:=...)", row.flag()));
        }
        self.values[k] = row.check(v)?;
        Ok(())
    }

    /// Checks what one setting alone cannot: the spheres of `collider_frames` and
    /// `collider_pose_topics` together fit the collider slots, and `collider_radii` gives one
    /// radius for all of them or one each.
    pub fn check_relations(&self) -> Result<(), String> {
        let (frames, topics) = (list(self.text(COLLIDER_FRAMES)).len(), list(self.text(COLLIDER_POSE_TOPICS)).len());
        let (spheres, radii) = (frames + topics, list(self.text(COLLIDER_RADII)).len());
        if spheres > crate::layout::MAX_COLLIDERS {
            return Err(format!(
                "{COLLIDER_FRAMES} ({frames}) and {COLLIDER_POSE_TOPICS} ({topics}) carry {spheres} spheres: at most {}",
                crate::layout::MAX_COLLIDERS
            ));
        }
        if spheres > 0 && radii != 1 && radii != spheres {
            return Err(format!(
                "{COLLIDER_RADII} has {radii} radii for {spheres} spheres: give one for all or one each \
                 (set both at once with set_parameters_atomically)"
            ));
        }
        Ok(())
    }

    fn double(&self, name: &str) -> f64 {
        match self.get(name) {
            Some(RosValue::Double(x)) => *x,
            _ => 0.0,
        }
    }

    fn text(&self, name: &str) -> &str {
        match self.get(name) {
            Some(RosValue::String(s)) => s,
            _ => "",
        }
    }

    /// Cloud rate, Hz.
    pub fn publish_rate(&self) -> f64 {
        self.double(PUBLISH_RATE)
    }

    /// Simulated seconds per wall-clock second.
    pub fn realtime_factor(&self) -> f64 {
        self.double(REALTIME_FACTOR)
    }

    /// Image rate, Hz (0: off).
    pub fn image_rate(&self) -> f64 {
        self.double(IMAGE_RATE)
    }

    /// `/clock` rate, Hz (0: off).
    pub fn clock_rate(&self) -> f64 {
        self.double(CLOCK_RATE)
    }

    /// QoS of the cloud.
    pub fn qos(&self) -> CloudQos {
        self.text(QOS).parse().unwrap_or(CloudQos::Reliable)
    }

    /// Frame of the cloud.
    pub fn frame_id(&self) -> &str {
        self.text(FRAME_ID)
    }

    /// Extra cloud fields.
    pub fn fields(&self) -> CloudFields {
        self.text(FIELDS).parse().unwrap_or_default()
    }

    /// Whether stamps carry the simulation time.
    pub fn use_sim_time(&self) -> bool {
        matches!(self.get(USE_SIM_TIME), Some(RosValue::Boolean(true)))
    }

    /// Radius of the drop_ball ball, particles.
    pub fn ball_radius(&self) -> u32 {
        match self.get(BALL_RADIUS) {
            Some(RosValue::Integer(i)) => *i as u32,
            _ => 1,
        }
    }

    /// The collider spheres: (source, radius) each, the TF frames then the pose topics; a sphere
    /// without its own radius takes the last one given.
    pub fn collider_sources(&self) -> Vec<(ColliderSource, f32)> {
        let radii: Vec<f32> = list(self.text(COLLIDER_RADII)).iter().filter_map(|r| r.parse().ok()).collect();
        let frames = list(self.text(COLLIDER_FRAMES)).into_iter().map(|f| ColliderSource::Frame(f.to_string()));
        let topics = list(self.text(COLLIDER_POSE_TOPICS)).into_iter().map(|t| ColliderSource::Topic(t.to_string()));
        frames.chain(topics).enumerate().map(|(i, s)| (s, radii.get(i).or(radii.last()).copied().unwrap_or(0.05))).collect()
    }

    /// Whether the spheres' poses go on `/tf`.
    pub fn collider_tf(&self) -> bool {
        matches!(self.get(COLLIDER_TF), Some(RosValue::Boolean(true)))
    }

    /// Most points a cloud carries (0: all).
    pub fn cloud_max_points(&self) -> usize {
        match self.get(CLOUD_MAX_POINTS) {
            Some(RosValue::Integer(i)) => *i as usize,
            _ => 0,
        }
    }
}

#[cfg(test)]
#[path = "settings_tests.rs"]
mod tests;
