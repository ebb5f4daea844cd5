//! # ssrao-trace
//!
//! CPU ray tracing for ssrao: ray-scene intersection, the G-buffer by ray casting (so every
//! scene renders with no GPU), and later the reference Monte Carlo AO.

pub mod gbuffer;
pub mod intersect;

pub use gbuffer::render_gbuffer;
pub use intersect::{Hit, Ray, Tracer};
