//! How loading and the BVH build scale with mesh size (`tempera scaling`):
//! generated OBJ meshes of a displaced sphere in the Cornell box, each
//! measured in a process of its own so that its peak memory is its own.

use crate::accel::BvhScene;
use crate::scene::load::{BUILTIN_SCENES, load_scene_file};
use crate::{Error, Result};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// One mesh size, measured.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Measurement {
    pub triangles: usize,
    /// Reading the scene and its OBJ file into a [`crate::scene::SceneDescription`].
    pub load_seconds: f64,
    pub build_seconds: f64,
    /// The process's peak resident memory (`VmHWM`), bytes.
    pub peak_bytes: u64,
}

/// Faces of the cube that is inflated into the sphere.
const FACES: usize = 6;

/// Grid cells along a cube face's side for about `triangles` triangles
/// (two per cell, six faces).
pub fn cells_for(triangles: usize) -> usize {
    ((triangles as f64 / (2 * FACES) as f64).sqrt().round() as usize).max(1)
}

/// Triangles of the mesh [`write_mesh`] writes for `cells`.
pub fn triangles_of(cells: usize) -> usize {
    2 * FACES * cells * cells
}

/// The displaced unit sphere's point for cube point `c` (|c|∞ = 1): the
/// cube pushed out to the sphere, then bumped along the radius, so that the
/// mesh has detail at every scale instead of the flat regions a plain
/// sphere tessellation gives.
fn surface_point(c: [f64; 3]) -> [f64; 3] {
    let length = (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt();
    let n = c.map(|x| x / length);
    let bump = 1.0 + 0.08 * (7.0 * n[0]).sin() * (9.0 * n[1]).sin() * (5.0 * n[2] + 1.0).cos();
    n.map(|x| x * bump)
}

/// Writes the OBJ mesh of `cells` × `cells` quads (two triangles each) per
/// cube face, streamed so that even 4·10⁶ triangles cost no memory here;
/// faces wind counter-clockwise seen from outside.
pub fn write_mesh(path: &Path, cells: usize) -> Result<()> {
    let io = |error| Error::Io {
        option: None,
        path: path.to_path_buf(),
        error,
    };
    let mut w = BufWriter::with_capacity(1 << 20, std::fs::File::create(path).map_err(io)?);
    let side = cells + 1;
    // Each face: a fixed axis at ±1 and two running axes (u, v) such that
    // u × v points outward.
    let faces: [(usize, f64, usize, usize); FACES] = [
        (0, 1.0, 1, 2),
        (0, -1.0, 2, 1),
        (1, 1.0, 2, 0),
        (1, -1.0, 0, 2),
        (2, 1.0, 0, 1),
        (2, -1.0, 1, 0),
    ];
    for &(axis, sign, u, v) in &faces {
        for j in 0..side {
            for i in 0..side {
                let mut c = [0.0; 3];
                c[axis] = sign;
                c[u] = 2.0 * i as f64 / cells as f64 - 1.0;
                c[v] = 2.0 * j as f64 / cells as f64 - 1.0;
                let p = surface_point(c);
                writeln!(w, "v {:.6} {:.6} {:.6}", p[0], p[1], p[2]).map_err(io)?;
            }
        }
    }
    for face in 0..FACES {
        let base = face * side * side + 1;
        for j in 0..cells {
            for i in 0..cells {
                let a = base + j * side + i;
                let (b, c, d) = (a + 1, a + side + 1, a + side);
                writeln!(w, "f {a} {b} {c}\nf {a} {c} {d}").map_err(io)?;
            }
        }
    }
    w.flush().map_err(io)
}

/// Writes `mesh-N.obj` and `scene-N.toml` (the built-in Cornell box with
/// the mesh standing in it) into `dir`, returning the scene's path and the
/// triangle count.
pub fn write_scene(dir: &Path, triangles: usize) -> Result<(PathBuf, usize)> {
    let cells = cells_for(triangles);
    let count = triangles_of(cells);
    let obj = format!("mesh-{count}.obj");
    write_mesh(&dir.join(&obj), cells)?;
    let (_, cornell) = BUILTIN_SCENES
        .iter()
        .find(|(name, _)| *name == "cornell")
        .expect("the Cornell box is built in");
    let text = format!(
        "{cornell}\n[[shape]] # {count} triangles\ntype = \"mesh\"\nmaterial = \"white\"\n\
         file = \"{obj}\"\nscale = 0.55\ntranslate = [0.0, 0.75, 0.0]\n"
    );
    let path = dir.join(format!("scene-{count}.toml"));
    std::fs::write(&path, text).map_err(|error| Error::Io {
        option: None,
        path: path.clone(),
        error,
    })?;
    Ok((path, count))
}

/// Loads `scene` and builds its BVH, timing both; the peak memory is this
/// process's so far, so call it in a fresh process.
pub fn measure(scene: &Path) -> Result<(Measurement, BvhScene)> {
    let start = Instant::now();
    let desc = load_scene_file(scene)?;
    let load_seconds = start.elapsed().as_secs_f64();
    let start = Instant::now();
    let bvh = BvhScene::build(&desc);
    let build_seconds = start.elapsed().as_secs_f64();
    let triangles = desc.triangles.len();
    drop(desc);
    let measurement = Measurement {
        triangles,
        load_seconds,
        build_seconds,
        peak_bytes: peak_memory().unwrap_or(0),
    };
    Ok((measurement, bvh))
}

/// `VmHWM` of this process, from /proc/self/status (Linux), in bytes.
pub fn peak_memory() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::obj::parse_obj;

    #[test]
    fn the_mesh_is_closed_outward_and_the_size_asked_for() {
        let dir = std::env::temp_dir().join(format!("tempera-scaling-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let (scene, count) = write_scene(&dir, 10_000).unwrap();
        assert!((count as f64 / 10_000.0 - 1.0).abs() < 0.05, "{count}");
        let obj = std::fs::read_to_string(dir.join(format!("mesh-{count}.obj"))).unwrap();
        let mesh = parse_obj(&obj, usize::MAX).unwrap();
        assert_eq!(mesh.triangles.len(), count);
        // Outward winding: the signed volume (divergence theorem) is that
        // of a sphere of radius about 1, positive.
        let volume: f64 = mesh
            .triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.indices.map(|i| mesh.positions[i as usize].as_dvec3());
                a.dot(b.cross(c)) / 6.0
            })
            .sum();
        assert!(
            (volume / (4.0 / 3.0 * std::f64::consts::PI) - 1.0).abs() < 0.1,
            "{volume}"
        );
        let (m, bvh) = measure(&scene).unwrap();
        assert_eq!(m.triangles, count + 12);
        assert_eq!(bvh.primitive_count(), count + 12);
        assert!(m.peak_bytes > 0);
        std::fs::remove_dir_all(&dir).ok();
    }
}
