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

/// `value` must be finite and within `[lo, hi]`.
pub fn range(field: &str, value: f64, lo: f64, hi: f64) -> Check {
    if value.is_finite() && value >= lo && value <= hi {
        Ok(())
    } else {
        Err(Invalid::new(
            field,
            format!("{value} is outside the allowed range [{lo}, {hi}]"),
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
