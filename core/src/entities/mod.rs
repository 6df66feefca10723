/*!
Free bodies in the pile ("entities", as the ROS 2 `simulation_interfaces` standard names the
things a simulator manages): rigid bodies made of spheres, each with a name, a pose, a mass and
an inertia, and a [`Motion`]: static (never moves), kinematic (moves at the twist it is given,
whatever pushes it) or dynamic (integrated under gravity, drag, the particles' contact wrench,
the box walls and the other bodies: [`dynamics`]). [`spawn`] makes one from a URDF body.

An entity's spheres are colliders like a robot link's: both engines push the particles with them
and sum the particles' wrench on them (momentum-exact: the same contacts the particles felt).
The state is the link frame's pose, the centre of mass's velocity and the angular velocity, in
the simulation's frame.
*/

pub mod dynamics;
pub mod spawn;
pub mod table;

use glam::{Mat3, Quat, Vec3};

use crate::bodies::{Body, Sphere};

/// Most spheres one entity may take (a fit beyond it is refused, the whole scene's budget aside).
pub const MAX_ENTITY_SPHERES: usize = 512;
/// Most entities at once.
pub const MAX_ENTITIES: usize = 64;
/// Longest entity name, bytes.
pub const MAX_NAME: usize = 128;

/// How an entity moves.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Motion {
    /// Never moves (its pose can be set; a twist cannot).
    Static,
    /// Moves at the twist it is given; contacts do not move it.
    Kinematic,
    /// Integrated under gravity and its contacts.
    Dynamic,
}

impl Motion {
    /// Its name, for replies and the log.
    pub fn name(self) -> &'static str {
        match self {
            Self::Static => "static",
            Self::Kinematic => "kinematic",
            Self::Dynamic => "dynamic",
        }
    }
}

/// An entity's shape and mass properties, in its link frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Shape {
    /// Spheres: centre in the link frame, radius, m.
    pub spheres: Vec<(Vec3, f32)>,
    /// Mass, kg.
    pub mass: f32,
    /// Centre of mass in the link frame, m.
    pub com: Vec3,
    /// Inertia about the centre of mass, link axes, kg m^2.
    pub inertia: Mat3,
}

impl Shape {
    /// One solid sphere of radius `r` and density `rho`.
    pub fn ball(r: f32, rho: f32) -> Self {
        spawn::of_density(vec![(Vec3::ZERO, r)], rho)
    }
}

/// Where an entity is and how it moves, in the simulation's frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodyState {
    /// Origin of the link frame, m.
    pub position: Vec3,
    /// Orientation of the link frame (link to simulation frame).
    pub orientation: Quat,
    /// Velocity of the centre of mass, m/s.
    pub velocity: Vec3,
    /// Angular velocity, rad/s.
    pub spin: Vec3,
}

impl BodyState {
    /// At rest at `position`, `orientation`.
    pub fn at(position: Vec3, orientation: Quat) -> Self {
        Self { position, orientation, velocity: Vec3::ZERO, spin: Vec3::ZERO }
    }

    /// Where the point `local` of the link frame is, in the simulation's frame.
    pub fn place(&self, local: Vec3) -> Vec3 {
        self.position + self.orientation * local
    }
}

/// One entity.
#[derive(Clone, Debug, PartialEq)]
pub struct Entity {
    /// Its unique name.
    pub name: String,
    /// How it moves.
    pub motion: Motion,
    /// Its spheres and mass.
    pub shape: Shape,
    /// Where it is now.
    pub state: BodyState,
    /// Where it was spawned (what a reset of the spawned entities restores).
    pub spawned: BodyState,
    /// Linear and angular acceleration over the last step, m/s^2 and rad/s^2.
    pub acceleration: (Vec3, Vec3),
    /// Contact impulse (particles, walls, other bodies) since the last [`Entity::take_contact`]:
    /// force and torque about the centre of mass, simulation axes, N s and N m s.
    contact: (Vec3, Vec3),
    /// Simulated time summed over, s.
    contact_time: f64,
}

impl Entity {
    /// A new entity at rest in `state`.
    pub fn new(name: String, motion: Motion, shape: Shape, state: BodyState) -> Self {
        Self {
            name,
            motion,
            shape,
            state,
            spawned: state,
            acceleration: (Vec3::ZERO, Vec3::ZERO),
            contact: (Vec3::ZERO, Vec3::ZERO),
            contact_time: 0.0,
        }
    }

    /// The centre of mass in the simulation's frame.
    pub fn com(&self) -> Vec3 {
        self.state.place(self.shape.com)
    }

    /// The inertia about the centre of mass in the simulation's axes.
    pub fn inertia_world(&self) -> Mat3 {
        let r = Mat3::from_quat(self.state.orientation);
        r * self.shape.inertia * r.transpose()
    }

    /// The velocity of the point `p` of the body.
    pub fn velocity_at(&self, p: Vec3) -> Vec3 {
        self.state.velocity + self.state.spin.cross(p - self.com())
    }

    /// Its spheres as a collider body: frame at the centre of mass (its wrench is about it), in
    /// the link's axes.
    pub fn body(&self) -> Body {
        let s = &self.state;
        let spheres = self
            .shape
            .spheres
            .iter()
            .map(|(c, r)| {
                let center = s.place(*c);
                Sphere { center, radius: *r, velocity: self.velocity_at(center) }
            })
            .collect();
        Body { origin: self.com(), rotation: s.orientation, spheres, spin: s.spin }
    }

    /// The axis-aligned box around its spheres where they are: lower and upper corner.
    pub fn world_bounds(&self) -> (Vec3, Vec3) {
        let start = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
        self.body().spheres.iter().fold(start, |(lo, hi), s| (lo.min(s.center - s.radius), hi.max(s.center + s.radius)))
    }

    /// The mean contact force and torque (about the centre of mass, simulation axes) since the
    /// last take, and the simulated time they are the mean over; the sums start again.
    pub fn take_contact(&mut self) -> (Vec3, Vec3, f64) {
        let (f, t) = std::mem::take(&mut self.contact);
        let dt = std::mem::take(&mut self.contact_time);
        if dt > 0.0 {
            (f / dt as f32, t / dt as f32, dt)
        } else {
            (Vec3::ZERO, Vec3::ZERO, 0.0)
        }
    }

    /// Adds a contact impulse `(j, h)` (N s, N m s) received over `dt` seconds to the sums
    /// [`Self::take_contact`] takes.
    pub(crate) fn add_contact(&mut self, j: Vec3, h: Vec3, dt: f64) {
        self.contact.0 += j;
        self.contact.1 += h;
        self.contact_time += dt;
    }

    /// Back to its spawn state, at rest as it was spawned.
    pub fn respawn(&mut self) {
        self.state = self.spawned;
        self.acceleration = (Vec3::ZERO, Vec3::ZERO);
        self.contact = (Vec3::ZERO, Vec3::ZERO);
        self.contact_time = 0.0;
    }
}

/// Why an entity's state cannot be set.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum StateError {
    /// No entity of that name.
    #[error("no entity named {0}")]
    NotFound(String),
    /// A pose that is not finite, a quaternion not of unit length, or outside the reach.
    #[error("{0}")]
    InvalidPose(String),
    /// A twist that is not finite, or a twist for a static entity.
    #[error("{0}")]
    Refused(String),
}

/// Largest coordinate of an entity's pose, m (as TF's bound on translations).
pub const MAX_POSITION: f32 = 1.0e4;

/// Why a pose is not one an entity can take, if it is not.
pub fn check_pose(position: Vec3, orientation: Quat) -> Result<(), StateError> {
    if !position.is_finite() || position.abs().max_element() > MAX_POSITION {
        return Err(StateError::InvalidPose(format!("position must be finite and within {MAX_POSITION} m")));
    }
    if !orientation.is_finite() || (orientation.length() - 1.0).abs() > 1e-3 {
        return Err(StateError::InvalidPose(format!("orientation must be a unit quaternion (length {})", orientation.length())));
    }
    Ok(())
}
