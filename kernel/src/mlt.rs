//! Path-space Metropolis light transport (Veach & Guibas 1997 in the form of
//! docs/method.md §6): one chain on one level. The paper's baseline "MLT" is this
//! chain at level 0; the replica method runs one per level.
//!
//! A step proposes either an independent path (large step, probability
//! `large_step_probability`) or a chain perturbation (small step), accepts it
//! by Metropolis–Hastings, and splats expected values: a·c(x') and
//! (1 − a)·c(x), c = f / f*. The image is N_pixels · b / M · Σ splats, with M
//! the number of steps of all chains and b = ∫ f* dμ estimated from the
//! independent proposals ([`NormalizationEstimate`]).

use crate::chain::{Chain, ChainStats};
use crate::combined::{CombinedWeights, splat_chain, splat_large_step};
use crate::error::Error;
use crate::generator::{
    bidirectional_path_pdf, generate, generate_bidirectional, generate_light, light_path_pdf,
    path_pdf,
};
use crate::material::Relaxation;
use crate::mh::{NormalizationEstimate, ProposalStats, Reservoir, Splat, acceptance};
use crate::path::Path;
use crate::perturb::{self, LobeSizes, PerturbationSizes};
use crate::sampler::{PcgSampler, Sampler};
use crate::scene::SceneQuery;

/// Default capacity of a path, in segments: the default maximum length.
pub const DEFAULT_MAX_SEGMENTS: usize = 16;

/// Largest perturbation angle for a scene with no glossy material (docs/method.md
/// §4 ties the angle to the glossiness, which such a scene lacks): 0.1 rad,
/// small enough that most perturbations of a diffuse path keep its
/// reconnections unoccluded, large enough to move across a pixel in a few
/// steps in the shipped scenes.
pub const DIFFUSE_MAX_ANGLE: f32 = 0.1;

/// The largest perturbation angle for glossiness n: 2√(ln 2)/n (docs/method.md §4),
/// or [`DIFFUSE_MAX_ANGLE`] for a scene without glossy material.
pub fn max_angle_for_glossiness(n: Option<f32>) -> f32 {
    match n {
        Some(n) if n > 0.0 && n.is_finite() => {
            (2.0 * libm::sqrtf(core::f32::consts::LN_2) / n).min(core::f32::consts::PI)
        }
        _ => DIFFUSE_MAX_ANGLE,
    }
}

/// Largest share of independent proposals drawn by light tracing
/// ([`MltConfig::light_tracing_share`]).
pub const MAX_LIGHT_TRACING: f32 = 0.95;

/// How a chain moves at its level.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MltConfig {
    /// Longest path in segments (≤ the path capacity N).
    pub max_segments: usize,
    /// Probability that a step is an independent proposal (large step).
    pub large_step_probability: f32,
    /// Largest perturbation angle in radians, at every vertex (the paper's
    /// rule), unless `lobe_sizes` is set.
    pub max_angle: f32,
    /// Size every perturbation's move by its vertex's lobes at the level
    /// (docs/method.md §8) instead of `max_angle`.
    pub lobe_sizes: Option<LobeSizes>,
    /// The level's relaxation of the materials ([`Relaxation::NONE`]: the
    /// real scene).
    pub relaxation: Relaxation,
    /// Probability that an independent proposal is drawn by light tracing
    /// (from a point on the emitters, connected to the camera) instead of
    /// from the camera; its density is the mixture of both generators'
    /// (docs/method.md §12). 0 is the camera generator alone, the paper's.
    pub light_tracing: f32,
    /// Probability that an independent proposal is drawn by the connection
    /// technique (a camera subpath joined to a light subpath), its density
    /// summed over the splits and mixed with the others' (docs/method.md
    /// §13). 0: not used.
    pub bidirectional: f32,
    /// Probability that a perturbation re-traces only up to the first
    /// diffuse vertex after its start and reconnects there
    /// ([`perturb::ChainRule::Reconnect`], docs/method.md §21) instead of
    /// choosing its end by the path length alone. 0: never (the paper's
    /// rule), and no number drawn for the choice.
    pub reconnection: f32,
    /// Probability that a perturbation is a caustic perturbation: the
    /// emitted direction turned and re-traced toward the camera to the last
    /// diffuse vertex, reconnected there ([`perturb::ChainRule::Caustic`],
    /// docs/method.md §22). Taken after `reconnection` from the same number;
    /// with both 0 no number is drawn.
    pub caustic: f32,
}

impl MltConfig {
    /// Whether paths of this configuration fit a chain of capacity `N`
    /// (`1 ≤ max_segments ≤ N`); [`Error::PathCapacity`] if not. Every
    /// chain's and ensemble's start checks it.
    pub fn check_capacity<const N: usize>(&self) -> Result<(), Error> {
        if (1..=N).contains(&self.max_segments) {
            Ok(())
        } else {
            Err(Error::PathCapacity {
                max_segments: self.max_segments as u64,
                capacity: N as u64,
            })
        }
    }

    /// [`check_capacity`](Self::check_capacity) of every level of a ladder.
    pub fn check_capacities<const N: usize>(levels: &[MltConfig]) -> Result<(), Error> {
        levels.iter().try_for_each(MltConfig::check_capacity::<N>)
    }

    /// Level 0 of a scene whose largest glossiness is `max_glossiness`.
    pub fn for_scene(max_glossiness: Option<f32>) -> MltConfig {
        MltConfig {
            max_segments: DEFAULT_MAX_SEGMENTS,
            large_step_probability: 0.3,
            max_angle: max_angle_for_glossiness(max_glossiness),
            lobe_sizes: None,
            relaxation: Relaxation::NONE,
            light_tracing: 0.0,
            bidirectional: 0.0,
            reconnection: 0.0,
            caustic: 0.0,
        }
    }

    /// The share of independent proposals drawn by light tracing:
    /// `light_tracing` clamped to [0, [`MAX_LIGHT_TRACING`]] (0 when not a
    /// number), so that the camera generator, the only one that draws paths
    /// seeing an emitter directly, always keeps a share (else their
    /// density would be 0 and b would miss them).
    pub fn light_tracing_share(&self) -> f32 {
        if self.light_tracing > 0.0 {
            self.light_tracing.min(MAX_LIGHT_TRACING)
        } else {
            0.0
        }
    }

    /// The share of independent proposals drawn by the connection
    /// technique: `bidirectional` clamped to what light tracing leaves below
    /// [`MAX_LIGHT_TRACING`] (0 when not a number), so that the camera
    /// generator keeps its share.
    pub fn bidirectional_share(&self) -> f32 {
        let room = MAX_LIGHT_TRACING - self.light_tracing_share();
        if self.bidirectional > 0.0 {
            self.bidirectional.min(room)
        } else {
            0.0
        }
    }

    /// The rule that sizes this level's perturbations.
    pub fn perturbation_sizes(&self) -> PerturbationSizes {
        match self.lobe_sizes {
            Some(sizes) => PerturbationSizes::PerVertex(sizes),
            None => PerturbationSizes::LevelAngle {
                max_angle: self.max_angle,
            },
        }
    }
}

/// Acceptance statistics of one chain.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct MltStats {
    /// Independent proposals.
    pub large_step: ProposalStats,
    /// Chain perturbations (in primary sample space: Kelemen's small
    /// steps).
    pub perturbation: ProposalStats,
    /// Path-space perturbations of a primary-space chain
    /// ([`crate::EnsembleConfig::path_moves`]).
    pub path_perturbation: ProposalStats,
}

impl ChainStats for MltStats {
    fn merge(&mut self, other: &MltStats) {
        self.large_step.merge(&other.large_step);
        self.perturbation.merge(&other.perturbation);
        self.path_perturbation.merge(&other.path_perturbation);
    }
}

/// A path with the generator density at the level that holds it (needed by
/// the large step's acceptance).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct State<const N: usize> {
    /// The path, evaluated at the holder's level.
    pub path: Path<N>,
    /// p(x̄) of [`path_pdf`] at the holder's level (f64, as f* is).
    pub pdf: f64,
}

impl<const N: usize> State<N> {
    /// Re-evaluates f, f* and p at another level (after a swap).
    pub fn evaluate_at<S: SceneQuery + ?Sized>(&mut self, scene: &S, config: &MltConfig) -> f64 {
        self.pdf = independent_pdf(scene, &self.path.vertices, config);
        self.path.evaluate_at(scene, config.relaxation)
    }

    /// [`State::evaluate_at`], and whether the path then carries light at
    /// that level and its generator can make it there: what a chain's
    /// start at the level must have.
    pub fn starts_at<S: SceneQuery + ?Sized>(&mut self, scene: &S, config: &MltConfig) -> bool {
        let f = self.evaluate_at(scene, config);
        f > 0.0 && f.is_finite() && self.pdf > 0.0
    }
}

/// One path-space Metropolis chain: its configuration, its state, a scratch
/// path for proposals, its own random stream, its estimate of b and its
/// statistics. About 2·N·68 bytes.
#[derive(Clone, Debug)]
pub struct MltChain<const N: usize = DEFAULT_MAX_SEGMENTS> {
    config: MltConfig,
    current: State<N>,
    proposal: State<N>,
    sampler: PcgSampler,
    normalization: NormalizationEstimate,
    stats: MltStats,
}

impl<const N: usize> MltChain<N> {
    /// The chain's current state.
    pub fn current(&self) -> &State<N> {
        &self.current
    }

    /// The configuration the chain moves with.
    pub fn config(&self) -> &MltConfig {
        &self.config
    }

    /// One Metropolis–Hastings step (see [`level_step`]), splatted; returns
    /// the acceptance probability it used.
    pub fn mutate<S: SceneQuery + ?Sized, F: Splat + ?Sized>(
        &mut self,
        scene: &S,
        splat: &mut F,
    ) -> f32 {
        level_step(
            scene,
            &self.config,
            &mut self.sampler,
            &mut self.current,
            &mut self.proposal,
            &mut self.stats,
            Some((splat, &mut self.normalization, &CombinedWeights::NONE)),
        )
    }
}

impl<const N: usize> Chain for MltChain<N> {
    type Config = MltConfig;
    type Stats = MltStats;

    /// Starts a chain without start-up bias (see [`bootstrap_state`]).
    fn bootstrap<S: SceneQuery + ?Sized>(
        scene: &S,
        config: &MltConfig,
        seed: u64,
        stream: u64,
        candidates: u32,
    ) -> Result<Self, Error> {
        config.check_capacity::<N>()?;
        let mut chain = MltChain {
            config: *config,
            current: State::default(),
            proposal: State::default(),
            sampler: PcgSampler::new(seed, stream),
            normalization: NormalizationEstimate::default(),
            stats: MltStats::default(),
        };
        chain.normalization = bootstrap_state(
            scene,
            config,
            &mut chain.sampler,
            candidates,
            &mut chain.current,
            &mut chain.proposal,
        )?;
        Ok(chain)
    }

    /// One Metropolis–Hastings step ([`MltChain::mutate`]).
    fn step<S: SceneQuery + ?Sized, F: Splat + ?Sized>(&mut self, scene: &S, splat: &mut F) -> u32 {
        self.mutate(scene, splat);
        1
    }

    fn refine_normalization<S: SceneQuery + ?Sized>(&mut self, scene: &S, n: u32) {
        for _ in 0..n {
            self.normalization.add(draw_independent(
                scene,
                &self.config,
                &mut self.sampler,
                &mut self.proposal,
            ));
        }
    }

    fn normalization(&self) -> &NormalizationEstimate {
        &self.normalization
    }

    fn stats(&self) -> &MltStats {
        &self.stats
    }

    type Candidate = State<N>;

    fn draw_candidate<S: SceneQuery + ?Sized>(
        scene: &S,
        config: &MltConfig,
        _level: usize,
        sampler: &mut PcgSampler,
        out: &mut State<N>,
    ) -> f64 {
        draw_independent(scene, config, sampler, out)
    }

    fn start_from<S: SceneQuery + ?Sized>(
        _scene: &S,
        config: &MltConfig,
        seed: u64,
        stream: u64,
        starts: &[State<N>],
    ) -> Result<Self, Error> {
        config.check_capacity::<N>()?;
        match starts.first() {
            Some(start) if start.path.target > 0.0 && start.path.target.is_finite() => {
                Ok(MltChain {
                    config: *config,
                    current: start.clone(),
                    proposal: State::default(),
                    sampler: PcgSampler::new(seed, stream),
                    normalization: NormalizationEstimate::default(),
                    stats: MltStats::default(),
                })
            }
            _ => Err(Error::NoLightCarryingPath { candidates: 0 }),
        }
    }
}

/// Draws `candidates` independent paths at `config`'s level, adds each
/// f*/p to the returned estimate of b, and leaves in `state` one of them
/// picked with probability proportional to f*/p (weighted reservoir: the
/// resampled bootstrap pool of docs/method.md §6 without storing the pool), so the
/// chain starts without start-up bias. `scratch` is working space.
pub fn bootstrap_state<S: SceneQuery + ?Sized, R: Sampler, const N: usize>(
    scene: &S,
    config: &MltConfig,
    sampler: &mut R,
    candidates: u32,
    state: &mut State<N>,
    scratch: &mut State<N>,
) -> Result<NormalizationEstimate, Error> {
    let mut b = NormalizationEstimate::default();
    let mut reservoir = Reservoir::default();
    state.path.target = 0.0;
    for _ in 0..candidates {
        let w = draw_independent(scene, config, sampler, scratch);
        b.add(w);
        if reservoir.offer(w, sampler.next_f32()) {
            core::mem::swap(state, scratch);
        }
    }
    if state.path.target > 0.0 {
        Ok(b)
    } else {
        Err(Error::NoLightCarryingPath {
            candidates: candidates as u64,
        })
    }
}

/// Density with which [`draw_independent`] draws exactly `vertices` at
/// `config`'s level: the camera generator's [`path_pdf`], mixed with light
/// tracing's [`light_path_pdf`] by [`MltConfig::light_tracing_share`] and
/// with the connection technique's [`bidirectional_path_pdf`] by
/// [`MltConfig::bidirectional_share`].
pub fn independent_pdf<S: SceneQuery + ?Sized>(
    scene: &S,
    vertices: &[crate::path::Vertex],
    config: &MltConfig,
) -> f64 {
    let (segments, relaxation) = (config.max_segments, config.relaxation);
    let camera = path_pdf(scene, vertices, segments, relaxation);
    let (q, qb) = (config.light_tracing_share(), config.bidirectional_share());
    if q > 0.0 || qb > 0.0 {
        let light = if q > 0.0 {
            light_path_pdf(scene, vertices, segments, relaxation)
        } else {
            0.0
        };
        let mut pdf = (1.0 - q as f64 - qb as f64) * camera + q as f64 * light;
        if qb > 0.0 {
            pdf += qb as f64 * bidirectional_path_pdf(scene, vertices, segments, relaxation);
        }
        pdf
    } else {
        camera
    }
}

/// The technique an independent proposal is drawn with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Technique {
    /// From the camera, ending by next-event estimation or at an emitter.
    Camera,
    /// From the emitters, connected to the camera.
    Light,
    /// A camera subpath connected to a light subpath.
    Bidirectional,
}

impl Technique {
    /// The technique that `u`, the first number of a draw, chooses at
    /// `config`'s shares: light tracing below its share, the connection
    /// technique in the next interval, the camera generator above.
    pub fn chosen(config: &MltConfig, u: f32) -> Technique {
        let (q, qb) = (config.light_tracing_share(), config.bidirectional_share());
        if u < q {
            Technique::Light
        } else if u < q + qb {
            Technique::Bidirectional
        } else {
            Technique::Camera
        }
    }

    /// The interval of first numbers that choose this technique.
    pub fn interval(self, config: &MltConfig) -> (f32, f32) {
        let (q, qb) = (config.light_tracing_share(), config.bidirectional_share());
        match self {
            Technique::Light => (0.0, q),
            Technique::Bidirectional => (q, q + qb),
            Technique::Camera => (q + qb, 1.0),
        }
    }
}

/// Whether a draw at `config` reads a first number for its technique
/// (only when there is a choice, so that the camera generator alone reads
/// the paper's numbers).
pub fn chooses_technique(config: &MltConfig) -> bool {
    config.light_tracing_share() > 0.0 || config.bidirectional_share() > 0.0
}

/// Draws an independent path into `out` with the technique its first
/// number chooses ([`Technique::chosen`]); returns f*/p (0 on failure).
pub fn draw_independent<S: SceneQuery + ?Sized, R: Sampler, const N: usize>(
    scene: &S,
    config: &MltConfig,
    sampler: &mut R,
    out: &mut State<N>,
) -> f64 {
    let technique = if chooses_technique(config) {
        Technique::chosen(config, sampler.next_f32())
    } else {
        Technique::Camera
    };
    let (segments, relaxation) = (config.max_segments, config.relaxation);
    let path = &mut out.path;
    let drawn = match technique {
        Technique::Camera => generate(scene, sampler, segments, relaxation, path),
        Technique::Light => generate_light(scene, sampler, segments, relaxation, path),
        Technique::Bidirectional => {
            generate_bidirectional(scene, sampler, segments, relaxation, path)
        }
    };
    if !drawn {
        out.pdf = 0.0;
        return 0.0;
    }
    out.pdf = independent_pdf(scene, &out.path.vertices, config);
    let w = out.path.target / out.pdf;
    if out.pdf > 0.0 && w.is_finite() {
        w
    } else {
        0.0
    }
}

/// One Metropolis–Hastings move of `current` at `config`'s level: a large
/// step with probability `large_step_probability`, else a chain
/// perturbation, proposed into `scratch`. With `output`, expected values are
/// splatted, weighed by its [`CombinedWeights`] (which also splat the
/// large steps as independent samples; [`CombinedWeights::NONE`]: the
/// chain alone), and large steps add their f*/p to b (level 0); without, the move
/// is silent (the relaxed levels of the replica method). Returns the
/// acceptance probability used. [`propose_step`] and [`accept_step`] are
/// its two halves, for estimators that splat otherwise.
pub fn level_step<S, R, F, const N: usize>(
    scene: &S,
    config: &MltConfig,
    sampler: &mut R,
    current: &mut State<N>,
    scratch: &mut State<N>,
    stats: &mut MltStats,
    output: Option<(&mut F, &mut NormalizationEstimate, &CombinedWeights)>,
) -> f32
where
    S: SceneQuery + ?Sized,
    R: Sampler,
    F: Splat + ?Sized,
{
    let step = propose_step(scene, config, sampler, current, scratch);
    if let Some((splat, b, weights)) = output {
        if step.large {
            b.add(step.weight);
            splat_large_step(splat, weights, &scratch.path, scratch.pdf);
        }
        splat_chain(splat, weights, current, 1.0 - step.a);
        splat_chain(splat, weights, scratch, step.a);
    }
    accept_step(sampler, current, scratch, stats, &step);
    step.a
}

/// A proposed move: its kind, acceptance probability and, for a large
/// step, the independent sample f*/p it is (0 when it failed), which
/// estimates b.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ProposedStep {
    /// An independent proposal (large step), not a perturbation.
    pub large: bool,
    /// Acceptance probability.
    pub a: f32,
    /// f*/p of a large step's path (0 for a perturbation).
    pub weight: f64,
}

/// The first half of [`level_step`]: proposes a move of `current` into
/// `scratch` (evaluated at the level) and computes its acceptance
/// probability, without accepting it.
pub fn propose_step<S, R, const N: usize>(
    scene: &S,
    config: &MltConfig,
    sampler: &mut R,
    current: &State<N>,
    scratch: &mut State<N>,
) -> ProposedStep
where
    S: SceneQuery + ?Sized,
    R: Sampler,
{
    let large = sampler.next_f32() < config.large_step_probability;
    if large {
        let w = draw_independent(scene, config, sampler, scratch);
        let a = if w > 0.0 {
            acceptance(
                current.path.target,
                scratch.pdf,
                scratch.path.target,
                current.pdf,
            )
        } else {
            0.0
        };
        ProposedStep {
            large,
            a,
            weight: w,
        }
    } else {
        ProposedStep {
            large,
            a: propose_perturbation(scene, config, sampler, current, scratch),
            weight: 0.0,
        }
    }
}

/// The second half of [`level_step`]: accepts `step` with its probability
/// (exchanging `current` and `scratch`) and counts it. Returns whether it
/// was accepted.
pub fn accept_step<R: Sampler, const N: usize>(
    sampler: &mut R,
    current: &mut State<N>,
    scratch: &mut State<N>,
    stats: &mut MltStats,
    step: &ProposedStep,
) -> bool {
    let a = step.a;
    let accepted = a > 0.0 && sampler.next_f32() < a;
    if accepted {
        core::mem::swap(current, scratch);
    }
    let stats = if step.large {
        &mut stats.large_step
    } else {
        &mut stats.perturbation
    };
    stats.proposed += 1;
    stats.accepted += accepted as u64;
    // Zero-contribution proposals are the only ones with a = 0 exactly (a
    // positive ratio never rounds to 0 in the f64 acceptance).
    stats.rejected_zero += (a == 0.0) as u64;
    accepted
}

/// Which (s, e) rule a perturbation uses: `reconnection`, then `caustic`,
/// from one number, else the uniform rule (no number drawn when both are
/// 0, so that chains without them replay bit for bit).
fn chain_rule<R: Sampler>(config: &MltConfig, sampler: &mut R) -> perturb::ChainRule {
    if !(config.reconnection > 0.0 || config.caustic > 0.0) {
        return perturb::ChainRule::Uniform;
    }
    let u = sampler.next_f32();
    if u < config.reconnection {
        perturb::ChainRule::Reconnect
    } else if u < config.reconnection + config.caustic {
        perturb::ChainRule::Caustic
    } else {
        perturb::ChainRule::Uniform
    }
}

/// Builds a chain perturbation of `current` into `out` and returns its
/// acceptance probability (0 when it failed or has f = 0).
pub fn propose_perturbation<S: SceneQuery + ?Sized, R: Sampler, const N: usize>(
    scene: &S,
    config: &MltConfig,
    sampler: &mut R,
    current: &State<N>,
    out: &mut State<N>,
) -> f32 {
    let rule = chain_rule(config, sampler);
    let built = perturb::propose(
        scene,
        sampler,
        &current.path,
        config.relaxation,
        &config.perturbation_sizes(),
        rule,
        &mut out.path,
    );
    match built {
        Some(p) if out.path.target > 0.0 => {
            out.pdf = independent_pdf(scene, &out.path.vertices, config);
            acceptance(
                current.path.target,
                1.0,
                out.path.target,
                p.reverse_over_forward,
            )
        }
        _ => {
            out.path.target = 0.0;
            0.0
        }
    }
}

/// Expected-value splat of `path`'s colour with `weight` (skipped when 0).
pub fn splat_expected<F: Splat + ?Sized, const N: usize>(
    splat: &mut F,
    path: &Path<N>,
    weight: f32,
) {
    if weight > 0.0 && path.target > 0.0 {
        splat.splat(path.film, path.normalized_color() * weight);
    }
}
