//! The connection technique, a third independent proposal (docs/method.md
//! §13): a camera subpath and a light subpath joined by one deterministic
//! segment, as bidirectional path tracing joins them (pbrt's strategy (s, t)
//! with s ≥ 1 camera vertices and t ≥ 2 light vertices), and the density
//! `bidirectional_path_pdf` of having drawn any given path that way.
//!
//! The camera generator reaches the light by next-event estimation from
//! its last vertex, the light tracer reaches the camera from its last; a
//! path that both ends make hard (a small light seen through a glossy
//! reflection from a diffuse surface that the camera sees through another)
//! is drawn well only from both ends, meeting between two rough vertices.
//!
//! The camera walk: film position, then at each vertex (which must
//! reflect) extend with probability ρ ([`extend_probability`]) while there
//! is room for one more camera vertex and a light subpath of two, else end
//! the camera subpath there. The light walk is the light tracer's
//! ([`super::light::light_subpath`]) with the room the camera subpath
//! leaves. The two ends are then connected, the segment traced to test
//! visibility. The density of a path of n vertices sums over the n − 2
//! ways to split it (one-sample MIS over the splits, the balance
//! heuristic), each the product of the two walks' densities; the connection
//! segment itself is not sampled.

use super::light::{emission_pdf, light_subpath};
use super::{camera_ray, connect, extend_probability, trace};
use crate::material::Relaxation;
use crate::math::Ray;
use crate::path::{Path, Vertex, segment};
use crate::sampler::Sampler;
use crate::scene::{SceneQuery, area_unit, offset_point, ray_origin};
use glam::Vec3;

/// Longest path the connection technique draws: its density keeps one
/// number per split on the stack. Longer paths come from the other two
/// techniques alone (density 0 here, consistently in the walk and in
/// [`bidirectional_path_pdf`]).
pub const MAX_BIDIRECTIONAL_SEGMENTS: usize = 32;

/// Whether the camera walk, with `s` camera vertices, may extend: room
/// for one more and a light subpath of two within `max_segments`.
pub(super) fn camera_may_extend(s: usize, max_segments: usize) -> bool {
    s + 3 <= max_segments
}

/// Draws a path by the connection technique into `out` (eye first) at
/// `relaxation`, with at most `max_segments` (≤ N) segments and at least 3.
/// Returns false when the draw produced no path (a ray left the scene, a
/// vertex does not reflect, the connection is occluded); on success the
/// path's contribution is evaluated and cached.
pub fn generate_bidirectional<S, R, const N: usize>(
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
    let max_segments = max_segments.min(N).min(MAX_BIDIRECTIONAL_SEGMENTS);
    if max_segments < 3 {
        return false;
    }
    let eps = scene.ray_epsilon();
    let mut ray = camera_ray(scene, sampler);
    loop {
        let Some(v) = trace(scene, &ray) else {
            return false;
        };
        if !v.material.reflects() || out.vertices.push(v).is_err() {
            return false;
        }
        let s = out.vertices.len();
        if !(camera_may_extend(s, max_segments) && sampler.next_f32() < extend_probability(&v)) {
            break;
        }
        let Some(sample) =
            v.material
                .sample(v.normal, -ray.direction, sampler.next_3(), relaxation)
        else {
            return false;
        };
        ray = Ray::new(
            offset_point(v.position, v.normal, sample.wi, eps),
            sample.wi,
        );
    }
    let s = out.vertices.len();
    if !light_subpath(
        scene,
        sampler,
        max_segments - s,
        relaxation,
        &mut out.vertices,
    ) {
        return false;
    }
    let (Some(x), Some(y)) = (out.vertices.get(s - 1), out.vertices.last()) else {
        return false;
    };
    if connect(scene, x, y.position, y.primitive).is_none() {
        return false;
    }
    out.vertices[s..].reverse();
    out.evaluate_at(scene, relaxation) > 0.0
}

/// Area-measure density with which [`generate_bidirectional`] produces
/// exactly these vertices (eye first) at `relaxation`, summed over the
/// splits, per unit area of the scene's length unit at each vertex as f is,
/// so that it adds to the other techniques'. 0 when the technique cannot
/// produce the path (fewer than three segments, too many, a vertex that
/// does not reflect).
pub fn bidirectional_path_pdf<S: SceneQuery + ?Sized>(
    scene: &S,
    vertices: &[Vertex],
    max_segments: usize,
    relaxation: Relaxation,
) -> f64 {
    SplitDensities::of(scene, vertices, max_segments, relaxation).map_or(0.0, |d| d.total())
}

/// A path's density under the connection technique split by split:
/// `terms[s]` is the density of drawing it with a camera subpath of `s`
/// vertices (1 ≤ s ≤ n − 2; every other entry 0). Kept whole so that an
/// inversion which has chosen the technique by its total can draw the split
/// from the same terms without a second pass over the path.
pub(crate) struct SplitDensities {
    pub(super) terms: [f64; MAX_BIDIRECTIONAL_SEGMENTS],
}

impl SplitDensities {
    /// The total, [`bidirectional_path_pdf`]: 0 where it is not finite.
    pub(crate) fn total(&self) -> f64 {
        let total: f64 = self.terms.iter().sum();
        if total.is_finite() { total } else { 0.0 }
    }

    /// The terms of `vertices` at `relaxation`; `None` when the technique
    /// cannot draw the path at all.
    pub(crate) fn of<S: SceneQuery + ?Sized>(
        scene: &S,
        vertices: &[Vertex],
        max_segments: usize,
        relaxation: Relaxation,
    ) -> Option<Self> {
        let mut terms = [0.0; MAX_BIDIRECTIONAL_SEGMENTS];
        let n = vertices.len();
        let max_segments = max_segments.min(MAX_BIDIRECTIONAL_SEGMENTS);
        if n < 3 || n > max_segments || vertices[..n - 1].iter().any(|v| !v.material.reflects()) {
            return None;
        }
        let camera = scene.camera();
        let rho = |v: &Vertex| extend_probability(v) as f64;
        // light[t]: the light walk's density of y_0 … y_{t−1} (y_j =
        // vertices[n − 1 − j]), extended at y_1 … y_{t−2}, for t = 2 … n − 1.
        let mut light = [0.0; MAX_BIDIRECTIONAL_SEGMENTS];
        let y = |j: usize| &vertices[n - 1 - j];
        let (emission, mut previous) = emission_pdf(scene, y(0), y(1))?;
        light[2] = emission;
        for t in 2..n - 1 {
            let (step, origin) = extension_pdf(scene, y(t - 1), previous, y(t), relaxation)?;
            light[t + 1] = light[t] * rho(y(t - 1)) * step;
            previous = origin;
        }
        // The light walk stops at its last vertex by choice only where it
        // could have gone on: with s + t = n, that is n < max_segments.
        let light_stops = |v: &Vertex| {
            if n < max_segments { 1.0 - rho(v) } else { 1.0 }
        };
        let area = area_unit(scene) as f64;
        let (dir0, d2) = segment(camera.position, vertices[0].position)?;
        let mut prefix = camera.direction_pdf(dir0) as f64
            * vertices[0].normal.dot(dir0).abs() as f64
            / d2 as f64
            * area;
        let mut previous = camera.position;
        for s in 1..=n - 2 {
            let x = &vertices[s - 1];
            let camera_stops = if camera_may_extend(s, max_segments) {
                1.0 - rho(x)
            } else {
                1.0
            };
            terms[s] = prefix * camera_stops * light[n - s] * light_stops(&vertices[s]);
            if s < n - 2 {
                let (step, origin) = extension_pdf(scene, x, previous, &vertices[s], relaxation)?;
                prefix *= rho(x) * step;
                previous = origin;
            }
        }
        Some(Self { terms })
    }
}

/// The density of sampling `next` from `v` (its material's direction
/// density with wo toward `previous`, the last segment's origin, turned
/// into `next`'s area measure), with the new segment's origin: the walks'
/// geometry (see [`super::path_pdf`]). `None` for a degenerate segment.
fn extension_pdf<S: SceneQuery + ?Sized>(
    scene: &S,
    v: &Vertex,
    previous: Vec3,
    next: &Vertex,
    relaxation: Relaxation,
) -> Option<(f64, Vec3)> {
    let (wo, _) = segment(v.position, previous)?;
    let origin = ray_origin(v.position, v.normal, next.position, scene.ray_epsilon())?;
    let (wi, d2) = segment(origin, next.position)?;
    let pdf = v.material.pdf(v.normal, wo, wi, relaxation) as f64
        * next.normal.dot(wi).abs() as f64
        / d2 as f64
        * area_unit(scene) as f64;
    Some((pdf, origin))
}
