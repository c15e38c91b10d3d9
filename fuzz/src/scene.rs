//! An arbitrary small scene behind `SceneQuery`, implemented here in the fuzz
//! crate: a room of five walls and a ceiling light (each wall can be left
//! out), up to [`MAX_EXTRA`] extra spheres and quads, arbitrary materials
//! (glossiness log-uniform in [10⁻², 10⁶], zero albedo allowed), an arbitrary
//! camera, a uniform scale 10⁻³…10⁴ and a few deliberate quirks the kernel
//! must tolerate: non-unit, tiny, zero or flipped normals and a ray epsilon
//! of zero (rays then start exactly on the surface they leave and may hit it
//! again at t ≈ 0).
//!
//! The shapes go into the kernel's `AnalyticScene`, which honours the
//! `SceneQuery` contract for any shapes, and the targets query it through
//! `CheckedScene`, so that a broken contract on either side (the scene's
//! answers, the kernel's questions) is a finding, and whatever else goes
//! wrong downstream is the kernel's. Nothing here allocates.

use arbitrary::Arbitrary;
use glam::Vec3;
use tempera_kernel::{
    AnalyticScene, Camera, CheckedScene, EmitterSample, Hit, Material, Parallelogram, Ray,
    SceneQuery, Sphere,
};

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

/// A placeholder for the unused slots of the shape arrays.
const NO_SPHERE: Sphere = Sphere::new(Vec3::ZERO, 0.0, Material::BLACK);
const NO_PARALLELOGRAM: Parallelogram =
    Parallelogram::new(Vec3::ZERO, Vec3::ZERO, Vec3::ZERO, Material::BLACK);

/// The shapes a [`SceneSpec`] describes, in fixed-capacity arrays (no
/// allocation), for the kernel's [`AnalyticScene`] to borrow.
#[derive(Clone, Debug)]
pub struct FuzzScene {
    spheres: [Sphere; MAX_EXTRA],
    sphere_count: usize,
    parallelograms: [Parallelogram; MAX_SHAPES],
    parallelogram_count: usize,
    pub camera: Camera,
    pub epsilon: f32,
    /// Multiplies every reported normal (quirk).
    pub normal_scale: f32,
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
        let mut spheres = [NO_SPHERE; MAX_EXTRA];
        let mut sphere_count = 0;
        let mut parallelograms = [NO_PARALLELOGRAM; MAX_SHAPES];
        let mut parallelogram_count = 0;
        let mut add = |q: Parallelogram| {
            parallelograms[parallelogram_count] = q;
            parallelogram_count += 1;
        };
        let quad = |corner: Vec3, edge1: Vec3, edge2: Vec3, material| {
            Parallelogram::new(corner * scale, edge1 * scale, edge2 * scale, material)
        };
        // The paper's room: x ∈ [−1, 1], y ∈ [0, 2], z ∈ [−1, 1], fronts
        // facing in, open toward +z. Corner and edges of the floor,
        // ceiling, back, left and right wall.
        let walls = [
            ([-1.0, 0.0, -1.0], [0.0, 0.0, 2.0], [2.0, 0.0, 0.0]),
            ([-1.0, 2.0, -1.0], [2.0, 0.0, 0.0], [0.0, 0.0, 2.0]),
            ([-1.0, 0.0, -1.0], [2.0, 0.0, 0.0], [0.0, 2.0, 0.0]),
            ([-1.0, 0.0, -1.0], [0.0, 2.0, 0.0], [0.0, 0.0, 2.0]),
            ([1.0, 0.0, -1.0], [0.0, 0.0, 2.0], [0.0, 2.0, 0.0]),
        ];
        for (k, (c, e1, e2)) in walls.into_iter().enumerate() {
            if spec.open_walls & (1 << k) == 0 {
                let mut material = spec.walls[k].material();
                material.emission = Vec3::ZERO;
                let v = Vec3::from_array;
                add(quad(v(c), v(e1), v(e2), material));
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
        let light = Material::emitter(emission);
        add(quad(Vec3::new(-half, 1.98, -half), e1, e2, light));
        for (i, extra) in spec.extra.iter().enumerate() {
            match *extra {
                Some(ShapeSpec::Sphere {
                    center,
                    radius,
                    inward,
                    material,
                }) => {
                    let mut sphere = Sphere::new(
                        (room_point(center) + Vec3::Y) * scale,
                        (radius as f32 + 1.0) / 128.0 * scale,
                        material.material(),
                    );
                    sphere.inward = inward ^ (flip && i % 2 == 0);
                    spheres[sphere_count] = sphere;
                    sphere_count += 1;
                }
                Some(ShapeSpec::Quad {
                    corner,
                    edge1,
                    edge2,
                    material,
                }) => add(quad(
                    room_point(corner) + Vec3::Y,
                    room_point(edge1),
                    room_point(edge2),
                    material.material(),
                )),
                None => {}
            }
        }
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
            spheres,
            sphere_count,
            parallelograms,
            parallelogram_count,
            camera,
            epsilon,
            normal_scale,
            scale,
        }
    }

    /// The scene the kernel renders: the shapes in an [`AnalyticScene`]
    /// with the normal quirk, every query checked against the
    /// `SceneQuery` contracts (a broken one is a crash: `assert_clean`).
    pub fn query(&self) -> CheckedScene<ScaledNormals<'_>> {
        CheckedScene::new(ScaledNormals {
            scene: self.analytic(),
            normal_scale: self.normal_scale,
        })
    }

    /// The largest glossiness over the glossy materials present (n_M).
    pub fn max_glossiness(&self) -> Option<f32> {
        self.analytic().max_glossiness()
    }

    fn analytic(&self) -> AnalyticScene<'_> {
        AnalyticScene::new(
            &self.spheres[..self.sphere_count],
            &self.parallelograms[..self.parallelogram_count],
            self.camera,
        )
        .with_ray_epsilon(self.epsilon)
    }
}

/// An [`AnalyticScene`] whose normals (of hits and of emitter samples) are
/// multiplied by `normal_scale`: non-unit, tiny or vanishing normals the
/// kernel must tolerate.
pub struct ScaledNormals<'a> {
    scene: AnalyticScene<'a>,
    normal_scale: f32,
}

impl SceneQuery for ScaledNormals<'_> {
    fn intersect(&self, ray: &Ray, t_max: f32) -> Option<Hit> {
        let hit = self.scene.intersect(ray, t_max)?;
        let normal = hit.normal * self.normal_scale;
        Some(Hit { normal, ..hit })
    }

    fn sample_emitter(&self, u: [f32; 3]) -> Option<EmitterSample> {
        let sample = self.scene.sample_emitter(u)?;
        let normal = sample.normal * self.normal_scale;
        Some(EmitterSample { normal, ..sample })
    }

    // The rest is the scene's own.

    fn visible(&self, a: Vec3, b: Vec3) -> bool {
        self.scene.visible(a, b)
    }

    fn emitter_pdf(&self, primitive: u32, position: Vec3) -> f32 {
        self.scene.emitter_pdf(primitive, position)
    }

    fn camera(&self) -> &Camera {
        self.scene.camera()
    }

    fn ray_epsilon(&self) -> f32 {
        self.scene.ray_epsilon()
    }
}
