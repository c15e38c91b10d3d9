//! Running bootstrapped chains on threads until the budget is spent.
//!
//! A render runs `chains` independent chains. Chain i draws from PCG stream
//! i of the seed and lives on lane i mod T, T the thread count; each lane
//! runs on a thread of its own and splats into its own film, and films are
//! merged in lane order, so a mutation budget gives the same image for the
//! same seed and thread count. b = ∫ f* dμ pools the bootstrap's estimate
//! with every chain's, in chain order. The image is
//! N_pixels · b / M · Σ splats (docs/method.md §6).
//!
//! A shard (`tempera render --shard`) runs some of the lanes only and keeps
//! their [`LaneTally`]s; [`combine_lanes`] over every shard's tallies then
//! does what the single run does, in the same order, to the same bits.

use crate::image::Image;
use crate::render::film::SplatFilm;
use crate::render::{Budget, Controls};
use std::ops::Range;
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};
use tempera_kernel::{Chain, ChainStats, NormalizationEstimate, SceneQuery};

#[derive(Clone, Debug)]
pub struct MetropolisResult<St> {
    pub image: Image,
    /// Every chain's splats before normalization (for checkpoints of tests).
    pub film: SplatFilm,
    /// b with bootstrap and large steps pooled.
    pub normalization: NormalizationEstimate,
    pub mutations: u64,
    pub elapsed: Duration,
    pub stats: St,
    pub interrupted: bool,
    /// What each lane that ran accumulated, in lane order.
    pub lanes: Vec<LaneTally>,
}

/// Mutations a chain runs between checks of the clock and the stop flag.
const BATCH: u64 = 1024;

/// What a lane has accumulated so far; the main thread reads it for
/// checkpoints (the lock is held per batch, so it is uncontended).
#[derive(Clone, Debug, PartialEq)]
pub struct LaneTally {
    /// The lane's index among the render's lanes.
    pub lane: usize,
    pub film: SplatFilm,
    /// (chain index, the chain's estimate of b after its last batch).
    pub b: Vec<(u64, NormalizationEstimate)>,
    pub mutations: u64,
    /// Level-0 steps splatted (M of the normalization).
    pub steps: u64,
    /// The bootstrap pool's level-0 draws splatted into this lane's film
    /// as independent samples, counted as the level-0 moves whose large
    /// steps would be as many (K/r; lane 0's only: [`PoolPicture`]).
    pub pool_moves: f64,
}

/// The bootstrap pool's level-0 draws as independent samples of the
/// combined estimator (docs/method.md §23): their splats, and K/r, the
/// level-0 moves whose large steps they are worth (r large steps per
/// move). Lane 0 holds them, so that the shards of a render add them once.
#[derive(Clone, Debug)]
pub struct PoolPicture {
    pub film: SplatFilm,
    pub moves: f64,
}

fn normalized_image(
    tallies: &[Mutex<LaneTally>],
    bootstrap: &NormalizationEstimate,
    pixels: u64,
) -> (Image, SplatFilm, NormalizationEstimate, u64) {
    let guards: Vec<_> = tallies
        .iter()
        .map(|t| t.lock().expect("tally lock"))
        .collect();
    combine_lanes(guards.iter().map(|g| &**g), bootstrap, pixels)
}

/// The image of `lanes` (in lane order), their film, b and mutations: what
/// a single run computes from its lanes, and what a merge of shards
/// computes from theirs.
pub fn combine_lanes<'a>(
    lanes: impl IntoIterator<Item = &'a LaneTally>,
    bootstrap: &NormalizationEstimate,
    pixels: u64,
) -> (Image, SplatFilm, NormalizationEstimate, u64) {
    let mut film: Option<SplatFilm> = None;
    let mut per_chain = Vec::new();
    let (mut mutations, mut steps, mut pool_moves) = (0, 0, 0.0);
    for t in lanes {
        match &mut film {
            Some(f) => f.merge(&t.film),
            None => film = Some(t.film.clone()),
        }
        per_chain.extend_from_slice(&t.b);
        mutations += t.mutations;
        steps += t.steps;
        pool_moves += t.pool_moves;
    }
    // Pooled in chain order, whatever the threads: b is then the same for
    // a seed with any thread count.
    per_chain.sort_by_key(|(i, _)| *i);
    let mut b = *bootstrap;
    for (_, chain) in &per_chain {
        b.merge(chain);
    }
    let film = film.expect("at least one thread");
    let scale = b.image_scale(pixels, steps);
    // Independent samples (the combined estimator's large steps, and the
    // pool's level-0 draws) were splatted already divided by their rate per
    // level-0 move (kernel/src/combined.rs): N_pixels / M, with M the moves
    // and the pool's draws' worth of them.
    let moves = mutations as f64 + pool_moves;
    let independent_scale = if moves > 0.0 {
        pixels as f64 / moves
    } else {
        0.0
    };
    (film.resolve(scale, independent_scale), film, b, mutations)
}

/// The lanes of a render of `chains` chains on `threads` threads.
pub fn lane_count(threads: usize, chains: usize) -> usize {
    threads.max(1).min(chains.max(1))
}

/// Runs `chains` (already bootstrapped; `bootstrap` is the part of b that
/// the chains' own estimates do not hold) on `scene`'s film on `threads`
/// lanes, or only on the lanes `run` (a shard: the other lanes' chains are
/// dropped), a thread per lane; a per-pixel budget counts mutations, every
/// chain's share of it the same whichever lanes run. Lane 0's film starts
/// with `pool`'s splats, when given and lane 0 runs.
#[allow(clippy::too_many_arguments)]
pub fn run_chains<S, C>(
    scene: &S,
    mut chains: Vec<C>,
    bootstrap: NormalizationEstimate,
    mut pool: Option<PoolPicture>,
    threads: usize,
    run: Option<Range<usize>>,
    budget: Budget,
    controls: Controls<'_>,
) -> MetropolisResult<C::Stats>
where
    S: SceneQuery + Sync + ?Sized,
    C: Chain + Send,
{
    let (width, height) = (scene.camera().width(), scene.camera().height());
    let Controls {
        stop,
        progress,
        checkpoint,
        ..
    } = controls;
    let lanes = lane_count(threads, chains.len());
    let run = run.unwrap_or(0..lanes);
    let start = Instant::now();
    let pixels = width as u64 * height as u64;
    let n_chains = chains.len() as u64;
    let (quota, deadline) = match budget {
        Budget::PerPixel(m) => (Some(m as u64 * pixels), None),
        Budget::Time(t) => (None, Some(start + t)),
    };
    let done = AtomicU64::new(0);
    // A step of a replica ensemble is a sweep of R level-0 moves. A mutation
    // budget is split over the chains in whole steps, an even split with the
    // remainder to the first chains, so that the render makes at most R − 1
    // moves more than asked: split in moves, every chain would round its
    // share up to a sweep, and 1024 ensembles on a small budget would each
    // run one (4.5 times the README's 2 mutations per pixel at 64×64).
    let per_step = chains
        .iter()
        .map(|c| u64::from(c.mutations_per_step().max(1)))
        .max()
        .unwrap_or(1);
    let quota_steps = quota.map(|q| q.div_ceil(per_step));
    let share =
        |i: u64| quota_steps.map(|s| (s / n_chains + u64::from(i < s % n_chains)) * per_step);
    let mut per_lane: Vec<Vec<(u64, C)>> = (0..lanes).map(|_| Vec::new()).collect();
    for (i, c) in chains.drain(..).enumerate() {
        per_lane[i % lanes].push((i as u64, c));
    }
    let per_thread: Vec<(usize, Vec<(u64, C)>)> = per_lane
        .into_iter()
        .enumerate()
        .filter(|(lane, _)| run.contains(lane))
        .collect();
    let quota = quota.map(|_| {
        per_thread
            .iter()
            .flat_map(|(_, mine)| mine.iter().map(|(i, _)| share(*i).unwrap_or(0)))
            .sum::<u64>()
    });
    let tallies: Vec<Mutex<LaneTally>> = per_thread
        .iter()
        .map(|(lane, mine)| {
            let pool = if *lane == 0 { pool.take() } else { None };
            let (film, pool_moves) = match pool {
                Some(p) => (p.film, p.moves),
                None => (SplatFilm::new(width, height), 0.0),
            };
            Mutex::new(LaneTally {
                lane: *lane,
                film,
                b: mine.iter().map(|(i, c)| (*i, *c.normalization())).collect(),
                mutations: 0,
                steps: 0,
                pool_moves,
            })
        })
        .collect();

    let finished_chains = std::thread::scope(|s| {
        let handles: Vec<_> = per_thread
            .into_iter()
            .zip(&tallies)
            .map(|((_, mut mine), tally)| {
                let done = &done;
                s.spawn(move || {
                    let mut counts = vec![0u64; mine.len()];
                    'run: loop {
                        let mut any = false;
                        for (k, (i, chain)) in mine.iter_mut().enumerate() {
                            let limit = share(*i).unwrap_or(u64::MAX);
                            // A replica sweep counts its level-0 moves; a
                            // share is whole sweeps.
                            let per_step = u64::from(chain.mutations_per_step().max(1));
                            let steps = BATCH
                                .min(limit.saturating_sub(counts[k]))
                                .div_ceil(per_step);
                            if steps == 0 {
                                continue;
                            }
                            let n = steps * per_step;
                            any = true;
                            {
                                let mut t = tally.lock().expect("tally lock");
                                let t = &mut *t;
                                for _ in 0..steps {
                                    t.steps += chain.step(scene, &mut t.film) as u64;
                                }
                                t.b[k].1 = *chain.normalization();
                                t.mutations += n;
                            }
                            counts[k] += n;
                            done.fetch_add(n, Ordering::Relaxed);
                            if stop.load(Ordering::Relaxed)
                                || deadline.is_some_and(|d| Instant::now() >= d)
                            {
                                break 'run;
                            }
                        }
                        if !any {
                            break;
                        }
                    }
                    mine
                })
            })
            .collect();
        let mut last_checkpoint = Instant::now();
        while !handles.iter().all(|h| h.is_finished()) {
            let fraction = match (quota, deadline) {
                (Some(q), _) => done.load(Ordering::Relaxed) as f64 / q.max(1) as f64,
                (None, Some(_)) => start.elapsed().as_secs_f64() / budget_seconds(budget),
                _ => 0.0,
            };
            progress(fraction.min(1.0));
            if let Some(c) = &checkpoint
                && last_checkpoint.elapsed() >= c.interval
            {
                (c.write)(&normalized_image(&tallies, &bootstrap, pixels).0);
                last_checkpoint = Instant::now();
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        handles
            .into_iter()
            .map(|h| h.join().expect("render thread panicked"))
            .collect::<Vec<_>>()
    });

    let (image, film, normalization, mutations) = normalized_image(&tallies, &bootstrap, pixels);
    let mut stats = C::Stats::default();
    for (_, c) in finished_chains.iter().flatten() {
        stats.merge(c.stats());
    }
    MetropolisResult {
        image,
        film,
        normalization,
        mutations,
        elapsed: start.elapsed(),
        stats,
        interrupted: stop.load(Ordering::Relaxed),
        lanes: tallies
            .into_iter()
            .map(|t| t.into_inner().expect("tally lock"))
            .collect(),
    }
}

fn budget_seconds(budget: Budget) -> f64 {
    match budget {
        Budget::Time(t) => t.as_secs_f64().max(1e-9),
        Budget::PerPixel(_) => 1.0,
    }
}
