//! The error-against-time plot of the benchmark: log–log relMSE against
//! seconds, one line per method (geometric mean over seeds) with the spread
//! over seeds as error bars. SVG always; PNG when a system font is found
//! (the bitmap backend needs glyphs; SVG leaves text to the viewer).

use crate::{Error, Result};
use plotters::prelude::*;
use std::path::Path;

/// One method's points: (seconds, [relMSE per seed]).
pub struct Series {
    pub name: String,
    pub points: Vec<(f64, Vec<f64>)>,
}

const COLORS: [RGBColor; 6] = [
    RGBColor(214, 39, 40),
    RGBColor(31, 119, 180),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
];

/// Fonts tried for the PNG, in order (Debian's DejaVu is on this machine kind).
const FONT_PATHS: [&str; 3] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
];

fn geometric_mean(xs: &[f64]) -> f64 {
    let logs: Vec<f64> = xs.iter().filter(|x| **x > 0.0).map(|x| x.ln()).collect();
    if logs.is_empty() {
        0.0
    } else {
        (logs.iter().sum::<f64>() / logs.len() as f64).exp()
    }
}

fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    series: &[Series],
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| Error::Plot(e.to_string());
    root.fill(&WHITE).map_err(err)?;
    let all: Vec<(f64, f64)> = series
        .iter()
        .flat_map(|s| {
            s.points
                .iter()
                .flat_map(|(t, v)| v.iter().map(move |e| (*t, *e)))
        })
        .filter(|(t, e)| *t > 0.0 && *e > 0.0)
        .collect();
    if all.is_empty() {
        return Err(Error::Plot("no positive points to plot".into()));
    }
    let (t0, t1) = all.iter().fold((f64::MAX, f64::MIN), |(a, b), (t, _)| {
        (a.min(*t), b.max(*t))
    });
    let (e0, e1) = all.iter().fold((f64::MAX, f64::MIN), |(a, b), (_, e)| {
        (a.min(*e), b.max(*e))
    });
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(
            (t0 / 1.3..t1 * 1.3).log_scale(),
            (e0 / 1.5..e1 * 1.5).log_scale(),
        )
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("wall time (s)")
        .x_labels(12)
        .x_label_formatter(&|v| {
            format!("{v:.3}")
                .trim_end_matches('0')
                .trim_end_matches('.')
                .to_string()
        })
        .y_desc("relMSE against the reference")
        .y_label_formatter(&|v| format!("{v:.0e}"))
        .draw()
        .map_err(err)?;
    for (i, s) in series.iter().enumerate() {
        let color = COLORS[i % COLORS.len()];
        let line: Vec<(f64, f64)> = s
            .points
            .iter()
            .map(|(t, v)| (*t, geometric_mean(v)))
            .filter(|p| p.1 > 0.0)
            .collect();
        chart
            .draw_series(LineSeries::new(line.clone(), color.stroke_width(2)))
            .map_err(err)?
            .label(s.name.clone())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
            });
        chart
            .draw_series(line.iter().map(|p| Circle::new(*p, 3, color.filled())))
            .map_err(err)?;
        // Spread over seeds: a vertical bar from the smallest to the largest.
        for (t, v) in &s.points {
            let lo = v
                .iter()
                .copied()
                .filter(|e| *e > 0.0)
                .fold(f64::MAX, f64::min);
            let hi = v.iter().copied().fold(0.0, f64::max);
            if lo <= hi {
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        vec![(*t, lo), (*t, hi)],
                        color.stroke_width(1),
                    )))
                    .map_err(err)?;
            }
        }
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(err)?;
    root.present().map_err(err)
}

/// Registers the first system font found as "sans-serif" (once). Both
/// backends need it: plotters lays text out with the font even for SVG.
fn ensure_font() -> bool {
    static REGISTERED: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *REGISTERED.get_or_init(|| {
        let Some(font) = FONT_PATHS.iter().find_map(|p| std::fs::read(p).ok()) else {
            return false;
        };
        let font: &'static [u8] = Box::leak(font.into_boxed_slice());
        plotters::style::register_font("sans-serif", FontStyle::Normal, font).is_ok()
    })
}

/// Writes `stem.svg` and `stem.png`. Returns false (and writes nothing) when
/// no font is available for the labels.
pub fn plot_error_against_time(stem: &Path, title: &str, series: &[Series]) -> Result<bool> {
    if !ensure_font() {
        return Ok(false);
    }
    let svg = stem.with_extension("svg");
    draw(
        SVGBackend::new(&svg, (800, 560)).into_drawing_area(),
        title,
        series,
    )?;
    let (w, h) = (800u32, 560u32);
    let mut buffer = vec![0u8; (w * h * 3) as usize];
    draw(
        BitMapBackend::with_buffer(&mut buffer, (w, h)).into_drawing_area(),
        title,
        series,
    )?;
    crate::image::io::write_png_rgb8(&stem.with_extension("png"), w, h, &buffer)?;
    Ok(true)
}
