/*!
# particle_sim_core

The simulation: a uniform-grid DEM after NVIDIA's CUDA sample `particles` (S. Green), in wgpu
compute shaders (this crate's `shaders/`) with a CPU reference of the same stages. This crate
knows no ROS, DDS or command line (its Cargo.toml names none of them); the node and the CLI (the
`particle_sim` crate) sit on top of it. It builds, tests and packages alone: its shaders and
tests (`tests/`: physics, pinned trajectories, GPU against CPU) are inside it.

## Code map

Layers point one way, top to bottom: [`sim`] → engines → model.

- [`sim`]: [`sim::Simulation`], the one entry point of every front end. It owns the parameters,
  the grid, the step counter and the scene logic; opens the engine ([`sim::EngineOptions`]:
  backend, [`sim::Tuning`], adapter); reaches what only the GPU engine has (stage times,
  rendering from its buffers) by downcasting, so the engine trait stays backend-free.
  [`realtime`]: the node's count on the CPU reference, measured at start.
- Engines: [`engine`] (the [`engine::Engine`] trait, which names no backend, and each backend's
  refit-sample rule), [`cpu`] (the reference, one file per shader stage with the same stem:
  `cpu/hash.rs` ↔ `shaders/hash.wgsl`, `cpu/wrench.rs` ↔ `shaders/wrench.wgsl`; it needs no GPU), [`gpu`] (device, buffers, shader
  sources, the state on the GPU, the GPU engine, its asynchronous readback and its clouds), [`stages`] (the Rust wrapper of each shader stage, same stem again,
  the `StepPipeline` that records whole steps, and each stage's binding tables
  (`stages::SHADER_TABLES`: the one list of a layout's bindings that the layout, the bind groups
  and the shader check read); the kernel choices are [`stages::Tuning`], passed by the caller).
- [`contact`]: the contact laws (`contact_model`: the seed's `cuda_sample`, `linear`,
  `hertz_mindlin`) and the constants each derives; [`materials`]: the named materials that set
  them. The granular laws' stages are `cpu/granular.rs` ↔ `shaders/granular.wgsl` (with their
  law in `common.wgsl` and their wrench in `wrench.wgsl`); their per-particle state (spin,
  radius, [`layout::CONTACT_SLOTS`] contact slots) follows the particle through the sort.
- [`bodies`]: the collider bodies (links, each a set of spheres with its frame), packed with the
  broad phase both engines read; [`entities`]: free bodies (static, kinematic, dynamic: a mass,
  an inertia, spheres), made from a URDF body (`entities/spawn.rs`) and stepped after each
  particle step on the wrench the engine summed (`entities/dynamics.rs`, the rule and the CPU
  twin of `shaders/entities.wgsl` ↔ `stages/entities.rs`, where the GPU steps them itself in
  batches; `entities/table.rs` is what it is given and gives back; the simulation's side is
  `sim/entities.rs`), their spheres packed after the robot's links; [`sphere_set`]: cuRobo's `collision_spheres` files, read into
  links of spheres.
- [`camera`]: the pinhole camera (pose, field of view, image size) images are drawn through.
- [`render`]: sphere-impostor images, drawn from the GPU engine's buffers or from host particles
  on a device of its own (the CPU backend's path; it needs a Vulkan driver all the same).
- Model: [`grid`] (the loose uniform grid; `grid/fit.rs` folds it for where the particles are and
  schedules refits), [`layout`] (every `#[repr(C)]` struct and constant shared with WGSL,
  mirroring `shaders/common.wgsl`), [`scene`] (resets, the ball drop, divergence), [`registry`]
  (the one schema of every parameter, model and node: `Spec` rows, `Kind`, typed `Value`, the
  one text/JSON/YAML/range check, the typed refusals, and `parameter_table!`, which makes each
  table from its rows), [`params`] (the model's rows: `SimParams`, the presets, the
  relations; [`config_file`] reads the CLI's `--config` into them), [`particles`] (the particle data every layer passes), [`ply`],
  [`stats`] (a state's summary for the stats message; each engine computes it where the state
  is, `shaders/stats.wgsl` ↔ `cpu/stats.rs`: the GPU reduces it and reads a few kB back),
  [`pointcloud`] (the PointCloud2 payload's layout, subset rule, request and result; each
  engine packs it, `shaders/pack.wgsl` ↔ `cpu/pack.rs`, into the caller's message buffer; no DDS), [`textfile`] (the files users hand in:
  regular files only, their size checked before reading, and, where the caller says, only from
  allowed directories), [`yaml`] (the one YAML reader: libyaml's events into nodes that know
  their line and column, depth and node bounds, aliases counted as what they repeat, no tags,
  errors that never quote the text), [`error`].

## Invariants

- Stage order of one step (both backends): hash (count + rank, or clear + slots; on the GPU also
  the scan's per-block totals), scan, reorder (sorted grid only), collide, integrate, then the
  colliders' wrench (on the state collide read, so each contact is the one the particle felt). The GPU
  fuses integrate and the next step's hash into collide (`stages/mod.rs` says when the hash
  stage still runs); the CPU twin of each stage computes the same thing on the same layout, so a
  test can name the first stage where GPU and CPU diverge. A granular law's step (sorted grid
  only): hash, scan, reorder with the scatter of spins and slots, collide + integrate, wrench.
  With entities, their step follows the wrench; on the GPU's sorted grid it runs in one more
  workgroup of the next step's scan dispatch (the batch's last on its own).
- Particles are stored in cell order after a sorted step; `ids` follow them (on the GPU inside the
  positions' w, the ranks inside the velocities' w: `gpu::state::pack_pos`). Nothing outside an
  engine relies on storage order.
- Parameters are validated before they reach an engine; a refused change leaves everything as it
  was. The library reads no environment variable: tuning and the adapter come from the caller.
*/
#![warn(missing_docs)]

pub mod bodies;
pub mod camera;
pub mod config_file;
pub mod contact;
pub mod cpu;
pub mod engine;
pub mod entities;
pub mod error;
pub mod gpu;
pub mod grid;
pub mod layout;
pub mod materials;
pub mod params;
pub mod particles;
pub mod ply;
pub mod pointcloud;
pub mod realtime;
pub mod registry;
pub mod render;
pub mod robot;
pub mod scene;
pub mod sim;
pub mod sphere_set;
pub mod stages;
pub mod stats;
pub mod textfile;
pub mod yaml;
