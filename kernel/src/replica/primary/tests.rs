use super::PrimaryEnsemble;
use crate::analytic::glossy_box;
use crate::chain::Chain;
use crate::mh::NoSplat;
use crate::mlt::MltConfig;
use crate::replica::{EnsembleConfig, Estimator, Ladder};

fn config(levels: usize) -> EnsembleConfig {
    let ladder: Ladder = Ladder::with_levels(Some(glossy_box::MAX_GLOSSINESS), levels);
    let base = MltConfig::for_scene(Some(glossy_box::MAX_GLOSSINESS));
    EnsembleConfig::new(ladder.level_configs(&base, None))
}

/// Swaps are accepted (paths are inverted at the other level), and every
/// level's path stays light-carrying at its level, with and without
/// path-space moves (which are accepted too).
#[test]
fn levels_swap_paths_and_keep_them_valid() {
    for estimator in [Estimator::Level0, Estimator::Mixture] {
        for path_moves in [0.0, 0.5] {
            swap_and_check(estimator, path_moves);
        }
    }
}

fn swap_and_check(estimator: Estimator, path_moves: f32) {
    let scene = glossy_box::scene(16, 16).unwrap();
    let c = EnsembleConfig {
        estimator,
        path_moves,
        ..config(4)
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
    for path_moves in [0.0, 0.5] {
        let c = EnsembleConfig {
            path_moves,
            ..config(4)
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
        std::println!("path moves {path_moves}: {failed} of {checked} levels off");
        assert!(failed * 100 <= checked, "{failed} of {checked}");
    }
}
