//! The Tempera kernel: light transport in path space without a heap or an OS.
//!
//! `#![no_std]`, no `alloc`, no panics on scene data. The embedder supplies
//! geometry through [`SceneQuery`] (see `kernel/examples/analytic.rs` for a
//! complete implementation over a few spheres and quads); the kernel supplies
//! materials ([`Material`], METHOD.md §4), the pinhole [`Camera`], random
//! streams ([`PcgSampler`]) and the estimators, starting with the unbiased
//! [`PathTracer`] every other method is tested against.
#![no_std]
#![forbid(unsafe_code)]

pub mod camera;
pub mod material;
pub mod math;
pub mod pt;
pub mod sampler;
pub mod scene;

pub use camera::{Camera, CameraError};
pub use glam::{Vec2, Vec3};
pub use material::{Material, MaterialSample};
pub use math::{Ray, luminance};
pub use pt::{PathTracer, Radiance};
pub use sampler::{PcgSampler, Sampler};
pub use scene::{EmitterSample, Hit, SceneQuery};
