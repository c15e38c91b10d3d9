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
/// level's path stays light-carrying at its level.
#[test]
fn levels_swap_paths_and_keep_them_valid() {
    for estimator in [Estimator::Level0, Estimator::Mixture] {
        swap_and_check(estimator);
    }
}

fn swap_and_check(estimator: Estimator) {
    let scene = glossy_box::scene(16, 16).unwrap();
    let c = EnsembleConfig {
        estimator,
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
    }
}
