use super::*;
use crate::analytic::AnalyticScene;
use crate::camera::Camera;
use crate::material::Material;
use crate::path::Vertex;
use glam::Vec3;

const GLOSSY: Material = Material::glossy(Vec3::splat(0.1), Vec3::splat(0.7), 1000.0);
const DIFFUSE: Material = Material::diffuse(Vec3::splat(0.7));
const LAMP: Material = Material::emitter(Vec3::splat(10.0));

fn floor(x: f32, material: Material) -> Vertex {
    Vertex {
        position: Vec3::new(x, 0.0, 0.0),
        normal: Vec3::Y,
        material,
        primitive: 0,
    }
}

fn lamp(position: Vec3, toward: Vec3) -> Vertex {
    Vertex {
        position,
        normal: (toward - position).normalize(),
        material: LAMP,
        primitive: 1,
    }
}

fn path(vertices: &[Vertex]) -> Path<16> {
    let mut p = Path::new();
    for v in vertices {
        p.vertices.push(*v).unwrap();
    }
    p
}

/// A camera above the floor at (0, 1, 1): the mirror direction at the
/// origin goes to (0, 1, −1). A glossy vertex there is sharp at the real
/// glossiness and, at n = 1000, not 60° off the mirror direction nor when
/// diffuse; the count follows the glossy vertices along a zigzag between
/// two mirrors, up to the last class.
#[test]
fn counts_the_vertices_where_the_glossy_lobe_carries_the_path() {
    let camera =
        Camera::look_at(Vec3::new(0.0, 1.0, 1.0), Vec3::ZERO, Vec3::Y, 40.0, 8, 8).unwrap();
    let scene = AnalyticScene::new(&[], &[], camera);
    let mirror_lamp = lamp(Vec3::new(0.0, 1.0, -1.0), Vec3::ZERO);
    let side_lamp = lamp(Vec3::new(1.0, 1.0, 0.0), Vec3::ZERO);
    let none = Relaxation::NONE;
    let mirror = path(&[floor(0.0, GLOSSY), mirror_lamp]);
    assert_eq!(sharp_vertices(&scene, &mirror, none), 1);
    let off_lobe = path(&[floor(0.0, GLOSSY), side_lamp]);
    assert_eq!(sharp_vertices(&scene, &off_lobe, none), 0);
    let diffuse = path(&[floor(0.0, DIFFUSE), mirror_lamp]);
    assert_eq!(sharp_vertices(&scene, &diffuse, none), 0);
    // Relaxed 10⁻⁴ (n = 0.1) the lobe is wide and its value at the mirror
    // direction falls below the diffuse lobe's.
    let wide = Relaxation::with_glossiness_scale(1e-4);
    assert_eq!(sharp_vertices(&scene, &mirror, wide), 0);
    // Between the floor (y = 0) and a ceiling mirror (y = 1, facing down),
    // a zigzag toward −z at 45°: every bounce is at the mirror direction.
    let ceiling = |z: f32| Vertex {
        position: Vec3::new(0.0, 1.0, z),
        normal: -Vec3::Y,
        material: GLOSSY,
        primitive: 2,
    };
    let at_floor = |z: f32| Vertex {
        position: Vec3::new(0.0, 0.0, z),
        ..floor(0.0, GLOSSY)
    };
    let zigzag = [at_floor(0.0), ceiling(-1.0), at_floor(-2.0), ceiling(-3.0)];
    for bounces in 1..=4 {
        let last = zigzag[bounces - 1].position;
        let end = lamp(
            last + Vec3::new(0.0, if bounces % 2 == 1 { 1.0 } else { -1.0 }, -1.0),
            last,
        );
        let mut vertices = zigzag[..bounces].to_vec();
        vertices.push(end);
        let p = path(&vertices);
        assert_eq!(
            sharp_vertices(&scene, &p, none),
            bounces.min(SHARP_CLASSES - 1),
            "{bounces} bounces"
        );
    }
}
