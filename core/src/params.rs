/*!
Model parameters: names, units, ranges, presets and validation, in one place.

Every parameter has one [`ParamSpec`] in [`PARAMS`]; its `name` is the `--set` key, the key of a
config file and the ROS 2 parameter name. Setting a value goes through [`SimParams::set`], which
checks the value and the whole set before committing, so a rejected value changes nothing.

The force model is the CUDA sample's, made independent of the time step (see `SEED.md`):
`dv_A = dt * (-stiffness*overlap*n + damping*v_rel + shear*v_tan + attraction*r_rel)`.
*/

use glam::Vec3;
use serde::{Deserialize, Serialize};

use crate::error::ParamError;

/// Physical parameters of the model. Units are SI-like but the `cuda-sample` preset uses the
/// sample's dimensionless numbers.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimParams {
    /// Time step, s.
    pub dt: f32,
    /// Gravity, m/s^2.
    pub gravity: Vec3,
    /// Linear drag, 1/s: velocity is multiplied by `exp(-drag*dt)` each step.
    pub drag: f32,
    /// Fraction of the normal speed kept at a wall bounce, 0..1.
    pub wall_restitution: f32,
    /// Radius of every particle, m. The grid cell is one diameter.
    pub particle_radius: f32,
    /// Contact spring, 1/s^2 (acceleration per metre of overlap).
    pub stiffness: f32,
    /// Contact dashpot on the whole relative velocity, 1/s.
    pub damping: f32,
    /// Contact dashpot on the tangential relative velocity, 1/s.
    pub shear: f32,
    /// Attraction between touching particles, 1/s^2 (per metre of separation).
    pub attraction: f32,
    /// Centre of the collider sphere, m.
    pub collider_center: Vec3,
    /// Radius of the collider sphere, m (0 disables it).
    pub collider_radius: f32,
    /// Lower corner of the world box, m.
    pub world_min: Vec3,
    /// Upper corner of the world box, m.
    pub world_max: Vec3,
}

impl Default for SimParams {
    fn default() -> Self {
        Preset::Default.params()
    }
}

/// Named scenes: parameters plus the particle count they are meant for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Preset {
    /// The scene the ROS node starts with: SI units, z up (REP 103), 16,384 particles of 2 cm
    /// radius in a 1.6 m box on the ground plane z = 0. Contact stiffness keeps the overlap of a
    /// ten-layer pile under 5% of the radius; damping gives a restitution of about 0.5; dt keeps
    /// `dt*sqrt(2*stiffness)` at 0.22, well inside the explicit scheme's stable range.
    Default,
    /// The CUDA sample's scene: dimensionless units, y up, box [-1,1]^3, 16,384 particles.
    CudaSample,
}

impl std::str::FromStr for Preset {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        crate::params::by_name(s, &[("default", Self::Default), ("cuda-sample", Self::CudaSample)])
    }
}

impl Preset {
    /// The preset's parameters.
    pub fn params(self) -> SimParams {
        match self {
            Preset::Default => SimParams {
                dt: 5.0e-4,
                gravity: Vec3::new(0.0, 0.0, -9.81),
                drag: 0.5,
                wall_restitution: 0.3,
                particle_radius: 0.02,
                stiffness: 1.0e5,
                damping: 100.0,
                shear: 50.0,
                attraction: 0.0,
                collider_center: Vec3::new(0.0, 0.0, -0.5),
                collider_radius: 0.15,
                world_min: Vec3::new(-0.8, -0.8, 0.0),
                world_max: Vec3::new(0.8, 0.8, 1.6),
            },
            // The sample's values, mapped onto this integrator: stiffness = spring/dt_seed, ...
            Preset::CudaSample => SimParams {
                dt: 0.5,
                gravity: Vec3::new(0.0, -0.0003, 0.0),
                drag: 0.0,
                wall_restitution: 0.5,
                particle_radius: 1.0 / 64.0,
                stiffness: 1.0, // spring 0.5 / dt 0.5
                damping: 0.02 / 0.5,
                shear: 0.1 / 0.5,
                attraction: 0.0,
                collider_center: Vec3::new(-1.2, -0.8, 0.8),
                collider_radius: 0.2,
                world_min: Vec3::splat(-1.0),
                world_max: Vec3::splat(1.0),
            },
        }
    }

    /// The particle count the preset is meant for.
    pub fn particles(self) -> u32 {
        16_384
    }
}

/// Whether a parameter is one number or a 3-vector.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ParamKind {
    /// One `f32`.
    Scalar,
    /// Three `f32` (`x,y,z`).
    Vec3,
}

/// A parameter value as it arrives from a user (CLI, file, ROS).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ParamValue {
    /// One number.
    Scalar(f64),
    /// Three numbers.
    Vec3([f64; 3]),
}

/// Name, unit, range and description of one parameter.
#[derive(Clone, Copy, Debug)]
pub struct ParamSpec {
    /// The parameter's name (CLI, config files, ROS).
    pub name: &'static str,
    /// Scalar or vec3.
    pub kind: ParamKind,
    /// Unit, for documentation.
    pub unit: &'static str,
    /// Smallest allowed value (each component for a vector).
    pub min: f32,
    /// Largest allowed value (each component for a vector).
    pub max: f32,
    /// Whether `min` itself is excluded.
    pub min_exclusive: bool,
    /// One line for users.
    pub description: &'static str,
}

const fn spec(
    name: &'static str,
    kind: ParamKind,
    unit: &'static str,
    min: f32,
    max: f32,
    min_exclusive: bool,
    description: &'static str,
) -> ParamSpec {
    ParamSpec { name, kind, unit, min, max, min_exclusive, description }
}

use ParamKind::{Scalar as S, Vec3 as V};

/// Every model parameter, in documentation order.
pub const PARAMS: &[ParamSpec] = &[
    // (The floor keeps time advancing: a denormal dt would stop it while looking valid.)
    spec("dt", S, "s", 1.0e-6, 1.0, false, "time step of one simulation step"),
    spec("gravity", V, "m/s^2", -1000.0, 1000.0, false, "gravity vector"),
    spec("drag", S, "1/s", 0.0, 1000.0, false, "linear drag: v *= exp(-drag*dt) each step"),
    spec("wall_restitution", S, "1", 0.0, 1.0, false, "fraction of the normal speed kept at a wall"),
    spec("particle_radius", S, "m", 0.0, 10.0, true, "radius of every particle; grid cell = diameter"),
    spec("stiffness", S, "1/s^2", 0.0, 1.0e9, false, "contact spring (acceleration per m of overlap)"),
    spec("damping", S, "1/s", 0.0, 1.0e6, false, "contact dashpot on the relative velocity"),
    spec("shear", S, "1/s", 0.0, 1.0e6, false, "contact dashpot on the tangential relative velocity"),
    spec("attraction", S, "1/s^2", 0.0, 1.0e9, false, "attraction between touching particles"),
    spec("collider_center", V, "m", -1.0e4, 1.0e4, false, "centre of the collider sphere"),
    spec("collider_radius", S, "m", 0.0, 1.0e3, false, "radius of the collider sphere (0: none)"),
    spec("world_min", V, "m", -1.0e4, 1.0e4, false, "lower corner of the world box"),
    spec("world_max", V, "m", -1.0e4, 1.0e4, false, "upper corner of the world box"),
];

/// The spec of a parameter by name.
pub fn spec_of(name: &str) -> Option<&'static ParamSpec> {
    PARAMS.iter().find(|s| s.name == name)
}

impl SimParams {
    /// The "up" axis and its sign: against the largest component of gravity (+z when there is
    /// no gravity).
    pub fn up_axis(&self) -> (usize, f32) {
        let g = self.gravity;
        if g == Vec3::ZERO {
            return (2, 1.0);
        }
        let a = g.abs().max_position();
        (a, -g[a].signum())
    }

    fn slot(&mut self, name: &str) -> Option<Slot<'_>> {
        Some(match name {
            "dt" => Slot::S(&mut self.dt),
            "gravity" => Slot::V(&mut self.gravity),
            "drag" => Slot::S(&mut self.drag),
            "wall_restitution" => Slot::S(&mut self.wall_restitution),
            "particle_radius" => Slot::S(&mut self.particle_radius),
            "stiffness" => Slot::S(&mut self.stiffness),
            "damping" => Slot::S(&mut self.damping),
            "shear" => Slot::S(&mut self.shear),
            "attraction" => Slot::S(&mut self.attraction),
            "collider_center" => Slot::V(&mut self.collider_center),
            "collider_radius" => Slot::S(&mut self.collider_radius),
            "world_min" => Slot::V(&mut self.world_min),
            "world_max" => Slot::V(&mut self.world_max),
            _ => return None,
        })
    }

    /// The current value of a parameter, as the user wrote it: the shortest decimal that is this
    /// f32 (`-9.81`, not `-9.8100004196167`).
    pub fn get(&self, name: &str) -> Result<ParamValue, ParamError> {
        let mut copy = *self;
        match copy.slot(name) {
            Some(Slot::S(v)) => Ok(ParamValue::Scalar(shortest(*v))),
            Some(Slot::V(v)) => Ok(ParamValue::Vec3([shortest(v.x), shortest(v.y), shortest(v.z)])),
            None => Err(ParamError::Unknown(name.to_string())),
        }
    }

    /// Sets one parameter, checking it and the whole set; on error nothing changes.
    pub fn set(&mut self, name: &str, value: ParamValue) -> Result<(), ParamError> {
        self.set_many(&[(name, value)])
    }

    /// Sets a parameter from its text form (`1.5` or `x,y,z`), as `--set name=value` gives it.
    pub fn set_str(&mut self, name: &str, text: &str) -> Result<(), ParamError> {
        let spec = spec_of(name).ok_or_else(|| ParamError::Unknown(name.to_string()))?;
        let parse = |t: &str| -> Result<f64, ParamError> {
            t.trim().parse::<f64>().map_err(|_| ParamError::Parse { name: spec.name, text: text.to_string() })
        };
        let value = match spec.kind {
            ParamKind::Scalar => ParamValue::Scalar(parse(text)?),
            ParamKind::Vec3 => {
                let parts: Vec<&str> = text.split(',').collect();
                if parts.len() != 3 {
                    return Err(ParamError::Kind { name: spec.name, expected: "three numbers x,y,z" });
                }
                ParamValue::Vec3([parse(parts[0])?, parse(parts[1])?, parse(parts[2])?])
            }
        };
        self.set(name, value)
    }

    /// Sets several parameters as one change: each value's range is checked, then the relations
    /// of the result; on error nothing changes.
    pub fn set_many(&mut self, values: &[(&str, ParamValue)]) -> Result<(), ParamError> {
        let mut next = *self;
        for (name, value) in values {
            next.set_unchecked(name, *value)?;
        }
        next.validate()?;
        *self = next;
        Ok(())
    }

    /// Writes a value after checking its kind and range only.
    fn set_unchecked(&mut self, name: &str, value: ParamValue) -> Result<(), ParamError> {
        let spec = spec_of(name).ok_or_else(|| ParamError::Unknown(name.to_string()))?;
        match (self.slot(name), value) {
            (Some(Slot::S(s)), ParamValue::Scalar(v)) => {
                check_range(spec, v)?;
                *s = v as f32;
            }
            (Some(Slot::V(s)), ParamValue::Vec3(v)) => {
                v.iter().try_for_each(|&c| check_range(spec, c))?;
                *s = Vec3::new(v[0] as f32, v[1] as f32, v[2] as f32);
            }
            (Some(Slot::S(_)), _) => return Err(ParamError::Kind { name: spec.name, expected: "a number" }),
            (Some(Slot::V(_)), _) => return Err(ParamError::Kind { name: spec.name, expected: "three numbers x,y,z" }),
            (None, _) => return Err(ParamError::Unknown(name.to_string())),
        }
        Ok(())
    }

    /// Replaces every parameter at once (atomically): all are checked before any is taken.
    pub fn replace(&mut self, next: SimParams) -> Result<(), ParamError> {
        next.validate()?; // every value's range, then the relations
        *self = next;
        Ok(())
    }

    /// Checks the relations between parameters: ranges of each value, the box, and the stability
    /// of the explicit scheme (`dt*sqrt(stiffness) <= 1`, `dt*damping <= 0.5`, `dt*shear <= 0.5`).
    pub fn validate(&self) -> Result<(), ParamError> {
        for spec in PARAMS {
            let values = match self.get(spec.name)? {
                ParamValue::Scalar(v) => vec![v],
                ParamValue::Vec3(v) => v.to_vec(),
            };
            for v in values {
                check_range(spec, v)?;
            }
        }
        let (lo, hi) = (self.world_min, self.world_max);
        if !(lo.x < hi.x && lo.y < hi.y && lo.z < hi.z) {
            return Err(ParamError::Relation(format!("world_min {lo} must be below world_max {hi} on every axis")));
        }
        let extent = hi - lo;
        if 2.0 * self.particle_radius > extent.min_element() {
            return Err(ParamError::Relation(format!(
                "particle_radius {} does not fit the world box (smallest side {})",
                self.particle_radius,
                extent.min_element()
            )));
        }
        let cells = (extent / (2.0 * self.particle_radius)).ceil();
        if cells.x * cells.y * cells.z > MAX_BOX_CELLS {
            return Err(ParamError::Relation(format!(
                "the world box spans {} cells of one particle diameter; at most {MAX_BOX_CELLS:e} \
                 are allowed (raise particle_radius or shrink the box)",
                cells.x * cells.y * cells.z
            )));
        }
        if self.dt * self.stiffness.sqrt() > 1.0 {
            return Err(ParamError::Relation(format!(
                "dt*sqrt(stiffness) = {:.3} > 1: the explicit contact spring is unstable; \
                 lower dt or stiffness",
                self.dt * self.stiffness.sqrt()
            )));
        }
        for (name, c) in [("damping", self.damping), ("shear", self.shear)] {
            if self.dt * c > 0.5 {
                return Err(ParamError::Relation(format!(
                    "dt*{name} = {:.3} > 0.5: the contact dashpot overshoots; lower dt or {name}",
                    self.dt * c
                )));
            }
        }
        Ok(())
    }
}

/// The choice named `s` among `names` (presets, backends, grid options: each `FromStr` of a
/// choice is its table); an unknown name is refused with the accepted ones.
pub fn by_name<T: Copy>(s: &str, names: &[(&str, T)]) -> Result<T, String> {
    let s = s.trim();
    names.iter().find(|(n, _)| *n == s).map(|(_, v)| *v).ok_or_else(|| {
        let all: Vec<&str> = names.iter().map(|(n, _)| *n).collect();
        format!("'{}' is not one of {}", short(s), all.join(", "))
    })
}

/// At most 64 characters of a user's string, for a reply, an error or a log line.
pub fn short(s: &str) -> String {
    match s.char_indices().nth(64) {
        Some((i, _)) => format!("{}... ({} bytes)", &s[..i], s.len()),
        None => s.to_string(),
    }
}

/// Largest number of diameter-sized cells the box may span (the grid itself is capped lower; this
/// refuses absurd boxes before anything is allocated).
pub const MAX_BOX_CELLS: f32 = 1.0e12;

enum Slot<'a> {
    S(&'a mut f32),
    V(&'a mut Vec3),
}

fn check_range(spec: &ParamSpec, v: f64) -> Result<(), ParamError> {
    if !v.is_finite() {
        return Err(ParamError::NotFinite { name: spec.name });
    }
    let below = if spec.min_exclusive { v <= spec.min as f64 } else { v < spec.min as f64 };
    if below || v > spec.max as f64 {
        let open = if spec.min_exclusive { "(" } else { "[" };
        return Err(ParamError::Range { name: spec.name, value: v, range: format!("{open}{}, {}] {}", spec.min, spec.max, spec.unit) });
    }
    Ok(())
}

/// The shortest decimal of `x` (Rust's `Display` of an f32 prints it), as an f64: the value a
/// user wrote, where `x as f64` shows the f32's binary noise (`-9.8100004196167` for `-9.81`).
pub fn shortest(x: f32) -> f64 {
    x.to_string().parse().unwrap_or(x as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_read_back_as_written() {
        let mut p = Preset::Default.params();
        p.set("gravity", ParamValue::Vec3([0.0, 0.0, -9.81])).unwrap();
        p.set("dt", ParamValue::Scalar(0.0005)).unwrap();
        assert_eq!(p.get("gravity").unwrap(), ParamValue::Vec3([0.0, 0.0, -9.81]));
        assert_eq!(p.get("dt").unwrap(), ParamValue::Scalar(0.0005));
        assert_eq!(shortest(0.1), 0.1);
        // Always the same f32 back.
        for x in [f32::MAX, f32::MIN_POSITIVE, 1e-45, -9.81, 1.0 / 3.0, 12345.678] {
            assert_eq!(shortest(x) as f32, x, "{x}");
        }
    }

    #[test]
    fn choices_parse_by_name_and_refuse_others_naming_the_accepted() {
        assert_eq!(" cuda-sample ".parse::<Preset>().unwrap(), Preset::CudaSample);
        assert_eq!("default".parse::<Preset>().unwrap(), Preset::Default);
        assert_eq!("cuda".parse::<Preset>().unwrap_err(), "'cuda' is not one of default, cuda-sample");
    }

    #[test]
    fn presets_are_valid() {
        Preset::Default.params().validate().unwrap();
        Preset::CudaSample.params().validate().unwrap();
    }

    #[test]
    fn cuda_sample_maps_the_seed_constants() {
        // One step of the sample's dt gives the sample's velocity change: dt*stiffness = spring.
        let p = Preset::CudaSample.params();
        assert_eq!(p.dt * p.stiffness, 0.5);
        assert_eq!(p.dt * p.damping, 0.02);
        assert!((p.dt * p.shear - 0.1).abs() < 1e-7);
    }

    #[test]
    fn bad_values_are_rejected_and_change_nothing() {
        let mut p = SimParams::default();
        let before = p;
        for (name, text) in [
            ("dt", "NaN"),
            ("dt", "inf"),
            ("dt", "-0.1"),
            ("dt", "0"),
            ("particle_radius", "-1"),
            ("gravity", "1,2"),
            ("gravity", "1,nan,2"),
            ("nonsense", "1"),
            ("world_min", "0.9,0.9,2"),
            ("stiffness", "1e8"),
            ("wall_restitution", "1.5"),
        ] {
            let err = p.set_str(name, text).unwrap_err();
            assert!(err.to_string().contains(name), "{err} should name {name}");
            assert_eq!(p, before, "{name}={text} changed the parameters");
        }
    }

    #[test]
    fn set_and_get_round_trip() {
        let mut p = SimParams::default();
        p.set_str("gravity", "0,0,0").unwrap();
        assert_eq!(p.gravity, Vec3::ZERO);
        p.set_str("dt", "0.0002").unwrap();
        assert_eq!(p.get("dt").unwrap(), ParamValue::Scalar(0.0002), "the value as written, not the f32's noise");
    }
}

#[cfg(test)]
mod set_many_tests {
    use super::*;

    #[test]
    fn moving_the_whole_box_at_once() {
        // Each change alone would be invalid (min above max); together they are fine.
        let mut p = Preset::CudaSample.params();
        p.set_many(&[("world_min", ParamValue::Vec3([5.0, 5.0, 5.0])), ("world_max", ParamValue::Vec3([7.0, 7.0, 7.0]))]).unwrap();
        assert_eq!(p.world_min, Vec3::splat(5.0));
        let before = p;
        assert!(p.set_many(&[("dt", ParamValue::Scalar(0.1)), ("drag", ParamValue::Scalar(f64::NAN))]).is_err());
        assert_eq!(p, before);
    }
}
