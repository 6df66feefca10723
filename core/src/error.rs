/*!
Error types of the library (thiserror). `anyhow` is used only by `main.rs`.
*/

use thiserror::Error;

/// A parameter or scene setting that was refused. Every variant names the field.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ParamError {
    /// No parameter of that name.
    #[error("unknown parameter '{0}' (see `particle_sim params` for the list)")]
    Unknown(String),
    /// NaN or infinity.
    #[error("{name}: value must be finite (got NaN or infinity)")]
    NotFinite {
        /// Parameter name.
        name: &'static str,
    },
    /// Outside the parameter's range.
    #[error("{name}: {value} is out of range {range}")]
    Range {
        /// Parameter name.
        name: &'static str,
        /// The refused value.
        value: f64,
        /// The allowed range, with unit.
        range: String,
    },
    /// Scalar given for a vector or the other way round.
    #[error("{name}: expected {expected}")]
    Kind {
        /// Parameter name.
        name: &'static str,
        /// What was expected.
        expected: &'static str,
    },
    /// Text that is not a number.
    #[error("{name}: cannot parse '{text}' as a number")]
    Parse {
        /// Parameter name.
        name: &'static str,
        /// The text given.
        text: String,
    },
    /// A value its row refuses (the message names the parameter).
    #[error("{0}")]
    Invalid(String),
    /// A relation between parameters is violated (names the parameters in the message).
    #[error("{0}")]
    Relation(String),
    /// A malformed config file.
    #[error("config file: {0}")]
    Config(String),
}

/// Errors of the simulation engines.
#[derive(Debug, Error)]
pub enum SimError {
    /// Refused parameters.
    #[error(transparent)]
    Param(#[from] ParamError),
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
}

/// Errors of reading or writing PLY files.
#[derive(Debug, Error)]
pub enum PlyError {
    /// File system error.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// The file is not a PLY file we can read.
    #[error("malformed PLY: {0}")]
    Format(String),
}
