//! A chain's large steps as independent samples too (Kelemen,
//! Szirmay-Kalos, Antal & Csonka 2002, "A simple and robust mutation
//! strategy for the Metropolis light transport algorithm", §5), the
//! one-level case of docs/method.md §8's balance heuristic:
//! [`crate::Estimator::Combined`].
//!
//! A chain at level 0 samples π = f*/b; its large steps sample the
//! generator density p, r of them per counted step. Every sample z of
//! either kind is weighed by the balance heuristic of the two,
//!
//! ```text
//! w_chain(z) = F / (F + r·b̂),   w_large(z) = r·b̂ / (F + r·b̂),   F = f*(z)/p(z),
//! ```
//!
//! which sum to 1 for any constant b̂ > 0, so the picture is unbiased
//! whatever b̂ the weights use (b̂ is the bootstrap's estimate, fixed for
//! the render: only the variance depends on it). The chain's
//! expected-value splats carry w_chain and are resolved as before, times
//! N_pixels·b/M; a large step's path also goes, as an independent sample,
//! to the film's second accumulator ([`crate::Splat::splat_independent`])
//! with w_large·f/p / r = b̂·w_chain·(f/f*), resolved times N_pixels/M
//! with no b at all (M the counted steps). Where the generator samples a
//! path about as well as the chain (F small against r·b̂: dim regions,
//! which a chain visits rarely) the large steps make its picture; where
//! the chain's target is far above the generator's density it does.
//!
//! A primary-sample-space chain's F is the same number (its target f*/p in
//! the numbers, whose large-step density is 1), so one formula serves
//! every space.

use crate::mh::Splat;
use crate::mlt::{State, splat_expected};
use crate::path::Path;
use glam::{Vec2, Vec3};

/// The balance-heuristic weights of one chain and its large steps.
/// [`CombinedWeights::NONE`] (no large steps, or no estimate of b yet)
/// gives every chain sample the weight 1 and splats no independent
/// sample: the chain-only estimator, bit for bit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CombinedWeights {
    /// r: large steps per counted step.
    rate: f64,
    /// r·b̂.
    rate_b: f64,
}

impl Default for CombinedWeights {
    fn default() -> Self {
        CombinedWeights::NONE
    }
}

impl CombinedWeights {
    /// The chain alone.
    pub const NONE: CombinedWeights = CombinedWeights {
        rate: 0.0,
        rate_b: 0.0,
    };

    /// Weights for `rate` large steps per counted step and the estimate
    /// `b` of the normalization; [`CombinedWeights::NONE`] unless both are
    /// positive and finite.
    pub fn new(rate: f64, b: f64) -> CombinedWeights {
        let rate_b = rate * b;
        if rate > 0.0 && b > 0.0 && rate_b > 0.0 && rate_b.is_finite() {
            CombinedWeights { rate, rate_b }
        } else {
            CombinedWeights::NONE
        }
    }

    /// These weights with `extra` more independent samples per counted step
    /// weighed in (a bootstrap pool's draws, [`PoolSample`]): the balance
    /// heuristic's r·b̂ becomes (r + extra)·b̂, while an independent sample
    /// is still divided by r, the driver counting the extra ones in its
    /// scale. Unchanged when `extra` is not positive and finite, or
    /// without combination.
    pub fn with_extra_rate(self, extra: f64) -> CombinedWeights {
        if !(self.combines() && extra > 0.0 && extra.is_finite()) {
            return self;
        }
        let b = self.rate_b / self.rate;
        let rate_b = (self.rate + extra) * b;
        if rate_b.is_finite() {
            CombinedWeights {
                rate: self.rate,
                rate_b,
            }
        } else {
            self
        }
    }

    /// The rate of large steps of a chain that draws one with probability
    /// `large_step_probability` per step (as its steps compare a uniform
    /// in [0, 1) against it: clamped to [0, 1], 0 for NaN).
    pub fn large_step_rate(large_step_probability: f32) -> f64 {
        if large_step_probability > 0.0 {
            large_step_probability.min(1.0) as f64
        } else {
            0.0
        }
    }

    /// r, the large steps per counted step the weights were made for (0
    /// without combination): an independent sample is divided by it.
    pub fn rate(&self) -> f64 {
        self.rate
    }

    /// Whether large steps are splatted as independent samples.
    pub fn combines(&self) -> bool {
        self.rate_b > 0.0
    }

    /// w_chain of a sample whose F = f*/p is `f_over_p` (1 without
    /// combination, and for a path the generator cannot make, p = 0).
    pub fn chain(&self, f_over_p: f64) -> f32 {
        if !self.combines() || !(f_over_p > 0.0) {
            return 1.0;
        }
        // As 1/(1 + r·b̂/F): F may be far beyond r·b̂ or far below it.
        (1.0 / (1.0 + self.rate_b / f_over_p)) as f32
    }

    /// The factor of an independent sample's unit-luminance colour f/f*:
    /// w_large·F / r = b̂·w_chain (0 without combination).
    pub fn independent(&self, f_over_p: f64) -> f32 {
        if !(self.combines() && f_over_p > 0.0 && f_over_p.is_finite()) {
            return 0.0;
        }
        (self.rate_b / self.rate / (1.0 + self.rate_b / f_over_p)) as f32
    }
}

/// F = f*/p of a path whose generator density is `pdf` (0 when p is not
/// positive: such a path is the chain's alone).
pub fn f_over_p<const N: usize>(path: &Path<N>, pdf: f64) -> f64 {
    let f = path.target / pdf;
    if pdf > 0.0 && f.is_finite() { f } else { 0.0 }
}

/// A bootstrap pool's level-0 draw, kept as the independent sample one of
/// level 0's large steps would have splatted (it is a draw of the same
/// generator): where it lands on the film, its colour of unit luminance
/// c = f/f* and F = f*/p. The pool is drawn before b̂, and so the weights,
/// is known; a driver keeps these and splats them once the chains have
/// their [`CombinedWeights`] ([`PoolSample::splat`]). Each is one more
/// independent sample: the driver's count of them (K draws, light-carrying
/// or not) joins the large steps' in the independent samples' scale,
/// N_pixels / (M + K/r) (docs/method.md §23).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoolSample {
    /// Raster position.
    pub film: Vec2,
    /// c = f/f*, of unit luminance.
    pub color: Vec3,
    /// F = f*/p, what the weights read.
    pub f_over_p: f64,
}

impl PoolSample {
    /// The sample of a drawn `path` of generator density `pdf`; `None`
    /// when it carries no light or the generator cannot make it (such a
    /// draw still counts among the K).
    pub fn of_path<const N: usize>(path: &Path<N>, pdf: f64) -> Option<PoolSample> {
        let f_over_p = f_over_p(path, pdf);
        (f_over_p > 0.0 && path.target > 0.0).then(|| PoolSample {
            film: path.film,
            color: path.normalized_color(),
            f_over_p,
        })
    }

    /// Splats the sample as [`splat_large_step`] splats a large step's path.
    pub fn splat<F: Splat + ?Sized>(&self, splat: &mut F, weights: &CombinedWeights) {
        let w = weights.independent(self.f_over_p);
        if w > 0.0 {
            splat.splat_independent(self.film, self.color * w);
        }
    }
}

/// What the combined estimator's independent samples are, each weighed
/// against the chain by the balance heuristic of their own density.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Independent {
    /// Each of level 0's large steps' own path, at the large step's
    /// density (Kelemen et al.'s combination).
    #[default]
    LargeSteps,
    /// At each of level 0's large steps, a camera walk with next-event
    /// estimation ([`crate::generator::walk_next_event`]): a path per
    /// length, as a path tracer's sample has, at the walk's density
    /// (docs/method.md §15). Primary-space levels
    /// ([`crate::PrimaryEnsemble`]) only.
    NextEvent,
}

/// The chain's expected-value splat of `state` with probability `a`,
/// weighed by w_chain (exactly `a` without combination).
pub fn splat_chain<F: Splat + ?Sized, const N: usize>(
    splat: &mut F,
    weights: &CombinedWeights,
    state: &State<N>,
    a: f32,
) {
    splat_chain_path(splat, weights, &state.path, state.pdf, a);
}

/// [`splat_chain`] of a path whose independent samples' density is `pdf`
/// (0 where they cannot make it: the chain's weight is then 1).
pub fn splat_chain_path<F: Splat + ?Sized, const N: usize>(
    splat: &mut F,
    weights: &CombinedWeights,
    path: &Path<N>,
    pdf: f64,
    a: f32,
) {
    let w = if weights.combines() {
        weights.chain(f_over_p(path, pdf))
    } else {
        1.0
    };
    splat_expected(splat, path, a * w);
}

/// Splats a large step's `path` (generator density `pdf`), or a path of a
/// next-event walk at its walk's density, as an independent sample, when
/// `weights` combine.
pub fn splat_large_step<F: Splat + ?Sized, const N: usize>(
    splat: &mut F,
    weights: &CombinedWeights,
    path: &Path<N>,
    pdf: f64,
) {
    if let Some(sample) = PoolSample::of_path(path, pdf) {
        sample.splat(splat, weights);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The two weights of any sample sum to 1, and no combination is the
    /// chain alone.
    #[test]
    fn weights_partition_unity_and_none_is_the_chain() {
        let (rate, b) = (0.3, 0.14);
        let w = CombinedWeights::new(rate, b);
        for f in [1e-30, 1e-6, 0.01, 0.042, 1.0, 1e6, 1e30] {
            let chain = w.chain(f) as f64;
            // w_large = independent · r / F (independent = w_large·F/r).
            let large = w.independent(f) as f64 * rate / f;
            assert!(
                (chain + large - 1.0).abs() < 1e-6,
                "F = {f}: {chain} + {large}"
            );
            assert!((0.0..=1.0).contains(&chain));
        }
        // Equal densities of the two (F = r·b̂) split evenly.
        assert!((w.chain(rate * b) - 0.5).abs() < 1e-6);
        for none in [
            CombinedWeights::NONE,
            CombinedWeights::new(0.0, b),
            CombinedWeights::new(rate, 0.0),
            CombinedWeights::new(rate, f64::NAN),
            CombinedWeights::new(f64::INFINITY, b),
        ] {
            assert!(!none.combines());
            assert_eq!(none.chain(0.5), 1.0);
            assert_eq!(none.independent(0.5), 0.0);
        }
        // A path the generator cannot make is the chain's alone.
        assert_eq!(w.chain(0.0), 1.0);
        assert_eq!(w.independent(f64::INFINITY), 0.0);
    }

    /// With a pool's samples weighed in, the weights still sum to 1 (an
    /// independent sample still divided by the large steps' rate r), the
    /// independent samples weigh more, and an extra that is not positive
    /// and finite changes nothing.
    #[test]
    fn extra_samples_keep_the_partition_of_unity() {
        let (rate, b, extra) = (0.5, 0.14, 0.3);
        let plain = CombinedWeights::new(rate, b);
        let w = plain.with_extra_rate(extra);
        assert_eq!(w.rate(), rate);
        for f in [1e-30, 1e-6, 0.01, 0.042, 0.112, 1.0, 1e6, 1e30] {
            let chain = w.chain(f) as f64;
            let large = w.independent(f) as f64 * rate / f;
            assert!(
                (chain + large - 1.0).abs() < 1e-6,
                "F = {f}: {chain} + {large}"
            );
            assert!(chain <= plain.chain(f) as f64, "F = {f}");
        }
        // Equal densities now at F = (r + extra)·b̂.
        assert!((w.chain((rate + extra) * b) - 0.5).abs() < 1e-6);
        for none in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert_eq!(plain.with_extra_rate(none), plain);
        }
        assert_eq!(
            CombinedWeights::NONE.with_extra_rate(extra),
            CombinedWeights::NONE
        );
    }

    /// A pool's sample splats what a large step of the same path splats,
    /// bit for bit, and nothing when it carries no light.
    #[test]
    fn a_pool_sample_splats_as_its_large_step() {
        use crate::mh::Splat;
        #[derive(Default)]
        struct Record(heapless::Vec<(Vec2, Vec3), 4>);
        impl Splat for Record {
            fn splat(&mut self, _: Vec2, _: Vec3) {
                unreachable!("independent samples only")
            }
            fn splat_independent(&mut self, film: Vec2, value: Vec3) {
                self.0.push((film, value)).unwrap();
            }
        }
        let mut path = Path::<8>::new();
        path.film = Vec2::new(3.25, 7.5);
        path.target = 0.37;
        path.color = Vec3::new(1.2, 0.9, 0.4);
        let w = CombinedWeights::new(0.5, 0.14);
        let (mut a, mut b) = (Record::default(), Record::default());
        splat_large_step(&mut a, &w, &path, 2.5);
        PoolSample::of_path(&path, 2.5).unwrap().splat(&mut b, &w);
        assert_eq!(a.0, b.0);
        assert_eq!(a.0.len(), 1);
        assert!(PoolSample::of_path(&path, 0.0).is_none());
        path.target = 0.0;
        assert!(PoolSample::of_path(&path, 2.5).is_none());
    }
}
