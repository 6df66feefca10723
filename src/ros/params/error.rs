/*!
Why a set of parameters was refused ([`SetError`]), and the one place a refusal becomes the
text a ROS reply carries ([`reason`]): rendered once, shortened once.
*/

use crate::error::ParamError;
use crate::registry::ValueError;
use crate::sphere_set::SphereFileError;

/// Why a set of parameters (from any source: the services, the `params` topics, `-p`,
/// `--params-file`) was refused; nothing of it was applied.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SetError {
    /// No parameter of that name.
    #[error("unknown parameter '{0}'")]
    Unknown(String),
    /// A value its row refuses.
    #[error(transparent)]
    Value(#[from] ValueError),
    /// A setting fixed at start.
    #[error("{name} is fixed when the node starts (--{flag} or -p {name}:=...)")]
    ReadOnly {
        /// The setting.
        name: &'static str,
        /// Its command-line flag.
        flag: String,
    },
    /// The model's parameters refuse the set (a value, or a relation between them).
    #[error(transparent)]
    Model(#[from] ParamError),
    /// The node settings refuse the set together.
    #[error(transparent)]
    Relation(#[from] Relation),
    /// The sphere file could not be read.
    #[error("collider_spheres: {0}")]
    SphereFile(SphereFileError),
    /// The robot description could not be fitted.
    #[error("robot_description: {0}")]
    Robot(Box<crate::robot::RobotError>),
    /// A set replaced by a later one before what it names was read.
    #[error("superseded by a later set before its file or robot was read")]
    Superseded,
    /// A set of `collider_spheres` or `robot_description` applied before its input was read.
    #[error("{what}: '{shown}' was not read before the set")]
    NotRead {
        /// The setting.
        what: &'static str,
        /// Its value, shortened.
        shown: String,
    },
    /// The simulation could not take the new parameters (a grid it cannot hold).
    #[error(transparent)]
    Sim(crate::error::SimError),
}

// (Not `#[from]`: the message holds the file's error already; a source would print it twice.)
impl From<SphereFileError> for SetError {
    fn from(e: SphereFileError) -> Self {
        Self::SphereFile(e)
    }
}

impl SetError {
    /// The parameter it names, where it names one.
    pub fn name(&self) -> Option<&str> {
        match self {
            Self::Unknown(n) => Some(n),
            Self::Value(v) => Some(v.name()),
            Self::ReadOnly { name, .. } => Some(name),
            Self::Model(ParamError::Value(v)) => Some(v.name()),
            Self::Model(ParamError::Unknown(n)) => Some(n),
            Self::SphereFile(_) => Some("collider_spheres"),
            Self::Robot(_) => Some("robot_description"),
            _ => None,
        }
    }
}

/// A relation between node settings that a set would break.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum Relation {
    /// More single spheres than their slots.
    #[error("collider_frames ({frames}) and collider_pose_topics ({topics}) carry {} spheres: at most {max}", frames + topics)]
    TooManySingles {
        /// Frames.
        frames: usize,
        /// Pose topics.
        topics: usize,
        /// The bound.
        max: usize,
    },
    /// The sphere file's links and the single spheres together exceed the engines.
    #[error(
        "collider_spheres ({file_links} links, {file_spheres} spheres) with collider_frames and collider_pose_topics: \
         {links} links and {spheres} spheres, at most {max_links} and {max_spheres}"
    )]
    TooManyBodies {
        /// The file's links.
        file_links: usize,
        /// The file's spheres.
        file_spheres: usize,
        /// Links in all.
        links: usize,
        /// Spheres in all.
        spheres: usize,
        /// The engines' bound of links.
        max_links: usize,
        /// The engines' bound of spheres.
        max_spheres: usize,
    },
    /// A camera image larger than the node delivers.
    #[error(
        "image_width x image_height = {width} x {height} = {} pixels: at most {max} (4K; a frame's colour and depth \
         messages take 7 bytes a pixel, depth/points 16 more)", *width as u64 * *height as u64
    )]
    ImageTooLarge {
        /// Width.
        width: u32,
        /// Height.
        height: u32,
        /// Most pixels.
        max: u64,
    },
    /// Neither one radius nor one per sphere.
    #[error(
        "collider_radii has {radii} radii for {spheres} spheres: give one for all or one each \
         (set both at once with set_parameters_atomically)"
    )]
    Radii {
        /// Radii given.
        radii: usize,
        /// Spheres.
        spheres: usize,
    },
}

/// Longest reason a reply or a log line carries, bytes.
pub const MAX_REASON: usize = 400;

/// The text of a refusal as a ROS reply (and the log) carries it: its message, shortened to
/// [`MAX_REASON`] at a character boundary. Every reply's reason is made here.
pub fn reason(e: &dyn std::error::Error) -> String {
    let text = e.to_string();
    if text.len() <= MAX_REASON {
        return text;
    }
    let cut = (0..=MAX_REASON).rev().find(|k| text.is_char_boundary(*k)).unwrap_or(0);
    format!("{}... ({} bytes)", &text[..cut], text.len())
}

impl From<crate::robot::RobotError> for SetError {
    fn from(e: crate::robot::RobotError) -> Self {
        Self::Robot(Box::new(e))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_reason_is_shortened_once_at_a_character() {
        let e = SetError::Unknown("ü".repeat(1000));
        let r = reason(&e);
        assert!(r.len() < MAX_REASON + 40 && r.ends_with("bytes)"), "{r}");
        assert_eq!(reason(&SetError::Unknown("x".into())), "unknown parameter 'x'");
    }
}
