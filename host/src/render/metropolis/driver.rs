//! Running bootstrapped chains on threads until the budget is spent.
//!
//! A render runs `chains` independent chains. Chain i draws from PCG stream
//! i of the seed and lives on thread i mod T; each thread splats into its own
//! film, and films are merged in thread order, so a mutation budget gives the
//! same image for the same seed and thread count. Every chain starts from its
//! own share of the bootstrap (resampled, so without start-up bias); b =
//! ∫ f* dμ pools every chain's bootstrap and large-step estimates. The image
//! is N_pixels · b / M · Σ splats (docs/method.md §6).

use crate::image::Image;
use crate::render::film::SplatFilm;
use crate::render::{Budget, Controls};
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};
use tempera_kernel::mh::NormalizationEstimate;

/// One chain as the driver sees it.
pub trait Chain: Send {
    /// Acceptance statistics, merged over chains for the summary.
    type Stats: Default + Copy + Send;
    /// One mutation (a sweep, for an ensemble); returns how many level-0
    /// steps it splatted, which is what normalizes the image.
    fn step(&mut self, splat: &mut SplatFilm, b: &mut NormalizationEstimate) -> u32;
    /// Adds `n` independent samples of f*/p to `b`, leaving the state alone.
    fn refine_normalization(&mut self, n: u32, b: &mut NormalizationEstimate);
    fn stats(&self) -> Self::Stats;
    fn merge_stats(into: &mut Self::Stats, from: &Self::Stats);
}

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
}

/// Mutations a chain runs between checks of the clock and the stop flag.
const BATCH: u64 = 1024;

/// What a thread has accumulated so far; the main thread reads it for
/// checkpoints (the lock is held per batch, so it is uncontended).
struct ThreadTally {
    film: SplatFilm,
    b: NormalizationEstimate,
    mutations: u64,
    /// Level-0 steps splatted (M of the normalization).
    steps: u64,
}

fn normalized_image(
    tallies: &[Mutex<ThreadTally>],
    bootstrap_b: &NormalizationEstimate,
    pixels: u64,
) -> (Image, SplatFilm, NormalizationEstimate, u64) {
    let mut film: Option<SplatFilm> = None;
    let mut b = *bootstrap_b;
    let (mut mutations, mut steps) = (0, 0);
    for t in tallies {
        let t = t.lock().expect("tally lock");
        match &mut film {
            Some(f) => f.merge(&t.film),
            None => film = Some(t.film.clone()),
        }
        b.merge(&t.b);
        mutations += t.mutations;
        steps += t.steps;
    }
    let film = film.expect("at least one thread");
    let scale = if steps > 0 {
        pixels as f64 * b.mean() / steps as f64
    } else {
        0.0
    };
    (film.resolve(scale), film, b, mutations)
}

/// Runs `chains` (already bootstrapped, with `bootstrap_b` their pooled
/// normalization estimate) on a `width × height` film on `threads` threads;
/// a per-pixel budget counts mutations.
pub fn run_chains<C: Chain>(
    mut chains: Vec<C>,
    bootstrap_b: NormalizationEstimate,
    (width, height): (u32, u32),
    threads: usize,
    budget: Budget,
    controls: Controls<'_>,
) -> MetropolisResult<C::Stats> {
    let Controls {
        stop,
        progress,
        checkpoint,
    } = controls;
    let threads = threads.max(1).min(chains.len().max(1));
    let start = Instant::now();
    let pixels = width as u64 * height as u64;
    let n_chains = chains.len() as u64;
    let (quota, deadline) = match budget {
        Budget::PerPixel(m) => (Some(m as u64 * pixels), None),
        Budget::Time(t) => (None, Some(start + t)),
    };
    let done = AtomicU64::new(0);
    // Chain i's share of a mutation budget: an even split, the remainder to
    // the first chains.
    let share = |i: u64| quota.map(|q| q / n_chains + u64::from(i < q % n_chains));
    let tallies: Vec<Mutex<ThreadTally>> = (0..threads)
        .map(|_| {
            Mutex::new(ThreadTally {
                film: SplatFilm::new(width, height),
                b: NormalizationEstimate::default(),
                mutations: 0,
                steps: 0,
            })
        })
        .collect();

    let mut per_thread: Vec<Vec<(u64, C)>> = (0..threads).map(|_| Vec::new()).collect();
    for (i, c) in chains.drain(..).enumerate() {
        per_thread[i % threads].push((i as u64, c));
    }

    let finished_chains = std::thread::scope(|s| {
        let handles: Vec<_> = per_thread
            .into_iter()
            .zip(&tallies)
            .map(|(mut mine, tally)| {
                let done = &done;
                s.spawn(move || {
                    let mut counts = vec![0u64; mine.len()];
                    'run: loop {
                        let mut any = false;
                        for (k, (i, chain)) in mine.iter_mut().enumerate() {
                            let limit = share(*i).unwrap_or(u64::MAX);
                            let n = BATCH.min(limit - counts[k]);
                            if n == 0 {
                                continue;
                            }
                            any = true;
                            {
                                let mut t = tally.lock().expect("tally lock");
                                let t = &mut *t;
                                for _ in 0..n {
                                    t.steps += chain.step(&mut t.film, &mut t.b) as u64;
                                }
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
                (c.write)(&normalized_image(&tallies, &bootstrap_b, pixels).0);
                last_checkpoint = Instant::now();
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        handles
            .into_iter()
            .map(|h| h.join().expect("render thread panicked"))
            .collect::<Vec<_>>()
    });

    let (image, film, normalization, mutations) = normalized_image(&tallies, &bootstrap_b, pixels);
    let mut stats = C::Stats::default();
    for (_, c) in finished_chains.iter().flatten() {
        C::merge_stats(&mut stats, &c.stats());
    }
    MetropolisResult {
        image,
        film,
        normalization,
        mutations,
        elapsed: start.elapsed(),
        stats,
        interrupted: stop.load(Ordering::Relaxed),
    }
}

fn budget_seconds(budget: Budget) -> f64 {
    match budget {
        Budget::Time(t) => t.as_secs_f64().max(1e-9),
        Budget::PerPixel(_) => 1.0,
    }
}
