//! One bootstrap pool for a whole Metropolis render (docs/method.md §6,
//! "Start-up bias"): independent candidates drawn at every level in fixed-size batches,
//! batch i on its own PCG stream, pooled in batch order; b estimated from
//! level 0's; every chain's start state at level k resampled from the
//! pool's draws at level k with weights f*_k/p_k. A scene where one path in
//! 10⁶ carries light starts as soon as the pool as a whole has found some,
//! where one small pool per chain found none.
//!
//! Resampling keeps no pool in memory: each start slot is a weighted
//! reservoir of one (a candidate of weight w replaces the held one with
//! probability w / W, W the level's total weight so far). The slots of one
//! level see the same weights, so the slots a candidate takes are found by
//! geometric skipping, O(1 + slots taken) per candidate and level. Two
//! batches' reservoirs merge exactly: the later one's candidate wins each
//! slot with probability W_later / (W_earlier + W_later).

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use tempera_kernel::{Chain, NormalizationEstimate, PcgSampler, PoolSample, SceneQuery};

/// Candidates per batch: large enough that merging costs little, small
/// enough that a time limit or a signal is honoured within milliseconds.
pub const BATCH: u64 = 4096;
/// Batch i draws from PCG stream `POOL_STREAMS + i` of the render's seed
/// (chains use streams 0, 1, …, far below), the merges from
/// `POOL_STREAMS - 1`, starts made for levels without draws of their own
/// from `POOL_STREAMS - 2`.
const POOL_STREAMS: u64 = 1 << 40;

/// A uniform in [0, 1) with 53 random bits: slot probabilities go down to
/// 1/(pool size), far below f32's resolution near 1.
fn uniform(rng: &mut PcgSampler) -> f64 {
    let hi = (rng.next_u32() as u64) << 21;
    let lo = (rng.next_u32() >> 11) as u64;
    (hi | lo) as f64 / (1u64 << 53) as f64
}

/// `chains` weighted reservoirs of one per level.
#[derive(Clone, Debug)]
pub struct SlotReservoirs<T> {
    chains: usize,
    /// Per level: the total weight offered so far.
    totals: Vec<f64>,
    /// `slots[level * chains + chain]`.
    slots: Vec<Option<T>>,
}

impl<T: Clone> SlotReservoirs<T> {
    /// Empty reservoirs for `levels` × `chains` slots.
    pub fn new(levels: usize, chains: usize) -> Self {
        SlotReservoirs {
            chains,
            totals: vec![0.0; levels],
            slots: vec![None; levels * chains],
        }
    }

    /// Offers `candidate` with weight `w` to every slot of `level`: each
    /// takes it independently with probability w / W.
    pub fn offer(&mut self, rng: &mut PcgSampler, level: usize, w: f64, candidate: &T) {
        if !(w > 0.0 && w.is_finite()) {
            return;
        }
        self.totals[level] += w;
        let p = w / self.totals[level];
        let slots = &mut self.slots[level * self.chains..(level + 1) * self.chains];
        if p >= 1.0 {
            slots.iter_mut().for_each(|s| *s = Some(candidate.clone()));
            return;
        }
        // The run of slots skipped before the next one taken is geometric:
        // P(run ≥ j) = (1 − p)^j = P(u ≤ (1 − p)^j) for u uniform in (0, 1].
        let log_q = (-p).ln_1p();
        let mut i = 0usize;
        while i < slots.len() {
            let u = 1.0 - uniform(rng);
            let run = (u.ln() / log_q).floor();
            if run.is_nan() || run >= (slots.len() - i) as f64 {
                return;
            }
            i += run as usize;
            slots[i] = Some(candidate.clone());
            i += 1;
        }
    }

    /// Appends `later`'s offers: afterwards every slot is distributed as if
    /// it had seen this one's candidates, then `later`'s.
    pub fn merge(&mut self, later: SlotReservoirs<T>, rng: &mut PcgSampler) {
        for (level, &w_later) in later.totals.iter().enumerate() {
            if w_later <= 0.0 {
                continue;
            }
            let total = self.totals[level] + w_later;
            let p = w_later / total;
            for chain in 0..self.chains {
                let i = level * self.chains + chain;
                if let Some(c) = &later.slots[i]
                    && (self.slots[i].is_none() || uniform(rng) < p)
                {
                    self.slots[i] = Some(c.clone());
                }
            }
            self.totals[level] = total;
        }
    }

    /// Fills every empty slot of a level above 0 with the same chain's
    /// candidate one level colder, made a start of its own level by
    /// `convert(level, candidate)` (left empty where that returns false),
    /// level by level upward so that a run of empty levels inherits from
    /// the last one with draws. Returns the levels that took any.
    pub fn fill_from_colder(
        &mut self,
        mut convert: impl FnMut(usize, &mut T) -> bool,
    ) -> Vec<usize> {
        let mut filled = Vec::new();
        for level in 1..self.totals.len() {
            let mut took = false;
            for chain in 0..self.chains {
                let i = level * self.chains + chain;
                if self.slots[i].is_some() {
                    continue;
                }
                if let Some(mut c) = self.slots[i - self.chains].clone()
                    && convert(level, &mut c)
                {
                    self.slots[i] = Some(c);
                    took = true;
                }
            }
            if took {
                filled.push(level);
            }
        }
        filled
    }

    /// The first level with an empty slot.
    pub fn empty_level(&self) -> Option<usize> {
        self.slots
            .iter()
            .position(Option::is_none)
            .map(|i| i / self.chains)
    }

    /// `starts[chain][level]`, when every slot holds a candidate.
    pub fn into_starts(self) -> Option<Vec<Vec<T>>> {
        let levels = self.totals.len();
        let chains = self.chains;
        let slots: Vec<T> = self.slots.into_iter().collect::<Option<Vec<T>>>()?;
        Some(
            (0..chains)
                .map(|c| (0..levels).map(|k| slots[k * chains + c].clone()).collect())
                .collect(),
        )
    }
}

/// When a pool is big enough.
#[derive(Clone, Copy, Debug)]
pub struct PoolLimits {
    /// Exactly this many candidates (`--bootstrap`), or `None`: grow until
    /// b's relative standard error is at most `target_relative_error` and
    /// every start slot is filled, drawing at least `min` and at most `max`
    /// candidates.
    pub fixed: Option<u64>,
    /// Smallest adaptive pool.
    pub min: u64,
    /// Largest adaptive pool.
    pub max: u64,
    /// b's relative standard error to reach.
    pub target_relative_error: f64,
    /// Stop growing at this instant (a share of a time budget).
    pub deadline: Option<Instant>,
    /// The chains' start states are wanted: an adaptive pool grows until
    /// every slot is filled, and one that cannot fill them all fails. A
    /// pool drawn only for its estimates of b_k (the ladder's hot end,
    /// [`super::warmup::bright_ladder`]) returns no starts instead.
    pub starts: bool,
    /// Keep level 0's draws as independent samples for the picture
    /// ([`Pool::samples`]), where the chains splat their large steps as
    /// such ([`Chain::splats_pool_samples`]).
    pub samples: bool,
}

/// Level-0 draws of the first batches only are kept as samples
/// ([`Pool::samples`]): a pool may grow to [`super::bootstrap::MAX_BOOTSTRAP`],
/// and the samples of 2²² draws, if every one carried light, hold 128 MiB.
/// The cut is by batch index, so which draws join the picture depends on
/// the seed alone, never on what they found.
pub const MAX_SAMPLED_DRAWS: u64 = 1 << 22;

/// The pool's outcome: every chain's start states and what was learnt.
#[derive(Clone, Debug)]
pub struct Pool<T> {
    /// `starts[chain][level]` (empty when [`PoolLimits::starts`] is false).
    pub starts: Vec<Vec<T>>,
    /// b over every candidate drawn.
    pub normalization: NormalizationEstimate,
    /// `levels[k]`: b_k over the candidates drawn at level k, or, where
    /// the chains pool every level's draws ([`Pool::pooled`]), over all of
    /// them.
    pub levels: Vec<NormalizationEstimate>,
    /// The chains estimate every b_k from all levels' draws
    /// ([`Chain::pooled_level_weights`]); their b_0 is then `levels[0]`.
    pub pooled: bool,
    /// Candidates with f* > 0.
    pub light_carrying: u64,
    /// Level 0's light-carrying draws as independent samples, in batch
    /// order, when [`PoolLimits::samples`] and the chains take them (empty
    /// otherwise) …
    pub samples: Vec<PoolSample>,
    /// … out of this many level-0 draws (K: those that carried no light
    /// count too).
    pub sampled_draws: u64,
    /// Relaxed levels whose own draws left some chain without a start, so
    /// that it starts from its colder neighbour's
    /// ([`SlotReservoirs::fill_from_colder`]).
    pub started_from_colder: Vec<usize>,
    /// Wall time.
    pub elapsed: Duration,
}

/// Why a pool could not start the chains.
#[derive(Clone, Debug, PartialEq)]
pub struct PoolError {
    /// Candidates drawn.
    pub candidates: u64,
    /// Of which carried light.
    pub light_carrying: u64,
    /// Wall time spent.
    pub seconds: f64,
    /// The level no candidate could start (0 when none carried light).
    pub level: usize,
    /// The pool was cut short by a stop request.
    pub interrupted: bool,
}

impl std::fmt::Display for PoolError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let cut = if self.interrupted {
            " before it was interrupted"
        } else {
            ""
        };
        if self.light_carrying == 0 {
            write!(
                f,
                "the bootstrap found no light-carrying path in {} independent paths ({:.1} s){cut}: \
                 either no emitter is reachable from the camera within the path-length limit \
                 (--max-length), or such paths are rarer than that; try a larger --bootstrap \
                 or a longer --time",
                self.candidates, self.seconds
            )
        } else {
            write!(
                f,
                "the bootstrap's {} light-carrying paths (of {} drawn in {:.1} s){cut} could not \
                 start level {} of the ladder; try a larger --bootstrap or a longer --time",
                self.light_carrying, self.candidates, self.seconds, self.level
            )
        }
    }
}

/// Draws at each relaxed level for `count` at level 0.
fn upper_count(count: u64) -> u64 {
    (count / 16).max(16)
}

/// Batches whose relaxed levels draw [`upper_count`] when only their own
/// starts need those draws: the smallest adaptive pool's worth
/// ([`super::bootstrap::MIN_BOOTSTRAP`] at level 0; 16 batches, 4096 draws
/// per relaxed level).
const RELAXED_START_BATCHES: u64 = super::bootstrap::MIN_BOOTSTRAP / BATCH;

/// Draws at each relaxed level in batch `index` of `count` level-0 draws.
/// Chains that pool every level's draws into every b_k draw at each level
/// in a fixed proportion throughout. For the others a relaxed level's draws
/// only pick its starts, and the pool keeps growing for b (level 0's) long
/// after those are well chosen: after [`RELAXED_START_BATCHES`] batches a
/// relaxed level draws a sixteenth as many, enough to fill a start slot
/// that is still empty. The rule reads the batch index alone, so the pool
/// still depends on the seed alone, not on the thread count.
fn relaxed_count(count: u64, index: u64, pools_levels: bool) -> u64 {
    if pools_levels || index < RELAXED_START_BATCHES {
        upper_count(count)
    } else {
        (upper_count(count) / 16).max(1)
    }
}

/// What one batch found.
struct Batch<T> {
    slots: SlotReservoirs<T>,
    /// b over its level-0 draws.
    b: NormalizationEstimate,
    light_carrying: u64,
    /// b_k over each level's draws (or every level's, pooled).
    levels: Vec<NormalizationEstimate>,
    pooled: bool,
    /// Its level-0 draws as samples, when kept.
    samples: Option<Vec<PoolSample>>,
}

/// One batch on stream `POOL_STREAMS + index`: `count` candidates at level
/// 0, [`relaxed_count`] at every other level; level 0's kept as samples
/// when `keep`.
fn draw_batch<S, C>(
    scene: &S,
    config: &C::Config,
    seed: u64,
    (index, count): (u64, u64),
    chains: usize,
    keep: bool,
) -> Batch<C::Candidate>
where
    S: SceneQuery + ?Sized,
    C: Chain,
{
    let levels = C::start_levels(config).max(1);
    let mut rng = PcgSampler::new(seed, POOL_STREAMS + index);
    let mut slots = SlotReservoirs::new(levels, chains);
    let mut b = NormalizationEstimate::default();
    let mut level_b = vec![NormalizationEstimate::default(); levels];
    let mut light_carrying = 0;
    let mut candidate = C::Candidate::default();
    // The share of the batch's draws made at each level, for chains that
    // pool every level's draws into every level's b_k.
    let draws = count + upper_count(count) * (levels as u64 - 1);
    let shares: Vec<f64> = (0..levels)
        .map(|level| {
            let n = if level == 0 {
                count
            } else {
                upper_count(count)
            };
            n as f64 / draws as f64
        })
        .collect();
    let mut pooled = vec![0.0; levels];
    let mut pools_levels = false;
    let mut samples = keep.then(Vec::new);
    for level in 0..levels {
        // A relaxed level's draws only pick its starts (b is level 0's),
        // unless the chains pool them: a sixteenth of level 0's, then a
        // 256th, suffices, and what start-up bias remains decays with the
        // swaps. Level 0
        // draws first, so whether the chains pool is known by then.
        let n = if level == 0 {
            count
        } else {
            relaxed_count(count, index, pools_levels)
        };
        for _ in 0..n {
            let w = C::draw_candidate(scene, config, level, &mut rng, &mut candidate);
            if level == 0 {
                b.add(w);
                light_carrying += (w > 0.0 && w.is_finite()) as u64;
                if let Some(kept) = &mut samples
                    && let Some(sample) = C::pool_sample(config, &candidate)
                {
                    kept.push(sample);
                }
            }
            if C::pooled_level_weights(scene, config, &candidate, &shares, &mut pooled) {
                pools_levels = true;
                for (b, &w) in level_b.iter_mut().zip(&pooled) {
                    b.add(w);
                }
            } else {
                level_b[level].add(w);
            }
            slots.offer(&mut rng, level, w, &candidate);
        }
    }
    Batch {
        slots,
        b,
        light_carrying,
        levels: level_b,
        pooled: pools_levels,
        samples,
    }
}

/// Grows one pool for `chains` chains of type `C` on `threads` threads,
/// a batch per thread at a time, merged in batch order with the stopping
/// rule checked after each batch: without a deadline the pool depends on
/// the seed alone, not on the thread count.
#[allow(clippy::too_many_arguments)]
pub fn build_pool<S, C>(
    scene: &S,
    config: &C::Config,
    seed: u64,
    chains: usize,
    threads: usize,
    limits: PoolLimits,
    stop: &AtomicBool,
    progress: &(dyn Fn(f64) + Sync),
) -> Result<Pool<C::Candidate>, PoolError>
where
    S: SceneQuery + Sync + ?Sized,
    C: Chain,
    C::Config: Sync,
    C::Candidate: Send,
{
    let started = Instant::now();
    let levels = C::start_levels(config).max(1);
    let chains = chains.max(1);
    let threads = threads.max(1) as u64;
    let mut slots = SlotReservoirs::<C::Candidate>::new(levels, chains);
    let mut b = NormalizationEstimate::default();
    let mut level_b = vec![NormalizationEstimate::default(); levels];
    let mut pooled = false;
    let mut light_carrying = 0u64;
    let keeps = limits.samples && C::splats_pool_samples(config);
    let mut samples = Vec::new();
    let mut sampled_draws = 0u64;
    let mut merge_rng = PcgSampler::new(seed, POOL_STREAMS - 1);
    let wanted = limits.fixed.unwrap_or(limits.max).max(1);
    let done = |b: &NormalizationEstimate, slots: &SlotReservoirs<C::Candidate>| match limits.fixed
    {
        Some(n) => b.count >= n,
        None => {
            b.count >= limits.max
                || (b.count >= limits.min
                    && b.relative_standard_error() <= limits.target_relative_error
                    && (!limits.starts || slots.empty_level().is_none()))
        }
    };
    let mut next = 0u64;
    let mut interrupted = false;
    while !done(&b, &slots) {
        if stop.load(Ordering::Relaxed) {
            interrupted = true;
            break;
        }
        // A deadline already past (a warm-up took the budget's share)
        // still lets one round be drawn: the render then starts or says
        // what that round found, not that it drew nothing.
        if next > 0 && limits.deadline.is_some_and(|d| Instant::now() >= d) {
            break;
        }
        let round: Vec<(u64, u64)> = (next..next + threads)
            .map(|i| (i, BATCH.min(wanted.saturating_sub(i * BATCH))))
            .filter(|&(_, n)| n > 0)
            .collect();
        if round.is_empty() {
            break;
        }
        next += round.len() as u64;
        let batches = std::thread::scope(|s| {
            let handles: Vec<_> = round
                .iter()
                .map(|&(index, count)| {
                    let keep = keeps && index * BATCH < MAX_SAMPLED_DRAWS;
                    s.spawn(move || {
                        draw_batch::<S, C>(scene, config, seed, (index, count), chains, keep)
                    })
                })
                .collect();
            handles
                .into_iter()
                .map(|h| h.join().expect("bootstrap thread panicked"))
                .collect::<Vec<_>>()
        });
        for batch in batches {
            if done(&b, &slots) {
                break;
            }
            slots.merge(batch.slots, &mut merge_rng);
            b.merge(&batch.b);
            for (mine, theirs) in level_b.iter_mut().zip(&batch.levels) {
                mine.merge(theirs);
            }
            pooled |= batch.pooled;
            light_carrying += batch.light_carrying;
            if let Some(kept) = batch.samples {
                samples.extend(kept);
                sampled_draws += batch.b.count;
            }
        }
        let by_count = b.count as f64 / wanted as f64;
        let fraction = match (limits.fixed, limits.deadline) {
            (None, Some(d)) => {
                let share = d.saturating_duration_since(started).as_secs_f64();
                by_count.max(started.elapsed().as_secs_f64() / share.max(1e-9))
            }
            _ => by_count,
        };
        progress(fraction.min(1.0));
    }
    let error = |level| PoolError {
        candidates: b.count,
        light_carrying,
        seconds: started.elapsed().as_secs_f64(),
        level,
        interrupted,
    };
    if light_carrying == 0 {
        return Err(error(0));
    }
    let (starts, started_from_colder) = if limits.starts {
        // A hot level may see far less light than level 0 (light guided by
        // glossy reflection goes out when the glossiness is relaxed): its
        // chains start from the colder level's starts rather than the
        // render refusing, deterministically from a stream of their own.
        let mut fill_rng = PcgSampler::new(seed, POOL_STREAMS - 2);
        let filled = slots.fill_from_colder(|level, candidate| {
            C::start_at_hotter_level(scene, config, level, &mut fill_rng, candidate)
        });
        if let Some(level) = slots.empty_level() {
            return Err(error(level));
        }
        (slots.into_starts().ok_or_else(|| error(0))?, filled)
    } else {
        (Vec::new(), Vec::new())
    };
    Ok(Pool {
        starts,
        normalization: b,
        levels: level_b,
        pooled,
        light_carrying,
        samples,
        sampled_draws,
        started_from_colder,
        elapsed: started.elapsed(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every slot ends up holding candidate i with probability w_i / Σw,
    /// whether the candidates are offered to one set of reservoirs or split
    /// over several merged in order: χ² over 4000 slots (5 candidates,
    /// critical value 18.5 at p = 10⁻³ for 4 degrees of freedom).
    #[test]
    fn slots_resample_in_proportion_to_weight() {
        let weights = [1.0, 5.0, 0.5, 2.0, 1.5];
        let total: f64 = weights.iter().sum();
        for split in [1usize, 2, 5] {
            let chains = 400;
            let mut counts = [0u64; 5];
            for trial in 0..10u64 {
                let mut rng = PcgSampler::new(trial, split as u64);
                let mut merged = SlotReservoirs::new(1, chains);
                for part in weights.chunks(weights.len().div_ceil(split)).enumerate() {
                    let mut r = SlotReservoirs::new(1, chains);
                    for (j, w) in part.1.iter().enumerate() {
                        let id = part.0 * weights.len().div_ceil(split) + j;
                        r.offer(&mut rng, 0, *w, &id);
                    }
                    merged.merge(r, &mut rng);
                }
                for start in merged.into_starts().unwrap() {
                    counts[start[0]] += 1;
                }
            }
            let n: u64 = counts.iter().sum();
            let chi2: f64 = (0..5)
                .map(|i| {
                    let e = n as f64 * weights[i] / total;
                    (counts[i] as f64 - e).powi(2) / e
                })
                .sum();
            assert!(chi2 < 18.5, "split {split}: χ² = {chi2}, {counts:?}");
        }
    }

    /// Empty slots of a relaxed level take the same chain's colder start,
    /// through the conversion, upward; a refused conversion leaves the slot
    /// empty, and a full level is left alone.
    #[test]
    fn empty_levels_start_from_the_colder_level() {
        let mut rng = PcgSampler::new(1, 1);
        let mut slots = SlotReservoirs::new(4, 3);
        slots.offer(&mut rng, 0, 1.0, &10);
        slots.offer(&mut rng, 2, 1.0, &30);
        let filled = slots.fill_from_colder(|level, c| {
            *c += level;
            level != 3
        });
        assert_eq!(filled, vec![1]);
        assert_eq!(slots.empty_level(), Some(3));
        let all = |slots: &SlotReservoirs<usize>, level: usize| {
            slots.slots[level * 3..(level + 1) * 3].to_vec()
        };
        assert_eq!(all(&slots, 0), vec![Some(10); 3]);
        assert_eq!(all(&slots, 1), vec![Some(11); 3]);
        assert_eq!(all(&slots, 2), vec![Some(30); 3]);
        assert_eq!(all(&slots, 3), vec![None; 3]);
        let filled = slots.fill_from_colder(|level, c| {
            *c += level;
            true
        });
        assert_eq!(filled, vec![3]);
        assert_eq!(all(&slots, 3), vec![Some(33); 3]);
        assert!(slots.into_starts().is_some());
    }

    /// Without a deadline the pool depends on the seed alone: one thread
    /// and three give the same b and the same start states.
    #[test]
    fn the_pool_does_not_depend_on_the_thread_count() {
        let desc = crate::scene::load::builtin_scene("paper").unwrap().unwrap();
        let scene = crate::accel::BvhScene::build(&desc);
        let config = tempera_kernel::MltConfig::for_scene(desc.max_glossiness());
        let limits = PoolLimits {
            fixed: None,
            min: 3 * BATCH,
            max: 40 * BATCH,
            target_relative_error: 0.05,
            deadline: None,
            starts: true,
            samples: false,
        };
        let stop = AtomicBool::new(false);
        let pool = |threads| {
            build_pool::<_, tempera_kernel::MltChain>(
                &scene,
                &config,
                5,
                7,
                threads,
                limits,
                &stop,
                &|_| {},
            )
            .unwrap()
        };
        let (one, three) = (pool(1), pool(3));
        assert_eq!(one.normalization, three.normalization);
        assert_eq!(one.light_carrying, three.light_carrying);
        assert_eq!(one.starts, three.starts);
        assert!(one.normalization.count >= 3 * BATCH);
    }

    /// A deadline already past when the pool starts (a warm-up used the
    /// budget's share) still gets one round drawn, one batch per thread,
    /// and a pool drawn for its estimates alone returns no starts.
    #[test]
    fn a_past_deadline_still_draws_one_round() {
        let desc = crate::scene::load::builtin_scene("paper").unwrap().unwrap();
        let scene = crate::accel::BvhScene::build(&desc);
        let config = tempera_kernel::MltConfig::for_scene(desc.max_glossiness());
        let stop = AtomicBool::new(false);
        let pool = |starts| {
            let limits = PoolLimits {
                fixed: None,
                min: 3 * BATCH,
                max: 40 * BATCH,
                target_relative_error: 0.0,
                deadline: Some(Instant::now()),
                starts,
                samples: false,
            };
            build_pool::<_, tempera_kernel::MltChain>(
                &scene,
                &config,
                5,
                7,
                2,
                limits,
                &stop,
                &|_| {},
            )
            .unwrap()
        };
        let with = pool(true);
        assert_eq!(with.normalization.count, 2 * BATCH);
        assert_eq!(with.starts.len(), 7);
        let without = pool(false);
        assert_eq!(without.normalization, with.normalization);
        assert!(without.starts.is_empty());
    }

    /// A relaxed level draws a sixteenth of level 0's candidates in the
    /// first [`RELAXED_START_BATCHES`] batches and a sixteenth of that
    /// after, unless the chains pool every level's draws (the mixture
    /// estimator), which keep the fixed proportion; either way the pool
    /// does not depend on the thread count.
    #[test]
    fn relaxed_levels_draw_for_their_starts_unless_pooled() {
        use tempera_kernel::{Ensemble, EnsembleConfig, Estimator, Ladder};
        let desc = crate::scene::load::builtin_scene("paper").unwrap().unwrap();
        let scene = crate::accel::BvhScene::build(&desc);
        let n = desc.max_glossiness();
        let base = tempera_kernel::MltConfig::for_scene(n);
        let paper = EnsembleConfig::new(Ladder::paper(n).level_configs(&base, None));
        let levels = paper.levels.len() as u64;
        assert!(levels >= 3);
        let batches = RELAXED_START_BATCHES + 8;
        let limits = PoolLimits {
            fixed: Some(batches * BATCH),
            min: 0,
            max: 0,
            target_relative_error: 0.0,
            deadline: None,
            starts: true,
            samples: false,
        };
        let stop = AtomicBool::new(false);
        let pool = |config: &EnsembleConfig, threads| {
            build_pool::<_, Ensemble>(&scene, config, 3, 4, threads, limits, &stop, &|_| {})
                .unwrap()
        };
        let (one, three) = (pool(&paper, 1), pool(&paper, 3));
        assert_eq!(one.levels, three.levels);
        assert_eq!(one.starts, three.starts);
        assert!(!one.pooled);
        assert_eq!(one.levels[0].count, batches * BATCH);
        let relaxed = RELAXED_START_BATCHES * (BATCH / 16) + 8 * (BATCH / 256);
        for b in &one.levels[1..] {
            assert_eq!(b.count, relaxed);
        }
        let mixture = EnsembleConfig {
            estimator: Estimator::Mixture,
            ..paper.clone()
        };
        let pooled = pool(&mixture, 2);
        assert!(pooled.pooled);
        let draws = batches * (BATCH + (levels - 1) * (BATCH / 16));
        for b in &pooled.levels {
            assert_eq!(b.count, draws);
        }
    }

    /// Tiny probabilities are honoured, not rounded away: with 10⁶
    /// candidates of equal weight, each slot takes a late one with
    /// probability ~10⁻⁶ each, and the held index is uniform.
    #[test]
    fn late_candidates_keep_their_chance() {
        let chains = 64;
        let mut rng = PcgSampler::new(3, 0);
        let mut r = SlotReservoirs::new(1, chains);
        let n = 1_000_000usize;
        for i in 0..n {
            r.offer(&mut rng, 0, 1.0, &i);
        }
        let held: Vec<usize> = r.into_starts().unwrap().iter().map(|s| s[0]).collect();
        // Uniform on [0, n): the mean of 64 draws is n/2 ± 4 standard errors.
        let mean = held.iter().sum::<usize>() as f64 / chains as f64;
        let se = n as f64 / (12.0f64 * chains as f64).sqrt();
        assert!((mean - n as f64 / 2.0).abs() < 4.0 * se, "{mean}");
        assert!(held.iter().any(|&i| i > n / 2));
    }
}
