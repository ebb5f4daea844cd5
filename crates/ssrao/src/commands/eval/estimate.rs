//! What `ssrao eval` measures of one parameter set, alone or as one point of the sweep.

use ssrao_core::{AoImage, ErrorMetrics};

/// One screen-space estimate compared with the reference.
pub struct Estimate {
    /// The blurred AO image.
    pub image: AoImage,
    /// Its error against the reference.
    pub metrics: ErrorMetrics,
    /// Milliseconds for AO and blur.
    pub ms: f64,
}
