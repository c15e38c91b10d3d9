//! `--levels feedback`: a warm-up that only decides the replica ladder
//! (docs/method.md §8, "Ladder and swap schedule").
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
    Chain, ChainStats, Ensemble, EnsembleConfig, EnsembleStats, Estimator, GlossySwapStats, Ladder,
    MltConfig, NoSplat, ProposalStats, SceneQuery, SwapSchedule,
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

/// Runs the warm-up on the paper's ladder for `max_glossiness` (level
/// configurations from `base`, level 0's angle `level0_max_angle` as for
/// the render) and returns the ladder placed by feedback towards `target`.
/// A scene whose paper ladder has one level keeps it without a warm-up; a
/// stop request ends the warm-up early with what it measured.
#[allow(clippy::too_many_arguments)]
pub fn feedback_ladder<S: SceneQuery + Sync + ?Sized>(
    scene: &S,
    max_glossiness: Option<f32>,
    base: &MltConfig,
    level0_max_angle: Option<f32>,
    seed: u64,
    threads: usize,
    target: f64,
    stop: &AtomicBool,
) -> (Ladder, LadderFeedback) {
    let started = Instant::now();
    let paper: Ladder = Ladder::paper(max_glossiness);
    let pairs = paper.levels() - 1;
    let mut stats = EnsembleStats::default();
    let mut sweeps = 0;
    let mut ensembles = 0;
    if pairs > 0 {
        // Even/odd swaps try half the pairs every sweep instead of one;
        // a pair's acceptance does not depend on the schedule that tries it.
        let config = EnsembleConfig {
            levels: paper.level_configs(base, level0_max_angle),
            swaps: SwapSchedule::EvenOdd,
            estimator: Estimator::Level0,
            // Swap rates do not depend on how often level 0 moves.
            level0_moves: 1,
            // The warm-up's ensemble lives in path space.
            path_moves: 0.0,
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
