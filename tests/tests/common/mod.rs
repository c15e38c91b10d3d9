//! Shared helpers of the analytic integration tests: owned shapes for the
//! kernel's `AnalyticScene`, checked by `CheckedScene`, estimators that
//! report a standard error with their mean, and f64 references (Lambert's
//! polygon irradiance, the Cook–Torrance directional albedo of
//! docs/method.md eq. 9–11).
#![allow(dead_code)] // each test binary uses a different subset

use std::f64::consts::PI;

pub use tempera_kernel::CheckedScene;
use tempera_kernel::Sampler;
pub use tempera_kernel::analytic::{AnalyticScene, Parallelogram, Sphere};
use tempera_kernel::{Camera, PathTracer, PcgSampler, SceneQuery, Vec2, Vec3};

// -------------------------------------------------------------------------
// Geometry

/// The shapes of an [`AnalyticScene`] (which borrows them) and its camera.
pub struct Shapes {
    pub spheres: Vec<Sphere>,
    pub parallelograms: Vec<Parallelogram>,
    pub camera: Camera,
}

impl Shapes {
    pub fn new(spheres: Vec<Sphere>, parallelograms: Vec<Parallelogram>, camera: Camera) -> Shapes {
        Shapes {
            spheres,
            parallelograms,
            camera,
        }
    }

    /// The scene, every query checked against the `SceneQuery` contracts
    /// (`assert_clean` it at the end of a test).
    pub fn scene(&self) -> CheckedScene<AnalyticScene<'_>> {
        CheckedScene::new(self.analytic())
    }

    /// The scene without emitter sampling: the path tracer then finds
    /// emission by material sampling alone, an independent unbiased
    /// estimator.
    pub fn scene_without_nee(&self) -> CheckedScene<AnalyticScene<'_>> {
        CheckedScene::new(self.analytic().without_emitter_sampling())
    }

    fn analytic(&self) -> AnalyticScene<'_> {
        AnalyticScene::new(&self.spheres, &self.parallelograms, self.camera)
    }
}

// -------------------------------------------------------------------------
// Estimators

/// A Monte Carlo mean per channel with its standard error (sample standard
/// deviation / √N), in f64.
#[derive(Clone, Copy, Debug)]
pub struct Estimate {
    pub mean: [f64; 3],
    pub stderr: [f64; 3],
    pub samples: u64,
}

#[derive(Default)]
struct Accumulator {
    sum: [f64; 3],
    sum2: [f64; 3],
    n: u64,
}

impl Accumulator {
    fn add(&mut self, v: Vec3) {
        for (k, x) in v.to_array().into_iter().enumerate() {
            let x = x as f64;
            self.sum[k] += x;
            self.sum2[k] += x * x;
        }
        self.n += 1;
    }

    fn finish(&self) -> Estimate {
        let n = self.n as f64;
        let mean = self.sum.map(|s| s / n);
        let mut stderr = [0.0; 3];
        for k in 0..3 {
            let var = (self.sum2[k] / n - mean[k] * mean[k]).max(0.0) * n / (n - 1.0);
            stderr[k] = (var / n).sqrt();
        }
        Estimate {
            mean,
            stderr,
            samples: self.n,
        }
    }
}

/// Pixel (x, y)'s value estimated exactly as `PathTracer::render_pixels`
/// does (film position x + u, y + u, then one path), over `n` samples of
/// stream `seed`, with the per-sample standard error.
pub fn pixel_estimate<S: SceneQuery>(
    pt: &PathTracer,
    scene: &S,
    x: u32,
    y: u32,
    n: u64,
    seed: u64,
) -> Estimate {
    let mut rng = PcgSampler::new(seed, 0);
    let mut acc = Accumulator::default();
    for _ in 0..n {
        let film = Vec2::new(x as f32 + rng.next_f32(), y as f32 + rng.next_f32());
        let r = pt.sample_film(scene, film, &mut rng);
        assert_eq!(r.dropped_non_finite, 0, "non-finite contribution");
        acc.add(r.value);
    }
    acc.finish()
}

/// The mean over the whole film (a uniformly random film position per
/// sample).
pub fn film_estimate<S: SceneQuery>(pt: &PathTracer, scene: &S, n: u64, seed: u64) -> Estimate {
    let mut rng = PcgSampler::new(seed, 0);
    let (w, h) = (
        scene.camera().width() as f32,
        scene.camera().height() as f32,
    );
    let mut acc = Accumulator::default();
    for _ in 0..n {
        let film = Vec2::new(rng.next_f32() * w, rng.next_f32() * h);
        let r = pt.sample_film(scene, film, &mut rng);
        assert_eq!(r.dropped_non_finite, 0, "non-finite contribution");
        acc.add(r.value);
    }
    acc.finish()
}

/// Asserts |estimate − expected| ≤ k σ̂ + slack per channel.
#[track_caller]
pub fn assert_close(what: &str, est: &Estimate, expected: [f64; 3], k: f64, slack: [f64; 3]) {
    for c in 0..3 {
        let diff = (est.mean[c] - expected[c]).abs();
        let tol = k * est.stderr[c] + slack[c];
        assert!(
            diff <= tol,
            "{what}: channel {c}: estimate {} ± {} (N = {}), expected {}, |diff| = {diff} > {k}σ + {} = {tol}",
            est.mean[c],
            est.stderr[c],
            est.samples,
            expected[c],
            slack[c]
        );
    }
}

/// Asserts two independent estimates agree: |a − b| ≤ k √(σ_a² + σ_b²).
#[track_caller]
pub fn assert_agree(what: &str, a: &Estimate, b: &Estimate, k: f64) {
    for c in 0..3 {
        let diff = (a.mean[c] - b.mean[c]).abs();
        let sigma = a.stderr[c].hypot(b.stderr[c]);
        assert!(
            diff <= k * sigma,
            "{what}: channel {c}: {} ± {} vs {} ± {}: |diff| = {diff} > {k}σ = {}",
            a.mean[c],
            a.stderr[c],
            b.mean[c],
            b.stderr[c],
            k * sigma
        );
    }
}

/// Largest |a − b| / √(σ_a² + σ_b²) over the channels.
pub fn z_score(a: &Estimate, b: &Estimate) -> f64 {
    (0..3)
        .map(|c| (a.mean[c] - b.mean[c]).abs() / a.stderr[c].hypot(b.stderr[c]))
        .fold(0.0, f64::max)
}

// -------------------------------------------------------------------------
// f64 references

pub type V3 = [f64; 3];

pub fn v3(v: Vec3) -> V3 {
    [v.x as f64, v.y as f64, v.z as f64]
}
pub fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
pub fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
pub fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
pub fn norm(a: V3) -> f64 {
    dot(a, a).sqrt()
}

/// Irradiance at `x` (surface normal `n`) from a polygon of uniform
/// radiance 1 entirely above x's tangent plane and facing it: Lambert's
/// formula E = ½ Σ_i β_i (n · (r_i × r_{i+1}) / |r_i × r_{i+1}|), with r_i
/// the vectors to the vertices and β_i the angle between r_i and r_{i+1};
/// the sign is fixed by the winding, so the absolute value is returned.
pub fn polygon_irradiance(x: V3, n: V3, vertices: &[V3]) -> f64 {
    let mut sum = 0.0;
    for i in 0..vertices.len() {
        let a = sub(vertices[i], x);
        let b = sub(vertices[(i + 1) % vertices.len()], x);
        let c = cross(a, b);
        let beta = norm(c).atan2(dot(a, b));
        sum += beta * dot(n, c) / norm(c);
    }
    0.5 * sum.abs()
}

/// Gauss–Legendre nodes and weights on [-1, 1].
pub fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let mut x = (PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 1.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0, x);
            for k in 2..=n {
                let k = k as f64;
                let p2 = ((2.0 * k - 1.0) * x * p1 - (k - 1.0) * p0) / k;
                p0 = p1;
                p1 = p2;
            }
            dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
            let dx = p1 / dp;
            x -= dx;
            if dx.abs() < 1e-15 {
                break;
            }
        }
        out.push((x, 2.0 / ((1.0 - x * x) * dp * dp)));
    }
    out
}

/// ∫_a^b f with `q`-point Gauss–Legendre on `pieces` equal sub-intervals.
pub fn integrate(a: f64, b: f64, q: usize, pieces: usize, mut f: impl FnMut(f64) -> f64) -> f64 {
    let gl = gauss_legendre(q);
    let h = (b - a) / pieces as f64;
    let mut sum = 0.0;
    for p in 0..pieces {
        let (lo, hi) = (a + p as f64 * h, a + (p + 1) as f64 * h);
        for &(x, w) in &gl {
            sum += 0.5 * (hi - lo) * w * f(0.5 * (lo + hi) + 0.5 * (hi - lo) * x);
        }
    }
    sum
}

/// Glossy directional albedo of eq. (9)–(11) (k_s = 1) for outgoing
/// direction at angle `theta_o` to the normal, glossiness `n`, in f64:
///     a(θ_o) = ∫ f_s cos θ_i dω_i = ∫ D(h) G (V·H)/(N·V) dω_h
///            = ∫∫ G (V·H) / ((N·V)(N·H)) e^{−t} dt dφ/2π   over t < t*(φ),
/// with t = n² tan²θ_h (so that D cos θ_h dω_h = e^{−t} dt dφ/2π) and t*(φ)
/// the exact horizon boundary: along azimuth φ, N·wi = (N·V) cos 2θ_h +
/// (V·e_φ) sin 2θ_h > 0 iff θ_h < θ*(φ) = (atan2(V·e_φ, N·V) + π/2)/2.
/// In u = 1 − e^{−t} the inner integrand is smooth except where G's min()
/// changes branch; those kinks are located (bracketed on a 256-point grid,
/// then bisected) and made piece boundaries, so `q`-point Gauss–Legendre on
/// each piece converges exponentially. `m`-point midpoint rule in φ
/// (symmetric about the plane of incidence, so φ ∈ [0, π] suffices; the
/// integrand is smooth and periodic in φ except at the kinks' azimuths).
pub fn glossy_albedo(n: f64, theta_o: f64, q: usize, m: usize) -> f64 {
    let (so, co) = theta_o.sin_cos();
    let v = [so, 0.0, co];
    let gl = gauss_legendre(q);
    let mut total = 0.0;
    for j in 0..m {
        let phi = PI * (j as f64 + 0.5) / m as f64;
        let e = [phi.cos(), phi.sin(), 0.0];
        let theta_star = (dot(v, e).atan2(co) + PI / 2.0) / 2.0;
        let t_star = (n * theta_star.tan()).powi(2).min(80.0);
        let u_max = -(-t_star).exp_m1();
        // (N·H, V·H, N·L) at u.
        let geometry = |u: f64| {
            let t = -(-u).ln_1p();
            let tan_h = t.sqrt() / n;
            let ch = 1.0 / (1.0 + tan_h * tan_h).sqrt();
            let h = [e[0] * tan_h * ch, e[1] * tan_h * ch, ch];
            let vh = dot(v, h);
            (ch, vh, 2.0 * vh * ch - co)
        };
        let integrand = |u: f64| {
            let (ch, vh, nl) = geometry(u);
            if !(vh > 0.0 && nl > 0.0) {
                return 0.0;
            }
            let g = (2.0 * ch * co / vh).min(2.0 * ch * nl / vh).min(1.0);
            g * vh / (co * ch)
        };
        // Functions whose zeros are G's kinks.
        let switches = |u: f64| {
            let (ch, vh, nl) = geometry(u);
            [2.0 * ch * co / vh - 1.0, 2.0 * ch * nl / vh - 1.0, nl - co]
        };
        let mut breaks = vec![0.0, u_max];
        let grid = 256;
        let mut prev = switches(0.0);
        for k in 1..=grid {
            let u = u_max * k as f64 / grid as f64;
            let cur = switches(u);
            for f in 0..3 {
                if prev[f].signum() != cur[f].signum() {
                    let (mut lo, mut hi) = (u_max * (k - 1) as f64 / grid as f64, u);
                    for _ in 0..60 {
                        let mid = 0.5 * (lo + hi);
                        if switches(mid)[f].signum() == prev[f].signum() {
                            lo = mid;
                        } else {
                            hi = mid;
                        }
                    }
                    breaks.push(0.5 * (lo + hi));
                }
            }
            prev = cur;
        }
        breaks.sort_by(f64::total_cmp);
        for w in breaks.windows(2) {
            let (a, b) = (w[0], w[1]);
            for &(x, wx) in &gl {
                total += 0.5 * (b - a) * wx * integrand(0.5 * (a + b) + 0.5 * (b - a) * x);
            }
        }
    }
    total / m as f64
}

/// Glossy albedo at normal incidence in closed form (1-D):
/// a(0) = (1 − e^{−n²/3}) + ∫_{n²/3}^{n²} e^{−t} 2 (n² − t)/(n² + t) dt
/// (G = min(1, 2 cos 2θ_h) = min(1, 2 (n² − t)/(n² + t)), the reflection is
/// above the horizon iff θ_h < π/4 iff t < n²).
pub fn glossy_albedo_normal(n: f64) -> f64 {
    let (a, b) = (n * n / 3.0, n * n);
    let b = b.min(a + 60.0);
    -(-a).exp_m1()
        + integrate(a, b, 32, 8, |t| {
            (-t).exp() * 2.0 * (n * n - t) / (n * n + t)
        })
}

/// The glossy f_s of eq. (9)–(11) at normal incidence as a function of the
/// half-vector parameter t (wo = N, θ_i = 2θ_h): used with D cos θ_h dω_h
/// = e^{−t} dt dφ / 2π, f_s cos θ_i dω_i = G(t) e^{−t} dt dφ / 2π with
/// G(t) = min(1, 2 (n² − t)/(n² + t)).
pub fn g_normal(n: f64, t: f64) -> f64 {
    (2.0 * (n * n - t) / (n * n + t)).min(1.0)
}
