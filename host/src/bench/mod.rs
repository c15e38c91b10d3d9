//! Benchmarks: how fast the path tracer is ([`throughput`]) and how fast
//! each method's error falls against a converged [`reference`](mod@reference)
//! ([`convergence`], drawn by [`plot`]), and how loading and the BVH build
//! scale with mesh size ([`scaling`]).

pub mod convergence;
pub mod plot;
pub mod reference;
pub mod scaling;
pub mod throughput;
