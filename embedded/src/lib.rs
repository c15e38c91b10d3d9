//! The render that the firmware (`src/main.rs` on `thumbv7em-none-eabihf`)
//! and the host build of the same binary both run, so that their outputs can
//! be compared number for number.
//!
//! `#![no_std]` and allocation-free: the kernel's shipped analytic scene
//! ([`glossy_box`]: spheres and quads in `static` arrays, in flash), the paper's
//! replica-exchange renderer ([`Ensemble`] on the [`Ladder`] of docs/method.md §4,
//! `bootstrap` then a fixed number of `sweep`s), a fixed-size f32 RGB film,
//! and a plain-text report of the normalized image written to any
//! [`core::fmt::Write`].
//!
//! Every number in the report that must agree between the targets is printed
//! as the hexadecimal bits of its IEEE 754 value, so "same report" means
//! "bit-identical image" (and the firmware links no float formatting code).

#![no_std]
// `!(x > 0.0)` rejects NaN as well as non-positive values, on purpose.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use core::fmt::{self, Write};

use tempera_kernel::analytic::{AnalyticScene, glossy_box};
use tempera_kernel::path_space::State;
use tempera_kernel::{Chain, Ensemble, EnsembleStats, Error, Ladder, LevelConfigs, MltConfig};
use tempera_kernel::{NormalizationEstimate, Splat, Vec2, Vec3};

// ---------------------------------------------------------------------------
// Capacities and settings.

/// Film size in pixels.
pub const WIDTH: u32 = 32;
pub const HEIGHT: u32 = 24;
pub const PIXELS: usize = (WIDTH * HEIGHT) as usize;

/// Path capacity N (segments) of every replica's state: also the longest
/// path the chains build (`MltConfig::max_segments`). The kernel's default
/// is 16.
pub const SEGMENTS: usize = 16;

/// Ladder capacity L (levels). The paper's ladder for n_M = 200 has
/// m = round(log₂ 200) = 8 levels; a smaller L cuts the least glossy levels.
pub const LEVELS: usize = 8;

/// The ensemble this example runs: `(L + 1)` states of N segments, one
/// random stream, statistics.
pub type RenderEnsemble = Ensemble<SEGMENTS, LEVELS>;

/// The scene's largest glossiness n_M (the glossy sphere).
pub const MAX_GLOSSINESS: f32 = glossy_box::MAX_GLOSSINESS;

/// What to render. [`Settings::CI`] is what `.ci/embedded.sh` runs on both
/// targets.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Settings {
    pub seed: u64,
    /// Bootstrap candidates per level.
    pub bootstrap: u32,
    /// Sweeps (one move per level and one swap attempt each).
    pub sweeps: u32,
}

impl Settings {
    pub const CI: Settings = Settings {
        seed: 7,
        bootstrap: 1024,
        sweeps: 100_000,
    };
}

// ---------------------------------------------------------------------------
// The film.

/// Row-major f32 RGB accumulation of level 0's expected values.
pub struct Film {
    pub rgb: [[f32; 3]; PIXELS],
}

impl Film {
    pub const fn new() -> Film {
        Film {
            rgb: [[0.0; 3]; PIXELS],
        }
    }
}

impl Default for Film {
    fn default() -> Self {
        Film::new()
    }
}

impl Splat for Film {
    fn splat(&mut self, film: Vec2, value: Vec3) {
        // Raster position: pixel (i, j) covers [i, i+1) × [j, j+1). The
        // comparisons also reject NaN.
        if !(film.x >= 0.0 && film.y >= 0.0) {
            return;
        }
        let (i, j) = (film.x as u32, film.y as u32);
        if i < WIDTH && j < HEIGHT {
            let px = &mut self.rgb[(j * WIDTH + i) as usize];
            px[0] += value.x;
            px[1] += value.y;
            px[2] += value.z;
        }
    }

    /// The firmware renders with the paper's estimator
    /// ([`tempera_kernel::Estimator::Level0`]), which splats no independent
    /// sample; the combined estimator would need a second film resolved
    /// without b (kernel/src/combined.rs).
    fn splat_independent(&mut self, _film: Vec2, _value: Vec3) {}
}

// ---------------------------------------------------------------------------
// The render.

/// What the render produced besides the film.
#[derive(Clone, Debug)]
pub struct Summary {
    pub settings: Settings,
    pub levels: usize,
    /// M: level-0 steps, the sum of `sweep`'s return values.
    pub level0_steps: u64,
    /// b: the bootstrap's estimate merged with the large steps' of level 0.
    pub normalization: NormalizationEstimate,
    pub stats: EnsembleStats<LEVELS>,
}

impl Summary {
    /// The factor N_pixels · b / M that turns accumulated splats into pixel
    /// values (docs/method.md §6). f64 (soft-float on the Cortex-M4, which has a
    /// single-precision FPU only; IEEE either way).
    pub fn scale(&self) -> f64 {
        self.normalization
            .image_scale(PIXELS as u64, self.level0_steps)
    }
}

/// The scene: the kernel's shipped room at the film's resolution.
pub fn scene() -> Result<AnalyticScene<'static>, Error> {
    glossy_box::scene(WIDTH, HEIGHT)
}

/// The level configurations of the paper's ladder for this scene.
pub fn level_configs() -> LevelConfigs<LEVELS> {
    let mut base = MltConfig::for_scene(Some(MAX_GLOSSINESS));
    base.max_segments = SEGMENTS;
    Ladder::<LEVELS>::paper(Some(MAX_GLOSSINESS)).level_configs(&base, None)
}

/// Where [`render_observed`] is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// Every level bootstrapped; no sweep yet.
    Bootstrapped,
    /// All sweeps done.
    Swept,
}

/// Bootstraps the ensemble and runs `settings.sweeps` sweeps into `film`
/// (which should be zero). The ensemble lives in this function's frame.
pub fn render(film: &mut Film, settings: &Settings) -> Result<Summary, Error> {
    render_observed(film, settings, &mut |_| {})
}

/// [`render`], calling `observe` between the phases (the firmware measures
/// the stack there).
pub fn render_observed<O: FnMut(Phase)>(
    film: &mut Film,
    settings: &Settings,
    observe: &mut O,
) -> Result<Summary, Error> {
    let scene = scene()?;
    let configs = level_configs();
    // Bootstrapped where it lives: `Chain::bootstrap` returns the ~10 KiB
    // ensemble by value, which held it twice on the stack.
    let mut ensemble = RenderEnsemble::new(settings.seed, 0);
    ensemble.bootstrap_in_place(&scene, &configs, settings.bootstrap, settings.bootstrap)?;
    observe(Phase::Bootstrapped);
    let mut steps = 0u64;
    for _ in 0..settings.sweeps {
        steps += ensemble.step(&scene, film) as u64;
    }
    observe(Phase::Swept);
    Ok(Summary {
        settings: *settings,
        levels: ensemble.levels(),
        level0_steps: steps,
        normalization: *ensemble.normalization(),
        stats: *ensemble.stats(),
    })
}

// ---------------------------------------------------------------------------
// The report.

/// Writes the report both targets must agree on, byte for byte: settings,
/// M, b (f64 bits), acceptance counts, then the normalized image, one pixel
/// per line as the f32 bits of R, G, B, and an FNV-1a checksum of those
/// bits.
pub fn write_report<W: Write>(w: &mut W, film: &Film, summary: &Summary) -> fmt::Result {
    let s = &summary.settings;
    writeln!(w, "tempera-embedded report 1")?;
    writeln!(
        w,
        "scene glossy-box {WIDTH}x{HEIGHT} n_max {:08x} segments {SEGMENTS} levels {}/{LEVELS}",
        MAX_GLOSSINESS.to_bits(),
        summary.levels
    )?;
    writeln!(
        w,
        "settings seed {} bootstrap {} sweeps {}",
        s.seed, s.bootstrap, s.sweeps
    )?;
    writeln!(w, "level0_steps {}", summary.level0_steps)?;
    let b = &summary.normalization;
    writeln!(
        w,
        "b count {} sum {:016x} sum_sq {:016x} mean {:016x}",
        b.count,
        b.sum.to_bits(),
        b.sum_sq.to_bits(),
        b.mean().to_bits()
    )?;
    let st = &summary.stats;
    for k in 0..summary.levels {
        let l = &st.levels[k];
        writeln!(
            w,
            "level {k} large {}/{} perturb {}/{} swap_up {}/{}",
            l.large_step.accepted,
            l.large_step.proposed,
            l.perturbation.accepted,
            l.perturbation.proposed,
            st.swaps[k].accepted,
            st.swaps[k].proposed
        )?;
    }
    writeln!(w, "round_trips {}", st.round_trips)?;
    let scale = summary.scale();
    writeln!(w, "scale {:016x}", scale.to_bits())?;
    writeln!(w, "pixels {PIXELS} rgb-f32-bits row-major")?;
    let mut hash = Fnv1a::new();
    for px in &film.rgb {
        let [r, g, b] = px.map(|c| ((c as f64) * scale) as f32);
        hash.word(r.to_bits());
        hash.word(g.to_bits());
        hash.word(b.to_bits());
        writeln!(
            w,
            "{:08x} {:08x} {:08x}",
            r.to_bits(),
            g.to_bits(),
            b.to_bits()
        )?;
    }
    writeln!(w, "end fnv1a {:016x}", hash.0)
}

struct Fnv1a(u64);

impl Fnv1a {
    fn new() -> Self {
        Fnv1a(0xcbf2_9ce4_8422_2325)
    }
    fn word(&mut self, x: u32) {
        for byte in x.to_le_bytes() {
            self.0 = (self.0 ^ byte as u64).wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
}

// ---------------------------------------------------------------------------
// Memory: sizes an embedder budgets for.

/// Writes `core::mem::size_of` of this example's types and of the ensemble
/// at other capacities, for the target this is compiled for.
pub fn write_sizes<W: Write>(w: &mut W) -> fmt::Result {
    use core::mem::size_of;
    writeln!(
        w,
        "size_of: RenderEnsemble = Ensemble<{SEGMENTS}, {LEVELS}> {} B, State<{SEGMENTS}> {} B, \
         EnsembleStats<{LEVELS}> {} B, Film {} B, AnalyticScene {} B, [MltConfig; {LEVELS}] {} B",
        size_of::<RenderEnsemble>(),
        size_of::<State<SEGMENTS>>(),
        size_of::<EnsembleStats<LEVELS>>(),
        size_of::<Film>(),
        size_of::<AnalyticScene>(),
        size_of::<[MltConfig; LEVELS]>(),
    )?;
    writeln!(
        w,
        "size_of: Vertex {} B, Path<1> {} B, State<1> {} B, Ensemble<1, 1> {} B",
        size_of::<tempera_kernel::path_space::Vertex>(),
        size_of::<tempera_kernel::path_space::Path<1>>(),
        size_of::<State<1>>(),
        size_of::<Ensemble<1, 1>>(),
    )?;
    macro_rules! ensembles {
        ($($n:literal x $l:literal),*) => {
            $(writeln!(
                w,
                "size_of: Ensemble<{:2}, {:2}> {:6} B",
                $n,
                $l,
                size_of::<Ensemble<$n, $l>>()
            )?;)*
        };
    }
    ensembles!(
        4 x 8, 8 x 8, 16 x 8, 8 x 4, 16 x 4, 16 x 12, 16 x 16, 16 x 24, 8 x 24
    );
    Ok(())
}
