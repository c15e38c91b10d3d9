//! The Metropolis methods' driver: bootstrap the chains
//! ([`bootstrap`]), run them on threads ([`driver`]); [`chains`] adapts
//! path-space MLT, the replica ensemble and PSSMLT to it.

pub mod bootstrap;
pub mod chains;
pub mod driver;

pub use bootstrap::BootstrapReport;
pub use chains::{PssmltStats, render_mlt, render_pssmlt, render_remlt};
pub use driver::{Chain, MetropolisResult};

use super::{Budget, Controls};
use crate::Result;
use driver::run_chains;
use tempera_kernel::SceneQuery;
use tempera_kernel::mh::NormalizationEstimate;

/// How a Metropolis render is run, whatever the method.
#[derive(Clone, Copy, Debug)]
pub struct MetropolisSettings {
    /// Per pixel: mutations (sweeps, for a replica ensemble).
    pub budget: Budget,
    pub threads: usize,
    pub seed: u64,
    /// Independent chains in all (spread over the threads).
    pub chains: usize,
    /// Bootstrap candidates in all; `None` = adaptive (see
    /// [`bootstrap::bootstrap_chains`]).
    pub bootstrap: Option<u64>,
}

/// Bootstraps chains with `start(i, candidates)` and runs them on a film the
/// size of `scene`'s camera.
fn bootstrap_and_run<S: SceneQuery + ?Sized, C: Chain>(
    scene: &S,
    settings: &MetropolisSettings,
    controls: Controls<'_>,
    start: impl Fn(u64, u32) -> Result<(C, NormalizationEstimate)> + Sync,
) -> Result<(MetropolisResult<C::Stats>, BootstrapReport)> {
    let (chains, report) = bootstrap::bootstrap_chains(settings, start)?;
    // A time budget covers the whole render, bootstrap included, so that
    // methods with costlier bootstraps are not favoured at equal time.
    let budget = match settings.budget {
        Budget::Time(t) => Budget::Time(t.saturating_sub(report.elapsed)),
        b => b,
    };
    let c = scene.camera();
    let mut result = run_chains(
        chains,
        report.normalization,
        (c.width(), c.height()),
        settings.threads,
        budget,
        controls,
    );
    result.elapsed += report.elapsed;
    Ok((result, report))
}
