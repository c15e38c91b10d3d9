//! A scene of analytic spheres and parallelograms over borrowed slices: the
//! [`SceneQuery`] the kernel's example, the firmware, the fuzz targets and
//! the tests render, and a complete, allocation-free answer to the trait for
//! an embedder with a handful of shapes (a real one would put a BVH behind
//! the same five questions).
//!
//! The geometry is plain data the scene borrows (`static` arrays in flash
//! on a microcontroller, vectors in a test), so building an
//! [`AnalyticScene`] costs one pass over it to sum the emitters' area.
//! Primitive ids, which the kernel hands back to
//! [`SceneQuery::emitter_pdf`], number the spheres first, then the
//! parallelograms, each in slice order.
//!
//! The scene never panics and answers only finite values, whatever the
//! data: a sphere whose radius is not positive is never hit; a
//! parallelogram with parallel or zero edges has no area and no normal, so
//! it is never sampled and a ray that grazes its line ends on its zero
//! normal (the kernel ends such a path); a shape with NaN coordinates or
//! one so large that its hit point or normal overflows f32 is never hit.
//! Emitters are the shapes with emission, a positive finite area and
//! finite points.
//!
//! [`glossy_box`] is the shipped room the example and the firmware render.

use crate::camera::Camera;
use crate::material::Material;
use crate::math::{Ray, is_finite3, try_normalize, turn_fraction};
use crate::scene::{EmitterPreimage, EmitterSample, Hit, SceneQuery};
use core::f32::consts::PI;
use glam::Vec3;

/// The ray epsilon of a scene built by [`AnalyticScene::new`]: small against
/// rooms a few units across, large against the f32 rounding of the
/// intersection routines there (~10⁻⁷ × the extent).
pub const DEFAULT_RAY_EPSILON: f32 = 1e-4;

/// Below this |det| (= area · |cos θ| of the ray against the plane, in
/// squared scene units) a ray counts as parallel to a parallelogram. An
/// absolute bound, as in the renders it was tuned on: it hides a
/// parallelogram only from rays within 10⁻¹² / area rad of its plane.
const PARALLEL_DET: f32 = 1e-12;

/// A sphere. Its front face (the side its normal points to, the side that
/// emits if the material emits) is the outside, or the inside when
/// `inward` is set (for a scene seen from within it).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sphere {
    /// Centre.
    pub center: Vec3,
    /// Radius; a sphere whose radius is not positive is never hit.
    pub radius: f32,
    /// True when the inside is the front face.
    pub inward: bool,
    /// The surface's material.
    pub material: Material,
}

/// A parallelogram `corner + u·edge1 + v·edge2`, u, v ∈ [0, 1]. Its front
/// face is the side `edge1 × edge2` points to: for a light, the side that
/// emits (the materials reflect on both sides).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Parallelogram {
    /// The corner at u = v = 0.
    pub corner: Vec3,
    /// The edge along u.
    pub edge1: Vec3,
    /// The edge along v.
    pub edge2: Vec3,
    /// The surface's material.
    pub material: Material,
}

impl Sphere {
    /// A sphere with its front face outside.
    pub const fn new(center: Vec3, radius: f32, material: Material) -> Sphere {
        Sphere {
            center,
            radius,
            inward: false,
            material,
        }
    }

    /// The same sphere with its front face inside.
    pub const fn facing_inward(self) -> Sphere {
        Sphere {
            inward: true,
            ..self
        }
    }

    /// Surface area 4πr² (0 for a sphere that is never hit, NaN for NaN).
    pub fn area(&self) -> f32 {
        if self.radius > 0.0 {
            4.0 * PI * self.radius * self.radius
        } else {
            0.0
        }
    }

    /// The nearer root of |o + t d − c|² = r² in (0, `t_max`) and the
    /// front-facing normal there (length r).
    fn hit(&self, ray: &Ray, t_max: f32) -> Option<(f32, Vec3)> {
        if !(self.radius > 0.0) {
            return None;
        }
        // t² + 2 b t + c = 0 for a unit direction, with c as (|oc| − r)(|oc| + r)
        // rather than |oc|² − r²: accurate for origins on or near the
        // surface, which is where every secondary ray starts.
        let oc = ray.origin - self.center;
        let b = ray.direction.dot(oc);
        let len = oc.length();
        let c = (len - self.radius) * (len + self.radius);
        let disc = b * b - c;
        if !(disc >= 0.0) {
            return None;
        }
        // The pair of roots without cancellation.
        let q = -(b + libm::copysignf(libm::sqrtf(disc), b));
        let (r0, r1) = (q, if q != 0.0 { c / q } else { 0.0 });
        let (t0, t1) = (r0.min(r1), r0.max(r1));
        // No self-intersection epsilon: the kernel has moved the origin off
        // the surface by `ray_epsilon` toward the side the ray leaves to.
        let t = if t0 > 0.0 { t0 } else { t1 };
        if !(t > 0.0 && t < t_max) {
            return None;
        }
        let outward = ray.at(t) - self.center;
        let normal = if self.inward { -outward } else { outward };
        is_finite3(normal).then_some((t, normal))
    }

    /// A uniform point on the sphere from two uniforms, with its front
    /// normal (unit).
    fn sample(&self, u1: f32, u2: f32) -> (Vec3, Vec3) {
        let z = 1.0 - 2.0 * u1;
        let r = libm::sqrtf((1.0 - z * z).max(0.0));
        let phi = 2.0 * PI * u2;
        let d = Vec3::new(r * libm::cosf(phi), r * libm::sinf(phi), z);
        (
            self.center + d * self.radius,
            if self.inward { -d } else { d },
        )
    }

    /// The (u1, u2) that [`Sphere::sample`] maps to `position`.
    fn preimage(&self, position: Vec3) -> [f32; 2] {
        let d = (position - self.center) / self.radius;
        let u1 = (0.5 * (1.0 - d.z)).clamp(0.0, ONE_BELOW);
        [u1, turn_fraction(d.y, d.x)]
    }
}

/// The largest f32 below 1.
const ONE_BELOW: f32 = 1.0 - f32::EPSILON / 2.0;

impl Parallelogram {
    /// The parallelogram `corner + u·edge1 + v·edge2`.
    pub const fn new(corner: Vec3, edge1: Vec3, edge2: Vec3, material: Material) -> Parallelogram {
        Parallelogram {
            corner,
            edge1,
            edge2,
            material,
        }
    }

    /// The front normal `edge1 × edge2`, whose length is the area.
    pub fn normal(&self) -> Vec3 {
        self.edge1.cross(self.edge2)
    }

    /// Area |edge1 × edge2|.
    pub fn area(&self) -> f32 {
        self.normal().length()
    }

    /// Möller–Trumbore, with the parallelogram's u, v ∈ [0, 1] instead of
    /// the triangle's u, v ≥ 0, u + v ≤ 1: the hit in (0, `t_max`) and the
    /// front normal there (length = area).
    fn hit(&self, ray: &Ray, t_max: f32) -> Option<(f32, Vec3)> {
        let p = ray.direction.cross(self.edge2);
        let det = self.edge1.dot(p);
        if !(det.abs() > PARALLEL_DET) {
            return None;
        }
        let inv = 1.0 / det;
        let s = ray.origin - self.corner;
        let u = s.dot(p) * inv;
        if !(0.0..=1.0).contains(&u) {
            return None;
        }
        let qv = s.cross(self.edge1);
        let v = ray.direction.dot(qv) * inv;
        if !(0.0..=1.0).contains(&v) {
            return None;
        }
        let t = self.edge2.dot(qv) * inv;
        if !(t > 0.0 && t < t_max) {
            return None;
        }
        let normal = self.normal();
        is_finite3(normal).then_some((t, normal))
    }

    /// The point at (u, v) with the front normal: uniform on the
    /// parallelogram for uniform (u, v), since the map has the constant
    /// Jacobian |edge1 × edge2|.
    fn sample(&self, u1: f32, u2: f32) -> (Vec3, Vec3) {
        (
            self.corner + self.edge1 * u1 + self.edge2 * u2,
            self.normal(),
        )
    }

    /// The (u1, u2) that [`Parallelogram::sample`] maps to `position`
    /// (least squares off the plane).
    fn preimage(&self, position: Vec3) -> [f32; 2] {
        let d = position - self.corner;
        let (a, b, c) = (
            self.edge1.dot(self.edge1),
            self.edge1.dot(self.edge2),
            self.edge2.dot(self.edge2),
        );
        let (p, q) = (d.dot(self.edge1), d.dot(self.edge2));
        let det = a * c - b * b;
        if !(det > 0.0) {
            return [0.0, 0.0];
        }
        let u1 = (c * p - b * q) / det;
        let u2 = (a * q - b * p) / det;
        [u1.clamp(0.0, ONE_BELOW), u2.clamp(0.0, ONE_BELOW)]
    }
}

/// One primitive of a scene, whichever its shape.
#[derive(Clone, Copy)]
enum Shape<'a> {
    Sphere(&'a Sphere),
    Parallelogram(&'a Parallelogram),
}

impl<'a> Shape<'a> {
    fn material(&self) -> &'a Material {
        match self {
            Shape::Sphere(s) => &s.material,
            Shape::Parallelogram(q) => &q.material,
        }
    }

    /// The area with which the shape takes part in emitter sampling: its
    /// area when it emits, that area is a positive f32 and every point of
    /// the shape is finite (so that every sample is), else 0.
    fn emitter_area(&self) -> f32 {
        if !self.material().is_emissive() {
            return 0.0;
        }
        let (area, extent) = match self {
            Shape::Sphere(s) => (s.area(), s.center.abs() + Vec3::splat(s.radius)),
            Shape::Parallelogram(q) => (q.area(), q.corner.abs() + q.edge1.abs() + q.edge2.abs()),
        };
        if area > 0.0 && area.is_finite() && is_finite3(extent) {
            area
        } else {
            0.0
        }
    }

    fn sample(&self, u1: f32, u2: f32) -> (Vec3, Vec3) {
        match self {
            Shape::Sphere(s) => s.sample(u1, u2),
            Shape::Parallelogram(q) => q.sample(u1, u2),
        }
    }

    fn preimage(&self, position: Vec3) -> [f32; 2] {
        match self {
            Shape::Sphere(s) => s.preimage(position),
            Shape::Parallelogram(q) => q.preimage(position),
        }
    }
}

/// Spheres and parallelograms over borrowed slices, with a camera.
///
/// Emitter sampling chooses an emitter with probability area / total area
/// and a point uniformly on it, so every point of every emitter has the
/// same area density 1 / (total emitter area): [`SceneQuery::emitter_pdf`]
/// is exact for any point, whatever its position.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AnalyticScene<'a> {
    spheres: &'a [Sphere],
    parallelograms: &'a [Parallelogram],
    camera: Camera,
    ray_epsilon: f32,
    /// Total area of the emitters.
    emitter_area: f32,
    /// 1 / `emitter_area`, or 0 when no point is sampled (no emitter, a
    /// total area whose inverse f32 cannot hold, or sampling switched off).
    emitter_density: f32,
}

impl<'a> AnalyticScene<'a> {
    /// The scene of `spheres` (primitive ids 0, 1, …) and `parallelograms`
    /// (the ids after the spheres'), seen by `camera`, with
    /// [`DEFAULT_RAY_EPSILON`].
    pub fn new(
        spheres: &'a [Sphere],
        parallelograms: &'a [Parallelogram],
        camera: Camera,
    ) -> AnalyticScene<'a> {
        let mut scene = AnalyticScene {
            spheres,
            parallelograms,
            camera,
            ray_epsilon: DEFAULT_RAY_EPSILON,
            emitter_area: 0.0,
            emitter_density: 0.0,
        };
        scene.emitter_area = scene
            .shapes()
            .map(|(_, s)| s.emitter_area())
            .fold(0.0, |a, b| a + b);
        let density = 1.0 / scene.emitter_area;
        // A subnormal total area has no finite density.
        if density > 0.0 && density.is_finite() {
            scene.emitter_density = density;
        }
        scene
    }

    /// The same scene with another [`SceneQuery::ray_epsilon`]; a negative
    /// or non-finite value counts as [`DEFAULT_RAY_EPSILON`].
    pub fn with_ray_epsilon(mut self, epsilon: f32) -> AnalyticScene<'a> {
        self.ray_epsilon = if epsilon >= 0.0 && epsilon.is_finite() {
            epsilon
        } else {
            DEFAULT_RAY_EPSILON
        };
        self
    }

    /// The same scene offering no emitter sampling (`sample_emitter` is
    /// `None`, `emitter_pdf` 0): the path tracer then finds the emitters by
    /// material sampling alone, an independent estimator of the same image.
    pub fn without_emitter_sampling(mut self) -> AnalyticScene<'a> {
        self.emitter_density = 0.0;
        self
    }

    /// The spheres.
    pub fn spheres(&self) -> &'a [Sphere] {
        self.spheres
    }

    /// The parallelograms.
    pub fn parallelograms(&self) -> &'a [Parallelogram] {
        self.parallelograms
    }

    /// Total area of the emitters (sampled or not).
    pub fn emitter_area(&self) -> f32 {
        self.emitter_area
    }

    /// The largest glossiness of the materials with a glossy lobe (n_M, for
    /// the ladder and the perturbation sizes), `None` when none has one.
    pub fn max_glossiness(&self) -> Option<f32> {
        self.shapes()
            .map(|(_, s)| s.material())
            .filter(|m| m.has_glossy_lobe())
            .map(|m| m.glossiness)
            .reduce(f32::max)
    }

    /// Every primitive with its id, spheres first.
    fn shapes(&self) -> impl Iterator<Item = (u32, Shape<'a>)> + use<'a> {
        let spheres = self.spheres.iter().map(Shape::Sphere);
        let parallelograms = self.parallelograms.iter().map(Shape::Parallelogram);
        // Ids wrap rather than panic past 2³² shapes.
        let ids = spheres.chain(parallelograms).enumerate();
        ids.map(|(i, shape)| (i as u32, shape))
    }

    /// The primitive with id `primitive`.
    fn shape(&self, primitive: u32) -> Option<Shape<'a>> {
        let i = primitive as usize;
        match self.spheres.get(i) {
            Some(s) => Some(Shape::Sphere(s)),
            None => self
                .parallelograms
                .get(i - self.spheres.len())
                .map(Shape::Parallelogram),
        }
    }
}

/// A uniform made safe for the sampling maps: [0, 1] as it is, anything
/// else (NaN included) 0.
fn unit(u: f32) -> f32 {
    if u >= 0.0 { u.min(1.0) } else { 0.0 }
}

impl SceneQuery for AnalyticScene<'_> {
    /// Tests every shape, shrinking `t_max` to each hit found.
    fn intersect(&self, ray: &Ray, t_max: f32) -> Option<Hit> {
        let mut t_max = t_max;
        let mut best = None;
        for (i, s) in self.spheres.iter().enumerate() {
            if let Some((t, normal)) = s.hit(ray, t_max) {
                t_max = t;
                best = Some((t, normal, s.material, i as u32));
            }
        }
        let base = self.spheres.len() as u32;
        for (i, q) in self.parallelograms.iter().enumerate() {
            if let Some((t, normal)) = q.hit(ray, t_max) {
                t_max = t;
                best = Some((t, normal, q.material, base.wrapping_add(i as u32)));
            }
        }
        let (distance, normal, material, primitive) = best?;
        let position = ray.at(distance);
        if !is_finite3(position) {
            return None;
        }
        Some(Hit {
            distance,
            position,
            normal,
            material,
            primitive,
        })
    }

    /// Any hit strictly between the two points occludes: the kernel has
    /// moved both end points off their surfaces already.
    fn visible(&self, a: Vec3, b: Vec3) -> bool {
        let d = b - a;
        let Some(direction) = try_normalize(d) else {
            return true; // coincident points: nothing in between
        };
        let ray = Ray::new(a, direction);
        let dist = d.length();
        !self.spheres.iter().any(|s| s.hit(&ray, dist).is_some())
            && !self
                .parallelograms
                .iter()
                .any(|q| q.hit(&ray, dist).is_some())
    }

    /// `u[0]` walks the emitters scaled to the total area; `u[1]`, `u[2]`
    /// place the point on the one it stops at.
    fn sample_emitter(&self, u: [f32; 3]) -> Option<EmitterSample> {
        if !(self.emitter_density > 0.0) {
            return None;
        }
        let u = u.map(unit);
        let mut pick = u[0] * self.emitter_area;
        let mut chosen = None;
        for (i, shape) in self.shapes() {
            let area = shape.emitter_area();
            if !(area > 0.0) {
                continue;
            }
            // The last emitter catches the rounding of `pick` at u[0] → 1.
            chosen = Some((i, shape));
            if pick < area {
                break;
            }
            pick -= area;
        }
        let (primitive, shape) = chosen?;
        let (position, normal) = shape.sample(u[1], u[2]);
        (is_finite3(position) && is_finite3(normal)).then_some(EmitterSample {
            position,
            normal,
            radiance: shape.material().emission,
            pdf_area: self.emitter_density,
            primitive,
        })
    }

    /// The interval of u[0] that `sample_emitter`'s running subtraction
    /// gives `primitive`, narrowed by 2⁻²⁰ of its width at each end so that
    /// the rounding of that subtraction cannot send a draw from it elsewhere.
    fn emitter_preimage(&self, primitive: u32, position: Vec3) -> Option<EmitterPreimage> {
        if !(self.emitter_density > 0.0) {
            return None;
        }
        let mut below = 0.0f32;
        let mut last = None;
        for (i, shape) in self.shapes() {
            if shape.emitter_area() > 0.0 {
                last = Some(i);
            }
        }
        for (i, shape) in self.shapes() {
            let area = shape.emitter_area();
            if !(area > 0.0) {
                continue;
            }
            if i == primitive {
                let lo = below / self.emitter_area;
                let hi = if Some(i) == last {
                    1.0
                } else {
                    ((below + area) / self.emitter_area).min(1.0)
                };
                let margin = (hi - lo) * (1.0 / 1_048_576.0);
                let select = (lo + margin, hi - margin);
                return (select.0 < select.1).then(|| EmitterPreimage {
                    select,
                    point: shape.preimage(position),
                });
            }
            below += area;
        }
        None
    }

    /// 1 / (total emitter area) on every emitter, 0 elsewhere.
    fn emitter_pdf(&self, primitive: u32, _position: Vec3) -> f32 {
        let emits = self
            .shape(primitive)
            .is_some_and(|s| s.emitter_area() > 0.0);
        if emits { self.emitter_density } else { 0.0 }
    }

    fn camera(&self) -> &Camera {
        &self.camera
    }

    fn ray_epsilon(&self) -> f32 {
        self.ray_epsilon
    }
}

pub mod glossy_box {
    //! The shipped room: a Cornell-box-like box (x ∈ [−1, 1], y ∈ [0, 2]
    //! up, z ∈ [−1, 1], open toward +z where the camera is) with a glossy
    //! back wall as in the paper's scene, a glossy sphere (the ladder's
    //! n_M) and a diffuse one, and one quad light just below the ceiling.
    //! `kernel/examples/analytic.rs` renders it with the path tracer, the
    //! firmware in `embedded/` with the replica ensemble.

    use super::{AnalyticScene, Parallelogram, Sphere};
    use crate::camera::Camera;
    use crate::error::Error;
    use crate::material::Material;
    use glam::Vec3;

    // Keep k_d + k_s ≤ 1 per channel for energy conservation (docs/method.md §4).
    const WHITE: Material = Material::diffuse(Vec3::new(0.73, 0.73, 0.73));
    const RED: Material = Material::diffuse(Vec3::new(0.65, 0.05, 0.05));
    const GREEN: Material = Material::diffuse(Vec3::new(0.12, 0.45, 0.15));
    const GLOSSY_WALL: Material =
        Material::glossy(Vec3::new(0.3, 0.3, 0.3), Vec3::new(0.5, 0.5, 0.5), 30.0);
    const GLOSSY_SPHERE: Material = Material::glossy(
        Vec3::new(0.05, 0.05, 0.05),
        Vec3::new(0.9, 0.9, 0.9),
        MAX_GLOSSINESS,
    );
    const LAMP: Material = Material::emitter(Vec3::new(17.0, 12.0, 4.0));

    /// The largest glossiness in the room (the glossy sphere's): n_M.
    pub const MAX_GLOSSINESS: f32 = 200.0;

    /// The glossy sphere, then the diffuse one.
    pub static SPHERES: [Sphere; 2] = [
        Sphere::new(Vec3::new(-0.45, 0.4, -0.3), 0.4, GLOSSY_SPHERE),
        Sphere::new(Vec3::new(0.5, 0.3, 0.35), 0.3, WHITE),
    ];

    /// Floor, ceiling, back, left and right wall, each facing into the
    /// room, and the light.
    pub static PARALLELOGRAMS: [Parallelogram; 6] = [
        Parallelogram::new(
            Vec3::new(-1.0, 0.0, 1.0),
            Vec3::new(2.0, 0.0, 0.0),
            Vec3::new(0.0, 0.0, -2.0),
            WHITE,
        ),
        Parallelogram::new(
            Vec3::new(-1.0, 2.0, 1.0),
            Vec3::new(0.0, 0.0, -2.0),
            Vec3::new(2.0, 0.0, 0.0),
            WHITE,
        ),
        Parallelogram::new(
            Vec3::new(-1.0, 0.0, -1.0),
            Vec3::new(2.0, 0.0, 0.0),
            Vec3::new(0.0, 2.0, 0.0),
            GLOSSY_WALL,
        ),
        Parallelogram::new(
            Vec3::new(-1.0, 0.0, 1.0),
            Vec3::new(0.0, 0.0, -2.0),
            Vec3::new(0.0, 2.0, 0.0),
            RED,
        ),
        Parallelogram::new(
            Vec3::new(1.0, 0.0, 1.0),
            Vec3::new(0.0, 2.0, 0.0),
            Vec3::new(0.0, 0.0, -2.0),
            GREEN,
        ),
        // Emitting downward: (0, 0, −0.5) × (0.5, 0, 0) = (0, −0.25, 0).
        Parallelogram::new(
            Vec3::new(-0.25, 1.98, 0.25),
            Vec3::new(0.0, 0.0, -0.5),
            Vec3::new(0.5, 0.0, 0.0),
            LAMP,
        ),
    ];

    /// The camera in the open side, looking at the back wall, with
    /// `width × height` pixels.
    pub fn camera(width: u32, height: u32) -> Result<Camera, Error> {
        Camera::look_at(
            Vec3::new(0.0, 1.0, 3.6),
            Vec3::new(0.0, 1.0, 0.0),
            Vec3::Y,
            38.0,
            width,
            height,
        )
    }

    /// The room seen by [`camera`].
    pub fn scene(width: u32, height: u32) -> Result<AnalyticScene<'static>, Error> {
        Ok(AnalyticScene::new(
            &SPHERES,
            &PARALLELOGRAMS,
            camera(width, height)?,
        ))
    }
}

#[cfg(test)]
mod tests;
