//! An arbitrary small scene behind `SceneQuery`, implemented here in the fuzz
//! crate: a room of five walls and a ceiling light (each wall can be left
//! out), up to [`MAX_EXTRA`] extra spheres and quads, arbitrary materials
//! (glossiness log-uniform in [10⁻², 10⁶], zero albedo allowed), an arbitrary
//! camera, a uniform scale 10⁻³…10⁴ and a few deliberate quirks the kernel
//! must tolerate: non-unit, tiny, zero or flipped normals and a ray epsilon
//! of zero (rays then start exactly on the surface they leave and may hit it
//! again at t ≈ 0).
//!
//! The scene itself is careful to honour the `SceneQuery` contract (finite
//! answers, `sample_emitter` and `emitter_pdf` consistent), so that whatever
//! goes wrong downstream is the kernel's. Nothing here allocates after
//! construction.

use arbitrary::Arbitrary;
use glam::Vec3;
use tempera_kernel::path_space::try_normalize;
use tempera_kernel::{Camera, EmitterSample, Hit, Material, Ray, SceneQuery};

/// Most extra shapes besides the room.
pub const MAX_EXTRA: usize = 4;
/// Room walls (floor, ceiling, back, left, right) + light + extras.
pub const MAX_SHAPES: usize = 6 + MAX_EXTRA;

#[derive(Arbitrary, Clone, Copy, Debug)]
pub struct MaterialSpec {
    pub diffuse: [u8; 3],
    pub specular: [u8; 3],
    /// Log-uniform glossiness 10^(−2 + 8 g/65535): exactly 10⁻² at 0 and
    /// 10⁶ at 65535.
    pub glossiness: u16,
    /// 0..=239: no emission; above: emits (for extra shapes).
    pub emission: u8,
    /// Bit 0: force zero albedo; bit 1: pure glossy (no diffuse); bit 2:
    /// scale albedos down so that k_d + k_s ≤ 1.
    pub flags: u8,
}

impl MaterialSpec {
    pub fn glossiness(&self) -> f32 {
        let x = self.glossiness as f64 / 65535.0;
        10f64.powf(-2.0 + 8.0 * x) as f32
    }

    pub fn material(&self) -> Material {
        let unit = |b: [u8; 3]| Vec3::new(b[0] as f32, b[1] as f32, b[2] as f32) / 255.0;
        let mut diffuse = unit(self.diffuse);
        let mut specular = unit(self.specular);
        if self.flags & 1 != 0 {
            diffuse = Vec3::ZERO;
            specular = Vec3::ZERO;
        }
        if self.flags & 2 != 0 {
            diffuse = Vec3::ZERO;
        }
        if self.flags & 4 != 0 {
            let sum = (diffuse + specular).max_element();
            if sum > 1.0 {
                diffuse /= sum;
                specular /= sum;
            }
        }
        let emission = if self.emission >= 240 {
            Vec3::splat((self.emission - 239) as f32 * 0.5)
        } else {
            Vec3::ZERO
        };
        Material {
            diffuse,
            specular,
            glossiness: self.glossiness(),
            emission,
        }
    }
}

#[derive(Arbitrary, Clone, Copy, Debug)]
pub enum ShapeSpec {
    Sphere {
        center: [i8; 3],
        /// radius = (r + 1) / 128 room units.
        radius: u8,
        inward: bool,
        material: MaterialSpec,
    },
    Quad {
        corner: [i8; 3],
        edge1: [i8; 3],
        edge2: [i8; 3],
        material: MaterialSpec,
    },
}

#[derive(Arbitrary, Clone, Copy, Debug)]
pub struct CameraSpec {
    /// Offsets of the position from (0, 1, 3.4), in 1/64 room units.
    pub position: [i8; 3],
    /// Offsets of the look-at point from (0, 1, 0).
    pub look_at: [i8; 3],
    /// Vertical field of view 1° + 178° · f/255.
    pub fov: u8,
    /// Width and height 1 + (x % 16).
    pub resolution: [u8; 2],
}

#[derive(Arbitrary, Clone, Debug)]
pub struct SceneSpec {
    /// Floor, ceiling, back, left, right wall.
    pub walls: [MaterialSpec; 5],
    /// Bit k set: wall k is left out.
    pub open_walls: u8,
    /// Light: half-size (s + 1)/256 room units, emission level.
    pub light_size: u8,
    pub light_emission: [u8; 3],
    /// Light: bit 0 flips it to face up (away from the room).
    pub light_flags: u8,
    pub extra: [Option<ShapeSpec>; MAX_EXTRA],
    pub camera: CameraSpec,
    /// Uniform scale 10^(−3 + 7 s/255) of all geometry.
    pub scale: u8,
    /// Quirks: bits 0–1 pick a normal length (1, 10³, 10⁻³, 10⁻²⁰ which
    /// normalizes to nothing), bit 2 flips sphere normals at random shapes,
    /// bits 3–4 pick the ray epsilon (10⁻⁴·scale, 0, 10⁻⁷·scale,
    /// 10⁻²·scale).
    pub quirks: u8,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shape {
    Sphere {
        center: Vec3,
        radius: f32,
        inward: bool,
    },
    Quad {
        corner: Vec3,
        edge1: Vec3,
        edge2: Vec3,
    },
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Primitive {
    pub shape: Shape,
    pub material: Material,
    /// Multiplies the reported normal (quirk).
    pub normal_scale: f32,
}

impl Primitive {
    fn area(&self) -> f32 {
        match self.shape {
            Shape::Sphere { radius, .. } => 4.0 * core::f32::consts::PI * radius * radius,
            Shape::Quad { edge1, edge2, .. } => edge1.cross(edge2).length(),
        }
    }

    /// Smallest t in (0, t_max) and the front-facing normal there (any
    /// length, possibly zero).
    fn intersect(&self, ray: &Ray, t_max: f32) -> Option<(f32, Vec3)> {
        match self.shape {
            Shape::Sphere {
                center,
                radius,
                inward,
            } => {
                let oc = ray.origin - center;
                let b = ray.direction.dot(oc);
                let len = oc.length();
                let c = (len - radius) * (len + radius);
                let disc = b * b - c;
                if !(disc >= 0.0) {
                    return None;
                }
                let q = -(b + libm::copysignf(libm::sqrtf(disc), b));
                let (r0, r1) = (q, if q != 0.0 { c / q } else { 0.0 });
                let (t0, t1) = (r0.min(r1), r0.max(r1));
                let t = if t0 > 0.0 { t0 } else { t1 };
                if !(t > 0.0 && t < t_max) {
                    return None;
                }
                let outward = (ray.at(t) - center) / radius;
                let n = if inward { -outward } else { outward };
                Some((t, n * self.normal_scale))
            }
            Shape::Quad {
                corner,
                edge1,
                edge2,
            } => {
                let p = ray.direction.cross(edge2);
                let det = edge1.dot(p);
                if !(det.abs() > 1e-30) {
                    return None;
                }
                let inv = 1.0 / det;
                let s = ray.origin - corner;
                let u = s.dot(p) * inv;
                if !(0.0..=1.0).contains(&u) {
                    return None;
                }
                let qv = s.cross(edge1);
                let v = ray.direction.dot(qv) * inv;
                if !(0.0..=1.0).contains(&v) {
                    return None;
                }
                let t = edge2.dot(qv) * inv;
                if !(t > 0.0 && t < t_max && t.is_finite()) {
                    return None;
                }
                Some((t, edge1.cross(edge2) * self.normal_scale))
            }
        }
    }

    /// A uniform point on the shape and its front normal.
    fn sample(&self, u1: f32, u2: f32) -> (Vec3, Vec3) {
        match self.shape {
            Shape::Sphere {
                center,
                radius,
                inward,
            } => {
                let z = 1.0 - 2.0 * u1;
                let r = libm::sqrtf((1.0 - z * z).max(0.0));
                let phi = 2.0 * core::f32::consts::PI * u2;
                let d = Vec3::new(r * libm::cosf(phi), r * libm::sinf(phi), z);
                (
                    center + d * radius,
                    if inward { -d } else { d } * self.normal_scale,
                )
            }
            Shape::Quad {
                corner,
                edge1,
                edge2,
            } => (
                corner + edge1 * u1 + edge2 * u2,
                edge1.cross(edge2) * self.normal_scale,
            ),
        }
    }
}

/// The scene: fixed-capacity arrays, no allocation.
#[derive(Clone, Debug)]
pub struct FuzzScene {
    pub primitives: [Option<Primitive>; MAX_SHAPES],
    pub camera: Camera,
    pub epsilon: f32,
    /// Total area of the emissive primitives (> 0 iff there is one).
    pub emitter_area: f32,
    pub scale: f32,
}

fn room_point(v: [i8; 3]) -> Vec3 {
    Vec3::new(v[0] as f32, v[1] as f32, v[2] as f32) / 64.0
}

impl FuzzScene {
    pub fn new(spec: &SceneSpec) -> FuzzScene {
        let scale = 10f64.powf(-3.0 + 7.0 * spec.scale as f64 / 255.0) as f32;
        let normal_scale = [1.0, 1e3, 1e-3, 1e-20][(spec.quirks & 3) as usize];
        let epsilon = [1e-4, 0.0, 1e-7, 1e-2][((spec.quirks >> 3) & 3) as usize] * scale;
        let flip = spec.quirks & 4 != 0;
        let mut primitives = [None; MAX_SHAPES];
        let quad = |corner: Vec3, edge1: Vec3, edge2: Vec3| Shape::Quad {
            corner: corner * scale,
            edge1: edge1 * scale,
            edge2: edge2 * scale,
        };
        // The paper's room: x ∈ [−1, 1], y ∈ [0, 2], z ∈ [−1, 1], fronts
        // facing in, open toward +z.
        let walls = [
            quad(
                Vec3::new(-1.0, 0.0, -1.0),
                Vec3::new(0.0, 0.0, 2.0),
                Vec3::new(2.0, 0.0, 0.0),
            ),
            quad(
                Vec3::new(-1.0, 2.0, -1.0),
                Vec3::new(2.0, 0.0, 0.0),
                Vec3::new(0.0, 0.0, 2.0),
            ),
            quad(
                Vec3::new(-1.0, 0.0, -1.0),
                Vec3::new(2.0, 0.0, 0.0),
                Vec3::new(0.0, 2.0, 0.0),
            ),
            quad(
                Vec3::new(-1.0, 0.0, -1.0),
                Vec3::new(0.0, 2.0, 0.0),
                Vec3::new(0.0, 0.0, 2.0),
            ),
            quad(
                Vec3::new(1.0, 0.0, -1.0),
                Vec3::new(0.0, 0.0, 2.0),
                Vec3::new(0.0, 2.0, 0.0),
            ),
        ];
        for (k, shape) in walls.into_iter().enumerate() {
            if spec.open_walls & (1 << k) == 0 {
                let mut material = spec.walls[k].material();
                material.emission = Vec3::ZERO;
                primitives[k] = Some(Primitive {
                    shape,
                    material,
                    normal_scale,
                });
            }
        }
        let half = (spec.light_size as f32 + 1.0) / 256.0;
        let (e1, e2) = if spec.light_flags & 1 == 0 {
            (
                Vec3::new(2.0 * half, 0.0, 0.0),
                Vec3::new(0.0, 0.0, 2.0 * half),
            )
        } else {
            (
                Vec3::new(0.0, 0.0, 2.0 * half),
                Vec3::new(2.0 * half, 0.0, 0.0),
            )
        };
        let emission = Vec3::new(
            spec.light_emission[0] as f32 + 1.0,
            spec.light_emission[1] as f32,
            spec.light_emission[2] as f32,
        ) / 8.0;
        primitives[5] = Some(Primitive {
            shape: quad(Vec3::new(-half, 1.98, -half), e1, e2),
            material: Material::emitter(emission),
            normal_scale,
        });
        for (i, extra) in spec.extra.iter().enumerate() {
            let Some(extra) = extra else { continue };
            let (shape, material) = match *extra {
                ShapeSpec::Sphere {
                    center,
                    radius,
                    inward,
                    material,
                } => (
                    Shape::Sphere {
                        center: (room_point(center) + Vec3::Y) * scale,
                        radius: (radius as f32 + 1.0) / 128.0 * scale,
                        inward: inward ^ (flip && i % 2 == 0),
                    },
                    material.material(),
                ),
                ShapeSpec::Quad {
                    corner,
                    edge1,
                    edge2,
                    material,
                } => (
                    quad(
                        room_point(corner) + Vec3::Y,
                        room_point(edge1),
                        room_point(edge2),
                    ),
                    material.material(),
                ),
            };
            primitives[6 + i] = Some(Primitive {
                shape,
                material,
                normal_scale,
            });
        }
        let emitter_area = primitives
            .iter()
            .flatten()
            .filter(|p| p.material.is_emissive())
            .map(|p| p.area())
            .sum();
        let c = &spec.camera;
        let position = (Vec3::new(0.0, 1.0, 3.4) + room_point(c.position)) * scale;
        let look_at = (Vec3::Y + room_point(c.look_at)) * scale;
        let fov = 1.0 + 178.0 * c.fov as f32 / 255.0;
        let (w, h) = (
            1 + c.resolution[0] as u32 % 16,
            1 + c.resolution[1] as u32 % 16,
        );
        let camera = Camera::look_at(position, look_at, Vec3::Y, fov, w, h).unwrap_or_else(|_| {
            Camera::look_at(
                Vec3::new(0.0, 1.0, 3.4) * scale,
                Vec3::Y * scale,
                Vec3::Y,
                40.0,
                w,
                h,
            )
            .expect("the default camera is valid")
        });
        FuzzScene {
            primitives,
            camera,
            epsilon,
            emitter_area,
            scale,
        }
    }

    /// The largest glossiness over the glossy materials present (n_M).
    pub fn max_glossiness(&self) -> Option<f32> {
        self.primitives
            .iter()
            .flatten()
            .filter(|p| p.material.has_glossy_lobe())
            .map(|p| p.material.glossiness)
            .reduce(f32::max)
    }
}

impl SceneQuery for FuzzScene {
    fn intersect(&self, ray: &Ray, t_max: f32) -> Option<Hit> {
        let mut best = None;
        let mut t_max = t_max;
        for (i, p) in self.primitives.iter().enumerate() {
            let Some(p) = p else { continue };
            if let Some((t, normal)) = p.intersect(ray, t_max) {
                t_max = t;
                best = Some(Hit {
                    distance: t,
                    position: ray.at(t),
                    normal,
                    material: p.material,
                    primitive: i as u32,
                });
            }
        }
        best
    }

    fn visible(&self, a: Vec3, b: Vec3) -> bool {
        let d = b - a;
        let Some(direction) = try_normalize(d) else {
            return true;
        };
        let ray = Ray::new(a, direction);
        let dist = d.length();
        !self
            .primitives
            .iter()
            .flatten()
            .any(|p| p.intersect(&ray, dist).is_some())
    }

    fn sample_emitter(&self, u: [f32; 3]) -> Option<EmitterSample> {
        if !(self.emitter_area > 0.0) {
            return None;
        }
        let mut pick = u[0] * self.emitter_area;
        let mut chosen = None;
        for (i, p) in self.primitives.iter().enumerate() {
            let Some(p) = p else { continue };
            if !p.material.is_emissive() {
                continue;
            }
            chosen = Some((i, p));
            let area = p.area();
            if pick < area {
                break;
            }
            pick -= area;
        }
        let (i, p) = chosen?;
        let (position, normal) = p.sample(u[1], u[2]);
        Some(EmitterSample {
            position,
            normal,
            radiance: p.material.emission,
            pdf_area: 1.0 / self.emitter_area,
            primitive: i as u32,
        })
    }

    fn emitter_pdf(&self, primitive: u32, _position: Vec3) -> f32 {
        let emissive = self
            .primitives
            .get(primitive as usize)
            .and_then(|p| p.as_ref())
            .is_some_and(|p| p.material.is_emissive());
        if emissive {
            1.0 / self.emitter_area
        } else {
            0.0
        }
    }

    fn camera(&self) -> &Camera {
        &self.camera
    }

    fn ray_epsilon(&self) -> f32 {
        self.epsilon
    }
}
