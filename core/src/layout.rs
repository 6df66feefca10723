/*!
Every `#[repr(C)]` struct shared with WGSL, mirrored once from `shaders/common.wgsl`.

`tests/layout.rs` checks each size and member offset against naga's layouter. Particle state on
the GPU is `array<vec4<f32>>` for positions and velocities (`w` unused, 0), i.e. [`glam::Vec4`].
*/

use bytemuck::{Pod, Zeroable};
use glam::{Mat4, UVec3, Vec3, Vec4};

use crate::grid::GridConfig;
use crate::params::SimParams;

/// Cells per block of the scan; the hash counts particles per block too (`SCAN_BLOCK` in
/// `shaders/common.wgsl` and `shaders/scan.wgsl`). Shared by the buffers and the stages.
pub const SCAN_BLOCK: u64 = 1024;

/// Up to this many blocks of cells the scan is one dispatch (`FEW_BLOCKS` in `scan.wgsl`).
pub const FEW_BLOCKS: u64 = 4096;

/// Uniforms of every stage (`SimUniforms` in `common.wgsl`, binding 0 of group 0).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable, PartialEq)]
pub struct SimUniforms {
    /// Gravity, m/s^2.
    pub gravity: Vec3,
    /// Time step, s.
    pub dt: f32,
    /// Lower corner of the world box (also the grid origin), m.
    pub world_min: Vec3,
    /// Particle radius, m.
    pub particle_radius: f32,
    /// Upper corner of the world box, m.
    pub world_max: Vec3,
    /// `exp(-drag*dt)`, the per-step velocity factor.
    pub drag_factor: f32,
    /// Lower corner of the colliders' broad-phase grid, m.
    pub broad_min: Vec3,
    /// 1 / its cell size, 1/m.
    pub broad_inv_cell: f32,
    /// Its cells per axis (0: no collider sphere reaches a particle).
    pub broad_size: UVec3,
    /// Fraction of the normal speed kept at a wall.
    pub wall_restitution: f32,
    /// Grid cells per axis (>= 4); coordinates wrap modulo.
    pub grid_size: UVec3,
    /// Number of particles.
    pub num_particles: u32,
    /// Total number of cells.
    pub num_cells: u32,
    /// Contact spring, 1/s^2.
    pub stiffness: f32,
    /// Contact dashpot, 1/s.
    pub damping: f32,
    /// Tangential dashpot, 1/s.
    pub shear: f32,
    /// Attraction, 1/s^2.
    pub attraction: f32,
    /// 1 / cell size, 1/m.
    pub inv_cell_size: f32,
    /// Slots per cell of the `atomic` grid.
    pub max_per_cell: u32,
    /// Collider spheres (`spheres` buffer).
    pub num_spheres: u32,
    /// Links they belong to (`links` buffer).
    pub num_links: u32,
    /// Mass of one particle, kg.
    pub particle_mass: f32,
    /// Padding to 16 bytes.
    pub _pad0: u32,
    /// Padding to 16 bytes.
    pub _pad1: u32,
    /// The contact law (`contact::ContactModel::code`: 0 the seed's, 1 linear, 2 Hertz–Mindlin).
    pub contact_model: u32,
    /// Coulomb friction between particles.
    pub friction: f32,
    /// Coulomb friction of the walls and colliders.
    pub wall_friction: f32,
    /// Rolling resistance coefficient.
    pub rolling_friction: f32,
    /// linear: normal stiffness kn, N/m; hertz_mindlin: E*, Pa.
    pub normal_stiffness: f32,
    /// Tangential over normal stiffness.
    pub tangential_ratio: f32,
    /// `c` of the dashpots `gamma = c sqrt(m* S)`.
    pub damping_coef: f32,
    /// Density of the particles, kg/m^3 (a particle's mass from its radius).
    pub particle_density: f32,
}

/// Contacts a particle remembers (its tangential springs), one slot each: 12, the most
/// spheres of one size that can touch one (the kissing number). A contact past them (only a
/// polydisperse set can have one) acts without history for that step and is counted.
pub const CONTACT_SLOTS: usize = 12;

/// One remembered contact: the tangential spring (the accumulated tangential displacement) of
/// the contact with `key` (0: an empty slot; particle id + 1; [`WALL_KEY`] + face; or
/// [`COLLIDER_KEY`] + sphere index).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable, PartialEq)]
pub struct ContactSlot {
    /// Tangential displacement, m.
    pub spring: Vec3,
    /// Whom it is with.
    pub key: u32,
}

/// The key of the box's faces (+0..6: -x, +x, -y, +y, -z, +z).
pub const WALL_KEY: u32 = 0xFFFF_FFF0;

/// The key of the collider spheres (+ sphere index).
pub const COLLIDER_KEY: u32 = 0x8000_0000;

/// A particle's contact slots.
pub type ContactHistory = [ContactSlot; CONTACT_SLOTS];

/// Most collider spheres, every link's together (the parameter's sphere is one of them).
pub const MAX_SPHERES: usize = 4096;

/// Most links (sphere sets whose wrench is summed apart; the parameter's sphere is one).
pub const MAX_LINKS: usize = 256;

/// A collider sphere, placed in the simulation's frame (`Collider` in common.wgsl).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable, PartialEq)]
pub struct Collider {
    /// Centre, m.
    pub center: Vec3,
    /// Radius, m (0: none).
    pub radius: f32,
    /// Velocity of its centre, m/s.
    pub velocity: Vec3,
    /// Index of its link.
    pub link: u32,
    /// Angular velocity of its body, rad/s: its surface moves at `velocity + spin x arm`.
    pub spin: Vec3,
    /// Padding to 16 bytes.
    pub _pad0: u32,
}

/// A link: the frame its wrench is taken about and expressed in, and its spheres
/// (`Link` in common.wgsl).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable, PartialEq)]
pub struct Link {
    /// Origin of the link frame, m.
    pub origin: Vec3,
    /// Its first sphere.
    pub first: u32,
    /// Orientation of the link frame (quaternion x, y, z, w: link to simulation frame).
    pub rotation: Vec4,
    /// Its spheres: `first..first + count`.
    pub count: u32,
    /// Padding to 16 bytes.
    pub _pad0: u32,
    /// Padding to 16 bytes.
    pub _pad1: u32,
    /// Padding to 16 bytes.
    pub _pad2: u32,
}

/// A force and a torque, or their impulses (`Wrench` in common.wgsl).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable, PartialEq)]
pub struct Wrench {
    /// Force (N) or impulse (N s).
    pub force: Vec3,
    /// Padding.
    pub _pad0: f32,
    /// Torque (N m) or angular impulse (N m s).
    pub torque: Vec3,
    /// Padding.
    pub _pad1: f32,
}

/// An entity as the GPU steps it (`EntityBody` in common.wgsl): its state (the link frame's
/// pose, the centre of mass's velocity, the angular velocity), its mass properties, and where
/// its link and spheres are packed. `entities::dynamics` is its CPU twin.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable, PartialEq)]
pub struct EntityBody {
    /// Origin of the link frame, m.
    pub position: Vec3,
    /// Mass, kg.
    pub mass: f32,
    /// Orientation (quaternion x, y, z, w: link to simulation frame).
    pub orientation: Vec4,
    /// Velocity of the centre of mass, m/s.
    pub velocity: Vec3,
    /// 0 static, 1 kinematic, 2 dynamic.
    pub motion: u32,
    /// Angular velocity, rad/s.
    pub spin: Vec3,
    /// Its link.
    pub link: u32,
    /// Centre of mass in the link frame, m.
    pub com: Vec3,
    /// Its first sphere.
    pub first: u32,
    /// First column of the inertia tensor about the centre of mass, link axes, kg m^2.
    pub inertia_x: Vec3,
    /// Its spheres: `first..first + count`.
    pub count: u32,
    /// Second column.
    pub inertia_y: Vec3,
    /// The farthest point of its spheres from its centre of mass, m (the pairs' broad phase).
    pub reach: f32,
    /// Third column.
    pub inertia_z: Vec3,
    /// Padding to 16 bytes.
    pub _pad1: u32,
    /// Acceleration of the centre of mass in the last step, m/s^2.
    pub accel: Vec3,
    /// Padding to 16 bytes.
    pub _pad2: u32,
    /// Angular acceleration in the last step, rad/s^2.
    pub angular_accel: Vec3,
    /// Padding to 16 bytes.
    pub _pad3: u32,
}

/// The entities' contact laws and count (`EntityLaw` in common.wgsl).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable, PartialEq)]
pub struct EntityLaw {
    /// Walls: stiffness per kg (1/s^2), dashpot per kg (1/s), Coulomb friction, unused.
    pub walls: Vec4,
    /// Body pairs, the same.
    pub pairs: Vec4,
    /// Entities (at most `entities::MAX_ENTITIES`, one workgroup).
    pub count: u32,
    /// Padding to 16 bytes.
    pub _pad0: u32,
    /// Padding to 16 bytes.
    pub _pad1: u32,
    /// Padding to 16 bytes.
    pub _pad2: u32,
}

/// The colliders' broad-phase grid as the shaders see it (`broad_*` of [`SimUniforms`]); its
/// table and lookups are `bodies::Bodies`'.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Broad {
    /// Lower corner, m.
    pub min: Vec3,
    /// 1 / cell size, 1/m.
    pub inv_cell: f32,
    /// Cells per axis (0: no sphere reaches the world box).
    pub size: UVec3,
}

impl SimUniforms {
    /// Packs the parameters, the grid, the colliders' broad phase and their (spheres, links)
    /// counts for the shaders (`bodies::Bodies::uniforms` gives them all).
    pub fn new(p: &SimParams, grid: &GridConfig, b: &Broad, (spheres, links): (u32, u32), n: u32) -> Self {
        let law = crate::contact::constants(p.contact_model, p);
        Self {
            gravity: p.gravity,
            dt: p.dt,
            world_min: p.world_min,
            particle_radius: p.particle_radius,
            world_max: p.world_max,
            drag_factor: (-p.drag * p.dt).exp(),
            broad_min: b.min,
            broad_inv_cell: b.inv_cell,
            broad_size: b.size,
            wall_restitution: p.wall_restitution,
            grid_size: grid.size,
            num_particles: n,
            num_cells: grid.num_cells(),
            stiffness: p.stiffness,
            damping: p.damping,
            shear: p.shear,
            attraction: p.attraction,
            inv_cell_size: 1.0 / grid.cell_size,
            max_per_cell: grid.max_per_cell,
            num_spheres: spheres,
            num_links: links,
            particle_mass: p.particle_mass(),
            _pad0: 0,
            _pad1: 0,
            contact_model: p.contact_model.code(),
            friction: p.friction,
            wall_friction: p.wall_friction,
            rolling_friction: p.rolling_friction,
            normal_stiffness: law.normal_stiffness,
            tangential_ratio: law.tangential_ratio,
            damping_coef: law.damping_coef,
            particle_density: p.particle_density,
        }
    }
}

/// Uniforms of the cloud's pack stage (`PackUniforms` in `common.wgsl`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable, PartialEq, Default)]
pub struct PackUniforms {
    /// Particles.
    pub n: u32,
    /// 4-byte words a point.
    pub words: u32,
    /// Fields after x y z: 1 speed, 2 rgb, 4 velocity, 8 spin, 16 radius (`PACK_*` in `pack.wgsl`).
    pub fields: u32,
    /// 1: a subset (each particle at the point its id's table entry gives); 0: every particle.
    pub subset: u32,
    /// The radius of a particle without a spin of its own, m.
    pub radius: f32,
    /// 1: the `spin` binding holds the particles' spins and radii; 0: none (no spin, `radius`).
    pub spins: u32,
    /// Padding to 16 bytes.
    pub _pad0: u32,
    /// Padding to 16 bytes.
    pub _pad1: u32,
}

/// One workgroup's share of a state's statistics (`StatsPartial` in `common.wgsl`), added up on
/// the host ([`crate::stages::stats`]).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable, PartialEq, Default)]
pub struct StatsPartial {
    /// Sums of x, y, z; w: the sum of 0.5 |v|^2.
    pub sum: Vec4,
    /// Smallest x, y, z; w: particles with a non-finite position or velocity.
    pub lo: Vec4,
    /// Largest x, y, z; w: the largest |v|^2.
    pub hi: Vec4,
}

/// Uniforms of the renderer (`RenderUniforms` in `common.wgsl`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable, PartialEq)]
pub struct RenderUniforms {
    /// World to clip space.
    pub view_proj: Mat4,
    /// Camera right axis in world space.
    pub camera_right: Vec3,
    /// Particle radius, m.
    pub radius: f32,
    /// Camera up axis in world space.
    pub camera_up: Vec3,
    /// Speed mapped to the top of the colour map, m/s (0: fixed colour).
    pub max_speed: f32,
    /// Camera position, m.
    pub camera_pos: Vec3,
    /// Number of particles.
    pub num_particles: u32,
    /// Direction towards the light (unit).
    pub light_dir: Vec3,
    /// 0: fixed colour, 1: colour by speed.
    pub color_mode: u32,
    /// Lower corner of the box outline, m.
    pub box_min: Vec3,
    /// Collider spheres drawn.
    pub num_spheres: u32,
    /// Upper corner of the box outline, m.
    pub box_max: Vec3,
    /// Padding.
    pub _pad1: f32,
}
