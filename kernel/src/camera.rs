//! Pinhole camera, both ways: the ray through a film position (path tracing)
//! and the film position and importance W_e of a direction (the Metropolis
//! methods splat by direction).
//!
//! Film coordinates are raster units: x ∈ [0, width) to the right, y ∈ [0,
//! height) downward, pixel (i, j) covering [i, i+1) × [j, j+1).
//!
//! Importance is normalized over the whole film: W_e(ω) = 1 / (A cos⁴θ), with
//! A the film's area on the plane at unit distance and θ the angle to the
//! viewing axis, so that ∫ W_e cos θ dω = 1. A pixel's value is then
//! N_pixels · ∫ 1_pixel W_e L cos θ dω, which is exactly the mean radiance
//! over the pixel's film area, what a path tracer sampling the film uniformly
//! estimates (docs/method.md §3).

use crate::error::Error;
use crate::math::{Ray, try_normalize};
use glam::{Vec2, Vec3};

/// A pinhole camera: where the film is and how directions map to raster positions (and back).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// The pinhole's position.
    pub position: Vec3,
    forward: Vec3,
    right: Vec3,
    up: Vec3,
    /// tan(fov_y / 2): half the film height at unit distance.
    tan_half_fov_y: f32,
    width: u32,
    height: u32,
}

impl Camera {
    /// A camera at `position` looking at `target`, `up` roughly upward,
    /// vertical field of view `fov_y_degrees`, `width × height` pixels.
    pub fn look_at(
        position: Vec3,
        target: Vec3,
        up: Vec3,
        fov_y_degrees: f32,
        width: u32,
        height: u32,
    ) -> Result<Camera, Error> {
        let forward = try_normalize(target - position).ok_or(Error::CameraDirection)?;
        if !crate::math::is_finite3(position) {
            return Err(Error::CameraDirection);
        }
        let side = forward.cross(up);
        if !(side.length() > 1e-6 * up.length()) {
            return Err(Error::CameraUpParallelToView);
        }
        let right = side.normalize();
        let up = right.cross(forward);
        if !(fov_y_degrees > 0.0 && fov_y_degrees < 180.0) {
            return Err(Error::CameraFieldOfView);
        }
        if width == 0 || height == 0 {
            return Err(Error::CameraResolution);
        }
        let tan_half_fov_y = libm::tanf(fov_y_degrees.to_radians() * 0.5);
        Ok(Camera {
            position,
            forward,
            right,
            up,
            tan_half_fov_y,
            width,
            height,
        })
    }

    /// The same camera with another resolution (the aspect follows it).
    pub fn with_resolution(mut self, width: u32, height: u32) -> Result<Camera, Error> {
        if width == 0 || height == 0 {
            return Err(Error::CameraResolution);
        }
        self.width = width;
        self.height = height;
        Ok(self)
    }

    /// Image width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Image height in pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// width · height.
    pub fn pixel_count(&self) -> u32 {
        self.width * self.height
    }

    /// Unit viewing direction.
    pub fn forward(&self) -> Vec3 {
        self.forward
    }

    /// tan(fov_y / 2): half the film height at unit distance.
    pub fn tan_half_fov_y(&self) -> f32 {
        self.tan_half_fov_y
    }

    fn tan_half_fov_x(&self) -> f32 {
        self.tan_half_fov_y * self.width as f32 / self.height as f32
    }

    /// Area of the film on the plane at unit distance.
    pub fn film_area(&self) -> f32 {
        4.0 * self.tan_half_fov_y * self.tan_half_fov_x()
    }

    /// The primary ray through raster position `film`.
    pub fn ray(&self, film: Vec2) -> Ray {
        let sx = (2.0 * film.x / self.width as f32 - 1.0) * self.tan_half_fov_x();
        let sy = (1.0 - 2.0 * film.y / self.height as f32) * self.tan_half_fov_y;
        let d = self.forward + self.right * sx + self.up * sy;
        Ray::new(self.position, d.normalize_or(self.forward))
    }

    /// Raster position where direction `dir` (unit, from the camera) meets
    /// the film, or `None` when it falls outside the image or points away.
    pub fn film_position(&self, dir: Vec3) -> Option<Vec2> {
        let cos = dir.dot(self.forward);
        if !(cos > 0.0) {
            return None;
        }
        let sx = dir.dot(self.right) / cos;
        let sy = dir.dot(self.up) / cos;
        let fx = (sx / self.tan_half_fov_x() + 1.0) * 0.5 * self.width as f32;
        let fy = (1.0 - sy / self.tan_half_fov_y) * 0.5 * self.height as f32;
        let inside = fx >= 0.0 && fx < self.width as f32 && fy >= 0.0 && fy < self.height as f32;
        inside.then_some(Vec2::new(fx, fy))
    }

    /// W_e(ω) = 1 / (A cos⁴θ) for a direction inside the image, 0 outside
    /// (see the module docs for the normalization).
    pub fn importance(&self, dir: Vec3) -> f32 {
        if self.film_position(dir).is_none() {
            return 0.0;
        }
        let cos = dir.dot(self.forward);
        let c2 = cos * cos;
        1.0 / (self.film_area() * c2 * c2)
    }

    /// Density of the primary-ray direction with respect to solid angle when
    /// the film is sampled uniformly: 1 / (A cos³θ). Equals W_e · cos θ.
    pub fn direction_pdf(&self, dir: Vec3) -> f32 {
        self.importance(dir) * dir.dot(self.forward)
    }

    /// The pixel containing a raster position (clamped into the image).
    pub fn pixel_index(&self, film: Vec2) -> u32 {
        let x = (film.x as u32).min(self.width - 1);
        let y = (film.y as u32).min(self.height - 1);
        y * self.width + x
    }
}

#[cfg(test)]
mod tests;
