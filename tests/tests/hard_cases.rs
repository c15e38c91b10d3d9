use tempera::accel::BvhScene;
use tempera::scene::load::builtin_scene;
use tempera_kernel::generator::{generate, path_pdf};
use tempera_kernel::mh::NormalizationEstimate;
use tempera_kernel::path::Path;
use tempera_kernel::PcgSampler;

#[test]
fn scratch_scaled_b() {
    for s in [1.0f32, 1e-3, 1e4] {
        let mut desc = builtin_scene("paper").unwrap().unwrap();
        desc.camera = desc.camera.with_resolution(16, 16).unwrap();
        desc.camera.position *= s;
        for t in &mut desc.triangles { for v in &mut t.vertices { *v *= s; } }
        for sp in &mut desc.spheres { sp.center *= s; sp.radius *= s; }
        let scene = BvhScene::build(&desc);
        let mut b = NormalizationEstimate::default();
        let mut rng = PcgSampler::new(11, 0);
        let mut path = Path::<16>::new();
        let mut by_len = [0f64; 17];
        let mut zero_pdf = 0;
        for _ in 0..200_000 {
            let w = if generate(&scene, &mut rng, 16, 1.0, &mut path) {
                let p = path_pdf(&scene, &path.vertices, 16, 1.0);
                if !(p > 0.0) { zero_pdf += 1; }
                let w = path.target / p;
                if w.is_finite() { by_len[path.vertices.len()] += w as f64; }
                w
            } else { 0.0 };
            b.add(w);
        }
        println!("s={s}: b = {} ± {}, zero pdf {zero_pdf}, by len {:?}", b.mean(), b.standard_error(), by_len.map(|x| (x / 200_000.0 * 1e4).round() / 1e4));
    }
}
