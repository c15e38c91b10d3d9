//! Regression tests for findings of the fuzz targets in `fuzz/` (see
//! fuzz/README.md for how a crash artifact becomes a test here). Each test
//! names the target, the input that failed and the fix.

use tempera_kernel::Relaxation;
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
    let f = m.eval(n, w, w, Relaxation::with_glossiness_scale(scale));
    let p = m.pdf(n, w, w, Relaxation::with_glossiness_scale(scale));
    assert!(f.max_element() > 0.0, "{f}");
    assert!(p > 0.0, "f = {f} > 0 but pdf = {p}");
    assert!(m.glossy_lobe_probability() < 1.0);
    // And the same for any diffuse weight down to the smallest normal f32,
    // away from the glossy lobe (wi = wo at grazing: far off the mirror).
    for kd in [1e-8f32, 1e-20, 1e-30, f32::MIN_POSITIVE] {
        let m = Material::glossy(Vec3::splat(kd), Vec3::splat(0.9), 1000.0);
        let wo = Vec3::new(0.6, 0.0, 0.8);
        let wi = Vec3::new(-0.8, 0.0, 0.6);
        assert!(m.eval(Vec3::Z, wo, wi, Relaxation::NONE).max_element() > 0.0);
        assert!(m.pdf(Vec3::Z, wo, wi, Relaxation::NONE) > 0.0, "k_d = {kd}");
        // The largest uniform the samplers produce, 1 − 2⁻²⁴, picks the
        // diffuse lobe: a cosine-distributed direction with f, pdf > 0.
        let s = m
            .sample(
                Vec3::Z,
                wo,
                [1.0 - f32::EPSILON / 2.0, 0.3, 0.7],
                Relaxation::NONE,
            )
            .unwrap();
        assert!(s.pdf > 0.0 && s.value.max_element() > 0.0, "{s:?}");
    }
    // A material without a diffuse lobe still samples only its glossy one.
    let g = Material::glossy(Vec3::ZERO, Vec3::splat(0.9), 1000.0);
    assert_eq!(g.glossy_lobe_probability(), 1.0);
}

/// `brdf`, crash-99ee0b05 (after 67 M executions): a glossy material on a
/// strongly relaxed level (n · scale = 0.0205 · 1.79·10⁻⁶ ≈ 3.7·10⁻⁸), with
/// wi at N·L = 2·10⁻⁴⁴: f > 0 (the diffuse lobe) but pdf = 0. The diffuse
/// part of the pdf is below the smallest f32, as it should be, but the
/// glossy part is ≈ 1.4·10⁻²² (f64) and came out 0 because `beckmann_d`
/// formed n² · e⁻ᵉ ≈ 10⁻⁴⁷ before dividing by cos⁴θ_h. Fixed in
/// `material::beckmann_d` (grouping that keeps both factors in range) and
/// `beckmann_reflection_pdf` (Jacobian factor first).
#[test]
fn rough_relaxed_lobe_keeps_a_positive_pdf_at_grazing_light() {
    let m = Material {
        diffuse: Vec3::new(0.1764706, 0.039215688, 0.039215688),
        specular: Vec3::new(1.4693681e-38, 0.9607843, 0.9607843),
        glossiness: 0.020547045,
        emission: Vec3::ZERO,
    };
    let scale = 1.7855576e-6;
    let n = Vec3::new(0.0, 0.0, 1.0);
    let wo = Vec3::new(-0.34257063, 0.93949205, 1.4937341e-9);
    // The crash had N·L = 2.1·10⁻⁴⁴, which now counts as tangent (f = pdf
    // = 0, see the next test); 10⁻²⁸ keeps the case: a diffuse pdf part of
    // ~10⁻³⁰ beside the glossy ~10⁻²², which underflowed to 0.
    let wi = Vec3::new(2.3596255e-32, -1.0000001, 1e-28);
    let f = m.eval(n, wo, wi, Relaxation::with_glossiness_scale(scale));
    let p = m.pdf(n, wo, wi, Relaxation::with_glossiness_scale(scale));
    assert!(f.max_element() > 0.0, "{f}");
    assert!(p > 0.0, "f = {f} > 0 but pdf = {p}");
    // The f64 density of this pair (glossy lobe only: the diffuse part is
    // ~10⁻⁴⁵), from the same formulas as the fuzz target's `pdf64`.
    let reference = glossy_pdf64(&m, n, wo, wi, scale);
    assert!(reference > 1e-23, "{reference}");
    let rel = (p as f64 - reference).abs() / reference;
    // Inputs rounded to f32 (the half vector's N·H ≈ 4·10⁻⁹ is a difference
    // of such components) and e ≈ 73 in the exponent: e's relative error of
    // a few u becomes ~e·4u ≈ 2·10⁻⁵ in e⁻ᵉ. 10⁻³ leaves room for the
    // cancellation in N·H; a wrong formula is off by orders of magnitude.
    assert!(
        rel < 1e-3,
        "pdf {p} vs f64 {reference}: relative error {rel}"
    );
}

/// `brdf`, crash-5e334f5a (after 59 M executions): k_d = (0.18, 0.04, 0.04),
/// a sharp lobe (n·scale ≈ 1.5·10⁴), wo grazing (N·V = 1.5·10⁻⁹) and wi at
/// N·L = 2.1·10⁻⁴⁴ nearly opposite it: f = k_d/π > 0 but pdf = 0, since the
/// diffuse pdf (1 − p)·N·L/π ≈ 5·10⁻⁴⁶ is below the smallest f32 and the
/// glossy lobe is far away. No f32 pdf can be positive there, so
/// `material::MIN_COSINE` makes such directions tangent: f and pdf vanish
/// together below N·L = 10⁻³⁰, and above it the diffuse pdf is positive for
/// every lobe probability the kernel uses (1 − p ≥ 2⁻²⁵).
#[test]
fn f_and_pdf_vanish_together_at_tangent_directions() {
    let m = Material {
        diffuse: Vec3::new(0.1764706, 0.039215688, 0.039215688),
        specular: Vec3::new(1.4693681e-38, 0.9607843, 0.039215688),
        glossiness: 454435.38,
        emission: Vec3::ZERO,
    };
    let n = Vec3::Z;
    let wo = Vec3::new(0.0, 1.0, 1.4937341e-9);
    let wi = Vec3::new(2.3596093e-32, -1.0000001, 2.1e-44);
    let scale = 0.032920312;
    assert_eq!(
        m.eval(n, wo, wi, Relaxation::with_glossiness_scale(scale)),
        Vec3::ZERO
    );
    assert_eq!(
        m.pdf(n, wo, wi, Relaxation::with_glossiness_scale(scale)),
        0.0
    );
    assert_eq!(
        m.eval(n, wi, wo, Relaxation::with_glossiness_scale(scale)),
        Vec3::ZERO
    );
    // Either side of the cut-off, also with the smallest diffuse lobe
    // probability (k_d far below k_s).
    let faint = Material::glossy(Vec3::splat(f32::MIN_POSITIVE), Vec3::splat(0.9), 1e4);
    for material in [m, faint] {
        for cos in [1e-30f32, 1.0000001e-30, 1e-29, 1e-20, 1e-10] {
            // Perpendicular to wo in azimuth: H is near the tangent plane,
            // the glossy lobe gives nothing, the pdf is the diffuse part.
            let wi = Vec3::new((1.0 - cos * cos).sqrt(), 0.0, cos);
            let f = material.eval(n, wo, wi, Relaxation::with_glossiness_scale(scale));
            let p = material.pdf(n, wo, wi, Relaxation::with_glossiness_scale(scale));
            if cos <= 1e-30 {
                assert_eq!((f, p), (Vec3::ZERO, 0.0), "N·L = {cos}");
            } else {
                assert!(
                    f.max_element() > 0.0 && p > 0.0,
                    "N·L = {cos}: f = {f}, pdf = {p}"
                );
            }
        }
    }
}

/// The Beckmann D of crash-99ee0b05's fix against f64 over glossiness 10⁻¹⁵…10⁶
/// and the whole range below the exponent cut-off (e = n² tan²θ ∈ [0, 80]).
/// Bound: e's two roundings give |Δe| ≤ 2u·80 = 160u, hence 160u relative
/// in e⁻ᵉ, plus libm expf's 1 ulp and ~8 roundings of the rest: 200u.
#[test]
fn beckmann_d_is_accurate_for_rough_and_sharp_lobes() {
    const U: f64 = 5.960_464_477_539_063e-8;
    let mut worst = 0.0f64;
    for i in 0..=210 {
        let n = 10f64.powf(-15.0 + 21.0 * i as f64 / 210.0) as f32;
        for j in 0..=64 {
            let e_target = 80.0 * j as f64 / 64.0;
            let tan2 = (e_target / (n as f64 * n as f64)) as f32;
            let cos = (1.0 / (1.0 + tan2 as f64).sqrt()) as f32;
            let d = tempera_kernel::path_space::beckmann_d(n, cos, tan2);
            let (n64, c64, t64) = (n as f64, cos as f64, tan2 as f64);
            let e = n64 * n64 * t64;
            if e > 80.0 * (1.0 - 200.0 * U) {
                continue; // at the cut-off either side is correct
            }
            let reference = n64 * n64 * (-e).exp() / (std::f64::consts::PI * c64.powi(4));
            assert!(
                d.is_finite() && d > 0.0,
                "D = {d} for n = {n}, cos = {cos}, tan² = {tan2} (f64 {reference})"
            );
            let rel = (d as f64 - reference).abs() / reference;
            worst = worst.max(rel);
            assert!(
                rel <= 200.0 * U,
                "D = {d} vs f64 {reference} (relative error {rel}) for n = {n}, cos = {cos}, tan² = {tan2}"
            );
        }
    }
    println!(
        "worst relative error of D: {worst:.3e} ({:.1} u)",
        worst / U
    );
}

fn glossy_pdf64(m: &Material, n: Vec3, wo: Vec3, wi: Vec3, scale: f32) -> f64 {
    let d = |v: Vec3| [v.x as f64, v.y as f64, v.z as f64];
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let unit = |a: [f64; 3]| {
        let l = dot(a, a).sqrt();
        [a[0] / l, a[1] / l, a[2] / l]
    };
    let (n, wo, wi) = (unit(d(n)), unit(d(wo)), unit(d(wi)));
    let sum = [wo[0] + wi[0], wo[1] + wi[1], wo[2] + wi[2]];
    let len = dot(sum, sum).sqrt();
    let h = [sum[0] / len, sum[1] / len, sum[2] / len];
    let nh = dot(n, h);
    let c = [
        n[1] * h[2] - n[2] * h[1],
        n[2] * h[0] - n[0] * h[2],
        n[0] * h[1] - n[1] * h[0],
    ];
    let tan2 = dot(c, c) / (nh * nh);
    let g = (m.glossiness * scale) as f64;
    let e = g * g * tan2;
    let dist = g * g / (std::f64::consts::PI * nh.powi(4)) * (-e).exp();
    m.glossy_lobe_probability() as f64 * dist * nh / (2.0 * len)
}
