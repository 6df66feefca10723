/*!
Why a row refused a value ([`ValueError`], and [`TextError`] for a text row's own check), and
how the numbers in a refusal read ([`num`], [`Range`]).
*/

use super::{MAX_RATE, MIN_RATE};

/// A number as a user reads it in a refusal: as written where that is short, else in
/// exponent form (`5e-324`, not its 330 digits).
pub fn num(x: f64) -> String {
    let plain = x.to_string();
    if plain.len() <= 12 {
        plain
    } else {
        format!("{x:e}")
    }
}

/// A row's range as it reads in a refusal: `[min, max]`, `(` for an excluded minimum.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Range {
    /// Lower bound.
    pub min: f64,
    /// Upper bound.
    pub max: f64,
    /// Whether `min` itself is excluded.
    pub open_min: bool,
}

impl std::fmt::Display for Range {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}{}, {}]", if self.open_min { "(" } else { "[" }, num(self.min), num(self.max))
    }
}

/// Why a row refused a value. Each names the parameter and shortens what it echoes.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ValueError {
    /// A number out of the row's range, or not finite.
    #[error("{name}: {} is not a finite value in {range}{}", num(*value), unit_suffix(unit))]
    OutOfRange {
        /// The parameter.
        name: &'static str,
        /// The value refused.
        value: f64,
        /// The row's range.
        range: Range,
        /// The row's unit.
        unit: &'static str,
    },
    /// A rate neither off (where 0 is) nor within [`MIN_RATE`]..=[`MAX_RATE`].
    #[error("{name}: {} Hz is {}in [{MIN_RATE}, {MAX_RATE}]", num(*value), if *off { "neither 0 (off) nor " } else { "not " })]
    NotARate {
        /// The parameter.
        name: &'static str,
        /// The value refused.
        value: f64,
        /// Whether 0 (off) is accepted.
        off: bool,
    },
    /// An integer out of range.
    #[error("{name}: {value} is out of range [{min}, {max}]")]
    IntegerOutOfRange {
        /// The parameter.
        name: &'static str,
        /// The value refused.
        value: i64,
        /// Lower bound.
        min: i64,
        /// Upper bound.
        max: i64,
    },
    /// A value of another type than the row's.
    #[error("{name}: expected {expected}")]
    WrongType {
        /// The parameter.
        name: &'static str,
        /// What the row takes.
        expected: &'static str,
    },
    /// Text that does not parse as the row's type.
    #[error("{name}: '{text}' is not {expected}")]
    Unparsable {
        /// The parameter.
        name: &'static str,
        /// The text, shortened.
        text: String,
        /// What the row takes.
        expected: &'static str,
    },
    /// Text longer than its row's `max`.
    #[error("{name}: a value of {len} bytes (at most {max})")]
    TooLong {
        /// The parameter.
        name: &'static str,
        /// Its length.
        len: usize,
        /// The row's bound.
        max: usize,
    },
    /// Text its row's check refused.
    #[error("{name}: {why}")]
    Text {
        /// The parameter.
        name: &'static str,
        /// Why.
        why: TextError,
    },
}

impl ValueError {
    /// The parameter refused.
    pub fn name(&self) -> &'static str {
        match self {
            Self::OutOfRange { name, .. }
            | Self::NotARate { name, .. }
            | Self::IntegerOutOfRange { name, .. }
            | Self::WrongType { name, .. }
            | Self::Unparsable { name, .. }
            | Self::TooLong { name, .. }
            | Self::Text { name, .. } => name,
        }
    }
}

fn unit_suffix(unit: &str) -> String {
    if unit.is_empty() {
        String::new()
    } else {
        format!(" {unit}")
    }
}

/// Why a text row's check refused its text (what it echoes is shortened).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum TextError {
    /// Not one of the accepted words.
    #[error("'{text}' is not {expected}")]
    NotOneOf {
        /// The text, shortened.
        text: String,
        /// The accepted ones.
        expected: &'static str,
    },
    /// A name that breaks a naming rule (a topic's tokens, a frame id's characters).
    #[error("'{text}' is not {what}: {why}")]
    BadName {
        /// The text, shortened.
        text: String,
        /// What it should be.
        what: &'static str,
        /// The rule it breaks.
        why: &'static str,
    },
    /// Too short or too long.
    #[error("{what} of {len} bytes: expected {min} to {max}")]
    Length {
        /// What.
        what: &'static str,
        /// Its length.
        len: usize,
        /// Fewest.
        min: usize,
        /// Most.
        max: usize,
    },
    /// Too few or too many items in a list.
    #[error("{count} {what}: expected {min} to {max}")]
    Count {
        /// How many.
        count: usize,
        /// Of what.
        what: &'static str,
        /// Fewest.
        min: usize,
        /// Most.
        max: usize,
    },
    /// An item that is not a number in its range.
    #[error("'{text}' is not {what}")]
    NotANumber {
        /// The item, shortened.
        text: String,
        /// What it should be.
        what: &'static str,
    },
}
