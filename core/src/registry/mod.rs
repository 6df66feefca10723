/*!
The one schema of every parameter, the model's and the node's alike: a [`Spec`] row (name, type
and range as a [`Kind`], unit, description, read-only or live) and typed [`Value`]s. Every
source parses into a `Value` through its row: command-line text ([`Spec::parse_text`]), a config
file's JSON or YAML value ([`Spec::from_json`], [`Spec::from_yaml`]), a ROS parameter (the node
converts at its boundary); [`Spec::check`] is the one range check, and a refusal is a
[`ValueError`]. A table of rows is one [`parameter_table!`](crate::parameter_table): the model's is
[`crate::params::SimParams`], the node's settings are the node crate's, both made by it.
*/

mod error;

pub use error::{num, Range, TextError, ValueError};

/// A parameter's storage in its store (a field of `SimParams` or of the node's settings): it
/// reads as a typed [`Value`] and takes one of its own type (its row has checked it).
pub trait Field {
    /// The value; an `f32` as the shortest decimal that is it (`-9.81`, not `-9.8100004196167`).
    fn value(&self) -> Value;
    /// Writes `v` if it is of the field's type.
    fn put(&mut self, v: &Value) -> bool;
}

impl Field for f32 {
    fn value(&self) -> Value {
        Value::Double(shortest(*self))
    }
    fn put(&mut self, v: &Value) -> bool {
        matches!(v, Value::Double(x) if { *self = *x as f32; true })
    }
}

impl Field for glam::Vec3 {
    fn value(&self) -> Value {
        Value::Vec3([shortest(self.x), shortest(self.y), shortest(self.z)])
    }
    fn put(&mut self, v: &Value) -> bool {
        matches!(v, Value::Vec3([x, y, z]) if { *self = glam::Vec3::new(*x as f32, *y as f32, *z as f32); true })
    }
}

impl Field for f64 {
    fn value(&self) -> Value {
        Value::Double(*self)
    }
    fn put(&mut self, v: &Value) -> bool {
        matches!(v, Value::Double(x) if { *self = *x; true })
    }
}

impl Field for u32 {
    fn value(&self) -> Value {
        Value::Integer(*self as i64)
    }
    fn put(&mut self, v: &Value) -> bool {
        matches!(v, Value::Integer(i) if u32::try_from(*i).map(|i| *self = i).is_ok())
    }
}

impl Field for bool {
    fn value(&self) -> Value {
        Value::Bool(*self)
    }
    fn put(&mut self, v: &Value) -> bool {
        matches!(v, Value::Bool(b) if { *self = *b; true })
    }
}

impl Field for String {
    fn value(&self) -> Value {
        Value::Text(self.clone())
    }
    fn put(&mut self, v: &Value) -> bool {
        put_text(self, v, |s| Some(s.to_string()))
    }
}

/// A list: its comma-separated items as text.
impl Field for Vec<String> {
    fn value(&self) -> Value {
        Value::Text(self.join(","))
    }
    fn put(&mut self, v: &Value) -> bool {
        put_text(self, v, |s| Some(list(s).into_iter().map(str::to_string).collect()))
    }
}

/// A list of numbers: its comma-separated items as text.
impl Field for Vec<f32> {
    fn value(&self) -> Value {
        Value::Text(self.iter().map(f32::to_string).collect::<Vec<_>>().join(","))
    }
    fn put(&mut self, v: &Value) -> bool {
        put_text(self, v, |s| list(s).into_iter().map(|r| r.parse().ok()).collect())
    }
}

/// Writes text `v` into `slot` as `parse` reads it (the field of a text row).
pub fn put_text<T>(slot: &mut T, v: &Value, parse: impl Fn(&str) -> Option<T>) -> bool {
    match v {
        Value::Text(s) => parse(s).map(|x| *slot = x).is_some(),
        _ => false,
    }
}

/// The items of a comma-separated list (none for '').
pub fn list(s: &str) -> Vec<&str> {
    s.split(',').map(str::trim).filter(|x| !x.is_empty()).collect()
}

/// The shortest decimal of `x` (Rust's `Display` of an f32 prints it), as an f64: the value a
/// user wrote, where `x as f64` shows the f32's binary noise (`-9.8100004196167` for `-9.81`).
pub fn shortest(x: f32) -> f64 {
    x.to_string().parse().unwrap_or(x as f64)
}

/// A parameter value, typed: what every source parses into and every store hands out.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    /// A number.
    Double(f64),
    /// Three numbers.
    Vec3([f64; 3]),
    /// An integer.
    Integer(i64),
    /// `true` or `false`.
    Bool(bool),
    /// Text (a list is its comma-separated items).
    Text(String),
}

/// The type and range of a parameter.
#[derive(Clone, Copy, Debug)]
pub enum Kind {
    /// A finite number in `min..=max` (`min` itself excluded when `open_min`).
    Double {
        /// Lower bound.
        min: f64,
        /// Upper bound.
        max: f64,
        /// Whether `min` itself is refused.
        open_min: bool,
    },
    /// Three finite numbers, each in `min..=max`.
    Vec3 {
        /// Lower bound of each component.
        min: f64,
        /// Upper bound of each component.
        max: f64,
    },
    /// An integer in `min..=max`.
    Integer {
        /// Lower bound.
        min: i64,
        /// Upper bound.
        max: i64,
    },
    /// A rate in Hz: 0 (off) when `off`, else within [`MIN_RATE`]..=[`MAX_RATE`] (a rate below
    /// it, a denormal say, would be a period of years that looks valid).
    Rate {
        /// Whether 0 turns the output off.
        off: bool,
    },
    /// `true` or `false`.
    Bool,
    /// Text that `check` accepts; `what` says which.
    Text {
        /// Refuses a bad value with the reason.
        check: fn(&str) -> Result<(), TextError>,
        /// The accepted values, for the description.
        what: &'static str,
        /// Longest value, bytes (checked before `check` reads it).
        max: usize,
    },
}

/// Largest rate, Hz.
pub const MAX_RATE: f64 = 1000.0;
/// Smallest rate other than 0 (off), Hz: one message every 1,000 s.
pub const MIN_RATE: f64 = 1.0e-3;
/// Longest text most text parameters take, bytes (16 frame names of 256 characters fit).
pub const MAX_TEXT: usize = 16 * 1024;

/// One parameter's row.
#[derive(Clone, Copy, Debug)]
pub struct Spec {
    /// The name: the ROS parameter, the `--set`/config-file key (`--` + the name with `-` for
    /// `_` for a node setting's flag).
    pub name: &'static str,
    /// Type and range.
    pub kind: Kind,
    /// Unit ("" if none).
    pub unit: &'static str,
    /// What it does, one line.
    pub description: &'static str,
    /// Fixed once the node runs.
    pub read_only: bool,
}

impl Spec {
    /// `v` checked against the row, in the row's own type (an integer is taken for a number, as
    /// `-p rate:=10` gives it; `-0.0` is taken as `0.0`).
    pub fn check(&self, v: Value) -> Result<Value, ValueError> {
        let name = self.name;
        let number = match v {
            Value::Integer(i) => Some(i as f64),
            Value::Double(x) => Some(x + 0.0),
            _ => None,
        };
        match (self.kind, number, v) {
            (Kind::Double { min, max, open_min }, Some(x), _) => {
                let low = if open_min { x <= min } else { x < min };
                if !x.is_finite() || low || x > max {
                    return Err(ValueError::OutOfRange { name, value: x, range: Range { min, max, open_min }, unit: self.unit });
                }
                Ok(Value::Double(x))
            }
            (Kind::Vec3 { min, max }, _, Value::Vec3(a)) => {
                if let Some(x) = a.iter().find(|x| !x.is_finite() || **x < min || **x > max) {
                    return Err(ValueError::OutOfRange { name, value: *x, range: Range { min, max, open_min: false }, unit: self.unit });
                }
                Ok(Value::Vec3(a.map(|x| x + 0.0)))
            }
            (Kind::Rate { off }, Some(x), _) => {
                if (off && x == 0.0) || (MIN_RATE..=MAX_RATE).contains(&x) {
                    return Ok(Value::Double(x));
                }
                Err(ValueError::NotARate { name, value: x, off })
            }
            (Kind::Integer { min, max }, _, Value::Integer(i)) => {
                if !(min..=max).contains(&i) {
                    return Err(ValueError::IntegerOutOfRange { name, value: i, min, max });
                }
                Ok(Value::Integer(i))
            }
            (Kind::Text { check, max, .. }, _, Value::Text(text)) => {
                if text.len() > max {
                    return Err(ValueError::TooLong { name, len: text.len(), max });
                }
                check(&text).map_err(|why| ValueError::Text { name, why })?;
                Ok(Value::Text(text))
            }
            (Kind::Bool, _, Value::Bool(b)) => Ok(Value::Bool(b)),
            (kind, ..) => Err(ValueError::WrongType { name, expected: kind.expected() }),
        }
    }

    /// The value of command-line text (`1.5`, `x,y,z`, `true`, a name), checked.
    pub fn parse_text(&self, text: &str) -> Result<Value, ValueError> {
        let t = text.trim();
        let bad = || ValueError::Unparsable { name: self.name, text: short(text), expected: self.kind.expected() };
        let number = |s: &str| s.trim().parse::<f64>().map_err(|_| bad());
        let v = match self.kind {
            Kind::Double { .. } | Kind::Rate { .. } => Value::Double(number(t)?),
            Kind::Vec3 { .. } => {
                let parts: Vec<&str> = t.split(',').collect();
                if parts.len() != 3 {
                    return Err(bad());
                }
                Value::Vec3([number(parts[0])?, number(parts[1])?, number(parts[2])?])
            }
            Kind::Integer { .. } => Value::Integer(t.parse().map_err(|_| bad())?),
            Kind::Bool => Value::Bool(t.parse().map_err(|_| bad())?),
            Kind::Text { .. } => Value::Text(text.to_string()),
        };
        self.check(v)
    }

    /// The value of a JSON config file's entry (a number, a list of three, a bool or a
    /// string), checked.
    pub fn from_json(&self, v: &serde_json::Value) -> Result<Value, ValueError> {
        use serde_json::Value as J;
        let value = match (self.kind, v) {
            (Kind::Vec3 { .. }, J::Array(a)) if a.len() == 3 && a.iter().all(J::is_number) => {
                let c = |k: usize| a[k].as_f64().unwrap_or(f64::NAN);
                Value::Vec3([c(0), c(1), c(2)])
            }
            (Kind::Integer { .. }, J::Number(n)) if n.is_i64() => Value::Integer(n.as_i64().unwrap_or_default()),
            (_, J::Number(n)) => Value::Double(n.as_f64().unwrap_or(f64::NAN)),
            (_, J::Bool(b)) => Value::Bool(*b),
            (_, J::String(s)) => Value::Text(s.clone()),
            _ => return Err(ValueError::WrongType { name: self.name, expected: self.kind.expected() }),
        };
        self.check(value)
    }

    /// The value of a YAML config file's entry (as [`Self::from_json`]), checked.
    pub fn from_yaml(&self, v: &crate::yaml::Node) -> Result<Value, ValueError> {
        use crate::yaml::Value as Y;
        let value = match (self.kind, &v.value) {
            (Kind::Vec3 { .. }, Y::Seq(a)) if a.len() == 3 && a.iter().all(|x| x.as_f64().is_some()) => {
                let c = |k: usize| a[k].as_f64().unwrap_or(f64::NAN);
                Value::Vec3([c(0), c(1), c(2)])
            }
            (Kind::Integer { .. }, Y::Int(i)) => Value::Integer(*i),
            (_, Y::Int(_) | Y::Float(_)) => Value::Double(v.as_f64().unwrap_or(f64::NAN)),
            (_, Y::Bool(b)) => Value::Bool(*b),
            (_, Y::Str { text, .. }) => Value::Text(text.clone()),
            _ => return Err(ValueError::WrongType { name: self.name, expected: self.kind.expected() }),
        };
        self.check(value)
    }

    /// The command-line flag, without the dashes.
    pub fn flag(&self) -> String {
        self.name.replace('_', "-")
    }

    /// Description with the unit, for `--help` and `describe_parameters`.
    pub fn describe(&self) -> String {
        if self.unit.is_empty() {
            self.description.to_string()
        } else {
            format!("{} [{}]", self.description, self.unit)
        }
    }

    /// The accepted values in words.
    pub fn constraints(&self) -> String {
        let fixed = if self.read_only { " (fixed when the node starts)" } else { "" };
        let range = match self.kind {
            Kind::Double { min, max, open_min } => format!("{}{min}, {max}]", if open_min { "(" } else { "[" }),
            Kind::Vec3 { min, max } => format!("3 values x, y, z, each in [{min}, {max}]"),
            Kind::Integer { min, max } => format!("[{min}, {max}]"),
            Kind::Rate { off: true } => format!("0 (off) or [{MIN_RATE}, {MAX_RATE}]"),
            Kind::Rate { off: false } => format!("[{MIN_RATE}, {MAX_RATE}]"),
            Kind::Text { what, .. } => what.to_string(),
            Kind::Bool => "true or false".to_string(),
        };
        range + fixed
    }
}

impl Kind {
    /// What a value of this kind is, in words.
    pub fn expected(&self) -> &'static str {
        match self {
            Kind::Double { .. } | Kind::Rate { .. } => "a number",
            Kind::Vec3 { .. } => "three numbers x, y, z",
            Kind::Integer { .. } => "an integer",
            Kind::Bool => "true or false",
            Kind::Text { .. } => "a string",
        }
    }
}

impl std::fmt::Display for Value {
    /// As the command line writes it (`1.5`, `0,0,-9.81`, `true`, the text).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Value::Double(x) => write!(f, "{x}"),
            Value::Vec3([x, y, z]) => write!(f, "{x},{y},{z}"),
            Value::Integer(i) => write!(f, "{i}"),
            Value::Bool(b) => write!(f, "{b}"),
            Value::Text(s) => f.write_str(s),
        }
    }
}

/// At most 64 characters of a user's string, for a reply, an error or a log line.
pub fn short(s: &str) -> String {
    cut(s, 64)
}

/// At most 256 characters of a path, for an error or a log line (a path says where a file is,
/// and a temporary directory's is long).
pub fn short_path(p: &std::path::Path) -> String {
    cut(&p.display().to_string(), 256)
}

fn cut(s: &str, chars: usize) -> String {
    match s.char_indices().nth(chars) {
        Some((i, _)) => format!("{}... ({} bytes)", &s[..i], s.len()),
        None => s.to_string(),
    }
}

/// A table of parameters (the model's, the node's settings): its rows and typed fields.
pub trait Table: Sized {
    /// Every row, in documentation order.
    const ROWS: &'static [Spec];

    /// The field of row `name`.
    fn field(&self, name: &str) -> Option<&dyn Field>;

    /// The field of row `name`, to write.
    fn field_mut(&mut self, name: &str) -> Option<&mut dyn Field>;

    /// The row of `name`.
    fn row(name: &str) -> Option<&'static Spec> {
        Self::ROWS.iter().find(|s| s.name == name)
    }

    /// The value of `name`.
    fn value(&self, name: &str) -> Option<Value> {
        self.field(name).map(|f| f.value())
    }

    /// Writes `v` into `name` after its row's check (the caller has found the row). A
    /// refused value changes nothing.
    fn put_checked(&mut self, row: &'static Spec, v: Value) -> Result<(), ValueError> {
        let v = row.check(v)?;
        let wrong = ValueError::WrongType { name: row.name, expected: row.kind.expected() };
        let field = self.field_mut(row.name).ok_or(wrong.clone())?;
        if field.put(&v) {
            Ok(())
        } else {
            Err(wrong)
        }
    }
}

/// Defines a table of parameters from one row per parameter:
/// `field: type = [default in each preset], kind, unit, description, read_only;`. It makes the
/// struct with a typed field per row, its rows as [`Table::ROWS`] (and as the constant named
/// after `rows`), its [`Table`] access, and `preset_values(k)`: the `k`-th default of every row.
#[macro_export]
macro_rules! parameter_table {
    (
        $(#[$smeta:meta])*
        pub struct $name:ident;
        rows $rows:ident;
        $( $(#[$doc:meta])* $field:ident : $ty:ty = [$($default:expr),+ $(,)?], $kind:expr, $unit:literal, $desc:literal, $ro:expr; )*
    ) => {
        $(#[$smeta])*
        pub struct $name {
            $( $(#[$doc])* pub $field: $ty, )*
        }

        /// Every row of the table, in documentation order.
        pub const $rows: &[$crate::registry::Spec] = &[
            $( $crate::registry::Spec { name: stringify!($field), kind: $kind, unit: $unit, description: $desc, read_only: $ro }, )*
        ];

        impl $crate::registry::Table for $name {
            const ROWS: &'static [$crate::registry::Spec] = $rows;

            fn field(&self, name: &str) -> Option<&dyn $crate::registry::Field> {
                match name {
                    $( stringify!($field) => Some(&self.$field), )*
                    _ => None,
                }
            }

            fn field_mut(&mut self, name: &str) -> Option<&mut dyn $crate::registry::Field> {
                match name {
                    $( stringify!($field) => Some(&mut self.$field), )*
                    _ => None,
                }
            }
        }

        impl $name {
            /// Every row's default in preset `k` (the `k`-th of the row's defaults).
            fn preset_values(k: usize) -> Self {
                Self { $( $field: [$($default),+].into_iter().nth(k).expect("every row has a default for each preset"), )* }
            }
        }
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    const RATE: Spec = Spec { name: "r", kind: Kind::Rate { off: true }, unit: "Hz", description: "", read_only: false };
    const V: Spec = Spec { name: "g", kind: Kind::Vec3 { min: -10.0, max: 10.0 }, unit: "m", description: "", read_only: false };

    #[test]
    fn every_source_parses_through_the_row() {
        assert_eq!(RATE.parse_text(" 5 ").unwrap(), Value::Double(5.0));
        assert_eq!(RATE.check(Value::Integer(0)).unwrap(), Value::Double(0.0));
        assert_eq!(RATE.from_json(&serde_json::json!(2)).unwrap(), Value::Double(2.0));
        assert_eq!(V.parse_text("1,2,3").unwrap(), Value::Vec3([1.0, 2.0, 3.0]));
        assert_eq!(V.from_json(&serde_json::json!([1, 2, 3])).unwrap(), Value::Vec3([1.0, 2.0, 3.0]));
        for bad in ["5e-324", "NaN", "inf", "-1", "x"] {
            assert_eq!(RATE.parse_text(bad).unwrap_err().name(), "r", "{bad}");
        }
        // A denormal is refused in a few characters, not its 330 digits.
        assert_eq!(RATE.parse_text("5e-324").unwrap_err().to_string(), "r: 5e-324 Hz is neither 0 (off) nor in [0.001, 1000]");
        // -0.0 is stored as 0.0.
        assert!(matches!(RATE.check(Value::Double(-0.0)).unwrap(), Value::Double(x) if x.is_sign_positive()));
        for bad in ["1,2", "1,nan,2", "1,2,11"] {
            assert!(V.parse_text(bad).is_err(), "{bad}");
        }
        assert!(V.from_json(&serde_json::json!(1.0)).is_err());
        assert_eq!(V.check(Value::Double(1.0)).unwrap_err(), ValueError::WrongType { name: "g", expected: "three numbers x, y, z" });
        assert!(RATE.parse_text(&"9".repeat(1 << 20)).unwrap_err().to_string().len() < 200);
    }
}
