//! Light tracing as a second independent proposal (docs/method.md §12): a
//! path drawn from the emitters toward the camera, and the density
//! `light_path_pdf` of having drawn any given path that way.
//!
//! The camera generator finds a caustic L S D E only when a diffuse
//! bounce happens to aim at the light's image in the specular vertex, which
//! for a small light is a few millimetres wide; traced from the light, the
//! same path is an emission toward the specular surface, a sample of its
//! lobe and a connection to the pinhole, each with a density of order one.
//! The two generators are mixed (one draw of either), so the density of a
//! path is the sum of both weighted by their shares and stays evaluable for
//! every path: what the large step's acceptance, b and the mixture estimator
//! need.
//!
//! The walk mirrors the camera generator's: at the emitter point it emits
//! cosine-weighted; at each surface vertex it either **connects** to the
//! camera, with probability 1 − ρ (ρ the vertex's [`extend_probability`]),
//! ending the path there, or **extends** by sampling the material toward
//! the light's side and tracing, with probability ρ; at the longest length
//! it always connects. It never connects the emitter point itself to the
//! camera: paths that see an emitter directly come from the camera generator
//! alone, which is why the mixture keeps a share of camera draws.

use super::{can_continue, extend_probability};
use crate::material::Relaxation;
use crate::math::{Frame, Ray, cosine_hemisphere, try_normalize};
use crate::path::{Path, Vertex, segment};
use crate::sampler::Sampler;
use crate::scene::{SceneQuery, area_unit, offset_point, ray_origin};
use core::f64::consts::FRAC_1_PI;

/// Draws a path by light tracing into `out` (stored eye first, as every
/// path is) at `relaxation`, with at most `max_segments` (≤ N) segments and
/// at least 2. Returns false when the draw produced no path (a ray left the
/// scene, the camera does not see the last vertex, a vertex does not
/// reflect); on success the path's contribution is evaluated and cached.
pub fn generate_light<S, R, const N: usize>(
    scene: &S,
    sampler: &mut R,
    max_segments: usize,
    relaxation: Relaxation,
    out: &mut Path<N>,
) -> bool
where
    S: SceneQuery + ?Sized,
    R: Sampler,
{
    out.clear();
    let max_segments = max_segments.min(N);
    if max_segments < 2 {
        return false;
    }
    if !light_subpath(scene, sampler, max_segments, relaxation, &mut out.vertices) {
        return false;
    }
    if !out.vertices.last().is_some_and(|v| camera_sees(scene, v)) {
        return false;
    }
    out.vertices.reverse();
    out.evaluate_at(scene, relaxation) > 0.0
}

/// The light tracer's walk, which the connection technique shares
/// ([`super::generate_bidirectional`]): pushes onto `vertices`, after those
/// already there, a point on the emitters and the vertices traced from it
/// (light order), at most `max_vertices` of them and at least 2. At each
/// traced vertex, which must reflect, it extends with probability ρ while
/// it can continue, else stops there: true when it stopped, the last vertex
/// pushed being the one to connect.
pub(super) fn light_subpath<S, R, const N: usize>(
    scene: &S,
    sampler: &mut R,
    max_vertices: usize,
    relaxation: Relaxation,
    vertices: &mut heapless::Vec<Vertex, N>,
) -> bool
where
    S: SceneQuery + ?Sized,
    R: Sampler,
{
    let start = vertices.len();
    let eps = scene.ray_epsilon();
    let Some(light) = scene.sample_emitter(sampler.next_3()) else {
        return false;
    };
    let Some(normal) = try_normalize(light.normal) else {
        return false;
    };
    let (u1, u2) = (sampler.next_f32(), sampler.next_f32());
    let w = Frame::from_normal(normal).to_world(cosine_hemisphere(u1, u2));
    let Some(w) = try_normalize(w) else {
        return false;
    };
    let origin = offset_point(light.position, normal, w, eps);
    let Some(first) = super::trace(scene, &Ray::new(origin, w)) else {
        return false;
    };
    // The emitter vertex carries the material the camera generator's
    // connection would find there (traced back from the first hit), so that
    // both generators describe the same geometric path the same way.
    let Some(emitter) = super::connect(scene, &first, light.position, light.primitive) else {
        return false;
    };
    if vertices.push(emitter).is_err() || vertices.push(first).is_err() {
        return false;
    }
    let mut previous = origin;
    loop {
        let Some(&v) = vertices.last() else {
            return false;
        };
        let count = vertices.len() - start;
        if !v.material.reflects() {
            return false;
        }
        let extend =
            can_continue(&v, count, max_vertices) && sampler.next_f32() < extend_probability(&v);
        if !extend {
            return true;
        }
        let Some((wo, _)) = segment(v.position, previous) else {
            return false;
        };
        let Some(s) = v
            .material
            .sample(v.normal, wo, sampler.next_3(), relaxation)
        else {
            return false;
        };
        let origin = offset_point(v.position, v.normal, s.wi, eps);
        let Some(next) = super::trace(scene, &Ray::new(origin, s.wi)) else {
            return false;
        };
        if vertices.push(next).is_err() {
            return false;
        }
        previous = origin;
    }
}

/// True when the ray from the pinhole toward `v` lands on `v`'s primitive
/// at `v` inside the image: the connection to the camera is unoccluded.
fn camera_sees<S: SceneQuery + ?Sized>(scene: &S, v: &Vertex) -> bool {
    let camera = scene.camera();
    let Some((dir, d2)) = segment(camera.position, v.position) else {
        return false;
    };
    if camera.film_position(dir).is_none() {
        return false;
    }
    let eps = scene.ray_epsilon();
    let dist = libm::sqrtf(d2);
    scene
        .intersect(&Ray::new(camera.position, dir), dist + 4.0 * eps)
        .is_some_and(|hit| super::lands_at(&hit, v.primitive, v.position, eps))
}

/// Area-measure density with which [`generate_light`] produces exactly
/// these vertices (eye first) at `relaxation`, per unit area of the scene's
/// [`SceneQuery::length_unit`] at each vertex as f is, so that it adds to
/// [`super::path_pdf`]'s. 0 when light tracing cannot produce the path (one
/// segment, too many, a vertex outside the image or not reflecting).
pub fn light_path_pdf<S: SceneQuery + ?Sized>(
    scene: &S,
    vertices: &[Vertex],
    max_segments: usize,
    relaxation: Relaxation,
) -> f64 {
    let n = vertices.len();
    if n < 2 || n > max_segments {
        return 0.0;
    }
    let camera = scene.camera();
    match segment(camera.position, vertices[0].position) {
        Some((dir, _)) if camera.film_position(dir).is_some() => {}
        _ => return 0.0,
    }
    let area = area_unit(scene) as f64;
    let eps = scene.ray_epsilon();
    // Light order: y_j = vertices[n - 1 - j]; y_0 is on the emitter.
    let y = |j: usize| &vertices[n - 1 - j];
    let Some((mut pdf, origin)) = emission_pdf(scene, y(0), y(1)) else {
        return 0.0;
    };
    // The same geometry as the walk: each segment from its vertex's offset
    // origin, wo toward the previous segment's origin (see `super::path_pdf`).
    let mut previous = origin;
    for j in 1..n {
        let v = y(j);
        if !v.material.reflects() {
            return 0.0;
        }
        let count = j + 1;
        let p_extend = if can_continue(v, count, max_segments) {
            extend_probability(v) as f64
        } else {
            0.0
        };
        if j + 1 == n {
            pdf *= 1.0 - p_extend;
            break;
        }
        let next = y(j + 1);
        let Some((wo, _)) = segment(v.position, previous) else {
            return 0.0;
        };
        let Some(origin) = ray_origin(v.position, v.normal, next.position, eps) else {
            return 0.0;
        };
        let Some((wi, d2)) = segment(origin, next.position) else {
            return 0.0;
        };
        pdf *= p_extend
            * v.material.pdf(v.normal, wo, wi, relaxation) as f64
            * next.normal.dot(wi).abs() as f64
            / d2 as f64
            * area;
        previous = origin;
    }
    if pdf.is_finite() { pdf } else { 0.0 }
}

/// The density of a light subpath's first segment: the point `emitter` on
/// the emitters, the cosine-weighted emission toward `first` and the
/// Jacobian to `first`'s area (per unit area of the scene's length unit),
/// with the emission's offset origin, from which the next direction's wo
/// is measured. `None` for a degenerate segment; density 0 when the
/// emitter faces away.
pub(super) fn emission_pdf<S: SceneQuery + ?Sized>(
    scene: &S,
    emitter: &Vertex,
    first: &Vertex,
) -> Option<(f64, glam::Vec3)> {
    let area = area_unit(scene) as f64;
    let eps = scene.ray_epsilon();
    let origin = ray_origin(emitter.position, emitter.normal, first.position, eps)?;
    let (w, d2) = segment(origin, first.position)?;
    let cos_emit = emitter.normal.dot(w);
    if !(cos_emit > 0.0) {
        return Some((0.0, origin));
    }
    let pdf = scene.emitter_pdf(emitter.primitive, emitter.position) as f64
        * area
        * cos_emit as f64
        * FRAC_1_PI
        * first.normal.dot(w).abs() as f64
        / d2 as f64
        * area;
    Some((pdf, origin))
}
