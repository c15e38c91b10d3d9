//! The `tempera` command: render, compare, bench, reference, convergence.
//! Arguments become settings in [`cli`]; this file loads scenes, wires
//! Ctrl-C, progress and checkpoints to the library, and prints.

mod cli;

use clap::Parser;
use cli::{
    BenchArgs, Cli, Command, CompareArgs, ConvergenceArgs, MergeArgs, ReferenceArgs, RenderArgs,
    ScalingArgs,
};
use std::io::IsTerminal;
use std::path::Path;
use std::process::ExitCode;
use std::sync::OnceLock;
use std::sync::atomic::{AtomicBool, AtomicU32, AtomicU64, Ordering};
use std::time::{Duration, Instant};
use tempera::accel::BvhScene;
use tempera::bench::{convergence, reference, scaling, throughput};
use tempera::image::{Image, compare, io};
use tempera::render::part::{self, Part};
use tempera::render::{Checkpoint, Controls, methods, render};
use tempera::scene::{self, SceneDescription};
use tempera::{Error, Result};

static STOP: AtomicBool = AtomicBool::new(false);
static INTERRUPTS: AtomicU32 = AtomicU32::new(0);
/// Milliseconds since `EPOCH` of the first interrupt.
static FIRST_INTERRUPT_MS: AtomicU64 = AtomicU64::new(0);
/// Set while the outputs are being written: no signal abandons them then.
static WRITING: AtomicBool = AtomicBool::new(false);
static EPOCH: OnceLock<Instant> = OnceLock::new();

/// Exit status of a render that was interrupted (Ctrl-C, SIGTERM, SIGHUP)
/// and wrote what it had rendered.
const EXIT_INTERRUPTED: u8 = 130;
/// Exit status of a render aborted by a second interrupt: nothing written.
const EXIT_ABORTED: u8 = 131;
/// A second interrupt this soon after the first is the same request again
/// (`timeout -s INT` signals the child and then its process group), not a
/// person insisting.
const SECOND_INTERRUPT_GRACE: Duration = Duration::from_secs(1);

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Render(args) => render_scene(args),
        Command::Compare(args) => compare_images(args),
        Command::Bench(args) => bench(args),
        Command::Reference(args) => render_reference(args),
        Command::Convergence(args) => run_convergence(args),
        Command::Merge(args) => merge_parts(args),
        Command::Scaling(args) => run_scaling(args),
    };
    match result {
        Ok(code) => code,
        // A reader that went away (`tempera bench | head`) wants no more:
        // stop quietly, as command-line tools do.
        Err(Error::Io { error, .. }) if error.kind() == std::io::ErrorKind::BrokenPipe => {
            ExitCode::SUCCESS
        }
        Err(error) => {
            eprintln!("error: {error}");
            ExitCode::from(if error.is_usage() { 2 } else { 1 })
        }
    }
}

/// Results go to standard output through this, not `print!`, which panics
/// when the output is a closed pipe or a full disk.
fn out(text: std::fmt::Arguments<'_>) -> Result<()> {
    use std::io::Write;
    let mut stdout = std::io::stdout().lock();
    stdout
        .write_fmt(text)
        .and_then(|()| stdout.flush())
        .map_err(|error| Error::Io {
            option: None,
            path: "standard output".into(),
            error,
        })
}

fn install_interrupt_handler() {
    let epoch = *EPOCH.get_or_init(Instant::now);
    // First Ctrl-C, SIGTERM (what Slurm, Kubernetes and systemd send before
    // killing a job) or SIGHUP: finish the work in flight and write the
    // image so far. A second one, a moment later and before the writing
    // has begun: the user means it.
    let _ = ctrlc::set_handler(move || {
        let now = epoch.elapsed().as_millis() as u64;
        if INTERRUPTS.fetch_add(1, Ordering::SeqCst) == 0 {
            FIRST_INTERRUPT_MS.store(now, Ordering::SeqCst);
            STOP.store(true, Ordering::SeqCst);
            eprintln!("\ninterrupted: writing what was rendered so far (interrupt again to abort)");
            return;
        }
        let since_first = now.saturating_sub(FIRST_INTERRUPT_MS.load(Ordering::SeqCst));
        if WRITING.load(Ordering::SeqCst)
            || Duration::from_millis(since_first) < SECOND_INTERRUPT_GRACE
        {
            return;
        }
        eprintln!("\naborted: nothing written");
        std::process::exit(EXIT_ABORTED.into());
    });
}

/// Runs `write` with interrupts held off, so that an output is never left
/// half written by an impatient second signal.
fn without_interrupts<T>(write: impl FnOnce() -> T) -> T {
    WRITING.store(true, Ordering::SeqCst);
    let result = write();
    WRITING.store(false, Ordering::SeqCst);
    result
}

/// A scene file or built-in name from the command line (`None`: `default`)
/// at `resolution` (`None`: the scene's).
fn load(
    arg: Option<&str>,
    default: &str,
    resolution: Option<(u32, u32)>,
) -> Result<SceneDescription> {
    // Only a scene the user named may be a file: the default is always the
    // built-in one, whatever the working directory holds.
    let mut desc = match arg {
        Some(arg) => scene::load::load_scene(arg)?,
        None => scene::load::builtin_scene(default).expect("the default scene is built in")?,
    };
    // Each is `FILE:LINE:COL: warning: …` already.
    for w in &desc.warnings {
        eprintln!("{w}");
    }
    if let Some((w, h)) = resolution {
        desc.camera = desc
            .camera
            .with_resolution(w, h)
            .map_err(|error| Error::Resolution {
                context: format!("--resolution {w}x{h}"),
                error,
            })?;
    }
    Ok(desc)
}

/// A progress bar on a terminal, nothing otherwise; positions are per mille.
fn progress_bar() -> indicatif::ProgressBar {
    if !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(1000);
    let style = indicatif::ProgressStyle::with_template(
        "{msg:9} {elapsed_precise} [{wide_bar}] {percent:>3}% eta {eta}",
    )
    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar());
    bar.set_style(style);
    bar
}

fn render_scene(mut args: RenderArgs) -> Result<ExitCode> {
    let output = args.output();
    args.output = Some(output.clone());
    let extension = if args.shard.is_some() { "part" } else { "exr" };
    cli::check_output(&output, extension, "-o")?;
    if let Some(png) = &args.png {
        cli::check_output(png, "png", "--png")?;
    }
    let settings = args.settings()?;
    methods::check_shard(&settings)?;
    cli::check_writable(&args.outputs())?;
    let desc = load(args.scene.as_deref(), "paper", args.resolution)?;
    let scene = BvhScene::build(&desc);
    let metropolis = settings.method.is_metropolis();
    let budget_text = match (args.time, args.spp.or(args.mutations_per_pixel)) {
        (Some(t), _) => format!("{t:.1} s"),
        (None, n) if metropolis => format!(
            "{} per pixel",
            tempera::render::report::count(n.unwrap_or(64).into(), "mutation")
        ),
        (None, n) => format!(
            "{} per pixel",
            tempera::render::report::count(n.unwrap_or(64).into(), "sample")
        ),
    };
    let shard_text = settings.shard.map_or(String::new(), |s| {
        let lanes = methods::render_lanes(&settings);
        let mine = s.lanes(lanes);
        format!(
            ", shard {s} (lanes {}..{} of {lanes})",
            mine.start, mine.end
        )
    });
    // Said because it is a default the paper does not have (docs/method.md §12).
    let light_tracing = settings.metropolis.light_tracing_share(settings.method);
    let light_text = if light_tracing > 0.0 {
        format!(", light tracing {light_tracing}")
    } else {
        String::new()
    };
    let bidirectional = settings.metropolis.bidirectional_share(settings.method);
    let light_text = if bidirectional > 0.0 {
        format!("{light_text}, connections {bidirectional}")
    } else {
        light_text
    };
    let light_text = match settings.metropolis.path_moves_share(settings.method) {
        p if p > 0.0 => format!("{light_text}, path moves {p}"),
        _ => light_text,
    };
    let light_text = match settings.metropolis.reconnection_share(settings.method) {
        r if r > 0.0 => format!("{light_text}, reconnection {r}"),
        _ => light_text,
    };
    let light_text = match settings.metropolis.caustic {
        c if c > 0.0 => format!("{light_text}, caustic perturbations {c}"),
        _ => light_text,
    };
    // Which samples make the picture, when not the chain's alone.
    let light_text = match settings.metropolis.estimator(settings.method) {
        tempera::render::Estimator::Level0 => light_text,
        tempera::render::Estimator::Combined
            if settings.metropolis.independent == tempera::render::Independent::NextEvent =>
        {
            format!("{light_text}, next-event walks combined with the chain")
        }
        tempera::render::Estimator::Combined
            if settings.metropolis.splats_bootstrap(settings.method) =>
        {
            format!("{light_text}, large steps and the bootstrap's paths combined with the chain")
        }
        tempera::render::Estimator::Combined if settings.method.is_metropolis() => {
            format!("{light_text}, large steps combined with the chain")
        }
        tempera::render::Estimator::Combined => light_text,
        tempera::render::Estimator::Mixture => format!("{light_text}, mixture estimator"),
        tempera::render::Estimator::MixtureCombined => {
            format!("{light_text}, mixture estimator with every level's large steps")
        }
    };
    let chain_weight = settings.metropolis.chain_weight(settings.method);
    let light_text = if chain_weight == 1.0 {
        light_text
    } else {
        format!("{light_text}, chain weight {chain_weight}")
    };
    // Only the Metropolis methods take or default one (pt refuses it).
    let light_text = match settings.metropolis.large_step_probability(settings.method) {
        Some(p) => format!("{light_text}, large-step probability {p}"),
        None => light_text,
    };
    eprintln!(
        "rendering {} at {}x{}: method {}, {budget_text}, {}, seed {}, max length {}{light_text}{shard_text}",
        args.scene
            .as_deref()
            .unwrap_or("the built-in paper's scene"),
        desc.camera.width(),
        desc.camera.height(),
        settings.method.name(),
        tempera::render::report::count(settings.threads as u64, "thread"),
        settings.seed,
        settings.max_length,
    );
    install_interrupt_handler();
    let bar = progress_bar();
    let progress = |f: f64| {
        bar.set_message("rendering");
        bar.set_position((f * 1000.0) as u64)
    };
    let bootstrap_progress = |f: f64| {
        bar.set_message("bootstrap");
        bar.set_position((f * 1000.0) as u64)
    };
    let write_checkpoint = |image: &Image| {
        if let Err(e) = without_interrupts(|| write_outputs(image, &args)) {
            eprintln!("warning: checkpoint not written: {e}");
        }
    };
    let controls = Controls {
        stop: &STOP,
        progress: &progress,
        bootstrap_progress: &bootstrap_progress,
        checkpoint: args.checkpoint.map(|t| Checkpoint {
            interval: Duration::from_secs_f64(t),
            write: &write_checkpoint,
        }),
    };
    let rendered = render(&scene, desc.max_glossiness(), &settings, controls)?;
    bar.finish_and_clear();
    let part = match (settings.shard, &rendered.lanes) {
        (Some(shard), Some(lanes)) => {
            let header = part::render_header(
                args.scene.as_deref().unwrap_or("paper"),
                desc.content_hash(),
                (desc.camera.width(), desc.camera.height()),
                shard,
                part::render_options(&settings),
                &rendered.report,
                rendered.interrupted,
            );
            Some(Part::of_render(header, lanes))
        }
        _ => None,
    };
    if let Some(w) = rendered.report.warning() {
        eprintln!("warning: {w}");
    }
    without_interrupts(|| {
        match &part {
            Some(part) => part.write(&output)?,
            None => write_outputs(&rendered.image, &args)?,
        }
        write_stats_json(args.stats_json.as_deref(), &rendered.report)
    })?;
    if let Some(shard) = settings.shard {
        eprintln!(
            "wrote shard {shard}'s part {}{}",
            output.display(),
            if rendered.interrupted {
                " (interrupted: it holds what was rendered; re-run the shard to replace it)"
            } else {
                ""
            }
        );
        // The statistics are the command's result (see below).
        let printed = out(format_args!("{}", rendered.report.summary()));
        if rendered.interrupted {
            return Ok(ExitCode::from(EXIT_INTERRUPTED));
        }
        printed?;
        return Ok(ExitCode::SUCCESS);
    }
    eprintln!(
        "wrote {}{}",
        output.display(),
        args.png
            .as_ref()
            .map_or(String::new(), |p| format!(" and {}", p.display()))
    );
    // The statistics are the command's result, like `compare`'s table; the
    // lines around them are diagnostics.
    let printed = out(format_args!("{}", rendered.report.summary()));
    if rendered.interrupted {
        return Ok(ExitCode::from(EXIT_INTERRUPTED));
    }
    printed?;
    Ok(ExitCode::SUCCESS)
}

/// `--stats-json`: the report's JSON (Metropolis methods; nothing for the
/// path tracer, whose report has none).
fn write_stats_json(
    path: Option<&std::path::Path>,
    report: &tempera::render::Report,
) -> Result<()> {
    if let (Some(path), Some(json)) = (path, report.json()) {
        std::fs::write(path, json).map_err(|error| Error::Io {
            option: Some("--stats-json"),
            path: path.to_path_buf(),
            error,
        })?;
    }
    Ok(())
}

fn write_outputs(image: &Image, args: &RenderArgs) -> Result<()> {
    io::write_exr(&args.output(), image)?;
    if let Some(png) = &args.png {
        io::write_png(png, image, args.exposure)?;
    }
    Ok(())
}

fn compare_images(args: CompareArgs) -> Result<ExitCode> {
    let mut r = io::read_image(&args.reference)?;
    let mut t = io::read_image(&args.test)?;
    if let Some(c) = args.crop {
        let cut = |image: &Image, path: &Path| {
            image
                .crop(c.x, c.y, c.width, c.height)
                .ok_or_else(|| Error::CropOutside {
                    crop: [c.x, c.y, c.width, c.height],
                    path: path.to_path_buf(),
                    size: (image.width, image.height),
                })
        };
        r = cut(&r, &args.reference)?;
        t = cut(&t, &args.test)?;
    }
    let c = compare::compare(&r, &t).map_err(|e| {
        e.context(format_args!(
            "{} vs {}",
            args.reference.display(),
            args.test.display()
        ))
    })?;
    out(format_args!("{c}"))?;
    if let Some(n) = args.worst {
        let worst = compare::worst_pixels(&r, &t, n as usize)?;
        let held: f64 = worst.iter().map(|p| p.share).sum();
        out(format_args!(
            "the {} worst pixels hold {:.1}% of the relMSE\n{:>6} {:>6} {:>12} {:>8} {:>10}\n",
            worst.len(),
            100.0 * held,
            "x",
            "y",
            "relMSE",
            "share",
            "test/ref"
        ))?;
        for p in worst {
            out(format_args!(
                "{:>6} {:>6} {:>12.4e} {:>7.2}% {:>10.3}\n",
                p.x,
                p.y,
                p.rel_mse,
                100.0 * p.share,
                p.ratio
            ))?;
        }
    }
    if let Some(png) = &args.png {
        cli::check_output(png, "png", "--png")?;
        io::write_png(png, &t, args.exposure)?;
    }
    Ok(ExitCode::SUCCESS)
}

fn bench(args: BenchArgs) -> Result<ExitCode> {
    let desc = load(
        args.scene.as_deref(),
        "cornell-sphere",
        Some(args.resolution),
    )?;
    let scene = BvhScene::build(&desc);
    out(format_args!(
        "path tracing {} at {}x{}, max length {}, {:.0} s per row\n{:>8} {:>12} {:>14} {:>18}\n",
        args.scene.as_deref().unwrap_or("built-in cornell-sphere"),
        args.resolution.0,
        args.resolution.1,
        args.max_length,
        args.seconds,
        "threads",
        "paths",
        "paths/s",
        "paths/s/thread"
    ))?;
    install_interrupt_handler();
    let mut written = Ok(());
    throughput::measure(
        &scene,
        &args.thread_counts(),
        args.seconds,
        args.max_length,
        &STOP,
        &mut |row| {
            if written.is_ok() {
                written = out(format_args!(
                    "{:>8} {:>12} {:>14.0} {:>18.0}\n",
                    row.threads,
                    row.paths,
                    row.paths_per_second,
                    row.paths_per_second / row.threads as f64
                ));
                if written.is_err() {
                    STOP.store(true, Ordering::SeqCst);
                }
            }
        },
    )?;
    written?;
    Ok(ExitCode::SUCCESS)
}

fn render_reference(args: ReferenceArgs) -> Result<ExitCode> {
    let extension = if args.shard.is_some() { "part" } else { "exr" };
    cli::check_output(&args.output, extension, "-o")?;
    let desc = load(Some(&args.scene), "paper", Some(args.resolution))?;
    let scene = BvhScene::build(&desc);
    install_interrupt_handler();
    let bar = progress_bar();
    let progress = |f: f64| bar.set_position((f * 1000.0) as u64);
    let controls = Controls {
        progress: &progress,
        ..Controls::new(&STOP)
    };
    if let Some(shard) = args.shard {
        // The part is written atomically: a second interrupt while it is
        // written leaves the old part, not a torn one.
        let info = reference::render_reference_shard(
            &scene,
            &args.scene,
            desc.content_hash(),
            &args.output,
            &args.settings(),
            shard,
            controls,
        )?;
        bar.finish_and_clear();
        eprintln!(
            "{}: reference shard {shard}, {} passes, {:.0} samples per pixel (min {}), {:.0} s in all{}",
            args.output.display(),
            info.passes,
            info.mean_samples_per_pixel,
            info.min_samples_per_pixel,
            info.seconds,
            if info.interrupted {
                " (interrupted)"
            } else {
                ""
            }
        );
        if info.interrupted {
            return Ok(ExitCode::from(EXIT_INTERRUPTED));
        }
        return Ok(ExitCode::SUCCESS);
    }
    let info = reference::render_reference(
        &scene,
        &args.scene,
        desc.content_hash(),
        &args.output,
        &args.settings(),
        controls,
    )?;
    bar.finish_and_clear();
    out(format_args!(
        "{}: {:.0} samples per pixel (min {}), {:.0} s in all, estimated relMSE {:.3e}\n",
        args.output.display(),
        info.mean_samples_per_pixel,
        info.min_samples_per_pixel,
        info.seconds,
        info.estimated_rel_mse
    ))?;
    // As `render --method pt` warns: all its samples so far carried no
    // light, so it is black, and `compare` will refuse it.
    let black = io::read_image(&args.output)
        .is_ok_and(|image| image.pixels.iter().all(|p| p.iter().all(|&c| c == 0.0)));
    if black {
        let pixels = f64::from(args.resolution.0) * f64::from(args.resolution.1);
        eprintln!(
            "warning: the path tracer found no light-carrying path in {:.0} camera paths, the \
             reference is black: either no emitter is reachable from the camera within the \
             path-length limit (--max-length), or such paths are rarer than that",
            info.mean_samples_per_pixel * pixels
        );
    }
    Ok(ExitCode::SUCCESS)
}

fn run_convergence(args: ConvergenceArgs) -> Result<ExitCode> {
    let settings = args.settings();
    install_interrupt_handler();
    if let Some(shards) = args.shards {
        if !args.run_shards {
            let commands = convergence::reference_shard_commands(&settings, shards);
            if commands.is_empty() {
                eprintln!(
                    "every reference is already in {}",
                    settings.reference_dir.display()
                );
            }
            for line in commands {
                out(format_args!("{line}\n"))?;
            }
            return Ok(ExitCode::SUCCESS);
        }
        convergence::build_references_in_shards(&settings, shards, &STOP, &|line| {
            eprintln!("{line}")
        })?;
    }
    let runs = convergence::run_bench(&settings, &STOP, &|line| eprintln!("{line}"))?;
    let table = std::fs::read_to_string(settings.out_dir.join("table.md")).unwrap_or_default();
    out(format_args!("{table}"))?;
    eprintln!(
        "{} runs; outputs in {}",
        runs.len(),
        settings.out_dir.display()
    );
    Ok(ExitCode::SUCCESS)
}

fn merge_parts(args: MergeArgs) -> Result<ExitCode> {
    cli::check_output(&args.output, "exr", "-o")?;
    if let Some(png) = &args.png {
        cli::check_output(png, "png", "--png")?;
    }
    let mut outputs = vec![("-o", args.output.as_path())];
    if let Some(png) = &args.png {
        outputs.push(("--png", png.as_path()));
    }
    if let Some(json) = &args.stats_json {
        outputs.push(("--stats-json", json.as_path()));
    }
    cli::check_writable(&outputs)?;
    let mut parts = Vec::with_capacity(args.parts.len());
    for path in &args.parts {
        parts.push((path.clone(), Part::read(path)?));
    }
    let merged = part::check_parts(&mut parts, args.allow_missing)?;
    let header = &merged.header;
    let count = header.shard.count;
    if !merged.missing.is_empty() {
        eprintln!(
            "warning: merging without shard{} {} of {count}: the image lacks {} work",
            if merged.missing.len() == 1 { "" } else { "s" },
            part::list(&merged.missing),
            if merged.missing.len() == 1 {
                "its"
            } else {
                "their"
            },
        );
    }
    if !merged.interrupted.is_empty() {
        eprintln!(
            "warning: shard{} {} {} interrupted: the image lacks the rest of {} work; re-run {} to replace {}",
            if merged.interrupted.len() == 1 {
                ""
            } else {
                "s"
            },
            part::list(&merged.interrupted),
            if merged.interrupted.len() == 1 {
                "was"
            } else {
                "were"
            },
            if merged.interrupted.len() == 1 {
                "its"
            } else {
                "their"
            },
            if merged.interrupted.len() == 1 {
                "it"
            } else {
                "them"
            },
            if merged.interrupted.len() == 1 {
                "its part"
            } else {
                "their parts"
            },
        );
    }
    if header.kind == part::PartKind::Reference {
        for option in [
            ("--png", args.png.is_some()),
            ("--stats-json", args.stats_json.is_some()),
        ] {
            if option.1 {
                return Err(Error::InvalidValue(format!(
                    "{} is for render parts; these are a reference's",
                    option.0
                )));
            }
        }
        let info = reference::merge_reference_parts(&parts, &merged, &args.output)?;
        eprintln!(
            "merged {} of {count} reference shards into {}: {:.0} samples per pixel (min {}), estimated relMSE {:.3e}",
            parts.len(),
            args.output.display(),
            info.mean_samples_per_pixel,
            info.min_samples_per_pixel,
            info.estimated_rel_mse
        );
        return Ok(ExitCode::SUCCESS);
    }
    if header
        .options
        .get("budget")
        .is_some_and(|b| b.ends_with(" s"))
    {
        eprintln!(
            "note: these shards ran for a time budget: the merged image pools what each did in that time, not a single run's work"
        );
    }
    let (image, report) = part::merge_render(&parts)?;
    let mut attributes = Vec::new();
    if !merged.missing.is_empty() {
        attributes.push((
            "tempera:missing-shards",
            format!("{} of {count}", part::list(&merged.missing)),
        ));
    }
    if !merged.interrupted.is_empty() {
        attributes.push((
            "tempera:interrupted-shards",
            format!("{} of {count}", part::list(&merged.interrupted)),
        ));
    }
    without_interrupts(|| {
        // A complete merge writes the file the single run writes, byte for
        // byte; an incomplete one says what it lacks in its header.
        if attributes.is_empty() {
            io::write_exr(&args.output, &image)?;
        } else {
            io::write_exr_with_attributes(&args.output, &image, &attributes)?;
        }
        if let Some(png) = &args.png {
            io::write_png(png, &image, args.exposure)?;
        }
        write_stats_json(args.stats_json.as_deref(), &report)
    })?;
    eprintln!(
        "merged {} of {count} shards of {} ({}x{}, {}); the slowest shard took {:.2} s",
        parts.len(),
        header.scene,
        header.width,
        header.height,
        header
            .options
            .iter()
            .map(|(k, v)| format!("{k} {v}"))
            .collect::<Vec<_>>()
            .join(", "),
        report.elapsed().as_secs_f64()
    );
    eprint!("{}", report.summary());
    eprintln!(
        "wrote {}{}",
        args.output.display(),
        args.png
            .as_ref()
            .map_or(String::new(), |p| format!(" and {}", p.display()))
    );
    Ok(ExitCode::SUCCESS)
}

fn run_scaling(args: ScalingArgs) -> Result<ExitCode> {
    let threads = cli::threads(args.threads);
    install_interrupt_handler();
    if let Some(scene) = &args.measure {
        let (m, bvh) = scaling::measure(scene)?;
        out(format_args!(
            "measured {} {} {} {}\n",
            m.triangles, m.load_seconds, m.build_seconds, m.peak_bytes
        ))?;
        if args.seconds > 0.0 {
            let mut rows = Vec::new();
            throughput::measure(&bvh, &[threads], args.seconds, 16, &STOP, &mut |row| {
                rows.push(row)
            })?;
            for row in rows {
                out(format_args!(
                    "throughput {} {} {}\n",
                    row.threads, row.paths, row.paths_per_second
                ))?;
            }
        }
        return Ok(ExitCode::SUCCESS);
    }

    let (dir, temporary) = match &args.dir {
        Some(dir) => (dir.clone(), false),
        None => (
            std::env::temp_dir().join(format!("tempera-scaling-{}", std::process::id())),
            true,
        ),
    };
    std::fs::create_dir_all(&dir).map_err(Error::io(&dir))?;
    let result = scaling_table(&args, &dir, temporary, threads);
    if temporary {
        let _ = std::fs::remove_dir_all(&dir);
    }
    result
}

/// The table of `tempera scaling`, each size measured by a child process
/// (`--measure`) so that each peak memory is that size's alone.
fn scaling_table(
    args: &ScalingArgs,
    dir: &Path,
    temporary: bool,
    threads: usize,
) -> Result<ExitCode> {
    let largest = args.triangles.iter().copied().max().unwrap_or(0);
    out(format_args!(
        "a displaced sphere in the Cornell box (12 more triangles), each size in a process of its own\n\
         {:>10} {:>8} {:>8} {:>8} {:>13} {:>9}\n",
        "triangles", "OBJ MB", "load s", "build s", "load+build s", "peak MB"
    ))?;
    let mut throughput_line = None;
    for &wanted in &args.triangles {
        if STOP.load(Ordering::SeqCst) {
            break;
        }
        eprintln!(
            "generating a mesh of about {wanted} triangles in {}",
            dir.display()
        );
        let (scene, count) = scaling::write_scene(dir, wanted as usize)?;
        let obj = dir.join(format!("mesh-{count}.obj"));
        let obj_bytes = std::fs::metadata(&obj).map_err(Error::io(&obj))?.len();
        let seconds = if wanted == largest { args.seconds } else { 0.0 };
        let exe = std::env::current_exe().map_err(Error::io("the tempera executable"))?;
        let child = std::process::Command::new(&exe)
            .arg("scaling")
            .arg("--measure")
            .arg(&scene)
            .args(["--seconds", &seconds.to_string()])
            .args(["--threads", &threads.to_string()])
            .stderr(std::process::Stdio::inherit())
            .output()
            .map_err(Error::io(&exe))?;
        if temporary {
            let _ = std::fs::remove_file(&obj);
        }
        let text = String::from_utf8_lossy(&child.stdout);
        let fields = |tag: &str| -> Option<Vec<f64>> {
            let line = text.lines().find(|l| l.starts_with(tag))?;
            line.split_whitespace()
                .skip(1)
                .map(|x| x.parse().ok())
                .collect()
        };
        let Some(&[triangles, load, build, peak]) = fields("measured ").as_deref() else {
            return Err(Error::io(&scene)(std::io::Error::other(format!(
                "the measuring process failed ({})",
                child.status
            ))));
        };
        out(format_args!(
            "{:>10} {:>8.1} {:>8.3} {:>8.3} {:>13.3} {:>9.0}\n",
            triangles,
            obj_bytes as f64 / 1e6,
            load,
            build,
            load + build,
            peak / (1024.0 * 1024.0)
        ))?;
        if let Some(&[t, paths, rate]) = fields("throughput ").as_deref() {
            throughput_line = Some(format!(
                "path tracing the {triangles}-triangle scene at 512x512, max length 16, {}: {paths} paths in {seconds} s, {rate:.0} paths/s\n",
                tempera::render::report::count(t as u64, "thread"),
            ));
        }
    }
    if let Some(line) = throughput_line {
        out(format_args!("{line}"))?;
    }
    Ok(ExitCode::SUCCESS)
}
