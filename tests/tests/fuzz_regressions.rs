//! Regression tests for findings of the fuzz targets in `fuzz/` (see
//! fuzz/README.md for how a crash artifact becomes a test here). Each test
//! names the target, the input that failed and the fix.

use tempera_kernel::{Material, Vec3};

/// `brdf`, crash-c79aa0b3: a material whose diffuse albedo is far below its
/// specular one (k_d = (0, 0, 4.9·10⁻³⁶), k_s = 0.85) had f > 0 (the diffuse
/// lobe) but pdf = 0 outside the glossy lobe: the lobe probability
/// s / (d + s) rounded to exactly 1, so the diffuse lobe was never sampled
/// and the generator could not produce paths that need it. Fixed in
/// `Material::glossy_lobe_probability` (kernel/src/material.rs): below 1
/// whenever there is a diffuse lobe.
#[test]
fn tiny_diffuse_lobe_keeps_a_positive_pdf() {
    let m = Material {
        diffuse: Vec3::new(0.0, 0.0, 4.890057e-36),
        specular: Vec3::new(0.0, 0.8509804, 0.8509804),
        glossiness: 2.6796768,
        emission: Vec3::ZERO,
    };
    let scale = 0.01542536;
    let n = Vec3::new(-0.5264657, -0.85019636, -0.00019859253);
    let w = Vec3::new(-0.4474956, 0.27753207, -0.8501315);
    let f = m.eval(n, w, w, scale);
    let p = m.pdf(n, w, w, scale);
    assert!(f.max_element() > 0.0, "{f}");
    assert!(p > 0.0, "f = {f} > 0 but pdf = {p}");
    assert!(m.glossy_lobe_probability() < 1.0);
    // And the same for any diffuse weight down to the smallest normal f32,
    // away from the glossy lobe (wi = wo at grazing: far off the mirror).
    for kd in [1e-8f32, 1e-20, 1e-30, f32::MIN_POSITIVE] {
        let m = Material::glossy(Vec3::splat(kd), Vec3::splat(0.9), 1000.0);
        let wo = Vec3::new(0.6, 0.0, 0.8);
        let wi = Vec3::new(-0.8, 0.0, 0.6);
        assert!(m.eval(Vec3::Z, wo, wi, 1.0).max_element() > 0.0);
        assert!(m.pdf(Vec3::Z, wo, wi, 1.0) > 0.0, "k_d = {kd}");
        // The largest uniform the samplers produce, 1 − 2⁻²⁴, picks the
        // diffuse lobe: a cosine-distributed direction with f, pdf > 0.
        let s = m
            .sample(Vec3::Z, wo, [1.0 - f32::EPSILON / 2.0, 0.3, 0.7], 1.0)
            .unwrap();
        assert!(s.pdf > 0.0 && s.value.max_element() > 0.0, "{s:?}");
    }
    // A material without a diffuse lobe still samples only its glossy one.
    let g = Material::glossy(Vec3::ZERO, Vec3::splat(0.9), 1000.0);
    assert_eq!(g.glossy_lobe_probability(), 1.0);
}
