/*!
The checks of the node's text settings ([`crate::ros::params::settings`]): frame ids and topic
names as ROS 2 takes them, the comma-separated lists of the collider settings, the QoS and field
choices, paths. Each refusal is a [`TextError`] that names what is wrong and shortens what it
echoes.
*/

use crate::params::short;
use crate::pointcloud::CloudFields;
use crate::registry::{list, TextError};

/// `fields`: a list of the optional cloud fields.
pub fn check_fields(s: &str) -> Result<(), TextError> {
    s.parse::<CloudFields>().map(|_| ()).map_err(|_| TextError::NotOneOf { text: short(s), expected: "a list of speed, rgb, velocity" })
}

/// Most spheres of `collider_frames` and `collider_pose_topics` together (one each; a robot's
/// many spheres come in a `collider_spheres` file).
pub const MAX_SINGLE_SPHERES: usize = 16;

/// Longest path of a file setting, bytes.
pub const MAX_PATH: usize = 4096;

/// Most directories in `sphere_file_dirs`.
pub const MAX_DIRS: usize = 16;

/// `collider_frames`: up to [`MAX_SINGLE_SPHERES`] frame ids.
pub fn check_collider_frames(s: &str) -> Result<(), TextError> {
    let frames = list(s);
    if frames.len() > MAX_SINGLE_SPHERES {
        return Err(TextError::Count { count: frames.len(), what: "frames", min: 0, max: MAX_SINGLE_SPHERES });
    }
    frames.iter().try_for_each(|f| check_frame_id(f))
}

/// `collider_pose_topics`: up to [`MAX_SINGLE_SPHERES`] topic names.
pub fn check_pose_topics(s: &str) -> Result<(), TextError> {
    let topics = list(s);
    if topics.len() > MAX_SINGLE_SPHERES {
        return Err(TextError::Count { count: topics.len(), what: "topics", min: 0, max: MAX_SINGLE_SPHERES });
    }
    topics.iter().try_for_each(|t| check_topic_name(t))
}

/// A topic name as ROS 2 takes it: at most 256 characters; absolute (`/a/b`), private (`~/a`) or
/// relative (`a/b`); tokens of letters, digits and `_`, none empty and none starting with a
/// digit, and no `__` (ROS 2 reserves it).
pub fn check_topic_name(t: &str) -> Result<(), TextError> {
    let bad = |why: &'static str| Err(TextError::BadName { text: short(t), what: "a topic name", why });
    if t.len() > 256 {
        return bad("longer than 256 characters");
    }
    let rest = t.strip_prefix("~/").or_else(|| t.strip_prefix('/')).unwrap_or(t);
    for token in rest.split('/') {
        if token.is_empty() {
            return bad("an empty token ('//', or a '/' at the end)");
        }
        if !token.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return bad("tokens are letters, digits and _ (~ only as a leading '~/')");
        }
        if token.starts_with(|c: char| c.is_ascii_digit()) {
            return bad("a token starts with a digit");
        }
        if token.contains("__") {
            return bad("'__' is reserved");
        }
    }
    Ok(())
}

/// A path of a file setting: at most [`MAX_PATH`] bytes ('' for none). Whether the file may be
/// read, and what it holds, is for the file's reader.
pub fn check_path(s: &str) -> Result<(), TextError> {
    if s.len() > MAX_PATH {
        return Err(TextError::Length { what: "a path", len: s.len(), min: 0, max: MAX_PATH });
    }
    Ok(())
}

/// `robot_description_topic`: '' (none) or a topic name.
pub fn check_optional_topic(s: &str) -> Result<(), TextError> {
    if s.is_empty() {
        return Ok(());
    }
    check_topic_name(s)
}

/// `robot_description`: '' (none) or XML (its row bounds the size at
/// [`crate::robot::MAX_DESCRIPTION_BYTES`]); what it holds is for the fit, off the loop.
pub fn check_description(s: &str) -> Result<(), TextError> {
    let t = s.trim_start();
    if t.is_empty() || t.starts_with('<') {
        return Ok(());
    }
    Err(TextError::BadName { text: short(t), what: "a robot description", why: "a URDF starts with '<'" })
}

/// `sphere_file_dirs`: up to [`MAX_DIRS`] absolute directory paths.
pub fn check_dirs(s: &str) -> Result<(), TextError> {
    let dirs = list(s);
    if dirs.len() > MAX_DIRS {
        return Err(TextError::Count { count: dirs.len(), what: "directories", min: 0, max: MAX_DIRS });
    }
    for d in dirs {
        check_path(d)?;
        if !d.starts_with('/') {
            return Err(TextError::BadName { text: short(d), what: "a directory", why: "give an absolute path" });
        }
    }
    Ok(())
}

/// `collider_radii`: 1 to [`MAX_SINGLE_SPHERES`] radii in [0, 1000] m.
pub fn check_radii(s: &str) -> Result<(), TextError> {
    let radii = list(s);
    if radii.is_empty() || radii.len() > MAX_SINGLE_SPHERES {
        return Err(TextError::Count { count: radii.len(), what: "radii", min: 1, max: MAX_SINGLE_SPHERES });
    }
    for r in radii {
        match r.parse::<f32>() {
            Ok(x) if (0.0..=1000.0).contains(&x) => {}
            _ => return Err(TextError::NotANumber { text: short(r), what: "a radius in [0, 1000] m" }),
        }
    }
    Ok(())
}

/// `camera_frame`: empty (the fixed camera) or a frame id.
pub fn check_camera_frame(s: &str) -> Result<(), TextError> {
    if s.is_empty() {
        return Ok(());
    }
    check_frame_id(s)
}

/// Valid frame ids: non-empty, letters, digits, `_`, `/`, `-`, `.`, at most 256 characters
/// (a longer one is not echoed back).
pub fn check_frame_id(s: &str) -> Result<(), TextError> {
    if s.is_empty() || s.len() > 256 {
        return Err(TextError::Length { what: "a frame id", len: s.len(), min: 1, max: 256 });
    }
    if !s.chars().all(|c| c.is_ascii_alphanumeric() || "_/-.".contains(c)) {
        return Err(TextError::BadName { text: short(s), what: "a frame id", why: "letters, digits, _ / - . only" });
    }
    Ok(())
}
