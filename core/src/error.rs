/*!
Error types of the library (thiserror). `anyhow` is used only by `main.rs`.
*/

use thiserror::Error;

use crate::registry::ValueError;

/// A model parameter (or a set of them) that was refused. Every variant names the parameter.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ParamError {
    /// No parameter of that name.
    #[error("unknown parameter '{0}' (see `particle_sim params` for the list)")]
    Unknown(String),
    /// A value its row refuses.
    #[error(transparent)]
    Value(#[from] ValueError),
    /// A relation between parameters is violated.
    #[error(transparent)]
    Relation(#[from] Relation),
    /// A `--config` file that cannot be read as parameters.
    #[error(transparent)]
    Config(#[from] ConfigError),
}

/// A relation between model parameters that a set would break (each value alone is fine).
#[derive(Debug, Error, Clone, PartialEq)]
pub enum Relation {
    /// The box's lower corner is not below its upper one.
    #[error("world_min {lo} must be below world_max {hi} on every axis")]
    BoxInverted {
        /// `world_min`.
        lo: glam::Vec3,
        /// `world_max`.
        hi: glam::Vec3,
    },
    /// A particle does not fit the box.
    #[error("particle_radius {radius} does not fit the world box (smallest side {side})")]
    RadiusDoesNotFit {
        /// `particle_radius`.
        radius: f32,
        /// The box's smallest side.
        side: f32,
    },
    /// The box spans more cells than allowed.
    #[error(
        "the world box spans {cells} cells of one particle diameter; at most {max:e} are allowed (raise particle_radius or shrink the box)"
    )]
    TooManyCells {
        /// Its cells.
        cells: f32,
        /// The bound.
        max: f32,
    },
    /// `radius_min` outside `[particle_radius / 2, particle_radius]`.
    #[error("radius_min {radius_min} must be 0 or within [particle_radius/2, particle_radius] = [{}, {radius}]", radius / 2.0)]
    RadiusRatio {
        /// `radius_min`.
        radius_min: f32,
        /// `particle_radius`.
        radius: f32,
    },
    /// Polydisperse radii asked of the seed's law, which has one radius.
    #[error("radius_min {radius_min}: polydisperse radii need a granular contact_model (linear or hertz_mindlin); the cuda_sample law has one radius (set radius_min 0)")]
    PolydisperseSeed {
        /// `radius_min`.
        radius_min: f32,
    },
    /// A dt that does not resolve a granular contact in enough steps.
    #[error("dt {dt} s is above the stable {max:.3e} s of this contact law (a contact must last 20 steps); lower dt, or the stiffness")]
    ContactUnresolved {
        /// `dt`.
        dt: f32,
        /// The largest stable dt.
        max: f32,
    },
    /// `dt * sqrt(stiffness) > 1`: the explicit contact spring diverges.
    #[error("dt*sqrt(stiffness) = {value:.3} > 1: the explicit contact spring is unstable; lower dt or stiffness")]
    UnstableSpring {
        /// `dt * sqrt(stiffness)`.
        value: f32,
    },
    /// `dt * damping` (or shear) `> 0.5`: the dashpot overshoots.
    #[error("dt*{name} = {value:.3} > 0.5: the contact dashpot overshoots; lower dt or {name}")]
    Overshoot {
        /// `damping` or `shear`.
        name: &'static str,
        /// `dt` times it.
        value: f32,
    },
}

/// A `--config` file that was refused.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ConfigError {
    /// It could not be read (missing, too large, not text).
    #[error(transparent)]
    File(#[from] crate::textfile::TextFileError),
    /// Not JSON.
    #[error("not JSON: line {line}, column {column}")]
    Json {
        /// Line.
        line: usize,
        /// Column.
        column: usize,
    },
    /// Not YAML (or beyond the reader's bounds).
    #[error(transparent)]
    Yaml(#[from] crate::yaml::YamlError),
    /// Not a mapping of names to values.
    #[error("expected a map of parameter names to values")]
    NotAMap,
    /// A key that is not a string.
    #[error("{at}: a parameter name must be a string")]
    Key {
        /// Where.
        at: crate::yaml::Mark,
    },
    /// A name given twice (a parser would keep one of the two values without a word).
    #[error("'{0}' is given twice")]
    Twice(String),
}

/// A scene command (reset, ball drop) or collider body that was refused.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SceneError {
    /// A loaded particle's radius: negative, or larger than the grid's cell allows.
    #[error(
        "particle {index} has radius {radius}: a radius is at most particle_radius {max} (the grid cell is its diameter) and not negative (0: the law's own)"
    )]
    RadiusOutOfRange {
        /// Its index.
        index: usize,
        /// Its radius.
        radius: f32,
        /// `particle_radius`.
        max: f32,
    },
    /// The ball's radius is out of range.
    #[error("ball_radius: {value} is out of range [1, {max}] particles")]
    BallRadius {
        /// The radius asked for.
        value: u32,
        /// The bound.
        max: u32,
    },
    /// A coordinate that must be finite is not.
    #[error("{0}: value must be finite (got NaN or infinity)")]
    NotFinite(&'static str),
    /// The ball's centre is outside the box.
    #[error("drop_ball center {value} is outside the world box on axis {axis}")]
    OutsideBox {
        /// The coordinate.
        value: f32,
        /// `x`, `y` or `z`.
        axis: &'static str,
    },
    /// Not `grid` or `random`.
    #[error("unknown reset '{0}' (expected grid or random)")]
    UnknownReset(String),
    /// More collider links than the engines hold.
    #[error("{count} collider links: at most {max}")]
    TooManyLinks {
        /// Links given.
        count: usize,
        /// The bound.
        max: usize,
    },
    /// More collider spheres than the engines hold.
    #[error("{count} collider spheres: at most {max}")]
    TooManySpheres {
        /// Spheres given.
        count: usize,
        /// The bound.
        max: usize,
    },
    /// A link's frame that cannot be simulated.
    #[error("link {link}: origin must be finite and rotation a unit quaternion")]
    BadFrame {
        /// The link.
        link: usize,
    },
    /// A sphere that cannot be simulated.
    #[error("link {link}, sphere {sphere}: centre and velocity must be finite, radius in [0, {max}] m")]
    BadSphere {
        /// The link.
        link: usize,
        /// The sphere.
        sphere: usize,
        /// The largest radius.
        max: f64,
    },
    /// A particle count of 0.
    #[error("particle count: 0 is out of range [1, {limit}]")]
    NoParticles {
        /// The most this engine holds.
        limit: u64,
    },
}

/// Errors of the simulation engines.
#[derive(Clone, Debug, Error, PartialEq)]
pub enum SimError {
    /// Refused parameters.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// A refused scene command or collider body.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// No usable GPU adapter.
    #[error(
        "no GPU adapter found ({0}); use --backend cpu, or install a Vulkan driver such as Mesa lavapipe (apt install mesa-vulkan-drivers)"
    )]
    NoAdapter(String),
    /// Rendering cannot run here (the reason says what to install).
    #[error("{0}")]
    Render(String),
    /// The device refused to open.
    #[error("could not open the GPU device: {0}")]
    RequestDevice(String),
    /// A size beyond what the device or the reference can hold.
    #[error("{what}: {value} exceeds the limit {limit} ({why})")]
    TooLarge {
        /// What was too large.
        what: &'static str,
        /// Requested value.
        value: u64,
        /// The limit.
        limit: u64,
        /// Which limit.
        why: String,
    },
    /// The GPU reported an error (validation, out of memory, device lost).
    #[error("GPU error: {0}")]
    Gpu(String),
    /// A state of the wrong size or with non-finite values.
    #[error("invalid state: {0}")]
    State(String),
    /// A contact law this engine or grid does not run.
    #[error("contact_model {model} {why}")]
    Unsupported {
        /// The law's name.
        model: &'static str,
        /// What runs it instead.
        why: &'static str,
    },
}

/// Errors of reading or writing PLY files.
#[derive(Debug, Error)]
pub enum PlyError {
    /// File system error.
    #[error("{path}: {cause}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        cause: std::io::Error,
    },
    /// The file is not a PLY file we can read.
    #[error("malformed PLY: {0}")]
    Format(String),
}
