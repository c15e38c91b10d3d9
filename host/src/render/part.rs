//! A shard's part file: what one shard of a render or reference did, in a
//! form another process can merge to the bit.
//!
//! Layout (little-endian): the magic `TMPPART3`, a u64 length and that
//! many bytes of JSON ([`PartHeader`]: what was rendered, with which
//! options, which shard, statistics), a u64 length and that many bytes of
//! sums (films, b's sums: binary, since JSON does not give back every f64
//! bit for bit), then a u64 FNV-1a hash of everything before it, so that a
//! truncated or damaged file is refused, never merged. A part is written
//! to a temporary file that is synced and renamed over the target: a shard
//! killed at any moment leaves its old part or its new one.

use super::film::{Film, SplatFilm};
use super::methods::Lanes;
use super::metropolis::driver::LaneTally;
use super::report::{LevelReport, MetropolisReport, PathTracedReport, Report};
use super::shard::Shard;
use crate::{Error, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Duration;
use tempera_kernel::{NormalizationEstimate, ProposalStats};

/// `TMPPART1` parts (before the films' independent sums) and `TMPPART2`
/// (before a lane's bootstrap samples) are refused by it.
const MAGIC: &[u8; 8] = b"TMPPART3";

/// What a part holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PartKind {
    /// Lanes of a `tempera render` (exact merge).
    Render,
    /// Streams of a `tempera reference` (a path-traced film).
    Reference,
}

/// A part's description, the JSON at its head.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PartHeader {
    pub kind: PartKind,
    /// The version of tempera that wrote it: another version may compute
    /// other bits.
    pub tempera: String,
    /// The scene as the command line named it (for messages).
    pub scene: String,
    /// [`crate::scene::SceneDescription::content_hash`], in hex.
    pub scene_hash: String,
    pub width: u32,
    pub height: u32,
    pub shard: Shard,
    /// Every option that changes the result, as text: parts merge only
    /// when these agree.
    pub options: BTreeMap<String, String>,
    /// Stopped by a signal before its budget was spent.
    pub interrupted: bool,
    /// Wall time of this shard.
    pub seconds: f64,
    pub stats: PartStats,
}

/// A shard's statistics, summed over shards by a merge.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PartStats {
    PathTraced {
        threads: usize,
        paths: u64,
        dropped_non_finite: u64,
        /// Paths that carried light (a merge warns when none did).
        light_carrying: u64,
    },
    Metropolis(MetropolisStats),
    Reference {
        /// Passes begun by this shard over all its sessions: its streams
        /// are `shard.index + shard.count · p` for p below this.
        passes: u64,
    },
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MetropolisStats {
    pub method: String,
    pub threads: usize,
    pub chains: usize,
    pub mutations: u64,
    pub bootstrap_candidates: u64,
    pub bootstrap_light_carrying: u64,
    pub bootstrap_seconds: f64,
    pub bootstrap_in_picture: u64,
    pub levels: Vec<LevelStats>,
    /// (proposed, accepted, rejected f = 0) between levels k and k + 1.
    pub swaps: Vec<[u64; 3]>,
    pub round_trips: Option<u64>,
    pub dropped_non_finite: u64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LevelStats {
    pub glossiness: Option<f32>,
    pub glossiness_scale: f32,
    pub max_angle: Option<f32>,
    /// (name, proposed, accepted, rejected f = 0).
    pub proposals: Vec<(String, [u64; 3])>,
}

/// The sums a part carries.
#[derive(Clone, Debug, PartialEq)]
pub enum PartData {
    /// Path-traced lanes: (lane, film).
    PathTraced(Vec<(usize, Film)>),
    /// Metropolis lanes and the pool's b.
    Metropolis {
        lanes: Vec<LaneTally>,
        bootstrap: NormalizationEstimate,
    },
    /// A reference shard's film.
    Reference(Film),
}

/// A part: its header and its sums.
#[derive(Clone, Debug, PartialEq)]
pub struct Part {
    pub header: PartHeader,
    pub data: PartData,
}

fn stats3(p: &ProposalStats) -> [u64; 3] {
    [p.proposed, p.accepted, p.rejected_zero]
}

fn proposal(v: [u64; 3]) -> ProposalStats {
    ProposalStats {
        proposed: v[0],
        accepted: v[1],
        rejected_zero: v[2],
    }
}

/// The report's names of proposals, which it holds as `&'static str`.
fn proposal_name(name: &str) -> Option<&'static str> {
    [
        "large step",
        "perturbation",
        "small step",
        "path perturbation",
    ]
    .into_iter()
    .find(|n| *n == name)
}

impl PartStats {
    /// A render's statistics from its report.
    pub fn of_report(report: &Report) -> PartStats {
        match report {
            Report::PathTraced(r) => PartStats::PathTraced {
                threads: r.threads,
                paths: r.paths,
                dropped_non_finite: r.dropped_non_finite,
                light_carrying: r.light_carrying_paths,
            },
            Report::Metropolis(r) => PartStats::Metropolis(MetropolisStats {
                method: r.method.to_string(),
                threads: r.threads,
                chains: r.chains,
                mutations: r.mutations,
                bootstrap_candidates: r.bootstrap.count,
                bootstrap_light_carrying: r.bootstrap_light_carrying,
                bootstrap_seconds: r.bootstrap_elapsed.as_secs_f64(),
                bootstrap_in_picture: r.bootstrap_in_picture,
                levels: r
                    .levels
                    .iter()
                    .map(|l| LevelStats {
                        glossiness: l.glossiness,
                        glossiness_scale: l.glossiness_scale,
                        max_angle: l.max_angle,
                        proposals: l
                            .proposals
                            .iter()
                            .map(|(n, p)| (n.to_string(), stats3(p)))
                            .collect(),
                    })
                    .collect(),
                swaps: r.swaps.iter().map(stats3).collect(),
                round_trips: r.round_trips,
                dropped_non_finite: r.dropped_non_finite,
            }),
        }
    }
}

/// Little-endian writing of the sums.
#[derive(Default)]
struct Bytes(Vec<u8>);

impl Bytes {
    fn u64(&mut self, v: u64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn f64(&mut self, v: f64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn estimate(&mut self, b: &NormalizationEstimate) {
        self.u64(b.count);
        self.f64(b.sum);
        self.f64(b.sum_sq);
    }
}

/// Reading them back; every read says what was cut short.
struct Reader<'a> {
    bytes: &'a [u8],
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize, what: &str) -> std::result::Result<&'a [u8], String> {
        if self.bytes.len() < n {
            return Err(format!("cut short in {what}"));
        }
        let (head, rest) = self.bytes.split_at(n);
        self.bytes = rest;
        Ok(head)
    }
    fn u64(&mut self, what: &str) -> std::result::Result<u64, String> {
        Ok(u64::from_le_bytes(
            self.take(8, what)?.try_into().expect("8 bytes"),
        ))
    }
    fn f64(&mut self, what: &str) -> std::result::Result<f64, String> {
        Ok(f64::from_bits(self.u64(what)?))
    }
    fn count(&mut self, what: &str, max: u64) -> std::result::Result<usize, String> {
        let n = self.u64(what)?;
        if n > max {
            return Err(format!(
                "truncated or damaged: {what} is {n}, more than the {max} there can be"
            ));
        }
        Ok(n as usize)
    }
    fn estimate(&mut self, what: &str) -> std::result::Result<NormalizationEstimate, String> {
        Ok(NormalizationEstimate {
            count: self.u64(what)?,
            sum: self.f64(what)?,
            sum_sq: self.f64(what)?,
        })
    }
}

fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

impl Part {
    /// A render shard's part from what it rendered.
    pub fn of_render(header: PartHeader, lanes: &Lanes) -> Part {
        let data = match lanes {
            Lanes::PathTraced(films) => PartData::PathTraced(films.clone()),
            Lanes::Metropolis { lanes, bootstrap } => PartData::Metropolis {
                lanes: lanes.clone(),
                bootstrap: bootstrap.normalization,
            },
        };
        Part { header, data }
    }

    pub fn to_bytes(&self) -> Vec<u8> {
        let json = serde_json::to_vec(&self.header).expect("a part header is plain data");
        let mut sums = Bytes::default();
        match &self.data {
            PartData::PathTraced(films) => {
                sums.u64(films.len() as u64);
                for (lane, film) in films {
                    sums.u64(*lane as u64);
                    let bytes = film.to_bytes();
                    sums.u64(bytes.len() as u64);
                    sums.0.extend_from_slice(&bytes);
                }
            }
            PartData::Metropolis { lanes, bootstrap } => {
                sums.estimate(bootstrap);
                sums.u64(lanes.len() as u64);
                for t in lanes {
                    sums.u64(t.lane as u64);
                    sums.u64(t.mutations);
                    sums.u64(t.steps);
                    sums.f64(t.pool_moves);
                    sums.u64(t.b.len() as u64);
                    for (chain, b) in &t.b {
                        sums.u64(*chain);
                        sums.estimate(b);
                    }
                    for px in t.film.sums() {
                        px.iter().for_each(|&v| sums.f64(v));
                    }
                    let independent = t.film.independent_sums();
                    sums.u64(independent.len() as u64);
                    for px in independent {
                        px.iter().for_each(|&v| sums.f64(v));
                    }
                }
            }
            PartData::Reference(film) => {
                let bytes = film.to_bytes();
                sums.u64(bytes.len() as u64);
                sums.0.extend_from_slice(&bytes);
            }
        }
        let mut out = Vec::with_capacity(32 + json.len() + sums.0.len());
        out.extend_from_slice(MAGIC);
        out.extend_from_slice(&(json.len() as u64).to_le_bytes());
        out.extend_from_slice(&json);
        out.extend_from_slice(&(sums.0.len() as u64).to_le_bytes());
        out.extend_from_slice(&sums.0);
        let hash = fnv1a(&out);
        out.extend_from_slice(&hash.to_le_bytes());
        out
    }

    /// Reads [`Part::to_bytes`]; the error says what is wrong with them.
    pub fn from_bytes(bytes: &[u8]) -> std::result::Result<Part, String> {
        if bytes.len() < 8 || &bytes[..8] != MAGIC {
            return Err(format!(
                "not a tempera part file of this version (its first bytes are not {})",
                String::from_utf8_lossy(MAGIC)
            ));
        }
        if bytes.len() < 32 {
            return Err("cut short (truncated?)".into());
        }
        let (body, hash) = bytes.split_at(bytes.len() - 8);
        let mut r = Reader { bytes: &body[8..] };
        let left = |r: &Reader| r.bytes.len() as u64;
        let json_len = r.count("the header's length in bytes", left(&r))?;
        let json = r.take(json_len, "the header").map_err(truncated)?;
        let sums_len = r.count("the sums' length in bytes", left(&r))?;
        let sums = r.take(sums_len, "the sums").map_err(truncated)?;
        if !r.bytes.is_empty() {
            return Err(format!("{} bytes too many after the sums", r.bytes.len()));
        }
        if fnv1a(body).to_le_bytes() != hash {
            return Err("damaged: its checksum does not match its content".into());
        }
        let header: PartHeader = serde_json::from_slice(json)
            .map_err(|e| format!("its header is not a part header: {e}"))?;
        let (w, h) = (header.width, header.height);
        let pixels = w as u64 * h as u64;
        if w == 0 || h == 0 || pixels > 1 << 32 {
            return Err(format!("its size {w}x{h} is not an image's"));
        }
        let mut r = Reader { bytes: sums };
        let film = |bytes: &[u8], what: &str| {
            Film::from_bytes(bytes)
                .filter(|f| (f.width(), f.height()) == (w, h))
                .ok_or_else(|| format!("{what} is not a {w}x{h} film"))
        };
        let data = match header.stats {
            PartStats::PathTraced { .. } => {
                let n = r.count("the lane count", 1 << 20)?;
                let mut films = Vec::with_capacity(n);
                for _ in 0..n {
                    let lane = r.count("a lane index", 1 << 20)?;
                    let len = r.count("a film's length", sums.len() as u64)?;
                    let f = film(r.take(len, "a film")?, &format!("lane {lane}'s film"))?;
                    films.push((lane, f));
                }
                PartData::PathTraced(films)
            }
            PartStats::Metropolis(_) => {
                let bootstrap = r.estimate("the bootstrap's b")?;
                let n = r.count("the lane count", 1 << 20)?;
                let mut lanes = Vec::with_capacity(n);
                for _ in 0..n {
                    let lane = r.count("a lane index", 1 << 20)?;
                    let mutations = r.u64("a lane's mutations")?;
                    let steps = r.u64("a lane's steps")?;
                    let pool_moves = r.f64("a lane's bootstrap samples")?;
                    if !(pool_moves >= 0.0 && pool_moves.is_finite()) {
                        return Err(format!(
                            "lane {lane}'s bootstrap samples count as {pool_moves} moves, not a \
                             finite number from 0"
                        ));
                    }
                    let chains = r.count("a lane's chain count", 1 << 24)?;
                    let mut b = Vec::with_capacity(chains);
                    for _ in 0..chains {
                        b.push((r.u64("a chain index")?, r.estimate("a chain's b")?));
                    }
                    let mut px = Vec::with_capacity(pixels as usize);
                    for _ in 0..pixels {
                        px.push([r.f64("a film")?, r.f64("a film")?, r.f64("a film")?]);
                    }
                    let independent = r.u64("a film's independent pixel count")?;
                    if independent != 0 && independent != pixels {
                        return Err(format!(
                            "lane {lane}'s film has {independent} pixels of independent samples, \
                             not 0 or {pixels}"
                        ));
                    }
                    let mut ind = Vec::with_capacity(independent as usize);
                    for _ in 0..independent {
                        ind.push([r.f64("a film")?, r.f64("a film")?, r.f64("a film")?]);
                    }
                    let film = SplatFilm::from_sums(w, h, px, ind).expect("w × h sums");
                    lanes.push(LaneTally {
                        lane,
                        film,
                        b,
                        mutations,
                        steps,
                        pool_moves,
                    });
                }
                PartData::Metropolis { lanes, bootstrap }
            }
            PartStats::Reference { .. } => {
                let len = r.count("the film's length", sums.len() as u64)?;
                PartData::Reference(film(r.take(len, "the film")?, "its film")?)
            }
        };
        if !r.bytes.is_empty() {
            return Err("its sums do not match its header".into());
        }
        if let PartData::PathTraced(l) = &data {
            check_lane_order(l.iter().map(|(lane, _)| *lane))?;
        }
        if let PartData::Metropolis { lanes, .. } = &data {
            check_lane_order(lanes.iter().map(|t| t.lane))?;
        }
        Ok(Part { header, data })
    }

    /// Writes the part to `path` atomically (temporary file, synced, then
    /// renamed over `path`).
    pub fn write(&self, path: &Path) -> Result<()> {
        let mut tmp = path.as_os_str().to_owned();
        tmp.push(format!(".tmp-{}", std::process::id()));
        let tmp = PathBuf::from(tmp);
        let written = std::fs::File::create(&tmp).and_then(|mut f| {
            f.write_all(&self.to_bytes())?;
            f.sync_all()
        });
        if let Err(e) = written {
            let _ = std::fs::remove_file(&tmp);
            return Err(Error::io(&tmp)(e));
        }
        std::fs::rename(&tmp, path).map_err(Error::io(path))
    }

    pub fn read(path: &Path) -> Result<Part> {
        let bytes = std::fs::read(path).map_err(Error::io(path))?;
        Part::from_bytes(&bytes).map_err(|why| Error::Part(format!("{}: {why}", path.display())))
    }
}

fn truncated(what: String) -> String {
    format!("{what} (truncated?)")
}

fn check_lane_order(lanes: impl Iterator<Item = usize>) -> std::result::Result<(), String> {
    let mut last = None;
    for lane in lanes {
        if last.is_some_and(|l| l >= lane) {
            return Err("its lanes are not in order".into());
        }
        last = Some(lane);
    }
    Ok(())
}

/// Parts of one render, checked to belong together.
pub struct Merged {
    pub header: PartHeader,
    /// Shards (indices) without a part.
    pub missing: Vec<u32>,
    /// Shards whose part was interrupted.
    pub interrupted: Vec<u32>,
}

/// Checks that `parts` are shards of one render (same kind, version,
/// scene, size, options and shard count, no shard twice), sorts them by
/// shard, and says which shards are missing; with `allow_missing` false a
/// missing shard is an error.
pub fn check_parts(parts: &mut [(PathBuf, Part)], allow_missing: bool) -> Result<Merged> {
    let Some((first_path, first)) = parts.first() else {
        return Err(Error::Part("no parts to merge".into()));
    };
    let (first_path, a) = (first_path.clone(), first.header.clone());
    for (path, part) in parts.iter() {
        let b = &part.header;
        let differ = |what: &str, x: &dyn std::fmt::Display, y: &dyn std::fmt::Display| {
            Error::Part(format!(
                "{} and {} are not parts of one render: {what} {x} in the first, {y} in the second",
                first_path.display(),
                path.display()
            ))
        };
        if a.kind != b.kind {
            let name = |k: PartKind| match k {
                PartKind::Render => "a render's part",
                PartKind::Reference => "a reference's part",
            };
            return Err(differ("kind:", &name(a.kind), &name(b.kind)));
        }
        if a.tempera != b.tempera {
            return Err(differ("made by tempera", &a.tempera, &b.tempera));
        }
        if a.scene_hash != b.scene_hash {
            return Err(differ(
                "scene (content hash)",
                &format!("{} ({})", a.scene, a.scene_hash),
                &format!("{} ({})", b.scene, b.scene_hash),
            ));
        }
        if (a.width, a.height) != (b.width, b.height) {
            return Err(differ(
                "resolution",
                &format!("{}x{}", a.width, a.height),
                &format!("{}x{}", b.width, b.height),
            ));
        }
        // The method first: parts of two methods differ in the options each
        // method defaults differently too, and the method is the news.
        let method = "method".to_string();
        let keys = std::iter::once(&method).chain(a.options.keys());
        for key in keys.chain(b.options.keys()) {
            let (x, y) = (a.options.get(key), b.options.get(key));
            if x != y {
                let show = |v: Option<&String>| v.cloned().unwrap_or_else(|| "(none)".into());
                return Err(differ(&format!("option {key}"), &show(x), &show(y)));
            }
        }
        if a.shard.count != b.shard.count {
            return Err(differ(
                "shards split differently: shard",
                &a.shard,
                &b.shard,
            ));
        }
    }
    parts.sort_by_key(|(_, p)| p.header.shard.index);
    for pair in parts.windows(2) {
        if pair[0].1.header.shard.index == pair[1].1.header.shard.index {
            return Err(Error::Part(format!(
                "shard {} is given twice: {} and {}",
                pair[0].1.header.shard,
                pair[0].0.display(),
                pair[1].0.display()
            )));
        }
    }
    let count = a.shard.count;
    let present: Vec<u32> = parts.iter().map(|(_, p)| p.header.shard.index).collect();
    let missing: Vec<u32> = (0..count).filter(|i| !present.contains(i)).collect();
    if !missing.is_empty() && !allow_missing {
        return Err(Error::Part(format!(
            "missing {} {} of {count} (no part given for {}); merge the others anyway with --allow-missing",
            if missing.len() == 1 {
                "shard"
            } else {
                "shards"
            },
            list(&missing),
            if missing.len() == 1 { "it" } else { "them" },
        )));
    }
    let interrupted = parts
        .iter()
        .filter(|(_, p)| p.header.interrupted)
        .map(|(_, p)| p.header.shard.index)
        .collect();
    Ok(Merged {
        header: a,
        missing,
        interrupted,
    })
}

/// `0, 2, 5`.
pub fn list(shards: &[u32]) -> String {
    shards
        .iter()
        .map(|i| i.to_string())
        .collect::<Vec<_>>()
        .join(", ")
}

/// The image and report of a render's parts (checked by [`check_parts`],
/// in shard order): every lane in lane order, as the single run combines
/// its threads'.
pub fn merge_render(parts: &[(PathBuf, Part)]) -> Result<(crate::image::Image, Report)> {
    let first = &parts[0].1.header;
    let pixels = first.width as u64 * first.height as u64;
    let seconds = parts
        .iter()
        .map(|(_, p)| p.header.seconds)
        .fold(0.0, f64::max);
    let elapsed = Duration::from_secs_f64(seconds);
    let mismatch = |path: &Path| {
        Error::Part(format!(
            "{}: its sums are not of the kind its header says",
            path.display()
        ))
    };
    match &first.stats {
        PartStats::PathTraced { threads, .. } => {
            let mut films = Vec::new();
            let (mut paths, mut dropped, mut carried) = (0, 0, 0);
            for (path, part) in parts {
                let (
                    PartData::PathTraced(f),
                    PartStats::PathTraced {
                        paths: p,
                        dropped_non_finite: d,
                        light_carrying: l,
                        ..
                    },
                ) = (&part.data, &part.header.stats)
                else {
                    return Err(mismatch(path));
                };
                films.extend(f.iter());
                paths += p;
                dropped += d;
                carried += l;
            }
            let film = super::path_traced::merge_lanes(films);
            let report = PathTracedReport {
                elapsed,
                paths,
                pixels,
                min_samples: film.min_samples(),
                threads: *threads,
                dropped_non_finite: dropped,
                light_carrying_paths: carried,
                interrupted: parts.iter().any(|(_, p)| p.header.interrupted),
            };
            Ok((film.resolve(), Report::PathTraced(report)))
        }
        PartStats::Metropolis(m0) => {
            let mut lanes = Vec::new();
            let mut bootstrap = None;
            let mut report = MetropolisReport {
                method: super::Method::ALL
                    .into_iter()
                    .find(|m| m.name() == m0.method)
                    .map_or("?", |m| m.name()),
                elapsed,
                mutations: 0,
                threads: m0.threads,
                chains: m0.chains,
                normalization: NormalizationEstimate::default(),
                bootstrap: NormalizationEstimate::default(),
                bootstrap_light_carrying: m0.bootstrap_light_carrying,
                bootstrap_elapsed: Duration::from_secs_f64(m0.bootstrap_seconds),
                bootstrap_in_picture: m0.bootstrap_in_picture,
                levels: Vec::new(),
                swaps: vec![ProposalStats::default(); m0.swaps.len()],
                // Neither is in a part: the merged report shows the
                // ladder's levels only.
                glossy_swaps: Vec::new(),
                sharp_swaps: None,
                // A merge shows the ladder's glossiness only.
                rough_weights: Vec::new(),
                round_trips: m0.round_trips.map(|_| 0),
                // Not kept in a part, as the sharp-vertex table is not.
                lineage: Vec::new(),
                arrivals: 0,
                ladder_warmup: None,
                dropped_non_finite: 0,
                large_steps: large_step_shares(&first.options),
                // Not in a part either: each shard's render warned of it.
                started_from_colder: Vec::new(),
            };
            for l in &m0.levels {
                let mut proposals = Vec::new();
                for (name, _) in &l.proposals {
                    let name = proposal_name(name).ok_or_else(|| {
                        Error::Part(format!(
                            "{}: unknown kind of proposal {name:?}",
                            parts[0].0.display()
                        ))
                    })?;
                    proposals.push((name, ProposalStats::default()));
                }
                report.levels.push(LevelReport {
                    glossiness: l.glossiness,
                    glossiness_scale: l.glossiness_scale,
                    max_angle: l.max_angle,
                    proposals,
                    // The shards' level estimates are not in the part.
                    b: None,
                });
            }
            for (path, part) in parts {
                let (
                    PartData::Metropolis {
                        lanes: l,
                        bootstrap: b,
                    },
                    PartStats::Metropolis(m),
                ) = (&part.data, &part.header.stats)
                else {
                    return Err(mismatch(path));
                };
                // Every shard draws the same pool; one that did not is not
                // a shard of this render (or of this tempera).
                if bootstrap.is_some_and(|first| first != *b) {
                    return Err(Error::Part(format!(
                        "{}: its bootstrap pool differs from {}'s, so it is not a shard of the same render",
                        path.display(),
                        parts[0].0.display()
                    )));
                }
                bootstrap = Some(*b);
                lanes.extend(l.iter());
                report.mutations += m.mutations;
                report.dropped_non_finite += m.dropped_non_finite;
                if let (Some(r), Some(add)) = (&mut report.round_trips, m.round_trips) {
                    *r += add;
                }
                if m.levels.len() != report.levels.len() || m.swaps.len() != report.swaps.len() {
                    return Err(mismatch(path));
                }
                for (level, add) in report.levels.iter_mut().zip(&m.levels) {
                    if add.proposals.len() != level.proposals.len() {
                        return Err(mismatch(path));
                    }
                    for ((_, p), (_, a)) in level.proposals.iter_mut().zip(&add.proposals) {
                        p.merge(&proposal(*a));
                    }
                }
                for (s, a) in report.swaps.iter_mut().zip(&m.swaps) {
                    s.merge(&proposal(*a));
                }
            }
            lanes.sort_by_key(|t| t.lane);
            let bootstrap = bootstrap.expect("at least one part");
            let (image, _, b, _) =
                super::metropolis::driver::combine_lanes(lanes, &bootstrap, pixels);
            report.normalization = b;
            report.bootstrap = bootstrap;
            Ok((image, Report::Metropolis(Box::new(report))))
        }
        PartStats::Reference { .. } => Err(Error::Part(format!(
            "{} is a reference's part: merge it into a reference (`tempera merge` does, given only reference parts)",
            parts[0].0.display()
        ))),
    }
}

/// The large-step shares a part's options record (`light-tracing`, and
/// `bidirectional` where used), `None` for a method without them.
fn large_step_shares(options: &BTreeMap<String, String>) -> Option<super::report::LargeStepShares> {
    let light_tracing = options.get("light-tracing")?.parse().ok()?;
    let bidirectional = options
        .get("bidirectional")
        .map_or(Some(0.0), |q| q.parse().ok())?;
    Some(super::report::LargeStepShares {
        light_tracing,
        bidirectional,
    })
}

/// A shard's header for a render with `options`, from its report.
#[allow(clippy::too_many_arguments)]
pub fn render_header(
    scene: &str,
    scene_hash: u64,
    (width, height): (u32, u32),
    shard: Shard,
    options: BTreeMap<String, String>,
    report: &Report,
    interrupted: bool,
) -> PartHeader {
    PartHeader {
        kind: PartKind::Render,
        tempera: env!("CARGO_PKG_VERSION").to_string(),
        scene: scene.to_string(),
        scene_hash: format!("{scene_hash:016x}"),
        width,
        height,
        shard,
        options,
        interrupted,
        seconds: report.elapsed().as_secs_f64(),
        stats: PartStats::of_report(report),
    }
}

/// Every option of `settings` that changes a render's result, as the part
/// records them (a shard's own index aside).
pub fn render_options(settings: &super::RenderSettings) -> BTreeMap<String, String> {
    use super::{Budget, SwapSchedule};
    let mut o = BTreeMap::new();
    let mut put = |k: &str, v: String| {
        o.insert(k.to_string(), v);
    };
    put("method", settings.method.name().into());
    put(
        "budget",
        match settings.budget {
            Budget::PerPixel(n) if settings.method.is_metropolis() => {
                format!("{n} mutations per pixel")
            }
            Budget::PerPixel(n) => format!("{n} samples per pixel"),
            Budget::Time(t) => format!("{} s", t.as_secs_f64()),
        },
    );
    put("threads", settings.threads.to_string());
    put("seed", settings.seed.to_string());
    put("max-length", settings.max_length.to_string());
    if settings.method.is_metropolis() {
        let m = &settings.metropolis;
        let or_default = |v: Option<String>| v.unwrap_or_else(|| "default".into());
        put(
            "chains",
            super::methods::metropolis_chains(settings).to_string(),
        );
        put("bootstrap", or_default(m.bootstrap.map(|b| b.to_string())));
        put("max-angle", or_default(m.max_angle.map(|a| a.to_string())));
        put(
            "large-step-probability",
            or_default(
                m.large_step_probability(settings.method)
                    .map(|p| p.to_string()),
            ),
        );
        put("levels", m.levels.name());
        put(
            "swaps",
            match m.swaps {
                SwapSchedule::RandomPair => "random",
                SwapSchedule::EvenOdd => "even-odd",
            }
            .into(),
        );
        put("perturbation", m.perturbation.name().into());
        put(
            "estimator",
            match m.estimator(settings.method) {
                super::Estimator::Level0 => "level0",
                super::Estimator::Mixture => "mixture",
                super::Estimator::MixtureCombined => "mixture-combined",
                super::Estimator::Combined => "combined",
            }
            .into(),
        );
        put("space", m.space.name().into());
        put("level0-moves", m.level0_moves(settings.method).to_string());
        put(
            "path-moves",
            m.path_moves_share(settings.method).to_string(),
        );
        put(
            "light-tracing",
            m.light_tracing_share(settings.method).to_string(),
        );
        // Only when used, so that parts written before the option existed
        // still merge with parts that do not use it.
        let reconnection = m.reconnection_share(settings.method);
        if reconnection > 0.0 {
            put("reconnection", reconnection.to_string());
        }
        if m.caustic > 0.0 {
            put("caustic", m.caustic.to_string());
        }
        let bidirectional = m.bidirectional_share(settings.method);
        if bidirectional > 0.0 {
            put("bidirectional", bidirectional.to_string());
        }
        // Likewise only when not the default.
        if m.independent == super::Independent::NextEvent {
            put("independent", "next-event".into());
        }
        // The weight used, given or by default: parts weighed apart must
        // not merge. Written only when not Kelemen's 1, so that parts that
        // weigh by 1 still merge with parts written before the option.
        let chain_weight = m.chain_weight(settings.method);
        if chain_weight != 1.0 {
            put("chain-weight", chain_weight.to_string());
        }
        // The bootstrap's paths change the weights of every lane: parts
        // that took them and parts that dropped them must not merge.
        // Written only when dropped, so that parts of the default still
        // merge with parts written before the option.
        if m.combines_large_steps(settings.method) && !m.splats_bootstrap(settings.method) {
            put(
                "bootstrap-samples",
                super::BootstrapSamples::Discard.name().into(),
            );
        }
    }
    o
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{Vec2, Vec3};
    use tempera_kernel::Splat;

    fn header(stats: PartStats) -> PartHeader {
        PartHeader {
            kind: PartKind::Render,
            tempera: "0".into(),
            scene: "s".into(),
            scene_hash: "0123".into(),
            width: 3,
            height: 2,
            shard: Shard { index: 1, count: 2 },
            options: BTreeMap::from([("seed".into(), "1".into())]),
            interrupted: false,
            seconds: 0.5,
            stats,
        }
    }

    fn metropolis_part() -> Part {
        let mut film = SplatFilm::new(3, 2);
        film.splat(Vec2::new(1.5, 0.5), Vec3::new(0.1, -0.0, f32::MIN_POSITIVE));
        let b = NormalizationEstimate {
            count: 3,
            sum: 0.1 + 0.2,
            sum_sq: 1e-300,
        };
        Part {
            header: header(PartStats::Metropolis(MetropolisStats {
                method: "mlt".into(),
                threads: 2,
                chains: 2,
                mutations: 5,
                bootstrap_candidates: 3,
                bootstrap_light_carrying: 1,
                bootstrap_seconds: 0.1,
                bootstrap_in_picture: 3,
                levels: vec![],
                swaps: vec![],
                round_trips: None,
                dropped_non_finite: 0,
            })),
            data: PartData::Metropolis {
                lanes: vec![LaneTally {
                    lane: 1,
                    film,
                    b: vec![(1, b)],
                    mutations: 5,
                    steps: 4,
                    pool_moves: 0.1 + 0.2,
                }],
                bootstrap: b,
            },
        }
    }

    #[test]
    fn parts_round_trip_to_the_bit_and_every_cut_or_flip_is_refused() {
        let mut film = Film::new(3, 2);
        film.add_sample(4, Vec3::new(1.0, 2.0, 3.0));
        let parts = [
            metropolis_part(),
            Part {
                header: header(PartStats::PathTraced {
                    threads: 2,
                    paths: 1,
                    dropped_non_finite: 0,
                    light_carrying: 1,
                }),
                data: PartData::PathTraced(vec![(1, film.clone())]),
            },
            Part {
                header: PartHeader {
                    kind: PartKind::Reference,
                    ..header(PartStats::Reference { passes: 1 })
                },
                data: PartData::Reference(film),
            },
        ];
        for part in parts {
            let bytes = part.to_bytes();
            assert_eq!(Part::from_bytes(&bytes).as_ref(), Ok(&part));
            for cut in 0..bytes.len() {
                assert!(Part::from_bytes(&bytes[..cut]).is_err(), "cut at {cut}");
            }
            for i in (0..bytes.len()).step_by(7) {
                let mut flipped = bytes.clone();
                flipped[i] ^= 0x10;
                assert!(Part::from_bytes(&flipped).is_err(), "flip at {i}");
            }
        }
    }
}
