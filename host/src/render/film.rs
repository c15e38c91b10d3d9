//! The films: per-pixel accumulation in f64, one film per render thread,
//! merged in a fixed order so that a render is bit-for-bit reproducible for
//! a given seed and thread count.
//!
//! Pixels use a box filter: a sample counts toward the pixel its film
//! position falls in. A pixel of the path tracer's [`Film`] is the mean of
//! its samples; one of the Metropolis methods' [`SplatFilm`] is the sum of
//! its splats, which the normalization scales into an image.

use crate::image::Image;
use crate::image::compare::REL_MSE_EPSILON;
use glam::{Vec2, Vec3};
use tempera_kernel::Splat;

/// The path tracer's film: each pixel's sample sum, sum of squares and count.
#[derive(Clone, Debug, PartialEq)]
pub struct Film {
    width: u32,
    height: u32,
    /// Sum of the RGB samples of each pixel.
    sum: Vec<[f64; 3]>,
    /// Sum of squared sample values, per pixel and channel,
    /// for the per-pixel variance of the mean (references, tests).
    sum_sq: Vec<[f64; 3]>,
    count: Vec<u64>,
}

impl Film {
    pub fn new(width: u32, height: u32) -> Film {
        let n = width as usize * height as usize;
        Film {
            width,
            height,
            sum: vec![[0.0; 3]; n],
            sum_sq: vec![[0.0; 3]; n],
            count: vec![0; n],
        }
    }

    pub fn width(&self) -> u32 {
        self.width
    }

    pub fn height(&self) -> u32 {
        self.height
    }

    /// Adds one sample of pixel `index` (row-major).
    pub fn add_sample(&mut self, index: u32, value: Vec3) {
        let i = index as usize;
        let v = [value.x as f64, value.y as f64, value.z as f64];
        for (c, v) in v.iter().enumerate() {
            self.sum[i][c] += v;
            self.sum_sq[i][c] += v * v;
        }
        self.count[i] += 1;
    }

    /// Adds `other` into `self`. Merging in a fixed order keeps the f64 sums,
    /// and so the image, reproducible.
    pub fn merge(&mut self, other: &Film) {
        assert_eq!((self.width, self.height), (other.width, other.height));
        for i in 0..self.sum.len() {
            for c in 0..3 {
                self.sum[i][c] += other.sum[i][c];
                self.sum_sq[i][c] += other.sum_sq[i][c];
            }
            self.count[i] += other.count[i];
        }
    }

    /// Total number of samples over all pixels.
    pub fn total_samples(&self) -> u64 {
        self.count.iter().sum()
    }

    /// The fewest samples any pixel has.
    pub fn min_samples(&self) -> u64 {
        self.count.iter().copied().min().unwrap_or(0)
    }

    /// Per-pixel means. A pixel without samples is black: after an
    /// interrupted render the caller reports how many there are.
    pub fn resolve(&self) -> Image {
        let mut image = Image::new(self.width, self.height);
        for (i, px) in image.pixels.iter_mut().enumerate() {
            let n = self.count[i];
            if n > 0 {
                *px = self.sum[i].map(|s| (s / n as f64) as f32);
            }
        }
        image
    }

    /// Estimated relMSE of this film's image against the exact one:
    /// the mean over pixels and channels of Var(mean) / (mean² + ε), the
    /// same normalization as [`crate::image::compare`]. What a reference
    /// reports of its own convergence.
    pub fn estimated_rel_mse(&self) -> f64 {
        let mean = self.resolve();
        let var = self.variance_of_mean();
        let mut sum = 0.0;
        for (m, v) in mean.pixels.iter().zip(&var.pixels) {
            for c in 0..3 {
                sum += v[c] as f64 / ((m[c] as f64).powi(2) + REL_MSE_EPSILON);
            }
        }
        sum / (3 * mean.pixels.len().max(1)) as f64
    }

    const MAGIC: &'static [u8; 8] = b"TMPFILM1";

    /// The film's full state (sums, squares, counts), for resuming a
    /// reference: little-endian, a header then per-pixel records.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(16 + self.count.len() * 56);
        out.extend_from_slice(Self::MAGIC);
        out.extend_from_slice(&self.width.to_le_bytes());
        out.extend_from_slice(&self.height.to_le_bytes());
        for i in 0..self.count.len() {
            for v in self.sum[i].iter().chain(&self.sum_sq[i]) {
                out.extend_from_slice(&v.to_le_bytes());
            }
            out.extend_from_slice(&self.count[i].to_le_bytes());
        }
        out
    }

    /// Reads [`Film::to_bytes`] back; `None` if the bytes are not such a film.
    pub fn from_bytes(bytes: &[u8]) -> Option<Film> {
        let header = bytes.get(..16)?;
        if &header[..8] != Self::MAGIC {
            return None;
        }
        let width = u32::from_le_bytes(header[8..12].try_into().ok()?);
        let height = u32::from_le_bytes(header[12..16].try_into().ok()?);
        let n = width as usize * height as usize;
        if width == 0 || height == 0 || bytes.len() != 16 + n * 56 {
            return None;
        }
        let mut film = Film::new(width, height);
        for (i, rec) in bytes[16..].chunks_exact(56).enumerate() {
            let f =
                |k: usize| f64::from_le_bytes(rec[k * 8..k * 8 + 8].try_into().expect("8 bytes"));
            film.sum[i] = [f(0), f(1), f(2)];
            film.sum_sq[i] = [f(3), f(4), f(5)];
            film.count[i] = u64::from_le_bytes(rec[48..56].try_into().expect("8 bytes"));
        }
        Some(film)
    }

    /// Per-pixel variance of the mean (sample variance / n), per channel.
    /// Zero where a pixel has fewer than two samples.
    pub fn variance_of_mean(&self) -> Image {
        let mut image = Image::new(self.width, self.height);
        for (i, px) in image.pixels.iter_mut().enumerate() {
            let n = self.count[i] as f64;
            if n >= 2.0 {
                for (c, v) in px.iter_mut().enumerate() {
                    let mean = self.sum[i][c] / n;
                    let var = (self.sum_sq[i][c] / n - mean * mean).max(0.0) * n / (n - 1.0);
                    *v = (var / n) as f32;
                }
            }
        }
        image
    }
}

/// A per-thread accumulation buffer of splats (f64, box filter): the
/// chains' splats, and the independent samples' of the combined estimator
/// (kernel/src/combined.rs), which are resolved without b.
#[derive(Clone, Debug, PartialEq)]
pub struct SplatFilm {
    width: u32,
    height: u32,
    sum: Vec<[f64; 3]>,
    /// Empty until the first independent sample: estimators without them
    /// pay no memory for it.
    independent: Vec<[f64; 3]>,
}

impl SplatFilm {
    pub fn new(width: u32, height: u32) -> SplatFilm {
        SplatFilm {
            width,
            height,
            sum: vec![[0.0; 3]; width as usize * height as usize],
            independent: Vec::new(),
        }
    }

    pub fn width(&self) -> u32 {
        self.width
    }

    pub fn height(&self) -> u32 {
        self.height
    }

    /// Each pixel's RGB sums, row-major: a shard's part stores them.
    pub fn sums(&self) -> &[[f64; 3]] {
        &self.sum
    }

    /// Each pixel's sums of independent samples, row-major; empty when
    /// none was splatted.
    pub fn independent_sums(&self) -> &[[f64; 3]] {
        &self.independent
    }

    /// A film holding `sums` and `independent` sums (row-major; the
    /// latter may be empty), or `None` if they are not `width × height`
    /// pixels.
    pub fn from_sums(
        width: u32,
        height: u32,
        sums: Vec<[f64; 3]>,
        independent: Vec<[f64; 3]>,
    ) -> Option<SplatFilm> {
        let pixels = width as usize * height as usize;
        (width > 0
            && height > 0
            && sums.len() == pixels
            && (independent.is_empty() || independent.len() == pixels))
            .then_some(SplatFilm {
                width,
                height,
                sum: sums,
                independent,
            })
    }

    pub fn merge(&mut self, other: &SplatFilm) {
        add_sums(&mut self.sum, &other.sum);
        if !other.independent.is_empty() {
            if self.independent.is_empty() {
                self.independent = vec![[0.0; 3]; self.sum.len()];
            }
            add_sums(&mut self.independent, &other.independent);
        }
    }

    /// The image: each pixel's splats times `scale` (= N_pixels · b / M)
    /// plus its independent samples' times `independent_scale` (=
    /// N_pixels / M).
    pub fn resolve(&self, scale: f64, independent_scale: f64) -> Image {
        let mut image = Image::new(self.width, self.height);
        for (i, (p, s)) in image.pixels.iter_mut().zip(&self.sum).enumerate() {
            *p = match self.independent.get(i) {
                Some(d) => [0, 1, 2].map(|c| (s[c] * scale + d[c] * independent_scale) as f32),
                None => s.map(|v| (v * scale) as f32),
            };
        }
        image
    }

    /// The pixel a splat at `film` falls in. Film positions come from
    /// Camera::film_position, inside the image; clamped anyway so a
    /// rounding at the border cannot index outside.
    fn pixel(&self, film: Vec2) -> usize {
        let x = (film.x.max(0.0) as u32).min(self.width - 1);
        let y = (film.y.max(0.0) as u32).min(self.height - 1);
        (y * self.width + x) as usize
    }
}

fn add_sums(to: &mut [[f64; 3]], from: &[[f64; 3]]) {
    for (a, b) in to.iter_mut().zip(from) {
        for c in 0..3 {
            a[c] += b[c];
        }
    }
}

fn add_value(to: &mut [f64; 3], value: Vec3) {
    to[0] += value.x as f64;
    to[1] += value.y as f64;
    to[2] += value.z as f64;
}

impl Splat for SplatFilm {
    fn splat(&mut self, film: Vec2, value: Vec3) {
        let i = self.pixel(film);
        add_value(&mut self.sum[i], value);
    }

    fn splat_independent(&mut self, film: Vec2, value: Vec3) {
        if self.independent.is_empty() {
            self.independent = vec![[0.0; 3]; self.sum.len()];
        }
        let i = self.pixel(film);
        add_value(&mut self.independent[i], value);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn film_bytes_round_trip_and_reject_garbage() {
        let mut film = Film::new(3, 2);
        film.add_sample(1, Vec3::new(1.0, 2.0, 3.0));
        film.add_sample(1, Vec3::new(3.0, 2.0, 1.0));
        film.add_sample(5, Vec3::splat(0.5));
        let bytes = film.to_bytes();
        assert_eq!(Film::from_bytes(&bytes), Some(film.clone()));
        assert_eq!(Film::from_bytes(&bytes[..bytes.len() - 1]), None);
        assert_eq!(Film::from_bytes(b"TMPFILM1"), None);
        assert_eq!(Film::from_bytes(&[0; 100]), None);
        // Pixel 1: mean (2, 2, 2), sample variances (2, 0, 2), n = 2.
        let var = film.variance_of_mean();
        assert_eq!(var.pixels[1], [1.0, 0.0, 1.0]);
    }
}
