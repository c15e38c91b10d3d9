//! A ladder placed by feedback on swap acceptance (docs/method.md §8,
//! "Ladder and swap schedule").
//!
//! Only swap attempts where one of the two paths has a glossy vertex say
//! anything about the spacing: a path without one has the same f* at every
//! level and is always swapped, so the overall rate levels off at the share
//! of such paths however sparse the ladder is. [`GlossySwapStats`] counts
//! the others, and [`place`] respaces the ladder from them.
//!
//! The model: a swap between levels at ln n = x and x − Δ is accepted with
//! probability exp(−∫ λ(x) dx) over the gap, with λ ≥ 0 a barrier density
//! over ln n. For small gaps 1 − exp(−λΔ) ≈ λΔ is the rejection rate's usual
//! linear growth in the gap (the "communication barrier" of Syed et al.
//! 2021); for large gaps it saturates at 1 instead of going past it. Each
//! measured pair gives a constant λ over its own gap, so the cumulative
//! barrier Λ is piecewise linear in ln n, and levels placed at equal steps
//! of Λ all have the same predicted acceptance.

use super::Ladder;

/// The glossy swap acceptance the feedback aims at by default, in the
/// middle of the usual 0.2–0.4 band.
pub const DEFAULT_SWAP_TARGET: f64 = 0.3;

/// A measured rate below this counts as this: a pair that accepted nothing
/// in its attempts still has a finite barrier (−ln 10⁻³ ≈ 6.9, about six
/// gaps at the default target), so that the ladder is split, not blown up.
pub const MIN_MEASURED_RATE: f64 = 1e-3;

/// Swap attempts between two neighbouring levels where at least one of the
/// two paths has a vertex with a glossy lobe, and the sum of their
/// acceptance probabilities (its mean has less variance than the share
/// accepted).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct GlossySwapStats {
    /// Attempts counted.
    pub attempts: u64,
    /// Σ a over them.
    pub acceptance: f64,
}

impl GlossySwapStats {
    /// Counts one attempt accepted with probability `a`.
    pub fn add(&mut self, a: f32) {
        self.attempts += 1;
        self.acceptance += f64::from(a);
    }

    /// Adds `other`'s attempts to these.
    pub fn merge(&mut self, other: &GlossySwapStats) {
        self.attempts += other.attempts;
        self.acceptance += other.acceptance;
    }

    /// The mean acceptance probability, NaN before the first attempt (what
    /// [`place`] reads as "not measured").
    pub fn rate(&self) -> f64 {
        if self.attempts == 0 {
            f64::NAN
        } else {
            self.acceptance / self.attempts as f64
        }
    }
}

/// A ladder chosen by [`place`].
#[derive(Clone, Debug, PartialEq)]
pub struct Placement<const L: usize> {
    /// n_k per level, level 0 first.
    pub glossiness: heapless::Vec<f32, L>,
    /// The model's acceptance for every pair of the new ladder; NaN when the
    /// ladder was returned unchanged (nothing to place, or nothing measured).
    pub predicted_rate: f64,
}

/// A new ladder from `glossiness` (a ladder's n_k, strictly decreasing,
/// level 0 first) and `rates[k]`, the glossy swap acceptance measured
/// between levels k and k + 1 (NaN: not measured; clamped to
/// [[`MIN_MEASURED_RATE`], 1]). The ends are kept; the number of gaps is the
/// one whose equal share of the total barrier is predicted to be accepted
/// closest to `target` (clamped to (0, 1); NaN takes
/// [`DEFAULT_SWAP_TARGET`]), at least one and at most L − 1. A pair not
/// measured gets the mean barrier density of the measured ones. A ladder of
/// fewer than two levels, with a value that is not finite and positive, not
/// strictly decreasing, or without any measured pair comes back unchanged
/// (truncated to L levels).
pub fn place<const L: usize>(glossiness: &[f32], rates: &[f64], target: f64) -> Placement<L> {
    let unchanged = Placement {
        glossiness: glossiness.iter().copied().take(L).collect(),
        predicted_rate: f64::NAN,
    };
    let m = glossiness.len();
    let valid = m >= 2
        && L >= 2
        && m - 1 <= L
        && glossiness.iter().all(|n| n.is_finite() && *n > 0.0)
        && glossiness.windows(2).all(|w| w[0] > w[1]);
    if !valid {
        return unchanged;
    }
    let target = if target.is_nan() {
        DEFAULT_SWAP_TARGET
    } else {
        target.clamp(1e-6, 1.0 - 1e-6)
    };
    let x = |k: usize| libm::log(f64::from(glossiness[k]));
    let gaps = m - 1;
    // Per gap: its width in ln n and its barrier (NaN: not measured).
    let mut barrier = [f64::NAN; L];
    let (mut measured_barrier, mut measured_width) = (0.0, 0.0);
    for (k, slot) in barrier.iter_mut().take(gaps).enumerate() {
        let r = rates.get(k).copied().unwrap_or(f64::NAN);
        if !r.is_nan() {
            let b = -libm::log(r.clamp(MIN_MEASURED_RATE, 1.0));
            *slot = b;
            measured_barrier += b;
            measured_width += x(k) - x(k + 1);
        }
    }
    if measured_width <= 0.0 {
        return unchanged;
    }
    let density = measured_barrier / measured_width;
    let mut total = 0.0;
    for (k, b) in barrier.iter_mut().take(gaps).enumerate() {
        if b.is_nan() {
            *b = density * (x(k) - x(k + 1));
        }
        total += *b;
    }
    let per_gap = -libm::log(target);
    let g = if total > 0.0 {
        let lower = libm::floor(total / per_gap).max(1.0);
        let miss = |g: f64| (libm::exp(-total / g) - target).abs();
        let g = if miss(lower + 1.0) < miss(lower) {
            lower + 1.0
        } else {
            lower
        };
        (g as usize).clamp(1, L - 1)
    } else {
        1
    };
    let mut out: heapless::Vec<f32, L> = heapless::Vec::new();
    let _ = out.push(glossiness[0]);
    let last = glossiness[m - 1];
    // Levels j = 1 … g − 1 at cumulative barrier j·total/g, interpolated
    // linearly in ln n within the gap where Λ crosses it.
    let (mut k, mut below) = (0, 0.0);
    for j in 1..g {
        let want = total * j as f64 / g as f64;
        while k + 1 < gaps && below + barrier[k] < want {
            below += barrier[k];
            k += 1;
        }
        let t = if barrier[k] > 0.0 {
            ((want - below) / barrier[k]).clamp(0.0, 1.0)
        } else {
            1.0
        };
        let n = libm::exp(x(k) - t * (x(k) - x(k + 1))) as f32;
        // f32 rounding may bring close levels together: such a level is
        // dropped, so that the ladder stays strictly decreasing.
        if out.last().is_some_and(|&p| n < p) && n > last {
            let _ = out.push(n);
        }
    }
    let _ = out.push(last);
    Placement {
        predicted_rate: libm::exp(-total / (out.len() - 1) as f64),
        glossiness: out,
    }
}

impl<const L: usize> Ladder<L> {
    /// This ladder respaced by [`place`] from the glossy swap acceptance
    /// measured on it, and the acceptance predicted for every new pair.
    pub fn placed_by_feedback(&self, rates: &[f64], target: f64) -> (Ladder<L>, f64) {
        let p = place::<L>(&self.glossiness, rates, target);
        (
            Ladder {
                max_glossiness: self.max_glossiness,
                glossiness: p.glossiness,
                rough_weights: heapless::Vec::new(),
            },
            p.predicted_rate,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper() -> Ladder<24> {
        Ladder::paper(Some(1000.0))
    }

    fn check_ladder(p: &Placement<24>, from: &[f32]) {
        let g = &p.glossiness;
        assert_eq!(g.first(), from.first(), "{g:?}");
        assert_eq!(g.last(), from.last(), "{g:?}");
        assert!(g.windows(2).all(|w| w[0] > w[1]), "not decreasing: {g:?}");
    }

    #[test]
    fn rates_at_the_target_keep_the_ladder() {
        let l = paper();
        let rates = [DEFAULT_SWAP_TARGET; 9];
        let p = place::<24>(&l.glossiness, &rates, DEFAULT_SWAP_TARGET);
        check_ladder(&p, &l.glossiness);
        assert_eq!(p.glossiness.len(), 10);
        for (a, b) in p.glossiness.iter().zip(&l.glossiness) {
            assert!((a / b - 1.0).abs() < 1e-4, "{a} vs {b}");
        }
        assert!((p.predicted_rate - DEFAULT_SWAP_TARGET).abs() < 1e-9);
    }

    #[test]
    fn all_accepted_merges_to_the_ends() {
        let l = paper();
        let p = place::<24>(&l.glossiness, &[1.0; 9], 0.3);
        check_ladder(&p, &l.glossiness);
        assert_eq!(p.glossiness.len(), 2);
        assert_eq!(p.predicted_rate, 1.0);
    }

    #[test]
    fn high_rates_merge_and_low_rates_split() {
        let l = paper();
        // Each gap carries a quarter of the target's barrier: about four of
        // them make one new gap.
        let high = libm::pow(0.3, 0.25);
        let p = place::<24>(&l.glossiness, &[high; 9], 0.3);
        check_ladder(&p, &l.glossiness);
        assert!((3..=4).contains(&p.glossiness.len()), "{:?}", p.glossiness);
        assert!(
            (0.2..=0.4).contains(&p.predicted_rate),
            "{}",
            p.predicted_rate
        );
        let low = 0.3 * 0.3;
        let p = place::<24>(&l.glossiness, &[low; 9], 0.3);
        check_ladder(&p, &l.glossiness);
        assert_eq!(p.glossiness.len(), 19, "{:?}", p.glossiness);
        assert!((p.predicted_rate - 0.3).abs() < 1e-9);
    }

    #[test]
    fn nothing_accepted_splits_up_to_the_capacity() {
        let l = paper();
        let p = place::<24>(&l.glossiness, &[0.0; 9], 0.3);
        check_ladder(&p, &l.glossiness);
        assert_eq!(p.glossiness.len(), 24);
        let small = Ladder::<4>::paper(Some(1000.0));
        let p = place::<4>(&small.glossiness, &[0.0; 3], 0.3);
        assert_eq!(p.glossiness.len(), 4);
        assert_eq!(p.glossiness.first(), small.glossiness.first());
        assert_eq!(p.glossiness.last(), small.glossiness.last());
    }

    #[test]
    fn levels_go_where_the_barrier_is() {
        let l = paper();
        // The glossy half (gaps 0–3) rejects, the rough half accepts.
        let rates = [0.05, 0.05, 0.05, 0.05, 0.95, 0.95, 0.95, 0.95, 0.95];
        let p = place::<24>(&l.glossiness, &rates, 0.3);
        check_ladder(&p, &l.glossiness);
        let mid = l.glossiness[4];
        let above = p.glossiness.iter().filter(|&&n| n > mid).count();
        let below = p.glossiness.iter().filter(|&&n| n < mid).count();
        assert!(above > 2 * below, "{:?}", p.glossiness);
    }

    #[test]
    fn the_larger_target_gives_the_denser_ladder() {
        let l = paper();
        let rates = [0.5, 0.4, 0.6, 0.3, 0.5, 0.7, 0.2, 0.5, 0.6];
        let mut previous = 0;
        for target in [0.1, 0.2, 0.3, 0.4, 0.6, 0.8] {
            let p = place::<24>(&l.glossiness, &rates, target);
            check_ladder(&p, &l.glossiness);
            assert!(
                p.glossiness.len() >= previous,
                "{target}: {:?}",
                p.glossiness
            );
            previous = p.glossiness.len();
        }
        assert!(previous > 10, "{previous}");
    }

    #[test]
    fn unmeasured_pairs_take_the_measured_density() {
        let l = paper();
        let mut rates = [0.09; 9];
        let p = place::<24>(&l.glossiness, &rates, 0.3);
        rates[3] = f64::NAN;
        rates[7] = f64::NAN;
        let q = place::<24>(&l.glossiness, &rates, 0.3);
        assert_eq!(p.glossiness.len(), q.glossiness.len());
        for (a, b) in p.glossiness.iter().zip(&q.glossiness) {
            assert!((a / b - 1.0).abs() < 1e-4, "{a} vs {b}");
        }
    }

    #[test]
    fn bad_input_comes_back_unchanged_without_panic() {
        let l = paper();
        let nothing = place::<24>(&l.glossiness, &[f64::NAN; 9], 0.3);
        assert_eq!(&nothing.glossiness[..], &l.glossiness[..]);
        assert!(nothing.predicted_rate.is_nan());
        let short = place::<24>(&l.glossiness, &[], 0.3);
        assert_eq!(&short.glossiness[..], &l.glossiness[..]);
        assert!(place::<24>(&[], &[0.5], 0.3).glossiness.is_empty());
        assert_eq!(&place::<24>(&[7.0], &[0.5], 0.3).glossiness[..], &[7.0]);
        for bad in [
            [1000.0, f32::NAN, 2.0],
            [1000.0, 2.0, 4.0],
            [f32::INFINITY, 4.0, 2.0],
            [1000.0, 4.0, 0.0],
        ] {
            let p = place::<24>(&bad, &[0.1, 0.1], 0.3);
            assert_eq!(p.glossiness.len(), 3);
            assert!(p.predicted_rate.is_nan());
        }
        for target in [f64::NAN, 0.0, 1.0, -3.0, f64::INFINITY] {
            let p = place::<24>(&l.glossiness, &[0.5, f64::INFINITY, -1.0], target);
            check_ladder(&p, &l.glossiness);
            assert!(p.predicted_rate > 0.0 && p.predicted_rate <= 1.0);
        }
        // More rates than pairs: the extra ones are not read.
        let p = place::<24>(&l.glossiness, &[0.3; 30], 0.3);
        assert_eq!(p.glossiness.len(), 10);
    }

    #[test]
    fn stats_merge_and_rate() {
        let mut s = GlossySwapStats::default();
        assert!(s.rate().is_nan());
        s.add(1.0);
        s.add(0.5);
        let mut t = GlossySwapStats::default();
        t.add(0.0);
        t.add(0.5);
        s.merge(&t);
        assert_eq!(s.attempts, 4);
        assert_eq!(s.rate(), 0.5);
        let l = paper();
        let (new, predicted) = l.placed_by_feedback(&[1.0; 9], 0.3);
        assert_eq!(new.max_glossiness, l.max_glossiness);
        assert_eq!(new.levels(), 2);
        assert_eq!(predicted, 1.0);
    }
}
