//! The BVH scene against the brute-force reference: same closest hits, same
//! visibility answers, and emitter sampling whose densities are consistent
//! and whose Monte Carlo estimates match analytic integrals.

use glam::Vec3;
use tempera::accel::{BruteForceScene, BvhScene};
use tempera::scene::{NamedMaterial, SceneDescription, Sphere, Triangle};
use tempera_kernel::{Camera, Material, PcgSampler, Ray, Sampler, SceneQuery};

// Materials of the test scenes.
const WHITE: u32 = 0;
const RED: u32 = 1;
const GREEN: u32 = 2;
const LIGHT: u32 = 3;
const GLOSSY: u32 = 4;
const BLUE_LIGHT: u32 = 5;

fn materials() -> Vec<NamedMaterial> {
    let m = [
        ("white", Material::diffuse(Vec3::splat(0.7))),
        ("red", Material::diffuse(Vec3::new(0.6, 0.05, 0.05))),
        ("green", Material::diffuse(Vec3::new(0.1, 0.5, 0.1))),
        ("light", Material::emitter(Vec3::new(17.0, 12.0, 4.0))),
        (
            "glossy",
            Material::glossy(Vec3::splat(0.2), Vec3::splat(0.7), 40.0),
        ),
        ("blue_light", Material::emitter(Vec3::new(0.5, 1.0, 6.0))),
    ];
    m.into_iter()
        .map(|(name, material)| NamedMaterial {
            name: name.to_string(),
            material,
        })
        .collect()
}

fn camera(center: Vec3, size: f32) -> Camera {
    let eye = center + Vec3::new(0.0, 0.0, -2.0 * size);
    Camera::look_at(eye, center, Vec3::Y, 40.0, 32, 32).unwrap()
}

fn scene(camera: Camera, triangles: Vec<Triangle>, spheres: Vec<Sphere>) -> SceneDescription {
    SceneDescription {
        camera,
        materials: materials(),
        spheres,
        triangles,
        warnings: Vec::new(),
    }
}

/// Two triangles covering the parallelogram `p, p + u, p + u + v, p + v`,
/// front face on the side of `u × v`.
fn quad(out: &mut Vec<Triangle>, p: Vec3, u: Vec3, v: Vec3, material: u32) {
    out.push(Triangle {
        vertices: [p, p + u, p + u + v],
        material,
    });
    out.push(Triangle {
        vertices: [p, p + u + v, p + v],
        material,
    });
}

/// A closed Cornell-like room `[0, size]³ + offset` (walls facing inward), a
/// ceiling light quad just below the ceiling facing down, a glossy sphere and
/// a small emissive sphere.
fn cornell(size: f32, offset: Vec3) -> SceneDescription {
    let s = size;
    let o = offset;
    let (x, y, z) = (Vec3::X * s, Vec3::Y * s, Vec3::Z * s);
    let mut t = Vec::new();
    quad(&mut t, o, z, x, WHITE); // floor, normal +y
    quad(&mut t, o + y, x, z, WHITE); // ceiling, normal −y
    quad(&mut t, o + z, x, y, WHITE); // back wall, normal −z
    quad(&mut t, o, y, x, WHITE); // front wall, normal +z
    quad(&mut t, o, z, y, RED); // left wall, normal +x
    quad(&mut t, o + x, y, z, GREEN); // right wall, normal −x
    let l = o + Vec3::new(0.4, 0.999, 0.4) * s;
    quad(&mut t, l, Vec3::X * 0.2 * s, Vec3::Z * 0.2 * s, LIGHT); // normal −y
    let spheres = vec![
        Sphere {
            center: o + Vec3::new(0.35, 0.25, 0.6) * s,
            radius: 0.25 * s,
            material: GLOSSY,
        },
        Sphere {
            center: o + Vec3::new(0.8, 0.15, 0.25) * s,
            radius: 0.08 * s,
            material: BLUE_LIGHT,
        },
    ];
    scene(camera(o + Vec3::splat(0.5 * s), s), t, spheres)
}

fn next_vec(rng: &mut PcgSampler) -> Vec3 {
    Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32())
}

fn uniform_direction(rng: &mut PcgSampler) -> Vec3 {
    let z = 1.0 - 2.0 * rng.next_f32();
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = 2.0 * std::f32::consts::PI * rng.next_f32();
    Vec3::new(r * phi.cos(), r * phi.sin(), z)
}

/// A random triangle soup in `[0, 1]³` with triangles of very mixed sizes,
/// some emissive.
fn soup(n: usize, seed: u64) -> Vec<Triangle> {
    let mut rng = PcgSampler::new(seed, 1);
    (0..n)
        .map(|i| {
            let c = next_vec(&mut rng);
            let size = 0.3 * rng.next_f32().powi(3) + 1e-3;
            let vertices = [0, 1, 2].map(|_| c + (next_vec(&mut rng) - 0.5) * size);
            let material = if i % 17 == 0 { LIGHT } else { WHITE };
            Triangle { vertices, material }
        })
        .collect()
}

fn random_spheres(n: usize, seed: u64) -> Vec<Sphere> {
    let mut rng = PcgSampler::new(seed, 2);
    (0..n)
        .map(|i| Sphere {
            center: next_vec(&mut rng),
            radius: 0.1 * rng.next_f32().powi(2) + 1e-3,
            material: if i % 5 == 0 { BLUE_LIGHT } else { GLOSSY },
        })
        .collect()
}

/// Bounding box of a scene's primitives.
fn bounds(desc: &SceneDescription) -> (Vec3, Vec3) {
    let mut lo = Vec3::splat(f32::INFINITY);
    let mut hi = Vec3::splat(f32::NEG_INFINITY);
    for t in &desc.triangles {
        for v in t.vertices {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    for s in &desc.spheres {
        lo = lo.min(s.center - s.radius);
        hi = hi.max(s.center + s.radius);
    }
    (lo, hi)
}

/// Random rays: origins in the box (grown by a quarter on each side),
/// uniform directions, every eighth one snapped to an axis.
fn random_rays(desc: &SceneDescription, n: usize, seed: u64) -> Vec<Ray> {
    let (lo, hi) = bounds(desc);
    let ext = hi - lo;
    let mut rng = PcgSampler::new(seed, 3);
    (0..n)
        .map(|i| {
            let origin = lo - ext * 0.25 + next_vec(&mut rng) * ext * 1.5;
            let mut d = uniform_direction(&mut rng);
            if i % 8 == 0 {
                let axis = [Vec3::X, Vec3::Y, Vec3::Z][(i / 8) % 3];
                d = if d.dot(axis) < 0.0 { -axis } else { axis };
            }
            Ray::new(origin, d)
        })
        .collect()
}

/// BVH and brute force agree on every ray. Returns (hits, ties).
///
/// When both report a hit on different primitives, that is accepted only as
/// a tie: the distances agree to 2⁻²⁰ relative. The brute force keeps the
/// lowest id among equal `t`, the BVH the first one its traversal order
/// meets, and a ray through an edge shared by two triangles (the diagonal of
/// a quad, a corner of the room) hits both at the same `t`, so either answer
/// is right. Ties must stay rare.
fn assert_same_hits(bvh: &BvhScene, brute: &BruteForceScene, rays: &[Ray]) -> (usize, usize) {
    let (mut hits, mut ties) = (0, 0);
    for (i, ray) in rays.iter().enumerate() {
        let t_max = if i % 5 == 4 { 0.3 } else { f32::INFINITY };
        let a = bvh.intersect(ray, t_max);
        let b = brute.intersect(ray, t_max);
        match (a, b) {
            (None, None) => {}
            (Some(a), Some(b)) => {
                hits += 1;
                assert!(a.distance > 0.0 && a.distance < t_max, "{a:?}");
                if a.primitive == b.primitive {
                    assert_eq!(a, b, "ray {i}: {ray:?}");
                } else {
                    let rel = (a.distance - b.distance).abs() / b.distance;
                    assert!(
                        rel <= 1.0 / 1_048_576.0,
                        "ray {i} {ray:?}: bvh {a:?} brute {b:?}"
                    );
                    ties += 1;
                }
            }
            (a, b) => panic!("ray {i} {ray:?}: bvh {a:?} brute {b:?}"),
        }
    }
    assert!(
        ties * 1000 <= rays.len(),
        "{ties} ties in {} rays",
        rays.len()
    );
    (hits, ties)
}

/// Same `visible` answers on random segments, including some from points on
/// surfaces (offset by the scene's epsilon) to emitter samples.
fn assert_same_visibility(bvh: &BvhScene, brute: &BruteForceScene, desc: &SceneDescription) {
    let (lo, hi) = bounds(desc);
    let ext = hi - lo;
    let mut rng = PcgSampler::new(77, 4);
    let mut blocked = 0;
    let n = 3000;
    for i in 0..n {
        let a = lo + next_vec(&mut rng) * ext;
        let b = if i % 3 == 0 {
            match bvh.sample_emitter(rng.next_3()) {
                Some(s) => s.position + s.normal.normalize() * bvh.ray_epsilon(),
                None => lo + next_vec(&mut rng) * ext,
            }
        } else {
            lo + next_vec(&mut rng) * ext
        };
        let v = bvh.visible(a, b);
        assert_eq!(v, brute.visible(a, b), "segment {i}: {a} → {b}");
        assert_eq!(v, bvh.visible(b, a), "segment {i} reversed: {a} → {b}");
        blocked += usize::from(!v);
    }
    // Both answers occur, so the comparison means something.
    assert!(blocked > 0 && blocked < n, "{blocked} of {n} blocked");
}

fn check_scene(desc: &SceneDescription, seed: u64) -> (usize, usize) {
    let bvh = BvhScene::build(desc);
    let brute = BruteForceScene::build(desc);
    let rays = random_rays(desc, 4000, seed);
    let counts = assert_same_hits(&bvh, &brute, &rays);
    assert_same_visibility(&bvh, &brute, desc);
    assert_eq!(bvh.ray_epsilon(), brute.ray_epsilon());
    assert_eq!(bvh.camera(), &desc.camera);
    counts
}

#[test]
fn cornell_box_matches_brute_force() {
    let (hits, _) = check_scene(&cornell(1.0, Vec3::ZERO), 1);
    assert!(hits > 1200, "{hits}");
}

#[test]
fn triangle_soup_matches_brute_force() {
    let desc = scene(camera(Vec3::splat(0.5), 1.0), soup(3000, 5), Vec::new());
    let (hits, _) = check_scene(&desc, 2);
    assert!(hits > 500, "{hits}");
}

#[test]
fn spheres_only_match_brute_force() {
    let desc = scene(
        camera(Vec3::splat(0.5), 1.0),
        Vec::new(),
        random_spheres(300, 6),
    );
    let (hits, _) = check_scene(&desc, 3);
    assert!(hits > 500);
}

#[test]
fn mixed_soup_matches_brute_force() {
    let desc = scene(
        camera(Vec3::splat(0.5), 1.0),
        soup(1000, 7),
        random_spheres(100, 8),
    );
    check_scene(&desc, 4);
}

/// A closed room is closed: every ray from inside it hits something, at
/// every scale and far from the origin.
#[test]
fn closed_room_at_extreme_scales() {
    let mut epsilons = Vec::new();
    for (size, offset) in [
        (1.0, Vec3::ZERO),
        (1e-3, Vec3::ZERO),
        (1e4, Vec3::ZERO),
        (1e-3, Vec3::new(0.25, -0.5, 0.125)),
        (1.0, Vec3::splat(1e3)),
        (1e4, Vec3::new(-3e4, 2e4, 5e4)),
    ] {
        let desc = cornell(size, offset);
        let bvh = BvhScene::build(&desc);
        let brute = BruteForceScene::build(&desc);
        let mut rng = PcgSampler::new(9, 5);
        let rays: Vec<Ray> = (0..3000)
            .map(|_| {
                let p = offset + (Vec3::splat(0.01) + next_vec(&mut rng) * 0.98) * size;
                Ray::new(p, uniform_direction(&mut rng))
            })
            .collect();
        let mut outside_spheres = 0;
        for ray in &rays {
            let a = bvh.intersect(ray, f32::INFINITY);
            let b = brute.intersect(ray, f32::INFINITY);
            let (Some(a), Some(b)) = (a, b) else {
                panic!("size {size} offset {offset}: {ray:?} escaped: {a:?} {b:?}");
            };
            assert!(
                a.primitive == b.primitive || (a.distance - b.distance).abs() <= 1e-6 * size,
                "{a:?} {b:?}"
            );
            // Hits lie on the room's surfaces (within rounding of the
            // coordinates' magnitude).
            let slack = 1e-5 * size + 1e-6 * offset.abs().max_element();
            let p = a.position - offset;
            assert!(
                p.min_element() >= -slack && p.max_element() <= size + slack,
                "{a:?}"
            );
            outside_spheres += usize::from(a.primitive < 14);
        }
        assert!(outside_spheres > 1000);
        epsilons.push((size, offset, bvh.ray_epsilon()));
    }
    // The epsilon follows the scene's size, plus the rounding of its
    // coordinates when it sits far from the origin.
    let unit = epsilons[0].2;
    assert!(unit > 1e-6 && unit < 1e-4, "{unit}");
    for (size, offset, eps) in epsilons {
        let expected = unit * size;
        assert!(eps >= expected * 0.99, "{size} {offset}: {eps}");
        let far = 2e-6 * (offset.abs().max_element() + size);
        assert!(eps <= expected * 1.01 + far, "{size} {offset}: {eps}");
    }
}

#[test]
fn scaled_rooms_match_brute_force() {
    check_scene(&cornell(1e-3, Vec3::ZERO), 11);
    check_scene(&cornell(1e4, Vec3::new(-3e4, 2e4, 5e4)), 12);
}

/// Duplicate faces and nested triangles, on which obvhs' PLOC merged one
/// pair per pass: a chain as deep as the input, built in quadratic time
/// (20 000 duplicates: 12 s), whose conversion overflowed the stack; the
/// binned SAH builder halves runs of equal centroids. Hits agree with brute
/// force in distance, position, normal and material, and on exactly equal
/// distances (the duplicates) in the primitive too: both report the lowest
/// id.
#[test]
fn coincident_and_nested_triangles_match_brute_force() {
    let mut desc = cornell(1.0, Vec3::ZERO);
    let face = Triangle {
        vertices: [
            Vec3::new(0.2, 0.3, 0.5),
            Vec3::new(0.6, 0.3, 0.5),
            Vec3::new(0.4, 0.7, 0.5),
        ],
        material: RED,
    };
    desc.triangles.extend(std::iter::repeat_n(face, 20_000));
    let corner = Vec3::new(0.1, 0.1, 0.8);
    desc.triangles.extend((0..5000).map(|i| {
        let a = 0.05 + i as f32 * 1e-4;
        Triangle {
            vertices: [corner, corner + Vec3::X * a, corner + Vec3::Y * a],
            material: GREEN,
        }
    }));
    let bvh = BvhScene::build(&desc);
    let brute = BruteForceScene::build(&desc);
    let (mut hits, mut on_stacks) = (0, 0);
    for (i, ray) in random_rays(&desc, 3000, 5).iter().enumerate() {
        match (
            bvh.intersect(ray, f32::INFINITY),
            brute.intersect(ray, f32::INFINITY),
        ) {
            (None, None) => {}
            (Some(a), Some(b)) => {
                hits += 1;
                on_stacks += usize::from(b.primitive >= 12);
                let rel = (a.distance - b.distance).abs() / b.distance;
                assert!(rel <= 1.0 / 1_048_576.0, "ray {i}: bvh {a:?} brute {b:?}");
                if a.distance == b.distance {
                    assert_eq!(
                        (a.position, a.normal, a.material, a.primitive),
                        (b.position, b.normal, b.material, b.primitive),
                        "ray {i}"
                    );
                }
            }
            (a, b) => panic!("ray {i} {ray:?}: bvh {a:?} brute {b:?}"),
        }
    }
    assert!(
        hits > 1000 && on_stacks > 50,
        "{hits} hits, {on_stacks} on the stacks"
    );
    assert_same_visibility(&bvh, &brute, &desc);
}

#[test]
fn hit_records_are_right() {
    let desc = cornell(2.0, Vec3::ZERO);
    let bvh = BvhScene::build(&desc);
    let t_count = desc.triangles.len() as u32;
    // Straight down from the room's centre: the floor, a white triangle
    // facing up, 1 unit away.
    let ray = Ray::new(Vec3::new(1.5, 1.0, 1.5), -Vec3::Y);
    let h = bvh.intersect(&ray, f32::INFINITY).unwrap();
    assert!(h.primitive < 2, "{h:?}");
    assert!((h.distance - 1.0).abs() < 1e-6);
    assert!((h.position - Vec3::new(1.5, 0.0, 1.5)).length() < 1e-6);
    assert!((h.normal - Vec3::Y).length() < 1e-6);
    assert_eq!(h.material, desc.materials[WHITE as usize].material);
    // t_max is exclusive.
    assert!(bvh.intersect(&ray, 1.0).is_none());
    assert!(bvh.intersect(&ray, 0.999).is_none());
    // Toward the glossy sphere from above: outward normal, sphere id T.
    let c = desc.spheres[0].center;
    let ray = Ray::new(c + Vec3::Y * 1.0, -Vec3::Y);
    let h = bvh.intersect(&ray, f32::INFINITY).unwrap();
    assert_eq!(h.primitive, t_count);
    assert!((h.distance - 0.5).abs() < 1e-6, "{h:?}");
    assert!((h.normal.normalize() - Vec3::Y).length() < 1e-5);
    assert_eq!(h.material, desc.materials[GLOSSY as usize].material);
    // From inside the sphere: the far side, normal still outward.
    let h = bvh.intersect(&Ray::new(c, Vec3::X), f32::INFINITY).unwrap();
    assert_eq!(h.primitive, t_count);
    assert!((h.distance - 0.5).abs() < 1e-6);
    assert!((h.normal.normalize() - Vec3::X).length() < 1e-5);
    // The light quad seen from below: an emitter with the id the samples use.
    let ray = Ray::new(Vec3::new(1.0, 1.0, 1.0), Vec3::Y);
    let h = bvh.intersect(&ray, f32::INFINITY).unwrap();
    assert!(h.primitive == 12 || h.primitive == 13, "{h:?}");
    assert!(h.normal.dot(Vec3::Y) < 0.0);
    assert!(bvh.emitter_pdf(h.primitive, h.position) > 0.0);
}

#[test]
fn rays_that_hit_nothing_miss() {
    let desc = cornell(1.0, Vec3::ZERO);
    let bvh = BvhScene::build(&desc);
    let brute = BruteForceScene::build(&desc);
    let mut rng = PcgSampler::new(3, 6);
    for _ in 0..2000 {
        // From outside the box, pointing away from it.
        let d = uniform_direction(&mut rng);
        let ray = Ray::new(Vec3::splat(0.5) + d * 2.0, d);
        assert!(bvh.intersect(&ray, f32::INFINITY).is_none());
        assert!(brute.intersect(&ray, f32::INFINITY).is_none());
        assert!(bvh.visible(ray.origin, ray.at(5.0)));
    }
}

#[test]
fn empty_and_single_primitive_scenes() {
    let cam = camera(Vec3::ZERO, 1.0);
    let empty = scene(cam, Vec::new(), Vec::new());
    let one_triangle = scene(
        cam,
        vec![Triangle {
            vertices: [Vec3::ZERO, Vec3::X, Vec3::Y],
            material: LIGHT,
        }],
        Vec::new(),
    );
    let one_sphere = scene(
        cam,
        Vec::new(),
        vec![Sphere {
            center: Vec3::ZERO,
            radius: 0.5,
            material: WHITE,
        }],
    );
    let ray = Ray::new(Vec3::new(0.2, 0.2, -3.0), Vec3::Z);
    for (desc, expect_hit, emitters) in [
        (&empty, false, false),
        (&one_triangle, true, true),
        (&one_sphere, true, false),
    ] {
        let bvh = BvhScene::build(desc);
        let brute = BruteForceScene::build(desc);
        let a = bvh.intersect(&ray, f32::INFINITY);
        assert_eq!(a, brute.intersect(&ray, f32::INFINITY));
        assert_eq!(a.is_some(), expect_hit);
        assert_eq!(bvh.visible(ray.origin, ray.at(10.0)), !expect_hit);
        assert!(bvh.visible(ray.origin, ray.origin));
        assert_eq!(bvh.sample_emitter([0.5; 3]).is_some(), emitters);
        assert_eq!(bvh.emitter_pdf(0, Vec3::ZERO) > 0.0, emitters);
        assert!(bvh.ray_epsilon() > 0.0 && bvh.ray_epsilon().is_finite());
        assert_eq!(bvh.camera(), &cam);
    }
}

#[test]
fn degenerate_input_never_panics() {
    let mut desc = cornell(1.0, Vec3::ZERO);
    let p = Vec3::splat(0.5);
    for vertices in [
        [p, p, p],
        [p, p + Vec3::X, p + 2.0 * Vec3::X],
        [p, p + Vec3::X * 1e-30, p + Vec3::Y * 1e-30],
        [p, Vec3::new(f32::NAN, 0.0, 0.0), p + Vec3::Y],
        [p, Vec3::splat(f32::INFINITY), p + Vec3::Y],
        [p, Vec3::splat(1e30), p + Vec3::Y],
    ] {
        desc.triangles.push(Triangle {
            vertices,
            material: LIGHT,
        });
    }
    desc.triangles.push(Triangle {
        vertices: [p, p + Vec3::X * 0.1, p + Vec3::Y * 0.1],
        material: 999, // out of range: treated as black
    });
    for (center, radius) in [
        (p, 0.0),
        (p, -1.0),
        (p, f32::NAN),
        (Vec3::splat(f32::NAN), 1.0),
        (p, f32::INFINITY),
    ] {
        desc.spheres.push(Sphere {
            center,
            radius,
            material: BLUE_LIGHT,
        });
    }
    let bvh = BvhScene::build(&desc);
    let brute = BruteForceScene::build(&desc);
    let nan = Vec3::splat(f32::NAN);
    for ray in [
        Ray::new(nan, Vec3::X),
        Ray::new(p, nan),
        Ray::new(p, Vec3::ZERO),
        Ray::new(Vec3::splat(f32::INFINITY), Vec3::X),
        Ray::new(p, Vec3::new(1e-38, 0.0, 0.0)),
        Ray::new(Vec3::splat(1e38), -Vec3::X),
    ] {
        for t_max in [f32::INFINITY, 0.0, -1.0, f32::NAN, 1e-30] {
            let a = bvh.intersect(&ray, t_max);
            assert_eq!(a, brute.intersect(&ray, t_max));
            if let Some(h) = a {
                assert!(h.distance > 0.0 && h.distance < t_max && h.distance.is_finite());
            }
        }
    }
    for (a, b) in [(nan, p), (p, nan), (p, Vec3::splat(f32::INFINITY)), (p, p)] {
        assert_eq!(bvh.visible(a, b), brute.visible(a, b));
    }
    for u in [
        [f32::NAN; 3],
        [1.0; 3],
        [-1.0; 3],
        [0.0; 3],
        [0.999_999_94; 3],
    ] {
        let s = bvh.sample_emitter(u).unwrap();
        assert!(s.pdf_area > 0.0 && s.position.is_finite());
    }
    let broken_light = desc.triangles.len() as u32 - 7;
    assert_eq!(bvh.emitter_pdf(broken_light, p), 0.0);
    assert_eq!(bvh.emitter_pdf(u32::MAX, p), 0.0);
    // The remaining scene still works and matches the reference.
    let rays = random_rays(&desc, 2000, 13);
    assert_same_hits(&bvh, &brute, &rays);
    let black = desc.triangles.len() - 1;
    let h = bvh
        .intersect(&Ray::new(p + Vec3::new(0.01, 0.01, -0.3), Vec3::Z), 1.0)
        .unwrap();
    assert_eq!(h.primitive as usize, black);
    assert_eq!(h.material, Material::BLACK);
}

/// Distance of `p` from triangle `v` (0 inside) along its plane and out of it.
fn on_triangle(p: Vec3, v: [Vec3; 3], tol: f32) -> bool {
    let n = (v[1] - v[0]).cross(v[2] - v[0]);
    let plane = (p - v[0]).dot(n.normalize()).abs();
    let area2 = n.length();
    let bary = [0, 1, 2].map(|i| {
        let (a, b) = (v[(i + 1) % 3], v[(i + 2) % 3]);
        (b - a).cross(p - a).dot(n) / (area2 * area2)
    });
    // A point the sampler puts on an edge is rounded to f32 coordinates:
    // off by up to ~2ε·|p| (the barycentric sum's rounding), which is a
    // barycentric coordinate of 2ε·|p| / (the height over that edge):
    // 5·10⁻⁴ over the hypotenuse of the 2·10⁻⁴ lamp of `cornell(1e-3, …)`
    // at 0.3 from the origin (a sample there was at −7.5·10⁻⁵), against
    // ~10⁻⁶ at unit scale. Twice that bound is allowed.
    let scale = v
        .iter()
        .fold(p.abs().max_element(), |m, x| m.max(x.abs().max_element()));
    let edge_tol = |i: usize| {
        let edge = (v[(i + 2) % 3] - v[(i + 1) % 3]).length();
        (4.0 * f32::EPSILON * scale * edge / area2).max(1e-5)
    };
    plane <= tol
        && bary.iter().enumerate().all(|(i, &b)| b >= -edge_tol(i))
        && (bary.iter().sum::<f32>() - 1.0).abs() < 1e-4
}

struct Estimate {
    mean: f64,
    std_error: f64,
}

fn estimate(samples: &[f64]) -> Estimate {
    let n = samples.len() as f64;
    let mean = samples.iter().sum::<f64>() / n;
    let var = samples.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1.0);
    Estimate {
        mean,
        std_error: (var / n).sqrt(),
    }
}

fn assert_estimate(name: &str, samples: &[f64], exact: f64) {
    let e = estimate(samples);
    let tol = 5.0 * e.std_error + 1e-6 * exact.abs();
    assert!(
        (e.mean - exact).abs() <= tol,
        "{name}: estimate {} ± {}, exact {exact}",
        e.mean,
        e.std_error
    );
}

/// ∫ over the emitters of f dA for f = 1, x, y², and the emitted power, by
/// Monte Carlo from the samples, against closed forms.
fn check_emitters(desc: &SceneDescription, n: usize) {
    let bvh = BvhScene::build(desc);
    let brute = BruteForceScene::build(desc);
    let t_count = desc.triangles.len() as u32;
    let emission = |m: u32| desc.materials[m as usize].material.emission;

    // Closed forms: area, ∫x, ∫y², power Σ π A L (one-sided Lambertian).
    let (mut area, mut int_x, mut int_y2, mut power) = (0.0f64, 0.0f64, 0.0f64, [0.0f64; 3]);
    let mut add_power = |a: f64, l: Vec3| {
        for c in 0..3 {
            power[c] += std::f64::consts::PI * a * f64::from(l[c]);
        }
    };
    for t in &desc.triangles {
        let l = emission(t.material);
        if l.max_element() <= 0.0 {
            continue;
        }
        let v = t.vertices.map(|v| v.as_dvec3());
        let a = 0.5 * (v[1] - v[0]).cross(v[2] - v[0]).length();
        area += a;
        int_x += a * (v[0].x + v[1].x + v[2].x) / 3.0;
        let (y0, y1, y2) = (v[0].y, v[1].y, v[2].y);
        int_y2 += a / 6.0 * (y0 * y0 + y1 * y1 + y2 * y2 + y0 * y1 + y0 * y2 + y1 * y2);
        add_power(a, l);
    }
    for s in &desc.spheres {
        let l = emission(s.material);
        if l.max_element() <= 0.0 {
            continue;
        }
        let (c, r) = (s.center.as_dvec3(), f64::from(s.radius));
        let a = 4.0 * std::f64::consts::PI * r * r;
        area += a;
        int_x += a * c.x;
        int_y2 += a * (c.y * c.y + r * r / 3.0);
        add_power(a, l);
    }

    let mut rng = PcgSampler::new(21, 7);
    let mut est: [Vec<f64>; 6] = Default::default();
    let mut chosen = Vec::with_capacity(n);
    for _ in 0..n {
        let u = rng.next_3();
        let s = bvh.sample_emitter(u).unwrap();
        assert_eq!(Some(s), brute.sample_emitter(u));
        assert!(s.pdf_area > 0.0 && s.pdf_area.is_finite());
        // The density the kernel will ask for is exactly the sampled one.
        assert_eq!(bvh.emitter_pdf(s.primitive, s.position), s.pdf_area);
        assert_eq!(brute.emitter_pdf(s.primitive, s.position), s.pdf_area);
        assert!((s.normal.length() - 1.0).abs() < 1e-5);
        // The sample lies on its primitive, with its normal and emission.
        if s.primitive < t_count {
            let t = desc.triangles[s.primitive as usize];
            assert!(on_triangle(s.position, t.vertices, 1e-5), "{s:?}");
            let n = (t.vertices[1] - t.vertices[0]).cross(t.vertices[2] - t.vertices[0]);
            assert!((s.normal - n.normalize()).length() < 1e-5);
            assert_eq!(s.radiance, emission(t.material));
        } else {
            let sp = desc.spheres[(s.primitive - t_count) as usize];
            let d = s.position - sp.center;
            let tol = 1e-5 * sp.radius + 1e-6 * sp.center.abs().max_element();
            assert!((d.length() - sp.radius).abs() <= tol, "{s:?}");
            assert!((s.normal - d / sp.radius).length() <= 2.0 * tol / sp.radius);
            assert_eq!(s.radiance, emission(sp.material));
        }
        let prim_area = if s.primitive < t_count {
            let v = desc.triangles[s.primitive as usize]
                .vertices
                .map(|v| v.as_dvec3());
            0.5 * (v[1] - v[0]).cross(v[2] - v[0]).length()
        } else {
            let r = f64::from(desc.spheres[(s.primitive - t_count) as usize].radius);
            4.0 * std::f64::consts::PI * r * r
        };
        chosen.push(f64::from(s.pdf_area) * prim_area);
        let inv = 1.0 / f64::from(s.pdf_area);
        let p = s.position.as_dvec3();
        est[0].push(inv);
        est[1].push(p.x * inv);
        est[2].push(p.y * p.y * inv);
        for c in 0..3 {
            est[3 + c].push(std::f64::consts::PI * f64::from(s.radiance[c]) * inv);
        }
    }
    assert_estimate("area", &est[0], area);
    assert_estimate("∫x", &est[1], int_x);
    assert_estimate("∫y²", &est[2], int_y2);
    for c in 0..3 {
        assert_estimate("power", &est[3 + c], power[c]);
    }
    // Choosing by power makes the luminance-power estimator constant, up to
    // the rounding of the f32 CDF (≈ 2⁻²³ in the choice probability p, which
    // is also the resolution of u[0]).
    let total = 0.2126 * power[0] + 0.7152 * power[1] + 0.0722 * power[2];
    for (i, p) in chosen.iter().enumerate() {
        let l = 0.2126 * est[3][i] + 0.7152 * est[4][i] + 0.0722 * est[5][i];
        assert!(
            (l / total - 1.0).abs() <= 1e-5 + 3e-7 / p,
            "{l} {total} {p}"
        );
    }

    // Non-emitters have density 0.
    for id in 0..(t_count + desc.spheres.len() as u32) {
        let emissive = if id < t_count {
            emission(desc.triangles[id as usize].material)
        } else {
            emission(desc.spheres[(id - t_count) as usize].material)
        }
        .max_element()
            > 0.0;
        if !emissive {
            assert_eq!(bvh.emitter_pdf(id, Vec3::ZERO), 0.0);
        }
    }
}

#[test]
fn cornell_emitters() {
    check_emitters(&cornell(1.0, Vec3::ZERO), 40_000);
    check_emitters(&cornell(1e-3, Vec3::new(0.1, 0.2, 0.3)), 10_000);
}

#[test]
fn many_emitters() {
    let desc = scene(
        camera(Vec3::splat(0.5), 1.0),
        soup(500, 31),
        random_spheres(50, 32),
    );
    check_emitters(&desc, 40_000);
}

/// Tracing toward an emitter sample lands on it, and the traced hit gets the
/// sample's density.
#[test]
fn traced_emitter_hits_have_sampled_density() {
    let desc = cornell(1.0, Vec3::ZERO);
    let bvh = BvhScene::build(&desc);
    let mut rng = PcgSampler::new(5, 8);
    let mut checked = 0;
    for _ in 0..2000 {
        let s = bvh.sample_emitter(rng.next_3()).unwrap();
        let from = Vec3::new(0.5, 0.5, 0.1) + (next_vec(&mut rng) - 0.5) * 0.15;
        let to = s.position - from;
        if to.dot(s.normal) >= 0.0 {
            continue; // behind the emitter's front face
        }
        let Some(h) = bvh.intersect(&Ray::new(from, to.normalize()), f32::INFINITY) else {
            panic!("ray toward {s:?} escaped");
        };
        let visible = bvh.visible(from, s.position - to.normalize() * 1e-4);
        if visible {
            // Unoccluded: the hit is the sample (or its quad's twin triangle
            // when the sample sits on the shared diagonal).
            assert!((h.position - s.position).length() < 1e-4, "{h:?} {s:?}");
            let pdf = bvh.emitter_pdf(h.primitive, h.position);
            if h.primitive == s.primitive {
                assert_eq!(pdf, s.pdf_area);
            } else {
                assert_eq!(h.primitive ^ s.primitive, 1, "{h:?} {s:?}");
                assert!((pdf - s.pdf_area).abs() <= 1e-5 * s.pdf_area);
            }
            checked += 1;
        } else {
            assert!(h.distance < to.length());
        }
    }
    assert!(checked > 300, "{checked}");
}

/// Rays at grazing angles down to 10⁻¹⁰ rad onto a flat, axis-aligned floor
/// (whose bounding box has no thickness) from outside its box: the BVH's slab
/// test must not shorten the nearly parallel axis.
#[test]
fn grazing_rays_hit_flat_floor() {
    let mut t = Vec::new();
    quad(&mut t, Vec3::ZERO, Vec3::Z, Vec3::X, WHITE);
    let desc = scene(camera(Vec3::splat(0.5), 1.0), t, Vec::new());
    let bvh = BvhScene::build(&desc);
    let brute = BruteForceScene::build(&desc);
    let mut hits = 0;
    for k in 0..60 {
        let angle = 10f32.powf(-1.0 - k as f32 / 6.0);
        for (i, target) in [0.3f32, 0.5, 0.77].into_iter().enumerate() {
            // From x = −0.5 at height h, reaching the floor at x = target.
            let run = target + 0.5;
            let d = Vec3::new(1.0, -angle, 0.0).normalize();
            let origin = Vec3::new(-0.5, run * angle, 0.2 + 0.3 * i as f32);
            let ray = Ray::new(origin, d);
            let a = bvh.intersect(&ray, f32::INFINITY);
            assert_eq!(a, brute.intersect(&ray, f32::INFINITY), "angle {angle}");
            if let Some(h) = a {
                assert!((h.position.x - target).abs() < 1e-3, "{h:?}");
                hits += 1;
            }
        }
    }
    assert!(hits > 150, "{hits}");
}

#[test]
fn scenes_are_send_and_sync() {
    fn check<T: Send + Sync>() {}
    check::<BvhScene>();
    check::<BruteForceScene>();
}

#[test]
fn shipped_scenes_match_brute_force() {
    for (name, _) in tempera::scene::load::BUILTIN_SCENES {
        let desc = tempera::scene::load::builtin_scene(name).unwrap().unwrap();
        let (_, ties) = check_scene(&desc, 99);
        assert!(ties < 10, "{name}: {ties} ties");
        check_emitters(&desc, 20_000);
    }
}

/// Of `per_primitive` random points on every diffuse surface (k_d > 0)
/// accepted by `keep`, each paired with `per_point` emitter samples, how
/// many pairs light sampling connects (the emitter's front face turned to
/// the point and the segment between their offset end points unoccluded),
/// and how many pairs were tried.
fn light_sampling_connections(
    desc: &SceneDescription,
    per_primitive: usize,
    per_point: usize,
    keep: impl Fn(Vec3) -> bool,
) -> (usize, usize) {
    let bvh = BvhScene::build(desc);
    let eps = bvh.ray_epsilon();
    let diffuse = |m: u32| desc.materials[m as usize].material.diffuse.max_element() > 0.0;
    let mut rng = PcgSampler::new(5, 12);
    let mut points = Vec::new();
    for t in desc.triangles.iter().filter(|t| diffuse(t.material)) {
        let [a, b, c] = t.vertices;
        let n = (b - a).cross(c - a).normalize();
        for _ in 0..per_primitive {
            let (u, v) = (rng.next_f32(), rng.next_f32());
            let (u, v) = if u + v > 1.0 {
                (1.0 - u, 1.0 - v)
            } else {
                (u, v)
            };
            points.push((a + u * (b - a) + v * (c - a), n));
        }
    }
    for s in desc.spheres.iter().filter(|s| diffuse(s.material)) {
        for _ in 0..per_primitive {
            let n = uniform_direction(&mut rng);
            points.push((s.center + s.radius * n, n));
        }
    }
    let (mut connected, mut tried) = (0, 0);
    for (p, n) in points.into_iter().filter(|(p, _)| keep(*p)) {
        for _ in 0..per_point {
            let e = bvh.sample_emitter(rng.next_3()).unwrap();
            let en = e.normal.normalize();
            tried += 1;
            if en.dot(p - e.position) <= 0.0 {
                continue;
            }
            let (Some(a), Some(b)) = (
                tempera_kernel::path_space::ray_origin(p, n, e.position, eps),
                tempera_kernel::path_space::ray_origin(e.position, en, p, eps),
            ) else {
                continue;
            };
            connected += usize::from(bvh.visible(a, b));
        }
    }
    (connected, tried)
}

/// The hard built-in scenes hide their light from light sampling as their
/// headers claim: in `reflector-room` and `light-duct` no diffuse point
/// sees the emitter, in `door-ajar` almost no diffuse point of the visible
/// room (z > −1) sees it; `paper`, for contrast, is lit directly almost
/// everywhere.
#[test]
fn hard_scenes_hide_their_light_from_diffuse_points() {
    let scene = |name| tempera::scene::load::builtin_scene(name).unwrap().unwrap();
    let (connected, tried) = light_sampling_connections(&scene("reflector-room"), 400, 8, |_| true);
    assert!(tried > 50_000, "{tried}");
    assert_eq!(
        connected, 0,
        "reflector-room: {connected} of {tried} connect"
    );
    // light-duct's only diffuse surfaces are the room's (the duct is pure
    // metal), and the shaft's back wall hides the collector from all of them.
    let (connected, tried) = light_sampling_connections(&scene("light-duct"), 400, 8, |_| true);
    assert!(tried > 20_000, "{tried}");
    assert_eq!(connected, 0, "light-duct: {connected} of {tried} connect");
    let (connected, tried) =
        light_sampling_connections(&scene("door-ajar"), 400, 8, |p| p.z > -1.0 + 1e-3);
    assert!(tried > 20_000, "{tried}");
    let door = connected as f64 / tried as f64;
    let (connected, tried) = light_sampling_connections(&scene("paper"), 200, 8, |_| true);
    let paper = connected as f64 / tried as f64;
    println!("light sampling connects: door-ajar {door:.2e}, paper {paper:.2e}");
    assert!(door < 5e-3, "door-ajar: {door}");
    assert!(paper > 0.3, "paper: {paper}");
}
