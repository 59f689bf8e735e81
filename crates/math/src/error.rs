//! The error type of the slice functions.

use core::fmt;

/// Bad arguments to a slice function. The lane functions cannot fail.
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub enum MathError {
    /// An output (or second input) slice does not have the length of the first input.
    LengthMismatch {
        /// The name of the offending slice parameter.
        what: &'static str,
        /// The length of the first input slice.
        expected: usize,
        /// The length of the offending slice.
        actual: usize,
    },
}

impl fmt::Display for MathError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::LengthMismatch {
                what,
                expected,
                actual,
            } => write!(
                f,
                "slice `{what}` has length {actual}, expected {expected} (the length of the input)"
            ),
        }
    }
}

impl std::error::Error for MathError {}
