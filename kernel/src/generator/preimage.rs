//! The inverse of [`super::generate`]: the random numbers that make the
//! generator draw a given path, drawn from their distribution given that
//! path. The replica method over primary sample spaces runs each level's
//! chain on these numbers and hands a path to another level by inverting
//! that level's generator (docs/method.md §9; Otsu, Kaplanyan, Hanika,
//! Dachsbacher & Hachisuka 2017).
//!
//! The generator reads its numbers in a fixed layout ([`generator_dimension`]):
//! two for the film position, then five per vertex, whether or not a vertex
//! uses them all — stop, extend (or connect), and three for the material
//! sample or, when connecting, the emitter sample. A number that decides
//! between choices (stop or go on, extend or connect, which lobe, which
//! emitter) comes back uniform within the interval that makes the path's
//! choice; where two choices make the same path (the light vertex reached
//! by extension or by connection, a direction from either lobe) one is
//! picked with probability proportional to its density, as the generator
//! would have made it. Numbers the path does not read stay free: the chain
//! draws them afresh.

use super::bidirectional::{MAX_BIDIRECTIONAL_SEGMENTS, SplitDensities, camera_may_extend};
use super::{can_continue, extend_probability, stop_probability};
use crate::material::Relaxation;
use crate::math::{Frame, try_normalize, turn_fraction, u32_to_unit_f32};
use crate::path::{Path, Vertex, segment};
use crate::sampler::{PcgSampler, Sampler};
use crate::scene::{EmitterPreimage, SceneQuery, area_unit, ray_origin};
use glam::Vec3;

/// Numbers the generator reads for paths of at most `max_segments`
/// segments, in the layout of the module documentation.
pub const fn generator_dimension(max_segments: usize) -> usize {
    2 + 5 * max_segments
}

/// 2²⁴: a stored number's value is its top 24 bits over 2²⁴
/// ([`crate::math::u32_to_unit_f32`]).
const STEPS: u32 = 1 << 24;

/// The stored number whose value is `u` to the nearest 2⁻²⁴ (a continuous
/// coordinate: film, direction, point on an emitter), its low bits random.
fn nearest(u: f32, rng: &mut PcgSampler) -> u32 {
    let j = libm::roundf(u * STEPS as f32);
    let j = if j >= 0.0 {
        (j as u32).min(STEPS - 1)
    } else {
        0
    };
    (j << 8) | (rng.next_u32() & 0xff)
}

/// A stored number uniform among those whose value lies in [lo, hi) (a
/// choice), or `None` when no 24-bit value does.
pub(crate) fn within(lo: f32, hi: f32, rng: &mut PcgSampler) -> Option<u32> {
    let first = libm::ceilf(lo.max(0.0) * STEPS as f32) as u64;
    let end = (libm::ceilf(hi.min(1.0) * STEPS as f32) as u64).min(STEPS as u64);
    if !(lo <= hi) || end <= first {
        return None;
    }
    let j = first + (((end - first) * rng.next_u32() as u64) >> 32);
    Some(((j as u32) << 8) | (rng.next_u32() & 0xff))
}

/// The three numbers with which [`SceneQuery::sample_emitter`] makes the
/// point `light` inverts (emitter choice, then the point's two), into
/// `out[..3]`.
fn emitter_numbers(light: &EmitterPreimage, rng: &mut PcgSampler, out: &mut [u32]) -> Option<()> {
    out[0] = within(light.select.0, light.select.1, rng)?;
    out[1] = nearest(light.point[0], rng);
    out[2] = nearest(light.point[1], rng);
    Some(())
}

/// The two numbers of `path`'s film position, into `out[..2]`.
fn film_numbers<S: SceneQuery + ?Sized, const N: usize>(
    scene: &S,
    path: &Path<N>,
    rng: &mut PcgSampler,
    out: &mut [u32],
) {
    let camera = scene.camera();
    out[0] = nearest(path.film.x / camera.width() as f32, rng);
    out[1] = nearest(path.film.y / camera.height() as f32, rng);
}

/// The three numbers with which `v`'s material sample turns `wo` into `wi`
/// (lobe choice, then the lobe's two), into `out[..3]`.
fn material_numbers(
    v: &Vertex,
    wo: Vec3,
    wi: Vec3,
    relaxation: Relaxation,
    rng: &mut PcgSampler,
    out: &mut [u32],
) -> Option<()> {
    let choose = rng.next_f32();
    let s = v
        .material
        .sample_preimage(v.normal, wo, wi, relaxation, choose)?;
    out[0] = within(s.lobe.0, s.lobe.1, rng)?;
    out[1] = nearest(s.u[0], rng);
    out[2] = nearest(s.u[1], rng);
    Some(())
}

/// Writes into `out` numbers with which [`super::generate`] at `relaxation`
/// (and `max_segments`) draws `path` (its vertices and film position), as
/// its distribution given the path has them. Returns how many leading
/// numbers the path determines (the rest of `out` is left as it was), or
/// `None` when the generator cannot draw the path, `out` is shorter than
/// [`generator_dimension`] of its length, or a step cannot be inverted (an
/// emitter sample on a scene without [`SceneQuery::emitter_preimage`]).
pub fn preimage<S: SceneQuery + ?Sized, const N: usize>(
    scene: &S,
    path: &Path<N>,
    max_segments: usize,
    relaxation: Relaxation,
    rng: &mut PcgSampler,
    out: &mut [u32],
) -> Option<usize> {
    let vertices = &path.vertices;
    let n = vertices.len();
    let max_segments = max_segments.min(N);
    if n == 0 || n > max_segments || out.len() < generator_dimension(n) {
        return None;
    }
    let camera = scene.camera();
    film_numbers(scene, path, rng, out);
    let eps = scene.ray_epsilon();
    let area = area_unit(scene) as f64;
    let mut previous = camera.position;
    for i in 0..n {
        let v = &vertices[i];
        let base = 2 + 5 * i;
        let (wo, _) = segment(v.position, previous)?;
        let p_stop = stop_probability(v, wo, i + 1, max_segments);
        if i + 1 == n {
            out[base] = within(0.0, p_stop, rng)?;
            return Some(base + 1);
        }
        out[base] = within(p_stop, 1.0, rng)?;
        if !can_continue(v, i + 1, max_segments) {
            return None;
        }
        let next = &vertices[i + 1];
        let origin = ray_origin(v.position, v.normal, next.position, eps)?;
        let (wi, d2) = segment(origin, next.position)?;
        let p_extend = extend_probability(v);
        if i + 2 == n {
            // The light vertex: reached by extension and a stop there, or
            // by connection, in proportion to the two densities (as
            // `path_pdf` sums them).
            let (wo_next, _) = segment(next.position, origin)?;
            let traced = v.material.pdf(v.normal, wo, wi, relaxation) as f64
                * next.normal.dot(wi).abs() as f64
                / d2 as f64
                * area
                * p_extend as f64
                * stop_probability(next, wo_next, i + 2, max_segments) as f64;
            let connect = (1.0 - p_extend as f64)
                * scene.emitter_pdf(next.primitive, next.position) as f64
                * area;
            let total = traced + connect;
            if !(total > 0.0 && total.is_finite()) {
                return None;
            }
            if (rng.next_f32() as f64) * total >= traced {
                let light = scene.emitter_preimage(next.primitive, next.position)?;
                out[base + 1] = within(p_extend, 1.0, rng)?;
                emitter_numbers(&light, rng, &mut out[base + 2..base + 5])?;
                return Some(base + 5);
            }
        }
        out[base + 1] = within(0.0, p_extend, rng)?;
        material_numbers(v, wo, wi, relaxation, rng, &mut out[base + 2..base + 5])?;
        previous = origin;
    }
    None
}

/// Writes into `out` numbers with which [`super::generate_light`] at
/// `relaxation` (and `max_segments`) draws `path`, as their distribution
/// given the path has them; returns how many leading numbers the path
/// determines, or `None` when light tracing cannot draw the path or a step
/// cannot be inverted (as [`preimage`]).
///
/// The walk reads, in order: three numbers for the emitter point, two for
/// the cosine-weighted emission, then at each vertex from the light the
/// extend-or-connect choice (only where the vertex could continue) and,
/// where it extends, three for the material sample. The path is stored eye
/// first, so the walk's vertices are read from its end.
pub fn light_preimage<S: SceneQuery + ?Sized, const N: usize>(
    scene: &S,
    path: &Path<N>,
    max_segments: usize,
    relaxation: Relaxation,
    rng: &mut PcgSampler,
    out: &mut [u32],
) -> Option<usize> {
    let vertices = &path.vertices;
    let n = vertices.len();
    let max_segments = max_segments.min(N);
    if n < 2 || n > max_segments || out.len() < generator_dimension(n) {
        return None;
    }
    light_walk_numbers(scene, vertices, max_segments, relaxation, rng, out)
}

/// The light walk's numbers ([`super::light::light_subpath`]) for the
/// light subpath `vertices` (eye first, so read from the end), walked with
/// room for `max_vertices`: three for the emitter point, two for the
/// emission, then per vertex the extend-or-connect choice where it could
/// continue and three for each material sample. Returns their count.
fn light_walk_numbers<S: SceneQuery + ?Sized>(
    scene: &S,
    vertices: &[Vertex],
    max_vertices: usize,
    relaxation: Relaxation,
    rng: &mut PcgSampler,
    out: &mut [u32],
) -> Option<usize> {
    let n = vertices.len();
    if n < 2 {
        return None;
    }
    let y = |j: usize| &vertices[n - 1 - j];
    let emitter = y(0);
    let light = scene.emitter_preimage(emitter.primitive, emitter.position)?;
    emitter_numbers(&light, rng, &mut out[..3])?;
    // The emitter sample the walk will make from these numbers: its normal
    // and its point (to 2⁻²⁴) are the geometry the emission is inverted in.
    let sample = scene.sample_emitter([
        u32_to_unit_f32(out[0]),
        u32_to_unit_f32(out[1]),
        u32_to_unit_f32(out[2]),
    ])?;
    if sample.primitive != emitter.primitive {
        return None;
    }
    let normal = try_normalize(sample.normal)?;
    let eps = scene.ray_epsilon();
    let origin = ray_origin(sample.position, normal, y(1).position, eps)?;
    let (w, _) = segment(origin, y(1).position)?;
    let local = Frame::from_normal(normal).to_local(w);
    if !(local.z > 0.0) {
        return None;
    }
    // cosine_hemisphere: r = √u₁, φ = 2πu₂.
    out[3] = nearest((local.x * local.x + local.y * local.y).min(1.0), rng);
    out[4] = nearest(turn_fraction(local.y, local.x), rng);
    let walked = walk_numbers(
        y,
        1..n,
        |j| can_continue(y(j), j + 1, max_vertices),
        origin,
        relaxation,
        eps,
        rng,
        &mut out[5..],
    )?;
    Some(5 + walked)
}

/// The numbers a walk reads at its vertices `walk(k)`, k in `range` (a
/// vertex reached from the ray origin `previous` first, the walk's last
/// vertex last), into `out` from its start: at each the extend-or-stop
/// choice where `may_extend(k)` lets the walk go on, then, where it
/// extends, three for the material sample. `None` where a vertex does not
/// reflect or the walk goes on where it could not. Returns their count.
#[allow(clippy::too_many_arguments)]
fn walk_numbers<'v>(
    walk: impl Fn(usize) -> &'v Vertex,
    range: core::ops::Range<usize>,
    may_extend: impl Fn(usize) -> bool,
    mut previous: Vec3,
    relaxation: Relaxation,
    eps: f32,
    rng: &mut PcgSampler,
    out: &mut [u32],
) -> Option<usize> {
    let mut used = 0;
    for k in range.clone() {
        let v = walk(k);
        if !v.material.reflects() {
            return None;
        }
        let last = k + 1 == range.end;
        if may_extend(k) {
            let p_extend = extend_probability(v);
            out[used] = if last {
                within(p_extend, 1.0, rng)?
            } else {
                within(0.0, p_extend, rng)?
            };
            used += 1;
        } else if !last {
            return None;
        }
        if last {
            return Some(used);
        }
        let next = walk(k + 1);
        let (wo, _) = segment(v.position, previous)?;
        let origin = ray_origin(v.position, v.normal, next.position, eps)?;
        let (wi, _) = segment(origin, next.position)?;
        material_numbers(v, wo, wi, relaxation, rng, &mut out[used..used + 3])?;
        used += 3;
        previous = origin;
    }
    None
}

/// Writes into `out` numbers with which [`super::generate_bidirectional`]
/// at `relaxation` (and `max_segments`) draws `path`, as their distribution
/// given the path has them; returns how many leading numbers the path
/// determines, or `None` when the connection technique cannot draw the path
/// or a step cannot be inverted (as [`preimage`]).
///
/// The split (how many vertices the camera subpath had) is drawn in
/// proportion to its share of the density; then the camera walk's numbers
/// (film, then per vertex the extend-or-stop choice where it could extend
/// and three for each material sample) and the light walk's.
pub fn bidirectional_preimage<S: SceneQuery + ?Sized, const N: usize>(
    scene: &S,
    path: &Path<N>,
    max_segments: usize,
    relaxation: Relaxation,
    rng: &mut PcgSampler,
    out: &mut [u32],
) -> Option<usize> {
    let splits = SplitDensities::of(scene, &path.vertices, max_segments.min(N), relaxation)?;
    bidirectional_preimage_of(scene, path, &splits, max_segments, relaxation, rng, out)
}

/// [`bidirectional_preimage`] given the path's split densities at
/// `relaxation` (the caller has them when it chose the technique by them).
pub(crate) fn bidirectional_preimage_of<S: SceneQuery + ?Sized, const N: usize>(
    scene: &S,
    path: &Path<N>,
    splits: &SplitDensities,
    max_segments: usize,
    relaxation: Relaxation,
    rng: &mut PcgSampler,
    out: &mut [u32],
) -> Option<usize> {
    let vertices = &path.vertices;
    let n = vertices.len();
    let max_segments = max_segments.min(N).min(MAX_BIDIRECTIONAL_SEGMENTS);
    if n < 3 || n > max_segments || out.len() < generator_dimension(n) {
        return None;
    }
    let terms = &splits.terms;
    let total = splits.total();
    if !(total > 0.0) {
        return None;
    }
    let mut u = rng.next_f32() as f64 * total;
    // The last split with a density, should rounding carry u past them all.
    let mut s = (1..n - 1).rev().find(|&s| terms[s] > 0.0)?;
    for (k, &term) in terms.iter().enumerate().take(n - 1).skip(1) {
        if u < term {
            s = k;
            break;
        }
        u -= term;
    }
    film_numbers(scene, path, rng, out);
    let eps = scene.ray_epsilon();
    let camera = walk_numbers(
        |i| &vertices[i],
        0..s,
        |i| camera_may_extend(i + 1, max_segments),
        scene.camera().position,
        relaxation,
        eps,
        rng,
        &mut out[2..],
    )?;
    let used = 2 + camera;
    let light = light_walk_numbers(
        scene,
        &vertices[s..],
        max_segments - s,
        relaxation,
        rng,
        &mut out[used..],
    )?;
    Some(used + light)
}

#[cfg(test)]
mod tests;
