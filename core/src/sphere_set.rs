/*!
Robots as sphere sets: the `collision_spheres` format of cuRobo's robot configurations (also
read by Isaac Sim's XRDF tools), which maps each link name to its spheres in the link frame:

```yaml
collision_spheres:
  link_name:
    - center: [x, y, z]   # m, in the link frame
      radius: r           # m
```

at the top of a file, or under `robot_cfg: kinematics:` of a whole robot configuration. There,
read as cuRobo reads it: `collision_spheres` may name a sphere file (relative to the
configuration's folder), `collision_sphere_buffer` (one number, or one per link) is added to
every radius, `collision_link_names` (when given) picks the links, and a key given twice takes
its last value (PyYAML's rule). The other kinematics keys are cuRobo's: they are named as not
used ([`SphereSet::notes`], for one log line). Inside the sphere data every value is checked and
a key given twice is refused: a file is taken whole or refused with where and why, never with
its text.
*/

use std::path::Path;

use glam::Vec3;

use crate::layout::{MAX_LINKS, MAX_SPHERES};
use crate::textfile::{read_bounded, Access, TextFileError};
use crate::yaml::{Limits, Mark, Node, YamlError};

/// Largest sphere file, bytes (a 1,000-sphere robot is about 60 kB).
pub const MAX_FILE_BYTES: u64 = 4 << 20;

/// Bounds of a sphere file's YAML: a robot configuration nests five levels; 4,095 spheres are
/// about 33,000 values.
const LIMITS: Limits = Limits { depth: 16, nodes: 250_000 };

/// Largest distance of a sphere's centre from its link's origin, m.
pub const MAX_OFFSET: f32 = 1.0e3;

/// Largest sphere radius, m.
pub const MAX_RADIUS: f32 = crate::params::MAX_COLLIDER_RADIUS as f32;

/// The kinematics keys of cuRobo's robot configurations that a sphere set does not use: named
/// in the notes (a key not in this list is counted, never quoted).
const CUROBO_KEYS: &[&str] = &[
    "urdf_path",
    "asset_root_path",
    "base_link",
    "ee_link",
    "link_names",
    "self_collision_ignore",
    "self_collision_buffer",
    "mesh_link_names",
    "lock_joints",
    "extra_links",
    "cspace",
    "use_usd_kinematics",
    "isaac_usd_path",
    "usd_path",
    "usd_robot_root",
    "usd_flip_joints",
    "usd_flip_joint_limits",
    "use_global_cumul",
    "external_asset_path",
    "external_robot_configs_path",
    "extra_collision_spheres",
    "collision_link_names",
    "collision_spheres",
    "collision_sphere_buffer",
    "debug",
    "cuda_robot_model_config",
];

/// One link's spheres.
#[derive(Clone, Debug, PartialEq)]
pub struct LinkSpheres {
    /// The link's name (its TF frame).
    pub name: String,
    /// Each sphere's centre in the link frame (m) and radius (m).
    pub spheres: Vec<(Vec3, f32)>,
}

/// A robot's links as sphere sets, in the file's order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SphereSet {
    /// The links.
    pub links: Vec<LinkSpheres>,
    /// What of a robot configuration was not used, or was read by a rule worth saying (a key
    /// given twice): for one log line. Empty for a plain sphere file.
    pub notes: Vec<String>,
}

/// Why a sphere file was refused: the file, where, and what (never the file's text).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SphereFileError {
    /// It could not be read (missing, not a regular file, too large, not allowed).
    #[error(transparent)]
    File(#[from] TextFileError),
    /// Not YAML, or beyond the reader's bounds.
    #[error("{file}: {why}")]
    Yaml {
        /// The file.
        file: String,
        /// Where and why.
        why: YamlError,
    },
    /// YAML, but not a sphere file.
    #[error("{file}: {at}: {what}")]
    Shape {
        /// The file.
        file: String,
        /// Where.
        at: Mark,
        /// What is wrong.
        what: Shape,
    },
}

/// What is wrong with a sphere file's content.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum Shape {
    /// The document is not a mapping.
    #[error("expected a mapping with collision_spheres or robot_cfg")]
    NotAMapping,
    /// A top-level key other than the two.
    #[error("an unknown key (expected collision_spheres or robot_cfg)")]
    UnknownTop,
    /// `robot_cfg` without a `kinematics` mapping.
    #[error("robot_cfg has no kinematics mapping")]
    NoKinematics,
    /// No spheres anywhere.
    #[error("no collision_spheres (at the top, or under robot_cfg: kinematics:)")]
    NoSpheres,
    /// `collision_spheres` is neither a file name nor a mapping of links.
    #[error("collision_spheres must map link names to lists of spheres, or name a sphere file")]
    NotLinks,
    /// A plain sphere file that names another.
    #[error("collision_spheres names a file, and there is no folder to find it in")]
    NoFolder,
    /// A named sphere file with more than `collision_spheres` at its top.
    #[error("a named sphere file must hold only collision_spheres")]
    NamedNotPlain,
    /// A link name that is not a TF frame id.
    #[error("a link name must be a frame id (1-256 letters, digits, _ / - .)")]
    LinkName,
    /// A link given twice.
    #[error("link {0} is given twice")]
    LinkTwice(String),
    /// A link whose value is not a list.
    #[error("link {0}: expected a list of spheres")]
    NotAList(String),
    /// A sphere that is not `{center: [x, y, z], radius: r}` within bounds.
    #[error("link {link}, sphere {index}: {why}")]
    Sphere {
        /// The link.
        link: String,
        /// The sphere's index in its list.
        index: usize,
        /// What is wrong.
        why: &'static str,
    },
    /// More links than the engines hold.
    #[error("{count} links: at most {max}")]
    TooManyLinks {
        /// Links in the file.
        count: usize,
        /// The bound.
        max: usize,
    },
    /// More spheres than the engines hold.
    #[error("more than {max} spheres")]
    TooManySpheres {
        /// The bound.
        max: usize,
    },
    /// `collision_sphere_buffer` of another shape.
    #[error("collision_sphere_buffer must be a number, or map link names to numbers")]
    Buffer,
    /// A radius the buffer makes negative.
    #[error("link {0}: collision_sphere_buffer makes a radius negative")]
    NegativeRadius(String),
}

impl SphereSet {
    /// The set as a cuRobo `collision_spheres` file (which [`Self::parse`] reads back the same),
    /// after a comment line.
    pub fn to_yaml(&self, comment: &str) -> String {
        let mut out = format!("# {}\ncollision_spheres:\n", comment.replace('\n', " "));
        for l in &self.links {
            let empty = if l.spheres.is_empty() { " []" } else { "" };
            out += &format!("  \"{}\":{empty}\n", l.name);
            for (c, r) in &l.spheres {
                out += &format!("    - center: [{}, {}, {}]\n      radius: {}\n", c.x, c.y, c.z, r);
            }
        }
        out
    }

    /// Spheres over every link.
    pub fn total(&self) -> usize {
        self.links.iter().map(|l| l.spheres.len()).sum()
    }

    /// Reads the sphere file `path` (either nesting; a sphere file it names too) where `access`
    /// allows, refusing it whole with the reason.
    pub fn load(path: &Path, access: &Access) -> Result<Self, SphereFileError> {
        let text = read_bounded(path, MAX_FILE_BYTES, access)?;
        Self::parse(&text, &path.display().to_string(), path.parent(), access)
    }

    /// Parses a sphere file's text (`file` names it in errors); `dir` resolves a robot
    /// configuration's sphere file name (None: refused).
    pub fn parse(text: &str, file: &str, dir: Option<&Path>, access: &Access) -> Result<Self, SphereFileError> {
        let file = crate::registry::short_path(Path::new(file));
        let doc = crate::yaml::parse(text, LIMITS).map_err(|why| SphereFileError::Yaml { file: file.clone(), why })?;
        let shape = |at: Mark, what: Shape| SphereFileError::Shape { file: file.clone(), at, what };
        let top = doc.as_map().ok_or(shape(doc.at, Shape::NotAMapping))?;
        if let Some((k, _)) = top.iter().find(|(k, _)| !matches!(k.as_str(), Some("collision_spheres" | "robot_cfg"))) {
            return Err(shape(k.at, Shape::UnknownTop));
        }
        if let Some(spheres) = doc.get("collision_spheres") {
            if spheres.as_str().is_some() {
                return Err(shape(spheres.at, Shape::NoFolder));
            }
            return links(spheres).map_err(|(at, what)| shape(at, what));
        }
        let cfg = doc.get("robot_cfg").ok_or(shape(doc.at, Shape::NoSpheres))?;
        let kinematics = cfg.get("kinematics").filter(|k| k.as_map().is_some()).ok_or(shape(cfg.at, Shape::NoKinematics))?;
        let mut set = match kinematics.get("collision_spheres") {
            None => return Err(shape(kinematics.at, Shape::NoSpheres)),
            Some(named) if named.as_str().is_some() => {
                let dir = dir.ok_or(shape(named.at, Shape::NoFolder))?;
                let set = Self::load_named(&dir.join(named.as_str().unwrap_or_default()), access)?;
                robot_rules(kinematics, set).map_err(|(at, what)| shape(at, what))?
            }
            Some(inline) => {
                let set = links(inline).map_err(|(at, what)| shape(at, what))?;
                robot_rules(kinematics, set).map_err(|(at, what)| shape(at, what))?
            }
        };
        set.notes.extend(kinematics_notes(kinematics));
        Ok(set)
    }

    /// A sphere file a robot configuration names: only `collision_spheres` at its top.
    fn load_named(path: &Path, access: &Access) -> Result<Self, SphereFileError> {
        let text = read_bounded(path, MAX_FILE_BYTES, access)?;
        let file = crate::registry::short_path(path);
        let doc = crate::yaml::parse(&text, LIMITS).map_err(|why| SphereFileError::Yaml { file: file.clone(), why })?;
        let shape = |at: Mark, what: Shape| SphereFileError::Shape { file: file.clone(), at, what };
        match (doc.as_map().map(<[_]>::len), doc.get("collision_spheres")) {
            (Some(1), Some(v)) if v.as_map().is_some() => links(v).map_err(|(at, what)| shape(at, what)),
            _ => Err(shape(doc.at, Shape::NamedNotPlain)),
        }
    }
}

/// A refusal inside the content: where, and what.
type Fault = (Mark, Shape);

/// The links of a `collision_spheres` mapping.
fn links(v: &Node) -> Result<SphereSet, Fault> {
    let map = v.as_map().ok_or((v.at, Shape::NotLinks))?;
    if map.len() > MAX_LINKS - 1 {
        return Err((v.at, Shape::TooManyLinks { count: map.len(), max: MAX_LINKS - 1 }));
    }
    let mut out = SphereSet::default();
    for (k, list) in map {
        let name = k.as_str().filter(|n| is_frame_id(n)).ok_or((k.at, Shape::LinkName))?;
        if out.links.iter().any(|l| l.name == name) {
            return Err((k.at, Shape::LinkTwice(name.to_string())));
        }
        let items = list.as_seq().ok_or((list.at, Shape::NotAList(name.to_string())))?;
        if out.total() + items.len() > MAX_SPHERES - 1 {
            return Err((list.at, Shape::TooManySpheres { max: MAX_SPHERES - 1 }));
        }
        let spheres = items
            .iter()
            .enumerate()
            .map(|(index, s)| sphere(s).map_err(|(at, why)| (at, Shape::Sphere { link: name.to_string(), index, why })))
            .collect::<Result<_, _>>()?;
        out.links.push(LinkSpheres { name: name.to_string(), spheres });
    }
    Ok(out)
}

/// What cuRobo does with a configuration's spheres besides reading them: the buffer added to
/// every radius, and only the `collision_link_names` links (when given).
fn robot_rules(kinematics: &Node, set: SphereSet) -> Result<SphereSet, Fault> {
    let (mut buffer, mut per_link) = (None, Vec::new());
    if let Some(b) = kinematics.get("collision_sphere_buffer") {
        match (b.as_f64(), b.as_map()) {
            (Some(x), _) if x.is_finite() && x.abs() <= MAX_RADIUS as f64 => buffer = Some(x as f32),
            (None, Some(pairs)) => {
                for (k, v) in pairs {
                    let x = v.as_f64().filter(|x| x.is_finite() && x.abs() <= MAX_RADIUS as f64).ok_or((v.at, Shape::Buffer))?;
                    per_link.push((k.as_str().ok_or((k.at, Shape::Buffer))?.to_string(), x as f32));
                }
            }
            _ => return Err((b.at, Shape::Buffer)),
        }
    }
    let mut out = rebuffer(set, buffer, &per_link).map_err(|what| (kinematics.at, what))?;
    if let Some(names) = kinematics.get("collision_link_names").and_then(Node::as_seq) {
        let wanted: Vec<&str> = names.iter().filter_map(Node::as_str).collect();
        let before = out.links.len();
        out.links.retain(|l| wanted.contains(&l.name.as_str()));
        let dropped = before - out.links.len();
        if dropped > 0 {
            out.notes.push(format!("{dropped} links of the sphere file are not in collision_link_names and are left out"));
        }
        let bare = wanted.iter().filter(|w| !out.links.iter().any(|l| l.name == **w)).count();
        if bare > 0 {
            out.notes.push(format!("{bare} links of collision_link_names have no spheres (extra_collision_spheres are not simulated)"));
        }
    }
    Ok(out)
}

/// The set with `buffer` (or the link's own, a later entry winning) added to every radius; a
/// radius it makes negative is refused.
fn rebuffer(mut set: SphereSet, buffer: Option<f32>, per_link: &[(String, f32)]) -> Result<SphereSet, Shape> {
    for l in &mut set.links {
        let add = per_link.iter().rev().find(|(n, _)| *n == l.name).map(|(_, b)| *b).or(buffer).unwrap_or(0.0);
        for s in &mut l.spheres {
            s.1 += add;
            if s.1 < 0.0 {
                return Err(Shape::NegativeRadius(l.name.clone()));
            }
        }
    }
    Ok(set)
}

/// The log's words on a configuration's kinematics keys: those a sphere set does not use (by
/// cuRobo's names; any other only counted), and those given twice (the last is used).
fn kinematics_notes(kinematics: &Node) -> Vec<String> {
    let used = ["collision_spheres", "collision_sphere_buffer", "collision_link_names"];
    let pairs = kinematics.as_map().unwrap_or(&[]);
    let mut known: Vec<&str> = Vec::new();
    let mut others = 0;
    for (k, _) in pairs {
        match k.as_str().and_then(|s| CUROBO_KEYS.iter().find(|c| **c == s)) {
            Some(c) if used.contains(c) => {}
            Some(c) if !known.contains(c) => known.push(c),
            Some(_) => {}
            None => others += 1,
        }
    }
    let mut notes = Vec::new();
    if !known.is_empty() || others > 0 {
        let more = if others > 0 { format!(" and {others} other keys") } else { String::new() };
        notes.push(format!("not used here (cuRobo's own): {}{more}", known.join(", ")));
    }
    for (key, at) in kinematics.repeated_keys() {
        let named = CUROBO_KEYS.iter().find(|c| **c == key).copied().unwrap_or("a key");
        notes.push(format!("{named} at {at} is given twice: the last is used, as cuRobo (PyYAML) reads it"));
    }
    notes
}

/// A link name as a TF frame can hold it.
pub fn is_frame_id(name: &str) -> bool {
    let ok = |c: char| c.is_ascii_alphanumeric() || "_/-.".contains(c);
    !name.is_empty() && name.len() <= 256 && name.chars().all(ok)
}

/// One `{center: [x, y, z], radius: r}`: the centre and radius, or where and what is wrong.
fn sphere(v: &Node) -> Result<(Vec3, f32), (Mark, &'static str)> {
    let m = v.as_map().ok_or((v.at, "expected {center: [x, y, z], radius: r}"))?;
    if let Some((k, _)) = m.iter().find(|(k, _)| !matches!(k.as_str(), Some("center" | "radius"))) {
        return Err((k.at, "an unknown key (expected center and radius)"));
    }
    if let Some((_, at)) = v.repeated_keys().first() {
        return Err((*at, "center or radius is given twice"));
    }
    let center = v.get("center").ok_or((v.at, "no center"))?;
    let c: Vec<f64> = center
        .as_seq()
        .filter(|s| s.len() == 3)
        .and_then(|s| s.iter().map(Node::as_f64).collect())
        .ok_or((center.at, "center must be three numbers"))?;
    let c = Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32);
    if !c.is_finite() || c.length() > MAX_OFFSET {
        return Err((center.at, "center must be finite and within 1000 m of the link"));
    }
    let radius = v.get("radius").ok_or((v.at, "no radius"))?;
    let r = radius.as_f64().ok_or((radius.at, "radius must be a number"))? as f32;
    if !(0.0..=MAX_RADIUS).contains(&r) {
        return Err((radius.at, "radius must be in [0, 1000] m"));
    }
    Ok((c, r))
}

#[cfg(test)]
#[path = "sphere_set_tests.rs"]
mod tests;
