//! What a render is asked to do, independent of where the request came
//! from (the command line, the benchmarks, a test).

use std::time::Duration;

/// The light-transport methods, in the order the command line lists them
/// (see [`Method::description`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Method {
    Remlt,
    Pt,
    Mlt,
    Pssmlt,
}

impl Method {
    pub const ALL: [Method; 4] = [Method::Remlt, Method::Pt, Method::Mlt, Method::Pssmlt];

    /// The name on the command line, in file names and in reports.
    pub fn name(self) -> &'static str {
        match self {
            Method::Remlt => "remlt",
            Method::Pt => "pt",
            Method::Mlt => "mlt",
            Method::Pssmlt => "pssmlt",
        }
    }

    /// One line for a person choosing a method (the command's help).
    pub fn description(self) -> &'static str {
        match self {
            Method::Remlt => {
                "Replica-exchange MLT over relaxed glossiness levels (the paper's method)"
            }
            Method::Pt => {
                "Path tracing with next-event estimation and MIS (the unbiased reference)"
            }
            Method::Mlt => "Path-space Metropolis light transport (the paper's baseline)",
            Method::Pssmlt => "Primary-sample-space MLT (Kelemen et al. 2002)",
        }
    }

    pub fn is_metropolis(self) -> bool {
        self != Method::Pt
    }
}

/// When a render ends.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Budget {
    /// This many samples per pixel (path tracing) or mutations per pixel
    /// (the Metropolis methods; a replica sweep counts its level-0 moves).
    /// The image then depends only on the seed and the thread count.
    PerPixel(u32),
    /// This much wall time, a Metropolis method's bootstrap included.
    Time(Duration),
}

pub use tempera_kernel::{Estimator, Independent, SwapSchedule};

/// The replica ladder's size.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Levels {
    /// The paper's m = round(log₂ n_M) (docs/method.md §4).
    Auto,
    /// The paper's ladder with at most this many levels, between the same
    /// ends (`auto:N`; [`tempera_kernel::Ladder::paper_at_most`]). The
    /// default caps at three ([`tempera_kernel::DEFAULT_LEVEL_CAP`]: README,
    /// "Four levels at today's defaults" and "Two to six levels").
    AtMost(usize),
    /// This many levels, spaced geometrically from n_M down to 2.
    Count(usize),
    /// Placed by a warm-up on the paper's ladder so that swaps where a path
    /// has a glossy vertex are accepted at about this rate
    /// ([`super::metropolis::warmup`]).
    Feedback(f64),
    /// The paper's ladder down to its first level whose b_k is below this
    /// share of b_0, measured by a probe of independent draws
    /// ([`super::metropolis::warmup::bright_ladder`]).
    Bright(f64),
    /// Level 0 and one level per weight, each blending the real lobe with
    /// the lobe at n = 2 by that weight ([`tempera_kernel::Ladder::blended`],
    /// docs/method.md §18).
    Blend(BlendWeights),
}

/// The rough lobe's weight at each relaxed level of a blended ladder.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BlendWeights {
    weights: [f32; BlendWeights::MAX],
    len: usize,
}

impl BlendWeights {
    /// The most relaxed levels a blended ladder takes on the command line.
    pub const MAX: usize = 8;

    /// `--levels blend`: three relaxed levels, the first mostly the real
    /// scene, the last the paper's top level (the weights of the first
    /// measurement, docs/method.md §18).
    pub const DEFAULT: BlendWeights = BlendWeights {
        weights: [0.1, 0.4, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        len: 3,
    };

    /// The weights, level 1 first.
    pub fn weights(&self) -> &[f32] {
        &self.weights[..self.len]
    }
}

impl Default for Levels {
    fn default() -> Self {
        Levels::AtMost(tempera_kernel::DEFAULT_LEVEL_CAP)
    }
}

impl Levels {
    /// The command line's value.
    pub fn name(self) -> String {
        match self {
            Levels::Auto => "auto".into(),
            Levels::AtMost(n) => format!("auto:{n}"),
            Levels::Count(n) => n.to_string(),
            Levels::Feedback(rate) => format!("feedback:{rate}"),
            Levels::Bright(share) => format!("bright:{share}"),
            Levels::Blend(w) if w == BlendWeights::DEFAULT => "blend".into(),
            Levels::Blend(w) => {
                let w: Vec<String> = w.weights().iter().map(f32::to_string).collect();
                format!("blend:{}", w.join("/"))
            }
        }
    }

    /// Reads the command line's value (`--levels`, and the benchmark's
    /// `levels=` part): `auto`, `auto:N`, a count, `feedback`,
    /// `feedback:RATE`, `bright`, `bright:SHARE`, `blend` or
    /// `blend:W1/W2/..` (commas also separate the weights on the command
    /// line; the benchmark's method list takes `/`).
    pub fn parse(s: &str) -> Result<Levels, String> {
        let max = tempera_kernel::DEFAULT_MAX_LEVELS;
        if s == "blend" {
            return Ok(Levels::Blend(BlendWeights::DEFAULT));
        }
        if let Some(list) = s.strip_prefix("blend:") {
            return parse_blend(s, list);
        }
        if s == "auto" {
            return Ok(Levels::Auto);
        }
        if let Some(cap) = s.strip_prefix("auto:") {
            return match cap.parse::<usize>() {
                Ok(n) if (1..=max).contains(&n) => Ok(Levels::AtMost(n)),
                _ => Err(format!(
                    "{s:?}: the most levels of `auto:N` must be a number from 1 to {max}"
                )),
            };
        }
        if s == "feedback" {
            return Ok(Levels::Feedback(
                tempera_kernel::feedback::DEFAULT_SWAP_TARGET,
            ));
        }
        if let Some(rate) = s.strip_prefix("feedback:") {
            return match rate.parse::<f64>() {
                Ok(r) if r > 0.0 && r < 1.0 => Ok(Levels::Feedback(r)),
                _ => Err(format!(
                    "{s:?}: the swap rate of `feedback:RATE` must be a number between 0 and 1 \
                     (exclusive; 0.2 to 0.4 is the usual band)"
                )),
            };
        }
        if s == "bright" {
            return Ok(Levels::Bright(tempera_kernel::DEFAULT_DARK_SHARE));
        }
        if let Some(share) = s.strip_prefix("bright:") {
            return match share.parse::<f64>() {
                Ok(r) if r > 0.0 && r < 1.0 => Ok(Levels::Bright(r)),
                _ => Err(format!(
                    "{s:?}: the share of b_0 of `bright:SHARE` must be a number between 0 and 1 \
                     (exclusive; a level whose light is below it is dark)"
                )),
            };
        }
        match s.parse::<usize>() {
            Ok(n) if (1..=max).contains(&n) => Ok(Levels::Count(n)),
            _ => Err(format!(
                "{s:?} must be `auto`, `auto:N`, a number of levels from 1 to {max}, \
                 `feedback`, `feedback:RATE`, `bright`, `bright:SHARE`, `blend` or \
                 `blend:W1/W2/..`"
            )),
        }
    }
}

/// `blend:` weights: 1 to [`BlendWeights::MAX`] numbers in (0, 1], each at
/// least the one before (a level is at least as rough as the one below).
fn parse_blend(s: &str, list: &str) -> Result<Levels, String> {
    let mut w = BlendWeights {
        weights: [0.0; BlendWeights::MAX],
        len: 0,
    };
    for (i, part) in list.split(['/', ',']).enumerate() {
        let v = match part.trim().parse::<f32>() {
            Ok(v) if v > 0.0 && v <= 1.0 => v,
            _ => {
                return Err(format!(
                    "{s:?}: weight {} ({part:?}) of `blend:W1/W2/..` must be a number in (0, 1]",
                    i + 1
                ));
            }
        };
        if i >= BlendWeights::MAX {
            return Err(format!(
                "{s:?}: `blend:` takes at most {} weights",
                BlendWeights::MAX
            ));
        }
        if i > 0 && v < w.weights[i - 1] {
            return Err(format!(
                "{s:?}: the weights of `blend:` must not decrease (level {} is {v}, below level {}'s {})",
                i + 1,
                i,
                w.weights[i - 1]
            ));
        }
        w.weights[i] = v;
        w.len = i + 1;
    }
    Ok(Levels::Blend(w))
}

/// How the path-space chains size their perturbations (docs/method.md §8).
/// Per-vertex sizes are the default: at equal time they lowered plain MLT's
/// relMSE 1.2–2.4× on `paper`, `sphere-caustics` and `reflector-room`
/// (README, "What each part of the replica method did").
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PerturbationRule {
    /// The paper's: every vertex of a level moves by up to the level's one
    /// angle.
    LevelAngle,
    /// Each vertex by its own lobes at the level, log-uniform radii
    /// ([`tempera_kernel::LobeSizes::DEFAULT`]).
    #[default]
    PerVertex,
}

impl PerturbationRule {
    /// The command line's name.
    pub fn name(self) -> &'static str {
        match self {
            PerturbationRule::LevelAngle => "level-angle",
            PerturbationRule::PerVertex => "per-vertex",
        }
    }
}

/// What the bootstrap pool's level-0 paths do besides estimating b and
/// starting the chains, with the estimators that splat level 0's large
/// steps as independent samples (docs/method.md §23).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum BootstrapSamples {
    /// They join the picture as independent samples of the same generator
    /// as the large steps, weighed alike.
    #[default]
    Splat,
    /// They are dropped once b is estimated and the starts are drawn (the
    /// renders before docs/method.md §23).
    Discard,
}

impl BootstrapSamples {
    /// The command line's name.
    pub fn name(self) -> &'static str {
        match self {
            BootstrapSamples::Splat => "splat",
            BootstrapSamples::Discard => "discard",
        }
    }
}

/// Where the path-space methods' chains (mlt, remlt) move
/// (docs/method.md §9). Primary sample space is the default: with light
/// tracing it had the lower error for mlt on five scenes of six, and with
/// 36 level-0 moves as well for remlt on all six (against the paper's path
/// space and one move; README, "Light tracing in primary sample space").
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Space {
    /// On the path's vertices, by the perturbations of docs/method.md §6
    /// (the paper's).
    Path,
    /// On the random numbers of each level's generator, by Kelemen's small
    /// steps; the replica levels swap paths by inverting the generator.
    #[default]
    Primary,
}

impl Space {
    /// The command line's name.
    pub fn name(self) -> &'static str {
        match self {
            Space::Path => "path",
            Space::Primary => "primary",
        }
    }
}

/// The Metropolis methods' knobs; `None` takes each method's default.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MetropolisOptions {
    /// Independent chains in all (default: [`MetropolisOptions::chains`]).
    pub chains: Option<usize>,
    /// Level-0 candidates of the bootstrap pool (default: grow until b's
    /// relative standard error is under 1%).
    pub bootstrap: Option<u64>,
    /// Largest perturbation angle at level 0; the other levels keep their
    /// ratio to it.
    pub max_angle: Option<f32>,
    /// Probability of a large step per mutation, at every level.
    pub large_step_probability: Option<f32>,
    /// The replica ladder's levels.
    pub levels: Levels,
    /// Which neighbouring levels a sweep tries to swap (remlt).
    pub swaps: SwapSchedule,
    /// How the path-space methods size their perturbations.
    pub perturbation: PerturbationRule,
    /// Which samples make the picture; `None` is each method's default
    /// ([`MetropolisOptions::estimator`]).
    pub estimator: Option<Estimator>,
    /// Where mlt's and remlt's chains move.
    pub space: Space,
    /// Level 0's moves per replica sweep (remlt); `None` is
    /// [`DEFAULT_LEVEL0_MOVES`] ([`MetropolisOptions::level0_moves`]).
    pub level0_moves: Option<u32>,
    /// Probability of a path-space move per move of a primary-space chain;
    /// `None` is [`DEFAULT_PATH_MOVES`] ([`MetropolisOptions::path_moves_share`]).
    pub path_moves: Option<f32>,
    /// Probability that a large step of an mlt or remlt chain (every level,
    /// either space) is drawn by light tracing instead of from the camera;
    /// `None` is [`DEFAULT_LIGHT_TRACING`] ([`MetropolisOptions::light_tracing_share`]).
    pub light_tracing: Option<f32>,
    /// Probability that a large step of an mlt or remlt chain is drawn by
    /// the connection technique (a camera subpath joined to a light
    /// subpath); 0, the default, never.
    pub bidirectional: f32,
    /// Probability that a path-space perturbation of mlt or remlt
    /// reconnects at the first diffuse vertex after its start
    /// (docs/method.md §21); `None` is each space's default
    /// ([`MetropolisOptions::reconnection_share`]).
    pub reconnection: Option<f32>,
    /// Share of path-space perturbations that are caustic perturbations,
    /// re-traced from the light to the last diffuse vertex
    /// (docs/method.md §22); 0, the default, never.
    pub caustic: f32,
    /// With the combined estimator, what level 0's independent samples
    /// are: its large steps' paths (the default) or a next-event walk at
    /// each large step (primary space only; docs/method.md §15).
    pub independent: Independent,
    /// With the combined estimator, a chain step's share of an
    /// independent sample in the balance heuristic (primary space only;
    /// docs/method.md §15, §24); `None` is
    /// [`MetropolisOptions::chain_weight`]'s default.
    pub chain_weight: Option<f32>,
    /// What the bootstrap's level-0 paths do besides estimating b and
    /// starting the chains; `None` is [`BootstrapSamples::Splat`] where the
    /// estimator takes them ([`MetropolisOptions::splats_bootstrap`]).
    pub bootstrap_samples: Option<BootstrapSamples>,
}

/// The light-tracing share of mlt's and remlt's large steps when none is
/// given. In path space it lowered plain MLT's error 1.0–1.8× on the paper
/// scenes and the two scenes lit through glossy reflection; in primary
/// space it lowered the replica method's 1.4–2.8× on the same four scenes
/// and MLT's 1.3–1.7× on three of them (README, "Light-traced large
/// steps").
pub const DEFAULT_LIGHT_TRACING: f32 = 0.25;

/// Plain MLT's estimator when none is given: its large steps combined
/// with the chain (docs/method.md §14), which with
/// [`COMBINED_LARGE_STEP_PROBABILITY`] lowered its error on five of the six
/// benchmark scenes (README, "Large steps combined with the chain").
pub const DEFAULT_MLT_ESTIMATOR: Estimator = Estimator::Combined;

/// The replica method's estimator when none is given: level 0's large steps
/// combined with its chain, as plain MLT's (docs/method.md §14). With
/// [`COMBINED_LARGE_STEP_PROBABILITY`] it lowered the replica method's
/// error against level 0's chain alone at 0.3 on four of the six benchmark
/// scenes in one sitting and on all six in the next; the two scenes that
/// lost in the first are the ones whose sign changes between sittings
/// (README, "`remlt` defaults to combined at 0.5").
pub const DEFAULT_REMLT_ESTIMATOR: Estimator = Estimator::Combined;

/// The large-step probability of mlt and remlt when their large steps are
/// combined with the chain and none is given: combined, a large step is a
/// path tracer's sample as well as a proposal, so more of them pay where
/// the paper's 0.3 was chosen for proposals alone.
pub const COMBINED_LARGE_STEP_PROBABILITY: f32 = 0.5;

/// The share of a primary-space mlt or remlt chain's moves that are
/// path-space perturbations when none is given (docs/method.md §11). With
/// [`DEFAULT_RECONNECTION`] it lowered or kept both chains' error on all
/// six benchmark scenes over ten seeds in two sittings (README,
/// "Perturbations that reconnect at a diffuse vertex").
pub const DEFAULT_PATH_MOVES: f32 = 0.1;

/// The share of the path-space perturbations that reconnect at the first
/// diffuse vertex (docs/method.md §21) when none is given, in either
/// space: all of them. Measured with [`DEFAULT_PATH_MOVES`] in primary
/// space; in path space, against the half measured first, it lowered or
/// kept plain MLT's error on all six benchmark scenes over two sittings
/// (0.56× on `light-duct`) and the replica method's on four (README,
/// "Perturbations that reconnect at a diffuse vertex").
pub const DEFAULT_RECONNECTION: f32 = 1.0;

/// Level 0's moves per replica sweep when none is given: the paper's
/// schedule (1) spends most of a sweep on the relaxed levels, whose samples
/// its estimator does not use; 36 lowered the replica method's error on
/// every scene measured (docs/method.md §10; README, "Light tracing in
/// primary sample space").
pub const DEFAULT_LEVEL0_MOVES: u32 = 36;

/// The share of an independent sample one of level 0's chain steps counts
/// as when mlt and remlt in primary space weigh their large steps with the
/// chain and none is given (docs/method.md §24): a chain's steps are
/// correlated and worth fewer than their number. Against Kelemen's 1 it
/// lowered MLT's error on five of the six benchmark scenes and the replica
/// method's on four, in two sittings (README, "A chain step counted as a
/// fraction of a large step").
pub const DEFAULT_CHAIN_WEIGHT: f32 = 0.1;

/// Independent chains of a Metropolis render when `--chains` is not
/// given (at least [`MIN_CHAINS_PER_THREAD`] per thread).
pub const DEFAULT_CHAINS: usize = 64;

/// Independent replica ensembles of a remlt render when `--chains` is not
/// given (at least [`MIN_CHAINS_PER_THREAD`] per thread). More than
/// [`DEFAULT_CHAINS`]: in three sittings 1024 lowered the replica
/// method's error on the four hard scenes by 16–35% and kept it within
/// 6% on the paper scenes, while plain MLT's did not move consistently
/// (README, "How many chains"; docs/method.md §25).
pub const DEFAULT_ENSEMBLES: usize = 1024;

/// The fewest chains a thread runs by default.
pub const MIN_CHAINS_PER_THREAD: usize = 4;

/// The most chains a render takes (`--chains`, the benchmark's `chains=N`).
pub const MAX_CHAINS: usize = 1_000_000;

impl MetropolisOptions {
    /// The independent chains (remlt: ensembles) of a render of `method`
    /// on `threads` threads: the count given, else [`DEFAULT_ENSEMBLES`]
    /// for remlt and [`DEFAULT_CHAINS`] for the others, at least
    /// [`MIN_CHAINS_PER_THREAD`] per thread.
    pub fn chains(&self, method: Method, threads: usize) -> usize {
        let default = if method == Method::Remlt {
            DEFAULT_ENSEMBLES
        } else {
            DEFAULT_CHAINS
        };
        self.chains
            .unwrap_or((MIN_CHAINS_PER_THREAD * threads).max(default))
    }

    /// The share of an independent sample a level-0 chain step of `method`
    /// counts as in the combined estimator's weights: the one given, else
    /// [`DEFAULT_CHAIN_WEIGHT`] where mlt and remlt in primary space weigh
    /// their large steps with the chain, else 1 (Kelemen's weights; the
    /// next-event walks keep it: docs/method.md §15 found neither 1 nor 0.1
    /// better with them).
    pub fn chain_weight(&self, method: Method) -> f32 {
        let weighs = matches!(method, Method::Mlt | Method::Remlt)
            && self.space == Space::Primary
            && self.combines_large_steps(method);
        match self.chain_weight {
            Some(c) => c,
            None if weighs => DEFAULT_CHAIN_WEIGHT,
            None => 1.0,
        }
    }

    /// Level 0's moves per replica sweep of `method`: the one given (at
    /// least 1), else [`DEFAULT_LEVEL0_MOVES`] for remlt and 1 for the
    /// others (mlt in primary space runs as a one-level ensemble, whose
    /// schedule is one move per sweep).
    pub fn level0_moves(&self, method: Method) -> u32 {
        let default = if method == Method::Remlt {
            DEFAULT_LEVEL0_MOVES
        } else {
            1
        };
        self.level0_moves.unwrap_or(default).max(1)
    }

    /// The light-tracing share `method`'s large steps use: the one given,
    /// or [`DEFAULT_LIGHT_TRACING`] for mlt and remlt, and 0 for the
    /// methods without such large steps (pt, pssmlt).
    pub fn light_tracing_share(&self, method: Method) -> f32 {
        let chains = matches!(method, Method::Mlt | Method::Remlt);
        match self.light_tracing {
            Some(q) => q,
            None if chains => DEFAULT_LIGHT_TRACING,
            None => 0.0,
        }
    }

    /// `method`'s probability of a large step per mutation: the one given,
    /// else [`COMBINED_LARGE_STEP_PROBABILITY`] for mlt and remlt with
    /// their large steps combined, else `None`, the chain's own default
    /// (the paper's 0.3).
    pub fn large_step_probability(&self, method: Method) -> Option<f32> {
        let chains = matches!(method, Method::Mlt | Method::Remlt);
        self.large_step_probability.or((chains
            && matches!(
                self.estimator(method),
                Estimator::Combined | Estimator::MixtureCombined
            ))
        .then_some(COMBINED_LARGE_STEP_PROBABILITY))
    }

    /// Which samples make `method`'s picture: the estimator given, else
    /// [`DEFAULT_MLT_ESTIMATOR`] for mlt, [`DEFAULT_REMLT_ESTIMATOR`] for
    /// remlt, and the chain alone (the paper's) for pssmlt.
    pub fn estimator(&self, method: Method) -> Estimator {
        match (self.estimator, method) {
            (Some(e), _) => e,
            (None, Method::Mlt) => DEFAULT_MLT_ESTIMATOR,
            (None, Method::Remlt) => DEFAULT_REMLT_ESTIMATOR,
            (None, _) => Estimator::Level0,
        }
    }

    /// Why `independent` or `chain_weight` cannot go with `method` in
    /// `space`, if it cannot: what they need. Both are level 0's combined
    /// estimator's, which only mlt and remlt in primary space weigh this
    /// way.
    pub fn independent_refusal(&self, method: Method) -> Option<&'static str> {
        if self.independent == Independent::LargeSteps && self.chain_weight.is_none() {
            return None;
        }
        if !matches!(method, Method::Mlt | Method::Remlt) {
            Some("--method mlt or remlt")
        } else if self.estimator(method) != Estimator::Combined {
            Some("--estimator combined (the walks are its independent samples)")
        } else if self.space != Space::Primary {
            Some("--space primary (the path-space chains combine their large steps only)")
        } else {
            None
        }
    }

    /// Whether `method`'s estimator splats level 0's large steps as
    /// independent samples, of which the bootstrap pool's level-0 draws
    /// can be more: the combined estimator of mlt, remlt and pssmlt, with
    /// large steps (not next-event walks) as its independent samples.
    pub fn combines_large_steps(&self, method: Method) -> bool {
        method != Method::Pt
            && self.estimator(method) == Estimator::Combined
            && self.independent == Independent::LargeSteps
    }

    /// Whether `method`'s bootstrap pool's level-0 draws join the picture
    /// (docs/method.md §23): where it [combines large
    /// steps](MetropolisOptions::combines_large_steps), unless discarded.
    pub fn splats_bootstrap(&self, method: Method) -> bool {
        self.combines_large_steps(method)
            && self.bootstrap_samples.unwrap_or_default() == BootstrapSamples::Splat
    }

    /// The share of `method`'s moves that are path-space perturbations in
    /// a primary-space chain: the one given, else [`DEFAULT_PATH_MOVES`]
    /// for mlt and remlt in primary space, else 0 (a path-space chain
    /// makes nothing else; pt and pssmlt have no such moves).
    pub fn path_moves_share(&self, method: Method) -> f32 {
        let chains = matches!(method, Method::Mlt | Method::Remlt);
        match self.path_moves {
            Some(p) => p,
            None if chains && self.space == Space::Primary => DEFAULT_PATH_MOVES,
            None => 0.0,
        }
    }

    /// The share of `method`'s path-space perturbations that reconnect at
    /// the first diffuse vertex: the one given, else for mlt and remlt
    /// [`DEFAULT_RECONNECTION`] in path space and in primary space with
    /// path moves, in either case at most what the caustic perturbations
    /// leave (the two are shares of the same perturbations); 0 where there
    /// are no path-space perturbations.
    pub fn reconnection_share(&self, method: Method) -> f32 {
        let chains = matches!(method, Method::Mlt | Method::Remlt);
        let perturbs = self.space == Space::Path || self.path_moves_share(method) > 0.0;
        let default = if perturbs { DEFAULT_RECONNECTION } else { 0.0 };
        match self.reconnection {
            Some(p) => p,
            None if chains => default.min(1.0 - self.caustic).max(0.0),
            None => 0.0,
        }
    }

    /// The connection technique's share of `method`'s large steps: the one
    /// given for mlt and remlt, 0 for the others.
    pub fn bidirectional_share(&self, method: Method) -> f32 {
        if matches!(method, Method::Mlt | Method::Remlt) {
            self.bidirectional
        } else {
            0.0
        }
    }
}

/// Options of the Metropolis methods that do not go together, found by
/// [`MetropolisOptions::conflict`] for the command line's flags and a
/// benchmark variant's parts alike (one set of rules, so that a render and
/// the benchmark refuse the same combinations); each caller words it in
/// its own spelling. Which option goes with which method is the callers'
/// own check, made first.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum OptionConflict {
    /// Path moves (a share above 0) in a path-space chain, which makes
    /// only path-space moves.
    PathMovesInPathSpace,
    /// A reconnection or caustic share in a primary-space chain without
    /// path moves: it perturbs paths only in its path moves.
    RuleWithoutPathMoves(PerturbationShare),
    /// The reconnection and caustic shares, shares of the same
    /// perturbations, add up to more than 1.
    PerturbationShares { reconnection: f32, caustic: f32 },
    /// The light-tracing and connection shares of the large steps add up
    /// to more than [`tempera_kernel::MAX_LIGHT_TRACING`]: the camera
    /// generator keeps the rest (it alone draws paths that see an emitter
    /// directly).
    LargeStepShares {
        light_tracing: f32,
        bidirectional: f32,
    },
    /// Next-event walks or a chain weight where they are not taken:
    /// [`MetropolisOptions::independent_refusal`]'s reason.
    Independent { needs: &'static str },
    /// The bootstrap's samples kept or dropped where the estimator does
    /// not [combine large steps](MetropolisOptions::combines_large_steps).
    BootstrapSamples,
}

/// One of the two shares of the path-space perturbations that follow a
/// rule of their own.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PerturbationShare {
    Reconnection,
    Caustic,
}

impl MetropolisOptions {
    /// The first combination of these options that does not go with
    /// `method`, if any (see [`OptionConflict`]).
    pub fn conflict(&self, method: Method) -> Option<OptionConflict> {
        if self.path_moves.is_some_and(|p| p > 0.0) && self.space != Space::Primary {
            return Some(OptionConflict::PathMovesInPathSpace);
        }
        if self.space == Space::Primary && self.path_moves_share(method) == 0.0 {
            for (p, share) in [
                (
                    self.reconnection.unwrap_or(0.0),
                    PerturbationShare::Reconnection,
                ),
                (self.caustic, PerturbationShare::Caustic),
            ] {
                if p > 0.0 {
                    return Some(OptionConflict::RuleWithoutPathMoves(share));
                }
            }
        }
        let reconnection = self.reconnection_share(method);
        if reconnection + self.caustic > 1.0 {
            return Some(OptionConflict::PerturbationShares {
                reconnection,
                caustic: self.caustic,
            });
        }
        let light_tracing = self.light_tracing.unwrap_or(DEFAULT_LIGHT_TRACING);
        if self.bidirectional > 0.0
            && light_tracing + self.bidirectional > tempera_kernel::MAX_LIGHT_TRACING
        {
            return Some(OptionConflict::LargeStepShares {
                light_tracing,
                bidirectional: self.bidirectional,
            });
        }
        if let Some(needs) = self.independent_refusal(method) {
            return Some(OptionConflict::Independent { needs });
        }
        if self.bootstrap_samples.is_some() && !self.combines_large_steps(method) {
            return Some(OptionConflict::BootstrapSamples);
        }
        None
    }
}

/// One render: a method and everything it needs besides the scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderSettings {
    pub method: Method,
    pub budget: Budget,
    pub threads: usize,
    /// Seed of all random streams: the same seed and thread count give the
    /// same image under a per-pixel budget.
    pub seed: u64,
    /// Longest path, in segments from the camera to the light.
    pub max_length: u32,
    /// Ignored by path tracing.
    pub metropolis: MetropolisOptions,
    /// Run only this shard's lanes and keep them apart for a merge
    /// ([`super::shard`]); `threads` is then the whole render's.
    pub shard: Option<super::shard::Shard>,
}

impl RenderSettings {
    /// `method` with every default: 64 per pixel, seed 1, paths of up to 16
    /// segments.
    pub fn new(method: Method, threads: usize) -> RenderSettings {
        RenderSettings {
            method,
            budget: Budget::PerPixel(64),
            threads,
            seed: 1,
            max_length: 16,
            metropolis: MetropolisOptions::default(),
            shard: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The replica method runs more ensembles than the other methods run
    /// chains; every method at least four per thread; a count given is
    /// kept.
    #[test]
    fn the_chains_default_per_method() {
        let none = MetropolisOptions::default();
        assert_eq!(none.chains(Method::Remlt, 2), DEFAULT_ENSEMBLES);
        for method in [Method::Pssmlt, Method::Mlt] {
            assert_eq!(none.chains(method, 2), DEFAULT_CHAINS);
            assert_eq!(none.chains(method, 64), 64 * MIN_CHAINS_PER_THREAD);
        }
        assert_eq!(none.chains(Method::Remlt, 512), 512 * MIN_CHAINS_PER_THREAD);
        let given = MetropolisOptions {
            chains: Some(8),
            ..none
        };
        assert_eq!(given.chains(Method::Remlt, 64), 8);
    }

    /// The default chain weight is docs/method.md §24's only where a
    /// primary-space mlt or remlt chain weighs its large steps with the
    /// chain; a weight given is kept wherever it is taken.
    #[test]
    fn the_chain_weight_defaults_where_large_steps_are_weighed() {
        let primary = MetropolisOptions::default();
        let path = MetropolisOptions {
            space: Space::Path,
            ..primary
        };
        let walks = MetropolisOptions {
            independent: Independent::NextEvent,
            ..primary
        };
        let level0 = MetropolisOptions {
            estimator: Some(Estimator::Level0),
            ..primary
        };
        let pssmlt_combined = MetropolisOptions {
            estimator: Some(Estimator::Combined),
            ..primary
        };
        for method in [Method::Mlt, Method::Remlt] {
            assert_eq!(primary.chain_weight(method), DEFAULT_CHAIN_WEIGHT);
            for other in [path, walks, level0] {
                assert_eq!(other.chain_weight(method), 1.0, "{other:?}");
            }
        }
        assert_eq!(pssmlt_combined.chain_weight(Method::Pssmlt), 1.0);
        assert_eq!(primary.chain_weight(Method::Pt), 1.0);
        let given = MetropolisOptions {
            chain_weight: Some(0.5),
            ..walks
        };
        assert_eq!(given.chain_weight(Method::Mlt), 0.5);
    }

    /// Every method at its defaults goes together, and each rule of
    /// [`MetropolisOptions::conflict`] refuses the combination it is for
    /// (the command line and the benchmark word these; host/tests/cli.rs
    /// checks their words).
    #[test]
    fn conflicting_options_are_found() {
        let defaults = MetropolisOptions::default();
        for method in Method::ALL {
            assert_eq!(defaults.conflict(method), None, "{method:?}");
        }
        let path = MetropolisOptions {
            space: Space::Path,
            ..defaults
        };
        let cases = [
            (
                MetropolisOptions {
                    path_moves: Some(0.3),
                    ..path
                },
                Method::Mlt,
                OptionConflict::PathMovesInPathSpace,
            ),
            (
                MetropolisOptions {
                    path_moves: Some(0.0),
                    caustic: 0.5,
                    ..defaults
                },
                Method::Remlt,
                OptionConflict::RuleWithoutPathMoves(PerturbationShare::Caustic),
            ),
            (
                MetropolisOptions {
                    path_moves: Some(0.0),
                    reconnection: Some(0.5),
                    ..defaults
                },
                Method::Mlt,
                OptionConflict::RuleWithoutPathMoves(PerturbationShare::Reconnection),
            ),
            (
                MetropolisOptions {
                    reconnection: Some(0.75),
                    caustic: 0.5,
                    ..path
                },
                Method::Mlt,
                OptionConflict::PerturbationShares {
                    reconnection: 0.75,
                    caustic: 0.5,
                },
            ),
            (
                MetropolisOptions {
                    bidirectional: 0.8,
                    ..defaults
                },
                Method::Remlt,
                OptionConflict::LargeStepShares {
                    light_tracing: DEFAULT_LIGHT_TRACING,
                    bidirectional: 0.8,
                },
            ),
            (
                MetropolisOptions {
                    independent: Independent::NextEvent,
                    ..path
                },
                Method::Mlt,
                OptionConflict::Independent {
                    needs: "--space primary (the path-space chains combine their large steps only)",
                },
            ),
            (
                MetropolisOptions {
                    bootstrap_samples: Some(BootstrapSamples::Discard),
                    ..defaults
                },
                Method::Pssmlt,
                OptionConflict::BootstrapSamples,
            ),
        ];
        for (options, method, conflict) in cases {
            assert_eq!(options.conflict(method), Some(conflict), "{options:?}");
        }
        // The caustic share leaves the default reconnection what is left:
        // given alone, it goes.
        let caustic = MetropolisOptions {
            caustic: 0.5,
            ..path
        };
        assert_eq!(caustic.conflict(Method::Mlt), None);
    }

    /// The shares a render uses when none is given: path moves only where
    /// a primary-space chain can make them, reconnection only where there
    /// are path-space perturbations, and never more than the caustic
    /// perturbations leave.
    #[test]
    fn path_moves_and_reconnection_default_where_they_apply() {
        let primary = MetropolisOptions::default();
        let path = MetropolisOptions {
            space: Space::Path,
            ..primary
        };
        for method in [Method::Mlt, Method::Remlt] {
            assert_eq!(primary.path_moves_share(method), DEFAULT_PATH_MOVES);
            assert_eq!(primary.reconnection_share(method), DEFAULT_RECONNECTION);
            assert_eq!(path.path_moves_share(method), 0.0);
            assert_eq!(path.reconnection_share(method), DEFAULT_RECONNECTION);
            let no_moves = MetropolisOptions {
                path_moves: Some(0.0),
                ..primary
            };
            assert_eq!(no_moves.reconnection_share(method), 0.0);
            let caustic = MetropolisOptions {
                caustic: 0.75,
                ..primary
            };
            assert_eq!(caustic.reconnection_share(method), 0.25);
            let path_caustic = MetropolisOptions {
                caustic: 0.25,
                ..path
            };
            assert_eq!(path_caustic.reconnection_share(method), 0.75);
            let given = MetropolisOptions {
                reconnection: Some(0.2),
                path_moves: Some(0.4),
                ..primary
            };
            assert_eq!(given.path_moves_share(method), 0.4);
            assert_eq!(given.reconnection_share(method), 0.2);
        }
        for method in [Method::Pt, Method::Pssmlt] {
            assert_eq!(primary.path_moves_share(method), 0.0);
            assert_eq!(primary.reconnection_share(method), 0.0);
        }
    }
}
