//! Image files: OpenEXR (linear f32 RGB) for results and references, PFM
//! for reading other renderers' references, PNG (sRGB, 8 bit) for previews.
//!
//! Writes go to a temporary file that is renamed over the target, so an
//! interrupted write (Ctrl-C during a checkpoint) never leaves a torn image.

use super::Image;
use std::fmt;
use std::io::{BufWriter, Read};
use std::path::{Path, PathBuf};

#[derive(Debug)]
pub struct ImageError {
    pub path: PathBuf,
    pub message: String,
}

impl fmt::Display for ImageError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.path.display(), self.message)
    }
}

impl std::error::Error for ImageError {}

fn error(path: &Path, message: impl fmt::Display) -> ImageError {
    ImageError {
        path: path.to_path_buf(),
        message: message.to_string(),
    }
}

/// Writes via `path.tmp` then renames, so readers never see half a file.
/// `write` names `path`, not the temporary, in its errors.
fn write_atomically(
    path: &Path,
    write: impl FnOnce(&Path) -> Result<(), ImageError>,
) -> Result<(), ImageError> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    write(&tmp)?;
    std::fs::rename(&tmp, path)
        .map_err(|e| error(path, format!("cannot rename {}: {e}", tmp.display())))
}

pub fn write_exr(path: &Path, image: &Image) -> Result<(), ImageError> {
    write_atomically(path, |tmp| {
        // The exr crate picks the format from the extension.
        let tmp_exr = tmp.with_extension("tmp.exr");
        exr::prelude::write_rgb_file(
            &tmp_exr,
            image.width as usize,
            image.height as usize,
            |x, y| {
                let p = image.get(x as u32, y as u32);
                (p[0], p[1], p[2])
            },
        )
        .map_err(|e| error(path, format!("cannot write OpenEXR: {e}")))?;
        std::fs::rename(&tmp_exr, tmp).map_err(|e| error(path, e))
    })
}

/// [`write_exr`] with text attributes in the file's header (what a
/// merge of shards says about an incomplete image). Only ASCII survives:
/// OpenEXR's text is bytes, which other readers take for Latin-1.
pub fn write_exr_with_attributes(
    path: &Path,
    image: &Image,
    attributes: &[(&str, String)],
) -> Result<(), ImageError> {
    use exr::prelude::{AttributeValue, SpecificChannels, Text, Vec2, WritableImage};
    write_atomically(path, |tmp| {
        let tmp_exr = tmp.with_extension("tmp.exr");
        let channels = SpecificChannels::rgb(|Vec2(x, y): Vec2<usize>| {
            let p = image.get(x as u32, y as u32);
            (p[0], p[1], p[2])
        });
        let mut exr_image = exr::prelude::Image::from_channels(
            (image.width as usize, image.height as usize),
            channels,
        );
        for (name, value) in attributes {
            let ascii: String = value
                .chars()
                .map(|c| if c.is_ascii() { c } else { '?' })
                .collect();
            exr_image.attributes.other.insert(
                Text::from(*name),
                AttributeValue::Text(Text::from(ascii.as_str())),
            );
        }
        exr_image
            .write()
            .to_file(&tmp_exr)
            .map_err(|e| error(path, format!("cannot write OpenEXR: {e}")))?;
        std::fs::rename(&tmp_exr, tmp).map_err(|e| error(path, e))
    })
}

/// The text attributes of an EXR's header, by name.
pub fn read_exr_attributes(path: &Path) -> Result<Vec<(String, String)>, ImageError> {
    let meta = exr::meta::MetaData::read_from_file(path, false)
        .map_err(|e| error(path, format!("cannot read OpenEXR: {e}")))?;
    let mut out = Vec::new();
    for header in &meta.headers {
        for other in [
            &header.shared_attributes.other,
            &header.own_attributes.other,
        ] {
            for (name, value) in other {
                if let exr::prelude::AttributeValue::Text(t) = value {
                    out.push((name.to_string(), t.to_string()));
                }
            }
        }
    }
    out.sort();
    Ok(out)
}

/// Reads an EXR (first RGB(A) layer) or a PFM, chosen by extension.
pub fn read_image(path: &Path) -> Result<Image, ImageError> {
    match path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("exr") => read_exr(path),
        Some("pfm") => read_pfm(path),
        _ => Err(error(
            path,
            "unknown image type: expected a .exr or .pfm file",
        )),
    }
}

pub fn read_exr(path: &Path) -> Result<Image, ImageError> {
    let result = exr::prelude::read_first_rgba_layer_from_file(
        path,
        |size, _| Image::new(size.0 as u32, size.1 as u32),
        |image: &mut Image, pos, (r, g, b, _a): (f32, f32, f32, f32)| {
            let i = pos.1 * image.width as usize + pos.0;
            image.pixels[i] = [r, g, b];
        },
    )
    .map_err(|e| error(path, format!("cannot read OpenEXR: {e}")))?;
    Ok(result.layer_data.channel_data.pixels)
}

/// Portable float map: `PF` (RGB) or `Pf` (grey), width height, scale
/// (negative = little endian), then rows bottom to top.
pub fn read_pfm(path: &Path) -> Result<Image, ImageError> {
    let mut bytes = Vec::new();
    std::fs::File::open(path)
        .and_then(|mut f| f.read_to_end(&mut bytes))
        .map_err(|e| error(path, format!("cannot read: {e}")))?;
    parse_pfm(path, &bytes)
}

fn parse_pfm(path: &Path, bytes: &[u8]) -> Result<Image, ImageError> {
    let invalid = |why: &dyn fmt::Display| error(path, format!("not a valid PFM: {why}"));
    let mut pos = 0;
    let mut token = || -> Result<String, ImageError> {
        while pos < bytes.len() && bytes[pos].is_ascii_whitespace() {
            pos += 1;
        }
        let start = pos;
        while pos < bytes.len() && !bytes[pos].is_ascii_whitespace() {
            pos += 1;
        }
        if start == pos {
            return Err(invalid(&"header ends early"));
        }
        let t = String::from_utf8_lossy(&bytes[start..pos]).into_owned();
        pos += 1; // the single whitespace byte that ends each header field
        Ok(t)
    };
    let channels = match token()?.as_str() {
        "PF" => 3,
        "Pf" => 1,
        other => return Err(invalid(&format!("magic is {other:?}, expected PF or Pf"))),
    };
    let width: u32 = token()?.parse().map_err(|_| invalid(&"bad width"))?;
    let height: u32 = token()?.parse().map_err(|_| invalid(&"bad height"))?;
    let scale: f32 = token()?.parse().map_err(|_| invalid(&"bad scale"))?;
    if width == 0 || height == 0 || width as u64 * height as u64 > 1 << 28 {
        return Err(invalid(&format!("unsupported size {width}x{height}")));
    }
    let data = &bytes[pos.min(bytes.len())..];
    let needed = width as usize * height as usize * channels * 4;
    if data.len() < needed {
        return Err(invalid(&format!(
            "{} bytes of pixels, expected {needed}",
            data.len()
        )));
    }
    let little = scale < 0.0;
    let mut image = Image::new(width, height);
    for (k, chunk) in data[..needed].chunks_exact(4).enumerate() {
        let b = [chunk[0], chunk[1], chunk[2], chunk[3]];
        let v = if little {
            f32::from_le_bytes(b)
        } else {
            f32::from_be_bytes(b)
        };
        let pixel = k / channels;
        let (x, row) = (pixel % width as usize, pixel / width as usize);
        let y = height as usize - 1 - row;
        let px = &mut image.pixels[y * width as usize + x];
        if channels == 1 {
            *px = [v; 3];
        } else {
            px[k % 3] = v;
        }
    }
    Ok(image)
}

/// sRGB transfer function of a linear value in [0, 1].
fn srgb_encode(v: f32) -> f32 {
    if v <= 0.003_130_8 {
        12.92 * v
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    }
}

/// An 8-bit sRGB preview: linear values times 2^exposure, clamped to [0, 1].
pub fn write_png(path: &Path, image: &Image, exposure: f32) -> Result<(), ImageError> {
    let gain = exposure.exp2();
    let mut data = Vec::with_capacity(image.pixels.len() * 3);
    for p in &image.pixels {
        for v in p {
            let v = if v.is_finite() {
                (v * gain).clamp(0.0, 1.0)
            } else {
                0.0
            };
            data.push((srgb_encode(v) * 255.0 + 0.5) as u8);
        }
    }
    write_png_rgb8(path, image.width, image.height, &data)
}

/// Writes 8-bit sRGB pixels (row-major RGB triples) as a PNG.
pub fn write_png_rgb8(path: &Path, width: u32, height: u32, data: &[u8]) -> Result<(), ImageError> {
    write_atomically(path, |tmp| {
        let file =
            std::fs::File::create(tmp).map_err(|e| error(path, format!("cannot create: {e}")))?;
        let mut encoder = png::Encoder::new(BufWriter::new(file), width, height);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        encoder.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
        let mut writer = encoder.write_header().map_err(|e| error(path, e))?;
        writer.write_image_data(data).map_err(|e| error(path, e))?;
        writer.finish().map_err(|e| error(path, e))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pfm_round_trip_orientation_and_endianness() {
        // 2×1 RGB, little endian: bottom row first, which is the only row.
        let mut bytes = b"PF\n2 1\n-1.0\n".to_vec();
        for v in [1.0f32, 2.0, 3.0, 4.0, 5.0, 6.0] {
            bytes.extend_from_slice(&v.to_le_bytes());
        }
        let path = Path::new("x.pfm");
        let image = parse_pfm(path, &bytes).unwrap();
        assert_eq!(image.pixels, vec![[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]);
        let short = parse_pfm(path, b"PF\n2 1\n-1.0\n\0\0").unwrap_err();
        assert_eq!(
            short.to_string(),
            "x.pfm: not a valid PFM: 2 bytes of pixels, expected 24"
        );
        assert!(parse_pfm(path, b"P6\n").is_err());
    }

    #[test]
    fn exr_round_trip_is_exact() {
        let dir = std::env::temp_dir().join(format!("tempera-exr-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("round.exr");
        let mut image = Image::new(3, 2);
        for (i, p) in image.pixels.iter_mut().enumerate() {
            *p = [i as f32 * 0.1, 1e-7 * i as f32, 1e5 + i as f32];
        }
        write_exr(&path, &image).unwrap();
        assert_eq!(read_image(&path).unwrap(), image);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
