/*!
Initial states, as the CUDA sample makes them: the `grid` and `random` resets and the
"drop a ball of particles". All seeded, all on the CPU (the result is uploaded).
*/

use glam::{Vec3, Vec4};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;

use crate::error::SceneError;
use crate::params::SimParams;
use crate::particles::Particles;

/// The radius of particle `id` under parameters `p`: `particle_radius`, or with `radius_min`
/// set, uniform in `[radius_min, particle_radius]` by a hash of the id (the same particle keeps
/// its radius through resets and reloads).
pub fn radius_of(p: &SimParams, id: u32) -> f32 {
    if p.radius_min == 0.0 {
        return p.particle_radius;
    }
    // SplitMix64's finaliser: 24 well-mixed bits.
    let mut z = (id as u64).wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    let t = ((z ^ (z >> 31)) >> 40) as f32 / (1u64 << 24) as f32;
    p.radius_min + t * (p.particle_radius - p.radius_min)
}

/// The state with every particle's radius (by id: `state` in id order) under a granular law:
/// all of them from [`radius_of`] when `all`, else those without one; a radius above
/// `particle_radius` (the grid's cell is its diameter) or below 0 is refused. Under the seed's
/// law, the state without spins: that law has none, and a switch to a granular one gives every
/// particle its radius anew.
pub fn with_radii(p: &SimParams, mut state: Particles, all: bool) -> Result<Particles, SceneError> {
    if !p.contact_model.granular() {
        state.spin.clear();
        return Ok(state);
    }
    let n = state.len();
    let spins: Vec<Vec4> = (0..n).map(|i| state.spin_of(i, 0.0)).collect();
    state.spin = spins;
    for (i, s) in state.spin.iter_mut().enumerate() {
        if all || s.w == 0.0 {
            s.w = radius_of(p, i as u32);
        } else if !(0.0..=p.particle_radius).contains(&s.w) {
            return Err(SceneError::RadiusOutOfRange { index: i, radius: s.w, max: p.particle_radius });
        }
    }
    Ok(state)
}

/// Which reset.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ResetKind {
    /// Cube lattice of spacing 2r from the box corner, jittered by +-0.01r.
    Grid,
    /// Uniform in the box.
    Random,
}

impl std::str::FromStr for ResetKind {
    type Err = SceneError;
    fn from_str(s: &str) -> Result<Self, SceneError> {
        match s.trim() {
            "grid" => Ok(Self::Grid),
            "random" => Ok(Self::Random),
            other => Err(SceneError::UnknownReset(crate::params::short(other))),
        }
    }
}

/// Largest ball radius, in particles.
pub const MAX_BALL_RADIUS: u32 = 64;

/// Seeded random source of the scene.
pub struct SceneRng(Pcg64Mcg);

impl SceneRng {
    /// From a seed.
    pub fn new(seed: u64) -> Self {
        Self(Pcg64Mcg::seed_from_u64(seed))
    }

    fn unit(&mut self) -> f32 {
        self.0.random::<f32>()
    }
}

/// `n` particles by `kind`.
pub fn reset(kind: ResetKind, p: &SimParams, n: usize, rng: &mut SceneRng) -> Particles {
    let r = p.particle_radius;
    let pos: Vec<Vec4> = match kind {
        ResetKind::Grid => {
            let s = (n as f64).cbrt().ceil() as usize;
            let s = if s * s * s < n { s + 1 } else { s };
            let jitter = r * 0.01;
            (0..n)
                .map(|i| {
                    let (x, y, z) = (i % s, (i / s) % s, i / (s * s));
                    let mut q = p.world_min + Vec3::splat(r) + 2.0 * r * Vec3::new(x as f32, y as f32, z as f32);
                    for a in 0..3 {
                        q[a] += (rng.unit() * 2.0 - 1.0) * jitter;
                    }
                    q.extend(0.0)
                })
                .collect()
        }
        ResetKind::Random => (0..n)
            .map(|_| {
                let t = Vec3::new(rng.unit(), rng.unit(), rng.unit());
                (p.world_min + t * (p.world_max - p.world_min)).extend(0.0)
            })
            .collect(),
    };
    Particles::new(pos, vec![Vec4::ZERO; n])
}

/// The sample's ball: lattice points of spacing 2r within 2r*`ball_radius` of the centre, at most
/// `max` of them. A NaN coordinate of `center` is chosen as the sample does: random across the box,
/// or at the top (just under the upper wall) along the up axis. Returns the particles; the caller
/// overwrites particles from storage index 0.
pub fn drop_ball(p: &SimParams, center: [f32; 3], ball_radius: u32, max: usize, rng: &mut SceneRng) -> Result<Particles, SceneError> {
    if !(1..=MAX_BALL_RADIUS).contains(&ball_radius) {
        return Err(SceneError::BallRadius { value: ball_radius, max: MAX_BALL_RADIUS });
    }
    if center.iter().any(|c| c.is_infinite()) {
        return Err(SceneError::NotFinite("drop_ball center"));
    }
    let r = p.particle_radius;
    let spacing = 2.0 * r;
    let tr = r + spacing * ball_radius as f32;
    let (up, sign) = p.up_axis();
    let mut c = Vec3::ZERO;
    for a in 0..3 {
        let (lo, hi) = (p.world_min[a] + tr, p.world_max[a] - tr);
        c[a] = if !center[a].is_nan() {
            center[a]
        } else if a == up {
            if sign > 0.0 {
                hi
            } else {
                lo
            }
        } else {
            lo + rng.unit() * (hi - lo).max(0.0)
        };
        if c[a] < p.world_min[a] || c[a] > p.world_max[a] {
            return Err(SceneError::OutsideBox { value: c[a], axis: ["x", "y", "z"][a] });
        }
    }
    let b = ball_radius as i32;
    let jitter = r * 0.01;
    let mut pos = Vec::new();
    'outer: for z in -b..=b {
        for y in -b..=b {
            for x in -b..=b {
                // Lattice points within the radius, compared in integers (exact on the sphere).
                if x * x + y * y + z * z <= b * b {
                    let d = Vec3::new(x as f32, y as f32, z as f32) * spacing;
                    if pos.len() >= max {
                        break 'outer;
                    }
                    let j = Vec3::new(rng.unit(), rng.unit(), rng.unit()) * 2.0 - 1.0;
                    pos.push((c + d + j * jitter).extend(0.0));
                }
            }
        }
    }
    let n = pos.len();
    Ok(Particles::new(pos, vec![Vec4::ZERO; n]))
}

/// What does not fit the scene `p` in a loaded state: how many particle centres lie outside the
/// box (the first step moves them to its walls) and whether they can fit at all (more
/// volume than random close packing allows). Empty when it fits.
pub fn misfit(p: &SimParams, state: &Particles) -> Vec<String> {
    let r = p.particle_radius;
    let (lo, hi) = (p.world_min, p.world_max);
    let outside = state.pos.iter().filter(|q| !(q.truncate().cmpge(lo).all() && q.truncate().cmple(hi).all())).count();
    let mut out = Vec::new();
    if outside > 0 {
        out.push(format!(
            "{outside} of {} particles lie outside the box {}..{} (radius {r} m): they are moved to its walls; \
             was the state saved with another scene (--preset, --set world_min/world_max)?",
            state.len(),
            p.world_min,
            p.world_max
        ));
    }
    let packing = state.len() as f64 * (4.0 / 3.0) * std::f64::consts::PI * (r as f64).powi(3)
        / (p.world_max - p.world_min).as_dvec3().element_product();
    if packing > 0.64 {
        out.push(format!(
            "{} particles of radius {r} m fill {:.0}% of the box, more than random close packing (64%): they overlap and will explode",
            state.len(),
            packing * 100.0
        ));
    }
    out
}

/// Fastest speed a state of scene `p` can hold and still be resolved: two radii (one grid cell)
/// per step; a particle faster than that can pass through another between two steps.
pub fn max_resolved_speed(p: &SimParams) -> f32 {
    2.0 * p.particle_radius / p.dt
}

/// Says so when a state's fastest particle (`max_speed`) moves beyond [`max_resolved_speed`]:
/// the simulation has diverged (overlapping particles exploding, a state that does not fit the
/// scene), though every value is still finite.
pub fn divergence(p: &SimParams, max_speed: f32) -> Option<String> {
    let limit = max_resolved_speed(p);
    (max_speed > limit).then(|| {
        format!(
            "the simulation diverged: the fastest particle moves at {max_speed:.3e} (units of the scene per s), beyond the \
             {limit:.3e} at which it crosses a grid cell per step; check the parameters (dt, stiffness) or the loaded state"
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Preset;

    #[test]
    fn divergence_is_a_cell_per_step() {
        let p = Preset::Default.params();
        // 2 cm radius, 0.5 ms steps: 80 m/s; a fall through the box is ~6 m/s, an explosion 709.
        assert!((max_resolved_speed(&p) - 80.0).abs() < 1e-3);
        assert!(divergence(&p, 6.0).is_none());
        assert!(divergence(&p, 709.0).unwrap().contains("diverged"));
        let c = Preset::CudaSample.params();
        assert!(divergence(&c, 0.035).is_none(), "a fall through the sample's box");
    }

    #[test]
    fn grid_reset_is_the_lattice() {
        let p = Preset::CudaSample.params();
        let s = reset(ResetKind::Grid, &p, 27, &mut SceneRng::new(1));
        let r = p.particle_radius;
        // x fastest, then y, then z; spacing 2r from the corner; jitter within 0.01r.
        for (i, q) in s.pos.iter().enumerate() {
            let want = p.world_min + Vec3::splat(r) + 2.0 * r * Vec3::new((i % 3) as f32, ((i / 3) % 3) as f32, (i / 9) as f32);
            assert!((q.truncate() - want).abs().max_element() <= 0.0101 * r, "{i}: {q} vs {want}");
        }
        assert!(s.vel.iter().all(|v| *v == Vec4::ZERO));
    }

    #[test]
    fn random_reset_is_in_the_box_and_seeded() {
        let p = Preset::CudaSample.params();
        let a = reset(ResetKind::Random, &p, 1000, &mut SceneRng::new(7));
        let b = reset(ResetKind::Random, &p, 1000, &mut SceneRng::new(7));
        assert_eq!(a, b);
        assert!(a.pos.iter().all(|q| q.truncate().cmpge(p.world_min).all() && q.truncate().cmple(p.world_max).all()));
    }

    #[test]
    fn a_state_from_another_scene_is_reported() {
        let sample = Preset::CudaSample.params();
        let state = reset(ResetKind::Random, &sample, 1000, &mut SceneRng::new(7));
        assert!(misfit(&sample, &state).is_empty());
        // The sample's box is [-1, 1]^3, the default scene's floor is z = 0: about half lie below.
        let w = misfit(&SimParams::default(), &state);
        let n: usize = w[0].split(' ').next().unwrap().parse().unwrap();
        assert!(w.len() == 1 && (300..700).contains(&n), "{w:?}");
        // Too many for the box.
        let mut big = sample;
        big.particle_radius = 0.2;
        assert!(misfit(&big, &state).iter().any(|m| m.contains("close packing")));
    }

    #[test]
    fn ball() {
        let p = Preset::CudaSample.params();
        let ball = drop_ball(&p, [f32::NAN; 3], 3, 10_000, &mut SceneRng::new(3)).unwrap();
        // Lattice points within radius 3 of the origin: 123.
        assert_eq!(ball.len(), 123);
        let top = p.world_max.y - (p.particle_radius + 2.0 * p.particle_radius * 3.0);
        let cy = ball.pos.iter().map(|q| q.y).sum::<f32>() / ball.len() as f32;
        assert!((cy - top).abs() < 1e-3);
        assert_eq!(drop_ball(&p, [0.0; 3], 3, 50, &mut SceneRng::new(3)).unwrap().len(), 50);
        assert!(drop_ball(&p, [0.0; 3], 0, 50, &mut SceneRng::new(3)).is_err());
        assert!(drop_ball(&p, [5.0, 0.0, 0.0], 2, 50, &mut SceneRng::new(3)).is_err());
        assert!(drop_ball(&p, [f32::INFINITY, 0.0, 0.0], 2, 50, &mut SceneRng::new(3)).is_err());
    }
}
