//! The `tempera` command: render, compare, bench.

use clap::Parser;
use std::io::IsTerminal;
use std::path::Path;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};
use std::time::Duration;
use tempera::accel::BvhScene;
use tempera::cli::Levels;
use tempera::cli::{
    BenchArgs, Cli, Command, CompareArgs, ConvergenceArgs, Method, ReferenceArgs, RenderArgs,
};
use tempera::film::Image;
use tempera::metropolis::{Checkpoint, MetropolisBudget};
use tempera::mlt_render::{BootstrapReport, MetropolisSettings, render_metropolis};
use tempera::render::{Budget, RenderSettings, render_path_traced};
use tempera::report::{LevelReport, RenderReport};
use tempera::scene::SceneDescription;
use tempera::{compare, image_io, scene};
use tempera_kernel::{
    DEFAULT_MAX_SEGMENTS, Ensemble, EnsembleConfig, Ladder, MltChain, MltConfig,
    NormalizationEstimate, PathTracer, PssmltChain, PssmltConfig,
};

static STOP: AtomicBool = AtomicBool::new(false);
static INTERRUPTS: AtomicU32 = AtomicU32::new(0);

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Render(args) => render(args),
        Command::Compare(args) => compare_images(args),
        Command::Bench(args) => bench(args),
        Command::Reference(args) => reference(args),
        Command::Convergence(args) => convergence(args),
    };
    match result {
        Ok(code) => code,
        Err(message) => {
            eprintln!("error: {message}");
            ExitCode::FAILURE
        }
    }
}

fn install_interrupt_handler() {
    // First Ctrl-C: finish the rows in flight and write the image so far.
    // Second: the user means it.
    let _ = ctrlc::set_handler(|| {
        if INTERRUPTS.fetch_add(1, Ordering::SeqCst) == 0 {
            STOP.store(true, Ordering::SeqCst);
            eprintln!("\ninterrupted: writing the image rendered so far (Ctrl-C again to abort)");
        } else {
            std::process::exit(130);
        }
    });
}

/// A scene file or built-in name from the command line (`None`: `default`).
fn load(arg: Option<&str>, default: &str) -> Result<SceneDescription, String> {
    let desc = scene::load::load_scene(arg.unwrap_or(default)).map_err(|e| e.to_string())?;
    for w in &desc.warnings {
        eprintln!("warning: {w}");
    }
    Ok(desc)
}

fn with_resolution(
    mut desc: SceneDescription,
    resolution: Option<(u32, u32)>,
) -> Result<SceneDescription, String> {
    if let Some((w, h)) = resolution {
        desc.camera = desc
            .camera
            .with_resolution(w, h)
            .map_err(|e| format!("--resolution {w}x{h}: {e:?}"))?;
    }
    Ok(desc)
}

fn default_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// Refuses outputs that could not be written before spending time rendering.
fn check_output(path: &Path, extension: &str, option: &str) -> Result<(), String> {
    let ok = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case(extension));
    if !ok {
        return Err(format!(
            "{option} {}: the file name must end in .{extension}",
            path.display()
        ));
    }
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    if !dir.is_dir() {
        return Err(format!(
            "{option} {}: directory {} does not exist",
            path.display(),
            dir.display()
        ));
    }
    Ok(())
}

/// A progress bar on a terminal, nothing otherwise; positions are per mille.
fn progress_bar() -> indicatif::ProgressBar {
    if !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(1000);
    let style = indicatif::ProgressStyle::with_template(
        "{elapsed_precise} [{wide_bar}] {percent:>3}% eta {eta}",
    )
    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar());
    bar.set_style(style);
    bar
}

fn render(args: RenderArgs) -> Result<ExitCode, String> {
    check_output(&args.output, "exr", "-o")?;
    if let Some(png) = &args.png {
        check_output(png, "png", "--png")?;
    }
    let metropolis = args.method != Method::Pt;
    if metropolis && args.spp.is_some() {
        return Err(
            "--spp is for --method pt; the Metropolis methods take --mutations-per-pixel".into(),
        );
    }
    if !metropolis {
        for (given, option) in [
            (args.mutations_per_pixel.is_some(), "--mutations-per-pixel"),
            (args.chains.is_some(), "--chains"),
            (args.bootstrap.is_some(), "--bootstrap"),
            (args.max_angle.is_some(), "--max-angle"),
            (
                args.large_step_probability.is_some(),
                "--large-step-probability",
            ),
            (args.stats_json.is_some(), "--stats-json"),
            (args.levels != Levels::Auto, "--levels"),
        ] {
            if given {
                return Err(format!(
                    "{option} is for the Metropolis methods (--method remlt, mlt or pssmlt), not --method pt"
                ));
            }
        }
    }
    let desc = with_resolution(load(args.scene.as_deref(), "paper")?, args.resolution)?;
    let scene = BvhScene::build(&desc);
    let threads = args.threads.map_or_else(default_threads, |t| t as usize);
    let (w, h) = (desc.camera.width(), desc.camera.height());
    let budget_text = match (args.time, args.spp.or(args.mutations_per_pixel)) {
        (Some(t), _) => format!("{t:.1} s"),
        (None, Some(n)) if metropolis => format!("{n} mutations per pixel"),
        (None, Some(n)) => format!("{n} samples per pixel"),
        (None, None) if metropolis => "64 mutations per pixel".into(),
        (None, None) => "64 samples per pixel".into(),
    };
    eprintln!(
        "rendering {} at {w}x{h}: method {}, {budget_text}, {threads} threads, seed {}, max length {}",
        args.scene
            .as_deref()
            .unwrap_or("the built-in paper's scene"),
        args.method.name(),
        args.seed,
        args.max_length,
    );
    install_interrupt_handler();
    let bar = progress_bar();
    let progress = |f: f64| bar.set_position((f * 1000.0) as u64);
    let write_checkpoint = |image: &Image| {
        if let Err(e) = write_outputs(image, &args) {
            eprintln!("warning: checkpoint not written: {e}");
        }
    };
    let checkpoint = args.checkpoint.map(|t| Checkpoint {
        interval: Duration::from_secs_f64(t),
        write: &write_checkpoint,
    });
    let outcome = match args.method {
        Method::Pt => render_pt(&scene, &args, threads, &progress, checkpoint)?,
        Method::Remlt => render_remlt_method(&scene, &desc, &args, threads, &progress, checkpoint)?,
        Method::Mlt => render_mlt_method(&scene, &desc, &args, threads, &progress, checkpoint)?,
        Method::Pssmlt => render_pssmlt_method(&scene, &args, threads, &progress, checkpoint)?,
    };
    bar.finish_and_clear();
    write_outputs(&outcome.image, &args)?;
    eprint!("{}", outcome.summary);
    if let (Some(path), Some(json)) = (&args.stats_json, &outcome.json) {
        std::fs::write(path, json).map_err(|e| format!("--stats-json {}: {e}", path.display()))?;
    }
    eprintln!(
        "wrote {}{}",
        args.output.display(),
        args.png
            .as_ref()
            .map_or(String::new(), |p| format!(" and {}", p.display()))
    );
    if outcome.interrupted {
        return Ok(ExitCode::from(130));
    }
    Ok(ExitCode::SUCCESS)
}

/// A finished render: the image, the summary to print and, for the
/// Metropolis methods, the statistics as JSON.
struct Outcome {
    image: Image,
    summary: String,
    json: Option<String>,
    interrupted: bool,
}

fn time_budget(args: &RenderArgs) -> Option<Duration> {
    args.time.map(Duration::from_secs_f64)
}

fn render_pt(
    scene: &BvhScene,
    args: &RenderArgs,
    threads: usize,
    progress: &(dyn Fn(f64) + Sync),
    checkpoint: Option<Checkpoint<'_>>,
) -> Result<Outcome, String> {
    let budget = match time_budget(args) {
        Some(t) => Budget::Time(t),
        None => Budget::SamplesPerPixel(args.spp.unwrap_or(64)),
    };
    let settings = RenderSettings {
        budget,
        threads,
        seed: args.seed,
        first_pass: 0,
        tracer: PathTracer::with_max_segments(args.max_length),
    };
    let (film, stats) = render_path_traced(scene, &settings, &STOP, progress, checkpoint);
    let pixels = film.width() as u64 * film.height() as u64;
    let mut summary = format!(
        "done in {:.2} s: {} paths ({:.1} per pixel, min {}), {:.0} paths/s ({:.0} per thread)\n",
        stats.elapsed.as_secs_f64(),
        stats.paths,
        stats.paths as f64 / pixels as f64,
        film.min_samples(),
        stats.paths_per_second(),
        stats.paths_per_second() / stats.threads as f64,
    );
    if stats.dropped_non_finite > 0 {
        summary += &format!(
            "warning: {} NaN or infinite contributions were dropped\n",
            stats.dropped_non_finite
        );
    }
    if stats.interrupted && film.min_samples() == 0 {
        summary += "note: the render was interrupted before every pixel had a sample; those pixels are black\n";
    }
    Ok(Outcome {
        image: film.resolve(),
        summary,
        json: None,
        interrupted: stats.interrupted,
    })
}

fn metropolis_settings(args: &RenderArgs, threads: usize) -> MetropolisSettings {
    MetropolisSettings {
        budget: match time_budget(args) {
            Some(t) => MetropolisBudget::Time(t),
            None => MetropolisBudget::MutationsPerPixel(args.mutations_per_pixel.unwrap_or(64)),
        },
        threads,
        seed: args.seed,
        chains: args.chains.map_or((4 * threads).max(64), |c| c as usize),
        bootstrap: args.bootstrap,
    }
}

/// Chain capacity and the user's --max-length, or why they do not fit.
fn metropolis_config(desc: &SceneDescription, args: &RenderArgs) -> Result<MltConfig, String> {
    let mut config = MltConfig::for_scene(desc.max_glossiness());
    config.max_segments = args.max_length as usize;
    if config.max_segments > DEFAULT_MAX_SEGMENTS {
        return Err(format!(
            "--max-length {} is longer than the path capacity of the Metropolis methods ({DEFAULT_MAX_SEGMENTS} segments)",
            args.max_length
        ));
    }
    if let Some(a) = args.max_angle {
        config.max_angle = a;
    }
    if let Some(p) = args.large_step_probability {
        config.large_step_probability = p;
    }
    Ok(config)
}

fn report_base(
    method: &'static str,
    settings: &MetropolisSettings,
    elapsed: Duration,
    mutations: u64,
    normalization: NormalizationEstimate,
    bootstrap: &BootstrapReport,
) -> RenderReport {
    RenderReport {
        method,
        elapsed,
        mutations,
        threads: settings.threads,
        chains: settings.chains,
        normalization,
        bootstrap: bootstrap.normalization,
        levels: Vec::new(),
        swaps: Vec::new(),
        round_trips: None,
    }
}

fn metropolis_outcome(report: RenderReport, image: Image, interrupted: bool) -> Outcome {
    Outcome {
        image,
        summary: report.summary(),
        json: Some(report.json()),
        interrupted,
    }
}

fn render_mlt_method(
    scene: &BvhScene,
    desc: &SceneDescription,
    args: &RenderArgs,
    threads: usize,
    progress: &(dyn Fn(f64) + Sync),
    checkpoint: Option<Checkpoint<'_>>,
) -> Result<Outcome, String> {
    let config = metropolis_config(desc, args)?;
    let settings = metropolis_settings(args, threads);
    let (r, boot) =
        render_metropolis::<_, MltChain>(scene, &config, &settings, &STOP, progress, checkpoint)?;
    let mut report = report_base(
        "mlt",
        &settings,
        r.elapsed,
        r.mutations,
        r.normalization,
        &boot,
    );
    report.levels.push(LevelReport {
        glossiness: desc.max_glossiness(),
        glossiness_scale: 1.0,
        max_angle: Some(config.max_angle),
        proposals: vec![
            ("large step", r.stats.large_step),
            ("perturbation", r.stats.perturbation),
        ],
    });
    Ok(metropolis_outcome(report, r.image, r.interrupted))
}

fn render_remlt_method(
    scene: &BvhScene,
    desc: &SceneDescription,
    args: &RenderArgs,
    threads: usize,
    progress: &(dyn Fn(f64) + Sync),
    checkpoint: Option<Checkpoint<'_>>,
) -> Result<Outcome, String> {
    let base = metropolis_config(desc, args)?;
    let ladder: Ladder = match args.levels {
        Levels::Auto => Ladder::paper(desc.max_glossiness()),
        Levels::Count(n) => Ladder::with_levels(desc.max_glossiness(), n),
    };
    // --max-angle sets level 0's; the others keep their ratio to it.
    let configs = EnsembleConfig::new(ladder.level_configs(&base, args.max_angle));
    let settings = metropolis_settings(args, threads);
    let (r, boot) =
        render_metropolis::<_, Ensemble>(scene, &configs, &settings, &STOP, progress, checkpoint)?;
    let mut report = report_base(
        "remlt",
        &settings,
        r.elapsed,
        r.mutations,
        r.normalization,
        &boot,
    );
    for (k, c) in configs.levels.iter().enumerate() {
        report.levels.push(LevelReport {
            glossiness: ladder.max_glossiness.map(|_| ladder.glossiness[k]),
            glossiness_scale: c.relaxation.glossiness_scale(),
            max_angle: Some(c.max_angle),
            proposals: vec![
                ("large step", r.stats.levels[k].large_step),
                ("perturbation", r.stats.levels[k].perturbation),
            ],
        });
    }
    report.swaps = r.stats.swaps[..configs.levels.len().saturating_sub(1)].to_vec();
    report.round_trips = Some(r.stats.round_trips);
    Ok(metropolis_outcome(report, r.image, r.interrupted))
}

fn render_pssmlt_method(
    scene: &BvhScene,
    args: &RenderArgs,
    threads: usize,
    progress: &(dyn Fn(f64) + Sync),
    checkpoint: Option<Checkpoint<'_>>,
) -> Result<Outcome, String> {
    let mut config = PssmltConfig {
        tracer: PathTracer::with_max_segments(args.max_length),
        ..PssmltConfig::default()
    };
    if let Some(p) = args.large_step_probability {
        config.large_step_probability = p;
    }
    let settings = metropolis_settings(args, threads);
    let (r, boot) = render_metropolis::<_, PssmltChain>(
        scene, &config, &settings, &STOP, progress, checkpoint,
    )?;
    let mut report = report_base(
        "pssmlt",
        &settings,
        r.elapsed,
        r.mutations,
        r.normalization,
        &boot,
    );
    report.levels.push(LevelReport {
        glossiness: None,
        glossiness_scale: 1.0,
        max_angle: None,
        proposals: vec![("large step", r.stats.large), ("small step", r.stats.small)],
    });
    let mut outcome = metropolis_outcome(report, r.image, r.interrupted);
    if r.stats.dropped_non_finite > 0 {
        outcome.summary += &format!(
            "warning: {} NaN or infinite contributions were dropped\n",
            r.stats.dropped_non_finite
        );
    }
    Ok(outcome)
}

fn write_outputs(image: &Image, args: &RenderArgs) -> Result<(), String> {
    image_io::write_exr(&args.output, image).map_err(|e| e.to_string())?;
    if let Some(png) = &args.png {
        image_io::write_png(png, image, args.exposure).map_err(|e| e.to_string())?;
    }
    Ok(())
}

fn compare_images(args: CompareArgs) -> Result<ExitCode, String> {
    let mut r = image_io::read_image(&args.reference).map_err(|e| e.to_string())?;
    let mut t = image_io::read_image(&args.test).map_err(|e| e.to_string())?;
    if let Some(c) = args.crop {
        let cut = |image: &Image, path: &Path| {
            image.crop(c.x, c.y, c.width, c.height).ok_or_else(|| {
                format!(
                    "--crop {},{},{},{} does not fit in {} ({}x{})",
                    c.x,
                    c.y,
                    c.width,
                    c.height,
                    path.display(),
                    image.width,
                    image.height
                )
            })
        };
        r = cut(&r, &args.reference)?;
        t = cut(&t, &args.test)?;
    }
    let c = compare::compare(&r, &t).map_err(|e| {
        format!(
            "{} vs {}: {e}",
            args.reference.display(),
            args.test.display()
        )
    })?;
    print!("{c}");
    if let Some(png) = &args.png {
        check_output(png, "png", "--png")?;
        image_io::write_png(png, &t, args.exposure).map_err(|e| e.to_string())?;
    }
    Ok(ExitCode::SUCCESS)
}

fn bench(args: BenchArgs) -> Result<ExitCode, String> {
    let desc = load(args.scene.as_deref(), "cornell-sphere")?;
    let desc = with_resolution(desc, Some(args.resolution))?;
    let scene = BvhScene::build(&desc);
    let mut threads = args.threads.iter().map(|&t| t as usize).collect::<Vec<_>>();
    if threads.is_empty() {
        threads.push(1);
        if default_threads() > 1 {
            threads.push(default_threads());
        }
    }
    println!(
        "path tracing {} at {}x{}, max length {}, {:.0} s per row",
        args.scene.as_deref().unwrap_or("built-in cornell-sphere"),
        args.resolution.0,
        args.resolution.1,
        args.max_length,
        args.seconds
    );
    println!(
        "{:>8} {:>12} {:>14} {:>18}",
        "threads", "paths", "paths/s", "paths/s/thread"
    );
    install_interrupt_handler();
    for t in threads {
        let settings = RenderSettings {
            budget: Budget::Time(Duration::from_secs_f64(args.seconds)),
            threads: t,
            seed: 1,
            first_pass: 0,
            tracer: PathTracer::with_max_segments(args.max_length),
        };
        let (_, stats) = render_path_traced(&scene, &settings, &STOP, &|_| {}, None);
        println!(
            "{:>8} {:>12} {:>14.0} {:>18.0}",
            t,
            stats.paths,
            stats.paths_per_second(),
            stats.paths_per_second() / t as f64
        );
        if stats.interrupted {
            break;
        }
    }
    Ok(ExitCode::SUCCESS)
}

fn reference(args: ReferenceArgs) -> Result<ExitCode, String> {
    check_output(&args.output, "exr", "-o")?;
    let desc = load(Some(&args.scene), "paper")?;
    let desc = with_resolution(desc, Some(args.resolution))?;
    let scene = BvhScene::build(&desc);
    let threads = args.threads.map_or_else(default_threads, |t| t as usize);
    install_interrupt_handler();
    let bar = progress_bar();
    let info = tempera::reference::render_reference(
        &scene,
        &args.scene,
        &args.output,
        Budget::Time(Duration::from_secs_f64(args.time)),
        threads,
        args.seed,
        args.max_length,
        &STOP,
        &|f| bar.set_position((f * 1000.0) as u64),
    )?;
    bar.finish_and_clear();
    eprintln!(
        "{}: {:.0} samples per pixel (min {}), {:.0} s in all, estimated relMSE {:.3e}",
        args.output.display(),
        info.mean_samples_per_pixel,
        info.min_samples_per_pixel,
        info.seconds,
        info.estimated_rel_mse
    );
    Ok(ExitCode::SUCCESS)
}

fn convergence(args: ConvergenceArgs) -> Result<ExitCode, String> {
    let threads = args.threads.map_or_else(default_threads, |t| t as usize);
    let mut budgets = args.budgets.clone();
    budgets.sort_by(f64::total_cmp);
    budgets.dedup();
    let settings = if args.quick {
        tempera::convergence::BenchSettings {
            scenes: args.scenes.clone(),
            methods: args.methods.clone(),
            budgets: vec![0.3, 0.6],
            seeds: 1,
            resolution: (24, 24),
            threads,
            reference_dir: args.references.join("quick"),
            reference_seconds: 1.0,
            reference_max_seconds: 2.0,
            out_dir: args.out.clone(),
            require_converged_reference: false,
        }
    } else {
        tempera::convergence::BenchSettings {
            scenes: args.scenes.clone(),
            methods: args.methods.clone(),
            budgets,
            seeds: args.seeds,
            resolution: args.resolution,
            threads,
            reference_dir: args.references.clone(),
            reference_seconds: args.reference_time,
            reference_max_seconds: args.reference_max_time,
            out_dir: args.out.clone(),
            require_converged_reference: true,
        }
    };
    install_interrupt_handler();
    let runs = tempera::convergence::run_bench(&settings, &STOP, &|line| eprintln!("{line}"))?;
    let table = std::fs::read_to_string(settings.out_dir.join("table.md")).unwrap_or_default();
    print!("{table}");
    eprintln!(
        "{} runs; outputs in {}",
        runs.len(),
        settings.out_dir.display()
    );
    Ok(ExitCode::SUCCESS)
}
