//! The `tempera` command: render, compare, bench, reference, convergence.
//! Arguments become settings in [`cli`]; this file loads scenes, wires
//! Ctrl-C, progress and checkpoints to the library, and prints.

mod cli;

use clap::Parser;
use cli::{BenchArgs, Cli, Command, CompareArgs, ConvergenceArgs, ReferenceArgs, RenderArgs};
use std::io::IsTerminal;
use std::path::Path;
use std::process::ExitCode;
use std::sync::OnceLock;
use std::sync::atomic::{AtomicBool, AtomicU32, AtomicU64, Ordering};
use std::time::{Duration, Instant};
use tempera::accel::BvhScene;
use tempera::bench::{convergence, reference, throughput};
use tempera::image::{Image, compare, io};
use tempera::render::{Checkpoint, Controls, render};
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
    for w in &desc.warnings {
        eprintln!("warning: {w}");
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

fn render_scene(args: RenderArgs) -> Result<ExitCode> {
    cli::check_output(&args.output, "exr", "-o")?;
    if let Some(png) = &args.png {
        cli::check_output(png, "png", "--png")?;
    }
    let settings = args.settings()?;
    cli::check_writable(&args.outputs())?;
    let desc = load(args.scene.as_deref(), "paper", args.resolution)?;
    let scene = BvhScene::build(&desc);
    let metropolis = settings.method.is_metropolis();
    let budget_text = match (args.time, args.spp.or(args.mutations_per_pixel)) {
        (Some(t), _) => format!("{t:.1} s"),
        (None, n) if metropolis => format!("{} mutations per pixel", n.unwrap_or(64)),
        (None, n) => format!("{} samples per pixel", n.unwrap_or(64)),
    };
    eprintln!(
        "rendering {} at {}x{}: method {}, {budget_text}, {}, seed {}, max length {}",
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
    without_interrupts(|| {
        write_outputs(&rendered.image, &args)?;
        if let (Some(path), Some(json)) = (&args.stats_json, rendered.report.json()) {
            std::fs::write(path, json).map_err(|error| Error::Io {
                option: Some("--stats-json"),
                path: path.clone(),
                error,
            })?;
        }
        Ok::<(), Error>(())
    })?;
    eprint!("{}", rendered.report.summary());
    eprintln!(
        "wrote {}{}",
        args.output.display(),
        args.png
            .as_ref()
            .map_or(String::new(), |p| format!(" and {}", p.display()))
    );
    if rendered.interrupted {
        return Ok(ExitCode::from(EXIT_INTERRUPTED));
    }
    Ok(ExitCode::SUCCESS)
}

fn write_outputs(image: &Image, args: &RenderArgs) -> Result<()> {
    io::write_exr(&args.output, image)?;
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
    cli::check_output(&args.output, "exr", "-o")?;
    let desc = load(Some(&args.scene), "paper", Some(args.resolution))?;
    let scene = BvhScene::build(&desc);
    install_interrupt_handler();
    let bar = progress_bar();
    let progress = |f: f64| bar.set_position((f * 1000.0) as u64);
    let controls = Controls {
        progress: &progress,
        ..Controls::new(&STOP)
    };
    let info = reference::render_reference(
        &scene,
        &args.scene,
        desc.content_hash(),
        &args.output,
        &args.settings(),
        controls,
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

fn run_convergence(args: ConvergenceArgs) -> Result<ExitCode> {
    let settings = args.settings();
    install_interrupt_handler();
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
