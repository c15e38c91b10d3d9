//! Setting up the Metropolis renders: bootstrap every chain in parallel,
//! refine b until its relative standard error is under the target, then hand
//! the chains to [`crate::metropolis::run_chains`].

use crate::metropolis::{
    Chain, Checkpoint, MetropolisBudget, MetropolisResult, RunControl, SplatFilm, run_chains,
};
use std::sync::atomic::AtomicBool;
use tempera_kernel::mh::NormalizationEstimate;
use tempera_kernel::mh::ProposalStats;
use tempera_kernel::mlt::{BootstrapError, MltChain, MltConfig, MltStats};
use tempera_kernel::pssmlt::{self, PssmltChain, PssmltConfig};
use tempera_kernel::replica::{Ensemble, EnsembleStats};
use tempera_kernel::{PathTracer, SceneQuery};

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
    /// Wall time of the bootstrap (part of a render's time budget).
    pub elapsed: std::time::Duration,
}

/// Path-space MLT as a driver chain.
pub struct MltDriverChain<'a, S: ?Sized> {
    pub chain: MltChain,
    pub scene: &'a S,
    pub config: MltConfig,
}

impl<S: SceneQuery + Sync + ?Sized> Chain for MltDriverChain<'_, S> {
    type Stats = MltStats;
    fn step(&mut self, splat: &mut SplatFilm, b: &mut NormalizationEstimate) -> u32 {
        self.chain.step(self.scene, &self.config, splat, b);
        1
    }
    fn refine_normalization(&mut self, n: u32, b: &mut NormalizationEstimate) {
        self.chain
            .refine_normalization(self.scene, &self.config, n, b);
    }
    fn stats(&self) -> MltStats {
        self.chain.stats
    }
    fn merge_stats(into: &mut MltStats, from: &MltStats) {
        into.merge(from);
    }
}

/// A replica-exchange ensemble as a driver chain: one mutation is a sweep.
pub struct RemltDriverChain<'a, S: ?Sized> {
    pub ensemble: Ensemble,
    pub scene: &'a S,
    pub configs: &'a [MltConfig],
}

impl<S: SceneQuery + Sync + ?Sized> Chain for RemltDriverChain<'_, S> {
    type Stats = EnsembleStats;
    fn step(&mut self, splat: &mut SplatFilm, b: &mut NormalizationEstimate) -> u32 {
        self.ensemble.sweep(self.scene, self.configs, splat, b)
    }
    fn refine_normalization(&mut self, n: u32, b: &mut NormalizationEstimate) {
        self.ensemble
            .refine_normalization(self.scene, &self.configs[0], n, b);
    }
    fn stats(&self) -> EnsembleStats {
        self.ensemble.stats
    }
    fn merge_stats(into: &mut EnsembleStats, from: &EnsembleStats) {
        into.merge(from);
    }
}

/// Primary-sample-space MLT as a driver chain.
pub struct PssmltDriverChain<'a, S: ?Sized> {
    pub chain: PssmltChain,
    pub scene: &'a S,
    pub tracer: PathTracer,
    pub config: PssmltConfig,
}

/// Acceptance statistics of PSSMLT chains: (small steps, large steps).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PssmltStats {
    pub small: ProposalStats,
    pub large: ProposalStats,
    pub dropped_non_finite: u64,
}

impl<S: SceneQuery + Sync + ?Sized> Chain for PssmltDriverChain<'_, S> {
    type Stats = PssmltStats;
    fn step(&mut self, splat: &mut SplatFilm, b: &mut NormalizationEstimate) -> u32 {
        self.chain
            .step(self.scene, &self.tracer, &self.config, splat, b);
        1
    }
    fn refine_normalization(&mut self, n: u32, b: &mut NormalizationEstimate) {
        self.chain
            .refine_normalization(self.scene, &self.tracer, &self.config, n, b);
    }
    fn stats(&self) -> PssmltStats {
        PssmltStats {
            small: self.chain.small,
            large: self.chain.large,
            dropped_non_finite: self.chain.dropped_non_finite,
        }
    }
    fn merge_stats(into: &mut PssmltStats, from: &PssmltStats) {
        into.small.merge(&from.small);
        into.large.merge(&from.large);
        into.dropped_non_finite += from.dropped_non_finite;
    }
}

/// A full PSSMLT render with `tracer` as the path generator.
pub fn render_pssmlt<S: SceneQuery + Sync + ?Sized>(
    scene: &S,
    tracer: &PathTracer,
    config: &PssmltConfig,
    settings: &MetropolisSettings,
    stop: &AtomicBool,
    progress: &(dyn Fn(f64) + Sync),
    checkpoint: Option<Checkpoint<'_>>,
) -> Result<(MetropolisResult<PssmltStats>, BootstrapReport), String> {
    let (chains, report) = bootstrap_chains(settings, |i, n| {
        PssmltChain::bootstrap(scene, tracer, config, settings.seed, i, n)
            .map(|(chain, b)| {
                (
                    PssmltDriverChain {
                        chain,
                        scene,
                        tracer: *tracer,
                        config: *config,
                    },
                    b,
                )
            })
            .map_err(|e| match e {
                pssmlt::BootstrapError::NoLightCarryingPath { candidates } => {
                    BootstrapError::NoLightCarryingPath { candidates }
                }
                pssmlt::BootstrapError::NoCandidates => {
                    BootstrapError::NoLightCarryingPath { candidates: 0 }
                }
            })
    })?;
    let c = scene.camera();
    Ok(run(
        chains,
        report,
        (c.width(), c.height()),
        settings,
        stop,
        progress,
        checkpoint,
    ))
}

pub fn bootstrap_error_message(e: BootstrapError) -> String {
    match e {
        BootstrapError::NoLightCarryingPath { candidates } => format!(
            "the bootstrap found no light-carrying path in {candidates} independent paths of one chain: \
             no light reaches the camera (does every emitter face away from the scene?)"
        ),
    }
}

/// Bootstraps `settings.chains` chains with `start(i, candidates)` (chain i
/// on stream i), in parallel, then, when the bootstrap size is adaptive,
/// refines b until its relative standard error is under the target.
pub fn bootstrap_chains<C: Chain>(
    settings: &MetropolisSettings,
    start: impl Fn(u64, u32) -> Result<(C, NormalizationEstimate), BootstrapError> + Sync,
) -> Result<(Vec<C>, BootstrapReport), String> {
    let started_at = std::time::Instant::now();
    let chains = settings.chains.max(1);
    let per_chain = match settings.bootstrap {
        Some(total) => total.div_ceil(chains as u64).clamp(1, u32::MAX as u64) as u32,
        None => DEFAULT_BOOTSTRAP_PER_CHAIN,
    };
    let mut indices: Vec<u64> = (0..chains as u64).collect();
    let started = parallel_chunks(&mut indices, settings.threads, |i| start(*i, per_chain));
    let mut b = NormalizationEstimate::default();
    let mut out = Vec::with_capacity(chains);
    for r in started {
        let (chain, est) = r.map_err(bootstrap_error_message)?;
        b.merge(&est);
        out.push(chain);
    }
    // Under a time budget the refinement may use a fifth of it: the large
    // steps of the render go on refining b anyway.
    let refine_until = match settings.budget {
        MetropolisBudget::Time(t) => Some(started_at + t / 5),
        MetropolisBudget::MutationsPerPixel(_) => None,
    };
    if settings.bootstrap.is_none() {
        while b.relative_standard_error() > TARGET_RELATIVE_ERROR
            && b.count < MAX_BOOTSTRAP
            && refine_until.is_none_or(|t| std::time::Instant::now() < t)
        {
            let more = (b.count / chains as u64).clamp(1, u32::MAX as u64) as u32;
            let extra = parallel_chunks(&mut out, settings.threads, |c| {
                let mut e = NormalizationEstimate::default();
                c.refine_normalization(more, &mut e);
                e
            });
            for e in extra {
                b.merge(&e);
            }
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

fn run<C: Chain>(
    chains: Vec<C>,
    report: BootstrapReport,
    size: (u32, u32),
    settings: &MetropolisSettings,
    stop: &AtomicBool,
    progress: &(dyn Fn(f64) + Sync),
    checkpoint: Option<Checkpoint<'_>>,
) -> (MetropolisResult<C::Stats>, BootstrapReport) {
    // A time budget covers the whole render, bootstrap included, so that
    // methods with costlier bootstraps are not favoured at equal time.
    let budget = match settings.budget {
        MetropolisBudget::Time(t) => MetropolisBudget::Time(t.saturating_sub(report.elapsed)),
        b => b,
    };
    let control = RunControl {
        threads: settings.threads,
        budget,
        stop,
        progress,
        checkpoint,
    };
    let mut result = run_chains(chains, report.normalization, size, control);
    result.elapsed += report.elapsed;
    (result, report)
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
    let (chains, report) = bootstrap_chains(settings, |i, n| {
        MltChain::bootstrap(scene, config, settings.seed, i, n).map(|(chain, b)| {
            (
                MltDriverChain {
                    chain,
                    scene,
                    config: *config,
                },
                b,
            )
        })
    })?;
    let c = scene.camera();
    Ok(run(
        chains,
        report,
        (c.width(), c.height()),
        settings,
        stop,
        progress,
        checkpoint,
    ))
}

/// A full replica-exchange render; `configs[k]` is level k's chain
/// configuration (see [`tempera_kernel::replica::Ladder::level_config`]).
pub fn render_remlt<S: SceneQuery + Sync + ?Sized>(
    scene: &S,
    configs: &[MltConfig],
    settings: &MetropolisSettings,
    stop: &AtomicBool,
    progress: &(dyn Fn(f64) + Sync),
    checkpoint: Option<Checkpoint<'_>>,
) -> Result<(MetropolisResult<EnsembleStats>, BootstrapReport), String> {
    let (chains, report) = bootstrap_chains(settings, |i, n| {
        Ensemble::bootstrap_with(scene, configs, settings.seed, i, n, (n / 16).max(64)).map(
            |(ensemble, b)| {
                (
                    RemltDriverChain {
                        ensemble,
                        scene,
                        configs,
                    },
                    b,
                )
            },
        )
    })?;
    let c = scene.camera();
    Ok(run(
        chains,
        report,
        (c.width(), c.height()),
        settings,
        stop,
        progress,
        checkpoint,
    ))
}

/// The level configurations of the replica method: the paper's ladder for
/// `Levels::Auto`, else `n` levels spaced geometrically from n_M to 2; `base`
/// is level 0's configuration.
pub fn ladder_configs(
    max_glossiness: Option<f32>,
    base: &MltConfig,
    levels: crate::cli::Levels,
) -> Vec<MltConfig> {
    let ladder: tempera_kernel::replica::Ladder = match levels {
        crate::cli::Levels::Auto => tempera_kernel::replica::Ladder::paper(max_glossiness),
        crate::cli::Levels::Count(n) => {
            tempera_kernel::replica::Ladder::with_levels(max_glossiness, n)
        }
    };
    (0..ladder.levels())
        .map(|k| ladder.level_config(k, base))
        .collect()
}
