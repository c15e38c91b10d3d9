//! Unidirectional path tracing with next-event estimation, combined with
//! material sampling by multiple importance sampling (power heuristic), and
//! Russian roulette. It is the project's unbiased reference: every other
//! method is tested against it, so it is kept plain.
//!
//! Path length is counted in segments: a camera ray that hits an emitter
//! directly is a path of one segment; `max_segments` bounds the longest path
//! that contributes.

use crate::math::{Ray, is_finite3, power_heuristic, try_normalize};
use crate::sampler::Sampler;
use crate::scene::{SceneQuery, offset_point};
use glam::{Vec2, Vec3};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathTracer {
    /// Longest path that contributes, in segments (camera to light). Default 16.
    pub max_segments: u32,
    /// Russian roulette starts once a path has this many segments.
    pub roulette_after: u32,
    /// Glossiness scale the materials are evaluated at (1 = the real scene).
    pub glossiness_scale: f32,
}

impl Default for PathTracer {
    fn default() -> Self {
        PathTracer {
            max_segments: 16,
            roulette_after: 3,
            glossiness_scale: 1.0,
        }
    }
}

/// What one path-traced sample returned, with the number of contributions
/// that were dropped for not being finite (a scene bug worth reporting).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Radiance {
    pub value: Vec3,
    pub dropped_non_finite: u32,
}

impl PathTracer {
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
        let scale = self.glossiness_scale;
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
        // Solid-angle density of the material sample that made `ray`; 0 for
        // the camera ray, which light sampling cannot produce.
        let mut material_pdf = 0.0f32;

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
                let weight = if material_pdf == 0.0 {
                    1.0
                } else {
                    let cos_light = n.dot(wo);
                    let light_pdf = scene.emitter_pdf(hit.primitive, hit.position)
                        * hit.distance
                        * hit.distance
                        / cos_light;
                    power_heuristic(material_pdf, light_pdf)
                };
                add(throughput * le * weight);
            }
            if segments == self.max_segments || !material.reflects() {
                break;
            }

            // Next-event estimation: a path one segment longer ending on a
            // sampled emitter point.
            if let Some(light) = scene.sample_emitter(sampler.next_3()) {
                let to_light = light.position - hit.position;
                let dist2 = to_light.length_squared();
                let light_n = try_normalize(light.normal);
                if let (Some(wi), Some(light_n)) = (try_normalize(to_light), light_n) {
                    let cos_light = -light_n.dot(wi);
                    let f = material.eval(n, wo, wi, scale);
                    if cos_light > 0.0 && f.max_element() > 0.0 && light.pdf_area > 0.0 {
                        let a = offset_point(hit.position, n, wi, eps);
                        let b = offset_point(light.position, light_n, -wi, eps);
                        if scene.visible(a, b) {
                            let light_pdf = light.pdf_area * dist2 / cos_light;
                            let weight = power_heuristic(light_pdf, material.pdf(n, wo, wi, scale));
                            add(throughput * f * n.dot(wi).abs() * light.radiance * weight
                                / light_pdf);
                        }
                    }
                }
            }

            // Material sampling continues the path.
            let Some(s) = material.sample(n, wo, sampler.next_3(), scale) else {
                break;
            };
            throughput *= s.value * (n.dot(s.wi).abs() / s.pdf);
            material_pdf = s.pdf;
            segments += 1;
            if segments > self.roulette_after {
                let survive = throughput.max_element().min(0.95);
                if !(sampler.next_f32() < survive) {
                    break;
                }
                throughput /= survive;
            }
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
