//! Setting up the Metropolis renders: bootstrap every chain in parallel,
//! refine b until its relative standard error is under the target, then hand
//! the chains to [`crate::metropolis::run_chains`].

use crate::metropolis::{Chain, Checkpoint, MetropolisBudget, MetropolisResult, SplatFilm, run_chains};
use std::sync::atomic::AtomicBool;
use tempera_kernel::SceneQuery;
use tempera_kernel::mh::NormalizationEstimate;
use tempera_kernel::mlt::{BootstrapError, MltChain, MltConfig, MltStats};

/// Bootstrap candidates per chain when the user sets none.
pub const DEFAULT_BOOTSTRAP_PER_CHAIN: u32 = 4096;
/// The default bootstrap grows until b is known this well.
pub const TARGET_RELATIVE_ERROR: f64 = 0.01;
/// … but draws at most this many candidates in all.
pub const MAX_BOOTSTRAP: u64 = 1 << 24;

#[derive(Clone, Copy, Debug)]
pub struct MetropolisSettings {
    pub budget: MetropolisBudget,
    pub threads: usize,
    pub seed: u64,
    /// Independent chains in all (spread over the threads).
    pub chains: usize,
    /// Bootstrap candidates in all; `None` = adaptive (see the constants).
    pub bootstrap: Option<u64>,
}

/// What the bootstrap found, for the summary.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BootstrapReport {
    pub candidates: u64,
    pub normalization: NormalizationEstimate,
}

/// Runs `f(i)` for i in 0..n on `threads` threads (chain i on thread
/// i mod threads) and returns the results in index order.
pub fn parallel_indexed<T: Send>(n: usize, threads: usize, f: impl Fn(usize) -> T + Sync) -> Vec<T> {
    let threads = threads.max(1).min(n.max(1));
    let mut out: Vec<Option<T>> = (0..n).map(|_| None).collect();
    let parts = std::thread::scope(|s| {
        let f = &f;
        let handles: Vec<_> = (0..threads)
            .map(|t| s.spawn(move || (t..n).step_by(threads).map(|i| (i, f(i))).collect::<Vec<_>>()))
            .collect();
        handles.into_iter().map(|h| h.join().expect("bootstrap thread panicked")).collect::<Vec<_>>()
    });
    for (i, v) in parts.into_iter().flatten() {
        out[i] = Some(v);
    }
    out.into_iter().map(|v| v.expect("every index ran")).collect()
}

/// Path-space MLT as a driver chain.
pub struct MltDriverChain<'a, S: ?Sized> {
    pub chain: MltChain,
    pub scene: &'a S,
    pub config: MltConfig,
}

impl<S: SceneQuery + Sync + ?Sized> Chain for MltDriverChain<'_, S> {
    type Stats = MltStats;
    fn step(&mut self, splat: &mut SplatFilm, b: &mut NormalizationEstimate) {
        self.chain.step(self.scene, &self.config, splat, b);
    }
    fn stats(&self) -> MltStats {
        self.chain.stats
    }
    fn merge_stats(into: &mut MltStats, from: &MltStats) {
        into.merge(from);
    }
}

pub fn bootstrap_error_message(e: BootstrapError) -> String {
    match e {
        BootstrapError::NoLightCarryingPath { candidates } => format!(
            "the bootstrap found no light-carrying path in {candidates} independent paths of one chain: \
             no light reaches the camera (does every emitter face away from the scene?)"
        ),
    }
}

/// Bootstraps `settings.chains` MLT chains, refining b to the target
/// accuracy when the bootstrap size is adaptive.
pub fn bootstrap_mlt<'a, S: SceneQuery + Sync + ?Sized>(
    scene: &'a S,
    config: &MltConfig,
    settings: &MetropolisSettings,
) -> Result<(Vec<MltDriverChain<'a, S>>, BootstrapReport), String> {
    let chains = settings.chains.max(1);
    let per_chain = match settings.bootstrap {
        Some(total) => total.div_ceil(chains as u64).clamp(1, u32::MAX as u64) as u32,
        None => DEFAULT_BOOTSTRAP_PER_CHAIN,
    };
    let started = parallel_indexed(chains, settings.threads, |i| {
        MltChain::bootstrap(scene, config, settings.seed, i as u64, per_chain)
    });
    let mut b = NormalizationEstimate::default();
    let mut out = Vec::with_capacity(chains);
    for r in started {
        let (chain, est) = r.map_err(bootstrap_error_message)?;
        b.merge(&est);
        out.push(MltDriverChain { chain, scene, config: *config });
    }
    if settings.bootstrap.is_none() {
        while b.relative_standard_error() > TARGET_RELATIVE_ERROR && b.count < MAX_BOOTSTRAP {
            let more = (b.count / chains as u64).clamp(1, u32::MAX as u64) as u32;
            let extra = parallel_chunks(&mut out, settings.threads, |c| {
                let mut e = NormalizationEstimate::default();
                c.chain.refine_normalization(scene, config, more, &mut e);
                e
            });
            for e in extra {
                b.merge(&e);
            }
        }
    }
    Ok((out, BootstrapReport { candidates: b.count, normalization: b }))
}

/// Runs `f` on every element, chain i on thread i mod threads, returning
/// results in index order.
pub fn parallel_chunks<T: Send, R: Send>(items: &mut [T], threads: usize, f: impl Fn(&mut T) -> R + Sync) -> Vec<R> {
    let threads = threads.max(1).min(items.len().max(1));
    let mut buckets: Vec<Vec<(usize, &mut T)>> = (0..threads).map(|_| Vec::new()).collect();
    for (i, item) in items.iter_mut().enumerate() {
        buckets[i % threads].push((i, item));
    }
    let mut results: Vec<(usize, R)> = std::thread::scope(|s| {
        let f = &f;
        let handles: Vec<_> = buckets
            .into_iter()
            .map(|bucket| s.spawn(move || bucket.into_iter().map(|(i, t)| (i, f(t))).collect::<Vec<_>>()))
            .collect();
        handles.into_iter().flat_map(|h| h.join().expect("worker thread panicked")).collect()
    });
    results.sort_by_key(|(i, _)| *i);
    results.into_iter().map(|(_, r)| r).collect()
}

/// A full path-space MLT render.
pub fn render_mlt<S: SceneQuery + Sync + ?Sized>(
    scene: &S,
    config: &MltConfig,
    settings: &MetropolisSettings,
    stop: &AtomicBool,
    progress: &(dyn Fn(f64) + Sync),
    checkpoint: Option<Checkpoint<'_>>,
) -> Result<(MetropolisResult<MltStats>, BootstrapReport), String> {
    let (chains, report) = bootstrap_mlt(scene, config, settings)?;
    let camera = scene.camera();
    let result = run_chains(
        chains,
        report.normalization,
        (camera.width(), camera.height()),
        settings.threads,
        settings.budget,
        stop,
        progress,
        checkpoint,
    );
    Ok((result, report))
}
