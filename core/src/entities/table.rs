/*!
The entities as an engine that steps them itself takes them ([`EntityTable`]: the GPU's
`shaders/entities.wgsl`, whose CPU twin is [`super::dynamics`]), and what it gives back.
*/

use glam::{Quat, Vec4};

use super::{dynamics, Entity, Motion};
use crate::layout::{EntityBody, EntityLaw, Wrench};
use crate::params::SimParams;

/// The entities packed for an engine: each one's state and mass properties, each packed
/// sphere's centre in its entity's link frame, the contact laws.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct EntityTable {
    /// One per entity, in order.
    pub bodies: Vec<EntityBody>,
    /// Per packed sphere (the robot's too, zero): the centre in its link frame and the radius.
    pub local: Vec<Vec4>,
    /// The walls' and pairs' laws and the count.
    pub law: EntityLaw,
}

impl EntityTable {
    /// `list`, entity `k` on link `first_link + k`, their spheres packed in order from
    /// `first_sphere` (as `Simulation` packs them after the robot's).
    pub fn new(list: &[Entity], first_link: u32, first_sphere: u32, p: &SimParams) -> Self {
        let (walls, pairs) = dynamics::gpu_laws(p);
        let mut local = vec![Vec4::ZERO; first_sphere as usize];
        let mut bodies = Vec::with_capacity(list.len());
        for (k, e) in list.iter().enumerate() {
            let (s, i) = (&e.state, &e.shape.inertia);
            bodies.push(EntityBody {
                position: s.position,
                mass: e.shape.mass,
                orientation: Vec4::from(s.orientation),
                velocity: s.velocity,
                motion: match e.motion {
                    Motion::Static => 0,
                    Motion::Kinematic => 1,
                    Motion::Dynamic => 2,
                },
                spin: s.spin,
                link: first_link + k as u32,
                com: e.shape.com,
                first: local.len() as u32,
                inertia_x: i.x_axis,
                count: e.shape.spheres.len() as u32,
                inertia_y: i.y_axis,
                reach: reach(e),
                inertia_z: i.z_axis,
                accel: e.acceleration.0,
                angular_accel: e.acceleration.1,
                ..EntityBody::default()
            });
            local.extend(e.shape.spheres.iter().map(|(c, r)| c.extend(*r)));
        }
        let law = EntityLaw { walls, pairs, count: list.len() as u32, ..EntityLaw::default() };
        Self { bodies, local, law }
    }
}

/// Entity `e` takes the state `b` an engine stepped it to and the contact impulse `c` it
/// summed over `over` seconds.
pub fn apply(e: &mut Entity, b: &EntityBody, c: &Wrench, over: f64) {
    e.state.position = b.position;
    e.state.orientation = Quat::from_vec4(b.orientation).normalize();
    e.state.velocity = b.velocity;
    e.state.spin = b.spin;
    if e.motion == Motion::Dynamic {
        e.acceleration = (b.accel, b.angular_accel);
    }
    e.add_contact(c.force, c.torque, over);
}

/// How far any sphere of `e` moved from where it was in `before` (the same entity's earlier
/// state), m.
pub fn moved(e: &Entity, before: &super::BodyState) -> f32 {
    e.shape.spheres.iter().map(|(c, _)| (e.state.place(*c) - before.place(*c)).length()).fold(0.0, f32::max)
}

/// The largest distance from `e`'s centre of mass to a point of its spheres, m.
pub fn reach(e: &Entity) -> f32 {
    e.shape.spheres.iter().map(|(c, r)| (*c - e.shape.com).length() + r).fold(0.0, f32::max)
}

/// Steps an engine may take with `list` moving before their spheres are placed again on the
/// host (the broad phase lists each moving sphere `margin` beyond its reach): the time `T` in
/// which a sphere at twice its speed, pulled by gravity at twice its strength, moves `margin`;
/// between 1 and `most` steps.
pub fn batch(list: &[Entity], p: &SimParams, margin: f32, most: u64) -> u64 {
    let (dt, m, g) = (p.dt as f64, margin as f64, 2.0 * p.gravity.length() as f64);
    let mut steps = most;
    for e in list.iter().filter(|e| e.motion != Motion::Static) {
        let s = 2.0 * (e.state.velocity.length() + e.state.spin.length() * reach(e)) as f64;
        // s T + g T^2 / 2 = m
        let t = if g > 0.0 {
            ((s * s + 2.0 * g * m).sqrt() - s) / g
        } else if s > 0.0 {
            m / s
        } else {
            f64::INFINITY
        };
        steps = steps.min((t / dt).floor().max(1.0) as u64);
    }
    steps.max(1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::entities::{BodyState, Shape};
    use glam::Vec3;

    #[test]
    fn a_batch_keeps_a_falling_or_fast_body_within_its_margin() {
        let p = SimParams::default();
        let mut e = Entity::new("b".into(), Motion::Dynamic, Shape::ball(0.05, 1000.0), BodyState::at(Vec3::ZERO, Quat::IDENTITY));
        let at_rest = batch(std::slice::from_ref(&e), &p, p.particle_radius, 1000);
        e.state.velocity = Vec3::new(3.0, 0.0, 0.0);
        let fast = batch(std::slice::from_ref(&e), &p, p.particle_radius, 1000);
        assert!(fast < at_rest && fast >= 1, "{fast} {at_rest}");
        // At twice its speed and gravity, over the batch it moves no more than the margin.
        let t = fast as f64 * p.dt as f64;
        assert!(6.0 * t + 2.0 * 9.81 * t * t / 2.0 <= p.particle_radius as f64 * 1.0001);
        e.motion = Motion::Static;
        assert_eq!(batch(std::slice::from_ref(&e), &p, p.particle_radius, 1000), 1000);
    }
}
