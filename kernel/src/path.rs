//! Light paths in path space (METHOD.md §3): the state of every path-space
//! Metropolis chain and of every replica.
//!
//! A path of k segments is stored eye first: `vertices[0]` is the surface the
//! camera sees, `vertices[k-1]` lies on an emitter, and the pinhole camera is
//! the implicit vertex before `vertices[0]`. Storing geometry (not random
//! numbers) is what lets a swap hand the *same* path to another level
//! (METHOD.md §6, "State").
//!
//! With the camera's importance W_e normalized over the film (see
//! [`crate::camera`]), the measurement contribution (eq. 6) of a path is
//!
//! f(x̄) = L_e · Π f_s · Π G · W_e(ω₀) · G(camera ↔ x₀),
//!
//! and ∫ f dμ over all paths is the mean over the film of the pixel values, so
//! a pixel's value is N_pixels ∫ 1_pixel f dμ.

use crate::material::Material;
use crate::math::{is_finite3, luminance, try_normalize};
use crate::scene::{Hit, SceneQuery, area_unit, offset_point};
use glam::{Vec2, Vec3};

/// One surface vertex: all that re-evaluating f needs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Vertex {
    pub position: Vec3,
    /// Unit geometric normal, front-facing as the scene reported it.
    pub normal: Vec3,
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
    pub vertices: heapless::Vec<Vertex, N>,
    /// Raster position where the first segment meets the film.
    pub film: Vec2,
    /// f(x̄) at the holder's glossiness scale, RGB.
    pub contribution: Vec3,
    /// f*(x̄) = luminance of `contribution`: the chain's scalar target.
    pub target: f32,
}

impl<const N: usize> Default for Path<N> {
    fn default() -> Self {
        Path::new()
    }
}

/// The parts of f that do not depend on glossiness (emission, importance,
/// geometry terms) and the film position: a path's evaluation at another
/// level only redoes the material products.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Evaluation {
    pub contribution: Vec3,
    pub film: Vec2,
}

impl<const N: usize> Path<N> {
    pub const fn new() -> Self {
        Path {
            vertices: heapless::Vec::new(),
            film: Vec2::ZERO,
            contribution: Vec3::ZERO,
            target: 0.0,
        }
    }

    /// Number of segments (camera to light).
    pub fn segments(&self) -> usize {
        self.vertices.len()
    }

    /// Re-evaluates and caches f and f* at `glossiness_scale`. Visibility is
    /// not re-tested (it does not depend on the level): use
    /// [`measurement_contribution`] with `check_visibility` for a check from
    /// scratch. Returns the new target.
    pub fn evaluate_at<S: SceneQuery + ?Sized>(&mut self, scene: &S, glossiness_scale: f32) -> f32 {
        match measurement_contribution(scene, &self.vertices, glossiness_scale, false) {
            Some(e) => {
                self.contribution = e.contribution;
                self.film = e.film;
                self.target = luminance(e.contribution);
            }
            None => {
                self.contribution = Vec3::ZERO;
                self.target = 0.0;
            }
        }
        self.target
    }

    /// c(x̄) = f / f*: the RGB splat of unit luminance.
    pub fn normalized_color(&self) -> Vec3 {
        if self.target > 0.0 {
            self.contribution / self.target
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

/// f(x̄) of eq. (6) from scratch, at `glossiness_scale`, with the film
/// position of its first segment, per unit area of the scene's
/// [`SceneQuery::length_unit`] at each vertex. `None` when f is zero or
/// undefined: the first segment leaves the film, a segment has zero length,
/// a material does not reflect between its neighbours, the last vertex does
/// not emit toward its neighbour, or (with `check_visibility`) a segment is
/// occluded.
pub fn measurement_contribution<S: SceneQuery + ?Sized>(
    scene: &S,
    vertices: &[Vertex],
    glossiness_scale: f32,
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
    let area = area_unit(scene);
    // W_e · G(camera ↔ x₀); cos at the pinhole is dir0 · forward.
    let mut f = Vec3::splat(
        importance * dir0.dot(camera.forward()) * first.normal.dot(dir0).abs() / (d2 / area),
    );
    if check_visibility
        && !scene.visible(
            camera.position,
            offset_point(first.position, first.normal, -dir0, eps),
        )
    {
        return None;
    }
    let mut previous = camera.position;
    for (i, v) in vertices.iter().enumerate() {
        let (wo, _) = segment(v.position, previous)?;
        let Some(next) = vertices.get(i + 1) else {
            f *= v.material.emitted(v.normal, wo);
            break;
        };
        let (wi, d2) = segment(v.position, next.position)?;
        f *= v.material.eval(v.normal, wo, wi, glossiness_scale);
        f *= v.normal.dot(wi).abs() * next.normal.dot(wi).abs() / (d2 / area);
        if check_visibility {
            let a = offset_point(v.position, v.normal, wi, eps);
            let b = offset_point(next.position, next.normal, -wi, eps);
            if !scene.visible(a, b) {
                return None;
            }
        }
        previous = v.position;
    }
    (f.max_element() > 0.0 && is_finite3(f)).then_some(Evaluation {
        contribution: f,
        film,
    })
}
