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
//!
//! [`Estimator::MixtureCombined`] completes the denominator of §8 with the
//! generators: level i also draws q_i n_i independent paths a sweep from
//! p_i (its large steps, q_i their share of its moves), so
//!
//!   D(z) = Σ_i n_i f*_i(z) / b_i + Σ_i q_i n_i p_i(z)
//!
//! and every large step's path y, of any level, is an independent sample
//! too: it adds h(y) f_0(y) / D(y) a sweep. In the chains' scale (times
//! b_0/n_0) the chain splat is f_0 / D' and the independent one
//! b_0 f_0 / D', D' = Σ_i r_i f*_i + b_0 Σ_i q_i (n_i/n_0) p_i, the
//! latter resolved times N_pixels / M with no b at all, as
//! kernel/src/combined.rs does with level 0's alone (one level: exactly
//! its weights). The weights partition unity for whatever positive b_i
//! they use, so the independent samples are unbiased given the chains'
//! splats' b; all of it is docs/method.md §20.

use crate::combined::CombinedWeights;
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
    /// Every level's chain and every level's large steps as independent
    /// samples, balance-heuristic weights over all of them (the full
    /// denominator of docs/method.md §8; this module).
    MixtureCombined,
}

impl Estimator {
    /// The steps of M a sweep that splatted `level0_steps` level-0 steps
    /// and made `level0_moves` moves at level 0 makes: the splatted steps
    /// with the paper's estimator, the moves with the mixture (its splats
    /// are scaled to level 0's moves, see the module docs).
    pub(crate) fn steps_of_sweep(self, level0_steps: u32, level0_moves: u32) -> u32 {
        match self {
            Estimator::Level0 | Estimator::Combined => level0_steps,
            Estimator::Mixture | Estimator::MixtureCombined => level0_moves.max(1),
        }
    }

    /// Whether every level's moves make the picture (this module's
    /// estimators).
    pub fn is_mixture(self) -> bool {
        matches!(self, Estimator::Mixture | Estimator::MixtureCombined)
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
    /// p_i, level i's generator density of the path
    /// ([`LevelValues::evaluate_with_pdfs`]; zeros otherwise).
    pub pdfs: [f64; L],
    /// Whether `pdfs` were evaluated.
    pub pdfs_known: bool,
}

impl<const L: usize> Default for LevelValues<L> {
    fn default() -> Self {
        LevelValues {
            targets: [0.0; L],
            color0: Vec3::ZERO,
            film: Vec2::ZERO,
            pdfs: [0.0; L],
            pdfs_known: false,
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

    /// [`LevelValues::evaluate`], and every level's generator density of
    /// the path (for [`Estimator::MixtureCombined`]); a path that carries
    /// no light at any level needs none.
    pub fn evaluate_with_pdfs<S: SceneQuery + ?Sized, const N: usize>(
        &mut self,
        scene: &S,
        path: &Path<N>,
        configs: &[MltConfig],
    ) {
        self.evaluate(scene, path, configs);
        self.pdfs_known = true;
        if self.targets.iter().all(|t| !(*t > 0.0)) {
            return;
        }
        let glossy = super::has_glossy_vertex(path);
        for (i, config) in configs.iter().take(L).enumerate() {
            self.pdfs[i] = if i > 0 && !glossy {
                self.pdfs[0]
            } else {
                independent_pdf(scene, &path.vertices, config)
            };
        }
    }

    /// The values `estimator` needs: [`LevelValues::evaluate_with_pdfs`]
    /// for [`Estimator::MixtureCombined`], whose independent samples are
    /// weighed by every level's generator density, else
    /// [`LevelValues::evaluate`].
    pub fn evaluate_for<S: SceneQuery + ?Sized, const N: usize>(
        &mut self,
        estimator: Estimator,
        scene: &S,
        path: &Path<N>,
        configs: &[MltConfig],
    ) {
        if estimator == Estimator::MixtureCombined {
            self.evaluate_with_pdfs(scene, path, configs);
        } else {
            self.evaluate(scene, path, configs);
        }
    }

    /// D' of the module docs for this path (0 and below: no sample of any
    /// technique could have made it).
    fn denominator(&self, weights: &MixtureWeights<L>) -> f64 {
        let chains: f64 = weights
            .ratios
            .iter()
            .zip(&self.targets)
            .map(|(r, t)| r * t)
            .sum();
        if weights.combines() {
            let generators: f64 = weights
                .generators
                .iter()
                .zip(&self.pdfs)
                .map(|(g, p)| g * p)
                .sum();
            chains + generators
        } else {
            chains
        }
    }

    /// The chain splat of docs/method.md §8 for this path, with
    /// `weights.ratios[i]` = r_i = (n_i/n_0) b_0/b_i: f_0 / D' (zero when
    /// f_0 is).
    pub fn splat_value(&self, weights: &MixtureWeights<L>) -> Vec3 {
        if !(self.targets[0] > 0.0) {
            return Vec3::ZERO;
        }
        let w = self.targets[0] / self.denominator(weights);
        if w.is_finite() && w > 0.0 {
            self.color0 * w as f32
        } else {
            Vec3::ZERO
        }
    }

    /// The independent splat of a large step's path: b̂_0 f_0 / D' (zero
    /// without the generators' terms, or when f_0 is).
    pub fn independent_value(&self, weights: &MixtureWeights<L>) -> Vec3 {
        if !(weights.combines() && self.targets[0] > 0.0) {
            return Vec3::ZERO;
        }
        let w = weights.b0 * self.targets[0] / self.denominator(weights);
        if w.is_finite() && w > 0.0 {
            self.color0 * w as f32
        } else {
            Vec3::ZERO
        }
    }
}

/// The coefficients of the mixture estimators' denominator D' (module
/// docs), set from the levels' estimates of b at the start of each sweep.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MixtureWeights<const L: usize> {
    /// r_i = (n_i/n_0) b̂_0/b̂_i.
    pub ratios: [f64; L],
    /// b̂_0 q_i n_i/n_0: level i's large steps per level-0 move, times b̂_0
    /// (zeros for [`Estimator::Mixture`]).
    pub generators: [f64; L],
    /// b̂_0, the scale of the independent splats.
    pub b0: f64,
}

impl<const L: usize> Default for MixtureWeights<L> {
    fn default() -> Self {
        MixtureWeights {
            ratios: [0.0; L],
            generators: [0.0; L],
            b0: 0.0,
        }
    }
}

impl<const L: usize> MixtureWeights<L> {
    /// The weights from the levels' estimates, with n_0 = `level0_moves`
    /// and n_i = 1 above; with `large_rates` (q_i, level i's large steps
    /// per move) the generators' terms too, else none. A level whose
    /// estimate is still 0 (it has seen no light-carrying independent
    /// path, which the bootstrap rules out) gets r_i = 0, dropping its
    /// chain's term.
    pub fn set(
        &mut self,
        estimates: &[NormalizationEstimate],
        level0_moves: u32,
        large_rates: Option<&[f64]>,
    ) {
        ratios(estimates, level0_moves, &mut self.ratios);
        let b0 = estimates.first().map_or(0.0, NormalizationEstimate::mean);
        let n0 = f64::from(level0_moves.max(1));
        self.generators = [0.0; L];
        self.b0 = 0.0;
        if let Some(rates) = large_rates
            && b0 > 0.0
            && b0.is_finite()
        {
            self.b0 = b0;
            for (i, (g, q)) in self.generators.iter_mut().zip(rates).enumerate() {
                let moves = if i == 0 { 1.0 } else { 1.0 / n0 };
                *g = b0 * q * moves;
            }
        }
    }

    /// [`MixtureWeights::set`] for an ensemble of levels `configs` whose
    /// moves are, a share `other_moves` of them first (path moves in
    /// primary space), large steps with each level's probability; the
    /// generators' terms only when `combined`.
    pub(crate) fn set_for_levels(
        &mut self,
        estimates: &[NormalizationEstimate],
        level0_moves: u32,
        configs: &[MltConfig],
        other_moves: f32,
        combined: bool,
    ) {
        let mut rates = [0.0; L];
        for (q, config) in rates.iter_mut().zip(configs) {
            *q = large_step_rate(config.large_step_probability, other_moves);
        }
        let rates = &rates[..configs.len().min(L)];
        self.set(estimates, level0_moves, combined.then_some(rates));
    }

    /// Whether the denominator has the generators' terms (and large steps
    /// are splatted as independent samples).
    pub fn combines(&self) -> bool {
        self.b0 > 0.0 && self.generators.iter().any(|g| *g > 0.0)
    }
}

/// q of a level whose moves are large steps with probability
/// `large_step_probability`, `other_moves` of them (path moves in primary
/// space) drawn first.
fn large_step_rate(large_step_probability: f32, other_moves: f32) -> f64 {
    let other = if other_moves > 0.0 {
        f64::from(other_moves.min(1.0))
    } else {
        0.0
    };
    CombinedWeights::large_step_rate(large_step_probability) * (1.0 - other)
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
        let p = if values.pdfs_known {
            values.pdfs[i]
        } else if i > 0 && !glossy {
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
    weights: &MixtureWeights<L>,
    a: f32,
) {
    if a < 1.0 {
        let c = current.splat_value(weights) * (1.0 - a);
        if c != Vec3::ZERO {
            splat.splat(current.film, c);
        }
    }
    if a > 0.0 {
        let c = proposal.splat_value(weights) * a;
        if c != Vec3::ZERO {
            splat.splat(proposal.film, c);
        }
    }
}

/// A large step's path as an independent sample of level 0's picture
/// ([`Estimator::MixtureCombined`]; nothing when `weights` do not
/// combine).
pub(crate) fn splat_independent<F: Splat + ?Sized, const L: usize>(
    splat: &mut F,
    proposal: &LevelValues<L>,
    weights: &MixtureWeights<L>,
) {
    let c = proposal.independent_value(weights);
    if c != Vec3::ZERO {
        splat.splat_independent(proposal.film, c);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn estimate(b: f64) -> NormalizationEstimate {
        let mut e = NormalizationEstimate::default();
        e.add(b);
        e
    }

    /// A path's weights over every technique, the levels' chains and their
    /// generators, sum to 1 whatever the levels' values and coefficients:
    /// n_i π_i/D for each chain and q_i n_i p_i/D for each generator, read
    /// back from the chain splat f_0/D' and the independent one
    /// b̂_0 f_0/D' (docs/method.md §20).
    #[test]
    fn every_techniques_weights_partition_unity() {
        let estimates = [estimate(0.14), estimate(0.2), estimate(0.05)];
        let rates = [0.5, 0.3, 0.5];
        for level0_moves in [1, 36] {
            let mut w = MixtureWeights::<3>::default();
            w.set(&estimates, level0_moves, Some(&rates));
            assert!(w.combines());
            for (targets, pdfs) in [
                ([1.0, 2.0, 0.5], [3.0, 1.0, 0.01]),
                ([1e-6, 1e-4, 1e-3], [1e4, 1e2, 1.0]),
                ([7.0, 0.0, 7.0], [0.0, 0.0, 2.0]),
            ] {
                let v = LevelValues::<3> {
                    targets,
                    pdfs,
                    pdfs_known: true,
                    color0: Vec3::ONE,
                    film: Vec2::ZERO,
                };
                let s = v.splat_value(&w).x as f64 / targets[0];
                let u = v.independent_value(&w).x as f64 / targets[0];
                let chains: f64 = w.ratios.iter().zip(&targets).map(|(r, t)| r * t).sum();
                let generators: f64 = w.generators.iter().zip(&pdfs).map(|(g, p)| g * p).sum();
                let total = chains * s + generators * u / w.b0;
                assert!((total - 1.0).abs() < 1e-5, "{targets:?} {pdfs:?}: {total}");
            }
        }
        // Without the generators (the mixture estimator) the chains' weights
        // alone sum to 1 and nothing is splatted as an independent sample.
        let mut w = MixtureWeights::<3>::default();
        w.set(&estimates, 4, None);
        assert!(!w.combines());
        let v = LevelValues::<3> {
            targets: [1.0, 2.0, 0.5],
            pdfs: [3.0, 1.0, 0.01],
            pdfs_known: true,
            color0: Vec3::ONE,
            film: Vec2::ZERO,
        };
        let chains: f64 = w.ratios.iter().zip(&v.targets).map(|(r, t)| r * t).sum();
        assert!((chains * v.splat_value(&w).x as f64 - 1.0).abs() < 1e-6);
        assert_eq!(v.independent_value(&w), Vec3::ZERO);
    }

    /// With one level the weights are Kelemen's combination of the chain
    /// with its own large steps, as kernel/src/combined.rs has them.
    #[test]
    fn one_level_is_the_combined_estimator() {
        let (b, q) = (0.14, 0.5);
        let mut w = MixtureWeights::<1>::default();
        w.set(&[estimate(b)], 1, Some(&[q]));
        let combined = CombinedWeights::new(q, b);
        for (target, pdf) in [(1.0, 1.0), (0.02, 3.0), (40.0, 0.1), (1e-9, 1e6)] {
            let v = LevelValues::<1> {
                targets: [target],
                pdfs: [pdf],
                pdfs_known: true,
                color0: Vec3::ONE,
                film: Vec2::ZERO,
            };
            let f = target / pdf;
            // The unit colour: the splats are the weights themselves.
            let chain = v.splat_value(&w).x;
            let independent = v.independent_value(&w).x;
            assert!((chain - combined.chain(f)).abs() < 1e-6, "{chain}");
            // kernel/src/combined.rs splats w_large·F/r = b̂·w_chain times
            // the colour f/f*, as b̂ f_0/D' is here.
            let expected = combined.independent(f);
            assert!((independent - expected).abs() < 1e-6 * expected.max(1.0));
        }
    }
}
