//! Unit tests of `camera.rs`.
use super::*;
use crate::sampler::{PcgSampler, Sampler};

/// Unit roundoff of f32.
const U: f32 = 5.960_464_5e-8;

fn cameras() -> std::vec::Vec<Camera> {
    let mut v = std::vec::Vec::new();
    for (pos, target, up) in [
        (Vec3::ZERO, Vec3::new(0.0, 0.0, -1.0), Vec3::Y),
        (Vec3::new(1.0, 2.0, 3.0), Vec3::new(-2.0, 0.5, 1.0), Vec3::Z),
        // Looking straight down, up along +y.
        (Vec3::new(0.0, 0.0, 5.0), Vec3::ZERO, Vec3::Y),
        // Far from the origin: positions round, directions must not.
        (
            Vec3::new(1e4, -3e3, 2e3),
            Vec3::new(1e4 + 1.0, -3e3 + 0.3, 2e3 - 0.2),
            Vec3::new(0.1, 0.2, 1.0),
        ),
    ] {
        for fov in [1.0, 40.0, 90.0, 170.0] {
            for (w, h) in [(1, 1), (64, 48), (1920, 1080), (3, 1000)] {
                v.push(Camera::look_at(pos, target, up, fov, w, h).unwrap());
            }
        }
    }
    v
}

/// The basis is orthonormal and right-handed, `forward` toward the
/// target, `up` on the side of the given up vector.
#[test]
fn basis_is_orthonormal() {
    for c in cameras() {
        for v in [c.forward, c.right, c.up] {
            assert!((v.length() - 1.0).abs() < 4.0 * U, "{c:?}");
        }
        assert!(c.forward.dot(c.right).abs() < 4.0 * U);
        assert!(c.forward.dot(c.up).abs() < 4.0 * U);
        assert!(c.right.dot(c.up).abs() < 4.0 * U);
        assert!(
            (c.right.cross(c.up) - (-c.forward)).length() < 8.0 * U,
            "{c:?}"
        );
    }
    let c = Camera::look_at(Vec3::ZERO, -Vec3::Z, Vec3::Y, 60.0, 4, 3).unwrap();
    assert!((c.right - Vec3::X).length() < 1e-7 && (c.up - Vec3::Y).length() < 1e-7);
    // Raster y grows downward, x to the right.
    assert!(c.ray(Vec2::new(0.0, 0.0)).direction.dot(Vec3::Y) > 0.0);
    assert!(c.ray(Vec2::new(0.0, 0.0)).direction.dot(Vec3::X) < 0.0);
}

/// film → ray → film_position is the identity within f32 rounding over
/// the whole film, edges included. Tolerance: the unit direction d is
/// stored with absolute error ≤ 2u per component and d·right, d·forward
/// add ≤ 3u each, so s = (d·right)/(d·forward) (film plane at unit
/// distance) is off by ≤ 8u / cos θ ≤ 8u √(1 + tan²x + tan²y); in raster
/// units that is multiplied by W / (2 tan x). The raster arithmetic
/// (2f/W − 1 and back) adds ≤ 8u max(W, H). So
/// |Δ| ≤ 16u √(1 + tan²x + tan²y) max(W/(2 tan x), H/(2 tan y))
///       + 8u max(W, H) + 8u   (16 = 2 × 8 for the way there and back).
#[test]
fn film_ray_film_round_trip() {
    let mut rng = PcgSampler::new(11, 0);
    for c in cameras() {
        let (w, h) = (c.width() as f32, c.height() as f32);
        let (tx, ty) = (c.tan_half_fov_x(), c.tan_half_fov_y);
        let tol =
            16.0 * U * (1.0 + tx * tx + ty * ty).sqrt() * (w / (2.0 * tx)).max(h / (2.0 * ty))
                + 8.0 * U * w.max(h)
                + 8.0 * U;
        let check = |film: Vec2| {
            let ray = c.ray(film);
            assert_eq!(ray.origin, c.position);
            assert!((ray.direction.length() - 1.0).abs() < 4.0 * U);
            let back = c.film_position(ray.direction);
            // A position on the far edge (x = W) is outside [0, W).
            if film.x >= w || film.y >= h {
                return;
            }
            // Within rounding of the film's edge the direction may fall
            // just outside it (measure zero for a sampled film position).
            let near_edge = film.x < tol || film.y < tol || w - film.x < tol || h - film.y < tol;
            let Some(back) = back else {
                assert!(near_edge, "{c:?}: {film} not on the film");
                return;
            };
            assert!(
                (back - film).abs().max_element() <= tol,
                "{c:?}: {film} -> {back}, tol {tol}"
            );
            let p = c.pixel_index(back);
            let expected = c.pixel_index(film);
            // Rounding may move a point on a pixel edge to the neighbour.
            let off_edge = |v: f32| v.fract().min(1.0 - v.fract()) > tol;
            if off_edge(film.x) && off_edge(film.y) {
                assert_eq!(p, expected, "{c:?}: {film}");
            }
        };
        for _ in 0..500 {
            check(Vec2::new(rng.next_f32() * w, rng.next_f32() * h));
        }
        for (fx, fy) in [(0.0, 0.0), (0.5, 0.5), (w * 0.5, h * 0.5)] {
            check(Vec2::new(fx, fy));
        }
    }
}

/// ∫ W_e(ω) cos θ dω = 1 over the sphere. Monte Carlo with directions
/// uniform in the cone around `forward` that contains the film
/// (half-angle α with tan α = √(tan²x + tan²y)), density
/// 1 / (2π (1 − cos α)): mean of W_e cos θ / p over 200 000 draws, within
/// 4σ̂ (σ̂ from the sample variance) + 10⁻⁵ for f32 rounding of W_e
/// (relative ≤ ~10u per evaluation, systematic).
#[test]
fn importance_integrates_to_one() {
    let mut rng = PcgSampler::new(12, 0);
    for c in cameras() {
        let ty = c.tan_half_fov_y as f64;
        let tx = c.tan_half_fov_x() as f64;
        let cos_a = 1.0 / (1.0 + tx * tx + ty * ty).sqrt();
        let pdf = 1.0 / (2.0 * core::f64::consts::PI * (1.0 - cos_a));
        let (mut sum, mut sum2) = (0.0f64, 0.0f64);
        let draws = 200_000;
        for _ in 0..draws {
            let z = 1.0 - rng.next_f32() as f64 * (1.0 - cos_a);
            let phi = 2.0 * core::f64::consts::PI * rng.next_f32() as f64;
            let r = (1.0 - z * z).max(0.0).sqrt();
            let d = c.forward * z as f32
                + (c.right * (r * phi.cos()) as f32 + c.up * (r * phi.sin()) as f32);
            let d = d.normalize();
            let x = c.importance(d) as f64 * d.dot(c.forward) as f64 / pdf;
            sum += x;
            sum2 += x * x;
            assert_eq!(c.direction_pdf(d), c.importance(d) * d.dot(c.forward));
        }
        let mean = sum / draws as f64;
        let sigma = ((sum2 / draws as f64 - mean * mean) / (draws - 1) as f64).sqrt();
        assert!(
            (mean - 1.0).abs() < 4.0 * sigma + 1e-5,
            "{c:?}: ∫W cos = {mean} ± {sigma}"
        );
    }
}

/// Directions off the film have no film position and zero importance.
#[test]
fn outside_the_film() {
    for c in cameras() {
        let behind = [
            -c.forward,
            c.right,
            -c.up,
            (-c.forward + c.right * 0.1).normalize(),
        ];
        for d in behind {
            assert_eq!(c.film_position(d), None, "{c:?} {d}");
            assert_eq!(c.importance(d), 0.0);
            assert_eq!(c.direction_pdf(d), 0.0);
        }
        // Just past each edge of the film (1% of the half-width out).
        let (tx, ty) = (c.tan_half_fov_x(), c.tan_half_fov_y);
        for (sx, sy) in [
            (1.01 * tx, 0.0),
            (-1.01 * tx, 0.0),
            (0.0, 1.01 * ty),
            (0.0, -1.01 * ty),
        ] {
            let d = (c.forward + c.right * sx + c.up * sy).normalize();
            assert_eq!(c.film_position(d), None, "{c:?} {d}");
            assert_eq!(c.importance(d), 0.0);
        }
        // Just inside.
        let d = (c.forward + c.right * (0.99 * tx) + c.up * (0.99 * ty)).normalize();
        assert!(
            c.film_position(d).is_some() && c.importance(d) > 0.0,
            "{c:?}"
        );
        let nan = Vec3::splat(f32::NAN);
        assert_eq!(c.film_position(nan), None);
        assert_eq!(c.importance(nan), 0.0);
        assert_eq!(c.film_position(Vec3::ZERO), None);
    }
}

/// W_e at the centre is 1 / A and A = 4 tan x tan y.
#[test]
fn importance_at_the_centre() {
    let c = Camera::look_at(Vec3::ZERO, Vec3::X, Vec3::Z, 90.0, 200, 100).unwrap();
    assert!((c.film_area() - 4.0 * 1.0 * 2.0).abs() < 1e-5);
    assert!((c.importance(Vec3::X) - 1.0 / 8.0).abs() < 1e-7);
    assert_eq!(c.pixel_count(), 20_000);
}

#[test]
fn look_at_rejects_degenerate_input() {
    use crate::Error::{
        CameraDirection as DegenerateDirection, CameraFieldOfView as FieldOfView,
        CameraResolution as Resolution, CameraUpParallelToView as UpParallelToView,
    };
    let (p, t, up) = (Vec3::ZERO, Vec3::new(0.0, 0.0, -1.0), Vec3::Y);
    let nan = Vec3::splat(f32::NAN);
    let inf = Vec3::new(f32::INFINITY, 0.0, 0.0);
    let cases = [
        (p, p, up, 60.0, 4, 3, DegenerateDirection),
        (t, t, up, 60.0, 4, 3, DegenerateDirection),
        (nan, t, up, 60.0, 4, 3, DegenerateDirection),
        (p, nan, up, 60.0, 4, 3, DegenerateDirection),
        (inf, t, up, 60.0, 4, 3, DegenerateDirection),
        (p, inf, up, 60.0, 4, 3, DegenerateDirection),
        (p, t, Vec3::Z, 60.0, 4, 3, UpParallelToView),
        (p, t, -Vec3::Z, 60.0, 4, 3, UpParallelToView),
        (p, t, Vec3::ZERO, 60.0, 4, 3, UpParallelToView),
        (p, t, nan, 60.0, 4, 3, UpParallelToView),
        (
            p,
            t,
            Vec3::new(0.0, 1e-9, -1.0),
            60.0,
            4,
            3,
            UpParallelToView,
        ),
        (p, t, up, 0.0, 4, 3, FieldOfView),
        (p, t, up, 180.0, 4, 3, FieldOfView),
        (p, t, up, -10.0, 4, 3, FieldOfView),
        (p, t, up, f32::NAN, 4, 3, FieldOfView),
        (p, t, up, 60.0, 0, 3, Resolution),
        (p, t, up, 60.0, 4, 0, Resolution),
    ];
    for (pos, target, up, fov, w, h, err) in cases {
        assert_eq!(
            Camera::look_at(pos, target, up, fov, w, h),
            Err(err),
            "{pos} {target} {up} {fov} {w}x{h}"
        );
    }
    // A nearly-but-not parallel up vector is fine.
    assert!(Camera::look_at(p, t, Vec3::new(0.0, 1e-3, -1.0), 60.0, 4, 3).is_ok());
    let c = Camera::look_at(p, t, up, 60.0, 4, 3).unwrap();
    assert_eq!(c.with_resolution(0, 3), Err(Resolution));
    assert_eq!(c.with_resolution(3, 0), Err(Resolution));
    let c2 = c.with_resolution(8, 2).unwrap();
    assert_eq!((c2.width(), c2.height()), (8, 2));
}

#[test]
fn pixel_index_clamps() {
    let c = Camera::look_at(Vec3::ZERO, -Vec3::Z, Vec3::Y, 60.0, 4, 3).unwrap();
    assert_eq!(c.pixel_index(Vec2::new(0.0, 0.0)), 0);
    assert_eq!(c.pixel_index(Vec2::new(3.99, 2.99)), 11);
    assert_eq!(c.pixel_index(Vec2::new(1.5, 1.5)), 5);
    assert_eq!(c.pixel_index(Vec2::new(4.0, 3.0)), 11);
    assert_eq!(c.pixel_index(Vec2::new(-1.0, -1.0)), 0);
    assert_eq!(c.pixel_index(Vec2::new(f32::NAN, 1e30)), 8);
}
