//! The multithreaded path-tracing driver.
//!
//! Work is cut into *passes*: pass p is one sample per pixel over the whole
//! film, drawn from PCG stream p of the user's seed. Thread t renders passes
//! t, t + T, t + 2T, … into its own film, and the films are merged in thread
//! order, so for a sample budget the image depends only on (seed, threads).
//! A time budget or an interruption stops the passes in flight at a row
//! boundary; pixels then hold different sample counts, which the film's
//! per-pixel means handle exactly.

use crate::film::Film;
use glam::Vec2;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};
use tempera_kernel::{PathTracer, PcgSampler, Sampler, SceneQuery};

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Budget {
    SamplesPerPixel(u32),
    Time(Duration),
}

#[derive(Clone, Copy, Debug)]
pub struct RenderSettings {
    pub budget: Budget,
    pub threads: usize,
    pub seed: u64,
    pub tracer: PathTracer,
}

#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RenderStats {
    pub elapsed: Duration,
    /// Camera paths traced (one per pixel sample).
    pub paths: u64,
    /// Contributions dropped because they were NaN or infinite.
    pub dropped_non_finite: u64,
    pub threads: usize,
    pub interrupted: bool,
}

impl RenderStats {
    pub fn paths_per_second(&self) -> f64 {
        self.paths as f64 / self.elapsed.as_secs_f64().max(1e-9)
    }
}

/// What the progress callback is told, several times a second.
#[derive(Clone, Copy, Debug)]
pub struct Progress {
    /// Rows rendered so far over all passes.
    pub rows_done: u64,
    /// Rows in the whole budget, when it is a sample budget.
    pub rows_total: Option<u64>,
    pub elapsed: Duration,
}

/// Path traces `scene` under `settings`. `stop` ends the render early (it is
/// what Ctrl-C sets); the film then holds what was rendered so far.
pub fn render_path_traced<S: SceneQuery + Sync>(
    scene: &S,
    settings: &RenderSettings,
    stop: &AtomicBool,
    progress: &(dyn Fn(Progress) + Sync),
) -> (Film, RenderStats) {
    let camera = *scene.camera();
    let (width, height) = (camera.width(), camera.height());
    let threads = settings.threads.max(1);
    let start = Instant::now();
    let deadline = match settings.budget {
        Budget::Time(t) => Some(start + t),
        Budget::SamplesPerPixel(_) => None,
    };
    let passes = match settings.budget {
        Budget::SamplesPerPixel(n) => n as u64,
        Budget::Time(_) => u64::MAX,
    };
    let rows_done = AtomicU64::new(0);
    let out_of_time = || deadline.is_some_and(|d| Instant::now() >= d);

    let worker = |t: usize| {
        let mut film = Film::new(width, height);
        let mut dropped = 0u64;
        let mut pass = t as u64;
        'passes: while pass < passes {
            let mut sampler = PcgSampler::new(settings.seed, pass);
            for y in 0..height {
                if stop.load(Ordering::Relaxed) || out_of_time() {
                    break 'passes;
                }
                for x in 0..width {
                    let film_pos =
                        Vec2::new(x as f32 + sampler.next_f32(), y as f32 + sampler.next_f32());
                    let r = settings.tracer.sample_film(scene, film_pos, &mut sampler);
                    dropped += r.dropped_non_finite as u64;
                    film.add_sample(y * width + x, r.value);
                }
                rows_done.fetch_add(1, Ordering::Relaxed);
            }
            pass += threads as u64;
        }
        (film, dropped)
    };

    let results = std::thread::scope(|s| {
        let handles: Vec<_> = (0..threads).map(|t| s.spawn(move || worker(t))).collect();
        let rows_total = (passes != u64::MAX).then(|| passes * height as u64);
        while !handles.iter().all(|h| h.is_finished()) {
            progress(Progress {
                rows_done: rows_done.load(Ordering::Relaxed),
                rows_total,
                elapsed: start.elapsed(),
            });
            std::thread::sleep(Duration::from_millis(100));
        }
        handles
            .into_iter()
            .map(|h| h.join().expect("render thread panicked"))
            .collect::<Vec<_>>()
    });

    let mut film = Film::new(width, height);
    let mut dropped = 0;
    for (f, d) in &results {
        film.merge(f);
        dropped += d;
    }
    let stats = RenderStats {
        elapsed: start.elapsed(),
        paths: film.total_samples(),
        dropped_non_finite: dropped,
        threads,
        interrupted: stop.load(Ordering::Relaxed),
    };
    (film, stats)
}
