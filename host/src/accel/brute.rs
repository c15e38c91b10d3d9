//! [`BruteForceScene`]: the reference, linear loops over the same primitives.

use super::Geometry;
use crate::scene::SceneDescription;
use glam::Vec3;
use tempera_kernel::{Camera, EmitterSample, Hit, Ray, SceneQuery};

/// The same primitives, intersection routines, emitter sampling and epsilon
/// as [`super::BvhScene`], searched by testing every primitive: slow, and
/// independent of the BVH, which is what the tests compare against. On an
/// exact tie in distance the lowest primitive id wins.
#[derive(Clone, Debug)]
pub struct BruteForceScene {
    geometry: Geometry,
}

impl BruteForceScene {
    pub fn build(desc: &SceneDescription) -> BruteForceScene {
        BruteForceScene {
            geometry: Geometry::new(desc),
        }
    }
}

impl SceneQuery for BruteForceScene {
    fn intersect(&self, ray: &Ray, t_max: f32) -> Option<Hit> {
        let r = self.geometry.scaled_ray(ray.origin, ray.direction, t_max)?;
        let mut best = (r.tmax, u32::MAX);
        for (id, shape) in &self.geometry.shapes {
            let t = shape.intersect(r.origin, r.direction, best.0);
            if t < best.0 {
                best = (t, *id);
            }
        }
        if best.1 == u32::MAX {
            return None;
        }
        self.geometry.hit(ray, best.1, best.0)
    }

    fn visible(&self, a: Vec3, b: Vec3) -> bool {
        let r = match self.geometry.segment_ray(a, b) {
            Ok(Some(r)) => r,
            Ok(None) => return true,
            Err(()) => return false,
        };
        self.geometry
            .shapes
            .iter()
            .all(|(_, s)| s.intersect(r.origin, r.direction, r.tmax) >= r.tmax)
    }

    fn sample_emitter(&self, u: [f32; 3]) -> Option<EmitterSample> {
        self.geometry.emitters.sample(u)
    }

    fn emitter_pdf(&self, primitive: u32, _position: Vec3) -> f32 {
        self.geometry.emitters.pdf(primitive)
    }

    fn camera(&self) -> &Camera {
        &self.geometry.camera
    }

    fn ray_epsilon(&self) -> f32 {
        self.geometry.epsilon
    }

    fn length_unit(&self) -> f32 {
        self.geometry.length_unit
    }
}
