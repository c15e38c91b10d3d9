//! Warm-ups that only decide the replica ladder: `--levels feedback`
//! (docs/method.md §8, "Ladder and swap schedule") and `--levels bright`
//! ([`bright_ladder`]; §8, "Where the ladder breaks").
//!
//! A fixed number of ensembles run a fixed number of sweeps on the paper's
//! ladder; their swap attempts where a path has a glossy vertex give each
//! pair's acceptance, from which `tempera_kernel::feedback::place` respaces
//! the ladder. Nothing of the warm-up reaches the render: no splat, no
//! sample of b, no step of M; the render bootstraps afresh on the new
//! ladder, so its chains are as unbiased as on any fixed ladder.
//!
//! The warm-up starts its ensembles from a bootstrap pool of its own
//! (the render's pool draws at the new ladder's levels, not known yet),
//! drawn from a seed derived from the render's, so that none of its streams
//! is one the render draws from. Its size depends on neither the budget,
//! the threads nor the shard: every shard of a render computes the same
//! ladder, and a run under a time budget the same ladder as under a
//! per-pixel one. Its wall time is part of a time budget, as the
//! bootstrap's is.

use super::bootstrap::parallel_chunks;
use super::pool::{PoolLimits, build_pool};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use tempera_kernel::{
    Chain, ChainStats, Ensemble, EnsembleConfig, EnsembleStats, Estimator, GlossySwapStats,
    Independent, Ladder, MltConfig, NoSplat, NormalizationEstimate, ProposalStats, SceneQuery,
    SwapSchedule,
};

/// Warm-up ensembles (at most one thread each) …
pub const WARMUP_ENSEMBLES: usize = 16;
/// … sweeps each: with even/odd swaps, 16 × 2048 sweeps try every pair
/// of `paper`'s 10 levels 16 384 times, about 0.2 s on two threads there.
/// At twice this, two seeds' ladders differed by under 10% in any n_k.
pub const WARMUP_SWEEPS: u64 = 2048;
/// The warm-up's pool draws at least this many candidates at level 0 (a
/// sixteenth at the others) and grows until every level has a start, up to
/// `WARMUP_POOL_MAX`: only start states are wanted of it, not b. One
/// small pool per ensemble found no start at some relaxed level for 13 of
/// 16 ensembles on `reflector-room`.
const WARMUP_POOL_MIN: u64 = 1 << 16;
const WARMUP_POOL_MAX: u64 = 1 << 21;
/// The warm-up's seed is the render's with these bits flipped.
const WARMUP_SEED: u64 = 0x5741_524d_5550_4c44;
/// A stop request is looked at every this many sweeps.
const STOP_CHECK: u64 = 256;

/// What the warm-up measured and chose, for the render's statistics.
#[derive(Clone, Debug, PartialEq)]
pub struct LadderFeedback {
    /// The glossy swap acceptance aimed at.
    pub target: f64,
    /// Sweeps made over all warm-up ensembles.
    pub sweeps: u64,
    /// Warm-up ensembles that started (one finding no light-carrying path
    /// among its candidates measures nothing).
    pub ensembles: usize,
    /// The ladder measured on (the paper's), level 0 first.
    pub measured_on: Vec<f32>,
    /// Per pair of `measured_on`: all swap attempts, and those where a path
    /// has a glossy vertex.
    pub swaps: Vec<ProposalStats>,
    pub glossy_swaps: Vec<GlossySwapStats>,
    /// The ladder chosen, level 0 first.
    pub chosen: Vec<f32>,
    /// The model's glossy swap acceptance for every pair of `chosen` (NaN
    /// when nothing was measured and the paper's ladder is kept).
    pub predicted_rate: f64,
    /// Wall time of the warm-up.
    pub elapsed: Duration,
}

/// What both warm-ups are given: the render's scene, its largest
/// glossiness n_M, level 0's chain configuration and angle (the other
/// levels' follow from them as for the render), its seed and threads, and
/// the stop request that ends a warm-up early with what it measured.
pub struct WarmupInputs<'a, S: ?Sized> {
    pub scene: &'a S,
    pub max_glossiness: Option<f32>,
    pub base: &'a MltConfig,
    pub level0_max_angle: Option<f32>,
    pub seed: u64,
    pub threads: usize,
    pub stop: &'a AtomicBool,
}

impl<S: ?Sized> WarmupInputs<'_, S> {
    /// The paper's ladder for n_M, and its levels' chain configurations.
    fn paper(&self) -> (Ladder, tempera_kernel::LevelConfigs) {
        let paper: Ladder = Ladder::paper(self.max_glossiness);
        let levels = paper.level_configs(self.base, self.level0_max_angle);
        (paper, levels)
    }
}

/// Runs the warm-up on the paper's ladder and returns the ladder placed by
/// feedback towards `target`. A scene whose paper ladder has one level
/// keeps it without a warm-up.
pub fn feedback_ladder<S: SceneQuery + Sync + ?Sized>(
    inputs: &WarmupInputs<'_, S>,
    target: f64,
) -> (Ladder, LadderFeedback) {
    let WarmupInputs {
        scene,
        seed,
        threads,
        stop,
        ..
    } = *inputs;
    let started = Instant::now();
    let (paper, levels) = inputs.paper();
    let pairs = paper.levels() - 1;
    let mut stats = EnsembleStats::default();
    let mut sweeps = 0;
    let mut ensembles = 0;
    if pairs > 0 {
        // Even/odd swaps try half the pairs every sweep instead of one;
        // a pair's acceptance does not depend on the schedule that tries it.
        let config = EnsembleConfig {
            levels,
            swaps: SwapSchedule::EvenOdd,
            estimator: Estimator::Level0,
            // Swap rates do not depend on how often level 0 moves.
            level0_moves: 1,
            // The warm-up's ensemble lives in path space.
            path_moves: 0.0,
            independent: Independent::LargeSteps,
            chain_weight: 1.0,
        };
        let threads = threads.clamp(1, WARMUP_ENSEMBLES);
        let seed = seed ^ WARMUP_SEED;
        // No deadline: the pool is then the same on any number of threads.
        let limits = PoolLimits {
            fixed: None,
            min: WARMUP_POOL_MIN,
            max: WARMUP_POOL_MAX,
            target_relative_error: f64::INFINITY,
            deadline: None,
            starts: true,
            samples: false,
        };
        let pool = build_pool::<S, Ensemble>(
            scene,
            &config,
            seed,
            WARMUP_ENSEMBLES,
            threads,
            limits,
            stop,
            &|_| {},
        );
        let mut starts: Vec<(u64, Vec<_>)> = (pool.into_iter())
            .flat_map(|p| p.starts.into_iter().enumerate())
            .map(|(i, s)| (i as u64, s))
            .collect();
        let runs = parallel_chunks(&mut starts, threads, |(i, s)| {
            let mut e = <Ensemble as Chain>::start_from(scene, &config, seed, *i, s).ok()?;
            let mut made = 0;
            while made < WARMUP_SWEEPS && !stop.load(Ordering::Relaxed) {
                for _ in 0..STOP_CHECK.min(WARMUP_SWEEPS - made) {
                    e.step(scene, &mut NoSplat);
                    made += 1;
                }
            }
            Some((made, *e.stats()))
        });
        // In stream order, so the sums are the same on any thread count.
        for (made, s) in runs.into_iter().flatten() {
            sweeps += made;
            ensembles += 1;
            stats.merge(&s);
        }
    }
    let rates: Vec<f64> = stats.glossy_swaps[..pairs]
        .iter()
        .map(GlossySwapStats::rate)
        .collect();
    let (ladder, predicted_rate) = paper.placed_by_feedback(&rates, target);
    let feedback = LadderFeedback {
        target,
        sweeps,
        ensembles,
        measured_on: paper.glossiness.to_vec(),
        swaps: stats.swaps[..pairs].to_vec(),
        glossy_swaps: stats.glossy_swaps[..pairs].to_vec(),
        chosen: ladder.glossiness.to_vec(),
        predicted_rate,
        elapsed: started.elapsed(),
    };
    (ladder, feedback)
}

/// The light probe's seed is the render's with these bits flipped (not
/// the feedback warm-up's: a render may run both).
const PROBE_SEED: u64 = 0x4252_4947_4854_4c44;
/// The probe grows until b_0's relative standard error is at most this:
/// the cut compares b_k with a share of b_0 (a half by default), and the
/// levels it cuts on `light-duct` (n ≤ 8) sit at a sixteenth of it or less.
const PROBE_RELATIVE_ERROR: f64 = 0.1;
/// The probe draws at least [`WARMUP_POOL_MIN`] and at most this many
/// candidates at level 0 (a sixteenth of them at every other level): 0.8
/// and 1.1 s on two threads where b converges slowest (`paper-small-light`,
/// `sphere-caustics`), whose standard errors then say how far to trust it.
const PROBE_POOL_MAX: u64 = 1 << 18;

/// What the light probe measured and chose, for the render's statistics.
#[derive(Clone, Debug, PartialEq)]
pub struct LadderCut {
    /// A level with b_k below this share of b_0 is dark.
    pub share: f64,
    /// The ladder measured on (the paper's), level 0 first.
    pub measured_on: Vec<f32>,
    /// Per level of `measured_on`: b_k from every level's draws (the
    /// mixture estimator's pooled weights); empty when the probe found no
    /// light-carrying path.
    pub b: Vec<NormalizationEstimate>,
    /// Candidates drawn at level 0.
    pub candidates: u64,
    /// The levels kept: `measured_on[..kept]`.
    pub kept: usize,
    /// Wall time of the probe.
    pub elapsed: Duration,
}

/// `--levels bright[:SHARE]`: the paper's ladder for the scene's n_M
/// without its dark hot end (`Ladder::cut_where_dark`, kernel
/// `replica/hot_end.rs`). A probe pool of independent draws at every level
/// of the paper's ladder estimates each b_k from all of them (the mixture
/// estimator's balance heuristic, docs/method.md §8); nothing of it
/// reaches the render, which bootstraps afresh on the cut ladder, so its
/// chains are as unbiased as on any fixed ladder. Like the feedback
/// warm-up its draws depend on the seed alone, not on the threads, the
/// budget or the shard. A probe that finds no light keeps the paper's
/// ladder (the render's own bootstrap then says why it cannot start).
pub fn bright_ladder<S: SceneQuery + Sync + ?Sized>(
    inputs: &WarmupInputs<'_, S>,
    share: f64,
) -> (Ladder, LadderCut) {
    let started = Instant::now();
    let (paper, levels) = inputs.paper();
    let mut b = Vec::new();
    let mut candidates = 0;
    if paper.levels() > 1 {
        let config = EnsembleConfig {
            levels,
            swaps: SwapSchedule::EvenOdd,
            // Pooled weights: every level's b_k from every level's draws.
            estimator: Estimator::Mixture,
            level0_moves: 1,
            path_moves: 0.0,
            independent: Independent::LargeSteps,
            chain_weight: 1.0,
        };
        let limits = PoolLimits {
            fixed: None,
            min: WARMUP_POOL_MIN,
            max: PROBE_POOL_MAX,
            target_relative_error: PROBE_RELATIVE_ERROR,
            deadline: None,
            starts: false,
            samples: false,
        };
        if let Ok(pool) = build_pool::<S, Ensemble>(
            inputs.scene,
            &config,
            inputs.seed ^ PROBE_SEED,
            1,
            inputs.threads,
            limits,
            inputs.stop,
            &|_| {},
        ) {
            candidates = pool.normalization.count;
            b = pool.levels;
        }
    }
    let means: Vec<f64> = b.iter().map(NormalizationEstimate::mean).collect();
    let errors: Vec<f64> = (b.iter())
        .map(NormalizationEstimate::standard_error)
        .collect();
    let ladder = paper.cut_where_dark(&means, &errors, share);
    let cut = LadderCut {
        share,
        measured_on: paper.glossiness.to_vec(),
        b,
        candidates,
        kept: ladder.levels(),
        elapsed: started.elapsed(),
    };
    (ladder, cut)
}

/// What decided a render's ladder before its bootstrap, for its statistics;
/// its wall time is part of a time budget, as the bootstrap's is.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LadderWarmup {
    /// `--levels feedback`.
    pub feedback: Option<LadderFeedback>,
    /// `--levels bright`.
    pub cut: Option<LadderCut>,
}

impl LadderWarmup {
    /// Wall time of every warm-up that ran.
    pub fn elapsed(&self) -> Duration {
        self.feedback.as_ref().map_or(Duration::ZERO, |f| f.elapsed)
            + self.cut.as_ref().map_or(Duration::ZERO, |c| c.elapsed)
    }
}
