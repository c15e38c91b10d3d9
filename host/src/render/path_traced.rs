//! The multithreaded path-tracing driver.
//!
//! Work is cut into *passes*: pass p is one sample per pixel over the whole
//! film, drawn from PCG stream p of the user's seed. Thread t renders passes
//! t, t + T, t + 2T, … into its own film, and the films are merged in thread
//! order, so for a sample budget the image depends only on (seed, threads).
//! A time budget or an interruption stops the passes in flight at a row
//! boundary; pixels then hold different sample counts, which the film's
//! per-pixel means handle exactly.
//!
//! Thread t's share is lane t: a shard of a render ([`Passes::lanes`]) runs
//! some lanes only and keeps their films apart, so that merging every
//! shard's films in lane order gives the single run's film to the bit. A
//! shard of a reference ([`Passes::stride`]) instead draws every N-th
//! stream, so that any number of shards use disjoint streams.

use super::film::Film;
use super::{Budget, Controls};
use glam::Vec2;
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};
use tempera_kernel::{PathTracer, PcgSampler, Sampler, SceneQuery};

#[derive(Clone, Copy, Debug)]
pub struct PathTracedSettings {
    /// Per pixel: samples.
    pub budget: Budget,
    pub threads: usize,
    pub seed: u64,
    /// Index of the first pass (stream) to draw: a resumed reference
    /// continues with new streams instead of repeating old ones.
    pub first_pass: u64,
    pub tracer: PathTracer,
}

#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PathTracedStats {
    pub elapsed: Duration,
    /// Camera paths traced (one per pixel sample).
    pub paths: u64,
    /// Contributions dropped because they were NaN or infinite.
    pub dropped_non_finite: u64,
    /// Camera paths whose estimate was not zero.
    pub light_carrying: u64,
    pub threads: usize,
    pub interrupted: bool,
    /// Passes begun, counted from `first_pass`: a resumed render starts at
    /// `first_pass + passes_started` so that no stream is used twice.
    pub passes_started: u64,
}

impl PathTracedStats {
    pub fn paths_per_second(&self) -> f64 {
        self.paths as f64 / self.elapsed.as_secs_f64().max(1e-9)
    }
}

/// Which of a render's passes this process draws.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Passes {
    /// Of the `threads` lanes, these run (each on a thread of its own).
    pub lanes: std::ops::Range<usize>,
    /// Pass p draws from stream `offset + stride · (first_pass + p)`.
    pub stride: u64,
    pub offset: u64,
}

impl Passes {
    /// Every pass of a render on `threads` threads, on streams
    /// `first_pass + p`.
    pub fn all(threads: usize) -> Passes {
        Passes {
            lanes: 0..threads.max(1),
            stride: 1,
            offset: 0,
        }
    }
}

/// Path traces `scene` under `settings`; after a stop the film holds what was
/// rendered so far.
pub fn render_path_traced<S: SceneQuery + Sync + ?Sized>(
    scene: &S,
    settings: &PathTracedSettings,
    controls: Controls<'_>,
) -> (Film, PathTracedStats) {
    let (films, stats) =
        render_path_traced_lanes(scene, settings, &Passes::all(settings.threads), controls);
    (merge_lanes(&films), stats)
}

/// The film of `lanes` (each lane's film, in lane order), merged as the
/// single run merges its threads' films.
pub fn merge_lanes<'a>(lanes: impl IntoIterator<Item = &'a (usize, Film)>) -> Film {
    let mut lanes = lanes.into_iter().peekable();
    let (width, height) = lanes
        .peek()
        .map_or((1, 1), |(_, f)| (f.width(), f.height()));
    let mut film = Film::new(width, height);
    for (_, f) in lanes {
        film.merge(f);
    }
    film
}

/// [`render_path_traced`] drawing only `passes`: each lane's film apart,
/// in lane order.
pub fn render_path_traced_lanes<S: SceneQuery + Sync + ?Sized>(
    scene: &S,
    settings: &PathTracedSettings,
    passes: &Passes,
    controls: Controls<'_>,
) -> (Vec<(usize, Film)>, PathTracedStats) {
    let Controls {
        stop,
        progress,
        checkpoint,
        ..
    } = controls;
    let camera = *scene.camera();
    let (width, height) = (camera.width(), camera.height());
    let threads = settings.threads.max(1);
    let start = Instant::now();
    let (total_passes, deadline) = match settings.budget {
        Budget::PerPixel(n) => (n as u64, None),
        Budget::Time(t) => (u64::MAX, Some(start + t)),
    };
    let rows_done = AtomicU64::new(0);
    let dropped = AtomicU64::new(0);
    let light_carrying = AtomicU64::new(0);
    let passes_started = AtomicU64::new(0);
    let out_of_time = || deadline.is_some_and(|d| Instant::now() >= d);
    let run = passes.lanes.start.min(threads)..passes.lanes.end.min(threads);
    // The passes of the lanes that run, for the progress bar.
    let passes_run: u64 = match settings.budget {
        Budget::PerPixel(n) => run
            .clone()
            .map(|t| (n as u64).saturating_sub(t as u64).div_ceil(threads as u64))
            .sum(),
        Budget::Time(_) => 0,
    };
    // One film per lane; its lock is held for a row at a time, so only a
    // checkpoint ever waits on it.
    let films: Vec<Mutex<Film>> = run
        .clone()
        .map(|_| Mutex::new(Film::new(width, height)))
        .collect();
    let merged = || {
        let mut film = Film::new(width, height);
        for f in &films {
            film.merge(&f.lock().expect("film lock"));
        }
        film
    };

    let worker = |t: usize| {
        let film_of_lane = &films[t - run.start];
        let mut pass = t as u64;
        let mut carried = 0;
        'passes: while pass < total_passes {
            let stream = passes.offset + passes.stride * (settings.first_pass + pass);
            let mut sampler = PcgSampler::new(settings.seed, stream);
            passes_started.fetch_max(pass + 1, Ordering::Relaxed);
            for y in 0..height {
                if stop.load(Ordering::Relaxed) || out_of_time() {
                    break 'passes;
                }
                let mut film = film_of_lane.lock().expect("film lock");
                for x in 0..width {
                    let film_pos =
                        Vec2::new(x as f32 + sampler.next_f32(), y as f32 + sampler.next_f32());
                    let r = settings.tracer.sample_film(scene, film_pos, &mut sampler);
                    if r.dropped_non_finite > 0 {
                        dropped.fetch_add(r.dropped_non_finite as u64, Ordering::Relaxed);
                    }
                    carried += u64::from(r.value != glam::Vec3::ZERO);
                    film.add_sample(y * width + x, r.value);
                }
                drop(film);
                rows_done.fetch_add(1, Ordering::Relaxed);
            }
            pass += threads as u64;
        }
        light_carrying.fetch_add(carried, Ordering::Relaxed);
    };

    std::thread::scope(|s| {
        let worker = &worker;
        let handles: Vec<_> = run.clone().map(|t| s.spawn(move || worker(t))).collect();
        let mut last_checkpoint = Instant::now();
        while !handles.iter().all(|h| h.is_finished()) {
            let fraction = match settings.budget {
                Budget::PerPixel(_) => {
                    rows_done.load(Ordering::Relaxed) as f64
                        / (passes_run as f64 * height as f64).max(1.0)
                }
                Budget::Time(t) => start.elapsed().as_secs_f64() / t.as_secs_f64().max(1e-9),
            };
            progress(fraction.min(1.0));
            if let Some(c) = &checkpoint
                && last_checkpoint.elapsed() >= c.interval
            {
                (c.write)(&merged().resolve());
                last_checkpoint = Instant::now();
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        for h in handles {
            h.join().expect("render thread panicked");
        }
    });

    let films: Vec<(usize, Film)> = run
        .zip(films)
        .map(|(t, f)| (t, f.into_inner().expect("film lock")))
        .collect();
    let stats = PathTracedStats {
        elapsed: start.elapsed(),
        paths: films.iter().map(|(_, f)| f.total_samples()).sum(),
        dropped_non_finite: dropped.load(Ordering::Relaxed),
        light_carrying: light_carrying.load(Ordering::Relaxed),
        threads,
        interrupted: stop.load(Ordering::Relaxed),
        passes_started: passes_started.load(Ordering::Relaxed),
    };
    (films, stats)
}
