//! The result of checking one value: [`Invalid`] names the field and the allowed range.
//! A leaf: every domain validates its own parameters with these.

/// A validation failure before the file name is attached.
#[derive(Debug, Clone, PartialEq)]
pub struct Invalid {
    /// Dotted path of the offending field.
    pub field: String,
    /// What is wrong and what is allowed.
    pub message: String,
}

impl Invalid {
    /// A failure of `field` with `message`.
    pub fn new(field: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            field: field.into(),
            message: message.into(),
        }
    }
}

impl std::fmt::Display for Invalid {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.field, self.message)
    }
}

impl std::error::Error for Invalid {}

/// Result of a validation step.
pub type Check = Result<(), Invalid>;

/// `value` for a message: plain decimals, or exponent notation when that would be
/// very long (1e-300, not 0.000…0001).
pub fn number(value: f64) -> String {
    let a = value.abs();
    if a != 0.0 && a.is_finite() && !(1e-6..1e15).contains(&a) {
        format!("{value:e}")
    } else {
        value.to_string()
    }
}

/// `value` must be finite and within `[lo, hi]`.
pub fn range(field: &str, value: f64, lo: f64, hi: f64) -> Check {
    if value.is_finite() && value >= lo && value <= hi {
        Ok(())
    } else {
        Err(Invalid::new(
            field,
            format!(
                "{} is outside the allowed range [{lo}, {hi}]",
                number(value)
            ),
        ))
    }
}

/// An integer `value` must be within `[lo, hi]`.
pub fn int_range(field: &str, value: u64, lo: u64, hi: u64) -> Check {
    if value >= lo && value <= hi {
        Ok(())
    } else {
        Err(Invalid::new(
            field,
            format!("{value} is outside the allowed range [{lo}, {hi}]"),
        ))
    }
}

/// Why a scenario or a storyboard could not be loaded: the file, then what is wrong
/// with it (unreadable, not valid TOML, a value out of its range).
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("{path}: cannot read: {reason}")]
    Io {
        /// The scenario file.
        path: String,
        /// The underlying error.
        reason: std::io::Error,
    },
    /// The file is not valid TOML for a scenario (syntax, unknown field, wrong type).
    #[error("{path}: {message}")]
    Parse {
        /// The scenario file.
        path: String,
        /// The parser's message, with line and column.
        message: String,
    },
    /// A value is out of its allowed range.
    #[error("{path}: {field}: {message}")]
    Invalid {
        /// The scenario file.
        path: String,
        /// Dotted path of the offending field, e.g. `graph.edges[2]`.
        field: String,
        /// What is wrong and what is allowed.
        message: String,
    },
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Tiny and huge values are written short; ordinary ones as they are.
    #[test]
    fn numbers_in_messages_stay_short() {
        assert_eq!(number(1e-300), "1e-300");
        assert_eq!(number(-2.5e20), "-2.5e20");
        assert_eq!(number(3.0), "3");
        assert_eq!(number(0.25), "0.25");
        assert_eq!(number(0.0), "0");
    }
}
