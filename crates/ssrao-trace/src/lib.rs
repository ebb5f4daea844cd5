//! # ssrao-trace
//!
//! CPU ray tracing for ssrao: a BVH over every primitive of a scene, the G-buffer by ray casting
//! (so every scene renders with no GPU), reference Monte Carlo AO, and AO baked at points from
//! many views.

pub mod bake;
pub mod gbuffer;
pub mod intersect;
pub mod reference;

pub use bake::{bake_points, orient_points, BakeError, BakeMode, BakeParams, Baked};
pub use gbuffer::{render_gbuffer, render_gbuffer_with};
pub use intersect::{Hit, Ray, Tracer};
pub use reference::{reference_ao, reference_points, ReferenceError, ReferenceParams, MAX_SAMPLES};
