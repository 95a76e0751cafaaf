//! The decimation crate's error type.

/// Why decimation could not start.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// None of `target_faces`, `target_ratio` and `max_error_rel` is set.
    #[error("no decimation target: set target_faces, target_ratio or max_error_rel")]
    NoTarget,
    /// A parameter is outside its valid range.
    #[error("parameter {name} = {value} is out of range (expected {range})")]
    InvalidParameter {
        /// The parameter's name as in [`crate::Params`].
        name: &'static str,
        /// The value given.
        value: f64,
        /// The valid range, in words.
        range: &'static str,
    },
    /// The mesh has more faces than the history's `face * 3 + corner` indices can address.
    #[error("{n_faces} faces exceed the history's u32 corner index range")]
    TooManyFaces {
        /// Number of faces.
        n_faces: usize,
    },
}
