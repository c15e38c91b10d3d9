//! Converged references for the error measurements: path-traced, resumable
//! (the film's full state is kept beside the EXR, so a reference can be
//! extended with more samples later), and self-reporting (the estimated
//! relMSE of the reference against the exact image, from its per-pixel
//! variance, is stored with it).
//!
//! Files for `ref.exr`: `ref.exr` (the image), `ref.exr.film` (sums,
//! squares, counts: [`Film::to_bytes`]) and `ref.exr.toml`
//! ([`ReferenceInfo`]).

use crate::film::{Film, Image};
use crate::image_io;
use crate::render::{Budget, RenderSettings, render_path_traced};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use tempera_kernel::{PathTracer, SceneQuery};

/// What a reference knows about itself.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ReferenceInfo {
    /// What was rendered (a scene name or path), to refuse resuming it with
    /// another scene.
    pub scene: String,
    pub width: u32,
    pub height: u32,
    pub max_segments: u32,
    pub seed: u64,
    /// Next unused pass (stream) index.
    pub next_pass: u64,
    pub min_samples_per_pixel: u64,
    pub mean_samples_per_pixel: f64,
    /// Estimated relMSE of the reference itself (see [`Film::estimated_rel_mse`]).
    pub estimated_rel_mse: f64,
    /// Wall time spent on it over all sessions.
    pub seconds: f64,
}

fn side_file(exr: &Path, extension: &str) -> PathBuf {
    let mut s = exr.as_os_str().to_owned();
    s.push(extension);
    PathBuf::from(s)
}

/// Renders a reference into `exr`, or extends the one already there.
#[allow(clippy::too_many_arguments)]
pub fn render_reference<S: SceneQuery + Sync>(
    scene: &S,
    scene_name: &str,
    exr: &Path,
    budget: Budget,
    threads: usize,
    seed: u64,
    max_segments: u32,
    stop: &AtomicBool,
    progress: &(dyn Fn(f64) + Sync),
) -> Result<ReferenceInfo, String> {
    let camera = scene.camera();
    let (width, height) = (camera.width(), camera.height());
    let previous = match read_info(exr) {
        Ok(info) => {
            if (
                info.scene.as_str(),
                info.width,
                info.height,
                info.max_segments,
                info.seed,
            ) != (scene_name, width, height, max_segments, seed)
            {
                return Err(format!(
                    "{} is a reference of {} at {}x{} (max length {}, seed {}); refusing to extend it with {scene_name} at {width}x{height} (max length {max_segments}, seed {seed})",
                    exr.display(),
                    info.scene,
                    info.width,
                    info.height,
                    info.max_segments,
                    info.seed
                ));
            }
            let bytes = std::fs::read(side_file(exr, ".film"))
                .map_err(|e| format!("{}: {e}", side_file(exr, ".film").display()))?;
            let film = Film::from_bytes(&bytes)
                .filter(|f| (f.width(), f.height()) == (width, height))
                .ok_or_else(|| {
                    format!(
                        "{} is not a film of this reference",
                        side_file(exr, ".film").display()
                    )
                })?;
            Some((info, film))
        }
        Err(_) if !exr.exists() => None,
        Err(e) => {
            return Err(format!(
                "{e} (delete {} to start the reference anew)",
                exr.display()
            ));
        }
    };
    let (first_pass, mut film, seconds) = match previous {
        Some((info, film)) => (info.next_pass, film, info.seconds),
        None => (0, Film::new(width, height), 0.0),
    };
    let settings = RenderSettings {
        budget,
        threads,
        seed,
        first_pass,
        tracer: PathTracer::with_max_segments(max_segments),
    };
    let (more, stats) = render_path_traced(scene, &settings, stop, progress, None);
    film.merge(&more);
    let pixels = (width as u64 * height as u64) as f64;
    let info = ReferenceInfo {
        scene: scene_name.to_string(),
        width,
        height,
        max_segments,
        seed,
        next_pass: first_pass + stats.passes_started,
        min_samples_per_pixel: film.min_samples(),
        mean_samples_per_pixel: film.total_samples() as f64 / pixels,
        estimated_rel_mse: film.estimated_rel_mse(),
        seconds: seconds + stats.elapsed.as_secs_f64(),
    };
    image_io::write_exr(exr, &film.resolve()).map_err(|e| e.to_string())?;
    write_atomically(&side_file(exr, ".film"), &film.to_bytes())?;
    let toml = toml::to_string(&info).map_err(|e| e.to_string())?;
    write_atomically(&side_file(exr, ".toml"), toml.as_bytes())?;
    Ok(info)
}

fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), String> {
    let tmp = side_file(path, ".tmp");
    std::fs::write(&tmp, bytes).map_err(|e| format!("{}: {e}", tmp.display()))?;
    std::fs::rename(&tmp, path).map_err(|e| format!("{}: {e}", path.display()))
}

/// The information stored beside a reference.
pub fn read_info(exr: &Path) -> Result<ReferenceInfo, String> {
    let path = side_file(exr, ".toml");
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    toml::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))
}

/// A reference image with its information.
pub fn load_reference(exr: &Path) -> Result<(Image, ReferenceInfo), String> {
    let info = read_info(exr)?;
    let image = image_io::read_image(exr).map_err(|e| e.to_string())?;
    if (image.width, image.height) != (info.width, info.height) {
        return Err(format!(
            "{}: image size does not match its {}",
            exr.display(),
            side_file(exr, ".toml").display()
        ));
    }
    Ok((image, info))
}
