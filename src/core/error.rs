//! The library's error type. `main` maps each variant to an exit code:
//! bad input -> 2, a run that failed (diverged, not converged) -> 1.
use std::path::PathBuf;

/// Errors returned by every library function.
#[derive(Debug, thiserror::Error)]
pub enum CalibError {
    /// A user-supplied value is out of its allowed range (exit 2).
    #[error("invalid {field} = {value}: allowed {allowed}")]
    InvalidInput {
        field: String,
        value: String,
        allowed: String,
    },
    /// A malformed file (config, closure file, artifact) (exit 2).
    #[error("{path}: {msg}")]
    BadFile { path: String, msg: String },
    /// A malformed closure expression, with the byte position (exit 2).
    #[error("expression error at position {pos}: {msg} in \"{expr}\"")]
    Expression {
        expr: String,
        pos: usize,
        msg: String,
    },
    /// A run that diverged or did not converge within its budget (exit 1).
    #[error("run failed in {stage} ({location}): {why}")]
    RunFailed {
        stage: String,
        location: String,
        why: String,
    },
    /// An I/O failure on a named path (exit 1).
    #[error("i/o error on {path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// Anything else inside the library (exit 1).
    #[error("{0}")]
    Other(String),
}

/// Library result.
pub type Result<T> = std::result::Result<T, CalibError>;

impl CalibError {
    /// Shorthand for an out-of-range input.
    pub fn invalid(field: impl Into<String>, value: impl ToString, allowed: impl Into<String>) -> Self {
        CalibError::InvalidInput {
            field: field.into(),
            value: value.to_string(),
            allowed: allowed.into(),
        }
    }

    /// Shorthand for a malformed file.
    pub fn bad_file(path: impl ToString, msg: impl Into<String>) -> Self {
        CalibError::BadFile {
            path: path.to_string(),
            msg: msg.into(),
        }
    }

    /// Shorthand for a failed run.
    pub fn run_failed(stage: &str, location: impl Into<String>, why: impl Into<String>) -> Self {
        CalibError::RunFailed {
            stage: stage.to_string(),
            location: location.into(),
            why: why.into(),
        }
    }

    /// Wraps an I/O error with the path it concerns.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        CalibError::Io {
            path: path.into(),
            source,
        }
    }

    /// Process exit code of interfaces.md: 2 for bad input, 1 for a failed run.
    pub fn exit_code(&self) -> i32 {
        match self {
            CalibError::InvalidInput { .. } | CalibError::BadFile { .. } | CalibError::Expression { .. } => 2,
            _ => 1,
        }
    }
}

impl From<serde_json::Error> for CalibError {
    fn from(e: serde_json::Error) -> Self {
        CalibError::Other(format!("json: {e}"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exit_codes_follow_interfaces() {
        assert_eq!(CalibError::invalid("phi", 1.5, "[0, 1)").exit_code(), 2);
        assert_eq!(CalibError::run_failed("lbm", "step 10", "NaN").exit_code(), 1);
        let msg = CalibError::invalid("phi", 1.5, "[0, 1)").to_string();
        assert_eq!(msg, "invalid phi = 1.5: allowed [0, 1)");
    }
}
