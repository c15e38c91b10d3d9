//! Invariant checks shared by the fuzz targets. Every check panics with a
//! message naming the invariant (docs/method.md §7), which libFuzzer reports as a
//! crash.

use glam::{Vec2, Vec3};
use tempera_kernel::MltConfig;
use tempera_kernel::luminance;
use tempera_kernel::path_space::State;
use tempera_kernel::path_space::is_finite3;
use tempera_kernel::path_space::independent_pdf;
use tempera_kernel::path_space::{Vertex, measurement_contribution};
use tempera_kernel::{Camera, SceneQuery};
use tempera_kernel::{NormalizationEstimate, Splat};

/// A `Splat` that checks every splat: finite, non-negative value, position
/// on the film.
pub struct CheckingSplat {
    pub width: f32,
    pub height: f32,
    pub count: u64,
    pub sum: Vec3,
}

impl CheckingSplat {
    pub fn new(camera: &Camera) -> Self {
        CheckingSplat {
            width: camera.width() as f32,
            height: camera.height() as f32,
            count: 0,
            sum: Vec3::ZERO,
        }
    }
}

impl Splat for CheckingSplat {
    fn splat(&mut self, film: Vec2, value: Vec3) {
        assert!(
            is_finite3(value) && value.min_element() >= 0.0,
            "splat value {value} is NaN, infinite or negative"
        );
        assert!(
            film.x >= 0.0 && film.x < self.width && film.y >= 0.0 && film.y < self.height,
            "splat at {film} outside the {}x{} film",
            self.width,
            self.height
        );
        self.count += 1;
        self.sum += value;
    }

    fn splat_independent(&mut self, film: Vec2, value: Vec3) {
        self.splat(film, value);
    }
}

/// An acceptance probability: in [0, 1], not NaN.
#[track_caller]
pub fn probability(what: &str, a: f32) {
    assert!(
        (0.0..=1.0).contains(&a),
        "{what}: acceptance {a} outside [0, 1]"
    );
}

/// b's running sums stay finite and non-negative.
#[track_caller]
pub fn normalization(b: &NormalizationEstimate) {
    assert!(
        b.sum.is_finite() && b.sum >= 0.0 && b.sum_sq.is_finite() && b.sum_sq >= 0.0,
        "normalization estimate {b:?} not finite and non-negative"
    );
}

/// A chain's current state at the level of `config`: f* > 0 and finite, the
/// RGB contribution finite and non-negative, and the cached f, f*, film
/// position and generator pdf equal to fresh evaluations.
///
/// Tolerance: exact (bit-for-bit). The cache is written by
/// `Path::evaluate_at` / `State::evaluate_at`, which call the same
/// deterministic functions (`measurement_contribution` without
/// visibility, `path_pdf`) on the same vertices with the same glossiness
/// scale, so any difference at all means the cache is stale (for example a
/// state moved to another level without re-evaluation).
#[track_caller]
pub fn state<S: SceneQuery + ?Sized, const N: usize>(
    what: &str,
    scene: &S,
    state: &State<N>,
    config: &MltConfig,
) {
    let path = &state.path;
    assert!(
        path.target.is_finite() && path.target > 0.0,
        "{what}: f* = {} is not > 0 and finite",
        path.target
    );
    assert!(
        is_finite3(path.color) && path.color.min_element() >= 0.0,
        "{what}: colour {} not finite and non-negative",
        path.color
    );
    // c = f / f* has unit luminance (to the rounding of one division and
    // the luminance's 3 products and 2 sums: 8u).
    let lum = luminance(path.color);
    assert!(
        (lum - 1.0).abs() <= 8.0 * f32::EPSILON / 2.0,
        "{what}: colour {} has luminance {lum}, not 1",
        path.color
    );
    let fresh = measurement_contribution(scene, &path.vertices, config.relaxation, false);
    let Some(fresh) = fresh else {
        panic!(
            "{what}: cached f* = {} but a fresh evaluation is 0 (scale {})",
            path.target,
            config.relaxation.glossiness_scale()
        );
    };
    assert_eq!(
        (fresh.color, fresh.target.to_bits()),
        (path.color, path.target.to_bits()),
        "{what}: cached f differs from a fresh evaluation at scale {}",
        config.relaxation.glossiness_scale()
    );
    assert_eq!(
        fresh.film, path.film,
        "{what}: cached film position is stale"
    );
    let pdf = independent_pdf(scene, &path.vertices, config);
    assert!(
        pdf.to_bits() == state.pdf.to_bits(),
        "{what}: cached generator pdf {} differs from a fresh one {pdf}",
        state.pdf
    );
    assert!(
        path.vertices.len() <= config.max_segments.max(1),
        "{what}: path of {} segments exceeds max_segments {}",
        path.vertices.len(),
        config.max_segments
    );
}

/// A comparable copy of a path's vertices (positions, normals, materials,
/// primitives by bits), for the multiset checks of swaps.
pub fn vertex_key(vertices: &[Vertex]) -> Vec<[u32; 17]> {
    vertices
        .iter()
        .map(|v| {
            let m = &v.material;
            let b = |x: f32| x.to_bits();
            [
                b(v.position.x),
                b(v.position.y),
                b(v.position.z),
                b(v.normal.x),
                b(v.normal.y),
                b(v.normal.z),
                b(m.diffuse.x),
                b(m.diffuse.y),
                b(m.diffuse.z),
                b(m.specular.x),
                b(m.specular.y),
                b(m.specular.z),
                b(m.glossiness),
                b(m.emission.x),
                b(m.emission.y),
                b(m.emission.z),
                v.primitive,
            ]
        })
        .collect()
}
