//! The path tracer against closed-form answers, with scenes built from
//! analytic spheres and parallelograms (tests/tests/common). Every tolerance
//! is k σ̂, σ̂ the estimator's standard error from the per-sample variance
//! (samples are independent: one path per sample from one PCG stream), plus
//! where stated an f32 or quadrature slack derived next to it. Seeds are
//! fixed, so each test is reproducible.

mod common;

use common::*;
use std::f64::consts::PI;
use tempera_kernel::Relaxation;
use tempera_kernel::{Camera, Material, PathTracer, PcgSampler, Vec3};

/// f32 slack of a path-traced mean: each path's value is a product/sum of
/// ≲ 20 rounded f32 operations per segment, relative error ≤ 20u per
/// segment; systematic in the worst case, so ≤ 20u D relative for D
/// segments. With D ≤ 64 that is < 10⁻⁴; we use 2·10⁻⁵ D·|expected|.
fn f32_slack(expected: [f64; 3], segments: u32) -> [f64; 3] {
    expected.map(|e| 2e-5 * segments.min(64) as f64 * e.abs())
}

// -------------------------------------------------------------------------
// Furnace: the camera at the centre of a closed sphere that faces inward,
// emits L_e and reflects everywhere.

fn furnace(material: Material) -> Shapes {
    let sphere = Sphere::new(Vec3::new(0.3, -0.2, 0.1), 1.5, material).facing_inward();
    let camera = Camera::look_at(
        sphere.center,
        sphere.center + Vec3::new(1.0, 0.2, -0.1),
        Vec3::Z,
        90.0,
        4,
        4,
    )
    .unwrap();
    Shapes::new(vec![sphere], vec![], camera)
}

/// Diffuse furnace: radiance L_e Σ_{k<D} ρ^k = L_e (1 − ρ^D)/(1 − ρ) with
/// D = max_segments (D segments = D − 1 bounces), per channel, without
/// Russian roulette (roulette_after ≥ D) and with it (D large, default
/// roulette after 3 segments, so most paths end by roulette: the limit
/// L_e/(1 − ρ) up to ρ^D). 4σ̂ + f32 slack. ρ = 0 is exact (σ̂ = 0).
#[test]
fn diffuse_furnace() {
    let le = Vec3::new(1.0, 2.0, 0.5);
    let albedos = [
        Vec3::ZERO,
        Vec3::splat(0.3),
        Vec3::new(0.2, 0.5, 0.9),
        Vec3::splat(0.8),
    ];
    let mut seed = 100;
    for rho in albedos {
        let shapes = furnace(Material {
            diffuse: rho,
            ..Material::emitter(le)
        });
        let scene = shapes.scene();
        let runs: Vec<(u32, u32)> = [1, 2, 3, 5, 10]
            .iter()
            .map(|&d| (d, u32::MAX))
            .chain([(8, 3), (64, 3), (64, 1)])
            .collect();
        for (d, roulette_after) in runs {
            let pt = PathTracer {
                max_segments: d,
                roulette_after,
                ..PathTracer::default()
            };
            let expected: [f64; 3] = std::array::from_fn(|c| {
                let (l, r) = (le[c] as f64, rho[c] as f64);
                l * (1.0 - r.powi(d as i32)) / (1.0 - r)
            });
            seed += 1;
            let est = film_estimate(&pt, &scene, 20_000, seed);
            assert_close(
                &format!("diffuse furnace ρ={rho} D={d} roulette after {roulette_after}"),
                &est,
                expected,
                4.0,
                f32_slack(expected, d),
            );
        }
        scene.assert_clean();
    }
}

/// The furnace image through `render_pixels`, the embedders' entry point:
/// every pixel of a 4×4 image with 2 000 spp is L_e (1 − ρ^D)/(1 − ρ) within
/// 5σ, σ the per-pixel standard error estimated from the film estimator's
/// per-sample variance / spp (the same estimator), 5σ for 16 × 3 tests.
#[test]
fn furnace_through_render_pixels() {
    let (le, rho, d) = (Vec3::new(1.0, 0.5, 2.0), Vec3::new(0.6, 0.3, 0.8), 6);
    let shapes = furnace(Material {
        diffuse: rho,
        ..Material::emitter(le)
    });
    let scene = shapes.scene();
    let pt = PathTracer::with_max_segments(d);
    let expected: [f64; 3] = std::array::from_fn(|c| {
        le[c] as f64 * (1.0 - (rho[c] as f64).powi(d as i32)) / (1.0 - rho[c] as f64)
    });
    let per_sample = film_estimate(&pt, &scene, 20_000, 7);
    let spp = 2_000;
    let sigma = per_sample
        .stderr
        .map(|s| s * (per_sample.samples as f64 / spp as f64).sqrt());
    let mut rng = PcgSampler::new(8, 0);
    let mut image = [Vec3::ZERO; 16];
    let mut visited = 0;
    pt.render_pixels(&scene, &mut rng, spp, 0..16, |p, v| {
        image[p as usize] = v;
        visited += 1;
    });
    assert_eq!(visited, 16);
    for (p, v) in image.iter().enumerate() {
        for c in 0..3 {
            let tol = 5.0 * sigma[c] + f32_slack(expected, d)[c];
            assert!(
                (v[c] as f64 - expected[c]).abs() <= tol,
                "pixel {p} channel {c}: {} vs {} ± {tol}",
                v[c],
                expected[c]
            );
        }
    }
    scene.assert_clean();
}

/// Glossy furnace. From the centre every camera ray meets the sphere at
/// normal incidence, and a chord of a sphere makes the same angle with the
/// normals at both ends, so the incidence angle at the next vertex is the
/// angle at which the previous one reflected. Hence, with A(θ) = k_d +
/// k_s a_g(θ) the material's directional albedo (common::glossy_albedo):
/// * D = 2 (one bounce): L = L_e (1 + A(0)), A(0) from the 1-D closed form;
/// * D = 3 (two bounces): L = L_e (1 + A(0) + ∫ f(N → ω) cos θ A(θ) dω),
///   the integral over the first reflection: k_d part
///   2 k_d ∫ cos θ sin θ A(θ) dθ, glossy part k_s ∫_0^{n²} e^{−t} G(t)
///   A(2θ_h(t)) dt (at normal incidence θ_i = 2θ_h).
///
/// Rough lobes (n ≤ 10) are used where A(θ) varies most. The expected
/// values are computed at two quadrature resolutions; their difference is
/// added to the tolerance (4σ̂ + that + f32 slack).
#[test]
fn glossy_furnace() {
    let le = 1.5;
    let mut seed = 200;
    for (kd, ks, n) in [
        (0.0, 1.0, 0.5),
        (0.0, 1.0, 1.0),
        (0.0, 0.9, 2.0),
        (0.0, 1.0, 5.0),
        (0.3, 0.6, 3.0),
        (0.0, 1.0, 100.0),
    ] {
        let material = Material {
            emission: Vec3::splat(le as f32),
            ..Material::glossy(Vec3::splat(kd as f32), Vec3::splat(ks as f32), n as f32)
        };
        let shapes = furnace(material);
        let scene = shapes.scene();
        let albedo = |theta: f64, q: usize, m: usize| kd + ks * glossy_albedo(n, theta, q, m);
        let expected_at = |d: u32, q: usize, m: usize| -> f64 {
            let a0 = kd + ks * glossy_albedo_normal(n);
            if d == 2 {
                return le * (1.0 + a0);
            }
            let diffuse = 2.0
                * kd
                * integrate(0.0, PI / 2.0, q, 4, |th| {
                    th.cos() * th.sin() * albedo(th, q, m)
                });
            let u_max = -(-(n * n).min(80.0)).exp_m1();
            let glossy = ks
                * integrate(0.0, u_max, q, 4, |u| {
                    let t = -(-u).ln_1p();
                    g_normal(n, t) * albedo(2.0 * (t.sqrt() / n).atan(), q, m)
                });
            le * (1.0 + a0 + diffuse + glossy)
        };
        for d in [2u32, 3] {
            let (e1, e2) = (expected_at(d, 12, 48), expected_at(d, 24, 96));
            let quad_err = (e1 - e2).abs();
            let expected = [e2; 3];
            seed += 1;
            let pt = PathTracer::with_max_segments(d);
            let est = film_estimate(&pt, &scene, 40_000, seed);
            let slack = f32_slack(expected, d).map(|s| s + quad_err);
            println!(
                "glossy furnace kd={kd} ks={ks} n={n} D={d}: expected {e2:.6} (quadrature ±{quad_err:.1e}), path traced {:.6} ± {:.6}",
                est.mean[0], est.stderr[0]
            );
            assert_close(
                &format!("glossy furnace kd={kd} ks={ks} n={n} D={d}"),
                &est,
                expected,
                4.0,
                slack,
            );
        }
        scene.assert_clean();
    }
}

#[test]
fn glossy_albedo_reference_is_consistent() {
    // The general h-space quadrature at θ = 0 against the 1-D closed form,
    // and against the trivial limits: a ≤ 1, and → 1 at normal incidence
    // for sharp lobes (the masking term is 1 near the mirror direction).
    // Tolerance: twice the quadrature's resolution difference (G's kink
    // limits its convergence) + 10⁻¹².
    for n in [0.5, 1.0, 2.0, 5.0, 100.0] {
        let a = glossy_albedo(n, 0.0, 24, 96);
        let err = (a - glossy_albedo(n, 0.0, 12, 48)).abs();
        let b = glossy_albedo_normal(n);
        assert!(
            (a - b).abs() <= 2.0 * err + 1e-12,
            "n={n}: {a} vs {b} (quadrature error {err})"
        );
        for th in [0.3, 1.0, 1.5] {
            assert!(glossy_albedo(n, th, 24, 96) <= 1.0 + 1e-9);
        }
    }
    assert!((glossy_albedo_normal(100.0) - 1.0).abs() < 1e-9);
}

// -------------------------------------------------------------------------
// Direct illumination: a quad light over a diffuse floor.

const CAMERA_Z: f32 = 0.5;
const FOV: f32 = 60.0;
const W: u32 = 8;
const H: u32 = 6;

/// A quad light facing down (−z): corner and the two edges (edge1 × edge2
/// must point down).
type Light = (Vec3, Vec3, Vec3);

/// 0.4 × 0.3, at z = 0.8 above the camera's view, off centre: seen from the
/// floor nearly head-on (cos θ_light ≥ 0.8).
const HIGH_LIGHT: Light = (
    Vec3::new(-0.05, -0.2, 0.8),
    Vec3::new(0.0, 0.3, 0.0),
    Vec3::new(0.4, 0.0, 0.0),
);
/// 0.2 × 0.2 at z = 0.1, left of the view: seen from the floor at grazing
/// angles (cos θ_light down to ~0.13), where the MIS weights' 1/cos matters.
/// The camera sees its (black) back in the image's left columns.
const LOW_LIGHT: Light = (
    Vec3::new(-0.45, -0.1, 0.1),
    Vec3::new(0.0, 0.2, 0.0),
    Vec3::new(0.2, 0.0, 0.0),
);

/// Floor z = 0 (front +z), a quad light facing down, the camera at
/// z = 0.5 looking straight down at the floor, plus an optional sphere on
/// the floor.
fn lit_floor(
    floor: Material,
    le: Vec3,
    light: Light,
    sphere: Option<Sphere>,
) -> (Shapes, [Vec3; 4]) {
    let (corner, e1, e2) = light;
    assert!(e1.cross(e2).z < 0.0);
    let light = Parallelogram::new(corner, e1, e2, Material::emitter(le));
    let floor = Parallelogram::new(
        Vec3::new(-5.0, -5.0, 0.0),
        Vec3::new(10.0, 0.0, 0.0),
        Vec3::new(0.0, 10.0, 0.0),
        floor,
    );
    let camera = Camera::look_at(
        Vec3::new(0.0, 0.0, CAMERA_Z),
        Vec3::ZERO,
        Vec3::Y,
        FOV,
        W,
        H,
    )
    .unwrap();
    (
        Shapes::new(sphere.into_iter().collect(), vec![floor, light], camera),
        [corner, corner + e1, corner + e1 + e2, corner + e2],
    )
}

/// Pixel (i, j)'s footprint on the floor. The camera looks straight down,
/// so the film plane is parallel to the floor and the film → floor map is
/// affine: raster (f_x, f_y) ↦ (z_c (2 f_x/W − 1) tan x, z_c (1 − 2 f_y/H)
/// tan y) (right = +x, up = +y). Uniform film sampling in a pixel is thus
/// uniform sampling of its rectangular footprint, and the pixel's expected
/// value is the footprint average of the floor's radiance.
fn footprint(i: u32, j: u32) -> ([f64; 2], [f64; 2]) {
    let ty = (FOV as f64 / 2.0).to_radians().tan();
    let tx = ty * W as f64 / H as f64;
    let z = CAMERA_Z as f64;
    let x = |f: f64| z * (2.0 * f / W as f64 - 1.0) * tx;
    let y = |f: f64| z * (1.0 - 2.0 * f / H as f64) * ty;
    (
        [x(i as f64), x(i as f64 + 1.0)],
        [y(j as f64 + 1.0), y(j as f64)],
    )
}

/// Footprint average of (ρ/π) E(x) with E from Lambert's formula for unit
/// radiance: 2-D Gauss–Legendre, q × q nodes (E is smooth: analytic in x
/// as long as the light is above the floor).
fn lambert_pixel(i: u32, j: u32, light: &[Vec3; 4], q: usize) -> f64 {
    let ([x0, x1], [y0, y1]) = footprint(i, j);
    let verts: Vec<V3> = light.iter().map(|v| v3(*v)).collect();
    let gl = gauss_legendre(q);
    let mut sum = 0.0;
    for &(a, wa) in &gl {
        for &(b, wb) in &gl {
            let x = [
                0.5 * (x0 + x1) + 0.5 * (x1 - x0) * a,
                0.5 * (y0 + y1) + 0.5 * (y1 - y0) * b,
                0.0,
            ];
            sum += 0.25 * wa * wb * polygon_irradiance(x, [0.0, 0.0, 1.0], &verts);
        }
    }
    sum / PI
}

const PIXELS: [(u32, u32); 8] = [
    (0, 0),
    (3, 2),
    (4, 3),
    (7, 5),
    (1, 4),
    (6, 1),
    (2, 2),
    (5, 4),
];
/// Pixels right of the low light's silhouette (which covers footprint
/// x < −0.31; column 2 starts at x = −0.19).
const PIXELS_LOW: [(u32, u32); 6] = [(2, 2), (3, 3), (5, 2), (7, 3), (7, 0), (4, 5)];

/// Direct illumination of a diffuse floor by a quad light (max_segments =
/// 2: camera → floor → light) against Lambert's formula, averaged over each
/// pixel's footprint (see `footprint`; 16 × 16 Gauss–Legendre, checked
/// against 8 × 8 to < 10⁻⁶ relative, negligible against σ̂ ~ 10⁻³).
/// Two lights: high (seen head-on) and low (seen at grazing angles);
/// 14 pixels × 3 channels at 4σ̂ + f32 slack. Both emitter sampling (NEE)
/// and material sampling are used, combined by MIS.
#[test]
fn direct_illumination_matches_lambert() {
    let (rho, le) = (Vec3::new(0.8, 0.5, 0.3), Vec3::new(4.0, 8.0, 2.0));
    let pt = PathTracer::with_max_segments(2);
    let mut seed = 300;
    for (light, pixels) in [(HIGH_LIGHT, &PIXELS[..]), (LOW_LIGHT, &PIXELS_LOW[..])] {
        let (shapes, vertices) = lit_floor(Material::diffuse(rho), le, light, None);
        let scene = shapes.scene();
        for &(i, j) in pixels {
            let e = lambert_pixel(i, j, &vertices, 16);
            let e8 = lambert_pixel(i, j, &vertices, 8);
            assert!(
                (e - e8).abs() < 1e-6 * e,
                "quadrature not converged: {e} vs {e8}"
            );
            let expected: [f64; 3] = std::array::from_fn(|c| rho[c] as f64 * le[c] as f64 * e);
            seed += 1;
            let est = pixel_estimate(&pt, &scene, i, j, 20_000, seed);
            assert_close(
                &format!("light {light:?} pixel ({i}, {j})"),
                &est,
                expected,
                4.0,
                f32_slack(expected, 2),
            );
        }
        let calls = scene.report().calls;
        assert!(calls.emitter_samples > 0 && calls.emitter_pdf > 0);
        scene.assert_clean();
    }
}

/// Both techniques are exercised and each is unbiased on its own:
/// * material sampling alone (the scene offers no emitter sampling) also
///   matches Lambert's formula, 4σ̂;
/// * the MIS estimate used both: the scene counted emitter samples (NEE)
///   and emitter-pdf queries (material-sampled rays that hit the light);
/// * NEE carried weight: the MIS standard error is far below the
///   material-only one (here < ½);
/// * for both the high and the low (grazing) light;
/// * on a glossy floor (k_d 0.1, k_s 0.8, n = 30, where material sampling
///   takes much of the MIS weight near the highlight), MIS and
///   material-only agree within 4√(σ_a² + σ_b²) at every tested pixel.
#[test]
fn mis_agrees_with_material_sampling_alone() {
    let (rho, le) = (Vec3::new(0.8, 0.5, 0.3), Vec3::new(4.0, 8.0, 2.0));
    let pt = PathTracer::with_max_segments(2);
    let mut seed = 400;
    for (light, pixels) in [(HIGH_LIGHT, &PIXELS[..4]), (LOW_LIGHT, &PIXELS_LOW[..3])] {
        let (shapes, vertices) = lit_floor(Material::diffuse(rho), le, light, None);
        let scene = shapes.scene();
        let bsdf_only = shapes.scene_without_nee();
        for &(i, j) in pixels {
            let e = lambert_pixel(i, j, &vertices, 16);
            let expected: [f64; 3] = std::array::from_fn(|c| rho[c] as f64 * le[c] as f64 * e);
            seed += 2;
            let b = pixel_estimate(&pt, &bsdf_only, i, j, 100_000, seed);
            let what = format!("material sampling only, light {light:?} pixel ({i}, {j})");
            assert_close(&what, &b, expected, 4.0, f32_slack(expected, 2));
            let m = pixel_estimate(&pt, &scene, i, j, 100_000, seed + 1);
            let what = format!("MIS, light {light:?} pixel ({i}, {j})");
            assert_close(&what, &m, expected, 4.0, f32_slack(expected, 2));
            for c in 0..3 {
                assert!(
                    m.stderr[c] < 0.5 * b.stderr[c],
                    "NEE did not reduce variance: {m:?} vs {b:?}"
                );
            }
        }
        let calls = scene.report().calls;
        let (samples, queries) = (calls.emitter_samples, calls.emitter_pdf);
        assert!(
            samples > 100_000 && queries > 1_000,
            "NEE {samples}, traced hits {queries}"
        );
        assert_eq!(bsdf_only.report().calls.emitter_samples, 0);
        scene.assert_clean();
        bsdf_only.assert_clean();
    }

    let floor = Material::glossy(Vec3::splat(0.1), Vec3::splat(0.8), 30.0);
    for (light, pixels) in [(HIGH_LIGHT, &PIXELS[..]), (LOW_LIGHT, &PIXELS_LOW[..])] {
        let shapes = lit_floor(floor, le, light, None).0;
        let (glossy, glossy_bsdf) = (shapes.scene(), shapes.scene_without_nee());
        for &(i, j) in pixels {
            seed += 2;
            let a = pixel_estimate(&pt, &glossy, i, j, 40_000, seed);
            let b = pixel_estimate(&pt, &glossy_bsdf, i, j, 40_000, seed + 1);
            assert_agree(
                &format!("glossy floor, light {light:?} pixel ({i}, {j})"),
                &a,
                &b,
                4.0,
            );
        }
        glossy.assert_clean();
        glossy_bsdf.assert_clean();
    }
}

// -------------------------------------------------------------------------
// Glossiness scale.

/// Path tracing at a relaxation with glossiness scale s on materials of glossiness n equals
/// path tracing of the same scene with glossiness n·s and scale 1: a glossy
/// floor and a glossy sphere under the quad light, max_segments 4 (so
/// glossy–glossy paths between sphere and floor count), independent seeds,
/// 4√(σ_a² + σ_b²) at 8 pixels. The test has power: the unscaled scene
/// (n = 200 at scale 1) differs from the n = 20 one by > 8σ at some pixel.
#[test]
fn glossiness_scale_matches_scaled_materials() {
    let le = Vec3::new(4.0, 8.0, 2.0);
    let scene_with = |n: f32| {
        let floor = Material::glossy(Vec3::splat(0.1), Vec3::new(0.8, 0.7, 0.6), n);
        let sphere = Sphere::new(
            Vec3::new(-0.15, 0.05, 0.08),
            0.08,
            Material::glossy(Vec3::splat(0.05), Vec3::splat(0.9), 2.0 * n),
        );
        lit_floor(floor, le, HIGH_LIGHT, Some(sphere)).0
    };
    let (base_shapes, scaled_shapes) = (scene_with(200.0), scene_with(20.0));
    let (base, scaled) = (base_shapes.scene(), scaled_shapes.scene());
    let pt_scaled = PathTracer {
        relaxation: Relaxation::with_glossiness_scale(0.1),
        ..PathTracer::with_max_segments(4)
    };
    let pt = PathTracer::with_max_segments(4);
    let mut max_z_unscaled: f64 = 0.0;
    for (k, &(i, j)) in PIXELS.iter().enumerate() {
        let a = pixel_estimate(&pt_scaled, &base, i, j, 20_000, 800 + k as u64);
        let b = pixel_estimate(&pt, &scaled, i, j, 20_000, 900 + k as u64);
        assert_agree(&format!("pixel ({i}, {j})"), &a, &b, 4.0);
        let c = pixel_estimate(&pt, &base, i, j, 20_000, 1000 + k as u64);
        max_z_unscaled = max_z_unscaled.max(z_score(&b, &c));
    }
    assert!(
        max_z_unscaled > 8.0,
        "n = 200 and n = 20 are indistinguishable here (z = {max_z_unscaled})"
    );
    base.assert_clean();
    scaled.assert_clean();
}
