//! How the caller steers a render while it runs: stop it, watch it, and
//! get the image so far at intervals.

use crate::image::Image;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// Periodic output during a render: every `interval`, `write` gets the
/// image as it would be if the render stopped now.
#[derive(Clone, Copy)]
pub struct Checkpoint<'a> {
    pub interval: Duration,
    pub write: &'a (dyn Fn(&Image) + Sync),
}

/// The caller's side of a running render, shared by every driver.
#[derive(Clone, Copy)]
pub struct Controls<'a> {
    /// Ends the render early (Ctrl-C sets it); the result then holds what
    /// was rendered so far.
    pub stop: &'a AtomicBool,
    /// Gets the fraction done several times a second.
    pub progress: &'a (dyn Fn(f64) + Sync),
    /// Gets the fraction of the bootstrap pool done (Metropolis methods).
    pub bootstrap_progress: &'a (dyn Fn(f64) + Sync),
    pub checkpoint: Option<Checkpoint<'a>>,
}

fn ignore_progress(_: f64) {}

/// The flag of a render nobody can stop.
static NEVER: AtomicBool = AtomicBool::new(false);

impl<'a> Controls<'a> {
    /// Stopped by `stop` alone: no progress, no checkpoints.
    pub fn new(stop: &'a AtomicBool) -> Controls<'a> {
        Controls {
            stop,
            progress: &ignore_progress,
            bootstrap_progress: &ignore_progress,
            checkpoint: None,
        }
    }

    pub fn stopped(&self) -> bool {
        self.stop.load(Ordering::Relaxed)
    }
}

impl Default for Controls<'static> {
    /// Runs to the end of its budget, telling no one.
    fn default() -> Self {
        Controls::new(&NEVER)
    }
}
