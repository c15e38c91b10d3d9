//! Shared pieces of the Tempera fuzz targets: an arbitrary analytic scene
//! behind `SceneQuery` ([`scene`]) and the invariant checks of docs/method.md §7
//! ([`check`]). See `fuzz/README.md`.
// `!(x > 0.0)` rejects NaN too, on purpose (as in the kernel).
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod check;
pub mod scene;
