/*!
# particle_sim

The front ends of the particle simulation: the ROS 2 node ([`ros`]), the command line ([`cli`],
`main.rs`) and the benchmark driver ([`mod@bench`]). The simulation itself is the
`particle_sim_core` crate (`core/`), which knows no ROS, DDS or command line: the compiler keeps
that layer below this one. Its modules are re-exported here under their own names
(`particle_sim::sim`, `particle_sim::params`, ...), so front ends and tests name them as before.

## Code map

Layers point one way, top to bottom: front ends → `sim` (the `Simulation` facade) → engines →
model; `core/src/lib.rs` maps everything below the front ends.

- [`cli`]: clap arguments, lifted into validated configurations; [`params_table`]: the
  parameter tables `particle_sim params` prints (and README.md holds); `main.rs`: the entry, the only
  reader of the environment besides [`ros`] (for the ROS variables) and the only `anyhow` user.
- [`mod@bench`]: `particle_sim bench`, one configuration or the sweep; kernel choices come in
  through the facade ([`sim::Tuning`]).
- [`ros`]: the only module that knows ros2-client and wire types, in rooms that import only
  the rooms below them: `ros::wire` (every message, service, TF and marker type; each topic's
  QoS; names after namespace and remapping), `ros::params` (the settings' rows, the one atomic
  apply, the typed refusals and their reply text, `--params-file`, the sphere-file reader, the
  parameter services), `ros::start` (`--ros-args`, the participant's environment, the
  validated start configuration), `ros::services` (simulation_interfaces control and entities, the node's commands),
  `ros::inputs` (subscriptions, collider bodies: sphere-set links and single spheres on TF
  frames and pose topics, the TF buffer, the kinematic entities' pose topics), `ros::outputs` (one file per periodic output, and the
  one timer rule: the cloud, packed by the engine into the message's buffer and written on its
  own thread; the camera and depth points; stats and status; markers; the node's TF frames; the
  contact wrench of every link; `/clock`), and `ros::node`, which sets them up and runs the
  loop. It runs on RustDDS 0.15.1 and ros2-client 0.12.1, patched where named in
  `vendor/rustdds/PATCHED.md` and `vendor/ros2-client/PATCHED.md`. `ros_package/` is its
  colcon/ament package.
- `bench/` (the `particle_sim_bench` crate): benchmark programs (`cloud_cost`) beside the
  benchmark scripts.

What a change touches:
- a new model parameter: its row in the model's `parameter_table!` (`core/src/params.rs`: field,
  both presets' values, kind and range, unit, description); the uniform in `layout.rs` and
  `core/shaders/common.wgsl` if a shader uses it, and its line in `msg/msg/SimParams.msg`
  (checked byte for byte against the registry by `tests/e2e/test_wire.py`). The node's
  declarations, topics, services, descriptions and validation follow the row.
- a new node setting: its row in the settings' `parameter_table!`
  (`src/ros/params/settings.rs`: typed field, default, kind and range, unit, description,
  read-only); the command line, `--ros-args -p`, the declarations, `describe_parameters` and
  validation all read that row, and the code uses the typed field (`settings.publish_rate`).
- a new periodic output: one file under `src/ros/outputs/` implementing `Output`, and one line
  of `outputs!` in `src/ros/outputs/mod.rs` (`docs/architecture.md` shows the diff).
- Both tables are rows of one schema, `registry::Spec` with its `Kind` and typed `Value`;
  `ros::params::spec` finds any parameter's row and `ros::params::apply` is the one atomic apply
  (and the one writer of ros2-client's parameter store).

## Invariants

- The node never panics in its loop and never publishes a non-finite point; a refused change
  (from any source) leaves everything as it was.
- `particle_sim_core` depends on no ROS, DDS or CLI crate (`cargo tree -p particle_sim_core`).
*/
#![warn(missing_docs)]

pub use particle_sim_core::{
    bodies, camera, config_file, cpu, engine, entities, error, gpu, grid, layout, params, particles, ply, pointcloud, realtime, registry,
    render, robot, scene, sim, sphere_set, stages, stats, textfile, yaml,
};

pub mod bench;
pub mod cli;
pub mod params_table;
pub mod ros;
