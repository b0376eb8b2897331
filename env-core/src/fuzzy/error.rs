//! The one error type of the fuzzy module.

use thiserror::Error;

/// Everything that can go wrong when reading, validating or evaluating a
/// fuzzy inference system.
///
/// MATLAB's toolbox signals the same conditions with `error(...)` in
/// `readfis`, `evalfis` and the membership-function files; here each one is
/// a typed value that names the line, field or input concerned.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum FuzzyError {
    /// A `.fis` line could not be read (`readfis` syntax error).
    #[error("line {line}: expected {expected}, found `{found}`")]
    Parse {
        /// 1-based line number in the `.fis` text.
        line: usize,
        /// What the parser expected at this point.
        expected: String,
        /// The offending text (or `end of file`).
        found: String,
    },

    /// The `.fis` file declares a type other than `mamdani` (e.g. Sugeno).
    #[error("line {line}: unsupported system Type='{found}': only 'mamdani' is supported")]
    UnsupportedType {
        /// 1-based line number of the `Type=` line.
        line: usize,
        /// The declared type.
        found: String,
    },

    /// A field has a value outside what MATLAB accepts.
    #[error("{}invalid {field} = {value} (allowed: {allowed})", line_prefix(.line))]
    Invalid {
        /// 1-based `.fis` line number, when the system came from a file.
        line: Option<usize>,
        /// The field, e.g. `Input1.Range` or `Rule 3 weight`.
        field: String,
        /// The rejected value, as text.
        value: String,
        /// The allowed values or range, as text.
        allowed: String,
    },

    /// `evaluate` got the wrong number of inputs.
    #[error("expected {expected} input value(s), got {got}")]
    InputCount {
        /// Number of inputs of the system.
        expected: usize,
        /// Number of values passed.
        got: usize,
    },

    /// The output buffer does not have one slot per system output.
    #[error("expected an output buffer of {expected} value(s), got {got}")]
    OutputCount {
        /// Number of outputs of the system.
        expected: usize,
        /// Length of the buffer passed.
        got: usize,
    },

    /// An input value is NaN or infinite.
    #[error("input {index} ('{name}') is {value}: inputs must be finite numbers")]
    NonFiniteInput {
        /// 0-based input index.
        index: usize,
        /// Input variable name.
        name: String,
        /// The rejected value.
        value: f64,
    },

    /// Defuzzification produced a non-finite number (only possible with
    /// parameters so extreme that intermediate results overflow).
    #[error("output {index} ('{name}') evaluated to {value}")]
    NonFiniteOutput {
        /// 0-based output index.
        index: usize,
        /// Output variable name.
        name: String,
        /// The non-finite result.
        value: f64,
    },
}

fn line_prefix(line: &Option<usize>) -> String {
    match line {
        Some(l) => format!("line {l}: "),
        None => String::new(),
    }
}

impl FuzzyError {
    /// Builds an [`FuzzyError::Invalid`] without a line number.
    pub(crate) fn invalid(
        field: impl Into<String>,
        value: impl ToString,
        allowed: impl Into<String>,
    ) -> Self {
        FuzzyError::Invalid {
            line: None,
            field: field.into(),
            value: value.to_string(),
            allowed: allowed.into(),
        }
    }

    /// Builds a [`FuzzyError::Parse`].
    pub(crate) fn parse(line: usize, expected: impl Into<String>, found: impl Into<String>) -> Self {
        FuzzyError::Parse {
            line,
            expected: expected.into(),
            found: found.into(),
        }
    }

    /// Attaches a `.fis` line number to a validation error (other variants
    /// are returned unchanged).
    pub(crate) fn at_line(self, at: usize) -> Self {
        match self {
            FuzzyError::Invalid {
                line: None,
                field,
                value,
                allowed,
            } => FuzzyError::Invalid {
                line: Some(at),
                field,
                value,
                allowed,
            },
            other => other,
        }
    }

    /// The `.fis` line number this error refers to, if any.
    pub fn line(&self) -> Option<usize> {
        match self {
            FuzzyError::Parse { line, .. } | FuzzyError::UnsupportedType { line, .. } => Some(*line),
            FuzzyError::Invalid { line, .. } => *line,
            _ => None,
        }
    }
}
