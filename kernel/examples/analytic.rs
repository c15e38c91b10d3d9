//! # Rendering your own geometry with the Tempera kernel
//!
//! ```text
//! cargo run -p tempera-kernel --example analytic --release -- [OUTPUT.ppm] [SPP]
//! ```
//!
//! renders a Cornell-box-like room (a glossy back wall, a glossy and a
//! diffuse sphere, one quad light in the ceiling) at 64 × 48 pixels and
//! writes a binary PPM to `OUTPUT.ppm`, or to standard output when no file
//! is given (`… --example analytic --release > box.ppm`). `SPP` is the number
//! of samples per pixel (default 64).
//!
//! The kernel knows nothing about geometry. It asks the embedder five
//! questions through the `SceneQuery` trait:
//!
//! | method            | question                                              |
//! |-------------------|-------------------------------------------------------|
//! | `intersect`       | what is the closest surface along this ray?           |
//! | `visible`         | do these two points see each other?                   |
//! | `sample_emitter`  | give me a random point on a light, with its density   |
//! | `emitter_pdf`     | with what density would you have given me that point? |
//! | `camera`          | where is the camera?                                  |
//!
//! The kernel ships one answer for scenes made of analytic spheres and
//! parallelograms ("quads": a corner and two edges) held in borrowed
//! slices, `tempera_kernel::analytic::AnalyticScene` (read
//! `kernel/src/analytic.rs` top to bottom: the two intersection routines,
//! emitter sampling, the one place where a density must be exactly right or
//! the image is biased, and the trait implementation). This example renders
//! its shipped room, `analytic::glossy_box`: to render your own, put your
//! shapes in arrays (`static` ones, in flash on a microcontroller) and hand
//! them to `AnalyticScene::new` with a camera, or implement `SceneQuery`
//! over your own geometry. Nothing in the scene allocates or uses `std`, so
//! it compiles unchanged on a microcontroller (`thumbv7em-none-eabihf`);
//! only `main`, which parses the command line and writes the file, uses
//! `std`.

use std::io::Write;

use tempera_kernel::analytic::glossy_box;
use tempera_kernel::{AnalyticScene, PathTracer, PcgSampler};

// ---------------------------------------------------------------------------
// Rendering into a fixed-size framebuffer, and writing it out.

const WIDTH: u32 = 64;
const HEIGHT: u32 = 48;

fn main() -> std::io::Result<()> {
    let mut args = std::env::args().skip(1);
    let output = args.next();
    let spp: u32 = args
        .next()
        .map(|s| s.parse().expect("SPP must be a number"))
        .unwrap_or(64);

    // The shipped room's shapes, borrowed: nothing is copied or allocated.
    let scene = AnalyticScene::new(
        &glossy_box::SPHERES,
        &glossy_box::PARALLELOGRAMS,
        glossy_box::camera(WIDTH, HEIGHT).expect("valid camera"),
    );
    // The reference path tracer: next-event estimation + material sampling,
    // combined by MIS, Russian roulette after 3 segments.
    let tracer = PathTracer::with_max_segments(16);
    // One PCG stream per thread or tile; (seed, stream) picks it.
    let mut sampler = PcgSampler::new(1, 0);

    // The framebuffer is a plain array: no allocation anywhere in rendering.
    let mut image = [[0.0f32; 3]; (WIDTH * HEIGHT) as usize];
    let start = std::time::Instant::now();
    // `render_pixels` takes a range of row-major pixel indices, so an
    // embedder can render a tile, a row or one pixel at a time (e.g. to
    // stream rows to a display) and hands each pixel's mean to the sink.
    tracer.render_pixels(
        &scene,
        &mut sampler,
        spp,
        0..WIDTH * HEIGHT,
        |pixel, rgb| {
            image[pixel as usize] = rgb.to_array();
        },
    );
    eprintln!(
        "rendered {WIDTH}x{HEIGHT} at {spp} spp in {:.2?}",
        start.elapsed()
    );

    // Binary PPM: "P6 width height 255" then 8-bit sRGB triples.
    let mut ppm = Vec::with_capacity(20 + image.len() * 3);
    write!(ppm, "P6\n{WIDTH} {HEIGHT}\n255\n")?;
    for px in &image {
        ppm.extend(px.iter().map(|&c| to_srgb8(c)));
    }
    match output {
        Some(path) => std::fs::write(&path, &ppm).inspect(|_| eprintln!("wrote {path}")),
        None => std::io::stdout().lock().write_all(&ppm),
    }
}

/// Linear radiance → 8-bit sRGB (clamped at 1; no tone mapping).
fn to_srgb8(linear: f32) -> u8 {
    let c = if linear.is_finite() {
        linear.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let s = if c <= 0.003_130_8 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    };
    (s * 255.0 + 0.5) as u8
}
