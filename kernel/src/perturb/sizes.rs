//! How far a chain perturbation turns the traced direction at each vertex
//! (docs/method.md §6 proposal 2 and §8).
//!
//! The paper gives every vertex of a level the level's one angle, the
//! width of its sharpest glossy lobe. That angle is right at a glossy
//! vertex of the real scene and far too small (about 10⁻³ rad on `paper`)
//! at diffuse vertices and at the camera, where the chain then crawls; at a
//! relaxed level it is far too large at the diffuse vertices, where most
//! moves then fail. [`PerturbationSizes::PerVertex`] instead sizes each
//! move by the vertex it starts from: a mixture over the vertex's lobes at
//! the level (the glossy lobe's width, a diffuse range), the camera's in
//! pixels, each with Veach's log-uniform radius, which spends equal effort
//! on every scale between its smallest and largest angle.
//!
//! Every density here is radially symmetric about the unperturbed
//! direction, so it is a function of the angle α alone. The angle of a move
//! and of its reverse is the same (rotations keep angles), but the vertex
//! that sets the sizes is the new path's on the way there and the old
//! path's on the way back: where the two vertices differ in material, T
//! gains the ratio of the two densities at α ([`Radial::density`]).

use crate::camera::Camera;
use crate::material::{Material, Relaxation};
use crate::math::Frame;
use crate::sampler::Sampler;
use core::f32::consts::PI;
use glam::Vec3;

/// Ranges of [`PerturbationSizes::PerVertex`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LobeSizes {
    /// A glossy lobe's angles run from its width 2√(ln 2)/n_k (docs/method.md
    /// §4, at the level's glossiness n_k) down to the width divided by this.
    pub glossy_range: f32,
    /// Smallest angle at a diffuse lobe, radians.
    pub diffuse_min: f32,
    /// Largest angle at a diffuse lobe, radians.
    pub diffuse_max: f32,
    /// Smallest angle at the camera, in pixels (the pixel's angle at the
    /// image centre).
    pub camera_min_pixels: f32,
    /// Largest angle at the camera, as a fraction of the vertical field of
    /// view.
    pub camera_max_fraction: f32,
}

impl LobeSizes {
    /// Veach's ranges (Veach 1997 §11.4: lens perturbations from 0.1 pixel
    /// to a tenth of the image, caustic ones over three decades): a glossy
    /// lobe over two decades below its width, a diffuse lobe from 10⁻³ to
    /// 0.25 rad, the camera from 0.1 pixel to a tenth of the field of view.
    pub const DEFAULT: LobeSizes = LobeSizes {
        glossy_range: 100.0,
        diffuse_min: 1e-3,
        diffuse_max: 0.25,
        camera_min_pixels: 0.1,
        camera_max_fraction: 0.1,
    };
}

impl Default for LobeSizes {
    fn default() -> Self {
        LobeSizes::DEFAULT
    }
}

/// Which rule sizes a chain perturbation's moves.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PerturbationSizes {
    /// The paper's: the level's largest angle at every vertex, drawn as
    /// θ = θ_max √u (close to uniform on the cap).
    LevelAngle {
        /// Largest angle, radians.
        max_angle: f32,
    },
    /// From each vertex's own lobes at the level, log-uniform radii.
    PerVertex(LobeSizes),
}

/// Angles log-uniform on [min, max]: θ = max · (min/max)^u.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Band {
    min: f32,
    max: f32,
}

impl Band {
    /// The band [min, max], made valid: max in (0, π], min in (0, max)
    /// (a band of one angle would have no density).
    fn new(min: f32, max: f32) -> Band {
        // 10⁻⁶ rad keeps α·sin α (the density's denominator) far above
        // f32's and f64's smallest values.
        let max = if max.is_finite() && max > 2e-6 {
            max.min(PI)
        } else {
            2e-6
        };
        let min = if min.is_finite() && min >= 1e-6 && min < max {
            min
        } else {
            max * 0.5
        };
        Band { min, max }
    }

    fn sample(self, u: f32) -> f32 {
        self.max * libm::expf(u * libm::logf(self.min / self.max))
    }

    /// Density with respect to solid angle at angle α: 1/(θ ln(max/min)) on
    /// the angle, spread over the circle of circumference 2π sin θ.
    fn density(self, alpha: f32) -> f64 {
        if !(alpha >= self.min && alpha <= self.max) {
            return 0.0;
        }
        let a = alpha as f64;
        let log_range = libm::log(self.max as f64 / self.min as f64);
        1.0 / (2.0 * core::f64::consts::PI * libm::sin(a) * a * log_range)
    }
}

/// The radial density of the move at one vertex.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Radial {
    /// θ = θ_max √u ([`PerturbationSizes::LevelAngle`]).
    Cap(f32),
    /// Band `first` with probability `first_weight`, else `second`.
    Mixture {
        /// Probability of the first band.
        first_weight: f32,
        /// The glossy lobe's band (or the only band).
        first: Band,
        /// The diffuse lobe's band.
        second: Band,
    },
}

impl PerturbationSizes {
    /// The density of the move that turns the outgoing direction at vertex
    /// `vertex` of the path being built (None: the camera), at
    /// `relaxation`.
    pub fn at(&self, camera: &Camera, vertex: Option<&Material>, relaxation: Relaxation) -> Radial {
        match *self {
            PerturbationSizes::LevelAngle { max_angle } => Radial::Cap(max_angle),
            PerturbationSizes::PerVertex(sizes) => match vertex {
                None => {
                    let pixel = 2.0 * camera.tan_half_fov_y() / camera.height() as f32;
                    let fov = 2.0 * libm::atanf(camera.tan_half_fov_y());
                    let band = Band::new(
                        sizes.camera_min_pixels * pixel,
                        sizes.camera_max_fraction * fov,
                    );
                    Radial::Mixture {
                        first_weight: 1.0,
                        first: band,
                        second: band,
                    }
                }
                Some(m) => {
                    let diffuse = Band::new(sizes.diffuse_min, sizes.diffuse_max);
                    if !m.has_glossy_lobe() {
                        return Radial::Mixture {
                            first_weight: 0.0,
                            first: diffuse,
                            second: diffuse,
                        };
                    }
                    let width = crate::mlt::max_angle_for_glossiness(Some(
                        relaxation.glossiness(m.glossiness),
                    ));
                    Radial::Mixture {
                        first_weight: m.glossy_lobe_probability(),
                        first: Band::new(width / sizes.glossy_range, width),
                        second: diffuse,
                    }
                }
            },
        }
    }
}

impl Radial {
    /// Turns unit `dir` by an angle drawn from this density about a uniform
    /// azimuth; returns the new direction and the angle drawn. Draws two
    /// numbers for [`Radial::Cap`] (as the paper's rule always has), three
    /// for a mixture.
    pub fn sample<R: Sampler>(&self, dir: Vec3, sampler: &mut R) -> (Vec3, f32) {
        match *self {
            Radial::Cap(max_angle) => {
                let theta = max_angle * libm::sqrtf(sampler.next_f32());
                (turn(dir, theta, 2.0 * PI * sampler.next_f32()), theta)
            }
            Radial::Mixture {
                first_weight,
                first,
                second,
            } => {
                let band = if sampler.next_f32() < first_weight {
                    first
                } else {
                    second
                };
                let theta = band.sample(sampler.next_f32());
                (turn(dir, theta, 2.0 * PI * sampler.next_f32()), theta)
            }
        }
    }

    /// How far α lies from the nearest angle where the density jumps (a
    /// band's ends, the cap's rim): within f32's error of one, a recomputed
    /// angle may fall on the other side.
    pub fn distance_to_edge(&self, alpha: f32) -> f32 {
        match *self {
            Radial::Cap(max_angle) => (alpha - max_angle).abs(),
            Radial::Mixture { first, second, .. } => [first.min, first.max, second.min, second.max]
                .iter()
                .map(|edge| (alpha - edge).abs())
                .fold(f32::INFINITY, f32::min),
        }
    }

    /// Density with respect to solid angle of a direction at angle α from
    /// the unperturbed one.
    pub fn density(&self, alpha: f32) -> f64 {
        match *self {
            Radial::Cap(max_angle) => super::direction_density(alpha, max_angle) as f64,
            Radial::Mixture {
                first_weight,
                first,
                second,
            } => {
                let w = first_weight as f64;
                let mut d = 0.0;
                if w > 0.0 {
                    d += w * first.density(alpha);
                }
                if w < 1.0 {
                    d += (1.0 - w) * second.density(alpha);
                }
                d
            }
        }
    }
}

/// `dir` turned by θ at azimuth φ.
pub(super) fn turn(dir: Vec3, theta: f32, phi: f32) -> Vec3 {
    let frame = Frame::from_normal(dir);
    let (st, ct) = (libm::sinf(theta), libm::cosf(theta));
    frame
        .to_world(Vec3::new(st * libm::cosf(phi), st * libm::sinf(phi), ct))
        .normalize_or(dir)
}
