/*!
Named materials: the `material` parameter sets, as one change, the particles' size, density,
elastic constants, restitution, friction and rolling resistance, the contact law and a time step
from its contact time (at most [`crate::contact::STEPS_PER_CONTACT`] steps a contact). Values
given with it in the same change win over the material's; later changes leave `material` as it
was named (it says what was applied last, not what every value still is).

Young's moduli are reduced from the solids' (glass 63 GPa, quartz 70-95 GPa) to 10-30 MPa, as
DEM practice does for bulk flow (Lommen et al. 2014 show a pile's repose and flow unchanged
down to such moduli); the real ones would need a time step of 10^-6 s. The sources of each
value are in docs/materials.md.
*/

use serde::{Deserialize, Serialize};

use crate::contact::ContactModel;
use crate::params::{Preset, SimParams};
use crate::registry::{put_text, Field, TextError, Value};

/// A named material, or none.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Material {
    /// No material applied: the values are the preset's and the user's.
    #[default]
    Custom,
    /// Soda-lime glass beads of 2 cm radius.
    GlassBeads,
    /// Dry quartz sand, coarse-grained to 1 cm particles (0.75-1 cm).
    DrySand,
    /// Gravel of 0.75-1.5 cm, its angularity as rolling resistance.
    Gravel,
    /// The CUDA sample's law and values (its preset's contact constants, radius, density, dt).
    CudaSample,
}

/// The accepted names.
pub const MATERIAL_NAMES: &str = "custom, glass_beads, dry_sand, gravel, cuda_sample";

const TABLE: &[(&str, Material)] = &[
    ("custom", Material::Custom),
    ("glass_beads", Material::GlassBeads),
    ("dry_sand", Material::DrySand),
    ("gravel", Material::Gravel),
    ("cuda_sample", Material::CudaSample),
];

/// A granular material's constants.
struct Granular {
    radius: f32,
    radius_min: f32,
    density: f32,
    youngs_modulus: f32,
    poisson_ratio: f32,
    restitution: f32,
    friction: f32,
    wall_friction: f32,
    rolling_friction: f32,
}

impl Material {
    /// Its name.
    pub fn name(self) -> &'static str {
        TABLE.iter().find(|(_, m)| *m == self).map(|(n, _)| *n).unwrap_or("custom")
    }

    fn granular(self) -> Option<Granular> {
        Some(match self {
            // Glass: 2,500 kg/m^3, nu 0.22-0.25; glass on glass e 0.97 and mu 0.09 measured
            // (Foerster et al. 1994). Perfect spheres with those heap far below the 22-24
            // degrees of bead piles (real beads are not perfect): mu and the rolling resistance
            // are calibrated to the heap test (docs/materials.md), as DEM practice does.
            Material::GlassBeads => Granular {
                radius: 0.02,
                radius_min: 0.0,
                density: 2500.0,
                youngs_modulus: 1.0e7,
                poisson_ratio: 0.24,
                restitution: 0.9,
                friction: 0.45,
                wall_friction: 0.45,
                rolling_friction: 0.15,
            },
            // Quartz 2,650 kg/m^3, nu 0.25; sand e 0.5-0.6, mu 0.5-0.6; its angularity as rolling
            // resistance (Wensrich and Katterfeld 2012), calibrated to the heap test.
            Material::DrySand => Granular {
                radius: 0.01,
                radius_min: 0.0075,
                density: 2650.0,
                youngs_modulus: 1.0e7,
                poisson_ratio: 0.25,
                restitution: 0.55,
                friction: 0.6,
                wall_friction: 0.5,
                rolling_friction: 0.3,
            },
            // Granite 2,700 kg/m^3, nu 0.25; rock e 0.4-0.5, mu 0.6; strongly angular.
            Material::Gravel => Granular {
                radius: 0.015,
                radius_min: 0.0075,
                density: 2700.0,
                youngs_modulus: 3.0e7,
                poisson_ratio: 0.25,
                restitution: 0.45,
                friction: 0.6,
                wall_friction: 0.55,
                rolling_friction: 0.3,
            },
            Material::Custom | Material::CudaSample => return None,
        })
    }

    /// The values the material sets, as one change of these parameters `p` (its dt from the
    /// contact time of the result).
    pub fn values(self, p: &SimParams) -> Vec<(&'static str, Value)> {
        let d = |x: f32| Value::Double(crate::registry::shortest(x));
        if self == Material::CudaSample {
            let s = Preset::CudaSample.params();
            let names = ["particle_radius", "particle_density", "stiffness", "damping", "shear", "attraction", "dt", "wall_restitution"];
            let mut v: Vec<_> = names.iter().map(|&n| (n, s.get(n).expect("a row"))).collect();
            v.push(("contact_model", Value::Text("cuda_sample".into())));
            v.push(("radius_min", d(0.0)));
            return v;
        }
        let Some(g) = self.granular() else { return Vec::new() };
        let mut next = *p;
        next.contact_model = ContactModel::HertzMindlin;
        (next.particle_radius, next.particle_density, next.youngs_modulus, next.poisson_ratio, next.restitution) =
            (g.radius, g.density, g.youngs_modulus, g.poisson_ratio, g.restitution);
        let dt = crate::contact::stable_dt(&next).unwrap_or(p.dt as f64) as f32;
        // A round step just under the bound (two significant digits).
        let scale = 10f32.powi(dt.log10().floor() as i32 - 1);
        let dt = (dt / scale).floor() * scale;
        vec![
            ("contact_model", Value::Text("hertz_mindlin".into())),
            ("particle_radius", d(g.radius)),
            ("radius_min", d(g.radius_min)),
            ("particle_density", d(g.density)),
            ("youngs_modulus", d(g.youngs_modulus)),
            ("poisson_ratio", d(g.poisson_ratio)),
            ("restitution", d(g.restitution)),
            ("friction", d(g.friction)),
            ("wall_friction", d(g.wall_friction)),
            ("rolling_friction", d(g.rolling_friction)),
            ("dt", d(dt)),
        ]
    }
}

impl std::str::FromStr for Material {
    type Err = crate::params::ChoiceError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        crate::params::by_name(s, TABLE)
    }
}

/// The row check of `material`.
pub fn check_material(s: &str) -> Result<(), TextError> {
    s.parse::<Material>().map(|_| ()).map_err(|_| TextError::NotOneOf { text: crate::params::short(s), expected: MATERIAL_NAMES })
}

impl Field for Material {
    fn value(&self) -> Value {
        Value::Text(self.name().into())
    }
    fn put(&mut self, v: &Value) -> bool {
        put_text(self, v, |s| s.parse().ok())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_material_gives_a_valid_set_whose_dt_resolves_its_contact() {
        for (name, m) in TABLE {
            let mut p = SimParams::default();
            p.set_str("material", name).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!(p.material, *m);
            if let Some(t) = crate::contact::contact_time(&p) {
                let steps = t / p.dt as f64;
                assert!((crate::contact::STEPS_PER_CONTACT..crate::contact::STEPS_PER_CONTACT * 1.2).contains(&steps), "{name}: {steps}");
            }
        }
        let mut p = SimParams::default();
        p.set_many(&[("material", Value::Text("dry_sand".into())), ("friction", Value::Double(0.1))]).unwrap();
        assert_eq!((p.friction, p.particle_radius), (0.1, 0.01), "a value given with the material wins");
        assert_eq!(p.contact_model, ContactModel::HertzMindlin);
        p.set_str("material", "cuda_sample").unwrap();
        assert_eq!((p.contact_model, p.particle_radius), (ContactModel::CudaSample, 1.0 / 64.0));
    }
}
