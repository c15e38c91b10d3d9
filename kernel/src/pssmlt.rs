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
use crate::error::Error;
use crate::math::{is_finite3, luminance, u32_to_unit_f32};
use crate::mh::{NormalizationEstimate, ProposalStats, Reservoir, Splat, acceptance};
use crate::pt::{PathTracer, Radiance};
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

    /// A uniform from the mutation stream, for the chain's own decisions.
    fn uniform(&mut self) -> f32 {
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
}

impl Default for PssmltConfig {
    fn default() -> Self {
        PssmltConfig {
            tracer: PathTracer::default(),
            large_step_probability: 0.3,
            small_step: SmallStep::default(),
        }
    }
}

impl PssmltConfig {
    /// True when the probability is in [0, 1] and the step sizes are valid.
    pub fn is_valid(&self) -> bool {
        (0.0..=1.0).contains(&self.large_step_probability) && self.small_step.is_valid()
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
struct Recording<'a, const D: usize> {
    rng: &'a mut PcgSampler,
    kept: &'a mut heapless::Vec<u32, D>,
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
/// 136 bytes; `size_of::<PssmltChain>()` is 1816 bytes for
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

    fn start_levels(_config: &PssmltConfig) -> usize {
        1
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
        })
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
        if let (Some(f), true) = (proposal, a > 0.0) {
            splat.splat(film, (radiance.value / f) * a);
        }
        if a < 1.0 {
            splat.splat(self.film, (self.contribution / self.target) * (1.0 - a));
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
mod tests {

    use super::*;
    use crate::camera::Camera;
    use crate::material::Material;
    use crate::math::Ray;
    use crate::scene::{EmitterSample, Hit};

    // ----- a minimal analytic scene: axis-aligned rectangles -----

    struct Quad {
        corner: Vec3,
        /// Orthogonal edges; the front normal is e1 × e2.
        e1: Vec3,
        e2: Vec3,
        normal: Vec3,
        material: Material,
    }

    impl Quad {
        fn new(corner: Vec3, e1: Vec3, e2: Vec3, material: Material) -> Quad {
            Quad {
                corner,
                e1,
                e2,
                normal: e1.cross(e2).normalize(),
                material,
            }
        }

        fn intersect(&self, ray: &Ray, t_max: f32) -> Option<f32> {
            let denom = ray.direction.dot(self.normal);
            if denom.abs() < 1e-12 {
                return None;
            }
            let t = (self.corner - ray.origin).dot(self.normal) / denom;
            if !(t > 0.0 && t < t_max) {
                return None;
            }
            let local = ray.at(t) - self.corner;
            let a = local.dot(self.e1) / self.e1.length_squared();
            let b = local.dot(self.e2) / self.e2.length_squared();
            ((0.0..=1.0).contains(&a) && (0.0..=1.0).contains(&b)).then_some(t)
        }

        fn area(&self) -> f32 {
            self.e1.cross(self.e2).length()
        }
    }

    struct Quads {
        quads: Vec<Quad>,
        emitter: Option<usize>,
        camera: Camera,
    }

    impl SceneQuery for Quads {
        fn intersect(&self, ray: &Ray, t_max: f32) -> Option<Hit> {
            let mut best: Option<(f32, usize)> = None;
            for (i, q) in self.quads.iter().enumerate() {
                let limit = best.map_or(t_max, |b| b.0);
                if let Some(t) = q.intersect(ray, limit) {
                    best = Some((t, i));
                }
            }
            let (t, i) = best?;
            let q = &self.quads[i];
            Some(Hit {
                distance: t,
                position: ray.at(t),
                normal: q.normal,
                material: q.material,
                primitive: i as u32,
            })
        }

        fn visible(&self, a: Vec3, b: Vec3) -> bool {
            let d = b - a;
            let len = d.length();
            let ray = Ray::new(a, d / len);
            self.quads.iter().all(|q| q.intersect(&ray, len).is_none())
        }

        fn sample_emitter(&self, u: [f32; 3]) -> Option<EmitterSample> {
            let i = self.emitter?;
            let q = &self.quads[i];
            Some(EmitterSample {
                position: q.corner + q.e1 * u[0] + q.e2 * u[1],
                normal: q.normal,
                radiance: q.material.emission,
                pdf_area: 1.0 / q.area(),
                primitive: i as u32,
            })
        }

        fn emitter_pdf(&self, primitive: u32, _position: Vec3) -> f32 {
            match self.emitter {
                Some(i) if i as u32 == primitive => 1.0 / self.quads[i].area(),
                _ => 0.0,
            }
        }

        fn camera(&self) -> &Camera {
            &self.camera
        }
    }

    const WIDTH: u32 = 12;
    const HEIGHT: u32 = 9;

    /// A coloured diffuse floor and a glossy back wall (diffuse + Beckmann
    /// n = 30, so lobe selection and glossy sampling are exercised) lit by a
    /// small rectangular light facing down, seen from below its height: the
    /// light's bright face in the upper part of the image, the lit floor with
    /// fall-off below, the wall with a highlight, black sky at the sides
    /// (paths that escape).
    fn room() -> Quads {
        let floor = Quad::new(
            Vec3::new(-2.0, -1.0, -4.0),
            Vec3::new(0.0, 0.0, 5.0),
            Vec3::new(4.0, 0.0, 0.0),
            Material::diffuse(Vec3::new(0.7, 0.5, 0.3)),
        );
        let wall = Quad::new(
            Vec3::new(-2.0, -1.0, -4.0),
            Vec3::new(4.0, 0.0, 0.0),
            Vec3::new(0.0, 3.0, 0.0),
            Material::glossy(Vec3::new(0.2, 0.4, 0.3), Vec3::splat(0.4), 30.0),
        );
        let light = Quad::new(
            Vec3::new(-0.6, 0.6, -2.5),
            Vec3::new(1.2, 0.0, 0.0),
            Vec3::new(0.0, 0.0, 1.0),
            Material::emitter(Vec3::new(6.0, 5.0, 4.0)),
        );
        assert!(light.normal.y < -0.99);
        let camera = Camera::look_at(
            Vec3::new(0.0, 0.0, 2.0),
            Vec3::new(0.0, -0.3, -2.0),
            Vec3::Y,
            50.0,
            WIDTH,
            HEIGHT,
        )
        .unwrap();
        Quads {
            quads: std::vec![floor, wall, light],
            emitter: Some(2),
            camera,
        }
    }

    // ----- the small step -----

    /// The step keeps coordinates in [0, 1) (also from the extreme fixed-point
    /// values 0 and 2³² − 1), its magnitude is log-uniform on [s₁, s₂] and
    /// its sign is independent of the magnitude with probability ½.
    ///
    /// N = 200 000 displacements u' − u (mod 1, read as signed: |δ| ≤ 1/64 <
    /// ½ so this is the exact displacement) in K = 16 bins of ln|δ| that are
    /// equiprobable under the log-uniform law.
    /// * Symmetry: given a bin's count n_b, n_b⁺ ~ Binomial(n_b, ½), so
    ///   Σ_b (n_b⁺ − n_b⁻)² / n_b is χ²_K (n_b ≈ 12 500, the normal
    ///   approximation is excellent): mean K = 16, sd √(2K) ≈ 5.7; bound at
    ///   mean + 6 sd (P ≈ 10⁻⁵).
    /// * Magnitude: Σ_b (n_b − N/K)² / (N/K) is χ²_{K−1}; same bound with
    ///   K − 1.
    #[test]
    fn small_step_stays_in_unit_interval_and_is_symmetric() {
        let step = SmallStep::default();
        assert!(step.is_valid());
        let kernel = step.kernel();
        let (s1, s2) = (step.min as f64, step.max as f64);
        let mut rng = PcgSampler::new(3, 7);
        const K: usize = 16;
        let n = 200_000usize;
        let (mut pos, mut neg) = ([0u64; K], [0u64; K]);
        for i in 0..n {
            let u = match i % 50 {
                0 => 0,
                1 => u32::MAX,
                2 => 1 << 31,
                _ => rng.next_u32(),
            };
            let v = kernel.apply(u, rng.next_u32());
            let f = u32_to_unit_f32(v);
            assert!((0.0..1.0).contains(&f), "{u} -> {v} = {f}");
            let delta = v.wrapping_sub(u) as i32;
            let m = delta.unsigned_abs() as f64 / FIXED_ONE as f64;
            assert!(
                m >= s1 * (1.0 - 1e-6) && m <= s2 * (1.0 + 1e-6),
                "|δ| = {m}"
            );
            let bin = ((K as f64 * (s2 / m).ln() / (s2 / s1).ln()) as usize).min(K - 1);
            if delta > 0 {
                pos[bin] += 1
            } else {
                neg[bin] += 1
            }
        }
        let bound = |dof: f64| dof + 6.0 * (2.0 * dof).sqrt();
        let chi_sign: f64 = (0..K)
            .map(|b| (pos[b] as f64 - neg[b] as f64).powi(2) / (pos[b] + neg[b]) as f64)
            .sum();
        assert!(
            chi_sign < bound(K as f64),
            "sign χ² = {chi_sign}: {pos:?} {neg:?}"
        );
        let expected = n as f64 / K as f64;
        let chi_mag: f64 = (0..K)
            .map(|b| ((pos[b] + neg[b]) as f64 - expected).powi(2) / expected)
            .sum();
        assert!(
            chi_mag < bound((K - 1) as f64),
            "magnitude χ² = {chi_mag}: {pos:?} {neg:?}"
        );
    }

    /// Invalid step sizes do not panic and keep values in [0, 1).
    #[test]
    fn degenerate_step_sizes_are_harmless() {
        let mut rng = PcgSampler::new(4, 0);
        for (min, max) in [
            (0.0, 0.0),
            (f32::NAN, 0.1),
            (0.1, f32::INFINITY),
            (0.5, 0.1),
            (-1.0, 2.0),
            (1e-30, 1e30),
        ] {
            let step = SmallStep { min, max };
            assert!(!step.is_valid());
            let k = step.kernel();
            for _ in 0..100 {
                let v = k.apply(rng.next_u32(), rng.next_u32());
                assert!(u32_to_unit_f32(v) < 1.0);
            }
        }
    }

    // ----- lazy mutation -----

    /// Lazy mutation is the eager chain, bit for bit. One coordinate, so the
    /// two samplers can be made to consume the same mutation randomness: the
    /// eager one reads coordinate 0 in every proposal except rejected large
    /// steps (whose fresh draw is discarded and leaves the state as it is, so
    /// the eager one stays up to date after every accepted proposal), the
    /// lazy one only in some, and in every rejected small step (whose
    /// discarded draw the eager one would otherwise have consumed alone,
    /// between the draws the lazy one replays). Before the lazy sampler
    /// reads, its stream is set to the eager one's as it was at the first
    /// proposal whose draw the lazy read replays: the proposal itself for a
    /// large step, else the last accepted large step (the fresh uniform) or
    /// the one after the lazy sampler's previous read, whichever is later.
    /// The eager sampler is itself checked against an explicit model
    /// (proposal = step(current, draw), or a fresh draw for a large step;
    /// current changes only on accept), so a rejected proposal must leave
    /// the old value exactly.
    #[test]
    fn lazy_mutation_equals_eager() {
        let mut eager = PrimarySamples::<4>::new(9, 2);
        let mut lazy = eager.clone();
        let mut plan = PcgSampler::new(10, 0);
        let step = SmallStep::default();
        let kernel = step.kernel();
        let mut snapshots: Vec<PcgSampler> = Vec::new();
        let mut model: Option<u32> = None;
        let (mut last_lazy_read, mut last_large) = (None::<usize>, 0usize);
        let (mut lazy_reads, mut long_catch_ups, mut stale_reads) = (0, 0, 0);
        for p in 0..5000usize {
            let large = plan.next_f32() < 0.2;
            let accept = plan.next_f32() < 0.7;
            let eager_reads = accept || !large;
            let lazy_reads_now = eager_reads && (!accept || plan.next_f32() < 0.1);
            snapshots.push(eager.rng.clone());

            eager.start_iteration(large, step);
            lazy.start_iteration(large, step);
            if eager_reads {
                let f = eager.next_f32();
                let e = eager.proposed[0];
                assert_eq!(f, u32_to_unit_f32(e));
                let mut m = snapshots[p].clone();
                let expected = if large {
                    m.next_u32()
                } else {
                    let cur = *model.get_or_insert_with(|| m.next_u32());
                    kernel.apply(cur, m.next_u32())
                };
                assert_eq!(e, expected, "proposal {p}: eager differs from the model");
                if accept {
                    model = Some(e);
                }
                if lazy_reads_now {
                    let from = if large {
                        p
                    } else {
                        last_lazy_read.map_or(0, |r| r + 1).max(last_large)
                    };
                    if p - from > 3 {
                        long_catch_ups += 1;
                    }
                    if !large && lazy.modified[0] < lazy.last_large_step {
                        stale_reads += 1;
                    }
                    lazy.rng = snapshots[from].clone();
                    lazy.next_f32();
                    assert_eq!(
                        lazy.proposed[0], e,
                        "proposal {p}: lazy differs from eager (replay from {from})"
                    );
                    last_lazy_read = Some(p);
                    lazy_reads += 1;
                }
            }
            if accept {
                eager.accept();
                lazy.accept();
                if large {
                    last_large = p;
                }
            } else {
                eager.reject();
                lazy.reject();
            }
            assert_eq!(eager.iteration(), lazy.iteration());
        }
        // The schedule exercised what it is meant to.
        assert!(
            lazy_reads > 1000 && long_catch_ups > 100 && stale_reads > 100,
            "{lazy_reads} {long_catch_ups} {stale_reads}"
        );
    }

    /// With every coordinate brought up to date first, a rejected proposal
    /// (large or small, reading fewer or more than D numbers) leaves the
    /// stored state bit for bit as it was; an accepted one changes exactly
    /// the coordinates it read, and a large step marks the others stale.
    #[test]
    fn rejected_proposal_leaves_the_state_unchanged() {
        const D: usize = 16;
        let mut s = PrimarySamples::<D>::new(5, 5);
        let mut plan = PcgSampler::new(6, 0);
        let step = SmallStep::default();
        for _ in 0..3000 {
            for i in 0..D {
                s.catch_up(i);
            }
            let before = s.clone();
            let large = plan.next_f32() < 0.3;
            let reads = (plan.next_u32() % (D as u32 + 8)) as usize;
            s.start_iteration(large, step);
            for i in 0..reads {
                let v = s.next_f32();
                assert!((0.0..1.0).contains(&v));
                if i < D {
                    assert_eq!(v, u32_to_unit_f32(s.proposed[i]));
                }
            }
            assert_eq!(s.coordinates_read(), reads);
            if plan.next_f32() < 0.5 {
                s.reject();
                assert_eq!(s.values, before.values);
                assert_eq!(s.modified, before.modified);
                assert_eq!(
                    (s.iteration, s.last_large_step),
                    (before.iteration, before.last_large_step)
                );
            } else {
                s.accept();
                assert_eq!(s.iteration, before.iteration + 1);
                for i in 0..D {
                    if i < reads {
                        assert_eq!((s.values[i], s.modified[i]), (s.proposed[i], s.iteration));
                    } else {
                        assert_eq!(
                            (s.values[i], s.modified[i]),
                            (before.values[i], before.modified[i])
                        );
                        assert_eq!(s.modified[i] < s.last_large_step, large);
                    }
                }
            }
        }
    }

    // ----- dimension -----

    /// A sampler that counts its reads and always returns 0.5.
    struct Counting(usize);

    impl Sampler for Counting {
        fn next_f32(&mut self) -> f32 {
            self.0 += 1;
            0.5
        }
    }

    /// The longest path the tracer can make reads exactly
    /// `primary_dimension − 2` numbers (the film's two are the chain's):
    /// between two large parallel white-ish planes, without emitters (so
    /// nothing ends the path but the segment limit; light sampling still
    /// draws its 3 numbers), every draw 0.5 bounces at 45° and survives
    /// roulette (0.5 < survival 0.9).
    #[test]
    fn default_dimension_covers_the_path_tracer() {
        assert_eq!(primary_dimension(&PathTracer::default()), DEFAULT_DIMENSION);
        let white = Material::diffuse(Vec3::splat(0.9));
        let big = 1e5;
        let scene = Quads {
            quads: std::vec![
                Quad::new(
                    Vec3::new(-big, -1.0, -big),
                    Vec3::new(0.0, 0.0, 2.0 * big),
                    Vec3::new(2.0 * big, 0.0, 0.0),
                    white
                ),
                Quad::new(
                    Vec3::new(-big, 1.0, -big),
                    Vec3::new(2.0 * big, 0.0, 0.0),
                    Vec3::new(0.0, 0.0, 2.0 * big),
                    white
                ),
            ],
            emitter: None,
            camera: Camera::look_at(Vec3::ZERO, Vec3::new(0.0, -1.0, -1.0), Vec3::Y, 40.0, 4, 4)
                .unwrap(),
        };
        for (max_segments, roulette_after) in
            [(16, 3), (5, 0), (5, 1), (5, 9), (1, 3), (2, 3), (0, 3)]
        {
            let tracer = PathTracer {
                max_segments,
                roulette_after,
                glossiness_scale: 1.0,
            };
            let mut c = Counting(0);
            tracer.sample_film(&scene, Vec2::new(2.0, 2.0), &mut c);
            assert_eq!(c.0 + 2, primary_dimension(&tracer), "{tracer:?}");
        }
    }

    #[test]
    fn chain_size() {
        assert_eq!(core::mem::size_of::<PssmltChain>(), 1816);
        assert_eq!(core::mem::size_of::<PssmltChain<DEFAULT_DIMENSION>>(), 1816);
    }

    // ----- the chain -----

    /// Sums splats per block of `BW × BH` pixels.
    struct BlockFilm {
        blocks: Vec<Vec3>,
        splats: u64,
    }

    const BW: u32 = 2;
    const BH: u32 = 3;
    const BLOCKS_X: u32 = WIDTH / BW;
    const BLOCKS: usize = (BLOCKS_X * (HEIGHT / BH)) as usize;

    fn block_of(film: Vec2) -> usize {
        let x = (film.x as u32).min(WIDTH - 1) / BW;
        let y = (film.y as u32).min(HEIGHT - 1) / BH;
        (y * BLOCKS_X + x) as usize
    }

    impl Splat for BlockFilm {
        fn splat(&mut self, film: Vec2, value: Vec3) {
            assert!(
                film.x >= 0.0 && film.x < WIDTH as f32 && film.y >= 0.0 && film.y < HEIGHT as f32,
                "{film}"
            );
            assert!(is_finite3(value));
            self.blocks[block_of(film)] += value;
            self.splats += 1;
        }
    }

    /// The chain's normalized image agrees with path tracing block by block,
    /// and its b with the path tracer's mean luminance.
    ///
    /// Chain: 24 independent seeds (streams), each bootstrapped from 2000
    /// candidates and run for 80 000 steps, resolved with its own b:
    /// block mean = N_pixels · b / M · (Σ splats in the block) / n_block. The
    /// estimate is the mean over seeds, its standard error the seeds' sample
    /// standard deviation / √24 (this captures the chain's autocorrelation,
    /// which a per-step variance would not, and the error of each seed's b,
    /// which moves all blocks of a seed together and dominates here).
    /// Path tracer: 10⁶ samples uniform over the film; block mean =
    /// N_pixels / n_block · (1/N) Σ c_i 1_block(i), standard error from the
    /// per-sample variance.
    /// Bound: |difference| < 4 √(se_pt² + se_chain²) per 2×3-pixel block and
    /// channel (54 comparisons, strongly correlated through b). With
    /// se_chain estimated from 23 degrees of freedom the statistic is about
    /// Student-t₂₃, P(|t| > 4) ≈ 6·10⁻⁴ each. Blocks that see only the sky
    /// must be exactly 0 in both.
    /// b: merged over seeds (bootstrap and large steps, all independent
    /// uniform vectors), compared to the tracer's mean luminance within
    /// 4 √(se_b² + se_pt²) (both from ≥ 10⁶ independent terms: normal).
    ///
    /// Checked to fail when the (1 − a) splat is dropped, the splat is not
    /// divided by f*, small steps also feed b, the acceptance uses √f*, the
    /// small step always moves up, or a rejected proposal is kept.
    #[test]
    fn chain_matches_path_tracing() {
        let scene = room();
        let tracer = PathTracer::default();
        let config = PssmltConfig::default();
        let n_pixels = (WIDTH * HEIGHT) as f64;
        let n_block = (BW * BH) as f64;

        // Path-traced reference.
        let samples = 1_000_000u32;
        let mut rng = PcgSampler::new(100, 0);
        let mut sum = std::vec![[0.0f64; 3]; BLOCKS];
        let mut sum2 = std::vec![[0.0f64; 3]; BLOCKS];
        let (mut lum, mut lum2) = (0.0f64, 0.0f64);
        for _ in 0..samples {
            let film = Vec2::new(
                raster(rng.next_f32(), WIDTH),
                raster(rng.next_f32(), HEIGHT),
            );
            let c = tracer.sample_film(&scene, film, &mut rng).value;
            let k = block_of(film);
            for ch in 0..3 {
                let z = c[ch] as f64 * n_pixels / n_block;
                sum[k][ch] += z;
                sum2[k][ch] += z * z;
            }
            let l = luminance(c) as f64;
            lum += l;
            lum2 += l * l;
        }
        let n = samples as f64;
        let pt_mean = |k: usize, ch: usize| sum[k][ch] / n;
        let pt_se =
            |k: usize, ch: usize| ((sum2[k][ch] / n - pt_mean(k, ch).powi(2)) / (n - 1.0)).sqrt();
        let lum_mean = lum / n;
        let lum_se = ((lum2 / n - lum_mean * lum_mean) / (n - 1.0)).sqrt();

        // Chains.
        let seeds = 24u64;
        let steps = 80_000u32;
        let mut estimates: Vec<Vec<Vec3>> = Vec::new();
        let mut b_all = NormalizationEstimate::default();
        let (mut small, mut large) = (ProposalStats::default(), ProposalStats::default());
        for s in 0..seeds {
            let (mut chain, mut b) =
                PssmltChain::<DEFAULT_DIMENSION>::bootstrap(&scene, &tracer, &config, 42, s, 2000)
                    .unwrap();
            let mut film = BlockFilm {
                blocks: std::vec![Vec3::ZERO; BLOCKS],
                splats: 0,
            };
            for _ in 0..steps {
                chain.step(&scene, &tracer, &config, &mut film, &mut b);
                assert!(chain.target() > 0.0 && chain.target().is_finite());
            }
            let scale = (n_pixels * b.mean() / steps as f64 / n_block) as f32;
            estimates.push(film.blocks.iter().map(|v| *v * scale).collect());
            b_all.merge(&b);
            small.merge(&chain.small);
            large.merge(&chain.large);
            assert_eq!(chain.dropped_non_finite, 0);
        }
        assert_eq!(small.proposed + large.proposed, seeds * steps as u64);
        let large_fraction = large.proposed as f64 / (seeds * steps as u64) as f64;
        assert!((large_fraction - 0.3).abs() < 0.01, "{large_fraction}");
        // Small steps should be accepted far more often than large ones here.
        assert!(
            small.acceptance_rate() > large.acceptance_rate(),
            "{small:?} {large:?}"
        );

        let m = seeds as f64;
        let (mut worst, mut dark_blocks) = (0.0f64, 0u32);
        for k in 0..BLOCKS {
            for ch in 0..3 {
                let mean = estimates.iter().map(|e| e[k][ch] as f64).sum::<f64>() / m;
                let var = estimates
                    .iter()
                    .map(|e| (e[k][ch] as f64 - mean).powi(2))
                    .sum::<f64>()
                    / (m - 1.0);
                let se = (var / m + pt_se(k, ch).powi(2)).sqrt();
                // Blocks that only see the sky are exactly 0 in both.
                let diff = mean - pt_mean(k, ch);
                let z = if se > 0.0 {
                    diff / se
                } else if diff == 0.0 {
                    0.0
                } else {
                    f64::INFINITY
                };
                dark_blocks += (se == 0.0 && mean == 0.0) as u32;
                worst = worst.max(z.abs());
                assert!(
                    z.abs() < 4.0,
                    "block {k} channel {ch}: chain {mean} vs path tracing {} (se {se}, z {z})",
                    pt_mean(k, ch)
                );
            }
        }
        let b_se = (b_all.standard_error().powi(2) + lum_se * lum_se).sqrt();
        let zb = (b_all.mean() - lum_mean) / b_se;
        assert!(
            zb.abs() < 4.0,
            "b = {} vs mean luminance {lum_mean} (se {b_se}, z {zb})",
            b_all.mean()
        );
        assert!(dark_blocks < 3 * BLOCKS as u32 / 4, "{dark_blocks} dark");
        std::println!(
            "worst block z {worst:.2} ({dark_blocks} dark), b z {zb:.2}, small {small:?}, large {large:?}"
        );
    }

    /// Same seed and stream, same chain; another stream, another chain; no
    /// light, a clear error.
    #[test]
    fn bootstrap_is_deterministic_and_reports_darkness() {
        let scene = room();
        let tracer = PathTracer::default();
        let config = PssmltConfig::default();
        let run = |stream: u64| {
            let (mut chain, mut b) = PssmltChain::<DEFAULT_DIMENSION>::bootstrap(
                &scene, &tracer, &config, 7, stream, 300,
            )
            .unwrap();
            let mut film = BlockFilm {
                blocks: std::vec![Vec3::ZERO; BLOCKS],
                splats: 0,
            };
            for _ in 0..2000 {
                chain.step(&scene, &tracer, &config, &mut film, &mut b);
            }
            (
                chain.film(),
                chain.contribution(),
                chain.small,
                chain.large,
                b,
                film.blocks,
            )
        };
        let a = run(3);
        assert_eq!(a, run(3));
        assert_ne!(a, run(4));

        let err = PssmltChain::<DEFAULT_DIMENSION>::bootstrap(&scene, &tracer, &config, 7, 0, 0)
            .unwrap_err();
        assert_eq!(err, BootstrapError::NoCandidates);
        // The light turned to face the sky and the wall cut below it:
        // nothing it lights is seen, and the camera sees its black back.
        let mut dark = room();
        let light = &mut dark.quads[2];
        core::mem::swap(&mut light.e1, &mut light.e2);
        light.normal = -light.normal;
        dark.quads[1].e2 = Vec3::new(0.0, 1.5, 0.0);
        let err = PssmltChain::<DEFAULT_DIMENSION>::bootstrap(&dark, &tracer, &config, 7, 0, 500)
            .unwrap_err();
        assert_eq!(err, BootstrapError::NoLightCarryingPath { candidates: 500 });
        assert!(std::format!("{err}").contains("500"));
    }

    /// Proposals that carry no light are rejected and counted, never become
    /// the state; the stored-dimension-overflow path (a tracer reading more
    /// than D numbers) runs.
    #[test]
    fn zero_proposals_are_rejected_and_small_d_works() {
        let scene = room();
        let tracer = PathTracer::default();
        let config = PssmltConfig::default();
        let (mut chain, mut b) =
            PssmltChain::<8>::bootstrap(&scene, &tracer, &config, 1, 1, 200).unwrap();
        let mut film = BlockFilm {
            blocks: std::vec![Vec3::ZERO; BLOCKS],
            splats: 0,
        };
        for _ in 0..5000 {
            let out = chain.step(&scene, &tracer, &config, &mut film, &mut b);
            assert!((0.0..=1.0).contains(&out.acceptance));
            assert!(chain.target() > 0.0 && chain.target().is_finite());
        }
        assert!(chain.small.rejected_zero > 0 && chain.large.rejected_zero > 0);
        assert!(chain.small.accepted + chain.small.rejected_zero <= chain.small.proposed);
    }

    /// A state whose f* is subnormal (a dim path: the tracer's f/p can be
    /// anywhere in f32's range) splats finite, non-negative values
    /// (`sampler` fuzz finding crash-61279ae8: (1 − a)/f* overflowed and the
    /// splat became [∞, NaN, NaN]). Their luminance is (1 − a) only up to
    /// the subnormal rounding of f* (6% at f* = 2⁻¹⁴⁹): the splat is
    /// c = f / f* with the very f* the chain targets, which is what keeps
    /// E[c] = ∫ f / b exact.
    #[test]
    fn subnormal_targets_splat_finite_values() {
        struct Check(u32);
        impl Splat for Check {
            fn splat(&mut self, _film: Vec2, value: Vec3) {
                assert!(
                    is_finite3(value) && value.min_element() >= 0.0,
                    "splat {value}"
                );
                self.0 += 1;
            }
        }
        let scene = room();
        let tracer = PathTracer::default();
        let config = PssmltConfig::default();
        let (mut chain, mut b) =
            PssmltChain::<8>::bootstrap(&scene, &tracer, &config, 1, 1, 200).unwrap();
        let mut splats = Check(0);
        let mut kept = 0;
        for tiny in [1e-39f32, 1e-44, f32::from_bits(1)] {
            // Red only: luminance 0.2126 · r, r chosen so that f* is
            // subnormal. Each step from that state; the ones that keep it
            // (a < 1, e.g. a zero proposal) splat it with weight 1 − a.
            for _ in 0..200 {
                chain.contribution = Vec3::new(tiny / 0.2126, 0.0, 0.0);
                chain.target = luminance(chain.contribution);
                assert!(chain.target > 0.0 && chain.target < f32::MIN_POSITIVE);
                let out = chain.step(&scene, &tracer, &config, &mut splats, &mut b);
                kept += (out.acceptance < 1.0) as u32;
            }
        }
        assert!(kept > 10, "only {kept} steps splatted the subnormal state");
    }
}
