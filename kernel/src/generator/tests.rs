use super::*;
use crate::analytic::{AnalyticScene, Parallelogram, Sphere};
use crate::camera::Camera;
use crate::material::Material;
use crate::sampler::PcgSampler;

/// The Cornell red: its largest channel is 3.4 times its luminance.
const RED: Vec3 = Vec3::new(0.63, 0.065, 0.05);

/// Inside a red diffuse sphere lit by a small downward lamp, every path's
/// f*/p is a camera factor, one weight f·cos/(p_ω·ρ) per bounce and a
/// light factor, and only the bounces' weights depend on the path's length.
/// With ρ the largest channel of the albedo a bounce weighs at most 1 in
/// every channel, so the longest paths' f*/p stays within the shortest
/// ones' (here 0.017 against 0.024). With ρ the luminance each bounce
/// multiplied the red by 3.4, and the largest weight of 40 paths of seven
/// segments or more was 360 times the short ones': in the paper's scene one
/// path of five red bounces had f*/p = 1.7·10⁴ b and held a chain of the
/// replica method in one pixel for a twelfth of its sweeps (render seed
/// 2004, docs/method.md §16).
#[test]
fn extension_weights_stay_bounded_on_a_saturated_wall() {
    let spheres = [Sphere::new(Vec3::ZERO, 1.0, Material::diffuse(RED)).facing_inward()];
    let quads = [Parallelogram::new(
        Vec3::new(-0.1, 0.9, -0.1),
        Vec3::new(0.2, 0.0, 0.0),
        Vec3::new(0.0, 0.0, 0.2),
        Material::emitter(Vec3::splat(10.0)),
    )];
    let camera = Camera::look_at(
        Vec3::new(0.0, -0.3, 0.6),
        Vec3::new(0.0, 0.0, -1.0),
        Vec3::Y,
        60.0,
        16,
        16,
    )
    .unwrap();
    let scene = AnalyticScene::new(&spheres, &quads, camera);
    let max_segments = 16;
    let mut rng = PcgSampler::new(5, 0);
    let mut path = Path::<16>::new();
    let (mut short, mut long) = (0.0f64, 0.0f64);
    let mut long_paths = 0;
    for _ in 0..200_000 {
        if !generate(&scene, &mut rng, max_segments, Relaxation::NONE, &mut path) {
            continue;
        }
        let p = path_pdf(&scene, &path.vertices, max_segments, Relaxation::NONE);
        assert!(p > 0.0, "a drawn path has density 0");
        let weight = path.target / p;
        match path.segments() {
            2 | 3 => short = short.max(weight),
            s if s >= 7 => {
                long = long.max(weight);
                long_paths += 1;
            }
            _ => {}
        }
    }
    assert!(long_paths >= 20, "{long_paths} paths of 7+ segments");
    assert!(short > 0.0);
    assert!(
        long <= 1.5 * short,
        "largest f*/p: {long} over {long_paths} paths of 7+ segments, {short} over 2-3"
    );
}
