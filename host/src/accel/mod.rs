//! The host's [`SceneQuery`] over a [`SceneDescription`]: one
//! implementation, [`Accelerated`], with two ways to search the primitives:
//!
//! * [`BvhScene`] ([`Bvh`]), the fast one: one compressed 8-wide BVH (obvhs'
//!   CWBVH) over all triangles and spheres, the spheres entering the builder
//!   through their bounding boxes; the binary tree it is collapsed from is
//!   our own binned SAH build (`sah.rs`), O(n log n) and at most 64 deep on
//!   any input;
//! * [`BruteForceScene`] ([`Linear`]), the same primitives, intersection
//!   routines and emitter sampling behind plain linear loops: the
//!   independent reference the BVH is tested against.
//!
//! Primitive ids ([`Hit::primitive`], [`EmitterSample::primitive`]) are the
//! triangles' indices in `desc.triangles`, then `T + j` for sphere `j`. Of
//! hits at exactly the same distance (a quad's shared diagonal, duplicate
//! faces) both searches report the lowest id, so hits do not depend on the
//! tree's shape.
//!
//! # Scaled space
//!
//! Intersection runs on a copy of the geometry multiplied by a power of two
//! `s` chosen so that the scene's bounding-box diagonal lands in [1024, 2048).
//! Multiplying by a power of two is exact in binary floating point, so every
//! hit is bit-for-bit the one the original coordinates would give (`t` is
//! divided by `s` exactly on the way out). The reason is obvhs' node test,
//! which clips every box to `t ≥ 10⁻⁴` in absolute units: in a scene a
//! millimetre wide that would hide all geometry, while in scaled space it is
//! ≤ 10⁻⁷ of the scene's extent, two orders below [`SceneQuery::ray_epsilon`].
//!
//! # Robustness
//!
//! Nothing here panics on scene data or queries. Primitives with non-finite or
//! absurdly large coordinates (|x| > 10¹⁵), zero-area triangles (exactly
//! collinear vertices) and spheres with a radius that is not positive and
//! finite are left out of the BVH and of the emitters (they keep their id,
//! which is simply never reported). Rays with a non-finite origin or
//! direction, a zero direction, or `t_max` not positive miss; `visible` is
//! true for a zero-length segment and false for one with a non-finite end.

mod brute;
mod bvh;
mod emitters;
mod sah;
mod shape;

pub use brute::Linear;
pub use bvh::Bvh;

use crate::scene::SceneDescription;
use emitters::{EmitterShape, Emitters};
use glam::{DVec3, Vec3, Vec3A};
use shape::Shape;
use tempera_kernel::path_space::is_finite3;
use tempera_kernel::{Camera, EmitterPreimage, EmitterSample, Hit, Material, Ray, SceneQuery};

/// The accelerated scene: one compressed 8-wide BVH over every triangle and
/// sphere. `Send + Sync`; build once, query from every thread.
pub type BvhScene = Accelerated<Bvh>;

/// The same primitives, intersection routines, emitter sampling and epsilon
/// as [`BvhScene`], searched by testing every primitive: slow, and
/// independent of the BVH, which is what the tests compare against.
pub type BruteForceScene = Accelerated<Linear>;

/// A scene description behind a primitive search `S`. Everything but the
/// search (the scaled space, hit records, emitters, camera, epsilon) is
/// shared, so the BVH and its brute-force reference can only differ in
/// which primitive they find.
#[derive(Clone, Debug)]
pub struct Accelerated<S> {
    geometry: Geometry,
    search: S,
}

/// How an [`Accelerated`] scene finds primitives along a ray in scaled space.
pub(crate) trait PrimitiveSearch: Sized {
    fn build(geometry: &Geometry) -> Self;
    /// The nearest valid primitive hit before `ray.tmax`: (id, scaled t).
    fn closest(&self, geometry: &Geometry, ray: obvhs::ray::Ray) -> Option<(u32, f32)>;
    /// Whether no primitive is hit before `ray.tmax`.
    fn unblocked(&self, geometry: &Geometry, ray: obvhs::ray::Ray) -> bool;
}

// The searches are this module's two; keeping the trait crate-private keeps
// `Geometry` out of the public API.
#[allow(private_bounds)]
impl<S: PrimitiveSearch> Accelerated<S> {
    /// Never fails: invalid primitives are left out (see the module docs).
    pub fn build(desc: &SceneDescription) -> Self {
        let geometry = Geometry::new(desc);
        let search = S::build(&geometry);
        Accelerated { geometry, search }
    }
}

impl<S: PrimitiveSearch + Sync> SceneQuery for Accelerated<S> {
    #[inline]
    fn intersect(&self, ray: &Ray, t_max: f32) -> Option<Hit> {
        let r = self.geometry.scaled_ray(ray.origin, ray.direction, t_max)?;
        let (id, t) = self.search.closest(&self.geometry, r)?;
        self.geometry.hit(ray, id, t)
    }

    #[inline]
    fn visible(&self, a: Vec3, b: Vec3) -> bool {
        match self.geometry.segment_ray(a, b) {
            Ok(Some(r)) => self.search.unblocked(&self.geometry, r),
            Ok(None) => true,
            Err(()) => false,
        }
    }

    fn sample_emitter(&self, u: [f32; 3]) -> Option<EmitterSample> {
        self.geometry.emitters.sample(u)
    }

    #[inline]
    fn emitter_pdf(&self, primitive: u32, _position: Vec3) -> f32 {
        self.geometry.emitters.pdf(primitive)
    }

    fn emitter_preimage(&self, primitive: u32, position: Vec3) -> Option<EmitterPreimage> {
        self.geometry.emitters.preimage(primitive, position)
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

/// Coordinates beyond this (in scene units) make a primitive invalid: the
/// builder's surface-area arithmetic must stay far from f32 overflow.
const MAX_COORDINATE: f32 = 1e15;

/// How the hit point's normal is found, by primitive id.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Surface {
    /// Unit geometric normal of the front face.
    Triangle {
        normal: Vec3,
    },
    Sphere {
        center: Vec3,
        inv_radius: f32,
    },
    /// Left out of the acceleration structure; never hit.
    Invalid,
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct PrimitiveInfo {
    surface: Surface,
    /// Index into `Geometry::materials` (always in range).
    material: u32,
}

/// Everything both searches share: primitive data, emitters, camera, the
/// scaled space and the ray epsilon.
#[derive(Clone, Debug)]
pub(crate) struct Geometry {
    camera: Camera,
    /// The scene's materials plus a trailing black one that out-of-range
    /// material indices are mapped to.
    materials: Vec<Material>,
    /// By primitive id (T + S entries).
    info: Vec<PrimitiveInfo>,
    /// The valid primitives in scaled space, in id order, with their ids.
    shapes: Vec<(u32, Shape)>,
    /// Scene → scaled space factor (a power of two) and its inverse.
    scale: f32,
    inv_scale: f32,
    /// Bounding-box padding in scaled space (see `scaled_aabb`).
    padding: f32,
    epsilon: f32,
    /// Unit of length of the path-space densities: a tenth of the scene's
    /// diagonal, independent of where the scene sits (the default,
    /// 10⁴ × epsilon, grows with the distance from the origin).
    length_unit: f32,
    emitters: Emitters,
}

fn coordinates_ok(p: Vec3) -> bool {
    is_finite3(p) && p.abs().max_element() <= MAX_COORDINATE
}

impl Geometry {
    pub(crate) fn new(desc: &SceneDescription) -> Geometry {
        let black = desc.materials.len() as u32;
        let mut materials: Vec<Material> = desc.materials.iter().map(|m| m.material).collect();
        materials.push(Material::BLACK);
        let material_of = |m: u32| if m < black { m } else { black };

        let triangle_count = desc.triangles.len();
        let primitive_count = triangle_count + desc.spheres.len();
        let mut info = Vec::with_capacity(primitive_count);
        let mut lo = Vec3::splat(f32::INFINITY);
        let mut hi = Vec3::splat(f32::NEG_INFINITY);
        for t in &desc.triangles {
            let [v0, v1, v2] = t.vertices;
            let mut surface = Surface::Invalid;
            if coordinates_ok(v0) && coordinates_ok(v1) && coordinates_ok(v2) {
                let n = (v1.as_dvec3() - v0.as_dvec3()).cross(v2.as_dvec3() - v0.as_dvec3());
                if n != DVec3::ZERO {
                    surface = Surface::Triangle {
                        normal: n.normalize().as_vec3(),
                    };
                    lo = lo.min(v0.min(v1).min(v2));
                    hi = hi.max(v0.max(v1).max(v2));
                }
            }
            info.push(PrimitiveInfo {
                surface,
                material: material_of(t.material),
            });
        }
        for s in &desc.spheres {
            let mut surface = Surface::Invalid;
            let r = s.radius;
            if coordinates_ok(s.center) && r > 0.0 && r <= MAX_COORDINATE {
                let (a, b) = (s.center - Vec3::splat(r), s.center + Vec3::splat(r));
                if coordinates_ok(a) && coordinates_ok(b) {
                    surface = Surface::Sphere {
                        center: s.center,
                        inv_radius: 1.0 / r,
                    };
                    lo = lo.min(a);
                    hi = hi.max(b);
                }
            }
            info.push(PrimitiveInfo {
                surface,
                material: material_of(s.material),
            });
        }

        let any = lo.x <= hi.x;
        let (diagonal, max_abs) = if any {
            ((hi - lo).length(), lo.abs().max(hi.abs()).max_element())
        } else {
            (0.0, 0.0)
        };
        let exponent = if diagonal > 0.0 && diagonal.is_finite() {
            (10 - diagonal.log2().floor() as i32).clamp(-100, 100)
        } else {
            0
        };
        let scale = 2.0f32.powi(exponent);
        let inv_scale = 2.0f32.powi(-exponent);
        // Quantized CWBVH child boxes are conservative only up to the
        // rounding of `box − node origin`, about one ulp of the largest
        // coordinate: pad by 2⁻²⁰ of it (≈ 8 ulps) so that grazing rays along
        // flat, axis-aligned walls do not slip between boxes.
        let padding = max_abs * scale * (1.0 / 1_048_576.0);
        let epsilon = ray_epsilon(diagonal, max_abs);
        let length_unit = if diagonal > 0.0 && diagonal.is_finite() {
            diagonal * 0.1
        } else {
            1.0
        };

        let mut shapes = Vec::with_capacity(primitive_count);
        let mut candidates = Vec::new();
        for (id, (t, i)) in desc.triangles.iter().zip(&info).enumerate() {
            let Surface::Triangle { normal } = i.surface else {
                continue;
            };
            let [v0, v1, v2] = t.vertices.map(|v| Vec3A::from(v * scale));
            shapes.push((
                id as u32,
                Shape::Triangle {
                    v0,
                    e1: v1 - v0,
                    e2: v2 - v0,
                },
            ));
            let m = &materials[i.material as usize];
            if m.is_emissive() {
                let shape = EmitterShape::Triangle {
                    v: t.vertices,
                    normal,
                };
                candidates.push((id as u32, shape, m.emission));
            }
        }
        for (j, (s, i)) in desc.spheres.iter().zip(&info[triangle_count..]).enumerate() {
            if !matches!(i.surface, Surface::Sphere { .. }) {
                continue;
            }
            let id = (triangle_count + j) as u32;
            let r = s.radius * scale;
            shapes.push((
                id,
                Shape::Sphere {
                    center: Vec3A::from(s.center * scale),
                    radius2: r * r,
                },
            ));
            let m = &materials[i.material as usize];
            if m.is_emissive() {
                let shape = EmitterShape::Sphere {
                    center: s.center,
                    radius: s.radius,
                };
                candidates.push((id, shape, m.emission));
            }
        }
        let emitters = Emitters::new(candidates, primitive_count);

        Geometry {
            camera: desc.camera,
            materials,
            info,
            shapes,
            scale,
            inv_scale,
            padding,
            epsilon,
            length_unit,
            emitters,
        }
    }

    /// The ray in scaled space, as obvhs wants it, or `None` when the query
    /// is degenerate (it then misses).
    #[inline(always)]
    fn scaled_ray(&self, origin: Vec3, direction: Vec3, t_max: f32) -> Option<obvhs::ray::Ray> {
        let origin = Vec3A::from(origin * self.scale);
        let direction = Vec3A::from(direction);
        let tmax = t_max * self.scale;
        let ok =
            origin.is_finite() && direction.is_finite() && direction != Vec3A::ZERO && tmax > 0.0;
        if !ok {
            return None;
        }
        Some(obvhs::ray::Ray {
            origin,
            direction,
            inv_direction: Vec3A::new(
                inverse(direction.x),
                inverse(direction.y),
                inverse(direction.z),
            ),
            tmin: 0.0,
            tmax,
        })
    }

    /// The scaled-space ray of the open segment from `a` to `b`:
    /// `Ok(None)` for a zero-length segment, `Err(())` when degenerate.
    #[inline(always)]
    fn segment_ray(&self, a: Vec3, b: Vec3) -> Result<Option<obvhs::ray::Ray>, ()> {
        let d = b - a;
        let length = d.length();
        if length == 0.0 {
            return Ok(None);
        }
        if !(length.is_finite() && is_finite3(a)) {
            return Err(());
        }
        self.scaled_ray(a, d * (1.0 / length), length)
            .map(Some)
            .ok_or(())
    }

    /// The kernel's hit record for a scaled-space hit at `t` on primitive `id`.
    #[inline(always)]
    fn hit(&self, ray: &Ray, id: u32, t: f32) -> Option<Hit> {
        let info = self.info.get(id as usize)?;
        let distance = t * self.inv_scale;
        let position = ray.at(distance);
        let normal = match info.surface {
            Surface::Triangle { normal } => normal,
            Surface::Sphere { center, inv_radius } => (position - center) * inv_radius,
            Surface::Invalid => return None,
        };
        Some(Hit {
            distance,
            position,
            normal,
            material: self.materials[info.material as usize],
            primitive: id,
        })
    }

    /// The primitive's scaled-space box, padded (see `padding`).
    fn scaled_aabb(&self, shape: &Shape) -> obvhs::aabb::Aabb {
        let (lo, hi) = match *shape {
            Shape::Triangle { v0, e1, e2 } => {
                let (v1, v2) = (v0 + e1, v0 + e2);
                (v0.min(v1).min(v2), v0.max(v1).max(v2))
            }
            Shape::Sphere { center, radius2 } => {
                let r = Vec3A::splat(radius2.sqrt());
                (center - r, center + r)
            }
        };
        let pad = Vec3A::splat(self.padding);
        obvhs::aabb::Aabb::new(lo - pad, hi + pad)
    }
}

/// `1 / x`, with near-zero components replaced by ±10³⁰ of the sign the
/// traversal's octant test (`x < 0`) sees, so that slab distances stay finite
/// and the near/far planes are chosen consistently. (obvhs' own
/// `safe_inverse` clamps at |x| ≤ 1.2·10⁻⁷, which shortens boxes along
/// nearly-parallel axes and can lose hits on grazing rays.)
#[inline(always)]
fn inverse(x: f32) -> f32 {
    if x.abs() > 1e-30 {
        1.0 / x
    } else if x < 0.0 {
        -1e30
    } else {
        1e30
    }
}

/// Offset distance for the kernel, scene diagonal × 10⁻⁵ + max |coordinate| ×
/// 10⁻⁶:
///
/// * the diagonal term makes the offset proportional to the scene, so the
///   same room modelled in millimetres or kilometres behaves the same; 10⁻⁵
///   keeps it far below any feature a scene would model;
/// * the coordinate term covers f32 rounding, which is relative to the size
///   of the coordinates, not of the scene: a hit point (and a Möller–Trumbore
///   or sphere root) is accurate to a few ulps of max |coordinate|, and
///   10⁻⁶ ≈ 8 ulps. It dominates only for scenes far from the origin
///   compared to their size (a 1 m room at 10⁴ m).
///
/// An empty or degenerate scene gets the kernel's default 10⁻⁴.
fn ray_epsilon(diagonal: f32, max_abs: f32) -> f32 {
    let e = diagonal * 1e-5 + max_abs * 1e-6;
    if e > 0.0 && e.is_finite() { e } else { 1e-4 }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inverse_keeps_sign_convention() {
        assert_eq!(inverse(0.0), 1e30);
        assert_eq!(inverse(-0.0), 1e30);
        assert_eq!(inverse(-1e-35), -1e30);
        assert_eq!(inverse(0.5), 2.0);
    }

    #[test]
    fn epsilon_scales() {
        assert!((ray_epsilon(1.0, 0.5) - 1.05e-5).abs() < 1e-9);
        assert_eq!(ray_epsilon(0.0, 0.0), 1e-4);
    }
}
