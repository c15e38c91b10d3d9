//! Starting the chains: bootstrap every chain in parallel, then refine b
//! until its relative standard error is under the target.

use super::MetropolisSettings;
use crate::render::Budget;
use crate::{Error, Result};
use std::time::{Duration, Instant};
use tempera_kernel::{Chain, NormalizationEstimate, SceneQuery};

/// Bootstrap candidates per chain when the user sets none.
pub const DEFAULT_BOOTSTRAP_PER_CHAIN: u32 = 4096;
/// The default bootstrap grows until b is known this well.
pub const TARGET_RELATIVE_ERROR: f64 = 0.01;
/// … but draws at most this many candidates in all.
pub const MAX_BOOTSTRAP: u64 = 1 << 24;

/// What the bootstrap found, for the summary.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BootstrapReport {
    pub candidates: u64,
    pub normalization: NormalizationEstimate,
    /// Wall time of the bootstrap (part of a render's time budget).
    pub elapsed: Duration,
}

/// Bootstraps `settings.chains` chains of type `C` (chain i on stream i),
/// in parallel, then, when the bootstrap size is adaptive, refines b until
/// its relative standard error is under the target.
pub fn bootstrap_chains<S, C>(
    scene: &S,
    config: &C::Config,
    settings: &MetropolisSettings,
) -> Result<(Vec<C>, BootstrapReport)>
where
    S: SceneQuery + Sync + ?Sized,
    C: Chain + Send,
    C::Config: Sync,
{
    let started_at = Instant::now();
    let chains = settings.chains.max(1);
    let per_chain = match settings.bootstrap {
        Some(total) => total.div_ceil(chains as u64).clamp(1, u32::MAX as u64) as u32,
        None => DEFAULT_BOOTSTRAP_PER_CHAIN,
    };
    let mut indices: Vec<u64> = (0..chains as u64).collect();
    let started = parallel_chunks(&mut indices, settings.threads, |i| {
        C::bootstrap(scene, config, settings.seed, *i, per_chain)
    });
    let mut out = Vec::with_capacity(chains);
    for r in started {
        out.push(r.map_err(|e| match e {
            tempera_kernel::Error::NoLightCarryingPath { candidates } => {
                Error::NoLightCarryingPath { candidates }
            }
            other => Error::Kernel(other),
        })?);
    }
    let pooled = |chains: &[C]| {
        let mut b = NormalizationEstimate::default();
        for c in chains {
            b.merge(c.normalization());
        }
        b
    };
    let mut b = pooled(&out);
    // Under a time budget the refinement may use a fifth of it: the large
    // steps of the render go on refining b anyway.
    let refine_until = match settings.budget {
        Budget::Time(t) => Some(started_at + t / 5),
        Budget::PerPixel(_) => None,
    };
    if settings.bootstrap.is_none() {
        while b.relative_standard_error() > TARGET_RELATIVE_ERROR
            && b.count < MAX_BOOTSTRAP
            && refine_until.is_none_or(|t| Instant::now() < t)
        {
            let more = (b.count / chains as u64).clamp(1, u32::MAX as u64) as u32;
            parallel_chunks(&mut out, settings.threads, |c| {
                c.refine_normalization(scene, more)
            });
            b = pooled(&out);
        }
    }
    Ok((
        out,
        BootstrapReport {
            candidates: b.count,
            normalization: b,
            elapsed: started_at.elapsed(),
        },
    ))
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
