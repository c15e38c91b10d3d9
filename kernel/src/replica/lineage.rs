//! Where level 0's paths come from: its own chain, or the ladder.
//!
//! A swap changes the picture only when it brings level 0 a path that a
//! relaxed level has changed: a path that went up and came back untouched
//! is level 0's own. Each level's path carries its *origin*: the hottest
//! level that has drawn or moved it since level 0 last drew a path of its
//! own (a large step). Level 0's perturbations keep it (they move the path
//! the ladder brought), swaps carry it along. Level 0's moves counted by
//! the origin of the path they start from give the share of its chain's
//! time, and with the paper's estimator of its picture (every step splats
//! the same energy), that each level of the ladder is responsible for
//! (docs/method.md §19): a level close to the real scene hands down paths
//! level 0 could have found itself, the top level's are what the paper's
//! relaxation is for.

use crate::chain::ChainStats;
use crate::mlt::MltStats;

/// Level 0's moves by the origin of the path they start from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LineageStats<const L: usize> {
    /// `level0_moves[j]`: level 0's within-level moves made from a path
    /// whose origin is level j (0: level 0's own).
    pub level0_moves: [u64; L],
    /// Accepted swaps that brought level 0 a path of a relaxed origin.
    pub arrivals: u64,
}

impl<const L: usize> Default for LineageStats<L> {
    fn default() -> Self {
        LineageStats {
            level0_moves: [0; L],
            arrivals: 0,
        }
    }
}

impl<const L: usize> LineageStats<L> {
    /// Level 0's within-level moves.
    pub fn moves(&self) -> u64 {
        self.level0_moves.iter().sum()
    }

    /// The share of level 0's moves made from paths of origin `level` or
    /// hotter (0 before the first move): `share_from(1)` is all the ladder
    /// brought.
    pub fn share_from(&self, level: usize) -> f64 {
        let moves = self.moves();
        if moves == 0 {
            return 0.0;
        }
        let from: u64 = self.level0_moves.iter().skip(level).sum();
        from as f64 / moves as f64
    }

    /// The counters the sweep keeps ([`crate::replica::Replicas::lineage`]).
    pub fn counters(&mut self) -> LineageCounters<'_> {
        LineageCounters {
            level0_moves: &mut self.level0_moves,
            arrivals: &mut self.arrivals,
        }
    }
}

impl<const L: usize> ChainStats for LineageStats<L> {
    fn merge(&mut self, other: &Self) {
        for (m, o) in self.level0_moves.iter_mut().zip(&other.level0_moves) {
            *m += o;
        }
        self.arrivals += other.arrivals;
    }
}

/// An ensemble's lineage record as the sweep sees it, whatever its
/// capacity: every level's path's origin and the statistics they feed.
pub struct Lineage<'a> {
    /// `origins[k]`: the origin of level k's path.
    pub origins: &'a mut [u8],
    /// The statistics' counters.
    pub counters: LineageCounters<'a>,
}

/// [`LineageStats`] by reference.
pub struct LineageCounters<'a> {
    level0_moves: &'a mut [u64],
    arrivals: &'a mut u64,
}

/// The origins of a freshly started ensemble: each level drew (or adopted)
/// its starting path there.
pub(crate) fn fresh<const L: usize>() -> [u8; L] {
    core::array::from_fn(origin_of)
}

/// Level k as an origin (a ladder of more than 255 levels counts its
/// hottest as 255).
fn origin_of(k: usize) -> u8 {
    k.min(usize::from(u8::MAX)) as u8
}

/// After a within-level move at level `k`: `accepted` of its moves
/// accepted so far before and after it, as (all, large steps). Counts a
/// level-0 move by the origin of the path it started from.
pub(crate) fn after_move(lineage: Lineage<'_>, k: usize, before: (u64, u64), after: (u64, u64)) {
    let Some(origin) = lineage.origins.get_mut(k) else {
        return;
    };
    if k == 0 {
        let counters = lineage.counters;
        if let Some(n) = counters.level0_moves.get_mut(usize::from(*origin)) {
            *n += 1;
        }
        if after.1 > before.1 {
            *origin = 0;
        }
    } else if after.0 > before.0 {
        *origin = (*origin).max(origin_of(k));
    }
}

/// After an accepted swap of levels k and k + 1: the origins travel with
/// the paths.
pub(crate) fn after_swap(lineage: Lineage<'_>, k: usize) {
    let origins = lineage.origins;
    if k + 1 >= origins.len() {
        return;
    }
    origins.swap(k, k + 1);
    if k == 0 && origins[0] > 0 {
        *lineage.counters.arrivals += 1;
    }
}

/// A level's accepted moves so far: (all, the large steps among them).
pub(crate) fn accepted(stats: &MltStats) -> (u64, u64) {
    let large = stats.large_step.accepted;
    let all = large + stats.perturbation.accepted + stats.path_perturbation.accepted;
    (all, large)
}
