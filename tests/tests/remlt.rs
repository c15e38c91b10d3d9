//! Replica exchange against independent references: it converges to the
//! path tracer, one level is exactly MLT, swaps only permute paths and keep
//! every level's cached evaluation right.

mod convergence;

use convergence::{assert_converges, default_image, metropolis_image, scene};
use std::sync::atomic::AtomicBool;
use tempera::render::metropolis::{MetropolisSettings, render_metropolis};
use tempera::render::{Budget, Controls};
use tempera_kernel::path_space::{independent_pdf, measurement_contribution};
use tempera_kernel::{
    Chain, Ensemble, EnsembleConfig, Estimator, Ladder, LevelConfigs, LobeSizes, MltChain,
    MltConfig, NoSplat, PrimaryEnsemble, SceneQuery, SwapSchedule,
};

fn ladder_configs(max_glossiness: Option<f32>, base: &MltConfig) -> LevelConfigs {
    Ladder::paper(max_glossiness).level_configs(base, None)
}

fn paper_ensemble(levels: &LevelConfigs) -> EnsembleConfig {
    EnsembleConfig::new(levels.clone())
}

#[test]
fn remlt_converges_to_the_path_tracer() {
    for name in ["cornell-sphere", "paper", "paper-mirror"] {
        let (scene, config, n_max) = scene(name, 32, 32);
        let configs = ladder_configs(n_max, &config);
        assert!(configs.len() >= 2, "{name} should have a ladder");
        let ensemble = paper_ensemble(&configs);
        assert_converges(name, &scene, |seed| {
            metropolis_image::<_, Ensemble>(&scene, &ensemble, seed, 48)
        });
        scene.assert_clean();
    }
}

/// The non-reversible even/odd swap schedule converges to the path tracer
/// too (each swap keeps the joint target; so does their alternation).
///
/// At 192 mutations per pixel, not 48: at 48 an 8×8 block's estimate is
/// skewed to the right (the block on the red wall below the left sphere,
/// 64 seeds: median 4% below the mean), so 16 seeds that draw none of its
/// rare bright paths come out low with a small spread. When the generator's
/// extend probability changed (docs/method.md §16) the first 16 seeds did,
/// here and in `primary_space_chains_with_path_moves_converge_to_the_path_tracer`
/// (both 11% low in that block, 4.2σ, against a 2048-sample reference 3.8%
/// high there), where 128 other seeds at 384 put the same block at
/// 0.9965 ± 0.007 of a 32 768-sample path-traced value and the image at
/// 1.0003. A longer chain is less skewed and the same bounds hold it
/// tighter.
#[test]
fn remlt_with_even_odd_swaps_converges_to_the_path_tracer() {
    let (scene, config, n_max) = scene("paper", 32, 32);
    let ensemble = EnsembleConfig {
        levels: ladder_configs(n_max, &config),
        swaps: SwapSchedule::EvenOdd,
        ..EnsembleConfig::default()
    };
    assert_converges("paper (even/odd swaps)", &scene, |seed| {
        metropolis_image::<_, Ensemble>(&scene, &ensemble, seed, 192)
    });
}

/// The mixture estimator (every level's chain samples, balance-heuristic
/// weights over the levels' targets with estimated b_k) converges to the
/// path tracer: a wrong weight, a level's b_k off, or a swap that leaves a
/// path's cached values behind would show as a bias here.
///
/// Twice the paper estimator's mutations: every level's chain is splatted
/// from its first sweep, so the relaxed levels' start-up bias (their starts
/// are resampled from a sixteenth of the bootstrap pool) enters the image.
/// Measured on cornell-sphere at 32×32, 8 chains, 16 seeds: the image
/// mean is +0.66% ± 0.26% (paper estimator) and +0.86% ± 0.36% (mixture)
/// off at 48 mutations per pixel, +0.27% ± 0.22% and +0.27% ± 0.28% at 384
/// (8 seeds): a bias that shrinks with the run, as a start-up bias does,
/// and the same for both estimators.
#[test]
fn remlt_with_the_mixture_estimator_converges_to_the_path_tracer() {
    for name in ["cornell-sphere", "paper", "paper-mirror"] {
        let (scene, config, n_max) = scene(name, 32, 32);
        let ensemble = EnsembleConfig {
            estimator: Estimator::Mixture,
            ..paper_ensemble(&ladder_configs(n_max, &config))
        };
        assert_converges(&format!("{name} (mixture)"), &scene, |seed| {
            metropolis_image::<_, Ensemble>(&scene, &ensemble, seed, 96)
        });
        scene.assert_clean();
    }
}

/// Every level's chain in primary sample space, paths handed between levels
/// by inverting the receiving level's generator (docs/method.md §9): a
/// preimage drawn from the wrong distribution (a lobe or a technique chosen
/// other than in proportion to its density), numbers that do not make the
/// path, or a swap accepted on anything but the paths' targets would show
/// here as a bias. One level is PSSMLT over the path generator (`mlt
/// --space primary`).
#[test]
fn remlt_in_primary_sample_space_converges_to_the_path_tracer() {
    for name in ["cornell-sphere", "paper", "paper-mirror"] {
        let (scene, config, n_max) = scene(name, 32, 32);
        let ensemble = paper_ensemble(&ladder_configs(n_max, &config));
        assert_converges(&format!("{name} (primary space)"), &scene, |seed| {
            metropolis_image::<_, PrimaryEnsemble>(&scene, &ensemble, seed, 48)
        });
        scene.assert_clean();
    }
    let (scene, config, n_max) = scene("paper", 32, 32);
    let one_level = paper_ensemble(&LevelConfigs::from_slice(&[config]).unwrap());
    assert_converges("paper (primary space, one level)", &scene, |seed| {
        metropolis_image::<_, PrimaryEnsemble>(&scene, &one_level, seed, 48)
    });
    // The mixture estimator over primary-space levels; its mutations as in
    // the path-space mixture's test (start-up bias of the relaxed levels).
    let mixture = EnsembleConfig {
        estimator: Estimator::Mixture,
        ..paper_ensemble(&ladder_configs(n_max, &config))
    };
    assert_converges("paper (primary space, mixture)", &scene, |seed| {
        metropolis_image::<_, PrimaryEnsemble>(&scene, &mixture, seed, 96)
    });
    scene.assert_clean();
}

/// Level 0 moving several times per sweep, the relaxed levels once
/// (docs/method.md §10), converges to the path tracer with both estimators
/// and in both spaces: a sweep that miscounts its level-0 steps, or a
/// mixture whose weights or pooled b_k ignore the levels' unequal move
/// counts, would scale the image or its glossy parts.
#[test]
fn remlt_with_more_level0_moves_converges_to_the_path_tracer() {
    let (scene, config, n_max) = scene("paper", 32, 32);
    let base = EnsembleConfig {
        level0_moves: 6,
        ..paper_ensemble(&ladder_configs(n_max, &config))
    };
    assert_converges("paper (6 level-0 moves)", &scene, |seed| {
        metropolis_image::<_, Ensemble>(&scene, &base, seed, 48)
    });
    let mixture = EnsembleConfig {
        estimator: Estimator::Mixture,
        ..base.clone()
    };
    assert_converges("paper (6 level-0 moves, mixture)", &scene, |seed| {
        metropolis_image::<_, Ensemble>(&scene, &mixture, seed, 96)
    });
    assert_converges(
        "paper (6 level-0 moves, mixture, primary space)",
        &scene,
        |seed| metropolis_image::<_, PrimaryEnsemble>(&scene, &mixture, seed, 96),
    );
    scene.assert_clean();
}

/// Primary-space chains that also make path-space perturbations (the new
/// path's numbers drawn by inverting the generator, docs/method.md §11)
/// converge to the path tracer: one level with half its moves in path
/// space, and the ladder with the mixture estimator. A move splatted with
/// the wrong weight or accepted on the wrong ratio would show here as a
/// bias. Keeping the old numbers after a move did not (measured: it passed
/// this test); the kernel's `every_level_keeps_numbers_that_make_its_path`
/// catches that. The ladder at four times the mutations of the other
/// mixture checks, for the reason
/// `remlt_with_even_odd_swaps_converges_to_the_path_tracer` gives.
#[test]
fn primary_space_chains_with_path_moves_converge_to_the_path_tracer() {
    let (scene, config, n_max) = scene("paper", 32, 32);
    let one_level = EnsembleConfig {
        path_moves: 0.5,
        ..paper_ensemble(&LevelConfigs::from_slice(&[config]).unwrap())
    };
    assert_converges("paper (primary space, path moves)", &scene, |seed| {
        metropolis_image::<_, PrimaryEnsemble>(&scene, &one_level, seed, 48)
    });
    let mixture = EnsembleConfig {
        estimator: Estimator::Mixture,
        path_moves: 0.3,
        level0_moves: 3,
        ..paper_ensemble(&ladder_configs(n_max, &config))
    };
    assert_converges(
        "paper (primary-space ladder, path moves, mixture)",
        &scene,
        |seed| metropolis_image::<_, PrimaryEnsemble>(&scene, &mixture, seed, 384),
    );
    scene.assert_clean();
}

/// Per-vertex perturbation sizes at every level (each level's glossy
/// widths at its own glossiness) converge to the path tracer too.
/// Light-traced large steps at every level (docs/method.md §12): each
/// level draws half its independent paths from the emitters at its own
/// glossiness and weighs them by the mixture density, in the large steps'
/// acceptance, in b and (with the mixture estimator) in every level's
/// pooled b_j and the balance heuristic's generator terms.
#[test]
fn remlt_with_light_tracing_converges_to_the_path_tracer() {
    let (scene, config, n_max) = scene("paper", 32, 32);
    let config = MltConfig {
        light_tracing: 0.5,
        ..config
    };
    // The mixture estimator uses every density the paper's does and more
    // (one run of it: the convergence renders are the suite's slowest).
    let ensemble = EnsembleConfig {
        estimator: Estimator::Mixture,
        ..paper_ensemble(&ladder_configs(n_max, &config))
    };
    assert_converges("paper (light tracing, mixture)", &scene, |seed| {
        metropolis_image::<_, Ensemble>(&scene, &ensemble, seed, 48)
    });
    scene.assert_clean();
}

/// Light tracing in primary sample space: each level's numbers map
/// through the one-sample mixture of the two generators (the first number
/// chooses), and a path handed to a level by a swap or a path-space move
/// gets numbers of the technique chosen by its density share. A technique
/// chosen in any other proportion, or numbers that make another path,
/// would show here as a bias (the paper's estimator: level 0's chain and
/// its swaps alone make the image).
#[test]
fn remlt_in_primary_space_with_light_tracing_converges_to_the_path_tracer() {
    let (scene, config, n_max) = scene("paper", 32, 32);
    let config = MltConfig {
        light_tracing: 0.5,
        ..config
    };
    let ensemble = EnsembleConfig {
        path_moves: 0.3,
        ..paper_ensemble(&ladder_configs(n_max, &config))
    };
    assert!(ensemble.levels.iter().all(|c| c.light_tracing == 0.5));
    assert_converges("paper (primary space, light tracing)", &scene, |seed| {
        metropolis_image::<_, PrimaryEnsemble>(&scene, &ensemble, seed, 48)
    });
    scene.assert_clean();
}

/// The connection technique in primary sample space: a level's first
/// number chooses among three techniques, and a handed path's numbers are
/// the connection technique's, with its split drawn by its share of the
/// summed density, in proportion to that technique's share of the
/// mixture's.
#[test]
fn remlt_in_primary_space_with_connections_converges_to_the_path_tracer() {
    let (scene, config, n_max) = scene("paper", 32, 32);
    let config = MltConfig {
        light_tracing: 0.25,
        bidirectional: 0.35,
        ..config
    };
    let ensemble = EnsembleConfig {
        path_moves: 0.3,
        ..paper_ensemble(&ladder_configs(n_max, &config))
    };
    assert!(ensemble.levels.iter().all(|c| c.bidirectional == 0.35));
    assert_converges("paper (primary space, connections)", &scene, |seed| {
        metropolis_image::<_, PrimaryEnsemble>(&scene, &ensemble, seed, 48)
    });
    scene.assert_clean();
}

/// Level 0's large steps splatted as independent samples next to its chain
/// (kernel/src/combined.rs), in primary space with light tracing and path
/// moves (the weights of every kind of level-0 step: small and large steps,
/// path moves, swaps) and in path space (a swapped-in path's generator
/// density is evaluated at level 0 for its weight). A weight read from the
/// wrong level's density, a large step splatted at another rate than the
/// film resolves it, or a chain part scaled without b is a bias here.
#[test]
fn remlt_with_large_steps_combined_converges_to_the_path_tracer() {
    let (scene, config, n_max) = scene("paper", 32, 32);
    let config = MltConfig {
        light_tracing: 0.25,
        ..config
    };
    let primary = EnsembleConfig {
        estimator: Estimator::Combined,
        path_moves: 0.3,
        level0_moves: 3,
        ..paper_ensemble(&ladder_configs(n_max, &config))
    };
    // At 192 mutations per pixel, not 48: when the bootstrap's paths
    // joined the picture (docs/method.md §23) seeds 0–15 put block 8 (third
    // row, first column) 8σ low (0.0424 against 0.0474). Over 48 seeds at
    // 48 that block is 0.966 ± 0.012 of a 32 768-sample path tracer with
    // the pool's paths and 0.939 ± 0.023 without, median 0.93–0.94: skewed
    // low in short runs either way, the pool's narrower spread tightening
    // the bound; at 192, seeds 0–31, 0.999 ± 0.015 and 1.013 ± 0.023.
    assert_converges("paper (primary space, combined)", &scene, |seed| {
        metropolis_image::<_, PrimaryEnsemble>(&scene, &primary, seed, 192)
    });
    // At 192 mutations per pixel, not 48: at 48 seeds 0–15 put block 0
    // (a corner of the ceiling) 4.9σ low (0.0299 against the path
    // tracer's 0.0354), while seeds 16–31 at 48 pass, seeds 0–15 pass at
    // 192, and so does the paper's estimator on the same settings at 48
    // with either seed set: a short run's seed means skewed low where rare
    // paths carry a block (as in tests/tests/mlt.rs, per-vertex sizes), not
    // a bias, which would stay as the runs grow.
    let path = EnsembleConfig {
        estimator: Estimator::Combined,
        ..paper_ensemble(&ladder_configs(n_max, &config))
    };
    assert_converges("paper (path space, combined)", &scene, |seed| {
        metropolis_image::<_, Ensemble>(&scene, &path, seed, 192)
    });
    scene.assert_clean();
}

/// The mixture estimator with every level's large steps as independent
/// samples (docs/method.md §20) converges to the path tracer, through the
/// render the command line runs: in path space on the paper's ladder
/// (light-traced large steps, so each generator density is a mixture of
/// two techniques) and on the blended ladder with every level moving once
/// a sweep (the relaxed levels' samples then a third and more of the
/// picture), and in primary space with path moves (whose share is not a
/// large step's). A generator term with the wrong rate, a level's density
/// at the wrong glossiness, an independent splat at the wrong scale or a
/// swap that leaves a path's densities behind would show here as a bias.
/// 96 mutations per pixel, the other mixture checks' (the relaxed levels'
/// start-up bias enters the picture from the first sweep), 384 in path
/// space: the path-space case ran in primary space until it set its space
/// (the default is primary), and at 96 its first 16 seeds put the image
/// mean 1.4% ± 0.8% high, where 64 other seeds gave 0.9986 ± 0.0028 of a
/// path tracer of 64 × 384 samples; at 384 the same 16 seeds give
/// 1.0013 ± 0.0032 (at 192, 1.0086 ± 0.0046).
#[test]
fn remlt_with_every_levels_large_steps_converges_to_the_path_tracer() {
    use tempera::render::{BlendWeights, Levels, Method, Space};
    use tempera_kernel::Estimator::MixtureCombined;
    let (scene, _, n_max) = scene("paper", 32, 32);
    let image = |seed, per_pixel, options: &dyn Fn(&mut tempera::render::MetropolisOptions)| {
        convergence::image_with(&scene, n_max, Method::Remlt, seed, per_pixel, |m| {
            m.estimator = Some(MixtureCombined);
            options(m)
        })
    };
    assert_converges("paper (mixture-combined, path space)", &scene, |seed| {
        image(seed, 384, &|m| {
            m.space = Space::Path;
            m.light_tracing = Some(0.25);
            m.level0_moves = Some(3);
        })
    });
    assert_converges("paper (mixture-combined, blend, R = 1)", &scene, |seed| {
        image(seed, 96, &|m| {
            m.levels = Levels::Blend(BlendWeights::DEFAULT);
            m.level0_moves = Some(1);
        })
    });
    assert_converges("paper (mixture-combined, primary space)", &scene, |seed| {
        image(seed, 96, &|m| {
            m.space = Space::Primary;
            m.path_moves = Some(0.3);
            m.level0_moves = Some(3);
        })
    });
    scene.assert_clean();
}

#[test]
fn remlt_with_per_vertex_sizes_converges_to_the_path_tracer() {
    let (scene, config, n_max) = scene("paper", 32, 32);
    let base = MltConfig {
        lobe_sizes: Some(LobeSizes::DEFAULT),
        ..config
    };
    let ensemble = paper_ensemble(&ladder_configs(n_max, &base));
    assert!(ensemble.levels.iter().all(|c| c.lobe_sizes.is_some()));
    assert_converges("paper (per-vertex sizes)", &scene, |seed| {
        metropolis_image::<_, Ensemble>(&scene, &ensemble, seed, 48)
    });
    scene.assert_clean();
}

/// With one level, the ensemble is the MLT chain: same random numbers,
/// same moves, bit-identical image.
#[test]
fn one_level_is_exactly_mlt() {
    let (scene, config, _) = scene("paper", 16, 16);
    let settings = MetropolisSettings {
        budget: Budget::PerPixel(32),
        threads: 2,
        seed: 12,
        chains: 4,
        bootstrap: None,
        pool_samples: true,
    };
    let stop = AtomicBool::new(false);
    let (mlt, _) =
        render_metropolis::<_, MltChain>(&scene, &config, &settings, Controls::new(&stop)).unwrap();
    let one_level = paper_ensemble(&LevelConfigs::from_slice(&[config]).unwrap());
    let (remlt, _) =
        render_metropolis::<_, Ensemble>(&scene, &one_level, &settings, Controls::new(&stop))
            .unwrap();
    assert_eq!(mlt.image, remlt.image);
    assert_eq!(mlt.normalization, remlt.normalization);
    // The mixture estimator over one level is MLT's too (its weight is
    // f*_0 / f*_0 = 1 exactly).
    let one_level_mixture = EnsembleConfig {
        estimator: Estimator::Mixture,
        ..one_level.clone()
    };
    let (mixture, _) = render_metropolis::<_, Ensemble>(
        &scene,
        &one_level_mixture,
        &settings,
        Controls::new(&stop),
    )
    .unwrap();
    assert_eq!(mlt.image, mixture.image);
    assert_eq!(mlt.normalization, mixture.normalization);
    assert_eq!(mlt.stats, remlt.stats.levels[0]);
    // The combined estimator without large steps is the chain alone (both
    // weights are then 1 and 0 exactly); with them it is another picture
    // of the same moves.
    let chain_only = |estimator, large_step_probability| {
        let config = MltConfig {
            large_step_probability,
            ..config
        };
        let ensemble = EnsembleConfig {
            estimator,
            ..paper_ensemble(&LevelConfigs::from_slice(&[config]).unwrap())
        };
        render_metropolis::<_, Ensemble>(&scene, &ensemble, &settings, Controls::new(&stop))
            .unwrap()
            .0
    };
    let (plain, combined) = (
        chain_only(Estimator::Level0, 0.0),
        chain_only(Estimator::Combined, 0.0),
    );
    assert_eq!(plain.image, combined.image);
    assert_eq!(plain.stats, combined.stats);
    let combined = chain_only(Estimator::Combined, config.large_step_probability);
    assert_ne!(mlt.image, combined.image);
    assert_eq!(mlt.stats, combined.stats.levels[0]);
    scene.assert_clean();
}

fn check_levels<S: SceneQuery>(scene: &S, e: &Ensemble, configs: &[MltConfig]) {
    for (k, state) in e.states().iter().enumerate() {
        let f = state.path.target;
        assert!(f > 0.0 && f.is_finite(), "level {k}: f* = {f}");
        let fresh =
            measurement_contribution(scene, &state.path.vertices, configs[k].relaxation, false)
                .map_or(0.0, |e| e.target);
        assert!(
            (fresh - f).abs() <= 1e-5 * f,
            "level {k}: cached {f}, fresh {fresh}"
        );
        let p = independent_pdf(scene, &state.path.vertices, &configs[k]);
        assert!(
            (p - state.pdf).abs() <= 1e-5 * p,
            "level {k}: cached pdf {}, fresh {p}",
            state.pdf
        );
    }
}

/// A swap exchanges two levels' paths and nothing else: the multiset of
/// paths is unchanged, and each path's cached f and p are its new level's.
/// (Also with light-traced large steps, whose density every level caches
/// as the mixture of both generators' at its glossiness.)
#[test]
fn swaps_only_permute_and_keep_evaluations_right() {
    let (scene, config, n_max) = scene("paper", 16, 16);
    for light_tracing in [0.0, 0.5] {
        let config = MltConfig {
            light_tracing,
            ..config
        };
        swaps_only_permute(&scene, &ladder_configs(n_max, &config));
    }
    scene.assert_clean();
}

fn swaps_only_permute<S: SceneQuery>(scene: &S, configs: &LevelConfigs) {
    let mut e: Ensemble = Ensemble::bootstrap_with(scene, configs, 3, 0, 2000, 2000).unwrap();
    let mut accepted = 0;
    for i in 0..3000 {
        let k = i % configs.len();
        e.move_level(scene, k, &mut NoSplat);
        check_levels(scene, &e, configs);
        let pair = (i * 7) % (configs.len() - 1);
        let before: Vec<_> = e.states().iter().map(|s| s.path.vertices.clone()).collect();
        let (a, ok) = e.swap_levels(scene, pair, &mut NoSplat).unwrap();
        assert!((0.0..=1.0).contains(&a));
        let after: Vec<_> = e.states().iter().map(|s| s.path.vertices.clone()).collect();
        let mut expected = before.clone();
        if ok {
            expected.swap(pair, pair + 1);
            accepted += 1;
        }
        assert_eq!(
            after,
            expected,
            "sweep {i}: a swap may only exchange levels {pair} and {}",
            pair + 1
        );
        check_levels(scene, &e, configs);
    }
    assert!(
        accepted > 300,
        "only {accepted} swaps accepted: the test exercised too few"
    );
}

/// A splat that records everything, to compare two runs exactly.
#[derive(Default, PartialEq, Debug)]
struct Record(Vec<(u32, u32, u32, u32, u32)>);

impl tempera_kernel::Splat for Record {
    fn splat(&mut self, film: tempera_kernel::Vec2, value: tempera_kernel::Vec3) {
        self.0.push((
            film.x.to_bits(),
            film.y.to_bits(),
            value.x.to_bits(),
            value.y.to_bits(),
            value.z.to_bits(),
        ));
    }
    fn splat_independent(&mut self, film: tempera_kernel::Vec2, value: tempera_kernel::Vec3) {
        // Marked apart from the chain's splats (a NaN film x never splats).
        self.0.push((
            u32::MAX,
            film.x.to_bits(),
            film.y.to_bits(),
            value.x.to_bits(),
            value.y.to_bits(),
        ));
        self.0.push((u32::MAX, value.z.to_bits(), 0, 0, 0));
    }
}

/// `bootstrap_in_place` on a used ensemble (other level count, statistics
/// and round-trip labels from 20 000 sweeps) is a fresh bootstrap from the
/// same point of the random stream: same states, zero statistics, and the
/// same splats, acceptances and round trips from then on (which also
/// covers the hidden labels).
#[test]
fn bootstrap_in_place_starts_a_used_ensemble_afresh() {
    let (scene, config, n_max) = scene("paper", 16, 16);
    let configs = ladder_configs(n_max, &config);
    assert!(configs.len() >= 4);
    let fewer = &configs[..3];
    // Several seeds, so that some used ensemble holds stale round-trip
    // labels at levels 1 and 2 (paths on their way down from the top).
    for seed in 0..8 {
        let mut used =
            Ensemble::<16, 24>::bootstrap_with(&scene, &configs, seed, 3, 256, 256).unwrap();
        for _ in 0..20_000 {
            used.step(&scene, &mut NoSplat);
        }
        let mut fresh = Ensemble::<16, 24>::with_sampler(used.sampler().clone());
        used.bootstrap_in_place(&scene, fewer, 256, 64).unwrap();
        fresh.bootstrap_in_place(&scene, fewer, 256, 64).unwrap();
        assert_eq!(used.normalization(), fresh.normalization());
        assert_eq!(used.levels(), 3);
        assert_eq!(used.stats(), fresh.stats());
        assert_eq!(used.stats().round_trips, 0);
        for (a, f) in used.states().iter().zip(fresh.states()) {
            assert_eq!(a, f);
        }
        let (mut r_used, mut r_fresh) = (Record::default(), Record::default());
        for _ in 0..2000 {
            used.step(&scene, &mut r_used);
            fresh.step(&scene, &mut r_fresh);
        }
        assert_eq!(r_used, r_fresh, "seed {seed}");
        assert_eq!(used.stats(), fresh.stats(), "seed {seed}");
        assert!(used.stats().round_trips > 0, "no round trip to compare");
        assert_eq!(used.normalization(), fresh.normalization());
    }
    scene.assert_clean();
}

/// The glossy swap statistics count exactly the attempts where one of the
/// two paths has a glossy vertex, with their acceptance probabilities, and
/// only those.
#[test]
fn glossy_swap_statistics_count_the_attempts_with_a_glossy_path() {
    let (scene, config, n_max) = scene("paper", 16, 16);
    let configs = ladder_configs(n_max, &config);
    let pairs = configs.len() - 1;
    let mut e: Ensemble = Ensemble::bootstrap_with(&scene, &configs, 5, 0, 2000, 2000).unwrap();
    let mut expected = vec![tempera_kernel::GlossySwapStats::default(); pairs];
    let glossy = |e: &Ensemble, k: usize| {
        (e.states()[k].path.vertices.iter()).any(|v| v.material.has_glossy_lobe())
    };
    let (mut with, mut without) = (0, 0);
    for i in 0..6000 {
        e.move_level(&scene, i % configs.len(), &mut NoSplat);
        let pair = (i * 5) % pairs;
        let counted = glossy(&e, pair) || glossy(&e, pair + 1);
        let (a, _) = e.swap_levels(&scene, pair, &mut NoSplat).unwrap();
        if counted {
            expected[pair].add(a);
            with += 1;
        } else {
            without += 1;
        }
    }
    assert!(
        with > 500 && without > 500,
        "{with} attempts with a glossy path, {without} without: too few to tell"
    );
    assert_eq!(&e.stats().glossy_swaps[..pairs], &expected[..]);
    assert!(
        e.stats().glossy_swaps[pairs..]
            .iter()
            .all(|g| g.attempts == 0)
    );
    let all: u64 = e.stats().swaps.iter().map(|s| s.proposed).sum();
    assert_eq!(all, 6000);
    scene.assert_clean();
}

/// A warm-up's inputs as a render gives them, level 0 at its default angle.
fn warmup_inputs<'a, S: ?Sized>(
    scene: &'a S,
    max_glossiness: Option<f32>,
    base: &'a MltConfig,
    seed: u64,
    threads: usize,
    stop: &'a AtomicBool,
) -> tempera::render::metropolis::warmup::WarmupInputs<'a, S> {
    tempera::render::metropolis::warmup::WarmupInputs {
        scene,
        max_glossiness,
        base,
        level0_max_angle: None,
        seed,
        threads,
        stop,
    }
}

/// The warm-up's ladder depends on the seed alone: not on the threads it
/// runs on (shards of one render run it on different thread counts).
#[test]
fn the_feedback_ladder_does_not_depend_on_the_threads() {
    let (scene, config, n_max) = scene("paper", 16, 16);
    let stop = AtomicBool::new(false);
    let run = |threads, seed| {
        let inputs = warmup_inputs(&scene, n_max, &config, seed, threads, &stop);
        tempera::render::metropolis::warmup::feedback_ladder(&inputs, 0.3)
    };
    let (one, f1) = run(1, 4);
    let (three, f3) = run(3, 4);
    assert_eq!(one, three);
    assert_eq!(f1.glossy_swaps, f3.glossy_swaps);
    assert_eq!(f1.chosen, one.glossiness.to_vec());
    assert_eq!(f1.ensembles, 16);
    // Half the pairs every sweep (even/odd), the paper's 10 levels.
    assert_eq!(f1.swaps.len(), 9);
    let attempts: u64 = f1.swaps.iter().map(|s| s.proposed).sum();
    assert_eq!(attempts, f1.sweeps / 2 * 4 + f1.sweeps / 2 * 5);
    let (_, other) = run(1, 5);
    assert_ne!(f1.glossy_swaps, other.glossy_swaps);
    scene.assert_clean();
}

/// The light probe's cut depends on the seed alone, not on the threads
/// (shards of one render run it on different thread counts), and keeps
/// every level of `paper`, whose relaxed levels are as bright as level 0.
#[test]
fn the_bright_ladder_does_not_depend_on_the_threads() {
    let (scene, config, n_max) = scene("paper", 16, 16);
    let stop = AtomicBool::new(false);
    let run = |threads, seed| {
        let inputs = warmup_inputs(&scene, n_max, &config, seed, threads, &stop);
        tempera::render::metropolis::warmup::bright_ladder(&inputs, 0.5)
    };
    let (one, c1) = run(1, 4);
    let (three, c3) = run(3, 4);
    assert_eq!(one, three);
    assert_eq!(c1.b, c3.b);
    let paper = Ladder::<24>::paper(n_max);
    assert_eq!(one, paper, "{c1:?}");
    assert_eq!(c1.kept, 10);
    assert_eq!(c1.b.len(), 10);
    let b0 = c1.b[0].mean();
    for (k, b) in c1.b.iter().enumerate() {
        // Measured: 0.95-1.21 b_0 at every level, standard errors 2-7%.
        assert!((0.7..1.4).contains(&(b.mean() / b0)), "level {k}: {c1:?}");
    }
    let (_, other) = run(1, 5);
    assert_ne!(c1.b, other.b);
    scene.assert_clean();
}

/// On `light-duct`, whose light comes down a mirror duct, relaxing the
/// duct's glossiness puts the light out (docs/method.md §8, "Where the
/// ladder breaks"): the probe cuts the levels from n ≈ 8 on, whose b_k is
/// 0.06 b_0 or less, keeps at least the five coldest (n ≥ 63; 0.5–1.7 b_0
/// in the probes measured), and the render runs on the ladder kept.
#[test]
fn the_bright_ladder_cuts_the_dark_levels_of_a_light_duct() {
    use tempera::render::{Levels, Method, RenderSettings, Report};
    let (scene, config, n_max) = scene("light-duct", 8, 8);
    let stop = AtomicBool::new(false);
    let paper = Ladder::<24>::paper(n_max);
    assert_eq!(paper.levels(), 10);
    for seed in 1..=3 {
        let inputs = warmup_inputs(&scene, n_max, &config, seed, 2, &stop);
        let (ladder, cut) = tempera::render::metropolis::warmup::bright_ladder(&inputs, 0.5);
        assert!((5..=7).contains(&cut.kept), "seed {seed}: {cut:?}");
        assert_eq!(&ladder.glossiness[..], &paper.glossiness[..cut.kept]);
        let b0 = cut.b[0].mean();
        assert!(cut.b[9].mean() < 0.01 * b0, "seed {seed}: {cut:?}");
    }
    let mut settings = RenderSettings::new(Method::Remlt, 2);
    settings.budget = Budget::PerPixel(4);
    settings.metropolis.chains = Some(4);
    settings.metropolis.levels = Levels::Bright(0.5);
    let rendered =
        tempera::render::render(&scene, n_max, &settings, Controls::default()).expect("render");
    let Report::Metropolis(report) = &rendered.report else {
        panic!("remlt gives a Metropolis report");
    };
    let warmup = report.ladder_warmup.as_ref();
    let cut = warmup.and_then(|w| w.cut.as_ref());
    let cut = cut.expect("the probe's account");
    assert_eq!(report.levels.len(), cut.kept);
    assert!(report.levels.len() < 10);
    scene.assert_clean();
}

/// The replica method as the command line runs it by default (primary
/// sample space, 36 level-0 moves per sweep, a quarter of the large steps
/// light-traced, level 0's large steps combined with its chain at a
/// large-step probability of 0.5, a chain step counted as a tenth of a
/// large step; host/src/render/settings.rs). Each part is checked alone
/// above or in tests/tests/mlt.rs; here the weights of all of them at
/// once.
#[test]
fn remlt_with_its_defaults_converges_to_the_path_tracer() {
    let (scene, _, n_max) = scene("paper", 32, 32);
    assert_converges("paper (remlt's defaults)", &scene, |seed| {
        default_image(&scene, n_max, tempera::render::Method::Remlt, seed, 48)
    });
    scene.assert_clean();
}

/// A blended ladder (`--levels blend`: level k the real lobe blended with
/// the lobe at n = 2 by weight 0.1, 0.4, 1; docs/method.md §18) converges
/// to the path tracer through the render the command line runs, with the
/// other defaults: its levels' targets, the generator's density at a blend
/// (the choice between the two glossy lobes) and the swaps' preimages (the
/// interval of u₀ each lobe owns) all enter the level-0 chain through the
/// swaps, which accept glossy paths there (docs/method.md §17). 192
/// mutations per pixel for the reason of
/// `remlt_with_even_odd_swaps_converges_to_the_path_tracer`.
#[test]
fn remlt_with_a_blended_ladder_converges_to_the_path_tracer() {
    use tempera::render::{BlendWeights, Levels};
    let (scene, _, n_max) = scene("paper", 32, 32);
    assert_converges("paper (blended ladder)", &scene, |seed| {
        convergence::image_with(
            &scene,
            n_max,
            tempera::render::Method::Remlt,
            seed,
            192,
            |m| m.levels = Levels::Blend(BlendWeights::DEFAULT),
        )
    });
    scene.assert_clean();
}

/// A ladder placed by feedback (a fresh bootstrap on it after a warm-up
/// that splats nothing) converges to the path tracer, through the render
/// the command line runs. The ladder differs from seed to seed, as the
/// warm-up's draws do; it is not the paper's, or the test would repeat
/// the first one.
#[test]
fn remlt_on_a_ladder_placed_by_feedback_converges_to_the_path_tracer() {
    use tempera::render::{Levels, Method, RenderSettings, Report};
    let (scene, _, n_max) = scene("paper", 32, 32);
    let paper = Ladder::<24>::paper(n_max);
    assert_converges("paper (ladder by feedback)", &scene, |seed| {
        let mut settings = RenderSettings::new(Method::Remlt, 2);
        settings.seed = seed;
        settings.budget = Budget::PerPixel(48);
        settings.metropolis.chains = Some(8);
        settings.metropolis.levels = Levels::Feedback(0.3);
        let rendered =
            tempera::render::render(&scene, n_max, &settings, Controls::default()).expect("render");
        let Report::Metropolis(report) = &rendered.report else {
            panic!("remlt gives a Metropolis report");
        };
        let feedback = (report.ladder_warmup.as_ref()).and_then(|w| w.feedback.as_ref());
        let chosen = &feedback.expect("a feedback ladder").chosen;
        assert_ne!(&chosen[..], &paper.glossiness[..], "seed {seed}");
        assert_eq!(report.levels.len(), chosen.len());
        rendered.image
    });
    scene.assert_clean();
}
