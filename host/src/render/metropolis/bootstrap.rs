//! Starting the chains: one bootstrap pool for the render ([`super::pool`]),
//! grown until b's relative standard error is under the target, and every
//! chain started from it.

use super::MetropolisSettings;
use super::driver::PoolPicture;
use super::pool::{PoolLimits, build_pool};
use crate::render::film::SplatFilm;
use crate::render::{Budget, Controls};
use crate::{Error, Result};
use std::time::{Duration, Instant};
use tempera_kernel::{Chain, NormalizationEstimate, PoolSample, SceneQuery};

/// Level-0 moves a time budget's chains are expected to make per pool draw
/// a second, for the weights of the pool's samples only (any value leaves
/// the picture unbiased): a move is a large step half the time, and a
/// small step re-traces about as much.
const MOVES_PER_DRAW: f64 = 0.5;

/// The default bootstrap pool draws at least this many candidates …
pub const MIN_BOOTSTRAP: u64 = 1 << 16;
/// … and grows until b is known this well …
pub const TARGET_RELATIVE_ERROR: f64 = 0.01;
/// … drawing at most this many candidates in all.
pub const MAX_BOOTSTRAP: u64 = 1 << 24;

/// What the bootstrap found, for the summary.
#[derive(Clone, Debug, PartialEq)]
pub struct BootstrapReport {
    /// Level-0 candidates drawn.
    pub candidates: u64,
    /// Of which carried light (f* > 0).
    pub light_carrying: u64,
    /// b over the candidates.
    pub normalization: NormalizationEstimate,
    /// b_k over the candidates drawn at each level k (level 0 first).
    pub levels: Vec<NormalizationEstimate>,
    /// Relaxed levels some of whose chains start from the colder level's
    /// starts, their own draws having carried too little light.
    pub started_from_colder: Vec<usize>,
    /// Level-0 draws whose light joined the picture as independent
    /// samples ([`PoolPicture`]; 0 when none did).
    pub sampled_draws: u64,
    /// Wall time of the bootstrap (part of a render's time budget).
    pub elapsed: Duration,
}

/// Bootstraps `settings.chains` chains of type `C` from one pool: chain i
/// on stream i, its start state at each level resampled from the pool's
/// draws at that level. The pool's estimate of b is the render's until the
/// chains add theirs (the chains' own estimates start empty). Under a time
/// budget the pool may use a fifth of it (the large steps of the render go
/// on refining b); a stop request ends it early, with an error if nothing
/// carried light by then. Where the chains splat their large steps as
/// independent samples and `settings.pool_samples`, the pool's level-0
/// draws are splatted too ([`PoolPicture`]), weighed in by the level-0
/// moves the budget buys: known for a mutation budget, estimated from the
/// pool's speed for a time budget when `timed_weights` (not in a shard).
pub fn bootstrap_chains<S, C>(
    scene: &S,
    config: &C::Config,
    settings: &MetropolisSettings,
    timed_weights: bool,
    controls: &Controls<'_>,
) -> Result<(Vec<C>, Option<PoolPicture>, BootstrapReport)>
where
    S: SceneQuery + Sync + ?Sized,
    C: Chain + Send,
    C::Config: Sync,
    C::Candidate: Send + Sync,
{
    let started_at = Instant::now();
    let chains = settings.chains.max(1);
    let limits = PoolLimits {
        fixed: settings.bootstrap,
        min: MIN_BOOTSTRAP,
        max: MAX_BOOTSTRAP,
        target_relative_error: TARGET_RELATIVE_ERROR,
        deadline: match settings.budget {
            Budget::Time(t) => Some(started_at + t / 5),
            Budget::PerPixel(_) => None,
        },
        starts: true,
        samples: settings.pool_samples,
    };
    let pool = build_pool::<S, C>(
        scene,
        config,
        settings.seed,
        chains,
        settings.threads,
        limits,
        controls.stop,
        controls.bootstrap_progress,
    )
    .map_err(Error::Bootstrap)?;
    let mut starts: Vec<(u64, Vec<C::Candidate>)> = pool
        .starts
        .into_iter()
        .enumerate()
        .map(|(i, s)| (i as u64, s))
        .collect();
    let levels = &pool.levels;
    let started = parallel_chunks(&mut starts, settings.threads, |(i, s)| {
        C::start_from(scene, config, settings.seed, *i, s).map(|mut chain| {
            chain.seed_level_normalizations(levels);
            chain
        })
    });
    let mut chains = started
        .into_iter()
        .collect::<std::result::Result<Vec<C>, _>>()
        .map_err(Error::Kernel)?;
    let camera = scene.camera();
    let pixels = camera.width() as f64 * camera.height() as f64;
    let moves = match settings.budget {
        Budget::PerPixel(m) => m as f64 * pixels,
        // The shards of a render must weigh alike, and the pool's speed
        // differs between them: r's weights alone, which the pool's
        // samples leave valid (fewer independent samples weighed in than
        // there are).
        Budget::Time(_) if !timed_weights => f64::INFINITY,
        Budget::Time(t) => {
            let spent = started_at.elapsed();
            let draws_per_second = pool.normalization.count as f64 / spent.as_secs_f64().max(1e-9);
            MOVES_PER_DRAW * draws_per_second * t.saturating_sub(spent).as_secs_f64()
        }
    };
    let picture = pool_picture(scene, &mut chains, &pool.samples, pool.sampled_draws, moves);
    let picture_taken = picture.is_some();
    Ok((
        chains,
        picture,
        BootstrapReport {
            candidates: pool.normalization.count,
            light_carrying: pool.light_carrying,
            // Chains that pool every level's draws scale the image by
            // their pooled b_0 (see `Pool::pooled`).
            normalization: if pool.pooled {
                pool.levels[0]
            } else {
                pool.normalization
            },
            levels: pool.levels.clone(),
            started_from_colder: pool.started_from_colder,
            sampled_draws: if picture_taken { pool.sampled_draws } else { 0 },
            elapsed: started_at.elapsed(),
        },
    ))
}

/// The pool's level-0 draws splatted as the chains splat their large steps
/// (every chain weighs them alike: one b̂, one rate), with the level-0
/// moves they are worth, K/r; `None` where the chains splat no large steps
/// as independent samples or the pool kept none.
fn pool_picture<S: SceneQuery + ?Sized, C: Chain>(
    scene: &S,
    chains: &mut [C],
    samples: &[PoolSample],
    draws: u64,
    moves: f64,
) -> Option<PoolPicture> {
    if draws == 0 || !chains.first_mut()?.large_step_weights().combines() {
        return None;
    }
    let extra = if moves > 0.0 {
        draws as f64 / moves
    } else {
        0.0
    };
    for chain in chains.iter_mut() {
        chain.weigh_pool_samples(extra);
    }
    let weights = chains[0].large_step_weights();
    let camera = scene.camera();
    let mut film = SplatFilm::new(camera.width(), camera.height());
    for sample in samples {
        sample.splat(&mut film, &weights);
    }
    Some(PoolPicture {
        film,
        moves: draws as f64 / weights.rate(),
    })
}

/// Runs `f` on every element, element i on thread i mod threads, returning
/// results in index order.
pub fn parallel_chunks<T: Send, R: Send>(
    items: &mut [T],
    threads: usize,
    f: impl Fn(&mut T) -> R + Sync,
) -> Vec<R> {
    let threads = threads.max(1).min(items.len().max(1));
    let mut buckets: Vec<Vec<(usize, &mut T)>> = (0..threads).map(|_| Vec::new()).collect();
    for (i, item) in items.iter_mut().enumerate() {
        buckets[i % threads].push((i, item));
    }
    let mut results: Vec<(usize, R)> = std::thread::scope(|s| {
        let f = &f;
        let handles: Vec<_> = buckets
            .into_iter()
            .map(|bucket| {
                s.spawn(move || {
                    bucket
                        .into_iter()
                        .map(|(i, t)| (i, f(t)))
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().expect("worker thread panicked"))
            .collect()
    });
    results.sort_by_key(|(i, _)| *i);
    results.into_iter().map(|(_, r)| r).collect()
}
