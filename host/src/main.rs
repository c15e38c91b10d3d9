//! The `tempera` command: render, compare, bench.

use clap::Parser;
use std::io::IsTerminal;
use std::path::Path;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};
use std::time::Duration;
use tempera::accel::BvhScene;
use tempera::cli::{BenchArgs, Cli, Command, RenderArgs};
use tempera::film::Image;
use tempera::render::{Budget, RenderSettings, render_path_traced};
use tempera::scene::SceneDescription;
use tempera::{compare, image_io, scene};
use tempera_kernel::PathTracer;

static STOP: AtomicBool = AtomicBool::new(false);
static INTERRUPTS: AtomicU32 = AtomicU32::new(0);

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Render(args) => render(args),
        Command::Compare { reference, test } => compare_images(&reference, &test),
        Command::Bench(args) => bench(args),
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

fn load(path: Option<&Path>) -> Result<SceneDescription, String> {
    let desc = match path {
        Some(p) => scene::load::load_scene_file(p),
        None => scene::load::default_scene(),
    }
    .map_err(|e| e.to_string())?;
    for w in &desc.warnings {
        eprintln!("warning: {w}");
    }
    Ok(desc)
}

fn with_resolution(mut desc: SceneDescription, resolution: Option<(u32, u32)>) -> Result<SceneDescription, String> {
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
    let ok = path.extension().and_then(|e| e.to_str()).is_some_and(|e| e.eq_ignore_ascii_case(extension));
    if !ok {
        return Err(format!("{option} {}: the file name must end in .{extension}", path.display()));
    }
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    if !dir.is_dir() {
        return Err(format!("{option} {}: directory {} does not exist", path.display(), dir.display()));
    }
    Ok(())
}

fn progress_bar(budget: Budget) -> indicatif::ProgressBar {
    if !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let bar = match budget {
        Budget::SamplesPerPixel(_) => indicatif::ProgressBar::new(0),
        Budget::Time(t) => indicatif::ProgressBar::new(t.as_millis() as u64),
    };
    let style = indicatif::ProgressStyle::with_template("{elapsed_precise} [{wide_bar}] {percent:>3}% eta {eta}")
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar());
    bar.set_style(style);
    bar
}

fn render(args: RenderArgs) -> Result<ExitCode, String> {
    check_output(&args.output, "exr", "-o")?;
    if let Some(png) = &args.png {
        check_output(png, "png", "--png")?;
    }
    let desc = with_resolution(load(args.scene.as_deref())?, args.resolution)?;
    let scene = BvhScene::build(&desc);
    let budget = match (args.spp, args.time) {
        (_, Some(t)) => Budget::Time(Duration::from_secs_f64(t)),
        (Some(n), None) => Budget::SamplesPerPixel(n),
        (None, None) => Budget::SamplesPerPixel(64),
    };
    let settings = RenderSettings {
        budget,
        threads: args.threads.map_or_else(default_threads, |t| t as usize),
        seed: args.seed,
        tracer: PathTracer::with_max_segments(args.max_length),
    };
    let (w, h) = (desc.camera.width(), desc.camera.height());
    eprintln!(
        "rendering {} at {w}x{h}: method {:?}, {}, {} threads, seed {}, max length {}",
        args.scene.as_deref().map_or("the built-in paper's scene".into(), |p| p.display().to_string()),
        args.method,
        match budget {
            Budget::SamplesPerPixel(n) => format!("{n} samples per pixel"),
            Budget::Time(t) => format!("{:.1} s", t.as_secs_f64()),
        },
        settings.threads,
        settings.seed,
        args.max_length,
    );
    install_interrupt_handler();
    let bar = progress_bar(budget);
    let (film, stats) = render_path_traced(&scene, &settings, &STOP, &|p| {
        match (budget, p.rows_total) {
            (Budget::SamplesPerPixel(_), Some(total)) => {
                bar.set_length(total);
                bar.set_position(p.rows_done);
            }
            _ => bar.set_position(p.elapsed.as_millis() as u64),
        }
    });
    bar.finish_and_clear();
    let image = film.resolve();
    write_outputs(&image, &args)?;

    let pixels = film.width() as u64 * film.height() as u64;
    eprintln!(
        "done in {:.2} s: {} paths ({:.1} per pixel, min {}), {:.0} paths/s ({:.0} per thread)",
        stats.elapsed.as_secs_f64(),
        stats.paths,
        stats.paths as f64 / pixels as f64,
        film.min_samples(),
        stats.paths_per_second(),
        stats.paths_per_second() / stats.threads as f64,
    );
    if stats.dropped_non_finite > 0 {
        eprintln!("warning: {} NaN or infinite contributions were dropped", stats.dropped_non_finite);
    }
    eprintln!("wrote {}{}", args.output.display(), args.png.as_ref().map_or(String::new(), |p| format!(" and {}", p.display())));
    if stats.interrupted {
        if film.min_samples() == 0 {
            eprintln!("note: the render was interrupted before every pixel had a sample; those pixels are black");
        }
        return Ok(ExitCode::from(130));
    }
    Ok(ExitCode::SUCCESS)
}

fn write_outputs(image: &Image, args: &RenderArgs) -> Result<(), String> {
    image_io::write_exr(&args.output, image).map_err(|e| e.to_string())?;
    if let Some(png) = &args.png {
        image_io::write_png(png, image, args.exposure).map_err(|e| e.to_string())?;
    }
    Ok(())
}

fn compare_images(reference: &Path, test: &Path) -> Result<ExitCode, String> {
    let r = image_io::read_image(reference).map_err(|e| e.to_string())?;
    let t = image_io::read_image(test).map_err(|e| e.to_string())?;
    let c = compare::compare(&r, &t).map_err(|e| format!("{} vs {}: {e}", reference.display(), test.display()))?;
    print!("{c}");
    Ok(ExitCode::SUCCESS)
}

fn bench(args: BenchArgs) -> Result<ExitCode, String> {
    let desc = match &args.scene {
        Some(p) => load(Some(p))?,
        None => scene::load::builtin_scene("cornell-sphere")
            .expect("cornell-sphere is built in")
            .map_err(|e| e.to_string())?,
    };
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
        args.scene.as_deref().map_or("built-in cornell-sphere".into(), |p| p.display().to_string()),
        args.resolution.0,
        args.resolution.1,
        args.max_length,
        args.seconds
    );
    println!("{:>8} {:>12} {:>14} {:>18}", "threads", "paths", "paths/s", "paths/s/thread");
    install_interrupt_handler();
    for t in threads {
        let settings = RenderSettings {
            budget: Budget::Time(Duration::from_secs_f64(args.seconds)),
            threads: t,
            seed: 1,
            tracer: PathTracer::with_max_segments(args.max_length),
        };
        let (_, stats) = render_path_traced(&scene, &settings, &STOP, &|_| {});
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
