/*!
Command-line front end (clap): the scene options shared by every subcommand, lifted into a
validated [`SceneConfig`].
*/

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};

use crate::error::{ParamError, SimError};
use crate::grid::{GridStrategy, DEFAULT_MAX_PER_CELL};
use crate::params::short;
use crate::params::{Preset, SimParams};
use crate::ros::params::settings::{self, SETTINGS};
use crate::ros::start::node_config::NodeConfig;
use crate::ros::start::ros_args::RosArgs;
use crate::sim::{BackendChoice, EngineOptions, GridOptions, SceneConfig};

/// particle_sim: GPU particle simulation (CUDA `particles` sample DEM) as a ROS 2 node.
#[derive(Parser, Debug)]
#[command(version, about, args_conflicts_with_subcommands = true)]
pub struct Cli {
    /// What to do (default: run the ROS 2 node).
    #[command(subcommand)]
    pub command: Option<Command>,
    /// Node options when no subcommand is given.
    #[command(flatten)]
    pub run: RunArgs,
}

/// Subcommands.
#[derive(Subcommand, Debug)]
pub enum Command {
    /// Run the ROS 2 node (the default).
    Run(RunArgs),
    /// Run the simulation offline.
    Simulate(SimulateArgs),
    /// Measure steps per second.
    Bench(BenchArgs),
    /// Run the simulation offline, then write a PNG (or one every K steps).
    Render(RenderArgs),
    /// List the model parameters and node settings with units, ranges and defaults.
    Params(ParamsArgs),
    /// Fit spheres to a robot's URDF collision geometry and print them as a cuRobo
    /// `collision_spheres` file (`particle_sim spheres robot.urdf > robot_spheres.yml`).
    Spheres(SpheresArgs),
}

/// A parser of one of the core's choices: its name ([`std::str::FromStr`]), with the names and
/// their help listed in `--help`.
fn choice<T>(values: &'static [(&'static str, &'static str)]) -> impl clap::builder::TypedValueParser<Value = T>
where
    T: std::str::FromStr<Err = crate::params::ChoiceError> + Clone + Send + Sync + 'static,
{
    use clap::builder::{PossibleValue, PossibleValuesParser, TypedValueParser};
    PossibleValuesParser::new(values.iter().map(|(name, help)| PossibleValue::new(*name).help(*help))).try_map(|s: String| s.parse::<T>())
}

const PRESETS: &[(&str, &str)] = &[
    (
        "pile",
        "the node's scene: the default's block as 2 cm glass beads (Hertz-Mindlin, friction, rolling resistance) that fall into a pile",
    ),
    ("default", "the seed's law in SI units, z up, 16,384 particles of 2 cm in a 1.6 m box on the ground"),
    ("cuda-sample", "the CUDA sample's scene: dimensionless units, y up, box [-1,1]^3, 16,384 particles"),
];
const BACKENDS: &[(&str, &str)] = &[
    ("auto", "a hardware GPU if there is one, else the CPU (a software adapter is slower than the CPU)"),
    ("gpu", "wgpu; an error if there is no adapter"),
    ("cpu", "the CPU reference"),
];
const GRIDS: &[(&str, &str)] =
    &[("sort", "counting sort by cell: particles end in cell order"), ("atomic", "the whitepaper's fixed slots per cell")];

/// Scene options shared by every subcommand.
#[derive(Args, Debug, Clone)]
pub struct SceneArgs {
    /// Named scene [default: pile; bench: cuda-sample, the scene of the sample it is compared
    /// with].
    #[arg(long, value_parser = choice::<Preset>(PRESETS))]
    pub preset: Option<Preset>,
    /// YAML or JSON file of parameters (name: value or [x, y, z]).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Set a parameter: name=value, vectors as x,y,z (repeatable).
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<String>,
    /// Number of particles (default: the preset's).
    #[arg(long)]
    pub particles: Option<u32>,
    /// Backend.
    #[arg(long, value_parser = choice::<BackendChoice>(BACKENDS), default_value = "auto")]
    pub backend: BackendChoice,
    /// The GPU adapter whose name contains this (any case; default: `WGPU_ADAPTER_NAME`, else
    /// the best one).
    #[arg(long)]
    pub adapter: Option<String>,
    /// Grid build strategy.
    #[arg(long, value_parser = choice::<GridStrategy>(GRIDS), default_value = "sort")]
    pub grid: GridStrategy,
    /// Slots per cell of the atomic grid.
    #[arg(long, default_value_t = DEFAULT_MAX_PER_CELL)]
    pub max_per_cell: u32,
    /// Seed of the random resets.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
}

/// `simulate`.
#[derive(Args, Debug)]
pub struct SimulateArgs {
    /// Scene.
    #[command(flatten)]
    pub scene: SceneArgs,
    /// Start from a PLY file (particle count from the file).
    #[arg(long)]
    pub load: Option<PathBuf>,
    /// Steps to run.
    #[arg(long, default_value_t = 1000)]
    pub steps: u64,
    /// Write the final state as PLY.
    #[arg(long)]
    pub save: Option<PathBuf>,
    /// Write statistics as CSV.
    #[arg(long)]
    pub stats: Option<PathBuf>,
    /// Steps between statistics rows.
    #[arg(long, default_value_t = 100)]
    pub stats_every: u64,
}

/// `bench`.
#[derive(Args, Debug)]
pub struct BenchArgs {
    /// Scene (the default bench scene is cuda-sample).
    #[command(flatten)]
    pub scene: SceneArgs,
    /// Timed steps.
    #[arg(long, default_value_t = 2000)]
    pub steps: u32,
    /// Untimed steps first.
    #[arg(long, default_value_t = 300)]
    pub warmup: u32,
    /// Print JSON Lines: one object per configuration as soon as it is measured (the result, or
    /// {"error": ...}).
    #[arg(long)]
    pub json: bool,
    /// Run the sweep (counts x strategies x orders) of the cuda-sample scene.
    #[arg(long)]
    pub sweep: bool,
    /// Largest count of the sweep (default: 16,777,216 on a GPU, 262,144 on the CPU or a
    /// software adapter, where larger counts take minutes each; there each case is also cut to
    /// a few seconds of steps).
    #[arg(long)]
    pub sweep_max: Option<u32>,
    /// Smallest count of the sweep.
    #[arg(long, default_value_t = 0)]
    pub sweep_min: u32,
    /// Sweep only the given --grid (default: both strategies).
    #[arg(long)]
    pub sweep_one_grid: bool,
    /// Collider spheres in the pile (links of 64), besides the parameter's: the cost of a
    /// robot's sphere set and its wrenches.
    #[arg(long, default_value_t = 0, value_parser = clap::value_parser!(u32).range(0..4096))]
    pub spheres: u32,
    /// Dynamic bodies (balls of four particle radii) dropped on the pile at the start: the cost
    /// of free bodies stepped with the particles.
    #[arg(long, default_value_t = 0, value_parser = clap::value_parser!(u32).range(0..=64))]
    pub bodies: u32,
    /// A kernel choice other than the measured default, NAME=VALUE (repeatable): wg_collide,
    /// threads (one|slabs|rows), scan_run (4|8|16), loop_bounds, contact_mask (true|false), and
    /// refit_steps (steps between refits of a folded grid).
    #[arg(long = "tuning", value_name = "NAME=VALUE")]
    pub tuning: Vec<String>,
}

impl BenchArgs {
    /// Applies each `--tuning` to the engine and grid options; the first bad one is refused
    /// with its name and what it takes.
    pub fn apply_tuning(&self, engine: &mut EngineOptions, grid: &mut GridOptions) -> Result<(), CliError> {
        for kv in &self.tuning {
            let bad = |why: &'static str| CliError::Tuning { given: short(kv), why };
            let (k, v) = kv.split_once('=').ok_or_else(|| bad("expected NAME=VALUE"))?;
            let (k, v) = (k.trim(), v.trim());
            if k == "refit_steps" {
                grid.refit_steps = v.parse().ok().filter(|s| *s >= 1).ok_or_else(|| bad("expected a step count >= 1"))?;
            } else {
                engine.tuning.set(k, v)?;
            }
        }
        Ok(())
    }
}

/// Where the camera is and how it colours (`render`, and the node's fixed camera).
#[derive(Args, Debug, Clone)]
pub struct CameraArgs {
    /// Camera position x,y,z (default: above a corner of the box).
    #[arg(long)]
    pub eye: Option<String>,
    /// Point looked at x,y,z (default: the box's centre).
    #[arg(long)]
    pub target: Option<String>,
    /// Colour: by speed, or one fixed colour.
    #[arg(long, default_value = "speed")]
    pub color: String,
}

/// The image's size and field of view (`render`; the node's are its settings `image_width`,
/// `image_height`, `image_fov`).
#[derive(Args, Debug, Clone)]
pub struct ImageArgs {
    /// Image width, pixels.
    #[arg(long, default_value_t = 960)]
    pub width: u32,
    /// Image height, pixels.
    #[arg(long, default_value_t = 540)]
    pub height: u32,
    /// Vertical field of view, degrees.
    #[arg(long, default_value_t = 45.0)]
    pub fov: f32,
}

impl CameraArgs {
    /// The camera for these parameters, `width` x `height` pixels with vertical field of view
    /// `fov` (degrees); errors name the option.
    pub fn camera(&self, p: &SimParams, (width, height, fov): (u32, u32, f32)) -> Result<crate::render::CameraView, CliError> {
        let mut cam = crate::render::Camera::default_for(p, width, height);
        let vec3 = |option: &'static str, s: &str| -> Result<glam::Vec3, CliError> {
            let bad = || CliError::Vec3 { option, text: short(s) };
            let v: Vec<f32> = s.split(',').map(|t| t.trim().parse::<f32>()).collect::<Result<_, _>>().map_err(|_| bad())?;
            match v.as_slice() {
                [x, y, z] if v.iter().all(|c| c.is_finite()) => Ok(glam::Vec3::new(*x, *y, *z)),
                _ => Err(bad()),
            }
        };
        if let Some(e) = &self.eye {
            cam.eye = vec3("eye", e)?;
        }
        if let Some(t) = &self.target {
            cam.target = vec3("target", t)?;
        }
        cam.fov_y_deg = fov;
        let coloring = match self.color.as_str() {
            "speed" => crate::render::Coloring::BySpeed,
            "fixed" => crate::render::Coloring::Fixed,
            other => return Err(CliError::Color(short(other))),
        };
        cam.check(u32::MAX)?;
        Ok(crate::render::CameraView { camera: cam, coloring })
    }
}

/// `params`.
#[derive(Args, Debug)]
pub struct ParamsArgs {
    /// As the Markdown tables README.md holds (a test keeps the two the same).
    #[arg(long)]
    pub markdown: bool,
}

/// `spheres`.
#[derive(Args, Debug)]
pub struct SpheresArgs {
    /// The robot's URDF (xacro already run): meshes behind `package://` are found through
    /// AMENT_PREFIX_PATH, then ROS_PACKAGE_PATH; relative paths next to the file.
    pub urdf: std::path::PathBuf,
    /// Coverage and protrusion tolerance, m (the node's `sphere_fit_tolerance`).
    #[arg(long, default_value_t = crate::robot::DEFAULT_TOLERANCE, value_parser = tolerance)]
    pub tolerance: f64,
    /// Most spheres over the whole robot (the fit coarsens evenly to meet it).
    #[arg(long, default_value_t = crate::layout::MAX_SPHERES - 1)]
    pub budget: usize,
}

/// A fit tolerance within [`crate::robot::TOLERANCE`].
fn tolerance(s: &str) -> Result<f64, String> {
    let (lo, hi) = crate::robot::TOLERANCE;
    match s.parse::<f64>() {
        Ok(t) if (lo..=hi).contains(&t) => Ok(t),
        _ => Err(format!("a tolerance in [{lo}, {hi}] m")),
    }
}

/// `render`.
#[derive(Args, Debug)]
pub struct RenderArgs {
    /// Scene.
    #[command(flatten)]
    pub scene: SceneArgs,
    /// Camera.
    #[command(flatten)]
    pub camera: CameraArgs,
    /// Image size and field of view.
    #[command(flatten)]
    pub image: ImageArgs,
    /// Start from a PLY file.
    #[arg(long)]
    pub load: Option<PathBuf>,
    /// Steps to run before the (last) image.
    #[arg(long, default_value_t = 0)]
    pub steps: u64,
    /// The image file.
    #[arg(long, default_value = "particles.png")]
    pub out: PathBuf,
    /// Also write an image every K steps into --out-dir (frame_000000.png, ...).
    #[arg(long)]
    pub every: Option<u64>,
    /// Folder of the numbered images.
    #[arg(long, default_value = "frames")]
    pub out_dir: PathBuf,
}

/// `run` (the ROS 2 node).
#[derive(Args, Debug, Clone)]
pub struct RunArgs {
    /// Scene.
    #[command(flatten)]
    pub scene: SceneArgs,
    /// Node name.
    #[arg(long, default_value = "particle_sim")]
    pub node_name: String,
    /// Node namespace.
    #[arg(long, default_value = "/")]
    pub namespace: String,
    /// Node settings (`--publish-rate`, `--qos`, ...: one option per row of
    /// `ros::params::settings::SETTINGS`).
    #[command(flatten)]
    pub settings: SettingArgs,
    /// Stop after this many seconds (0: run until Ctrl-C).
    #[arg(long, default_value_t = 0.0)]
    pub duration: f64,
    /// The fixed camera of the camera topics (their size and field of view are the settings
    /// `--image-width`, `--image-height`, `--image-fov`).
    #[command(flatten)]
    pub camera: CameraArgs,
}

impl RunArgs {
    /// The node's configuration for `scene` (resolved from [`Self::scene`]) and the
    /// `--ros-args` that followed the command line.
    pub fn config(&self, scene: SceneConfig, ros: RosArgs) -> Result<NodeConfig, CliError> {
        // The fixed camera's pose at the default size; each frame takes the settings' size.
        let camera = self.camera.camera(&scene.params, (960, 540, 45.0))?;
        Ok(NodeConfig::new(scene, &self.settings.0, self.namespace.clone(), self.node_name.clone(), self.duration, camera, ros)?)
    }
}

/// The node settings given on the command line, `(name, text)`: one option per row of
/// [`SETTINGS`] (`--publish-rate` for `publish_rate`), with its description, range and default
/// from the row, so the command line has no definition of its own.
#[derive(Clone, Debug, Default)]
pub struct SettingArgs(pub Vec<(&'static str, String)>);

impl clap::FromArgMatches for SettingArgs {
    fn from_arg_matches(m: &clap::ArgMatches) -> Result<Self, clap::Error> {
        let given = SETTINGS.iter().filter_map(|s| m.get_one::<String>(s.name).map(|v| (s.name, v.clone()))).collect();
        Ok(Self(given))
    }

    fn update_from_arg_matches(&mut self, m: &clap::ArgMatches) -> Result<(), clap::Error> {
        *self = Self::from_arg_matches(m)?;
        Ok(())
    }
}

impl Args for SettingArgs {
    fn augment_args(mut cmd: clap::Command) -> clap::Command {
        for s in SETTINGS {
            let help = format!("{}: {} (default {:?})", s.describe(), s.constraints(), settings::default_text(s.name));
            cmd = cmd.arg(clap::Arg::new(s.name).long(s.flag()).value_name("VALUE").help(help));
        }
        cmd
    }

    fn augment_args_for_update(cmd: clap::Command) -> clap::Command {
        Self::augment_args(cmd)
    }
}

impl SceneArgs {
    /// Preset, then the config file, then each `--set`, each validated.
    pub fn resolve(&self) -> Result<SceneConfig, CliError> {
        let preset = self.preset.unwrap_or(Preset::Pile);
        let particles = self.particles.unwrap_or(preset.particles());
        // The preset's box, grown past its capacity (a box set by --config or --set wins).
        let mut params = preset.params_for(particles);
        if let Some(path) = &self.config {
            let config = |why| CliError::Config { path: crate::registry::short_path(path), why };
            let text = read_config(path).map_err(|e| config(e.into()))?;
            params.apply_config_text(&text, crate::config_file::ConfigFormat::of(path)).map_err(config)?;
        }
        for kv in &self.set {
            let (k, v) = kv.split_once('=').ok_or_else(|| CliError::Set(short(kv)))?;
            params.set_str(k.trim(), v)?;
        }
        params.validate()?;
        if particles == 0 {
            return Err(CliError::NoParticles);
        }
        if self.max_per_cell == 0 || self.max_per_cell > 64 {
            return Err(CliError::MaxPerCell(self.max_per_cell));
        }
        Ok(SceneConfig {
            params,
            particles,
            particles_given: self.particles.is_some(),
            engine: EngineOptions { backend: self.backend, adapter: self.adapter.clone(), ..EngineOptions::default() },
            grid: GridOptions { strategy: self.grid, max_per_cell: self.max_per_cell, ..GridOptions::default() },
            seed: self.seed,
        })
    }
}

/// Largest `--config` file read, bytes (a parameters file is a few hundred).
pub const MAX_CONFIG_BYTES: u64 = 1 << 20;

/// Reads a `--config` file (a regular file within [`MAX_CONFIG_BYTES`], as the node's
/// `--params-file`); its YAML's nesting is bounded where it is parsed.
pub fn read_config(path: &std::path::Path) -> Result<String, crate::error::ConfigError> {
    Ok(crate::textfile::read_bounded(path, MAX_CONFIG_BYTES, &crate::textfile::Access::anywhere())?)
}

/// A command line that was refused: which option, and why.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// A `--tuning` that is not NAME=VALUE, or whose value is refused.
    #[error("--tuning '{given}': {why}")]
    Tuning {
        /// What was given.
        given: String,
        /// Why.
        why: &'static str,
    },
    /// A kernel choice refused by its name or value.
    #[error(transparent)]
    TuningValue(#[from] crate::stages::TuningError),
    /// A vector option that is not three finite numbers.
    #[error("--{option} '{text}': expected three finite numbers x,y,z")]
    Vec3 {
        /// The option.
        option: &'static str,
        /// What was given.
        text: String,
    },
    /// A `--color` that is neither choice.
    #[error("--color '{0}': expected speed or fixed")]
    Color(String),
    /// A `--set` that is not name=value.
    #[error("--set '{0}': expected name=value")]
    Set(String),
    /// `--particles 0`.
    #[error("--particles: 0 is not a particle count (at least 1)")]
    NoParticles,
    /// `--max-per-cell` out of range.
    #[error("--max-per-cell {0}: expected 1 to 64")]
    MaxPerCell(u32),
    /// A `--config` file that was refused.
    #[error("--config {path}: {why}")]
    Config {
        /// The file.
        path: String,
        /// Why.
        why: ParamError,
    },
    /// A parameter refused.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// The simulation refused (a camera, an engine).
    #[error(transparent)]
    Sim(#[from] SimError),
    /// The node's configuration refused.
    #[error(transparent)]
    Node(#[from] crate::ros::NodeError),
}
