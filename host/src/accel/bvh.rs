//! [`Bvh`]: CWBVH traversal (obvhs) over all primitives.

use super::shape::Shape;
use super::{Accelerated, Geometry, PrimitiveSearch};
use obvhs::BvhBuildParams;
use obvhs::bvh2::reinsertion::ReinsertionOptimizer;
use obvhs::cwbvh::CwBvh;
use obvhs::cwbvh::bvh2_to_cwbvh::bvh2_to_cwbvh;
use obvhs::ploc::PlocBuilder;
use obvhs::ray::{Ray, RayHit};

/// One compressed 8-wide BVH over every triangle and sphere, primitives
/// stored in the BVH's leaf order.
#[derive(Clone, Debug)]
pub struct Bvh {
    bvh: CwBvh,
    /// Primitive data in leaf order (`bvh.primitive_indices` applied), so
    /// traversal reads it without an indirection.
    shapes: Vec<Shape>,
    /// Primitive id of each leaf slot.
    ids: Vec<u32>,
}

impl PrimitiveSearch for Bvh {
    /// PLOC with reinsertion, obvhs' `medium_build` parameters, collapsed to
    /// CWBVH with up to 3 primitives per leaf.
    fn build(geometry: &Geometry) -> Bvh {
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
        Bvh { bvh, shapes, ids }
    }

    #[inline]
    fn closest(&self, _: &Geometry, r: Ray) -> Option<(u32, f32)> {
        if self.shapes.is_empty() {
            return None;
        }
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
        Some((*self.ids.get(hit.primitive_id as usize)?, hit.t))
    }

    #[inline]
    fn unblocked(&self, _: &Geometry, r: Ray) -> bool {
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
}

impl Accelerated<Bvh> {
    /// Number of primitives in the BVH (valid triangles and spheres).
    pub fn primitive_count(&self) -> usize {
        self.search.shapes.len()
    }

    /// Number of 8-wide nodes.
    pub fn node_count(&self) -> usize {
        self.search.bvh.nodes.len()
    }
}
