/*!
Model parameters: each one row of `model_params!` (its field, its default in each preset, its
[`Kind`] and range, unit and description), from which [`SimParams`], its rows [`PARAMS`] and the
presets are made. Its `name` is the `--set` key, the key of a config file and the ROS 2
parameter name. Setting a value goes through [`SimParams::set_many`], which checks each value by
its row and then the whole set before committing, so a rejected value changes nothing.

The force model is the CUDA sample's `collideSpheres`, made independent of the time step:
`dv_A = dt * (-stiffness*overlap*n + damping*v_rel + shear*v_tan + attraction*r_rel)`.
*/

use glam::Vec3;
use serde::{Deserialize, Serialize};

use crate::error::{ParamError, Relation};
use crate::registry::Table;
pub use crate::registry::{short, shortest, Kind, Spec, Value};

/// Named scenes: parameters plus the particle count they are meant for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Preset {
    /// The seed's law in SI units, z up (REP 103): 16,384 particles of 2 cm radius in a 1.6 m
    /// box on the ground plane z = 0. Contact stiffness keeps the overlap of a
    /// ten-layer pile under 5% of the radius; damping gives a restitution of about 0.5; dt keeps
    /// `dt*sqrt(2*stiffness)` at 0.22, well inside the explicit scheme's stable range.
    Default,
    /// The CUDA sample's scene: dimensionless units, y up, box [-1,1]^3, 16,384 particles; its
    /// values mapped onto this integrator (stiffness = spring/dt_seed, ...).
    CudaSample,
    /// The node's scene: the default's box and block as glass beads (`material: glass_beads`,
    /// Hertz–Mindlin with Coulomb friction and rolling resistance), which fall into a pile a
    /// robot can dig.
    Pile,
}

/// Largest radius of any collider sphere, m.
pub const MAX_COLLIDER_RADIUS: f64 = 1.0e3;

const fn range(min: f64, max: f64) -> Kind {
    Kind::Double { min, max, open_min: false }
}

const fn vec3(min: f64, max: f64) -> Kind {
    Kind::Vec3 { min, max }
}

crate::parameter_table! {
    /// Physical parameters of the model, one row each (field, default in the `default` and the
    /// `cuda-sample` preset, kind and range, unit, description, read-only). Units are SI but
    /// the `cuda-sample` preset uses the sample's dimensionless numbers.
    #[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
    #[serde(deny_unknown_fields, default)]
    pub struct SimParams;
    rows PARAMS;
    /// Time step, s. (The floor keeps time advancing: a denormal dt would stop it while looking valid.)
    dt: f32 = [5.0e-4, 0.5], range(1.0e-6, 1.0), "s", "time step of one simulation step", false;
    /// Gravity, m/s^2.
    gravity: Vec3 = [Vec3::new(0.0, 0.0, -9.81), Vec3::new(0.0, -0.0003, 0.0)], vec3(-1000.0, 1000.0), "m/s^2", "gravity vector", false;
    /// Linear drag, 1/s: velocity is multiplied by `exp(-drag*dt)` each step.
    drag: f32 = [0.5, 0.0], range(0.0, 1000.0), "1/s", "linear drag: v *= exp(-drag*dt) each step", false;
    /// Fraction of the normal speed kept at a wall bounce, 0..1.
    wall_restitution: f32 = [0.3, 0.5], range(0.0, 1.0), "1", "fraction of the normal speed kept at a wall", false;
    /// Radius of every particle, m. The grid cell is one diameter.
    particle_radius: f32 = [0.02, 1.0 / 64.0], Kind::Double { min: 0.0, max: 10.0, open_min: true }, "m", "radius of every particle; grid cell = diameter", false;
    /// Contact spring, 1/s^2 (acceleration per metre of overlap); the sample's spring 0.5 / dt 0.5.
    stiffness: f32 = [1.0e5, 1.0], range(0.0, 1.0e9), "1/s^2", "contact spring (acceleration per m of overlap)", false;
    /// Contact dashpot on the whole relative velocity, 1/s.
    damping: f32 = [100.0, 0.02 / 0.5], range(0.0, 1.0e6), "1/s", "contact dashpot on the relative velocity", false;
    /// Contact dashpot on the tangential relative velocity, 1/s.
    shear: f32 = [50.0, 0.1 / 0.5], range(0.0, 1.0e6), "1/s", "contact dashpot on the tangential relative velocity", false;
    /// Attraction between touching particles, 1/s^2 (per metre of separation).
    attraction: f32 = [0.0, 0.0], range(0.0, 1.0e9), "1/s^2", "attraction between touching particles", false;
    /// The contact law: the seed's, or a granular one (rotation, friction with history, rolling).
    contact_model: crate::contact::ContactModel = [crate::contact::ContactModel::CudaSample, crate::contact::ContactModel::CudaSample],
        Kind::Text { check: crate::contact::check_model, what: crate::contact::MODEL_NAMES, max: 64 }, "",
        "contact law: cuda_sample (the seed's spring, dashpot and shear; walls reflect), linear or hertz_mindlin (Coulomb friction with history, rolling resistance, rotation; walls and colliders are contacts)", false;
    /// Coulomb friction between particles (granular laws).
    friction: f32 = [0.5, 0.5], range(0.0, 10.0), "1", "Coulomb friction coefficient between particles (linear, hertz_mindlin)", false;
    /// Coulomb friction of the walls and colliders (granular laws).
    wall_friction: f32 = [0.5, 0.5], range(0.0, 10.0), "1", "Coulomb friction coefficient of the walls and colliders (linear, hertz_mindlin)", false;
    /// Rolling resistance: a torque of `rolling_friction * |Fn| * R*` against the relative spin.
    rolling_friction: f32 = [0.0, 0.0], range(0.0, 1.0), "1", "rolling resistance coefficient: a torque of rolling_friction times the normal force times R* against the relative rotation (linear, hertz_mindlin)", false;
    /// Coefficient of restitution of a head-on contact (granular laws: it sets the damping).
    restitution: f32 = [0.5, 0.5], Kind::Double { min: 0.01, max: 1.0, open_min: false }, "1", "coefficient of restitution of a head-on contact; sets the dashpots (linear, hertz_mindlin)", false;
    /// Young's modulus of the particles and walls (Hertz–Mindlin), Pa.
    youngs_modulus: f32 = [1.0e7, 1.0e7], Kind::Double { min: 1.0e3, max: 1.0e12, open_min: false }, "Pa", "Young's modulus of the particles and walls (hertz_mindlin)", false;
    /// Poisson's ratio (Hertz–Mindlin).
    poisson_ratio: f32 = [0.25, 0.25], range(0.0, 0.49), "1", "Poisson's ratio of the particles and walls (hertz_mindlin)", false;
    /// Smallest radius of a polydisperse set (0: every particle has `particle_radius`), m.
    radius_min: f32 = [0.0, 0.0], range(0.0, 10.0), "m",
        "smallest particle radius: radii uniform in [radius_min, particle_radius] (ratio up to 2; linear, hertz_mindlin), 0: all particle_radius", false;
    /// A named material: sets the radius, density, elastic constants, friction and dt at once.
    material: crate::materials::Material = [crate::materials::Material::Custom, crate::materials::Material::Custom],
        Kind::Text { check: crate::materials::check_material, what: crate::materials::MATERIAL_NAMES, max: 64 }, "",
        "a named material (glass_beads, dry_sand, gravel, cuda_sample) that sets radius, density, contact law and constants and dt; values given with it win; custom: none", false;
    /// Density of the particles' material, kg/m^3: a particle's mass is density * 4/3 pi r^3,
    /// which turns the model's accelerations into the forces the colliders report. The default
    /// is glass beads (soda-lime glass, 2,500 kg/m^3); the cuda-sample preset's is the
    /// density of unit mass at its radius 1/64.
    particle_density: f32 = [2500.0, unit_mass_density(1.0 / 64.0)], Kind::Double { min: 0.0, max: 1.0e6, open_min: true }, "kg/m^3",
        "density of the particles' material (mass = density * 4/3 pi r^3; the colliders' wrenches follow it)", false;
    /// Centre of the collider sphere, m.
    collider_center: Vec3 = [Vec3::new(0.0, 0.0, -0.5), Vec3::new(-1.2, -0.8, 0.8)], vec3(-1.0e4, 1.0e4), "m", "centre of the collider sphere", false;
    /// Radius of the collider sphere, m (0 disables it).
    collider_radius: f32 = [0.15, 0.2], range(0.0, MAX_COLLIDER_RADIUS), "m", "radius of the collider sphere (0: none)", false;
    /// Lower corner of the world box, m.
    world_min: Vec3 = [Vec3::new(-0.8, -0.8, 0.0), Vec3::splat(-1.0)], vec3(-1.0e4, 1.0e4), "m", "lower corner of the world box", false;
    /// Upper corner of the world box, m.
    world_max: Vec3 = [Vec3::new(0.8, 0.8, 1.6), Vec3::splat(1.0)], vec3(-1.0e4, 1.0e4), "m", "upper corner of the world box", false;
}

impl Default for SimParams {
    fn default() -> Self {
        Preset::Default.params()
    }
}

impl Preset {
    /// The preset's parameters.
    pub fn params(self) -> SimParams {
        if self == Preset::Pile {
            let mut p = Preset::Default.params();
            p.set_str("material", "glass_beads").expect("glass beads on the default's values are valid");
            return p;
        }
        SimParams::preset_values(self as usize)
    }
}

impl std::str::FromStr for Preset {
    type Err = ChoiceError;
    fn from_str(s: &str) -> Result<Self, ChoiceError> {
        crate::params::by_name(s, &[("default", Self::Default), ("cuda-sample", Self::CudaSample), ("pile", Self::Pile)])
    }
}

impl Preset {
    /// The particle count the preset is meant for.
    pub fn particles(self) -> u32 {
        16_384
    }

    /// The most particles the preset's own box holds as its scene lays them out: the sample's
    /// 64^3 grid of one-diameter cells (262,144); the default's 1.6 m box of 4 cm cells (64,000
    /// cells, 65,536 particles a little over one a cell).
    pub fn capacity(self) -> u32 {
        match self {
            Preset::Default | Preset::Pile => 65_536,
            Preset::CudaSample => 262_144,
        }
    }

    /// The preset's parameters for `n` particles: its own up to [`Self::capacity`]; above, a box
    /// grown to keep the preset's density ([`Self::particles`] in its own box), around the same
    /// centre, the default's still on the ground. The one rule of the node, `simulate` and
    /// `bench` (a count past the box's capacity would pile into cells a grid cannot hold).
    pub fn params_for(self, n: u32) -> SimParams {
        let mut p = self.params();
        if n <= self.capacity() {
            return p;
        }
        let s = (n as f32 / self.particles() as f32).cbrt();
        let (lo, hi) = (p.world_min, p.world_max);
        let (centre, half) = ((lo + hi) * 0.5, (hi - lo) * 0.5 * s);
        p.world_min = centre - half;
        p.world_max = centre + half;
        if self != Preset::CudaSample {
            // On the ground plane z = 0, as the preset's own box.
            p.world_max.z -= p.world_min.z - lo.z;
            p.world_min.z = lo.z;
        }
        p
    }
}

/// The row of a parameter by name.
pub fn spec_of(name: &str) -> Option<&'static Spec> {
    SimParams::row(name)
}

/// The density that gives a particle of radius `r` unit mass.
fn unit_mass_density(r: f32) -> f32 {
    (3.0 / (4.0 * std::f64::consts::PI * (r as f64).powi(3))) as f32
}

impl SimParams {
    /// Mass of one particle, kg: `particle_density * 4/3 pi r^3`.
    pub fn particle_mass(&self) -> f32 {
        (self.particle_density as f64 * 4.0 / 3.0 * std::f64::consts::PI * (self.particle_radius as f64).powi(3)) as f32
    }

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

    /// The current value of a parameter, as the user wrote it (the shortest decimal of each f32).
    pub fn get(&self, name: &str) -> Result<Value, ParamError> {
        self.value(name).ok_or_else(|| ParamError::Unknown(short(name)))
    }

    /// Sets one parameter, checking it and the whole set; on error nothing changes.
    pub fn set(&mut self, name: &str, value: Value) -> Result<(), ParamError> {
        self.set_many(&[(name, value)])
    }

    /// Sets a parameter from its text form (`1.5` or `x,y,z`), as `--set name=value` gives it.
    pub fn set_str(&mut self, name: &str, text: &str) -> Result<(), ParamError> {
        let spec = spec_of(name).ok_or_else(|| ParamError::Unknown(short(name)))?;
        let v = spec.parse_text(text)?;
        self.set(name, v)
    }

    /// Sets several parameters as one change: each value is checked by its row, then the
    /// relations of the result; on error nothing changes.
    pub fn set_many(&mut self, values: &[(&str, Value)]) -> Result<(), ParamError> {
        let mut next = *self;
        // A material first: the values given with it win.
        for (name, value) in values.iter().filter(|(n, _)| *n == "material") {
            let spec = spec_of(name).expect("the material row");
            next.put_checked(spec, value.clone())?;
            for (n, v) in next.material.values(&next) {
                next.put_checked(spec_of(n).expect("a material's rows exist"), v)?;
            }
        }
        for (name, value) in values {
            let spec = spec_of(name).ok_or_else(|| ParamError::Unknown(short(name)))?;
            next.put_checked(spec, value.clone())?;
        }
        next.validate()?;
        *self = next;
        Ok(())
    }

    /// Replaces every parameter at once (atomically): all are checked before any is taken.
    pub fn replace(&mut self, next: SimParams) -> Result<(), ParamError> {
        next.validate()?; // every value's range, then the relations
        *self = next;
        Ok(())
    }

    /// Checks every value by its row, then the relations between parameters: the box, and the
    /// stability of the explicit scheme (`dt*sqrt(stiffness) <= 1`, `dt*damping <= 0.5`,
    /// `dt*shear <= 0.5`).
    pub fn validate(&self) -> Result<(), ParamError> {
        for spec in PARAMS {
            spec.check(self.get(spec.name)?)?;
        }
        self.check_box()?;
        if self.contact_model.granular() {
            return self.check_granular();
        }
        if self.radius_min != 0.0 {
            return Err(Relation::PolydisperseSeed { radius_min: self.radius_min }.into());
        }
        if self.dt * self.stiffness.sqrt() > 1.0 {
            return Err(Relation::UnstableSpring { value: self.dt * self.stiffness.sqrt() }.into());
        }
        for (name, c) in [("damping", self.damping), ("shear", self.shear)] {
            if self.dt * c > 0.5 {
                return Err(Relation::Overshoot { name, value: self.dt * c }.into());
            }
        }
        Ok(())
    }

    /// The granular laws' relations: radii within a ratio of 2, and a dt that resolves a contact.
    fn check_granular(&self) -> Result<(), ParamError> {
        let r = self.particle_radius;
        if self.radius_min != 0.0 && !(self.radius_min >= 0.5 * r && self.radius_min <= r) {
            return Err(Relation::RadiusRatio { radius_min: self.radius_min, radius: r }.into());
        }
        match crate::contact::stable_dt(self) {
            Some(max) if self.dt as f64 > max => Err(Relation::ContactUnresolved { dt: self.dt, max: max as f32 }.into()),
            _ => Ok(()),
        }
    }

    fn check_box(&self) -> Result<(), Relation> {
        let (lo, hi) = (self.world_min, self.world_max);
        if !(lo.x < hi.x && lo.y < hi.y && lo.z < hi.z) {
            return Err(Relation::BoxInverted { lo, hi });
        }
        let extent = hi - lo;
        if 2.0 * self.particle_radius > extent.min_element() {
            return Err(Relation::RadiusDoesNotFit { radius: self.particle_radius, side: extent.min_element() });
        }
        let cells = (extent / (2.0 * self.particle_radius)).ceil();
        if cells.x * cells.y * cells.z > MAX_BOX_CELLS {
            return Err(Relation::TooManyCells { cells: cells.x * cells.y * cells.z, max: MAX_BOX_CELLS });
        }
        Ok(())
    }
}

/// The choice named `s` among `names` (presets, backends, grid options: each `FromStr` of a
/// choice is its table); an unknown name is refused with the accepted ones.
pub fn by_name<T: Copy>(s: &str, names: &[(&str, T)]) -> Result<T, ChoiceError> {
    let s = s.trim();
    names.iter().find(|(n, _)| *n == s).map(|(_, v)| *v).ok_or_else(|| {
        let all: Vec<&str> = names.iter().map(|(n, _)| *n).collect();
        ChoiceError { given: short(s), accepted: all.join(", ") }
    })
}

/// A name that is none of a choice's (a preset, a backend, a grid).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("'{given}' is not one of {accepted}")]
pub struct ChoiceError {
    /// The name given, shortened.
    pub given: String,
    /// The names accepted.
    pub accepted: String,
}

/// Largest number of diameter-sized cells the box may span (the grid itself is capped lower; this
/// refuses absurd boxes before anything is allocated).
pub const MAX_BOX_CELLS: f32 = 1.0e12;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_read_back_as_written() {
        let mut p = Preset::Default.params();
        p.set("gravity", Value::Vec3([0.0, 0.0, -9.81])).unwrap();
        p.set("dt", Value::Double(0.0005)).unwrap();
        assert_eq!(p.get("gravity").unwrap(), Value::Vec3([0.0, 0.0, -9.81]));
        assert_eq!(p.get("dt").unwrap(), Value::Double(0.0005));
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
        assert_eq!("pile".parse::<Preset>().unwrap(), Preset::Pile);
        assert_eq!("cuda".parse::<Preset>().unwrap_err().to_string(), "'cuda' is not one of default, cuda-sample, pile");
    }

    #[test]
    fn the_pile_is_the_default_scene_as_glass_beads() {
        let (pile, default) = (Preset::Pile.params(), Preset::Default.params());
        let mut beads = default;
        beads.set_str("material", "glass_beads").unwrap();
        assert_eq!(pile, beads);
        assert_eq!(
            (pile.material, pile.contact_model),
            (crate::materials::Material::GlassBeads, crate::contact::ContactModel::HertzMindlin)
        );
        assert_eq!((pile.world_min, pile.world_max, pile.gravity), (default.world_min, default.world_max, default.gravity));
        assert!(pile.dt < default.dt && pile.friction > 0.0 && pile.rolling_friction > 0.0);
        pile.validate().unwrap();
    }

    #[test]
    fn past_its_capacity_a_preset_grows_its_box_to_keep_its_density() {
        for preset in [Preset::Default, Preset::CudaSample, Preset::Pile] {
            let own = preset.params();
            assert_eq!(preset.params_for(preset.capacity()), own, "{preset:?} holds its capacity in its own box");
            let n = 1 << 20;
            let p = preset.params_for(n);
            p.validate().unwrap();
            let volume = |q: &SimParams| (q.world_max - q.world_min).element_product() as f64;
            let density = |q: &SimParams, n: u32| n as f64 / volume(q);
            assert!((density(&p, n) / density(&own, preset.particles()) - 1.0).abs() < 1e-3, "{preset:?}");
            // Room for every particle's cell of one diameter.
            assert!(volume(&p) >= n as f64 * (2.0 * p.particle_radius as f64).powi(3), "{preset:?}");
        }
        // The default's pile stays on the ground plane; the sample's box stays centred.
        let d = Preset::Default.params_for(1 << 20);
        assert_eq!(d.world_min.z, 0.0);
        let c = Preset::CudaSample.params_for(1 << 20);
        assert_eq!(c.world_min, -c.world_max);
    }

    #[test]
    fn presets_are_valid() {
        Preset::Default.params().validate().unwrap();
        Preset::CudaSample.params().validate().unwrap();
    }

    #[test]
    fn masses_follow_the_density() {
        // The sample's particles have unit mass; the default's are 2 cm glass beads.
        assert!((Preset::CudaSample.params().particle_mass() - 1.0).abs() < 1e-6);
        let m = Preset::Default.params().particle_mass();
        assert!((m - 2500.0 * 4.0 / 3.0 * std::f32::consts::PI * 0.02f32.powi(3)).abs() < 1e-6, "{m}");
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
            let named = match &err {
                ParamError::Unknown(n) => n.as_str() == name,
                ParamError::Value(v) => v.name() == name,
                ParamError::Relation(Relation::BoxInverted { .. }) => name == "world_min",
                ParamError::Relation(Relation::UnstableSpring { .. }) => name == "stiffness",
                _ => false,
            };
            assert!(named, "{name}={text}: {err:?}");
            assert_eq!(p, before, "{name}={text} changed the parameters");
        }
    }

    #[test]
    fn set_and_get_round_trip() {
        let mut p = SimParams::default();
        p.set_str("gravity", "0,0,0").unwrap();
        assert_eq!(p.gravity, Vec3::ZERO);
        p.set_str("dt", "0.0002").unwrap();
        assert_eq!(p.get("dt").unwrap(), Value::Double(0.0002), "the value as written, not the f32's noise");
    }
}

#[cfg(test)]
mod set_many_tests {
    use super::*;

    #[test]
    fn moving_the_whole_box_at_once() {
        // Each change alone would be invalid (min above max); together they are fine.
        let mut p = Preset::CudaSample.params();
        p.set_many(&[("world_min", Value::Vec3([5.0, 5.0, 5.0])), ("world_max", Value::Vec3([7.0, 7.0, 7.0]))]).unwrap();
        assert_eq!(p.world_min, Vec3::splat(5.0));
        let before = p;
        assert!(p.set_many(&[("dt", Value::Double(0.1)), ("drag", Value::Double(f64::NAN))]).is_err());
        assert_eq!(p, before);
    }
}
