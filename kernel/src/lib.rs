//! The Tempera kernel: light transport in path space without a heap or an OS.
//!
//! `#![no_std]`, no `alloc`, no panics on scene data. The embedder supplies
//! geometry through [`SceneQuery`] (see `kernel/examples/analytic.rs` for a
//! complete implementation over a few spheres and quads); the kernel supplies
//! materials ([`Material`], METHOD.md §4), the pinhole [`Camera`], random
//! streams ([`PcgSampler`]) and the estimators, starting with the unbiased
//! [`PathTracer`] every other method is tested against.
// The kernel is no_std; only its own unit tests, which run on the host,
// get std (for printing and test vectors).
#![cfg_attr(not(test), no_std)]
#![forbid(unsafe_code)]
// `!(x > 0.0)` is the kernel's idiom for "reject NaN too": it is deliberate
// wherever it appears, and `partial_cmp` would only obscure it.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod analytic;
pub mod camera;
#[cfg(target_has_atomic = "32")]
pub mod checked;
pub mod generator;
pub mod material;
pub mod math;
pub mod mh;
pub mod mlt;
pub mod path;
pub mod perturb;
pub mod pssmlt;
pub mod pt;
pub mod replica;
pub mod sampler;
pub mod scene;

pub use analytic::{AnalyticScene, Parallelogram, Sphere};
pub use camera::{Camera, CameraError};
#[cfg(target_has_atomic = "32")]
pub use checked::CheckedScene;
pub use glam::{Vec2, Vec3};
pub use material::{Material, MaterialSample};
pub use math::{Ray, luminance};
pub use pt::{PathTracer, Radiance};
pub use sampler::{PcgSampler, Sampler};
pub use scene::{EmitterSample, Hit, SceneQuery};
