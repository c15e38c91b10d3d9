//! Material tests. Every tolerance is either an f32 rounding bound derived
//! in the comment next to it, a quadrature error estimated by comparing two
//! resolutions, or a multiple of a Monte Carlo standard error.

use super::*;
use crate::sampler::{PcgSampler, Sampler};
use core::f64::consts::PI as PI64;

/// Minimal f64 3-vector for the references (glam's f64 types are not
/// enabled in this workspace).
#[derive(Clone, Copy, Debug, PartialEq)]
struct DVec3 {
    x: f64,
    y: f64,
    z: f64,
}

impl DVec3 {
    const X: DVec3 = DVec3::new(1.0, 0.0, 0.0);
    const Y: DVec3 = DVec3::new(0.0, 1.0, 0.0);
    const Z: DVec3 = DVec3::new(0.0, 0.0, 1.0);
    const fn new(x: f64, y: f64, z: f64) -> DVec3 {
        DVec3 { x, y, z }
    }
    fn dot(self, o: DVec3) -> f64 {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    fn cross(self, o: DVec3) -> DVec3 {
        DVec3::new(
            self.y * o.z - self.z * o.y,
            self.z * o.x - self.x * o.z,
            self.x * o.y - self.y * o.x,
        )
    }
    fn length(self) -> f64 {
        self.dot(self).sqrt()
    }
    fn normalize(self) -> DVec3 {
        self * (1.0 / self.length())
    }
    fn as_vec3(self) -> Vec3 {
        Vec3::new(self.x as f32, self.y as f32, self.z as f32)
    }
}

impl core::ops::Add for DVec3 {
    type Output = DVec3;
    fn add(self, o: DVec3) -> DVec3 {
        DVec3::new(self.x + o.x, self.y + o.y, self.z + o.z)
    }
}
impl core::ops::Sub for DVec3 {
    type Output = DVec3;
    fn sub(self, o: DVec3) -> DVec3 {
        DVec3::new(self.x - o.x, self.y - o.y, self.z - o.z)
    }
}
impl core::ops::Neg for DVec3 {
    type Output = DVec3;
    fn neg(self) -> DVec3 {
        DVec3::new(-self.x, -self.y, -self.z)
    }
}
impl core::ops::Mul<f64> for DVec3 {
    type Output = DVec3;
    fn mul(self, k: f64) -> DVec3 {
        DVec3::new(self.x * k, self.y * k, self.z * k)
    }
}
impl core::ops::Mul<DVec3> for f64 {
    type Output = DVec3;
    fn mul(self, v: DVec3) -> DVec3 {
        v * self
    }
}

fn dv(v: Vec3) -> DVec3 {
    DVec3::new(v.x as f64, v.y as f64, v.z as f64)
}

/// Unit roundoff of f32, 2⁻²⁴.
const U: f64 = 5.960_464_477_539_063e-8;

struct Rng(PcgSampler);

impl Rng {
    fn new(seed: u64) -> Rng {
        Rng(PcgSampler::new(seed, 7))
    }
    /// Uniform in [0, 1) with 53 random bits.
    fn f64(&mut self) -> f64 {
        let hi = self.0.next_u32() as u64;
        let lo = self.0.next_u32() as u64;
        ((hi << 21) ^ (lo >> 11)) as f64 * (1.0 / 9_007_199_254_740_992.0)
    }
    fn u3(&mut self) -> [f32; 3] {
        self.0.next_3()
    }
    fn unit(&mut self) -> DVec3 {
        let z = 1.0 - 2.0 * self.f64();
        let phi = 2.0 * PI64 * self.f64();
        let r = (1.0 - z * z).max(0.0).sqrt();
        DVec3::new(r * phi.cos(), r * phi.sin(), z)
    }
    /// A cosine in (0, 1], often tiny (down to 10⁻⁷: grazing).
    fn cosine(&mut self) -> f64 {
        if self.f64() < 0.5 {
            1.0 - self.f64()
        } else {
            10f64.powf(-7.0 * self.f64())
        }
    }
    /// Log-uniform glossiness in [10⁻², 10⁶].
    fn glossiness(&mut self) -> f64 {
        10f64.powf(-2.0 + 8.0 * self.f64())
    }
}

/// An orthonormal basis (s, t) completing unit `n`, in f64.
fn basis(n: DVec3) -> (DVec3, DVec3) {
    let a = if n.x.abs() < 0.6 { DVec3::X } else { DVec3::Y };
    let s = n.cross(a).normalize();
    (s, n.cross(s))
}

/// The unit direction at angle `theta` from `axis`, azimuth `phi`.
fn direction(axis: DVec3, theta: f64, phi: f64) -> DVec3 {
    let (s, t) = basis(axis);
    axis * theta.cos() + (s * phi.cos() + t * phi.sin()) * theta.sin()
}

/// A direction whose cosine with `axis` is `cos`, random azimuth.
fn with_cosine(rng: &mut Rng, axis: DVec3, cos: f64) -> DVec3 {
    let (s, t) = basis(axis);
    let phi = 2.0 * PI64 * rng.f64();
    let sin = (1.0 - cos * cos).max(0.0).sqrt();
    axis * cos + (s * phi.cos() + t * phi.sin()) * sin
}

fn f32v(v: DVec3) -> Vec3 {
    v.as_vec3()
}

fn glossy(kd: f32, ks: f32, n: f32) -> Material {
    Material::glossy(Vec3::splat(kd), Vec3::splat(ks), n)
}

/// Gauss–Legendre nodes and weights on [-1, 1].
fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let mut x = (PI64 * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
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

/// Polar-angle interval edges around a lobe axis for a lobe of angular
/// width `w`: [0, w/64], then doubling, up to π.
fn theta_edges(w: f64) -> Vec<f64> {
    let mut edges = std::vec![0.0];
    let mut e = (w / 64.0).min(PI64 / 8.0);
    while e < PI64 {
        edges.push(e);
        e *= 2.0;
    }
    edges.push(PI64);
    edges
}

/// Width of the glossy lobe in wi space, ~ twice the Beckmann half-vector
/// spread, capped at π.
fn lobe_width(n: f64) -> f64 {
    (4.0 * (1.0 / n).atan()).min(PI64)
}

/// ∫ g(ω) dω over the sphere in polar coordinates around `axis`:
/// Gauss–Legendre with `q` nodes on each interval of `edges` in θ and the
/// `m`-point midpoint rule in φ over each of `sectors` equal φ sectors.
/// Returns the integral per (interval, sector) bin, row-major.
fn sphere_bins(
    axis: DVec3,
    edges: &[f64],
    sectors: usize,
    q: usize,
    m: usize,
    mut g: impl FnMut(DVec3) -> f64,
) -> Vec<f64> {
    let gl = gauss_legendre(q);
    let (s, t) = basis(axis);
    let mut bins = std::vec![0.0; (edges.len() - 1) * sectors];
    let dphi = 2.0 * PI64 / (sectors * m) as f64;
    for i in 0..edges.len() - 1 {
        let (a, b) = (edges[i], edges[i + 1]);
        for &(x, w) in &gl {
            let theta = 0.5 * (a + b) + 0.5 * (b - a) * x;
            let wt = 0.5 * (b - a) * w * theta.sin() * dphi;
            let (st, ct) = theta.sin_cos();
            for k in 0..sectors {
                let mut acc = 0.0;
                for j in 0..m {
                    let phi = ((k * m + j) as f64 + 0.5) * dphi;
                    let dir = axis * ct + (s * phi.cos() + t * phi.sin()) * st;
                    acc += g(dir);
                }
                bins[i * sectors + k] += wt * acc;
            }
        }
    }
    bins
}

/// Edges in t = n² tan²θ_h for half-vector quadrature: [0, t₀], then
/// doubling up to 80 (the Beckmann mass beyond is e⁻⁸⁰ < 10⁻³⁴); t₀ =
/// 10⁻¹⁰ n² puts the first edges well below the horizon boundary
/// t* = n² tan²θ* even for grazing wo.
fn t_edges(n: f64) -> Vec<f64> {
    let mut edges = std::vec![0.0];
    let mut e = 1e-10 * n * n;
    while e < 80.0 {
        edges.push(e);
        e *= 2.0;
    }
    edges.push(80.0);
    edges
}

/// The half vector at (t, φ) around `normal` for glossiness n.
fn half_vector(normal: DVec3, n: f64, t: f64, phi: f64) -> DVec3 {
    let (s, tt) = basis(normal);
    let tan_h = t.sqrt() / n;
    let cos_h = 1.0 / (1.0 + tan_h * tan_h).sqrt();
    normal * cos_h + (s * phi.cos() + tt * phi.sin()) * (tan_h * cos_h)
}

/// ∫ g(h) D(h) cos θ_h dω_h = ∫ g e^{−t} dt dφ / 2π per (t interval,
/// φ sector) bin: Gauss–Legendre (q nodes) in t, midpoint (m per sector)
/// in φ.
fn half_vector_bins(
    normal: DVec3,
    n: f64,
    edges: &[f64],
    sectors: usize,
    q: usize,
    m: usize,
    mut g: impl FnMut(DVec3) -> f64,
) -> Vec<f64> {
    let gl = gauss_legendre(q);
    let mut bins = std::vec![0.0; (edges.len() - 1) * sectors];
    let dphi = 2.0 * PI64 / (sectors * m) as f64;
    for i in 0..edges.len() - 1 {
        let (a, b) = (edges[i], edges[i + 1]);
        for &(x, w) in &gl {
            let t = 0.5 * (a + b) + 0.5 * (b - a) * x;
            let wt = 0.5 * (b - a) * w * (-t).exp() * dphi / (2.0 * PI64);
            for k in 0..sectors {
                let mut acc = 0.0;
                for j in 0..m {
                    let phi = ((k * m + j) as f64 + 0.5) * dphi;
                    acc += g(half_vector(normal, n, t, phi));
                }
                bins[i * sectors + k] += wt * acc;
            }
        }
    }
    bins
}

/// The horizon boundary in half-vector space. With h = N cos θ +
/// e_φ sin θ (e_φ the tangent at azimuth φ), the reflection of wo about h
/// has N·wi = 2 (wo·h)(N·h) − N·wo = (N·wo) cos 2θ + (wo·e_φ) sin 2θ, which
/// is > 0 exactly for θ < θ*(φ) = (atan2(wo·e_φ, N·wo) + π/2) / 2. Returns
/// t*(φ) = n² tan²θ*(φ).
fn horizon_t(normal: DVec3, wo: DVec3, n: f64, phi: f64) -> f64 {
    let (s, t) = basis(normal);
    let e = s * phi.cos() + t * phi.sin();
    let theta = (wo.dot(e).atan2(wo.dot(normal)) + PI64 / 2.0) / 2.0;
    n * n * theta.tan().powi(2)
}

/// Probability that the Beckmann half vector reflects wo below the
/// horizon: (1/2π) ∫ e^{−t*(φ)} dφ, a smooth periodic integrand, so the
/// midpoint rule converges spectrally; error from 2048 vs 4096 points.
fn leak(normal: DVec3, wo: DVec3, n: f64) -> (f64, f64) {
    let rule = |m: usize| {
        (0..m)
            .map(|j| (-horizon_t(normal, wo, n, 2.0 * PI64 * (j as f64 + 0.5) / m as f64)).exp())
            .sum::<f64>()
            / m as f64
    };
    let (a, b) = (rule(2048), rule(4096));
    (b, (a - b).abs())
}

/// Probability of each (t interval × φ sector) bin of the half-vector
/// distribution restricted to above the horizon:
/// (1/2π) ∫_sector (e^{−t_a} − e^{−min(t_b, t*(φ))})₊ dφ, exact in t,
/// midpoint rule with `m` points per sector in φ.
fn half_vector_bin_probabilities(
    normal: DVec3,
    wo: DVec3,
    n: f64,
    edges: &[f64],
    sectors: usize,
    m: usize,
) -> Vec<f64> {
    let mut bins = std::vec![0.0; (edges.len() - 1) * sectors];
    let dphi = 2.0 * PI64 / (sectors * m) as f64;
    for k in 0..sectors {
        for j in 0..m {
            let phi = ((k * m + j) as f64 + 0.5) * dphi;
            let ts = horizon_t(normal, wo, n, phi);
            for i in 0..edges.len() - 1 {
                let (a, b) = (edges[i], edges[i + 1].min(ts));
                if b > a {
                    bins[i * sectors + k] += ((-a).exp() - (-b).exp()) * dphi / (2.0 * PI64);
                }
            }
        }
    }
    bins
}

/// ∫ g(ω) dω over the hemisphere around `normal`, in polar coordinates
/// around the normal, so the horizon (where the integrands jump to 0) is
/// a grid line and every cell's integrand is smooth (kinks at most):
/// θ ∈ [0, π/2] and φ are split into intervals refined geometrically
/// toward the lobe axis `axis` (widths w/512, w/256, …, w the lobe width,
/// w / sin θ_axis in φ), tensor Gauss–Legendre on each cell. Returns
/// (value with q + 4 nodes, |difference to q nodes|) as value and error.
fn hemisphere_integral(
    normal: DVec3,
    axis: DVec3,
    w: f64,
    q: usize,
    mut g: impl FnMut(DVec3) -> f64,
) -> (f64, f64) {
    let (s, t) = basis(normal);
    let theta_a = axis
        .cross(normal)
        .length()
        .atan2(axis.dot(normal))
        .min(PI64 / 2.0);
    let phi_a = axis.dot(t).atan2(axis.dot(s));
    let refine = |center: f64, lo: f64, hi: f64, step: f64| {
        let mut e = std::vec![lo, hi, center.clamp(lo, hi)];
        let mut d = step / 512.0;
        while d < hi - lo {
            for x in [center - d, center + d] {
                if x > lo && x < hi {
                    e.push(x);
                }
            }
            d *= 2.0;
        }
        e.sort_by(f64::total_cmp);
        e.dedup();
        e
    };
    let th = refine(theta_a, 0.0, PI64 / 2.0, w);
    let ph = if theta_a.sin() < w {
        (0..=64)
            .map(|k| phi_a - PI64 + 2.0 * PI64 * k as f64 / 64.0)
            .collect()
    } else {
        refine(phi_a, phi_a - PI64, phi_a + PI64, w / theta_a.sin())
    };
    let mut rule = |q: usize| {
        let gl = gauss_legendre(q);
        let mut sum = 0.0;
        for a in th.windows(2) {
            for &(x, wx) in &gl {
                let theta = 0.5 * (a[0] + a[1]) + 0.5 * (a[1] - a[0]) * x;
                let (st, ct) = theta.sin_cos();
                let wt = 0.5 * (a[1] - a[0]) * wx * st;
                for b in ph.windows(2) {
                    for &(y, wy) in &gl {
                        let phi = 0.5 * (b[0] + b[1]) + 0.5 * (b[1] - b[0]) * y;
                        let d = normal * ct + (s * phi.cos() + t * phi.sin()) * st;
                        sum += wt * 0.5 * (b[1] - b[0]) * wy * g(d);
                    }
                }
            }
        }
        sum
    };
    let coarse = rule(q);
    let fine = rule(q + 4);
    (fine, (fine - coarse).abs())
}

fn mirror(normal: DVec3, wo: DVec3) -> DVec3 {
    2.0 * normal.dot(wo) * normal - wo
}

// ---------------------------------------------------------------------
// f64 reference implementation of eq. (9)–(11), written from the paper's
// formulas (not the kernel's rearrangement).

struct Reference {
    /// k_s-free Cook–Torrance value f_s of eq. (9).
    fs: f64,
    /// G_c of eq. (10) and N·H.
    g: f64,
    nh: f64,
    /// Beckmann exponent n² tan²θ_h.
    exponent: f64,
    theta_h: f64,
    nl: f64,
    nv: f64,
    vh: f64,
}

fn reference(n: f64, normal: Vec3, wo: Vec3, wi: Vec3) -> Option<Reference> {
    let normal = dv(normal).normalize();
    let (wo, wi) = (dv(wo).normalize(), dv(wi).normalize());
    let normal = if normal.dot(wo) >= 0.0 {
        normal
    } else {
        -normal
    };
    let (nv, nl) = (normal.dot(wo), normal.dot(wi));
    if !(nv > 0.0 && nl > 0.0) {
        return None;
    }
    let h = (wo + wi).normalize();
    // V·H as |wo + wi|/2: wo·h cancels as V·H → 0 and is then wrong even
    // in f64 (by ~10⁻¹⁶ / (V·H)², 12% at V·H = 3·10⁻⁸).
    let (nh, vh) = (normal.dot(h), 0.5 * (wo + wi).length());
    let sin_h = normal.cross(h).length();
    let theta_h = sin_h.atan2(nh);
    let tan2 = (sin_h / nh).powi(2);
    let exponent = n * n * tan2;
    let d = n * n / (PI64 * nh.powi(4)) * (-exponent).exp(); // (11)
    let g = (2.0 * nh * nv / vh).min(2.0 * nh * nl / vh).min(1.0); // (10)
    let fs = d * g / (4.0 * nl * nv); // (9)
    Some(Reference {
        fs,
        g,
        nh,
        exponent,
        theta_h,
        nl,
        nv,
        vh,
    })
}

/// Bound on the kernel's relative error in f_s against the exact value of
/// eq. (9)–(11) at the directions of the same f32 inputs, from the
/// kernel's operations (u = 2⁻²⁴; δ_o, δ_i, δ_n the inputs' measured
/// deviations from unit length, ≤ ~2u for f32-normalized vectors):
/// * h = (wo + wi)/|wo + wi|: rounding turns its direction by ≤ 2u; the
///   inputs' unequal lengths turn the bisector by
///   |δ_o − δ_i| tan θ_vh / 2 (θ_vh the angle between wo and h), an
///   input-conditioning effect that grows as V·H → 0. Call the sum δθ.
/// * |N × h|: absolute error ≤ δθ + 1.5u (the cross product's two rounded
///   products per component) + 5u sin θ_h (lengths of N and h);
///   N·h: absolute error ≤ sin θ_h δθ + δθ²/2 + 3u + 6u cos θ_h.
/// * the exponent e = n² |N×h|²/(N·h)² is then within the interval
///   obtained by moving sin and cos by those amounts (no linearization,
///   so it holds when the error exceeds θ_h itself), plus 4u relative
///   for its own three roundings; exp(−e) follows with relative error
///   e^{δe} − 1 + 2u (libm's expf is within 1 ulp).
/// * D's prefactor n² / (π cos⁴θ_h): 4 δcos / cos + 6u.
/// * N·L, N·V: 3u absolute rounding (0 for an axis-aligned N, where the
///   dot product is one exact product) plus the lengths (δ_n + δ_i,
///   δ_n + δ_o relative); V·H = |wo + wi|/2: 3u + (δ_o + δ_i)/2 relative. The
///   shadowing min(...) is bounded by the sum of both branches' errors.
struct Bound {
    relative: f64,
    /// The same for the glossy pdf D N·h / (4 V·H): no N·L, N·V terms.
    pdf_relative: f64,
    exponent_low: f64,
    exponent_high: f64,
}

fn error_bound(n: f64, r: &Reference, inputs: (Vec3, Vec3, Vec3)) -> Bound {
    let unit_dev = |v: Vec3| dv(v).length() - 1.0; // signed
    let (dn, d_o, d_i) = (unit_dev(inputs.0), unit_dev(inputs.1), unit_dev(inputs.2));
    let (dn_abs, do_abs, di_abs) = (dn.abs(), d_o.abs(), d_i.abs());
    let (s, c) = r.theta_h.sin_cos();
    let tan_vh = (1.0 - r.vh * r.vh).max(0.0).sqrt() / r.vh;
    let dtheta = 2.0 * U + (d_o - d_i).abs() * tan_vh / 2.0;
    let dsin = dtheta + 1.5 * U + 5.0 * U * s;
    let dcos = s * dtheta + dtheta * dtheta / 2.0 + 3.0 * U + 6.0 * U * c;
    let e_of = |s: f64, c: f64| n * n * (s * s) / (c * c);
    let exponent_high = e_of(s + dsin, (c - dcos).max(1e-300)) * (1.0 + 4.0 * U);
    let exponent_low = e_of((s - dsin).max(0.0), c + dcos) * (1.0 - 4.0 * U);
    let de = (exponent_high - r.exponent).max(r.exponent - exponent_low);
    let exp_err = de.exp_m1() + 2.0 * U;
    let prefactor = 4.0 * dcos / c + 6.0 * U;
    // A dot product with an axis-aligned normal is one exact product.
    let n32 = inputs.0;
    let axis_aligned = [n32.x, n32.y, n32.z].iter().filter(|c| **c == 0.0).count() == 2;
    let dot = if axis_aligned { 0.0 } else { 3.0 * U };
    let rel_nl = dot / r.nl + dn_abs + di_abs;
    let rel_nv = dot / r.nv + dn_abs + do_abs;
    let rel_vh = 3.0 * U + (do_abs + di_abs) / 2.0;
    let shadow = rel_nl + rel_nv + dcos / c + rel_vh + 4.0 * U;
    Bound {
        relative: exp_err + prefactor + shadow + 3.0 * U,
        pdf_relative: exp_err + prefactor + dcos / c + rel_vh + 4.0 * U,
        exponent_low,
        exponent_high,
    }
}

// ---------------------------------------------------------------------

/// f(n, wo, wi) = f(n, wi, wo), exactly: swapping the arguments leaves
/// every f32 operation of the kernel identical (wo + wi commutes exactly,
/// N·L·N·V, max(N·L, N·V) and V·H = |wo + wi|/2 are symmetric, the
/// orientation sign flip is exact), so there is no rounding to allow for.
/// (With V·H computed as wo·h this failed by up to u / (2 (V·H)²).)
#[test]
fn reciprocity() {
    let mut rng = Rng::new(1);
    let mut positive = 0;
    for i in 0..100_000 {
        let normal = rng.unit();
        let n = rng.glossiness() as f32;
        let m = if i % 2 == 0 {
            glossy(0.0, 1.0, n)
        } else {
            glossy(0.3, 0.6, n)
        };
        let (c1, c2) = (rng.cosine(), rng.cosine());
        let wo = f32v(with_cosine(&mut rng, normal, c1));
        let wi = if i % 4 < 2 {
            f32v(with_cosine(&mut rng, normal, c2))
        } else {
            // Near the mirror direction, where the glossy lobe is large.
            let r = mirror(normal, dv(wo));
            let t = 10f64.powf(-7.0 + 7.0 * rng.f64());
            f32v(direction(r, t, 2.0 * PI64 * rng.f64()))
        };
        let normal = f32v(normal);
        let a = m.eval(normal, wo, wi, Relaxation::NONE);
        let b = m.eval(normal, wi, wo, Relaxation::NONE);
        assert_eq!(a, b, "{m:?} {normal} {wo} {wi}");
        if a.x > 0.0 {
            positive += 1;
        }
    }
    assert!(positive > 50_000, "{positive}");
}

/// No NaN, no Inf, no negative value from eval, pdf or sample, for random
/// unit inputs on both sides, grazing included, n from 10⁻² to 10⁶ and
/// the extreme uniforms 0 and 1 − 2⁻²⁴. A sample's value and pdf are
/// exactly eval and pdf at its direction, its direction is unit, and
/// wherever f > 0 the pdf is > 0 too.
#[test]
fn finite_and_non_negative_everywhere() {
    let mut rng = Rng::new(2);
    let top = 1.0 - 2f32.powi(-24);
    let extremes = [0.0, top, 0.5];
    let mut positive_pairs = 0;
    for i in 0..200_000u32 {
        let n = match i % 8 {
            0 => 1e-2,
            1 => 1e6,
            2 => 1e5,
            _ => rng.glossiness() as f32,
        };
        let m = match i % 3 {
            0 => glossy(0.0, 1.0, n),
            1 => glossy(0.4, 0.5, n),
            _ => Material::glossy(Vec3::new(0.2, 0.0, 0.5), Vec3::new(0.7, 0.9, 0.0), n),
        };
        let normal = rng.unit();
        // Either side of the surface, often grazing.
        let side_o = if rng.f64() < 0.5 { 1.0 } else { -1.0 };
        let side_i = if rng.f64() < 0.8 { side_o } else { -side_o };
        let (c1, c2) = (rng.cosine(), rng.cosine());
        let wo = f32v(with_cosine(&mut rng, normal * side_o, c1));
        let wi = f32v(with_cosine(&mut rng, normal * side_i, c2));
        let normal = f32v(normal);
        let f = m.eval(normal, wo, wi, Relaxation::NONE);
        let p = m.pdf(normal, wo, wi, Relaxation::NONE);
        assert!(
            f.is_finite() && f.min_element() >= 0.0,
            "{f} {m:?} {wo} {wi}"
        );
        assert!(p.is_finite() && p >= 0.0, "{p} {m:?} {wo} {wi}");
        if f.max_element() > 0.0 {
            positive_pairs += 1;
            assert!(p > 0.0, "f = {f} > 0 but pdf = 0: {m:?} {normal} {wo} {wi}");
        }
        if side_i != side_o {
            assert_eq!(f, Vec3::ZERO);
            assert_eq!(p, 0.0);
        }
        let u = if i % 16 == 0 {
            [
                extremes[(i / 16 % 3) as usize],
                extremes[(i / 48 % 3) as usize],
                extremes[(i / 144 % 3) as usize],
            ]
        } else {
            rng.u3()
        };
        if let Some(s) = m.sample(normal, wo, u, Relaxation::NONE) {
            assert!(s.pdf.is_finite() && s.pdf > 0.0, "{s:?}");
            assert!(s.value.is_finite() && s.value.min_element() >= 0.0, "{s:?}");
            assert!((s.wi.length() - 1.0).abs() < 4e-7, "{s:?}");
            assert_eq!(s.pdf, m.pdf(normal, wo, s.wi, Relaxation::NONE));
            assert_eq!(s.value, m.eval(normal, wo, s.wi, Relaxation::NONE));
            assert!(normal.dot(s.wi) * normal.dot(wo) > 0.0, "{s:?}");
        }
    }
    // The sweep must have exercised the non-zero branch a lot.
    assert!(positive_pairs > 100_000, "{positive_pairs}");
}

/// Degenerate arguments give zeros, not NaN.
#[test]
fn degenerate_arguments() {
    let m = glossy(0.3, 0.6, 100.0);
    let z = Vec3::Z;
    let x = Vec3::X;
    for (wo, wi) in [
        (z, -z),
        (x, z),
        (z, x),
        (x, -x),
        (z, Vec3::ZERO),
        (Vec3::ZERO, z),
    ] {
        assert_eq!(m.eval(z, wo, wi, Relaxation::NONE), Vec3::ZERO, "{wo} {wi}");
        assert_eq!(m.pdf(z, wo, wi, Relaxation::NONE), 0.0, "{wo} {wi}");
    }
    let nan = Vec3::splat(f32::NAN);
    for (normal, wo, wi) in [(nan, z, z), (z, nan, z), (z, z, nan)] {
        assert_eq!(m.eval(normal, wo, wi, Relaxation::NONE), Vec3::ZERO);
        assert_eq!(m.pdf(normal, wo, wi, Relaxation::NONE), 0.0);
        let s = m.sample(normal, wo, [0.5; 3], Relaxation::NONE);
        assert!(s.is_none() || s.unwrap().value.is_finite(), "{s:?}");
    }
    // Glossiness 0 (and scale 0) is degenerate but must stay finite.
    for (n, scale) in [(0.0, 1.0), (100.0, 0.0), (1e-30, 1.0), (3e38, 10.0)] {
        let g = glossy(0.0, 1.0, n);
        let wi = Vec3::new(0.6, 0.0, 0.8);
        assert!(
            g.eval(z, z, wi, Relaxation::with_glossiness_scale(scale))
                .is_finite()
        );
        assert!(
            g.pdf(z, z, wi, Relaxation::with_glossiness_scale(scale))
                .is_finite()
        );
        for u in [[0.0, 0.0, 0.0], [0.5, 0.5, 0.5], [0.999_999_9; 3]] {
            if let Some(s) = g.sample(z, z, u, Relaxation::with_glossiness_scale(scale)) {
                assert!(
                    s.value.is_finite() && s.pdf.is_finite() && s.pdf > 0.0,
                    "{s:?}"
                );
            }
        }
    }
    // A pure emitter neither reflects nor samples.
    let e = Material::emitter(Vec3::ONE);
    assert_eq!(e.sample(z, z, [0.5; 3], Relaxation::NONE), None);
    assert_eq!(e.eval(z, z, z, Relaxation::NONE), Vec3::ZERO);
}

/// Emission is one-sided: the front face is the side the normal points to.
#[test]
fn emission_is_one_sided() {
    let e = Material::emitter(Vec3::new(1.0, 2.0, 3.0));
    let n = Vec3::new(0.0, 0.0, 2.0); // not unit: only the sign matters
    assert_eq!(
        e.emitted(n, Vec3::new(0.6, 0.0, 0.8)),
        Vec3::new(1.0, 2.0, 3.0)
    );
    assert_eq!(e.emitted(n, Vec3::new(0.6, 0.0, -0.8)), Vec3::ZERO);
    assert_eq!(e.emitted(n, Vec3::X), Vec3::ZERO);
    assert!(e.is_emissive() && !e.reflects());
}

/// Scaling: every function at (n, scale s) equals the same function at
/// (n·s, 1). The kernel multiplies n·s once in f32 in both cases, so the
/// results are bit-identical.
#[test]
fn glossiness_scale_is_a_glossiness_product() {
    let mut rng = Rng::new(3);
    for _ in 0..20_000 {
        let n = rng.glossiness() as f32;
        let s = 10f32.powf(-3.0 + 3.0 * rng.f64() as f32);
        let a = glossy(0.2, 0.7, n);
        let b = glossy(0.2, 0.7, n * s);
        let normal = f32v(rng.unit());
        let (c1, c2) = (rng.cosine(), rng.cosine());
        let wo = f32v(with_cosine(&mut rng, dv(normal), c1));
        let wi = f32v(with_cosine(&mut rng, dv(normal), c2));
        assert_eq!(
            a.eval(normal, wo, wi, Relaxation::with_glossiness_scale(s)),
            b.eval(normal, wo, wi, Relaxation::NONE)
        );
        assert_eq!(
            a.pdf(normal, wo, wi, Relaxation::with_glossiness_scale(s)),
            b.pdf(normal, wo, wi, Relaxation::NONE)
        );
        let u = rng.u3();
        assert_eq!(
            a.sample(normal, wo, u, Relaxation::with_glossiness_scale(s)),
            b.sample(normal, wo, u, Relaxation::NONE)
        );
    }
}

/// The kernel's f32 Cook–Torrance against the f64 reference of eq.
/// (9)–(11) evaluated on the same f32 inputs, at the hard cases, within
/// the per-sample first-order bound of [`error_bound`]. Where the
/// reference's exponent n² tan²θ_h is past the kernel's cut-off (80, where
/// exp(−e) < 2·10⁻³⁵ relative to the peak) the kernel must give exactly 0,
/// and it may only give 0 there.
#[test]
fn cook_torrance_matches_f64_reference_at_hard_cases() {
    let mut rng = Rng::new(4);
    let tilted = DVec3::new(0.3, -0.5, 0.8).normalize();
    let cases: [(&str, f64); 10] = [
        ("n=1e-2", 1e-2),
        ("n=1", 1.0),
        ("n=1e2", 1e2),
        ("n=1e4", 1e4),
        ("n=1e5", 1e5),
        ("n=1e6", 1e6),
        ("grazing N.L", 0.0),
        ("grazing N.V", 0.0),
        ("V.H -> 0", 0.0),
        ("random", 0.0),
    ];
    for (name, n_case) in cases {
        let mut count = 0;
        let mut stats = [(0.0f64, 0.0f64, 0.0f64, 0u32); 3];
        for i in 0..20_000 {
            let normal = if i % 2 == 0 { DVec3::Z } else { tilted };
            let (n, wo, wi) = match name {
                "grazing N.L" | "grazing N.V" => {
                    let n = [1e-2, 1.0, 10.0, 1e3, 1e6][i % 5];
                    let c = 10f64.powf(-6.0 - rng.f64());
                    let a = with_cosine(&mut rng, normal, c);
                    let cb = rng.cosine();
                    let b = with_cosine(&mut rng, normal, cb);
                    if name == "grazing N.L" {
                        (n, b, a)
                    } else {
                        (n, a, b)
                    }
                }
                "V.H -> 0" => {
                    // wo ≈ −wi, both tangent: wo + wi is tiny.
                    let n = [1e-2, 1.0, 10.0, 1e3][i % 4];
                    let (s, t) = basis(normal);
                    let phi = 2.0 * PI64 * rng.f64();
                    let tangent = s * phi.cos() + t * phi.sin();
                    // V·H from ~10⁻⁶ to ~10⁻⁴: below that the inputs'
                    // unit-length error (~u) alone turns h by ≳ u / V·H.
                    let c = 10f64.powf(-6.0 + 2.0 * rng.f64());
                    let dev = 10f64.powf(-6.0 + 2.0 * rng.f64());
                    let wo = (tangent + normal * c).normalize();
                    let wi =
                        (-tangent + normal * c + (s * phi.sin() - t * phi.cos()) * dev).normalize();
                    (n, wo, wi)
                }
                "random" => {
                    let n = rng.glossiness();
                    let c1 = rng.cosine();
                    let c2 = rng.cosine();
                    (
                        n,
                        with_cosine(&mut rng, normal, c1),
                        with_cosine(&mut rng, normal, c2),
                    )
                }
                _ => {
                    // Near the peak: the half vector at θ_h ∈ [10⁻⁷, 10⁻³] rad
                    // (log-uniform) from N, wo at angle α from h, wi its mirror.
                    let theta_h = 10f64.powf(-7.0 + 4.0 * rng.f64());
                    let h = direction(normal, theta_h, 2.0 * PI64 * rng.f64());
                    let alpha = [0.0, 0.3, 1.0, 1.4][i / 2 % 4] + 0.1 * rng.f64();
                    let wo = direction(h, alpha, 2.0 * PI64 * rng.f64());
                    let wi = 2.0 * wo.dot(h) * h - wo;
                    (n_case, wo, wi)
                }
            };
            let (normal32, wo32, wi32) = (f32v(normal), f32v(wo), f32v(wi));
            let Some(r) = reference(n, normal32, wo32, wi32) else {
                continue;
            };
            let m = glossy(0.0, 1.0, n as f32);
            let k = m.eval(normal32, wo32, wi32, Relaxation::NONE).x as f64;
            let b = error_bound(n, &r, (normal32, wo32, wi32));
            let bound = b.relative;
            if b.exponent_low > 80.0 {
                assert_eq!(k, 0.0, "{name}: past the cut-off, got {k}");
                continue;
            }
            if k == 0.0 && b.exponent_high > 80.0 {
                continue; // within the cut-off's uncertainty
            }
            let rel = (k - r.fs).abs() / r.fs;
            assert!(
                rel <= bound,
                "{name}: n={n} kernel {k} reference {} rel {rel} > bound {bound}; θh={} N.L={} N.V={} V.H={} e={} inputs {:?}",
                r.fs,
                r.theta_h,
                r.nl,
                r.nv,
                r.vh,
                r.exponent,
                (normal32.to_array(), wo32.to_array(), wi32.to_array())
            );
            count += 1;
            // Statistics over all points, over the lobe's core (e ≤ 2,
            // V·H ≥ 0.5), where the value matters most, and over the
            // points with N = +z.
            let core = r.exponent <= 2.0 && r.vh >= 0.5;
            for (k, inside) in [(0, true), (1, core), (2, i % 2 == 0)] {
                if inside {
                    stats[k].0 = stats[k].0.max(rel);
                    stats[k].1 = stats[k].1.max(bound);
                    stats[k].2 = stats[k].2.max(rel / bound);
                    stats[k].3 += 1;
                }
            }
        }
        assert!(count > 1000, "{name}: only {count} comparisons");
        for (label, (rel, bound, ratio, pts)) in ["all", "core", "N=z"].into_iter().zip(stats) {
            std::println!(
                "{name:>12} {label:>4}: {pts:>5} pts, max rel err {rel:.1e}, max bound {bound:.1e}, max err/bound {ratio:.2}"
            );
        }
    }
}

/// The test configurations of the integral tests: (material, wo's angle
/// to the normal in degrees).
fn lobe_configs() -> Vec<(Material, f64)> {
    let mut out = Vec::new();
    for deg in [0.0, 45.0, 80.0, 89.0] {
        out.push((Material::diffuse(Vec3::splat(0.7)), deg));
        for n in [1e-2, 0.5, 1.0, 5.0, 50.0, 1e3, 1e4] {
            out.push((glossy(0.0, 1.0, n), deg));
        }
        out.push((glossy(0.3, 0.6, 50.0), deg));
        out.push((glossy(0.5, 0.5, 1e3), deg));
    }
    out
}

/// A slightly tilted normal, so that no coordinate axis is special.
fn test_normal() -> DVec3 {
    DVec3::new(0.1, -0.2, 1.0).normalize()
}

fn wo_at(normal: DVec3, deg: f64) -> DVec3 {
    direction(normal, deg.to_radians(), 0.7)
}

/// `sample` draws directions with density `pdf`. Binned test in polar
/// coordinates (θ, φ) around the mirror direction, θ bins adapted to the
/// lobe width (`theta_edges`) × 8 φ sectors. Expected bin probabilities
/// are Gauss–Legendre × midpoint integrals of the kernel's `pdf` over
/// each bin; their quadrature error is estimated by the difference
/// between two resolutions (q, m) = (6, 8) and (12, 16). The sample count
/// O of a bin with expectation E = N P must satisfy
///     |O − E| ≤ 5 √(E (1 − P)) + 2 N |ΔP|,
/// 5σ rather than 4σ because ~1500 bins are tested (Bonferroni: a
/// family-wise false-alarm rate of ~10⁻³); bins with E < 20 are pooled
/// into one, and the draws that leave the hemisphere (sample = None)
/// form one more bin with P = 1 − ∫ pdf. N = 200 000 per configuration.
#[test]
fn sample_is_distributed_as_pdf() {
    let mut rng = Rng::new(5);
    let mut bins_tested = 0;
    for (m, deg) in lobe_configs() {
        if m.has_glossy_lobe() && m.glossiness < 0.5 {
            continue; // see sample_draws_beckmann_half_vectors
        }
        bins_tested += assert_sampled_as_pdf(&m, deg, Relaxation::NONE, &mut rng);
    }
    std::println!("sample_is_distributed_as_pdf: {bins_tested} bins tested");
}

/// [`sample_is_distributed_as_pdf`] for blended relaxations (docs/method.md
/// §18): the real lobe and the lobe at n·scale in the proportions 1 − w
/// and w, each drawn from its own interval of u₀. The bins are placed for
/// the real (narrower) lobe and double outward, so they resolve both.
#[test]
fn blended_lobes_are_sampled_as_their_pdf() {
    let mut rng = Rng::new(12);
    let mut bins_tested = 0;
    let materials = [
        glossy(0.1, 0.7, 1000.0),
        glossy(0.0, 1.0, 200.0),
        glossy(0.3, 0.6, 50.0),
    ];
    for m in materials {
        for relaxation in [
            Relaxation::blend(2.0 / m.glossiness, 0.1),
            Relaxation::blend(2.0 / m.glossiness, 0.5),
            Relaxation::blend(0.05, 0.9),
        ] {
            for deg in [0.0, 45.0, 80.0] {
                bins_tested += assert_sampled_as_pdf(&m, deg, relaxation, &mut rng);
            }
        }
    }
    std::println!("blended_lobes_are_sampled_as_their_pdf: {bins_tested} bins tested");
}

/// The bin of a draw at radial coordinate `x` (between `edges`, the
/// outermost ring taking everything past the last edge) and azimuth `phi`
/// in [0, 2π) of `sectors` sectors: the layout of `sphere_bins` and
/// `half_vector_bin_probabilities`.
fn bin_index(edges: &[f64], sectors: usize, x: f64, phi: f64) -> usize {
    let ring = edges.partition_point(|e| *e <= x).clamp(1, edges.len() - 1) - 1;
    let sector = ((phi / (2.0 * PI64) * sectors as f64) as usize).min(sectors - 1);
    ring * sectors + sector
}

/// 200 000 draws of `m.sample` from wo at `deg` against `m.pdf`'s bin
/// probabilities (the test of [`sample_is_distributed_as_pdf`]); returns
/// the number of bins tested on their own.
fn assert_sampled_as_pdf(m: &Material, deg: f64, relaxation: Relaxation, rng: &mut Rng) -> usize {
    let normal = test_normal();
    let n32 = f32v(normal);
    let sectors = 8;
    let draws = 200_000usize;
    let wo = wo_at(normal, deg);
    let wo32 = f32v(wo);
    let axis = mirror(normal, wo);
    let edges = theta_edges(lobe_width(m.glossiness as f64));
    let (s, t) = basis(axis);
    let pdf = |d: DVec3| m.pdf(n32, wo32, f32v(d), relaxation) as f64;
    let coarse = sphere_bins(axis, &edges, sectors, 6, 8, pdf);
    let fine = sphere_bins(axis, &edges, sectors, 12, 16, pdf);
    let mut counts = std::vec![0usize; fine.len()];
    let mut missing = 0usize;
    for _ in 0..draws {
        match m.sample(n32, wo32, rng.u3(), relaxation) {
            None => missing += 1,
            Some(smp) => {
                let w = dv(smp.wi);
                let theta = w.cross(axis).length().atan2(w.dot(axis));
                let phi = w.dot(t).atan2(w.dot(s)).rem_euclid(2.0 * PI64);
                counts[bin_index(&edges, sectors, theta, phi)] += 1;
            }
        }
    }
    let label = std::format!("{m:?} at {deg}°, {relaxation:?}");
    assert_bin_counts(&label, &counts, missing, &fine, &coarse)
}

/// The observed `counts` of `draws` against bin probabilities `fine`
/// (their quadrature error the difference from `coarse`): each bin with an
/// expectation of 20 or more within 5σ + 2N|ΔP| on its own, the others
/// pooled, and the `missing` draws (no direction) against 1 − ΣP. Returns
/// the number of bins tested on their own.
fn assert_bin_counts(
    label: &str,
    counts: &[usize],
    missing: usize,
    fine: &[f64],
    coarse: &[f64],
) -> usize {
    let draws = counts.iter().sum::<usize>() + missing;
    let mut bins_tested = 0;
    let nf = draws as f64;
    let check = |what: &str, observed: usize, p: f64, dp: f64| {
        let e = nf * p;
        let tol = 5.0 * (e * (1.0 - p)).max(0.0).sqrt() + 2.0 * nf * dp;
        assert!(
            (observed as f64 - e).abs() <= tol,
            "{label}: {what}: observed {observed}, expected {e:.1} ± {tol:.1}"
        );
    };
    let (mut pool_o, mut pool_p, mut pool_dp) = (0usize, 0.0, 0.0);
    for (b, (&p, &pc)) in fine.iter().zip(coarse).enumerate() {
        let dp = (p - pc).abs();
        if nf * p < 20.0 {
            pool_o += counts[b];
            pool_p += p;
            pool_dp += dp;
        } else {
            check(&std::format!("bin {b}"), counts[b], p, dp);
            bins_tested += 1;
        }
    }
    check("pooled small bins", pool_o, pool_p, pool_dp);
    let total: f64 = fine.iter().sum();
    let total_c: f64 = coarse.iter().sum();
    check(
        "left the hemisphere",
        missing,
        (1.0 - total).max(0.0),
        (total - total_c).abs(),
    );
    bins_tested
}

/// The sampling density integrates to ≤ 1 over the sphere, to exactly 1
/// for a diffuse material, and in general to p_d + p_g (1 − leak), where
/// leak is the probability that a Beckmann half vector reflects wo below
/// the horizon. ∫ pdf dω is computed by quadrature over wi
/// ([`hemisphere_integral`]); the leak independently in
/// half-vector space, where D(h) cos θ_h dω_h = e^{−t} dt dφ / 2π with
/// t = n² tan²θ_h and the horizon is at t*(φ) ([`leak`]). Tolerance: the
/// two quadratures' estimated errors (resolution differences) + the f32
/// evaluation error of the glossy pdf, ∫ pdf · b dω with b the pointwise
/// bound of [`error_bound`] + 10⁻⁶ for the diffuse pdf's (absolute
/// error ≤ 3u/π per steradian).
#[test]
fn pdf_integrates_to_at_most_one() {
    let normal = test_normal();
    let n32 = f32v(normal);
    for (m, deg) in lobe_configs() {
        let wo = wo_at(normal, deg);
        let wo32 = f32v(wo);
        let axis = mirror(normal, wo);
        let w = lobe_width(m.glossiness as f64);
        let pdf = |d: DVec3| m.pdf(n32, wo32, f32v(d), Relaxation::NONE) as f64;
        let (integral, err) = hemisphere_integral(normal, axis, w, 6, pdf);
        // f32 evaluation error: ∫ pdf · (pointwise relative bound).
        let (f32_err, _) = hemisphere_integral(normal, axis, w, 6, |d| {
            let wi = f32v(d);
            match reference(m.glossiness as f64, n32, wo32, wi) {
                Some(r) if m.has_glossy_lobe() => {
                    pdf(d)
                        * error_bound(m.glossiness as f64, &r, (n32, wo32, wi))
                            .pdf_relative
                            .min(1.0)
                }
                _ => 0.0,
            }
        });
        let p_glossy = m.glossy_lobe_probability() as f64;
        let (leak, leak_err) = if p_glossy > 0.0 {
            leak(normal, wo, m.glossiness as f64)
        } else {
            (0.0, 0.0)
        };
        let expected = (1.0 - p_glossy) + p_glossy * (1.0 - leak);
        let tol = err + p_glossy * leak_err + f32_err + 1e-6;
        assert!(
            integral <= 1.0 + tol,
            "{m:?} at {deg}°: ∫pdf = {integral} > 1 + {tol}"
        );
        assert!(
            (integral - expected).abs() <= tol,
            "{m:?} at {deg}°: ∫pdf = {integral}, expected {expected} (leak {leak}) ± {tol}"
        );
    }
}

/// Directional albedo a(wo) = ∫ f(wo, wi) cos θ_i dωi ≤ 1 when
/// k_d + k_s ≤ 1, for n ∈ {1, 5, 50, 500, 1000} and wo from normal to
/// grazing incidence. Two independent estimates:
/// * quadrature of the kernel's `eval` over wi ([`hemisphere_integral`],
///   error estimated by two resolutions), and
/// * importance sampling with the kernel's `sample` (mean of value·cos/pdf
///   over 40 000 draws, standard error σ̂ from the sample variance).
///
/// Checks: quadrature ≤ 1 + its error + s; MC mean − 4σ̂ ≤ 1 + s; the
/// two agree within 4σ̂ + the quadrature error + s, where s is the f32
/// evaluation error, the integral of the pointwise bounds of
/// [`error_bound`]. It matters: at normal incidence value·cos/pdf ≈ G is
/// nearly constant (σ̂ ~ 10⁻⁹), so rounding, not noise, is the error. At
/// normal
/// incidence the glossy albedo also has a 1-D closed form (see
/// [`glossy_albedo_at_normal_incidence`]) which the quadrature must
/// match.
#[test]
fn directional_albedo_at_most_one() {
    let normal = test_normal();
    let n32 = f32v(normal);
    let mut rng = Rng::new(6);
    for n in [1.0, 5.0, 50.0, 500.0, 1000.0] {
        for (kd, ks) in [(0.0, 1.0), (0.5, 0.5), (0.2, 0.8)] {
            let m = glossy(kd, ks, n as f32);
            for deg in [0.0, 30.0, 60.0, 80.0, 89.0, 89.9] {
                let wo = wo_at(normal, deg);
                let wo32 = f32v(wo);
                let value = |d: DVec3| {
                    let wi = f32v(d);
                    let cos = wi.dot(n32).max(0.0) as f64;
                    m.eval(n32, wo32, wi, Relaxation::NONE).x as f64 * cos
                };
                let (axis, w) = (mirror(normal, wo), lobe_width(n));
                let (quad, err) = hemisphere_integral(normal, axis, w, 6, value);
                // f32 evaluation error s = ∫ f cos (b_f + b_pdf) dω + 10⁻⁶: the
                // pointwise bounds of [`error_bound`] for eval and for the
                // pdf (the MC ratio value·cos/pdf carries both), plus 10⁻⁶
                // for the cosine's and the diffuse term's absolute rounding.
                let (slack, _) = hemisphere_integral(normal, axis, w, 6, |d| {
                    match reference(n, n32, wo32, f32v(d)) {
                        Some(r) => {
                            let b = error_bound(n, &r, (n32, wo32, f32v(d)));
                            value(d) * (b.relative + b.pdf_relative).min(1.0)
                        }
                        None => 0.0,
                    }
                });
                let slack = slack + 1e-6;
                let draws = 40_000;
                let (mut sum, mut sum2) = (0.0, 0.0);
                for _ in 0..draws {
                    if let Some(s) = m.sample(n32, wo32, rng.u3(), Relaxation::NONE) {
                        let x = s.value.x as f64 * s.wi.dot(n32).abs() as f64 / s.pdf as f64;
                        sum += x;
                        sum2 += x * x;
                    }
                }
                let mean = sum / draws as f64;
                let sigma =
                    ((sum2 / draws as f64 - mean * mean).max(0.0) / (draws - 1) as f64).sqrt();
                let ctx = std::format!(
                    "n={n} kd={kd} ks={ks} at {deg}°: quadrature {quad} ± {err}, MC {mean} ± {sigma}"
                );
                assert!(quad <= 1.0 + err + slack, "{ctx}");
                assert!(mean - 4.0 * sigma <= 1.0 + slack, "{ctx}");
                assert!((mean - quad).abs() <= 4.0 * sigma + err + slack, "{ctx}");
                if deg == 0.0 {
                    let exact = kd as f64 + ks as f64 * glossy_albedo_at_normal_incidence(n);
                    assert!(
                        (quad - exact).abs() <= err + 1e-5,
                        "{ctx}: closed form {exact}"
                    );
                }
            }
        }
    }
}

/// Glossy albedo of eq. (9)–(11) at normal incidence (wo = N): with
/// t = n² tan²θ_h, the reflected direction has θ_i = 2θ_h (above the
/// horizon iff t < n²), f_s cos θ_i dωi = D G cos θ_h dω_h
/// = G e^{−t} dt dφ / 2π and G = min(1, 2 cos 2θ_h)
/// = min(1, 2 (n² − t) / (n² + t)), so
///     a = (1 − e^{−n²/3}) + ∫_{n²/3}^{n²} e^{−t} 2 (n² − t)/(n² + t) dt.
/// The integrand is smooth: 64-point Gauss–Legendre is exact to f64.
fn glossy_albedo_at_normal_incidence(n: f64) -> f64 {
    let (a, b) = (n * n / 3.0, n * n);
    let b = b.min(a + 60.0); // e^{-t} is < 10⁻²⁶ beyond
    let gl = gauss_legendre(64);
    let tail: f64 = gl
        .iter()
        .map(|&(x, w)| {
            let t = 0.5 * (a + b) + 0.5 * (b - a) * x;
            0.5 * (b - a) * w * (-t).exp() * 2.0 * (n * n - t) / (n * n + t)
        })
        .sum();
    -(-a).exp_m1() + tail
}

/// The glossy lobe's sampling in half-vector space, where it is simple
/// for every n: h = normalize(wo + wi) of a sampled wi must have density
/// D(h) cos θ_h, so (t = n² tan²θ_h, φ_h) bins have probability
/// ∫_bin 1[t < t*(φ)] e^{−t} dt dφ / 2π, exact in t
/// ([`half_vector_bin_probabilities`], two φ resolutions for the error
/// ΔP); draws that leave the hemisphere are the rest.
/// Same criterion as [`sample_is_distributed_as_pdf`] (5σ + 2NΔP, bins
/// with E < 20 pooled). This covers the very rough lobes (n = 10⁻², 0.1)
/// whose wi-space density is too spiky near the horizon for the wi-space
/// bins. n stays ≤ 50 so that the f32 rounding of wi (~10⁻⁷ rad) moves t
/// by ≤ 2n²θ_h·10⁻⁷ ≪ the bin widths. Also checks, at every quadrature
/// node above the horizon, that `pdf` equals the f64 D(h) N·h / (4 V·H)
/// within [`error_bound`] (which covers D, N·h and V·H's errors).
#[test]
fn sample_draws_beckmann_half_vectors() {
    let normal = test_normal();
    let n32 = f32v(normal);
    let mut rng = Rng::new(8);
    let sectors = 8;
    let draws = 200_000usize;
    for n in [1e-2, 0.1, 0.5, 1.0, 5.0, 50.0] {
        let m = glossy(0.0, 1.0, n as f32);
        for deg in [0.0, 45.0, 80.0, 89.0] {
            let wo = wo_at(normal, deg);
            let wo32 = f32v(wo);
            let edges = t_edges(n);
            let (s, t) = basis(normal);
            let coarse = half_vector_bin_probabilities(normal, wo, n, &edges, sectors, 32);
            let fine = half_vector_bin_probabilities(normal, wo, n, &edges, sectors, 64);
            // Pointwise: pdf = D N·h / (4 V·H) on a grid over the lobe.
            let mut worst = 0.0f64;
            half_vector_bins(normal, n, &edges, 1, 4, 64, |h| {
                let wi = 2.0 * wo.dot(h) * h - wo;
                if wi.dot(normal) <= 0.0 {
                    return 0.0;
                }
                let wi32 = f32v(wi);
                if let Some(r) = reference(n, n32, wo32, wi32) {
                    let d = r.fs * 4.0 * r.nl * r.nv / r.g;
                    let expected = d * r.nh / (4.0 * r.vh);
                    let got = m.pdf(n32, wo32, wi32, Relaxation::NONE) as f64;
                    let b = error_bound(n, &r, (n32, wo32, wi32));
                    if expected > 0.0 && b.exponent_high < 80.0 {
                        let rel = (got - expected).abs() / expected;
                        assert!(rel <= b.relative, "n={n} {deg}°: pdf {got} vs {expected}");
                        worst = worst.max(rel / b.relative);
                    }
                }
                0.0
            });
            let mut counts = std::vec![0usize; fine.len()];
            let mut missing = 0usize;
            for _ in 0..draws {
                match m.sample(n32, wo32, rng.u3(), Relaxation::NONE) {
                    None => missing += 1,
                    Some(smp) => {
                        let h = (wo + dv(smp.wi).normalize()).normalize();
                        let tt = n * n * (h.cross(normal).length() / h.dot(normal)).powi(2);
                        let phi = h.dot(t).atan2(h.dot(s)).rem_euclid(2.0 * PI64);
                        counts[bin_index(&edges, sectors, tt, phi)] += 1;
                    }
                }
            }
            assert_bin_counts(
                &std::format!("n={n} at {deg}°"),
                &counts,
                missing,
                &fine,
                &coarse,
            );
            assert!(worst <= 1.0);
        }
    }
}

/// A coloured material's importance weight f·cos/pdf in any channel is at
/// most that of the grey material of its lobes' largest channels
/// ([`Material::lobe_weights`]): that grey material's diffuse draws weigh
/// k_d + k_s ≤ 1 and its glossy ones what the Beckmann lobe gives, so a
/// colour adds no weight (the generator's extend probability, the sum of
/// the same weights, then keeps each bounce's f·cos/(p·ρ) near 1 in every
/// channel: docs/method.md §16). Checked on 20 000 draws per material, wo
/// from normal to grazing incidence, at the real and a relaxed glossiness:
/// a saturated diffuse lobe under a grey glossy one, a glossy lobe that
/// peaks in another channel than the diffuse one, a gold-like coloured
/// glossy lobe over a faint blue diffuse one. With the lobe chosen by the
/// luminance the test fails: the three weighed up to 1.78, 1.41 and 2.27
/// times the grey bound (the saturated lobe in its peak channel, drawn as
/// rarely as its luminance says).
#[test]
fn coloured_lobes_weigh_no_more_than_their_grey_bound() {
    let normal = test_normal();
    let n32 = f32v(normal);
    let mut rng = Rng::new(11);
    let materials = [
        (Vec3::new(0.63, 0.065, 0.05), Vec3::splat(0.3), 50.0),
        (
            Vec3::new(0.14, 0.45, 0.091),
            Vec3::new(0.1, 0.2, 0.45),
            500.0,
        ),
        (Vec3::new(0.02, 0.03, 0.1), Vec3::new(0.9, 0.7, 0.3), 1000.0),
    ];
    for (kd, ks, n) in materials {
        let coloured = Material::glossy(kd, ks, n);
        let (d, s) = coloured.lobe_weights();
        let grey = Material::glossy(Vec3::splat(d), Vec3::splat(s), n);
        for relaxation in [Relaxation::NONE, Relaxation::with_glossiness_scale(0.05)] {
            let mut worst = 0.0f64;
            for _ in 0..20_000 {
                let cos = rng.cosine();
                let wo = with_cosine(&mut rng, normal, cos);
                let wo32 = f32v(wo);
                let Some(draw) = coloured.sample(n32, wo32, rng.u3(), relaxation) else {
                    continue;
                };
                let cos = draw.wi.dot(n32).abs();
                let bound = grey.eval(n32, wo32, draw.wi, relaxation) * cos
                    / grey.pdf(n32, wo32, draw.wi, relaxation);
                let weight = draw.value * cos / draw.pdf;
                for c in 0..3 {
                    let ratio = weight[c] as f64 / bound[c] as f64;
                    assert!(
                        ratio <= 1.0 + 1e-5,
                        "{coloured:?} at {relaxation:?}, wo {wo32}, wi {}: channel {c} \
                         weighs {} against the grey bound {}",
                        draw.wi,
                        weight[c],
                        bound[c]
                    );
                    worst = worst.max(ratio);
                }
            }
            std::println!("{kd} + {ks} at {relaxation:?}: largest weight / grey bound {worst}");
        }
    }
}
