//! Converged references for the error measurements: path-traced, resumable
//! (the film's full state is kept beside the EXR, so a reference can be
//! extended with more samples later), and self-reporting (the estimated
//! relMSE of the reference against the exact image, from its per-pixel
//! variance, is stored with it).
//!
//! Files for `ref.exr`: `ref.exr` (the image), `ref.exr.film` (sums,
//! squares, counts: [`Film::to_bytes`]) and `ref.exr.toml`
//! ([`ReferenceInfo`]).

use crate::image::{Image, io};
use crate::render::film::Film;
use crate::render::part::{Merged, Part, PartData, PartHeader, PartKind, PartStats};
use crate::render::path_traced::{Passes, render_path_traced_lanes};
use crate::render::shard::Shard;
use crate::render::{Budget, Controls, PathTracedSettings, render_path_traced};
use crate::{Error, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use tempera_kernel::{PathTracer, SceneQuery};

/// How much to add to a reference, and what it is of: a reference is only
/// ever extended with the seed and path length it was started with.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReferenceSettings {
    pub budget: Budget,
    pub threads: usize,
    pub seed: u64,
    pub max_length: u32,
}

/// What a reference knows about itself.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ReferenceInfo {
    /// What was rendered (a scene name or path), to refuse resuming it with
    /// another scene.
    pub scene: String,
    /// [`crate::scene::SceneDescription::content_hash`] of what was
    /// rendered, in hex: an edited scene file (or mesh) is another scene.
    /// Absent in references made before it was stored.
    #[serde(default)]
    pub scene_hash: Option<String>,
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

/// Renders a reference of `scene` (named `scene_name`, with content hash
/// `scene_hash`) into `exr`, or
/// extends the one already there. It is path traced through the driver, not
/// the method table: resuming needs the film itself and the next unused
/// stream, which no other method has.
pub fn render_reference<S: SceneQuery + Sync + ?Sized>(
    scene: &S,
    scene_name: &str,
    scene_hash: u64,
    exr: &Path,
    settings: &ReferenceSettings,
    controls: Controls<'_>,
) -> Result<ReferenceInfo> {
    let hash = format!("{scene_hash:016x}");
    let (seed, max_segments) = (settings.seed, settings.max_length);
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
                return Err(Error::Reference(format!(
                    "{} is a reference of {} at {}x{} (max length {}, seed {}); refusing to extend it with {scene_name} at {width}x{height} (max length {max_segments}, seed {seed})",
                    exr.display(),
                    info.scene,
                    info.width,
                    info.height,
                    info.max_segments,
                    info.seed
                )));
            }
            if info.scene_hash.as_deref() != Some(hash.as_str()) {
                return Err(Error::Reference(format!(
                    "{} is a reference of {} as it was {}; its content is now different (scene hash {hash}), so it is another scene: refusing to extend it (delete {} to start the reference anew)",
                    exr.display(),
                    info.scene,
                    info.scene_hash
                        .as_deref()
                        .map_or("before scene hashes were stored".to_string(), |h| format!(
                            "with scene hash {h}"
                        )),
                    exr.display(),
                )));
            }
            let film_path = side_file(exr, ".film");
            let bytes = std::fs::read(&film_path).map_err(Error::io(&film_path))?;
            let film = Film::from_bytes(&bytes)
                .filter(|f| (f.width(), f.height()) == (width, height))
                .ok_or_else(|| {
                    Error::Reference(format!(
                        "{} is not a film of this reference",
                        film_path.display()
                    ))
                })?;
            Some((info, film))
        }
        Err(_) if !exr.exists() => None,
        Err(e) => {
            return Err(Error::Reference(format!(
                "{e} (delete {} to start the reference anew)",
                exr.display()
            )));
        }
    };
    let (first_pass, mut film, seconds) = match previous {
        Some((info, film)) => (info.next_pass, film, info.seconds),
        None => (0, Film::new(width, height), 0.0),
    };
    let driver = PathTracedSettings {
        budget: settings.budget,
        threads: settings.threads,
        seed,
        first_pass,
        tracer: PathTracer::with_max_segments(max_segments),
    };
    let (more, stats) = render_path_traced(scene, &driver, controls);
    film.merge(&more);
    let info = ReferenceInfo {
        scene: scene_name.to_string(),
        scene_hash: Some(hash),
        width,
        height,
        max_segments,
        seed,
        next_pass: first_pass + stats.passes_started,
        min_samples_per_pixel: 0,
        mean_samples_per_pixel: 0.0,
        estimated_rel_mse: 0.0,
        seconds: seconds + stats.elapsed.as_secs_f64(),
    };
    write_reference(exr, &film, info)
}

/// Writes the reference `film` to `exr` and its side files, completing
/// `info` with what the film says of itself.
fn write_reference(exr: &Path, film: &Film, mut info: ReferenceInfo) -> Result<ReferenceInfo> {
    let pixels = (film.width() as u64 * film.height() as u64) as f64;
    info.min_samples_per_pixel = film.min_samples();
    info.mean_samples_per_pixel = film.total_samples() as f64 / pixels;
    info.estimated_rel_mse = film.estimated_rel_mse();
    io::write_exr(exr, &film.resolve())?;
    write_atomically(&side_file(exr, ".film"), &film.to_bytes())?;
    let toml_path = side_file(exr, ".toml");
    let toml = toml::to_string(&info).map_err(|e| Error::Toml {
        path: toml_path.clone(),
        message: e.to_string(),
    })?;
    write_atomically(&toml_path, toml.as_bytes())?;
    Ok(info)
}

fn reference_options(settings: &ReferenceSettings) -> BTreeMap<String, String> {
    BTreeMap::from([
        ("seed".to_string(), settings.seed.to_string()),
        ("max-length".to_string(), settings.max_length.to_string()),
    ])
}

/// What a reference shard's part says of it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShardInfo {
    pub passes: u64,
    pub min_samples_per_pixel: u64,
    pub mean_samples_per_pixel: f64,
    pub seconds: f64,
    pub interrupted: bool,
}

/// Renders shard `shard` of a reference of `scene` into the part `path`,
/// or extends the part already there: streams `shard.index + shard.count ·
/// p`, p counting on from the part's passes, so that shards never share a
/// stream and [`merge_reference_parts`] can pool them.
#[allow(clippy::too_many_arguments)]
pub fn render_reference_shard<S: SceneQuery + Sync + ?Sized>(
    scene: &S,
    scene_name: &str,
    scene_hash: u64,
    path: &Path,
    settings: &ReferenceSettings,
    shard: Shard,
    controls: Controls<'_>,
) -> Result<ShardInfo> {
    let camera = scene.camera();
    let (width, height) = (camera.width(), camera.height());
    let mut header = PartHeader {
        kind: PartKind::Reference,
        tempera: env!("CARGO_PKG_VERSION").to_string(),
        scene: scene_name.to_string(),
        scene_hash: format!("{scene_hash:016x}"),
        width,
        height,
        shard,
        options: reference_options(settings),
        interrupted: false,
        seconds: 0.0,
        stats: PartStats::Reference { passes: 0 },
    };
    let (mut film, first_pass, seconds) = if path.exists() {
        let part = Part::read(path)?;
        let h = &part.header;
        let same = h.kind == header.kind
            && h.tempera == header.tempera
            && (h.scene.as_str(), h.scene_hash.as_str(), h.width, h.height)
                == (scene_name, header.scene_hash.as_str(), width, height)
            && h.shard == shard
            && h.options == header.options;
        let (PartData::Reference(film), PartStats::Reference { passes }, true) =
            (part.data, &h.stats, same)
        else {
            return Err(Error::Reference(format!(
                "{} is not shard {shard} of a reference of {scene_name} at {width}x{height} with these options (it is {}'s {}, {}x{}); refusing to extend it (delete it to start the shard anew)",
                path.display(),
                h.scene,
                match h.kind {
                    PartKind::Render => "render shard".to_string(),
                    PartKind::Reference => format!("reference shard {}", h.shard),
                },
                h.width,
                h.height
            )));
        };
        (film, *passes, h.seconds)
    } else {
        (Film::new(width, height), 0, 0.0)
    };
    let driver = PathTracedSettings {
        budget: settings.budget,
        threads: settings.threads,
        seed: settings.seed,
        first_pass,
        tracer: PathTracer::with_max_segments(settings.max_length),
    };
    let passes = Passes {
        stride: shard.count as u64,
        offset: shard.index as u64,
        ..Passes::all(settings.threads)
    };
    let (films, stats) = render_path_traced_lanes(scene, &driver, &passes, controls);
    for (_, f) in &films {
        film.merge(f);
    }
    header.seconds = seconds + stats.elapsed.as_secs_f64();
    header.interrupted = stats.interrupted;
    let passes = first_pass + stats.passes_started;
    header.stats = PartStats::Reference { passes };
    let info = ShardInfo {
        passes,
        min_samples_per_pixel: film.min_samples(),
        mean_samples_per_pixel: film.total_samples() as f64 / (width as f64 * height as f64),
        seconds: header.seconds,
        interrupted: stats.interrupted,
    };
    Part {
        header,
        data: PartData::Reference(film),
    }
    .write(path)?;
    Ok(info)
}

/// The reference made of the reference shards' `parts` (checked by
/// [`crate::render::part::check_parts`]), written to `exr` with its side
/// files: a reference like any other, which `tempera reference` can
/// extend on one machine (from a stream beyond every shard's).
pub fn merge_reference_parts(
    parts: &[(PathBuf, Part)],
    merged: &Merged,
    exr: &Path,
) -> Result<ReferenceInfo> {
    let h = &merged.header;
    let mut film = Film::new(h.width, h.height);
    let (mut next_pass, mut seconds) = (0u64, 0.0);
    for (path, part) in parts {
        let (PartData::Reference(f), PartStats::Reference { passes }) =
            (&part.data, &part.header.stats)
        else {
            return Err(Error::Part(format!(
                "{}: its sums are not a reference's",
                path.display()
            )));
        };
        film.merge(f);
        let s = part.header.shard;
        next_pass = next_pass.max(s.index as u64 + s.count as u64 * passes);
        seconds += part.header.seconds;
    }
    let option = |k: &str| {
        h.options
            .get(k)
            .and_then(|v| v.parse().ok())
            .ok_or_else(|| Error::Part(format!("{}: no {k} in its options", parts[0].0.display())))
    };
    let info = ReferenceInfo {
        scene: h.scene.clone(),
        scene_hash: Some(h.scene_hash.clone()),
        width: h.width,
        height: h.height,
        max_segments: option("max-length")? as u32,
        seed: option("seed")?,
        next_pass,
        min_samples_per_pixel: 0,
        mean_samples_per_pixel: 0.0,
        estimated_rel_mse: 0.0,
        seconds,
    };
    write_reference(exr, &film, info)
}

fn write_atomically(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = side_file(path, ".tmp");
    std::fs::write(&tmp, bytes).map_err(Error::io(&tmp))?;
    std::fs::rename(&tmp, path).map_err(Error::io(path))
}

/// The information stored beside a reference.
pub fn read_info(exr: &Path) -> Result<ReferenceInfo> {
    let path = side_file(exr, ".toml");
    let text = std::fs::read_to_string(&path).map_err(Error::io(&path))?;
    toml::from_str(&text).map_err(|e| Error::Toml {
        path,
        message: e.to_string(),
    })
}

/// A reference image with its information.
pub fn load_reference(exr: &Path) -> Result<(Image, ReferenceInfo)> {
    let info = read_info(exr)?;
    let image = io::read_image(exr)?;
    if (image.width, image.height) != (info.width, info.height) {
        return Err(Error::Reference(format!(
            "{}: image size does not match its {}",
            exr.display(),
            side_file(exr, ".toml").display()
        )));
    }
    Ok((image, info))
}
