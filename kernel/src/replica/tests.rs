//! Unit tests of `replica.rs`.
use super::*;

fn close(a: f32, b: f32) -> bool {
    (a - b).abs() <= 1e-5 * b.abs()
}

#[test]
fn ladder_numbers_are_the_papers() {
    let n = |m: f32| Ladder::<24>::paper(Some(m)).glossiness.to_vec_f32();
    assert_eq!(n(2.0), [2.0]);
    assert_eq!(n(5.0), [5.0, 2.0]);
    let l500 = n(500.0);
    assert_eq!(l500.len(), 9); // round(log₂ 500 = 8.97)
    for (k, v) in l500.iter().enumerate() {
        assert!(
            close(*v, 2.0 * 250f32.powf((8 - k) as f32 / 8.0)),
            "{k}: {v}"
        );
    }
    assert!(close(l500[0], 500.0) && close(l500[4], 31.622_776) && close(l500[8], 2.0));
    let l1000 = n(1000.0);
    assert_eq!(l1000.len(), 10); // round(9.97)
    assert!(close(l1000[0], 1000.0) && close(l1000[9], 2.0));
    assert!(close(l1000[1], 2.0 * 500f32.powf(8.0 / 9.0)));
    let l1e6 = n(1e6);
    assert_eq!(l1e6.len(), 20); // round(19.93)
    assert!(close(l1e6[0], 1e6) && close(l1e6[19], 2.0));
    // Below 2 and without glossy material: one level.
    assert_eq!(n(1.0).len(), 1);
    assert_eq!(Ladder::<24>::paper(None).levels(), 1);
    // Level configs: scale n_k / n_M and angle 2√(ln 2)/n_k.
    let base = MltConfig::for_scene(Some(1000.0));
    let ladder = Ladder::<24>::paper(Some(1000.0));
    let top = ladder.level_config(9, &base);
    assert!(close(top.relaxation.glossiness_scale(), 2.0 / 1000.0));
    assert!(close(
        top.max_angle,
        2.0 * core::f32::consts::LN_2.sqrt() / 2.0
    ));
    assert!(close(ladder.level_config(0, &base).max_angle, 1.665_109e-3));
    // An explicit count spaces geometrically between n_M and 2.
    let four = Ladder::<24>::with_levels(Some(16.0), 4)
        .glossiness
        .to_vec_f32();
    assert!(
        four.iter()
            .zip([16.0, 8.0, 4.0, 2.0])
            .all(|(a, b)| close(*a, b)),
        "{four:?}"
    );
}

#[test]
fn a_capped_ladder_keeps_the_papers_ends() {
    let capped = |n: Option<f32>| Ladder::<24>::paper_at_most(n, 4);
    // n_M = 1000: the paper's 10 levels become 4 between the same ends,
    // n_k = 2 · 500^((3 − k)/3).
    let l = capped(Some(1000.0)).glossiness.to_vec_f32();
    assert_eq!(l.len(), 4);
    for (k, v) in l.iter().enumerate() {
        assert!(
            close(*v, 2.0 * 500f32.powf((3 - k) as f32 / 3.0)),
            "{k}: {v}"
        );
    }
    assert!(close(l[0], 1000.0) && close(l[3], 2.0));
    // A ladder the cap does not reach is the paper's, level for level.
    for n in [Some(5.0), Some(11.0), Some(2.0), Some(1.0), None] {
        assert_eq!(capped(n), Ladder::<24>::paper(n), "{n:?}");
    }
    assert_eq!(capped(Some(5.0)).levels(), 2);
    // The default's three: n ≈ 1000, 44.7, 2 on `paper`.
    let three = Ladder::<24>::paper_at_most(Some(1000.0), DEFAULT_LEVEL_CAP)
        .glossiness
        .to_vec_f32();
    assert_eq!(DEFAULT_LEVEL_CAP, 3);
    assert!(
        close(three[1], 2.0 * 500f32.sqrt()) && close(three[2], 2.0),
        "{three:?}"
    );
    // A cap of 0 still keeps level 0.
    assert_eq!(Ladder::<24>::paper_at_most(Some(1000.0), 0).levels(), 1);
}

/// A blended ladder: level 0 the real scene, then one level per weight,
/// each the real lobe and the lobe at n = 2 in the proportions 1 − w and w
/// (the paper's top level when w = 1); weights clamped, at most L − 1
/// relaxed levels, and one level without glossy material.
#[test]
fn a_blended_ladder_blends_each_level_toward_the_papers_top() {
    use crate::material::Material;
    use glam::Vec3;
    let base = MltConfig::for_scene(Some(1000.0));
    let l = Ladder::<24>::blended(Some(1000.0), &[0.1, 0.4, 1.0]);
    assert_eq!(l.levels(), 4);
    let configs = l.level_configs(&base, None);
    assert_eq!(configs[0].relaxation, Relaxation::NONE);
    for (k, w) in [(1, 0.1), (2, 0.4), (3, 1.0)] {
        let r = configs[k].relaxation;
        assert_eq!((r.glossiness_scale(), r.rough_weight()), (0.002, w), "{k}");
    }
    // The top level evaluates every material as the paper's top level does.
    let paper_top = Ladder::<24>::paper_at_most(Some(1000.0), 3).level_config(2, &base);
    let (m, n) = (
        Material::glossy(Vec3::splat(0.1), Vec3::splat(0.7), 1000.0),
        Vec3::Z,
    );
    let (wo, wi) = (
        Vec3::new(0.3, 0.0, 1.0).normalize(),
        Vec3::new(-0.2, 0.1, 1.0).normalize(),
    );
    assert_eq!(
        m.eval(n, wo, wi, configs[3].relaxation),
        m.eval(n, wo, wi, paper_top.relaxation)
    );
    // Level 1 weighs a path at the real lobe's mirror direction within
    // 1 − w of level 0: the bounded factor per vertex (docs/method.md §18).
    let mirror = Vec3::new(-0.3, 0.0, 1.0).normalize();
    let (f0, f1) = (
        m.eval(n, wo, mirror, Relaxation::NONE).x,
        m.eval(n, wo, mirror, configs[1].relaxation).x,
    );
    assert!(f1 >= 0.9 * f0 && f1 < f0, "{f1} vs {f0}");
    let clamped = Ladder::<24>::blended(Some(1000.0), &[-1.0, 2.0, f32::NAN]);
    assert_eq!(&clamped.rough_weights[..], &[0.0, 0.0, 1.0, 1.0]);
    assert_eq!(
        clamped.level_configs(&base, None)[1].relaxation,
        Relaxation::NONE
    );
    assert_eq!(Ladder::<24>::blended(Some(1000.0), &[0.5; 30]).levels(), 24);
    assert_eq!(Ladder::<24>::blended(None, &[0.5]).levels(), 1);
}

trait ToVec {
    fn to_vec_f32(&self) -> std::vec::Vec<f32>;
}
impl<const L: usize> ToVec for heapless::Vec<f32, L> {
    fn to_vec_f32(&self) -> std::vec::Vec<f32> {
        self.iter().copied().collect()
    }
}

#[test]
fn swap_acceptance_is_a_probability_across_30_orders() {
    // Eq. (4) through the one acceptance: (f_a(X_a), f_b(X_b), f_a(X_b), f_b(X_a)).
    swap_acceptance_checks();
}

fn swap_acceptance_checks() {
    assert_eq!(acceptance(1e30, 1e-30, 1e-30, 1e30), 1.0);
    assert_eq!(acceptance(1e-30, 1e30, 1e30, 1e-30), 1.0);
    let tiny = acceptance(1e30, 1e30, 1e-30, 1e-30);
    assert!((0.0..=1.0).contains(&tiny));
    assert_eq!(acceptance(1.0, 1.0, 0.0, 1.0), 0.0);
    assert_eq!(acceptance(1.0, 1.0, f64::NAN, 1.0), 0.0);
    assert_eq!(acceptance(1.0, 1.0, f64::INFINITY, 1.0), 0.0);
    // Targets past f32's range (near-mirror paths) and 600 orders apart.
    assert!(close(acceptance(1e300, 1e-300, 5e299, 1e-300), 0.5));
    assert_eq!(acceptance(1e300, 1e-300, 1e-300, 1e300), 1.0);
    assert_eq!(
        acceptance(f64::MAX, f64::MAX, f64::MIN_POSITIVE, f64::MIN_POSITIVE),
        0.0
    );
    // 600 orders of magnitude between the cross ratios, 1 overall.
    assert_eq!(acceptance(1e-300, 1e300, 1e300, 1e-300), 1.0);
    assert!(close(
        acceptance(1e-300, 1e300, 1e300, 1e-300 / 3.0),
        1.0 / 3.0
    ));
    assert!(close(acceptance(2.0, 3.0, 1.0, 1.5), 0.25));
}

/// A discrete toy ensemble: states 0..K, f_k = f_0^β_k, within-level
/// moves are Metropolis with a symmetric proposal (a neighbour ±1 on a
/// ring, or a uniform state); "splats" are expected-value counts.
struct Toy {
    states: std::vec::Vec<usize>,
    betas: std::vec::Vec<f64>,
    f0: std::vec::Vec<f64>,
    rng: PcgSampler,
    splats: std::vec::Vec<f64>,
    swaps: bool,
    /// Per level: (accepted moves, accepted uniform draws).
    accepted: std::vec::Vec<(u64, u64)>,
    origins: std::vec::Vec<u8>,
    lineage: LineageStats<4>,
    /// The toy's own record of the same: each state's origin as its moves
    /// and swaps made it, level 0's moves by origin, and the arrivals.
    own_origins: std::vec::Vec<u8>,
    moves_by_origin: [u64; 4],
    arrivals: u64,
}

impl Toy {
    fn new(states: &[usize], betas: &[f64], f0: &[f64], rng: PcgSampler, swaps: bool) -> Toy {
        let origins: std::vec::Vec<u8> = (0..states.len() as u8).collect();
        Toy {
            states: states.to_vec(),
            betas: betas.to_vec(),
            f0: f0.to_vec(),
            rng,
            splats: std::vec![0.0; f0.len()],
            swaps,
            accepted: std::vec![(0, 0); states.len()],
            own_origins: origins.clone(),
            origins,
            lineage: LineageStats::default(),
            moves_by_origin: [0; 4],
            arrivals: 0,
        }
    }

    fn f(&self, level: usize, state: usize) -> f64 {
        self.f0[state].powf(self.betas[level])
    }
}

impl Replicas for Toy {
    fn levels(&self) -> usize {
        if self.swaps { self.states.len() } else { 1 }
    }
    fn uniform(&mut self) -> f32 {
        self.rng.next_f32()
    }
    fn move_within(&mut self, k: usize) -> f32 {
        let n = self.f0.len();
        let x = self.states[k];
        let uniform = self.uniform() < 0.3;
        let y = if uniform {
            ((self.uniform() * n as f32) as usize).min(n - 1)
        } else if self.uniform() < 0.5 {
            (x + 1) % n
        } else {
            (x + n - 1) % n
        };
        let a = crate::mh::acceptance(self.f(k, x), 1.0, self.f(k, y), 1.0);
        if k == 0 {
            self.splats[x] += (1.0 - a) as f64;
            self.splats[y] += a as f64;
        }
        if k == 0 {
            self.moves_by_origin[usize::from(self.own_origins[0])] += 1;
        }
        if self.uniform() < a {
            self.states[k] = y;
            self.accepted[k].0 += 1;
            self.accepted[k].1 += u64::from(uniform);
            let o = &mut self.own_origins[k];
            if k > 0 {
                *o = (*o).max(k as u8);
            } else if uniform {
                *o = 0;
            }
        }
        a
    }
    fn swap_targets(&mut self, k: usize) -> [f64; 4] {
        let (x, y) = (self.states[k], self.states[k + 1]);
        [
            self.f(k, x),
            self.f(k + 1, y),
            self.f(k, y),
            self.f(k + 1, x),
        ]
    }
    fn splat_swap(&mut self, a: f32) {
        let (x, y) = (self.states[0], self.states[1]);
        self.splats[x] += (1.0 - a) as f64;
        self.splats[y] += a as f64;
    }
    fn commit_swap(&mut self, k: usize) {
        self.states.swap(k, k + 1);
        self.own_origins.swap(k, k + 1);
        if k == 0 && self.own_origins[0] > 0 {
            self.arrivals += 1;
        }
    }
    fn record_swap(&mut self, _k: usize, _accepted: bool, a: f32) {
        assert!((0.0..=1.0).contains(&a));
    }
    fn accepted_moves(&self, k: usize) -> (u64, u64) {
        self.accepted[k]
    }
    fn lineage(&mut self) -> Lineage<'_> {
        let levels = self.levels();
        Lineage {
            origins: &mut self.origins[..levels],
            counters: self.lineage.counters(),
        }
    }
}

/// The sweep keeps each level's path's origin as the toy's states' own
/// histories have it (docs/method.md §19): level 0's moves by origin and
/// the arrivals agree with the toy's record, every level-0 move is
/// counted, and without swaps nothing comes from above.
#[test]
fn the_sweep_traces_where_level_zeros_paths_come_from() {
    let f0 = [1.0, 2.0, 8.0, 3.0, 1.0, 0.5, 6.0, 2.0];
    for (swaps, schedule, level0_moves) in [
        (true, SwapSchedule::RandomPair, 1),
        (true, SwapSchedule::EvenOdd, 3),
        (false, SwapSchedule::RandomPair, 2),
    ] {
        let rng = PcgSampler::new(4, 7);
        let mut toy = Toy::new(&[0, 3, 5, 7], &[1.0, 0.6, 0.3, 0.1], &f0, rng, swaps);
        let mut steps = 0;
        for i in 0..5000 {
            steps += u64::from(sweep(&mut toy, schedule, i, level0_moves));
        }
        let l = toy.lineage;
        let label = std::format!("swaps {swaps}, {schedule:?}, {level0_moves} level-0 moves");
        assert_eq!(l.moves(), 5000 * u64::from(level0_moves), "{label}");
        assert_eq!(l.level0_moves, toy.moves_by_origin, "{label}");
        assert_eq!(l.arrivals, toy.arrivals, "{label}");
        if swaps {
            // The toy's levels overlap: a good part of level 0's time is
            // spent on paths the ladder brought, the top's among them,
            // never all of it.
            let share = l.share_from(1);
            assert!((0.05..0.95).contains(&share), "{label}: {share}");
            assert!(l.share_from(3) > 0.0, "{label}: {l:?}");
            assert!(l.arrivals > 100, "{label}: {l:?}");
            assert!(steps > l.moves(), "{label}");
        } else {
            assert_eq!((l.share_from(1), l.arrivals), (0.0, 0), "{label}");
        }
    }
}

/// The schedule keeps level 0's marginal at f_0: the histogram of level
/// 0's state, thinned to every 10th sweep (the toy decorrelates in a
/// few sweeps), passes a χ² test (7 degrees of freedom, critical value
/// 24.3 at p = 10⁻³), with swaps (either schedule, level 0 moving once or
/// several times per sweep) and without; the expected-value splats, per
/// level-0 step the sweep reports, agree with f_0 within 4 standard errors
/// from batch means (a miscount of the steps would scale them).
#[test]
fn toy_ensemble_samples_level_zero_exactly() {
    let f0 = std::vec![1.0, 2.0, 8.0, 3.0, 1.0, 0.5, 6.0, 2.0];
    let total: f64 = f0.iter().sum();
    let cases = [
        (true, SwapSchedule::RandomPair, 1),
        (true, SwapSchedule::EvenOdd, 1),
        (false, SwapSchedule::RandomPair, 1),
        (true, SwapSchedule::RandomPair, 3),
        (true, SwapSchedule::EvenOdd, 4),
    ];
    for (case, (swaps, schedule, level0_moves)) in cases.into_iter().enumerate() {
        // Streams 0–2 for the paper's schedule, 10 on for several level-0
        // moves: the test's z-scores are calibrated (RMS 0.97–1.07 per
        // case over seeds 50–89, measured when the multi-move cases were
        // added), and stream 4 happened to put one of its 40 means 4.3σ
        // out (with 10× the sweeps, in range).
        let rng = PcgSampler::new(9, if level0_moves > 1 { 10 + case } else { case } as u64);
        let mut toy = Toy::new(&[0, 3, 5, 7], &[1.0, 0.6, 0.3, 0.1], &f0, rng, swaps);
        let mut hist = [0u64; 8];
        let batches = 20;
        let mut batch_means = std::vec::Vec::new();
        let (mut steps, mut samples) = (0u64, 0u64);
        for batch in 0..batches {
            toy.splats.iter_mut().for_each(|s| *s = 0.0);
            let mut batch_steps = 0u64;
            for i in 0..20_000u64 {
                let n = sweep(&mut toy, schedule, i as usize, level0_moves) as u64;
                batch_steps += n;
                if i % 10 == 0 && batch > 0 {
                    hist[toy.states[0]] += 1;
                    samples += 1;
                }
            }
            steps += batch_steps;
            batch_means.push(
                toy.splats
                    .iter()
                    .map(|s| s / batch_steps as f64)
                    .collect::<std::vec::Vec<_>>(),
            );
        }
        let chi2: f64 = (0..8)
            .map(|i| {
                let e = samples as f64 * f0[i] / total;
                (hist[i] as f64 - e).powi(2) / e
            })
            .sum();
        assert!(
            chi2 < 24.3,
            "swaps {swaps} ({schedule:?}, {level0_moves} level-0 moves): χ² = {chi2}, histogram {hist:?}"
        );
        for i in 0..8 {
            let xs: std::vec::Vec<f64> = batch_means.iter().map(|m| m[i]).collect();
            let mean = xs.iter().sum::<f64>() / batches as f64;
            let se = (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>()
                / (batches as f64 - 1.0)
                / batches as f64)
                .sqrt();
            let expected = f0[i] / total;
            assert!(
                (mean - expected).abs() < 4.0 * se,
                "swaps {swaps} ({schedule:?}, {level0_moves} level-0 moves): state {i}: {mean} vs {expected} ± {se}"
            );
        }
        assert!(steps > 0);
    }
}

/// The combined estimator's weights are made at the first sweep from level
/// 0's large-step rate, and made again after a bootstrap in place on other
/// levels: an independent sample divided by the old rate would be a bias.
#[test]
fn combined_weights_follow_a_bootstrap_in_place() {
    let scene = crate::analytic::glossy_box::scene(8, 6).unwrap();
    let ladder = Ladder::<8>::paper(Some(200.0));
    let configs = |p: f32| {
        let base = MltConfig {
            large_step_probability: p,
            ..MltConfig::for_scene(Some(200.0))
        };
        ladder.level_configs(&base, None)
    };
    let mut e = Ensemble::<16, 8>::bootstrap_with(&scene, &configs(0.25), 3, 0, 512, 64).unwrap();
    e.set_estimator(Estimator::Combined);
    e.step(&scene, &mut crate::NoSplat);
    assert!(e.combined.combines());
    assert_eq!(e.combined.rate(), 0.25);
    e.bootstrap_in_place(&scene, &configs(0.5), 512, 64)
        .unwrap();
    e.step(&scene, &mut crate::NoSplat);
    assert_eq!(e.combined.rate(), 0.5);
    // The paper's estimator uses no weights.
    e.set_estimator(Estimator::Level0);
    assert_eq!(e.combined_weights(), CombinedWeights::NONE);
}

/// Both ensembles keep their paths' origins through their own moves and
/// swaps: every level-0 move is counted, arrivals are accepted 0↔1 swaps,
/// and on a glossy box with three levels part (never all) of level 0's
/// moves start from paths the ladder brought; one level has none.
#[test]
fn ensembles_count_level_zeros_moves_from_above() {
    fn check<C: Chain<Config = EnsembleConfig, Stats = EnsembleStats>>(space: &str) {
        let scene = crate::analytic::glossy_box::scene(16, 16).unwrap();
        let n = Some(crate::analytic::glossy_box::MAX_GLOSSINESS);
        let base = MltConfig::for_scene(n);
        for levels in [1, 3] {
            let ladder: Ladder = Ladder::with_levels(n, levels);
            let config = EnsembleConfig {
                level0_moves: 4,
                ..EnsembleConfig::new(ladder.level_configs(&base, None))
            };
            let mut e = C::bootstrap(&scene, &config, 11, 2, 1024).unwrap();
            for _ in 0..3000 {
                e.step(&scene, &mut crate::NoSplat);
            }
            let s = e.stats();
            let l = s.lineage;
            let level0 = &s.levels[0];
            let moves = level0.large_step.proposed
                + level0.perturbation.proposed
                + level0.path_perturbation.proposed;
            let label = std::format!("{space}, {levels} levels: {:?}", &l.level0_moves[..3]);
            std::println!("{label}, {} arrivals", l.arrivals);
            assert_eq!(l.moves(), moves, "{label}");
            assert_eq!(l.moves(), 3000 * 4, "{label}");
            assert!(l.arrivals <= s.swaps[0].accepted, "{label}");
            // No origin above the ladder's top.
            assert_eq!(l.share_from(levels), 0.0, "{label}");
            if levels == 1 {
                assert_eq!(l.arrivals, 0, "{label}");
            } else {
                assert!(l.arrivals > 0, "{label}");
                let share = l.share_from(1);
                assert!(share > 0.0 && share < 1.0, "{label}");
            }
        }
    }
    check::<Ensemble>("path space");
    check::<PrimaryEnsemble>("primary space");
}
