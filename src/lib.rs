/*!
# particle_sim

A uniform-grid DEM particle simulation after NVIDIA's CUDA sample `particles` (S. Green), in wgpu
compute shaders with a CPU reference, published as a ROS 2 node.

## Code map

Layers point one way, top to bottom: front ends → [`sim`] → engines → model.

- Front ends: [`cli`] (clap, lifted into validated configurations), [`mod@bench`] (the benchmark
  driver), [`ros`] (the node), and `main.rs` (the only reader of the environment besides `ros/`
  for the ROS variables, and the only `anyhow` user).
- [`sim`]: [`sim::Simulation`], the one entry point of every front end. It owns the parameters,
  the grid, the step counter and the scene logic; opens the engine ([`sim::EngineOptions`]:
  backend, [`stages::Tuning`], adapter); reaches what only the GPU engine has (stage times,
  rendering from its buffers) by downcasting, so the engine trait stays backend-free.
- Engines: [`engine`] (the [`engine::Engine`] trait, which names no backend, and each backend's
  refit-sample rule), [`cpu`] (the reference, one file per shader stage with the same stem:
  `cpu/hash.rs` ↔ `shaders/hash.wgsl`; it needs no GPU), [`gpu`] (device, buffers, shader
  sources, the GPU engine), [`stages`] (the Rust wrapper of each shader stage, same stem again,
  and the `StepPipeline` that records whole steps; the kernel choices are [`stages::Tuning`],
  passed by the caller).
- [`realtime`]: the node's count on the CPU reference, measured at start.
- [`render`]: sphere-impostor images, drawn from the GPU engine's buffers or from host particles
  on a device of its own (the CPU backend's path; it needs a Vulkan driver all the same).
- Model: [`grid`] (the loose uniform grid; `grid/fit.rs` folds it for where the particles are and
  schedules refits), [`layout`] (every `#[repr(C)]` struct and constant shared with WGSL,
  mirroring `shaders/common.wgsl`), [`scene`] (resets, the ball drop), [`params`] (every model
  parameter: name, unit, range, presets, validation; [`config_file`] reads the CLI's `--config`
  into them), [`particles`] (the particle data every layer
  passes), [`ply`], [`stats`], [`textfile`] (bounded reads of the files users hand in), [`pointcloud`] (particles → PointCloud2 bytes, no DDS), [`error`].
- [`ros`]: the only module that knows ros2-client and wire types. `ros::settings` defines each
  node setting once; `ros::params` applies any set of changes to the one store (the
  simulation's parameters and the node settings) atomically; `ros::config` is the validated
  start configuration (`ros::params_file` reads `--params-file`); `node` sets up and runs the
  loop (`pacing`, `publish`, `inputs`, `topics`, `param_services`, `control`: the
  simulation_interfaces services, `commands`: reset/drop/count services, `colliders`: the
  spheres on TF frames and pose topics, `tf`: TF types, the node's frames and the TF buffer,
  `markers`: the spheres and the box for RViz; wire types in `msgs` and `srvs`). It runs on RustDDS 0.15.1 and ros2-client 0.12.1, patched where named in
  `vendor/rustdds/PATCHED.md` and `vendor/ros2-client/PATCHED.md`. `ros_package/` is its
  colcon/ament package.

What a change touches:
- a new model parameter: its row in `params::PARAMS`, its field, slot and preset values in
  `params.rs`; the `SimParams` message (`msg/msg/SimParams.msg`, `ros/msgs.rs`); the uniform in
  `layout.rs` and `shaders/common.wgsl` if a shader uses it. The node's declarations, topics,
  services, descriptions and validation follow `PARAMS` (as before the redesign).
- a new node setting: one row in `ros::settings::SETTINGS` (with its name constant, and a typed
  accessor where the loop uses the value); the command line, `--ros-args -p`, the declarations,
  `describe_parameters` and validation all read that row. Before: 8 places in 4 files (a clap
  field, a name constant, a maximum, a parse arm, a second description table, a settings field,
  a declare call, an apply arm).

## Invariants

- Stage order of one step (both backends): hash (count + rank, or clear + slots; on the GPU also
  the scan's per-block totals), scan, reorder
  (sorted grid only), collide, integrate. The GPU fuses integrate and the next step's hash into
  collide (`stages/mod.rs` says when the hash stage still runs); the CPU twin of each stage
  computes the same thing on the same layout, so a test can name the first stage where GPU and
  CPU diverge.
- Particles are stored in cell order after a sorted step; `ids` follow them (on the GPU inside the
  positions' w, the ranks inside the velocities' w: `gpu::buffers::pack_pos`). Nothing outside an
  engine relies on storage order.
- Parameters are validated before they reach an engine; a refused change leaves everything as it
  was. The node never panics in its loop and never publishes a non-finite point.
*/
#![warn(missing_docs)]

pub mod bench;
pub mod cli;
pub mod config_file;
pub mod cpu;
pub mod engine;
pub mod error;
pub mod gpu;
pub mod grid;
pub mod layout;
pub mod params;
pub mod particles;
pub mod ply;
pub mod pointcloud;
pub mod realtime;
pub mod render;
pub mod ros;
pub mod scene;
pub mod sim;
pub mod stages;
pub mod stats;
pub mod textfile;
