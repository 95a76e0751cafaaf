//! The render crate's error type.

/// What can go wrong when rendering or encoding an image.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The requested image size is zero or too large.
    #[error("image size {width}x{height} is outside 1..={max} pixels per side")]
    InvalidSize {
        /// Requested width in pixels.
        width: u32,
        /// Requested height in pixels.
        height: u32,
        /// Largest accepted side, [`crate::MAX_SIDE`].
        max: u32,
    },
    /// A parameter is outside its documented range.
    #[error("render parameter `{name}` = {value} is outside {range}")]
    InvalidParam {
        /// Field name in [`crate::RenderParams`].
        name: &'static str,
        /// The offending value, formatted.
        value: String,
        /// The valid range, in words.
        range: &'static str,
    },
    /// The mesh has more faces than the `u32` face ids of the sample buffer can tell apart.
    #[error("{n_faces} faces exceed the renderer's u32 face ids")]
    TooManyFaces {
        /// Number of faces.
        n_faces: usize,
    },
    /// An unknown view name.
    #[error("unknown view `{name}` (expected one of front, back, left, right, top, bottom, iso)")]
    UnknownView {
        /// The name given.
        name: String,
    },
    /// Encoding or writing the PNG failed (includes I/O errors of the writer).
    #[error("cannot encode png")]
    Png(#[from] png::EncodingError),
}
