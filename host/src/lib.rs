//! The Tempera host: scene files, the BVH behind `SceneQuery`, rendering
//! on threads, image files and benchmarks. The `tempera` command
//! (`main.rs`, `cli.rs`) turns its arguments into the settings these
//! modules take.
//!
//! Each layer uses only those listed after it:
//!
//! * [`bench`](mod@bench): throughput, convergence against references, plots;
//! * [`render`]: the method table, the drivers, films, controls, reports;
//! * [`accel`] and [`scene`]: a scene as data and behind `SceneQuery`;
//! * [`image`]: images, their files and their comparison.
//!
//! All of them return the one [`Error`], which wraps the scene loader's and
//! the image files' own errors.

pub mod accel;
pub mod bench;
pub mod error;
pub mod image;
pub mod render;
pub mod scene;

pub use error::{Error, Result};

/// [`image::io`] under its name before the modules were regrouped, which
/// `tests/golden.rs` imports: that test guards the regrouping, so it stays
/// as it was recorded.
#[doc(hidden)]
pub use image::io as image_io;
