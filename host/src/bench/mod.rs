//! Benchmarks: how fast the path tracer is ([`throughput`]) and how fast
//! each method's error falls against a converged [`reference`](mod@reference)
//! ([`convergence`], drawn by [`plot`]).

pub mod convergence;
pub mod plot;
pub mod reference;
pub mod throughput;
