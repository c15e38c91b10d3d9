//! The independent proposal (large step) of path-space MLT: a path-tracing
//! generator that draws a whole new path, its length included, and the
//! density `path_pdf` of having drawn any given path (docs/method.md §6,
//! proposal 1).
//!
//! The generator walks from the camera. At each vertex it makes choices
//! whose probabilities depend only on that vertex and its depth, so that the
//! density of a finished path can be recomputed from the path alone:
//!
//! * **stop** here, making this vertex the light vertex — possible when it
//!   emits toward the previous vertex; probability 1 when it cannot
//!   continue, else [`STOP_PROBABILITY`];
//! * otherwise **connect**: end the path at a point drawn on the emitters
//!   (light sampling), with probability 1 − ρ (ρ the vertex's reflectance
//!   weight, [`extend_probability`]), or **extend**: sample the material and
//!   trace to the next vertex, with probability ρ.
//!
//! A path whose last vertex could come from both connect and extend-then-stop
//! has the sum of both densities (a one-sample mixture), which is what makes
//! f/p bounded where either technique alone is poor (small lights, glossy
//! surfaces).

mod bidirectional;
mod light;
mod next_event;
mod preimage;
#[cfg(test)]
mod tests;

pub(crate) use bidirectional::SplitDensities;
pub use bidirectional::{
    MAX_BIDIRECTIONAL_SEGMENTS, bidirectional_path_pdf, generate_bidirectional,
};
pub use light::{generate_light, light_path_pdf};
pub use next_event::{next_event_pdf, walk_next_event};
pub use preimage::{bidirectional_preimage, generator_dimension, light_preimage, preimage};
pub(crate) use preimage::{bidirectional_preimage_of, within};

use crate::material::Relaxation;
use crate::math::{Ray, luminance};
use crate::path::{Path, Vertex, segment};
use crate::sampler::Sampler;
use crate::scene::{SceneQuery, area_unit, offset_point, ray_origin};
use glam::{Vec2, Vec3};

/// Probability of ending at an emitter that could also be continued from.
pub const STOP_PROBABILITY: f32 = 0.5;

/// Probability of extending (vs. connecting to a light sample) at a vertex
/// that continues: the sum of its lobes' largest channels
/// ([`Material::lobe_weights`](crate::material::Material::lobe_weights);
/// the largest channel of the albedo k_d + k_s when both lobes peak in the
/// same channel, as grey ones do), so that the path-length distribution
/// follows the energy that survives in the channel that keeps most of it.
///
/// Not the luminance: with the lobe chosen by the same weights, a vertex's
/// importance weight f·cos/(p_ω·ρ) is then at most about 1 in every
/// channel, as the path tracer's roulette on the throughput's largest
/// channel makes it (kernel/src/pt.rs). With ρ the luminance, each bounce
/// off a saturated wall multiplies a path's f*/p by its largest channel over
/// its luminance (3.4 for the Cornell red, 0.63 against 0.18), so paths that
/// bounce a few times there reach f*/p far above b (1.7·10⁴ b for one of
/// five red bounces in `paper`): a large step that lands on one holds a
/// chain for thousands of moves
/// (`extension_weights_stay_bounded_on_a_saturated_wall`,
/// kernel/src/generator/tests.rs).
pub fn extend_probability(v: &Vertex) -> f32 {
    let (diffuse, glossy) = v.material.lobe_weights();
    (diffuse + glossy).clamp(0.05, 0.95)
}

/// Probability of stopping at `v` reached with `segments` segments.
fn stop_probability(v: &Vertex, wo: Vec3, segments: usize, max_segments: usize) -> f32 {
    if !emits(v, wo) {
        0.0
    } else if can_continue(v, segments, max_segments) {
        STOP_PROBABILITY
    } else {
        1.0
    }
}

/// Whether `v` emits toward `wo`: a path may end there.
fn emits(v: &Vertex, wo: Vec3) -> bool {
    luminance(v.material.emitted(v.normal, wo)) > 0.0
}

fn can_continue(v: &Vertex, segments: usize, max_segments: usize) -> bool {
    v.material.reflects() && segments < max_segments
}

/// Draws a new path into `out` at `relaxation`, with at most
/// `max_segments` (≤ N) segments. Returns false when the draw produced no
/// path (a ray left the scene, a light sample was occluded or faced away, a
/// non-emitting vertex could not continue): such a proposal has f = 0.
/// On success the path's contribution is evaluated and cached.
pub fn generate<S, R, const N: usize>(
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
    let eps = scene.ray_epsilon();
    let mut ray = camera_ray(scene, sampler);
    loop {
        let Some(v) = trace(scene, &ray) else {
            return false;
        };
        if out.vertices.push(v).is_err() {
            return false;
        }
        let segments = out.vertices.len();
        let wo = -ray.direction;
        if sampler.next_f32() < stop_probability(&v, wo, segments, max_segments) {
            break;
        }
        if !can_continue(&v, segments, max_segments) {
            return false;
        }
        if sampler.next_f32() >= extend_probability(&v) {
            // Connect to a point on the emitters. The connection is traced,
            // not only tested for visibility: the light vertex must carry the
            // emitter's real material, or the same geometric path would get
            // another density when reached by extension.
            let Some(light) = scene.sample_emitter(sampler.next_3()) else {
                return false;
            };
            let Some(light_v) = connect(scene, &v, light.position, light.primitive) else {
                return false;
            };
            if out.vertices.push(light_v).is_err() {
                return false;
            }
            break;
        }
        let Some(s) = v
            .material
            .sample(v.normal, wo, sampler.next_3(), relaxation)
        else {
            return false;
        };
        ray = Ray::new(offset_point(v.position, v.normal, s.wi, eps), s.wi);
    }
    out.evaluate_at(scene, relaxation) > 0.0
}

/// The pinhole's ray through a film position drawn uniformly (two numbers).
fn camera_ray<S: SceneQuery + ?Sized, R: Sampler>(scene: &S, sampler: &mut R) -> Ray {
    let camera = scene.camera();
    let film = Vec2::new(
        sampler.next_f32() * camera.width() as f32,
        sampler.next_f32() * camera.height() as f32,
    );
    camera.ray(film)
}

/// The vertex `ray` first hits, `None` when it leaves the scene or the hit
/// is degenerate.
fn trace<S: SceneQuery + ?Sized>(scene: &S, ray: &Ray) -> Option<Vertex> {
    scene
        .intersect(ray, f32::INFINITY)
        .as_ref()
        .and_then(Vertex::from_hit)
}

/// The vertex at `target` on `primitive` as seen from `v`, when the ray from
/// `v` toward it first hits that primitive there (so the segment is
/// unoccluded); its position is the exact `target`.
fn connect<S: SceneQuery + ?Sized>(
    scene: &S,
    v: &Vertex,
    target: Vec3,
    primitive: u32,
) -> Option<Vertex> {
    let (wi, d2) = segment(v.position, target)?;
    let eps = scene.ray_epsilon();
    let origin = offset_point(v.position, v.normal, wi, eps);
    let dist = libm::sqrtf(d2);
    let hit = scene.intersect(&Ray::new(origin, wi), dist + 4.0 * eps)?;
    if !lands_at(&hit, primitive, target, eps) {
        return None;
    }
    Some(Vertex {
        position: target,
        ..Vertex::from_hit(&hit)?
    })
}

/// True when `hit` is on `primitive` at `target` (within 8ε): a traced
/// connection reached the point it aimed at, unoccluded.
fn lands_at(hit: &crate::scene::Hit, primitive: u32, target: Vec3, eps: f32) -> bool {
    hit.primitive == primitive && (hit.position - target).length() <= 8.0 * eps
}

/// Area-measure density with which [`generate`] produces exactly these
/// vertices at `relaxation` (product over all vertices, each per unit
/// area of the scene's [`SceneQuery::length_unit`], as f is), summing the
/// connect and extend-then-stop techniques for the last vertex. 0 when the
/// generator cannot produce the path.
pub fn path_pdf<S: SceneQuery + ?Sized>(
    scene: &S,
    vertices: &[Vertex],
    max_segments: usize,
    relaxation: Relaxation,
) -> f64 {
    walk_pdf(scene, vertices, max_segments, relaxation, Walk::Generator)
}

/// The two camera walks whose densities [`walk_pdf`] evaluates.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Walk {
    /// [`generate`]: one path per walk, each vertex choosing to stop,
    /// connect or extend.
    Generator,
    /// [`next_event::walk_next_event`]: every emitter hit counted and
    /// every vertex both connected and, with its extend probability,
    /// extended.
    NextEvent,
}

/// The area-measure density of `vertices` under `walk` (see [`path_pdf`]).
fn walk_pdf<S: SceneQuery + ?Sized>(
    scene: &S,
    vertices: &[Vertex],
    max_segments: usize,
    relaxation: Relaxation,
    walk: Walk,
) -> f64 {
    let camera = scene.camera();
    let n = vertices.len();
    if n == 0 || n > max_segments {
        return 0.0;
    }
    let Some((dir0, d2)) = segment(camera.position, vertices[0].position) else {
        return 0.0;
    };
    // Densities per unit area of the scene's length unit, as f is (see
    // `SceneQuery::length_unit`); exactly the scene-unit ones when it is 1.
    let area = area_unit(scene) as f64;
    // Uniform film position → direction density 1/(A cos³θ) → area.
    let mut pdf = camera.direction_pdf(dir0) as f64 * vertices[0].normal.dot(dir0).abs() as f64
        / d2 as f64
        * area;
    // The generator traces each segment from the offset origin of its
    // vertex (scene::offset_point) and samples the material with wo toward
    // the previous ray's origin, so that is the geometry of its density:
    // the unoffset directions differ by ~ε/d, which at a near-mirror lobe
    // (width ~1/n, 10⁻⁵ rad at n = 10⁵, against ε/d ≈ 10⁻⁴) changes the
    // density by orders of magnitude (b was 10% low in the near-mirror room,
    // `hard_cases::near_mirror_paths_keep_their_contribution`). The camera
    // ray starts at the pinhole itself.
    let eps = scene.ray_epsilon();
    let mut previous = camera.position;
    for i in 0..n {
        let v = &vertices[i];
        let segments = i + 1;
        let Some((wo, _)) = segment(v.position, previous) else {
            return 0.0;
        };
        // The next-event walk counts an emitter and goes on: no stop.
        let p_stop = match walk {
            Walk::Generator => stop_probability(v, wo, segments, max_segments),
            Walk::NextEvent => 0.0,
        };
        if i + 1 == n {
            // Reached by tracing (or this is the first vertex): it stopped.
            if i == 0 && walk == Walk::Generator {
                pdf *= p_stop as f64;
            }
            break;
        }
        if !can_continue(v, segments, max_segments) {
            return 0.0;
        }
        let next = &vertices[i + 1];
        let Some(origin) = ray_origin(v.position, v.normal, next.position, eps) else {
            return 0.0;
        };
        let Some((wi, d2)) = segment(origin, next.position) else {
            return 0.0;
        };
        let p_extend = extend_probability(v) as f64;
        let traced = v.material.pdf(v.normal, wo, wi, relaxation) as f64
            * next.normal.dot(wi).abs() as f64
            / d2 as f64
            * area
            * p_extend;
        let step = if i + 2 == n {
            let Some((wo_next, _)) = segment(next.position, origin) else {
                return 0.0;
            };
            let (hit, connect_probability) = match walk {
                Walk::Generator => (
                    traced * stop_probability(next, wo_next, segments + 1, max_segments) as f64,
                    1.0 - p_extend,
                ),
                // Every vertex that can continue is connected, and every
                // emitter the walk hits is counted.
                Walk::NextEvent => (traced, 1.0),
            };
            let connect = connect_probability
                * scene.emitter_pdf(next.primitive, next.position) as f64
                * area;
            hit + connect
        } else {
            traced
        };
        pdf *= (1.0 - p_stop as f64) * step;
        previous = origin;
    }
    // In f64 for the reason f* is (crate::path): a glossy vertex's density
    // is up to ~n² and a few of them exceed f32.
    if pdf.is_finite() { pdf } else { 0.0 }
}
