//! Unidirectional path tracing with next-event estimation, combined with
//! material sampling by multiple importance sampling (power heuristic), and
//! Russian roulette. It is the project's unbiased reference: every other
//! method is tested against it, so it is kept plain.
//!
//! Path length is counted in segments: a camera ray that hits an emitter
//! directly is a path of one segment; `max_segments` bounds the longest path
//! that contributes.

use crate::material::Relaxation;
use crate::math::{Ray, is_finite3, power_heuristic, try_normalize};
use crate::sampler::Sampler;
use crate::scene::{SceneQuery, offset_point, ray_origin};
use glam::{Vec2, Vec3};

/// Unidirectional path tracing with next-event estimation and MIS (power heuristic) and Russian roulette: the unbiased reference of every other estimator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathTracer {
    /// Longest path that contributes, in segments (camera to light). Default 16.
    pub max_segments: u32,
    /// Russian roulette starts once a path has this many segments.
    pub roulette_after: u32,
    /// The relaxation the materials are evaluated at (`Relaxation::NONE`:
    /// the real scene).
    pub relaxation: Relaxation,
}

impl Default for PathTracer {
    fn default() -> Self {
        PathTracer {
            max_segments: 16,
            roulette_after: 3,
            relaxation: Relaxation::NONE,
        }
    }
}

/// What one path-traced sample returned, with the number of contributions
/// that were dropped for not being finite (a scene bug worth reporting).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Radiance {
    /// The sample's RGB value (finite terms only).
    pub value: Vec3,
    /// Terms that were NaN or infinite and dropped.
    pub dropped_non_finite: u32,
}

impl PathTracer {
    /// The default tracer with another maximum path length.
    pub fn with_max_segments(max_segments: u32) -> Self {
        PathTracer {
            max_segments,
            ..PathTracer::default()
        }
    }

    /// One sample of the pixel value at raster position `film`.
    pub fn sample_film<S, R>(&self, scene: &S, film: Vec2, sampler: &mut R) -> Radiance
    where
        S: SceneQuery + ?Sized,
        R: Sampler,
    {
        self.radiance(scene, scene.camera().ray(film), sampler)
    }

    /// Radiance arriving at the camera along `-ray.direction`.
    pub fn radiance<S, R>(&self, scene: &S, mut ray: Ray, sampler: &mut R) -> Radiance
    where
        S: SceneQuery + ?Sized,
        R: Sampler,
    {
        let eps = scene.ray_epsilon();
        let relaxation = self.relaxation;
        let mut out = Radiance::default();
        let mut add = |c: Vec3| {
            if is_finite3(c) {
                out.value += c;
            } else {
                out.dropped_non_finite += 1;
            }
        };
        let mut throughput = Vec3::ONE;
        let mut segments = 1u32;
        // The vertex the ray left (position before the offset, normal, wo,
        // material); `None` for the camera ray, which light sampling cannot
        // produce. Both techniques measure a segment from the offset origin
        // of its vertex (`light_connection`), as material sampling traces
        // it and as the path-space f does: then they evaluate the same
        // integrand and the same two densities for the same path, so the
        // MIS weights sum to 1 and nothing depends on ε/d. (Measuring from
        // the unoffset vertex put next-event estimation's f_s ~ε/d away from
        // the traced lobe: at n = 10⁶ with ε/d ≈ 10⁻⁴, 100 lobe widths, the
        // near-mirror room lost 38% of its light.)
        let mut previous: Option<(Vec3, Vec3, Vec3, crate::Material)> = None;

        while segments <= self.max_segments {
            let Some(hit) = scene.intersect(&ray, f32::INFINITY) else {
                break;
            };
            let Some(n) = try_normalize(hit.normal) else {
                break;
            };
            if !(hit.distance > 0.0 && hit.distance.is_finite() && is_finite3(hit.position)) {
                break;
            }
            let wo = -ray.direction;
            let material = hit.material;

            // Emission found by tracing.
            let le = material.emitted(n, wo);
            if le.max_element() > 0.0 {
                let weight = match previous {
                    None => 1.0,
                    Some((p, pn, pwo, pm)) => match light_connection(p, pn, hit.position, n, eps) {
                        Some(c) => {
                            let light_pdf = scene.emitter_pdf(hit.primitive, hit.position)
                                * c.dist2
                                / c.cos_light;
                            if light_pdf.is_finite() {
                                power_heuristic(pm.pdf(pn, pwo, c.wi, relaxation), light_pdf)
                            } else {
                                // A tangent hit: light sampling cannot make it.
                                1.0
                            }
                        }
                        None => 1.0,
                    },
                };
                add(throughput * le * weight);
            }
            if segments == self.max_segments || !material.reflects() {
                break;
            }

            // Next-event estimation: a path one segment longer ending on a
            // sampled emitter point.
            if let Some(light) = scene.sample_emitter(sampler.next_3()) {
                let connection = try_normalize(light.normal).and_then(|light_n| {
                    light_connection(hit.position, n, light.position, light_n, eps)
                        .map(|c| (c, light_n))
                });
                if let Some((c, light_n)) = connection {
                    let f = material.eval(n, wo, c.wi, relaxation);
                    if c.cos_light > 0.0 && f.max_element() > 0.0 && light.pdf_area > 0.0 {
                        let b = offset_point(light.position, light_n, -c.wi, eps);
                        if scene.visible(c.origin, b) {
                            let light_pdf = light.pdf_area * c.dist2 / c.cos_light;
                            let weight =
                                power_heuristic(light_pdf, material.pdf(n, wo, c.wi, relaxation));
                            add(throughput * f * n.dot(c.wi).abs() * light.radiance * weight
                                / light_pdf);
                        }
                    }
                }
            }

            // Material sampling continues the path.
            let Some(s) = material.sample(n, wo, sampler.next_3(), relaxation) else {
                break;
            };
            throughput *= s.value * (n.dot(s.wi).abs() / s.pdf);
            segments += 1;
            if segments > self.roulette_after {
                let survive = throughput.max_element().min(0.95);
                if !(sampler.next_f32() < survive) {
                    break;
                }
                throughput /= survive;
            }
            previous = Some((hit.position, n, wo, material));
            ray = Ray::new(offset_point(hit.position, n, s.wi, eps), s.wi);
        }
        out
    }

    /// Path traces `samples_per_pixel` samples for each pixel in
    /// `pixels` (row-major indices) and hands each pixel's mean to `sink`.
    /// The film-free entry point for embedders that own their framebuffer.
    pub fn render_pixels<S, R, F>(
        &self,
        scene: &S,
        sampler: &mut R,
        samples_per_pixel: u32,
        pixels: core::ops::Range<u32>,
        mut sink: F,
    ) where
        S: SceneQuery + ?Sized,
        R: Sampler,
        F: FnMut(u32, Vec3),
    {
        let width = scene.camera().width();
        for pixel in pixels {
            let (x, y) = ((pixel % width) as f32, (pixel / width) as f32);
            let mut sum = Vec3::ZERO;
            for _ in 0..samples_per_pixel {
                let film = Vec2::new(x + sampler.next_f32(), y + sampler.next_f32());
                sum += self.sample_film(scene, film, sampler).value;
            }
            sink(pixel, sum / samples_per_pixel.max(1) as f32);
        }
    }
}

/// A segment from a surface point `p` (normal `n`) to a light point `y`
/// (normal `light_n`), measured from `p`'s offset origin: where a ray from
/// `p` toward `y` starts.
struct LightConnection {
    origin: Vec3,
    /// Unit direction from `origin` to `y`.
    wi: Vec3,
    /// |y − origin|².
    dist2: f32,
    /// cos θ at the light, toward `origin` (positive on its front face).
    cos_light: f32,
}

fn light_connection(p: Vec3, n: Vec3, y: Vec3, light_n: Vec3, eps: f32) -> Option<LightConnection> {
    let origin = ray_origin(p, n, y, eps)?;
    let to_light = y - origin;
    let dist2 = to_light.length_squared();
    let wi = try_normalize(to_light)?;
    Some(LightConnection {
        origin,
        wi,
        dist2,
        cos_light: -light_n.dot(wi),
    })
}

#[cfg(test)]
mod tests {

    use super::*;
    use crate::camera::Camera;
    use crate::material::Material;
    use crate::sampler::PcgSampler;
    use crate::scene::{EmitterSample, Hit};
    use core::cell::Cell;

    /// The plane z = 0, front face +z, seen from z = 1 looking down: every
    /// camera ray hits it.
    struct Plane {
        camera: Camera,
        material: Material,
    }

    impl Plane {
        fn new(material: Material) -> Plane {
            let camera = Camera::look_at(Vec3::Z, Vec3::ZERO, Vec3::Y, 60.0, 4, 3).unwrap();
            Plane { camera, material }
        }
    }

    impl SceneQuery for Plane {
        fn intersect(&self, ray: &Ray, t_max: f32) -> Option<Hit> {
            let t = -ray.origin.z / ray.direction.z;
            (t > 0.0 && t < t_max).then(|| Hit {
                distance: t,
                position: ray.at(t),
                normal: Vec3::Z,
                material: self.material,
                primitive: 0,
            })
        }
        fn visible(&self, _: Vec3, _: Vec3) -> bool {
            true
        }
        fn sample_emitter(&self, _: [f32; 3]) -> Option<EmitterSample> {
            None
        }
        fn emitter_pdf(&self, _: u32, _: Vec3) -> f32 {
            0.0
        }
        fn camera(&self) -> &Camera {
            &self.camera
        }
    }

    /// Directly seen emission is exact: one segment, weight 1, whatever the
    /// film position; zero segments see nothing; an emitter that also
    /// reflects adds nothing more with a single plane (no other surface).
    #[test]
    fn direct_emission_is_exact() {
        let le = Vec3::new(0.5, 1.0, 2.0);
        let scene = Plane::new(Material {
            diffuse: Vec3::splat(0.5),
            ..Material::emitter(le)
        });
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
        let mut back = Plane::new(Material::emitter(le));
        back.camera = Camera::look_at(-Vec3::Z, Vec3::ZERO, Vec3::Y, 60.0, 4, 3).unwrap();
        assert_eq!(
            PathTracer::default()
                .sample_film(&back, Vec2::new(2.0, 1.5), &mut rng)
                .value,
            Vec3::ZERO
        );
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
                relaxation: scale,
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
}
