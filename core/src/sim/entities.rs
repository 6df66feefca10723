/*!
The entities of a [`Simulation`]: spawning, deleting, setting their state, and their step with
the particles' ([`crate::entities::dynamics`]: the rule). Their spheres are packed after the
robot's links, so link `1 + bodies().len() + k` is entity `k`.

An engine that steps them itself (the GPU: `shaders/entities.wgsl`) takes their table before
each batch of steps and gives their states back after it: a batch is as long as lets every
moving sphere stay within [`ENTITY_MARGIN`] particle radii of where the broad phase listed it
([`table::batch`]), at most [`MOST_ENTITY_STEPS`]; the CPU reference steps them on the host
after each single step.
*/

use glam::{Quat, Vec3};

use super::Simulation;
use crate::bodies::{self, Body};
use crate::entities::table::{self, EntityTable};
use crate::entities::{check_pose, dynamics, Entity, Motion, StateError, MAX_ENTITIES};
use crate::error::SimError;
use crate::layout::{Wrench, MAX_SPHERES};

/// How far beyond its reach the broad phase lists a moving entity's sphere while an engine
/// steps it, in particle radii.
pub const ENTITY_MARGIN: f32 = 4.0;

/// Most steps an engine takes with moving entities before they are read back (one read per
/// batch costs a round trip to the GPU).
pub const MOST_ENTITY_STEPS: u64 = 64;

/// A new state for an entity: each part None where it is kept.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EntityUpdate {
    /// The link frame's origin and orientation.
    pub pose: Option<(Vec3, Quat)>,
    /// The velocity of the link frame's origin and the angular velocity.
    pub twist: Option<(Vec3, Vec3)>,
}

impl Simulation {
    /// The entities, in spawn order.
    pub fn entities(&self) -> &[Entity] {
        &self.entities
    }

    /// The entity named `name`.
    pub fn entity(&self, name: &str) -> Option<&Entity> {
        self.entities.iter().find(|e| e.name == name)
    }

    /// Spheres the scene can still take (the engines' bound, less the robot's and the entities').
    pub fn spheres_left(&self) -> usize {
        (MAX_SPHERES - 1).saturating_sub(self.packed.spheres.len() - 1)
    }

    /// Whether some entity moves (its spheres are repacked every step, and the steps sum the
    /// wrenches it is pushed by).
    pub fn entities_move(&self) -> bool {
        self.entities.iter().any(|e| e.motion != Motion::Static)
    }

    /// `robot`'s bodies, then every entity's (then `extra`'s): what the engines are given.
    pub(super) fn colliders(&self, robot: &[Body], extra: Option<&Entity>) -> Vec<Body> {
        robot.iter().cloned().chain(self.entities.iter().chain(extra).map(Entity::body)).collect()
    }

    /// Adds an entity (its name not taken, its pose valid, the scene's bounds kept); refused,
    /// nothing changed, otherwise.
    pub fn spawn(&mut self, entity: Entity) -> Result<(), SimError> {
        if self.entity(&entity.name).is_some() {
            return Err(SimError::State(format!("an entity named {} exists", entity.name)));
        }
        if self.entities.len() >= MAX_ENTITIES {
            return Err(SimError::State(format!("{MAX_ENTITIES} entities: no more can be spawned")));
        }
        check_pose(entity.state.position, entity.state.orientation).map_err(|e| SimError::State(e.to_string()))?;
        bodies::check(&self.colliders(&self.bodies, Some(&entity)))?;
        self.entities.push(entity);
        let done = self.repack();
        if done.is_err() {
            self.entities.pop();
            let _ = self.repack();
        }
        done
    }

    /// Removes the entity named `name`.
    pub fn delete_entity(&mut self, name: &str) -> Result<Entity, StateError> {
        let k = self.entities.iter().position(|e| e.name == name).ok_or_else(|| StateError::NotFound(name.into()))?;
        let gone = self.entities.remove(k);
        self.repack().map_err(|e| StateError::Refused(e.to_string()))?;
        Ok(gone)
    }

    /// Moves the entity named `name` and sets its velocities (a static one takes only a pose).
    pub fn set_entity_state(&mut self, name: &str, update: EntityUpdate) -> Result<(), StateError> {
        let e = self.entities.iter_mut().find(|e| e.name == name).ok_or_else(|| StateError::NotFound(name.into()))?;
        if let Some((p, q)) = update.pose {
            check_pose(p, q)?;
        }
        if let Some((v, w)) = update.twist {
            if !v.is_finite() || !w.is_finite() {
                return Err(StateError::Refused("the twist must be finite".into()));
            }
            if e.motion == Motion::Static && (v != Vec3::ZERO || w != Vec3::ZERO) {
                return Err(StateError::Refused(format!("{name} is static: it takes a pose, not a twist")));
            }
        }
        let was = e.state;
        if let Some((p, q)) = update.pose {
            e.state.position = p;
            e.state.orientation = q.normalize();
        }
        if let Some((v, w)) = update.twist {
            // The twist is the frame origin's; the state keeps the centre of mass's.
            e.state.spin = w;
            e.state.velocity = v + w.cross(e.com() - e.state.position);
        }
        if let Err(err) = self.repack() {
            if let Some(e) = self.entities.iter_mut().find(|e| e.name == name) {
                e.state = was;
            }
            return Err(StateError::Refused(err.to_string()));
        }
        Ok(())
    }

    /// Every entity back to its spawn state.
    pub fn respawn_entities(&mut self) -> Result<(), SimError> {
        self.entities.iter_mut().for_each(Entity::respawn);
        self.repack()
    }

    /// Each entity's mean contact force and torque since the last take (about its centre of
    /// mass, simulation axes) and the time they are the mean over.
    pub fn take_entity_contacts(&mut self) -> Vec<(Vec3, Vec3, f64)> {
        self.entities.iter_mut().map(Entity::take_contact).collect()
    }

    /// After one particle step: the impulses it summed, the entities' part to their step and
    /// the robot's kept for [`Simulation::take_impulses`]; then the entities step and are
    /// packed where they moved to.
    pub(super) fn step_entities(&mut self) -> Result<(), SimError> {
        let links = self.engine.take_impulses()?;
        let first = 1 + self.bodies.len();
        self.held.resize(first, Wrench::default());
        for (h, w) in self.held.iter_mut().zip(&links[..first.min(links.len())]) {
            h.force += w.force;
            h.torque += w.torque;
        }
        let mine: Vec<Wrench> = (0..self.entities.len()).map(|k| links.get(first + k).copied().unwrap_or_default()).collect();
        dynamics::advance(&mut self.entities, &mine, &self.params);
        self.repack()
    }

    /// How many times the entities' states were read back from an engine that steps them (a
    /// round trip each; the bench divides the steps by it).
    pub fn entity_reads(&self) -> u64 {
        self.entity_reads
    }

    /// How far beyond its reach a moving entity's sphere is listed while the engine steps it, m.
    pub(super) fn entity_margin(&self) -> f32 {
        ENTITY_MARGIN * self.params.particle_radius
    }

    /// Steps of `left` the next engine call may take with the entities as they are: None when
    /// none moves (the engine is told to stop moving them), 1 on an engine that does not step
    /// them, else a batch with their table written.
    pub(super) fn entity_batch(&mut self, left: u64) -> Result<Option<u64>, SimError> {
        if !self.entities_move() {
            if self.entities_on_engine {
                self.engine.set_entities(&EntityTable::default())?;
                self.entities_on_engine = false;
                self.repack()?;
            }
            return Ok(None);
        }
        if !self.engine_steps_entities {
            return Ok(Some(1));
        }
        let first_link = 1 + self.bodies.len();
        let first_sphere = self.packed.links.get(first_link).map_or(self.packed.spheres.len(), |l| l.first as usize);
        let t = EntityTable::new(&self.entities, first_link as u32, first_sphere as u32, &self.params);
        let was = self.entities_on_engine;
        self.entities_on_engine = self.engine.set_entities(&t)?;
        if !was {
            // The margin enters the broad phase.
            self.repack()?;
        }
        Ok(Some(table::batch(&self.entities, &self.params, self.entity_margin(), MOST_ENTITY_STEPS).min(left)))
    }

    /// After `steps` steps the engine stepped the entities in: their states and contact sums
    /// taken back, and their spheres packed where they are (with the broad phase the next batch
    /// uses).
    pub(super) fn read_entities(&mut self, steps: u64) -> Result<(), SimError> {
        let read = self.engine.read_entities()?;
        self.entity_reads += 1;
        let over = steps as f64 * self.params.dt as f64;
        let margin = self.entity_margin();
        let mut farthest = 0.0f32;
        for (e, (b, c)) in self.entities.iter_mut().zip(&read) {
            let was = e.state;
            table::apply(e, b, c, over);
            farthest = farthest.max(table::moved(e, &was));
        }
        if farthest > margin && !self.said_overrun {
            self.said_overrun = true;
            log::warn!(
                "an entity moved {farthest:.3e} m in {steps} steps, beyond the {margin:.3e} m the broad phase lists its spheres \
                 for: particles may have missed it (said once)"
            );
        }
        self.repack()
    }
}
