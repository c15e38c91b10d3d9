//! Replica exchange against independent references: it converges to the
//! path tracer, one level is exactly MLT, swaps only permute paths and keep
//! every level's cached evaluation right.

mod convergence;

use convergence::{assert_converges, scene};
use std::sync::atomic::AtomicBool;
use tempera::metropolis::MetropolisBudget;
use tempera::mlt_render::{MetropolisSettings, render_mlt, render_remlt};
use tempera_kernel::mh::{NoSplat, NormalizationEstimate};
use tempera_kernel::mlt::MltConfig;
use tempera_kernel::path::measurement_contribution;
use tempera_kernel::replica::{Ensemble, Ladder};
use tempera_kernel::{SceneQuery, generator::path_pdf};

fn ladder_configs(max_glossiness: Option<f32>, base: &MltConfig) -> Vec<MltConfig> {
    let ladder: Ladder = Ladder::paper(max_glossiness);
    (0..ladder.levels())
        .map(|k| ladder.level_config(k, base))
        .collect()
}

#[test]
fn remlt_converges_to_the_path_tracer() {
    for name in ["cornell-sphere", "paper", "paper-mirror"] {
        let (scene, config, n_max) = scene(name, 32, 32);
        let configs = ladder_configs(n_max, &config);
        assert!(configs.len() >= 2, "{name} should have a ladder");
        assert_converges(name, &scene, |seed| {
            let settings = MetropolisSettings {
                budget: MetropolisBudget::MutationsPerPixel(48),
                threads: 2,
                seed,
                chains: 8,
                bootstrap: None,
            };
            render_remlt(
                &scene,
                &configs,
                &settings,
                &AtomicBool::new(false),
                &|_| {},
                None,
            )
            .unwrap()
            .0
            .image
        });
        scene.assert_clean();
    }
}

/// With one level, the ensemble is the MLT chain: same random numbers,
/// same moves, bit-identical image.
#[test]
fn one_level_is_exactly_mlt() {
    let (scene, config, _) = scene("paper", 16, 16);
    let settings = MetropolisSettings {
        budget: MetropolisBudget::MutationsPerPixel(32),
        threads: 2,
        seed: 12,
        chains: 4,
        bootstrap: None,
    };
    let stop = AtomicBool::new(false);
    let (mlt, _) = render_mlt(&scene, &config, &settings, &stop, &|_| {}, None).unwrap();
    let (remlt, _) = render_remlt(&scene, &[config], &settings, &stop, &|_| {}, None).unwrap();
    assert_eq!(mlt.image, remlt.image);
    assert_eq!(mlt.normalization, remlt.normalization);
    assert_eq!(mlt.stats, remlt.stats.levels[0]);
    scene.assert_clean();
}

fn check_levels<S: SceneQuery>(scene: &S, e: &Ensemble, configs: &[MltConfig]) {
    for (k, state) in e.states.iter().enumerate() {
        let f = state.path.target;
        assert!(f > 0.0 && f.is_finite(), "level {k}: f* = {f}");
        let fresh = measurement_contribution(
            scene,
            &state.path.vertices,
            configs[k].glossiness_scale,
            false,
        )
        .map_or(0.0, |e| e.target);
        assert!(
            (fresh - f).abs() <= 1e-5 * f,
            "level {k}: cached {f}, fresh {fresh}"
        );
        let p = path_pdf(
            scene,
            &state.path.vertices,
            configs[k].max_segments,
            configs[k].glossiness_scale,
        );
        assert!(
            (p - state.pdf).abs() <= 1e-5 * p,
            "level {k}: cached pdf {}, fresh {p}",
            state.pdf
        );
    }
}

/// A swap exchanges two levels' paths and nothing else: the multiset of
/// paths is unchanged, and each path's cached f and p are its new level's.
#[test]
fn swaps_only_permute_and_keep_evaluations_right() {
    let (scene, config, n_max) = scene("paper", 16, 16);
    let configs = ladder_configs(n_max, &config);
    let (mut e, _) = Ensemble::bootstrap(&scene, &configs, 3, 0, 2000).unwrap();
    let mut b = NormalizationEstimate::default();
    let mut accepted = 0;
    for i in 0..3000 {
        let k = i % configs.len();
        e.move_level(&scene, &configs, k, &mut NoSplat, &mut b);
        check_levels(&scene, &e, &configs);
        let pair = (i * 7) % (configs.len() - 1);
        let before: Vec<_> = e.states.iter().map(|s| s.path.vertices.clone()).collect();
        let (a, ok) = e.swap_levels(&scene, &configs, pair, &mut NoSplat).unwrap();
        assert!((0.0..=1.0).contains(&a));
        let after: Vec<_> = e.states.iter().map(|s| s.path.vertices.clone()).collect();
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
        check_levels(&scene, &e, &configs);
    }
    assert!(
        accepted > 300,
        "only {accepted} swaps accepted: the test exercised too few"
    );
    scene.assert_clean();
}

/// A splat that records everything, to compare two runs exactly.
#[derive(Default, PartialEq, Debug)]
struct Record(Vec<(u32, u32, u32, u32, u32)>);

impl tempera_kernel::mh::Splat for Record {
    fn splat(&mut self, film: tempera_kernel::Vec2, value: tempera_kernel::Vec3) {
        self.0.push((
            film.x.to_bits(),
            film.y.to_bits(),
            value.x.to_bits(),
            value.y.to_bits(),
            value.z.to_bits(),
        ));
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
        let (mut used, _) = Ensemble::<16, 24>::bootstrap(&scene, &configs, seed, 3, 256).unwrap();
        let mut b = NormalizationEstimate::default();
        for _ in 0..20_000 {
            used.sweep(&scene, &configs, &mut NoSplat, &mut b);
        }
        let mut fresh = Ensemble::<16, 24>::new(0, 0);
        fresh.sampler = used.sampler.clone();
        let b_used = used.bootstrap_in_place(&scene, fewer, 256, 64).unwrap();
        let b_fresh = fresh.bootstrap_in_place(&scene, fewer, 256, 64).unwrap();
        assert_eq!(b_used, b_fresh);
        assert_eq!(used.levels(), 3);
        assert_eq!(used.stats, fresh.stats);
        assert_eq!(used.stats.round_trips, 0);
        for (a, f) in used.states.iter().zip(&fresh.states) {
            assert_eq!(a, f);
        }
        let (mut r_used, mut r_fresh) = (Record::default(), Record::default());
        let (mut b1, mut b2) = (b_used, b_fresh);
        for _ in 0..2000 {
            used.sweep(&scene, fewer, &mut r_used, &mut b1);
            fresh.sweep(&scene, fewer, &mut r_fresh, &mut b2);
        }
        assert_eq!(r_used, r_fresh, "seed {seed}");
        assert_eq!(used.stats, fresh.stats, "seed {seed}");
        assert!(used.stats.round_trips > 0, "no round trip to compare");
        assert_eq!(b1, b2);
    }
    scene.assert_clean();
}
