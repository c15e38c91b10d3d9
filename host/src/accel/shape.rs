//! Ray/primitive intersection in the scaled space of [`super::Geometry`].
//!
//! Both routines return the ray parameter of the nearest hit with
//! `0 < t < t_max`, or `f32::INFINITY` for a miss (the sentinel obvhs'
//! traversal compares against `tmax`). Every comparison is written so that a
//! NaN anywhere makes it fail, which turns degenerate input into a miss.

use glam::Vec3A;

/// One primitive as the intersection loop sees it, in scaled coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Shape {
    /// Möller–Trumbore data: first vertex and the two edges from it.
    Triangle {
        v0: Vec3A,
        e1: Vec3A,
        e2: Vec3A,
    },
    Sphere {
        center: Vec3A,
        radius2: f32,
    },
}

impl Shape {
    #[inline(always)]
    pub(crate) fn intersect(&self, origin: Vec3A, direction: Vec3A, t_max: f32) -> f32 {
        match *self {
            Shape::Triangle { v0, e1, e2 } => {
                intersect_triangle(v0, e1, e2, origin, direction, t_max)
            }
            Shape::Sphere { center, radius2 } => {
                intersect_sphere(center, radius2, origin, direction, t_max)
            }
        }
    }
}

/// Möller–Trumbore (1997), two-sided, with precomputed edges. A degenerate
/// triangle has `det = 0`, so `inv_det` is infinite and `u` is ±∞ or NaN:
/// the range test rejects it.
#[inline(always)]
fn intersect_triangle(
    v0: Vec3A,
    e1: Vec3A,
    e2: Vec3A,
    origin: Vec3A,
    direction: Vec3A,
    t_max: f32,
) -> f32 {
    let p = direction.cross(e2);
    let det = e1.dot(p);
    let inv_det = 1.0 / det;
    let s = origin - v0;
    let u = s.dot(p) * inv_det;
    if !(0.0..=1.0).contains(&u) {
        return f32::INFINITY;
    }
    let q = s.cross(e1);
    let v = direction.dot(q) * inv_det;
    if !(v >= 0.0 && u + v <= 1.0) {
        return f32::INFINITY;
    }
    let t = e2.dot(q) * inv_det;
    if t > 0.0 && t < t_max {
        t
    } else {
        f32::INFINITY
    }
}

/// Ray/sphere after Haines et al., "Precision Improvements for Ray/Sphere
/// Intersection" (Ray Tracing Gems, ch. 7): the discriminant comes from the
/// distance between the centre and the ray's line (no cancellation of two
/// large squares), and the roots from the numerically stable pair
/// `q / a`, `c / q`. Works for non-unit directions.
#[inline(always)]
fn intersect_sphere(
    center: Vec3A,
    radius2: f32,
    origin: Vec3A,
    direction: Vec3A,
    t_max: f32,
) -> f32 {
    let f = origin - center;
    let a = direction.dot(direction);
    let b = f.dot(direction); // half the linear coefficient
    let l = f - direction * (b / a); // centre → closest point of the line
    let disc = radius2 - l.dot(l); // (b² − a c) / a
    if disc < 0.0 || disc.is_nan() {
        return f32::INFINITY;
    }
    let q = -(b + (a * disc).sqrt().copysign(b));
    let c = f.dot(f) - radius2;
    let t0 = c / q;
    let t1 = q / a;
    let (near, far) = if t0 < t1 { (t0, t1) } else { (t1, t0) };
    if near > 0.0 && near < t_max {
        near
    } else if far > 0.0 && far < t_max {
        far
    } else {
        f32::INFINITY
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::vec3a;

    #[test]
    fn sphere_from_outside_inside_and_behind() {
        let s = Shape::Sphere {
            center: vec3a(0.0, 0.0, 5.0),
            radius2: 1.0,
        };
        let d = vec3a(0.0, 0.0, 1.0);
        assert_eq!(s.intersect(Vec3A::ZERO, d, f32::INFINITY), 4.0);
        assert_eq!(s.intersect(vec3a(0.0, 0.0, 5.0), d, f32::INFINITY), 1.0);
        assert_eq!(
            s.intersect(vec3a(0.0, 0.0, 7.0), d, f32::INFINITY),
            f32::INFINITY
        );
        assert_eq!(s.intersect(Vec3A::ZERO, d, 3.0), f32::INFINITY);
        assert_eq!(s.intersect(Vec3A::ZERO, -d, f32::INFINITY), f32::INFINITY);
    }

    #[test]
    fn triangle_two_sided_and_degenerate() {
        let t = Shape::Triangle {
            v0: vec3a(-1.0, -1.0, 2.0),
            e1: vec3a(3.0, 0.0, 0.0),
            e2: vec3a(0.0, 3.0, 0.0),
        };
        let d = vec3a(0.0, 0.0, 1.0);
        assert_eq!(t.intersect(Vec3A::ZERO, d, f32::INFINITY), 2.0);
        assert_eq!(t.intersect(vec3a(0.0, 0.0, 4.0), -d, f32::INFINITY), 2.0);
        let flat = Shape::Triangle {
            v0: vec3a(-1.0, -1.0, 2.0),
            e1: vec3a(3.0, 0.0, 0.0),
            e2: vec3a(6.0, 0.0, 0.0),
        };
        assert_eq!(flat.intersect(Vec3A::ZERO, d, f32::INFINITY), f32::INFINITY);
        let nan = vec3a(f32::NAN, 0.0, 1.0);
        assert_eq!(t.intersect(Vec3A::ZERO, nan, f32::INFINITY), f32::INFINITY);
    }
}
