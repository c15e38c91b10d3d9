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
//! questions through the [`SceneQuery`] trait:
//!
//! | method            | question                                              |
//! |-------------------|-------------------------------------------------------|
//! | `intersect`       | what is the closest surface along this ray?           |
//! | `visible`         | do these two points see each other?                   |
//! | `sample_emitter`  | give me a random point on a light, with its density   |
//! | `emitter_pdf`     | with what density would you have given me that point? |
//! | `camera`          | where is the camera?                                  |
//!
//! This file is a complete answer for a scene made of analytic spheres and
//! parallelograms ("quads": a corner and two edges) held in `static` arrays.
//! Nothing in the `SceneQuery` implementation allocates or uses `std`: it
//! uses `core`, `glam` and `libm` only, so it compiles unchanged on a
//! microcontroller (`thumbv7em-none-eabihf`). Only `main`, which parses the
//! command line and writes the file, uses `std`.
//!
//! Read it top to bottom: the scene description, the two intersection
//! routines, emitter sampling (the one place where a density must be exactly
//! right, or the image is biased), the trait implementation, and rendering.

// `!(x > 0.0)` rejects NaN as well as non-positive values, on purpose: scene
// code must not let a NaN through as a valid answer.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use std::io::Write;

use tempera_kernel::path_space::try_normalize;
use tempera_kernel::{
    Camera, EmitterSample, Hit, Material, PathTracer, PcgSampler, Ray, SceneQuery, Vec3,
};

// ---------------------------------------------------------------------------
// 1. The scene, as plain data.

/// A sphere. Its front face (the side its normal points to, the side that
/// emits if the material emits) is the outside.
#[derive(Clone, Copy)]
struct Sphere {
    center: Vec3,
    radius: f32,
    material: Material,
}

/// A parallelogram `corner + u·edge1 + v·edge2`, u, v ∈ [0, 1]. Its front
/// face is the side `edge1 × edge2` points to: for a light, the side that
/// emits; for walls, the side facing into the room (the materials reflect on
/// both sides anyway).
#[derive(Clone, Copy)]
struct Quad {
    corner: Vec3,
    edge1: Vec3,
    edge2: Vec3,
    material: Material,
}

// Materials (docs/method.md §4): diffuse albedo k_d, glossy weight k_s and
// glossiness n of the Cook–Torrance lobe (larger n = sharper), emission.
// Keep k_d + k_s ≤ 1 per channel for energy conservation.
const WHITE: Material = Material::diffuse(Vec3::new(0.73, 0.73, 0.73));
const RED: Material = Material::diffuse(Vec3::new(0.65, 0.05, 0.05));
const GREEN: Material = Material::diffuse(Vec3::new(0.12, 0.45, 0.15));
const GLOSSY_WALL: Material =
    Material::glossy(Vec3::new(0.3, 0.3, 0.3), Vec3::new(0.5, 0.5, 0.5), 30.0);
const GLOSSY_SPHERE: Material =
    Material::glossy(Vec3::new(0.05, 0.05, 0.05), Vec3::new(0.9, 0.9, 0.9), 200.0);
const LAMP: Material = Material::emitter(Vec3::new(17.0, 12.0, 4.0));

/// The room: x ∈ [−1, 1], y ∈ [0, 2] (up), z ∈ [−1, 1], open toward +z
/// where the camera is.
static QUADS: [Quad; 6] = [
    // Floor (normal +y).
    Quad {
        corner: Vec3::new(-1.0, 0.0, 1.0),
        edge1: Vec3::new(2.0, 0.0, 0.0),
        edge2: Vec3::new(0.0, 0.0, -2.0),
        material: WHITE,
    },
    // Ceiling (normal −y).
    Quad {
        corner: Vec3::new(-1.0, 2.0, 1.0),
        edge1: Vec3::new(0.0, 0.0, -2.0),
        edge2: Vec3::new(2.0, 0.0, 0.0),
        material: WHITE,
    },
    // Back wall (normal +z), glossy as in the paper's scene.
    Quad {
        corner: Vec3::new(-1.0, 0.0, -1.0),
        edge1: Vec3::new(2.0, 0.0, 0.0),
        edge2: Vec3::new(0.0, 2.0, 0.0),
        material: GLOSSY_WALL,
    },
    // Left wall (normal +x).
    Quad {
        corner: Vec3::new(-1.0, 0.0, 1.0),
        edge1: Vec3::new(0.0, 0.0, -2.0),
        edge2: Vec3::new(0.0, 2.0, 0.0),
        material: RED,
    },
    // Right wall (normal −x).
    Quad {
        corner: Vec3::new(1.0, 0.0, 1.0),
        edge1: Vec3::new(0.0, 2.0, 0.0),
        edge2: Vec3::new(0.0, 0.0, -2.0),
        material: GREEN,
    },
    // The light, just below the ceiling, emitting downward: edge1 × edge2 =
    // (0, 0, −0.5) × (0.5, 0, 0) = (0, −0.25, 0).
    Quad {
        corner: Vec3::new(-0.25, 1.98, 0.25),
        edge1: Vec3::new(0.0, 0.0, -0.5),
        edge2: Vec3::new(0.5, 0.0, 0.0),
        material: LAMP,
    },
];

static SPHERES: [Sphere; 2] = [
    Sphere {
        center: Vec3::new(-0.45, 0.4, -0.3),
        radius: 0.4,
        material: GLOSSY_SPHERE,
    },
    Sphere {
        center: Vec3::new(0.5, 0.3, 0.35),
        radius: 0.3,
        material: WHITE,
    },
];

/// Primitive ids, which the kernel hands back to `emitter_pdf`: spheres
/// first, then quads.
const QUAD_ID_BASE: u32 = SPHERES.len() as u32;

// ---------------------------------------------------------------------------
// 2. Intersection routines. They return the ray parameter t and the
//    front-facing geometric normal (any length: the kernel normalizes it).

fn intersect_sphere(s: &Sphere, ray: &Ray, t_max: f32) -> Option<(f32, Vec3)> {
    // |o + t d − c|² = r² with |d| = 1:  t² + 2 b t + c = 0.
    let oc = ray.origin - s.center;
    let b = ray.direction.dot(oc);
    // (|oc| − r)(|oc| + r) rather than |oc|² − r²: accurate for origins on
    // or near the surface, which is where every secondary ray starts.
    let len = oc.length();
    let c = (len - s.radius) * (len + s.radius);
    let disc = b * b - c;
    if !(disc >= 0.0) {
        return None; // also rejects NaN
    }
    // The numerically stable pair of roots.
    let q = -(b + libm::copysignf(libm::sqrtf(disc), b));
    let (r0, r1) = (q, if q != 0.0 { c / q } else { 0.0 });
    let (t0, t1) = (r0.min(r1), r0.max(r1));
    // The nearer root in front of the origin. No self-intersection epsilon
    // is needed: the kernel has already moved the origin off the surface by
    // `ray_epsilon()` toward the side the ray leaves to.
    let t = if t0 > 0.0 { t0 } else { t1 };
    (t > 0.0 && t < t_max).then(|| (t, ray.at(t) - s.center))
}

fn intersect_quad(q: &Quad, ray: &Ray, t_max: f32) -> Option<(f32, Vec3)> {
    // Möller–Trumbore, with the parallelogram's u, v ∈ [0, 1] instead of
    // the triangle's u, v ≥ 0, u + v ≤ 1.
    let p = ray.direction.cross(q.edge2);
    let det = q.edge1.dot(p);
    if !(det.abs() > 1e-12) {
        return None; // ray parallel to the plane (or NaN)
    }
    let inv = 1.0 / det;
    let s = ray.origin - q.corner;
    let u = s.dot(p) * inv;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let qv = s.cross(q.edge1);
    let v = ray.direction.dot(qv) * inv;
    if !(0.0..=1.0).contains(&v) {
        return None;
    }
    let t = q.edge2.dot(qv) * inv;
    (t > 0.0 && t < t_max).then(|| (t, q.edge1.cross(q.edge2)))
}

// ---------------------------------------------------------------------------
// 3. The scene type. It holds only the camera and one number computed at
//    start-up; the geometry stays in the static arrays.

struct CornellBox {
    camera: Camera,
    /// Total area of the emitting quads.
    emitter_area: f32,
}

impl CornellBox {
    fn new(width: u32, height: u32) -> CornellBox {
        let camera = Camera::look_at(
            Vec3::new(0.0, 1.0, 3.6),
            Vec3::new(0.0, 1.0, 0.0),
            Vec3::Y,
            38.0,
            width,
            height,
        )
        .expect("valid camera");
        let emitter_area = QUADS
            .iter()
            .filter(|q| q.material.is_emissive())
            .map(|q| q.edge1.cross(q.edge2).length())
            .sum();
        CornellBox {
            camera,
            emitter_area,
        }
    }
}

impl SceneQuery for CornellBox {
    /// Closest hit: test everything, keep shrinking `t_max`. (A real
    /// embedder would put a BVH here; the trait does not care.)
    fn intersect(&self, ray: &Ray, t_max: f32) -> Option<Hit> {
        let mut best = None;
        let mut t_max = t_max;
        for (i, s) in SPHERES.iter().enumerate() {
            if let Some((t, normal)) = intersect_sphere(s, ray, t_max) {
                t_max = t;
                best = Some(Hit {
                    distance: t,
                    position: ray.at(t),
                    normal,
                    material: s.material,
                    primitive: i as u32,
                });
            }
        }
        for (i, q) in QUADS.iter().enumerate() {
            if let Some((t, normal)) = intersect_quad(q, ray, t_max) {
                t_max = t;
                best = Some(Hit {
                    distance: t,
                    position: ray.at(t),
                    normal,
                    material: q.material,
                    primitive: QUAD_ID_BASE + i as u32,
                });
            }
        }
        best
    }

    /// Shadow rays: any hit strictly between the two points occludes. The
    /// kernel has moved both end points off their surfaces already, so the
    /// light itself is not in the open segment.
    fn visible(&self, a: Vec3, b: Vec3) -> bool {
        let d = b - a;
        let Some(direction) = try_normalize(d) else {
            return true; // coincident points: nothing in between
        };
        let ray = Ray::new(a, direction);
        let dist = d.length();
        !SPHERES
            .iter()
            .any(|s| intersect_sphere(s, &ray, dist).is_some())
            && !QUADS
                .iter()
                .any(|q| intersect_quad(q, &ray, dist).is_some())
    }

    /// A point on the emitters. The density must be exactly what this
    /// function does, in area measure, including the choice of emitter:
    /// here an emitter is chosen with probability area / total area and a
    /// point uniformly on it, so every emitter point has density
    /// (area / total) · (1 / area) = 1 / total area.
    fn sample_emitter(&self, u: [f32; 3]) -> Option<EmitterSample> {
        if !(self.emitter_area > 0.0) {
            return None; // no lights
        }
        // Walk the emitters with u[0] scaled to the total area.
        let mut pick = u[0] * self.emitter_area;
        let mut chosen = None;
        for (i, q) in QUADS
            .iter()
            .enumerate()
            .filter(|(_, q)| q.material.is_emissive())
        {
            chosen = Some((i, q)); // the last emitter catches rounding at u[0] → 1
            let area = q.edge1.cross(q.edge2).length();
            if pick < area {
                break;
            }
            pick -= area;
        }
        let (i, q) = chosen?;
        Some(EmitterSample {
            // Uniform on a parallelogram: the map (u, v) ↦ corner + u e1 + v e2
            // has constant Jacobian |e1 × e2| = area.
            position: q.corner + q.edge1 * u[1] + q.edge2 * u[2],
            normal: q.edge1.cross(q.edge2),
            radiance: q.material.emission,
            pdf_area: 1.0 / self.emitter_area,
            primitive: QUAD_ID_BASE + i as u32,
        })
    }

    /// The density `sample_emitter` has at a point of `primitive`: the path
    /// tracer calls this when a material-sampled ray happens to hit a light,
    /// to weight the two ways of finding it (multiple importance sampling).
    /// It must agree with `sample_emitter`, and be 0 for anything that
    /// function never returns (here: the spheres and non-emitting quads).
    fn emitter_pdf(&self, primitive: u32, _position: Vec3) -> f32 {
        let emissive = primitive
            .checked_sub(QUAD_ID_BASE)
            .and_then(|i| QUADS.get(i as usize))
            .is_some_and(|q| q.material.is_emissive());
        if emissive {
            1.0 / self.emitter_area
        } else {
            0.0
        }
    }

    fn camera(&self) -> &Camera {
        &self.camera
    }

    /// How far the kernel moves a point off its surface before tracing from
    /// it: small against the scene (2 units across), large against the f32
    /// rounding of the intersection routines (~10⁻⁷ × 2).
    fn ray_epsilon(&self) -> f32 {
        1e-4
    }
}

// ---------------------------------------------------------------------------
// 4. Rendering into a fixed-size framebuffer, and writing it out.

const WIDTH: u32 = 64;
const HEIGHT: u32 = 48;

fn main() -> std::io::Result<()> {
    let mut args = std::env::args().skip(1);
    let output = args.next();
    let spp: u32 = args
        .next()
        .map(|s| s.parse().expect("SPP must be a number"))
        .unwrap_or(64);

    let scene = CornellBox::new(WIDTH, HEIGHT);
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
