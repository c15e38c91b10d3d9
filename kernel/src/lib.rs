//! The Tempera kernel: light transport in path space without a heap or an OS.
//!
//! `#![no_std]`, no `alloc`, no panics on scene data. The embedder supplies
//! geometry through [`SceneQuery`] (see `kernel/examples/analytic.rs` for a
//! complete program); the kernel supplies materials ([`Material`] and their
//! [`Relaxation`], docs/method.md §4), the pinhole [`Camera`], random
//! streams ([`PcgSampler`]) and the estimators: the unbiased [`PathTracer`]
//! every other method is tested against, and four Metropolis [`Chain`]s —
//! path-space MLT ([`MltChain`]), replica exchange over the glossiness
//! [`Ladder`] ([`Ensemble`], the paper's method), the same ladder with every
//! level in primary sample space ([`PrimaryEnsemble`], docs/method.md §9)
//! and primary-sample-space MLT ([`PssmltChain`]) — that splat into any
//! [`Splat`] target.
//!
//! The crate root is what an embedder needs. [`path_space`] exposes the
//! building blocks below the chains (paths, the generator and its density,
//! the perturbation and its transition densities, the one-level step) for
//! tests, fuzz targets and research on estimators.
// The kernel is no_std; only its own unit tests, which run on the host,
// get std (for printing and test vectors).
#![cfg_attr(not(test), no_std)]
#![warn(missing_docs)]
// `!(x > 0.0)` is the kernel's idiom for "reject NaN too": it is deliberate
// wherever it appears, and `partial_cmp` would only obscure it.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod analytic;
mod camera;
mod chain;
#[cfg(target_has_atomic = "32")]
mod checked;
mod combined;
mod error;
mod generator;
mod material;
mod math;
mod mh;
mod mlt;
mod path;
mod perturb;
mod pssmlt;
mod pt;
mod replica;
mod sampler;
mod scene;

pub use analytic::{AnalyticScene, Parallelogram, Sphere};
pub use camera::Camera;
pub use chain::{Chain, ChainStats};
#[cfg(target_has_atomic = "32")]
pub use checked::CheckedScene;
pub use combined::{CombinedWeights, Independent, PoolSample};
pub use error::Error;
pub use glam::{Vec2, Vec3};
pub use material::{Material, MaterialSample, Relaxation};
pub use math::{Ray, luminance};
pub use mh::{NoSplat, NormalizationEstimate, ProposalStats, Splat, acceptance};
pub use mlt::{
    DEFAULT_MAX_SEGMENTS, DIFFUSE_MAX_ANGLE, MAX_LIGHT_TRACING, MltChain, MltConfig, MltStats,
    max_angle_for_glossiness,
};
pub use perturb::{LobeSizes, PerturbationSizes};
pub use pssmlt::{
    DEFAULT_DIMENSION, PssmltChain, PssmltConfig, PssmltStats, SmallStep, StepOutcome,
    primary_dimension,
};
pub use pt::{PathTracer, Radiance};
pub use replica::{
    BLEND_ROUGH_GLOSSINESS, DEFAULT_DARK_SHARE, DEFAULT_LEVEL_CAP, DEFAULT_MAX_LEVELS, Ensemble,
    EnsembleConfig, EnsembleStats, Estimator, GlossySwapStats, Ladder, LevelConfigs, LevelValues,
    Lineage, LineageCounters, LineageStats, PRIMARY_DIMENSION, PrimaryCandidate, PrimaryEnsemble,
    SHARP_CLASSES, SwapSchedule, feedback, sharp_vertices,
};
pub use sampler::{PcgSampler, Sampler};
pub use scene::{EmitterPreimage, EmitterSample, Hit, SceneQuery};

/// The building blocks below the chains, for tests, fuzz targets and
/// research on estimators; an embedder needs none of them.
pub mod path_space {
    pub use crate::generator::{
        MAX_BIDIRECTIONAL_SEGMENTS, bidirectional_path_pdf, bidirectional_preimage,
        extend_probability, generate, generate_bidirectional, generate_light, generator_dimension,
        light_path_pdf, light_preimage, next_event_pdf, path_pdf, preimage, walk_next_event,
    };
    pub use crate::material::{SamplePreimage, beckmann_d, sample_beckmann_half_vector};
    pub use crate::math::{Frame, is_finite3, try_normalize};
    pub use crate::mh::{Reservoir, ratio_of_products};
    pub use crate::mlt::{
        ProposedStep, State, Technique, accept_step, bootstrap_state, chooses_technique,
        draw_independent, independent_pdf, level_step, propose_perturbation, propose_step,
        splat_expected,
    };
    pub use crate::path::{Evaluation, Path, Vertex, measurement_contribution, segment};
    pub use crate::perturb::{
        Band, ChainRule, PerturbationProposal, Radial, angle_between, base_direction,
        base_direction_along, caustic_chain_probability, chain_probability, choose_caustic_chain,
        choose_chain, choose_reconnecting_chain, direction_density, is_diffuse, material_at,
        perturb_direction, propose, reconnecting_chain_probability, retraced, rotate_like,
        trace_origin, traced_segment, traced_segment_to, transition_density,
    };
    pub use crate::pssmlt::PrimarySamples;
    pub use crate::replica::{Replicas, attempt_swap, level_dimension, sweep};
    pub use crate::scene::{area_unit, offset_point, ray_origin};
}
