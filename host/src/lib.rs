//! The Tempera host: scene files, the BVH behind `SceneQuery`, the
//! multithreaded film, image files and the `tempera` command.

pub mod scene;
