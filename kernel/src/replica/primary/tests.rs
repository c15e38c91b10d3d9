use super::PrimaryEnsemble;
use crate::analytic::glossy_box;
use crate::chain::Chain;
use crate::mh::NoSplat;
use crate::mlt::MltConfig;
use crate::replica::{EnsembleConfig, Estimator, Ladder};

/// Every level drawing shares `light_tracing` and `bidirectional` of its
/// large steps (and of the numbers it is handed) by light tracing and by
/// the connection technique.
fn config_with_shares(levels: usize, light_tracing: f32, bidirectional: f32) -> EnsembleConfig {
    let ladder: Ladder = Ladder::with_levels(Some(glossy_box::MAX_GLOSSINESS), levels);
    let base = MltConfig {
        light_tracing,
        bidirectional,
        ..MltConfig::for_scene(Some(glossy_box::MAX_GLOSSINESS))
    };
    EnsembleConfig::new(ladder.level_configs(&base, None))
}

/// Swaps are accepted (paths are inverted at the other level), and every
/// level's path stays light-carrying at its level, with and without
/// path-space moves (which are accepted too) and light tracing.
#[test]
fn levels_swap_paths_and_keep_them_valid() {
    for estimator in [Estimator::Level0, Estimator::Mixture] {
        for path_moves in [0.0, 0.5] {
            for (light_tracing, bidirectional) in [(0.0, 0.0), (0.5, 0.0), (0.25, 0.375)] {
                swap_and_check(estimator, path_moves, light_tracing, bidirectional);
            }
        }
    }
}

fn swap_and_check(estimator: Estimator, path_moves: f32, light_tracing: f32, bidirectional: f32) {
    let scene = glossy_box::scene(16, 16).unwrap();
    let c = EnsembleConfig {
        estimator,
        path_moves,
        ..config_with_shares(4, light_tracing, bidirectional)
    };
    let mut e = PrimaryEnsemble::<16, 24>::bootstrap(&scene, &c, 3, 1, 1024).unwrap();
    for _ in 0..4000 {
        e.step(&scene, &mut NoSplat);
    }
    let stats = e.stats();
    for k in 0..3 {
        let s = stats.swaps[k];
        std::println!("pair {k}: {} of {} accepted", s.accepted, s.proposed);
        assert!(s.accepted as f64 > 0.2 * s.proposed as f64, "{s:?}");
    }
    for k in 0..4 {
        let state = e.state(k).unwrap();
        let mut again = state.clone();
        let f = again.evaluate_at(&scene, &c.levels[k]);
        assert!(f > 0.0 && (f - state.path.target).abs() <= 1e-9 * f, "{f}");
        assert!(state.pdf > 0.0);
        let p = stats.levels[k].perturbation;
        std::println!("level {k}: small steps {} of {}", p.accepted, p.proposed);
        let q = stats.levels[k].path_perturbation;
        if path_moves > 0.0 {
            // The level-angle rule's wide angles at the rough levels miss
            // the box's lobes more often (2.6% accepted at level 3 here).
            std::println!("level {k}: path moves {q:?}");
            assert!(q.accepted > 0, "{q:?}");
            if k == 0 {
                assert!(q.accepted as f64 > 0.5 * q.proposed as f64, "{q:?}");
            }
        } else {
            assert_eq!(q.proposed, 0);
        }
    }
}

/// After every sweep each level's numbers make the level's path: what a
/// swap or a path-space move hands a level comes with numbers that make
/// it there (a move that kept the old numbers would leave the chain moving
/// around the old path while it splats the new one).
#[test]
fn every_level_keeps_numbers_that_make_its_path() {
    let scene = glossy_box::scene(16, 16).unwrap();
    for (path_moves, light_tracing, bidirectional) in [
        (0.0, 0.0, 0.0),
        (0.5, 0.0, 0.0),
        (0.0, 0.5, 0.0),
        (0.5, 0.5, 0.0),
        (0.0, 0.25, 0.375),
        (0.5, 0.25, 0.375),
    ] {
        let c = EnsembleConfig {
            path_moves,
            ..config_with_shares(4, light_tracing, bidirectional)
        };
        let mut e = PrimaryEnsemble::<16, 24>::bootstrap(&scene, &c, 5, 1, 1024).unwrap();
        let (mut checked, mut failed) = (0, 0);
        for _ in 0..500 {
            e.step(&scene, &mut NoSplat);
            for k in 0..4 {
                checked += 1;
                failed += usize::from(!e.numbers_make_path(&scene, k, 1e-3));
            }
        }
        // The inverse is exact to the stored numbers' 2^-24 but for rare
        // paths near a sampler's clamp (docs/method.md §9).
        std::println!(
            "path moves {path_moves}, light tracing {light_tracing}, connections {bidirectional}: {failed} of {checked} levels off"
        );
        assert!(failed * 100 <= checked, "{failed} of {checked}");
    }
}

/// With light tracing, the numbers a level is handed for a path (the
/// technique chosen by its density share, then that technique's inverse)
/// have the distribution of the numbers the level's own draws read for
/// it: the technique choice and the next few numbers, compared on 8 bins
/// by a two-sample χ². Choosing the technique in any other proportion
/// moves the first coordinate's mass across q.
#[test]
fn handed_numbers_are_distributed_as_a_levels_own() {
    // Light tracing alone, and with the connection technique (the
    // first number's intervals [0, ¼), [¼, ⅝), [⅝, 1) fall on bin edges).
    for (light_tracing, bidirectional) in [(0.5, 0.0), (0.25, 0.375)] {
        handed_as_own(light_tracing, bidirectional);
    }
}

fn handed_as_own(light_tracing: f32, bidirectional: f32) {
    use super::invert;
    use crate::math::u32_to_unit_f32;
    use crate::mlt::{State, draw_independent};
    use crate::pssmlt::Recording;
    use crate::sampler::PcgSampler;
    const D: usize = super::level_dimension(8);
    const BINS: usize = 8;
    const COORDS: [usize; 6] = [0, 1, 2, 3, 4, 6];
    let scene = glossy_box::scene(16, 16).unwrap();
    let c = config_with_shares(3, light_tracing, bidirectional);
    let config = MltConfig {
        max_segments: 8,
        ..c.levels[1]
    };
    let mut rng = PcgSampler::new(13, 4);
    let mut own = [[0u32; BINS]; COORDS.len()];
    let mut handed = [[0u32; BINS]; COORDS.len()];
    let mut inverted = [0u32; D];
    let (mut used, mut light) = (0, 0);
    let bin = |x: u32| ((u32_to_unit_f32(x) * BINS as f32) as usize).min(BINS - 1);
    while used < 40_000 {
        let mut numbers = heapless::Vec::<u32, D>::new();
        let mut state = State::<16>::default();
        let mut draw_rng = PcgSampler::new(rng.next_u32() as u64, 5);
        let mut recording = Recording {
            rng: &mut draw_rng,
            kept: &mut numbers,
        };
        if !(draw_independent(&scene, &config, &mut recording, &mut state) > 0.0) {
            continue;
        }
        let Some(known) = invert(&scene, &state, &config, &mut rng, &mut inverted) else {
            continue;
        };
        used += 1;
        light += usize::from(u32_to_unit_f32(numbers[0]) < light_tracing);
        for (i, &k) in COORDS.iter().enumerate() {
            if k < numbers.len().min(known) {
                own[i][bin(numbers[k])] += 1;
                handed[i][bin(inverted[k])] += 1;
            }
        }
    }
    std::println!("{light} of {used} light-traced");
    assert!(light > used / 10 && light < used * 9 / 10);
    for (i, &k) in COORDS.iter().enumerate() {
        // 40 is far past the 1 − 10⁻⁵ quantile of χ² with 7 degrees of
        // freedom (≈ 33.1).
        let chi2: f64 = (0..BINS)
            .filter(|&b| own[i][b] + handed[i][b] > 0)
            .map(|b| {
                let (x, y) = (own[i][b] as f64, handed[i][b] as f64);
                (x - y) * (x - y) / (x + y)
            })
            .sum();
        std::println!("coordinate {k}: χ² {chi2:.1} {:?} {:?}", own[i], handed[i]);
        assert!(chi2 < 40.0, "coordinate {k}: χ² {chi2}");
    }
}

/// A level-0 draw made a start of every hotter level in turn (as the host's
/// pool does for a level whose own draws carried no light) starts an
/// ensemble whose every level's numbers make its path there, with and
/// without light tracing.
#[test]
fn colder_starts_made_hotter_keep_numbers_that_make_the_path() {
    use crate::sampler::PcgSampler;
    type E = PrimaryEnsemble<16, 24>;
    let scene = glossy_box::scene(16, 16).unwrap();
    for light_tracing in [0.0, 0.5] {
        let c = config_with_shares(4, light_tracing, 0.0);
        let mut rng = PcgSampler::new(9, 2);
        let (mut started, mut failed) = (0, 0);
        for _ in 0..400 {
            let mut draw = <E as Chain>::Candidate::default();
            let w = E::draw_candidate(&scene, &c, 0, &mut rng, &mut draw);
            if w <= 0.0 {
                continue;
            }
            let mut starts = std::vec![draw];
            let mut made = true;
            for level in 1..4 {
                let mut next = starts[level - 1].clone();
                made &= E::start_at_hotter_level(&scene, &c, level, &mut rng, &mut next);
                starts.push(next);
            }
            if !made {
                continue;
            }
            let mut e = E::start_from(&scene, &c, 9, 1, &starts).unwrap();
            for k in 0..4 {
                failed += usize::from(!e.numbers_make_path(&scene, k, 1e-3));
            }
            started += 1;
        }
        // As for swaps: exact but for rare paths near a sampler's clamp
        // (every_level_keeps_numbers_that_make_its_path).
        std::println!("light tracing {light_tracing}: {started} started, {failed} levels off");
        assert!(started > 50, "{started}");
        assert!(failed * 100 <= 4 * started, "{failed} of {}", 4 * started);
    }
}
