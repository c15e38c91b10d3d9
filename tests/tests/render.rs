//! The multithreaded film: reproducible for a seed and thread count, and
//! independent of how the passes are split between threads in expectation.

use std::sync::atomic::AtomicBool;
use std::time::Duration;
use tempera::accel::BvhScene;
use tempera::render::{Budget, Controls, PathTracedSettings, render_path_traced};
use tempera::scene::load::builtin_scene;
use tempera_kernel::{CheckedScene, PathTracer};

/// The paper's scene at 24 × 24, every query checked against the
/// `SceneQuery` contracts.
fn small_paper_scene() -> CheckedScene<BvhScene> {
    let mut desc = builtin_scene("paper").unwrap().unwrap();
    desc.camera = desc.camera.with_resolution(24, 24).unwrap();
    CheckedScene::new(BvhScene::build(&desc))
}

fn settings(spp: u32, threads: usize, seed: u64) -> PathTracedSettings {
    PathTracedSettings {
        budget: Budget::PerPixel(spp),
        threads,
        seed,
        first_pass: 0,
        tracer: PathTracer::default(),
    }
}

#[test]
fn same_seed_and_threads_give_the_same_image() {
    let scene = small_paper_scene();
    let stop = AtomicBool::new(false);
    let (a, sa) = render_path_traced(&scene, &settings(8, 3, 42), Controls::new(&stop));
    let (b, _) = render_path_traced(&scene, &settings(8, 3, 42), Controls::new(&stop));
    assert_eq!(a, b, "same seed, same threads: bit-for-bit identical films");
    assert_eq!(sa.paths, 8 * 24 * 24);
    assert_eq!(a.min_samples(), 8);
    let (c, _) = render_path_traced(&scene, &settings(8, 3, 43), Controls::new(&stop));
    assert_ne!(
        a.resolve(),
        c.resolve(),
        "another seed must give other samples"
    );
    scene.assert_clean();
}

#[test]
fn passes_do_not_depend_on_the_thread_count() {
    // Pass p always draws from stream p, so one and four threads make the
    // same samples; only the f64 summation order may differ.
    let scene = small_paper_scene();
    let stop = AtomicBool::new(false);
    let (a, _) = render_path_traced(&scene, &settings(8, 1, 5), Controls::new(&stop));
    let (b, _) = render_path_traced(&scene, &settings(8, 4, 5), Controls::new(&stop));
    let (a, b) = (a.resolve(), b.resolve());
    for (p, q) in a.pixels.iter().zip(&b.pixels) {
        for c in 0..3 {
            assert!(
                (p[c] - q[c]).abs() <= 1e-5 * p[c].abs().max(1e-3),
                "{p:?} vs {q:?}"
            );
        }
    }
    scene.assert_clean();
}

#[test]
fn stop_flag_and_time_budget_end_the_render() {
    let scene = small_paper_scene();
    let stop = AtomicBool::new(true);
    let (film, stats) = render_path_traced(&scene, &settings(1000, 2, 1), Controls::new(&stop));
    assert!(stats.interrupted);
    assert_eq!(film.total_samples(), 0);
    let stop = AtomicBool::new(false);
    let timed = PathTracedSettings {
        budget: Budget::Time(Duration::from_millis(300)),
        ..settings(1, 2, 1)
    };
    let (film, stats) = render_path_traced(&scene, &timed, Controls::new(&stop));
    assert!(!stats.interrupted);
    assert!(film.total_samples() > 0);
    assert!(stats.elapsed < Duration::from_secs(5));
    scene.assert_clean();
}
