//! Replica exchange over relaxed glossiness levels: the paper's method
//! (docs/method.md §2–§6).
//!
//! An [`Ensemble`] holds one path-space Metropolis state per level. Level k
//! evaluates every material at glossiness scale n_k / n_M; its chain moves
//! with the proposals of [`crate::mlt`] at its own largest perturbation
//! angle; neighbouring levels swap states with acceptance (4). With the
//! paper's estimator ([`Estimator::Level0`]) only level 0, the real scene,
//! is splatted; with [`Estimator::Mixture`] every level's moves are
//! ([`mixture`], docs/method.md §8), and a sweep is one step of M.
//!
//! A *sweep* is one within-level move per level, from level 0 up, followed by
//! one swap attempt between a uniformly chosen neighbouring pair. Level 0 is
//! splatted after its own move and after a swap attempt that involves it
//! (the attempt brings level 1's path into level 0 with probability a), so a
//! sweep makes one or two level-0 steps; the image is N_pixels · b / M ·
//! Σ splats with M the number of level-0 steps.

use crate::chain::{Chain, ChainStats};
use crate::combined::{CombinedWeights, Independent, PoolSample, splat_chain};
use crate::error::Error;
use crate::material::Relaxation;
use crate::mh::{NormalizationEstimate, ProposalStats, Splat, acceptance};
use crate::mlt::DEFAULT_MAX_SEGMENTS;
use crate::mlt::{
    MltConfig, MltStats, State, accept_step, bootstrap_state, independent_pdf, level_step,
    max_angle_for_glossiness, propose_step, splat_expected,
};

pub mod feedback;
mod hot_end;
mod lineage;
mod mixture;
mod primary;
mod sharp;

use crate::sampler::{PcgSampler, Sampler};
use crate::scene::SceneQuery;
pub use feedback::GlossySwapStats;
pub use hot_end::DEFAULT_DARK_SHARE;
pub use lineage::{Lineage, LineageCounters, LineageStats};
pub use mixture::{Estimator, LevelValues, MixtureWeights};
pub use primary::{PRIMARY_DIMENSION, PrimaryCandidate, PrimaryEnsemble, level_dimension};
pub use sharp::{SHARP_CLASSES, sharp_vertices};

/// The glossiness of a blended ladder's rough lobe ([`Ladder::blended`]):
/// the paper's ladder ends there too.
pub const BLEND_ROUGH_GLOSSINESS: f32 = 2.0;

/// Default capacity of the ladder: n_M up to 2^24 ≈ 1.7·10⁷ fits.
pub const DEFAULT_MAX_LEVELS: usize = 24;

/// The host's default cap on the ladder's size ([`Ladder::paper_at_most`]):
/// at equal time four levels were never worse than the paper's m (10 to 13
/// on the shipped glossy scenes) and up to 1.85x better, and three were
/// better than four or tied on every scene measured, the only ladder
/// without a stalled seed on `door-ajar` (README, "Four levels at today's
/// defaults" and "Two to six levels").
pub const DEFAULT_LEVEL_CAP: usize = 3;

/// The glossiness ladder of docs/method.md §4.
#[derive(Clone, Debug, PartialEq)]
pub struct Ladder<const L: usize = DEFAULT_MAX_LEVELS> {
    /// n_M, the scene's largest glossiness (`None`: no glossy material).
    pub max_glossiness: Option<f32>,
    /// n_k per level, level 0 first (n_0 = n_M); of a blended ladder, the
    /// glossiness of each level's rough lobe.
    pub glossiness: heapless::Vec<f32, L>,
    /// A blended ladder's weight w_k of each level's rough lobe, level 0's
    /// 0 ([`Relaxation::blend`], docs/method.md §18); empty for the paper's
    /// ladders, whose levels scale every glossiness.
    pub rough_weights: heapless::Vec<f32, L>,
}

impl<const L: usize> Ladder<L> {
    /// The paper's ladder: m = round(log₂ n_M), at least 1 (and 1 for a
    /// scene without glossy material), n_k = 2 (n_M/2)^((m−1−k)/(m−1)).
    /// When m exceeds the capacity L, L levels are spaced the same way from
    /// n_M down to 2 (the ladder keeps its ends and gets coarser).
    pub fn paper(max_glossiness: Option<f32>) -> Self {
        Self::with_levels(max_glossiness, Self::paper_levels(max_glossiness))
    }

    /// The paper's m = round(log₂ n_M), at least 1, and 1 without glossy
    /// material.
    pub fn paper_levels(max_glossiness: Option<f32>) -> usize {
        match max_glossiness {
            Some(n) if n > 0.0 && n.is_finite() => libm::roundf(libm::log2f(n)).max(1.0) as usize,
            _ => 1,
        }
    }

    /// The paper's ladder with at most `cap` levels, spaced the paper's way
    /// from n_M down to 2: where the paper's m is larger, the same ends with
    /// wider steps between them. The default of the host's `remlt`
    /// ([`DEFAULT_LEVEL_CAP`]); a scene with m ≤ `cap` keeps the paper's
    /// ladder, so a low n_M never gets levels closer than the paper's.
    pub fn paper_at_most(max_glossiness: Option<f32>, cap: usize) -> Self {
        let m = Self::paper_levels(max_glossiness).min(cap.max(1));
        Self::with_levels(max_glossiness, m)
    }

    /// `m` levels spaced geometrically from n_M down to 2 (the paper's
    /// spacing for its m). A scene without glossy material always has one.
    pub fn with_levels(max_glossiness: Option<f32>, m: usize) -> Self {
        let mut glossiness = heapless::Vec::new();
        let m = m.clamp(1, L);
        match max_glossiness {
            Some(n_max) if n_max > 0.0 && n_max.is_finite() => {
                for k in 0..m {
                    let n = if m == 1 {
                        n_max
                    } else {
                        let e = (m - 1 - k) as f32 / (m - 1) as f32;
                        2.0 * libm::powf(n_max / 2.0, e)
                    };
                    let _ = glossiness.push(n);
                }
            }
            _ => {
                let _ = glossiness.push(0.0);
            }
        }
        Ladder {
            max_glossiness,
            glossiness,
            rough_weights: heapless::Vec::new(),
        }
    }

    /// A blended ladder: level 0 the real scene, level k ≥ 1 the real lobe
    /// of every glossy material blended with its lobe at n_M → 2 (the
    /// paper's top level, [`BLEND_ROUGH_GLOSSINESS`]) with weight
    /// `weights[k − 1]` on the latter (docs/method.md §18). Weights are
    /// clamped to [0, 1] ([`Relaxation::blend`]) and at most L − 1 are
    /// used; a scene without glossy material has one level.
    pub fn blended(max_glossiness: Option<f32>, weights: &[f32]) -> Self {
        let mut ladder = Self::with_levels(max_glossiness, 1);
        if let Some(n_max) = max_glossiness.filter(|n| *n > 0.0 && n.is_finite()) {
            let _ = ladder.rough_weights.push(0.0);
            for &w in weights.iter().take(L - 1) {
                let _ = ladder.glossiness.push(BLEND_ROUGH_GLOSSINESS.min(n_max));
                let _ = ladder
                    .rough_weights
                    .push(Relaxation::blend(1.0, w).rough_weight());
            }
        }
        ladder
    }

    /// m, the number of levels.
    pub fn levels(&self) -> usize {
        self.glossiness.len()
    }

    /// The chain configuration of level k: glossiness scale n_k / n_M and
    /// largest perturbation angle 2√(ln 2)/n_k; `base` gives the rest.
    pub fn level_config(&self, k: usize, base: &MltConfig) -> MltConfig {
        match self.max_glossiness {
            Some(n_max) if n_max > 0.0 && n_max.is_finite() => {
                let n = self.glossiness[k];
                // A blended level perturbs by its heavier lobe's width.
                let (relaxation, n_angle) = match self.rough_weights.get(k) {
                    Some(&w) if w > 0.0 => {
                        let r = Relaxation::blend(n / n_max, w);
                        (r, r.glossiness(n_max))
                    }
                    Some(_) => (Relaxation::NONE, n_max),
                    None => (Relaxation::with_glossiness_scale(n / n_max), n),
                };
                MltConfig {
                    relaxation,
                    max_angle: max_angle_for_glossiness(Some(n_angle)),
                    ..*base
                }
            }
            _ => MltConfig {
                relaxation: Relaxation::NONE,
                ..*base
            },
        }
    }

    /// Every level's configuration ([`Ladder::level_config`]), level 0
    /// first. With `level0_max_angle` (the user's choice for level 0), every
    /// level's largest perturbation angle is scaled by the same factor, so
    /// the levels keep their ratios to each other (capped at π).
    pub fn level_configs(
        &self,
        base: &MltConfig,
        level0_max_angle: Option<f32>,
    ) -> LevelConfigs<L> {
        let mut configs: LevelConfigs<L> = (0..self.levels())
            .map(|k| self.level_config(k, base))
            .collect();
        if let (Some(a), Some(first)) = (level0_max_angle, configs.first()) {
            let ratio = a / first.max_angle;
            for c in &mut configs {
                c.max_angle = (c.max_angle * ratio).min(core::f32::consts::PI);
            }
        }
        configs
    }
}

/// Statistics of an ensemble: per level, per neighbouring pair, and round
/// trips (paths that entered the top level and later reached level 0).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EnsembleStats<const L: usize = DEFAULT_MAX_LEVELS> {
    /// `levels[k]`: level k's within-level proposals.
    pub levels: [MltStats; L],
    /// `swaps[k]`: swaps proposed and accepted between levels k and k + 1.
    pub swaps: [ProposalStats; L],
    /// `glossy_swaps[k]`: the attempts of `swaps[k]` where one of the two
    /// paths has a glossy vertex, what a ladder is placed by
    /// ([`feedback`]).
    pub glossy_swaps: [GlossySwapStats; L],
    /// `sharp_swaps[i][j]`: the attempts of `swaps[0]` whose level-0 path
    /// had i sharp vertices at level 0 and whose level-1 path j at level 1
    /// ([`sharp_vertices`], the last class 3 or more): the pairs of paths
    /// the ladder carries between the real scene and the first relaxed one.
    pub sharp_swaps: [[GlossySwapStats; SHARP_CLASSES]; SHARP_CLASSES],
    /// Paths that reached level 0 after last visiting the top level.
    pub round_trips: u64,
    /// Level 0's moves by the origin of their path ([`lineage`]).
    pub lineage: LineageStats<L>,
    /// `normalization[k]`: level k's independent proposals (large steps)
    /// as samples of b_k, with [`Estimator::Mixture`] (the bootstrap's not
    /// included).
    pub normalization: [NormalizationEstimate; L],
}

impl<const L: usize> Default for EnsembleStats<L> {
    fn default() -> Self {
        EnsembleStats {
            levels: [MltStats::default(); L],
            swaps: [ProposalStats::default(); L],
            glossy_swaps: [GlossySwapStats::default(); L],
            sharp_swaps: [[GlossySwapStats::default(); SHARP_CLASSES]; SHARP_CLASSES],
            round_trips: 0,
            lineage: LineageStats::default(),
            normalization: [NormalizationEstimate::default(); L],
        }
    }
}

impl<const L: usize> ChainStats for EnsembleStats<L> {
    fn merge(&mut self, other: &Self) {
        for k in 0..L {
            self.levels[k].merge(&other.levels[k]);
            self.swaps[k].merge(&other.swaps[k]);
            self.glossy_swaps[k].merge(&other.glossy_swaps[k]);
            self.normalization[k].merge(&other.normalization[k]);
        }
        for (row, other) in self.sharp_swaps.iter_mut().zip(&other.sharp_swaps) {
            for (cell, other) in row.iter_mut().zip(other) {
                cell.merge(other);
            }
        }
        self.round_trips += other.round_trips;
        self.lineage.merge(&other.lineage);
    }
}

impl<const L: usize> EnsembleStats<L> {
    /// Counts an attempt to swap levels k and k + 1 accepted with
    /// probability `a`; `glossy`: one of the two paths has a glossy vertex.
    pub(crate) fn record_swap(&mut self, k: usize, accepted: bool, a: f32, glossy: bool) {
        let s = &mut self.swaps[k];
        s.proposed += 1;
        s.accepted += accepted as u64;
        s.rejected_zero += (a == 0.0) as u64;
        if glossy {
            self.glossy_swaps[k].add(a);
        }
    }
}

/// Counts a swap attempt between levels 0 and 1 by its paths' sharp
/// vertices, each at the level that held it before the attempt. `now` are
/// the paths levels 0 and 1 hold after it: an accepted swap has exchanged
/// them already.
pub(crate) fn record_sharp_swap<S: SceneQuery + ?Sized, const N: usize, const L: usize>(
    stats: &mut EnsembleStats<L>,
    scene: &S,
    now: [&crate::path::Path<N>; 2],
    configs: &[MltConfig],
    (accepted, a): (bool, f32),
) {
    let [lower, upper] = if accepted { [now[1], now[0]] } else { now };
    let i = sharp_vertices(scene, lower, configs[0].relaxation);
    let j = sharp_vertices(scene, upper, configs[1].relaxation);
    stats.sharp_swaps[i][j].add(a);
}

/// True when the path has a vertex with a glossy lobe (its targets differ
/// between levels).
pub(crate) fn has_glossy_vertex<const N: usize>(path: &crate::path::Path<N>) -> bool {
    path.vertices.iter().any(|v| v.material.has_glossy_lobe())
}

/// Moves the round-trip labels with the paths after levels k and k + 1 of
/// `levels` exchanged theirs: a path reaching the top is labelled, a
/// labelled one reaching level 0 completes a round trip.
pub(crate) fn relabel_after_swap<const L: usize>(
    from_top: &mut [bool; L],
    k: usize,
    levels: usize,
    round_trips: &mut u64,
) {
    from_top.swap(k, k + 1);
    let top = levels - 1;
    if k + 1 == top {
        from_top[top] = true;
    }
    if k == 0 && from_top[0] {
        *round_trips += 1;
        from_top[0] = false;
    }
}

/// The level configurations of an ensemble, level 0 first.
pub type LevelConfigs<const L: usize = DEFAULT_MAX_LEVELS> = heapless::Vec<MltConfig, L>;

/// Which neighbouring pairs a sweep tries to swap.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum SwapSchedule {
    /// One pair chosen uniformly per sweep: the paper's reading
    /// (docs/method.md §6, "Swaps").
    #[default]
    RandomPair,
    /// Non-reversible parallel tempering: even sweeps try every pair (0, 1),
    /// (2, 3), …, odd sweeps (1, 2), (3, 4), …, so a path can travel the
    /// ladder in O(m) sweeps instead of a random walk's O(m²) (Okabe et al.
    /// 2001; Syed, Bouchard-Côté, Deligiannidis & Doucet 2021;
    /// docs/method.md §8).
    EvenOdd,
}

/// Everything an ensemble needs besides the scene.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct EnsembleConfig<const L: usize = DEFAULT_MAX_LEVELS> {
    /// The levels, level 0 first.
    pub levels: LevelConfigs<L>,
    /// Which pairs a sweep tries to swap.
    pub swaps: SwapSchedule,
    /// Which samples make the picture.
    pub estimator: Estimator,
    /// Within-level moves level 0 makes per sweep; every other level makes
    /// one (0 counts as 1, the paper's schedule). More moves where the
    /// picture is made and fewer where it is not: docs/method.md §10.
    pub level0_moves: u32,
    /// Primary-space levels only ([`PrimaryEnsemble`]): the probability
    /// that a within-level move is a path-space perturbation (the level's
    /// perturbation sizes, then fresh numbers for the new path) instead of
    /// a move of the numbers; 0 is never (docs/method.md §11).
    pub path_moves: f32,
    /// With [`Estimator::Combined`], what level 0's independent samples
    /// are. [`Independent::NextEvent`] is honoured by [`PrimaryEnsemble`]
    /// only; the path-space [`Ensemble`] combines its large steps'
    /// paths whatever this says.
    pub independent: Independent,
    /// With [`Estimator::Combined`], the share of an independent sample
    /// that one of level 0's chain steps counts as in the balance
    /// heuristic: the chain's samples are correlated, so they are worth
    /// fewer than their number (docs/method.md §15). In (0, 1]; anything
    /// else counts as 1, Kelemen et al.'s weights. Honoured by
    /// [`PrimaryEnsemble`] only, as [`EnsembleConfig::independent`] is.
    pub chain_weight: f32,
}

impl<const L: usize> EnsembleConfig<L> {
    /// Whether level 0's large steps are weighed with its chain (the
    /// combined estimator over large steps, not next-event walks), so that
    /// the bootstrap's level-0 draws can join them as more of the same
    /// independent samples (docs/method.md §23).
    pub fn combines_large_steps(&self) -> bool {
        self.estimator == Estimator::Combined && self.independent == Independent::LargeSteps
    }

    /// `levels` with the paper's swap schedule, estimator and moves.
    pub fn new(levels: LevelConfigs<L>) -> Self {
        EnsembleConfig {
            levels,
            swaps: SwapSchedule::RandomPair,
            estimator: Estimator::Level0,
            level0_moves: 1,
            path_moves: 0.0,
            independent: Independent::LargeSteps,
            chain_weight: 1.0,
        }
    }
}

/// One replica-exchange ensemble: the level configurations, a state per
/// level, a scratch state, one random stream, level 0's estimate of b and
/// the statistics. Its size is about (L + 1) · N · 68 bytes plus the
/// statistics (see `core::mem::size_of`; the README states it for the
/// default capacities).
#[derive(Clone, Debug)]
pub struct Ensemble<const N: usize = DEFAULT_MAX_SEGMENTS, const L: usize = DEFAULT_MAX_LEVELS> {
    /// `configs[k]` is level k's; the levels in use are the first
    /// `states.len()`.
    configs: LevelConfigs<L>,
    swaps: SwapSchedule,
    /// Level 0's moves per sweep, ≥ 1.
    level0_moves: u32,
    /// Sweeps made since the bootstrap (their parity picks the pairs of an
    /// even/odd schedule).
    sweeps: u64,
    /// `states[k]` is level k's state, evaluated at level k.
    states: heapless::Vec<State<N>, L>,
    /// Per level: whether the path now there last visited the top level
    /// (it travels with the path through swaps).
    from_top: [bool; L],
    /// Per level: the origin of the path now there ([`lineage`]; it
    /// travels with the path too).
    origins: [u8; L],
    scratch: State<N>,
    sampler: PcgSampler,
    normalization: NormalizationEstimate,
    stats: EnsembleStats<L>,
    estimator: Estimator,
    /// Mixture estimator: every level's estimate of b_k, its bootstrap's
    /// samples and its own large steps.
    level_normalization: [NormalizationEstimate; L],
    /// Mixture estimator: `values[k]`, the path at level k evaluated at
    /// every level; `scratch_values`, the proposal's.
    values: [LevelValues<L>; L],
    scratch_values: LevelValues<L>,
    /// False when `values` may not match the states (after `states_mut`).
    values_fresh: bool,
    /// Mixture estimators: the weights' coefficients, set at the start of
    /// each sweep.
    weights: MixtureWeights<L>,
    /// Combined estimator: the weights of level 0's chain and large steps,
    /// fixed at the first sweep ([`Ensemble::combined_weights`]).
    combined: CombinedWeights,
}

impl<const N: usize, const L: usize> Ensemble<N, L> {
    /// With [`Estimator::Combined`], the weights of level 0's chain and
    /// its large steps (a large step per level-0 move with the level's
    /// probability), b̂ fixed the first time they are asked for: the pool's
    /// b when one was given ([`Ensemble::set_level_normalizations`]), else
    /// the ensemble's own bootstrap's. Otherwise [`CombinedWeights::NONE`].
    fn combined_weights(&mut self) -> CombinedWeights {
        if self.estimator != Estimator::Combined {
            return CombinedWeights::NONE;
        }
        if !self.combined.combines()
            && let Some(level0) = self.configs.first()
        {
            let rate = CombinedWeights::large_step_rate(level0.large_step_probability);
            let given = &self.level_normalization[0];
            let b = if given.count > 0 {
                given.mean()
            } else {
                self.normalization.mean()
            };
            self.combined = CombinedWeights::new(rate, b);
        }
        self.combined
    }

    /// [`Chain::bootstrap`] with a chosen pool size for the relaxed levels:
    /// only level 0's pool estimates b, the others only pick start states,
    /// so `upper_candidates` can be much smaller than `candidates` at little
    /// start-up cost (what remains decays with the swaps).
    pub fn bootstrap_with<S: SceneQuery + ?Sized>(
        scene: &S,
        configs: &[MltConfig],
        seed: u64,
        stream: u64,
        candidates: u32,
        upper_candidates: u32,
    ) -> Result<Self, Error> {
        let mut e = Ensemble::new(seed, stream);
        e.bootstrap_in_place(scene, configs, candidates, upper_candidates)?;
        Ok(e)
    }

    /// An ensemble without levels that draws from stream `stream` of `seed`;
    /// [`Ensemble::bootstrap_in_place`] fills it.
    pub fn new(seed: u64, stream: u64) -> Self {
        Self::with_sampler(PcgSampler::new(seed, stream))
    }

    /// An ensemble without levels that goes on with `sampler`'s stream
    /// (e.g. another ensemble's, to compare the two from one point).
    pub fn with_sampler(sampler: PcgSampler) -> Self {
        Ensemble {
            configs: heapless::Vec::new(),
            swaps: SwapSchedule::RandomPair,
            level0_moves: 1,
            sweeps: 0,
            states: heapless::Vec::new(),
            from_top: [false; L],
            origins: lineage::fresh(),
            scratch: State::default(),
            sampler,
            normalization: NormalizationEstimate::default(),
            stats: EnsembleStats::default(),
            estimator: Estimator::Level0,
            level_normalization: [NormalizationEstimate::default(); L],
            values: [LevelValues::default(); L],
            scratch_values: LevelValues::default(),
            values_fresh: false,
            weights: MixtureWeights::default(),
            combined: CombinedWeights::NONE,
        }
    }

    /// Takes `configs` (at most L of them) as the ensemble's levels and
    /// starts every level without start-up bias: level k is resampled from
    /// its own bootstrap pool (`candidates` paths drawn at level 0,
    /// `upper_candidates` at the others, weights f*_k/p_k). Level 0 draws
    /// first, from the same stream as an [`crate::MltChain`] would, so that
    /// a one-level ensemble is that chain. The levels, round-trip labels,
    /// statistics and b start afresh; the random stream goes on. For
    /// embedders that keep one ensemble where it lives: returned by value,
    /// `Ensemble<16, 8>` (10.7 KB) sat twice in the M4 example's stack. On
    /// an error the ensemble is left without levels.
    pub fn bootstrap_in_place<S: SceneQuery + ?Sized>(
        &mut self,
        scene: &S,
        configs: &[MltConfig],
        candidates: u32,
        upper_candidates: u32,
    ) -> Result<(), Error> {
        self.configs.clear();
        self.sweeps = 0;
        self.states.clear();
        self.from_top = [false; L];
        self.origins = lineage::fresh();
        self.stats = EnsembleStats::default();
        self.normalization = NormalizationEstimate::default();
        self.level_normalization = [NormalizationEstimate::default(); L];
        self.values_fresh = false;
        // The combined estimator divides an independent sample by the rate
        // its weights were made with: that must be the new level 0's.
        self.combined = CombinedWeights::NONE;
        MltConfig::check_capacities::<N>(&configs[..configs.len().min(L)])?;
        for (k, config) in configs.iter().take(L).enumerate() {
            if self.states.push(State::default()).is_err() || self.configs.push(*config).is_err() {
                break;
            }
            let n = if k == 0 { candidates } else { upper_candidates };
            let state = &mut self.states[k];
            match bootstrap_state(
                scene,
                config,
                &mut self.sampler,
                n,
                state,
                &mut self.scratch,
            ) {
                Ok(est) => {
                    if k == 0 {
                        self.normalization = est;
                    }
                    self.level_normalization[k] = est;
                }
                Err(e) => {
                    self.states.clear();
                    self.configs.clear();
                    return Err(e);
                }
            }
        }
        let top = self.states.len().saturating_sub(1);
        self.from_top[top] = self.states.len() > 1;
        Ok(())
    }

    /// Levels in use.
    pub fn levels(&self) -> usize {
        self.states.len()
    }

    /// The ensemble's random stream.
    pub fn sampler(&self) -> &PcgSampler {
        &self.sampler
    }

    /// The level configurations in use, level 0 first.
    pub fn configs(&self) -> &[MltConfig] {
        &self.configs[..self.states.len()]
    }

    /// The estimator the sweeps splat with (the paper's unless set).
    pub fn estimator(&self) -> Estimator {
        self.estimator
    }

    /// Sets the estimator of the sweeps to come.
    pub fn set_estimator(&mut self, estimator: Estimator) {
        self.estimator = estimator;
    }

    /// Every level's estimate of b_k that the mixture estimator's weights
    /// use: the bootstrap's samples and every level's large steps since,
    /// pooled ([`mixture`]).
    pub fn level_normalizations(&self) -> &[NormalizationEstimate] {
        &self.level_normalization[..self.states.len()]
    }

    /// Seeds the levels' estimates of b_k with independent samples drawn
    /// elsewhere (a render-wide bootstrap pool), replacing the current ones.
    pub fn set_level_normalizations(&mut self, estimates: &[NormalizationEstimate]) {
        for (mine, given) in self.level_normalization.iter_mut().zip(estimates) {
            *mine = *given;
        }
    }

    /// The swap schedule of the sweeps (the paper's unless set).
    pub fn swap_schedule(&self) -> SwapSchedule {
        self.swaps
    }

    /// Sets the swap schedule of the sweeps to come.
    pub fn set_swap_schedule(&mut self, swaps: SwapSchedule) {
        self.swaps = swaps;
    }

    /// Level 0's within-level moves per sweep (1 unless set).
    pub fn level0_moves(&self) -> u32 {
        self.level0_moves
    }

    /// Sets level 0's moves per sweep for the sweeps to come (0 counts as
    /// 1); [`EnsembleConfig::level0_moves`].
    pub fn set_level0_moves(&mut self, moves: u32) {
        self.level0_moves = moves.max(1);
    }

    /// The states, level 0 first, each evaluated at its level.
    pub fn states(&self) -> &[State<N>] {
        &self.states
    }

    /// Direct access to the states, for tests and fuzzing. A state put here
    /// must be evaluated at its level ([`State::evaluate_at`]) and have
    /// f* > 0, or the ensemble's invariants (docs/method.md §7) no longer
    /// hold.
    pub fn states_mut(&mut self) -> &mut [State<N>] {
        self.values_fresh = false;
        &mut self.states
    }

    /// Makes the mixture estimator's cached values those of the states.
    fn refresh_values<S: SceneQuery + ?Sized>(&mut self, scene: &S) {
        if self.estimator.is_mixture() && !self.values_fresh {
            let configs = &self.configs[..self.states.len()];
            for (v, state) in self.values.iter_mut().zip(&self.states) {
                v.evaluate_for(self.estimator, scene, &state.path, configs);
            }
            self.values_fresh = true;
        }
    }

    /// The mixture estimators' weights for the sweep to come, from the
    /// levels' estimates of b now.
    fn refresh_weights(&mut self) {
        let levels = self.states.len();
        self.weights.set_for_levels(
            &self.level_normalization[..levels],
            self.level0_moves,
            &self.configs[..levels],
            0.0,
            self.estimator == Estimator::MixtureCombined,
        );
    }

    /// One within-level move at level `k` alone (the sweep's first part;
    /// for tests and fuzzing); level 0 splats into `splat` and adds to b.
    /// Returns the acceptance probability used, `None` when there is no
    /// level k.
    pub fn move_level<S: SceneQuery + ?Sized, F: Splat + ?Sized>(
        &mut self,
        scene: &S,
        k: usize,
        splat: &mut F,
    ) -> Option<f32> {
        if k < self.levels() {
            self.refresh_values(scene);
            self.refresh_weights();
            Some(self.replicas(scene, splat).move_within(k))
        } else {
            None
        }
    }

    /// One attempt to swap levels `k` and `k + 1` alone (the sweep's second
    /// part; for tests and fuzzing). Returns (a, accepted), or `None` when
    /// there is no such pair.
    pub fn swap_levels<S: SceneQuery + ?Sized, F: Splat + ?Sized>(
        &mut self,
        scene: &S,
        k: usize,
        splat: &mut F,
    ) -> Option<(f32, bool)> {
        if k + 1 >= self.levels() {
            return None;
        }
        self.refresh_values(scene);
        Some(attempt_swap(&mut self.replicas(scene, splat), k))
    }

    fn replicas<'a, S: SceneQuery + ?Sized, F: Splat + ?Sized>(
        &'a mut self,
        scene: &'a S,
        splat: &'a mut F,
    ) -> PathReplicas<'a, S, F, N, L> {
        PathReplicas {
            levels: self.states.len(),
            ensemble: self,
            scene,
            splat,
        }
    }
}

impl<const N: usize, const L: usize> Chain for Ensemble<N, L> {
    type Config = EnsembleConfig<L>;
    type Stats = EnsembleStats<L>;

    /// Starts every level (see [`Ensemble::bootstrap_in_place`]) with
    /// `candidates` paths at level 0 and a sixteenth of them, at least 64,
    /// at every other level.
    fn bootstrap<S: SceneQuery + ?Sized>(
        scene: &S,
        config: &EnsembleConfig<L>,
        seed: u64,
        stream: u64,
        candidates: u32,
    ) -> Result<Self, Error> {
        let mut e = Self::bootstrap_with(
            scene,
            &config.levels,
            seed,
            stream,
            candidates,
            (candidates / 16).max(64),
        )?;
        e.swaps = config.swaps;
        e.estimator = config.estimator;
        e.set_level0_moves(config.level0_moves);
        Ok(e)
    }

    /// One sweep (see the module docs). Returns the steps of M it makes:
    /// with the paper's estimator the level-0 steps splatted (its moves,
    /// and one more when the pair (0, 1) was tried), with the mixture
    /// estimator level 0's moves.
    fn step<S: SceneQuery + ?Sized, F: Splat + ?Sized>(&mut self, scene: &S, splat: &mut F) -> u32 {
        let moves = self.level0_moves;
        let schedule = (self.swaps, self.sweeps, moves, self.estimator);
        self.sweeps += 1;
        self.refresh_values(scene);
        self.combined_weights();
        self.refresh_weights();
        counted_sweep(&mut self.replicas(scene, splat), schedule)
    }

    /// Adds `n` independent samples of level 0's f*/p to b.
    fn refine_normalization<S: SceneQuery + ?Sized>(&mut self, scene: &S, n: u32) {
        let Some(level0) = self.configs.first() else {
            return;
        };
        for _ in 0..n {
            self.normalization.add(crate::mlt::draw_independent(
                scene,
                level0,
                &mut self.sampler,
                &mut self.scratch,
            ));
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

    type Candidate = State<N>;

    /// An independent path of level `level`'s generator, weighted
    /// f*_level/p_level.
    fn draw_candidate<S: SceneQuery + ?Sized>(
        scene: &S,
        config: &EnsembleConfig<L>,
        level: usize,
        sampler: &mut PcgSampler,
        out: &mut State<N>,
    ) -> f64 {
        match config.levels.get(level) {
            Some(c) => crate::mlt::draw_independent(scene, c, sampler, out),
            None => 0.0,
        }
    }

    fn start_levels(config: &EnsembleConfig<L>) -> usize {
        config.levels.len()
    }

    /// The colder level's path as it is, if it carries light at `level`
    /// (a path-space state is its path; [`Chain::start_from`] evaluates
    /// it there again).
    fn start_at_hotter_level<S: SceneQuery + ?Sized>(
        scene: &S,
        config: &EnsembleConfig<L>,
        level: usize,
        _rng: &mut PcgSampler,
        candidate: &mut State<N>,
    ) -> bool {
        config
            .levels
            .get(level)
            .is_some_and(|c| candidate.starts_at(scene, c))
    }

    /// Level k starts at `starts[k]`, re-evaluated at level k; fails when a
    /// start carries no light at its level or a level has no start.
    fn start_from<S: SceneQuery + ?Sized>(
        scene: &S,
        config: &EnsembleConfig<L>,
        seed: u64,
        stream: u64,
        starts: &[State<N>],
    ) -> Result<Self, Error> {
        let configs = &config.levels;
        MltConfig::check_capacities::<N>(configs)?;
        let mut e = Ensemble::new(seed, stream);
        e.swaps = config.swaps;
        e.estimator = config.estimator;
        e.set_level0_moves(config.level0_moves);
        for (config, start) in configs.iter().zip(starts) {
            let mut state = start.clone();
            // Drawn at this level already; evaluating again costs no ray
            // and guards against a start from elsewhere.
            if !state.starts_at(scene, config)
                || e.states.push(state).is_err()
                || e.configs.push(*config).is_err()
            {
                return Err(Error::NoLightCarryingPath { candidates: 0 });
            }
        }
        if e.states.len() < configs.len().min(L) || e.states.is_empty() {
            return Err(Error::NoLightCarryingPath { candidates: 0 });
        }
        let top = e.states.len() - 1;
        e.from_top[top] = top > 0;
        Ok(e)
    }

    fn seed_level_normalizations(&mut self, levels: &[NormalizationEstimate]) {
        self.set_level_normalizations(levels);
    }

    /// Level 0's pool draws are its large steps' generator's
    /// ([`Chain::draw_candidate`]), so with the combined estimator they are
    /// independent samples of the same density.
    fn splats_pool_samples(config: &EnsembleConfig<L>) -> bool {
        config.combines_large_steps()
    }

    fn pool_sample(config: &EnsembleConfig<L>, candidate: &State<N>) -> Option<PoolSample> {
        Self::splats_pool_samples(config)
            .then(|| PoolSample::of_path(&candidate.path, candidate.pdf))
            .flatten()
    }

    fn large_step_weights(&mut self) -> CombinedWeights {
        self.combined_weights()
    }

    fn weigh_pool_samples(&mut self, extra: f64) {
        self.combined = self.combined_weights().with_extra_rate(extra);
    }

    fn pooled_level_weights<S: SceneQuery + ?Sized>(
        scene: &S,
        config: &EnsembleConfig<L>,
        candidate: &State<N>,
        shares: &[f64],
        out: &mut [f64],
    ) -> bool {
        if !config.estimator.is_mixture() {
            return false;
        }
        out.iter_mut().for_each(|o| *o = 0.0);
        if candidate.pdf > 0.0 {
            let mut values = LevelValues::<L>::default();
            values.evaluate(scene, &candidate.path, &config.levels);
            mixture::pooled_weights(scene, &candidate.path, &values, &config.levels, shares, out);
        }
        true
    }
}

/// What the sweep schedule needs of an ensemble. [`Ensemble`] and
/// [`PrimaryEnsemble`] implement it
/// (through a private adapter) for paths; the tests implement it for
/// discrete toy targets, so that the schedule they check is this one.
pub trait Replicas {
    /// Levels in use, m ≥ 1.
    fn levels(&self) -> usize;
    /// A uniform number in [0, 1) from the ensemble's stream.
    fn uniform(&mut self) -> f32;
    /// One within-level Metropolis–Hastings move at level k, splatted (and
    /// counted in b) when k = 0; returns its acceptance probability.
    fn move_within(&mut self, k: usize) -> f32;
    /// [f_k(x_k), f_{k+1}(x_{k+1}), f_k(x_{k+1}), f_{k+1}(x_k)].
    fn swap_targets(&mut self, k: usize) -> [f64; 4];
    /// Level 0's expected values for an attempt to swap levels 0 and 1
    /// accepted with probability a: (1 − a)·c(x₀) + a·c(x₁).
    fn splat_swap(&mut self, a: f32);
    /// Exchanges the states of levels k and k + 1.
    fn commit_swap(&mut self, k: usize);
    /// Counts a swap attempt between levels k and k + 1.
    fn record_swap(&mut self, k: usize, accepted: bool, a: f32);
    /// Level k's within-level moves accepted so far: (all, the large
    /// steps among them).
    fn accepted_moves(&self, k: usize) -> (u64, u64);
    /// Every level's path's origin and the statistics they feed
    /// ([`lineage`]).
    fn lineage(&mut self) -> Lineage<'_>;
}

/// One sweep: `level0_moves` within-level moves at level 0 (at least one),
/// one at every other level, then swap attempts accepted by (4): one
/// uniformly chosen neighbouring pair ([`SwapSchedule::RandomPair`]), or
/// every pair (k, k + 1) with k of the sweep's `parity`
/// ([`SwapSchedule::EvenOdd`]). Every part keeps the product of the levels'
/// targets invariant, so any fixed schedule of them does. Returns the
/// level-0 steps splatted: the moves, one more when the pair (0, 1) was
/// tried.
pub fn sweep<R: Replicas + ?Sized>(
    r: &mut R,
    swaps: SwapSchedule,
    parity: usize,
    level0_moves: u32,
) -> u32 {
    let m = r.levels();
    let moves = level0_moves.max(1);
    for _ in 0..moves {
        traced_move(r, 0);
    }
    for k in 1..m {
        traced_move(r, k);
    }
    if m < 2 {
        return moves;
    }
    let swapped_level0 = match swaps {
        SwapSchedule::RandomPair => {
            let pair = ((r.uniform() * (m - 1) as f32) as usize).min(m - 2);
            attempt_swap(r, pair);
            pair == 0
        }
        SwapSchedule::EvenOdd => {
            let mut pair = parity % 2;
            while pair + 1 < m {
                attempt_swap(r, pair);
                pair += 2;
            }
            parity.is_multiple_of(2)
        }
    };
    moves + u32::from(swapped_level0)
}

/// [`sweep`] number `sweeps` (its parity picks the even/odd pairs) of an
/// ensemble with this schedule: (swap schedule, sweeps made before it,
/// level-0 moves, estimator). Returns the steps of M it makes.
pub(crate) fn counted_sweep<R: Replicas + ?Sized>(
    r: &mut R,
    (swaps, sweeps, level0_moves, estimator): (SwapSchedule, u64, u32, Estimator),
) -> u32 {
    let level0_steps = sweep(r, swaps, (sweeps % 2) as usize, level0_moves);
    estimator.steps_of_sweep(level0_steps, level0_moves)
}

/// A within-level move at level k, its path's origin kept.
fn traced_move<R: Replicas + ?Sized>(r: &mut R, k: usize) {
    let before = r.accepted_moves(k);
    r.move_within(k);
    let after = r.accepted_moves(k);
    lineage::after_move(r.lineage(), k, before, after);
}

/// One attempt to swap levels `k` and `k + 1`, accepted by (4); level 0's
/// expected values are splatted when k = 0. Returns (a, accepted).
pub fn attempt_swap<R: Replicas + ?Sized>(r: &mut R, k: usize) -> (f32, bool) {
    let [f_aa, f_bb, f_ab, f_ba] = r.swap_targets(k);
    // Eq. (4) is eq. (2) with the other level's target standing in for the
    // proposal densities.
    let a = acceptance(f_aa, f_bb, f_ab, f_ba);
    if k == 0 {
        r.splat_swap(a);
    }
    let accepted = a > 0.0 && r.uniform() < a;
    if accepted {
        r.commit_swap(k);
        lineage::after_swap(r.lineage(), k);
    }
    r.record_swap(k, accepted, a);
    (a, accepted)
}

/// An ensemble of paths in the middle of a sweep.
struct PathReplicas<'a, S: ?Sized, F: ?Sized, const N: usize, const L: usize> {
    ensemble: &'a mut Ensemble<N, L>,
    levels: usize,
    scene: &'a S,
    splat: &'a mut F,
}

impl<S: SceneQuery + ?Sized, F: Splat + ?Sized, const N: usize, const L: usize>
    PathReplicas<'_, S, F, N, L>
{
    /// A within-level move splatted by the mixture estimator: expected
    /// values (1 − a)·C(x) + a·C(x') with C of [`mixture`], at every level;
    /// every level's large steps estimate its b_k.
    fn move_within_mixture(&mut self, k: usize) -> f32 {
        let e = &mut *self.ensemble;
        let levels = self.levels;
        let config = &e.configs[k];
        let step = propose_step(
            self.scene,
            config,
            &mut e.sampler,
            &e.states[k],
            &mut e.scratch,
        );
        // A failed draw (pdf 0) or a proposal that cannot be accepted is
        // never splatted nor counted in the b_k: no need for its values.
        if step.a > 0.0 || (step.large && e.scratch.pdf > 0.0) {
            let configs = &e.configs[..levels];
            let path = &e.scratch.path;
            e.scratch_values
                .evaluate_for(e.estimator, self.scene, path, configs);
        }
        if step.large {
            if e.scratch.pdf > 0.0 {
                mixture::splat_independent(self.splat, &e.scratch_values, &e.weights);
            }
            mixture::add_large_step(
                self.scene,
                &e.scratch,
                &e.scratch_values,
                &e.configs[..levels],
                e.level0_moves,
                &mut e.level_normalization,
                &mut e.stats.normalization,
                &mut e.normalization,
            );
        }
        mixture::splat_move(
            self.splat,
            &e.values[k],
            &e.scratch_values,
            &e.weights,
            step.a,
        );
        if accept_step(
            &mut e.sampler,
            &mut e.states[k],
            &mut e.scratch,
            &mut e.stats.levels[k],
            &step,
        ) {
            core::mem::swap(&mut e.values[k], &mut e.scratch_values);
        }
        step.a
    }
}

impl<S: SceneQuery + ?Sized, F: Splat + ?Sized, const N: usize, const L: usize> Replicas
    for PathReplicas<'_, S, F, N, L>
{
    fn levels(&self) -> usize {
        self.levels
    }

    fn uniform(&mut self) -> f32 {
        self.ensemble.sampler.next_f32()
    }

    fn move_within(&mut self, k: usize) -> f32 {
        let e = &mut *self.ensemble;
        if e.estimator.is_mixture() {
            return self.move_within_mixture(k);
        }
        let weights = if e.estimator == Estimator::Combined {
            e.combined
        } else {
            CombinedWeights::NONE
        };
        let output = if k == 0 {
            Some((&mut *self.splat, &mut e.normalization, &weights))
        } else {
            None
        };
        level_step(
            self.scene,
            &e.configs[k],
            &mut e.sampler,
            &mut e.states[k],
            &mut e.scratch,
            &mut e.stats.levels[k],
            output,
        )
    }

    /// Leaves level k+1's path evaluated at level k in the scratch state,
    /// for `splat_swap`; the mixture estimator has every path's values at
    /// every level already.
    fn swap_targets(&mut self, k: usize) -> [f64; 4] {
        let e = &mut *self.ensemble;
        if e.estimator.is_mixture() {
            let (lower, upper) = (&e.values[k], &e.values[k + 1]);
            return [
                lower.targets[k],
                upper.targets[k + 1],
                upper.targets[k],
                lower.targets[k + 1],
            ];
        }
        e.scratch.path.clone_from(&e.states[k + 1].path);
        let f_k_of_upper = e
            .scratch
            .path
            .evaluate_at(self.scene, e.configs[k].relaxation);
        let mut lower = e.states[k].path.clone();
        let f_upper_of_lower = lower.evaluate_at(self.scene, e.configs[k + 1].relaxation);
        [
            e.states[k].path.target,
            e.states[k + 1].path.target,
            f_k_of_upper,
            f_upper_of_lower,
        ]
    }

    /// The mixture estimator splats no swap: a swap moves paths between
    /// levels, it draws no new sample.
    fn splat_swap(&mut self, a: f32) {
        let e = &mut *self.ensemble;
        match e.estimator {
            Estimator::Mixture | Estimator::MixtureCombined => {}
            Estimator::Level0 => {
                splat_expected(self.splat, &e.states[0].path, 1.0 - a);
                splat_expected(self.splat, &e.scratch.path, a);
            }
            Estimator::Combined => {
                // `swap_targets` evaluated level 1's path at level 0 but not
                // its generator density there, which its weight needs.
                if a > 0.0 {
                    e.scratch.pdf =
                        independent_pdf(self.scene, &e.scratch.path.vertices, &e.configs[0]);
                }
                splat_chain(self.splat, &e.combined, &e.states[0], 1.0 - a);
                splat_chain(self.splat, &e.combined, &e.scratch, a);
            }
        }
    }

    /// Each state is re-evaluated at its new level (f, f* and p), and the
    /// round-trip labels travel with the paths.
    fn commit_swap(&mut self, k: usize) {
        let e = &mut *self.ensemble;
        e.states.swap(k, k + 1);
        e.values.swap(k, k + 1);
        e.states[k].evaluate_at(self.scene, &e.configs[k]);
        e.states[k + 1].evaluate_at(self.scene, &e.configs[k + 1]);
        relabel_after_swap(&mut e.from_top, k, self.levels, &mut e.stats.round_trips);
    }

    /// An accepted swap has exchanged the two paths already; whether one
    /// of them is glossy does not depend on which level holds it.
    fn record_swap(&mut self, k: usize, accepted: bool, a: f32) {
        let e = &mut *self.ensemble;
        let glossy =
            has_glossy_vertex(&e.states[k].path) || has_glossy_vertex(&e.states[k + 1].path);
        e.stats.record_swap(k, accepted, a, glossy);
        if k == 0 {
            let now = [&e.states[0].path, &e.states[1].path];
            record_sharp_swap(&mut e.stats, self.scene, now, &e.configs, (accepted, a));
        }
    }

    fn accepted_moves(&self, k: usize) -> (u64, u64) {
        lineage::accepted(&self.ensemble.stats.levels[k])
    }

    fn lineage(&mut self) -> Lineage<'_> {
        let e = &mut *self.ensemble;
        Lineage {
            origins: &mut e.origins[..self.levels],
            counters: e.stats.lineage.counters(),
        }
    }
}

#[cfg(test)]
mod tests;

#[cfg(test)]
mod size {

    /// The README states these sizes for embedders; keep them in step.
    #[test]
    fn ensemble_and_chain_sizes() {
        let ensemble = core::mem::size_of::<super::Ensemble>();
        let chain = core::mem::size_of::<crate::mlt::MltChain>();
        let state = core::mem::size_of::<crate::mlt::State<16>>();
        std::println!(
            "Ensemble<16, 24>: {ensemble} B, MltChain<16>: {chain} B, State<16>: {state} B"
        );
        let stats = core::mem::size_of::<super::EnsembleStats>();
        // The ensemble owns its level configurations.
        let configs = core::mem::size_of::<super::LevelConfigs>();
        // The mixture estimators' caches: every state's (and the
        // proposal's) values and densities at every level, the levels' b_k
        // and the weights' coefficients.
        let values = 25 * core::mem::size_of::<super::LevelValues<24>>();
        let estimates = 24 * core::mem::size_of::<crate::mh::NormalizationEstimate>()
            + core::mem::size_of::<super::MixtureWeights<24>>();
        std::println!(
            "of which the mixture estimator's caches: {} B",
            values + estimates
        );
        assert!(
            ensemble <= 25 * state + stats + configs + values + estimates + 256,
            "{ensemble}"
        );
        assert!(chain <= 2 * state + 256, "{chain}");
        // A primary-space level adds its stored numbers (value, proposal,
        // and iteration of each: 16 B per number) to a path-space level.
        let primary = core::mem::size_of::<super::PrimaryEnsemble>();
        const D: usize = super::PRIMARY_DIMENSION;
        let numbers = core::mem::size_of::<crate::pssmlt::PrimarySamples<D>>();
        std::println!("PrimaryEnsemble<16, 24, {D}>: {primary} B, a level's numbers {numbers} B");
        assert!(numbers <= 16 * D + 64, "{numbers}");
        assert!(
            primary
                <= 24 * (state + numbers)
                    + 3 * state
                    + 3 * 4 * D
                    + stats
                    + configs
                    + values
                    + estimates
                    + 256,
            "{primary}"
        );
    }
}
