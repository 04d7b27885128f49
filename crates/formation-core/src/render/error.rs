//! Errors of the figure writers.

/// Errors raised while encoding figures.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// The requested image size cannot be encoded (GIF frames are at most 65 535 pixels a side).
    #[error("image size {width} x {height} px: {message}")]
    Size {
        /// Width (px).
        width: u32,
        /// Height (px).
        height: u32,
        /// What is wrong.
        message: String,
    },
    /// The PNG encoder failed.
    #[error("PNG encoding: {0}")]
    Png(#[from] image::ImageError),
    /// The GIF encoder failed (an I/O error of its writer, most often).
    #[error("GIF encoding: {0}")]
    Gif(#[from] ::gif::EncodingError),
}
