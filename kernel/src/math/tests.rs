//! Unit tests of `math.rs`.
use super::*;
use crate::sampler::{PcgSampler, Sampler};

/// Unit roundoff of f32.
const U: f32 = 5.960_464_5e-8;

fn random_unit(rng: &mut PcgSampler) -> Vec3 {
    let z = 1.0 - 2.0 * rng.next_f32();
    let phi = 2.0 * core::f32::consts::PI * rng.next_f32();
    let r = libm::sqrtf((1.0 - z * z).max(0.0));
    Vec3::new(r * libm::cosf(phi), r * libm::sinf(phi), z).normalize()
}

/// Frame::from_normal is orthonormal and right-handed (s × t = n) for
/// random normals and the special ones (poles, ±0, the seam near −z).
/// Tolerance 16u: Duff et al.'s construction has O(u) error everywhere
/// (their paper's error analysis), the constant covers the few operations.
#[test]
fn frame_is_orthonormal() {
    let mut rng = PcgSampler::new(21, 0);
    let mut normals: std::vec::Vec<Vec3> = (0..100_000).map(|_| random_unit(&mut rng)).collect();
    normals.extend([
        Vec3::Z,
        -Vec3::Z,
        Vec3::X,
        -Vec3::X,
        Vec3::Y,
        -Vec3::Y,
        Vec3::new(0.0, 0.0, -0.0),
        Vec3::new(1e-4, 0.0, -1.0).normalize(),
        Vec3::new(0.0, 1e-7, -1.0).normalize(),
        Vec3::new(1.0, 0.0, -0.0),
        Vec3::new(1.0, 0.0, 1e-30).normalize(),
    ]);
    for n in normals {
        if n.z == 0.0 && n.x == 0.0 {
            continue; // (0, 0, ±0) is not a unit vector
        }
        let f = Frame::from_normal(n);
        let tol = 16.0 * U;
        for v in [f.s, f.t] {
            assert!((v.length() - 1.0).abs() < tol, "{n} {f:?}");
            assert!(v.dot(n).abs() < tol, "{n} {f:?}");
        }
        assert!(f.s.dot(f.t).abs() < tol, "{n} {f:?}");
        assert!((f.s.cross(f.t) - n).length() < tol, "{n} {f:?}");
        let v = Vec3::new(0.3, -0.4, 0.5);
        assert!((f.to_local(f.to_world(v)) - v).length() < tol, "{n}");
        assert_eq!(f.to_world(Vec3::Z), n);
    }
}

/// Cosine-weighted hemisphere sampling: unit, upper hemisphere, and
/// E[cos θ] = ∫ cos · cos/π dω = 2/3, E[cos²θ] = 1/2, within 4σ̂.
#[test]
fn cosine_hemisphere_moments() {
    let mut rng = PcgSampler::new(22, 0);
    let draws = 200_000;
    let (mut s1, mut s2, mut s4) = (0.0f64, 0.0f64, 0.0f64);
    for _ in 0..draws {
        let d = cosine_hemisphere(rng.next_f32(), rng.next_f32());
        assert!((d.length() - 1.0).abs() < 8.0 * U && d.z >= 0.0, "{d}");
        let c = d.z as f64;
        s1 += c;
        s2 += c * c;
        s4 += c * c * c * c;
    }
    let n = draws as f64;
    let (m1, m2) = (s1 / n, s2 / n);
    let sd1 = ((m2 - m1 * m1) / n).sqrt();
    let sd2 = ((s4 / n - m2 * m2) / n).sqrt();
    assert!((m1 - 2.0 / 3.0).abs() < 4.0 * sd1, "{m1} ± {sd1}");
    assert!((m2 - 0.5).abs() < 4.0 * sd2, "{m2} ± {sd2}");
    // The extremes stay finite and on the hemisphere.
    for (a, b) in [(0.0, 0.0), (0.999_999_94, 0.999_999_94), (1.0, 0.5)] {
        let d = cosine_hemisphere(a, b);
        assert!(d.is_finite() && d.z >= 0.0, "{d}");
    }
}

#[test]
fn try_normalize_rejects_degenerate_vectors() {
    assert_eq!(try_normalize(Vec3::ZERO), None);
    assert_eq!(try_normalize(Vec3::splat(1e-20)), None);
    assert_eq!(try_normalize(Vec3::splat(f32::NAN)), None);
    assert_eq!(try_normalize(Vec3::new(f32::INFINITY, 0.0, 0.0)), None);
    assert_eq!(try_normalize(Vec3::new(3e19, 3e19, 3e19)), None); // |v|² overflows
    let v = try_normalize(Vec3::new(3.0, 0.0, 4.0)).unwrap();
    assert!((v - Vec3::new(0.6, 0.0, 0.8)).length() < 4.0 * U);
    let tiny = try_normalize(Vec3::new(1e-14, 0.0, 0.0)).unwrap();
    assert!((tiny.length() - 1.0).abs() < 4.0 * U);
}

/// The two weights of a pair of techniques sum to 1 for any positive
/// finite pdfs, from 10⁻³⁰ to 10³⁰ (whose squares over- and underflow in
/// f32), within 4u (two divisions and an addition).
#[test]
fn power_heuristic_weights_sum_to_one() {
    let mut rng = PcgSampler::new(23, 0);
    for _ in 0..100_000 {
        let a = libm::powf(10.0, 60.0 * rng.next_f32() - 30.0);
        let b = libm::powf(10.0, 60.0 * rng.next_f32() - 30.0);
        let (wa, wb) = (power_heuristic(a, b), power_heuristic(b, a));
        assert!((0.0..=1.0).contains(&wa));
        assert!((wa + wb - 1.0).abs() < 4.0 * U, "{a} {b}: {wa} + {wb}");
    }
    assert_eq!(power_heuristic(0.0, 0.0), 0.0);
    assert_eq!(power_heuristic(1.0, 0.0), 1.0);
    assert_eq!(power_heuristic(0.0, 1.0), 0.0);
    assert_eq!(power_heuristic(f32::INFINITY, 1.0), 1.0);
    assert_eq!(power_heuristic(1.0, f32::INFINITY), 0.0);
    assert_eq!(power_heuristic(f32::NAN, 1.0), 0.0);
    assert_eq!(power_heuristic(f32::INFINITY, f32::INFINITY), 0.5);
    assert_eq!(power_heuristic(1.0, f32::NAN), 0.0);
    assert_eq!(power_heuristic(-1.0, 1.0), 0.0);
    assert_eq!(power_heuristic(1.0, -1.0), 1.0);
    // Squares overflow (or underflow) but the weights are the same.
    assert!((power_heuristic(1e30, 1e30) - 0.5).abs() < 2.0 * U);
    assert!((power_heuristic(1e-30, 1e-30) - 0.5).abs() < 2.0 * U);
    assert!((power_heuristic(3e20, 1e20) - 0.9).abs() < 4.0 * U);
}

#[test]
fn unit_floats_are_in_range() {
    assert_eq!(u32_to_unit_f32(0), 0.0);
    assert!(u32_to_unit_f32(u32::MAX) < 1.0);
    assert_eq!(u32_to_unit_f32(u32::MAX), 1.0 - 2f32.powi(-24));
    assert_eq!(u32_to_unit_f32(1 << 31), 0.5);
    assert!((luminance(Vec3::ONE) - 1.0).abs() < 2.0 * U);
    assert!(is_finite3(Vec3::ONE) && !is_finite3(Vec3::new(0.0, f32::NAN, 0.0)));
    let r = Ray::new(Vec3::ONE, Vec3::X);
    assert_eq!(r.at(2.0), Vec3::new(3.0, 1.0, 1.0));
}
