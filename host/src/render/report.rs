//! What a render tells its user: the summary on the terminal and, for the
//! Metropolis methods, the same numbers as JSON (`--stats-json`) for
//! scripts.

use super::metropolis::warmup::{LadderCut, LadderFeedback, LadderWarmup};
use serde::Serialize;
use serde::ser::{SerializeMap, Serializer};
use std::fmt::Write;
use std::time::Duration;
use tempera_kernel::{GlossySwapStats, NormalizationEstimate, ProposalStats, SHARP_CLASSES};

/// A finished render's account of itself.
#[derive(Clone, Debug)]
pub enum Report {
    PathTraced(PathTracedReport),
    /// Boxed: its tables make it several times the path tracer's report.
    Metropolis(Box<MetropolisReport>),
}

impl Report {
    /// What the user should know about a render that succeeded: for the
    /// path tracer, that no sample carried light (the image is black), the
    /// finding on which the Metropolis methods' bootstrap refuses to start
    /// (in the same words); those reach here only with light.
    pub fn warning(&self) -> Option<String> {
        match self {
            Report::PathTraced(r) if r.paths > 0 && r.light_carrying_paths == 0 => Some(format!(
                "the path tracer found no light-carrying path in {} camera paths ({:.1} s), \
                 the image is black: either no emitter is reachable from the camera within the \
                 path-length limit (--max-length), or such paths are rarer than that; try a \
                 larger --spp or a longer --time",
                r.paths,
                r.elapsed.as_secs_f64()
            )),
            Report::Metropolis(r) if !r.started_from_colder.is_empty() => {
                let levels: Vec<String> = r
                    .started_from_colder
                    .iter()
                    .map(|k| k.to_string())
                    .collect();
                Some(format!(
                    "the bootstrap's draws at level(s) {} of the ladder carried too little light \
                     to start every chain there; those chains started from the colder level's \
                     starts (valid, with more start-up bias): at the relaxed glossiness less \
                     light reaches the camera than at level 0 (docs/method.md §8, \"Where the \
                     ladder breaks\"); a larger --bootstrap, --levels feedback or fewer --levels \
                     give those levels starts of their own",
                    levels.join(", ")
                ))
            }
            _ => None,
        }
    }

    /// The terminal summary, one line or table row per `\n`.
    pub fn summary(&self) -> String {
        match self {
            Report::PathTraced(r) => r.summary(),
            Report::Metropolis(r) => r.summary(),
        }
    }

    /// The statistics as a JSON document (Metropolis methods only).
    pub fn json(&self) -> Option<String> {
        match self {
            Report::PathTraced(_) => None,
            Report::Metropolis(r) => Some(r.json()),
        }
    }

    /// Wall time, a Metropolis method's bootstrap included.
    pub fn elapsed(&self) -> Duration {
        match self {
            Report::PathTraced(r) => r.elapsed,
            Report::Metropolis(r) => r.elapsed,
        }
    }

    /// Paths traced (path tracing) or mutations made (sweeps, for REMLT).
    pub fn work(&self) -> u64 {
        match self {
            Report::PathTraced(r) => r.paths,
            Report::Metropolis(r) => r.mutations,
        }
    }
}

/// Contributions dropped for being NaN or infinite: a scene or kernel bug
/// worth a line of its own.
fn dropped_warning(s: &mut String, dropped: u64) {
    if dropped > 0 {
        let _ = writeln!(
            s,
            "warning: {dropped} NaN or infinite contributions were dropped"
        );
    }
}

#[derive(Clone, Debug)]
pub struct PathTracedReport {
    pub elapsed: Duration,
    /// Camera paths traced (one per pixel sample).
    pub paths: u64,
    pub pixels: u64,
    /// The fewest samples any pixel got.
    pub min_samples: u64,
    pub threads: usize,
    pub dropped_non_finite: u64,
    /// Camera paths whose estimate was not zero.
    pub light_carrying_paths: u64,
    pub interrupted: bool,
}

impl PathTracedReport {
    pub fn paths_per_second(&self) -> f64 {
        self.paths as f64 / self.elapsed.as_secs_f64().max(1e-9)
    }

    fn summary(&self) -> String {
        let mut s = format!(
            "done in {:.2} s: {} paths ({:.1} per pixel, min {}), {:.0} paths/s ({:.0} per thread)\n",
            self.elapsed.as_secs_f64(),
            self.paths,
            self.paths as f64 / self.pixels as f64,
            self.min_samples,
            self.paths_per_second(),
            self.paths_per_second() / self.threads as f64,
        );
        dropped_warning(&mut s, self.dropped_non_finite);
        if self.interrupted && self.min_samples == 0 {
            s += "note: the render was interrupted before every pixel had a sample; those pixels are black\n";
        }
        s
    }
}

/// One level of a Metropolis render (MLT and PSSMLT have one).
#[derive(Clone, Debug)]
pub struct LevelReport {
    /// n_k, `None` for a scene without glossy material (or PSSMLT).
    pub glossiness: Option<f32>,
    pub glossiness_scale: f32,
    /// Largest perturbation angle, `None` where it does not apply (PSSMLT,
    /// per-vertex sizes).
    pub max_angle: Option<f32>,
    pub proposals: Vec<(&'static str, ProposalStats)>,
    /// b_k as the mixture estimator weighs the level by (the bootstrap's
    /// candidates at level k and every chain's large steps there), `None`
    /// for the paper's estimator.
    pub b: Option<NormalizationEstimate>,
}

#[derive(Clone, Debug)]
pub struct MetropolisReport {
    pub method: &'static str,
    pub elapsed: Duration,
    pub mutations: u64,
    pub threads: usize,
    pub chains: usize,
    pub normalization: NormalizationEstimate,
    pub bootstrap: NormalizationEstimate,
    /// Bootstrap candidates that carried light, and the bootstrap's wall
    /// time (part of `elapsed`).
    pub bootstrap_light_carrying: u64,
    pub bootstrap_elapsed: Duration,
    /// Bootstrap draws whose light joined the picture as independent
    /// samples (docs/method.md §23).
    pub bootstrap_in_picture: u64,
    pub levels: Vec<LevelReport>,
    /// Between levels k and k + 1 (replica exchange only).
    pub swaps: Vec<ProposalStats>,
    /// Of those, the attempts where a path has a glossy vertex (empty when
    /// not known, as after a merge).
    pub glossy_swaps: Vec<GlossySwapStats>,
    /// The 0<->1 attempts by the sharp vertices of level 0's path (rows)
    /// and level 1's (columns), `None` with one level or after a merge
    /// (docs/method.md §17).
    pub sharp_swaps: Option<Box<SharpSwaps>>,
    /// A blended ladder's rough-lobe weight per level (empty otherwise:
    /// the paper's levels scale the glossiness).
    pub rough_weights: Vec<f32>,
    pub round_trips: Option<u64>,
    /// Level 0's moves by the origin of their path, level 0 first
    /// (docs/method.md §19); empty with one level or after a merge.
    pub lineage: Vec<u64>,
    /// Swaps that brought level 0 a path of a relaxed origin.
    pub arrivals: u64,
    /// How a warm-up chose the ladder (`--levels feedback`, `--levels
    /// bright`).
    pub ladder_warmup: Option<Box<LadderWarmup>>,
    /// Summarized, not in the JSON (whose fields scripts already read).
    pub dropped_non_finite: u64,
    /// The techniques' shares of the large steps (mlt, remlt; `None` for
    /// PSSMLT, whose large steps are path-traced vectors).
    pub large_steps: Option<LargeStepShares>,
    /// Relaxed levels whose chains (some or all) start from the colder
    /// level's starts: their own bootstrap draws carried too little light.
    pub started_from_colder: Vec<usize>,
}

/// `EnsembleStats::sharp_swaps`: [level 0's path's class][level 1's].
pub type SharpSwaps = [[GlossySwapStats; SHARP_CLASSES]; SHARP_CLASSES];

/// How an mlt or remlt chain draws its large steps: the shares of light
/// tracing and of the connection technique; the camera generator draws
/// the rest.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LargeStepShares {
    pub light_tracing: f32,
    pub bidirectional: f32,
}

impl LargeStepShares {
    /// The camera generator's share.
    pub fn camera(&self) -> f32 {
        1.0 - self.light_tracing - self.bidirectional
    }
}

/// `n` and `noun`, plural unless n is 1 ("1 thread", "64 chains").
pub fn count(n: u64, noun: &str) -> String {
    if n == 1 {
        format!("1 {noun}")
    } else {
        format!("{n} {noun}s")
    }
}

fn rate(p: &ProposalStats) -> String {
    format!("{:.2}%", 100.0 * p.acceptance_rate())
}

/// The glossy attempts and their mean acceptance, `-` when not known.
fn glossy_columns(g: Option<&GlossySwapStats>) -> String {
    match g {
        Some(g) if g.attempts > 0 => format!(
            "{:>12} {:>8}",
            g.attempts,
            format!("{:.2}%", 100.0 * g.rate())
        ),
        Some(g) => format!("{:>12} {:>8}", g.attempts, "-"),
        None => format!("{:>12} {:>8}", "-", "-"),
    }
}

fn glossiness_list(ns: &[f32]) -> String {
    let ns: Vec<String> = ns.iter().map(|n| format!("{n:.4}")).collect();
    ns.join(" ")
}

/// The 0<->1 swaps by sharp vertices: attempts and mean acceptance per
/// pair of classes, `-` where there were none.
fn sharp_summary(s: &mut String, table: &SharpSwaps) {
    let class = |i: usize| {
        if i + 1 == SHARP_CLASSES {
            format!("{i}+")
        } else {
            i.to_string()
        }
    };
    let _ = writeln!(
        s,
        "0<->1 swaps by sharp vertices (glossy lobe above diffuse), attempts and mean a:"
    );
    let header: Vec<String> = (0..SHARP_CLASSES)
        .map(|j| format!("{:>20}", format!("level 1: {}", class(j))))
        .collect();
    let _ = writeln!(s, "{:>12}{}", "", header.join(""));
    for (i, row) in table.iter().enumerate() {
        let cells: Vec<String> = row
            .iter()
            .map(|g| {
                let cell = if g.attempts > 0 {
                    format!("{} {:.2e}", g.attempts, g.rate())
                } else {
                    "-".into()
                };
                format!("{cell:>20}")
            })
            .collect();
        let _ = writeln!(
            s,
            "{:>12}{}",
            format!("level 0: {}", class(i)),
            cells.join("")
        );
    }
}

/// The summary's account of `--levels feedback`.
fn feedback_summary(s: &mut String, f: &LadderFeedback) {
    let rates: Vec<String> = (f.glossy_swaps.iter())
        .map(|g| {
            if g.attempts > 0 {
                format!("{:.3}", g.rate())
            } else {
                "-".into()
            }
        })
        .collect();
    let _ = writeln!(
        s,
        "ladder by feedback (glossy swap target {:.3}): warm-up of {} in {} ({:.2} s, not splatted) on {} n = {}",
        f.target,
        count(f.sweeps, "sweep"),
        count(f.ensembles as u64, "ensemble"),
        f.elapsed.as_secs_f64(),
        count(f.measured_on.len() as u64, "level"),
        glossiness_list(&f.measured_on),
    );
    let _ = writeln!(
        s,
        "  measured glossy swap rates per pair: {}",
        rates.join(" ")
    );
    let _ = writeln!(
        s,
        "  chose {} n = {} (predicted glossy swap rate {:.3})",
        count(f.chosen.len() as u64, "level"),
        glossiness_list(&f.chosen),
        f.predicted_rate,
    );
}

/// The summary's account of `--levels bright`.
fn cut_summary(s: &mut String, c: &LadderCut) {
    let b0 = c.b.first().map_or(f64::NAN, NormalizationEstimate::mean);
    let shares: Vec<String> = (c.b.iter())
        .map(|b| format!("{:.3}±{:.3}", b.mean() / b0, b.standard_error() / b0))
        .collect();
    let _ = writeln!(
        s,
        "ladder cut where dark (b_k + 2 standard errors below {:.2} b_0 to the top): probe of {} at level 0 ({:.2} s, not splatted) on {} n = {}",
        c.share,
        count(c.candidates, "path"),
        c.elapsed.as_secs_f64(),
        count(c.measured_on.len() as u64, "level"),
        glossiness_list(&c.measured_on),
    );
    if c.measured_on.len() < 2 {
        let _ = writeln!(s, "  one level: nothing to cut");
    } else if c.b.is_empty() {
        let _ = writeln!(s, "  no light-carrying path: kept the paper's ladder");
    } else {
        let _ = writeln!(s, "  b_k / b_0 per level: {}", shares.join(" "));
    }
    let _ = writeln!(
        s,
        "  kept {} n = {}",
        count(c.kept as u64, "level"),
        glossiness_list(&c.measured_on[..c.kept.min(c.measured_on.len())]),
    );
}

impl MetropolisReport {
    fn summary(&self) -> String {
        let secs = self.elapsed.as_secs_f64().max(1e-9);
        let mut s = String::new();
        let per_s = self.mutations as f64 / secs;
        let _ = writeln!(
            s,
            "done in {:.2} s: {}, {per_s:.0} mutations/s ({:.0} per thread), {}",
            self.elapsed.as_secs_f64(),
            count(self.mutations, "mutation"),
            per_s / self.threads as f64,
            count(self.chains as u64, "chain"),
        );
        let (b, boot) = (&self.normalization, &self.bootstrap);
        let _ = writeln!(
            s,
            "b = {:.6e} ± {:.2e} (relative {:.3}%); bootstrap: {} paths ({} light-carrying) in {:.2} s gave {:.6e} ± {:.3}%",
            b.mean(),
            b.standard_error(),
            100.0 * b.relative_standard_error(),
            boot.count,
            self.bootstrap_light_carrying,
            self.bootstrap_elapsed.as_secs_f64(),
            boot.mean(),
            100.0 * boot.relative_standard_error(),
        );
        if self.bootstrap_in_picture > 0 {
            let _ = writeln!(
                s,
                "the bootstrap's first {} paths are in the picture too, as independent samples weighed as the large steps are",
                self.bootstrap_in_picture
            );
        }
        if let Some(l) = &self.large_steps {
            let _ = writeln!(
                s,
                "large steps drawn from the camera {:.2}, by light tracing {:.2}, by connections {:.2} (each level; the large-step rows count all three)",
                l.camera(),
                l.light_tracing,
                l.bidirectional,
            );
        }
        let multi = self.levels.len() > 1;
        if !self.rough_weights.is_empty() {
            let w: Vec<String> = self.rough_weights.iter().map(|w| format!("{w}")).collect();
            let _ = writeln!(
                s,
                "blended ladder: level k is (1 - w_k) of the real lobe and w_k of the lobe at its \
                 glossiness, w = {} (docs/method.md §18)",
                w.join(" ")
            );
        }
        let _ = writeln!(
            s,
            "{:>5} {:>12} {:>10} {:>11}  {:<17} {:>12} {:>12} {:>8} {:>13}",
            "level",
            "glossiness",
            "scale",
            "max angle",
            "proposal",
            "proposed",
            "accepted",
            "rate",
            "rejected f=0"
        );
        for (k, level) in self.levels.iter().enumerate() {
            for (i, (name, p)) in level.proposals.iter().enumerate() {
                let head = if i == 0 {
                    format!(
                        "{k:>5} {:>12} {:>10} {:>11}",
                        level.glossiness.map_or("-".into(), |n| format!("{n:.4}")),
                        format!("{:.3e}", level.glossiness_scale),
                        level.max_angle.map_or("-".into(), |a| format!("{a:.3e}")),
                    )
                } else {
                    format!("{:>5} {:>12} {:>10} {:>11}", "", "", "", "")
                };
                let _ = writeln!(
                    s,
                    "{head}  {name:<17} {:>12} {:>12} {:>8} {:>13}",
                    p.proposed,
                    p.accepted,
                    rate(p),
                    p.rejected_zero
                );
            }
        }
        if multi {
            let _ = writeln!(
                s,
                "{:>9} {:>12} {:>12} {:>8} {:>12} {:>8}",
                "swap", "proposed", "accepted", "rate", "glossy", "mean a"
            );
            for (k, p) in self.swaps.iter().enumerate() {
                let _ = writeln!(
                    s,
                    "{:>9} {:>12} {:>12} {:>8} {}",
                    format!("{k}<->{}", k + 1),
                    p.proposed,
                    p.accepted,
                    rate(p),
                    glossy_columns(self.glossy_swaps.get(k)),
                );
            }
        }
        if let Some(table) = &self.sharp_swaps {
            sharp_summary(&mut s, table);
        }
        if let Some(w) = &self.ladder_warmup {
            if let Some(f) = &w.feedback {
                feedback_summary(&mut s, f);
            }
            if let Some(c) = &w.cut {
                cut_summary(&mut s, c);
            }
        }
        if self.levels.iter().any(|l| l.b.is_some()) {
            let _ = writeln!(
                s,
                "{:>5} {:>14} {:>11}  (mixture estimator's weights)",
                "level", "b_k", "± (rel.)"
            );
            for (k, level) in self.levels.iter().enumerate() {
                if let Some(b) = level.b {
                    let _ = writeln!(
                        s,
                        "{k:>5} {:>14.6e} {:>10.3}%",
                        b.mean(),
                        100.0 * b.relative_standard_error()
                    );
                }
            }
        }
        if let Some(r) = self.round_trips {
            let per_second = r as f64 / self.elapsed.as_secs_f64().max(1e-9);
            let _ = writeln!(
                s,
                "round trips (top level down to level 0): {r} ({per_second:.1} per second)"
            );
        }
        let moves: u64 = self.lineage.iter().sum();
        if moves > 0 {
            let shares: Vec<String> = (self.lineage.iter())
                .map(|&n| format!("{:.2}%", 100.0 * n as f64 / moves as f64))
                .collect();
            let _ = writeln!(
                s,
                "level 0's moves by the hottest level that changed their path (level 0 first): {} ({} arrivals by swap)",
                shares.join(" "),
                self.arrivals
            );
        }
        dropped_warning(&mut s, self.dropped_non_finite);
        s
    }

    /// The same numbers as a JSON object. serde_json writes a NaN or an
    /// infinity (b's standard error before two samples, say) as `null` and
    /// escapes any name, so the document is valid whatever the numbers.
    pub fn json(&self) -> String {
        let report = JsonReport {
            method: self.method,
            seconds: self.elapsed.as_secs_f64(),
            mutations: self.mutations,
            threads: self.threads,
            chains: self.chains,
            b: (&self.normalization).into(),
            bootstrap: JsonBootstrap {
                estimate: (&self.bootstrap).into(),
                light_carrying: self.bootstrap_light_carrying,
                seconds: self.bootstrap_elapsed.as_secs_f64(),
                in_picture: self.bootstrap_in_picture,
            },
            levels: (self.levels.iter().enumerate())
                .map(|(k, l)| JsonLevel {
                    level: k,
                    glossiness: l.glossiness.map(f64::from),
                    glossiness_scale: l.glossiness_scale.into(),
                    max_angle: l.max_angle.map(f64::from),
                    b: l.b.as_ref().map(JsonEstimate::from),
                    proposals: JsonProposals(&l.proposals),
                })
                .collect(),
            swaps: (self.swaps.iter().enumerate())
                .map(|(k, p)| JsonSwap {
                    pair: [k, k + 1],
                    stats: p.into(),
                    glossy: self.glossy_swaps.get(k).map(JsonGlossy::from),
                })
                .collect(),
            round_trips: self.round_trips,
            level0_moves_by_origin: (!self.lineage.is_empty()).then(|| JsonLineage {
                moves: self.lineage.clone(),
                arrivals: self.arrivals,
            }),
            sharp_swaps: self.sharp_swaps.as_ref().map(|t| {
                t.iter()
                    .map(|row| row.iter().map(JsonGlossy::from).collect())
                    .collect()
            }),
            rough_weights: self.rough_weights.clone(),
            large_steps: self.large_steps.map(|l| JsonLargeSteps {
                camera: l.camera().into(),
                light_tracing: l.light_tracing.into(),
                bidirectional: l.bidirectional.into(),
            }),
            ladder_feedback: (self.ladder_warmup.as_deref())
                .and_then(|w| w.feedback.as_ref())
                .map(|f| JsonFeedback {
                    target: f.target,
                    sweeps: f.sweeps,
                    ensembles: f.ensembles,
                    seconds: f.elapsed.as_secs_f64(),
                    measured_on: f.measured_on.iter().map(|&n| n.into()).collect(),
                    glossy_swaps: f.glossy_swaps.iter().map(JsonGlossy::from).collect(),
                    chosen: f.chosen.iter().map(|&n| n.into()).collect(),
                    predicted_rate: f.predicted_rate,
                }),
            ladder_cut: (self.ladder_warmup.as_deref())
                .and_then(|w| w.cut.as_ref())
                .map(|c| JsonCut {
                    share: c.share,
                    candidates: c.candidates,
                    seconds: c.elapsed.as_secs_f64(),
                    measured_on: c.measured_on.iter().map(|&n| n.into()).collect(),
                    b: c.b.iter().map(JsonEstimate::from).collect(),
                    kept: c.kept,
                }),
        };
        let mut json = serde_json::to_string_pretty(&report)
            .expect("the report holds only numbers, strings and lists");
        json.push('\n');
        json
    }
}

// The JSON's shape, as scripts have read it since it was written by hand;
// the f32 fields are widened to f64 as they were then.

#[derive(Serialize)]
struct JsonReport<'a> {
    method: &'a str,
    seconds: f64,
    mutations: u64,
    threads: usize,
    chains: usize,
    b: JsonEstimate,
    bootstrap: JsonBootstrap,
    levels: Vec<JsonLevel<'a>>,
    swaps: Vec<JsonSwap>,
    round_trips: Option<u64>,
    /// Level 0's moves by the hottest level that changed their path
    /// (level 0 first), and the swaps that brought such paths.
    #[serde(skip_serializing_if = "Option::is_none")]
    level0_moves_by_origin: Option<JsonLineage>,
    /// `sharp_swaps[i][j]`: the 0<->1 attempts whose level-0 path had i
    /// sharp vertices and level-1 path j (the last class: that many or
    /// more).
    #[serde(skip_serializing_if = "Option::is_none")]
    sharp_swaps: Option<Vec<Vec<JsonGlossy>>>,
    /// A blended ladder's rough-lobe weights, level 0 first.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    rough_weights: Vec<f32>,
    #[serde(skip_serializing_if = "Option::is_none")]
    large_steps: Option<JsonLargeSteps>,
    #[serde(skip_serializing_if = "Option::is_none")]
    ladder_feedback: Option<JsonFeedback>,
    #[serde(skip_serializing_if = "Option::is_none")]
    ladder_cut: Option<JsonCut>,
}

#[derive(Serialize)]
struct JsonLineage {
    moves: Vec<u64>,
    arrivals: u64,
}

#[derive(Serialize)]
struct JsonCut {
    share: f64,
    candidates: u64,
    seconds: f64,
    measured_on: Vec<f64>,
    /// b_k per level measured on, pooled over every level's draws.
    b: Vec<JsonEstimate>,
    kept: usize,
}

/// The techniques' shares of the large steps.
#[derive(Serialize)]
struct JsonLargeSteps {
    camera: f64,
    light_tracing: f64,
    bidirectional: f64,
}

#[derive(Serialize)]
struct JsonFeedback {
    target: f64,
    sweeps: u64,
    ensembles: usize,
    seconds: f64,
    measured_on: Vec<f64>,
    glossy_swaps: Vec<JsonGlossy>,
    chosen: Vec<f64>,
    predicted_rate: f64,
}

/// Swap attempts where a path has a glossy vertex.
#[derive(Serialize)]
struct JsonGlossy {
    attempts: u64,
    /// NaN (`null`) before the first attempt.
    mean_acceptance: f64,
}

impl From<&GlossySwapStats> for JsonGlossy {
    fn from(g: &GlossySwapStats) -> Self {
        JsonGlossy {
            attempts: g.attempts,
            mean_acceptance: g.rate(),
        }
    }
}

#[derive(Serialize)]
struct JsonBootstrap {
    #[serde(flatten)]
    estimate: JsonEstimate,
    light_carrying: u64,
    seconds: f64,
    in_picture: u64,
}

#[derive(Serialize)]
struct JsonEstimate {
    mean: f64,
    standard_error: f64,
    samples: u64,
}

impl From<&NormalizationEstimate> for JsonEstimate {
    fn from(b: &NormalizationEstimate) -> Self {
        JsonEstimate {
            mean: b.mean(),
            standard_error: b.standard_error(),
            samples: b.count,
        }
    }
}

#[derive(Serialize)]
struct JsonLevel<'a> {
    level: usize,
    glossiness: Option<f64>,
    glossiness_scale: f64,
    max_angle: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    b: Option<JsonEstimate>,
    /// Each proposal under its own name, beside the level's fields.
    #[serde(flatten)]
    proposals: JsonProposals<'a>,
}

/// Proposal statistics by name, in the level's order (a map type would
/// sort them).
struct JsonProposals<'a>(&'a [(&'static str, ProposalStats)]);

impl Serialize for JsonProposals<'_> {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let mut map = serializer.serialize_map(Some(self.0.len()))?;
        for (name, p) in self.0 {
            map.serialize_entry(name, &JsonProposal::from(p))?;
        }
        map.end()
    }
}

#[derive(Serialize)]
struct JsonSwap {
    pair: [usize; 2],
    stats: JsonProposal,
    #[serde(skip_serializing_if = "Option::is_none")]
    glossy: Option<JsonGlossy>,
}

#[derive(Serialize)]
struct JsonProposal {
    proposed: u64,
    accepted: u64,
    rejected_zero: u64,
    acceptance_rate: f64,
}

impl From<&ProposalStats> for JsonProposal {
    fn from(p: &ProposalStats) -> Self {
        JsonProposal {
            proposed: p.proposed,
            accepted: p.accepted,
            rejected_zero: p.rejected_zero,
            acceptance_rate: p.acceptance_rate(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::Value;

    #[test]
    fn json_is_valid_for_odd_values_and_names() {
        let p = ProposalStats {
            proposed: 10,
            accepted: 3,
            rejected_zero: 1,
        };
        let r = MetropolisReport {
            method: "remlt",
            elapsed: Duration::from_millis(1500),
            mutations: 10,
            threads: 2,
            chains: 4,
            normalization: NormalizationEstimate::default(),
            bootstrap: NormalizationEstimate::default(),
            bootstrap_light_carrying: 0,
            bootstrap_elapsed: Duration::ZERO,
            bootstrap_in_picture: 0,
            levels: [1000.0, 2.0]
                .iter()
                .map(|&n| LevelReport {
                    glossiness: Some(n),
                    glossiness_scale: n / 1000.0,
                    max_angle: Some(f32::INFINITY),
                    proposals: vec![
                        ("large step", p),
                        ("a \"quoted\"\\name", ProposalStats::default()),
                    ],
                    b: None,
                })
                .collect(),
            swaps: vec![p],
            glossy_swaps: vec![GlossySwapStats {
                attempts: 4,
                acceptance: 1.0,
            }],
            sharp_swaps: Some(Box::new(
                [[GlossySwapStats {
                    attempts: 2,
                    acceptance: 0.5,
                }; SHARP_CLASSES]; SHARP_CLASSES],
            )),
            rough_weights: vec![0.0, 0.5],
            round_trips: Some(2),
            lineage: vec![300, 100],
            arrivals: 3,
            ladder_warmup: Some(Box::new(LadderWarmup {
                feedback: Some(LadderFeedback {
                    target: 0.3,
                    sweeps: 8,
                    ensembles: 2,
                    measured_on: vec![1000.0, 31.6, 2.0],
                    swaps: vec![p, p],
                    glossy_swaps: vec![GlossySwapStats::default(); 2],
                    chosen: vec![1000.0, 2.0],
                    predicted_rate: f64::NAN,
                    elapsed: Duration::from_millis(20),
                }),
                cut: Some(LadderCut {
                    share: 0.5,
                    measured_on: vec![1000.0, 31.6, 2.0],
                    b: [2.0, 1.8, 0.2]
                        .iter()
                        .map(|&w| {
                            let mut b = NormalizationEstimate::default();
                            b.add(w);
                            b
                        })
                        .collect(),
                    candidates: 65536,
                    kept: 2,
                    elapsed: Duration::from_millis(30),
                }),
            })),
            dropped_non_finite: 0,
            large_steps: Some(LargeStepShares {
                light_tracing: 0.25,
                bidirectional: 0.5,
            }),
            started_from_colder: vec![7, 9],
        };
        let warning = Report::Metropolis(Box::new(r.clone()))
            .warning()
            .expect("a warning");
        assert!(warning.contains("level(s) 7, 9 of the ladder"), "{warning}");
        let j: Value = serde_json::from_str(&r.json()).expect("valid JSON");
        assert_eq!(j["large_steps"]["camera"], 0.25);
        assert_eq!(j["large_steps"]["bidirectional"], 0.5);
        assert_eq!(j["method"], "remlt");
        assert_eq!(j["seconds"], 1.5);
        assert_eq!(j["b"]["standard_error"], Value::Null);
        assert_eq!(j["b"]["samples"], 0);
        assert_eq!(j["swaps"][0]["pair"], serde_json::json!([0, 1]));
        assert_eq!(j["swaps"][0]["stats"]["accepted"], 3);
        assert_eq!(j["round_trips"], 2);
        assert_eq!(j["level0_moves_by_origin"]["moves"][1], 100);
        assert_eq!(j["level0_moves_by_origin"]["arrivals"], 3);
        assert!(
            r.summary()
                .contains("(level 0 first): 75.00% 25.00% (3 arrivals"),
            "{}",
            r.summary()
        );
        assert_eq!(j["sharp_swaps"][3][1]["attempts"], 2);
        assert_eq!(j["rough_weights"][1], 0.5);
        assert!(r.summary().contains("w = 0 0.5"), "{}", r.summary());
        assert_eq!(j["sharp_swaps"][3][1]["mean_acceptance"], 0.25);
        assert!(r.summary().contains("level 0: 3+"), "{}", r.summary());
        let levels = j["levels"].as_array().unwrap();
        assert_eq!(levels.len(), 2);
        assert_eq!(levels[1]["level"], 1);
        assert_eq!(levels[1]["glossiness"], 2.0);
        assert_eq!(levels[0]["max_angle"], Value::Null);
        assert_eq!(levels[0]["large step"]["proposed"], 10);
        assert_eq!(levels[0]["a \"quoted\"\\name"]["proposed"], 0);
        assert_eq!(j["swaps"][0]["glossy"]["attempts"], 4);
        assert_eq!(j["swaps"][0]["glossy"]["mean_acceptance"], 0.25);
        let f = &j["ladder_feedback"];
        assert_eq!(f["chosen"], serde_json::json!([1000.0, 2.0]));
        assert_eq!(f["predicted_rate"], Value::Null);
        assert_eq!(f["glossy_swaps"][1]["mean_acceptance"], Value::Null);
        let c = &j["ladder_cut"];
        assert_eq!(c["kept"], 2);
        assert_eq!(c["b"][2]["mean"], 0.2);
        assert_eq!(c["measured_on"].as_array().map(Vec::len), Some(3));
        let summary = r.summary();
        assert!(summary.contains("0<->1"));
        assert!(
            summary.contains("from the camera 0.25, by light tracing 0.25, by connections 0.50"),
            "{summary}"
        );
        assert!(
            summary.contains("chose 2 levels n = 1000.0000 2.0000"),
            "{summary}"
        );
        assert!(summary.contains("25.00%"), "{summary}");
        assert!(
            summary.contains("b_k / b_0 per level: 1.000±inf 0.900±inf 0.100±inf"),
            "{summary}"
        );
        assert!(
            summary.contains("kept 2 levels n = 1000.0000 31.6000"),
            "{summary}"
        );
    }
}
