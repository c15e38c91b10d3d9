//! [`Linear`]: the reference search, a loop over every primitive.

use super::{Geometry, PrimitiveSearch};
use obvhs::ray::Ray;

/// Tests every primitive: slow, and independent of the BVH. On an exact tie
/// in distance the lowest primitive id wins.
#[derive(Clone, Copy, Debug, Default)]
pub struct Linear;

impl PrimitiveSearch for Linear {
    fn build(_: &Geometry) -> Linear {
        Linear
    }

    fn closest(&self, geometry: &Geometry, r: Ray) -> Option<(u32, f32)> {
        let mut best = (r.tmax, u32::MAX);
        for (id, shape) in &geometry.shapes {
            let t = shape.intersect(r.origin, r.direction, best.0);
            if t < best.0 {
                best = (t, *id);
            }
        }
        (best.1 != u32::MAX).then_some((best.1, best.0))
    }

    fn unblocked(&self, geometry: &Geometry, r: Ray) -> bool {
        geometry
            .shapes
            .iter()
            .all(|(_, s)| s.intersect(r.origin, r.direction, r.tmax) >= r.tmax)
    }
}
