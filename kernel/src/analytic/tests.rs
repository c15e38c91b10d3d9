use super::*;
use crate::checked::{CheckedScene, Contract};
use crate::sampler::{PcgSampler, Sampler};

const LAMP: Material = Material::emitter(Vec3::new(1.0, 2.0, 3.0));

fn camera() -> Camera {
    Camera::look_at(Vec3::new(0.0, 1.0, 3.6), Vec3::Y, Vec3::Y, 38.0, 8, 6).unwrap()
}

fn random_unit(rng: &mut PcgSampler) -> Vec3 {
    let z = 1.0 - 2.0 * rng.next_f32();
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = 2.0 * PI * rng.next_f32();
    Vec3::new(r * phi.cos(), r * phi.sin(), z)
}

/// The camera's central ray meets the back wall (id 2 spheres + 2) at
/// z = −1, facing it; the lamp's samples lie on it with density 1 / area,
/// which `emitter_pdf` repeats for the lamp and nothing else.
#[test]
fn glossy_box_answers() {
    let scene = glossy_box::scene(8, 6).unwrap();
    let ray = Ray::new(Vec3::new(0.0, 1.0, 3.6), -Vec3::Z);
    let hit = scene.intersect(&ray, f32::INFINITY).unwrap();
    assert_eq!(hit.primitive, 4);
    assert!((hit.distance - 4.6).abs() < 1e-5, "{hit:?}");
    assert!(hit.normal.normalize().dot(Vec3::Z) > 0.999_999);
    assert_eq!(scene.intersect(&ray, 4.5), None);
    assert_eq!(scene.max_glossiness(), Some(glossy_box::MAX_GLOSSINESS));
    assert_eq!(scene.emitter_area(), 0.25);
    let lamp = 2 + 5;
    let mut rng = PcgSampler::new(1, 0);
    for _ in 0..1000 {
        let s = scene.sample_emitter(rng.next_3()).unwrap();
        assert_eq!((s.primitive, s.pdf_area), (lamp, 4.0));
        assert_eq!(s.radiance, glossy_box::PARALLELOGRAMS[5].material.emission);
        assert!(s.normal.y < 0.0 && s.position.y == 1.98);
        assert!(s.position.x.abs() <= 0.25 && s.position.z.abs() <= 0.25);
        assert_eq!(scene.emitter_pdf(lamp, s.position), 4.0);
    }
    for id in [0, 1, 2, 6, 8, u32::MAX] {
        assert_eq!(scene.emitter_pdf(id, Vec3::ZERO), 0.0, "id {id}");
    }
}

/// Emitters of both kinds are chosen in proportion to their area (a sphere
/// of area π, a parallelogram of area 3, a diffuse sphere never): over
/// N = 200 000 samples the sphere's count is within 6σ of the binomial's
/// mean; every point lies on the emitter reported, with its front normal.
#[test]
fn emitters_are_chosen_by_area() {
    let spheres = [
        Sphere::new(Vec3::new(5.0, 0.0, 0.0), 0.5, Material::diffuse(Vec3::ONE)),
        Sphere::new(Vec3::new(0.0, 0.0, 0.0), 0.5, LAMP).facing_inward(),
    ];
    let quads = [Parallelogram::new(
        Vec3::new(0.0, 3.0, 0.0),
        Vec3::new(2.0, 0.0, 0.0),
        Vec3::new(0.0, 0.0, 1.5),
        LAMP,
    )];
    let scene = AnalyticScene::new(&spheres, &quads, camera());
    let (a_sphere, a_quad) = (PI, 3.0);
    assert!((scene.emitter_area() - (a_sphere + a_quad)).abs() < 1e-6);
    let n = 200_000;
    let mut on_sphere = 0u32;
    let mut rng = PcgSampler::new(2, 0);
    for _ in 0..n {
        let s = scene.sample_emitter(rng.next_3()).unwrap();
        assert_eq!(s.pdf_area, 1.0 / scene.emitter_area());
        assert_eq!(scene.emitter_pdf(s.primitive, s.position), s.pdf_area);
        match s.primitive {
            1 => {
                on_sphere += 1;
                assert!((s.position.length() - 0.5).abs() < 1e-6);
                // Inward: the normal points to the centre.
                assert!(s.normal.dot(s.position) < 0.0);
            }
            2 => assert!(s.position.y == 3.0 && s.normal.y < 0.0),
            other => panic!("sampled primitive {other}"),
        }
    }
    let p = (a_sphere / (a_sphere + a_quad)) as f64;
    let sigma = (n as f64 * p * (1.0 - p)).sqrt();
    assert!(
        (on_sphere as f64 - n as f64 * p).abs() < 6.0 * sigma,
        "{on_sphere} of {n}, expected {}",
        n as f64 * p
    );
    // The end points of u[0]: the first emitter and, for u[0] → 1 or a
    // value out of range, the last.
    let id = |u0: f32| scene.sample_emitter([u0, 0.5, 0.5]).unwrap().primitive;
    assert_eq!(
        [
            id(0.0),
            id(1.0 - f32::EPSILON),
            id(1.0),
            id(7.0),
            id(f32::NAN)
        ],
        [1, 2, 2, 2, 1]
    );
}

/// Hits lie on the surface they report, in front of the ray, with the
/// front normal of that primitive, and nothing is nearer along the ray
/// (checked against each shape alone); `visible` agrees with `intersect`.
#[test]
fn hits_are_the_nearest_and_on_the_surface() {
    let scene = glossy_box::scene(8, 6).unwrap();
    let checked = CheckedScene::new(&scene);
    let mut rng = PcgSampler::new(3, 0);
    let (mut hits, mut spheres) = (0, 0);
    for _ in 0..20_000 {
        // In the room, off its walls (the shadow rays below recompute
        // the direction, which at grazing angles could slip past a wall).
        let origin = Vec3::new(
            1.9 * rng.next_f32() - 0.95,
            0.05 + 1.9 * rng.next_f32(),
            1.9 * rng.next_f32() - 0.95,
        );
        let ray = Ray::new(origin, random_unit(&mut rng));
        let Some(hit) = checked.intersect(&ray, f32::INFINITY) else {
            continue;
        };
        hits += 1;
        let i = hit.primitive as usize;
        if let Some(s) = glossy_box::SPHERES.get(i) {
            spheres += 1;
            assert!(((hit.position - s.center).length() - s.radius).abs() < 1e-5);
            assert_eq!(hit.normal, hit.position - s.center);
        } else {
            let q = &glossy_box::PARALLELOGRAMS[i - 2];
            let n = q.normal().normalize();
            assert!((hit.position - q.corner).dot(n).abs() < 1e-5);
            assert_eq!(hit.normal, q.normal());
        }
        for (j, shape) in scene.shapes() {
            let single = match shape {
                Shape::Sphere(s) => AnalyticScene::new(core::slice::from_ref(s), &[], camera()),
                Shape::Parallelogram(q) => {
                    AnalyticScene::new(&[], core::slice::from_ref(q), camera())
                }
            };
            if let Some(other) = single.intersect(&ray, f32::INFINITY) {
                assert!(
                    other.distance >= hit.distance,
                    "{j} at {} is nearer than {hit:?}",
                    other.distance
                );
            }
        }
        let before = ray.at(hit.distance * 0.99);
        let after = ray.at(hit.distance * 1.01);
        assert!(checked.visible(origin, before), "{ray:?} {hit:?}");
        assert!(!checked.visible(origin, after), "{ray:?} {hit:?}");
    }
    assert!(hits > 15_000 && spheres > 1000, "{hits} {spheres}");
    checked.assert_clean();
}

/// Degenerate shapes (zero, negative, NaN, infinite and huge radii; zero,
/// parallel, NaN and overflowing edges; emitters among them) and
/// degenerate questions (NaN and non-unit rays, uniforms out of [0, 1))
/// never panic, and every answer keeps the scene's side of the contract.
#[test]
fn degenerate_shapes_keep_the_contract() {
    let big = 1e30;
    let spheres = [
        Sphere::new(Vec3::ZERO, 0.0, LAMP),
        Sphere::new(Vec3::X, -1.0, LAMP),
        Sphere::new(Vec3::Y, f32::NAN, LAMP),
        Sphere::new(Vec3::Z, f32::INFINITY, LAMP),
        Sphere::new(Vec3::NEG_X, big, LAMP),
        Sphere::new(Vec3::splat(f32::NAN), 1.0, LAMP),
        Sphere::new(Vec3::splat(big), 1.0, LAMP),
        Sphere::new(Vec3::new(0.0, 0.0, -3.0), 0.5, LAMP),
    ];
    let quad = |c: Vec3, e1: Vec3, e2: Vec3| Parallelogram::new(c, e1, e2, LAMP);
    let quads = [
        quad(Vec3::ZERO, Vec3::ZERO, Vec3::Y),
        quad(Vec3::ZERO, Vec3::X, Vec3::ZERO),
        quad(
            Vec3::ZERO,
            Vec3::new(1.0, 1.0, 0.3),
            Vec3::new(2.0, 2.0, 0.6),
        ),
        quad(Vec3::ZERO, Vec3::X * big, Vec3::Y * big),
        quad(Vec3::splat(f32::NAN), Vec3::X, Vec3::Y),
        quad(Vec3::ZERO, Vec3::new(f32::INFINITY, 0.0, 0.0), Vec3::Y),
        quad(Vec3::new(-1.0, -1.0, 2.0), Vec3::X * 2.0, Vec3::Y * 2.0),
    ];
    let scene = AnalyticScene::new(&spheres, &quads, camera());
    // Only the emitters with a finite area and finite points count: the
    // spheres at z = −3 (π) and at 10³⁰ (4π), the 2 × 2 square.
    assert!((scene.emitter_area() - (5.0 * PI + 4.0)).abs() < 1e-5);
    let checked = CheckedScene::new(scene);
    let mut rng = PcgSampler::new(4, 0);
    let odd = [0.0, -0.0, 1.0, -1.0, 1e-30, 1e30, f32::NAN, f32::INFINITY];
    let pick = |rng: &mut PcgSampler| odd[(rng.next_u32() % odd.len() as u32) as usize];
    for i in 0..50_000 {
        let origin = if i % 7 == 0 {
            Vec3::new(pick(&mut rng), pick(&mut rng), pick(&mut rng))
        } else {
            Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 4.0 - 2.0
        };
        let direction = match i % 5 {
            0 => Vec3::new(pick(&mut rng), pick(&mut rng), pick(&mut rng)),
            _ => random_unit(&mut rng),
        };
        let t_max = if i % 3 == 0 {
            pick(&mut rng)
        } else {
            f32::INFINITY
        };
        let ray = Ray::new(origin, direction);
        checked.intersect(&ray, t_max);
        checked.visible(origin, ray.at(rng.next_f32() * 4.0));
        let u = if i % 4 == 0 {
            [pick(&mut rng), pick(&mut rng), pick(&mut rng)]
        } else {
            rng.next_3()
        };
        checked.sample_emitter(u);
        checked.emitter_pdf(rng.next_u32() % 20, origin);
    }
    let report = checked.report();
    for contract in Contract::ALL {
        if !contract.binds_caller() && contract != Contract::VisibleSymmetric {
            assert_eq!(report.count(contract), 0, "{report}");
        }
    }
    assert!(report.calls.hits > 1_000, "{report}");
}

/// Without emitter sampling, no point is drawn and every density is 0;
/// the ray epsilon is set, and an unusable one is replaced by the default.
#[test]
fn switches() {
    let scene = glossy_box::scene(4, 4).unwrap();
    let off = scene.without_emitter_sampling();
    assert_eq!(off.sample_emitter([0.5; 3]), None);
    assert!((0..9).all(|id| off.emitter_pdf(id, Vec3::ZERO) == 0.0));
    assert_eq!(off.emitter_area(), scene.emitter_area());
    assert_eq!(scene.ray_epsilon(), DEFAULT_RAY_EPSILON);
    assert_eq!(scene.with_ray_epsilon(0.0).ray_epsilon(), 0.0);
    assert_eq!(scene.with_ray_epsilon(1e-3).ray_epsilon(), 1e-3);
    for bad in [-1.0, f32::NAN, f32::INFINITY] {
        assert_eq!(
            scene.with_ray_epsilon(bad).ray_epsilon(),
            DEFAULT_RAY_EPSILON
        );
    }
    // A scene of nothing: no hit, everything visible, no emitter.
    let empty = AnalyticScene::new(&[], &[], camera());
    assert_eq!(
        empty.intersect(&Ray::new(Vec3::ZERO, Vec3::X), f32::INFINITY),
        None
    );
    assert!(empty.visible(Vec3::ZERO, Vec3::ONE));
    assert_eq!(empty.sample_emitter([0.5; 3]), None);
    assert_eq!(empty.max_glossiness(), None);
    // An emitter of subnormal area has no finite density: not sampled.
    let tiny = [Sphere::new(Vec3::ZERO, 1e-22, LAMP)];
    let speck = AnalyticScene::new(&tiny, &[], camera());
    assert!(speck.emitter_area() > 0.0 && speck.emitter_area() < f32::MIN_POSITIVE);
    assert_eq!(speck.sample_emitter([0.5; 3]), None);
    assert_eq!(speck.emitter_pdf(0, Vec3::ZERO), 0.0);
    let ids: Vec<u32> = scene.shapes().map(|(i, _)| i).collect();
    assert_eq!(ids, (0..8).collect::<Vec<_>>());
}
