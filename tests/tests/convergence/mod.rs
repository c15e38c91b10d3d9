//! The shared convergence check of the Metropolis methods against the path
//! tracer (used by the mlt, pssmlt and remlt tests).

use tempera::accel::BvhScene;
use tempera::image::Image;
use tempera::render::metropolis::{MetropolisSettings, render_metropolis};
use tempera::render::{Budget, Controls, PathTracedSettings, render_path_traced};
use tempera::scene::load::builtin_scene;
use tempera_kernel::MltConfig;
use tempera_kernel::{Chain, CheckedScene, PathTracer, SceneQuery};

/// A built-in scene at `w × h`, every query checked against the
/// `SceneQuery` contracts (`assert_clean` it at the end of a test), its
/// level-0 MLT configuration and n_M.
#[allow(dead_code)]
pub fn scene(name: &str, w: u32, h: u32) -> (CheckedScene<BvhScene>, MltConfig, Option<f32>) {
    let mut desc = builtin_scene(name).unwrap().unwrap();
    desc.camera = desc.camera.with_resolution(w, h).unwrap();
    let n = desc.max_glossiness();
    // The other-way-round shadow ray on every 8th call: the convergence
    // renders ask the same scene millions of times, and checking all of
    // them made the tests a third slower.
    let scene = CheckedScene::new(BvhScene::build(&desc)).checking_symmetry_every(8);
    (scene, MltConfig::for_scene(n), n)
}

/// A Metropolis render as the convergence tests run it: chains of type
/// `C` configured by `config`, 8 chains on 2 threads, `per_pixel`
/// mutations per pixel, the adaptive bootstrap.
#[allow(dead_code)]
pub fn metropolis_image<S, C>(scene: &S, config: &C::Config, seed: u64, per_pixel: u32) -> Image
where
    S: SceneQuery + Sync + ?Sized,
    C: Chain + Send,
    C::Config: Sync,
    C::Candidate: Send + Sync,
{
    let settings = MetropolisSettings {
        budget: Budget::PerPixel(per_pixel),
        threads: 2,
        seed,
        chains: 8,
        bootstrap: None,
    };
    render_metropolis::<S, C>(scene, config, &settings, Controls::default())
        .unwrap()
        .0
        .image
}

pub fn block_means(image: &Image, block: u32) -> Vec<[f64; 3]> {
    let (bw, bh) = (image.width / block, image.height / block);
    let mut out = vec![[0.0; 3]; (bw * bh) as usize];
    for y in 0..bh * block {
        for x in 0..bw * block {
            let p = image.get(x, y);
            let o = &mut out[((y / block) * bw + x / block) as usize];
            for c in 0..3 {
                o[c] += p[c] as f64 / (block * block) as f64;
            }
        }
    }
    out
}

const LUMINANCE: [f64; 3] = [0.2126, 0.7152, 0.0722];

/// Luminance of each `block`×`block` block's mean.
pub fn block_luminance(image: &Image, block: u32) -> Vec<f64> {
    block_means(image, block)
        .iter()
        .map(|m| (0..3).map(|c| LUMINANCE[c] * m[c]).sum())
        .collect()
}

/// The images `render(seed)` make converge to the path tracer's: the
/// luminance of each 8×8 block, averaged over 16 independent seeds, agrees
/// with the path tracer within 4 standard errors (the method's spread
/// estimated from the seeds, the path tracer's from its per-pixel variance),
/// and the overall mean luminance within 1%. With 16 seeds the error
/// estimate has 15 degrees of freedom: a 4σ excursion has probability
/// ≈ 10⁻³ per block.
pub fn assert_converges<S: SceneQuery + Sync>(
    name: &str,
    scene: &S,
    render: impl Fn(u64) -> Image,
) {
    let seeds = 16;
    let runs: Vec<Vec<f64>> = (0..seeds).map(|s| block_luminance(&render(s), 8)).collect();
    let settings = PathTracedSettings {
        budget: Budget::PerPixel(2048),
        threads: 2,
        seed: 99,
        first_pass: 0,
        tracer: PathTracer::default(),
    };
    let (film, _) = render_path_traced(scene, &settings, Controls::default());
    let pt = block_luminance(&film.resolve(), 8);
    // The path tracer's block variance, without the (positive) channel
    // covariances: small against the method's anyway.
    let pt_var: Vec<f64> = block_means(&film.variance_of_mean(), 8)
        .iter()
        .map(|v| {
            (0..3)
                .map(|c| LUMINANCE[c] * LUMINANCE[c] * v[c])
                .sum::<f64>()
                / 64.0
        })
        .collect();
    let (mut total, mut total_pt) = (0.0, 0.0);
    for k in 0..pt.len() {
        let xs: Vec<f64> = runs.iter().map(|r| r[k]).collect();
        let mean = xs.iter().sum::<f64>() / seeds as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>()
            / (seeds as f64 - 1.0)
            / seeds as f64;
        let sigma = (var + pt_var[k]).sqrt();
        assert!(
            (mean - pt[k]).abs() < 4.0 * sigma,
            "{name}: block {k}: {mean} vs path tracer {} (σ {sigma})",
            pt[k]
        );
        total += mean;
        total_pt += pt[k];
    }
    assert!(
        (total / total_pt - 1.0).abs() < 0.01,
        "{name}: mean luminance {total} vs path tracer {total_pt}"
    );
}
