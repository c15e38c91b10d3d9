//! The shared convergence check of the Metropolis methods against the path
//! tracer (used by the mlt, pssmlt and remlt tests).

use std::sync::{Arc, Mutex};

use tempera::accel::BvhScene;
use tempera::image::Image;
use tempera::render::metropolis::{MetropolisSettings, render_metropolis};
use tempera::render::{
    Budget, Controls, Method, PathTracedSettings, RenderSettings, render, render_path_traced,
};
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
        pool_samples: true,
    };
    render_metropolis::<S, C>(scene, config, &settings, Controls::default())
        .unwrap()
        .0
        .image
}

/// A render with every default of `method` but the budget, seed and chain
/// count (as [`metropolis_image`]'s), through the render the command line
/// runs: the defaults' combination is checked as users get it.
#[allow(dead_code)]
pub fn default_image<S: SceneQuery + Sync>(
    scene: &S,
    n_max: Option<f32>,
    method: Method,
    seed: u64,
    per_pixel: u32,
) -> Image {
    image_with(scene, n_max, method, seed, per_pixel, |_| {})
}

/// [`default_image`] with the command line's options changed by `options`.
#[allow(dead_code)] // Not every test file that includes this module uses it.
pub fn image_with<S: SceneQuery + Sync>(
    scene: &S,
    n_max: Option<f32>,
    method: Method,
    seed: u64,
    per_pixel: u32,
    options: impl Fn(&mut tempera::render::MetropolisOptions),
) -> Image {
    let mut settings = RenderSettings::new(method, 2);
    settings.seed = seed;
    settings.budget = Budget::PerPixel(per_pixel);
    settings.metropolis.chains = Some(8);
    options(&mut settings.metropolis);
    render(scene, n_max, &settings, Controls::default())
        .expect("render")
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
    let reference = path_traced_reference(scene);
    let (pt, pt_var) = (&reference.luminance, &reference.variance);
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

/// The path tracer's 8×8-block luminance of a scene and its variance.
struct Reference {
    /// The bits of the scene's one-sample-per-pixel image at a seed of its
    /// own: the path tracer is deterministic per seed and thread count,
    /// so the same scene at the same size gives the same bits; another
    /// size gives another number of them, and another scene the same
    /// bits only if every channel of every pixel agrees with this one's.
    fingerprint: Vec<u32>,
    luminance: Vec<f64>,
    variance: Vec<f64>,
}

/// The references this test process has rendered. Most convergence checks
/// are against the same few scenes (`paper` at 32×32 in most), and each
/// 2048-sample reference took about as long as two of the sixteen seeds'
/// renders: rendering it once per scene, not once per check, gives every
/// check the identical reference it would have rendered itself.
static REFERENCES: Mutex<Vec<Arc<Reference>>> = Mutex::new(Vec::new());

fn path_traced_reference<S: SceneQuery + Sync>(scene: &S) -> Arc<Reference> {
    let settings = |per_pixel, seed| PathTracedSettings {
        budget: Budget::PerPixel(per_pixel),
        threads: 2,
        seed,
        first_pass: 0,
        tracer: PathTracer::default(),
    };
    let (sketch, _) = render_path_traced(scene, &settings(1, 98), Controls::default());
    let fingerprint: Vec<u32> = sketch
        .resolve()
        .pixels
        .iter()
        .flat_map(|p| p.map(f32::to_bits))
        .collect();
    let known = |list: &[Arc<Reference>]| {
        list.iter()
            .find(|r| r.fingerprint == fingerprint)
            .map(Arc::clone)
    };
    if let Some(r) = known(&REFERENCES.lock().unwrap()) {
        return r;
    }
    // Rendered outside the lock, so that checks of other scenes on other
    // test threads need not wait; two threads that miss the same scene at
    // once render the same reference twice, and both keep the first.
    let (film, _) = render_path_traced(scene, &settings(2048, 99), Controls::default());
    let luminance = block_luminance(&film.resolve(), 8);
    // The path tracer's block variance, without the (positive) channel
    // covariances: small against the method's anyway.
    let variance: Vec<f64> = block_means(&film.variance_of_mean(), 8)
        .iter()
        .map(|v| {
            (0..3)
                .map(|c| LUMINANCE[c] * LUMINANCE[c] * v[c])
                .sum::<f64>()
                / 64.0
        })
        .collect();
    let mut list = REFERENCES.lock().unwrap();
    if let Some(r) = known(&list) {
        return r;
    }
    let r = Arc::new(Reference {
        fingerprint,
        luminance,
        variance,
    });
    list.push(Arc::clone(&r));
    r
}
