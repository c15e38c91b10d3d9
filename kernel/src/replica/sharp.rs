//! Sharp vertices: where a path's glossy lobe outweighs its diffuse one.
//!
//! At such a vertex a level whose glossiness is s times the level below's
//! evaluates the path about s² times lower or higher (Beckmann's peak is
//! n²/π), so the swap ratio (4) of two paths with m sharp vertices between
//! them falls like s^(2m): the swap statistics count the attempts between
//! levels 0 and 1 by the two paths' sharp vertices, to show where the ladder
//! couples the levels and where it does not (docs/method.md §17).

use crate::material::Relaxation;
use crate::math::luminance;
use crate::path::{Path, segment};
use crate::scene::{SceneQuery, ray_origin};
use core::f32::consts::FRAC_1_PI;

/// Classes of a path's sharp-vertex count in the swap statistics: 0, 1, 2,
/// and 3 or more.
pub const SHARP_CLASSES: usize = 4;

/// How many of the path's reflecting vertices are sharp at `relaxation`:
/// the glossy lobe's value between the vertex's neighbours exceeds the
/// diffuse lobe's (in luminance). At most `SHARP_CLASSES - 1`; 0 for a path
/// whose geometry is degenerate (it has no target there either). The
/// directions are those of `measurement_contribution` (kernel/src/path.rs),
/// from the offset ray origins, so that a near-mirror vertex is judged on
/// the geometry its value was computed with.
pub fn sharp_vertices<S: SceneQuery + ?Sized, const N: usize>(
    scene: &S,
    path: &Path<N>,
    relaxation: Relaxation,
) -> usize {
    let eps = scene.ray_epsilon();
    let vertices = &path.vertices;
    let mut previous = scene.camera().position;
    let mut sharp = 0;
    for (v, next) in vertices.iter().zip(vertices.iter().skip(1)) {
        let Some(origin) = ray_origin(v.position, v.normal, next.position, eps) else {
            return 0;
        };
        let (Some((wo, _)), Some((wi, _))) = (
            segment(v.position, previous),
            segment(origin, next.position),
        ) else {
            return 0;
        };
        let m = &v.material;
        if m.has_glossy_lobe() {
            let diffuse = m.diffuse * FRAC_1_PI;
            let glossy = m.eval(v.normal, wo, wi, relaxation) - diffuse;
            if luminance(glossy) > luminance(diffuse) {
                sharp += 1;
            }
        }
        previous = origin;
    }
    sharp.min(SHARP_CLASSES - 1)
}

#[cfg(test)]
mod tests;
