/*!
The CLI's `--config` file: a YAML or JSON map of model parameter names to numbers or `[x, y, z]`
lists, applied to [`SimParams`] as one validated set. (The node's launch_ros parameter files are
`ros::params_file`.)
*/

use std::collections::HashSet;

use serde::de::{Deserializer, Error as _, MapAccess, Visitor};
use serde::Deserialize;

use crate::error::ParamError;
use crate::params::{spec_of, SimParams};

impl SimParams {
    /// Applies a config file's text (JSON if `json`, else YAML). Unknown names, bad values and a
    /// name given twice are errors, and then nothing changes.
    pub fn apply_config_text(&mut self, text: &str, json: bool) -> Result<(), ParamError> {
        let Entries(map) = if json {
            serde_json::from_str(text).map_err(|e| ParamError::Config(e.to_string()))?
        } else {
            serde_yaml_ng::from_str(text).map_err(|e| ParamError::Config(e.to_string()))?
        };
        let mut values = Vec::new();
        for (name, value) in &map {
            let spec = spec_of(name).ok_or_else(|| ParamError::Unknown(crate::params::short(name)))?;
            values.push((spec.name, spec.from_json(value).map_err(ParamError::Invalid)?));
        }
        self.set_many(&values)
    }
}

/// The file's top-level map in file order. A name given twice is an error: YAML and JSON parsers
/// would keep one of the two values without a word.
struct Entries(Vec<(String, serde_json::Value)>);

impl<'de> Deserialize<'de> for Entries {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Visit;
        impl<'de> Visitor<'de> for Visit {
            type Value = Entries;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a map of parameter names to values")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut m: A) -> Result<Entries, A::Error> {
                let (mut out, mut seen) = (Vec::new(), HashSet::new());
                while let Some((name, value)) = m.next_entry::<String, serde_json::Value>()? {
                    if !seen.insert(name.clone()) {
                        return Err(A::Error::custom(format!("'{}' is given twice", crate::params::short(&name))));
                    }
                    out.push((name, value));
                }
                Ok(Entries(out))
            }
        }
        d.deserialize_map(Visit)
    }
}

#[cfg(test)]
mod tests {
    use glam::Vec3;

    use super::*;

    #[test]
    fn config_files() {
        let mut p = SimParams::default();
        p.apply_config_text("dt: 0.0001\ngravity: [0, 0, -1]\n", false).unwrap();
        assert_eq!(p.gravity, Vec3::new(0.0, 0.0, -1.0));
        p.apply_config_text(r#"{"drag": 2.0}"#, true).unwrap();
        assert_eq!(p.drag, 2.0);
        let before = p;
        assert!(p.apply_config_text("dt: 0.0001\nbogus: 1\n", false).is_err());
        assert!(p.apply_config_text("dt: [1, 2]\n", false).is_err());
        assert!(p.apply_config_text("{not json", true).is_err());
        assert_eq!(p, before);
    }

    #[test]
    fn a_name_given_twice_is_refused_and_changes_nothing() {
        let mut p = SimParams::default();
        let before = p;
        for (text, json) in [("dt: 0.0001\ndrag: 1.0\ndt: 0.0002\n", false), (r#"{"dt": 0.0001, "dt": 0.0002}"#, true)] {
            let err = p.apply_config_text(text, json).unwrap_err().to_string();
            assert!(err.contains("'dt' is given twice"), "{err}");
            assert_eq!(p, before);
        }
    }
}
