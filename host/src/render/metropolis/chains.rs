//! The three Metropolis methods as driver chains, and a full render of each.

use super::driver::{Chain, MetropolisResult};
use super::{BootstrapReport, MetropolisSettings, bootstrap_and_run};
use crate::render::Controls;
use crate::render::film::SplatFilm;
use crate::{Error, Result};
use tempera_kernel::mh::{NormalizationEstimate, ProposalStats};
use tempera_kernel::mlt::{self, MltChain, MltConfig, MltStats};
use tempera_kernel::pssmlt::{self, PssmltChain, PssmltConfig};
use tempera_kernel::replica::{Ensemble, EnsembleStats};
use tempera_kernel::{PathTracer, SceneQuery};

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

/// The bootstrap's failure as the host reports it.
fn no_light(e: mlt::BootstrapError) -> Error {
    match e {
        mlt::BootstrapError::NoLightCarryingPath { candidates } => Error::NoLightCarryingPath {
            candidates: candidates.into(),
        },
    }
}

/// A full path-space MLT render.
pub fn render_mlt<S: SceneQuery + Sync + ?Sized>(
    scene: &S,
    config: &MltConfig,
    settings: &MetropolisSettings,
    controls: Controls<'_>,
) -> Result<(MetropolisResult<MltStats>, BootstrapReport)> {
    bootstrap_and_run(scene, settings, controls, |i, n| {
        let (chain, b) =
            MltChain::bootstrap(scene, config, settings.seed, i, n).map_err(no_light)?;
        let chain = MltDriverChain {
            chain,
            scene,
            config: *config,
        };
        Ok((chain, b))
    })
}

/// A full replica-exchange render; `configs[k]` is level k's chain
/// configuration (see [`tempera_kernel::replica::Ladder::level_config`]).
pub fn render_remlt<S: SceneQuery + Sync + ?Sized>(
    scene: &S,
    configs: &[MltConfig],
    settings: &MetropolisSettings,
    controls: Controls<'_>,
) -> Result<(MetropolisResult<EnsembleStats>, BootstrapReport)> {
    bootstrap_and_run(scene, settings, controls, |i, n| {
        let (ensemble, b) =
            Ensemble::bootstrap_with(scene, configs, settings.seed, i, n, (n / 16).max(64))
                .map_err(no_light)?;
        let chain = RemltDriverChain {
            ensemble,
            scene,
            configs,
        };
        Ok((chain, b))
    })
}

/// A full PSSMLT render with `tracer` as the path generator.
pub fn render_pssmlt<S: SceneQuery + Sync + ?Sized>(
    scene: &S,
    tracer: &PathTracer,
    config: &PssmltConfig,
    settings: &MetropolisSettings,
    controls: Controls<'_>,
) -> Result<(MetropolisResult<PssmltStats>, BootstrapReport)> {
    bootstrap_and_run(scene, settings, controls, |i, n| {
        let (chain, b) = PssmltChain::bootstrap(scene, tracer, config, settings.seed, i, n)
            .map_err(|e| match e {
                pssmlt::BootstrapError::NoLightCarryingPath { candidates } => {
                    Error::NoLightCarryingPath {
                        candidates: candidates.into(),
                    }
                }
                pssmlt::BootstrapError::NoCandidates => {
                    Error::NoLightCarryingPath { candidates: 0 }
                }
            })?;
        let chain = PssmltDriverChain {
            chain,
            scene,
            tracer: *tracer,
            config: *config,
        };
        Ok((chain, b))
    })
}
