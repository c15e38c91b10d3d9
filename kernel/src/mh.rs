//! Metropolis–Hastings pieces shared by every chain (path-space MLT, primary
//! sample space MLT, each replica level): the acceptance probability, the
//! film a chain splats into, the normalization constant b, and per-proposal
//! statistics.

use glam::{Vec2, Vec3};

/// Where a chain's expected values go: the host's film, or an embedder's own
/// framebuffer. `film` is a raster position (see [`crate::Camera`]); `value`
/// is RGB, already weighted. Implementations accumulate; the image is
/// `N_pixels · b / M · accumulated` (METHOD.md §6), applied when resolving.
pub trait Splat {
    fn splat(&mut self, film: Vec2, value: Vec3);
}

/// A `Splat` that throws everything away (bootstrap, burn-in, tests).
pub struct NoSplat;

impl Splat for NoSplat {
    fn splat(&mut self, _film: Vec2, _value: Vec3) {}
}

/// `min(1, ratio)` for a Metropolis–Hastings ratio
/// `f(x') T(x'→x) / (f(x) T(x→x'))`, computed from its four factors so that
/// no intermediate overflows: the result is always in [0, 1] and never NaN.
/// A proposal whose target is 0, NaN or infinite gets 0; a current state
/// whose target is 0 (which the chains never allow) gets 1.
pub fn acceptance(f_current: f32, t_forward: f32, f_proposed: f32, t_reverse: f32) -> f32 {
    if !(f_proposed.is_finite() && f_proposed > 0.0 && t_reverse.is_finite() && t_reverse > 0.0) {
        return 0.0;
    }
    let denominator = f_current as f64 * t_forward as f64;
    if !(denominator.is_finite() && denominator > 0.0) {
        return if denominator.is_finite() { 1.0 } else { 0.0 };
    }
    let a = (f_proposed as f64 * t_reverse as f64) / denominator;
    if a.is_nan() { 0.0 } else { a.min(1.0) as f32 }
}

/// Counts for one proposal type.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ProposalStats {
    pub proposed: u64,
    pub accepted: u64,
    /// Proposals whose contribution was 0, NaN or infinite (or that could not
    /// be built: missed geometry, outside the film), rejected outright.
    pub rejected_zero: u64,
}

impl ProposalStats {
    pub fn acceptance_rate(&self) -> f64 {
        if self.proposed == 0 {
            0.0
        } else {
            self.accepted as f64 / self.proposed as f64
        }
    }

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
    pub count: u64,
    pub sum: f64,
    pub sum_sq: f64,
}

impl NormalizationEstimate {
    pub fn add(&mut self, weight: f32) {
        let w = if weight.is_finite() && weight > 0.0 {
            weight as f64
        } else {
            0.0
        };
        self.count += 1;
        self.sum += w;
        self.sum_sq += w * w;
    }

    pub fn merge(&mut self, other: &NormalizationEstimate) {
        self.count += other.count;
        self.sum += other.sum;
        self.sum_sq += other.sum_sq;
    }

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

    pub fn relative_standard_error(&self) -> f64 {
        let m = self.mean();
        if m > 0.0 {
            self.standard_error() / m
        } else {
            f64::INFINITY
        }
    }
}

/// Weighted reservoir of one: after offering candidates with weights w_i,
/// holds candidate i with probability w_i / Σw — the resampling of a
/// bootstrap pool without storing the pool (METHOD.md §6, start-up bias).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Reservoir {
    pub total_weight: f64,
}

impl Reservoir {
    /// Offers a candidate of weight `w`; true when it replaces the held one.
    /// `u` is a fresh uniform in [0, 1).
    pub fn offer(&mut self, w: f32, u: f32) -> bool {
        if !(w.is_finite() && w > 0.0) {
            return false;
        }
        self.total_weight += w as f64;
        (u as f64) * self.total_weight < w as f64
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
            f32::INFINITY,
            f32::NAN,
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
        assert_eq!(acceptance(1.0, 1.0, f32::NAN, 1.0), 0.0);
        assert_eq!(acceptance(1.0, 1.0, f32::INFINITY, 1.0), 0.0);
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
            for (i, w) in [1.0f32, 2.0, 5.0].iter().enumerate() {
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
        for w in [1.0, 3.0, 0.0, f32::NAN] {
            b.add(w);
        }
        assert_eq!(b.count, 4);
        assert_eq!(b.mean(), 1.0);
        // sample variance of (1, 3, 0, 0) = 2, standard error sqrt(2/4).
        assert!((b.standard_error() - 0.5f64.sqrt()).abs() < 1e-12);
    }
}
