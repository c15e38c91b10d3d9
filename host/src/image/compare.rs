//! Error metrics between a test image and a reference, used by every
//! comparison in the project (`tempera compare`, the benchmarks, the tests).

use super::Image;
use crate::Error;

/// ε of relMSE's denominator: keeps near-black reference pixels from
/// dominating (the convention of the rendering literature's relMSE).
pub const REL_MSE_EPSILON: f64 = 1e-2;

#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ChannelError {
    /// mean(test) / mean(ref).
    pub mean_ratio: f64,
    pub rmse: f64,
    /// mean over pixels of (test − ref)² / (ref² + ε).
    pub rel_mse: f64,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Comparison {
    /// Red, green, blue.
    pub channels: [ChannelError; 3],
    /// The three channels pooled (means over all pixel-channel values).
    pub overall: ChannelError,
    /// Test pixel values that were NaN or infinite (counted as error).
    pub non_finite: usize,
}

/// One channel of one pixel: the terms every metric here sums.
struct ChannelValue {
    reference: f64,
    /// The test value, 0 where it is not finite (counted as error).
    test: f64,
    /// (test − ref)².
    sq: f64,
    /// (test − ref)² / (ref² + ε).
    rel: f64,
}

impl ChannelValue {
    fn new(reference: f32, test: f32) -> Self {
        let r = reference as f64;
        let t = if test.is_finite() { test as f64 } else { 0.0 };
        let sq = (t - r) * (t - r);
        ChannelValue {
            reference: r,
            test: t,
            sq,
            rel: sq / (r * r + REL_MSE_EPSILON),
        }
    }
}

/// Compares `test` with `reference`; the images must have equal size.
pub fn compare(reference: &Image, test: &Image) -> Result<Comparison, Error> {
    if (reference.width, reference.height) != (test.width, test.height) {
        return Err(Error::ImageSizes {
            reference: (reference.width, reference.height),
            test: (test.width, test.height),
        });
    }
    #[derive(Default, Clone, Copy)]
    struct Sums {
        reference: f64,
        test: f64,
        sq: f64,
        rel: f64,
    }
    if let Some(i) = reference
        .pixels
        .iter()
        .position(|p| p.iter().any(|c| !c.is_finite()))
    {
        return Err(Error::UnusableReference(format!(
            "the reference's pixel ({}, {}) is not finite: {:?}",
            i as u32 % reference.width.max(1),
            i as u32 / reference.width.max(1),
            reference.pixels[i]
        )));
    }
    let mut sums = [Sums::default(); 3];
    let mut non_finite = 0;
    for (r, t) in reference.pixels.iter().zip(&test.pixels) {
        for c in 0..3 {
            non_finite += usize::from(!t[c].is_finite());
            let v = ChannelValue::new(r[c], t[c]);
            sums[c].reference += v.reference;
            sums[c].test += v.test;
            sums[c].sq += v.sq;
            sums[c].rel += v.rel;
        }
    }
    let n = reference.pixels.len().max(1) as f64;
    let finish = |s: Sums, n: f64| ChannelError {
        mean_ratio: if s.reference != 0.0 {
            s.test / s.reference
        } else {
            f64::NAN
        },
        rmse: (s.sq / n).sqrt(),
        rel_mse: s.rel / n,
    };
    let total = sums.iter().fold(Sums::default(), |a, s| Sums {
        reference: a.reference + s.reference,
        test: a.test + s.test,
        sq: a.sq + s.sq,
        rel: a.rel + s.rel,
    });
    if total.reference == 0.0 {
        return Err(Error::UnusableReference(
            "the reference is black everywhere: there is nothing to compare against".into(),
        ));
    }
    Ok(Comparison {
        channels: sums.map(|s| finish(s, n)),
        overall: finish(total, 3.0 * n),
        non_finite,
    })
}

/// One pixel's share of an image's relMSE ([`worst_pixels`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PixelError {
    /// Position in the compared image (a crop's own coordinates).
    pub x: u32,
    pub y: u32,
    /// Mean over the three channels of (test − ref)² / (ref² + ε).
    pub rel_mse: f64,
    /// This pixel's part of the image's overall relMSE (0 to 1).
    pub share: f64,
    /// test / ref of the channels' sums, as [`ChannelError::mean_ratio`]
    /// (NaN where the reference is black).
    pub ratio: f64,
}

/// The `n` pixels with the largest relMSE, largest first: where an image's
/// error sits. A Metropolis chain that stalls on a narrow peak puts its
/// excess into a few pixels whose ratio to the reference is far from 1,
/// while a noisy image spreads it (the benchmark's outliers were read this
/// way: README, "Four levels at today's defaults"). Non-finite test values
/// count as 0, as in [`compare`]; the images must have equal size.
pub fn worst_pixels(reference: &Image, test: &Image, n: usize) -> Result<Vec<PixelError>, Error> {
    let whole = compare(reference, test)?;
    let total = whole.overall.rel_mse * 3.0 * reference.pixels.len() as f64;
    let width = reference.width.max(1);
    let mut pixels: Vec<PixelError> = reference
        .pixels
        .iter()
        .zip(&test.pixels)
        .enumerate()
        .map(|(i, (r, t))| {
            let (mut rel, mut sum_r, mut sum_t) = (0.0, 0.0, 0.0);
            for c in 0..3 {
                let v = ChannelValue::new(r[c], t[c]);
                rel += v.rel;
                sum_r += v.reference;
                sum_t += v.test;
            }
            PixelError {
                x: i as u32 % width,
                y: i as u32 / width,
                rel_mse: rel / 3.0,
                share: if total > 0.0 { rel / total } else { 0.0 },
                ratio: if sum_r != 0.0 {
                    sum_t / sum_r
                } else {
                    f64::NAN
                },
            }
        })
        .collect();
    pixels.sort_by(|a, b| b.rel_mse.total_cmp(&a.rel_mse));
    pixels.truncate(n);
    Ok(pixels)
}

impl std::fmt::Display for Comparison {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "{:<8} {:>12} {:>12} {:>12}",
            "channel", "mean ratio", "RMSE", "relMSE"
        )?;
        let rows = [
            ("red", &self.channels[0]),
            ("green", &self.channels[1]),
            ("blue", &self.channels[2]),
            ("overall", &self.overall),
        ];
        for (name, e) in rows {
            // A channel the reference lacks altogether has no ratio.
            let ratio = if e.mean_ratio.is_finite() {
                format!("{:.6}", e.mean_ratio)
            } else {
                "-".to_string()
            };
            writeln!(
                f,
                "{name:<8} {ratio:>12} {:>12.6e} {:>12.6e}",
                e.rmse, e.rel_mse
            )?;
        }
        if self.non_finite > 0 {
            writeln!(
                f,
                "warning: {} test values were NaN or infinite (counted as 0)",
                self.non_finite
            )?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_worst_pixels_hold_their_share_of_the_error() {
        let mut reference = Image::new(3, 2);
        reference.pixels = vec![[1.0; 3]; 6];
        let mut test = reference.clone();
        test.pixels[4] = [9.0, 9.0, 9.0]; // (1, 1): a stalled chain's pixel
        reference.pixels[5] = [0.0; 3]; // black in both: no error, no ratio
        test.pixels[5] = [0.0; 3];
        test.pixels[2] = [1.5, 1.0, 1.0]; // (2, 0): noise
        test.pixels[0] = [f32::NAN, 1.0, 1.0]; // counted as 0
        let w = worst_pixels(&reference, &test, 2).unwrap();
        assert_eq!(w.len(), 2);
        assert_eq!((w[0].x, w[0].y), (1, 1));
        assert!((w[0].ratio - 9.0).abs() < 1e-12);
        let e = |d: f64| d * d / (1.0 + REL_MSE_EPSILON);
        assert!((w[0].rel_mse - e(8.0)).abs() < 1e-12);
        assert_eq!((w[1].x, w[1].y), (0, 0));
        let all = worst_pixels(&reference, &test, 10).unwrap();
        let black = all.iter().find(|p| (p.x, p.y) == (2, 1)).unwrap();
        assert!(black.ratio.is_nan());
        assert_eq!(all.len(), 6);
        let shares: f64 = all.iter().map(|p| p.share).sum();
        assert!((shares - 1.0).abs() < 1e-12, "{shares}");
        let whole = compare(&reference, &test).unwrap().overall.rel_mse;
        let mean: f64 = all.iter().map(|p| p.rel_mse).sum::<f64>() / 6.0;
        assert!((mean - whole).abs() < 1e-12);
        let total = 3.0 * e(8.0) + e(0.5) + e(1.0);
        assert!((w[0].share - 3.0 * e(8.0) / total).abs() < 1e-12);
    }

    #[test]
    fn metrics_on_known_images() {
        let mut reference = Image::new(2, 1);
        reference.pixels = vec![[1.0, 0.0, 2.0], [1.0, 0.0, 2.0]];
        let mut test = reference.clone();
        let same = compare(&reference, &test).unwrap();
        assert_eq!(same.overall.rmse, 0.0);
        assert_eq!(same.overall.rel_mse, 0.0);
        assert_eq!(same.channels[0].mean_ratio, 1.0);
        test.pixels[0][0] = 2.0; // red: errors (1, 0)
        let c = compare(&reference, &test).unwrap();
        assert!((c.channels[0].mean_ratio - 1.5).abs() < 1e-12);
        assert!((c.channels[0].rmse - (0.5f64).sqrt()).abs() < 1e-12);
        assert!((c.channels[0].rel_mse - 0.5 / 1.01).abs() < 1e-12);
        assert!((c.overall.rel_mse - (1.0 / 1.01) / 6.0).abs() < 1e-12);
        assert!(compare(&reference, &Image::new(1, 1)).is_err());
    }
}
