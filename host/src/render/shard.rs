//! Shards: one render's work split over processes (or machines) so that
//! merging their parts gives the image one process would have made.
//!
//! Under a per-pixel budget a render's image is a function of its seed and
//! its *lanes*: lane t of a render on T threads is what thread t of a
//! single run does (chains i ≡ t mod T, or passes p ≡ t mod T), summed into
//! a film of its own in a fixed order. Shard I of N runs a contiguous block
//! of the lanes and keeps each lane's film and sums apart; the merge
//! combines all lanes in lane order exactly as the single run does. So the
//! thread count of a sharded render is that of the whole render, every
//! shard is given the same one, and there can be at most as many shards as
//! lanes.

use crate::{Error, Result};
use std::fmt;
use std::ops::Range;

/// Shard `index` of `count` (`index < count`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub struct Shard {
    pub index: u32,
    pub count: u32,
}

/// More shards than anyone has machines for, and few enough that a part's
/// lane lists stay small.
pub const MAX_SHARDS: u32 = 1 << 20;

impl Shard {
    /// `I/N`, as the command line gives it.
    pub fn parse(s: &str) -> Result<Shard> {
        let bad = |why: &str| Error::InvalidValue(format!("{s:?} is not a shard I/N: {why}"));
        let (i, n) = s.split_once('/').ok_or_else(|| {
            bad("expected the shard's index, a slash and the shard count, e.g. 0/4")
        })?;
        let number = |v: &str, what: &str| {
            v.trim()
                .parse::<u32>()
                .map_err(|_| bad(&format!("{what} {v:?} is not a whole number")))
        };
        let (index, count) = (number(i, "index")?, number(n, "count")?);
        if count == 0 || count > MAX_SHARDS {
            return Err(bad(&format!(
                "the shard count must be between 1 and {MAX_SHARDS}"
            )));
        }
        if index >= count {
            return Err(bad(&format!(
                "shards are numbered 0 to {} (count {count}), not {index}",
                count - 1
            )));
        }
        Ok(Shard { index, count })
    }

    /// This shard's block of `lanes` lanes; at least one lane when
    /// `count <= lanes` ([`Shard::check_lanes`]).
    pub fn lanes(&self, lanes: usize) -> Range<usize> {
        let block = |i: u32| (i as u64 * lanes as u64 / self.count as u64) as usize;
        block(self.index)..block(self.index + 1)
    }

    /// Refuses more shards than a render of `lanes` lanes has; `what`
    /// says where the lanes come from and `more` how to get more of them.
    pub fn check_lanes(&self, lanes: usize, what: &str, more: &str) -> Result<()> {
        if (self.count as usize) > lanes {
            return Err(Error::InvalidValue(format!(
                "--shard {self}: {what} has {lanes} lane{} of work, too few for {} shards; \
                 {more}",
                if lanes == 1 { "" } else { "s" },
                self.count,
            )));
        }
        Ok(())
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_parse_and_cover_the_lanes_once() {
        assert_eq!(Shard::parse("2/4").unwrap(), Shard { index: 2, count: 4 });
        for bad in ["3/2", "0/0", "4/4", "1", "a/2", "-1/2", "1/", "/3", "1/2/3"] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
        for lanes in 1..20 {
            for count in 1..=lanes as u32 {
                let mut covered = Vec::new();
                for index in 0..count {
                    let r = Shard { index, count }.lanes(lanes);
                    assert!(!r.is_empty(), "{index}/{count} of {lanes}");
                    covered.extend(r);
                }
                assert_eq!(covered, (0..lanes).collect::<Vec<_>>());
            }
        }
    }
}
