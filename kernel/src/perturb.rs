//! The chain perturbation (small step) of path-space MLT, docs/method.md §6
//! proposal 2.
//!
//! A start vertex s and an end vertex e on the eye side are chosen by a rule
//! that depends only on the path length (so the reverse move picks the same
//! pair with the same probability). The outgoing direction at s is rotated
//! by a random angle with a radially symmetric density ([`sizes`]: the
//! level's one angle, or one sized by the vertex's own lobes), and traced
//! to a new vertex; at every following vertex up to e the
//! old outgoing direction is carried over by the rotation that maps the old
//! mirror direction onto the new one, perturbed the same way, and traced.
//! Finally the new vertex e reconnects to the unchanged rest of the path, or,
//! when e is the light vertex, the traced ray must have hit an emitter (f
//! is 0 otherwise).
//!
//! Vertex index −1 is the camera: perturbing there moves the film position,
//! and a film position outside the image gets W_e = 0, so f = 0.
//!
//! [`ChainRule::Reconnect`] chooses (s, e) from the path's materials
//! instead: e is the first diffuse vertex after s (before the light
//! vertex), so that the move re-traces s's glossy successors and then
//! reconnects where the BRDF does not depend on the directions, as Veach's
//! lens and caustic perturbations do (docs/method.md §21). The new path
//! must have its first diffuse vertex after s at e too, so that the
//! reverse move chooses the same pair; the number of choices of s depends
//! only on the vertices the move keeps, so it is the same both ways and
//! the transition ratio is the uniform rule's.
//!
//! [`ChainRule::Caustic`] walks the other way, as Veach's caustic
//! perturbation does: s is the light vertex, e the last diffuse vertex
//! before it; the emitted direction is turned and traced toward the
//! camera, through the glossy vertices (turned as above, mirrors carried
//! over) to a new vertex e, which reconnects to vertex e − 1 (or the
//! camera). A light's path through mirrors to a diffuse surface stays a
//! path through the same mirrors, where a move from the eye side would
//! have to land on the light's image in them (docs/method.md §22). Every
//! step below is written once for both walks ([`retraced`]).
//!
//! Because the direction densities are radially symmetric and rotations keep
//! angles, the forward and reverse moves turn each direction by the same
//! angle, and T(x'→x)/T(x→x') is the product over traced vertices of the
//! solid-angle to area factors, old over new, times, where per-vertex sizes
//! give the old and new vertex different densities, the ratio of the two
//! densities at that angle ([`PerturbationProposal::reverse_over_forward`]).
//! [`transition_density`] computes either density in full from the two paths
//! alone — the reverse move's own code path — for the detailed-balance tests.

mod sizes;

pub use sizes::{Band, LobeSizes, PerturbationSizes, Radial};

use crate::material::{Material, Relaxation};
use crate::math::Ray;
use crate::path::{Path, Vertex, segment};
use crate::sampler::Sampler;
use crate::scene::{SceneQuery, offset_point};
use core::f32::consts::PI;
use glam::Vec3;

/// The (s, e) pair chosen for a path of `n` segments: s uniform in
/// {−1, …, n−2}, then e uniform in {s+1, …, n−1}. Indices are into
/// `vertices`, −1 the camera.
pub fn choose_chain(n: usize, u1: f32, u2: f32) -> Option<(isize, isize)> {
    if n == 0 {
        return None;
    }
    let s = ((u1 * n as f32) as usize).min(n - 1) as isize - 1;
    let choices = (n as isize - 1 - s) as usize;
    let e = s + 1 + ((u2 * choices as f32) as usize).min(choices - 1) as isize;
    Some((s, e))
}

/// Which (s, e) a perturbation re-traces.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ChainRule {
    /// [`choose_chain`]: from the path length alone.
    #[default]
    Uniform,
    /// [`choose_reconnecting_chain`]: up to the first diffuse vertex after
    /// s, reconnected there.
    Reconnect,
    /// [`choose_caustic_chain`]: from the light vertex back to the last
    /// diffuse vertex, reconnected to the vertex before it.
    Caustic,
}

impl ChainRule {
    /// The index step of the walk: +1 from the eye toward the light, −1
    /// from the light toward the eye.
    pub fn step(self) -> isize {
        match self {
            ChainRule::Caustic => -1,
            ChainRule::Uniform | ChainRule::Reconnect => 1,
        }
    }

    /// The probability that this rule picks (s, e) for `path`.
    pub fn probability<const N: usize>(self, path: &Path<N>, s: isize, e: isize) -> f32 {
        match self {
            ChainRule::Uniform => chain_probability(path.vertices.len(), s, e),
            ChainRule::Reconnect => reconnecting_chain_probability(path, s, e),
            ChainRule::Caustic => caustic_chain_probability(path, s, e),
        }
    }

    /// Whether `to`, built from a path by a move over (s, e), lets the
    /// reverse move choose (s, e) too: the pair depends on the vertices the
    /// move re-traces for the rules that look at materials.
    fn keeps_pair<const N: usize>(self, to: &Path<N>, s: isize, e: isize) -> bool {
        match self {
            ChainRule::Uniform => true,
            ChainRule::Reconnect => first_reconnection_after(to, s) == Some(e),
            ChainRule::Caustic => last_reconnection(to) == Some(e as usize),
        }
    }
}

/// The traced steps of a move over (s, e) by `rule`: each vertex j a ray
/// leaves, with the vertex it lands on, (s, s + 1), …, (e − 1, e) from the
/// eye side, (s, s − 1), …, (e + 1, e) from the light.
pub fn retraced(rule: ChainRule, s: isize, e: isize) -> impl Iterator<Item = (isize, isize)> {
    let step = rule.step();
    let count = ((e - s) * step).max(0);
    (0..count).map(move |k| {
        let j = s + k * step;
        (j, j + step)
    })
}

/// The (s, e) pair of [`ChainRule::Caustic`]: the light vertex and the last
/// diffuse vertex before it. `None` when the path has none.
pub fn choose_caustic_chain<const N: usize>(path: &Path<N>) -> Option<(isize, isize)> {
    let light = path.vertices.len().checked_sub(1)?;
    Some((light as isize, last_reconnection(path)? as isize))
}

/// Probability of [`choose_caustic_chain`] picking (s, e) for `path`: 1 or 0.
pub fn caustic_chain_probability<const N: usize>(path: &Path<N>, s: isize, e: isize) -> f32 {
    let chosen = choose_caustic_chain(path) == Some((s, e));
    if chosen { 1.0 } else { 0.0 }
}

/// True for a vertex whose BRDF does not depend on the directions (a
/// reflecting material without a glossy lobe): where a reconnection keeps
/// the path's contribution smooth.
pub fn is_diffuse(m: &Material) -> bool {
    m.reflects() && !m.has_glossy_lobe()
}

/// The last diffuse vertex a path of `n` segments can reconnect at (one
/// before the light vertex at most).
fn last_reconnection<const N: usize>(path: &Path<N>) -> Option<usize> {
    let n = path.vertices.len();
    (0..n.saturating_sub(1))
        .rev()
        .find(|&j| is_diffuse(&path.vertices[j].material))
}

/// The first diffuse vertex after `s` (before the light vertex).
fn first_reconnection_after<const N: usize>(path: &Path<N>, s: isize) -> Option<isize> {
    let n = path.vertices.len() as isize;
    (s + 1..n - 1).find(|&j| is_diffuse(&path.vertices[j as usize].material))
}

/// The (s, e) pair of [`ChainRule::Reconnect`]: s uniform over the
/// vertices (−1 the camera) that have a diffuse vertex after them before
/// the light vertex, e the first of those. `None` when the path has none.
pub fn choose_reconnecting_chain<const N: usize>(path: &Path<N>, u: f32) -> Option<(isize, isize)> {
    let last = last_reconnection(path)?;
    let choices = last + 1;
    let s = ((u * choices as f32) as usize).min(choices - 1) as isize - 1;
    Some((s, first_reconnection_after(path, s)?))
}

/// Probability of [`choose_reconnecting_chain`] picking (s, e) for `path`.
pub fn reconnecting_chain_probability<const N: usize>(path: &Path<N>, s: isize, e: isize) -> f32 {
    match last_reconnection(path) {
        Some(last)
            if s >= -1 && s < last as isize && first_reconnection_after(path, s) == Some(e) =>
        {
            1.0 / (last + 1) as f32
        }
        _ => 0.0,
    }
}

/// Probability of `choose_chain` picking (s, e) for a path of n segments.
pub fn chain_probability(n: usize, s: isize, e: isize) -> f32 {
    if n == 0 || s < -1 || s >= n as isize - 1 || e <= s || e >= n as isize {
        return 0.0;
    }
    1.0 / (n as f32 * (n as isize - 1 - s) as f32)
}

/// Rotates unit `dir` by angle θ = max_angle·√u₁ about a uniform azimuth:
/// the density is radially symmetric around `dir` (≈ uniform on the cap).
pub fn perturb_direction(dir: Vec3, max_angle: f32, u1: f32, u2: f32) -> Vec3 {
    sizes::turn(dir, max_angle * libm::sqrtf(u1), 2.0 * PI * u2)
}

/// Density of [`perturb_direction`] with respect to solid angle at an angle
/// α from the unperturbed direction: θ = θ_max √u has density 2θ/θ_max² on
/// [0, θ_max], spread over the circle of circumference 2π sin θ.
pub fn direction_density(alpha: f32, max_angle: f32) -> f32 {
    if !(alpha <= max_angle) || max_angle <= 0.0 {
        return 0.0;
    }
    let ratio = if alpha < 1e-4 {
        1.0
    } else {
        alpha / libm::sinf(alpha)
    };
    ratio / (PI * max_angle * max_angle)
}

/// Angle between unit vectors, accurate for tiny angles.
pub fn angle_between(a: Vec3, b: Vec3) -> f32 {
    libm::atan2f(a.cross(b).length(), a.dot(b))
}

/// Mirror of `wo` (unit, pointing away from the surface) about `n`.
fn mirror(wo: Vec3, n: Vec3) -> Vec3 {
    2.0 * wo.dot(n) * n - wo
}

/// The rotation taking unit `from` onto unit `to`, applied to `v`:
/// v + k×v + k×(k×v)/(1 + c) with k = from × to, c = from · to, which stays
/// accurate for tiny rotations. `None` for vectors within about 8° of
/// opposite (1 + c ≤ 10⁻²): there the rounding of k is magnified by
/// 1/√(1 + c), and a move and its reverse no longer turn their directions
/// by the same angle (at 1 + c = 3·10⁻⁵, 0.0126 against 0.0099 rad in f32,
/// where f64 gives 0.0113 both ways; the `detailed_balance` fuzz target's
/// `seed-regression-opposite-mirrors`), which the closed-form T assumes. The
/// test is symmetric (c is the same both ways), so such moves have T = 0
/// in both directions.
pub fn rotate_like(from: Vec3, to: Vec3, v: Vec3) -> Option<Vec3> {
    let k = from.cross(to);
    let c = from.dot(to);
    if !(c > -1.0 + 1e-2) {
        return None;
    }
    Some((v + k.cross(v) + k.cross(k.cross(v)) / (1.0 + c)).normalize_or(v))
}

/// Position of vertex `i` of `path`, −1 being the camera.
pub fn position<S: SceneQuery + ?Sized, const N: usize>(
    scene: &S,
    path: &Path<N>,
    i: isize,
) -> Vec3 {
    if i < 0 {
        scene.camera().position
    } else {
        path.vertices[i as usize].position
    }
}

/// The material of vertex `i` (None: the camera), which sizes the move
/// that turns its outgoing direction.
pub fn material_at<const N: usize>(path: &Path<N>, i: isize) -> Option<&Material> {
    if i < 0 {
        None
    } else {
        path.vertices.get(i as usize).map(|v| &v.material)
    }
}

/// Where a ray leaving vertex `i` toward `toward` starts: the camera, or the
/// vertex moved off its surface as the tracer moves it. Directions and
/// distances of traced segments are measured from here, in the proposal and
/// in the density alike, so that the offset cannot make the two disagree.
pub fn trace_origin<S: SceneQuery + ?Sized, const N: usize>(
    scene: &S,
    path: &Path<N>,
    i: isize,
    toward: Vec3,
) -> Vec3 {
    if i < 0 {
        scene.camera().position
    } else {
        let v = &path.vertices[i as usize];
        offset_point(
            v.position,
            v.normal,
            toward - v.position,
            scene.ray_epsilon(),
        )
    }
}

/// Direction and solid-angle-to-area factor |cos θ|/d² of
/// the traced segment from vertex `i` of `path` to vertex i + 1.
pub fn traced_segment<S: SceneQuery + ?Sized, const N: usize>(
    scene: &S,
    path: &Path<N>,
    i: isize,
) -> Option<(Vec3, f64)> {
    traced_segment_to(scene, path, i, i + 1)
}

/// [`traced_segment`] from vertex `i` to vertex `to` (a vertex, not the
/// camera), either way along the path.
pub fn traced_segment_to<S: SceneQuery + ?Sized, const N: usize>(
    scene: &S,
    path: &Path<N>,
    i: isize,
    to: isize,
) -> Option<(Vec3, f64)> {
    let next = path.vertices.get(usize::try_from(to).ok()?)?;
    let (dir, d2) = segment(trace_origin(scene, path, i, next.position), next.position)?;
    Some((dir, next.normal.dot(dir).abs() as f64 / d2 as f64))
}

/// Where the base direction at vertex j comes from: the unperturbed outgoing
/// direction of `from`, carried over to `to` by the rotation of mirror
/// directions (j > s), or taken as is (j = s, where both paths share the
/// vertex).
pub fn base_direction<S: SceneQuery + ?Sized, const N: usize>(
    scene: &S,
    from: &Path<N>,
    to: &Path<N>,
    s: isize,
    j: isize,
) -> Option<Vec3> {
    base_direction_along(scene, from, to, s, j, 1)
}

/// [`base_direction`] for a walk by `step` ([`ChainRule::step`]): the
/// outgoing direction points to vertex j + step, the incoming one to
/// j − step.
pub fn base_direction_along<S: SceneQuery + ?Sized, const N: usize>(
    scene: &S,
    from: &Path<N>,
    to: &Path<N>,
    s: isize,
    j: isize,
    step: isize,
) -> Option<Vec3> {
    let (old_out, _) = traced_segment_to(scene, from, j, j + step)?;
    if j == s {
        return Some(old_out);
    }
    let (old_in, _) = segment(position(scene, from, j), position(scene, from, j - step))?;
    let (new_in, _) = segment(position(scene, to, j), position(scene, to, j - step))?;
    let old_mirror = mirror(old_in, from.vertices[j as usize].normal);
    let new_mirror = mirror(new_in, to.vertices[j as usize].normal);
    rotate_like(old_mirror, new_mirror, old_out)
}

/// A built perturbation: the proposed path (evaluated) and the transition
/// ratio the acceptance needs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PerturbationProposal {
    /// First perturbed vertex (−1: the camera).
    pub s: isize,
    /// Last vertex of the perturbed chain.
    pub e: isize,
    /// T(x'→x) / T(x→x'), in f64 because products of 1/d² over many
    /// vertices leave f32's range.
    pub reverse_over_forward: f64,
}

/// Builds a chain perturbation of `current` into `out` at
/// `relaxation`, its moves sized by `sizes`, its (s, e) chosen by `rule`.
/// `None` when the proposal failed to build (a traced ray missed, the
/// rotation was undefined, the new path's diffuse vertices do not give the
/// reverse move the same pair): it has f = 0 and is rejected. On success
/// `out` is evaluated (its target may still be 0, e.g. a reconnection that
/// is occluded).
pub fn propose<S, R, const N: usize>(
    scene: &S,
    sampler: &mut R,
    current: &Path<N>,
    relaxation: Relaxation,
    sizes: &PerturbationSizes,
    rule: ChainRule,
    out: &mut Path<N>,
) -> Option<PerturbationProposal>
where
    S: SceneQuery + ?Sized,
    R: Sampler,
{
    let n = current.vertices.len();
    let (s, e) = match rule {
        ChainRule::Uniform => choose_chain(n, sampler.next_f32(), sampler.next_f32())?,
        ChainRule::Reconnect => choose_reconnecting_chain(current, sampler.next_f32())?,
        ChainRule::Caustic => choose_caustic_chain(current)?,
    };
    let step = rule.step();
    let eps = scene.ray_epsilon();
    out.clone_from(current);
    let mut ratio = 1.0f64;
    for (j, next) in retraced(rule, s, e) {
        let base = base_direction_along(scene, current, out, s, j, step)?;
        let forward = sizes.at(scene.camera(), material_at(out, j), relaxation);
        let (dir, theta) = forward.sample(base, sampler);
        if j != s {
            // Vertex j is new: the reverse move sizes its turn by the old
            // vertex j, which may be another material. Both densities are
            // taken at the angle drawn, not one recomputed from the unit
            // vectors, which f32 cannot give to better than ~10⁻⁷ rad: the
            // radial factors they share then cancel exactly.
            let reverse = sizes.at(scene.camera(), material_at(current, j), relaxation);
            if reverse != forward {
                ratio *= reverse.density(theta) / forward.density(theta);
            }
        }
        let origin = if j < 0 {
            scene.camera().position
        } else {
            let v = &out.vertices[j as usize];
            offset_point(v.position, v.normal, dir, eps)
        };
        let hit = scene.intersect(&Ray::new(origin, dir), f32::INFINITY)?;
        let new_v = Vertex::from_hit(&hit)?;
        out.vertices[next as usize] = new_v;
        let old_factor = traced_segment_to(scene, current, j, next)?.1;
        let new_factor = traced_segment_to(scene, out, j, next)?.1;
        ratio *= old_factor / new_factor;
    }
    if !rule.keeps_pair(out, s, e) {
        return None;
    }
    let rest = e + step;
    if rest < 0 {
        // A walk from the light ended at the first vertex: the camera sees
        // it or not (its film position is the evaluation's).
        let a = out.vertices[0];
        let (wo, _) = segment(a.position, scene.camera().position)?;
        if !scene.visible(
            scene.camera().position,
            offset_point(a.position, a.normal, wo, eps),
        ) {
            return None;
        }
    } else if (rest as usize) < n {
        // Reconnect the new vertex e to the unchanged rest.
        let a = out.vertices[e as usize];
        let b = out.vertices[rest as usize];
        let (wi, _) = segment(a.position, b.position)?;
        if !scene.visible(
            offset_point(a.position, a.normal, wi, eps),
            offset_point(b.position, b.normal, -wi, eps),
        ) {
            return None;
        }
    }
    if !(ratio.is_finite() && ratio > 0.0) {
        return None;
    }
    out.evaluate_at(scene, relaxation);
    Some(PerturbationProposal {
        s,
        e,
        reverse_over_forward: ratio,
    })
}

/// The full density (area measure over the re-traced vertices, times the
/// probability of the (s, e) choice) of proposing `to` from `from` by a
/// chain perturbation over (s, e). Assumes the two paths agree outside
/// s+1..=e, as perturbations leave them. Computed from the two paths alone,
/// it is the reverse move's own code path when called with them swapped.
/// `sizes`, `relaxation` and `rule` are the proposal's.
#[allow(clippy::too_many_arguments)]
pub fn transition_density<S: SceneQuery + ?Sized, const N: usize>(
    scene: &S,
    from: &Path<N>,
    to: &Path<N>,
    s: isize,
    e: isize,
    sizes: &PerturbationSizes,
    relaxation: Relaxation,
    rule: ChainRule,
) -> f64 {
    let n = from.vertices.len();
    if to.vertices.len() != n {
        return 0.0;
    }
    // The move from `from` can only make a `to` that gives the reverse
    // move the same pair.
    if !rule.keeps_pair(to, s, e) {
        return 0.0;
    }
    let mut density = rule.probability(from, s, e) as f64;
    for (j, next) in retraced(rule, s, e) {
        let Some(base) = base_direction_along(scene, from, to, s, j, rule.step()) else {
            return 0.0;
        };
        let Some((dir, area_factor)) = traced_segment_to(scene, to, j, next) else {
            return 0.0;
        };
        let radial = sizes.at(scene.camera(), material_at(to, j), relaxation);
        density *= radial.density(angle_between(base, dir)) * area_factor;
    }
    density
}
