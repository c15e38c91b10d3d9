//! A camera walk with next-event estimation, as a path tracer takes its
//! sample, for the combined estimator's independent samples
//! (docs/method.md §15): one walk makes a path per length, and each path's
//! density sums the walk's two ways of making it, so `f / p` is the
//! balance heuristic's weighted contribution and the paths' densities can
//! be evaluated for any path (the chain's too, to weigh it against them).
//!
//! From the camera, at every vertex the walk
//!
//! * counts the vertex if it emits toward the previous one (the path that
//!   ends there);
//! * if the vertex can continue (it reflects, and the path is shorter than
//!   the longest), connects it to a point drawn on the emitters (the path
//!   one segment longer that ends there), and
//! * extends with the vertex's extend probability ρ (the generator's,
//!   [`super::extend_probability`]: it depends on the vertex alone, so the
//!   density stays a function of the path), sampling the material.
//!
//! A path x̄ of k ≥ 2 segments is then made by extension to its last vertex
//! or by the connection at its second-to-last, and
//!
//! ```text
//! p(x̄) = p_camera(x₀) · Π_{i<k−2} ρ_i p_i(x_{i+1}) · (ρ_{k−2} p_{k−2}(x_{k−1}) + p_emitter(x_{k−1}))
//! ```
//!
//! (area measure, per unit area of the scene's length unit, every segment
//! from its vertex's offset origin as the generator's density measures it).
//! Unlike a path tracer's throughput-driven Russian roulette, ρ does not
//! depend on the path before the vertex, which is what lets `p` be
//! evaluated from the vertices alone.

use super::{Walk, camera_ray, can_continue, connect, emits, extend_probability, trace, walk_pdf};
use crate::material::Relaxation;
use crate::math::Ray;
use crate::path::{Path, Vertex};
use crate::sampler::Sampler;
use crate::scene::{SceneQuery, offset_point};

/// One next-event walk at `relaxation`, with paths of at most
/// `max_segments` (≤ N) segments: `emit(path, p)` gets every path it makes
/// that carries light, evaluated at `relaxation` (its f, f* and film
/// position cached), with its density [`next_event_pdf`] (> 0). `path` is
/// the walk's scratch; it holds the walk's last prefix afterwards.
pub fn walk_next_event<S, R, E, const N: usize>(
    scene: &S,
    sampler: &mut R,
    max_segments: usize,
    relaxation: Relaxation,
    path: &mut Path<N>,
    mut emit: E,
) where
    S: SceneQuery + ?Sized,
    R: Sampler,
    E: FnMut(&Path<N>, f64),
{
    path.clear();
    let max_segments = max_segments.min(N);
    let eps = scene.ray_epsilon();
    let mut ray = camera_ray(scene, sampler);
    loop {
        let Some(v) = trace(scene, &ray) else {
            return;
        };
        if path.vertices.push(v).is_err() {
            return;
        }
        let segments = path.vertices.len();
        let wo = -ray.direction;
        if emits(&v, wo) {
            emit_evaluated(scene, max_segments, relaxation, path, &mut emit);
        }
        if !can_continue(&v, segments, max_segments) {
            return;
        }
        // The same three numbers for the emitter point whether or not it
        // lands: the walk's numbers per vertex stay in a fixed layout.
        if let Some(light) = scene.sample_emitter(sampler.next_3())
            && let Some(light_v) = connect(scene, &v, light.position, light.primitive)
            && path.vertices.push(light_v).is_ok()
        {
            emit_evaluated(scene, max_segments, relaxation, path, &mut emit);
            path.vertices.pop();
        }
        if sampler.next_f32() >= extend_probability(&v) {
            return;
        }
        let Some(s) = v
            .material
            .sample(v.normal, wo, sampler.next_3(), relaxation)
        else {
            return;
        };
        ray = Ray::new(offset_point(v.position, v.normal, s.wi, eps), s.wi);
    }
}

/// Evaluates the walk's current path and hands it on when it carries light
/// and the walk's density of it is positive and finite.
fn emit_evaluated<S, E, const N: usize>(
    scene: &S,
    max_segments: usize,
    relaxation: Relaxation,
    path: &mut Path<N>,
    emit: &mut E,
) where
    S: SceneQuery + ?Sized,
    E: FnMut(&Path<N>, f64),
{
    let f = path.evaluate_at(scene, relaxation);
    if !(f > 0.0 && f.is_finite()) {
        return;
    }
    let pdf = next_event_pdf(scene, &path.vertices, max_segments, relaxation);
    if pdf > 0.0 && pdf.is_finite() {
        emit(path, pdf);
    }
}

/// Area-measure density with which [`walk_next_event`] makes exactly these
/// vertices at `relaxation`, both of its techniques for the last vertex
/// summed (see the module documentation); 0 when it cannot make them.
pub fn next_event_pdf<S: SceneQuery + ?Sized>(
    scene: &S,
    vertices: &[Vertex],
    max_segments: usize,
    relaxation: Relaxation,
) -> f64 {
    walk_pdf(scene, vertices, max_segments, relaxation, Walk::NextEvent)
}
