//! Numerical hard cases of docs/method.md §7 that the kernel's unit tests do not
//! already cover (kernel/src/material.rs tests eval against f64 at n up to
//! 10⁶, reciprocity, finiteness on random inputs, the pdf's pointwise
//! accuracy for n ≤ 50 and sampling histograms for n ≤ 10⁴):
//!
//! * glossiness n = 10⁴, 10⁵, 10⁶: the glossy pdf near the peak against an
//!   f64 evaluation, the Beckmann half-vector sampling against its f64
//!   inverse CDF, the world-space reflection against f64, grazing and
//!   V·H → 0 and back-facing arguments;
//! * degenerate scene answers: rays starting on a surface, hits at t = 0
//!   and t ≈ 0, zero-length segments, zero and non-unit normals;
//! * scenes scaled by 10⁻³ and 10⁴ (the paper's scene): the path-space
//!   normalization b (= MLT's mean luminance) matches scale 1 and the path
//!   tracer; this found the f32 range fault fixed by
//!   `SceneQuery::length_unit`;
//! * MH states of tiny (10⁻³⁰) and huge contribution, swaps between levels
//!   whose targets differ by more than 10³⁰;
//! * a replica ensemble on a near-mirror scene (n = 10⁵) for 10⁶ level
//!   steps: no NaN or Inf, no level stuck at acceptance 0.
//!
//! Tolerances are derived in the comment next to each. u = 2⁻²⁴.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

mod common;

use common::{CheckedScene, Parallelogram, Shapes, Sphere, film_estimate};
use std::f64::consts::PI;
use tempera::accel::BvhScene;
use tempera::scene::load::builtin_scene;
use tempera_kernel::Relaxation;
use tempera_kernel::Sampler;
use tempera_kernel::path_space::State;
use tempera_kernel::path_space::sample_beckmann_half_vector;
use tempera_kernel::path_space::{ChainRule, propose};
use tempera_kernel::path_space::{Frame, is_finite3};
use tempera_kernel::path_space::{Path, Vertex, measurement_contribution};
use tempera_kernel::path_space::{generate, path_pdf};
use tempera_kernel::{
    Camera, EmitterSample, Hit, Material, PathTracer, PcgSampler, Ray, SceneQuery, Vec2, Vec3,
};
use tempera_kernel::{Chain, MltChain, MltConfig};
use tempera_kernel::{Ensemble, EnsembleConfig, Error, Ladder, LevelConfigs, PrimaryEnsemble};
use tempera_kernel::{LobeSizes, PerturbationSizes};
use tempera_kernel::{NormalizationEstimate, Splat, acceptance};

/// Unit roundoff of f32.
const U: f64 = 5.960_464_477_539_063e-8;

// ---------------------------------------------------------------------------
// f64 helpers

type D3 = [f64; 3];

fn d3(v: Vec3) -> D3 {
    [v.x as f64, v.y as f64, v.z as f64]
}
fn f3(v: D3) -> Vec3 {
    Vec3::new(v[0] as f32, v[1] as f32, v[2] as f32)
}
fn dot(a: D3, b: D3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn cross(a: D3, b: D3) -> D3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn add(a: D3, b: D3) -> D3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
fn mul(a: D3, k: f64) -> D3 {
    [a[0] * k, a[1] * k, a[2] * k]
}
fn norm(a: D3) -> f64 {
    dot(a, a).sqrt()
}
fn unit(a: D3) -> D3 {
    mul(a, 1.0 / norm(a))
}
fn angle(a: D3, b: D3) -> f64 {
    norm(cross(a, b)).atan2(dot(a, b))
}
fn basis(n: D3) -> (D3, D3) {
    let a = if n[0].abs() < 0.6 {
        [1.0, 0.0, 0.0]
    } else {
        [0.0, 1.0, 0.0]
    };
    let s = unit(cross(n, a));
    (s, cross(n, s))
}
/// The unit direction at angle `theta` from `axis`, azimuth `phi`.
fn around(axis: D3, theta: f64, phi: f64) -> D3 {
    let (s, t) = basis(axis);
    add(
        mul(axis, theta.cos()),
        add(
            mul(s, phi.cos() * theta.sin()),
            mul(t, phi.sin() * theta.sin()),
        ),
    )
}

struct Rng(PcgSampler);
impl Rng {
    fn new(seed: u64) -> Rng {
        Rng(PcgSampler::new(seed, 17))
    }
    fn f64(&mut self) -> f64 {
        let hi = self.0.next_u32() as u64;
        let lo = self.0.next_u32() as u64;
        ((hi << 21) ^ (lo >> 11)) as f64 / 9_007_199_254_740_992.0
    }
}

/// The glossy lobe's pdf D(h) (N·h) / (4 V·H) of eq. (11) in f64, from the
/// half-vector angle θ_h, given N·h and V·H.
fn beckmann_pdf(n: f64, theta_h: f64, vh: f64) -> f64 {
    let (s, c) = theta_h.sin_cos();
    let e = n * n * (s / c).powi(2);
    n * n / (PI * c.powi(4)) * (-e).exp() * c / (4.0 * vh)
}

const GLOSSY: [f64; 3] = [1e4, 1e5, 1e6];

// ---------------------------------------------------------------------------
// Glossiness 10⁴ … 10⁶

/// The glossy pdf near the peak against f64, at n = 10⁴, 10⁵, 10⁶, for a
/// tilted normal and for +z, the half vector at n θ_h log-uniform in
/// [10⁻³, 9.5] (up to the exponent cut-off n² tan²θ_h = 80) and wo at up
/// to 60° from h (V·H ≥ ½).
///
/// Bound, as an interval rather than a first-order term because at n = 10⁶
/// the f32 error of θ_h is not small against θ_h: the kernel computes θ_h
/// from f32 inputs whose directions are within ~2u of the exact ones (f32
/// rounding of unit vectors) and whose lengths differ from 1 by ≤ 2u; the
/// bisector h = (wo + wi)/|wo + wi| then turns by ≤ 2u·tan θ_vh ≤ 3.5u for
/// unequal lengths, ≤ 2u for the sum's rounding and ≤ u for the
/// normalization, and |N × h| carries ≤ 2u of absolute rounding (0 for
/// N = +z): δθ = 9u (10u allowed). The kernel's pdf must lie in
/// [p(θ_h + δθ), p(max(θ_h − δθ, 0))] (p decreases in θ_h near the peak)
/// widened by 10⁻⁵ relative for the remaining factors (n²/(π cos⁴θ_h),
/// N·h, V·H, exp: each a few u). Where the whole interval is past the
/// cut-off the kernel must give exactly 0, and where none of it is, > 0.
#[test]
fn high_glossiness_pdf_matches_f64_near_the_peak() {
    let mut rng = Rng::new(1);
    let tilted = unit([0.3, -0.5, 0.8]);
    let mut compared = 0;
    let mut worst = [0.0f64; 3];
    for (gi, &n) in GLOSSY.iter().enumerate() {
        let m = Material::glossy(Vec3::ZERO, Vec3::ONE, n as f32);
        for i in 0..20_000 {
            let normal = if i % 2 == 0 { [0.0, 0.0, 1.0] } else { tilted };
            let theta_h = 10f64.powf(-3.0 + 3.98 * rng.f64()) / n;
            let h = around(normal, theta_h, 2.0 * PI * rng.f64());
            let alpha = (PI / 3.0) * rng.f64();
            let wo = around(h, alpha, 2.0 * PI * rng.f64());
            let wi = add(mul(h, 2.0 * dot(wo, h)), mul(wo, -1.0));
            let (n32, wo32, wi32) = (f3(normal), f3(wo).normalize(), f3(wi).normalize());
            if dot(d3(wo32), d3(n32)) <= 0.0 || dot(d3(wi32), d3(n32)) <= 0.0 {
                continue;
            }
            // The exact half vector of the f32 inputs (as directions).
            let (wo64, wi64, n64) = (unit(d3(wo32)), unit(d3(wi32)), unit(d3(n32)));
            let h64 = unit(add(wo64, wi64));
            let th = angle(n64, h64);
            let vh = dot(wo64, h64);
            let dtheta = 10.0 * U;
            let hi_theta = th + dtheta;
            let lo_theta = (th - dtheta).max(0.0);
            let e_of = |t: f64| (n * t.tan()).powi(2);
            let got = m.pdf(n32, wo32, wi32, Relaxation::NONE) as f64;
            if e_of(lo_theta) > 80.0 {
                assert_eq!(got, 0.0, "n={n}: past the cut-off, pdf {got}");
                continue;
            }
            if e_of(hi_theta) > 80.0 {
                continue; // the cut-off lies inside the interval: 0 or not
            }
            let lo = beckmann_pdf(n, hi_theta, vh) * (1.0 - 1e-5);
            let hi = beckmann_pdf(n, lo_theta, vh) * (1.0 + 1e-5);
            assert!(
                got >= lo && got <= hi,
                "n={n}: pdf {got} outside [{lo}, {hi}] (θh = {th}, V·H = {vh}, exact {})",
                beckmann_pdf(n, th, vh)
            );
            let exact = beckmann_pdf(n, th, vh);
            worst[gi] = worst[gi].max((got - exact).abs() / exact);
            compared += 1;
        }
    }
    assert!(compared > 50_000, "{compared}");
    println!(
        "glossy pdf near the peak: max relative error against f64 at the exact angle {worst:?} (n = 1e4, 1e5, 1e6)"
    );
}

/// Beckmann half-vector sampling at n = 10⁴ … 10⁶ against its f64
/// inverse CDF: h has tan²θ_h = −ln(1 − u₁)/n² and azimuth 2πu₂. The kernel
/// forms sin θ_h = tan θ_h · cos θ_h, so each component keeps its relative
/// accuracy however small θ_h is: t = n² (h_x² + h_y²)/h_z², recomputed in
/// f64 from the f32 components, must match −ln(1 − u₁) within 16u relative
/// (log1p, division, two square roots, the products: ≤ 8 roundings of u,
/// doubled by the squares) and the azimuth within 8u·2π absolute (sin/cos
/// and the product 2πu₂). Then the world direction: wi = 2(wo·h)h − wo
/// from the kernel's frame (`Frame::from_normal`) must be within 12u of the
/// f64 reflection about the f64 half vector (frame rotation ≤ 4u, the
/// reflection's products and sums ≤ 6u, the final normalization ≤ 2u), and
/// its pdf must be the f64 pdf at the f32 direction within the interval of
/// the test above.
#[test]
fn high_glossiness_sampling_matches_f64() {
    let mut rng = Rng::new(2);
    let mut worst_t = 0.0f64;
    let mut worst_dir = 0.0f64;
    for &n in &GLOSSY {
        for i in 0..20_000 {
            let u1 = (rng.f64() as f32).min(0.999_999_9);
            let u2 = rng.f64() as f32;
            let h = sample_beckmann_half_vector(n as f32, u1, u2);
            let (hx, hy, hz) = (h.x as f64, h.y as f64, h.z as f64);
            let t = n * n * (hx * hx + hy * hy) / (hz * hz);
            let expected = -(-(u1 as f64)).ln_1p();
            if expected > 0.0 {
                let rel = (t - expected).abs() / expected;
                assert!(
                    rel <= 16.0 * U,
                    "n={n} u1={u1}: t = {t}, expected {expected}"
                );
                worst_t = worst_t.max(rel / U);
                let phi = hy.atan2(hx).rem_euclid(2.0 * PI);
                let dphi = (phi - 2.0 * PI * u2 as f64).abs();
                let dphi = dphi.min(2.0 * PI - dphi);
                assert!(
                    dphi <= 16.0 * PI * U,
                    "n={n}: φ {phi} vs {}",
                    2.0 * PI * u2 as f64
                );
            }
            // World space: a tilted normal, wo from normal to 80°.
            let normal = unit([0.1, -0.2, 1.0]);
            let n32 = f3(normal).normalize();
            let wo = f3(around(d3(n32), (i % 9) as f64 * 10f64.to_radians(), 0.3)).normalize();
            let frame = Frame::from_normal(n32);
            let hw = frame.to_world(h);
            let wi32 = (2.0 * wo.dot(hw) * hw - wo).normalize();
            // f64: the same local h in the f64 frame of the f32 normal.
            let (s, tt, nn) = (d3(frame.s), d3(frame.t), d3(frame.n));
            let h64 = unit(add(add(mul(s, hx), mul(tt, hy)), mul(nn, hz)));
            let wo64 = unit(d3(wo));
            let wi64 = add(mul(h64, 2.0 * dot(wo64, h64)), mul(wo64, -1.0));
            let err = angle(d3(wi32), wi64);
            assert!(
                err <= 12.0 * U,
                "n={n}: reflected direction off by {err} rad"
            );
            worst_dir = worst_dir.max(err / U);
            // The kernel's own sample() gives exactly this direction's pdf
            // (checked bit for bit by the material unit tests); here the
            // pdf at it must be finite and positive unless past the cut-off.
            let m = Material::glossy(Vec3::ZERO, Vec3::ONE, n as f32);
            if let Some(smp) = m.sample(n32, wo, [0.0, u1, u2], Relaxation::NONE) {
                assert!(smp.pdf.is_finite() && smp.pdf > 0.0 && is_finite3(smp.value));
                assert!((smp.wi - wi32).length() <= 4e-7, "{} vs {wi32}", smp.wi);
            }
        }
    }
    println!("half-vector t: max error {worst_t:.1}u; reflected direction: max {worst_dir:.1}u");
}

/// Grazing, V·H → 0 and back-facing arguments at n = 10⁴ … 10⁶ (and 1):
/// eval, pdf and sample stay finite and non-negative; back-facing pairs
/// give exactly 0; near the peak at grazing incidence (cos θ_o down to
/// 10⁻⁷), f > 0 implies pdf > 0; sample never returns a direction on the
/// other side.
#[test]
fn grazing_opposite_and_back_facing_stay_finite() {
    let mut rng = Rng::new(3);
    let normal = unit([0.2, 0.1, 1.0]);
    let n32 = f3(normal).normalize();
    let mut positive = 0;
    for &n in GLOSSY.iter().chain(&[1.0]) {
        for &(kd, ks) in &[(0.0f32, 1.0f32), (0.3, 0.7)] {
            let m = Material::glossy(Vec3::splat(kd), Vec3::splat(ks), n as f32);
            for i in 0..20_000 {
                let c = 10f64.powf(-7.0 * rng.f64());
                let wo = around(normal, c.acos(), 2.0 * PI * rng.f64());
                let mirror = add(mul(normal, 2.0 * dot(normal, wo)), mul(wo, -1.0));
                let wi = match i % 3 {
                    // Near the mirror direction, within a few lobe widths.
                    0 => around(mirror, 3.0 * rng.f64() / n, 2.0 * PI * rng.f64()),
                    // V·H → 0: nearly opposite to wo.
                    1 => around(
                        mul(wo, -1.0),
                        10f64.powf(-7.0 + 6.0 * rng.f64()),
                        2.0 * PI * rng.f64(),
                    ),
                    // Back-facing: below the surface.
                    _ => around(mul(normal, -1.0), 1.5 * rng.f64(), 2.0 * PI * rng.f64()),
                };
                let (wo32, wi32) = (f3(wo).normalize(), f3(wi).normalize());
                let f = m.eval(n32, wo32, wi32, Relaxation::NONE);
                let p = m.pdf(n32, wo32, wi32, Relaxation::NONE);
                assert!(is_finite3(f) && f.min_element() >= 0.0, "n={n} f={f}");
                assert!(p.is_finite() && p >= 0.0, "n={n} p={p}");
                let (so, si) = (n32.dot(wo32), n32.dot(wi32));
                if (so > 0.0) != (si > 0.0) || so == 0.0 || si == 0.0 {
                    assert_eq!(f, Vec3::ZERO, "n={n}: opposite sides give {f}");
                    assert_eq!(p, 0.0);
                }
                if f.max_element() > 0.0 {
                    positive += 1;
                    assert!(p > 0.0, "n={n}: f = {f} > 0 but pdf 0 at {wo32} {wi32}");
                }
                let u = [rng.f64() as f32, rng.f64() as f32, rng.f64() as f32];
                if let Some(s) = m.sample(n32, wo32, u, Relaxation::NONE) {
                    assert!(s.pdf.is_finite() && s.pdf > 0.0 && is_finite3(s.value));
                    assert!(s.value.min_element() >= 0.0);
                    assert!(
                        (n32.dot(s.wi) > 0.0) == (so > 0.0),
                        "sample crossed the surface"
                    );
                }
            }
        }
    }
    assert!(positive > 20_000, "{positive}");
}

// ---------------------------------------------------------------------------
// Degenerate scene answers

/// A floor z = 0 (diffuse) with a light above it, whose `intersect` can be
/// told to misbehave within the `SceneQuery` contract's edge: hits at t = 0
/// (the ray's own origin), at t = 10⁻³⁰, with zero, tiny, huge or
/// back-facing normals, and a ray epsilon of 0 (so rays start exactly on
/// the surface they leave).
struct Degenerate {
    camera: Camera,
    mode: u32,
    calls: std::cell::Cell<u32>,
}

const FLOOR: Material = Material::diffuse(Vec3::new(0.7, 0.7, 0.7));
const MIRROR: Material = Material::glossy(Vec3::ZERO, Vec3::ONE, 1e5);
const LIGHT: Material = Material::emitter(Vec3::new(5.0, 5.0, 5.0));

impl SceneQuery for Degenerate {
    fn intersect(&self, ray: &Ray, t_max: f32) -> Option<Hit> {
        let k = self.calls.get();
        self.calls.set(k.wrapping_add(1));
        // The light: the square |x|, |y| ≤ 1 at z = 1, facing down.
        let mut best: Option<Hit> = None;
        if ray.direction.z > 0.0 {
            let t = (1.0 - ray.origin.z) / ray.direction.z;
            let p = ray.at(t);
            if t > 0.0 && t < t_max && p.x.abs() <= 1.0 && p.y.abs() <= 1.0 {
                best = Some(Hit {
                    distance: t,
                    position: Vec3::new(p.x, p.y, 1.0),
                    normal: -Vec3::Z,
                    material: LIGHT,
                    primitive: 1,
                });
            }
        }
        // The floor, with a misbehaviour every few calls.
        let material = if self.mode & 1 == 0 { FLOOR } else { MIRROR };
        let weird = k.is_multiple_of(3);
        let (t, position) = if weird && self.mode & 2 != 0 {
            (0.0, ray.origin) // t = 0: the origin itself
        } else if weird && self.mode & 4 != 0 {
            (1e-30, ray.origin) // t ≈ 0
        } else if ray.direction.z < 0.0 {
            let t = -ray.origin.z / ray.direction.z;
            (t, ray.at(t))
        } else {
            return best;
        };
        if !(t >= 0.0 && t < best.map_or(t_max, |b| b.distance)) {
            return best;
        }
        let normal = match (weird, k % 4) {
            (true, 0) => Vec3::ZERO,
            (true, 1) => Vec3::Z * 1e-20,
            (true, 2) => -Vec3::Z * 3e4,
            (true, _) => Vec3::new(0.0, 0.0, f32::MIN_POSITIVE),
            _ => Vec3::Z,
        };
        Some(Hit {
            distance: t,
            position,
            normal,
            material,
            primitive: 0,
        })
    }
    fn visible(&self, a: Vec3, b: Vec3) -> bool {
        // Both points within the slab 0 ≤ z ≤ 1: nothing else occludes.
        a.is_finite() && b.is_finite()
    }
    fn sample_emitter(&self, u: [f32; 3]) -> Option<EmitterSample> {
        Some(EmitterSample {
            position: Vec3::new(2.0 * u[1] - 1.0, 2.0 * u[2] - 1.0, 1.0),
            normal: -Vec3::Z,
            radiance: LIGHT.emission,
            pdf_area: 0.25,
            primitive: 1,
        })
    }
    fn emitter_pdf(&self, primitive: u32, _position: Vec3) -> f32 {
        if primitive == 1 { 0.25 } else { 0.0 }
    }
    fn camera(&self) -> &Camera {
        &self.camera
    }
    fn ray_epsilon(&self) -> f32 {
        if self.mode & 8 != 0 { 0.0 } else { 1e-4 }
    }
}

struct CheckSplat(u64);
impl Splat for CheckSplat {
    fn splat(&mut self, film: Vec2, value: Vec3) {
        assert!(
            is_finite3(value) && value.min_element() >= 0.0,
            "splat {value}"
        );
        assert!(film.is_finite());
        self.0 += 1;
    }
    fn splat_independent(&mut self, film: Vec2, value: Vec3) {
        self.splat(film, value);
    }
}

/// Rays starting on a surface (epsilon 0), hits at t = 0 and t ≈ 0,
/// zero-length segments and zero/tiny/huge/flipped normals: the path
/// tracer's estimates stay finite, and path-space MLT keeps its invariants
/// (f > 0 finite, cached = fresh) while never panicking.
#[test]
fn degenerate_hits_cost_a_sample_not_a_crash() {
    let camera =
        Camera::look_at(Vec3::new(0.0, -0.5, 0.5), Vec3::ZERO, Vec3::Z, 60.0, 8, 8).unwrap();
    for mode in 0..16 {
        let scene = Degenerate {
            camera,
            mode,
            calls: std::cell::Cell::new(0),
        };
        let pt = PathTracer::default();
        let mut rng = PcgSampler::new(mode as u64, 0);
        for _ in 0..2000 {
            let film = Vec2::new(8.0 * rng.next_f32(), 8.0 * rng.next_f32());
            let r = pt.sample_film(&scene, film, &mut rng);
            assert!(
                is_finite3(r.value) && r.value.min_element() >= 0.0,
                "mode {mode}: {r:?}"
            );
        }
        let config = MltConfig::for_scene(Some(1e5));
        let Ok(mut chain) = MltChain::<16>::bootstrap(&scene, &config, 1, mode as u64, 2000) else {
            continue; // no light-carrying path: a clean error is fine
        };
        assert!(chain.normalization().mean().is_finite());
        let mut splat = CheckSplat(0);
        for _ in 0..5000 {
            let a = chain.mutate(&scene, &mut splat);
            assert!((0.0..=1.0).contains(&a), "mode {mode}: a = {a}");
        }
        let s = chain.current();
        assert!(s.path.target > 0.0 && s.path.target.is_finite());
        let fresh =
            measurement_contribution(&scene, &s.path.vertices, Relaxation::NONE, false).unwrap();
        assert_eq!((fresh.color, fresh.target), (s.path.color, s.path.target));
        assert!(splat.0 > 0);
    }
}

/// Zero-length segments and coincident vertices: f is undefined there, so
/// `measurement_contribution` and `path_pdf` give 0 (None), and a
/// perturbation of such a path fails cleanly.
#[test]
fn zero_length_segments_are_rejected() {
    let camera =
        Camera::look_at(Vec3::new(0.0, -0.5, 0.5), Vec3::ZERO, Vec3::Z, 60.0, 8, 8).unwrap();
    let scene = Degenerate {
        camera,
        mode: 0,
        calls: std::cell::Cell::new(1),
    };
    let v = |p: Vec3, m: Material, prim: u32, n: Vec3| Vertex {
        position: p,
        normal: n,
        material: m,
        primitive: prim,
    };
    let floor = v(Vec3::ZERO, FLOOR, 0, Vec3::Z);
    let light = v(Vec3::new(0.0, 0.0, 1.0), LIGHT, 1, -Vec3::Z);
    let mut path = Path::<4>::new();
    for vertices in [
        [floor, floor, light].as_slice(),
        &[floor, light, light],
        &[v(camera.position, FLOOR, 0, Vec3::Z), light],
    ] {
        assert_eq!(
            measurement_contribution(&scene, vertices, Relaxation::NONE, true),
            None
        );
        assert_eq!(path_pdf(&scene, vertices, 4, Relaxation::NONE), 0.0);
        path.vertices.clear();
        for x in vertices {
            path.vertices.push(*x).unwrap();
        }
        assert_eq!(path.evaluate_at(&scene, Relaxation::NONE), 0.0);
        let mut out = Path::<4>::new();
        let mut rng = PcgSampler::new(3, 0);
        for sizes in [
            PerturbationSizes::LevelAngle { max_angle: 0.1 },
            PerturbationSizes::PerVertex(LobeSizes::DEFAULT),
        ] {
            for rule in [ChainRule::Uniform, ChainRule::Reconnect, ChainRule::Caustic] {
                for _ in 0..100 {
                    let none = Relaxation::NONE;
                    if propose(&scene, &mut rng, &path, none, &sizes, rule, &mut out).is_some() {
                        assert!(out.target.is_finite() && out.target >= 0.0);
                    }
                }
            }
        }
    }
    // The sane path through the same vertices has f > 0.
    assert!(measurement_contribution(&scene, &[floor, light], Relaxation::NONE, true).is_some());
}

// ---------------------------------------------------------------------------
// Scaled scenes

/// The paper's scene with every length multiplied by `s` (a uniform scale
/// about the origin, camera included: directions are unchanged), at 16×16,
/// every query checked.
fn scaled_paper(s: f32) -> CheckedScene<BvhScene> {
    let mut desc = builtin_scene("paper").unwrap().unwrap();
    desc.camera = desc.camera.with_resolution(16, 16).unwrap();
    desc.camera.position *= s;
    for t in &mut desc.triangles {
        for v in &mut t.vertices {
            *v *= s;
        }
    }
    for sp in &mut desc.spheres {
        sp.center *= s;
        sp.radius *= s;
    }
    CheckedScene::new(BvhScene::build(&desc))
}

/// The path-space weight f*/p of a path (whose mean over the generator is
/// b, the film's mean luminance and MLT's) does not depend on the scene's
/// scale: paths drawn at scale 1 are moved to scale s (positions × s, the
/// same primitives) and re-evaluated there. Every path must keep f > 0 and
/// p > 0 (none may be lost), the sums of f*/p per path length must agree
/// within 10⁻⁴, and single paths within 10⁻⁴ except ≤ 0.1% of them, none
/// beyond 5·10⁻²: re-rounding the positions (≤ u relative) turns
/// directions by ~u·|x|/d, up to ~10⁻⁵ rad over short segments, which moves
/// the Beckmann D at n = 1000 by up to 2√e·n·δθ ≈ 2%; f*/p depends on D only
/// through the mixture weights of the generator's lobes, far less. Before
/// `SceneQuery::length_unit`, f and p were products of 1/d² in scene units
/// and left f32's range for paths of ≥ 5 segments at scale 10⁻³ and ≥ 6 at
/// 10⁴: b came out 4.4% and 2.3% low (and MLT's image with it).
#[test]
fn scaled_scenes_keep_the_normalization() {
    let base = scaled_paper(1.0);
    let mut rng = PcgSampler::new(11, 0);
    let mut path = Path::<16>::new();
    let mut paths = Vec::new();
    let mut b = NormalizationEstimate::default();
    for _ in 0..200_000 {
        let mut w = 0.0;
        if generate(&base, &mut rng, 16, Relaxation::NONE, &mut path) {
            let p = path_pdf(&base, &path.vertices, 16, Relaxation::NONE);
            assert!(
                p > 0.0 && p.is_finite(),
                "scale 1: pdf {p} for f* = {}",
                path.target
            );
            w = path.target / p;
            paths.push((path.vertices.clone(), w));
        }
        b.add(w);
    }
    let longest = paths.iter().map(|p| p.0.len()).max().unwrap();
    assert!(longest >= 12, "{longest}");
    for s in [1e-3f32, 1e4] {
        let scene = scaled_paper(s);
        let mut by_length = [(0.0f64, 0.0f64); 17];
        let mut worst = 0.0f64;
        let mut outliers = 0;
        for (vertices, w1) in &paths {
            let moved = scaled_vertices(vertices, s);
            let f = measurement_contribution(&scene, &moved, Relaxation::NONE, false)
                .map_or(0.0, |e| e.target);
            let p = path_pdf(&scene, &moved, 16, Relaxation::NONE);
            assert!(
                f > 0.0 && f.is_finite() && p > 0.0 && p.is_finite(),
                "scale {s}: a {}-segment path lost: f* = {f}, p = {p} (f*/p = {w1} at scale 1)",
                vertices.len()
            );
            let w = f / p;
            let rel = (w - w1).abs() / w1;
            assert!(rel <= 5e-2, "scale {s}: f*/p = {w} vs {w1}");
            outliers += (rel > 1e-4) as usize;
            worst = worst.max(rel);
            by_length[vertices.len()].0 += w;
            by_length[vertices.len()].1 += w1;
        }
        assert!(
            outliers * 1000 <= paths.len(),
            "scale {s}: {outliers} paths off by > 1e-4"
        );
        for (k, (a, b1)) in by_length.iter().enumerate() {
            assert!(
                (a - b1).abs() <= 1e-4 * b1,
                "scale {s}, {k} segments: {a} vs {b1}"
            );
        }
        println!(
            "scale {s}: {} paths up to {longest} segments, f*/p within {worst:.1e} of scale 1, {outliers} beyond 1e-4 (b = {})",
            paths.len(),
            b.mean()
        );
        // The fault this first guarded against: measured in scene units
        // (length unit 1) with f and p in f32, long paths left f32's range
        // and were lost (over 100 of these paths). With f* and p in f64
        // (crate::path) the length unit only matters for the f32 colour:
        // every path must survive and keep its f*/p in scene units too.
        let unit_one = UnitOne(scene.inner());
        let mut lost = 0;
        for (vertices, w1) in &paths {
            let moved = scaled_vertices(vertices, s);
            let f = measurement_contribution(&unit_one, &moved, Relaxation::NONE, false)
                .map_or(0.0, |e| e.target);
            let p = path_pdf(&unit_one, &moved, 16, Relaxation::NONE);
            if !(f > 0.0 && p > 0.0) {
                lost += 1;
                continue;
            }
            let rel = (f / p - w1).abs() / w1;
            assert!(rel <= 5e-2, "scale {s}, unit 1: f*/p = {} vs {w1}", f / p);
        }
        assert_eq!(lost, 0, "scale {s}: {lost} paths lost in scene units");
        scene.assert_clean();
    }
    base.assert_clean();
}

/// The vertices with their positions scaled by `s` about the origin.
fn scaled_vertices(vertices: &[Vertex], s: f32) -> Vec<Vertex> {
    vertices
        .iter()
        .map(|v| Vertex {
            position: v.position * s,
            ..*v
        })
        .collect()
}

/// A scene measured in its own units (length unit 1): the kernel before
/// `SceneQuery::length_unit`.
struct UnitOne<'a>(&'a BvhScene);

impl SceneQuery for UnitOne<'_> {
    fn intersect(&self, ray: &Ray, t_max: f32) -> Option<Hit> {
        self.0.intersect(ray, t_max)
    }
    fn visible(&self, a: Vec3, b: Vec3) -> bool {
        self.0.visible(a, b)
    }
    fn sample_emitter(&self, u: [f32; 3]) -> Option<EmitterSample> {
        self.0.sample_emitter(u)
    }
    fn emitter_pdf(&self, primitive: u32, position: Vec3) -> f32 {
        self.0.emitter_pdf(primitive, position)
    }
    fn camera(&self) -> &Camera {
        self.0.camera()
    }
    fn ray_epsilon(&self) -> f32 {
        self.0.ray_epsilon()
    }
    fn length_unit(&self) -> f32 {
        1.0
    }
}

/// MLT's image has mean luminance b (every step splats unit-luminance
/// weights summing to 1), so MLT and path tracing agree in mean luminance
/// iff b does: b from MLT chains' bootstrap and refinement at scales 10⁻³
/// and 10⁴ against the path tracer's film mean at the same scale, within
/// 5σ of their combined standard errors.
#[test]
fn scaled_scenes_mlt_matches_the_path_tracer() {
    for s in [1e-3f32, 1e4] {
        let scene = scaled_paper(s);
        let config = MltConfig::for_scene(Some(1000.0));
        let mut b = NormalizationEstimate::default();
        for chain in 0..4 {
            let mut c = MltChain::<16>::bootstrap(&scene, &config, 5, chain, 50_000).unwrap();
            c.refine_normalization(&scene, 200_000);
            b.merge(c.normalization());
            // And the chain runs: every state f > 0 and finite.
            let mut splat = CheckSplat(0);
            for _ in 0..20_000 {
                c.step(&scene, &mut splat);
            }
            let t = c.current().path.target;
            assert!(t > 0.0 && t.is_finite());
        }
        let pt = film_estimate(&PathTracer::default(), &scene, 400_000, 7);
        let lum = |m: [f64; 3]| 0.2126 * m[0] + 0.7152 * m[1] + 0.0722 * m[2];
        let pt_mean = lum(pt.mean);
        // Channel errors combined as if independent (they are positively
        // correlated, so this overstates σ a little; 5σ leaves room).
        let pt_se = (0..3)
            .map(|c| ([0.2126, 0.7152, 0.0722][c] * pt.stderr[c]).powi(2))
            .sum::<f64>()
            .sqrt()
            * 1.5;
        let sigma = b.standard_error().hypot(pt_se);
        println!(
            "scale {s}: b = {} ± {}, PT {pt_mean} ± {pt_se}",
            b.mean(),
            b.standard_error()
        );
        assert!(
            (b.mean() - pt_mean).abs() <= 5.0 * sigma,
            "scale {s}: MLT mean luminance {} vs PT {pt_mean} (σ {sigma})",
            b.mean()
        );
        scene.assert_clean();
    }
}

// ---------------------------------------------------------------------------
// Extreme targets

/// Acceptance probabilities for states whose targets are tiny (10⁻³⁰ and
/// the smallest f32s) or huge (10³⁰, f32::MAX): always in [0, 1], equal to
/// the f64 ratio (rounded to f32, i.e. within u relative, or 0 when the
/// ratio is below f32's range), and 0 for invalid proposals.
#[test]
fn extreme_targets_give_exact_probabilities() {
    // Targets from the smallest subnormal f64 to f64::MAX: f32's range and
    // far beyond it (near-mirror paths, crate::path).
    let values = [
        f64::from_bits(1),
        1e-300,
        1e-38,
        1e-30,
        1e-3,
        1.0,
        1e3,
        1e30,
        f32::MAX as f64,
        1e300,
        f64::MAX,
    ];
    // Reference in the log domain (|ln x| ≤ 745, so ~10⁻¹³ relative), an
    // independent route to the same number; the kernel's result is an f32.
    let reference = |ln: f64| ln.min(0.0).exp();
    let check = |a: f32, ln: f64, what: &str| {
        let exact = reference(ln);
        assert!((0.0..=1.0).contains(&a), "{what}: {a}");
        if exact >= f32::MIN_POSITIVE as f64 {
            assert!(
                ((a as f64) - exact).abs() <= 2.0 * U * exact,
                "{what}: {a} vs {exact}"
            );
        } else {
            assert!(
                (a as f64) < 2.0 * f32::MIN_POSITIVE as f64,
                "{what}: {a} vs {exact}"
            );
        }
    };
    for &fc in &values {
        for &fp in &values {
            for &r in &[1e-300, 1e-30f64, 1e-3, 1.0, 1e3, 1e30, 1e300] {
                let ln = fp.ln() - fc.ln() + r.ln();
                check(
                    acceptance(fc, 1.0, fp, r),
                    ln,
                    &format!("ratio {fc} {fp} {r}"),
                );
                check(
                    acceptance(fc, 1.0 / r, fp, 1.0),
                    ln,
                    &format!("acceptance {fc} {fp} {r}"),
                );
            }
            for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
                assert_eq!(acceptance(fc, 1.0, bad, 1.0), 0.0);
                assert_eq!(acceptance(fc, 1.0, fp, bad), 0.0);
                // Swaps (eq. 4): (f_a(X_a), f_b(X_b), f_a(X_b), f_b(X_a)).
                assert_eq!(acceptance(fc, fp, bad, fc), 0.0);
                assert_eq!(acceptance(fc, fp, fp, bad), 0.0);
            }
            assert_eq!(acceptance(fc, fp, fp, fc), 1.0, "{fc} {fp}");
            for &g in &values {
                let ln = (g.ln() - fc.ln()) + (fc.ln() - fp.ln());
                check(
                    acceptance(fc, fp, g, fc),
                    ln,
                    &format!("swap {fc} {fp} {g}"),
                );
            }
        }
    }
}

/// The paper's scene with its light's emission multiplied by `k`, every
/// query checked.
fn paper_with_emission(k: f32) -> CheckedScene<BvhScene> {
    let mut desc = builtin_scene("paper").unwrap().unwrap();
    desc.camera = desc.camera.with_resolution(16, 16).unwrap();
    for m in &mut desc.materials {
        m.material.emission *= k;
    }
    CheckedScene::new(BvhScene::build(&desc))
}

/// States of tiny and huge contribution: the paper's scene with its light
/// 10⁻³⁰ and 10³⁰ times as bright. f is linear in the emission and p does
/// not depend on it, so every path's f* must scale by exactly that factor:
/// f* is f64 (crate::path), so no path may vanish or overflow, including
/// the brightest glossy ones (f* up to ~10³³ at scale 1, through the
/// n = 1000 lobes' peaks, so ~10⁶³ here) which f32 could not hold. Bound:
/// the two evaluations differ in L_e·k and its product with the path's RGB
/// (1u each), then each renormalizes (1u) and takes a luminance (3u):
/// 10u relative, 12u stated. MLT chains run on both with every state
/// f > 0 and finite and every splat finite.
#[test]
fn tiny_and_huge_contributions_scale_exactly() {
    let base = paper_with_emission(1.0);
    let mut rng = PcgSampler::new(12, 0);
    let mut path = Path::<16>::new();
    let mut paths = Vec::new();
    while paths.len() < 20_000 {
        if generate(&base, &mut rng, 16, Relaxation::NONE, &mut path) {
            paths.push((path.vertices.clone(), path.target));
        }
    }
    for k in [1e-30f32, 1e30] {
        let scene = paper_with_emission(k);
        let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
        let mut beyond_f32 = 0;
        for (vertices, f1) in &paths {
            let mut v = vertices.clone();
            let last = v.last_mut().unwrap();
            last.material.emission *= k;
            let f = measurement_contribution(&scene, &v, Relaxation::NONE, false)
                .map_or(0.0, |e| e.target);
            let expected = f1 * k as f64;
            assert!(
                (f - expected).abs() <= 12.0 * U * expected,
                "emission × {k}: f* = {f}, expected {expected}"
            );
            beyond_f32 += (expected > f32::MAX as f64) as usize;
            (lo, hi) = (lo.min(f), hi.max(f));
        }
        println!("emission × {k:e}: f* from {lo:e} to {hi:e}, {beyond_f32} beyond f32::MAX");
        let config = MltConfig::for_scene(Some(1000.0));
        let mut chain = MltChain::<16>::bootstrap(&scene, &config, 2, 0, 20_000).unwrap();
        let mut splat = CheckSplat(0);
        for _ in 0..50_000 {
            let a = chain.mutate(&scene, &mut splat);
            assert!((0.0..=1.0).contains(&a));
        }
        let t = chain.current().path.target;
        assert!(t > 0.0 && t.is_finite(), "{t}");
        let b = chain.normalization().mean();
        assert!(b.is_finite() && b > 0.0);
        scene.assert_clean();
    }
    base.assert_clean();
}

/// A near-mirror floor (n = 10⁵) under a big light, seen from above.
fn mirror_floor_scene(n: f32) -> Shapes {
    let mirror = Material::glossy(Vec3::ZERO, Vec3::splat(0.9), n);
    let camera = Camera::look_at(
        Vec3::new(0.0, -1.0, 1.0),
        Vec3::new(0.0, 0.0, 0.0),
        Vec3::Z,
        50.0,
        8,
        8,
    )
    .unwrap();
    Shapes::new(
        vec![],
        vec![
            Parallelogram::new(
                Vec3::new(-2.0, -2.0, 0.0),
                Vec3::new(4.0, 0.0, 0.0),
                Vec3::new(0.0, 4.0, 0.0),
                mirror,
            ),
            // The light, z = 1.5, facing down, in view of the camera too.
            Parallelogram::new(
                Vec3::new(-1.5, -0.5, 1.5),
                Vec3::new(0.0, 3.0, 0.0),
                Vec3::new(3.0, 0.0, 0.0),
                Material::emitter(Vec3::splat(2.0)),
            ),
        ],
        camera,
    )
}

/// A 2-vertex path camera → floor point P → light, where the light point is
/// the mirror reflection of the camera ray turned by `extra` rad (0: exactly
/// at the peak of the lobe).
fn mirror_path<S: SceneQuery>(scene: &S, film: Vec2, extra: f64) -> State<4> {
    let camera = scene.camera();
    let ray = camera.ray(film);
    let t = -ray.origin.z / ray.direction.z;
    let p = ray.at(t);
    let d = d3(ray.direction);
    let reflected = [d[0], d[1], -d[2]];
    let dir = around(reflected, extra, 0.7);
    let s = (1.5 - p.z as f64) / dir[2];
    let q = add(d3(p), mul(dir, s));
    let mut state = State::<4>::default();
    let floor = Vertex::from_hit(&scene.intersect(&ray, f32::INFINITY).unwrap()).unwrap();
    state.path.vertices.push(floor).unwrap();
    state
        .path
        .vertices
        .push(Vertex {
            position: f3(q),
            normal: -Vec3::Z,
            material: Material::emitter(Vec3::splat(2.0)),
            primitive: 1,
        })
        .unwrap();
    state
}

/// Swaps between a level at n = 10⁵ and one at n = 2 holding paths whose
/// targets at one level differ by more than 10³⁰: path A lies at the
/// lobe's peak (f₀ ≈ 2.5·10⁹ f₁), path B off it at n² tan²θ_h ≈ 75 (f₀ ≈
/// 10⁻²⁴ f₁). The swap acceptance is (4) in f64 (≥ 10³⁰ → 1, its inverse
/// ≈ 10⁻³³ representable in f32), the states are exchanged and
/// re-evaluated, and every invariant holds after it.
#[test]
fn swaps_across_thirty_orders_of_magnitude() {
    let n = 1e5f32;
    let shapes = mirror_floor_scene(n);
    let scene = shapes.scene();
    // The ensemble below holds paths of 4 segments.
    let base = MltConfig {
        max_segments: 4,
        ..MltConfig::for_scene(Some(n))
    };
    let ladder = Ladder::<24>::with_levels(Some(n), 2);
    let configs = ladder.level_configs(&base, None);
    assert_eq!(configs[1].relaxation.glossiness_scale(), 2.0 / n);
    let mut ensemble =
        Ensemble::<4, 24>::bootstrap_with(&scene, &configs, 3, 0, 20_000, 20_000).unwrap();
    let film = Vec2::new(4.3, 3.7);
    let f = |s: &mut State<4>, c: &MltConfig| s.evaluate_at(&scene, c);
    let mut peak = mirror_path(&scene, film, 0.0);
    let (a0, a1) = (
        f(&mut peak.clone(), &configs[0]),
        f(&mut peak.clone(), &configs[1]),
    );
    // Turn the reflected direction until D at n = 10⁵ is ≥ 10³⁰ below the
    // peak but not yet past the kernel's cut-off (n² tan²θ_h ≤ 80).
    let (mut off, mut b0, mut b1) = (State::default(), 0.0, 0.0);
    for k in 0..400 {
        let extra = 1e-6 * 1.02f64.powi(k);
        let mut candidate = mirror_path(&scene, film, extra);
        let (c0, c1) = (
            f(&mut candidate.clone(), &configs[0]),
            f(&mut candidate, &configs[1]),
        );
        if c0 > 0.0 && a0 / c0 > 1e30 {
            (off, b0, b1) = (mirror_path(&scene, film, extra), c0, c1);
            break;
        }
    }
    println!("peak: f0 = {a0:e}, f1 = {a1:e}; off: f0 = {b0:e}, f1 = {b1:e}");
    assert!(a0 > 0.0 && a1 > 0.0 && b0 > 0.0 && b1 > 0.0);
    assert!(
        a0 / b0 > 1e30,
        "targets at level 0 differ by only {}",
        a0 / b0
    );
    // Level 0 holds the off-peak path, level 1 the peak: the swap is
    // overwhelmingly favourable.
    f(&mut off, &configs[0]);
    f(&mut peak, &configs[1]);
    ensemble.states_mut()[0] = off.clone();
    ensemble.states_mut()[1] = peak.clone();
    let mut splat = CheckSplat(0);
    let (a, accepted) = ensemble.swap_levels(&scene, 0, &mut splat).unwrap();
    let exact = (a0 * b1 / (b0 * a1)).min(1.0);
    assert_eq!(a, exact as f32);
    assert_eq!(a, 1.0);
    assert!(accepted);
    assert_eq!(ensemble.states()[0].path.vertices, peak.path.vertices);
    assert_eq!(ensemble.states()[1].path.vertices, off.path.vertices);
    for (k, (s, config)) in ensemble.states().iter().zip(&configs).enumerate() {
        let fresh =
            measurement_contribution(&scene, &s.path.vertices, config.relaxation, false).unwrap();
        assert_eq!(
            (fresh.color, fresh.target),
            (s.path.color, s.path.target),
            "level {k} stale"
        );
        assert_eq!(
            s.pdf,
            path_pdf(
                &scene,
                &s.path.vertices,
                config.max_segments,
                config.relaxation
            )
        );
    }
    // The way back: a ≈ 10⁻³³, still a positive f32, rarely accepted.
    let (a, _) = ensemble.swap_levels(&scene, 0, &mut splat).unwrap();
    let back = 1.0 / exact_ratio(a0, a1, b0, b1);
    assert!(
        a > 0.0 && ((a as f64) / back - 1.0).abs() < 1e-6,
        "{a} vs {back}"
    );
    scene.assert_clean();
}

fn exact_ratio(a0: f64, a1: f64, b0: f64, b1: f64) -> f64 {
    a0 * b1 / (b0 * a1)
}

// ---------------------------------------------------------------------------
// A long run on a near-mirror scene

/// The paper's room with both spheres and the back wall near-mirrors
/// (n = 10⁵), in the test's analytic scene.
fn near_mirror_room() -> Shapes {
    near_mirror_room_at(1e5)
}

/// [`near_mirror_room`] with glossiness `n`.
fn near_mirror_room_at(n: f32) -> Shapes {
    let white = Material::diffuse(Vec3::new(0.725, 0.71, 0.68));
    let red = Material::diffuse(Vec3::new(0.63, 0.065, 0.05));
    let green = Material::diffuse(Vec3::new(0.14, 0.45, 0.091));
    let mirror = Material::glossy(Vec3::splat(0.05), Vec3::splat(0.9), n);
    let quad = |c: [f32; 3], e1: [f32; 3], e2: [f32; 3], material| {
        Parallelogram::new(
            Vec3::from_array(c),
            Vec3::from_array(e1),
            Vec3::from_array(e2),
            material,
        )
    };
    let camera = Camera::look_at(
        Vec3::new(0.0, 1.0, 6.8),
        Vec3::new(0.0, 1.0, 0.0),
        Vec3::Y,
        19.5,
        16,
        16,
    )
    .unwrap();
    Shapes::new(
        vec![
            Sphere::new(Vec3::new(-0.45, 0.45, -0.35), 0.45, mirror),
            Sphere::new(Vec3::new(0.5, 0.45, 0.1), 0.45, mirror),
        ],
        vec![
            quad([-1.0, 0.0, -1.0], [0.0, 0.0, 2.0], [2.0, 0.0, 0.0], white),
            quad([-1.0, 2.0, -1.0], [2.0, 0.0, 0.0], [0.0, 0.0, 2.0], white),
            quad([-1.0, 0.0, -1.0], [2.0, 0.0, 0.0], [0.0, 2.0, 0.0], mirror),
            quad([-1.0, 0.0, -1.0], [0.0, 2.0, 0.0], [0.0, 0.0, 2.0], red),
            quad([1.0, 0.0, -1.0], [0.0, 0.0, 2.0], [0.0, 2.0, 0.0], green),
            quad(
                [-0.24, 1.98, -0.22],
                [0.47, 0.0, 0.0],
                [0.0, 0.0, 0.38],
                Material::emitter(Vec3::new(17.0, 12.0, 4.0)),
            ),
        ],
        camera,
    )
}

/// 10⁶ within-level steps of a replica ensemble (the paper's ladder for
/// n = 10⁵: 17 levels) on the near-mirror room: every splat finite and
/// non-negative, every state f > 0 and finite with cached = fresh at the
/// end, and no level stuck: each level accepts some proposals. Takes 0.65 s
/// in the test profile (opt-level 3) on an idle 2-core machine of this kind
/// (3.3 s with both cores busy).
#[test]
fn near_mirror_ensemble_runs_a_million_steps() {
    let shapes = near_mirror_room();
    let scene = shapes.scene();
    let n = Some(1e5f32);
    let base = MltConfig::for_scene(n);
    let ladder = Ladder::<24>::paper(n);
    let m = ladder.levels();
    assert_eq!(m, 17);
    let configs = ladder.level_configs(&base, None);
    let start = std::time::Instant::now();
    let mut e = Ensemble::<16, 24>::bootstrap_with(&scene, &configs, 1, 0, 2000, 2000).unwrap();
    let mut splat = CheckSplat(0);
    let sweeps = 1_000_000 / m;
    for _ in 0..sweeps {
        e.step(&scene, &mut splat);
    }
    let elapsed = start.elapsed();
    for (k, (s, config)) in e.states().iter().zip(&configs).enumerate() {
        assert!(
            s.path.target > 0.0 && s.path.target.is_finite(),
            "level {k}"
        );
        let fresh =
            measurement_contribution(&scene, &s.path.vertices, config.relaxation, false).unwrap();
        assert_eq!(
            (fresh.color, fresh.target),
            (s.path.color, s.path.target),
            "level {k}"
        );
        let st = &e.stats().levels[k];
        let accepted = st.large_step.accepted + st.perturbation.accepted;
        let proposed = st.large_step.proposed + st.perturbation.proposed;
        assert_eq!(proposed, sweeps as u64);
        assert!(accepted > 0, "level {k} never accepted a proposal");
        println!(
            "level {k:2} (n = {:9.1}): large {:.4} perturbation {:.4}, swap up {:.4}",
            ladder.glossiness[k],
            st.large_step.acceptance_rate(),
            st.perturbation.acceptance_rate(),
            e.stats().swaps[k].acceptance_rate()
        );
    }
    let b = e.normalization().mean();
    assert!(b.is_finite() && b > 0.0);
    assert!(splat.0 > 0);
    println!(
        "{} level steps in {elapsed:.2?}, {} round trips",
        sweeps * m,
        e.stats().round_trips
    );
    scene.assert_clean();
}

/// The normalization b = E[f*/p] of the generator on the near-mirror room
/// at n = 10⁵ and 10⁶ against the path tracer's mean luminance: two
/// independent estimators (the path tracer never forms f or p, its
/// throughput is f/p vertex by vertex, and it adds next-event estimation
/// with MIS). Three faults showed here. (1) f and p measured each segment
/// from the unoffset vertex while the generator traces from the offset
/// origin: ε/d ≈ 10⁻⁴ rad against a lobe 10⁻⁵ rad wide, so p was not the
/// generator's density and b came out 0.1350 ± 0.0008 against
/// 0.1501 ± 0.0008 at n = 10⁵ (13σ). (2) With the geometry right, near-mirror
/// paths reach f* and p ≈ 10⁹⁷ (10¹¹⁹ at n = 10⁶), far past f32, where they
/// used to be dropped (the run prints what b would be without them: 0.9%
/// lower at n = 10⁵, 1.9% at 10⁶). (3) The path tracer's next-event
/// estimation measured from the unoffset vertex too: at n = 10⁶ it gave
/// 0.0940 ± 0.0006 against b = 0.1507 ± 0.0009 (38% of the light lost).
/// 5σ of the combined standard error.
#[test]
fn near_mirror_paths_keep_their_contribution() {
    for n in [1e5f32, 1e6] {
        check_near_mirror_normalization(n);
    }
}

fn check_near_mirror_normalization(n: f32) {
    let shapes = near_mirror_room_at(n);
    let scene = shapes.scene();
    let mut b = NormalizationEstimate::default();
    let mut rng = PcgSampler::new(11, 0);
    let mut path = Path::<16>::new();
    let (mut brightest, mut beyond_f32) = (0.0f64, 0u32);
    let mut b_in_f32 = NormalizationEstimate::default();
    for _ in 0..2_000_000 {
        let w = if generate(&scene, &mut rng, 16, Relaxation::NONE, &mut path) {
            brightest = brightest.max(path.target);
            let p = path_pdf(&scene, &path.vertices, 16, Relaxation::NONE);
            let beyond = path.target > f32::MAX as f64 || p > f32::MAX as f64;
            beyond_f32 += beyond as u32;
            b_in_f32.add(if beyond { 0.0 } else { path.target / p });
            path.target / p
        } else {
            b_in_f32.add(0.0);
            0.0
        };
        b.add(w);
    }
    let pt = film_estimate(&PathTracer::default(), &scene, 2_000_000, 5);
    let w = [0.2126, 0.7152, 0.0722];
    let pt_mean: f64 = (0..3).map(|c| w[c] * pt.mean[c]).sum();
    // Channels are positively correlated: the sum of the weighted standard
    // errors bounds the luminance's.
    let pt_se: f64 = (0..3).map(|c| w[c] * pt.stderr[c]).sum();
    let sigma = (b.standard_error().powi(2) + pt_se.powi(2)).sqrt();
    println!(
        "n = {n}: b = {} ± {}, path tracer {pt_mean} ± {pt_se}; brightest f* {brightest:e}, {beyond_f32} paths with f* or p beyond f32, b without them {} ± {}",
        b.mean(),
        b.standard_error(),
        b_in_f32.mean(),
        b_in_f32.standard_error()
    );
    assert!(
        beyond_f32 > 0,
        "no path beyond f32: the test no longer covers the case"
    );
    assert!(
        (b.mean() - pt_mean).abs() < 5.0 * sigma,
        "n = {n}: b = {} ± {} but the path tracer gives {pt_mean} ± {pt_se}",
        b.mean(),
        b.standard_error()
    );
    scene.assert_clean();
}

/// A longest path the chains cannot hold is refused at every start, not
/// cut: a generator of capacity N stops at N segments where the densities
/// would let the path go on, so the picture would be biased without a
/// word. 0 segments is refused too.
#[test]
fn a_longest_path_beyond_the_chain_capacity_is_refused() {
    let scene = scaled_paper(1.0);
    for max_segments in [0, 5, 16] {
        let config = MltConfig {
            max_segments,
            ..MltConfig::for_scene(Some(1000.0))
        };
        let want = Error::PathCapacity {
            max_segments: max_segments as u64,
            capacity: 4,
        };
        let levels: LevelConfigs<2> = [config, config].into_iter().collect();
        let ensemble = EnsembleConfig::new(levels.clone());
        assert_eq!(
            MltChain::<4>::bootstrap(&scene, &config, 1, 0, 64).unwrap_err(),
            want
        );
        assert_eq!(
            MltChain::<4>::start_from(&scene, &config, 1, 0, &[]).unwrap_err(),
            want
        );
        assert_eq!(
            Ensemble::<4, 2>::bootstrap_with(&scene, &levels, 1, 0, 64, 64).unwrap_err(),
            want
        );
        assert_eq!(
            Ensemble::<4, 2>::start_from(&scene, &ensemble, 1, 0, &[]).unwrap_err(),
            want
        );
        assert_eq!(
            PrimaryEnsemble::<4, 2, 23>::bootstrap(&scene, &ensemble, 1, 0, 64).unwrap_err(),
            want
        );
        assert_eq!(
            PrimaryEnsemble::<4, 2, 23>::start_from(&scene, &ensemble, 1, 0, &[]).unwrap_err(),
            want
        );
        assert!(want.to_string().contains("1 to 4 segments"));
    }
    // At the capacity the chains start.
    let config = MltConfig {
        max_segments: 4,
        ..MltConfig::for_scene(Some(1000.0))
    };
    assert!(MltChain::<4>::bootstrap(&scene, &config, 1, 0, 4096).is_ok());
}
