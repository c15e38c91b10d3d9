//! The interface every Metropolis estimator of the kernel offers a driver:
//! path-space MLT ([`crate::MltChain`]), the replica ensemble
//! ([`crate::Ensemble`]) and primary-sample-space MLT
//! ([`crate::PssmltChain`]). A driver (the host's threads, an embedder's
//! main loop) bootstraps chains, steps them into a [`Splat`] target and
//! resolves the image from their normalization and step counts; it needs
//! nothing else of them.

use crate::combined::{CombinedWeights, PoolSample};
use crate::error::Error;
use crate::mh::{NormalizationEstimate, Splat};
use crate::sampler::PcgSampler;
use crate::scene::SceneQuery;

/// A Markov chain that makes a picture.
///
/// Each chain owns its configuration, its random stream, its estimate of
/// the normalization b = ∫ f* dμ (bootstrap and every independent proposal
/// since) and its statistics. Over all chains of a render, with M the sum
/// of what [`Chain::step`] returned and b the chains' estimates merged,
/// a pixel's value is N_pixels · b / M · (its accumulated splats)
/// ([`NormalizationEstimate::image_scale`]; docs/method.md §6).
pub trait Chain {
    /// What the chain needs to know besides the scene.
    type Config;
    /// Acceptance statistics, merged over chains for a report.
    type Stats: ChainStats;

    /// Starts a chain without start-up bias on PCG stream `stream` of
    /// `seed`, from `candidates` independent paths (docs/method.md §6).
    /// Chains of one render use distinct streams.
    fn bootstrap<S: SceneQuery + ?Sized>(
        scene: &S,
        config: &Self::Config,
        seed: u64,
        stream: u64,
        candidates: u32,
    ) -> Result<Self, Error>
    where
        Self: Sized;

    /// One mutation (a sweep of every level, for an ensemble), its expected
    /// values splatted into `splat`. Returns how many picture-making steps
    /// it splatted: the M of the normalization.
    fn step<S: SceneQuery + ?Sized, F: Splat + ?Sized>(&mut self, scene: &S, splat: &mut F) -> u32;

    /// Adds `n` independent samples to the normalization estimate without
    /// touching the chain's state: refines b when the bootstrap was too
    /// small for the wanted accuracy.
    fn refine_normalization<S: SceneQuery + ?Sized>(&mut self, scene: &S, n: u32);

    /// The chain's estimate of b so far.
    fn normalization(&self) -> &NormalizationEstimate;

    /// The chain's acceptance statistics so far.
    fn stats(&self) -> &Self::Stats;

    /// The mutations one [`Chain::step`] counts for in a per-pixel budget:
    /// 1 for a single chain; a replica sweep counts its level-0 moves, so
    /// that a budget buys level 0 the same work however the sweep is
    /// scheduled.
    fn mutations_per_step(&self) -> u32 {
        1
    }

    // Starting from a render-wide bootstrap pool (docs/method.md §6,
    // "Start-up bias"): a driver draws independent candidates at every
    // level on streams of its own, estimates b from level 0's, resamples
    // every chain's start state at each level from that level's draws and
    // starts each chain with `start_from`.
    // [`Chain::bootstrap`] is the same done by one chain on its own stream.

    /// One independent sample as a bootstrap pool keeps it.
    type Candidate: Clone + Default;

    /// Draws one independent sample of level `level`'s independent proposal
    /// into `out`; returns its resampling weight f*/p at that level (0 when
    /// it carries no light), for level 0 also its term of b. Each level
    /// resamples its starts from its own draws: level 0's generator reaches
    /// a relaxed level's broad lobes too rarely for f*_k/p_0 to be a usable
    /// weight: its heavy tail starts many chains from the same few paths.
    fn draw_candidate<S: SceneQuery + ?Sized>(
        scene: &S,
        config: &Self::Config,
        level: usize,
        sampler: &mut PcgSampler,
        out: &mut Self::Candidate,
    ) -> f64;

    /// How many start states a chain takes (its levels; 1 but for an
    /// ensemble).
    fn start_levels(_config: &Self::Config) -> usize {
        1
    }

    /// A chain on PCG stream `stream` of `seed` whose level k starts at
    /// `starts[k]` (a level-k candidate resampled by its weight). Its
    /// estimate of b starts empty: the pool's estimate belongs to the
    /// driver, which pools it with the chains'.
    fn start_from<S: SceneQuery + ?Sized>(
        scene: &S,
        config: &Self::Config,
        seed: u64,
        stream: u64,
        starts: &[Self::Candidate],
    ) -> Result<Self, Error>
    where
        Self: Sized;

    /// Makes `candidate`, a start of level `level − 1`, a start of level
    /// `level`, for a level whose own draws carried no light (a hot level
    /// that sees less of the scene's light than level 0, as `light-duct`'s
    /// do: docs/method.md §8, "Where the ladder breaks"); `false` when it
    /// cannot be. Any start with f*_k > 0 is a valid one: only the start-up
    /// bias, which the chains' mixing removes, depends on it. The default
    /// cannot (a one-level chain has no hotter level), so the pool's
    /// refusal names the level.
    fn start_at_hotter_level<S: SceneQuery + ?Sized>(
        scene: &S,
        config: &Self::Config,
        level: usize,
        rng: &mut PcgSampler,
        candidate: &mut Self::Candidate,
    ) -> bool {
        let _ = (scene, config, level, rng, candidate);
        false
    }

    /// Gives a chain started by [`Chain::start_from`] the pool's estimates
    /// of every level's b_k (`levels[k]`, from the candidates drawn at
    /// level k), for estimators that weigh levels by them (an ensemble's
    /// mixture estimator); the others ignore it. Level 0's b for the image
    /// stays the driver's.
    fn seed_level_normalizations(&mut self, levels: &[NormalizationEstimate]) {
        let _ = levels;
    }

    /// Whether chains of `config` splat level 0's large steps as
    /// independent samples of the generator that draws level 0's pool
    /// candidates (the combined estimator over large steps, docs/method.md
    /// §14), so that a pool's level-0 draws can join them as independent
    /// samples of their own ([`Chain::pool_sample`], docs/method.md §23).
    fn splats_pool_samples(config: &Self::Config) -> bool {
        let _ = config;
        false
    }

    /// A level-0 candidate (from [`Chain::draw_candidate`] at level 0) as
    /// the independent sample one of level 0's large steps would splat;
    /// `None` when it carries no light, or where
    /// [`Chain::splats_pool_samples`] is false.
    fn pool_sample(config: &Self::Config, candidate: &Self::Candidate) -> Option<PoolSample> {
        let _ = (config, candidate);
        None
    }

    /// The weights a chain started by [`Chain::start_from`] (and given the
    /// pool's estimates by [`Chain::seed_level_normalizations`]) gives its
    /// large steps' independent samples: every chain of a render has the
    /// same, and the pool's samples are splatted with them.
    /// [`CombinedWeights::NONE`] where it splats none.
    fn large_step_weights(&mut self) -> CombinedWeights {
        CombinedWeights::NONE
    }

    /// Weighs `extra` more independent samples per counted step into the
    /// weights of [`Chain::large_step_weights`] (the pool's draws that join
    /// the picture: [`CombinedWeights::with_extra_rate`]); every chain of a
    /// render is given the same before it steps. Nothing where it splats
    /// none.
    fn weigh_pool_samples(&mut self, extra: f64) {
        let _ = extra;
    }

    /// For chains that estimate every level's b_k from the independent
    /// paths of all levels pooled (an ensemble's mixture estimator): what
    /// `candidate`, drawn at one of the levels with `shares[i]` of the draws
    /// made at level i, adds to level k's estimate, in `out[k]`. `false`
    /// (the default) when each level's estimate takes only its own draws,
    /// f*_k/p_k.
    fn pooled_level_weights<S: SceneQuery + ?Sized>(
        scene: &S,
        config: &Self::Config,
        candidate: &Self::Candidate,
        shares: &[f64],
        out: &mut [f64],
    ) -> bool {
        let _ = (scene, config, candidate, shares, out);
        false
    }
}

/// Statistics that add up over chains.
pub trait ChainStats: Copy + Default {
    /// Adds `other`'s counts to these.
    fn merge(&mut self, other: &Self);
}
