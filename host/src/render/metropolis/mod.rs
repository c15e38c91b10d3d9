//! The Metropolis methods' driver: bootstrap the chains ([`bootstrap`]),
//! run them on threads ([`driver`]). Path-space MLT, the replica ensemble
//! and PSSMLT are all a kernel [`Chain`]; nothing here knows which.

pub mod bootstrap;
pub mod driver;
pub mod pool;
pub mod warmup;

pub use bootstrap::BootstrapReport;
pub use driver::MetropolisResult;

use super::{Budget, Controls};
use crate::Result;
use driver::run_chains;
use tempera_kernel::{Chain, SceneQuery};

/// How a Metropolis render is run, whatever the method.
#[derive(Clone, Copy, Debug)]
pub struct MetropolisSettings {
    /// Per pixel: mutations (a replica sweep counts its level-0 moves).
    pub budget: Budget,
    pub threads: usize,
    pub seed: u64,
    /// Independent chains in all (spread over the threads).
    pub chains: usize,
    /// Level-0 bootstrap candidates in all; `None` = adaptive (see
    /// [`bootstrap::bootstrap_chains`]).
    pub bootstrap: Option<u64>,
    /// The pool's level-0 draws join the picture as independent samples
    /// where the chains splat their large steps as such (docs/method.md
    /// §23); otherwise they only estimate b and start the chains.
    pub pool_samples: bool,
}

/// A full Metropolis render with chains of type `C` (path-space MLT, a
/// replica ensemble or PSSMLT) configured by `config`, on a film the size
/// of `scene`'s camera.
pub fn render_metropolis<S, C>(
    scene: &S,
    config: &C::Config,
    settings: &MetropolisSettings,
    controls: Controls<'_>,
) -> Result<(MetropolisResult<C::Stats>, BootstrapReport)>
where
    S: SceneQuery + Sync + ?Sized,
    C: Chain + Send,
    C::Config: Sync,
    C::Candidate: Send + Sync,
{
    render_metropolis_lanes::<S, C>(scene, config, settings, None, controls)
}

/// [`render_metropolis`] running only the lanes `run` of the render (a
/// shard, [`driver::run_chains`]); the pool is the whole render's.
pub fn render_metropolis_lanes<S, C>(
    scene: &S,
    config: &C::Config,
    settings: &MetropolisSettings,
    run: Option<std::ops::Range<usize>>,
    controls: Controls<'_>,
) -> Result<(MetropolisResult<C::Stats>, BootstrapReport)>
where
    S: SceneQuery + Sync + ?Sized,
    C: Chain + Send,
    C::Config: Sync,
    C::Candidate: Send + Sync,
{
    // A shard draws the whole render's pool on its own threads, one per
    // lane it runs, not on the render's: without a deadline the pool is the
    // same on any number of threads, and a shard of a render of hundreds of
    // threads would otherwise hold hundreds of batches at once.
    let pool_settings = MetropolisSettings {
        threads: run.as_ref().map_or(settings.threads, |r| r.len().max(1)),
        ..*settings
    };
    let (chains, pool, report) = bootstrap::bootstrap_chains::<S, C>(
        scene,
        config,
        &pool_settings,
        run.is_none(),
        &controls,
    )?;
    // A time budget covers the whole render, bootstrap included, so that
    // methods with costlier bootstraps are not favoured at equal time.
    let budget = match settings.budget {
        Budget::Time(t) => Budget::Time(t.saturating_sub(report.elapsed)),
        b => b,
    };
    let mut result = run_chains(
        scene,
        chains,
        report.normalization,
        pool,
        settings.threads,
        run,
        budget,
        controls,
    );
    result.elapsed += report.elapsed;
    Ok((result, report))
}
