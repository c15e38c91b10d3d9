//! Primary sample space MLT (Kelemen et al. 2002): the second baseline
//! renderer (docs/method.md §6, "Baselines, same code").
//!
//! The chain's state is not a path but the vector u ∈ [0,1)^∞ of random
//! numbers the unchanged [`PathTracer`] reads through [`Sampler`]: u₀, u₁ pick
//! the raster position (u₀·width, u₁·height) over the whole film, the rest
//! drive next-event estimation, material sampling and roulette. The tracer is
//! an unbiased one-sample estimator of the pixel value for uniform u, so its
//! sample value c(u) satisfies pixel_j = N_pixels · ∫ 1_j(film(u)) c(u) du,
//! and a Metropolis chain on u targeting f*(u) = luminance(c(u)) renders the
//! image with
//!
//! ```text
//!     pixel_j = N_pixels · b / M · Σ_steps (splats that fell in pixel j),
//!     b = ∫ f*(u) du  (= mean over the film of the pixel luminance)
//! ```
//!
//! exactly as path-space MLT does (the uniform density of u is 1, so f*/p =
//! f*). See [`PssmltChain`] for the host's side of that formula.
//!
//! Proposals: with probability `large_step_probability` (0.3) a *large step*
//! redraws every coordinate uniformly (an independent proposal whose density
//! equals the uniform target of u, hence T cancels); otherwise a *small step*
//! perturbs every coordinate with Kelemen's symmetric exponential kernel
//! ([`SmallStep`]). Both have T(x→x') = T(x'→x), so a = min(1, f*(x')/f*(x)).
//!
//! The vector is stored lazily in [`PrimarySamples`], in the manner of
//! pbrt-v3's `MLTSampler`: a coordinate is only brought up to date when the
//! path tracer reads it.

use crate::chain::{Chain, ChainStats};
use crate::combined::{CombinedWeights, PoolSample};
use crate::error::Error;
use crate::math::{is_finite3, luminance, u32_to_unit_f32};
use crate::mh::{NormalizationEstimate, ProposalStats, Reservoir, Splat, acceptance};
use crate::pt::{PathTracer, Radiance};
use crate::replica::Estimator;
use crate::sampler::{PcgSampler, Sampler};
use crate::scene::SceneQuery;
use glam::{Vec2, Vec3};

/// Numbers [`PathTracer::sample_film`] can read for one sample, plus the two
/// of the film position: 2 + 6 (max_segments − 1) + (roulette decisions).
///
/// The tracer visits at most `max_segments` vertices, and at every vertex but
/// the last it draws 3 numbers for next-event estimation and 3 for material
/// sampling (always, whether or not they are used: the coordinate of each
/// purpose is then fixed by the depth, which keeps small steps small in path
/// space), and one for Russian roulette once the path has more than
/// `roulette_after` segments. For the default tracer (16 segments, roulette
/// after 3) that is 2 + 6·15 + 13 = 105 = [`DEFAULT_DIMENSION`].
pub const fn primary_dimension(tracer: &PathTracer) -> usize {
    let max = tracer.max_segments as usize;
    let vertices = max.saturating_sub(1);
    let first_roulette = if tracer.roulette_after == 0 {
        1
    } else {
        tracer.roulette_after as usize
    };
    2 + 6 * vertices + max.saturating_sub(first_roulette)
}

/// Stored coordinates of the default chain: enough for the default
/// [`PathTracer`] (see [`primary_dimension`]), so no coordinate of a default
/// render is ever unstored.
pub const DEFAULT_DIMENSION: usize = 105;

/// Kelemen's small step on one coordinate: u' = u ± s₂·exp(−ln(s₂/s₁)·ξ)
/// wrapped into [0, 1), the sign and ξ uniform. The displacement's magnitude
/// is log-uniform on [s₁, s₂]; the sign is independent of it, so the kernel
/// is symmetric: T(u→u') = T(u'→u).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SmallStep {
    /// s₁, the smallest displacement. Default 1/1024.
    pub min: f32,
    /// s₂, the largest displacement. Default 1/64.
    pub max: f32,
}

impl Default for SmallStep {
    fn default() -> Self {
        SmallStep {
            min: 1.0 / 1024.0,
            max: 1.0 / 64.0,
        }
    }
}

/// 2³², the fixed-point scale of a stored coordinate.
const FIXED_ONE: f32 = 4_294_967_296.0;

impl SmallStep {
    /// True when 0 < s₁ ≤ s₂ ≤ ½ (both finite). Other values never panic:
    /// a NaN or non-positive size makes the step not move (the `as` cast
    /// saturates), a size ≥ 1 moves by the saturated amount; either way the
    /// kernel stays symmetric, but such a chain explores badly.
    pub fn is_valid(&self) -> bool {
        self.min > 0.0 && self.min <= self.max && self.max <= 0.5
    }

    fn kernel(&self) -> StepKernel {
        StepKernel {
            max: self.max,
            log_ratio: libm::logf(self.max / self.min),
        }
    }
}

/// [`SmallStep`] with ln(s₂/s₁) precomputed.
#[derive(Clone, Copy, Debug, PartialEq)]
struct StepKernel {
    max: f32,
    log_ratio: f32,
}

impl StepKernel {
    /// One step of coordinate `u` (fixed point, u / 2³²) driven by one
    /// uniform `r`: bit 0 is the sign, the top 24 bits give ξ, so sign and
    /// magnitude are independent.
    ///
    /// Coordinates are stored as 32-bit fixed point so that "wrapped into
    /// [0, 1)" is the exact wrapping add of the torus ℤ/2³²: the step can
    /// never produce 1.0 or a negative value by rounding, and +δ and −δ are
    /// exact inverses, so the kernel is exactly symmetric, not only up to f32
    /// rounding near 0 and 1.
    fn apply(&self, u: u32, r: u32) -> u32 {
        let xi = u32_to_unit_f32(r);
        let d = self.max * libm::expf(-self.log_ratio * xi);
        let delta = (d * FIXED_ONE) as u32;
        if r & 1 == 0 {
            u.wrapping_add(delta)
        } else {
            u.wrapping_sub(delta)
        }
    }
}

/// The primary sample vector u, stored lazily, with its own random stream
/// for the mutations. Implements [`Sampler`]: during a proposal, the k-th
/// `next_f32` returns proposed coordinate k.
///
/// # Lazy mutation
///
/// `iteration` counts accepted proposals; the current state is state number
/// `iteration`, a proposal builds state `iteration + 1`. Coordinate i holds
/// `values[i]`, its value in state `modified[i]`. Its value in the current
/// state is
/// * if `modified[i] < last_large_step`: a fresh uniform drawn for the large
///   step, then one small step per accepted iteration since;
/// * otherwise `values[i]` followed by `iteration − modified[i]` small steps.
///
/// Since every accepted small step moves *every* coordinate by an
/// independent draw of the same kernel, applying the missed steps one by one
/// when the coordinate is finally read is exactly the eager chain (the same
/// Markov kernel applied k times; the draws are just taken later). Rejected
/// proposals do not count as iterations, because they moved nothing. The
/// catch-up is written back (state-preserving), so the total work never
/// exceeds eager mutation's. Its length is the number of accepted small
/// steps since the coordinate was last read or the last accepted large step
/// (typically tens); with `large_step_probability` 0 it is unbounded but
/// still amortized, one kernel application per missed accepted step.
///
/// Proposed values go to a separate buffer `proposed`; reads are sequential
/// from coordinate 0, so a proposal touched exactly `[0, cursor)`. Accepting
/// copies those into `values`; rejecting does nothing, which is the backup
/// scheme at the cost of one `u32` per coordinate (pbrt backs up value and
/// iteration instead). The same buffer holds the bootstrap's candidate.
///
/// # Coordinates beyond `D`
///
/// Reads past the stored `D` coordinates return a fresh uniform every time,
/// in small and large steps alike. This is still an exact MH chain on the
/// infinite vector: on those coordinates every proposal is an independent
/// uniform draw, whose density (1) does not depend on the current value, so
/// that part of the proposal is symmetric, T(x→x') = T(x'→x) = 1, and the
/// acceptance stays min(1, f*(x')/f*(x)). The current state's tail values
/// are never needed again because the chain caches the current state's
/// contribution and film position and never re-evaluates it. The tail just
/// mixes as if every step were large there.
///
/// # Randomness
///
/// One PCG stream, `PcgSampler::new(seed, stream)`, supplies the lazy
/// mutations (it has to live here: [`Sampler::next_f32`] is the only call
/// the tracer makes) and, through the chain, the step-type and acceptance
/// decisions. It is separate from the coordinates themselves, which are
/// state, not a stream.
#[derive(Clone, Debug)]
pub struct PrimarySamples<const D: usize = DEFAULT_DIMENSION> {
    values: [u32; D],
    proposed: [u32; D],
    modified: [u64; D],
    iteration: u64,
    last_large_step: u64,
    /// Coordinates read by the current proposal (may exceed `D`).
    cursor: usize,
    large_step: bool,
    step: StepKernel,
    rng: PcgSampler,
}

impl<const D: usize> PrimarySamples<D> {
    /// A vector whose every coordinate is an independent uniform (drawn when
    /// first read), mutated with stream `stream` of seed `seed`.
    pub fn new(seed: u64, stream: u64) -> Self {
        PrimarySamples {
            values: [0; D],
            proposed: [0; D],
            modified: [0; D],
            // modified (0) < last_large_step (1): every coordinate is stale,
            // i.e. a uniform not drawn yet.
            iteration: 1,
            last_large_step: 1,
            cursor: 0,
            large_step: true,
            step: SmallStep::default().kernel(),
            rng: PcgSampler::new(seed, stream),
        }
    }

    /// Begins a proposal: a large step (every coordinate uniform) or a small
    /// step with `step`. Reads start again at coordinate 0.
    pub fn start_iteration(&mut self, large_step: bool, step: SmallStep) {
        self.large_step = large_step;
        self.step = step.kernel();
        self.cursor = 0;
    }

    /// Makes the proposal the current state.
    pub fn accept(&mut self) {
        let touched = self.cursor.min(D);
        let next = self.iteration + 1;
        self.values[..touched].copy_from_slice(&self.proposed[..touched]);
        for m in &mut self.modified[..touched] {
            *m = next;
        }
        self.iteration = next;
        if self.large_step {
            self.last_large_step = next;
        }
    }

    /// Discards the proposal: the current state is unchanged.
    pub fn reject(&mut self) {}

    /// Makes `coordinates` (the stored part of a vector drawn elsewhere,
    /// e.g. by a bootstrap pool) the current state, as if a large step had
    /// proposed them and been accepted: coordinates past them are fresh
    /// uniforms when first read.
    pub fn adopt(&mut self, coordinates: &[u32]) {
        let n = coordinates.len().min(D);
        let next = self.iteration + 1;
        self.values[..n].copy_from_slice(&coordinates[..n]);
        for m in &mut self.modified[..n] {
            *m = next;
        }
        self.iteration = next;
        self.last_large_step = next;
    }

    /// Index of the current state: 1 + the number of accepted proposals
    /// (bootstrap candidates taken by the reservoir included).
    pub fn iteration(&self) -> u64 {
        self.iteration
    }

    /// Numbers read by the current proposal (stored or not).
    pub fn coordinates_read(&self) -> usize {
        self.cursor
    }

    /// Stored coordinate `i` of the current state, brought up to date
    /// (tests: the numbers a chain holds must make its path).
    #[cfg(test)]
    pub(crate) fn current(&mut self, i: usize) -> u32 {
        self.catch_up(i);
        self.values[i]
    }

    /// A uniform from the mutation stream, for the chain's own decisions.
    pub(crate) fn uniform(&mut self) -> f32 {
        self.rng.next_f32()
    }

    /// Brings stored coordinate `i` to the current state (see the type docs).
    fn catch_up(&mut self, i: usize) {
        if self.modified[i] < self.last_large_step {
            self.values[i] = self.rng.next_u32();
            self.modified[i] = self.last_large_step;
        }
        let mut v = self.values[i];
        for _ in self.modified[i]..self.iteration {
            v = self.step.apply(v, self.rng.next_u32());
        }
        self.values[i] = v;
        self.modified[i] = self.iteration;
    }

    fn propose(&mut self, i: usize) -> u32 {
        let v = if self.large_step {
            self.rng.next_u32()
        } else {
            self.catch_up(i);
            self.step.apply(self.values[i], self.rng.next_u32())
        };
        self.proposed[i] = v;
        v
    }
}

impl<const D: usize> Sampler for PrimarySamples<D> {
    fn next_f32(&mut self) -> f32 {
        let i = self.cursor;
        self.cursor = self.cursor.saturating_add(1);
        let v = if i < D {
            self.propose(i)
        } else {
            self.rng.next_u32()
        };
        u32_to_unit_f32(v)
    }
}

/// Parameters of a primary-sample-space chain.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PssmltConfig {
    /// The path generator the primary samples drive.
    pub tracer: PathTracer,
    /// Probability of a large step. Default 0.3. Values ≤ 0 (or NaN) give
    /// only small steps, ≥ 1 only large steps (independent sampling).
    pub large_step_probability: f32,
    /// The small step's kernel.
    pub small_step: SmallStep,
    /// Which samples make the picture: the chain's alone
    /// ([`Estimator::Level0`], the default) or with its large steps
    /// ([`Estimator::Combined`]); the mixture estimators need levels and are
    /// not valid here.
    pub estimator: Estimator,
}

impl Default for PssmltConfig {
    fn default() -> Self {
        PssmltConfig {
            tracer: PathTracer::default(),
            large_step_probability: 0.3,
            small_step: SmallStep::default(),
            estimator: Estimator::Level0,
        }
    }
}

impl PssmltConfig {
    /// True when the probability is in [0, 1], the step sizes are valid
    /// and the estimator has one level.
    pub fn is_valid(&self) -> bool {
        (0.0..=1.0).contains(&self.large_step_probability)
            && self.small_step.is_valid()
            && !self.estimator.is_mixture()
    }

    /// The weights of [`Estimator::Combined`] with b estimated as `b` (a
    /// large step's density in the numbers is 1, so F = f*).
    fn combined_weights(&self, b: &NormalizationEstimate) -> CombinedWeights {
        match self.estimator {
            Estimator::Combined => CombinedWeights::new(
                CombinedWeights::large_step_rate(self.large_step_probability),
                b.mean(),
            ),
            _ => CombinedWeights::NONE,
        }
    }
}

/// Acceptance statistics of primary-sample-space chains.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PssmltStats {
    /// Small steps.
    pub small: ProposalStats,
    /// Large steps.
    pub large: ProposalStats,
    /// Non-finite terms the tracer dropped over all evaluations.
    pub dropped_non_finite: u64,
}

impl ChainStats for PssmltStats {
    fn merge(&mut self, other: &PssmltStats) {
        self.small.merge(&other.small);
        self.large.merge(&other.large);
        self.dropped_non_finite += other.dropped_non_finite;
    }
}

/// A primary sample vector drawn by a bootstrap pool, with what its
/// evaluation gave: the stored coordinates a tracer read (at most `D`; reads
/// past them are fresh uniforms in the chain too), the film position and
/// the sample's value.
#[derive(Clone, Debug, PartialEq)]
pub struct PssmltCandidate<const D: usize = DEFAULT_DIMENSION> {
    coordinates: heapless::Vec<u32, D>,
    film: Vec2,
    contribution: Vec3,
}

impl<const D: usize> Default for PssmltCandidate<D> {
    fn default() -> Self {
        PssmltCandidate {
            coordinates: heapless::Vec::new(),
            film: Vec2::ZERO,
            contribution: Vec3::ZERO,
        }
    }
}

/// A [`Sampler`] that hands out fresh uniforms from a stream and keeps the
/// first `D` of them (as the chain's fixed-point coordinates).
pub(crate) struct Recording<'a, const D: usize> {
    pub(crate) rng: &'a mut PcgSampler,
    pub(crate) kept: &'a mut heapless::Vec<u32, D>,
}

impl<const D: usize> Sampler for Recording<'_, D> {
    fn next_f32(&mut self) -> f32 {
        let v = self.rng.next_u32();
        let _ = self.kept.push(v);
        u32_to_unit_f32(v)
    }
}

/// What one [`PssmltChain::mutate`] did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepOutcome {
    /// Whether it was a large step.
    pub large_step: bool,
    /// The acceptance probability a ∈ [0, 1].
    pub acceptance: f32,
    /// Whether the proposal was accepted.
    pub accepted: bool,
}

/// One primary-sample-space Metropolis chain.
///
/// The current state always has f* > 0 and finite (docs/method.md §7): it starts
/// from a light-carrying bootstrap candidate and only accepts such proposals.
///
/// # Resolving the image (the host's part)
///
/// Over all chains of a render, with M the total number of [`step`] calls
/// and b the merged [`NormalizationEstimate`]s (every chain's bootstrap
/// estimate plus the large steps its `step` calls added),
///
/// ```text
///     pixel = N_pixels · b.mean() / M · (sum of the splats in the pixel)
/// ```
///
/// Splats of the bootstrap go nowhere; only `step` splats.
///
/// # Non-finite contributions
///
/// When the tracer drops non-finite terms of a sample
/// ([`Radiance::dropped_non_finite`]), the chain uses the finite remainder
/// as the sample's value, exactly as the path tracer's own estimate does, so
/// both converge to the same image; the drops are counted in
/// [`PssmltStats::dropped_non_finite`] for the host to report. A sample whose
/// remaining value is itself not finite is rejected (`rejected_zero`) and
/// counts 0 in b.
///
/// # Size
///
/// Three arrays of `D` coordinates (two `u32`, one `u64`): 16·D bytes plus
/// 208 bytes (the configuration, b's estimate and the combined weights
/// included);
/// `size_of::<PssmltChain>()` is 1888 bytes for
/// [`DEFAULT_DIMENSION`] = 105 (checked by a test). No heap.
///
/// [`step`]: Chain::step
#[derive(Clone, Debug)]
pub struct PssmltChain<const D: usize = DEFAULT_DIMENSION> {
    config: PssmltConfig,
    samples: PrimarySamples<D>,
    /// c(x): the RGB value of the current state.
    contribution: Vec3,
    /// f*(x) = luminance(c(x)), > 0 and finite.
    target: f32,
    film: Vec2,
    normalization: NormalizationEstimate,
    stats: PssmltStats,
    /// [`Estimator::Combined`]'s weights, from b as the bootstrap knew it.
    combined: CombinedWeights,
}

/// Evaluates the proposal held in `samples`: the raster position from the
/// first two numbers, then the path tracer from the rest.
fn evaluate<S, const D: usize>(
    scene: &S,
    tracer: &PathTracer,
    samples: &mut PrimarySamples<D>,
) -> (Vec2, Radiance)
where
    S: SceneQuery + ?Sized,
{
    let camera = scene.camera();
    let film = Vec2::new(
        raster(samples.next_f32(), camera.width()),
        raster(samples.next_f32(), camera.height()),
    );
    (film, tracer.sample_film(scene, film, samples))
}

/// u · size, kept below `size` (u < 1, but the product can round up to it).
fn raster(u: f32, size: u32) -> f32 {
    let s = size as f32;
    let x = u * s;
    if x < s {
        x
    } else {
        f32::from_bits(s.to_bits() - 1)
    }
}

/// f* of a sample when it may be a state of the chain, else `None`.
fn target_of(value: Vec3) -> Option<f32> {
    let f = luminance(value);
    (f.is_finite() && f > 0.0 && is_finite3(value)).then_some(f)
}

impl<const D: usize> Chain for PssmltChain<D> {
    type Config = PssmltConfig;
    type Stats = PssmltStats;

    /// Starts a chain without start-up bias (docs/method.md §6): draws
    /// `candidates` independent primary vectors, adds each f* to the returned
    /// estimate of b (zeros included), and keeps one with probability
    /// proportional to f* (weighted reservoir sampling, so no pool is
    /// stored). Deterministic for a given seed and stream; chains of one
    /// render must use different streams, and no other user of
    /// `PcgSampler::new(seed, stream)` (e.g. a path-tracing thread) should
    /// share the pair.
    ///
    /// The candidates are large-step proposals of the chain's own
    /// [`PrimarySamples`]: the proposal buffer is the candidate buffer, and
    /// "accepting" one copies it into the held state, so no second vector
    /// is needed.
    fn bootstrap<S>(
        scene: &S,
        config: &PssmltConfig,
        seed: u64,
        stream: u64,
        candidates: u32,
    ) -> Result<Self, Error>
    where
        S: SceneQuery + ?Sized,
    {
        if candidates == 0 {
            return Err(Error::NoCandidates);
        }
        let tracer = &config.tracer;
        let mut samples = PrimarySamples::<D>::new(seed, stream);
        let mut b = NormalizationEstimate::default();
        let mut reservoir = Reservoir::default();
        let mut held: Option<(Vec2, Vec3, f32)> = None;
        let mut dropped = 0u64;
        for _ in 0..candidates {
            // The candidate is a large-step proposal (in `proposed`);
            // "accepting" it copies it into the held state, so one
            // `PrimarySamples` is both the candidate buffer and the holder.
            samples.start_iteration(true, config.small_step);
            let (film, radiance) = evaluate(scene, tracer, &mut samples);
            dropped += radiance.dropped_non_finite as u64;
            let f = luminance(radiance.value);
            b.add(f as f64);
            let u = samples.uniform();
            match target_of(radiance.value) {
                Some(f) if reservoir.offer(f as f64, u) => {
                    samples.accept();
                    held = Some((film, radiance.value, f));
                }
                _ => samples.reject(),
            }
        }
        let Some((film, contribution, target)) = held else {
            return Err(Error::NoLightCarryingPath {
                candidates: candidates as u64,
            });
        };
        Ok(PssmltChain {
            config: *config,
            samples,
            contribution,
            target,
            film,
            normalization: b,
            stats: PssmltStats {
                dropped_non_finite: dropped,
                ..PssmltStats::default()
            },
            combined: config.combined_weights(&b),
        })
    }

    /// Adds `n` independent samples of f* (large-step proposals that are
    /// then rejected, so the state is untouched) to `b`: refines the
    /// normalization when the bootstrap was too small.
    fn refine_normalization<S: SceneQuery + ?Sized>(&mut self, scene: &S, n: u32) {
        for _ in 0..n {
            self.samples.start_iteration(true, self.config.small_step);
            let (_, radiance) = evaluate(scene, &self.config.tracer, &mut self.samples);
            self.stats.dropped_non_finite += radiance.dropped_non_finite as u64;
            self.normalization.add(luminance(radiance.value) as f64);
            self.samples.reject();
        }
    }

    /// One Metropolis step ([`PssmltChain::mutate`]).
    fn step<S: SceneQuery + ?Sized, F: Splat + ?Sized>(&mut self, scene: &S, splat: &mut F) -> u32 {
        self.mutate(scene, splat);
        1
    }

    fn normalization(&self) -> &NormalizationEstimate {
        &self.normalization
    }

    fn stats(&self) -> &PssmltStats {
        &self.stats
    }

    type Candidate = PssmltCandidate<D>;

    /// A uniform vector (a large step) from `sampler`, evaluated; its weight
    /// is f*, the uniform density being 1.
    fn draw_candidate<S: SceneQuery + ?Sized>(
        scene: &S,
        config: &PssmltConfig,
        _level: usize,
        sampler: &mut PcgSampler,
        out: &mut PssmltCandidate<D>,
    ) -> f64 {
        out.coordinates.clear();
        let mut recording = Recording {
            rng: sampler,
            kept: &mut out.coordinates,
        };
        let camera = scene.camera();
        out.film = Vec2::new(
            raster(recording.next_f32(), camera.width()),
            raster(recording.next_f32(), camera.height()),
        );
        let radiance = config.tracer.sample_film(scene, out.film, &mut recording);
        out.contribution = radiance.value;
        target_of(radiance.value).map_or(0.0, |f| f as f64)
    }

    fn start_from<S: SceneQuery + ?Sized>(
        _scene: &S,
        config: &PssmltConfig,
        seed: u64,
        stream: u64,
        starts: &[PssmltCandidate<D>],
    ) -> Result<Self, Error> {
        let Some((start, target)) = starts
            .first()
            .and_then(|s| target_of(s.contribution).map(|t| (s, t)))
        else {
            return Err(Error::NoLightCarryingPath { candidates: 0 });
        };
        let mut samples = PrimarySamples::<D>::new(seed, stream);
        samples.adopt(&start.coordinates);
        Ok(PssmltChain {
            config: *config,
            samples,
            contribution: start.contribution,
            target,
            film: start.film,
            normalization: NormalizationEstimate::default(),
            stats: PssmltStats::default(),
            combined: CombinedWeights::NONE,
        })
    }

    /// [`Estimator::Combined`] weighs the large steps against the chain by
    /// the pool's b (`levels[0]`).
    fn seed_level_normalizations(&mut self, levels: &[NormalizationEstimate]) {
        if let Some(b) = levels.first() {
            self.combined = self.config.combined_weights(b);
        }
    }

    /// A pool candidate is a large step's uniform numbers and what they
    /// made, F = f* (their density is 1).
    fn splats_pool_samples(config: &PssmltConfig) -> bool {
        config.estimator == Estimator::Combined
    }

    fn pool_sample(config: &PssmltConfig, candidate: &PssmltCandidate<D>) -> Option<PoolSample> {
        let f = target_of(candidate.contribution)?;
        Self::splats_pool_samples(config).then(|| PoolSample {
            film: candidate.film,
            color: candidate.contribution / f,
            f_over_p: f as f64,
        })
    }

    fn large_step_weights(&mut self) -> CombinedWeights {
        self.combined
    }

    fn weigh_pool_samples(&mut self, extra: f64) {
        self.combined = self.combined.with_extra_rate(extra);
    }
}

impl<const D: usize> PssmltChain<D> {
    /// One Metropolis step: a large step with probability
    /// `config.large_step_probability`, else a small step; splats the
    /// expected values a·c(x')/f*(x') at the proposal's film position and
    /// (1 − a)·c(x)/f*(x) at the current one (zero weights skipped); large
    /// steps add f*(x') to the chain's estimate of b.
    pub fn mutate<S, P>(&mut self, scene: &S, splat: &mut P) -> StepOutcome
    where
        S: SceneQuery + ?Sized,
        P: Splat + ?Sized,
    {
        let large = self.samples.uniform() < self.config.large_step_probability;
        self.samples.start_iteration(large, self.config.small_step);
        let (film, radiance) = evaluate(scene, &self.config.tracer, &mut self.samples);
        self.stats.dropped_non_finite += radiance.dropped_non_finite as u64;
        let stats = if large {
            &mut self.stats.large
        } else {
            &mut self.stats.small
        };
        stats.proposed += 1;
        if large {
            // The density of a uniform u is 1: f*(u')/p(u') = f*(u').
            self.normalization.add(luminance(radiance.value) as f64);
        }
        let proposal = target_of(radiance.value);
        let a = match proposal {
            Some(f) => acceptance(self.target as f64, 1.0, f as f64, 1.0),
            None => {
                stats.rejected_zero += 1;
                0.0
            }
        };
        // c / f* first (unit luminance, each channel ≤ 1/0.0722): with a
        // subnormal f*, a / f* alone overflows to ∞ and ∞ · 0 is NaN
        // (`sampler` fuzz finding crash-61279ae8).
        let w = &self.combined;
        if let (Some(f), true) = (proposal, a > 0.0) {
            splat.splat(film, (radiance.value / f) * (a * w.chain(f as f64)));
        }
        if a < 1.0 {
            let weight = (1.0 - a) * w.chain(self.target as f64);
            splat.splat(self.film, (self.contribution / self.target) * weight);
        }
        if let (Some(f), true) = (proposal, large && w.combines()) {
            splat.splat_independent(film, (radiance.value / f) * w.independent(f as f64));
        }
        let accepted = self.samples.uniform() < a;
        match proposal {
            Some(f) if accepted => {
                self.samples.accept();
                stats.accepted += 1;
                self.contribution = radiance.value;
                self.target = f;
                self.film = film;
            }
            _ => self.samples.reject(),
        }
        StepOutcome {
            large_step: large,
            acceptance: a,
            accepted,
        }
    }

    /// c(x): the current state's RGB value.
    pub fn contribution(&self) -> Vec3 {
        self.contribution
    }

    /// f*(x) = luminance(c(x)) of the current state, > 0 and finite.
    pub fn target(&self) -> f32 {
        self.target
    }

    /// Raster position of the current state.
    pub fn film(&self) -> Vec2 {
        self.film
    }

    /// The primary sample vector.
    pub fn samples(&self) -> &PrimarySamples<D> {
        &self.samples
    }

    /// The configuration the chain moves with.
    pub fn config(&self) -> &PssmltConfig {
        &self.config
    }
}

#[cfg(test)]
mod tests;
