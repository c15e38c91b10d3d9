//! [`BvhScene`]: CWBVH traversal (obvhs) over all primitives.

use super::Geometry;
use super::shape::Shape;
use crate::scene::SceneDescription;
use glam::Vec3;
use obvhs::BvhBuildParams;
use obvhs::bvh2::reinsertion::ReinsertionOptimizer;
use obvhs::cwbvh::CwBvh;
use obvhs::cwbvh::bvh2_to_cwbvh::bvh2_to_cwbvh;
use obvhs::ploc::PlocBuilder;
use obvhs::ray::RayHit;
use tempera_kernel::{Camera, EmitterSample, Hit, Ray, SceneQuery};

/// The accelerated scene: one compressed 8-wide BVH over every triangle and
/// sphere, primitives stored in the BVH's leaf order. `Send + Sync`; build
/// once, query from every thread.
#[derive(Clone, Debug)]
pub struct BvhScene {
    geometry: Geometry,
    bvh: CwBvh,
    /// Primitive data in leaf order (`bvh.primitive_indices` applied), so
    /// traversal reads it without an indirection.
    shapes: Vec<Shape>,
    /// Primitive id of each leaf slot.
    ids: Vec<u32>,
}

impl BvhScene {
    /// Builds the BVH (PLOC with reinsertion, obvhs' `medium_build`
    /// parameters, collapsed to CWBVH with up to 3 primitives per leaf).
    /// Never fails: invalid primitives are left out (see the module docs).
    pub fn build(desc: &SceneDescription) -> BvhScene {
        let geometry = Geometry::new(desc);
        let aabbs: Vec<_> = geometry
            .shapes
            .iter()
            .map(|(_, s)| geometry.scaled_aabb(s))
            .collect();
        // `build_cwbvh` minus its debug-build validation, whose fixed 10⁻⁵
        // containment slack is below the quantization rounding of large
        // coordinates (it would panic in debug builds, not misbuild).
        let params = BvhBuildParams::medium_build();
        let mut bvh2 = PlocBuilder::with_capacity(aabbs.len()).build(
            params.ploc_search_distance,
            &aabbs,
            (0..aabbs.len() as u32).collect(),
            params.sort_precision,
            params.search_depth_threshold,
        );
        ReinsertionOptimizer::default().run(&mut bvh2, params.reinsertion_batch_ratio, None);
        let bvh = bvh2_to_cwbvh(&bvh2, params.max_prims_per_leaf.clamp(1, 3), true, false);
        let (ids, shapes) = bvh
            .primitive_indices
            .iter()
            .map(|&i| geometry.shapes[i as usize])
            .unzip();
        BvhScene {
            geometry,
            bvh,
            shapes,
            ids,
        }
    }

    /// Number of primitives in the BVH (valid triangles and spheres).
    pub fn primitive_count(&self) -> usize {
        self.shapes.len()
    }

    /// Number of 8-wide nodes.
    pub fn node_count(&self) -> usize {
        self.bvh.nodes.len()
    }
}

impl SceneQuery for BvhScene {
    #[inline]
    fn intersect(&self, ray: &Ray, t_max: f32) -> Option<Hit> {
        if self.shapes.is_empty() {
            return None;
        }
        let r = self.geometry.scaled_ray(ray.origin, ray.direction, t_max)?;
        let mut hit = RayHit::none();
        let shapes = &self.shapes;
        let found = self.bvh.ray_traverse(r, &mut hit, |r, slot| {
            shapes.get(slot).map_or(f32::INFINITY, |s| {
                s.intersect(r.origin, r.direction, r.tmax)
            })
        });
        if !found {
            return None;
        }
        let id = *self.ids.get(hit.primitive_id as usize)?;
        self.geometry.hit(ray, id, hit.t)
    }

    #[inline]
    fn visible(&self, a: Vec3, b: Vec3) -> bool {
        let r = match self.geometry.segment_ray(a, b) {
            Ok(Some(r)) => r,
            Ok(None) => return true,
            Err(()) => return false,
        };
        if self.shapes.is_empty() {
            return true;
        }
        let shapes = &self.shapes;
        self.bvh.ray_traverse_miss(r, |r, slot| {
            shapes.get(slot).map_or(f32::INFINITY, |s| {
                s.intersect(r.origin, r.direction, r.tmax)
            })
        })
    }

    fn sample_emitter(&self, u: [f32; 3]) -> Option<EmitterSample> {
        self.geometry.emitters.sample(u)
    }

    #[inline]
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
