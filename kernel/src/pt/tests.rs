use super::*;
use crate::analytic::{AnalyticScene, Parallelogram};
use crate::camera::Camera;
use crate::checked::CheckedScene;
use crate::material::Material;
use crate::sampler::PcgSampler;
use crate::scene::{EmitterSample, Hit};
use core::cell::Cell;

/// A 200 × 200 square of `material` in the plane z = 0, front face +z.
fn square(material: Material) -> [Parallelogram; 1] {
    [Parallelogram::new(
        Vec3::new(-100.0, -100.0, 0.0),
        Vec3::X * 200.0,
        Vec3::Y * 200.0,
        material,
    )]
}

/// `square` without emitter sampling (so that only the directly seen
/// emission counts), seen from z = 1 looking down (or from z = −1 at its
/// back): every camera ray hits it.
fn plane(square: &[Parallelogram], from_behind: bool) -> CheckedScene<AnalyticScene<'_>> {
    let eye = if from_behind { -Vec3::Z } else { Vec3::Z };
    let camera = Camera::look_at(eye, Vec3::ZERO, Vec3::Y, 60.0, 4, 3).unwrap();
    CheckedScene::new(AnalyticScene::new(&[], square, camera).without_emitter_sampling())
}

/// Directly seen emission is exact: one segment, weight 1, whatever the
/// film position; zero segments see nothing; an emitter that also
/// reflects adds nothing more with a single plane (no other surface).
#[test]
fn direct_emission_is_exact() {
    let le = Vec3::new(0.5, 1.0, 2.0);
    let front = square(Material {
        diffuse: Vec3::splat(0.5),
        ..Material::emitter(le)
    });
    let scene = plane(&front, false);
    let mut rng = PcgSampler::new(31, 0);
    for max_segments in [1, 2, 16] {
        let pt = PathTracer::with_max_segments(max_segments);
        let mut calls = 0;
        pt.render_pixels(&scene, &mut rng, 3, 0..12, |pixel, value| {
            assert_eq!(pixel, calls);
            calls += 1;
            assert!((value - le).abs().max_element() < 1e-6, "{value}");
        });
        assert_eq!(calls, 12);
    }
    let none = PathTracer::with_max_segments(0);
    let r = none.sample_film(&scene, Vec2::new(1.5, 1.5), &mut rng);
    assert_eq!(r, Radiance::default());
    // Zero samples per pixel: the sink still gets a (zero) value.
    PathTracer::default()
        .render_pixels(&scene, &mut rng, 0, 3..5, |_, v| assert_eq!(v, Vec3::ZERO));
    // Seen from behind, a one-sided emitter is black.
    let emitter = square(Material::emitter(le));
    let back = plane(&emitter, true);
    assert_eq!(
        PathTracer::default()
            .sample_film(&back, Vec2::new(2.0, 1.5), &mut rng)
            .value,
        Vec3::ZERO
    );
    scene.assert_clean();
    back.assert_clean();
}

/// A scene that answers every query with something degenerate, chosen by
/// a hash of a call counter: NaN / zero / non-unit / back-facing normals,
/// t = 0, negative, NaN or infinite distances, NaN positions, NaN and
/// infinite emission and albedo, emitter samples at the hit point, with
/// zero, NaN or infinite pdfs. The kernel must not panic and must return
/// finite radiance, counting the non-finite contributions it drops.
struct Chaos {
    camera: Camera,
    counter: Cell<u64>,
}

impl Chaos {
    fn next(&self) -> u64 {
        let c = self.counter.get().wrapping_add(1);
        self.counter.set(c);
        crate::sampler::splitmix64(c)
    }
    fn pick<T: Copy>(&self, options: &[T]) -> T {
        options[(self.next() % options.len() as u64) as usize]
    }
    fn f(&self) -> f32 {
        self.pick(&[
            0.0,
            -0.0,
            1.0,
            0.5,
            1e-30,
            1e30,
            -1.0,
            f32::NAN,
            f32::INFINITY,
            f32::MIN_POSITIVE,
        ])
    }
    fn v(&self) -> Vec3 {
        match self.next() % 6 {
            0 => Vec3::ZERO,
            1 => Vec3::splat(f32::NAN),
            2 => Vec3::new(self.f(), self.f(), self.f()),
            3 => Vec3::Z,
            4 => -Vec3::Z * 3.0,
            _ => Vec3::new(0.3, -0.2, 0.9),
        }
    }
    fn material(&self) -> Material {
        let pick = |s: &Self| match s.next() % 4 {
            0 => Vec3::new(s.f(), s.f(), s.f()).abs(),
            1 => Vec3::splat(0.5),
            2 => Vec3::ZERO,
            _ => Vec3::splat(0.9),
        };
        Material {
            diffuse: pick(self),
            specular: pick(self),
            glossiness: self.pick(&[1.0, 100.0, 1e6, 0.0, 1e-3, f32::NAN]),
            emission: pick(self),
        }
    }
}

// `x % n == 0` rather than `is_multiple_of` (Rust 1.87) for the
// workspace's rust-version 1.85.
#[allow(clippy::manual_is_multiple_of)]
impl SceneQuery for Chaos {
    fn intersect(&self, ray: &Ray, _t_max: f32) -> Option<Hit> {
        if self.next() % 8 == 0 {
            return None;
        }
        let distance = self.pick(&[1.0, 0.0, -1.0, f32::NAN, f32::INFINITY, 1e-30, 1e30, 0.5]);
        let position = if self.next() % 4 == 0 {
            self.v()
        } else {
            ray.at(1.0)
        };
        Some(Hit {
            distance,
            position,
            normal: self.v(),
            material: self.material(),
            primitive: self.next() as u32,
        })
    }
    fn visible(&self, _: Vec3, _: Vec3) -> bool {
        self.next() % 2 == 0
    }
    fn sample_emitter(&self, _: [f32; 3]) -> Option<EmitterSample> {
        if self.next() % 5 == 0 {
            return None;
        }
        Some(EmitterSample {
            position: self.v(),
            normal: self.v(),
            radiance: Vec3::new(self.f(), self.f(), self.f()).abs(),
            pdf_area: self.f(),
            primitive: self.next() as u32,
        })
    }
    fn emitter_pdf(&self, _: u32, _: Vec3) -> f32 {
        self.f()
    }
    fn camera(&self) -> &Camera {
        &self.camera
    }
}

#[test]
fn degenerate_scene_answers_never_panic() {
    let scene = Chaos {
        camera: Camera::look_at(Vec3::ZERO, Vec3::Z, Vec3::Y, 60.0, 8, 8).unwrap(),
        counter: Cell::new(0),
    };
    let mut rng = PcgSampler::new(32, 0);
    let mut dropped = 0;
    let mut nonzero = 0;
    for (i, scale) in [1.0, 0.0, 1e-3, 1e3, f32::NAN].into_iter().enumerate() {
        let pt = PathTracer {
            max_segments: 1 + 7 * i as u32,
            relaxation: Relaxation::with_glossiness_scale(scale),
            ..PathTracer::default()
        };
        for _ in 0..40_000 {
            let r = pt.sample_film(&scene, Vec2::new(4.0, 4.0), &mut rng);
            // Each contribution is finite; their sum may overflow only if
            // the scene returns radiances near f32::MAX, which it does.
            assert!(!r.value.is_nan(), "{r:?}");
            dropped += r.dropped_non_finite;
            if r.value.max_element() > 0.0 {
                nonzero += 1;
            }
        }
    }
    // The chaos must have produced both kinds of outcome.
    assert!(dropped > 100 && nonzero > 1000, "{dropped} {nonzero}");
}
