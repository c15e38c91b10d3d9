//! Light paths in path space (docs/method.md §3): the state of every path-space
//! Metropolis chain and of every replica.
//!
//! A path of k segments is stored eye first: `vertices[0]` is the surface the
//! camera sees, `vertices[k-1]` lies on an emitter, and the pinhole camera is
//! the implicit vertex before `vertices[0]`. Storing geometry (not random
//! numbers) is what lets a swap hand the *same* path to another level
//! (docs/method.md §6, "State").
//!
//! With the camera's importance W_e normalized over the film (see
//! [`crate::camera`]), the measurement contribution (eq. 6) of a path is
//!
//! f(x̄) = L_e · Π f_s · Π G · W_e(ω₀) · G(camera ↔ x₀),
//!
//! and ∫ f dμ over all paths is the mean over the film of the pixel values, so
//! a pixel's value is N_pixels ∫ 1_pixel f dμ.
//!
//! f is kept as its luminance f* in f64 and its colour c = f / f* in f32:
//! a near-mirror lobe contributes up to n²/π per vertex (3·10⁹ at n = 10⁵),
//! so a few glossy bounces exceed f32's 3.4·10³⁸, while every chain needs
//! only ratios of f* and the unit-luminance splat colour c. In f32 such
//! paths (f* up to 10⁹⁷ in tests/tests/hard_cases.rs's near-mirror room)
//! became f = 0 and were dropped, 0.9% of that room's b.

use crate::material::{Material, Relaxation};
use crate::math::{is_finite3, luminance, try_normalize};
use crate::scene::{Hit, SceneQuery, area_unit, offset_point, ray_origin};
use glam::{Vec2, Vec3};

/// One surface vertex: all that re-evaluating f needs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Vertex {
    /// Where the path meets the surface.
    pub position: Vec3,
    /// Unit geometric normal, front-facing as the scene reported it.
    pub normal: Vec3,
    /// The surface's material (at the real scene's glossiness; levels relax it when evaluating).
    pub material: Material,
    /// The scene's primitive id (emitter pdf look-ups).
    pub primitive: u32,
}

impl Vertex {
    /// A vertex from a hit, or `None` for a degenerate hit (zero or
    /// non-finite normal or position).
    pub fn from_hit(hit: &Hit) -> Option<Vertex> {
        let normal = try_normalize(hit.normal)?;
        is_finite3(hit.position).then_some(Vertex {
            position: hit.position,
            normal,
            material: hit.material,
            primitive: hit.primitive,
        })
    }
}

/// A light path of at most `N` segments with its cached evaluation at the
/// level that holds it.
#[derive(Clone, Debug, PartialEq)]
pub struct Path<const N: usize> {
    /// The surface vertices, eye first; the last lies on an emitter.
    pub vertices: heapless::Vec<Vertex, N>,
    /// Raster position where the first segment meets the film.
    pub film: Vec2,
    /// c(x̄) = f / f* at the holder's glossiness scale: RGB of unit
    /// luminance (zero when f is).
    pub color: Vec3,
    /// f*(x̄) = luminance of f: the chain's scalar target, in f64 (see the
    /// module documentation).
    pub target: f64,
}

impl<const N: usize> Default for Path<N> {
    fn default() -> Self {
        Path::new()
    }
}

/// f(x̄) as colour and luminance, with the film position.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Evaluation {
    /// c = f / f*, unit luminance.
    pub color: Vec3,
    /// f* = luminance of f, > 0 and finite.
    pub target: f64,
    /// Raster position where the first segment meets the film.
    pub film: Vec2,
}

impl Evaluation {
    /// f itself in f32, which overflows for very bright paths (tests and
    /// display only; chains use `color` and `target`).
    pub fn contribution(&self) -> Vec3 {
        self.color * self.target as f32
    }
}

impl<const N: usize> Path<N> {
    /// An empty path.
    pub const fn new() -> Self {
        Path {
            vertices: heapless::Vec::new(),
            film: Vec2::ZERO,
            color: Vec3::ZERO,
            target: 0.0,
        }
    }

    /// Empties the path for a generator to draw into (no vertices, f = 0).
    pub fn clear(&mut self) {
        self.vertices.clear();
        self.target = 0.0;
        self.color = Vec3::ZERO;
    }

    /// Number of segments (camera to light).
    pub fn segments(&self) -> usize {
        self.vertices.len()
    }

    /// Re-evaluates and caches f and f* at `relaxation`. Visibility is
    /// not re-tested (it does not depend on the level): use
    /// [`measurement_contribution`] with `check_visibility` for a check from
    /// scratch. Returns the new target.
    pub fn evaluate_at<S: SceneQuery + ?Sized>(
        &mut self,
        scene: &S,
        relaxation: Relaxation,
    ) -> f64 {
        match measurement_contribution(scene, &self.vertices, relaxation, false) {
            Some(e) => {
                self.color = e.color;
                self.film = e.film;
                self.target = e.target;
            }
            None => {
                self.color = Vec3::ZERO;
                self.target = 0.0;
            }
        }
        self.target
    }

    /// c(x̄) = f / f*: the RGB splat of unit luminance.
    pub fn normalized_color(&self) -> Vec3 {
        if self.target > 0.0 {
            self.color
        } else {
            Vec3::ZERO
        }
    }
}

/// Unit direction and squared distance from `a` to `b`; `None` for a
/// zero-length or non-finite segment.
pub fn segment(a: Vec3, b: Vec3) -> Option<(Vec3, f32)> {
    let d = b - a;
    let d2 = d.length_squared();
    if !(d2 > 0.0 && d2.is_finite()) {
        return None;
    }
    Some((d / libm::sqrtf(d2), d2))
}

/// f(x̄) of eq. (6) from scratch, at `relaxation`, with the film
/// position of its first segment, per unit area of the scene's
/// [`SceneQuery::length_unit`] at each vertex. `None` when f is zero or
/// undefined: the first segment leaves the film, a segment has zero length,
/// a material does not reflect between its neighbours, the last vertex does
/// not emit toward its neighbour, or (with `check_visibility`) a segment is
/// occluded.
pub fn measurement_contribution<S: SceneQuery + ?Sized>(
    scene: &S,
    vertices: &[Vertex],
    relaxation: Relaxation,
    check_visibility: bool,
) -> Option<Evaluation> {
    let camera = scene.camera();
    let first = vertices.first()?;
    let eps = scene.ray_epsilon();
    let (dir0, d2) = segment(camera.position, first.position)?;
    let film = camera.film_position(dir0)?;
    let importance = camera.importance(dir0);
    // Squared distances in the scene's length unit (see
    // `SceneQuery::length_unit`): exactly d² when the unit is 1.
    let area = area_unit(scene) as f64;
    // f = scale · rgb: the scalar factors (W_e, geometry terms) multiply the
    // f64 `scale`, the RGB factors (f_s, L_e) an f32 vector renormalized to
    // a largest channel of 1 after each, so that neither over- nor
    // underflows however many bright or dim vertices the path has.
    let mut scale =
        importance as f64 * dir0.dot(camera.forward()) as f64 * first.normal.dot(dir0).abs() as f64
            / (d2 as f64 / area);
    let mut rgb = Vec3::ONE;
    if check_visibility
        && !scene.visible(
            camera.position,
            offset_point(first.position, first.normal, -dir0, eps),
        )
    {
        return None;
    }
    // Each segment is measured from its vertex's offset origin (see
    // `offset_point`), where the kernel's rays start, and wo points to the
    // previous segment's origin: the geometry with which the path tracer and
    // the generator sample. With unoffset directions f would differ from the
    // sampled geometry by ~ε/d, more than a near-mirror lobe is wide (10⁻⁵
    // rad at n = 10⁵ against ε/d ≈ 10⁻⁴), and b came out 10% low
    // (`hard_cases::near_mirror_paths_keep_their_contribution`).
    let mut previous = camera.position;
    for (i, v) in vertices.iter().enumerate() {
        let (wo, _) = segment(v.position, previous)?;
        let Some(next) = vertices.get(i + 1) else {
            rgb = renormalized(rgb * v.material.emitted(v.normal, wo), &mut scale)?;
            break;
        };
        let origin = ray_origin(v.position, v.normal, next.position, eps)?;
        let (wi, d2) = segment(origin, next.position)?;
        rgb = renormalized(
            rgb * v.material.eval(v.normal, wo, wi, relaxation),
            &mut scale,
        )?;
        scale *=
            v.normal.dot(wi).abs() as f64 * next.normal.dot(wi).abs() as f64 / (d2 as f64 / area);
        if check_visibility {
            let b = offset_point(next.position, next.normal, -wi, eps);
            if !scene.visible(origin, b) {
                return None;
            }
        }
        previous = origin;
    }
    let lum = luminance(rgb);
    let target = scale * lum as f64;
    (lum > 0.0 && target > 0.0 && target.is_finite()).then_some(Evaluation {
        color: rgb / lum,
        target,
        film,
    })
}

/// `rgb / m` with `m` its largest channel, folding `m` into `scale`; `None`
/// when `rgb` is zero (f = 0) or not finite.
fn renormalized(rgb: Vec3, scale: &mut f64) -> Option<Vec3> {
    let m = rgb.max_element();
    if !(m > 0.0 && is_finite3(rgb)) {
        return None;
    }
    *scale *= m as f64;
    Some(rgb / m)
}
