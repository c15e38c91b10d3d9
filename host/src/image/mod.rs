//! Finished images and what is done with them: files ([`io`]) and error
//! metrics against a reference ([`compare`]). Nothing here knows how an
//! image was rendered.

pub mod compare;
pub mod io;

/// A finished image: linear RGB, row-major, top row first.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<[f32; 3]>,
}

impl Image {
    pub fn new(width: u32, height: u32) -> Image {
        Image {
            width,
            height,
            pixels: vec![[0.0; 3]; width as usize * height as usize],
        }
    }

    pub fn get(&self, x: u32, y: u32) -> [f32; 3] {
        self.pixels[(y * self.width + x) as usize]
    }

    /// The rectangle `width × height` at (x, y), or `None` when it does not
    /// lie inside the image.
    pub fn crop(&self, x: u32, y: u32, width: u32, height: u32) -> Option<Image> {
        if x.checked_add(width)? > self.width || y.checked_add(height)? > self.height {
            return None;
        }
        let mut out = Image::new(width, height);
        for j in 0..height {
            for i in 0..width {
                out.pixels[(j * width + i) as usize] = self.get(x + i, y + j);
            }
        }
        Some(out)
    }

    /// Each pixel repeated `k × k` times (for looking at crops).
    pub fn upscale(&self, k: u32) -> Image {
        let k = k.max(1);
        let mut out = Image::new(self.width * k, self.height * k);
        for y in 0..out.height {
            for x in 0..out.width {
                out.pixels[(y * out.width + x) as usize] = self.get(x / k, y / k);
            }
        }
        out
    }

    /// Mean of each channel over the image.
    pub fn channel_means(&self) -> [f64; 3] {
        let mut m = [0.0f64; 3];
        for p in &self.pixels {
            for c in 0..3 {
                m[c] += p[c] as f64;
            }
        }
        let n = self.pixels.len().max(1) as f64;
        m.map(|v| v / n)
    }
}
