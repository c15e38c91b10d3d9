//! The scene loader: the shipped scenes, OBJ meshes, and one test per kind of
//! refused scene, each checking that the message names the right line and key.

use glam::Vec3;
use std::path::{Path, PathBuf};
use tempera::scene::SceneDescription;
use tempera::scene::load::{
    BUILTIN_SCENES, SceneError, builtin_scene, default_scene, load_scene_file, load_scene_str,
};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures")
}

/// The path inline scenes pretend to live at (OBJ paths resolve next to it).
fn inline_path() -> PathBuf {
    fixtures().join("inline.toml")
}

/// A valid scene: camera, two materials and the light quad. `extra` is
/// appended (more materials and shapes).
fn scene(extra: &str) -> String {
    format!(
        r#"[camera]
position = [0.0, 1.0, 6.8]
look_at = [0.0, 1.0, 0.0]
up = [0.0, 1.0, 0.0]
fov_y = 19.5
resolution = [64, 64]

[materials.white]
diffuse = [0.725, 0.71, 0.68]

[materials.light]
emission = [17.0, 12.0, 4.0]

[[shape]]
type = "quad"
material = "light"
corner = [-0.24, 1.98, -0.22]
edge_u = [0.47, 0.0, 0.0]
edge_v = [0.0, 0.0, 0.38]
{extra}"#
    )
}

fn load(text: &str) -> Result<SceneDescription, SceneError> {
    load_scene_str(text, &inline_path())
}

/// 1-based line of the first occurrence of `needle` in `text`.
fn line_of(text: &str, needle: &str) -> usize {
    let offset = text
        .find(needle)
        .unwrap_or_else(|| panic!("`{needle}` not in the text"));
    text[..offset].matches('\n').count() + 1
}

/// Loading fails at the line holding `at`, in the inline file, with a
/// message containing every one of `words`.
#[track_caller]
fn assert_error(text: &str, at: &str, words: &[&str]) -> SceneError {
    let e = match load(text) {
        Ok(_) => panic!("scene loaded, expected an error at `{at}`"),
        Err(e) => e,
    };
    assert_eq!(e.file, inline_path(), "{e}");
    assert_eq!(e.line, line_of(text, at), "wrong line: {e}");
    for w in words {
        assert!(e.message.contains(w), "message lacks `{w}`: {e}");
    }
    e
}

fn sphere(material: &str, radius: &str) -> String {
    format!(
        "\n[[shape]]\ntype = \"sphere\"\nmaterial = \"{material}\"\ncenter = [0.0, 0.5, 0.0]\nradius = {radius}\n"
    )
}

// ---- the shipped scenes ----------------------------------------------------

fn triangle_normal(v: &[Vec3; 3]) -> Vec3 {
    (v[1] - v[0]).cross(v[2] - v[0])
}

fn check_room(s: &SceneDescription, spheres: usize) {
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    assert_eq!(s.spheres.len(), spheres);
    assert_eq!(s.triangles.len(), 12, "5 walls and the light, as quads");
    assert_eq!((s.camera.width(), s.camera.height()), (512, 512));
    assert_eq!(s.camera.position, Vec3::new(0.0, 1.0, 6.8));
    assert!((s.camera.forward() - Vec3::NEG_Z).length() < 1e-6);
    // Every triangle faces the inside of the room (the light faces down).
    let centre = Vec3::new(0.0, 1.0, 0.0);
    for t in &s.triangles {
        let n = triangle_normal(&t.vertices);
        assert!(n.dot(centre - t.vertices[0]) > 0.0, "{t:?} faces outward");
    }
    // The emitter: exactly the light quad, facing -y.
    let emitters: Vec<_> = s
        .triangles
        .iter()
        .filter(|t| s.materials[t.material as usize].material.is_emissive())
        .collect();
    assert_eq!(emitters.len(), 2);
    let area: f32 = emitters
        .iter()
        .map(|t| triangle_normal(&t.vertices).length() * 0.5)
        .sum();
    assert!((area - 0.47 * 0.38).abs() < 1e-5, "light area {area}");
    for t in &emitters {
        let m = s.materials[t.material as usize].material;
        assert_eq!(m.emission, Vec3::new(17.0, 12.0, 4.0));
        assert!(!m.reflects());
        assert!(triangle_normal(&t.vertices).normalize().dot(Vec3::NEG_Y) > 0.9999);
        assert!(t.vertices.iter().all(|v| (v.y - 1.98).abs() < 1e-6));
    }
    assert!(
        s.spheres
            .iter()
            .all(|sp| !s.materials[sp.material as usize].material.is_emissive())
    );
}

fn material_of(s: &SceneDescription, name: &str) -> tempera_kernel::Material {
    s.materials
        .iter()
        .find(|m| m.name == name)
        .unwrap_or_else(|| panic!("no material {name}"))
        .material
}

#[test]
fn paper_scene() {
    let s = load_scene_file(&repo().join("scenes/paper.toml")).unwrap();
    check_room(&s, 2);
    assert_eq!(s.max_glossiness(), Some(1000.0));
    let wall = material_of(&s, "glossy_wall");
    assert_eq!(
        (wall.diffuse, wall.specular, wall.glossiness),
        (Vec3::splat(0.1), Vec3::splat(0.7), 500.0)
    );
    let centres: Vec<_> = s.spheres.iter().map(|sp| (sp.center, sp.radius)).collect();
    assert_eq!(
        centres,
        vec![
            (Vec3::new(-0.45, 0.45, -0.35), 0.45),
            (Vec3::new(0.5, 0.45, 0.1), 0.45)
        ]
    );
    for sp in &s.spheres {
        let m = s.materials[sp.material as usize].material;
        assert_eq!(
            (m.diffuse, m.specular, m.glossiness),
            (Vec3::splat(0.05), Vec3::splat(0.85), 1000.0)
        );
    }
}

#[test]
fn default_scene_is_the_paper_scene() {
    let built_in = default_scene().unwrap();
    let file = load_scene_file(&repo().join("scenes/paper.toml")).unwrap();
    assert_eq!(built_in, file);
    assert_eq!(built_in.max_glossiness(), Some(1000.0));
}

#[test]
fn cornell_scene() {
    let s = load_scene_file(&repo().join("scenes/cornell.toml")).unwrap();
    check_room(&s, 0);
    assert_eq!(s.max_glossiness(), None);
    assert!(s.materials.iter().all(|m| !m.material.has_glossy_lobe()));
}

#[test]
fn cornell_sphere_scene() {
    let s = load_scene_file(&repo().join("scenes/cornell-sphere.toml")).unwrap();
    check_room(&s, 1);
    assert_eq!(s.max_glossiness(), Some(5.0));
    let sp = s.spheres[0];
    assert_eq!((sp.center, sp.radius), (Vec3::new(-0.38, 0.42, -0.32), 0.4));
    let m = s.materials[sp.material as usize].material;
    assert_eq!((m.diffuse, m.specular), (Vec3::ZERO, Vec3::ONE));
}

#[test]
fn every_shipped_scene_is_built_in_and_loads_cleanly() {
    let mut files: Vec<String> = std::fs::read_dir(repo().join("scenes"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .map(|p| p.file_stem().unwrap().to_str().unwrap().to_string())
        .collect();
    files.sort();
    let mut built_in: Vec<&str> = BUILTIN_SCENES.iter().map(|(n, _)| *n).collect();
    built_in.sort();
    assert_eq!(files, built_in);
    for name in built_in {
        let file = load_scene_file(&repo().join(format!("scenes/{name}.toml"))).unwrap();
        assert!(file.warnings.is_empty(), "{name}: {:?}", file.warnings);
        assert_eq!(builtin_scene(name).unwrap().unwrap(), file, "{name}");
    }
}

#[test]
fn hard_scenes_have_the_materials_they_claim() {
    // reflector-room: every surface the lamp sees is the purely glossy metal.
    let s = builtin_scene("reflector-room").unwrap().unwrap();
    let metal = material_of(&s, "metal");
    assert_eq!((metal.diffuse, metal.glossiness), (Vec3::ZERO, 200.0));
    for t in &s.triangles {
        if s.materials[t.material as usize].material.is_emissive() {
            // The lamp faces up, at the ceiling, below the band's lower edge.
            assert!(triangle_normal(&t.vertices).normalize().dot(Vec3::Y) > 0.9999);
            assert!(t.vertices.iter().all(|v| (v.y - 1.85).abs() < 1e-6));
        }
    }
    // sphere-caustics: four mirror balls at n = 10^4, no diffuse lobe.
    let s = builtin_scene("sphere-caustics").unwrap().unwrap();
    assert_eq!(s.spheres.len(), 4);
    for sp in &s.spheres {
        let m = s.materials[sp.material as usize].material;
        assert_eq!((m.diffuse, m.glossiness), (Vec3::ZERO, 1e4));
    }
    // door-ajar: glossy objects in the visible room.
    let s = builtin_scene("door-ajar").unwrap().unwrap();
    assert_eq!(s.max_glossiness(), Some(1000.0));
    assert!(s.spheres.iter().all(|sp| sp.center.z > -1.0));
    // light-duct: the duct is purely glossy metal, the collector faces the
    // room from beyond its back wall, above the ceiling.
    let s = builtin_scene("light-duct").unwrap().unwrap();
    let duct = material_of(&s, "duct");
    assert_eq!((duct.diffuse, duct.glossiness), (Vec3::ZERO, 200.0));
    let mut emitters = 0;
    for t in &s.triangles {
        if s.materials[t.material as usize].material.is_emissive() {
            emitters += 1;
            assert!(triangle_normal(&t.vertices).normalize().dot(Vec3::Z) > 0.9999);
            assert!(t.vertices.iter().all(|v| v.z < -1.0 && v.y > 2.0));
        }
    }
    assert_eq!(emitters, 2);
}

// ---- OBJ meshes ------------------------------------------------------------

#[test]
fn obj_quad_with_negative_indices_and_transform() {
    let s = load_scene_file(&fixtures().join("mesh-scene.toml")).unwrap();
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    assert_eq!(s.triangles.len(), 2);
    let v = |x, y| Vec3::new(x, y, -1.0);
    assert_eq!(
        s.triangles[0].vertices,
        [v(1.0, 0.0), v(3.0, 0.0), v(3.0, 3.0)]
    );
    assert_eq!(
        s.triangles[1].vertices,
        [v(1.0, 0.0), v(3.0, 3.0), v(1.0, 3.0)]
    );
    for t in &s.triangles {
        assert!(triangle_normal(&t.vertices).z > 0.0);
    }
    assert_eq!((s.camera.width(), s.camera.height()), (64, 48));
}

#[test]
fn mirroring_scale_keeps_the_front_face() {
    let text = scene(
        "\n[[shape]]\ntype = \"mesh\"\nfile = \"quad.obj\"\nmaterial = \"white\"\nscale = [-1.0, 1.0, 1.0]\n",
    );
    let s = load(&text).unwrap();
    let mesh = &s.triangles[2..];
    assert_eq!(mesh.len(), 2);
    for t in mesh {
        assert!(t.vertices.iter().all(|v| v.x <= 0.0));
        assert!(triangle_normal(&t.vertices).z > 0.0, "{t:?}");
    }
}

fn mesh_shape(file: &str) -> String {
    format!("\n[[shape]]\ntype = \"mesh\"\nfile = \"{file}\"\nmaterial = \"white\"\n")
}

#[test]
fn degenerate_mesh_triangle_is_skipped_with_a_warning() {
    let s = load(&scene(&mesh_shape("degenerate.obj"))).unwrap();
    assert_eq!(s.triangles.len(), 3, "light quad + the good triangle");
    assert_eq!(s.warnings.len(), 1, "{:?}", s.warnings);
    let w = &s.warnings[0];
    let expected = format!(
        "{}:7:1: warning: ",
        fixtures().join("degenerate.obj").display()
    );
    assert!(w.starts_with(&expected), "{w}");
    assert!(w.contains("degenerate"), "{w}");
}

#[test]
fn missing_obj_file() {
    let text = scene(&mesh_shape("nowhere/missing.obj"));
    let tried = fixtures().join("nowhere/missing.obj");
    assert_error(
        &text,
        "file = \"nowhere",
        &[&tried.display().to_string(), "cannot open"],
    );
}

#[track_caller]
fn assert_obj_error(file: &str, line: usize, words: &[&str]) {
    let e = load(&scene(&mesh_shape(file))).unwrap_err();
    assert_eq!(e.file, fixtures().join(file), "{e}");
    assert_eq!(e.line, line, "{e}");
    for w in words {
        assert!(e.message.contains(w), "message lacks `{w}`: {e}");
    }
    // The message points back at the scene file.
    assert!(e.message.contains("inline.toml"), "{e}");
}

#[test]
fn malformed_obj_lines() {
    assert_obj_error("bad-number.obj", 4, &["abc", "not a number"]);
    assert_obj_error("bad-index.obj", 5, &["index 5", "out of range"]);
    assert_obj_error("short-face.obj", 3, &["at least 3 vertices"]);
}

#[test]
fn obj_errors_have_columns() {
    let e = load(&scene(&mesh_shape("bad-number.obj"))).unwrap_err();
    assert_eq!(e.column, 5, "{e}");
    let display = e.to_string();
    let expected = format!("{}:4:5: ", fixtures().join("bad-number.obj").display());
    assert!(display.starts_with(&expected), "{display}");
}

#[test]
fn all_degenerate_mesh_is_an_error() {
    assert_error(
        &scene(&mesh_shape("all-degenerate.obj")),
        "file = \"all-degenerate",
        &["all 2 triangles are degenerate"],
    );
}

#[test]
fn mesh_without_faces_is_an_error() {
    assert_error(
        &scene(&mesh_shape("no-faces.obj")),
        "file = \"no-faces",
        &["no faces", "no-faces.obj"],
    );
}

#[test]
fn bad_mesh_transform() {
    let text = scene(
        "\n[[shape]]\ntype = \"mesh\"\nfile = \"quad.obj\"\nmaterial = \"white\"\nscale = [1.0, 0.0, 1.0]\n",
    );
    assert_error(&text, "scale = [1.0, 0.0", &["`scale`", "zero"]);
}

// ---- refused scenes ----------------------------------------------------------

#[test]
fn base_scene_loads() {
    let s = load(&scene("")).unwrap();
    assert_eq!(s.triangles.len(), 2);
    // `white` is not used by any shape: a warning naming its line.
    assert_eq!(s.warnings.len(), 1, "{:?}", s.warnings);
    let line = line_of(&scene(""), "white]");
    assert!(
        s.warnings[0].contains(&format!("inline.toml:{line}:")),
        "{:?}",
        s.warnings
    );
}

#[test]
fn unknown_material() {
    let text = scene(&sphere("whte", "0.5"));
    assert_error(
        &text,
        "material = \"whte\"",
        &["unknown material", "whte", "white"],
    );
}

#[test]
fn bad_radius() {
    let text = scene(&sphere("white", "-0.45"));
    assert_error(&text, "radius = -0.45", &["`radius`", "> 0"]);
    let text = scene(&sphere("white", "0"));
    assert_error(&text, "radius = 0", &["`radius`", "> 0"]);
    let text = scene(&sphere("white", "nan"));
    assert_error(&text, "radius = nan", &["`radius`", "finite"]);
}

fn material(body: &str) -> String {
    scene(&format!(
        "\n[materials.wall]\n{body}\n{}",
        sphere("wall", "0.5")
    ))
}

#[test]
fn bad_glossiness() {
    let text = material("specular = 0.5\nglossiness = 0");
    assert_error(
        &text,
        "glossiness = 0",
        &["material `wall`", "`glossiness`", "> 0"],
    );
    let text = material("specular = 0.5\nglossiness = -3.0");
    assert_error(&text, "glossiness = -3", &["`glossiness`", "> 0"]);
    let text = material("specular = 0.5");
    assert_error(
        &text,
        "[materials.wall]",
        &["missing", "`glossiness`", "specular"],
    );
}

#[test]
fn glossiness_without_specular_is_a_warning() {
    let s = load(&material("diffuse = 0.5\nglossiness = 10")).unwrap();
    assert_eq!(s.warnings.len(), 2, "{:?}", s.warnings); // + unused `white`
    assert!(s.warnings.iter().any(|w| w.contains("no effect")));
    assert_eq!(material_of(&s, "wall").glossiness, 1.0);
}

#[test]
fn energy_conservation_names_the_channel() {
    let text = material("diffuse = [0.2, 0.5, 0.2]\nspecular = [0.7, 0.6, 0.7]\nglossiness = 100");
    assert_error(
        &text,
        "specular = [0.7",
        &["material `wall`", "green", "exceeds 1"],
    );
}

#[test]
fn bad_colours() {
    let text = material("diffuse = [0.2, -0.1, 0.2]");
    assert_error(&text, "diffuse = [0.2, -0.1", &["`diffuse` green", ">= 0"]);
    let text = material("emission = -1");
    assert_error(&text, "emission = -1", &["`emission`", ">= 0"]);
    let text = material("emission = [1.0, 1.0, inf]");
    assert_error(&text, "emission = [1.0", &["`emission` blue", "finite"]);
    let text = material("diffuse = \"grey\"");
    assert_error(
        &text,
        "diffuse = \"grey\"",
        &["`diffuse`", "number", "string"],
    );
    let text = material("diffuse = [0.5, 0.5]");
    assert_error(&text, "diffuse = [0.5, 0.5]", &["`diffuse`", "3 elements"]);
}

#[test]
fn bad_coordinates() {
    let text = scene(
        "\n[[shape]]\ntype = \"sphere\"\nmaterial = \"white\"\ncenter = [0.0, nan, 0.0]\nradius = 1\n",
    );
    assert_error(&text, "center = [0.0, nan", &["`center` y", "finite"]);
    let text = scene(
        "\n[[shape]]\ntype = \"triangle\"\nmaterial = \"white\"\nvertices = [[0, 0, 0], [1, 0, 0], [0, -inf, 0]]\n",
    );
    assert_error(&text, "vertices = ", &["`vertices[2]` y", "finite"]);
    let text = scene(
        "\n[[shape]]\ntype = \"sphere\"\nmaterial = \"white\"\ncenter = [0.0, 1e300, 0.0]\nradius = 1\n",
    );
    assert_error(&text, "center = [0.0, 1e300", &["`center` y", "too large"]);
}

#[test]
fn degenerate_triangle_and_quad_shapes() {
    let text = scene(
        "\n[[shape]]\ntype = \"triangle\"\nmaterial = \"white\"\nvertices = [[0, 0, 0], [1, 1, 1], [2, 2, 2]]\n",
    );
    assert_error(&text, "vertices = ", &["shape 2 (triangle)", "degenerate"]);
    let text = scene(
        "\n[[shape]]\ntype = \"quad\"\nmaterial = \"white\"\ncorner = [0, 0, 0]\nedge_u = [1, 0, 0]\nedge_v = [-2, 0, 0]\n",
    );
    let e = assert_error(
        &text,
        "[[shape]]\ntype = \"quad\"\nmaterial = \"white\"",
        &["shape 2 (quad)", "degenerate"],
    );
    assert!(e.line > line_of(&text, "material = \"light\""));
}

#[test]
fn no_emitter() {
    let text = scene("").replace("emission = [17.0, 12.0, 4.0]", "diffuse = 0.5");
    assert_error(&text, "[[shape]]", &["emissive"]);
    // An emissive material nobody uses does not count.
    let text = scene("").replace("material = \"light\"", "material = \"white\"");
    assert_error(&text, "[[shape]]", &["emissive"]);
    // No shapes at all.
    let text = scene("");
    let text = &text[..text.find("[[shape]]").unwrap()];
    assert!(load(text).unwrap_err().message.contains("no shapes"));
}

#[test]
fn unknown_shape_type() {
    let text = scene("\n[[shape]]\ntype = \"cube\"\nmaterial = \"white\"\n");
    assert_error(
        &text,
        "type = \"cube\"",
        &["unknown shape type", "cube", "quad, sphere"],
    );
}

#[test]
fn missing_required_keys() {
    let text = scene("\n[[shape]]\ntype = \"sphere\"\nmaterial = \"white\"\ncenter = [0, 1, 0]\n");
    assert_error(
        &text,
        "[[shape]]\ntype = \"sphere\"",
        &["shape 2 (sphere)", "missing", "`radius`"],
    );
    let text = scene("").replace("fov_y = 19.5\n", "");
    assert_error(&text, "[camera]", &["camera", "missing", "`fov_y`"]);
    let text = scene("\n[[shape]]\nmaterial = \"white\"\n");
    assert_error(
        &text,
        "[[shape]]\nmaterial = \"white\"",
        &["shape 2", "missing", "`type`"],
    );
    let text = scene("\n[[shape]]\ntype = \"sphere\"\ncenter = [0, 1, 0]\nradius = 1\n");
    assert_error(
        &text,
        "[[shape]]\ntype = \"sphere\"",
        &["missing", "`material`"],
    );
}

#[test]
fn unknown_keys() {
    let text = material("specular = 0.5\nglosiness = 10");
    assert_error(
        &text,
        "glosiness",
        &["unknown key `glosiness`", "did you mean `glossiness`"],
    );
    let text = scene("").replace("[[shape]]", "[[shapes]]");
    assert_error(
        &text,
        "[[shapes]]",
        &["unknown key `shapes`", "did you mean `shape`"],
    );
    let text = scene("").replace("fov_y", "fov");
    assert_error(&text, "fov =", &["camera", "unknown key `fov`"]);
    let text = scene(&format!("{}corner = [0, 0, 0]\n", sphere("white", "1")));
    assert_error(
        &text,
        "corner = [0, 0, 0]",
        &["shape 2 (sphere)", "unknown key `corner`"],
    );
}

#[test]
fn bad_camera() {
    let base = scene("");
    let text = base.replace("look_at = [0.0, 1.0, 0.0]", "look_at = [0.0, 1.0, 6.8]");
    assert_error(&text, "look_at", &["`position` and `look_at` coincide"]);
    let text = base.replace("up = [0.0, 1.0, 0.0]", "up = [0.0, 0.0, -2.0]");
    assert_error(&text, "up =", &["`up`", "parallel"]);
    let text = base.replace("up = [0.0, 1.0, 0.0]", "up = [0.0, 0.0, 0.0]");
    assert_error(&text, "up =", &["`up`"]);
    for fov in ["0", "180", "-10", "200.5"] {
        let text = base.replace("fov_y = 19.5", &format!("fov_y = {fov}"));
        assert_error(&text, "fov_y", &["`fov_y`", "180"]);
    }
    let text = base.replace("resolution = [64, 64]", "resolution = [64, 0]");
    assert_error(&text, "resolution", &["`resolution` height", "between 1"]);
    let text = base.replace("resolution = [64, 64]", "resolution = [64.0, 64]");
    assert_error(&text, "resolution", &["`resolution` width", "integer"]);
    let text = base.replace("resolution = [64, 64]", "resolution = [20000, 64]");
    assert_error(&text, "resolution", &["`resolution` width", "16384"]);
    let text = base.replace(
        "resolution = [64, 64]",
        "resolution = [64, 99999999999999999999]",
    );
    assert_error(
        &text,
        "resolution",
        &["`resolution` height", "out of range"],
    );
}

#[test]
fn toml_syntax_error_has_a_line() {
    let text = scene("").replace("fov_y = 19.5", "fov_y = = 19.5");
    assert_error(&text, "fov_y", &["TOML syntax error"]);
    let text = scene("").replace("[camera]", "[camera");
    assert_error(&text, "[camera", &["TOML syntax error"]);
    let text = format!("{}\n[camera]\nfov_y = 3\n", scene(""));
    let e = load(&text).unwrap_err();
    assert_eq!(e.line, text.lines().count() - 1, "duplicate table: {e}");
}

#[test]
fn display_format() {
    let text = scene(&sphere("white", "-1"));
    let e = load(&text).unwrap_err();
    let line = line_of(&text, "radius = -1");
    assert_eq!(
        e.to_string(),
        format!("{}:{line}:10: {}", inline_path().display(), e.message)
    );
    assert_eq!(e.column, 10);
}

#[test]
fn unreadable_and_garbage_files() {
    let e = load_scene_file(&fixtures().join("does-not-exist.toml")).unwrap_err();
    assert_eq!(e.line, 0);
    assert!(e.message.contains("cannot open"), "{e}");

    let dir = std::env::temp_dir().join(format!("tempera-scene-loader-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let garbage = dir.join("garbage.toml");
    std::fs::write(&garbage, b"[camera]\nposition = \xff\xfe\x00\x01").unwrap();
    let e = load_scene_file(&garbage).unwrap_err();
    assert_eq!((e.line, e.column), (2, 12), "{e}");
    assert!(e.message.contains("UTF-8"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `count` random mutations of `base` (bytes replaced, removed or inserted)
/// that are still UTF-8.
fn mutations(base: &str, alphabet: &[u8], count: usize) -> Vec<String> {
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    let mut out = Vec::new();
    for _ in 0..count {
        let mut bytes = base.as_bytes().to_vec();
        for _ in 0..1 + next() % 4 {
            let at = (next() as usize) % bytes.len();
            match next() % 3 {
                0 => bytes[at] = alphabet[(next() as usize) % alphabet.len()],
                1 => {
                    bytes.remove(at);
                }
                _ => bytes.insert(at, alphabet[(next() as usize) % alphabet.len()]),
            }
        }
        if let Ok(text) = String::from_utf8(bytes) {
            out.push(text);
        }
    }
    out
}

const MUTATIONS: usize = 2000;

/// Mutated scenes never panic.
#[test]
fn mutated_scenes_never_panic() {
    let base = std::fs::read_to_string(repo().join("scenes/paper.toml")).unwrap();
    for text in mutations(&base, b"[]{}=.,\"'#\n 0-+eE.5xinfa_zu\xc3\xa9", MUTATIONS) {
        let _ = load(&text);
    }
    for text in [
        "",
        "\0",
        "[[shape]]",
        "shape = 3",
        "camera = []",
        "materials = 1",
    ] {
        assert!(load(text).is_err());
    }
}

/// Mutated OBJ files never panic.
#[test]
fn mutated_obj_never_panics() {
    let base = std::fs::read_to_string(fixtures().join("quad.obj")).unwrap();
    for text in mutations(&base, b"vf/ -0123456789.e#\n\tnix", MUTATIONS) {
        let _ = tempera::scene::obj::parse_obj(&text, 1000);
    }
}

#[test]
fn byte_order_marks_are_accepted() {
    assert!(load(&format!("\u{feff}{}", scene(""))).is_ok());
    let obj = tempera::scene::obj::parse_obj("\u{feff}v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", 10);
    assert_eq!(obj.unwrap().triangles.len(), 1);
}

/// The complete example of docs/scene-format.md loads (with a fixture OBJ in
/// place of its bunny).
#[test]
fn documented_example_loads() {
    let doc = std::fs::read_to_string(repo().join("docs/scene-format.md")).unwrap();
    let start = doc.find("```toml\n").expect("a toml block") + "```toml\n".len();
    let end = start + doc[start..].find("```").unwrap();
    let text = doc[start..end].replace("models/bunny.obj", "quad.obj");
    let s = load(&text).unwrap();
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    assert_eq!(s.spheres.len(), 1);
    assert_eq!(s.triangles.len(), 2 + 2 + 1 + 2 + 2);
    assert_eq!(s.max_glossiness(), Some(200.0));
}
