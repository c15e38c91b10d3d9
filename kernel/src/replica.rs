//! Replica exchange over relaxed glossiness levels: the paper's method
//! (docs/method.md §2–§6).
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

use crate::chain::{Chain, ChainStats};
use crate::error::Error;
use crate::material::Relaxation;
use crate::mh::{NormalizationEstimate, ProposalStats, Splat, acceptance};
use crate::mlt::DEFAULT_MAX_SEGMENTS;
use crate::mlt::{
    MltConfig, MltStats, State, bootstrap_state, level_step, max_angle_for_glossiness,
    splat_expected,
};
use crate::path::measurement_contribution;
use crate::sampler::{PcgSampler, Sampler};
use crate::scene::SceneQuery;

/// Default capacity of the ladder: n_M up to 2^24 ≈ 1.7·10⁷ fits.
pub const DEFAULT_MAX_LEVELS: usize = 24;

/// The glossiness ladder of docs/method.md §4.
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
                MltConfig {
                    relaxation: Relaxation::with_glossiness_scale(n / n_max),
                    max_angle: max_angle_for_glossiness(Some(n)),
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

impl<const L: usize> ChainStats for EnsembleStats<L> {
    fn merge(&mut self, other: &Self) {
        for k in 0..L {
            self.levels[k].merge(&other.levels[k]);
            self.swaps[k].merge(&other.swaps[k]);
        }
        self.round_trips += other.round_trips;
    }
}

/// The level configurations of an ensemble, level 0 first.
pub type LevelConfigs<const L: usize = DEFAULT_MAX_LEVELS> = heapless::Vec<MltConfig, L>;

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
    /// `states[k]` is level k's state, evaluated at level k.
    states: heapless::Vec<State<N>, L>,
    /// Per level: whether the path now there last visited the top level
    /// (it travels with the path through swaps).
    from_top: [bool; L],
    scratch: State<N>,
    sampler: PcgSampler,
    normalization: NormalizationEstimate,
    stats: EnsembleStats<L>,
}

impl<const N: usize, const L: usize> Ensemble<N, L> {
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
            states: heapless::Vec::new(),
            from_top: [false; L],
            scratch: State::default(),
            sampler,
            normalization: NormalizationEstimate::default(),
            stats: EnsembleStats::default(),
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
        self.states.clear();
        self.from_top = [false; L];
        self.stats = EnsembleStats::default();
        self.normalization = NormalizationEstimate::default();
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
                Ok(est) if k == 0 => self.normalization = est,
                Ok(_) => {}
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

    /// The states, level 0 first, each evaluated at its level.
    pub fn states(&self) -> &[State<N>] {
        &self.states
    }

    /// Direct access to the states, for tests and fuzzing. A state put here
    /// must be evaluated at its level ([`State::evaluate_at`]) and have
    /// f* > 0, or the ensemble's invariants (docs/method.md §7) no longer
    /// hold.
    pub fn states_mut(&mut self) -> &mut [State<N>] {
        &mut self.states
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
    type Config = LevelConfigs<L>;
    type Stats = EnsembleStats<L>;

    /// Starts every level (see [`Ensemble::bootstrap_in_place`]) with
    /// `candidates` paths at level 0 and a sixteenth of them, at least 64,
    /// at every other level.
    fn bootstrap<S: SceneQuery + ?Sized>(
        scene: &S,
        configs: &LevelConfigs<L>,
        seed: u64,
        stream: u64,
        candidates: u32,
    ) -> Result<Self, Error> {
        Self::bootstrap_with(
            scene,
            configs,
            seed,
            stream,
            candidates,
            (candidates / 16).max(64),
        )
    }

    /// One sweep (see the module docs). Returns the number of level-0
    /// steps splatted (1 or 2).
    fn step<S: SceneQuery + ?Sized, F: Splat + ?Sized>(&mut self, scene: &S, splat: &mut F) -> u32 {
        sweep(&mut self.replicas(scene, splat))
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

    type Candidate = State<N>;

    /// An independent path of level 0's generator.
    fn draw_candidate<S: SceneQuery + ?Sized>(
        scene: &S,
        configs: &LevelConfigs<L>,
        sampler: &mut PcgSampler,
        out: &mut State<N>,
    ) -> f64 {
        match configs.first() {
            Some(level0) => crate::mlt::draw_independent(scene, level0, sampler, out),
            None => 0.0,
        }
    }

    fn start_levels(configs: &LevelConfigs<L>) -> usize {
        configs.len()
    }

    /// f*_k(y) / p_0(y): the candidate was drawn by level 0's generator, so
    /// resampling with these weights approaches level k's target π_k.
    fn start_weight<S: SceneQuery + ?Sized>(
        scene: &S,
        configs: &LevelConfigs<L>,
        level: usize,
        candidate: &State<N>,
        weight: f64,
    ) -> f64 {
        if level == 0 {
            return weight;
        }
        let (Some(config), true) = (configs.get(level), candidate.pdf > 0.0) else {
            return 0.0;
        };
        let target =
            measurement_contribution(scene, &candidate.path.vertices, config.relaxation, false)
                .map_or(0.0, |e| e.target);
        let w = target / candidate.pdf;
        if w.is_finite() { w } else { 0.0 }
    }

    /// Level k starts at `starts[k]`, re-evaluated at level k; fails when a
    /// start carries no light at its level or a level has no start.
    fn start_from<S: SceneQuery + ?Sized>(
        scene: &S,
        configs: &LevelConfigs<L>,
        seed: u64,
        stream: u64,
        starts: &[State<N>],
    ) -> Result<Self, Error> {
        let mut e = Ensemble::new(seed, stream);
        for (config, start) in configs.iter().zip(starts) {
            let mut state = start.clone();
            let f = state.evaluate_at(scene, config);
            if !(f > 0.0 && f.is_finite() && state.pdf > 0.0)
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
}

/// What the sweep schedule needs of an ensemble. [`Ensemble`] implements it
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
}

/// One sweep of the schedule: a within-level move per level from 0 up, then
/// one swap attempt between a uniformly chosen neighbouring pair, accepted by
/// (4). Returns the level-0 steps splatted: 2 when the pair was (0, 1).
pub fn sweep<R: Replicas + ?Sized>(r: &mut R) -> u32 {
    let m = r.levels();
    for k in 0..m {
        r.move_within(k);
    }
    if m < 2 {
        return 1;
    }
    let pair = ((r.uniform() * (m - 1) as f32) as usize).min(m - 2);
    attempt_swap(r, pair);
    if pair == 0 { 2 } else { 1 }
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
        let output = if k == 0 {
            Some((&mut *self.splat, &mut e.normalization))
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
    /// for `splat_swap`.
    fn swap_targets(&mut self, k: usize) -> [f64; 4] {
        let e = &mut *self.ensemble;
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

    fn splat_swap(&mut self, a: f32) {
        let e = &*self.ensemble;
        splat_expected(self.splat, &e.states[0].path, 1.0 - a);
        splat_expected(self.splat, &e.scratch.path, a);
    }

    /// Each state is re-evaluated at its new level (f, f* and p), and the
    /// round-trip labels travel with the paths.
    fn commit_swap(&mut self, k: usize) {
        let e = &mut *self.ensemble;
        e.states.swap(k, k + 1);
        e.states[k].evaluate_at(self.scene, &e.configs[k]);
        e.states[k + 1].evaluate_at(self.scene, &e.configs[k + 1]);
        e.from_top.swap(k, k + 1);
        let top = self.levels - 1;
        if k + 1 == top {
            e.from_top[top] = true;
        }
        if k == 0 && e.from_top[0] {
            e.stats.round_trips += 1;
            e.from_top[0] = false;
        }
    }

    fn record_swap(&mut self, k: usize, accepted: bool, a: f32) {
        let s = &mut self.ensemble.stats.swaps[k];
        s.proposed += 1;
        s.accepted += accepted as u64;
        s.rejected_zero += (a == 0.0) as u64;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f32, b: f32) -> bool {
        (a - b).abs() <= 1e-5 * b.abs()
    }

    #[test]
    fn ladder_numbers_are_the_papers() {
        let n = |m: f32| Ladder::<24>::paper(Some(m)).glossiness.to_vec_f32();
        assert_eq!(n(2.0), [2.0]);
        assert_eq!(n(5.0), [5.0, 2.0]);
        let l500 = n(500.0);
        assert_eq!(l500.len(), 9); // round(log₂ 500 = 8.97)
        for (k, v) in l500.iter().enumerate() {
            assert!(
                close(*v, 2.0 * 250f32.powf((8 - k) as f32 / 8.0)),
                "{k}: {v}"
            );
        }
        assert!(close(l500[0], 500.0) && close(l500[4], 31.622_776) && close(l500[8], 2.0));
        let l1000 = n(1000.0);
        assert_eq!(l1000.len(), 10); // round(9.97)
        assert!(close(l1000[0], 1000.0) && close(l1000[9], 2.0));
        assert!(close(l1000[1], 2.0 * 500f32.powf(8.0 / 9.0)));
        let l1e6 = n(1e6);
        assert_eq!(l1e6.len(), 20); // round(19.93)
        assert!(close(l1e6[0], 1e6) && close(l1e6[19], 2.0));
        // Below 2 and without glossy material: one level.
        assert_eq!(n(1.0).len(), 1);
        assert_eq!(Ladder::<24>::paper(None).levels(), 1);
        // Level configs: scale n_k / n_M and angle 2√(ln 2)/n_k.
        let base = MltConfig::for_scene(Some(1000.0));
        let ladder = Ladder::<24>::paper(Some(1000.0));
        let top = ladder.level_config(9, &base);
        assert!(close(top.relaxation.glossiness_scale(), 2.0 / 1000.0));
        assert!(close(
            top.max_angle,
            2.0 * core::f32::consts::LN_2.sqrt() / 2.0
        ));
        assert!(close(ladder.level_config(0, &base).max_angle, 1.665_109e-3));
        // An explicit count spaces geometrically between n_M and 2.
        let four = Ladder::<24>::with_levels(Some(16.0), 4)
            .glossiness
            .to_vec_f32();
        assert!(
            four.iter()
                .zip([16.0, 8.0, 4.0, 2.0])
                .all(|(a, b)| close(*a, b)),
            "{four:?}"
        );
    }

    trait ToVec {
        fn to_vec_f32(&self) -> std::vec::Vec<f32>;
    }
    impl<const L: usize> ToVec for heapless::Vec<f32, L> {
        fn to_vec_f32(&self) -> std::vec::Vec<f32> {
            self.iter().copied().collect()
        }
    }

    #[test]
    fn swap_acceptance_is_a_probability_across_30_orders() {
        // Eq. (4) through the one acceptance: (f_a(X_a), f_b(X_b), f_a(X_b), f_b(X_a)).
        swap_acceptance_checks();
    }

    fn swap_acceptance_checks() {
        assert_eq!(acceptance(1e30, 1e-30, 1e-30, 1e30), 1.0);
        assert_eq!(acceptance(1e-30, 1e30, 1e30, 1e-30), 1.0);
        let tiny = acceptance(1e30, 1e30, 1e-30, 1e-30);
        assert!((0.0..=1.0).contains(&tiny));
        assert_eq!(acceptance(1.0, 1.0, 0.0, 1.0), 0.0);
        assert_eq!(acceptance(1.0, 1.0, f64::NAN, 1.0), 0.0);
        assert_eq!(acceptance(1.0, 1.0, f64::INFINITY, 1.0), 0.0);
        // Targets past f32's range (near-mirror paths) and 600 orders apart.
        assert!(close(acceptance(1e300, 1e-300, 5e299, 1e-300), 0.5));
        assert_eq!(acceptance(1e300, 1e-300, 1e-300, 1e300), 1.0);
        assert_eq!(
            acceptance(f64::MAX, f64::MAX, f64::MIN_POSITIVE, f64::MIN_POSITIVE),
            0.0
        );
        // 600 orders of magnitude between the cross ratios, 1 overall.
        assert_eq!(acceptance(1e-300, 1e300, 1e300, 1e-300), 1.0);
        assert!(close(
            acceptance(1e-300, 1e300, 1e300, 1e-300 / 3.0),
            1.0 / 3.0
        ));
        assert!(close(acceptance(2.0, 3.0, 1.0, 1.5), 0.25));
    }

    /// A discrete toy ensemble: states 0..K, f_k = f_0^β_k, within-level
    /// moves are Metropolis with a symmetric proposal (a neighbour ±1 on a
    /// ring, or a uniform state); "splats" are expected-value counts.
    struct Toy {
        states: std::vec::Vec<usize>,
        betas: std::vec::Vec<f64>,
        f0: std::vec::Vec<f64>,
        rng: PcgSampler,
        splats: std::vec::Vec<f64>,
        swaps: bool,
    }

    impl Toy {
        fn f(&self, level: usize, state: usize) -> f64 {
            self.f0[state].powf(self.betas[level])
        }
    }

    impl Replicas for Toy {
        fn levels(&self) -> usize {
            if self.swaps { self.states.len() } else { 1 }
        }
        fn uniform(&mut self) -> f32 {
            self.rng.next_f32()
        }
        fn move_within(&mut self, k: usize) -> f32 {
            let n = self.f0.len();
            let x = self.states[k];
            let y = if self.uniform() < 0.3 {
                ((self.uniform() * n as f32) as usize).min(n - 1)
            } else if self.uniform() < 0.5 {
                (x + 1) % n
            } else {
                (x + n - 1) % n
            };
            let a = crate::mh::acceptance(self.f(k, x), 1.0, self.f(k, y), 1.0);
            if k == 0 {
                self.splats[x] += (1.0 - a) as f64;
                self.splats[y] += a as f64;
            }
            if self.uniform() < a {
                self.states[k] = y;
            }
            a
        }
        fn swap_targets(&mut self, k: usize) -> [f64; 4] {
            let (x, y) = (self.states[k], self.states[k + 1]);
            [
                self.f(k, x),
                self.f(k + 1, y),
                self.f(k, y),
                self.f(k + 1, x),
            ]
        }
        fn splat_swap(&mut self, a: f32) {
            let (x, y) = (self.states[0], self.states[1]);
            self.splats[x] += (1.0 - a) as f64;
            self.splats[y] += a as f64;
        }
        fn commit_swap(&mut self, k: usize) {
            self.states.swap(k, k + 1);
        }
        fn record_swap(&mut self, _k: usize, _accepted: bool, a: f32) {
            assert!((0.0..=1.0).contains(&a));
        }
    }

    /// The schedule keeps level 0's marginal at f_0: the histogram of level
    /// 0's state, thinned to every 10th sweep (the toy decorrelates in a
    /// few sweeps), passes a χ² test (7 degrees of freedom, critical value
    /// 24.3 at p = 10⁻³), with and without swaps; the expected-value splats
    /// agree with f_0 within 4 standard errors from batch means.
    #[test]
    fn toy_ensemble_samples_level_zero_exactly() {
        let f0 = std::vec![1.0, 2.0, 8.0, 3.0, 1.0, 0.5, 6.0, 2.0];
        let total: f64 = f0.iter().sum();
        for swaps in [true, false] {
            let mut toy = Toy {
                states: std::vec![0, 3, 5, 7],
                betas: std::vec![1.0, 0.6, 0.3, 0.1],
                f0: f0.clone(),
                rng: PcgSampler::new(9, swaps as u64),
                splats: std::vec![0.0; 8],
                swaps,
            };
            let mut hist = [0u64; 8];
            let batches = 20;
            let mut batch_means = std::vec::Vec::new();
            let (mut steps, mut samples) = (0u64, 0u64);
            for batch in 0..batches {
                toy.splats.iter_mut().for_each(|s| *s = 0.0);
                let mut batch_steps = 0u64;
                for i in 0..20_000u64 {
                    let n = sweep(&mut toy) as u64;
                    batch_steps += n;
                    if i % 10 == 0 && batch > 0 {
                        hist[toy.states[0]] += 1;
                        samples += 1;
                    }
                }
                steps += batch_steps;
                batch_means.push(
                    toy.splats
                        .iter()
                        .map(|s| s / batch_steps as f64)
                        .collect::<std::vec::Vec<_>>(),
                );
            }
            let chi2: f64 = (0..8)
                .map(|i| {
                    let e = samples as f64 * f0[i] / total;
                    (hist[i] as f64 - e).powi(2) / e
                })
                .sum();
            assert!(
                chi2 < 24.3,
                "swaps {swaps}: χ² = {chi2}, histogram {hist:?}"
            );
            for i in 0..8 {
                let xs: std::vec::Vec<f64> = batch_means.iter().map(|m| m[i]).collect();
                let mean = xs.iter().sum::<f64>() / batches as f64;
                let se = (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>()
                    / (batches as f64 - 1.0)
                    / batches as f64)
                    .sqrt();
                let expected = f0[i] / total;
                assert!(
                    (mean - expected).abs() < 4.0 * se,
                    "swaps {swaps}: state {i}: {mean} vs {expected} ± {se}"
                );
            }
            assert!(steps > 0);
        }
    }
}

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
        assert!(ensemble <= 25 * state + stats + 256, "{ensemble}");
        assert!(chain <= 2 * state + 256, "{chain}");
    }
}
