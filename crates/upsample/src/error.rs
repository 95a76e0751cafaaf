//! The upsampler's error type.

use cubist_mesh::HistoryError;

/// What can be wrong with the inputs of [`crate::upsample`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// The history itself is inconsistent (index out of range, vertex removed twice, ...).
    #[error("collapse history: {0}")]
    History(#[from] HistoryError),
    /// A count of the coarse input differs from what the history expects.
    #[error("{what} does not match the history: expected {expected}, got {got}")]
    CountMismatch {
        /// Which count.
        what: &'static str,
        /// The history's count.
        expected: usize,
        /// The input's count.
        got: usize,
    },
    /// A coarse deformed position is NaN or infinite.
    #[error("coarse deformed vertex {vertex} has a non-finite coordinate {value} (axis {axis})")]
    NonFiniteDeformed {
        /// Coarse vertex index.
        vertex: usize,
        /// Axis 0, 1 or 2.
        axis: usize,
        /// The offending value.
        value: f64,
    },
    /// Replaying a split found connectivity that contradicts the record: the coarse mesh is
    /// not the one this history produced (or its faces were reordered or re-rotated).
    #[error("undoing collapse {collapse}: {what}; the coarse mesh does not belong to this history")]
    Inconsistent {
        /// Record index.
        collapse: usize,
        /// What contradicts the record.
        what: &'static str,
    },
    /// A parameter is out of its documented range.
    #[error("parameter {name} = {value} is invalid: {why}")]
    InvalidParam {
        /// Field name.
        name: &'static str,
        /// The offending value.
        value: f64,
        /// The valid range.
        why: &'static str,
    },
}
