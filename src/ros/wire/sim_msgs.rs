/*!
The node's own messages, package `particle_sim_msgs` (`msg/msg/`): [`SimStats`] and
[`SimParams`] (every model parameter, following the registry's rows), serde mirrors checked
byte for byte against rclpy's serializer in `tests/e2e/test_wire.py`.
*/

use serde::{Deserialize, Serialize};

use crate::ros::wire::Time;

/// particle_sim_msgs/SimStats (`msg/msg/SimStats.msg`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SimStats {
    /// Wall-clock time of the state.
    pub stamp: Time,
    /// Steps done.
    pub step: u64,
    /// Simulated time, s.
    pub sim_time: f64,
    /// Particles.
    pub particle_count: u32,
    /// Points in the last cloud published.
    pub published_points: u32,
    /// Steps per wall-clock second.
    pub steps_per_second: f64,
    /// Clouds published per second.
    pub publish_rate: f64,
    /// Simulated seconds per wall-clock second.
    pub realtime_factor: f64,
    /// Mean 0.5*|v|^2.
    pub kinetic_energy: f64,
    /// Largest speed.
    pub max_speed: f64,
    /// Atomic grid overflow.
    pub grid_overflow: u32,
    /// Contacts of a granular law without a contact slot, since the state was loaded.
    pub contact_overflow: u32,
    /// Backend and adapter.
    pub backend: String,
}

/// particle_sim_msgs/SimParams (`msg/msg/SimParams.msg`): every model parameter in
/// [`crate::params::PARAMS`] order, a number as a float64, a vector as three (a geometry_msgs
/// Vector3 or Point: the same bytes), a choice as a string. It follows the registry's rows and names none
/// of them; `tests/e2e/test_wire.py` checks its bytes against rclpy's for the `.msg` file.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SimParams {
    /// The values, one per row of `PARAMS`.
    pub values: Vec<crate::registry::Value>,
}

impl From<&crate::params::SimParams> for SimParams {
    fn from(p: &crate::params::SimParams) -> Self {
        Self { values: crate::params::PARAMS.iter().filter_map(|s| p.get(s.name).ok()).collect() }
    }
}

impl SimParams {
    /// Name and value of every parameter, for validation through [`crate::params`].
    pub fn values(&self) -> Vec<(&'static str, crate::registry::Value)> {
        crate::params::PARAMS.iter().map(|s| s.name).zip(self.values.iter().cloned()).collect()
    }
}

impl Serialize for SimParams {
    fn serialize<S: serde::Serializer>(&self, ser: S) -> Result<S::Ok, S::Error> {
        use crate::registry::Value;
        use serde::ser::SerializeTuple;
        let mut t = ser.serialize_tuple(self.values.len())?;
        for v in &self.values {
            match v {
                Value::Vec3([x, y, z]) => t.serialize_element(&(x, y, z))?,
                Value::Double(x) => t.serialize_element(x)?,
                Value::Text(s) => t.serialize_element(s.as_str())?,
                _ => return Err(serde::ser::Error::custom("a model parameter is a number, three, or a name")),
            }
        }
        t.end()
    }
}

impl<'de> Deserialize<'de> for SimParams {
    fn deserialize<D: serde::Deserializer<'de>>(de: D) -> Result<Self, D::Error> {
        use crate::registry::{Kind, Value};
        struct Visit;
        impl<'de> serde::de::Visitor<'de> for Visit {
            type Value = SimParams;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("particle_sim_msgs/SimParams")
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut seq: A) -> Result<SimParams, A::Error> {
                let mut values = Vec::with_capacity(crate::params::PARAMS.len());
                for spec in crate::params::PARAMS {
                    let missing = || serde::de::Error::custom(format!("SimParams ends before {}", spec.name));
                    values.push(
                        match spec.kind {
                            Kind::Vec3 { .. } => seq.next_element::<(f64, f64, f64)>()?.map(|(x, y, z)| Value::Vec3([x, y, z])),
                            Kind::Text { .. } => seq.next_element::<String>()?.map(Value::Text),
                            _ => seq.next_element::<f64>()?.map(Value::Double),
                        }
                        .ok_or_else(missing)?,
                    );
                }
                Ok(SimParams { values })
            }
        }
        de.deserialize_tuple(crate::params::PARAMS.len(), Visit)
    }
}
