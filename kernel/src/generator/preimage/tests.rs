//! The preimage is the generator's inverse, and its numbers have the
//! distribution the generator's own numbers have given the path.

use super::{bidirectional_preimage, generator_dimension, light_preimage, preimage};
use crate::analytic::glossy_box;
use crate::generator::{generate, generate_bidirectional, generate_light};
use crate::material::Relaxation;
use crate::math::u32_to_unit_f32;
use crate::path::Path;
use crate::sampler::{PcgSampler, Sampler};
use crate::scene::SceneQuery;

/// The three independent generators, each with its inverse.
#[derive(Clone, Copy, Debug)]
enum Technique {
    Camera,
    Light,
    Bidirectional,
}

impl Technique {
    fn generate<S: SceneQuery, R: Sampler>(
        self,
        scene: &S,
        sampler: &mut R,
        relaxation: Relaxation,
        out: &mut Path<MAX>,
    ) -> bool {
        match self {
            Technique::Camera => generate(scene, sampler, MAX, relaxation, out),
            Technique::Light => generate_light(scene, sampler, MAX, relaxation, out),
            Technique::Bidirectional => {
                generate_bidirectional(scene, sampler, MAX, relaxation, out)
            }
        }
    }

    fn preimage<S: SceneQuery>(
        self,
        scene: &S,
        path: &Path<MAX>,
        relaxation: Relaxation,
        rng: &mut PcgSampler,
        out: &mut [u32],
    ) -> Option<usize> {
        match self {
            Technique::Camera => preimage(scene, path, MAX, relaxation, rng, out),
            Technique::Light => light_preimage(scene, path, MAX, relaxation, rng, out),
            Technique::Bidirectional => {
                bidirectional_preimage(scene, path, MAX, relaxation, rng, out)
            }
        }
    }
}

const MAX: usize = 8;
const DIM: usize = generator_dimension(MAX);

/// Hands out stored numbers (past `known`, fresh ones it stores).
struct Replay<'a> {
    numbers: &'a mut [u32; DIM],
    known: usize,
    cursor: usize,
    rng: PcgSampler,
}

impl Sampler for Replay<'_> {
    fn next_f32(&mut self) -> f32 {
        let i = self.cursor;
        self.cursor += 1;
        if i >= self.known && i < DIM {
            self.numbers[i] = self.rng.next_u32();
        }
        u32_to_unit_f32(if i < DIM {
            self.numbers[i]
        } else {
            self.rng.next_u32()
        })
    }
}

/// The same primitives, each vertex within `VERTEX_TOLERANCE`, and the
/// film within `film_tolerance` pixels.
fn same_path(a: &Path<MAX>, b: &Path<MAX>, film_tolerance: f32) -> bool {
    a.vertices.len() == b.vertices.len()
        && (a.film - b.film).abs().max_element() < film_tolerance
        && a.vertices.iter().zip(&b.vertices).all(|(x, y)| {
            x.primitive == y.primitive
                && (x.position - y.position).abs().max_element() < VERTEX_TOLERANCE
        })
}

/// Scene units.
const VERTEX_TOLERANCE: f32 = 1e-3;

/// Pixels, for a film position a technique draws first.
const FILM_TOLERANCE: f32 = 1e-3;

/// Pixels. The camera and connection techniques draw the film position
/// first, so it must come back to 10⁻³ pixel. Light tracing draws it last,
/// as the projection of the eye vertex, so its rounding is the eye vertex's
/// (10⁻⁴–10⁻³ on long paths) times about 12 pixels per unit here: 10⁻³
/// pixel asked 12 times more of the film than of the vertex it is computed
/// from, and failed about 1% of the paths of six to eight segments with
/// every vertex in tolerance (under either extend probability; the largest
/// channel's longer paths took the count over the bound). For that
/// technique the film gets the vertex tolerance projected at the eye
/// vertex's distance.
fn film_tolerance<S: SceneQuery>(scene: &S, technique: Technique, path: &Path<MAX>) -> f32 {
    match (technique, path.vertices.first()) {
        (Technique::Light, Some(eye)) => {
            let camera = scene.camera();
            let distance = (eye.position - camera.position).length();
            VERTEX_TOLERANCE * camera.height() as f32 / (2.0 * distance * camera.tan_half_fov_y())
        }
        _ => FILM_TOLERANCE,
    }
}

#[test]
fn the_generator_draws_the_path_again_from_its_preimage() {
    for technique in [
        Technique::Camera,
        Technique::Light,
        Technique::Bidirectional,
    ] {
        draws_again(technique);
    }
}

/// Paths inverted and drawn again per technique and relaxation.
const PATHS: u32 = 10_000;

/// The relaxations the round trip is read at: the paper's scales, and two
/// blends of the real lobe with the lobe at n = 2 (docs/method.md §18),
/// whose preimages choose between the two glossy lobes.
fn relaxations() -> [Relaxation; 5] {
    [
        Relaxation::with_glossiness_scale(1.0),
        Relaxation::with_glossiness_scale(0.05),
        Relaxation::with_glossiness_scale(0.001),
        Relaxation::blend(0.01, 0.1),
        Relaxation::blend(0.01, 0.5),
    ]
}

fn draws_again(technique: Technique) {
    let scene = glossy_box::scene(32, 32).unwrap();
    for relaxation in relaxations() {
        let mut rng = PcgSampler::new(7, 1);
        let (mut paths, mut inverted, mut again) = (0, 0, 0);
        let mut numbers = [0u32; DIM];
        // A fixed number of paths, not of draws, so that each bound below is
        // read on 10 000 of them whatever share of the draws carries light
        // (a quarter for the connections at scale 0.001).
        let mut draws = 0;
        while paths < PATHS && draws < 40 * PATHS {
            draws += 1;
            let mut path = Path::<MAX>::new();
            if !technique.generate(&scene, &mut rng, relaxation, &mut path) {
                continue;
            }
            paths += 1;
            let Some(known) = technique.preimage(&scene, &path, relaxation, &mut rng, &mut numbers)
            else {
                continue;
            };
            inverted += 1;
            let mut replay = Replay {
                numbers: &mut numbers,
                known,
                cursor: 0,
                rng: PcgSampler::new(9, 2),
            };
            let mut drawn = Path::<MAX>::new();
            if technique.generate(&scene, &mut replay, relaxation, &mut drawn)
                && same_path(&path, &drawn, film_tolerance(&scene, technique, &path))
            {
                again += 1;
            }
        }
        std::println!(
            "{technique:?}, {relaxation:?}: {paths} paths, {inverted} inverted, {again} drawn again"
        );
        assert!(paths == PATHS, "{paths} paths in {draws} draws");
        // Draws beyond the Beckmann sampler's clamp of u₁ have no preimage,
        // and rounding to 24-bit numbers may move a path across an edge
        // or a choice's boundary, or (light tracing, whose rounding errors
        // grow along the walk toward the camera) move the eye end of a long
        // path through the glossy sphere by more than 10⁻³: rare, not never
        // (light tracing: 1 of 9 326 at scale 1, its eye vertex 2.5·10⁻³
        // away).
        assert!(
            inverted as f64 >= 0.999 * paths as f64,
            "{inverted} of {paths}"
        );
        assert!(
            again as f64 >= 0.999 * inverted as f64,
            "{again} of {inverted}"
        );
    }
}

/// The generator's own numbers for a path and the preimage's numbers for
/// it are two samples of one distribution: compared coordinate by
/// coordinate on 8 bins, their χ² stays within what chance gives.
#[test]
fn preimage_numbers_are_distributed_as_the_generators_own() {
    // Camera: film, then stop, extend and lobe of the first two vertices.
    // Light: emitter choice and point, emission, then extend, lobe and
    // direction at the first vertex and the next one's extend.
    // Connection: film, then the first camera vertex's choice and material
    // sample, and what follows (the second vertex's choice or the light
    // walk's first numbers, whichever the split makes them).
    for (technique, coords) in [
        (Technique::Camera, [0, 1, 2, 3, 4, 7, 8, 9]),
        (Technique::Light, [0, 1, 3, 4, 5, 6, 7, 9]),
        (Technique::Bidirectional, [0, 1, 2, 3, 4, 5, 6, 7]),
    ] {
        for relaxation in [
            Relaxation::with_glossiness_scale(0.05),
            Relaxation::blend(0.01, 0.5),
        ] {
            distributed_as_own(technique, coords, relaxation);
        }
    }
}

fn distributed_as_own(technique: Technique, coords: [usize; 8], relaxation: Relaxation) {
    let scene = glossy_box::scene(16, 16).unwrap();
    let mut rng = PcgSampler::new(11, 3);
    const BINS: usize = 8;

    let mut own = [[0u32; BINS]; 8];
    let mut inverse = [[0u32; BINS]; 8];
    let mut numbers = [0u32; DIM];
    let mut inverted = [0u32; DIM];
    let mut used = 0;
    while used < 40_000 {
        let mut replay = Replay {
            numbers: &mut numbers,
            known: 0,
            cursor: 0,
            rng: PcgSampler::new(rng.next_u32() as u64, 5),
        };
        let mut path = Path::<MAX>::new();
        if !technique.generate(&scene, &mut replay, relaxation, &mut path) {
            continue;
        }
        let read = replay.cursor.min(DIM);
        let Some(known) = technique.preimage(&scene, &path, relaxation, &mut rng, &mut inverted)
        else {
            continue;
        };
        used += 1;
        for (c, &k) in coords.iter().enumerate() {
            if k < read.min(known) {
                let bin = |x: u32| (u32_to_unit_f32(x) * BINS as f32) as usize;
                own[c][bin(numbers[k]).min(BINS - 1)] += 1;
                inverse[c][bin(inverted[k]).min(BINS - 1)] += 1;
            }
        }
    }
    for c in 0..coords.len() {
        // Two-sample χ² with BINS − 1 degrees of freedom; 40 is far past
        // its 1 − 10⁻⁵ quantile (≈ 33.1 for 7).
        let chi2: f64 = (0..BINS)
            .filter(|&b| own[c][b] + inverse[c][b] > 0)
            .map(|b| {
                let (x, y) = (own[c][b] as f64, inverse[c][b] as f64);
                (x - y) * (x - y) / (x + y)
            })
            .sum();
        std::println!(
            "{technique:?}, {relaxation:?}, coordinate {}: χ² {chi2:.1} {:?} {:?}",
            coords[c],
            own[c],
            inverse[c]
        );
        assert!(chi2 < 40.0, "coordinate {}: χ² {chi2}", coords[c]);
    }
}
