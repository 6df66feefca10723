/*!
Collider bodies: rigid links, each a set of spheres (a robot arm's links from a sphere file, a TF
frame's or a pose topic's one sphere, the parameter's sphere), packed for the engines with the
broad phase that lets a particle test only the spheres near it.

The packed form ([`Bodies`]) is what both engines read: the spheres in link order (each names
its link), the links (frame origin and orientation, first sphere, count), and a coarse grid over
the spheres' reach in which each cell lists the spheres that can touch a particle in it. The
grid covers only the box around the spheres (clipped to the world box), at most
[`BROAD_AXIS`] cells a side, and holds at most [`MAX_BROAD_ENTRIES`] entries: its cell grows
until the entries fit. Link 0 is always the parameter's sphere (`collider_center`,
`collider_radius`), so its wrench has a fixed place.
*/

use glam::{Quat, UVec3, Vec3};

pub use crate::error::SceneError;
use crate::grid::GridConfig;
use crate::layout::Broad;
use crate::layout::{Collider, Link, SimUniforms, Wrench, MAX_LINKS, MAX_SPHERES};
use crate::params::{SimParams, MAX_COLLIDER_RADIUS};

/// Most cells per axis of the broad-phase grid.
pub const BROAD_AXIS: u32 = 32;

/// Most (cell, sphere) entries of the broad-phase grid.
pub const MAX_BROAD_ENTRIES: usize = 1 << 16;

/// Most words of the broad-phase table: the cell starts and the entries.
pub const MAX_BROAD_WORDS: usize = (BROAD_AXIS * BROAD_AXIS * BROAD_AXIS) as usize + 1 + MAX_BROAD_ENTRIES;

/// A sphere of a body, placed in the simulation's frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Sphere {
    /// Centre, m.
    pub center: Vec3,
    /// Radius, m (0: none).
    pub radius: f32,
    /// Velocity, m/s (enters the contact's dashpot).
    pub velocity: Vec3,
}

/// A rigid link: its frame (the wrench is taken about its origin and expressed in its axes) and
/// its spheres, all in the simulation's frame.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Body {
    /// Origin of the link frame, m.
    pub origin: Vec3,
    /// Orientation of the link frame (link to simulation frame).
    pub rotation: Quat,
    /// Its spheres.
    pub spheres: Vec<Sphere>,
    /// Angular velocity, rad/s: its spheres' surfaces move with it about their centres (a free
    /// body's spin; a robot link's turn between its TF poses).
    pub spin: Vec3,
}

impl Body {
    /// One sphere with its frame at its centre, axes of the simulation's frame (the parameter's
    /// sphere, a `collider/pose` or pose-topic sphere).
    pub fn sphere(s: Sphere) -> Self {
        Self { origin: s.center, rotation: Quat::IDENTITY, spheres: vec![s], spin: Vec3::ZERO }
    }

    /// Why this body cannot be simulated, if it cannot.
    fn check(&self, link: usize) -> Result<(), SceneError> {
        let q = self.rotation;
        if !self.origin.is_finite() || !q.is_finite() || (q.length() - 1.0).abs() > 1e-3 || !self.spin.is_finite() {
            return Err(SceneError::BadFrame { link });
        }
        for (sphere, s) in self.spheres.iter().enumerate() {
            if !s.center.is_finite() || !s.velocity.is_finite() || !(0.0..=MAX_COLLIDER_RADIUS as f32).contains(&s.radius) {
                return Err(SceneError::BadSphere { link, sphere, max: MAX_COLLIDER_RADIUS });
            }
        }
        Ok(())
    }
}

/// Refuses bodies that cannot be packed: too many links or spheres (with the parameter's
/// sphere, which is link 0), or a value not finite or out of range.
pub fn check(bodies: &[Body]) -> Result<(), SceneError> {
    let spheres: usize = bodies.iter().map(|b| b.spheres.len()).sum();
    if bodies.len() + 1 > MAX_LINKS {
        return Err(SceneError::TooManyLinks { count: bodies.len(), max: MAX_LINKS - 1 });
    }
    if spheres + 1 > MAX_SPHERES {
        return Err(SceneError::TooManySpheres { count: spheres, max: MAX_SPHERES - 1 });
    }
    bodies.iter().enumerate().try_for_each(|(k, b)| b.check(k))
}

impl Broad {
    /// The cell of `p`, if inside (the shaders' `broad_cell`).
    #[inline(always)]
    pub fn cell(&self, p: Vec3) -> Option<usize> {
        // floor(x) for x >= 0 is the truncation: no libm floor call per particle (x < 0 is
        // outside either way).
        let c = (p - self.min) * self.inv_cell;
        let s = self.size.as_vec3();
        if !(c.cmpge(Vec3::ZERO).all() && c.cmplt(s).all()) {
            return None;
        }
        let c = c.as_uvec3();
        Some(((c.z * self.size.y + c.y) * self.size.x + c.x) as usize)
    }

    /// The cells (per axis, inclusive) the box `lo..hi` overlaps, clamped to the grid.
    fn range(&self, lo: Vec3, hi: Vec3) -> (UVec3, UVec3) {
        let top = self.size.as_vec3() - 1.0;
        let at = |x: Vec3| ((x - self.min) * self.inv_cell).floor().clamp(Vec3::ZERO, top).as_uvec3();
        (at(lo), at(hi))
    }
}

/// Bodies packed for the engines.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Bodies {
    /// Every sphere, in link order.
    pub spheres: Vec<Collider>,
    /// Every link; link 0 is the parameter's sphere.
    pub links: Vec<Link>,
    /// The broad-phase grid.
    pub broad: Broad,
    /// Its table: `cells + 1` starts (indices into this table), then the sphere indices of
    /// each cell in sphere order.
    pub table: Vec<u32>,
    /// Whether the engines sum the wrenches (their stage costs a pass per step).
    pub measured: bool,
}

impl Bodies {
    /// The parameter's sphere (moving at `velocity`) as link 0, then `bodies`, with their broad
    /// phase; `bodies` passed [`check`].
    pub fn pack(p: &SimParams, velocity: Vec3, bodies: &[Body]) -> Self {
        Self::pack_with_margin(p, velocity, bodies, bodies.len(), 0.0)
    }

    /// [`Self::pack`] with the spheres of `bodies[from..]` listed in the broad phase `margin`
    /// beyond their reach (an engine moves them between packings: moving entities).
    pub fn pack_with_margin(p: &SimParams, velocity: Vec3, bodies: &[Body], from: usize, margin: f32) -> Self {
        let first = Body::sphere(Sphere { center: p.collider_center, radius: p.collider_radius, velocity });
        let mut out = Self::default();
        for (k, b) in std::iter::once(&first).chain(bodies).enumerate() {
            let q = b.rotation.normalize();
            out.links.push(Link {
                origin: b.origin,
                first: out.spheres.len() as u32,
                rotation: glam::Vec4::from(q),
                count: b.spheres.len() as u32,
                ..Link::default()
            });
            out.spheres.extend(b.spheres.iter().map(|s| Collider {
                center: s.center,
                radius: s.radius,
                velocity: s.velocity,
                link: k as u32,
                spin: b.spin,
                _pad0: 0,
            }));
        }
        out.build_broad(p, 1 + from as u32, margin);
        out
    }

    /// Where each sphere reaches a particle: its box grown by the particle radius (and a margin
    /// over the rounding of the cell lookups) and `margin`, clipped to the world box; None when
    /// it reaches no particle.
    fn reach(p: &SimParams, s: &Collider, margin: f32) -> Option<(Vec3, Vec3)> {
        if s.radius <= 0.0 {
            return None;
        }
        let r = s.radius + p.particle_radius * 1.001 + margin;
        let (lo, hi) = ((s.center - r).max(p.world_min), (s.center + r).min(p.world_max));
        lo.cmple(hi).all().then_some((lo, hi))
    }

    /// The broad phase, the spheres of links `from_link..` listed `margin` beyond their reach.
    fn build_broad(&mut self, p: &SimParams, from_link: u32, margin: f32) {
        let boxes: Vec<Option<(Vec3, Vec3)>> =
            self.spheres.iter().map(|s| Self::reach(p, s, if s.link >= from_link { margin } else { 0.0 })).collect();
        let Some((lo, hi)) = boxes.iter().flatten().copied().reduce(|(a, b), (c, d)| (a.min(c), b.max(d))) else {
            self.broad = Broad::default();
            self.table = vec![1, 1];
            return;
        };
        let extent = (hi - lo).max(Vec3::splat(1e-6));
        let used: Vec<&(Vec3, Vec3)> = boxes.iter().flatten().collect();
        let mean = used.iter().map(|(a, b)| (*b - *a).max_element()).sum::<f32>() / used.len() as f32;
        // A cell about one sphere's reach across, within BROAD_AXIS cells a side.
        let mut h = mean.max(extent.max_element() / BROAD_AXIS as f32 * 1.0001);
        loop {
            let size = (extent / h).ceil().as_uvec3().clamp(UVec3::ONE, UVec3::splat(BROAD_AXIS));
            let broad = Broad { min: lo, inv_cell: 1.0 / h, size };
            let ranges: Vec<Option<(UVec3, UVec3)>> = boxes.iter().map(|b| b.map(|(a, c)| broad.range(a, c))).collect();
            let entries: usize = ranges.iter().flatten().map(|(a, b)| ((*b - *a + 1).element_product()) as usize).sum();
            if entries <= MAX_BROAD_ENTRIES {
                self.broad = broad;
                self.table = Self::build_table(&broad, &ranges, entries);
                return;
            }
            h *= 2.0;
        }
    }

    /// The broad-phase table for spheres covering `ranges` (a counting sort by cell).
    fn build_table(broad: &Broad, ranges: &[Option<(UVec3, UVec3)>], entries: usize) -> Vec<u32> {
        let cells = broad.size.element_product() as usize;
        let mut counts = vec![0u32; cells];
        let each = |f: &mut dyn FnMut(usize, usize)| {
            for (s, r) in ranges.iter().enumerate() {
                let Some((a, b)) = r else { continue };
                for z in a.z..=b.z {
                    for y in a.y..=b.y {
                        for x in a.x..=b.x {
                            f(((z * broad.size.y + y) * broad.size.x + x) as usize, s);
                        }
                    }
                }
            }
        };
        each(&mut |c, _| counts[c] += 1);
        let mut table = vec![0u32; cells + 1 + entries];
        let mut at = cells as u32 + 1;
        for c in 0..cells {
            table[c] = at;
            at += counts[c];
        }
        table[cells] = at;
        let mut fill: Vec<u32> = table[..cells].to_vec();
        each(&mut |c, s| {
            table[fill[c] as usize] = s as u32;
            fill[c] += 1;
        });
        table
    }

    /// The uniforms of a step of `n` particles on `grid` with these bodies.
    pub fn uniforms(&self, p: &SimParams, grid: &GridConfig, n: u32) -> SimUniforms {
        SimUniforms::new(p, grid, &self.broad, (self.spheres.len() as u32, self.links.len() as u32), n)
    }

    /// The spheres that can touch a particle at `p` (indices into `spheres`, in order).
    #[inline(always)]
    pub fn near(&self, p: Vec3) -> &[u32] {
        match self.broad.cell(p) {
            Some(c) => &self.table[self.table[c] as usize..self.table[c + 1] as usize],
            None => &[],
        }
    }
}

/// The impulse each link received since the last [`crate::sim::Simulation::take_impulses`],
/// and over how much simulated time.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Impulses {
    /// Per link (0: the parameter's sphere, then the bodies in order): impulse (N s) and
    /// angular impulse about the link origin (N m s), in the link's axes.
    pub links: Vec<Wrench>,
    /// Simulated time they were summed over, s.
    pub elapsed: f64,
}

impl Impulses {
    /// The mean force and torque of link `k` over the elapsed time (zero when none elapsed).
    pub fn mean(&self, k: usize) -> (Vec3, Vec3) {
        match self.links.get(k) {
            Some(w) if self.elapsed > 0.0 => (w.force / self.elapsed as f32, w.torque / self.elapsed as f32),
            _ => (Vec3::ZERO, Vec3::ZERO),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Preset;

    fn ball(c: Vec3, r: f32) -> Sphere {
        Sphere { center: c, radius: r, velocity: Vec3::ZERO }
    }

    #[test]
    fn every_touching_sphere_is_listed_where_a_particle_is() {
        let p = Preset::Default.params();
        let bodies: Vec<Body> = (0..200)
            .map(|k| {
                let a = k as f32 * 0.37;
                Body::sphere(ball(Vec3::new(0.5 * a.cos(), 0.5 * a.sin(), 0.02 * k as f32), 0.01 + 0.0005 * k as f32))
            })
            .collect();
        check(&bodies).unwrap();
        let b = Bodies::pack(&p, Vec3::ZERO, &bodies);
        assert_eq!(b.links.len(), 201);
        assert!(b.broad.size.max_element() <= BROAD_AXIS && b.table.len() <= MAX_BROAD_WORDS);
        // A lattice of particle positions: every sphere a particle touches is in its cell's list.
        let r = p.particle_radius;
        let mut tested = 0;
        for i in 0..40 {
            for j in 0..40 {
                for k in 0..40 {
                    let q = p.world_min + (p.world_max - p.world_min) * Vec3::new(i as f32, j as f32, k as f32) / 39.0;
                    let near = b.near(q);
                    for (s, sphere) in b.spheres.iter().enumerate() {
                        if sphere.radius > 0.0 && q.distance(sphere.center) < sphere.radius + r {
                            assert!(near.contains(&(s as u32)), "sphere {s} missing at {q}");
                            tested += 1;
                        }
                    }
                }
            }
        }
        assert!(tested > 100, "{tested} contacts tested");
    }

    #[test]
    fn spheres_that_reach_no_particle_make_an_empty_grid() {
        let p = Preset::Default.params();
        let far = [Body::sphere(ball(Vec3::new(0.0, 0.0, 50.0), 1.0))];
        let mut q = p;
        q.collider_radius = 0.0;
        let b = Bodies::pack(&q, Vec3::ZERO, &far);
        assert_eq!(b.broad.size, UVec3::ZERO);
        assert!(b.near(Vec3::ZERO).is_empty());
    }

    #[test]
    fn a_huge_sphere_coarsens_the_grid_until_its_entries_fit() {
        let p = Preset::Default.params();
        let spheres = (0..4000).map(|k| ball(Vec3::new(0.0, 0.0, 0.0004 * k as f32), 1.0)).collect();
        let many = [Body { spheres, ..Body::default() }];
        check(&many).unwrap();
        let b = Bodies::pack(&p, Vec3::ZERO, &many);
        let entries = b.table.len() - b.broad.size.element_product() as usize - 1;
        assert!(entries <= MAX_BROAD_ENTRIES, "{entries}");
        // Every sphere there (the parameter's, below the floor, reaches no particle).
        assert_eq!(b.near(Vec3::new(0.1, 0.1, 0.8)).len(), 4000);
    }

    #[test]
    fn bad_bodies_are_refused_with_the_reason() {
        let nan = [Body::sphere(ball(Vec3::new(f32::NAN, 0.0, 0.0), 0.1))];
        assert_eq!(check(&nan).unwrap_err(), SceneError::BadFrame { link: 0 });
        let negative = [Body::sphere(ball(Vec3::ZERO, -0.1))];
        assert_eq!(check(&negative).unwrap_err(), SceneError::BadSphere { link: 0, sphere: 0, max: MAX_COLLIDER_RADIUS });
        let spinning = [Body { spin: Vec3::new(0.0, f32::INFINITY, 0.0), ..Body::sphere(ball(Vec3::ZERO, 0.1)) }];
        assert_eq!(check(&spinning).unwrap_err(), SceneError::BadFrame { link: 0 });
        let skewed = [Body { rotation: Quat::from_xyzw(0.0, 0.0, 0.0, 2.0), ..Body::default() }];
        assert_eq!(check(&skewed).unwrap_err(), SceneError::BadFrame { link: 0 });
        let too_many = vec![Body::sphere(ball(Vec3::ZERO, 0.1)); MAX_LINKS];
        assert_eq!(check(&too_many).unwrap_err(), SceneError::TooManyLinks { count: MAX_LINKS, max: MAX_LINKS - 1 });
        let big = [Body { spheres: vec![ball(Vec3::ZERO, 0.1); MAX_SPHERES], ..Body::default() }];
        assert_eq!(check(&big).unwrap_err(), SceneError::TooManySpheres { count: MAX_SPHERES, max: MAX_SPHERES - 1 });
    }
}
