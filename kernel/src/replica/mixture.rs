//! The mixture estimator of docs/method.md §8: every level's chain samples
//! make the picture, weighted by the balance heuristic over the levels'
//! target densities.
//!
//! Level j's chain samples π_j = f*_j / b_j and makes n_j moves per sweep
//! (n_0 = the ensemble's level-0 moves, n_j = 1 above). A path z reached by
//! any level's move contributes
//!
//!   h(z) f_0(z) / Σ_i n_i (f*_i(z) / b_i)
//!
//! per sweep, which is unbiased for the image given the b_i (the weights
//! n_j π_j / Σ_i n_i π_i sum to one over the levels' moves) and consistent
//! with estimated b_i. Written as the chains' usual splat,
//! N_pixels · b_0 / M · Σ splats with M = n_0 · sweeps, the splat is
//! f_0(z) / Σ_i r_i f*_i(z) with r_i = (n_i / n_0) (b_0 / b_i); with one
//! level it is MLT's c = f/f* exactly.
//!
//! The b_i come from the independent paths of every level pooled (the
//! balance heuristic again): a path y drawn by level k's generator adds
//! f*_j(y) / Σ_i s_i p_i(y) to every level's estimate, s_i the share of
//! draws made at level i ([`pooled_weights`]). Every level's estimate then
//! sees every draw, and the estimates of b_0 and b_j share their samples,
//! so that the ratios r_j, which set the weights, are far more precise than
//! from separate draws (on a path without a glossy vertex the two terms are
//! the same number).
//!
//! f*_i(z) for every level needs no ray: the same vertices evaluated at m
//! glossiness scales, and on a path without a glossy vertex all of them are
//! the same number. A path's values at every level are its own, so they
//! travel with it through swaps and acceptances, and only a new proposal's
//! are computed.

use crate::mh::{NormalizationEstimate, Splat};
use crate::mlt::independent_pdf;
use crate::mlt::{MltConfig, State};
use crate::path::{Path, measurement_contribution};
use crate::scene::SceneQuery;
use glam::{Vec2, Vec3};

/// Which samples make the picture.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Estimator {
    /// Level 0's chain only: the paper's estimator.
    #[default]
    Level0,
    /// Every level's chain, balance-heuristic weights (this module).
    Mixture,
    /// Level 0's chain and level 0's large steps as independent samples,
    /// balance-heuristic weights between the two (Kelemen et al. 2002;
    /// [`crate::CombinedWeights`]). Also plain MLT's and PSSMLT's.
    Combined,
}

impl Estimator {
    /// The steps of M a sweep that splatted `level0_steps` level-0 steps
    /// and made `level0_moves` moves at level 0 makes: the splatted steps
    /// with the paper's estimator, the moves with the mixture (its splats
    /// are scaled to level 0's moves, see the module docs).
    pub(crate) fn steps_of_sweep(self, level0_steps: u32, level0_moves: u32) -> u32 {
        match self {
            Estimator::Level0 | Estimator::Combined => level0_steps,
            Estimator::Mixture => level0_moves.max(1),
        }
    }
}

/// One path's values at every level of an ensemble.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LevelValues<const L: usize> {
    /// f*_i of the path at level i (0 where f is 0 there).
    pub targets: [f64; L],
    /// f / f* at level 0, unit luminance (zero when f_0 is).
    pub color0: Vec3,
    /// Raster position of the path's first segment.
    pub film: Vec2,
}

impl<const L: usize> Default for LevelValues<L> {
    fn default() -> Self {
        LevelValues {
            targets: [0.0; L],
            color0: Vec3::ZERO,
            film: Vec2::ZERO,
        }
    }
}

impl<const L: usize> LevelValues<L> {
    /// Evaluates `path` at every level of `configs` (at most L), without
    /// visibility (it does not depend on the level).
    pub fn evaluate<S: SceneQuery + ?Sized, const N: usize>(
        &mut self,
        scene: &S,
        path: &Path<N>,
        configs: &[MltConfig],
    ) {
        *self = LevelValues::default();
        self.film = path.film;
        let glossy = super::has_glossy_vertex(path);
        for (i, config) in configs.iter().take(L).enumerate() {
            if i > 0 && !glossy {
                self.targets[i] = self.targets[0];
                continue;
            }
            if let Some(e) =
                measurement_contribution(scene, &path.vertices, config.relaxation, false)
            {
                self.targets[i] = e.target;
                if i == 0 {
                    self.color0 = e.color;
                    self.film = e.film;
                }
            }
        }
    }

    /// The splat of docs/method.md §8 for this path, `ratios[i]` = b_0/b_i:
    /// f_0 / Σ_i r_i f*_i (zero when f_0 is).
    pub fn splat_value(&self, ratios: &[f64]) -> Vec3 {
        if !(self.targets[0] > 0.0) {
            return Vec3::ZERO;
        }
        let d: f64 = ratios.iter().zip(&self.targets).map(|(r, t)| r * t).sum();
        let w = self.targets[0] / d;
        if w.is_finite() && w > 0.0 {
            self.color0 * w as f32
        } else {
            Vec3::ZERO
        }
    }
}

/// out[j] = f*_j(y) / Σ_i shares[i] p_i(y): what an independent path y,
/// drawn at one of the levels of `configs` with `shares[i]` of the draws
/// made at level i, adds to each level's estimate of b_j. `values` is y
/// evaluated at every level. Zeros where y carries no light or no level
/// could have drawn it.
pub fn pooled_weights<S: SceneQuery + ?Sized, const N: usize, const L: usize>(
    scene: &S,
    path: &Path<N>,
    values: &LevelValues<L>,
    configs: &[MltConfig],
    shares: &[f64],
    out: &mut [f64],
) {
    let glossy = super::has_glossy_vertex(path);
    let mut p0 = 0.0;
    let mut mixture = 0.0;
    for (i, (config, share)) in configs.iter().zip(shares).enumerate() {
        let p = if i > 0 && !glossy {
            p0
        } else {
            independent_pdf(scene, &path.vertices, config)
        };
        if i == 0 {
            p0 = p;
        }
        mixture += share * p;
    }
    for (j, o) in out.iter_mut().enumerate().take(configs.len()) {
        let w = values.targets[j] / mixture;
        *o = if w.is_finite() && w > 0.0 { w } else { 0.0 };
    }
}

/// r_i = (n_i / n_0) (b_0 / b_i) from the levels' estimates, with
/// n_0 = `level0_moves` and n_i = 1 above; a level whose estimate is
/// still 0 (it has seen no light-carrying independent path, which the
/// bootstrap rules out) gets r_i = 0, dropping its term.
pub fn ratios<const L: usize>(
    estimates: &[NormalizationEstimate],
    level0_moves: u32,
    out: &mut [f64; L],
) {
    let b0 = estimates.first().map_or(0.0, NormalizationEstimate::mean);
    let n0 = f64::from(level0_moves.max(1));
    for (i, (r, e)) in out.iter_mut().zip(estimates).enumerate() {
        let b = e.mean();
        let moves = if i == 0 { 1.0 } else { 1.0 / n0 };
        *r = if b > 0.0 { moves * b0 / b } else { 0.0 };
    }
}

/// A large step's proposal (a path with its generator density, `values`
/// at every level) as a sample of every level's b_j, pooled over levels
/// that make large steps in proportion to their moves (`level0_moves` at
/// level 0, one above): adds its term to `levels[j]` and `stats[j]`, and
/// level 0's to the image's `b0` (the splats divide by the pooled
/// estimates, so the image's scale must be the pooled one too).
#[allow(clippy::too_many_arguments)]
pub(crate) fn add_large_step<S: SceneQuery + ?Sized, const N: usize, const L: usize>(
    scene: &S,
    proposal: &State<N>,
    values: &LevelValues<L>,
    configs: &[MltConfig],
    level0_moves: u32,
    levels: &mut [NormalizationEstimate; L],
    stats: &mut [NormalizationEstimate; L],
    b0: &mut NormalizationEstimate,
) {
    let m = configs.len().min(L);
    if m == 0 {
        return;
    }
    let n0 = f64::from(level0_moves.max(1));
    let all = n0 + (m as f64 - 1.0);
    let mut shares = [1.0 / all; L];
    shares[0] = n0 / all;
    let mut weights = [0.0; L];
    if proposal.pdf > 0.0 {
        pooled_weights(
            scene,
            &proposal.path,
            values,
            &configs[..m],
            &shares[..m],
            &mut weights[..m],
        );
    }
    for ((level, stat), &w) in levels
        .iter_mut()
        .zip(stats.iter_mut())
        .zip(&weights)
        .take(m)
    {
        level.add(w);
        stat.add(w);
    }
    b0.add(weights[0]);
}

/// The expected values of a move accepted with probability `a`:
/// (1 − a)·C(current) + a·C(proposal), C the splat of docs/method.md §8.
pub(crate) fn splat_move<F: Splat + ?Sized, const L: usize>(
    splat: &mut F,
    current: &LevelValues<L>,
    proposal: &LevelValues<L>,
    ratios: &[f64],
    a: f32,
) {
    if a < 1.0 {
        let c = current.splat_value(ratios) * (1.0 - a);
        if c != Vec3::ZERO {
            splat.splat(current.film, c);
        }
    }
    if a > 0.0 {
        let c = proposal.splat_value(ratios) * a;
        if c != Vec3::ZERO {
            splat.splat(proposal.film, c);
        }
    }
}
