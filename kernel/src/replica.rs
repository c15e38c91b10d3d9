//! Replica exchange over relaxed glossiness levels: the paper's method
//! (METHOD.md §2–§6).
//!
//! An [`Ensemble`] holds one path-space Metropolis state per level. Level k
//! evaluates every material at glossiness scale n_k / n_M; its chain moves
//! with the proposals of [`crate::mlt`] at its own largest perturbation
//! angle; neighbouring levels swap states with acceptance (4). Only level 0,
//! the real scene, is splatted.
//!
//! A *sweep* is one within-level move per level, from level 0 up, followed by
//! one swap attempt between a uniformly chosen neighbouring pair. Level 0 is
//! splatted after its own move and after a swap attempt that involves it
//! (the attempt brings level 1's path into level 0 with probability a), so a
//! sweep makes one or two level-0 steps; the image is N_pixels · b / M ·
//! Σ splats with M the number of level-0 steps.

use crate::mh::{NormalizationEstimate, ProposalStats, Splat};
use crate::mlt::DEFAULT_MAX_SEGMENTS;
use crate::mlt::{
    BootstrapError, MltConfig, MltStats, State, bootstrap_state, level_step,
    max_angle_for_glossiness, splat_expected,
};
use crate::sampler::{PcgSampler, Sampler};
use crate::scene::SceneQuery;

/// Default capacity of the ladder: n_M up to 2^24 ≈ 1.7·10⁷ fits.
pub const DEFAULT_MAX_LEVELS: usize = 24;

/// The glossiness ladder of METHOD.md §4.
#[derive(Clone, Debug, PartialEq)]
pub struct Ladder<const L: usize = DEFAULT_MAX_LEVELS> {
    /// n_M, the scene's largest glossiness (`None`: no glossy material).
    pub max_glossiness: Option<f32>,
    /// n_k per level, level 0 first (n_0 = n_M).
    pub glossiness: heapless::Vec<f32, L>,
}

impl<const L: usize> Ladder<L> {
    /// The paper's ladder: m = round(log₂ n_M), at least 1 (and 1 for a
    /// scene without glossy material), n_k = 2 (n_M/2)^((m−1−k)/(m−1)).
    /// Levels beyond the capacity L are cut (the top levels, which are the
    /// least glossy, go first).
    pub fn paper(max_glossiness: Option<f32>) -> Self {
        let m = match max_glossiness {
            Some(n) if n > 0.0 && n.is_finite() => libm::roundf(libm::log2f(n)).max(1.0) as usize,
            _ => 1,
        };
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
        }
    }

    pub fn levels(&self) -> usize {
        self.glossiness.len()
    }

    /// The chain configuration of level k: glossiness scale n_k / n_M and
    /// largest perturbation angle 2√(ln 2)/n_k; `base` gives the rest.
    pub fn level_config(&self, k: usize, base: &MltConfig) -> MltConfig {
        match self.max_glossiness {
            Some(n_max) if n_max > 0.0 && n_max.is_finite() => {
                let n = self.glossiness[k];
                MltConfig {
                    glossiness_scale: n / n_max,
                    max_angle: max_angle_for_glossiness(Some(n)),
                    ..*base
                }
            }
            _ => MltConfig {
                glossiness_scale: 1.0,
                ..*base
            },
        }
    }
}

/// Statistics of an ensemble: per level, per neighbouring pair, and round
/// trips (paths that entered the top level and later reached level 0).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EnsembleStats<const L: usize = DEFAULT_MAX_LEVELS> {
    pub levels: [MltStats; L],
    /// `swaps[k]`: swaps proposed and accepted between levels k and k + 1.
    pub swaps: [ProposalStats; L],
    /// Paths that reached level 0 after last visiting the top level.
    pub round_trips: u64,
}

impl<const L: usize> Default for EnsembleStats<L> {
    fn default() -> Self {
        EnsembleStats {
            levels: [MltStats::default(); L],
            swaps: [ProposalStats::default(); L],
            round_trips: 0,
        }
    }
}

impl<const L: usize> EnsembleStats<L> {
    pub fn merge(&mut self, other: &Self) {
        for k in 0..L {
            self.levels[k].merge(&other.levels[k]);
            self.swaps[k].merge(&other.swaps[k]);
        }
        self.round_trips += other.round_trips;
    }
}

/// One replica-exchange ensemble: a state per level, a scratch state, one
/// random stream. Its size is about (L + 1) · N · 72 bytes plus the
/// statistics (see `core::mem::size_of`; the README states it for the
/// default capacities).
#[derive(Clone, Debug)]
pub struct Ensemble<const N: usize = DEFAULT_MAX_SEGMENTS, const L: usize = DEFAULT_MAX_LEVELS> {
    /// `states[k]` is level k's state, evaluated at level k.
    pub states: heapless::Vec<State<N>, L>,
    /// Per level: whether the path now there last visited the top level
    /// (it travels with the path through swaps).
    from_top: [bool; L],
    scratch: State<N>,
    pub sampler: PcgSampler,
    pub stats: EnsembleStats<L>,
}

impl<const N: usize, const L: usize> Ensemble<N, L> {
    /// Starts every level without start-up bias: level k is resampled from
    /// its own bootstrap pool (`candidates` paths drawn at level k, weights
    /// f*_k/p_k). Level 0 draws first, from the same stream as a
    /// [`crate::mlt::MltChain`] would, so that a one-level ensemble is that
    /// chain. Returns level 0's estimate of b.
    pub fn bootstrap<S: SceneQuery + ?Sized>(
        scene: &S,
        configs: &[MltConfig],
        seed: u64,
        stream: u64,
        candidates: u32,
    ) -> Result<(Self, NormalizationEstimate), BootstrapError> {
        let mut e = Ensemble {
            states: heapless::Vec::new(),
            from_top: [false; L],
            scratch: State::default(),
            sampler: PcgSampler::new(seed, stream),
            stats: EnsembleStats::default(),
        };
        let mut b = NormalizationEstimate::default();
        for (k, config) in configs.iter().take(L).enumerate() {
            let mut state = State::default();
            let est = bootstrap_state(
                scene,
                config,
                &mut e.sampler,
                candidates,
                &mut state,
                &mut e.scratch,
            )?;
            if k == 0 {
                b = est;
            }
            if e.states.push(state).is_err() {
                break;
            }
        }
        let top = e.states.len().saturating_sub(1);
        e.from_top[top] = e.states.len() > 1;
        Ok((e, b))
    }

    pub fn levels(&self) -> usize {
        self.states.len()
    }

    /// Adds `n` independent samples of level 0's f*/p to `b` (as
    /// [`crate::mlt::MltChain::refine_normalization`]).
    pub fn refine_normalization<S: SceneQuery + ?Sized>(
        &mut self,
        scene: &S,
        level0: &MltConfig,
        n: u32,
        b: &mut NormalizationEstimate,
    ) {
        for _ in 0..n {
            b.add(crate::mlt::draw_independent(
                scene,
                level0,
                &mut self.sampler,
                &mut self.scratch,
            ));
        }
    }

    /// One sweep (see the module docs). `configs[k]` is level k's. Returns
    /// the number of level-0 steps splatted (1 or 2).
    pub fn sweep<S: SceneQuery + ?Sized, F: Splat>(
        &mut self,
        scene: &S,
        configs: &[MltConfig],
        splat: &mut F,
        b: &mut NormalizationEstimate,
    ) -> u32 {
        let m = self.states.len().min(configs.len());
        for (k, config) in configs.iter().enumerate().take(m) {
            let output = if k == 0 {
                Some((&mut *splat, &mut *b))
            } else {
                None
            };
            level_step(
                scene,
                config,
                &mut self.sampler,
                &mut self.states[k],
                &mut self.scratch,
                &mut self.stats.levels[k],
                output,
            );
        }
        if m < 2 {
            return 1;
        }
        let pair = ((self.sampler.next_f32() * (m - 1) as f32) as usize).min(m - 2);
        let a = self.try_swap(scene, configs, pair);
        if pair == 0 {
            // Level 0 after the swap attempt: its old path with 1 − a, level
            // 1's path (evaluated at level 0, in the scratch) with a.
            splat_expected(splat, &self.states[0].path, 1.0 - a);
            splat_expected(splat, &self.scratch.path, a);
        }
        let accepted = a > 0.0 && self.sampler.next_f32() < a;
        if accepted {
            self.commit_swap(scene, configs, pair);
        }
        self.stats.swaps[pair].proposed += 1;
        self.stats.swaps[pair].accepted += accepted as u64;
        self.stats.swaps[pair].rejected_zero += (a == 0.0) as u64;
        if pair == 0 { 2 } else { 1 }
    }

    /// Acceptance (4) of swapping levels `k` and `k + 1`. Leaves level k+1's
    /// path evaluated at level k in the scratch state.
    fn try_swap<S: SceneQuery + ?Sized>(
        &mut self,
        scene: &S,
        configs: &[MltConfig],
        k: usize,
    ) -> f32 {
        self.scratch.clone_from(&self.states[k + 1]);
        let f_k_of_upper = self.scratch.evaluate_at(scene, &configs[k]);
        let mut lower_at_upper = self.states[k].path.clone();
        let f_upper_of_lower = lower_at_upper.evaluate_at(scene, configs[k + 1].glossiness_scale);
        let f_k = self.states[k].path.target;
        let f_upper = self.states[k + 1].path.target;
        swap_acceptance(f_k, f_upper, f_k_of_upper, f_upper_of_lower)
    }

    /// Exchanges the states of levels k and k + 1, each re-evaluated at its
    /// new level, and carries the round-trip labels along.
    fn commit_swap<S: SceneQuery + ?Sized>(&mut self, scene: &S, configs: &[MltConfig], k: usize) {
        self.states.swap(k, k + 1);
        self.states[k].evaluate_at(scene, &configs[k]);
        self.states[k + 1].evaluate_at(scene, &configs[k + 1]);
        self.from_top.swap(k, k + 1);
        let top = self.states.len() - 1;
        if k + 1 == top {
            self.from_top[top] = true;
        }
        if k == 0 && self.from_top[0] {
            self.stats.round_trips += 1;
            self.from_top[0] = false;
        }
    }
}

/// Acceptance (4): min(1, f_a(X_b) f_b(X_a) / (f_a(X_a) f_b(X_b))), in f64
/// so that targets 10³⁰ apart neither overflow nor underflow; always in
/// [0, 1], 0 when a cross-evaluation is 0 or not finite.
pub fn swap_acceptance(f_a_of_a: f32, f_b_of_b: f32, f_a_of_b: f32, f_b_of_a: f32) -> f32 {
    let valid = |x: f32| x.is_finite() && x > 0.0;
    if !(valid(f_a_of_b) && valid(f_b_of_a)) {
        return 0.0;
    }
    if !(valid(f_a_of_a) && valid(f_b_of_b)) {
        return 1.0;
    }
    let r = (f_a_of_b as f64 / f_a_of_a as f64) * (f_b_of_a as f64 / f_b_of_b as f64);
    r.min(1.0) as f32
}
