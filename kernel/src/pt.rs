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
mod tests;
