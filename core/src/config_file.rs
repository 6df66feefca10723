/*!
The CLI's `--config` file: a YAML or JSON map of model parameter names to numbers or `[x, y, z]`
lists, applied to [`SimParams`] as one validated set. (The node's launch_ros parameter files are
`ros::params_file`.)
*/

use std::collections::HashSet;

use serde::de::{Deserializer, Error as _, MapAccess, Visitor};
use serde::Deserialize;

use crate::error::{ConfigError, ParamError};
use crate::params::{short, spec_of, SimParams};
use crate::registry::Value;

/// How a `--config` file is written.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ConfigFormat {
    /// YAML.
    Yaml,
    /// JSON.
    Json,
}

impl ConfigFormat {
    /// The format of a file by its extension (`.json`, else YAML).
    pub fn of(path: &std::path::Path) -> Self {
        if path.extension().is_some_and(|e| e == "json") {
            Self::Json
        } else {
            Self::Yaml
        }
    }
}

/// Bounds of a `--config` file's YAML: far above a file of every parameter.
const LIMITS: crate::yaml::Limits = crate::yaml::Limits { depth: 8, nodes: 10_000 };

impl SimParams {
    /// Applies a config file's text (JSON if `json`, else YAML). Unknown names, bad values and a
    /// name given twice are errors, and then nothing changes.
    pub fn apply_config_text(&mut self, text: &str, format: ConfigFormat) -> Result<(), ParamError> {
        let values = match format {
            ConfigFormat::Json => json_values(text)?,
            ConfigFormat::Yaml => yaml_values(text)?,
        };
        let named: Vec<(&str, Value)> = values.iter().map(|(n, v)| (*n, v.clone())).collect();
        self.set_many(&named)
    }
}

/// The values of a YAML config: a mapping of parameter names to values, each once.
fn yaml_values(text: &str) -> Result<Vec<(&'static str, Value)>, ParamError> {
    let doc = crate::yaml::parse(text, LIMITS).map_err(ConfigError::from)?;
    let pairs = doc.as_map().ok_or(ConfigError::NotAMap)?;
    let mut seen = HashSet::new();
    let mut out = Vec::new();
    for (k, v) in pairs {
        let name = k.as_str().ok_or(ConfigError::Key { at: k.at })?;
        if !seen.insert(name) {
            return Err(ConfigError::Twice(short(name)).into());
        }
        let spec = spec_of(name).ok_or_else(|| ParamError::Unknown(short(name)))?;
        out.push((spec.name, spec.from_yaml(v)?));
    }
    Ok(out)
}

/// The values of a JSON config, as [`yaml_values`].
fn json_values(text: &str) -> Result<Vec<(&'static str, Value)>, ParamError> {
    let Entries(map) = serde_json::from_str(text).map_err(|e| match e.classify() {
        serde_json::error::Category::Data if e.to_string().contains("given twice") => ConfigError::Twice(twice(&e)),
        _ => ConfigError::Json { line: e.line(), column: e.column() },
    })?;
    let mut out = Vec::new();
    for (name, value) in &map {
        let spec = spec_of(name).ok_or_else(|| ParamError::Unknown(short(name)))?;
        out.push((spec.name, spec.from_json(value)?));
    }
    Ok(out)
}

/// The name a "given twice" error of [`Entries`] carries.
fn twice(e: &serde_json::Error) -> String {
    let m = e.to_string();
    m.split('\'').nth(1).unwrap_or_default().to_string()
}

/// A JSON file's top-level map in file order. A name given twice is an error: a JSON parser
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
                        return Err(A::Error::custom(format!("'{}' is given twice", short(&name))));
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
        p.apply_config_text("dt: 0.0001\ngravity: [0, 0, -1]\n", ConfigFormat::Yaml).unwrap();
        assert_eq!(p.gravity, Vec3::new(0.0, 0.0, -1.0));
        p.apply_config_text(r#"{"drag": 2.0}"#, ConfigFormat::Json).unwrap();
        assert_eq!(p.drag, 2.0);
        let before = p;
        assert!(p.apply_config_text("dt: 0.0001\nbogus: 1\n", ConfigFormat::Yaml).is_err());
        assert!(p.apply_config_text("dt: [1, 2]\n", ConfigFormat::Yaml).is_err());
        assert!(p.apply_config_text("{not json", ConfigFormat::Json).is_err());
        assert_eq!(p, before);
    }

    #[test]
    fn a_name_given_twice_is_refused_and_changes_nothing() {
        let mut p = SimParams::default();
        let before = p;
        for (text, format) in
            [("dt: 0.0001\ndrag: 1.0\ndt: 0.0002\n", ConfigFormat::Yaml), (r#"{"dt": 0.0001, "dt": 0.0002}"#, ConfigFormat::Json)]
        {
            let err = p.apply_config_text(text, format).unwrap_err();
            assert_eq!(err, ParamError::Config(ConfigError::Twice("dt".into())), "{text}");
            assert_eq!(p, before);
        }
    }
}
