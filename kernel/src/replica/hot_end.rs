//! The ladder's hot end chosen by the light each level keeps
//! (docs/method.md §8, "Where the ladder breaks").
//!
//! The paper relaxes every level down to n = 2 on the premise that a
//! hotter level is an easier version of the same picture. Where glossy
//! surfaces guide the light (a mirror duct, a polished light pipe),
//! relaxing them puts the light out instead: b_k, the light a level's
//! paths carry, falls by orders of magnitude, and a level that dark hands
//! level 0 paths it rejects while costing a move per sweep. The cut keeps
//! the levels down to the first dark one, so that the ladder stops where
//! its premise stops holding and is the paper's wherever it holds.

use super::Ladder;

/// The default share of b_0 below which a level counts as dark.
/// `light-duct` keeps 0.3–1.7 b_0 (in a probe's noisy estimates) down to
/// n ≈ 32 and falls to 0.07–0.4 b_0 one level hotter, 0.001 at n = 2;
/// `paper` keeps 0.95–1.2 b_0 on every level (docs/method.md §8).
pub const DEFAULT_DARK_SHARE: f64 = 0.5;

/// A level is dark only when its estimate plus this many standard errors
/// is below the share: a relaxed level's b_k comes from few draws that
/// carry its light (a sixteenth of level 0's), and a low estimate alone
/// would cut bright levels by chance.
pub const DARK_STANDARD_ERRORS: f64 = 2.0;

impl<const L: usize> Ladder<L> {
    /// This ladder without its dark hot end: the longest run of levels
    /// ending at the hottest whose b_k is clearly below `share` · b_0
    /// (`b[k]` + [`DARK_STANDARD_ERRORS`] · `standard_errors[k]` below it,
    /// `b[k]` level k's estimate). A dark level with a bright one hotter
    /// stays: light does not come back as the glossiness is relaxed
    /// further, so one of the two estimates is noise, and cutting only
    /// the run at the end keeps every level that may be bright. Level 0
    /// always stays; so does the whole ladder when b_0 is not a positive
    /// number (nothing to compare with) or an estimate is missing.
    pub fn cut_where_dark(&self, b: &[f64], standard_errors: &[f64], share: f64) -> Ladder<L> {
        let m = self.levels();
        let b0 = b.first().copied().unwrap_or(f64::NAN);
        let keep = if b.len() < m || standard_errors.len() < m || !(b0 > 0.0 && b0.is_finite()) {
            m
        } else {
            // NaN (no draws) is not evidence of darkness: only a measured
            // bound below the share cuts.
            let dark = |k: usize| b[k] + DARK_STANDARD_ERRORS * standard_errors[k] < share * b0;
            (1..m).rev().take_while(|&k| dark(k)).last().unwrap_or(m)
        };
        Ladder {
            max_glossiness: self.max_glossiness,
            glossiness: self.glossiness.iter().copied().take(keep).collect(),
            rough_weights: self.rough_weights.iter().copied().take(keep).collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper() -> Ladder<24> {
        Ladder::paper(Some(1000.0))
    }

    const EXACT: [f64; 10] = [0.0; 10];

    #[test]
    fn bright_levels_keep_the_paper_ladder() {
        let l = paper();
        let b = [
            0.14, 0.138, 0.138, 0.143, 0.145, 0.142, 0.147, 0.161, 0.157, 0.127,
        ];
        assert_eq!(l.cut_where_dark(&b, &EXACT, DEFAULT_DARK_SHARE), l);
    }

    #[test]
    fn the_dark_run_at_the_hot_end_goes() {
        let l = paper();
        // light-duct's pattern: bright to n ≈ 32 (level 5), dark from n ≈ 16.
        let b = [1.0, 1.1, 0.9, 1.2, 0.8, 0.85, 0.12, 0.07, 0.01, 1.6e-4];
        let cut = l.cut_where_dark(&b, &EXACT, DEFAULT_DARK_SHARE);
        assert_eq!(cut.levels(), 6);
        assert_eq!(&cut.glossiness[..], &l.glossiness[..6]);
        assert_eq!(cut.max_glossiness, l.max_glossiness);
        // Level 0 stays however dark the rest.
        let mut dark = [0.0; 10];
        dark[0] = 1.0;
        assert_eq!(l.cut_where_dark(&dark, &EXACT, 0.5).levels(), 1);
    }

    #[test]
    fn a_dark_level_below_a_bright_one_stays() {
        let l = paper();
        // Level 4 low by chance (a probe of light-duct, seed 3): the run of
        // dark levels at the end starts at 6.
        let b = [1.0, 0.44, 0.71, 0.9, 0.13, 0.81, 0.11, 0.008, 0.009, 0.0];
        assert_eq!(l.cut_where_dark(&b, &EXACT, 0.5).levels(), 6);
    }

    #[test]
    fn a_low_estimate_with_a_wide_error_is_not_dark() {
        let l = paper();
        let b = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 0.3];
        let mut se = [0.0; 10];
        assert_eq!(l.cut_where_dark(&b, &se, 0.5).levels(), 9);
        se[9] = 0.15;
        assert_eq!(
            l.cut_where_dark(&b, &se, 0.5),
            l,
            "0.3 + 2 · 0.15 is not below 0.5"
        );
    }

    #[test]
    fn nothing_to_compare_with_keeps_every_level() {
        let l = paper();
        let dark = [0.0; 10];
        assert_eq!(l.cut_where_dark(&dark, &EXACT, 0.5), l);
        let nan = [f64::NAN; 10];
        assert_eq!(l.cut_where_dark(&nan, &EXACT, 0.5), l);
        assert_eq!(
            l.cut_where_dark(&[1.0, 0.1], &EXACT, 0.5),
            l,
            "b shorter than the ladder"
        );
        let mut unmeasured = [1.0; 10];
        unmeasured[9] = f64::NAN;
        assert_eq!(l.cut_where_dark(&unmeasured, &EXACT, 0.5), l);
    }
}
