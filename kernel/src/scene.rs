//! `SceneQuery`: the one trait an embedder implements to render its own
//! geometry with the kernel (the pluggable back end, like embedded-graphics'
//! `DrawTarget` or smoltcp's `Device`).
//!
//! The kernel asks only five things of a scene: the closest hit along a ray,
//! whether two points see each other, a random point on the emitters, the
//! density of a given emitter point, and the camera; a sixth, optional, the
//! inverse of the emitter sampling, lets the replica method over primary
//! sample spaces hand over paths that end on a light sample. Units are the
//! scene's own (any consistent length unit); densities are per unit area of
//! that unit.
//!
//! A complete, allocation-free implementation over spheres and
//! parallelograms ships in [`crate::analytic`];
//! [`crate::checked::CheckedScene`] wraps any implementation to check the
//! contracts documented here on every call.

use crate::camera::Camera;
use crate::material::Material;
use crate::math::Ray;
use glam::Vec3;

/// The closest surface hit along a ray.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// Ray parameter of the hit, `> 0`, in scene length units (rays are unit).
    pub distance: f32,
    /// The hit point.
    pub position: Vec3,
    /// Geometric normal of the surface (flat for triangles, exact for
    /// spheres), pointing to the surface's front side. Need not be unit: the
    /// kernel normalizes it, and a zero or non-finite normal ends the path.
    pub normal: Vec3,
    /// The surface's material.
    pub material: Material,
    /// The scene's id of the primitive that was hit, handed back to
    /// [`SceneQuery::emitter_pdf`] when the hit is on an emitter.
    pub primitive: u32,
}

/// A point drawn on the emitters by [`SceneQuery::sample_emitter`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EmitterSample {
    /// The point, on an emitter.
    pub position: Vec3,
    /// Front-facing geometric normal at `position` (need not be unit).
    pub normal: Vec3,
    /// Radiance emitted from the front face (L_e of the material there).
    pub radiance: Vec3,
    /// Density of `position` with respect to surface area, including the
    /// probability of having chosen this emitter. `> 0`.
    pub pdf_area: f32,
    /// Id of the primitive, as [`Hit::primitive`] would report it.
    pub primitive: u32,
}

/// Where in [`SceneQuery::sample_emitter`]'s unit cube a given emitter point
/// comes from: the draws `u` with `select.0 ≤ u[0] < select.1` and
/// `u[1], u[2] = point` give that point (up to rounding). The replica
/// method over primary sample spaces needs it to hand a path from one level
/// to another (docs/method.md §9).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EmitterPreimage {
    /// The interval of `u[0]` that chooses the point's emitter.
    pub select: (f32, f32),
    /// `u[1]` and `u[2]`, which place the point on that emitter.
    pub point: [f32; 2],
}

/// The geometry an embedder renders. Implementations must not panic and must
/// return finite values; the kernel tolerates degenerate answers (zero-length
/// segments, back faces, non-unit normals, `t = 0`) by ending the path that met
/// them, so a bad hit costs a sample, never a crash.
///
/// A whole scene, a square lamp seen head-on, in a few lines (wrapped in
/// [`CheckedScene`](crate::checked::CheckedScene), which checks every answer
/// against the contracts below):
///
/// ```
/// use tempera_kernel::{Camera, CheckedScene, EmitterSample, Hit, Material, PathTracer};
/// use tempera_kernel::{PcgSampler, Ray, SceneQuery, Vec3};
///
/// const LAMP: Material = Material::emitter(Vec3::new(2.0, 1.0, 0.5));
///
/// /// The square |x|, |y| ≤ 1 of the plane z = 0, emitting toward +z.
/// struct Lamp {
///     camera: Camera,
/// }
///
/// impl SceneQuery for Lamp {
///     fn intersect(&self, ray: &Ray, t_max: f32) -> Option<Hit> {
///         // NaN or infinite for a ray parallel to the plane: rejected below.
///         let t = -ray.origin.z / ray.direction.z;
///         let position = ray.at(t);
///         let inside = position.x.abs() <= 1.0 && position.y.abs() <= 1.0;
///         (t > 0.0 && t < t_max && inside).then_some(Hit {
///             distance: t,
///             position,
///             normal: Vec3::Z,
///             material: LAMP,
///             primitive: 0,
///         })
///     }
///
///     // A plane occludes nothing between two points on one side of it.
///     fn visible(&self, _a: Vec3, _b: Vec3) -> bool {
///         true
///     }
///
///     // Uniform on the square (area 4), the only emitter.
///     fn sample_emitter(&self, u: [f32; 3]) -> Option<EmitterSample> {
///         Some(EmitterSample {
///             position: Vec3::new(2.0 * u[1] - 1.0, 2.0 * u[2] - 1.0, 0.0),
///             normal: Vec3::Z,
///             radiance: LAMP.emission,
///             pdf_area: 0.25,
///             primitive: 0,
///         })
///     }
///
///     fn emitter_pdf(&self, primitive: u32, _position: Vec3) -> f32 {
///         if primitive == 0 { 0.25 } else { 0.0 }
///     }
///
///     fn camera(&self) -> &Camera {
///         &self.camera
///     }
/// }
///
/// let camera = Camera::look_at(Vec3::new(0.0, 0.0, 2.0), Vec3::ZERO, Vec3::Y, 40.0, 4, 3)?;
/// let scene = CheckedScene::new(Lamp { camera });
/// let mut sampler = PcgSampler::new(1, 0);
/// // The lamp fills the view and reflects nothing: every pixel is its L_e.
/// PathTracer::default().render_pixels(&scene, &mut sampler, 8, 0..12, |_, rgb| {
///     assert!((rgb - LAMP.emission).abs().max_element() < 1e-6);
/// });
/// scene.assert_clean();
/// # Ok::<(), tempera_kernel::Error>(())
/// ```
pub trait SceneQuery {
    /// Closest hit of `ray` with `0 < distance < t_max` (`t_max` may be
    /// `f32::INFINITY`), or `None` for a miss (the scene has no environment
    /// light: a miss carries no radiance). `ray.origin` is finite and
    /// `ray.direction` unit. The hit's position is the ray's point at its
    /// distance, up to rounding; position and normal are finite, the
    /// material's values finite and non-negative (with a positive
    /// glossiness where it has a glossy lobe). The kernel already offsets ray
    /// origins off the surface they leave by [`SceneQuery::ray_epsilon`], so
    /// no further self-intersection test is needed.
    fn intersect(&self, ray: &Ray, t_max: f32) -> Option<Hit>;

    /// True when the open segment between `a` and `b` (finite points) is
    /// unoccluded: the same answer for `(b, a)`, but where rounding decides
    /// a segment that grazes a surface. The kernel offsets both end points
    /// off their surfaces beforehand.
    fn visible(&self, a: Vec3, b: Vec3) -> bool;

    /// A point on the emitters from three uniforms in [0, 1), with its density
    /// in area measure. `None` when the scene has no emitter, and then for
    /// every `u`.
    fn sample_emitter(&self, u: [f32; 3]) -> Option<EmitterSample>;

    /// The area density with which [`SceneQuery::sample_emitter`] would have
    /// produced `position` (finite) on `primitive`: finite and non-negative,
    /// 0 when that primitive is never sampled (so everywhere in a scene
    /// without emitters), and at a sample the sample's `pdf_area`. Needed to
    /// weight emitters found by tracing (multiple importance sampling) and by
    /// the Metropolis methods' path pdfs.
    fn emitter_pdf(&self, primitive: u32, position: Vec3) -> f32;

    /// The inverse of [`SceneQuery::sample_emitter`]: the draws that produce
    /// `position` on `primitive`, for a scene whose sampler chooses the
    /// emitter by `u[0]` alone and places the point by `u[1]` and `u[2]`
    /// alone. `None` (the default) when the scene cannot say; the
    /// estimators that need it (the replica method in primary sample space)
    /// then never hand over a path that ends on an emitter sample, which
    /// costs them their swaps but keeps them correct.
    fn emitter_preimage(&self, primitive: u32, position: Vec3) -> Option<EmitterPreimage> {
        let _ = (primitive, position);
        None
    }

    /// The camera the image is made with, the same on every call.
    fn camera(&self) -> &Camera;

    /// Distance by which the kernel moves a point off its surface along the
    /// normal before tracing from it. Make it small against the scene's
    /// features and large against the intersection routine's rounding error:
    /// scene extent × 10⁻⁵ is a good value for f32 triangles. Every method
    /// measures a segment from this offset origin (tracing, f, densities and
    /// MIS weights alike), so they agree for any epsilon, also where it is
    /// wider than a near-mirror lobe: the picture is the scene's with each
    /// reflection leaving from ε off its surface. Finite, non-negative and
    /// the same on every call.
    fn ray_epsilon(&self) -> f32 {
        1e-4
    }

    /// The unit of length in which the path-space methods (MLT, the replica
    /// ensemble) measure the area of each path vertex, so that the
    /// measurement contribution f and the generator density p of a path,
    /// products of one 1/distance² per vertex, stay inside f32's range: in
    /// scene units a 16-segment path in a room 10⁻³ wide has f ~ 10⁹⁶, and
    /// in one 10⁴ wide f ~ 10⁻¹²⁸, both beyond f32, so such paths were lost.
    /// Changing the unit multiplies f and p of a k-vertex path by the same
    /// L^{2k}, which cancels in every ratio the chains use (acceptances,
    /// f/p, c = f/f*), so the image does not depend on it; only the range
    /// does. Make it about the size of the scene's features. The default,
    /// 10⁴ × [`SceneQuery::ray_epsilon`], is a tenth of the extent for the
    /// recommended epsilon and exactly 1 for the default epsilon; a
    /// non-positive or non-finite value counts as 1.
    fn length_unit(&self) -> f32 {
        self.ray_epsilon() * 1e4
    }
}

/// A shared reference to a scene is the scene: `CheckedScene::new(&scene)`
/// checks a scene the caller keeps.
impl<S: SceneQuery + ?Sized> SceneQuery for &S {
    fn intersect(&self, ray: &Ray, t_max: f32) -> Option<Hit> {
        (**self).intersect(ray, t_max)
    }
    fn visible(&self, a: Vec3, b: Vec3) -> bool {
        (**self).visible(a, b)
    }
    fn sample_emitter(&self, u: [f32; 3]) -> Option<EmitterSample> {
        (**self).sample_emitter(u)
    }
    fn emitter_pdf(&self, primitive: u32, position: Vec3) -> f32 {
        (**self).emitter_pdf(primitive, position)
    }
    fn emitter_preimage(&self, primitive: u32, position: Vec3) -> Option<EmitterPreimage> {
        (**self).emitter_preimage(primitive, position)
    }
    fn camera(&self) -> &Camera {
        (**self).camera()
    }
    fn ray_epsilon(&self) -> f32 {
        (**self).ray_epsilon()
    }
    fn length_unit(&self) -> f32 {
        (**self).length_unit()
    }
}

/// The unit of area of the path-space densities: the square of
/// [`SceneQuery::length_unit`], or 1 when that square is not a positive
/// finite number.
pub fn area_unit<S: SceneQuery + ?Sized>(scene: &S) -> f32 {
    let l = scene.length_unit();
    let a = l * l;
    if a > 0.0 && a.is_finite() { a } else { 1.0 }
}

/// Where a ray from the surface point `p` (unit normal `n`) toward the
/// point `target` starts: `p` moved off its surface to `target`'s side
/// (only the side matters, so no normalization). `None` when `target` is
/// `p` or the segment is not finite.
pub fn ray_origin(p: Vec3, n: Vec3, target: Vec3, epsilon: f32) -> Option<Vec3> {
    let d = target - p;
    let d2 = d.length_squared();
    (d2 > 0.0 && d2.is_finite()).then(|| offset_point(p, n, d, epsilon))
}

/// Moves `p` off its surface toward `toward` (a direction on the side to
/// leave to), along the geometric normal `n` (unit).
pub fn offset_point(p: Vec3, n: Vec3, toward: Vec3, epsilon: f32) -> Vec3 {
    if n.dot(toward) >= 0.0 {
        p + n * epsilon
    } else {
        p - n * epsilon
    }
}
