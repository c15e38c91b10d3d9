//! The Tempera host: scene files, the BVH behind `SceneQuery`, the
//! multithreaded film, image files and the `tempera` command.

pub mod accel;
pub mod cli;
pub mod compare;
pub mod convergence;
pub mod film;
pub mod image_io;
pub mod metropolis;
pub mod mlt_render;
pub mod plot;
pub mod reference;
pub mod render;
pub mod report;
pub mod scene;
