//! Metropolis–Hastings pieces shared by every chain (path-space MLT, primary
//! sample space MLT, each replica level): the one acceptance probability
//! (within-level moves and swaps alike), the film a chain splats into, the
//! normalization constant b, and per-proposal statistics.

use glam::{Vec2, Vec3};

/// Where a chain's expected values go: the host's film, or an embedder's own
/// framebuffer. `film` is a raster position (see [`crate::Camera`]); `value`
/// is RGB, already weighted. Implementations accumulate; the image is
/// `N_pixels · b / M · accumulated` (docs/method.md §6;
/// [`NormalizationEstimate::image_scale`]), applied when resolving.
pub trait Splat {
    /// Adds `value` at raster position `film`.
    fn splat(&mut self, film: Vec2, value: Vec3);

    /// Adds `value`, an independent sample's, at raster position `film` to
    /// a second accumulator: its pixels are N_pixels / M times its sums,
    /// without the factor b of [`Splat::splat`]'s (large steps combined
    /// with the chain, [`crate::Estimator::Combined`]; a driver that never
    /// asks for that estimator receives none).
    fn splat_independent(&mut self, film: Vec2, value: Vec3);
}

/// A `Splat` that throws everything away (bootstrap, burn-in, tests).
pub struct NoSplat;

impl Splat for NoSplat {
    fn splat(&mut self, _film: Vec2, _value: Vec3) {}
    fn splat_independent(&mut self, _film: Vec2, _value: Vec3) {}
}

/// `min(1, ratio)` for a Metropolis–Hastings ratio
/// `f(x') T(x'→x) / (f(x) T(x→x'))`, computed as a product of two ratios so
/// that no intermediate overflows for any targets and densities f64 holds:
/// the result is always in [0, 1] and never NaN. A proposal whose target is
/// 0, NaN or infinite gets 0; a current state whose target is 0 (which the
/// chains never allow) gets 1.
///
/// Every acceptance of the kernel is this one: a perturbation passes its
/// density ratio as `t_reverse` with `t_forward` = 1, and a swap of levels
/// a and b (eq. 4) is `acceptance(f_a(X_a), f_b(X_b), f_a(X_b), f_b(X_a))`,
/// the other level's target standing in for the proposal densities.
pub fn acceptance(f_current: f64, t_forward: f64, f_proposed: f64, t_reverse: f64) -> f32 {
    let valid = |x: f64| x.is_finite() && x > 0.0;
    if !(valid(f_proposed) && valid(t_reverse)) {
        return 0.0;
    }
    if !(valid(f_current) && valid(t_forward)) {
        return if f_current.is_finite() && t_forward.is_finite() {
            1.0
        } else {
            0.0
        };
    }
    ratio_of_products(f_proposed, t_reverse, f_current, t_forward).min(1.0) as f32
}

/// (n₁ n₂) / (d₁ d₂) for positive finite arguments, without spurious
/// overflow or underflow: as two ratios when that stays in f64's normal
/// range (exact to a few ulps), else in the log domain (targets 10³⁰⁰ apart,
/// e.g. one path at a near-mirror peak of several levels); the result
/// saturates to ∞ or 0 only when the true value is out of range.
pub fn ratio_of_products(n1: f64, n2: f64, d1: f64, d2: f64) -> f64 {
    let r = (n1 / d1) * (n2 / d2);
    if r.is_finite() && r >= f64::MIN_POSITIVE {
        return r;
    }
    libm::exp((libm::log(n1) - libm::log(d1)) + (libm::log(n2) - libm::log(d2)))
}

/// Counts for one proposal type.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ProposalStats {
    /// Proposals made.
    pub proposed: u64,
    /// Proposals accepted.
    pub accepted: u64,
    /// Proposals whose contribution was 0, NaN or infinite (or that could not
    /// be built: missed geometry, outside the film), rejected outright.
    pub rejected_zero: u64,
}

impl ProposalStats {
    /// accepted / proposed (0 before the first proposal).
    pub fn acceptance_rate(&self) -> f64 {
        if self.proposed == 0 {
            0.0
        } else {
            self.accepted as f64 / self.proposed as f64
        }
    }

    /// Adds `other`'s counts to these.
    pub fn merge(&mut self, other: &ProposalStats) {
        self.proposed += other.proposed;
        self.accepted += other.accepted;
        self.rejected_zero += other.rejected_zero;
    }
}

/// Running estimate of b = ∫ f* dμ as the mean of f*(y)/p(y) over
/// independent samples y (zeros included), with its standard error. Kept in
/// f64: a long render adds 10⁹ terms.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct NormalizationEstimate {
    /// Samples added, zeros included.
    pub count: u64,
    /// Σ f*/p.
    pub sum: f64,
    /// Σ (f*/p)², for the standard error.
    pub sum_sq: f64,
}

impl NormalizationEstimate {
    /// Adds one sample f*/p (0, NaN or infinite count as 0).
    pub fn add(&mut self, weight: f64) {
        let w = if weight.is_finite() && weight > 0.0 {
            weight
        } else {
            0.0
        };
        self.count += 1;
        self.sum += w;
        self.sum_sq += w * w;
    }

    /// Pools `other`'s samples with these.
    pub fn merge(&mut self, other: &NormalizationEstimate) {
        self.count += other.count;
        self.sum += other.sum;
        self.sum_sq += other.sum_sq;
    }

    /// The estimate of b (0 before the first sample).
    pub fn mean(&self) -> f64 {
        if self.count == 0 {
            0.0
        } else {
            self.sum / self.count as f64
        }
    }

    /// Standard error of the mean.
    pub fn standard_error(&self) -> f64 {
        if self.count < 2 {
            return f64::INFINITY;
        }
        let n = self.count as f64;
        let mean = self.sum / n;
        let var = (self.sum_sq / n - mean * mean).max(0.0) * n / (n - 1.0);
        libm::sqrt(var / n)
    }

    /// Standard error over mean (∞ while the mean is 0).
    pub fn relative_standard_error(&self) -> f64 {
        let m = self.mean();
        if m > 0.0 {
            self.standard_error() / m
        } else {
            f64::INFINITY
        }
    }

    /// The factor N_pixels · b / M that turns accumulated splats into pixel
    /// values (docs/method.md §6), M being the picture-making steps of every
    /// chain ([`crate::Chain::step`]'s returns summed); 0 before any step.
    pub fn image_scale(&self, pixels: u64, steps: u64) -> f64 {
        if steps > 0 {
            pixels as f64 * self.mean() / steps as f64
        } else {
            0.0
        }
    }
}

/// Weighted reservoir of one: after offering candidates with weights w_i,
/// holds candidate i with probability w_i / Σw — the resampling of a
/// bootstrap pool without storing the pool (docs/method.md §6, start-up bias).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Reservoir {
    /// Σ w of the candidates offered so far.
    pub total_weight: f64,
}

impl Reservoir {
    /// Offers a candidate of weight `w`; true when it replaces the held one.
    /// `u` is a fresh uniform in [0, 1).
    pub fn offer(&mut self, w: f64, u: f32) -> bool {
        if !(w.is_finite() && w > 0.0) {
            return false;
        }
        self.total_weight += w;
        (u as f64) * self.total_weight < w
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn acceptance_is_a_probability_for_extreme_inputs() {
        let values = [
            0.0,
            1e-38,
            1e-30,
            1.0,
            1e30,
            3e38,
            1e300,
            f64::MAX,
            f64::INFINITY,
            f64::NAN,
            -1.0,
        ];
        for &a in &values {
            for &b in &values {
                for &c in &values {
                    for &d in &values {
                        let p = acceptance(a, b, c, d);
                        assert!((0.0..=1.0).contains(&p), "{a} {b} {c} {d} -> {p}");
                    }
                }
            }
        }
        assert_eq!(acceptance(1.0, 1.0, 0.5, 1.0), 0.5);
        assert_eq!(acceptance(1e-30, 1.0, 1e30, 1.0), 1.0);
        assert_eq!(acceptance(1e30, 1.0, 1e-30, 1.0), 1e-60f64 as f32);
        assert_eq!(acceptance(1.0, 1.0, f64::NAN, 1.0), 0.0);
        assert_eq!(acceptance(1.0, 1.0, f64::INFINITY, 1.0), 0.0);
        // Targets beyond f32 (near-mirror paths) keep exact ratios.
        assert_eq!(acceptance(4e300, 1e-200, 1e300, 2e-200), 0.5);
        assert_eq!(acceptance(f64::MAX, f64::MAX, f64::MAX, f64::MAX), 1.0);
    }

    #[test]
    fn reservoir_picks_in_proportion_to_weight() {
        // Three candidates of weights 1, 2, 5, offered many times with a
        // simple LCG: the held one's frequencies match 1/8, 2/8, 5/8 within
        // 4 binomial standard errors.
        let mut counts = [0u32; 3];
        let mut x = 12345u32;
        let mut next = || {
            x = x.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (x >> 8) as f32 / 16_777_216.0
        };
        let trials = 40_000;
        for _ in 0..trials {
            let mut r = Reservoir::default();
            let mut held = usize::MAX;
            for (i, w) in [1.0f64, 2.0, 5.0].iter().enumerate() {
                if r.offer(*w, next()) {
                    held = i;
                }
            }
            counts[held] += 1;
        }
        for (i, p) in [1.0 / 8.0, 2.0 / 8.0, 5.0 / 8.0].iter().enumerate() {
            let sigma = (p * (1.0 - p) / trials as f64).sqrt();
            let freq = counts[i] as f64 / trials as f64;
            assert!((freq - p).abs() < 4.0 * sigma, "{i}: {freq} vs {p}");
        }
    }

    #[test]
    fn normalization_estimate_mean_and_error() {
        let mut b = NormalizationEstimate::default();
        for w in [1.0, 3.0, 0.0, f64::NAN] {
            b.add(w);
        }
        assert_eq!(b.count, 4);
        assert_eq!(b.mean(), 1.0);
        // sample variance of (1, 3, 0, 0) = 2, standard error sqrt(2/4).
        assert!((b.standard_error() - 0.5f64.sqrt()).abs() < 1e-12);
    }
}
