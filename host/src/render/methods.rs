//! The method table: the one place where a [`Method`] and its
//! [`RenderSettings`] become a driver's settings, a render and its report,
//! for the command line, the benchmarks and the tests alike.

use super::film::{Film, SplatFilm};
use super::metropolis::driver::{LaneTally, lane_count};
use super::metropolis::warmup::{LadderWarmup, WarmupInputs, bright_ladder, feedback_ladder};
use super::metropolis::{
    BootstrapReport, MetropolisResult, MetropolisSettings, render_metropolis_lanes,
};
use super::path_traced::{Passes, merge_lanes, render_path_traced_lanes};
use super::report::{LargeStepShares, LevelReport, MetropolisReport, PathTracedReport, Report};
use super::{Budget, Controls, Levels, Method, PathTracedSettings, RenderSettings};
use super::{Estimator, PerturbationRule, Space};
use crate::image::Image;
use crate::{Error, Result};
use tempera_kernel::{Chain, EnsembleStats};
use tempera_kernel::{DEFAULT_MAX_SEGMENTS, LobeSizes, MltChain, MltConfig};
use tempera_kernel::{Ensemble, EnsembleConfig, Ladder, LevelConfigs, PrimaryEnsemble};
use tempera_kernel::{PathTracer, SceneQuery};
use tempera_kernel::{PssmltChain, PssmltConfig};

/// A finished render.
#[derive(Clone, Debug)]
pub struct Rendered {
    pub image: Image,
    pub report: Report,
    /// Stopped by its controls before the budget was spent.
    pub interrupted: bool,
    /// Bytes of sampler state and films the method held: what the
    /// benchmarks weigh a method's memory by.
    pub state_bytes: usize,
    /// A shard's lanes, kept apart for the merge (`None` for a single run;
    /// `image` is then the shard's lanes alone, which no one should use).
    pub lanes: Option<Lanes>,
}

/// What a shard's lanes accumulated: everything a merge needs besides
/// the other shards' lanes.
#[derive(Clone, Debug)]
pub enum Lanes {
    /// Each lane's film, in lane order.
    PathTraced(Vec<(usize, Film)>),
    Metropolis {
        lanes: Vec<LaneTally>,
        /// The render-wide pool's part of b (every shard draws the same).
        bootstrap: BootstrapReport,
    },
}

/// The lanes of a render with `settings` (the Metropolis methods have at
/// most one per chain).
pub fn render_lanes(settings: &RenderSettings) -> usize {
    if settings.method.is_metropolis() {
        lane_count(settings.threads, metropolis_settings(settings).chains)
    } else {
        settings.threads.max(1)
    }
}

/// Refuses a shard of a render with fewer lanes than shards.
pub fn check_shard(settings: &RenderSettings) -> Result<()> {
    let Some(shard) = settings.shard else {
        return Ok(());
    };
    let lanes = render_lanes(settings);
    let n = shard.count;
    if settings.method.is_metropolis() && lanes < settings.threads.max(1) {
        shard.check_lanes(
            lanes,
            &format!(
                "a render of {} (a lane per chain at most)",
                super::report::count(lanes as u64, "chain")
            ),
            &format!("give --chains {n} or more"),
        )
    } else {
        shard.check_lanes(
            lanes,
            &format!(
                "a render on {} (a lane per thread)",
                super::report::count(lanes as u64, "thread")
            ),
            &format!(
                "give --threads {n} or more (the threads of all shards together: the merged image is that of one run with that --threads)"
            ),
        )
    }
}

/// Renders `scene` with `settings.method`. `max_glossiness` is the scene's
/// n_M (docs/method.md §4), which sets the Metropolis methods' perturbation
/// size and the replica ladder.
pub fn render<S: SceneQuery + Sync + ?Sized>(
    scene: &S,
    max_glossiness: Option<f32>,
    settings: &RenderSettings,
    controls: Controls<'_>,
) -> Result<Rendered> {
    check_shard(settings)?;
    let mut rendered = match settings.method {
        Method::Pt => path_traced(scene, settings, controls),
        Method::Mlt => mlt(scene, max_glossiness, settings, controls)?,
        Method::Remlt => remlt(scene, max_glossiness, settings, controls)?,
        Method::Pssmlt => pssmlt(scene, settings, controls)?,
    };
    if let Report::Metropolis(report) = &mut rendered.report {
        report.large_steps = large_step_shares(settings);
    }
    Ok(rendered)
}

/// The large-step shares `settings` give the kernel (as [`mlt_config`]
/// sets them), `None` for the methods without such large steps.
pub fn large_step_shares(settings: &RenderSettings) -> Option<LargeStepShares> {
    let m = &settings.metropolis;
    matches!(settings.method, Method::Mlt | Method::Remlt).then(|| LargeStepShares {
        light_tracing: m.light_tracing_share(settings.method),
        bidirectional: m.bidirectional_share(settings.method),
    })
}

fn path_traced<S: SceneQuery + Sync + ?Sized>(
    scene: &S,
    settings: &RenderSettings,
    controls: Controls<'_>,
) -> Rendered {
    let driver = PathTracedSettings {
        budget: settings.budget,
        threads: settings.threads,
        seed: settings.seed,
        first_pass: 0,
        tracer: PathTracer::with_max_segments(settings.max_length),
    };
    let passes = Passes {
        lanes: settings.shard.map_or(0..settings.threads.max(1), |s| {
            s.lanes(settings.threads.max(1))
        }),
        ..Passes::all(settings.threads)
    };
    let (films, stats) = render_path_traced_lanes(scene, &driver, &passes, controls);
    let film = merge_lanes(&films);
    let pixels = film.width() as usize * film.height() as usize;
    Rendered {
        image: film.resolve(),
        report: Report::PathTraced(PathTracedReport {
            elapsed: stats.elapsed,
            paths: stats.paths,
            pixels: pixels as u64,
            min_samples: film.min_samples(),
            threads: stats.threads,
            dropped_non_finite: stats.dropped_non_finite,
            light_carrying_paths: stats.light_carrying,
            interrupted: stats.interrupted,
        }),
        interrupted: stats.interrupted,
        // Per thread: a film of sums, squares (3 × f64 each) and a count.
        state_bytes: settings.threads * pixels * 56,
        lanes: settings.shard.map(|_| Lanes::PathTraced(films)),
    }
}

/// The chains of a Metropolis render with `settings`.
pub fn metropolis_chains(settings: &RenderSettings) -> usize {
    settings
        .metropolis
        .chains(settings.method, settings.threads)
}

fn metropolis_settings(settings: &RenderSettings) -> MetropolisSettings {
    let chains = metropolis_chains(settings);
    MetropolisSettings {
        budget: settings.budget,
        threads: settings.threads,
        seed: settings.seed,
        chains,
        bootstrap: settings.metropolis.bootstrap,
        pool_samples: settings.metropolis.splats_bootstrap(settings.method),
    }
}

/// The lanes a shard of a Metropolis render runs (`None`: all).
fn run_lanes(settings: &RenderSettings) -> Option<std::ops::Range<usize>> {
    let lanes = lane_count(settings.threads, metropolis_chains(settings));
    settings.shard.map(|s| s.lanes(lanes))
}

/// Level 0's path-space chain configuration, or why the settings do not fit
/// the chains' path capacity.
fn mlt_config(max_glossiness: Option<f32>, settings: &RenderSettings) -> Result<MltConfig> {
    let mut config = MltConfig::for_scene(max_glossiness);
    config.max_segments = settings.max_length as usize;
    if config.max_segments > DEFAULT_MAX_SEGMENTS {
        return Err(Error::PathTooLong {
            max_length: settings.max_length,
            capacity: DEFAULT_MAX_SEGMENTS,
        });
    }
    if let Some(a) = settings.metropolis.max_angle {
        config.max_angle = a;
    }
    config.lobe_sizes = match settings.metropolis.perturbation {
        PerturbationRule::LevelAngle => None,
        PerturbationRule::PerVertex => Some(LobeSizes::DEFAULT),
    };
    if let Some(p) = settings.metropolis.large_step_probability(settings.method) {
        config.large_step_probability = p;
    }
    // Every level's configuration, the bootstrap pool's and the warm-up's
    // come from this one, so b is estimated with the render's generator.
    config.light_tracing = settings.metropolis.light_tracing_share(settings.method);
    config.bidirectional = settings.metropolis.bidirectional_share(settings.method);
    config.reconnection = settings.metropolis.reconnection_share(settings.method);
    config.caustic = settings.metropolis.caustic;
    Ok(config)
}

/// The report and image every Metropolis method gives alike; the caller
/// adds its levels. `C` is the method's chain type, for the state size.
fn metropolis_rendered<C, St>(
    sharded: bool,
    method: Method,
    scene: &(impl SceneQuery + ?Sized),
    settings: &MetropolisSettings,
    (result, bootstrap): (MetropolisResult<St>, BootstrapReport),
    levels: impl FnOnce(&St, &mut MetropolisReport, &BootstrapReport),
) -> Rendered {
    let mut report = MetropolisReport {
        method: method.name(),
        elapsed: result.elapsed,
        mutations: result.mutations,
        threads: settings.threads,
        chains: settings.chains,
        normalization: result.normalization,
        bootstrap: bootstrap.normalization,
        bootstrap_light_carrying: bootstrap.light_carrying,
        bootstrap_elapsed: bootstrap.elapsed,
        bootstrap_in_picture: bootstrap.sampled_draws,
        levels: Vec::new(),
        swaps: Vec::new(),
        glossy_swaps: Vec::new(),
        sharp_swaps: None,
        rough_weights: Vec::new(),
        round_trips: None,
        lineage: Vec::new(),
        arrivals: 0,
        ladder_warmup: None,
        dropped_non_finite: 0,
        large_steps: None,
        started_from_colder: bootstrap.started_from_colder.clone(),
    };
    levels(&result.stats, &mut report, &bootstrap);
    let c = scene.camera();
    let pixels = c.width() as usize * c.height() as usize;
    // Per thread: a film of RGB sums (3 × f64).
    let films = settings.threads * (std::mem::size_of::<SplatFilm>() + pixels * 24);
    Rendered {
        image: result.image,
        report: Report::Metropolis(Box::new(report)),
        interrupted: result.interrupted,
        state_bytes: settings.chains * std::mem::size_of::<C>() + films,
        lanes: sharded.then_some(Lanes::Metropolis {
            lanes: result.lanes,
            bootstrap,
        }),
    }
}

fn mlt<S: SceneQuery + Sync + ?Sized>(
    scene: &S,
    max_glossiness: Option<f32>,
    settings: &RenderSettings,
    controls: Controls<'_>,
) -> Result<Rendered> {
    let config = mlt_config(max_glossiness, settings)?;
    let ladder = Ladder::with_levels(max_glossiness, 1);
    if settings.metropolis.space == Space::Primary {
        let levels = ladder.level_configs(&config, None);
        return ensemble::<_, PrimaryEnsemble>(
            scene,
            Method::Mlt,
            &ladder,
            levels,
            LadderWarmup::default(),
            settings,
            controls,
        );
    }
    // A one-level path-space ensemble is this chain on the same numbers
    // (tests/tests/remlt.rs, `one_level_is_exactly_mlt`) and has the
    // estimators' choice, which the chain alone does not.
    if settings.metropolis.estimator(Method::Mlt) == Estimator::Combined {
        let levels = ladder.level_configs(&config, settings.metropolis.max_angle);
        return ensemble::<_, Ensemble>(
            scene,
            Method::Mlt,
            &ladder,
            levels,
            LadderWarmup::default(),
            settings,
            controls,
        );
    }
    let driver = metropolis_settings(settings);
    let result = render_metropolis_lanes::<_, MltChain>(
        scene,
        &config,
        &driver,
        run_lanes(settings),
        controls,
    )?;
    Ok(metropolis_rendered::<MltChain, _>(
        settings.shard.is_some(),
        Method::Mlt,
        scene,
        &driver,
        result,
        |stats, report, _| {
            report.levels.push(LevelReport {
                glossiness: max_glossiness,
                glossiness_scale: 1.0,
                max_angle: config.lobe_sizes.is_none().then_some(config.max_angle),
                proposals: vec![
                    ("large step", stats.large_step),
                    ("perturbation", stats.perturbation),
                ],
                b: None,
            });
        },
    ))
}

fn remlt<S: SceneQuery + Sync + ?Sized>(
    scene: &S,
    max_glossiness: Option<f32>,
    settings: &RenderSettings,
    controls: Controls<'_>,
) -> Result<Rendered> {
    let base = mlt_config(max_glossiness, settings)?;
    let mut warmup = LadderWarmup::default();
    let inputs = WarmupInputs {
        scene,
        max_glossiness,
        base: &base,
        level0_max_angle: settings.metropolis.max_angle,
        seed: settings.seed,
        threads: settings.threads,
        stop: controls.stop,
    };
    let ladder: Ladder = match settings.metropolis.levels {
        Levels::Auto => Ladder::paper(max_glossiness),
        Levels::AtMost(n) => Ladder::paper_at_most(max_glossiness, n),
        Levels::Count(n) => Ladder::with_levels(max_glossiness, n),
        Levels::Blend(w) => Ladder::blended(max_glossiness, w.weights()),
        // The warm-up's path-space ensembles place the ladder for either
        // space: a swap's acceptance reads only the paths' targets, whose
        // distribution at each level is f*_k in both.
        Levels::Feedback(target) => {
            let (ladder, f) = feedback_ladder(&inputs, target);
            warmup.feedback = Some(f);
            ladder
        }
        // b_k is the level's, whichever space its chain moves in.
        Levels::Bright(share) => {
            let (ladder, c) = bright_ladder(&inputs, share);
            warmup.cut = Some(c);
            ladder
        }
    };
    // The angle given is level 0's; the others keep their ratio to it.
    let levels = ladder.level_configs(&base, settings.metropolis.max_angle);
    match settings.metropolis.space {
        Space::Path => ensemble::<_, Ensemble>(
            scene,
            Method::Remlt,
            &ladder,
            levels,
            warmup,
            settings,
            controls,
        ),
        Space::Primary => ensemble::<_, PrimaryEnsemble>(
            scene,
            Method::Remlt,
            &ladder,
            levels,
            warmup,
            settings,
            controls,
        ),
    }
}

/// A render by ensembles of type `C` on `levels` of `ladder`: remlt in
/// either space, or mlt in primary sample space (one level). `warmup`
/// is the warm-up that placed the ladder, if one did: its time is the
/// render's, as the bootstrap's is.
fn ensemble<S, C>(
    scene: &S,
    method: Method,
    ladder: &Ladder,
    levels: LevelConfigs,
    warmup: LadderWarmup,
    settings: &RenderSettings,
    controls: Controls<'_>,
) -> Result<Rendered>
where
    S: SceneQuery + Sync + ?Sized,
    C: Chain<Config = EnsembleConfig, Stats = EnsembleStats> + Send,
    C::Candidate: Send + Sync,
{
    let config = EnsembleConfig {
        levels,
        swaps: settings.metropolis.swaps,
        estimator: settings.metropolis.estimator(settings.method),
        level0_moves: settings.metropolis.level0_moves(settings.method),
        path_moves: settings.metropolis.path_moves_share(settings.method),
        independent: settings.metropolis.independent,
        chain_weight: settings.metropolis.chain_weight(settings.method),
    };
    let mixture = settings.metropolis.estimator(settings.method).is_mixture();
    let primary = settings.metropolis.space == Space::Primary;
    let path_moves = primary && settings.metropolis.path_moves_share(settings.method) > 0.0;
    let configs = &config.levels;
    let mut driver = metropolis_settings(settings);
    let warmup_time = warmup.elapsed();
    if let Budget::Time(t) = driver.budget {
        driver.budget = Budget::Time(t.saturating_sub(warmup_time));
    }
    let mut result =
        render_metropolis_lanes::<_, C>(scene, &config, &driver, run_lanes(settings), controls)?;
    result.0.elapsed += warmup_time;
    Ok(metropolis_rendered::<C, _>(
        settings.shard.is_some(),
        method,
        scene,
        &driver,
        result,
        |stats, report, bootstrap| {
            for (k, c) in configs.iter().enumerate() {
                let b = mixture.then(|| {
                    let mut b = bootstrap.levels.get(k).copied().unwrap_or_default();
                    b.merge(&stats.normalization[k]);
                    b
                });
                let chain_step = if primary {
                    "small step"
                } else {
                    "perturbation"
                };
                report.levels.push(LevelReport {
                    glossiness: ladder.max_glossiness.map(|_| ladder.glossiness[k]),
                    glossiness_scale: c.relaxation.glossiness_scale(),
                    max_angle: (!primary && c.lobe_sizes.is_none()).then_some(c.max_angle),
                    proposals: [
                        ("large step", stats.levels[k].large_step),
                        (chain_step, stats.levels[k].perturbation),
                        ("path perturbation", stats.levels[k].path_perturbation),
                    ]
                    .into_iter()
                    .take(if path_moves { 3 } else { 2 })
                    .collect(),
                    b,
                });
            }
            if method == Method::Remlt {
                let pairs = configs.len().saturating_sub(1);
                report.swaps = stats.swaps[..pairs].to_vec();
                report.glossy_swaps = stats.glossy_swaps[..pairs].to_vec();
                report.sharp_swaps = (pairs > 0).then(|| Box::new(stats.sharp_swaps));
                report.rough_weights = ladder.rough_weights.to_vec();
                report.round_trips = Some(stats.round_trips);
                if pairs > 0 {
                    report.lineage = stats.lineage.level0_moves[..configs.len()].to_vec();
                    report.arrivals = stats.lineage.arrivals;
                }
                if warmup != LadderWarmup::default() {
                    report.ladder_warmup = Some(Box::new(warmup));
                }
            }
        },
    ))
}

fn pssmlt<S: SceneQuery + Sync + ?Sized>(
    scene: &S,
    settings: &RenderSettings,
    controls: Controls<'_>,
) -> Result<Rendered> {
    let mut config = PssmltConfig {
        tracer: PathTracer::with_max_segments(settings.max_length),
        ..PssmltConfig::default()
    };
    if let Some(p) = settings.metropolis.large_step_probability(settings.method) {
        config.large_step_probability = p;
    }
    config.estimator = settings.metropolis.estimator(settings.method);
    let driver = metropolis_settings(settings);
    let result = render_metropolis_lanes::<_, PssmltChain>(
        scene,
        &config,
        &driver,
        run_lanes(settings),
        controls,
    )?;
    Ok(metropolis_rendered::<PssmltChain, _>(
        settings.shard.is_some(),
        Method::Pssmlt,
        scene,
        &driver,
        result,
        |stats, report, _| {
            report.levels.push(LevelReport {
                glossiness: None,
                glossiness_scale: 1.0,
                max_angle: None,
                proposals: vec![("large step", stats.large), ("small step", stats.small)],
                b: None,
            });
            report.dropped_non_finite = stats.dropped_non_finite;
        },
    ))
}
