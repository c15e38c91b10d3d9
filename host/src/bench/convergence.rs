//! Speed against error: every method's relMSE against a converged reference
//! as a function of wall time, measured side by side (`tempera convergence`).
//!
//! For each scene: a path-traced reference (rendered if missing, extended
//! until it is at least 10× more converged than the best run it judges);
//! then, for each time budget and seed, every method in turn — alternating,
//! so that drift of the machine hits all methods alike. Outputs: `runs.csv`
//! (every run), `table.md` (equal-time relMSE per scene and method and the
//! ratio to the best), `relmse-SCENE.svg`/`.png` (log–log, spread over
//! seeds) and crops of the hard region per method at the largest budget.

use super::plot::{Series, plot_error_against_time};
use super::reference::{ReferenceInfo, ReferenceSettings, load_reference, render_reference};
use crate::accel::BvhScene;
use crate::image::compare::compare;
use crate::image::{Image, io};
use crate::render::{
    BootstrapSamples, Budget, Controls, Estimator, Independent, Levels, MAX_CHAINS, Method,
    MetropolisOptions, OptionConflict, PerturbationRule, RenderSettings, Space, SwapSchedule,
    render,
};
use crate::scene::SceneDescription;
use crate::{Error, Result};
use std::fmt::Write as _;
use std::io::Write as _;
use std::ops::RangeInclusive;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::Duration;

/// A method with some of its options set: one column of the benchmark.
/// Written `METHOD[:PART+PART…]`, the parts `level-angle`, `per-vertex`
/// (`--perturbation`), `level0`, `mixture` (`--estimator`), `random`,
/// `even-odd` (`--swaps`), `path`, `primary` (`--space`),
/// `level0-moves=R` (`--level0-moves`), `path-moves=P` (`--path-moves`),
/// `light-tracing=Q` (`--light-tracing`), `bidirectional=Q` (`--bidirectional`),
/// `reconnection=P` (`--reconnection`), `caustic=P` (`--caustic`),
/// `large-step=P` (`--large-step-probability`), `levels=L` (`--levels`:
/// `auto`, a count, `feedback`, `feedback:RATE`), `bootstrap=splat`,
/// `bootstrap=discard` (`--bootstrap-samples`):
/// `remlt:mixture+even-odd`. The name
/// is the label
/// in every table.
#[derive(Clone, Debug, PartialEq)]
pub struct Variant {
    pub label: String,
    pub method: Method,
    pub options: MetropolisOptions,
}

impl Variant {
    /// A method at its defaults.
    pub fn of(method: Method) -> Variant {
        Variant {
            label: method.name().to_string(),
            method,
            options: MetropolisOptions::default(),
        }
    }

    /// Parses `METHOD[:PART+PART…]`, refusing a part the method does not
    /// read (as `tempera render` refuses the option).
    pub fn parse(text: &str) -> Result<Variant> {
        let (name, parts) = text.split_once(':').unwrap_or((text, ""));
        let method = Method::ALL
            .into_iter()
            .find(|m| m.name() == name)
            .ok_or_else(|| {
                Error::InvalidValue(format!(
                    "{text:?}: {name:?} is not a method (pt, pssmlt, mlt, remlt)"
                ))
            })?;
        let mut variant = Variant::of(method);
        variant.label = text.to_string();
        let mut sized = false;
        for part in parts.split('+').filter(|p| !p.is_empty()) {
            sized |= part == "level-angle" || part == "per-vertex";
            let o = &mut variant.options;
            let what = match part {
                "level-angle" | "per-vertex" => {
                    o.perturbation = if part == "level-angle" {
                        PerturbationRule::LevelAngle
                    } else {
                        PerturbationRule::PerVertex
                    };
                    "mlt, remlt"
                }
                "level0" | "mixture" | "combined" | "mixture-combined" => {
                    o.estimator = Some(match part {
                        "level0" => Estimator::Level0,
                        "mixture" => Estimator::Mixture,
                        "mixture-combined" => Estimator::MixtureCombined,
                        _ => Estimator::Combined,
                    });
                    if part.starts_with("mixture") {
                        "remlt"
                    } else {
                        "pssmlt, mlt, remlt"
                    }
                }
                "path" | "primary" => {
                    o.space = if part == "path" {
                        Space::Path
                    } else {
                        Space::Primary
                    };
                    "mlt, remlt"
                }
                _ if part.starts_with("path-moves=") => {
                    o.path_moves = Some(part_value(
                        text,
                        part,
                        0.0..=1.0,
                        "a probability from 0 to 1",
                    )?);
                    "mlt, remlt"
                }
                _ if part.starts_with("light-tracing=") => {
                    o.light_tracing = Some(part_value(
                        text,
                        part,
                        0.0..=tempera_kernel::MAX_LIGHT_TRACING,
                        "a probability from 0 to 0.95",
                    )?);
                    "mlt, remlt"
                }
                _ if part.starts_with("bidirectional=") => {
                    o.bidirectional = part_value(
                        text,
                        part,
                        0.0..=tempera_kernel::MAX_LIGHT_TRACING,
                        "a probability from 0 to 0.95",
                    )?;
                    "mlt, remlt"
                }
                _ if part.starts_with("reconnection=") => {
                    o.reconnection = Some(part_value(
                        text,
                        part,
                        0.0..=1.0,
                        "a probability from 0 to 1",
                    )?);
                    "mlt, remlt"
                }
                _ if part.starts_with("caustic=") => {
                    o.caustic = part_value(text, part, 0.0..=1.0, "a probability from 0 to 1")?;
                    "mlt, remlt"
                }
                _ if part.starts_with("large-step=") => {
                    o.large_step_probability = Some(part_value(
                        text,
                        part,
                        0.0..=1.0,
                        "a probability from 0 to 1",
                    )?);
                    "pssmlt, mlt, remlt"
                }
                _ if part.starts_with("levels=") => {
                    o.levels = Levels::parse(&part["levels=".len()..])
                        .map_err(|e| Error::InvalidValue(format!("{text:?}: levels: {e}")))?;
                    "remlt"
                }
                _ if part.starts_with("level0-moves=") => {
                    o.level0_moves =
                        Some(part_value(text, part, 1..=4096, "a count from 1 to 4096")?);
                    "remlt"
                }
                _ if part.starts_with("chain-weight=") => {
                    let w: f32 = part_value(text, part, 0.0..=1.0, "a share above 0, at most 1")?;
                    if w <= 0.0 {
                        return Err(Error::InvalidValue(format!(
                            "{text:?}: {part}: give a share above 0, at most 1"
                        )));
                    }
                    o.chain_weight = Some(w);
                    "mlt, remlt"
                }
                _ if part.starts_with("chains=") => {
                    o.chains = Some(part_value(
                        text,
                        part,
                        4..=MAX_CHAINS,
                        &format!("a count from 4 to {MAX_CHAINS}"),
                    )?);
                    "pssmlt, mlt, remlt"
                }
                "next-event" => {
                    o.independent = Independent::NextEvent;
                    "mlt, remlt"
                }
                "bootstrap=splat" | "bootstrap=discard" => {
                    o.bootstrap_samples = Some(if part == "bootstrap=splat" {
                        BootstrapSamples::Splat
                    } else {
                        BootstrapSamples::Discard
                    });
                    "pssmlt, mlt, remlt"
                }
                "random" | "even-odd" => {
                    o.swaps = if part == "random" {
                        SwapSchedule::RandomPair
                    } else {
                        SwapSchedule::EvenOdd
                    };
                    "remlt"
                }
                _ => {
                    return Err(Error::InvalidValue(format!(
                        "{text:?}: unknown part {part:?} (level-angle, per-vertex, level0, mixture, combined, next-event, chain-weight=C, chains=N, bootstrap=splat, bootstrap=discard, random, even-odd, path, primary, level0-moves=R, path-moves=P, light-tracing=Q, bidirectional=Q, reconnection=P, caustic=P, large-step=P, levels=L)"
                    )));
                }
            };
            if !what.split(", ").any(|m| m == name) {
                return Err(Error::InvalidValue(format!(
                    "{text:?}: {part} is only for {what}"
                )));
            }
        }
        if let Some(conflict) = variant.options.conflict(method) {
            let why = match conflict {
                OptionConflict::PathMovesInPathSpace => "path-moves is only for primary \
                     (path-space chains make only path-space moves)"
                    .to_string(),
                OptionConflict::RuleWithoutPathMoves(_) => "reconnection and caustic are only \
                     for path, or primary with path moves (path-moves=0 leaves none: a \
                     primary-space chain perturbs paths only in its path moves)"
                    .to_string(),
                OptionConflict::PerturbationShares { .. } => {
                    "reconnection and caustic shares add up to more than 1".to_string()
                }
                OptionConflict::LargeStepShares { .. } => format!(
                    "light-tracing and bidirectional shares add up to more than {} (the \
                     camera generator keeps the rest)",
                    tempera_kernel::MAX_LIGHT_TRACING
                ),
                OptionConflict::Independent { needs } => {
                    format!("next-event and chain-weight are only for {needs}")
                }
                OptionConflict::BootstrapSamples => "bootstrap=… is only for the combined \
                     estimator over large steps (mlt, remlt; pssmlt with combined; not \
                     next-event)"
                    .to_string(),
            };
            return Err(Error::InvalidValue(format!("{text:?}: {why}")));
        }
        if sized && variant.options.space == Space::Primary {
            return Err(Error::InvalidValue(format!(
                "{text:?}: perturbation sizes are only for path space (add `path`: primary-space \
                 chains, the default, take Kelemen's small steps)"
            )));
        }
        Ok(variant)
    }
}

/// The value of a part `NAME=VALUE` of variant `text`, within `range`.
fn part_value<T>(text: &str, part: &str, range: RangeInclusive<T>, what: &str) -> Result<T>
where
    T: std::str::FromStr + PartialOrd,
{
    let value = part.split_once('=').map_or("", |(_, v)| v);
    value
        .parse::<T>()
        .ok()
        .filter(|v| range.contains(v))
        .ok_or_else(|| Error::InvalidValue(format!("{text:?}: {part}: give {what}")))
}

#[derive(Clone, Debug)]
pub struct BenchSettings {
    /// Built-in scene names or scene files.
    pub scenes: Vec<String>,
    pub methods: Vec<Variant>,
    /// Wall-time budgets in seconds, ascending.
    pub budgets: Vec<f64>,
    pub seeds: u32,
    /// The render seed of a sitting's first seed; seed k renders with
    /// `first_seed + k`, so sittings with different first seeds are
    /// independent starts.
    pub first_seed: u64,
    pub resolution: (u32, u32),
    pub threads: usize,
    pub reference_dir: PathBuf,
    /// Time of a new reference's first render.
    pub reference_seconds: f64,
    /// Longest total time a reference may be given when it must be extended.
    pub reference_max_seconds: f64,
    pub out_dir: PathBuf,
    /// Refuse (false: only warn about) a reference that is not 10× more
    /// converged than the best run. `--quick` warns.
    pub require_converged_reference: bool,
}

/// One measured render.
#[derive(Clone, Debug)]
pub struct Run {
    pub scene: String,
    pub method: Variant,
    pub budget: f64,
    /// The seed's index in its sitting (0, 1, ..).
    pub seed: u64,
    /// The `--seed` it rendered with (`tempera render --seed` repeats it).
    pub render_seed: u64,
    pub seconds: f64,
    pub rel_mse: f64,
    pub rmse: f64,
    pub mean_ratio: f64,
    /// Paths (pt) or mutations (sweeps for remlt) done.
    pub work: u64,
    /// Bytes of sampler state and films the method held.
    pub state_bytes: usize,
    image: Image,
}

fn load_scene(name: &str, resolution: (u32, u32)) -> Result<SceneDescription> {
    let mut desc = crate::scene::load::load_scene(name)?;
    desc.camera = desc
        .camera
        .with_resolution(resolution.0, resolution.1)
        .map_err(|error| Error::Resolution {
            context: format!("{name}: resolution"),
            error,
        })?;
    Ok(desc)
}

/// A file-name-friendly name for a scene given by name or path.
pub fn scene_stem(name: &str) -> String {
    Path::new(name)
        .file_stem()
        .map_or(name.to_string(), |s| s.to_string_lossy().into_owned())
}

/// The hard region of the shipped rooms: the back wall around and above the
/// left sphere, where it and its reflection in the right sphere are
/// reflected (the paper's red frame), as fractions of the image.
const HARD_REGION: [f32; 4] = [0.12, 0.30, 0.45, 0.40];

fn csv_header() -> &'static str {
    "scene,method,budget_s,seed,seconds,rel_mse,rmse,mean_ratio,work,work_per_s,state_bytes,reference_rel_mse,render_seed\n"
}

fn csv_line(r: &Run, reference: &ReferenceInfo) -> String {
    format!(
        "{},{},{},{},{:.3},{:.6e},{:.6e},{:.6},{},{:.0},{},{:.3e},{}\n",
        r.scene,
        r.method.label,
        r.budget,
        r.seed,
        r.seconds,
        r.rel_mse,
        r.rmse,
        r.mean_ratio,
        r.work,
        r.work as f64 / r.seconds.max(1e-9),
        r.state_bytes,
        reference.estimated_rel_mse,
        r.render_seed
    )
}

/// Runs the whole benchmark; `log` gets a line per step.
pub fn run_bench(
    settings: &BenchSettings,
    stop: &AtomicBool,
    log: &dyn Fn(&str),
) -> Result<Vec<Run>> {
    std::fs::create_dir_all(&settings.out_dir).map_err(Error::io(&settings.out_dir))?;
    std::fs::create_dir_all(&settings.reference_dir).map_err(Error::io(&settings.reference_dir))?;
    let csv_path = settings.out_dir.join("runs.csv");
    let mut csv = std::fs::File::create(&csv_path).map_err(Error::io(&csv_path))?;
    csv.write_all(csv_header().as_bytes())
        .map_err(Error::io(&csv_path))?;
    let mut all = Vec::new();
    let mut table = String::new();
    let (w, h) = settings.resolution;
    for name in &settings.scenes {
        let desc = load_scene(name, settings.resolution)?;
        let scene = BvhScene::build(&desc);
        let stem = scene_stem(name);
        let ref_path = settings.reference_dir.join(format!("{stem}-{w}x{h}.exr"));
        // References are path traced at the method table's defaults, so
        // that they converge to what the methods render.
        let reference_settings = |secs: f64| ReferenceSettings {
            budget: Budget::Time(Duration::from_secs_f64(secs)),
            threads: settings.threads,
            seed: 1,
            max_length: 16,
        };
        if load_reference(&ref_path).is_err() {
            log(&format!(
                "{stem}: rendering a reference ({:.0} s) into {}",
                settings.reference_seconds,
                ref_path.display()
            ));
            render_reference(
                &scene,
                name,
                desc.content_hash(),
                &ref_path,
                &reference_settings(settings.reference_seconds),
                Controls::new(stop),
            )?;
        }
        let interrupted =
            |runs: &[Run]| keep_unjudged(settings, &stem, runs, log, Error::Interrupted);
        let mut runs: Vec<Run> = Vec::new();
        for &budget in &settings.budgets {
            for seed in 0..settings.seeds as u64 {
                for method in &settings.methods {
                    let controls = Controls::new(stop);
                    if controls.stopped() {
                        return Err(interrupted(&runs));
                    }
                    let render_seed = settings.first_seed + seed;
                    let run = RenderSettings {
                        budget: Budget::Time(Duration::from_secs_f64(budget)),
                        seed: render_seed,
                        metropolis: method.options,
                        ..RenderSettings::new(method.method, settings.threads)
                    };
                    let rendered = match render(&scene, desc.max_glossiness(), &run, controls) {
                        Ok(rendered) => rendered,
                        Err(e) => return Err(keep_unjudged(settings, &stem, &runs, log, e)),
                    };
                    if Controls::new(stop).stopped() {
                        // Cut short: not a run of this budget.
                        return Err(interrupted(&runs));
                    }
                    let seconds = rendered.report.elapsed().as_secs_f64();
                    log(&format!(
                        "{stem}: {} {budget} s seed {seed} (--seed {render_seed}): {seconds:.2} s",
                        method.label
                    ));
                    runs.push(Run {
                        scene: stem.clone(),
                        method: method.clone(),
                        budget,
                        seed,
                        render_seed,
                        seconds,
                        rel_mse: 0.0,
                        rmse: 0.0,
                        mean_ratio: 0.0,
                        work: rendered.report.work(),
                        state_bytes: rendered.state_bytes,
                        image: rendered.image,
                    });
                }
            }
        }
        // Judge every run against the reference, extending the reference
        // until it is 10× more converged than the best run.
        let (reference, info) = loop {
            let (reference, info) = load_reference(&ref_path)?;
            for r in &mut runs {
                let c = compare(&reference, &r.image)?;
                (r.rel_mse, r.rmse, r.mean_ratio) =
                    (c.overall.rel_mse, c.overall.rmse, c.overall.mean_ratio);
            }
            let best = runs.iter().map(|r| r.rel_mse).fold(f64::INFINITY, f64::min);
            if info.estimated_rel_mse * 10.0 <= best {
                break (reference, info);
            }
            let wanted = extension_seconds(info.estimated_rel_mse, info.seconds, best);
            let room = settings.reference_max_seconds - info.seconds;
            if room < 1.0 {
                let msg = format!(
                    "{stem}: the reference {} has relMSE {:.2e}, only {:.1}× below the best run's {best:.2e} (10× needed); \
                     extend it with `tempera reference {name} --resolution {w}x{h} --time {:.0} -o {}` or raise --reference-max-time",
                    ref_path.display(),
                    info.estimated_rel_mse,
                    best / info.estimated_rel_mse,
                    wanted,
                    ref_path.display(),
                );
                if settings.require_converged_reference {
                    let saved = save_unjudged(settings, &stem, &runs)?;
                    return Err(Error::Reference(format!("{msg}\n{saved}")));
                }
                log(&format!("warning: {msg}"));
                break (reference, info);
            }
            // At most what --reference-max-time leaves: then it is judged
            // again.
            let more = wanted.min(room);
            log(&format!(
                "{stem}: extending the reference by {more:.0} s (it must be 10× more converged than relMSE {best:.2e})"
            ));
            render_reference(
                &scene,
                name,
                desc.content_hash(),
                &ref_path,
                &reference_settings(more),
                Controls::new(stop),
            )?;
            if Controls::new(stop).stopped() {
                return Err(interrupted(&runs));
            }
        };
        for r in &runs {
            csv.write_all(csv_line(r, &info).as_bytes())
                .map_err(Error::io(&csv_path))?;
        }
        write_scene_outputs(settings, &stem, &runs, &reference, &info, &mut table)?;
        all.extend(runs);
    }
    let table_path = settings.out_dir.join("table.md");
    std::fs::write(&table_path, &table).map_err(Error::io(&table_path))?;
    Ok(all)
}

/// Seconds of path tracing to add to a reference of estimated relMSE
/// `reference` after `seconds` so that it is 10× more converged than the
/// best run, whose relMSE against it is `best`. That relMSE includes the
/// reference's own, which shrinks as the reference is extended: the aim is
/// the best run's relMSE without it (at least half of `best`: the estimates
/// are noisy), with a fifth to spare, and at least a quarter more time.
fn extension_seconds(reference: f64, seconds: f64, best: f64) -> f64 {
    let own = (best - reference).max(best * 0.5);
    let factor = reference * 9.0 * 1.2 / own;
    (seconds * (factor - 1.0)).max(seconds * 0.25)
}

/// A method's label as part of a file name (`mlt:bidirectional=0.5` →
/// `mlt-bidirectional=0.5`, `remlt:levels=blend:0.3/1` →
/// `remlt-levels=blend-0.3_1`): `:` is not allowed in a Windows file name,
/// and a blend's `/` would name a directory.
fn file_label(label: &str) -> String {
    label.replace([':', '+'], "-").replace(['/', '\\'], "_")
}

/// Ends a scene's measurement early: its finished runs are saved by
/// [`save_unjudged`] and logged, and `error` (or the saving's) is returned.
fn keep_unjudged(
    settings: &BenchSettings,
    stem: &str,
    runs: &[Run],
    log: &dyn Fn(&str),
    error: Error,
) -> Error {
    match save_unjudged(settings, stem, runs) {
        Ok(saved) => {
            log(&saved);
            error
        }
        Err(e) => e,
    }
}

/// Writes the images of `runs` (one scene's, not yet judged) into
/// `OUT/unjudged-SCENE/`, so that an interrupted benchmark or one whose
/// reference fell short loses none of its measured time; returns the
/// sentence that says where they are.
fn save_unjudged(settings: &BenchSettings, stem: &str, runs: &[Run]) -> Result<String> {
    if runs.is_empty() {
        return Ok(format!("{stem}: no run had finished"));
    }
    let dir = settings.out_dir.join(format!("unjudged-{stem}"));
    std::fs::create_dir_all(&dir).map_err(Error::io(&dir))?;
    for r in runs {
        let path = dir.join(format!(
            "{}-{}s-seed{}.exr",
            file_label(&r.method.label),
            r.budget,
            r.render_seed
        ));
        io::write_exr(&path, &r.image)?;
    }
    Ok(format!(
        "{stem}: the {} finished runs' images are in {} (METHOD-BUDGETs-seedN.exr, N the run's --seed; `tempera compare REFERENCE IMAGE` judges one)",
        runs.len(),
        dir.display()
    ))
}

fn geometric_mean(xs: impl Iterator<Item = f64>) -> f64 {
    let v: Vec<f64> = xs.filter(|x| *x > 0.0).map(f64::ln).collect();
    if v.is_empty() {
        f64::NAN
    } else {
        (v.iter().sum::<f64>() / v.len() as f64).exp()
    }
}

fn write_scene_outputs(
    settings: &BenchSettings,
    stem: &str,
    runs: &[Run],
    reference: &Image,
    info: &ReferenceInfo,
    table: &mut String,
) -> Result<()> {
    let series: Vec<Series> = settings
        .methods
        .iter()
        .map(|m| Series {
            name: m.label.clone(),
            points: settings
                .budgets
                .iter()
                .map(|&b| {
                    (
                        b,
                        runs.iter()
                            .filter(|r| r.method == *m && r.budget == b)
                            .map(|r| r.rel_mse)
                            .collect(),
                    )
                })
                .collect(),
        })
        .collect();
    let plot_stem = settings.out_dir.join(format!("relmse-{stem}"));
    let png =
        plot_error_against_time(&plot_stem, &format!("{stem}: relMSE against time"), &series)?;
    if !png {
        eprintln!(
            "warning: no DejaVu font found (Debian: fonts-dejavu-core); {} not plotted",
            plot_stem.display()
        );
    }
    let last = *settings.budgets.last().unwrap_or(&0.0);
    let equal: Vec<(&Variant, f64, f64, f64, f64)> = settings
        .methods
        .iter()
        .map(|m| {
            let rs: Vec<&Run> = runs
                .iter()
                .filter(|r| r.method == *m && r.budget == last)
                .collect();
            let g = geometric_mean(rs.iter().map(|r| r.rel_mse));
            let lo = rs.iter().map(|r| r.rel_mse).fold(f64::INFINITY, f64::min);
            let hi = rs.iter().map(|r| r.rel_mse).fold(0.0, f64::max);
            let rate = rs
                .iter()
                .map(|r| r.work as f64 / r.seconds.max(1e-9))
                .sum::<f64>()
                / rs.len().max(1) as f64;
            (m, g, lo, hi, rate)
        })
        .collect();
    let best = equal.iter().map(|e| e.1).fold(f64::INFINITY, f64::min);
    let _ = writeln!(
        table,
        "\n### {stem} ({}x{}, {last} s, {} seed{}, --seed {}-{}; reference: {:.0} samples/pixel, estimated relMSE {:.2e})\n",
        settings.resolution.0,
        settings.resolution.1,
        settings.seeds,
        if settings.seeds == 1 { "" } else { "s" },
        settings.first_seed,
        settings.first_seed + u64::from(settings.seeds) - 1,
        info.mean_samples_per_pixel,
        info.estimated_rel_mse
    );
    let _ = writeln!(
        table,
        "| method | relMSE (geometric mean) | seeds' range | ratio to best | work/s (paths or mutations) |"
    );
    let _ = writeln!(table, "| --- | --- | --- | --- | --- |");
    for (m, g, lo, hi, rate) in &equal {
        let _ = writeln!(
            table,
            "| {} | {g:.3e} | {lo:.2e} – {hi:.2e} | {:.2} | {rate:.0} |",
            m.label,
            g / best
        );
    }
    // Crops of the hard region at the largest budget, seed 0, ×3 nearest.
    let [fx, fy, fw, fh] = HARD_REGION;
    let (w, h) = (reference.width as f32, reference.height as f32);
    let (cx, cy) = ((fx * w) as u32, (fy * h) as u32);
    let (cw, ch) = (((fw * w) as u32).max(1), ((fh * h) as u32).max(1));
    let save = |image: &Image, label: &str| -> Result<()> {
        if let Some(crop) = image.crop(cx, cy, cw, ch) {
            let path = settings.out_dir.join(format!("crop-{stem}-{label}.png"));
            io::write_png(&path, &crop.upscale(3), 0.0)?;
        }
        Ok(())
    };
    save(reference, "reference")?;
    for m in &settings.methods {
        if let Some(r) = runs
            .iter()
            .find(|r| r.method == *m && r.budget == last && r.seed == 0)
        {
            save(&r.image, &file_label(&m.label))?;
        }
    }
    Ok(())
}

/// `s` quoted for a POSIX shell when it needs to be.
fn shell_quote(s: &str) -> String {
    let plain = !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_./=:,+@%".contains(c));
    if plain {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', r"'\''"))
    }
}

/// Where the benchmark keeps the reference of `scene`, and where shard `i`
/// of `shards` of it puts its part.
fn reference_paths(settings: &BenchSettings, scene: &str, shards: u32) -> (PathBuf, Vec<PathBuf>) {
    let (w, h) = settings.resolution;
    let stem = scene_stem(scene);
    let exr = settings.reference_dir.join(format!("{stem}-{w}x{h}.exr"));
    let parts = (0..shards)
        .map(|i| {
            settings
                .reference_dir
                .join(format!("{stem}-{w}x{h}.shard-{i}-of-{shards}.part"))
        })
        .collect();
    (exr, parts)
}

/// The commands that build the benchmark's missing references in `shards`
/// shards, one `tempera reference … --shard I/N` per shard (each for the
/// first render's time: on N machines a reference gets N times the
/// samples) and one `tempera merge` per scene; for a cluster's scheduler
/// (see deploy/). References already there are left out.
pub fn reference_shard_commands(settings: &BenchSettings, shards: u32) -> Vec<String> {
    let (w, h) = settings.resolution;
    let mut lines = Vec::new();
    for scene in &settings.scenes {
        let (exr, parts) = reference_paths(settings, scene, shards);
        if load_reference(&exr).is_ok() {
            continue;
        }
        for (i, part) in parts.iter().enumerate() {
            lines.push(format!(
                "tempera reference {} --resolution {w}x{h} --time {} --seed 1 --max-length 16 --shard {i}/{shards} -o {}",
                shell_quote(scene),
                settings.reference_seconds,
                shell_quote(&part.to_string_lossy())
            ));
        }
        let parts: Vec<String> = parts
            .iter()
            .map(|p| shell_quote(&p.to_string_lossy()))
            .collect();
        lines.push(format!(
            "tempera merge -o {} {}",
            shell_quote(&exr.to_string_lossy()),
            parts.join(" ")
        ));
    }
    if !lines.is_empty() {
        lines.insert(
            0,
            format!(
                "mkdir -p {}",
                shell_quote(&settings.reference_dir.to_string_lossy())
            ),
        );
    }
    lines
}

/// Builds the missing references here, shard after shard, as the commands
/// of [`reference_shard_commands`] would on a cluster (a shard's part that
/// is already there is kept, so an interrupted build resumes).
pub fn build_references_in_shards(
    settings: &BenchSettings,
    shards: u32,
    stop: &AtomicBool,
    log: &dyn Fn(&str),
) -> Result<()> {
    use super::reference::{merge_reference_parts, render_reference_shard};
    use crate::render::part::{Part, check_parts};
    use crate::render::shard::Shard;
    std::fs::create_dir_all(&settings.reference_dir).map_err(Error::io(&settings.reference_dir))?;
    for name in &settings.scenes {
        let (exr, parts) = reference_paths(settings, name, shards);
        if load_reference(&exr).is_ok() {
            continue;
        }
        let desc = load_scene(name, settings.resolution)?;
        let scene = BvhScene::build(&desc);
        let reference = ReferenceSettings {
            budget: Budget::Time(Duration::from_secs_f64(settings.reference_seconds)),
            threads: settings.threads,
            seed: 1,
            max_length: 16,
        };
        for (i, part) in parts.iter().enumerate() {
            if part.exists() {
                log(&format!("{}: kept", part.display()));
                continue;
            }
            let shard = Shard {
                index: i as u32,
                count: shards,
            };
            log(&format!(
                "{}: reference shard {shard} ({:.0} s)",
                part.display(),
                settings.reference_seconds
            ));
            let info = render_reference_shard(
                &scene,
                name,
                desc.content_hash(),
                part,
                &reference,
                shard,
                Controls::new(stop),
            )?;
            if info.interrupted {
                return Err(Error::Interrupted);
            }
        }
        let mut read = Vec::with_capacity(parts.len());
        for p in &parts {
            read.push((p.clone(), Part::read(p)?));
        }
        let merged = check_parts(&mut read, false)?;
        let info = merge_reference_parts(&read, &merged, &exr)?;
        log(&format!(
            "{}: merged {shards} shards, {:.0} samples per pixel, estimated relMSE {:.3e}",
            exr.display(),
            info.mean_samples_per_pixel,
            info.estimated_rel_mse
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::BlendWeights;

    /// Judges a reference extended by [`extension_seconds`] as the loop in
    /// [`run_bench`] does, with the reference's relMSE falling as 1/time
    /// and the runs' own error `own` fixed: the extensions needed until it
    /// is 10× more converged than the best run.
    fn extensions_needed(own: f64, reference: f64) -> u32 {
        let (mut reference, mut seconds) = (reference, 100.0);
        for extensions in 0..10 {
            let best = own + reference;
            if reference * 10.0 <= best {
                return extensions;
            }
            let more = extension_seconds(reference, seconds, best);
            assert!(more >= seconds * 0.25, "{more} after {seconds} s");
            reference *= seconds / (seconds + more);
            seconds += more;
        }
        panic!("own {own}, reference {reference}: not converged in 10 extensions");
    }

    /// A reference short of 10× by any factor up to its being as noisy as
    /// the runs is extended once; one far noisier (its error most of what
    /// the runs measure) within two or three, and the aim overshoots by
    /// little.
    #[test]
    fn one_extension_brings_the_reference_to_ten_times_the_best_run() {
        for own in [1e-3, 2e-2, 0.5] {
            // 10× of a best run that includes the reference's error is
            // 9× of the runs' own.
            for ratio in [8.9, 8.0, 5.0, 2.0, 1.0] {
                assert_eq!(
                    extensions_needed(own, own / ratio),
                    1,
                    "own {own}, ratio {ratio}"
                );
            }
            for ratio in [0.5, 0.1] {
                assert!(
                    extensions_needed(own, own / ratio) <= 2,
                    "own {own}, ratio {ratio}"
                );
            }
            // 100× noisier: the floor on the runs' own error (half the
            // best's) makes each aim about 20× short until it binds no more.
            assert_eq!(extensions_needed(own, own * 100.0), 3, "own {own}");
            assert_eq!(extensions_needed(own, own / 9.1), 0);
        }
        // The aim's spare fifth is not a large overshoot: a reference at 5×
        // the runs' own error needs 9/5 of its time (80% more) and gets
        // 10.8/5 (116% more).
        let (own, reference) = (1e-2, 2e-3);
        let more = extension_seconds(reference, 100.0, own + reference);
        assert!((100.0..130.0).contains(&more), "{more}");
    }

    /// `light-tracing=Q` sets the option for mlt and remlt in either space,
    /// as `--light-tracing Q` does, and is refused where render refuses it.
    #[test]
    fn light_tracing_parts_set_the_option_where_render_takes_it() {
        for text in [
            "mlt:light-tracing=0.5",
            "remlt:path+mixture+light-tracing=0.5",
            "mlt:primary+light-tracing=0.5",
            "remlt:light-tracing=0.5+primary",
        ] {
            let v = Variant::parse(text).unwrap();
            assert_eq!(v.options.light_tracing, Some(0.5), "{text}");
            assert_eq!(v.label, text);
        }
        assert_eq!(Variant::parse("mlt").unwrap().options.light_tracing, None);
        for text in [
            "pt:light-tracing=0.5",
            "pssmlt:light-tracing=0.5",
            "mlt:light-tracing=-0.1",
            "mlt:light-tracing=nan",
            "mlt:light-tracing=",
        ] {
            assert!(Variant::parse(text).is_err(), "{text}");
        }
    }

    /// `caustic=P` sets `--caustic P` where render takes it: mlt and remlt
    /// in path space or with path moves (the default's too), with
    /// `reconnection=P` at most 1 in all; the default reconnection share
    /// gives way to it.
    #[test]
    fn caustic_parts_set_the_option_where_render_takes_it() {
        for (text, reconnection) in [
            ("mlt:path+caustic=0.5", 0.5),
            ("mlt:caustic=0.5", 0.5),
            ("mlt:path+caustic=0.75", 0.25),
            ("remlt:path-moves=0.3+reconnection=0.5+caustic=0.5", 0.5),
        ] {
            let v = Variant::parse(text).unwrap();
            assert!(v.options.caustic >= 0.5, "{text}");
            assert_eq!(
                v.options.reconnection_share(v.method),
                reconnection,
                "{text}"
            );
        }
        assert_eq!(Variant::parse("mlt").unwrap().options.caustic, 0.0);
        for text in [
            "pt:caustic=0.5",
            "pssmlt:caustic=0.5",
            "mlt:path-moves=0+caustic=0.5",
            "remlt:path-moves=0+reconnection=1",
            "mlt:path+reconnection=0.6+caustic=0.5",
            "mlt:path+caustic=1.5",
            "mlt:path+caustic=",
        ] {
            assert!(Variant::parse(text).is_err(), "{text}");
        }
    }

    /// `large-step=P` sets `--large-step-probability` for the three
    /// Metropolis methods and is refused by the path tracer and outside [0, 1].
    #[test]
    fn large_step_parts_set_the_probability() {
        for text in [
            "pssmlt:large-step=0.5",
            "mlt:combined+large-step=0.5",
            "remlt:large-step=0.5+path",
        ] {
            let v = Variant::parse(text).unwrap();
            assert_eq!(v.options.large_step_probability, Some(0.5), "{text}");
        }
        assert_eq!(
            Variant::parse("mlt")
                .unwrap()
                .options
                .large_step_probability,
            None
        );
        for text in [
            "pt:large-step=0.5",
            "mlt:large-step=1.5",
            "mlt:large-step=nan",
            "mlt:large-step=",
        ] {
            assert!(Variant::parse(text).is_err(), "{text}");
        }
    }

    /// `chains=N` sets `--chains` for the three Metropolis methods and is
    /// refused by the path tracer and below 4.
    #[test]
    fn chains_parts_set_the_chain_count() {
        for text in [
            "pssmlt:chains=256",
            "mlt:chains=256",
            "remlt:levels=2+chains=256",
        ] {
            assert_eq!(
                Variant::parse(text).unwrap().options.chains,
                Some(256),
                "{text}"
            );
        }
        assert_eq!(Variant::parse("mlt").unwrap().options.chains, None);
        for text in [
            "pt:chains=64",
            "mlt:chains=3",
            "mlt:chains=1.5",
            "mlt:chains=",
        ] {
            assert!(Variant::parse(text).is_err(), "{text}");
        }
    }

    /// Every label a method list can hold makes one plain file name.
    #[test]
    fn method_labels_make_file_names() {
        assert_eq!(
            file_label("remlt:levels=blend:0.3/1+mixture"),
            "remlt-levels=blend-0.3_1-mixture"
        );
        assert_eq!(file_label("mlt:bidirectional=0.5"), "mlt-bidirectional=0.5");
        assert!(!file_label("a\\b/c:d").contains(['/', '\\', ':']));
    }

    /// `levels=L` sets `--levels` for remlt with the command line's values,
    /// and is refused by the other methods and for values render refuses.
    #[test]
    fn levels_parts_set_the_ladder() {
        for (text, levels) in [
            ("remlt:levels=auto", Levels::Auto),
            ("remlt:levels=auto:3", Levels::AtMost(3)),
            ("remlt:levels=4", Levels::Count(4)),
            (
                "remlt:levels=feedback",
                Levels::Feedback(tempera_kernel::feedback::DEFAULT_SWAP_TARGET),
            ),
            ("remlt:path+levels=feedback:0.25", Levels::Feedback(0.25)),
            ("remlt:levels=blend", Levels::Blend(BlendWeights::DEFAULT)),
            (
                "remlt:levels=blend:0.1/0.4/1",
                Levels::Blend(BlendWeights::DEFAULT),
            ),
        ] {
            assert_eq!(
                Variant::parse(text).unwrap().options.levels,
                levels,
                "{text}"
            );
        }
        assert_eq!(
            Variant::parse("remlt").unwrap().options.levels,
            Levels::AtMost(tempera_kernel::DEFAULT_LEVEL_CAP)
        );
        for text in [
            "mlt:levels=4",
            "remlt:levels=0",
            "remlt:levels=auto:0",
            "remlt:levels=auto:",
            "remlt:levels=auto:25",
            "remlt:levels=feedback:1.5",
            "remlt:levels=",
            "remlt:levels=many",
            "remlt:levels=blend:",
            "remlt:levels=blend:0",
            "remlt:levels=blend:0.5/0.2",
            "remlt:levels=blend:1.5",
            "remlt:levels=blend:0.1/0.1/0.1/0.1/0.1/0.1/0.1/0.1/0.1",
        ] {
            assert!(Variant::parse(text).is_err(), "{text}");
        }
    }
}
