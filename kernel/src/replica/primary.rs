//! The replica method with each level's chain in primary sample space
//! (docs/method.md §9): level k runs Kelemen-style Metropolis on the random
//! numbers u of its own generator (the large steps' generator of
//! [`crate::mlt::draw_independent`] at level k's glossiness: the camera
//! generator, mixed with light tracing and the connection technique where
//! the level's shares are above 0, §12–13), with target
//! F_k(u) = f*_k(x̄)/p_k(x̄) for the path x̄ the numbers make and p_k that
//! generator's density; neighbouring
//! levels swap *paths*, as the paper's method requires, by inverting the
//! receiving level's generator ([`crate::generator::preimage`]; Otsu,
//! Kaplanyan, Hanika, Dachsbacher & Hachisuka 2017, "Fusing state spaces
//! for Markov chain Monte Carlo rendering").
//!
//! Why it is correct: a chain on u with target F_k makes paths distributed
//! as f*_k, and given its path x̄ its numbers are distributed as the
//! preimage draws them. A swap is then two moves that each keep the joint
//! distribution of (path, numbers) at every level: an exchange of the two
//! paths accepted by the paper's eq. (4) on the paths' targets, and a fresh
//! draw of each level's numbers given its new path. The exchange is refused
//! (a = 0) unless all four paths (each at both levels) can be inverted, a
//! condition that does not change when the two paths trade places, so it
//! keeps detailed balance.
//!
//! A level may also move its path in path space
//! ([`EnsembleConfig::path_moves`]): a path-space perturbation accepted on
//! f*_k, then numbers for the new path drawn as a swap draws them, which
//! keeps the same joint distribution for the same reason (docs/method.md
//! §11).
//!
//! The estimators are [`super::Ensemble`]'s. With the paper's
//! ([`Estimator::Level0`]) level 0 is splatted: expected values of its
//! moves and of swaps with level 1, b from level 0's large steps (F_0 of
//! uniform u). With [`Estimator::Mixture`] every level's moves are, with
//! the balance-heuristic weights of [`super::mixture`] (a path's
//! stationary density at level k is f*_k/b_k whatever space its chain
//! moves in), and every level's large steps, independent draws of its
//! generator, estimate every b_j pooled.

use super::{EnsembleConfig, EnsembleStats, LevelConfigs, Replicas, SwapSchedule, counted_sweep};
use super::{Lineage, lineage};
use super::{has_glossy_vertex, record_sharp_swap, relabel_after_swap};
use crate::chain::Chain;
use crate::combined::{
    CombinedWeights, Independent, PoolSample, splat_chain, splat_chain_path, splat_large_step,
};
use crate::error::Error;
use crate::generator::{
    SplitDensities, bidirectional_preimage_of, generator_dimension, light_path_pdf, light_preimage,
    next_event_pdf, preimage, walk_next_event, within,
};
use crate::mh::{NormalizationEstimate, Reservoir, Splat, acceptance};
use crate::mlt::{
    DEFAULT_MAX_SEGMENTS, MltConfig, State, Technique, chooses_technique, draw_independent,
    propose_perturbation,
};
use crate::path::Path;
use crate::pssmlt::{PrimarySamples, Recording, SmallStep};
use crate::replica::mixture::{self, LevelValues, MixtureWeights};
use crate::replica::{DEFAULT_MAX_LEVELS, Estimator};
use crate::sampler::{PcgSampler, Sampler};
use crate::scene::SceneQuery;

/// Numbers a primary-space level reads for paths of at most `max_segments`
/// segments: the technique choice (read only with light tracing or the
/// connection technique), then the camera generator's numbers, which are
/// at least either other technique's.
pub const fn level_dimension(max_segments: usize) -> usize {
    1 + generator_dimension(max_segments)
}

/// Numbers stored per level for [`DEFAULT_MAX_SEGMENTS`]-segment paths.
pub const PRIMARY_DIMENSION: usize = level_dimension(DEFAULT_MAX_SEGMENTS);

/// One level's chain: the numbers, and the path they make evaluated at the
/// level (f, f*, and the generator's density p there).
#[derive(Clone, Debug)]
struct Level<const N: usize, const D: usize> {
    samples: PrimarySamples<D>,
    state: State<N>,
}

impl<const N: usize, const D: usize> Level<N, D> {
    /// F = f*/p of the current path.
    fn target(&self) -> f64 {
        let f = self.state.path.target / self.state.pdf;
        if self.state.pdf > 0.0 && f.is_finite() {
            f
        } else {
            0.0
        }
    }
}

/// A replica ensemble whose levels run in primary sample space. The
/// configuration is [`EnsembleConfig`]'s: each level's `relaxation`,
/// `max_segments` and `large_step_probability` are used; its perturbation
/// sizes only by the path-space moves ([`EnsembleConfig::path_moves`]),
/// since a small step is Kelemen's ([`SmallStep::default`]).
#[derive(Clone, Debug)]
pub struct PrimaryEnsemble<
    const N: usize = DEFAULT_MAX_SEGMENTS,
    const L: usize = DEFAULT_MAX_LEVELS,
    const D: usize = PRIMARY_DIMENSION,
> {
    configs: LevelConfigs<L>,
    swaps: SwapSchedule,
    /// Level 0's moves per sweep, ≥ 1.
    level0_moves: u32,
    /// Probability of a path-space perturbation per within-level move.
    path_moves: f32,
    small_step: SmallStep,
    sweeps: u64,
    levels: heapless::Vec<Level<N, D>, L>,
    /// Per level: whether the path now there last visited the top level.
    from_top: [bool; L],
    /// Per level: the origin of the path now there (`lineage`; it travels
    /// with the path too).
    origins: [u8; L],
    proposal: State<N>,
    /// A swap's two paths at their new levels: level k + 1's at k, then
    /// level k's at k + 1, with the numbers that make them there.
    exchanged: [State<N>; 2],
    preimages: [[u32; D]; 2],
    preimage_lengths: [usize; 2],
    /// Room for the preimages a swap only checks.
    check: [u32; D],
    sampler: PcgSampler,
    normalization: NormalizationEstimate,
    stats: EnsembleStats<L>,
    estimator: Estimator,
    /// Mixture estimator: every level's b_k, its bootstrap's draws and
    /// then every level's large steps pooled.
    level_normalization: [NormalizationEstimate; L],
    /// Mixture estimator: `values[k]`, level k's path at every level; the
    /// proposal's.
    values: [LevelValues<L>; L],
    proposal_values: LevelValues<L>,
    /// Mixture estimators: the weights' coefficients, set at the start of
    /// each sweep.
    weights: MixtureWeights<L>,
    /// Combined estimator: the weights of level 0's chain and large steps
    /// ([`PrimaryEnsemble::combine_large_steps`]).
    combined: CombinedWeights,
    /// Combined estimator: what level 0's independent samples are.
    independent: Independent,
    /// Combined estimator: a chain step's share of an independent sample.
    chain_weight: f64,
}

impl<const N: usize, const L: usize, const D: usize> PrimaryEnsemble<N, L, D> {
    fn empty(config: &EnsembleConfig<L>, seed: u64, stream: u64) -> Self {
        PrimaryEnsemble {
            configs: heapless::Vec::new(),
            swaps: config.swaps,
            level0_moves: config.level0_moves.max(1),
            path_moves: if config.path_moves > 0.0 {
                config.path_moves.min(1.0)
            } else {
                0.0
            },
            small_step: SmallStep::default(),
            sweeps: 0,
            levels: heapless::Vec::new(),
            from_top: [false; L],
            origins: lineage::fresh(),
            proposal: State::default(),
            exchanged: [State::default(), State::default()],
            preimages: [[0; D]; 2],
            preimage_lengths: [0; 2],
            check: [0; D],
            sampler: PcgSampler::new(seed, stream),
            normalization: NormalizationEstimate::default(),
            stats: EnsembleStats::default(),
            estimator: config.estimator,
            level_normalization: [NormalizationEstimate::default(); L],
            values: [LevelValues::default(); L],
            proposal_values: LevelValues::default(),
            weights: MixtureWeights::default(),
            combined: CombinedWeights::NONE,
            independent: config.independent,
            chain_weight: if config.chain_weight > 0.0 && config.chain_weight <= 1.0 {
                config.chain_weight as f64
            } else {
                1.0
            },
        }
    }

    /// With [`Estimator::Combined`], weighs level 0's large steps against
    /// its chain with level 0's b as known now (the bootstrap's) and their
    /// rate per level-0 move (a move is a large step with the level's
    /// large-step probability unless it is a path move).
    fn combine_large_steps(&mut self) {
        self.combined = match (self.estimator, self.configs.first()) {
            (Estimator::Combined, Some(level0)) => {
                let p = CombinedWeights::large_step_rate(level0.large_step_probability);
                let rate = p * (1.0 - self.path_moves as f64);
                // A chain step counted as a share c of a sample: the
                // balance heuristic's c·F against r·b̂ is F against r·b̂/c.
                let b = self.level_normalization[0].mean() / self.chain_weight;
                CombinedWeights::new(rate, b)
            }
            _ => CombinedWeights::NONE,
        };
    }

    /// The numbers of a new level: a stream of their own, seeded from the
    /// ensemble's (so that every level and every chain draws apart).
    fn level_samples(&mut self, stream: u64) -> PrimarySamples<D> {
        let seed = (self.sampler.next_u32() as u64) << 32 | self.sampler.next_u32() as u64;
        PrimarySamples::new(seed, stream)
    }

    /// The configurations come from an [`EnsembleConfig<L>`], whose
    /// capacity is the ensemble's, so neither push can fail.
    fn push_level(&mut self, config: &MltConfig, level: Level<N, D>) {
        let _ = self.configs.push(*config);
        let _ = self.levels.push(level);
    }

    /// Labels the top level's path and, for the mixture estimator,
    /// evaluates every level's path at every level.
    fn finish_levels<S: SceneQuery + ?Sized>(&mut self, scene: &S) {
        let top = self.levels.len().saturating_sub(1);
        self.from_top[top] = self.levels.len() > 1;
        if self.estimator.is_mixture() {
            for (v, level) in self.values.iter_mut().zip(&self.levels) {
                v.evaluate_for(self.estimator, scene, &level.state.path, &self.configs);
            }
        }
    }

    /// The mixture estimators' weights for the sweep to come, from the
    /// levels' estimates of b now (a level's large steps are its share of
    /// the moves that are not path moves).
    fn refresh_weights(&mut self) {
        let levels = self.levels.len();
        self.weights.set_for_levels(
            &self.level_normalization[..levels],
            self.level0_moves,
            &self.configs[..levels],
            self.path_moves,
            self.estimator == Estimator::MixtureCombined,
        );
    }

    /// Which samples make the picture.
    pub fn estimator(&self) -> Estimator {
        self.estimator
    }

    /// Every level's estimate of b_k (the mixture estimator's; level 0's
    /// alone is kept with the paper's).
    pub fn level_normalizations(&self) -> &[NormalizationEstimate] {
        &self.level_normalization[..self.levels.len()]
    }

    /// Levels in use.
    pub fn levels(&self) -> usize {
        self.levels.len()
    }

    /// Level k's current path, evaluated at level k.
    pub fn state(&self, k: usize) -> Option<&State<N>> {
        self.levels.get(k).map(|l| &l.state)
    }

    fn replicas<'a, S: SceneQuery + ?Sized, F: Splat + ?Sized>(
        &'a mut self,
        scene: &'a S,
        splat: &'a mut F,
    ) -> PrimaryReplicas<'a, S, F, N, L, D> {
        PrimaryReplicas {
            ensemble: self,
            scene,
            splat,
        }
    }
}

/// One independent draw of a level's generator with the numbers it read.
#[derive(Clone, Debug, Default)]
pub struct PrimaryCandidate<const N: usize, const D: usize> {
    state: State<N>,
    numbers: heapless::Vec<u32, D>,
}

impl<const N: usize, const L: usize, const D: usize> Chain for PrimaryEnsemble<N, L, D> {
    type Config = EnsembleConfig<L>;
    type Stats = EnsembleStats<L>;

    /// Every level resampled from its own `candidates` draws (weights F_k);
    /// level 0's give b.
    fn bootstrap<S: SceneQuery + ?Sized>(
        scene: &S,
        config: &EnsembleConfig<L>,
        seed: u64,
        stream: u64,
        candidates: u32,
    ) -> Result<Self, Error> {
        if candidates == 0 {
            return Err(Error::NoCandidates);
        }
        MltConfig::check_capacities::<N>(&config.levels)?;
        let mut e = Self::empty(config, seed, stream);
        for (k, c) in config.levels.iter().enumerate() {
            let mut samples = e.level_samples(stream);
            let mut held = State::default();
            let mut reservoir = Reservoir::default();
            let mut b = NormalizationEstimate::default();
            for _ in 0..candidates {
                samples.start_iteration(true, e.small_step);
                let w = draw_independent(scene, c, &mut samples, &mut e.proposal);
                b.add(w);
                if w > 0.0 && reservoir.offer(w, samples.uniform()) {
                    samples.accept();
                    core::mem::swap(&mut held, &mut e.proposal);
                } else {
                    samples.reject();
                }
            }
            if !(held.path.target > 0.0) {
                return Err(Error::NoLightCarryingPath {
                    candidates: candidates as u64,
                });
            }
            if k == 0 {
                e.normalization = b;
            }
            e.level_normalization[k] = b;
            e.push_level(
                c,
                Level {
                    samples,
                    state: held,
                },
            );
        }
        e.finish_levels(scene);
        e.combine_large_steps();
        Ok(e)
    }

    /// One sweep (see [`super::sweep`]); returns the steps of M it makes:
    /// the level-0 steps splatted with the paper's estimator, level 0's
    /// moves with the mixture.
    fn step<S: SceneQuery + ?Sized, F: Splat + ?Sized>(&mut self, scene: &S, splat: &mut F) -> u32 {
        let moves = self.level0_moves;
        let schedule = (self.swaps, self.sweeps, moves, self.estimator);
        self.sweeps += 1;
        self.refresh_weights();
        counted_sweep(&mut self.replicas(scene, splat), schedule)
    }

    /// Adds `n` independent samples of level 0's F to b.
    fn refine_normalization<S: SceneQuery + ?Sized>(&mut self, scene: &S, n: u32) {
        let Some(level0) = self.configs.first() else {
            return;
        };
        for _ in 0..n {
            let w = draw_independent(scene, level0, &mut self.sampler, &mut self.proposal);
            self.normalization.add(w);
        }
    }

    fn normalization(&self) -> &NormalizationEstimate {
        &self.normalization
    }

    fn stats(&self) -> &EnsembleStats<L> {
        &self.stats
    }

    /// Level 0's moves per sweep.
    fn mutations_per_step(&self) -> u32 {
        self.level0_moves.max(1)
    }

    type Candidate = PrimaryCandidate<N, D>;

    fn draw_candidate<S: SceneQuery + ?Sized>(
        scene: &S,
        config: &EnsembleConfig<L>,
        level: usize,
        sampler: &mut PcgSampler,
        out: &mut PrimaryCandidate<N, D>,
    ) -> f64 {
        out.numbers.clear();
        let Some(c) = config.levels.get(level) else {
            return 0.0;
        };
        let mut recording = Recording {
            rng: sampler,
            kept: &mut out.numbers,
        };
        draw_independent(scene, c, &mut recording, &mut out.state)
    }

    fn start_levels(config: &EnsembleConfig<L>) -> usize {
        config.levels.len()
    }

    /// The colder level's path, evaluated at `level`, with numbers that
    /// make it there drawn as a swap draws them ([`invert`]): its own
    /// numbers would make another path at this level's glossiness.
    fn start_at_hotter_level<S: SceneQuery + ?Sized>(
        scene: &S,
        config: &EnsembleConfig<L>,
        level: usize,
        rng: &mut PcgSampler,
        candidate: &mut PrimaryCandidate<N, D>,
    ) -> bool {
        let Some(c) = config.levels.get(level) else {
            return false;
        };
        if !candidate.state.starts_at(scene, c) {
            return false;
        }
        let mut numbers = [0u32; D];
        let Some(n) = invert(scene, &candidate.state, c, rng, &mut numbers) else {
            return false;
        };
        candidate.numbers.clear();
        candidate
            .numbers
            .extend_from_slice(&numbers[..n.min(D)])
            .is_ok()
    }

    /// Level k starts at `starts[k]`'s path and numbers.
    fn start_from<S: SceneQuery + ?Sized>(
        scene: &S,
        config: &EnsembleConfig<L>,
        seed: u64,
        stream: u64,
        starts: &[PrimaryCandidate<N, D>],
    ) -> Result<Self, Error> {
        MltConfig::check_capacities::<N>(&config.levels)?;
        let mut e = Self::empty(config, seed, stream);
        for (c, start) in config.levels.iter().zip(starts) {
            let mut state = start.state.clone();
            if !state.starts_at(scene, c) {
                return Err(Error::NoLightCarryingPath { candidates: 0 });
            }
            let mut samples = e.level_samples(stream);
            samples.adopt(&start.numbers);
            e.push_level(c, Level { samples, state });
        }
        if e.levels.is_empty() || e.levels.len() < config.levels.len().min(L) {
            return Err(Error::NoLightCarryingPath { candidates: 0 });
        }
        e.finish_levels(scene);
        Ok(e)
    }

    fn seed_level_normalizations(&mut self, levels: &[NormalizationEstimate]) {
        for (own, given) in self.level_normalization.iter_mut().zip(levels) {
            *own = *given;
        }
        self.combine_large_steps();
    }

    /// As the path-space ensemble's: level 0's pool draws are its large
    /// steps' generator's (a large step's numbers are uniform, and F is
    /// f*/p of the path they make either way). Not with next-event walks,
    /// whose independent samples have another density.
    fn splats_pool_samples(config: &EnsembleConfig<L>) -> bool {
        config.combines_large_steps()
    }

    fn pool_sample(
        config: &EnsembleConfig<L>,
        candidate: &PrimaryCandidate<N, D>,
    ) -> Option<PoolSample> {
        Self::splats_pool_samples(config)
            .then(|| PoolSample::of_path(&candidate.state.path, candidate.state.pdf))
            .flatten()
    }

    fn large_step_weights(&mut self) -> CombinedWeights {
        if self.independent == Independent::LargeSteps {
            self.combined
        } else {
            CombinedWeights::NONE
        }
    }

    fn weigh_pool_samples(&mut self, extra: f64) {
        if self.independent == Independent::LargeSteps {
            self.combined = self.combined.with_extra_rate(extra);
        }
    }

    fn pooled_level_weights<S: SceneQuery + ?Sized>(
        scene: &S,
        config: &EnsembleConfig<L>,
        candidate: &PrimaryCandidate<N, D>,
        shares: &[f64],
        out: &mut [f64],
    ) -> bool {
        if !config.estimator.is_mixture() {
            return false;
        }
        out.iter_mut().for_each(|o| *o = 0.0);
        if candidate.state.pdf > 0.0 {
            let mut values = LevelValues::<L>::default();
            values.evaluate(scene, &candidate.state.path, &config.levels);
            let path = &candidate.state.path;
            mixture::pooled_weights(scene, path, &values, &config.levels, shares, out);
        }
        true
    }
}

/// Numbers that make `state`'s path at the level of `config`, drawn into
/// `out` from their distribution given the path; their count, or `None`
/// when the path does not invert there.
///
/// With light tracing or the connection technique the level's numbers map
/// through [`draw_independent`]'s one-sample mixture: the first number
/// chooses the technique ([`Technique::chosen`]), the rest are that
/// technique's. Given the path, the technique that made it is each with
/// probability q_t·p_t / Σ q·p (its share of the mixture density), as
/// Bayes has it; the first number is then drawn uniform within that
/// technique's interval and the rest by the technique's own inverse
/// ([`preimage`], [`light_preimage`],
/// [`crate::generator::bidirectional_preimage`]). Without either no choice
/// is read and the numbers are the camera generator's alone.
fn invert<S: SceneQuery + ?Sized, const N: usize>(
    scene: &S,
    state: &State<N>,
    config: &MltConfig,
    rng: &mut PcgSampler,
    out: &mut [u32],
) -> Option<usize> {
    let (segments, relaxation) = (config.max_segments, config.relaxation);
    if !chooses_technique(config) {
        return preimage(scene, &state.path, segments, relaxation, rng, out);
    }
    let (q, qb) = (config.light_tracing_share(), config.bidirectional_share());
    // `state` is evaluated at this level, so its cached density is the
    // mixture's total there ([`State::evaluate_at`]).
    let vertices = &state.path.vertices;
    let total = state.pdf;
    if !(total > 0.0 && total.is_finite()) {
        return None;
    }
    let u = rng.next_f32() as f64 * total;
    let light = if q > 0.0 {
        q as f64 * light_path_pdf(scene, vertices, segments, relaxation)
    } else {
        0.0
    };
    // The split densities are needed only past light tracing's share, and
    // then again to draw the split if the connection technique is chosen.
    let splits = if qb > 0.0 && u >= light {
        SplitDensities::of(scene, vertices, segments, relaxation)
    } else {
        None
    };
    let connections = qb as f64 * splits.as_ref().map_or(0.0, SplitDensities::total);
    let technique = if u < light {
        Technique::Light
    } else if u < light + connections {
        Technique::Bidirectional
    } else {
        Technique::Camera
    };
    let (first, rest) = out.split_first_mut()?;
    let (lo, hi) = technique.interval(config);
    *first = within(lo, hi, rng)?;
    let n = match technique {
        Technique::Light => light_preimage(scene, &state.path, segments, relaxation, rng, rest)?,
        Technique::Bidirectional => bidirectional_preimage_of(
            scene,
            &state.path,
            splits.as_ref()?,
            segments,
            relaxation,
            rng,
            rest,
        )?,
        Technique::Camera => preimage(scene, &state.path, segments, relaxation, rng, rest)?,
    };
    Some(n + 1)
}

/// An ensemble in the middle of a sweep.
struct PrimaryReplicas<'a, S: ?Sized, F: ?Sized, const N: usize, const L: usize, const D: usize> {
    ensemble: &'a mut PrimaryEnsemble<N, L, D>,
    scene: &'a S,
    splat: &'a mut F,
}

impl<S: SceneQuery + ?Sized, F: Splat + ?Sized, const N: usize, const L: usize, const D: usize>
    PrimaryReplicas<'_, S, F, N, L, D>
{
    /// A path-space perturbation of level k's path (the path-space chains'
    /// move, accepted on f*_k with its proposal densities), after which the
    /// level draws numbers that make the new path ([`preimage`]): a move on
    /// the path's marginal f*_k followed by a draw of the numbers from
    /// their distribution given the path, so the joint target is kept as by
    /// a swap (docs/method.md §11). Refused unless both paths invert at the
    /// level, a condition symmetric in the two.
    fn move_in_path_space(&mut self, k: usize) -> f32 {
        let e = &mut *self.ensemble;
        let scene = self.scene;
        let levels = e.levels.len();
        let config = &e.configs[k];
        let current = &e.levels[k].state;
        let mut a = propose_perturbation(scene, config, &mut e.sampler, current, &mut e.proposal);
        if a > 0.0 {
            let moved = invert(
                scene,
                &e.proposal,
                config,
                &mut e.sampler,
                &mut e.preimages[0],
            );
            let staying = invert(scene, current, config, &mut e.sampler, &mut e.check);
            match (moved, staying) {
                (Some(n), Some(_)) => e.preimage_lengths[0] = n,
                _ => a = 0.0,
            }
        }
        let stats = &mut e.stats.levels[k].path_perturbation;
        stats.proposed += 1;
        stats.rejected_zero += u64::from(a == 0.0);
        match e.estimator {
            Estimator::Level0 | Estimator::Combined => {
                if k == 0 {
                    let i = e.independent;
                    splat_level0(scene, self.splat, &e.combined, i, config, &e.proposal, a);
                    splat_level0(scene, self.splat, &e.combined, i, config, current, 1.0 - a);
                }
            }
            Estimator::Mixture | Estimator::MixtureCombined => {
                if a > 0.0 {
                    let (path, configs) = (&e.proposal.path, &e.configs[..levels]);
                    e.proposal_values
                        .evaluate_for(e.estimator, scene, path, configs);
                }
                let w = &e.weights;
                mixture::splat_move(self.splat, &e.values[k], &e.proposal_values, w, a);
            }
        }
        if a > 0.0 && e.sampler.next_f32() < a {
            let level = &mut e.levels[k];
            core::mem::swap(&mut level.state, &mut e.proposal);
            level
                .samples
                .adopt(&e.preimages[0][..e.preimage_lengths[0].min(D)]);
            if e.estimator.is_mixture() {
                core::mem::swap(&mut e.values[k], &mut e.proposal_values);
            }
            e.stats.levels[k].path_perturbation.accepted += 1;
        }
        a
    }
}

/// Level 0's chain splat of `state` with probability `a`, weighed against
/// the independent samples at their density for its path: the large
/// step's (cached in the state) or the next-event walk's.
fn splat_level0<S: SceneQuery + ?Sized, F: Splat + ?Sized, const N: usize>(
    scene: &S,
    splat: &mut F,
    combined: &CombinedWeights,
    independent: Independent,
    level0: &MltConfig,
    state: &State<N>,
    a: f32,
) {
    match independent {
        Independent::LargeSteps => splat_chain(splat, combined, state, a),
        Independent::NextEvent => {
            let pdf = if combined.combines() && a > 0.0 {
                next_event_pdf(
                    scene,
                    &state.path.vertices,
                    level0.max_segments,
                    level0.relaxation,
                )
            } else {
                0.0
            };
            splat_chain_path(splat, combined, &state.path, pdf, a);
        }
    }
}

impl<S: SceneQuery + ?Sized, F: Splat + ?Sized, const N: usize, const L: usize, const D: usize>
    Replicas for PrimaryReplicas<'_, S, F, N, L, D>
{
    fn levels(&self) -> usize {
        self.ensemble.levels.len()
    }

    fn uniform(&mut self) -> f32 {
        self.ensemble.sampler.next_f32()
    }

    /// A large step (all numbers afresh) or a small one (each number moved
    /// by Kelemen's kernel), accepted on F; both are symmetric in u. With
    /// probability `path_moves`, a path-space perturbation instead
    /// ([`PrimaryReplicas::move_in_path_space`]).
    fn move_within(&mut self, k: usize) -> f32 {
        let path_moves = self.ensemble.path_moves;
        if path_moves > 0.0 && self.ensemble.sampler.next_f32() < path_moves {
            return self.move_in_path_space(k);
        }
        let e = &mut *self.ensemble;
        let levels = e.levels.len();
        let config = &e.configs[k];
        let level = &mut e.levels[k];
        let large = level.samples.uniform() < config.large_step_probability;
        level.samples.start_iteration(large, e.small_step);
        let proposed = draw_independent(self.scene, config, &mut level.samples, &mut e.proposal);
        let stats = &mut e.stats.levels[k];
        let stats = if large {
            &mut stats.large_step
        } else {
            &mut stats.perturbation
        };
        stats.proposed += 1;
        let a = if proposed > 0.0 {
            acceptance(level.target(), 1.0, proposed, 1.0)
        } else {
            stats.rejected_zero += 1;
            0.0
        };
        match e.estimator {
            Estimator::Level0 | Estimator::Combined => {
                if large && k == 0 {
                    e.normalization.add(proposed);
                    match e.independent {
                        Independent::LargeSteps => splat_large_step(
                            self.splat,
                            &e.combined,
                            &e.proposal.path,
                            e.proposal.pdf,
                        ),
                        Independent::NextEvent if e.combined.combines() => {
                            // On the stack while it walks: an ensemble that
                            // never walks does not hold it.
                            let mut walk = Path::<N>::new();
                            walk_next_event(
                                self.scene,
                                &mut e.sampler,
                                config.max_segments,
                                config.relaxation,
                                &mut walk,
                                |path, pdf| splat_large_step(self.splat, &e.combined, path, pdf),
                            );
                        }
                        Independent::NextEvent => {}
                    }
                }
                if k == 0 {
                    let (scene, i, c) = (self.scene, e.independent, &e.combined);
                    splat_level0(scene, self.splat, c, i, config, &e.proposal, a);
                    splat_level0(scene, self.splat, c, i, config, &level.state, 1.0 - a);
                }
            }
            Estimator::Mixture | Estimator::MixtureCombined => {
                // A failed draw or a proposal that cannot be accepted is
                // never splatted nor counted in the b_k.
                if a > 0.0 || (large && e.proposal.pdf > 0.0) {
                    let (path, configs) = (&e.proposal.path, &e.configs[..levels]);
                    e.proposal_values
                        .evaluate_for(e.estimator, self.scene, path, configs);
                }
                if large {
                    if e.proposal.pdf > 0.0 {
                        mixture::splat_independent(self.splat, &e.proposal_values, &e.weights);
                    }
                    mixture::add_large_step(
                        self.scene,
                        &e.proposal,
                        &e.proposal_values,
                        &e.configs[..levels],
                        e.level0_moves,
                        &mut e.level_normalization,
                        &mut e.stats.normalization,
                        &mut e.normalization,
                    );
                }
                let w = &e.weights;
                mixture::splat_move(self.splat, &e.values[k], &e.proposal_values, w, a);
            }
        }
        let level = &mut e.levels[k];
        if a > 0.0 && level.samples.uniform() < a {
            level.samples.accept();
            core::mem::swap(&mut level.state, &mut e.proposal);
            if e.estimator.is_mixture() {
                core::mem::swap(&mut e.values[k], &mut e.proposal_values);
            }
            stats.accepted += 1;
        } else {
            level.samples.reject();
        }
        a
    }

    /// The paths at each other's levels, with their numbers there; the
    /// exchange is refused (targets 0) when any of the four paths cannot
    /// be inverted at either level.
    fn swap_targets(&mut self, k: usize) -> [f64; 4] {
        let e = &mut *self.ensemble;
        let scene = self.scene;
        let [lower_config, upper_config] = [&e.configs[k], &e.configs[k + 1]];
        let (f_lower, f_upper) = (
            e.levels[k].state.path.target,
            e.levels[k + 1].state.path.target,
        );
        e.exchanged[0].clone_from(&e.levels[k + 1].state);
        e.exchanged[1].clone_from(&e.levels[k].state);
        let f_upper_at_lower = e.exchanged[0].evaluate_at(scene, lower_config);
        let f_lower_at_upper = e.exchanged[1].evaluate_at(scene, upper_config);
        // (4) refuses these already: no numbers are needed (a sharp level's
        // target is 0 on most of a rough level's glossy paths).
        if !(f_upper_at_lower > 0.0 && f_lower_at_upper > 0.0) {
            return [f_lower, f_upper, 0.0, 0.0];
        }
        let given = [
            invert(
                scene,
                &e.exchanged[0],
                lower_config,
                &mut e.sampler,
                &mut e.preimages[0],
            ),
            invert(
                scene,
                &e.exchanged[1],
                upper_config,
                &mut e.sampler,
                &mut e.preimages[1],
            ),
        ];
        let staying = invert(
            scene,
            &e.levels[k].state,
            lower_config,
            &mut e.sampler,
            &mut e.check,
        )
        .and_then(|_| {
            invert(
                scene,
                &e.levels[k + 1].state,
                upper_config,
                &mut e.sampler,
                &mut e.check,
            )
        });
        match (given, staying) {
            ([Some(a), Some(b)], Some(_)) => {
                e.preimage_lengths = [a, b];
                [f_lower, f_upper, f_upper_at_lower, f_lower_at_upper]
            }
            _ => [f_lower, f_upper, 0.0, 0.0],
        }
    }

    /// The mixture estimator splats no swap: a swap moves paths between
    /// levels, it draws no new sample.
    fn splat_swap(&mut self, a: f32) {
        let e = &*self.ensemble;
        if e.estimator.is_mixture() {
            return;
        }
        let (scene, i, c, level0) = (self.scene, e.independent, &e.combined, &e.configs[0]);
        splat_level0(scene, self.splat, c, i, level0, &e.levels[0].state, 1.0 - a);
        splat_level0(scene, self.splat, c, i, level0, &e.exchanged[0], a);
    }

    /// Each level takes the other's path and the numbers that make it at
    /// this level; the round-trip labels travel with the paths.
    fn commit_swap(&mut self, k: usize) {
        let e = &mut *self.ensemble;
        for (i, level) in [k, k + 1].into_iter().enumerate() {
            let l = &mut e.levels[level];
            core::mem::swap(&mut l.state, &mut e.exchanged[i]);
            l.samples
                .adopt(&e.preimages[i][..e.preimage_lengths[i].min(D)]);
        }
        e.values.swap(k, k + 1);
        let levels = e.levels.len();
        relabel_after_swap(&mut e.from_top, k, levels, &mut e.stats.round_trips);
    }

    fn record_swap(&mut self, k: usize, accepted: bool, a: f32) {
        let e = &mut *self.ensemble;
        let glossy = |l: &Level<N, D>| has_glossy_vertex(&l.state.path);
        let glossy = glossy(&e.levels[k]) || glossy(&e.levels[k + 1]);
        e.stats.record_swap(k, accepted, a, glossy);
        if k == 0 {
            let now = [&e.levels[0].state.path, &e.levels[1].state.path];
            record_sharp_swap(&mut e.stats, self.scene, now, &e.configs, (accepted, a));
        }
    }

    fn accepted_moves(&self, k: usize) -> (u64, u64) {
        lineage::accepted(&self.ensemble.stats.levels[k])
    }

    fn lineage(&mut self) -> Lineage<'_> {
        let e = &mut *self.ensemble;
        let levels = e.levels.len();
        Lineage {
            origins: &mut e.origins[..levels],
            counters: e.stats.lineage.counters(),
        }
    }
}

#[cfg(test)]
impl<const N: usize, const L: usize, const D: usize> PrimaryEnsemble<N, L, D> {
    /// Whether level k's numbers make its path again (the generator run on
    /// the current numbers, fresh uniforms past the stored ones): every
    /// vertex within `tolerance` of the state's.
    pub(crate) fn numbers_make_path<S: SceneQuery + ?Sized>(
        &mut self,
        scene: &S,
        k: usize,
        tolerance: f32,
    ) -> bool {
        struct Replay<'a, const D: usize> {
            samples: &'a mut PrimarySamples<D>,
            rng: PcgSampler,
            cursor: usize,
        }
        impl<const D: usize> Sampler for Replay<'_, D> {
            fn next_f32(&mut self) -> f32 {
                let i = self.cursor;
                self.cursor += 1;
                if i < D {
                    crate::math::u32_to_unit_f32(self.samples.current(i))
                } else {
                    self.rng.next_f32()
                }
            }
        }
        let config = self.configs[k];
        let level = &mut self.levels[k];
        let mut replay = Replay {
            samples: &mut level.samples,
            rng: PcgSampler::new(0, 0),
            cursor: 0,
        };
        let mut again = State::<N>::default();
        draw_independent(scene, &config, &mut replay, &mut again);
        let (a, b) = (&again.path.vertices, &level.state.path.vertices);
        a.len() == b.len()
            && a.iter()
                .zip(b)
                .all(|(p, q)| p.position.distance(q.position) <= tolerance)
    }
}

#[cfg(test)]
mod tests;
