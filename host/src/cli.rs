//! Command-line argument types and their validation. Every bad value gets a
//! message naming the option and what is wrong, before any rendering starts.

use clap::{Args, Parser, Subcommand, ValueEnum};
use std::path::PathBuf;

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
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Method {
    /// Replica-exchange MLT over relaxed glossiness levels (the paper's method).
    Remlt,
    /// Path tracing with next-event estimation and MIS (the unbiased reference).
    Pt,
    /// Path-space Metropolis light transport (the paper's baseline).
    Mlt,
    /// Primary-sample-space MLT (Kelemen et al. 2002).
    Pssmlt,
}

impl Method {
    pub fn name(self) -> &'static str {
        match self {
            Method::Remlt => "remlt",
            Method::Pt => "pt",
            Method::Mlt => "mlt",
            Method::Pssmlt => "pssmlt",
        }
    }
}

#[derive(Args, Debug)]
pub struct RenderArgs {
    /// Scene: a file (TOML) or a built-in name (paper, cornell, cornell-sphere,
    /// paper-small-light, paper-mirror). Without it, the built-in paper's scene.
    pub scene: Option<String>,
    #[arg(long, value_enum, default_value_t = Method::Remlt)]
    pub method: Method,
    /// Samples per pixel, for --method pt (default 64 when --time is not given).
    #[arg(long, conflicts_with_all = ["time", "mutations_per_pixel"], allow_negative_numbers = true, value_parser = clap::value_parser!(u32).range(1..))]
    pub spp: Option<u32>,
    /// Mutations per pixel, for the Metropolis methods (default 64 when --time is not given).
    #[arg(long, conflicts_with = "time", allow_negative_numbers = true, value_parser = clap::value_parser!(u32).range(1..))]
    pub mutations_per_pixel: Option<u32>,
    /// Independent Metropolis chains in all (default: 64, at least 4 per thread).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1_000_000))]
    pub chains: Option<u32>,
    /// Bootstrap paths in all, for the Metropolis methods' normalization and
    /// start states (default: grow until b's relative standard error is under 1%).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=1 << 32))]
    pub bootstrap: Option<u64>,
    /// Largest perturbation angle in radians at level 0 (default: 2√(ln 2)/n_M, docs/method.md §4).
    #[arg(long, value_parser = parse_angle)]
    pub max_angle: Option<f32>,
    /// Probability of an independent proposal (large step) per mutation, for
    /// the Metropolis methods (default 0.3), at every level of remlt.
    #[arg(long, value_parser = parse_probability)]
    pub large_step_probability: Option<f32>,
    /// Replica levels for --method remlt: `auto` (the paper's m = round(log₂ n_M))
    /// or a count, spaced geometrically from n_M down to 2.
    #[arg(long, default_value = "auto", value_parser = parse_levels)]
    pub levels: Levels,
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
    /// Longest path, in segments from the camera to the light.
    #[arg(long, default_value_t = 16, value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub max_length: u32,
    /// Output OpenEXR file (linear RGB).
    #[arg(short, long, default_value = "tempera.exr")]
    pub output: PathBuf,
    /// Also write an sRGB PNG preview.
    #[arg(long)]
    pub png: Option<PathBuf>,
    /// Exposure of the PNG preview in stops.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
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
    /// Also write the (cropped) test image as an sRGB PNG.
    #[arg(long)]
    pub png: Option<PathBuf>,
    /// Exposure of that PNG in stops.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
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

pub fn parse_crop(s: &str) -> Result<Crop, String> {
    let v: Vec<u32> = s
        .split(',')
        .map(|p| p.trim().parse::<u32>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("{s:?} is not X,Y,WIDTH,HEIGHT in whole pixels"))?;
    match v[..] {
        [x, y, width, height] if width > 0 && height > 0 => Ok(Crop {
            x,
            y,
            width,
            height,
        }),
        _ => Err(format!(
            "{s:?} is not X,Y,WIDTH,HEIGHT with a positive width and height"
        )),
    }
}

#[derive(Args, Debug)]
pub struct ReferenceArgs {
    /// Scene: a file or a built-in name (paper, cornell, cornell-sphere, paper-small-light, paper-mirror).
    #[arg(default_value = "paper")]
    pub scene: String,
    #[arg(long, default_value = "128x128", value_parser = parse_resolution)]
    pub resolution: (u32, u32),
    /// Seconds of rendering to add.
    #[arg(long, value_parser = parse_seconds, default_value_t = 300.0)]
    pub time: f64,
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub threads: Option<u32>,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    #[arg(long, default_value_t = 16, value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub max_length: u32,
    /// The reference (its state is kept in OUTPUT.film and OUTPUT.toml beside it).
    #[arg(short, long)]
    pub output: PathBuf,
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
    /// Methods, comma separated.
    #[arg(
        long,
        value_delimiter = ',',
        value_enum,
        default_value = "pt,pssmlt,mlt,remlt"
    )]
    pub methods: Vec<Method>,
    /// Wall-time budgets in seconds (bootstrap included), comma separated.
    #[arg(long, value_delimiter = ',', value_parser = parse_seconds, default_value = "2.5,5,10,20")]
    pub budgets: Vec<f64>,
    /// Independent seeds per budget and method.
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u32).range(1..=1000))]
    pub seeds: u32,
    #[arg(long, default_value = "128x128", value_parser = parse_resolution)]
    pub resolution: (u32, u32),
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
}

#[derive(Args, Debug)]
pub struct BenchArgs {
    /// Scene: a file or a built-in name (default: the built-in cornell-sphere).
    pub scene: Option<String>,
    #[arg(long, default_value = "256x256", value_parser = parse_resolution)]
    pub resolution: (u32, u32),
    #[arg(long, default_value_t = 16, value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub max_length: u32,
    /// Seconds per measurement.
    #[arg(long, default_value_t = 10.0, value_parser = parse_seconds)]
    pub seconds: f64,
    /// Thread counts to measure, comma separated (default: 1 and the available parallelism).
    #[arg(long, value_delimiter = ',', value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub threads: Vec<u32>,
}

pub fn parse_resolution(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("{s:?} is not WIDTHxHEIGHT (e.g. 512x512)"))?;
    let parse = |v: &str, what: &str| -> Result<u32, String> {
        let n: u32 = v
            .trim()
            .parse()
            .map_err(|_| format!("{what} {v:?} in {s:?} is not a whole number"))?;
        if n == 0 || n > 16384 {
            return Err(format!("{what} {n} in {s:?} must be between 1 and 16384"));
        }
        Ok(n)
    };
    Ok((parse(w, "width")?, parse(h, "height")?))
}

/// `--levels`: the paper's rule, or an explicit count.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Levels {
    Auto,
    Count(usize),
}

pub fn parse_levels(s: &str) -> Result<Levels, String> {
    if s == "auto" {
        return Ok(Levels::Auto);
    }
    let max = tempera_kernel::DEFAULT_MAX_LEVELS;
    match s.parse::<usize>() {
        Ok(n) if (1..=max).contains(&n) => Ok(Levels::Count(n)),
        _ => Err(format!(
            "{s:?} must be `auto` or a number of levels from 1 to {max}"
        )),
    }
}

pub fn parse_probability(s: &str) -> Result<f32, String> {
    let p: f32 = s
        .parse()
        .map_err(|_| format!("{s:?} is not a probability"))?;
    if !(0.0..=1.0).contains(&p) {
        return Err(format!("{s:?} must be a probability in [0, 1]"));
    }
    Ok(p)
}

pub fn parse_angle(s: &str) -> Result<f32, String> {
    let a: f32 = s
        .parse()
        .map_err(|_| format!("{s:?} is not an angle in radians"))?;
    if !(a.is_finite() && a > 0.0 && a <= std::f32::consts::PI) {
        return Err(format!("{s:?} must be an angle in (0, π] radians"));
    }
    Ok(a)
}

pub fn parse_seconds(s: &str) -> Result<f64, String> {
    let t: f64 = s
        .parse()
        .map_err(|_| format!("{s:?} is not a number of seconds"))?;
    if !(t.is_finite() && t > 0.0 && t < 1e7) {
        return Err(format!(
            "{s:?} must be a positive, finite number of seconds"
        ));
    }
    Ok(t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resolution_and_seconds_are_validated() {
        assert_eq!(parse_resolution("256x128"), Ok((256, 128)));
        for bad in ["256", "0x10", "10x", "axb", "20000x10", "-1x5"] {
            assert!(parse_resolution(bad).is_err(), "{bad}");
        }
        assert_eq!(parse_seconds("2.5"), Ok(2.5));
        for bad in ["0", "-1", "nan", "inf", "x"] {
            assert!(parse_seconds(bad).is_err(), "{bad}");
        }
    }
}
