//! A scene as plain data: what the loader produces and the BVH consumes.
//!
//! Quads and OBJ meshes are already triangles here; spheres stay analytic.
//! Material indices are positions in `materials`.

pub mod load;
pub mod obj;

use glam::Vec3;
use tempera_kernel::{Camera, Material};

#[derive(Clone, Debug, PartialEq)]
pub struct NamedMaterial {
    pub name: String,
    pub material: Material,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sphere {
    pub center: Vec3,
    pub radius: f32,
    pub material: u32,
}

/// A flat triangle; its front face is the side of `(v1 − v0) × (v2 − v0)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Triangle {
    pub vertices: [Vec3; 3],
    pub material: u32,
}

#[derive(Clone, Debug, PartialEq)]
pub struct SceneDescription {
    pub camera: Camera,
    pub materials: Vec<NamedMaterial>,
    pub spheres: Vec<Sphere>,
    pub triangles: Vec<Triangle>,
    /// Non-fatal findings (e.g. degenerate triangles skipped), each naming
    /// its file and line. The command line prints them.
    pub warnings: Vec<String>,
}

impl SceneDescription {
    /// A digest of everything that decides the image: camera, materials,
    /// spheres and triangles (OBJ meshes included, as loaded), not the
    /// warnings. A reference stores it to refuse being extended with an
    /// edited scene. FNV-1a over the `Debug` text, which prints every float
    /// exactly (shortest round-trip form), streamed so a big mesh costs no
    /// copy.
    pub fn content_hash(&self) -> u64 {
        struct Fnv(u64);
        impl std::fmt::Write for Fnv {
            fn write_str(&mut self, s: &str) -> std::fmt::Result {
                for b in s.bytes() {
                    self.0 ^= b as u64;
                    self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
                }
                Ok(())
            }
        }
        let mut h = Fnv(0xcbf2_9ce4_8422_2325);
        let _ = std::fmt::write(
            &mut h,
            format_args!(
                "{:?}{:?}{:?}{:?}",
                self.camera, self.materials, self.spheres, self.triangles
            ),
        );
        h.0
    }

    /// The largest Beckmann glossiness over materials that have a glossy
    /// lobe and are used by some shape (n_M of docs/method.md §4), or `None` for a
    /// scene without glossy surfaces.
    pub fn max_glossiness(&self) -> Option<f32> {
        let used = |i: usize| {
            self.spheres.iter().any(|s| s.material as usize == i)
                || self.triangles.iter().any(|t| t.material as usize == i)
        };
        self.materials
            .iter()
            .enumerate()
            .filter(|(i, m)| m.material.has_glossy_lobe() && used(*i))
            .map(|(_, m)| m.material.glossiness)
            .fold(None, |acc: Option<f32>, n| {
                Some(acc.map_or(n, |a| a.max(n)))
            })
    }
}
