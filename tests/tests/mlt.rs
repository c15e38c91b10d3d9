//! Path-space MLT against independent references: the generator's density
//! against the path tracer (through b), detailed balance of each proposal
//! computed both ways, cached values against fresh evaluations, and the
//! rendered image against path tracing.

mod convergence;

use convergence::{assert_converges, default_image, image_with, metropolis_image, scene};
use std::sync::atomic::AtomicBool;
use tempera::accel::BvhScene;
use tempera::render::metropolis::{MetropolisSettings, render_metropolis};
use tempera::render::{Budget, Controls, PathTracedSettings, render_path_traced};
use tempera::scene::load::builtin_scene;
use tempera_kernel::CheckedScene;
use tempera_kernel::NormalizationEstimate;
use tempera_kernel::PssmltConfig;
use tempera_kernel::Relaxation;
use tempera_kernel::path_space::{
    ChainRule, angle_between, base_direction_along, material_at, propose, retraced, trace_origin,
    traced_segment_to, transition_density,
};
use tempera_kernel::path_space::{Path, measurement_contribution};
use tempera_kernel::path_space::{
    State, bidirectional_path_pdf, draw_independent, generate, generate_bidirectional,
    generate_light, light_path_pdf, next_event_pdf, path_pdf, walk_next_event,
};
use tempera_kernel::{Estimator, MltChain, MltConfig, PssmltChain, acceptance};
use tempera_kernel::{LobeSizes, PerturbationSizes, SceneQuery, Vec3};
use tempera_kernel::{PathTracer, PcgSampler, luminance};

const SCENES: [&str; 4] = ["cornell", "cornell-sphere", "paper", "paper-mirror"];

/// b = E[f*/p] over the generator must equal the film's mean luminance,
/// which the path tracer estimates independently: a wrong density anywhere
/// in `path_pdf` (a missing technique, a wrong Jacobian) shows up here.
#[test]
fn generator_density_matches_the_path_tracer() {
    for name in SCENES {
        let (scene, config, _) = scene(name, 16, 16);
        let mut b = NormalizationEstimate::default();
        let mut rng = PcgSampler::new(11, 0);
        let mut path = Path::<16>::new();
        for _ in 0..400_000 {
            let w = if generate(
                &scene,
                &mut rng,
                config.max_segments,
                Relaxation::NONE,
                &mut path,
            ) {
                path.target
                    / path_pdf(
                        &scene,
                        &path.vertices,
                        config.max_segments,
                        Relaxation::NONE,
                    )
            } else {
                0.0
            };
            b.add(w);
        }
        let stop = AtomicBool::new(false);
        let settings = PathTracedSettings {
            budget: Budget::PerPixel(1500),
            threads: 2,
            seed: 3,
            first_pass: 0,
            tracer: PathTracer::default(),
        };
        let (film, _) = render_path_traced(&scene, &settings, Controls::new(&stop));
        let image = film.resolve();
        let var = film.variance_of_mean();
        let n = image.pixels.len() as f64;
        let pt: f64 = image
            .pixels
            .iter()
            .map(|p| luminance(glam::Vec3::from(*p)) as f64)
            .sum::<f64>()
            / n;
        // Variance of the luminance mean: luminance weights squared times
        // per-channel variances (channel covariances are positive here, so
        // this is not an upper bound; 5σ leaves room for that).
        let w = [0.2126f64, 0.7152, 0.0722];
        let pt_var: f64 = var
            .pixels
            .iter()
            .map(|v| (0..3).map(|c| w[c] * w[c] * v[c] as f64).sum::<f64>())
            .sum::<f64>()
            / (n * n);
        let sigma = (b.standard_error().powi(2) + pt_var * 3.0).sqrt();
        let diff = b.mean() - pt;
        assert!(
            diff.abs() < 5.0 * sigma,
            "{name}: b = {} ± {}, path tracer {pt} (σ {sigma})",
            b.mean(),
            b.standard_error()
        );
        scene.assert_clean();
    }
}

/// Light tracing's density against the camera generator's, both ways
/// round: over paths of two segments or more (light tracing never draws a
/// path that sees an emitter directly) whose first vertex has no glossy
/// lobe, E[f*/p_light] over light-traced paths must equal E[f*/p_camera]
/// over camera paths. (A light path that ends on a glossy vertex seen by
/// the camera, L … G E, is found only when its connection falls in the
/// lobe: at n = 500 its f*/p has a tail that 300 000 draws do not reach,
/// and the light estimate came out 2.6× low on `paper` with a standard
/// error that did not show it. Caustics L … G D E stay in.) And the mixture that
/// the large step draws from (half of each, its density the mixture of
/// both) must give the camera generator's b over all paths. A wrong factor
/// in `light_path_pdf` (the emission cosine, a Jacobian, the connect
/// probability at the longest length) moves the first; a density that is
/// not the mixture's, the second.
#[test]
fn light_tracing_density_matches_the_camera_generator() {
    const DRAWS: usize = 300_000;
    let compared = |p: &Path<16>| p.segments() >= 2 && !p.vertices[0].material.has_glossy_lobe();
    for name in SCENES {
        let (scene, config, _) = scene(name, 16, 16);
        let max = config.max_segments;
        let mut rng = PcgSampler::new(23, 0);
        let mut path = Path::<16>::new();
        let mut camera = NormalizationEstimate::default();
        let mut camera_long = NormalizationEstimate::default();
        let mut light = NormalizationEstimate::default();
        for _ in 0..DRAWS {
            let w = if generate(&scene, &mut rng, max, Relaxation::NONE, &mut path) {
                path.target / path_pdf(&scene, &path.vertices, max, Relaxation::NONE)
            } else {
                0.0
            };
            camera.add(w);
            camera_long.add(if compared(&path) { w } else { 0.0 });
            let w = if generate_light(&scene, &mut rng, max, Relaxation::NONE, &mut path) {
                assert!(path.segments() >= 2, "{name}: a light path of one segment");
                path.target / light_path_pdf(&scene, &path.vertices, max, Relaxation::NONE)
            } else {
                0.0
            };
            light.add(if compared(&path) { w } else { 0.0 });
        }
        let sigma = (camera_long.standard_error().powi(2) + light.standard_error().powi(2)).sqrt();
        assert!(
            (light.mean() - camera_long.mean()).abs() < 5.0 * sigma,
            "{name}: light tracing b = {} ± {}, camera generator {} ± {} (both over the paths compared)",
            light.mean(),
            light.standard_error(),
            camera_long.mean(),
            camera_long.standard_error()
        );
        let mixed = MltConfig {
            light_tracing: 0.5,
            ..config
        };
        assert_mixture_gives(name, &scene, &mixed, &camera, DRAWS, &mut rng);
        scene.assert_clean();
    }
}

/// The next-event walk's density (docs/method.md §15): the sum over a
/// walk's paths of f*/p, p the density of both its techniques for the last
/// vertex, must estimate the camera generator's b over the paths of two
/// segments or more, on every scene. Each
/// path it hands on must carry its own density (evaluated again from its
/// vertices), and a walk makes at most two paths per length (one by each
/// technique). A connection weighed by 1 − ρ as the generator weighs it, a
/// stop probability where the walk always goes on, or a missing ρ moves b.
#[test]
fn next_event_walks_estimate_the_generators_b() {
    const DRAWS: usize = 200_000;
    for name in SCENES {
        let (scene, config, _) = scene(name, 16, 16);
        let max = config.max_segments;
        let mut rng = PcgSampler::new(29, 0);
        let mut path = Path::<16>::new();
        let mut camera = NormalizationEstimate::default();
        let mut walks = NormalizationEstimate::default();
        let mut paths = 0u64;
        for _ in 0..DRAWS {
            // Paths of two segments or more: the emitters seen directly,
            // which both make alike, hold most of b's variance.
            let made = generate(&scene, &mut rng, max, Relaxation::NONE, &mut path);
            camera.add(if made && path.segments() >= 2 {
                path.target / path_pdf(&scene, &path.vertices, max, Relaxation::NONE)
            } else {
                0.0
            });
            let mut sum = 0.0;
            let mut lengths = [0u8; 17];
            walk_next_event(
                &scene,
                &mut rng,
                max,
                Relaxation::NONE,
                &mut path,
                |p, pdf| {
                    let again = next_event_pdf(&scene, &p.vertices, max, Relaxation::NONE);
                    assert!(
                        pdf > 0.0 && (again - pdf).abs() <= 1e-9 * pdf,
                        "{name}: density {pdf} handed on, {again} from the vertices"
                    );
                    let fresh =
                        measurement_contribution(&scene, &p.vertices, Relaxation::NONE, false)
                            .expect("a handed-on path carries light");
                    assert!((fresh.target - p.target).abs() <= 1e-6 * p.target);
                    let count = &mut lengths[p.segments()];
                    *count += 1;
                    assert!(
                        *count <= 2,
                        "{name}: three paths of {} segments",
                        p.segments()
                    );
                    if p.segments() >= 2 {
                        sum += p.target / pdf;
                        paths += 1;
                    }
                },
            );
            walks.add(sum);
        }
        let sigma = (camera.standard_error().powi(2) + walks.standard_error().powi(2)).sqrt();
        std::println!(
            "{name}: walks b = {} ± {} ({paths} paths), generator {} ± {}",
            walks.mean(),
            walks.standard_error(),
            camera.mean(),
            camera.standard_error()
        );
        assert!(
            (walks.mean() - camera.mean()).abs() < 5.0 * sigma,
            "{name}: next-event walks b = {} ± {}, camera generator {} ± {}",
            walks.mean(),
            walks.standard_error(),
            camera.mean(),
            camera.standard_error()
        );
        scene.assert_clean();
    }
}

/// The combined estimator with next-event walks as its independent
/// samples (docs/method.md §15), for plain MLT and the replica method at
/// their defaults otherwise, and with a chain step counted as 0.1 of a
/// sample (with the walks and with the large steps): the chain weighed by
/// the walk's density at its path, every walk's path by the same balance
/// heuristic.
#[test]
fn next_event_walks_combined_converge_to_the_path_tracer() {
    use tempera::render::{Independent, Method};
    let walks = Independent::NextEvent;
    // With a chain step at a tenth of a sample the walks make most of the
    // picture, and their caustics through the glossy spheres are
    // heavy-tailed: at 128 mutations per pixel the 16 seeds' mean
    // luminance came out 1.24% low, where 4 seeds at 2048 gave 0.998 ±
    // 0.003 of a 50 015-sample reference (`tempera render paper --method
    // mlt --independent next-event --chain-weight 0.1 --resolution 32x32
    // --mutations-per-pixel 2048 --chains 8 --seed 1..4`). Four times the
    // budget halves the noise of the mean against the 1% bound.
    for (name, method, independent, chain_weight, per_pixel) in [
        ("cornell-sphere", Method::Mlt, walks, None, 128),
        ("paper", Method::Mlt, walks, None, 128),
        ("paper", Method::Mlt, walks, Some(0.1), 512),
        ("paper", Method::Remlt, walks, Some(0.1), 512),
        (
            "paper",
            Method::Mlt,
            Independent::LargeSteps,
            Some(0.1),
            512,
        ),
    ] {
        let (scene, _, n_max) = scene(name, 32, 32);
        let label = format!(
            "{name} ({} with {independent:?}, chain weight {chain_weight:?})",
            method.name()
        );
        assert_converges(&label, &scene, |seed| {
            image_with(&scene, n_max, method, seed, per_pixel, |o| {
                o.independent = independent;
                o.chain_weight = chain_weight;
            })
        });
        scene.assert_clean();
    }
}

/// b over `draws` independent paths of `config`'s mixture of techniques
/// equals the camera generator's estimate `camera` (within 5σ): the
/// mixture density must be the one the draws have.
fn assert_mixture_gives<S: SceneQuery>(
    name: &str,
    scene: &S,
    config: &MltConfig,
    camera: &NormalizationEstimate,
    draws: usize,
    rng: &mut PcgSampler,
) {
    let mut mixed = NormalizationEstimate::default();
    let mut state = State::<16>::default();
    for _ in 0..draws {
        mixed.add(draw_independent(scene, config, rng, &mut state));
    }
    let sigma = (camera.standard_error().powi(2) + mixed.standard_error().powi(2)).sqrt();
    assert!(
        (mixed.mean() - camera.mean()).abs() < 5.0 * sigma,
        "{name}: mixture b = {} ± {}, camera generator {} ± {}",
        mixed.mean(),
        mixed.standard_error(),
        camera.mean(),
        camera.standard_error()
    );
}

/// The connection technique's density against the camera generator's
/// (docs/method.md §13): over paths of three segments or more without a
/// glossy vertex and with every vertex but the last reflecting (the paths
/// it can draw, less those whose connection may land in a narrow lobe,
/// whose f*/p has a tail these draws do not reach, as in
/// `light_tracing_density_matches_the_camera_generator`), E[f*/p] over its
/// draws must equal E[f*/p_camera] over camera paths. A split missing from
/// the sum, a stop probability where the walk had no choice, or a wrong
/// Jacobian on either side moves it. And the mixture of all three
/// techniques must give the camera generator's b over all paths.
#[test]
fn connection_density_matches_the_camera_generator() {
    const DRAWS: usize = 300_000;
    let compared = |p: &Path<16>| {
        let n = p.segments();
        n >= 3
            && p.vertices.iter().all(|v| !v.material.has_glossy_lobe())
            && p.vertices[..n - 1].iter().all(|v| v.material.reflects())
    };
    for name in SCENES {
        let (scene, config, _) = scene(name, 16, 16);
        let max = config.max_segments;
        let mut rng = PcgSampler::new(29, 0);
        let mut path = Path::<16>::new();
        let mut camera = NormalizationEstimate::default();
        let mut camera_long = NormalizationEstimate::default();
        let mut connected = NormalizationEstimate::default();
        for _ in 0..DRAWS {
            let w = if generate(&scene, &mut rng, max, Relaxation::NONE, &mut path) {
                path.target / path_pdf(&scene, &path.vertices, max, Relaxation::NONE)
            } else {
                0.0
            };
            camera.add(w);
            camera_long.add(if compared(&path) { w } else { 0.0 });
            let w = if generate_bidirectional(&scene, &mut rng, max, Relaxation::NONE, &mut path) {
                assert!(
                    path.segments() >= 3,
                    "{name}: a connected path of < 3 segments"
                );
                path.target / bidirectional_path_pdf(&scene, &path.vertices, max, Relaxation::NONE)
            } else {
                0.0
            };
            connected.add(if compared(&path) { w } else { 0.0 });
        }
        let sigma =
            (camera_long.standard_error().powi(2) + connected.standard_error().powi(2)).sqrt();
        assert!(
            (connected.mean() - camera_long.mean()).abs() < 5.0 * sigma,
            "{name}: connection b = {} ± {}, camera generator {} ± {} (both over the paths compared)",
            connected.mean(),
            connected.standard_error(),
            camera_long.mean(),
            camera_long.standard_error()
        );
        let mixed = MltConfig {
            light_tracing: 0.25,
            bidirectional: 0.35,
            ..config
        };
        assert_mixture_gives(name, &scene, &mixed, &camera, DRAWS, &mut rng);
        scene.assert_clean();
    }
}

/// For each scene and many random valid paths x: propose x' by a chain
/// perturbation, compute T(x→x') and T(x'→x) independently from the two
/// paths, and check f(x) T(x→x') a(x→x') = f(x') T(x'→x) a(x'→x) to 1e-4
/// (plus, for per-vertex sizes, the f32 conditioning of the recomputed
/// angles, [`angle_conditioning`]); also check the cached f against a fresh
/// evaluation with visibility. Every sizing rule: the paper's level angle
/// (the scene's, and two larger ones) and per-vertex lobe sizes, at the
/// real scene and at a relaxed level; the chains that reconnect at the
/// first diffuse vertex (docs/method.md §21) with both sizing rules; and
/// caustic perturbations, walked from the light (§22), with both, the
/// per-vertex sizes also at a relaxed level.
#[test]
fn perturbation_satisfies_detailed_balance() {
    for name in SCENES {
        let (scene, config, _) = scene(name, 32, 32);
        let rules = [
            (
                PerturbationSizes::LevelAngle {
                    max_angle: config.max_angle,
                },
                Relaxation::NONE,
            ),
            (
                PerturbationSizes::LevelAngle { max_angle: 0.1 },
                Relaxation::NONE,
            ),
            (
                PerturbationSizes::LevelAngle { max_angle: 0.5 },
                Relaxation::NONE,
            ),
            (
                PerturbationSizes::PerVertex(LobeSizes::DEFAULT),
                Relaxation::NONE,
            ),
            (
                PerturbationSizes::PerVertex(LobeSizes::DEFAULT),
                Relaxation::with_glossiness_scale(0.02),
            ),
        ]
        .map(|(sizes, relaxation)| (sizes, relaxation, ChainRule::Uniform));
        let reconnecting = [
            (
                PerturbationSizes::LevelAngle { max_angle: 0.1 },
                Relaxation::NONE,
                ChainRule::Reconnect,
            ),
            (
                PerturbationSizes::PerVertex(LobeSizes::DEFAULT),
                Relaxation::NONE,
                ChainRule::Reconnect,
            ),
            (
                PerturbationSizes::LevelAngle { max_angle: 0.1 },
                Relaxation::NONE,
                ChainRule::Caustic,
            ),
            (
                PerturbationSizes::PerVertex(LobeSizes::DEFAULT),
                Relaxation::NONE,
                ChainRule::Caustic,
            ),
            (
                PerturbationSizes::PerVertex(LobeSizes::DEFAULT),
                Relaxation::with_glossiness_scale(0.02),
                ChainRule::Caustic,
            ),
        ];
        for (sizes, relaxation, rule) in rules.into_iter().chain(reconnecting) {
            let mut rng = PcgSampler::new(5, 1);
            let (mut x, mut y) = (Path::<16>::new(), Path::<16>::new());
            let mut checked = 0;
            let mut sharp = 0;
            let mut tries = 0;
            while checked < 300 && tries < 200_000 {
                tries += 1;
                if !generate(&scene, &mut rng, config.max_segments, relaxation, &mut x) {
                    continue;
                }
                let Some(p) = propose(&scene, &mut rng, &x, relaxation, &sizes, rule, &mut y)
                else {
                    continue;
                };
                if y.target <= 0.0 {
                    continue;
                }
                let fresh = measurement_contribution(&scene, &y.vertices, relaxation, true);
                if let Some(fresh) = fresh {
                    let rel = (fresh.target - y.target).abs() / y.target;
                    assert!(
                        rel < 1e-5,
                        "{name}: cached f* {} vs fresh {}",
                        y.target,
                        fresh.target
                    );
                } else {
                    // Occluded only within the epsilon of a grazing
                    // reconnection; the chain's own test said visible.
                    continue;
                }
                let conditioning = match sizes {
                    PerturbationSizes::LevelAngle { .. } => Some(0.0),
                    PerturbationSizes::PerVertex(_) => {
                        angle_conditioning(&scene, &x, &y, p.s, p.e, &sizes, relaxation, rule)
                    }
                };
                let Some(conditioning) = conditioning else {
                    // An angle within its rounding error of a band's end.
                    continue;
                };
                let tolerance = 1e-4 + conditioning;
                sharp += (tolerance < 2e-2) as u32;
                let t_fwd = transition_density(&scene, &x, &y, p.s, p.e, &sizes, relaxation, rule);
                let t_rev = transition_density(&scene, &y, &x, p.s, p.e, &sizes, relaxation, rule);
                assert!(
                    t_fwd > 0.0 && t_rev > 0.0,
                    "{name} {sizes:?}: densities {t_fwd} {t_rev} s={} e={}",
                    p.s,
                    p.e
                );
                let ratio_rel = (t_rev / t_fwd / p.reverse_over_forward - 1.0).abs();
                assert!(
                    ratio_rel < tolerance,
                    "{name} {sizes:?}: closed-form ratio {} vs {} (tolerance {tolerance:e})",
                    p.reverse_over_forward,
                    t_rev / t_fwd
                );
                let a_fwd = acceptance(x.target, 1.0, y.target, p.reverse_over_forward) as f64;
                let a_rev =
                    acceptance(y.target, 1.0, x.target, 1.0 / p.reverse_over_forward) as f64;
                let lhs = x.target * t_fwd * a_fwd;
                let rhs = y.target * t_rev * a_rev;
                assert!(
                    (lhs - rhs).abs() <= tolerance * lhs.max(rhs),
                    "{name} {sizes:?}: {lhs} vs {rhs}"
                );
                checked += 1;
            }
            assert!(
                checked >= 300,
                "{name} {sizes:?}: only {checked} perturbations checked in {tries} tries"
            );
            // Tiny angles are checked only as well as f32 recomputes them;
            // most moves must still be checked to 2·10⁻².
            assert!(
                sharp >= checked / 2,
                "{name} {sizes:?}: only {sharp} of {checked} checked to 2e-2"
            );
        }
        scene.assert_clean();
    }
}

/// The relative error that recomputing the perturbation's angles in f32
/// puts on the per-vertex densities of the move `from` → `to` over (s, e),
/// or None when an angle lies within its error of a band's end (where the
/// density jumps, and a recomputed angle may land on either side).
///
/// A log-uniform density varies as 1/(α sin α), so an angle off by ε moves
/// it by up to about 2ε/α, and a ratio of the forward and reverse densities
/// by twice that. ε: each direction recomputed from stored points o, p
/// turns by up to √3·u·(|o| + 2|p|)/|p − o| + 4u (the rounding of both
/// points across the segment, then normalization); the base direction is
/// built from several such directions, and the reverse move recomputes all
/// of them on the other path: 16 times the worst term bounds the angle's
/// error (as the detailed_balance fuzz target argues). `rule` gives the
/// walk's direction.
#[allow(clippy::too_many_arguments)]
fn angle_conditioning(
    scene: &impl SceneQuery,
    from: &Path<16>,
    to: &Path<16>,
    s: isize,
    e: isize,
    sizes: &PerturbationSizes,
    relaxation: Relaxation,
    rule: ChainRule,
) -> Option<f64> {
    const U: f32 = f32::EPSILON / 2.0;
    let position = |p: &Path<16>, i: isize| {
        if i < 0 {
            scene.camera().position
        } else {
            p.vertices[i as usize].position
        }
    };
    let term = |o: Vec3, p: Vec3| {
        1.7321 * U * (o.length() + 2.0 * p.length()) / (p - o).length().max(f32::MIN_POSITIVE)
            + 4.0 * U
    };
    let mut total = 0.0;
    let step = rule.step();
    for (j, next) in retraced(rule, s, e) {
        let base = base_direction_along(scene, from, to, s, j, step)?;
        let (dir, _) = traced_segment_to(scene, to, j, next)?;
        let alpha = angle_between(base, dir);
        let mut worst = 0.0f32;
        for path in [from, to] {
            let next = path.vertices[next as usize].position;
            worst = worst.max(term(trace_origin(scene, path, j, next), next));
            if j != s {
                worst = worst.max(term(position(path, j - step), position(path, j)));
            }
        }
        let error = 16.0 * worst;
        for path in [from, to] {
            let radial = sizes.at(scene.camera(), material_at(path, j), relaxation);
            if radial.distance_to_edge(alpha) <= error {
                return None;
            }
        }
        total += 4.0 * (error / alpha.max(f32::MIN_POSITIVE)) as f64;
    }
    Some(total)
}

#[test]
fn mlt_converges_to_the_path_tracer() {
    for name in SCENES {
        let (scene, config, _) = scene(name, 32, 32);
        assert_converges(name, &scene, |seed| {
            metropolis_image::<_, MltChain>(&scene, &config, seed, 128)
        });
        scene.assert_clean();
    }
}

/// Perturbations that reconnect at the first diffuse vertex after their
/// start (docs/method.md §21), mixed with the uniform rule, converge to the
/// path tracer through the render the command line runs: path-space MLT
/// on `cornell-sphere` (every vertex diffuse but the sphere's) and `paper`
/// (glossy back wall and spheres, so most chains trace through glossy
/// vertices first), the replica method in path space (every level
/// reconnects, at its own glossiness), and primary-space MLT whose path
/// moves reconnect (the new path's numbers drawn by inverting the
/// generator). A pair the reverse move would not choose, or a choice count
/// that differs between the two paths, would show here as a bias; the
/// detailed-balance test checks the densities move by move.
///
/// At 128 mutations per pixel, not 64: when the bootstrap's paths joined
/// the picture (docs/method.md §23) seeds 0–15 put `paper`'s block 8
/// (third row, first column) 5.2σ low for primary-space MLT with path moves
/// (0.0435 against 0.0474). Over 48 seeds at 64 that block is 0.966 ±
/// 0.016 of a 32 768-sample path tracer with the pool's paths and 0.967 ±
/// 0.023 without, its seeds' median 0.93 and their largest 1.6–1.7: a
/// short run's seed means skewed low where rare bright paths carry the
/// block, the same with the pool or without (the pool narrows the seeds'
/// spread, and the 4σ bound with it). At 128, seeds 0–31: 0.998 ± 0.023
/// and 1.004 ± 0.030.
#[test]
fn chains_that_reconnect_at_diffuse_vertices_converge_to_the_path_tracer() {
    use tempera::render::{Method, Space};
    assert_rules_converge(
        &[
            ("cornell-sphere", Method::Mlt, Space::Path, 0.0, 0.5, 0.0),
            ("paper", Method::Mlt, Space::Path, 0.0, 0.5, 0.0),
            ("paper", Method::Remlt, Space::Path, 0.0, 1.0, 0.0),
            ("paper", Method::Mlt, Space::Primary, 0.3, 1.0, 0.0),
        ],
        false,
        128,
    );
}

/// Caustic perturbations (docs/method.md §22), walked from the light to
/// the last diffuse vertex, converge to the path tracer: path-space MLT on
/// `cornell-sphere` (the ceiling light's caustic through the glossy
/// sphere) and on `paper` with all three (s, e) rules mixed, the replica
/// method in path space, and primary-space MLT whose path moves are all
/// caustic. Level 0's chain alone makes the picture, at a large-step
/// probability of 0.1, so that the perturbations shape it (with the
/// default combined estimator at 0.5 the large steps carry much of it). A
/// walk whose area factors drop the 1/d² fails it at once; the sharp check
/// of every factor is `perturbation_satisfies_detailed_balance`.
#[test]
fn caustic_perturbations_converge_to_the_path_tracer() {
    use tempera::render::{Method, Space};
    assert_rules_converge(
        &[
            ("cornell-sphere", Method::Mlt, Space::Path, 0.0, 0.0, 0.5),
            ("paper", Method::Mlt, Space::Path, 0.0, 0.3, 0.4),
            ("paper", Method::Remlt, Space::Path, 0.0, 0.0, 0.5),
            ("paper", Method::Mlt, Space::Primary, 0.3, 0.0, 1.0),
        ],
        true,
        64,
    );
}

/// Renders each (scene, method, space, path moves, reconnection, caustic)
/// through the command line's render and checks it against the path tracer;
/// `chain_only`: with level 0's chain alone at a large-step probability of
/// 0.1; `per_pixel` mutations per pixel.
fn assert_rules_converge(
    rows: &[(
        &str,
        tempera::render::Method,
        tempera::render::Space,
        f32,
        f32,
        f32,
    )],
    chain_only: bool,
    per_pixel: u32,
) {
    for &(name, method, space, path_moves, reconnection, caustic) in rows {
        let (scene, _, n_max) = scene(name, 32, 32);
        let label = format!(
            "{name} ({} in {} space, reconnection {reconnection}, caustic {caustic})",
            method.name(),
            space.name()
        );
        assert_converges(&label, &scene, |seed| {
            image_with(&scene, n_max, method, seed, per_pixel, |o| {
                o.space = space;
                o.path_moves = Some(path_moves);
                o.reconnection = Some(reconnection);
                o.caustic = caustic;
                if chain_only {
                    o.estimator = Some(tempera::render::Estimator::Level0);
                    o.large_step_probability = Some(0.1);
                }
            })
        });
        scene.assert_clean();
    }
}

/// Plain MLT as the command line runs it by default (primary sample space,
/// a quarter of the large steps light-traced, the large steps combined
/// with the chain at a large-step probability of 0.5, a chain step counted
/// as a tenth of a large step; host/src/render/settings.rs): the weights
/// of every part at once.
#[test]
fn mlt_with_its_defaults_converges_to_the_path_tracer() {
    for name in ["cornell-sphere", "paper"] {
        let (scene, _, n_max) = scene(name, 32, 32);
        assert_converges(&format!("{name} (mlt's defaults)"), &scene, |seed| {
            default_image(&scene, n_max, tempera::render::Method::Mlt, seed, 128)
        });
        scene.assert_clean();
    }
}

/// Large steps drawn half by light tracing (docs/method.md §12): the
/// acceptance and b weigh every independent path by the mixture of both
/// generators' densities; a path weighed by the generator that drew it
/// alone, or a light path whose density misses a factor, is a bias here.
#[test]
fn mlt_with_light_tracing_converges_to_the_path_tracer() {
    for name in ["cornell-sphere", "paper"] {
        let (scene, config, _) = scene(name, 32, 32);
        let config = MltConfig {
            light_tracing: 0.5,
            ..config
        };
        assert_converges(&format!("{name} (light tracing)"), &scene, |seed| {
            metropolis_image::<_, MltChain>(&scene, &config, seed, 128)
        });
        scene.assert_clean();
    }
}

/// Large steps from all three techniques, the connection technique's
/// density summed over its splits (docs/method.md §13): a split left out
/// of the sum or a path weighed by its own technique alone is a bias here.
#[test]
fn mlt_with_connections_converges_to_the_path_tracer() {
    for name in ["cornell-sphere", "paper"] {
        let (scene, config, _) = scene(name, 32, 32);
        let config = MltConfig {
            light_tracing: 0.25,
            bidirectional: 0.35,
            ..config
        };
        assert_converges(&format!("{name} (connections)"), &scene, |seed| {
            metropolis_image::<_, MltChain>(&scene, &config, seed, 128)
        });
        scene.assert_clean();
    }
}

/// Per-vertex perturbation sizes (a density that differs between the old
/// and the new vertex where they differ in material) converge too.
///
/// At 256 mutations per pixel, not 128: when the emitter sampling's draws
/// changed (issue 13), seeds 0–15 at 128 put two neighbouring
/// `cornell-sphere` blocks of the bottom row 4.2σ and 4.5σ low (0.1220
/// against 0.1305, 0.0804 against 0.0872, a 16 384-sample path tracer),
/// while seeds 16–63 of the same render agree (t = −0.4, −1.3): the seed
/// means of a short run are skewed low where rare paths carry much of a
/// block, which the seeds' spread does not show. At 256 seeds 0–15 pass.
#[test]
fn mlt_with_per_vertex_sizes_converges_to_the_path_tracer() {
    for name in SCENES {
        let (scene, config, _) = scene(name, 32, 32);
        let config = MltConfig {
            lobe_sizes: Some(LobeSizes::DEFAULT),
            ..config
        };
        assert_converges(name, &scene, |seed| {
            metropolis_image::<_, MltChain>(&scene, &config, seed, 256)
        });
        scene.assert_clean();
    }
}

/// PSSMLT with the path tracer as its generator converges to the path
/// tracer.
#[test]
fn pssmlt_converges_to_the_path_tracer() {
    for name in SCENES {
        let (scene, _, _) = scene(name, 32, 32);
        assert_converges(name, &scene, |seed| {
            metropolis_image::<_, PssmltChain>(&scene, &PssmltConfig::default(), seed, 128)
        });
        scene.assert_clean();
    }
}

/// PSSMLT with its large steps also splatted as independent samples,
/// balance-heuristic weights between them and the chain (kernel/src/combined.rs):
/// weights that do not sum to 1, a large step splatted at another rate
/// than the film resolves it, or the chain's part scaled without b is a
/// bias here.
#[test]
fn pssmlt_with_its_large_steps_combined_converges_to_the_path_tracer() {
    let config = PssmltConfig {
        estimator: Estimator::Combined,
        ..PssmltConfig::default()
    };
    for name in ["cornell-sphere", "paper"] {
        let (scene, _, _) = scene(name, 32, 32);
        assert_converges(&format!("{name} (combined)"), &scene, |seed| {
            metropolis_image::<_, PssmltChain>(&scene, &config, seed, 128)
        });
        scene.assert_clean();
    }
}

/// The bootstrap's level-0 paths in the picture as independent samples
/// (docs/method.md §23), as many as the large steps (a pool of 2¹⁶ draws
/// against 128 · 1024 / 2), 128 mutations per pixel as
/// `mlt_with_its_defaults_converges_to_the_path_tracer` (at 64, `paper`'s
/// image mean spreads 2.8% from seed to seed with the pool or without,
/// too much for the 1% bound over 16 seeds): a pool sample weighed otherwise than a
/// large step, the film's independent samples scaled by the large steps'
/// count alone, or the pool counted twice would show here as a bias.
/// Through the render the command line runs, in both spaces and for
/// PSSMLT (the replica method's defaults splat theirs too: tests/tests/remlt.rs). (At 8 mutations per pixel against a pool of 2¹⁸, where
/// the weights give the pool nearly all of the picture, path-space MLT's
/// image mean spread 1.1% from seed to seed on `cornell-sphere`, 0.48%
/// with the pool discarded: a mean of 16 seeds is then too loose for the
/// 1% bound, though the 2×2-block relMSE is lower with the pool.)
#[test]
fn the_bootstrap_in_the_picture_converges_to_the_path_tracer() {
    use tempera::render::{Method, Space};
    for name in ["cornell-sphere", "paper"] {
        let (scene, _, n_max) = scene(name, 32, 32);
        for (label, method, space) in [
            ("mlt", Method::Mlt, Space::Primary),
            ("mlt, path space", Method::Mlt, Space::Path),
            ("pssmlt, combined", Method::Pssmlt, Space::Primary),
        ] {
            assert_converges(
                &format!("{name} ({label}, bootstrap splatted)"),
                &scene,
                |seed| {
                    image_with(&scene, n_max, method, seed, 128, |m| {
                        m.space = space;
                        m.bootstrap = Some(1 << 16);
                        if method == Method::Pssmlt {
                            m.estimator = Some(tempera::render::Estimator::Combined);
                        }
                    })
                },
            );
        }
        scene.assert_clean();
    }
}

/// The same seed and thread count give the identical image twice; another
/// seed gives another image.
#[test]
fn mlt_is_reproducible() {
    let (scene, config, _) = scene("paper", 16, 16);
    let stop = AtomicBool::new(false);
    let run = |seed| {
        let settings = MetropolisSettings {
            budget: Budget::PerPixel(64),
            threads: 2,
            seed,
            chains: 6,
            bootstrap: Some(6000),
            pool_samples: true,
        };
        render_metropolis::<_, MltChain>(&scene, &config, &settings, Controls::new(&stop))
            .unwrap()
            .0
    };
    let (a, b, c) = (run(4), run(4), run(5));
    assert_eq!(a.image, b.image);
    assert_eq!(a.mutations, 64 * 256);
    assert_eq!(a.stats, b.stats);
    assert_ne!(a.image, c.image);
    scene.assert_clean();
}

/// A scene whose only light faces away from everything the camera can see
/// is refused by the bootstrap with a message, not rendered black.
#[test]
fn no_light_carrying_path_is_a_clear_error() {
    let mut desc = builtin_scene("cornell").unwrap().unwrap();
    desc.camera = desc.camera.with_resolution(16, 16).unwrap();
    for t in &mut desc.triangles {
        if desc.materials[t.material as usize].material.is_emissive() {
            // Lift the light above the ceiling and turn it to face up.
            for v in &mut t.vertices {
                v.y += 1.0;
            }
            t.vertices.swap(1, 2);
        }
    }
    let scene = CheckedScene::new(BvhScene::build(&desc));
    let config = MltConfig::for_scene(desc.max_glossiness());
    let settings = MetropolisSettings {
        budget: Budget::PerPixel(1),
        threads: 2,
        seed: 1,
        chains: 2,
        bootstrap: Some(20_000),
        pool_samples: true,
    };
    let stop = AtomicBool::new(false);
    let err = render_metropolis::<_, MltChain>(&scene, &config, &settings, Controls::new(&stop))
        .unwrap_err();
    assert!(err.to_string().contains("no light-carrying path"), "{err}");
    scene.assert_clean();
}
