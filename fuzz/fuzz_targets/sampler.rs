//! `sampler`: an arbitrary small scene, then an arbitrary sequence of
//! operations on a replica ensemble (bootstrap / re-seed, within-level moves,
//! swaps, sweeps, single MH steps with their acceptance), on a path-space
//! MLT chain, on a primary-sample-space MLT chain and on the replica
//! ensemble over primary sample spaces. After every operation
//! the invariants of docs/method.md §7 are checked:
//!
//! * every level's state has f_k > 0 and finite, and its cached f, f*, film
//!   position and generator pdf equal fresh evaluations at that level's
//!   glossiness scale, bit for bit (see `check::state`);
//! * every acceptance probability is in [0, 1]; a proposal with f = 0 gets
//!   a = 0 and is never accepted; a swap's a equals (4) on fresh
//!   evaluations;
//! * a swap only permutes the states: the two levels' vertex lists are
//!   exchanged or unchanged, every other level is untouched;
//! * every splat is finite and non-negative, on the film (`CheckingSplat`);
//! * b's sums stay finite and non-negative;
//! * every query of the scene keeps the `SceneQuery` contracts, the
//!   kernel's questions and the scene's answers (`CheckedScene`);
//! * nothing panics.
#![no_main]

use arbitrary::Arbitrary;
use libfuzzer_sys::fuzz_target;
use tempera_fuzz::check::{self, CheckingSplat, vertex_key};
use tempera_fuzz::scene::{FuzzScene, SceneSpec};
use tempera_kernel::path_space::{State, level_dimension, level_step, measurement_contribution};
use tempera_kernel::{Chain, Ensemble, EnsembleConfig, Ladder, LevelConfigs, acceptance};
use tempera_kernel::{CombinedWeights, Estimator, Independent, PrimaryEnsemble};

use tempera_kernel::{MltChain, MltConfig, MltStats, NormalizationEstimate};
use tempera_kernel::{PathTracer, PcgSampler, SceneQuery, luminance};
use tempera_kernel::{PssmltChain, PssmltConfig, SmallStep};

/// Path capacity and ladder capacity used here (small keeps runs fast; the
/// kernel is generic over both), and the numbers a primary-space level
/// stores for such paths.
const N: usize = 8;
const L: usize = 8;
const D: usize = level_dimension(N);

#[derive(Arbitrary, Debug)]
enum Op {
    /// A new ensemble from a fresh bootstrap (re-seeding), or for odd seeds
    /// the current one bootstrapped again in place on a prefix of the ladder.
    Bootstrap {
        seed: u8,
        candidates: u8,
    },
    /// A new ensemble started as the render-wide bootstrap pool starts one:
    /// a light-carrying candidate drawn at each level
    /// (`Chain::draw_candidate`), then `Chain::start_from`, which must
    /// accept them.
    Start {
        seed: u8,
        candidates: u8,
    },
    /// `Ensemble::move_level`.
    Move {
        level: u8,
    },
    /// `Ensemble::swap_levels`.
    Swap {
        level: u8,
    },
    Sweep,
    /// `path_space::level_step` on a level's state directly, to see its `a`.
    Step {
        level: u8,
        count: u8,
    },
    /// Refine b from level 0.
    Refine {
        count: u8,
    },
    /// Steps of a path-space MLT chain at level 0.
    Mlt {
        count: u8,
    },
    /// Steps of a primary-sample-space chain.
    Pssmlt {
        count: u8,
    },
    /// Sweeps of the replica ensemble whose levels move in primary sample
    /// space (swaps by inverting the generator), with the paper's or the
    /// mixture estimator.
    Primary {
        count: u8,
        mixture: bool,
    },
}

#[derive(Arbitrary, Debug)]
struct Input {
    scene: SceneSpec,
    /// 0: the paper's ladder (capped at L levels); else that many levels.
    levels: u8,
    /// 1 + s % N.
    max_segments: u8,
    /// Large-step probability s / 255.
    large_step: u8,
    /// Multiplies every level's largest perturbation angle by 2^((a % 9) − 4).
    angle: u8,
    /// Seeds the streams; its top two bits set level 0's moves per sweep,
    /// 1 + seed / 64 (both ensembles' sweeps).
    seed: u8,
    /// Bit 0 draws 0.3 of the independent paths by the connection
    /// technique, in every chain but PSSMLT's; bit 1 makes every chain
    /// whose estimator is not the mixture's combine its large steps with
    /// its chain (`Estimator::Combined`); with it, bit 2 makes the
    /// primary-space ensemble's independent samples next-event walks
    /// (`Independent::NextEvent`) and bit 3 counts a chain step as 0.1 of
    /// one (`EnsembleConfig::chain_weight`), and the mixture estimators
    /// are `Estimator::MixtureCombined` (every level's large steps splatted
    /// as independent samples). Bit 4 gives the bootstrapped path-space
    /// ensemble a mixture estimator. Bit 5 makes half of every chain's
    /// path-space perturbations reconnect at their first diffuse vertex
    /// (`MltConfig::reconnection`), bit 6 a third of them caustic
    /// perturbations, re-traced from the light (`MltConfig::caustic`).
    connections: u8,
    ops: Vec<Op>,
}

/// Fresh f* of a path at a scale, 0 when the evaluation fails.
fn fresh_target<S: SceneQuery>(scene: &S, s: &State<N>, config: &MltConfig) -> f64 {
    measurement_contribution(scene, &s.path.vertices, config.relaxation, false)
        .map_or(0.0, |e| e.target)
}

fn check_ensemble(scene: &impl SceneQuery, e: &Ensemble<N, L>, configs: &[MltConfig]) {
    assert!(e.levels() >= 1 && e.levels() <= configs.len());
    for (k, s) in e.states().iter().enumerate() {
        check::state(&format!("level {k}"), scene, s, &configs[k]);
    }
    check::normalization(e.normalization());
}

fuzz_target!(|input: Input| {
    let shapes = FuzzScene::new(&input.scene);
    let scene = shapes.query();
    let n_max = shapes.max_glossiness();
    let mut base = MltConfig::for_scene(n_max);
    base.max_segments = 1 + input.max_segments as usize % N;
    base.large_step_probability = input.large_step as f32 / 255.0;
    // Bit 6 of max_segments (read modulo N, a divisor of 64) draws half the
    // independent paths by light tracing, in every chain but PSSMLT's.
    base.light_tracing = if input.max_segments & 0x40 != 0 { 0.5 } else { 0.0 };
    base.bidirectional = if input.connections & 1 != 0 { 0.3 } else { 0.0 };
    base.reconnection = if input.connections & 32 != 0 { 0.5 } else { 0.0 };
    base.caustic = if input.connections & 64 != 0 { 0.3 } else { 0.0 };
    let ladder = if input.levels == 0 {
        Ladder::<L>::paper(n_max)
    } else {
        Ladder::<L>::with_levels(n_max, input.levels as usize)
    };
    let angle_factor = libm::exp2f((input.angle % 9) as f32 - 4.0);
    let configs: Vec<MltConfig> = (0..ladder.levels())
        .map(|k| {
            let mut c = ladder.level_config(k, &base);
            c.max_angle = (c.max_angle * angle_factor).min(core::f32::consts::PI);
            c
        })
        .collect();
    let level0_moves = 1 + u32::from(input.seed / 64);
    // Bit 7 of max_segments (read modulo N, a divisor of 128) turns on
    // path-space moves in the primary-space ensemble.
    let path_moves = if input.max_segments & 0x80 != 0 { 0.5 } else { 0.0 };
    let mut splat = CheckingSplat::new(scene.camera());
    let mut b = NormalizationEstimate::default();
    let mut ensemble: Option<Ensemble<N, L>> = None;
    let mut chain: Option<MltChain<N>> = None;
    let mut pss: Option<PssmltChain> = None;
    let mut primary: Option<PrimaryEnsemble<N, L, D>> = None;
    let mut scratch = State::<N>::default();
    let mut step_rng = PcgSampler::new(input.seed as u64, 99);
    let tracer = PathTracer::with_max_segments(base.max_segments as u32);
    let combined = input.connections & 2 != 0;
    let one_level_estimator = if combined {
        Estimator::Combined
    } else {
        Estimator::Level0
    };
    let mixture_estimator = if combined {
        Estimator::MixtureCombined
    } else {
        Estimator::Mixture
    };
    let pss_config = PssmltConfig {
        tracer,
        large_step_probability: base.large_step_probability,
        small_step: SmallStep::default(),
        estimator: one_level_estimator,
    };
    // `level_step`'s weights when it is called directly.
    let step_weights = if combined {
        CombinedWeights::new(f64::from(base.large_step_probability), 0.1)
    } else {
        CombinedWeights::NONE
    };

    for op in input.ops.iter().take(24) {
        match *op {
            Op::Bootstrap { seed, candidates } => {
                let candidates = 1 + candidates as u32 % 64;
                if let (Some(e), 1) = (ensemble.as_mut(), seed % 2) {
                    // Re-bootstrap the used ensemble in place, on a prefix of
                    // the ladder: levels, labels and statistics start afresh.
                    let levels = 1 + seed as usize / 2 % configs.len();
                    let upper = 1 + candidates / 4;
                    match e.bootstrap_in_place(&scene, &configs[..levels], candidates, upper) {
                        Ok(()) => {
                            check::normalization(e.normalization());
                            assert_eq!(e.levels(), levels.min(L));
                            assert_eq!(*e.stats(), Default::default(), "statistics not reset");
                        }
                        Err(_) => {
                            assert_eq!(e.levels(), 0, "a failed bootstrap left levels");
                            ensemble = None;
                        }
                    }
                } else {
                    let bootstrapped = Ensemble::<N, L>::bootstrap_with(
                        &scene,
                        &configs,
                        seed as u64,
                        0,
                        candidates,
                        candidates,
                    );
                    match bootstrapped {
                        Ok(mut e) => {
                            check::normalization(e.normalization());
                            assert_eq!(e.levels(), configs.len().min(L));
                            e.set_estimator(if input.connections & 16 != 0 {
                                mixture_estimator
                            } else {
                                one_level_estimator
                            });
                            ensemble = Some(e);
                        }
                        Err(_) => ensemble = None,
                    }
                }
            }
            Op::Start { seed, candidates } => {
                let config = EnsembleConfig::new(
                    LevelConfigs::from_slice(&configs[..configs.len().min(L)])
                        .expect("at most L levels"),
                );
                let mut rng = PcgSampler::new(seed as u64, 7);
                let mut starts: Vec<State<N>> = Vec::new();
                for level in 0..config.levels.len() {
                    let mut found = None;
                    for _ in 0..1 + candidates as u32 % 64 {
                        let mut c = State::<N>::default();
                        let w = Ensemble::<N, L>::draw_candidate(
                            &scene, &config, level, &mut rng, &mut c,
                        );
                        assert!(w >= 0.0 && !w.is_nan(), "candidate weight {w}");
                        if w > 0.0 && w.is_finite() {
                            check::state(
                                &format!("level {level} candidate"),
                                &scene,
                                &c,
                                &configs[level],
                            );
                            found = Some(c);
                        }
                    }
                    match found {
                        Some(c) => starts.push(c),
                        None => break,
                    }
                }
                if starts.len() == config.levels.len() {
                    let e = Ensemble::<N, L>::start_from(&scene, &config, seed as u64, 0, &starts)
                        .expect("light-carrying candidates of every level start an ensemble");
                    assert_eq!(e.levels(), starts.len());
                    assert_eq!(
                        e.normalization().count,
                        0,
                        "a started chain's b starts empty"
                    );
                    ensemble = Some(e);
                }
            }
            Op::Move { level } => {
                if let Some(e) = ensemble.as_mut() {
                    let k = level as usize % e.levels();
                    let a = e.move_level(&scene, k, &mut splat);
                    check::probability("within-level move", a.expect("level k exists"));
                }
            }
            Op::Swap { level } => {
                if let Some(e) = ensemble.as_mut() {
                    let m = e.levels();
                    let k = level as usize % m.max(2);
                    let before: Vec<_> = e
                        .states()
                        .iter()
                        .map(|s| vertex_key(&s.path.vertices))
                        .collect();
                    let expected = (k + 1 < m).then(|| {
                        // Eq. (4) through the one acceptance.
                        let states = e.states();
                        acceptance(
                            fresh_target(&scene, &states[k], &configs[k]),
                            fresh_target(&scene, &states[k + 1], &configs[k + 1]),
                            fresh_target(&scene, &states[k + 1], &configs[k]),
                            fresh_target(&scene, &states[k], &configs[k + 1]),
                        )
                    });
                    let result = e.swap_levels(&scene, k, &mut splat);
                    assert_eq!(
                        result.is_some(),
                        k + 1 < m,
                        "swap of a pair that does not exist"
                    );
                    if let (Some((a, accepted)), Some(expected)) = (result, expected) {
                        check::probability("swap", a);
                        assert_eq!(
                            a.to_bits(),
                            expected.to_bits(),
                            "swap acceptance is not (4)"
                        );
                        assert!(!accepted || a > 0.0, "swap accepted with a = 0");
                        let after: Vec<_> = e
                            .states()
                            .iter()
                            .map(|s| vertex_key(&s.path.vertices))
                            .collect();
                        for j in 0..m {
                            if j != k && j != k + 1 {
                                assert!(after[j] == before[j], "swap {k} changed level {j}");
                            }
                        }
                        if accepted {
                            assert!(
                                after[k] == before[k + 1] && after[k + 1] == before[k],
                                "accepted swap did not exchange the paths"
                            );
                        } else {
                            assert!(
                                after[k] == before[k] && after[k + 1] == before[k + 1],
                                "rejected swap changed a path"
                            );
                        }
                    }
                }
            }
            Op::Sweep => {
                if let Some(e) = ensemble.as_mut() {
                    e.set_level0_moves(level0_moves);
                    let moves_before = e.stats().lineage.moves();
                    let steps = e.step(&scene, &mut splat);
                    // Level 0's moves, and one more when a swap of (0, 1)
                    // was tried.
                    assert!(
                        steps == level0_moves || steps == level0_moves + 1,
                        "sweep with {level0_moves} level-0 moves made {steps} level-0 steps"
                    );
                    // Every level-0 move is counted by its path's origin,
                    // and no origin lies above the ladder's top.
                    let lineage = &e.stats().lineage;
                    assert_eq!(
                        lineage.moves() - moves_before,
                        u64::from(level0_moves),
                        "a sweep's level-0 moves were miscounted by origin"
                    );
                    assert_eq!(lineage.share_from(e.levels()), 0.0, "an origin above the top");
                }
            }
            Op::Step { level, count } => {
                if let Some(e) = ensemble.as_mut() {
                    let k = level as usize % e.levels();
                    let mut stats = MltStats::default();
                    for _ in 0..1 + count % 8 {
                        let before = e.states()[k].clone();
                        let output = (k == 0).then_some((&mut splat, &mut b, &step_weights));
                        let a = level_step(
                            &scene,
                            &configs[k],
                            &mut step_rng,
                            &mut e.states_mut()[k],
                            &mut scratch,
                            &mut stats,
                            output,
                        );
                        check::probability("within-level step", a);
                        let moved = e.states()[k].path != before.path;
                        assert!(!moved || a > 0.0, "a proposal with a = 0 was accepted");
                        let proposal_f = scratch.path.target;
                        let valid = proposal_f.is_finite() && proposal_f > 0.0;
                        if !(moved || valid) {
                            assert_eq!(a, 0.0, "a proposal with f* = {proposal_f} got a = {a}");
                        }
                        if moved {
                            // What was accepted is what was proposed: the
                            // old state sits in the scratch now.
                            assert!(scratch.path == before.path);
                        }
                        check::state(
                            &format!("level {k} after a step"),
                            &scene,
                            &e.states()[k],
                            &configs[k],
                        );
                    }
                    let s = stats.large_step.proposed + stats.perturbation.proposed;
                    assert_eq!(s, 1 + (count % 8) as u64);
                }
            }
            Op::Refine { count } => {
                if let Some(e) = ensemble.as_mut() {
                    e.refine_normalization(&scene, count as u32 % 32);
                }
            }
            Op::Mlt { count } => {
                if chain.is_none() {
                    chain = MltChain::<N>::bootstrap(&scene, &configs[0], input.seed as u64, 1, 32)
                        .ok();
                }
                if let Some(c) = chain.as_mut() {
                    for _ in 0..1 + count % 16 {
                        let a = c.mutate(&scene, &mut splat);
                        check::probability("MLT step", a);
                    }
                    check::state("MLT chain", &scene, c.current(), &configs[0]);
                    check::normalization(c.normalization());
                }
            }
            Op::Pssmlt { count } => {
                if pss.is_none() {
                    pss =
                        PssmltChain::bootstrap(&scene, &pss_config, input.seed as u64, 2, 32).ok();
                }
                if let Some(c) = pss.as_mut() {
                    check::normalization(c.normalization());
                    for _ in 0..1 + count % 16 {
                        let out = c.mutate(&scene, &mut splat);
                        check::probability("PSSMLT step", out.acceptance);
                        assert!(
                            !out.accepted || out.acceptance > 0.0,
                            "PSSMLT accepted a = 0"
                        );
                        let f = c.target();
                        assert!(f.is_finite() && f > 0.0, "PSSMLT state f* = {f}");
                        assert_eq!(f, luminance(c.contribution()), "PSSMLT f* is not lum(c)");
                        assert!(c.contribution().min_element() >= 0.0, "PSSMLT c < 0");
                        let film = c.film();
                        assert!(
                            film.x >= 0.0
                                && film.x < splat.width
                                && film.y >= 0.0
                                && film.y < splat.height
                        );
                    }
                }
            }
            Op::Primary { count, mixture } => {
                if primary.is_none() {
                    let config = EnsembleConfig {
                        levels: LevelConfigs::from_slice(&configs[..configs.len().min(L)])
                            .unwrap_or_default(),
                        estimator: if mixture {
                            mixture_estimator
                        } else {
                            one_level_estimator
                        },
                        level0_moves,
                        path_moves,
                        independent: if input.connections & 4 != 0 {
                            Independent::NextEvent
                        } else {
                            Independent::LargeSteps
                        },
                        chain_weight: if input.connections & 8 != 0 { 0.1 } else { 1.0 },
                        ..EnsembleConfig::default()
                    };
                    primary = PrimaryEnsemble::bootstrap(&scene, &config, input.seed as u64, 3, 32)
                        .ok();
                }
                if let Some(e) = primary.as_mut() {
                    for _ in 0..1 + count % 16 {
                        e.step(&scene, &mut splat);
                        check::normalization(e.normalization());
                        for b in e.level_normalizations() {
                            check::normalization(b);
                        }
                        for k in 0..e.levels() {
                            let s = e.state(k).expect("a state per level");
                            check::state(&format!("primary level {k}"), &scene, s, &configs[k]);
                        }
                    }
                }
            }
        }
        check::normalization(&b);
        if let Some(e) = ensemble.as_ref() {
            check_ensemble(&scene, e, &configs);
        }
        scene.assert_clean();
    }
});
