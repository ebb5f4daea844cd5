//! # ssrao-trace
//!
//! CPU ray tracing for ssrao: a BVH over every primitive of a scene, the G-buffer by ray casting
//! (so every scene renders with no GPU), and reference Monte Carlo AO.

pub mod gbuffer;
pub mod intersect;
pub mod reference;

pub use gbuffer::{render_gbuffer, render_gbuffer_with};
pub use intersect::{Hit, Ray, Tracer};
pub use reference::{reference_ao, ReferenceError, ReferenceParams, MAX_SAMPLES};
