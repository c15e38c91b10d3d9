//! `detailed_balance`: path pairs (x, x') reached by one chain perturbation
//! (`perturb::propose`) from a generated path x, in an arbitrary scene, at an
//! arbitrary glossiness scale and largest angle, or with per-vertex sizes
//! (each vertex's lobes at the level, log-uniform radii). For each pair with
//! f(x') > 0:
//!
//! * T(x→x') and T(x'→x), computed independently from the two paths by
//!   `perturb::transition_density`, are both > 0, except where a recomputed
//!   perturbation angle lies within its f32 error of the largest angle (the
//!   density's cut-off): with the largest angle at 2√(ln 2)/n ≈ 1.7·10⁻⁶
//!   rad for n = 10⁶, and directions recomputed from f32 positions good to
//!   ~10⁻⁷ rad, a move drawn just inside the cut-off can measure just
//!   outside it (and with an angle below ~10⁻⁷ rad, always: the first
//!   finding of this target, at 4.6·10⁻⁸ rad). The chain itself never
//!   evaluates T: it uses the closed-form ratio, which has no cut-off (per-
//!   vertex sizes have a cut-off at each end of each lobe's band, treated the
//!   same way);
//! * the closed-form ratio `reverse_over_forward` equals T(x'→x)/T(x→x');
//! * f(x) T(x→x') a(x→x') = f(x') T(x'→x) a(x'→x) with
//!   `acceptance` (a perturbation passes its ratio as the reverse density);
//!
//! each to a relative tolerance of 10⁻⁴ (see `TOLERANCE`); and every query
//! of the scene keeps the `SceneQuery` contracts (`CheckedScene`).
#![no_main]
// `!(x > 0.0)` rejects NaN too, on purpose.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use arbitrary::Arbitrary;
use libfuzzer_sys::fuzz_target;
use tempera_fuzz::scene::{FuzzScene, SceneSpec};
use tempera_kernel::Relaxation;
use tempera_kernel::path_space::Path;
use tempera_kernel::path_space::generate;
use tempera_kernel::path_space::offset_point;
use tempera_kernel::path_space::segment;
use tempera_kernel::path_space::{
    ChainRule, angle_between, material_at, propose, retraced, rotate_like, transition_density,
};
use tempera_kernel::{LobeSizes, PcgSampler, PerturbationSizes, SceneQuery, Vec3};
use tempera_kernel::{acceptance, max_angle_for_glossiness};

const N: usize = 8;

/// Relative tolerance of the ratio and balance checks: the same 10⁻⁴ as the
/// integration test `tests/tests/mlt.rs::perturbation_satisfies_detailed_balance`.
/// Both densities multiply the same solid-angle-to-area factors
/// (`traced_segment` on the same paths) and the same chain probability, so
/// they differ only through the direction densities at the forward and the
/// reverse angle, which agree to f32 rounding of the rotations (~10⁻⁷ rad
/// absolute); α/sin α changes by < 10⁻⁶ relative for that.
const TOLERANCE: f64 = 1e-4;

/// Unit roundoff of f32.
const U: f32 = 5.960_464_5e-8;

/// Position of vertex `i`, −1 the camera (as the kernel's perturbation).
fn position(scene: &impl SceneQuery, p: &Path<N>, i: isize) -> Vec3 {
    if i < 0 {
        scene.camera().position
    } else {
        p.vertices[i as usize].position
    }
}

/// The traced segment from vertex `i` to vertex `to` (i ± 1), as `perturb`
/// measures it: from the offset origin. Returns (direction, origin, end).
fn traced(scene: &impl SceneQuery, p: &Path<N>, i: isize, to: isize) -> Option<(Vec3, Vec3, Vec3)> {
    let next = p.vertices.get(usize::try_from(to).ok()?)?.position;
    let origin = if i < 0 {
        scene.camera().position
    } else {
        let v = &p.vertices[i as usize];
        offset_point(v.position, v.normal, next - v.position, scene.ray_epsilon())
    };
    let (dir, _) = segment(origin, next)?;
    Some((dir, origin, next))
}

/// The perturbation angle at vertex j of the move `from` → `to` over
/// (s, e), walked by `step` (+1 from the eye, −1 from the light, as
/// `ChainRule::step`), recomputed as `perturb::transition_density` does (the
/// base direction carried over by the rotation of mirror directions), and a bound
/// on its f32 error against the angle the proposal actually drew.
///
/// Error: the proposal traced direction d from the origin o and stored the
/// hit o + t·d rounded; recomputing d from the stored points turns it by up
/// to √3·u·(|o| + 2|p|)/|p − o| (the perpendicular part of the rounding of
/// both points over the segment length) + 4u (normalization). The base
/// direction is built from recomputed directions in the same way (incoming
/// segments, mirrors, the rotation), and the reverse move recomputes all of
/// them on the other path: 16 such terms over the segments involved bound
/// the difference between the drawn, the forward and the reverse angle.
fn angle_and_error(
    scene: &impl SceneQuery,
    from: &Path<N>,
    to: &Path<N>,
    s: isize,
    j: isize,
    step: isize,
) -> Option<(f32, f32)> {
    let (old_out, o1, p1) = traced(scene, from, j, j + step)?;
    let base = if j == s {
        old_out
    } else {
        let (old_in, _) = segment(position(scene, from, j), position(scene, from, j - step))?;
        let (new_in, _) = segment(position(scene, to, j), position(scene, to, j - step))?;
        let mirror = |w: Vec3, n: Vec3| 2.0 * w.dot(n) * n - w;
        rotate_like(
            mirror(old_in, from.vertices[j as usize].normal),
            mirror(new_in, to.vertices[j as usize].normal),
            old_out,
        )?
    };
    let (dir, o2, p2) = traced(scene, to, j, j + step)?;
    let term = |o: Vec3, p: Vec3| {
        1.7321 * U * (o.length() + 2.0 * p.length()) / (p - o).length().max(f32::MIN_POSITIVE)
            + 4.0 * U
    };
    let mut worst = term(o1, p1).max(term(o2, p2));
    if j != s {
        for path in [from, to] {
            let (a, b) = (position(scene, path, j - step), position(scene, path, j));
            worst = worst.max(term(a, b));
        }
    }
    Some((angle_between(base, dir), 16.0 * worst))
}

#[derive(Arbitrary, Debug)]
struct Input {
    scene: SceneSpec,
    seed: u64,
    /// Largest angle: the scene's 2√(ln 2)/n_M times 2^((a % 13) − 6).
    angle: u8,
    /// Glossiness scale 2^(−(s % 20)).
    scale: u8,
    max_segments: u8,
    /// Proposals tried, 1 + a % 32; bit 7 chooses (s, e) by
    /// `ChainRule::Reconnect` instead of the path length, else bit 6 by
    /// `ChainRule::Caustic` (walked from the light).
    attempts: u8,
    /// Per-vertex sizes instead of the largest angle.
    per_vertex: bool,
}

fuzz_target!(|input: Input| {
    let shapes = FuzzScene::new(&input.scene);
    let scene = shapes.query();
    let angle = (max_angle_for_glossiness(shapes.max_glossiness())
        * libm::exp2f((input.angle % 13) as f32 - 6.0))
    .min(core::f32::consts::PI);
    let gscale = libm::exp2f(-((input.scale % 20) as f32));
    let relaxation = Relaxation::with_glossiness_scale(gscale);
    let sizes = if input.per_vertex {
        PerturbationSizes::PerVertex(LobeSizes::DEFAULT)
    } else {
        PerturbationSizes::LevelAngle { max_angle: angle }
    };
    // Within its rounding error `err` of an angle where the density of the
    // move `from` → `to` at vertex j jumps (see `angle_and_error`).
    let near_edge = |to: &Path<N>, j: isize, alpha: f32, err: f32| match sizes {
        PerturbationSizes::LevelAngle { max_angle } => alpha > max_angle - err,
        PerturbationSizes::PerVertex(_) => {
            sizes
                .at(scene.camera(), material_at(to, j), relaxation)
                .distance_to_edge(alpha)
                <= err
        }
    };
    let max_segments = 1 + input.max_segments as usize % N;
    let rule = if input.attempts & 0x80 != 0 {
        ChainRule::Reconnect
    } else if input.attempts & 0x40 != 0 {
        ChainRule::Caustic
    } else {
        ChainRule::Uniform
    };
    let step = rule.step();
    let mut rng = PcgSampler::new(input.seed, 0);
    let (mut x, mut y) = (Path::<N>::new(), Path::<N>::new());
    for _ in 0..1 + input.attempts % 32 {
        if !generate(&scene, &mut rng, max_segments, relaxation, &mut x) {
            continue;
        }
        let Some(p) = propose(&scene, &mut rng, &x, relaxation, &sizes, rule, &mut y) else {
            continue;
        };
        if !(y.target > 0.0) {
            continue;
        }
        assert!(y.target.is_finite(), "proposal f* = {}", y.target);
        assert_eq!(
            y.vertices.len(),
            x.vertices.len(),
            "a perturbation changed the length"
        );
        let r = p.reverse_over_forward;
        assert!(r.is_finite() && r > 0.0, "closed-form ratio {r}");
        let t_fwd = transition_density(&scene, &x, &y, p.s, p.e, &sizes, relaxation, rule);
        let t_rev = transition_density(&scene, &y, &x, p.s, p.e, &sizes, relaxation, rule);
        let context = || {
            format!(
                "s={} e={} n={} sizes={sizes:?} scale={gscale} T={t_fwd:e}/{t_rev:e} closed form {r:e}; f*={:e}/{:e}; x={:?} y={:?}",
                p.s,
                p.e,
                x.vertices.len(),
                x.target,
                y.target,
                x.vertices,
                y.vertices
            )
        };
        assert!(t_fwd.is_finite() && t_fwd >= 0.0 && t_rev.is_finite() && t_rev >= 0.0);
        if t_fwd == 0.0 || t_rev == 0.0 {
            // A density of 0 for a move that was made is only allowed where
            // a recomputed angle lies within its rounding error of the
            // largest angle, beyond which the density is cut off (see
            // `angle_and_error`): f32 cannot tell such angles apart.
            let near_cut_off = retraced(rule, p.s, p.e).any(|(j, _)| {
                [(&x, &y), (&y, &x)].iter().any(|(a, b)| {
                    angle_and_error(&scene, a, b, p.s, j, step)
                        .is_some_and(|(alpha, err)| near_edge(b, j, alpha, err))
                })
            });
            assert!(
                near_cut_off,
                "zero transition density away from the cut-off: {}",
                context()
            );
            continue;
        }
        // The closed form is exact where both angles are equal; the full
        // densities see the angles through f32 rounding (`angle_and_error`),
        // and a direction density ∝ α / sin α amplifies an angle error δ by
        // |1/α − cot α| — without bound as α → π, where a largest angle of π
        // lets a perturbation go; a log-uniform one, ∝ 1/(α sin α), by
        // 1/α + cot α (≈ 2/α for small angles). An angle within its error of
        // a band's end may see the other band's density only (a jump by
        // that band's share, not 0): such moves are skipped, as f32 cannot
        // tell which side of the end they are on.
        let conditioning: f64 = retraced(rule, p.s, p.e)
            .filter_map(|(j, _)| {
                [(&x, &y), (&y, &x)]
                    .iter()
                    .filter_map(|(a, b)| angle_and_error(&scene, a, b, p.s, j, step))
                    .map(|(alpha, err)| {
                        let alpha = alpha as f64;
                        let k = match sizes {
                            PerturbationSizes::LevelAngle { .. } if alpha < 1e-3 => alpha / 3.0,
                            PerturbationSizes::LevelAngle { .. } => {
                                (1.0 / alpha - 1.0 / alpha.tan()).abs()
                            }
                            PerturbationSizes::PerVertex(_) if alpha < 1e-3 => 2.0 / alpha,
                            // |·|: past π/2 the cotangent is negative, and
                            // near π the density's 1/sin α dominates.
                            PerturbationSizes::PerVertex(_) => {
                                (1.0 / alpha + 1.0 / alpha.tan()).abs()
                            }
                        };
                        k * err as f64
                    })
                    .reduce(f64::max)
            })
            .map(|e| 2.0 * e)
            .sum();
        if matches!(sizes, PerturbationSizes::PerVertex(_))
            && retraced(rule, p.s, p.e).any(|(j, _)| {
                [(&x, &y), (&y, &x)].iter().any(|(a, b)| {
                    angle_and_error(&scene, a, b, p.s, j, step)
                        .is_some_and(|(alpha, err)| near_edge(b, j, alpha, err))
                })
            })
        {
            continue;
        }
        let ratio_rel = (t_rev / t_fwd / r - 1.0).abs();
        assert!(
            ratio_rel <= TOLERANCE + conditioning,
            "closed-form ratio off by {ratio_rel:e} (bound {TOLERANCE:e} + {conditioning:e} from the angles' rounding): {}",
            context()
        );
        let a_fwd = acceptance(x.target, 1.0, y.target, r) as f64;
        let a_rev = acceptance(y.target, 1.0, x.target, 1.0 / r) as f64;
        assert!((0.0..=1.0).contains(&a_fwd) && (0.0..=1.0).contains(&a_rev));
        // The MH ratio of the forward move, exact in f64. When it or its
        // inverse is below f32's smallest positive value, the f32
        // acceptance rounds it to 0 (an absolute error below 1.5·10⁻⁴⁵,
        // which no relative test can see): check that rounding instead.
        let q = y.target / x.target * r;
        let smaller = q.min(1.0 / q);
        if smaller >= f32::MIN_POSITIVE as f64 {
            let lhs = x.target * t_fwd * a_fwd;
            let rhs = y.target * t_rev * a_rev;
            assert!(
                // The full densities carry the same rounding as above.
                (lhs - rhs).abs() <= (TOLERANCE + conditioning) * lhs.max(rhs),
                "detailed balance: {lhs:e} vs {rhs:e}: {}",
                context()
            );
        } else {
            assert_eq!(a_fwd.min(a_rev), smaller as f32 as f64, "{}", context());
            assert_eq!(a_fwd.max(a_rev), 1.0, "{}", context());
        }
    }
    scene.assert_clean();
});
