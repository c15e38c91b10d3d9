//! [`Bvh`]: CWBVH traversal (obvhs) over all primitives.

use super::shape::Shape;
use super::{Accelerated, Geometry, PrimitiveSearch};
use obvhs::BvhBuildParams;
use obvhs::cwbvh::CwBvh;
use obvhs::cwbvh::bvh2_to_cwbvh::bvh2_to_cwbvh;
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
    /// Binned SAH, one primitive per binary leaf (see [`super::sah`]),
    /// collapsed to CWBVH with up to 3 primitives per leaf.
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
        // No reinsertion pass (obvhs' `ReinsertionOptimizer`): for each moved
        // node it searches every box that contains it, all of them on nested
        // boxes (200 000 nested triangles: 5 s), and nothing bounds that.
        let bvh2 = super::sah::build(&aabbs);
        let bvh = bvh2_to_cwbvh(&bvh2, params.max_prims_per_leaf.clamp(1, 3), true, false);
        let (ids, shapes) = bvh
            .primitive_indices
            .iter()
            .map(|&i| geometry.shapes[i as usize])
            .unzip();
        Bvh { bvh, shapes, ids }
    }

    /// On exactly equal distances the lowest primitive id wins, as in the
    /// brute-force search, so the hit does not depend on the tree's shape.
    #[inline]
    fn closest(&self, _: &Geometry, r: Ray) -> Option<(u32, f32)> {
        if self.shapes.is_empty() {
            return None;
        }
        let mut hit = RayHit::none();
        let (shapes, ids) = (&self.shapes, &self.ids);
        // (t, id) of the best hit so far; obvhs keeps only strictly nearer
        // ones, so equal-t candidates are compared here.
        let mut best: Option<(f32, u32)> = None;
        self.bvh.ray_traverse(r, &mut hit, |r, slot| {
            let (Some(s), Some(&id)) = (shapes.get(slot), ids.get(slot)) else {
                return f32::INFINITY;
            };
            match best {
                Some((t_best, id_best)) => {
                    // `r.tmax` is `t_best`: admit a hit at exactly that t.
                    let t = s.intersect(r.origin, r.direction, t_best.next_up());
                    if t < t_best || (t == t_best && id < id_best) {
                        best = Some((t, id));
                    }
                    t
                }
                None => {
                    let t = s.intersect(r.origin, r.direction, r.tmax);
                    if t < r.tmax {
                        best = Some((t, id));
                    }
                    t
                }
            }
        });
        best.map(|(t, id)| (id, t))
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
