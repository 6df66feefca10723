/*!
The contact laws: which one ([`ContactModel`]), and the coefficients each derives from the
parameters ([`LawConstants`]) for the granular models' contacts (`cpu/granular.rs`).

`cuda_sample` is the seed's force (`collide_spheres`: spring, dashpot and viscous shear on a
mass-free acceleration, walls as reflections), kept bit for bit. `linear` and `hertz_mindlin` are
the granular laws of LIGGGHTS' `gran/hooke/history` and `gran/hertz/history` and of Chrono
DEM-Engine: a normal spring-dashpot, a tangential spring kept per contact (Cundall–Strack)
capped at `friction * |Fn|`, a constant rolling-resistance torque, on real masses (density),
with rotation; walls and colliders are contacts of the same law.

With overlap `d`, effective radius `R*` and mass `m*` of the pair:
- `linear`: normal stiffness `Sn = kn = stiffness * m` (m: the mass of a particle of
  `particle_radius`, so `stiffness` keeps its meaning of acceleration per metre), elastic force
  `kn d`, tangential stiffness `St = 2/7 kn` (the normal and tangential periods then agree);
- `hertz_mindlin`: `Sn = 2 E* sqrt(R* d)`, force `2/3 Sn d` (Hertz), `St = 8 G* sqrt(R* d)`
  (Mindlin), with `E* = E / (2 (1 - nu^2))` and `G* = G / (2 (2 - nu))`, `G = E / (2 (1 + nu))`
  for two bodies of the one material (walls too);
- both: dashpots `gamma = c * sqrt(m* S)` on the normal and the tangential velocity, `c` from
  `restitution` such that a head-on collision leaves at `e` times its speed: exactly for the
  linear spring (`c = 2 zeta`, `zeta = -ln e / sqrt(pi^2 + ln^2 e)`), and for Hertz by solving
  the dimensionless contact once (its restitution depends on `c` alone: Tsuji et al. 1992).
*/

use serde::{Deserialize, Serialize};

use crate::registry::{put_text, Field, TextError, Value};

/// The contact law of the particles.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ContactModel {
    /// The CUDA sample's law (the seed), bit for bit.
    #[default]
    CudaSample,
    /// Linear spring-dashpot with Coulomb friction, history and rolling resistance.
    Linear,
    /// Hertz–Mindlin with Coulomb friction, history and rolling resistance.
    HertzMindlin,
}

/// The accepted names, in the order of [`ContactModel`]'s codes (the uniform's `contact_model`).
pub const MODEL_NAMES: &str = "cuda_sample, linear, hertz_mindlin";

impl ContactModel {
    /// Its code in the uniforms.
    pub fn code(self) -> u32 {
        self as u32
    }

    /// From its code (an unknown one is the seed's).
    pub fn from_code(c: u32) -> Self {
        match c {
            1 => Self::Linear,
            2 => Self::HertzMindlin,
            _ => Self::CudaSample,
        }
    }

    /// Whether this is a granular law (rotation, friction, history), not the seed's.
    pub fn granular(self) -> bool {
        self != Self::CudaSample
    }

    /// Its name.
    pub fn name(self) -> &'static str {
        match self {
            Self::CudaSample => "cuda_sample",
            Self::Linear => "linear",
            Self::HertzMindlin => "hertz_mindlin",
        }
    }
}

impl std::str::FromStr for ContactModel {
    type Err = crate::params::ChoiceError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        crate::params::by_name(s, &[("cuda_sample", Self::CudaSample), ("linear", Self::Linear), ("hertz_mindlin", Self::HertzMindlin)])
    }
}

/// The row check of `contact_model`.
pub fn check_model(s: &str) -> Result<(), TextError> {
    s.parse::<ContactModel>().map(|_| ()).map_err(|_| TextError::NotOneOf { text: crate::params::short(s), expected: MODEL_NAMES })
}

impl Field for ContactModel {
    fn value(&self) -> Value {
        Value::Text(self.name().into())
    }
    fn put(&mut self, v: &Value) -> bool {
        put_text(self, v, |s| s.parse().ok())
    }
}

/// Tangential over normal stiffness of the linear law.
pub const LINEAR_TANGENTIAL_RATIO: f32 = 2.0 / 7.0;

/// The damping coefficient `c` (`gamma = c sqrt(m* S)`) that gives restitution `e` (in (0, 1]).
pub fn damping_coefficient(model: ContactModel, e: f64) -> f64 {
    match model {
        ContactModel::HertzMindlin => {
            // Solved once per restitution (uniforms are made every step call).
            thread_local!(static LAST: std::cell::Cell<(u64, f64)> = const { std::cell::Cell::new((u64::MAX, 0.0)) });
            LAST.with(|last| {
                let (key, c) = last.get();
                if key == e.to_bits() {
                    return c;
                }
                let c = hertz_damping(e);
                last.set((e.to_bits(), c));
                c
            })
        }
        _ => {
            let l = e.ln();
            2.0 * -l / (std::f64::consts::PI.powi(2) + l * l).sqrt()
        }
    }
}

/// The restitution of the dimensionless Hertz contact `x'' = -x^1.5 - c sqrt(3/2) x^0.25 x'`
/// (`m* d'' = -4/3 E* sqrt(R*) d^1.5 - c sqrt(m* 2 E* sqrt(R* d)) d'` scaled): entering at speed 1,
/// the speed it leaves with. RK4 until x returns to 0.
pub fn hertz_restitution(c: f64) -> f64 {
    let k = c * 1.5f64.sqrt();
    let acc = |x: f64, v: f64| -x.max(0.0).powf(1.5) - k * x.max(0.0).powf(0.25) * v;
    // The elastic contact lasts 3.22 in these units; steps of 1/2000 of it.
    let h = 3.3 / 2000.0;
    let (mut x, mut v) = (0.0f64, 1.0f64);
    for _ in 0..200_000 {
        let (k1x, k1v) = (v, acc(x, v));
        let (k2x, k2v) = (v + 0.5 * h * k1v, acc(x + 0.5 * h * k1x, v + 0.5 * h * k1v));
        let (k3x, k3v) = (v + 0.5 * h * k2v, acc(x + 0.5 * h * k2x, v + 0.5 * h * k2v));
        let (k4x, k4v) = (v + h * k3v, acc(x + h * k3x, v + h * k3v));
        let (nx, nv) = (x + h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x), v + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v));
        if nx <= 0.0 && nv < 0.0 {
            // Interpolate the speed at x = 0.
            let t = x / (x - nx);
            return -(v + t * (nv - v));
        }
        (x, v) = (nx, nv);
        if v.abs() < 1e-9 && x < 1e-9 {
            return 0.0;
        }
    }
    0.0
}

/// The Hertz damping coefficient for restitution `e`, by bisection on [`hertz_restitution`].
pub fn hertz_damping(e: f64) -> f64 {
    if e >= 1.0 {
        return 0.0;
    }
    let (mut lo, mut hi) = (0.0f64, 20.0f64);
    for _ in 0..50 {
        let mid = 0.5 * (lo + hi);
        if hertz_restitution(mid) > e {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The constants of the granular laws, as the uniforms carry them.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LawConstants {
    /// linear: `kn`, N/m; hertz_mindlin: `E*`, Pa.
    pub normal_stiffness: f32,
    /// `St / Sn`.
    pub tangential_ratio: f32,
    /// `c` of `gamma = c sqrt(m* S)`.
    pub damping_coef: f32,
}

/// The constants of `model` for these parameters.
pub fn constants(model: ContactModel, p: &crate::params::SimParams) -> LawConstants {
    let (e, nu) = (p.youngs_modulus as f64, p.poisson_ratio as f64);
    let c = damping_coefficient(model, p.restitution as f64) as f32;
    match model {
        ContactModel::HertzMindlin => {
            let e_star = e / (2.0 * (1.0 - nu * nu));
            let g = e / (2.0 * (1.0 + nu));
            let g_star = g / (2.0 * (2.0 - nu));
            LawConstants { normal_stiffness: e_star as f32, tangential_ratio: (4.0 * g_star / e_star) as f32, damping_coef: c }
        }
        _ => LawConstants { normal_stiffness: p.stiffness * p.particle_mass(), tangential_ratio: LINEAR_TANGENTIAL_RATIO, damping_coef: c },
    }
}

/// Impact speed at which [`contact_time`] is taken, m/s.
pub const REFERENCE_SPEED: f64 = 1.0;

/// Steps a contact lasts at least: the largest stable dt is the contact time over this.
pub const STEPS_PER_CONTACT: f64 = 20.0;

/// The duration of a head-on contact of two particles of `particle_radius`, s: for `linear` the
/// damped spring's half period `pi / sqrt(kn/m* (1 - zeta^2))`, for `hertz_mindlin` Hertz's
/// elastic `2.868 (m*^2 / (R* E*^2 v))^(1/5)` at [`REFERENCE_SPEED`]; `None` for the seed's.
pub fn contact_time(p: &crate::params::SimParams) -> Option<f64> {
    let model = p.contact_model;
    let k = constants(model, p);
    let m_star = p.particle_mass() as f64 / 2.0;
    let r_star = p.particle_radius as f64 / 2.0;
    match model {
        ContactModel::CudaSample => None,
        ContactModel::Linear => {
            let zeta = k.damping_coef as f64 / 2.0;
            Some(std::f64::consts::PI / (k.normal_stiffness as f64 / m_star * (1.0 - zeta * zeta).max(1e-6)).sqrt())
        }
        ContactModel::HertzMindlin => {
            let e_star = k.normal_stiffness as f64;
            Some(2.868 * (m_star * m_star / (r_star * e_star * e_star * REFERENCE_SPEED)).powf(0.2))
        }
    }
}

/// The largest stable time step of the parameters' law, s (`None` for the seed's, whose bound is
/// its own relation).
pub fn stable_dt(p: &crate::params::SimParams) -> Option<f64> {
    contact_time(p).map(|t| t / STEPS_PER_CONTACT)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_linear_coefficient_gives_the_restitution_of_the_damped_spring() {
        for e in [0.1, 0.3, 0.6, 0.9] {
            let zeta = damping_coefficient(ContactModel::Linear, e) / 2.0;
            let got = (-std::f64::consts::PI * zeta / (1.0 - zeta * zeta).sqrt()).exp();
            assert!((got - e).abs() < 1e-12, "{e}: {got}");
        }
    }

    #[test]
    fn the_hertz_coefficient_inverts_the_dimensionless_contact() {
        assert!((hertz_restitution(0.0) - 1.0).abs() < 1e-6, "elastic: {}", hertz_restitution(0.0));
        for e in [0.3, 0.6, 0.9] {
            let c = hertz_damping(e);
            assert!((hertz_restitution(c) - e).abs() < 1e-6, "{e}");
        }
        // Near LIGGGHTS' coefficient 2 sqrt(5/6) |ln e| / sqrt(pi^2 + ln^2 e) (Tsuji's fit).
        let l = 0.6f64.ln();
        let liggghts = 2.0 * (5.0f64 / 6.0).sqrt() * -l / (std::f64::consts::PI.powi(2) + l * l).sqrt();
        let c = hertz_damping(0.6);
        assert!((c / liggghts - 1.0).abs() < 0.25, "{c} against {liggghts}");
    }

    #[test]
    fn models_parse_by_name() {
        assert_eq!("hertz_mindlin".parse::<ContactModel>().unwrap(), ContactModel::HertzMindlin);
        assert!(check_model("hertz").is_err());
        for m in [ContactModel::CudaSample, ContactModel::Linear, ContactModel::HertzMindlin] {
            assert_eq!(ContactModel::from_code(m.code()), m);
            assert_eq!(m.name().parse::<ContactModel>().unwrap(), m);
        }
    }
}
