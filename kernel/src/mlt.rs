//! Path-space Metropolis light transport (Veach & Guibas 1997 in the form of
//! METHOD.md §6): one chain on one level. The paper's baseline "MLT" is this
//! chain at level 0; the replica method runs one per level.
//!
//! A step proposes either an independent path (large step, probability
//! `large_step_probability`) or a chain perturbation (small step), accepts it
//! by Metropolis–Hastings, and splats expected values: a·c(x') and
//! (1 − a)·c(x), c = f / f*. The image is N_pixels · b / M · Σ splats, with M
//! the number of steps of all chains and b = ∫ f* dμ estimated from the
//! independent proposals ([`NormalizationEstimate`]).

use crate::generator::{generate, path_pdf};
use crate::mh::{NormalizationEstimate, ProposalStats, Reservoir, Splat, acceptance};
use crate::path::Path;
use crate::perturb;
use crate::sampler::{PcgSampler, Sampler};
use crate::scene::SceneQuery;

/// Default capacity of a path, in segments: the default maximum length.
pub const DEFAULT_MAX_SEGMENTS: usize = 16;

/// Largest perturbation angle for a scene with no glossy material (METHOD.md
/// §4 ties the angle to the glossiness, which such a scene lacks): 0.1 rad,
/// small enough that most perturbations of a diffuse path keep its
/// reconnections unoccluded, large enough to move across a pixel in a few
/// steps in the shipped scenes.
pub const DIFFUSE_MAX_ANGLE: f32 = 0.1;

/// The largest perturbation angle for glossiness n: 2√(ln 2)/n (METHOD.md §4),
/// or [`DIFFUSE_MAX_ANGLE`] for a scene without glossy material.
pub fn max_angle_for_glossiness(n: Option<f32>) -> f32 {
    match n {
        Some(n) if n > 0.0 && n.is_finite() => (2.0 * libm::sqrtf(core::f32::consts::LN_2) / n).min(core::f32::consts::PI),
        _ => DIFFUSE_MAX_ANGLE,
    }
}

/// How a chain moves at its level.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MltConfig {
    /// Longest path in segments (≤ the path capacity N).
    pub max_segments: usize,
    pub large_step_probability: f32,
    /// Largest perturbation angle in radians.
    pub max_angle: f32,
    /// Glossiness scale of the level (1 = the real scene).
    pub glossiness_scale: f32,
}

impl MltConfig {
    /// Level 0 of a scene whose largest glossiness is `max_glossiness`.
    pub fn for_scene(max_glossiness: Option<f32>) -> MltConfig {
        MltConfig {
            max_segments: DEFAULT_MAX_SEGMENTS,
            large_step_probability: 0.3,
            max_angle: max_angle_for_glossiness(max_glossiness),
            glossiness_scale: 1.0,
        }
    }
}

/// Why a chain could not start.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BootstrapError {
    /// None of the bootstrap candidates carried light to the camera: the
    /// scene has no emitter the camera can see directly or indirectly
    /// (e.g. the light faces away), or the bootstrap was far too small.
    NoLightCarryingPath { candidates: u32 },
}

/// Acceptance statistics of one chain.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct MltStats {
    pub large_step: ProposalStats,
    pub perturbation: ProposalStats,
}

impl MltStats {
    pub fn merge(&mut self, other: &MltStats) {
        self.large_step.merge(&other.large_step);
        self.perturbation.merge(&other.perturbation);
    }
}

/// A path with the generator density at the level that holds it (needed by
/// the large step's acceptance).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct State<const N: usize> {
    pub path: Path<N>,
    /// p(x̄) of [`path_pdf`] at the holder's level.
    pub pdf: f32,
}

impl<const N: usize> State<N> {
    /// Re-evaluates f, f* and p at another level (after a swap).
    pub fn evaluate_at<S: SceneQuery + ?Sized>(&mut self, scene: &S, config: &MltConfig) -> f32 {
        self.pdf = path_pdf(scene, &self.path.vertices, config.max_segments, config.glossiness_scale);
        self.path.evaluate_at(scene, config.glossiness_scale)
    }
}

/// One path-space Metropolis chain: its state, a scratch path for proposals,
/// its own random stream and its statistics. About 2·N·72 bytes.
#[derive(Clone, Debug)]
pub struct MltChain<const N: usize = DEFAULT_MAX_SEGMENTS> {
    pub current: State<N>,
    proposal: State<N>,
    pub sampler: PcgSampler,
    pub stats: MltStats,
}

impl<const N: usize> MltChain<N> {
    /// Starts a chain without start-up bias: draws `candidates` independent
    /// paths, adds each f*/p to the returned estimate of b, and keeps one
    /// with probability proportional to f*/p (weighted reservoir: the
    /// resampled bootstrap pool of METHOD.md §6 without storing the pool).
    pub fn bootstrap<S: SceneQuery + ?Sized>(
        scene: &S,
        config: &MltConfig,
        seed: u64,
        stream: u64,
        candidates: u32,
    ) -> Result<(Self, NormalizationEstimate), BootstrapError> {
        let mut chain = MltChain {
            current: State::default(),
            proposal: State::default(),
            sampler: PcgSampler::new(seed, stream),
            stats: MltStats::default(),
        };
        let mut b = NormalizationEstimate::default();
        let mut reservoir = Reservoir::default();
        for _ in 0..candidates {
            let w = chain.draw_independent(scene, config);
            b.add(w);
            if reservoir.offer(w, chain.sampler.next_f32()) {
                core::mem::swap(&mut chain.current, &mut chain.proposal);
            }
        }
        if chain.current.path.target > 0.0 {
            Ok((chain, b))
        } else {
            Err(BootstrapError::NoLightCarryingPath { candidates })
        }
    }

    /// Adds `n` more independent samples of f*/p to `b` without touching the
    /// chain's state: refines the normalization when the bootstrap was too
    /// small for the wanted accuracy.
    pub fn refine_normalization<S: SceneQuery + ?Sized>(
        &mut self,
        scene: &S,
        config: &MltConfig,
        n: u32,
        b: &mut NormalizationEstimate,
    ) {
        for _ in 0..n {
            b.add(self.draw_independent(scene, config));
        }
    }

    /// Draws an independent path into the proposal slot; returns f*/p (0 on
    /// failure).
    fn draw_independent<S: SceneQuery + ?Sized>(&mut self, scene: &S, config: &MltConfig) -> f32 {
        let p = &mut self.proposal;
        if !generate(scene, &mut self.sampler, config.max_segments, config.glossiness_scale, &mut p.path) {
            p.pdf = 0.0;
            return 0.0;
        }
        p.pdf = path_pdf(scene, &p.path.vertices, config.max_segments, config.glossiness_scale);
        let w = p.path.target / p.pdf;
        if p.pdf > 0.0 && w.is_finite() { w } else { 0.0 }
    }

    /// One Metropolis–Hastings step at `config`'s level. Large steps add
    /// their f*/p to `b`. Returns the acceptance probability used.
    pub fn step<S: SceneQuery + ?Sized, F: Splat>(
        &mut self,
        scene: &S,
        config: &MltConfig,
        splat: &mut F,
        b: &mut NormalizationEstimate,
    ) -> f32 {
        let large = self.sampler.next_f32() < config.large_step_probability;
        let a = if large {
            let w = self.draw_independent(scene, config);
            b.add(w);
            if w > 0.0 {
                acceptance(self.current.path.target, self.proposal.pdf, self.proposal.path.target, self.current.pdf)
            } else {
                0.0
            }
        } else {
            self.propose_perturbation(scene, config)
        };
        splat_expected(splat, &self.current.path, 1.0 - a);
        splat_expected(splat, &self.proposal.path, a);
        let accepted = a > 0.0 && self.sampler.next_f32() < a;
        if accepted {
            core::mem::swap(&mut self.current, &mut self.proposal);
        }
        let stats = if large { &mut self.stats.large_step } else { &mut self.stats.perturbation };
        stats.proposed += 1;
        stats.accepted += accepted as u64;
        // Zero-contribution proposals are the only ones with a = 0 exactly
        // (a positive ratio never rounds to 0 in the f64 acceptance).
        stats.rejected_zero += (a == 0.0) as u64;
        a
    }

    /// Builds a chain perturbation into the proposal slot and returns its
    /// acceptance probability (0 when it failed or has f = 0).
    pub fn propose_perturbation<S: SceneQuery + ?Sized>(&mut self, scene: &S, config: &MltConfig) -> f32 {
        let built = perturb::propose(
            scene,
            &mut self.sampler,
            &self.current.path,
            config.glossiness_scale,
            config.max_angle,
            &mut self.proposal.path,
        );
        match built {
            Some(p) if self.proposal.path.target > 0.0 => {
                self.proposal.pdf =
                    path_pdf(scene, &self.proposal.path.vertices, config.max_segments, config.glossiness_scale);
                acceptance_with_ratio(self.current.path.target, self.proposal.path.target, p.reverse_over_forward)
            }
            _ => {
                self.proposal.path.target = 0.0;
                0.0
            }
        }
    }
}

/// min(1, f*(x')/f*(x) · T(x'→x)/T(x→x')) with the ratio in f64; always in
/// [0, 1], 0 for a proposal with f* = 0, NaN or infinite.
pub fn acceptance_with_ratio(f_current: f32, f_proposed: f32, reverse_over_forward: f64) -> f32 {
    let valid = |x: f64| x.is_finite() && x > 0.0;
    if !(valid(reverse_over_forward) && valid(f_proposed as f64)) {
        return 0.0;
    }
    if !valid(f_current as f64) {
        // Chains never hold such a state; leave it for any valid proposal.
        return if f_current.is_finite() { 1.0 } else { 0.0 };
    }
    let r = f_proposed as f64 / f_current as f64 * reverse_over_forward;
    r.min(1.0) as f32
}

fn splat_expected<F: Splat, const N: usize>(splat: &mut F, path: &Path<N>, weight: f32) {
    if weight > 0.0 && path.target > 0.0 {
        splat.splat(path.film, path.normalized_color() * weight);
    }
}
