//! The command's arguments, their validation, and the settings they stand
//! for. Every bad value gets a message naming the option and what is wrong,
//! before any rendering starts. Only `main.rs` uses this module: the
//! library below it takes settings, not arguments.

use clap::builder::PossibleValue;
use clap::{Args, Parser, Subcommand, ValueEnum};
use std::path::{Path, PathBuf};
use std::time::Duration;
use tempera::bench::convergence::{BenchSettings, Variant};
use tempera::bench::reference::ReferenceSettings;
use tempera::render::shard::Shard;
use tempera::render::{
    BootstrapSamples, Budget, Estimator, Independent, Levels, MAX_CHAINS, Method,
    MetropolisOptions, OptionConflict, PerturbationRule, PerturbationShare, RenderSettings, Space,
    SwapSchedule,
};
use tempera::{Error, Result};
use tempera_kernel::{DEFAULT_MAX_SEGMENTS, MAX_LIGHT_TRACING};

#[derive(Parser, Debug)]
#[command(
    name = "tempera",
    version,
    about = "Replica-exchange Metropolis light transport renderer"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Render a scene file (default: the built-in paper's scene) to OpenEXR.
    Render(RenderArgs),
    /// Compare a test image with a reference: mean ratio, RMSE and relMSE per channel.
    Compare(CompareArgs),
    /// Measure path-tracing throughput (paths per second per thread) and print a table.
    Bench(BenchArgs),
    /// Render a path-traced reference, or extend an existing one with more samples.
    Reference(ReferenceArgs),
    /// Speed against error: every method's relMSE against a reference as a function of time.
    Convergence(ConvergenceArgs),
    /// Merge the parts of a sharded render (`render --shard`) into its image,
    /// or those of a sharded reference (`reference --shard`) into the reference.
    Merge(MergeArgs),
    /// Load and BVH build time and peak memory for generated OBJ meshes of growing size, and path-tracing throughput on the largest.
    Scaling(ScalingArgs),
}

/// `--method`: a [`Method`] by its name (clap's traits cannot be given to
/// the library's type from here).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MethodArg(pub Method);

impl MethodArg {
    const ALL: [MethodArg; 4] = [
        MethodArg(Method::ALL[0]),
        MethodArg(Method::ALL[1]),
        MethodArg(Method::ALL[2]),
        MethodArg(Method::ALL[3]),
    ];
}

impl ValueEnum for MethodArg {
    fn value_variants<'a>() -> &'a [Self] {
        &Self::ALL
    }

    fn to_possible_value(&self) -> Option<PossibleValue> {
        Some(PossibleValue::new(self.0.name()).help(self.0.description()))
    }
}

#[derive(Args, Debug)]
pub struct RenderArgs {
    /// Scene: a file (TOML) or a built-in name (paper, cornell, cornell-sphere,
    /// paper-small-light, paper-mirror, reflector-room, sphere-caustics,
    /// door-ajar, light-duct, anchor-cornell). Without it, the built-in paper's scene.
    pub scene: Option<String>,
    #[arg(long, value_enum, default_value_t = MethodArg(Method::Remlt))]
    pub method: MethodArg,
    /// Samples per pixel, for --method pt (default 64 when --time is not given).
    #[arg(long, conflicts_with_all = ["time", "mutations_per_pixel"], allow_negative_numbers = true, value_parser = clap::value_parser!(u32).range(1..))]
    pub spp: Option<u32>,
    /// Mutations per pixel, for the Metropolis methods (default 64 when --time is not given;
    /// a replica sweep counts as its --level0-moves).
    #[arg(long, conflicts_with = "time", allow_negative_numbers = true, value_parser = clap::value_parser!(u32).range(1..))]
    pub mutations_per_pixel: Option<u32>,
    /// Independent Metropolis chains in all, for remlt its ensembles (default: 64, 1024 for remlt; at least 4 per thread).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=MAX_CHAINS as i64))]
    pub chains: Option<u32>,
    /// Level-0 paths of the Metropolis methods' one bootstrap pool, which
    /// estimates b and starts every chain (default: grow until b's relative
    /// standard error is under 1%, within a fifth of --time).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=1 << 32))]
    pub bootstrap: Option<u64>,
    /// Largest perturbation angle in radians at level 0 (default: 2√(ln 2)/n_M, docs/method.md §4),
    /// for the paper's rule (`--perturbation level-angle`, which it implies; with --space path).
    #[arg(long, value_parser = parse_angle)]
    pub max_angle: Option<f32>,
    /// Probability of an independent proposal (large step) per mutation, for
    /// the Metropolis methods, at every level of remlt. Default 0.3 (the
    /// paper's), and 0.5 for mlt and remlt with their large steps combined
    /// with the chain (their default estimator; README "Large steps
    /// combined with the chain", "`remlt` at large-step probability 0.5").
    #[arg(long, value_parser = parse_probability)]
    pub large_step_probability: Option<f32>,
    /// Replica levels for --method remlt: `auto:N` (default `auto:3`): the
    /// paper's spacing from n_M down to 2 with at most N levels (README,
    /// "Two to six levels"), `auto` (the paper's m =
    /// round(log₂ n_M)), a count, spaced geometrically from n_M down to 2, or
    /// `feedback[:RATE]`:
    /// placed by a warm-up on the paper's ladder (16 × 2048 sweeps, not
    /// splatted, its time part of --time) so that swaps where a path has a
    /// glossy vertex are accepted at about RATE (default 0.3; docs/method.md §8),
    /// or `bright[:SHARE]`: the paper's ladder down to its first level whose
    /// light b_k is below SHARE · b_0 (default 0.5), measured by a probe of
    /// independent paths (its time part of --time; docs/method.md §8, "Where
    /// the ladder breaks"), or `blend[:W1,W2,..]`: level 0 and one level per
    /// weight W in (0, 1], not decreasing, each the real lobe blended with the
    /// lobe at n = 2 by W (default 0.1,0.4,1; docs/method.md §18).
    #[arg(long, value_parser = parse_levels)]
    pub levels: Option<Levels>,
    /// Which neighbouring replica levels a sweep tries to swap (remlt):
    /// `random` (one pair chosen uniformly, the paper's) or `even-odd` (every
    /// pair (0,1), (2,3), … on even sweeps and (1,2), (3,4), … on odd ones:
    /// non-reversible parallel tempering).
    #[arg(long, default_value = "random", value_parser = parse_swaps)]
    pub swaps: SwapSchedule,
    /// How remlt and mlt with --space path size a perturbation's moves:
    /// `level-angle` (the paper's: every vertex of a level by up to the
    /// level's angle, --max-angle at level 0) or `per-vertex` (each vertex by
    /// its own lobes at the level, the camera in pixels, log-uniform radii;
    /// docs/method.md §8). Default: per-vertex, or level-angle when
    /// --max-angle is given.
    #[arg(long, value_parser = parse_perturbation)]
    pub perturbation: Option<PerturbationRule>,
    /// Which samples make the picture: `level0` (level 0's chain only, the
    /// paper's), `combined` (pssmlt, mlt, remlt: level 0's chain and its
    /// large steps as independent samples, weighted by the balance
    /// heuristic between the two, Kelemen et al. 2002; docs/method.md §14)
    /// `mixture` (remlt: every level's chain, weighted by the balance
    /// heuristic over the levels' targets f*_k/b_k; docs/method.md §8) or
    /// `mixture-combined` (remlt: every level's chain and every level's
    /// large steps as independent samples, the balance heuristic over the
    /// targets and the generators' densities; large-step probability 0.5
    /// unless given; docs/method.md §20).
    /// Default: combined for mlt (measured best on five of the six
    /// benchmark scenes) and remlt (at large-step probability 0.5, below
    /// level0's error on four of the six in one sitting, on all six in
    /// the next), level0 for pssmlt.
    #[arg(long, value_parser = parse_estimator)]
    pub estimator: Option<Estimator>,
    /// Within-level moves of level 0 per replica sweep (remlt); every
    /// relaxed level makes one. Default 36 (measured best, README "Light
    /// tracing in primary sample space"); 1 is the paper's schedule
    /// (docs/method.md §10).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=4096))]
    pub level0_moves: Option<u32>,
    /// Probability that a within-level move of a primary-space chain (mlt
    /// or remlt with --space primary) is a path-space perturbation, after
    /// which the chain takes numbers that make the new path (docs/method.md
    /// §11). Default 0.1 (README, "Perturbations that reconnect at a
    /// diffuse vertex"); 0 never, as Kelemen's chains.
    #[arg(long, value_parser = parse_probability)]
    pub path_moves: Option<f32>,
    /// Share of large steps drawn by light tracing (from the emitters,
    /// connected to the camera) instead of from the camera (mlt and remlt,
    /// in either space: a primary-space chain's first number chooses the
    /// technique; docs/method.md §12).
    /// Default 0.25 (README, "Light-traced large steps"); 0 draws every
    /// large step from the camera, as the paper does; at most 0.95, since
    /// only the camera draws paths that see an emitter directly.
    #[arg(long, value_parser = parse_light_tracing, allow_negative_numbers = true)]
    pub light_tracing: Option<f32>,
    /// Share of large steps drawn by the connection technique: a camera
    /// subpath joined to a light subpath by one traced segment, as
    /// bidirectional path tracing joins them, its density summed over the
    /// ways to split the path (mlt and remlt, in either space;
    /// docs/method.md §13). Default 0; with --light-tracing at most 0.95
    /// in all, since only the camera draws paths that see an emitter
    /// directly.
    #[arg(long, default_value_t = 0.0, value_parser = parse_light_tracing)]
    pub bidirectional: f32,
    /// Probability that a path-space perturbation (mlt and remlt in path
    /// space, or their path moves in primary space) re-traces from its
    /// start only up to the first diffuse vertex after it and reconnects
    /// there to the unchanged rest, as Veach's lens perturbation does,
    /// instead of choosing its end by the path length alone
    /// (docs/method.md §21). Default 1, in path space and in primary
    /// space's path moves, the share measured best (README, "Perturbations
    /// that reconnect at a diffuse vertex"), less what --caustic takes; 0
    /// never.
    #[arg(long, value_parser = parse_probability)]
    pub reconnection: Option<f32>,
    /// Probability that a path-space perturbation (where --reconnection
    /// applies) is Veach's caustic perturbation: the direction the light
    /// leaves its emitter in is turned and re-traced toward the camera,
    /// through the glossy vertices, to the last diffuse vertex, which
    /// reconnects to the unchanged rest (docs/method.md §22). With
    /// --reconnection at most 1 in all (the default reconnection share
    /// gives way to it). Default 0, never.
    #[arg(long, default_value_t = 0.0, value_parser = parse_probability)]
    pub caustic: f32,
    /// What the combined estimator's independent samples are (mlt and
    /// remlt in primary space): `large-steps` (the default: each of level
    /// 0's large steps' own path, Kelemen et al.'s combination) or
    /// `next-event` (at each large step, a camera walk with next-event
    /// estimation that makes a path per length, as a path tracer's sample
    /// does, each weighed against the chain at the walk's density;
    /// docs/method.md §15).
    #[arg(long, default_value = "large-steps", value_parser = parse_independent)]
    pub independent: Independent,
    /// With the combined estimator (mlt and remlt in primary space), the
    /// share of an independent sample that one chain step counts as in the
    /// balance heuristic, in (0, 1]: a chain's samples are correlated, so
    /// they are worth fewer than their number. Default 0.1 with large
    /// steps (docs/method.md §24), 1 (Kelemen et al.'s weights) with
    /// next-event walks (§15).
    #[arg(long, value_parser = parse_chain_weight)]
    pub chain_weight: Option<f32>,
    /// What the bootstrap's level-0 paths do besides estimating b and
    /// starting the chains, where the estimator splats large steps as
    /// independent samples (combined, with --independent large-steps):
    /// `splat` (the default: they join the picture as more independent
    /// samples of the large steps' generator, weighed alike;
    /// docs/method.md §23) or `discard` (they are dropped, as before).
    #[arg(long, value_parser = parse_bootstrap_samples)]
    pub bootstrap_samples: Option<BootstrapSamples>,
    /// Where the chains of mlt and remlt move: `primary` (the default: on
    /// the random numbers of each level's path generator, by Kelemen's
    /// small steps; remlt's levels swap paths by inverting the generator;
    /// docs/method.md §9) or `path` (on the path's vertices, the paper's).
    #[arg(long, value_parser = parse_space)]
    pub space: Option<Space>,
    /// Write the ladder and the acceptance statistics as JSON (Metropolis methods).
    #[arg(long)]
    pub stats_json: Option<PathBuf>,
    /// Rewrite the output files every this many seconds during the render.
    #[arg(long, value_parser = parse_seconds)]
    pub checkpoint: Option<f64>,
    /// Render for this many seconds of wall time instead of a sample count.
    #[arg(long, value_parser = parse_seconds, allow_negative_numbers = true)]
    pub time: Option<f64>,
    /// Image size WxH, overriding the scene's.
    #[arg(long, value_parser = parse_resolution)]
    pub resolution: Option<(u32, u32)>,
    /// Render threads (default: the available parallelism).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub threads: Option<u32>,
    /// Seed of all random streams: the same seed and thread count give the same image.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Longest path, in segments from the camera to the light: up to 1024 for --method pt, up to 16 for the Metropolis methods (their chains hold paths of that fixed capacity).
    #[arg(long, default_value_t = 16, value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub max_length: u32,
    /// Render only shard I of N (0 ≤ I < N) and write its part for `tempera
    /// merge`: N shards merged give the image of one run with the same
    /// options. Needs --threads: the threads of the whole render, which the
    /// shards split (each runs its share of them).
    #[arg(long, value_parser = parse_shard)]
    pub shard: Option<Shard>,
    /// Output OpenEXR file (linear RGB), or with --shard the part file
    /// (.part) [default: tempera.exr, or tempera.shard-I-of-N.part].
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Also write an sRGB PNG preview.
    #[arg(long)]
    pub png: Option<PathBuf>,
    /// Exposure of the PNG preview in stops.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true, value_parser = parse_exposure)]
    pub exposure: f32,
}

#[derive(Args, Debug)]
pub struct CompareArgs {
    /// Reference image (.exr or .pfm).
    pub reference: PathBuf,
    /// Image to judge (.exr or .pfm).
    pub test: PathBuf,
    /// Compare only this rectangle X,Y,W,H (pixels, top-left origin).
    #[arg(long, value_parser = parse_crop)]
    pub crop: Option<Crop>,
    /// Also list the N pixels with the largest relMSE: position (in the
    /// crop's coordinates when cropped), relMSE, share of the image's
    /// relMSE and the ratio test/reference, to tell a few stalled pixels
    /// from noise spread everywhere.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=1_000_000))]
    pub worst: Option<u32>,
    /// Also write the (cropped) test image as an sRGB PNG.
    #[arg(long)]
    pub png: Option<PathBuf>,
    /// Exposure of that PNG in stops.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true, value_parser = parse_exposure)]
    pub exposure: f32,
}

/// A pixel rectangle.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Crop {
    pub x: u32,
    pub y: u32,
    pub width: u32,
    pub height: u32,
}

#[derive(Args, Debug)]
pub struct ReferenceArgs {
    /// Scene: a file or a built-in name (see `tempera render --help`).
    #[arg(default_value = "paper")]
    pub scene: String,
    /// Image size WIDTHxHEIGHT in pixels; an existing reference must have been made at the same size.
    #[arg(long, default_value = "128x128", value_parser = parse_resolution)]
    pub resolution: (u32, u32),
    /// Seconds of rendering to add.
    #[arg(long, value_parser = parse_seconds, default_value_t = 300.0)]
    pub time: f64,
    /// Rendering threads (default: the available parallelism).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub threads: Option<u32>,
    /// Seed of the random streams; an extended reference continues with streams it has not used.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Longest path, in segments from the camera to the light.
    #[arg(long, default_value_t = 16, value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub max_length: u32,
    /// Render only shard I of N (0 ≤ I < N): every N-th stream from I on,
    /// into a part file (OUTPUT, .part) that a re-run extends and `tempera
    /// merge` turns into the reference.
    #[arg(long, value_parser = parse_shard)]
    pub shard: Option<Shard>,
    /// The reference (its state is kept in OUTPUT.film and OUTPUT.toml beside
    /// it), or with --shard the shard's part (.part).
    #[arg(short, long)]
    pub output: PathBuf,
}

#[derive(Args, Debug)]
pub struct MergeArgs {
    /// The parts (.part), each shard's once, in any order.
    #[arg(required = true)]
    pub parts: Vec<PathBuf>,
    /// Output OpenEXR file (for reference parts: the reference, with its
    /// .film and .toml beside it).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Also write an sRGB PNG preview (render parts).
    #[arg(long)]
    pub png: Option<PathBuf>,
    /// Exposure of the PNG preview in stops.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true, value_parser = parse_exposure)]
    pub exposure: f32,
    /// Write the merged statistics as JSON (Metropolis methods).
    #[arg(long)]
    pub stats_json: Option<PathBuf>,
    /// Merge the parts given even if some shards have none; the image then
    /// lacks their work, and its EXR header says which are missing.
    #[arg(long)]
    pub allow_missing: bool,
}

#[derive(Args, Debug)]
pub struct ConvergenceArgs {
    /// Scenes, comma separated: built-in names or files.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "paper,cornell,paper-small-light"
    )]
    pub scenes: Vec<String>,
    /// Methods, comma separated, each `METHOD[:PART+PART…]` with parts
    /// level-angle, per-vertex (--perturbation), level0, combined, mixture,
    /// mixture-combined (--estimator), random, even-odd (--swaps), path, primary (--space),
    /// level0-moves=R (--level0-moves), path-moves=P (--path-moves),
    /// light-tracing=Q (--light-tracing), bidirectional=Q (--bidirectional),
    /// reconnection=P (--reconnection), caustic=P (--caustic),
    /// large-step=P (--large-step-probability), levels=L (--levels; a
    /// blend's weights separated by `/`, levels=blend:0.1/0.4/1),
    /// next-event (--independent next-event), chain-weight=C
    /// (--chain-weight), chains=N (--chains), bootstrap=splat,
    /// bootstrap=discard (--bootstrap-samples): e.g.
    /// `mlt:level-angle,remlt:mixture+even-odd,remlt:primary+level0-moves=36+path-moves=0.3,mlt:light-tracing=0.5`.
    #[arg(
        long,
        value_delimiter = ',',
        value_parser = Variant::parse,
        default_value = "pt,pssmlt,mlt,remlt"
    )]
    pub methods: Vec<Variant>,
    /// Wall-time budgets in seconds (bootstrap included), comma separated.
    #[arg(long, value_delimiter = ',', value_parser = parse_seconds, default_value = "2.5,5,10,20")]
    pub budgets: Vec<f64>,
    /// Independent seeds per budget and method.
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u32).range(1..=1000))]
    pub seeds: u32,
    /// The --seed of a sitting's first seed; seed k renders with FIRST + k.
    /// A sitting from another first seed (e.g. 2000 after the default's
    /// 1000..) starts from independent states.
    #[arg(long, default_value_t = 1000, value_parser = clap::value_parser!(u64).range(0..=u64::MAX - 1000))]
    pub first_seed: u64,
    /// Image size WIDTHxHEIGHT in pixels, of every run and reference.
    #[arg(long, default_value = "128x128", value_parser = parse_resolution)]
    pub resolution: (u32, u32),
    /// Threads of every run and reference (default: the available parallelism).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub threads: Option<u32>,
    /// Where references are kept (and reused between runs).
    #[arg(long, default_value = "target/references")]
    pub references: PathBuf,
    /// Seconds for a missing reference's first render.
    #[arg(long, value_parser = parse_seconds, default_value_t = 120.0)]
    pub reference_time: f64,
    /// Longest total time a reference may get when it must be extended.
    #[arg(long, value_parser = parse_seconds, default_value_t = 900.0)]
    pub reference_max_time: f64,
    /// Output directory (CSV, Markdown table, plots, crops).
    #[arg(long, default_value = "target/convergence")]
    pub out: PathBuf,
    /// A smoke test: tiny images, short budgets, one seed, and only a warning
    /// for an unconverged reference. Checks the pipeline, not any speed.
    #[arg(long)]
    pub quick: bool,
    /// Print the commands that build the missing references in this many
    /// shards (`tempera reference --shard`, then `tempera merge`), for a
    /// cluster, and stop; with --run-shards, run them here first.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=i64::from(tempera::render::shard::MAX_SHARDS)))]
    pub shards: Option<u32>,
    /// Build the missing references here, shard by shard (see --shards),
    /// then run the benchmark.
    #[arg(long, requires = "shards")]
    pub run_shards: bool,
}

#[derive(Args, Debug)]
pub struct BenchArgs {
    /// Scene: a file or a built-in name (default: the built-in cornell-sphere).
    pub scene: Option<String>,
    /// Image size WIDTHxHEIGHT in pixels.
    #[arg(long, default_value = "256x256", value_parser = parse_resolution)]
    pub resolution: (u32, u32),
    /// Longest path, in segments from the camera to the light.
    #[arg(long, default_value_t = 16, value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub max_length: u32,
    /// Seconds per measurement.
    #[arg(long, default_value_t = 10.0, value_parser = parse_seconds)]
    pub seconds: f64,
    /// Thread counts to measure, comma separated (default: 1 and the available parallelism).
    #[arg(long, value_delimiter = ',', value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub threads: Vec<u32>,
}

#[derive(Args, Debug)]
pub struct ScalingArgs {
    /// Mesh sizes in triangles, comma separated (each rounded to the nearest size the generated mesh has).
    #[arg(long, value_delimiter = ',', default_value = "10000,100000,1000000,4000000", value_parser = clap::value_parser!(u64).range(12..=(1 << 24) - 12))]
    pub triangles: Vec<u64>,
    /// Seconds of path tracing on the largest mesh (0: no throughput measurement).
    #[arg(long, default_value_t = 10.0, value_parser = parse_seconds_or_zero)]
    pub seconds: f64,
    /// Threads for the throughput measurement (default: the available parallelism).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub threads: Option<u32>,
    /// Where the meshes are written (default: a new directory in the system's temporary directory, removed at the end).
    #[arg(long)]
    pub dir: Option<PathBuf>,
    /// Measure one scene in this process and print one machine-readable line: what each size runs in a child process of its own, for a clean peak memory.
    #[arg(long, hide = true)]
    pub measure: Option<PathBuf>,
}

/// `--seconds` of `scaling`: like [`parse_seconds`], but 0 turns the
/// measurement off.
pub fn parse_seconds_or_zero(s: &str) -> Result<f64> {
    if s.trim().parse::<f64>() == Ok(0.0) {
        return Ok(0.0);
    }
    parse_seconds(s)
}

/// A value clap's parser refused, as [`Error::InvalidValue`].
fn invalid(message: String) -> Error {
    Error::InvalidValue(message)
}

pub fn parse_crop(s: &str) -> Result<Crop> {
    let v: Vec<u32> = s
        .split(',')
        .map(|p| p.trim().parse::<u32>())
        .collect::<std::result::Result<_, _>>()
        .map_err(|_| invalid(format!("{s:?} is not X,Y,WIDTH,HEIGHT in whole pixels")))?;
    match v[..] {
        [x, y, width, height] if width > 0 && height > 0 => Ok(Crop {
            x,
            y,
            width,
            height,
        }),
        _ => Err(invalid(format!(
            "{s:?} is not X,Y,WIDTH,HEIGHT with a positive width and height"
        ))),
    }
}

pub fn parse_resolution(s: &str) -> Result<(u32, u32)> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| invalid(format!("{s:?} is not WIDTHxHEIGHT (e.g. 512x512)")))?;
    let parse = |v: &str, what: &str| -> Result<u32> {
        let n: u32 = v
            .trim()
            .parse()
            .map_err(|_| invalid(format!("{what} {v:?} in {s:?} is not a whole number")))?;
        if n == 0 || n > 16384 {
            return Err(invalid(format!(
                "{what} {n} in {s:?} must be between 1 and 16384"
            )));
        }
        Ok(n)
    };
    Ok((parse(w, "width")?, parse(h, "height")?))
}

pub fn parse_shard(s: &str) -> Result<Shard> {
    Shard::parse(s)
}

pub fn parse_swaps(s: &str) -> Result<SwapSchedule> {
    match s {
        "random" => Ok(SwapSchedule::RandomPair),
        "even-odd" => Ok(SwapSchedule::EvenOdd),
        _ => Err(Error::InvalidValue(format!(
            "{s:?} must be `random` or `even-odd`"
        ))),
    }
}

pub fn parse_estimator(s: &str) -> Result<Estimator> {
    match s {
        "level0" => Ok(Estimator::Level0),
        "mixture" => Ok(Estimator::Mixture),
        "combined" => Ok(Estimator::Combined),
        "mixture-combined" => Ok(Estimator::MixtureCombined),
        _ => Err(Error::InvalidValue(format!(
            "{s:?} must be `level0`, `combined`, `mixture` or `mixture-combined`"
        ))),
    }
}

pub fn parse_chain_weight(s: &str) -> Result<f32> {
    s.parse::<f32>()
        .ok()
        .filter(|w| *w > 0.0 && *w <= 1.0)
        .ok_or_else(|| {
            Error::InvalidValue(format!(
                "{s:?} must be a share above 0 and at most 1 (1 is Kelemen et al.'s weights)"
            ))
        })
}

pub fn parse_independent(s: &str) -> Result<Independent> {
    match s {
        "large-steps" => Ok(Independent::LargeSteps),
        "next-event" => Ok(Independent::NextEvent),
        _ => Err(Error::InvalidValue(format!(
            "{s:?} must be `large-steps` or `next-event`"
        ))),
    }
}

pub fn parse_bootstrap_samples(s: &str) -> Result<BootstrapSamples> {
    match s {
        "splat" => Ok(BootstrapSamples::Splat),
        "discard" => Ok(BootstrapSamples::Discard),
        _ => Err(Error::InvalidValue(format!(
            "{s:?} must be `splat` or `discard`"
        ))),
    }
}

pub fn parse_space(s: &str) -> Result<Space> {
    match s {
        "path" => Ok(Space::Path),
        "primary" => Ok(Space::Primary),
        _ => Err(Error::InvalidValue(format!(
            "{s:?} must be `path` or `primary`"
        ))),
    }
}

pub fn parse_perturbation(s: &str) -> Result<PerturbationRule> {
    match s {
        "level-angle" => Ok(PerturbationRule::LevelAngle),
        "per-vertex" => Ok(PerturbationRule::PerVertex),
        _ => Err(Error::InvalidValue(format!(
            "{s:?} must be `level-angle` or `per-vertex`"
        ))),
    }
}

pub fn parse_levels(s: &str) -> Result<Levels> {
    Levels::parse(s).map_err(invalid)
}

/// `s` as a number that `ok` accepts; the messages say that it "is not
/// {noun}" or "must be {range}".
fn parse_number<T: std::str::FromStr + Copy>(
    s: &str,
    noun: &str,
    ok: impl Fn(T) -> bool,
    range: &str,
) -> Result<T> {
    let v: T = s
        .parse()
        .map_err(|_| invalid(format!("{s:?} is not {noun}")))?;
    if !ok(v) {
        return Err(invalid(format!("{s:?} must be {range}")));
    }
    Ok(v)
}

pub fn parse_probability(s: &str) -> Result<f32> {
    parse_number(
        s,
        "a probability",
        |p: f32| (0.0..=1.0).contains(&p),
        "a probability in [0, 1]",
    )
}

/// A light-tracing share: a probability up to the kernel's
/// [`MAX_LIGHT_TRACING`], because light tracing never draws a path that sees
/// an emitter directly and the camera generator must keep a share for them.
pub fn parse_light_tracing(s: &str) -> Result<f32> {
    parse_number(
        s,
        "a share of large steps",
        |p: f32| (0.0..=MAX_LIGHT_TRACING).contains(&p),
        "a probability in [0, 0.95] (the camera generator keeps the rest: it alone draws paths that see an emitter directly)",
    )
}

pub fn parse_angle(s: &str) -> Result<f32> {
    parse_number(
        s,
        "an angle in radians",
        |a: f32| a.is_finite() && a > 0.0 && a <= std::f32::consts::PI,
        "an angle in (0, π] radians",
    )
}

/// Stops of exposure: finite (NaN gave a black preview), within what an
/// f32 image can show at all.
pub fn parse_exposure(s: &str) -> Result<f32> {
    parse_number(
        s,
        "a number of stops",
        |e: f32| e.is_finite() && e.abs() <= 100.0,
        "a finite number of stops between -100 and 100",
    )
}

pub fn parse_seconds(s: &str) -> Result<f64> {
    parse_number(
        s,
        "a number of seconds",
        |t: f64| t.is_finite() && t > 0.0 && t < 1e7,
        "a positive, finite number of seconds",
    )
}

/// The available parallelism, or the thread count given.
pub fn threads(given: Option<u32>) -> usize {
    given.map_or_else(
        || std::thread::available_parallelism().map_or(1, |n| n.get()),
        |t| t as usize,
    )
}

/// Refuses outputs that could not be written before spending time rendering.
pub fn check_output(path: &Path, extension: &'static str, option: &'static str) -> Result<()> {
    let ok = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case(extension));
    if !ok {
        return Err(Error::OutputExtension {
            option,
            path: path.to_path_buf(),
            extension,
        });
    }
    let directory = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    if !directory.is_dir() {
        return Err(Error::OutputDirectory {
            option,
            path: path.to_path_buf(),
            directory: directory.to_path_buf(),
        });
    }
    Ok(())
}

/// Refuses outputs that could not be written, before any time is spent
/// rendering: an output that is a directory, a directory that does not take
/// a new file (tried by creating and removing one beside the target), or
/// two outputs naming the same file.
pub fn check_writable(outputs: &[(&'static str, &Path)]) -> Result<()> {
    let identity = |p: &Path| {
        let dir = p
            .parent()
            .filter(|d| !d.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        let dir = dir.canonicalize().unwrap_or_else(|_| dir.to_path_buf());
        dir.join(p.file_name().unwrap_or_default())
    };
    for (i, (option, path)) in outputs.iter().enumerate() {
        let not_writable = |reason: String| Error::OutputNotWritable {
            option,
            path: path.to_path_buf(),
            reason,
        };
        if path.is_dir() {
            return Err(not_writable("it is a directory".into()));
        }
        let dir = path
            .parent()
            .filter(|d| !d.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        let probe = dir.join(format!(".tempera-write-test-{}-{i}", std::process::id()));
        match std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&probe)
        {
            Ok(_) => {
                let _ = std::fs::remove_file(&probe);
            }
            Err(e) => return Err(not_writable(format!("{}: {e}", dir.display()))),
        }
        for (other, other_path) in &outputs[..i] {
            if identity(path) == identity(other_path) {
                return Err(Error::SameOutput {
                    first: other,
                    second: option,
                    path: path.to_path_buf(),
                });
            }
        }
    }
    Ok(())
}

impl RenderArgs {
    /// The output `-o` names, or its default.
    pub fn output(&self) -> PathBuf {
        match (&self.output, self.shard) {
            (Some(path), _) => path.clone(),
            (None, Some(s)) => format!("tempera.shard-{}-of-{}.part", s.index, s.count).into(),
            (None, None) => "tempera.exr".into(),
        }
    }

    /// Every file the render will write, with the option that names it
    /// (after [`RenderArgs::output`] has been stored in `output`).
    pub fn outputs(&self) -> Vec<(&'static str, &Path)> {
        let mut outputs = vec![(
            "-o",
            self.output.as_deref().unwrap_or(Path::new("tempera.exr")),
        )];
        if let Some(png) = &self.png {
            outputs.push(("--png", png.as_path()));
        }
        if let Some(json) = &self.stats_json {
            outputs.push(("--stats-json", json.as_path()));
        }
        outputs
    }

    /// A conflict between these arguments' Metropolis options, in the
    /// command line's words.
    fn conflict_error(&self, conflict: OptionConflict) -> Error {
        match conflict {
            OptionConflict::PathMovesInPathSpace => Error::MethodOption {
                option: "--path-moves",
                methods: "--space primary (path-space chains make only path-space moves)",
            },
            OptionConflict::RuleWithoutPathMoves(share) => Error::MethodOption {
                option: match share {
                    PerturbationShare::Reconnection => "--reconnection",
                    PerturbationShare::Caustic => "--caustic",
                },
                methods: "--space path, or path moves (--path-moves P > 0; a primary-space chain perturbs paths only in its path moves)",
            },
            OptionConflict::PerturbationShares {
                reconnection,
                caustic,
            } => Error::InvalidValue(format!(
                "--reconnection {reconnection} with --caustic {caustic}: the two shares of the perturbations add up to more than 1"
            )),
            OptionConflict::LargeStepShares {
                light_tracing,
                bidirectional,
            } => Error::InvalidValue(format!(
                "--bidirectional {bidirectional} with light tracing {light_tracing}: the two shares add up to more than {MAX_LIGHT_TRACING} (the camera generator keeps the rest: it alone draws paths that see an emitter directly)"
            )),
            OptionConflict::Independent { needs } => Error::MethodOption {
                option: if self.independent == Independent::NextEvent {
                    "--independent next-event"
                } else {
                    "--chain-weight"
                },
                methods: needs,
            },
            OptionConflict::BootstrapSamples => Error::MethodOption {
                option: "--bootstrap-samples",
                methods: "the combined estimator over large steps (mlt and remlt by default, pssmlt with --estimator combined; not --independent next-event)",
            },
        }
    }

    /// The render these arguments ask for, or the option that does not go
    /// with the method.
    pub fn settings(&self) -> Result<RenderSettings> {
        let method = self.method.0;
        // Also checked where the chains are configured; here it is refused
        // before the scene is loaded and the render announced.
        if method.is_metropolis() && self.max_length as usize > DEFAULT_MAX_SEGMENTS {
            return Err(Error::PathTooLong {
                max_length: self.max_length,
                capacity: DEFAULT_MAX_SEGMENTS,
            });
        }
        if method.is_metropolis() && self.spp.is_some() {
            return Err(Error::PathTracingOption {
                option: "--spp",
                instead: "--mutations-per-pixel",
            });
        }
        // Options that only one Metropolis method reads are refused by the
        // others, as the path tracer refuses them all: an option silently
        // ignored looks like a result.
        let remlt_only = [
            (self.levels.is_some(), "--levels"),
            (self.swaps != SwapSchedule::RandomPair, "--swaps"),
            (
                self.estimator == Some(Estimator::Mixture),
                "--estimator mixture",
            ),
            (
                self.estimator == Some(Estimator::MixtureCombined),
                "--estimator mixture-combined",
            ),
            (self.level0_moves.is_some(), "--level0-moves"),
        ];
        if method.is_metropolis() && method != Method::Remlt {
            for (given, option) in remlt_only {
                if given {
                    return Err(Error::MethodOption {
                        option,
                        methods: "--method remlt",
                    });
                }
            }
        }
        let space = self.space.unwrap_or_default();
        let given_path_moves = self.path_moves.is_some_and(|p| p > 0.0);
        if given_path_moves && !matches!(method, Method::Mlt | Method::Remlt) {
            return Err(Error::MethodOption {
                option: "--path-moves",
                methods: "--method mlt or remlt (pssmlt's and pt's paths are not perturbed in path space)",
            });
        }
        if self.light_tracing.is_some_and(|q| q > 0.0)
            && !matches!(method, Method::Mlt | Method::Remlt)
        {
            return Err(Error::MethodOption {
                option: "--light-tracing",
                methods: "--method mlt or remlt (pssmlt's path tracer and pt have no large steps to share)",
            });
        }
        if self.bidirectional > 0.0 && !matches!(method, Method::Mlt | Method::Remlt) {
            return Err(Error::MethodOption {
                option: "--bidirectional",
                methods: "--method mlt or remlt (pssmlt's path tracer and pt have no large steps to share)",
            });
        }
        for (option, p) in [
            ("--reconnection", self.reconnection.unwrap_or(0.0)),
            ("--caustic", self.caustic),
        ] {
            if p > 0.0 && !matches!(method, Method::Mlt | Method::Remlt) {
                return Err(Error::MethodOption {
                    option,
                    methods: "--method mlt or remlt (their path-space perturbations)",
                });
            }
        }
        let options = MetropolisOptions {
            space,
            path_moves: self.path_moves,
            reconnection: self.reconnection,
            caustic: self.caustic,
            light_tracing: self.light_tracing,
            bidirectional: self.bidirectional,
            estimator: self.estimator,
            independent: self.independent,
            chain_weight: self.chain_weight,
            bootstrap_samples: self.bootstrap_samples,
            ..MetropolisOptions::default()
        };
        if let Some(conflict) = options.conflict(method) {
            return Err(self.conflict_error(conflict));
        }
        if self.space.is_some() && !matches!(method, Method::Mlt | Method::Remlt) {
            return Err(Error::MethodOption {
                option: "--space",
                methods: "--method mlt or remlt (pssmlt always moves in primary sample space)",
            });
        }
        if space == Space::Primary && matches!(method, Method::Mlt | Method::Remlt) {
            for (given, option, methods) in [
                (
                    self.max_angle.is_some(),
                    "--max-angle",
                    "--space path (primary-space chains, the default, take Kelemen's small steps)",
                ),
                (
                    self.perturbation.is_some(),
                    "--perturbation",
                    "--space path (primary-space chains, the default, take Kelemen's small steps)",
                ),
            ] {
                if given {
                    return Err(Error::MethodOption { option, methods });
                }
            }
        }
        if method == Method::Pssmlt {
            for (given, option) in [
                (self.max_angle.is_some(), "--max-angle"),
                (self.perturbation.is_some(), "--perturbation"),
            ] {
                if given {
                    return Err(Error::MethodOption {
                        option,
                        methods: "the path-space methods (--method remlt or mlt); PSSMLT perturbs primary samples",
                    });
                }
            }
        }
        if self.max_angle.is_some() && self.perturbation == Some(PerturbationRule::PerVertex) {
            return Err(Error::MethodOption {
                option: "--max-angle",
                methods: "--perturbation level-angle (per-vertex sizes come from each vertex's lobes)",
            });
        }
        if !method.is_metropolis() {
            for (given, option) in [
                (self.mutations_per_pixel.is_some(), "--mutations-per-pixel"),
                (self.chains.is_some(), "--chains"),
                (self.bootstrap.is_some(), "--bootstrap"),
                (self.max_angle.is_some(), "--max-angle"),
                (
                    self.large_step_probability.is_some(),
                    "--large-step-probability",
                ),
                (self.stats_json.is_some(), "--stats-json"),
                (self.levels.is_some(), "--levels"),
                (self.swaps != SwapSchedule::RandomPair, "--swaps"),
                (self.perturbation.is_some(), "--perturbation"),
                (self.estimator.is_some(), "--estimator"),
                (self.level0_moves.is_some(), "--level0-moves"),
            ] {
                if given {
                    return Err(Error::MetropolisOption { option });
                }
            }
        }
        if let Some(shard) = self.shard {
            if self.threads.is_none() {
                return Err(Error::InvalidValue(format!(
                    "--shard {shard} needs --threads: the thread count of the whole render, the \
                     same for every shard (the image depends on it; each shard runs its share \
                     of the threads)"
                )));
            }
            for (given, option, why) in [
                (
                    self.png.is_some(),
                    "--png",
                    "the merge writes the image: give it to `tempera merge`",
                ),
                (
                    self.checkpoint.is_some(),
                    "--checkpoint",
                    "a shard has no image of its own to write",
                ),
            ] {
                if given {
                    return Err(Error::InvalidValue(format!(
                        "{option} does not go with --shard: {why}"
                    )));
                }
            }
        }
        let budget = match self.time {
            Some(t) => Budget::Time(Duration::from_secs_f64(t)),
            None => Budget::PerPixel(self.spp.or(self.mutations_per_pixel).unwrap_or(64)),
        };
        Ok(RenderSettings {
            method,
            budget,
            threads: threads(self.threads),
            seed: self.seed,
            max_length: self.max_length,
            metropolis: MetropolisOptions {
                chains: self.chains.map(|c| c as usize),
                bootstrap: self.bootstrap,
                max_angle: self.max_angle,
                large_step_probability: self.large_step_probability,
                levels: self.levels.unwrap_or_default(),
                swaps: self.swaps,
                // An angle given is the paper's rule's: it means nothing to
                // per-vertex sizes.
                perturbation: self.perturbation.unwrap_or(if self.max_angle.is_some() {
                    PerturbationRule::LevelAngle
                } else {
                    PerturbationRule::default()
                }),
                level0_moves: self.level0_moves,
                ..options
            },
            shard: self.shard,
        })
    }
}

impl ReferenceArgs {
    pub fn settings(&self) -> ReferenceSettings {
        ReferenceSettings {
            budget: Budget::Time(Duration::from_secs_f64(self.time)),
            threads: threads(self.threads),
            seed: self.seed,
            max_length: self.max_length,
        }
    }
}

impl ConvergenceArgs {
    /// The benchmark asked for; `--quick` replaces the sizes and budgets
    /// with a smoke test's.
    pub fn settings(&self) -> BenchSettings {
        let methods = self.methods.clone();
        let threads = threads(self.threads);
        if self.quick {
            return BenchSettings {
                scenes: self.scenes.clone(),
                methods,
                budgets: vec![0.3, 0.6],
                seeds: 1,
                first_seed: self.first_seed,
                resolution: (24, 24),
                threads,
                reference_dir: self.references.join("quick"),
                reference_seconds: 1.0,
                reference_max_seconds: 2.0,
                out_dir: self.out.clone(),
                require_converged_reference: false,
            };
        }
        let mut budgets = self.budgets.clone();
        budgets.sort_by(f64::total_cmp);
        budgets.dedup();
        BenchSettings {
            scenes: self.scenes.clone(),
            methods,
            budgets,
            seeds: self.seeds,
            first_seed: self.first_seed,
            resolution: self.resolution,
            threads,
            reference_dir: self.references.clone(),
            reference_seconds: self.reference_time,
            reference_max_seconds: self.reference_max_time,
            out_dir: self.out.clone(),
            require_converged_reference: true,
        }
    }
}

impl BenchArgs {
    /// The thread counts to measure: those given, else 1 and the available
    /// parallelism.
    pub fn thread_counts(&self) -> Vec<usize> {
        if !self.threads.is_empty() {
            return self.threads.iter().map(|&t| t as usize).collect();
        }
        let all = threads(None);
        if all > 1 { vec![1, all] } else { vec![1] }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resolution_and_seconds_are_validated() {
        assert_eq!(parse_resolution("256x128").unwrap(), (256, 128));
        for bad in ["256", "0x10", "10x", "axb", "20000x10", "-1x5"] {
            assert!(parse_resolution(bad).is_err(), "{bad}");
        }
        assert_eq!(parse_seconds("2.5").unwrap(), 2.5);
        for bad in ["0", "-1", "nan", "inf", "x"] {
            assert!(parse_seconds(bad).is_err(), "{bad}");
        }
    }
}
