//! PNG pictures of a run's frames: the fluid coloured by a field over a colour bar, the
//! walls in grey, the time stamped; and the frames of a run as one animated PNG (APNG).
//! 2D runs are drawn as they are; 3D runs as their projection on the plane of axes 0 and
//! 2 (the vertical plane of a dam break under gravity along `-z`).

use std::path::Path;

use plotters::prelude::*;
use sph_io::PointCloud;

use crate::CliError;

/// The colour map (viridis; van der Walt & Smith 2015), sampled at five stops and
/// interpolated linearly: perceptually ordered, readable in grey.
const VIRIDIS: [(f64, f64, f64); 5] = [
    (68.0, 1.0, 84.0),
    (59.0, 82.0, 139.0),
    (33.0, 145.0, 140.0),
    (94.0, 201.0, 98.0),
    (253.0, 231.0, 37.0),
];

/// The colour of `t` in `[0, 1]` (clamped; NaN is grey).
pub fn colour(t: f64) -> RGBColor {
    if t.is_nan() {
        return RGBColor(128, 128, 128);
    }
    let s = t.clamp(0.0, 1.0) * (VIRIDIS.len() - 1) as f64;
    let k = (s.floor() as usize).min(VIRIDIS.len() - 2);
    let f = s - k as f64;
    let (a, b) = (VIRIDIS[k], VIRIDIS[k + 1]);
    let mix = |x: f64, y: f64| (x + f * (y - x)).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// The values of `field` on the fluid: a scalar array of the cloud, or `"speed"`, the
/// norm of its velocity.
pub fn field_values(cloud: &PointCloud, field: &str) -> Result<Vec<f64>, CliError> {
    if let Some((_, v)) = cloud.scalars.iter().find(|(name, _)| name == field) {
        return Ok(v.clone());
    }
    if field == "speed"
        && let Some((_, v)) = cloud.vectors.iter().find(|(name, _)| name == "velocity")
    {
        return Ok(v
            .iter()
            .map(|u| (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt())
            .collect());
    }
    let known: Vec<&str> = cloud
        .scalars
        .iter()
        .map(|(name, _)| name.as_str())
        .chain(["speed"])
        .collect();
    Err(CliError::Setup(format!(
        "output.colour_by = \"{field}\": not a field of the fluid (known: {})",
        known.join(", ")
    )))
}

/// A frame drawn to an RGB buffer of `width` x `height` pixels.
#[derive(Clone, Debug, PartialEq)]
pub struct Picture {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Row-major RGB bytes.
    pub rgb: Vec<u8>,
}

fn render_error(e: impl std::fmt::Display) -> CliError {
    CliError::Setup(format!("render: {e}"))
}

/// Draws `fluid` coloured by `field` (the bar spans its 1st to 99th percentile in this
/// frame), the `boundary` points in grey and the time `time`, `width` pixels wide; the
/// height follows the points' aspect ratio. `dimension` picks the projection (axes 0 and 1 in 2D, 0 and 2
/// in 3D).
pub fn render(
    fluid: &PointCloud,
    boundary: Option<&PointCloud>,
    field: &str,
    time: f64,
    dimension: usize,
    width: u32,
) -> Result<Picture, CliError> {
    crate::plot::register_font()?;
    let values = field_values(fluid, field)?;
    let up = if dimension == 3 { 2 } else { 1 };
    let project = |p: &[f64; 3]| (p[0], p[up]);
    let all = fluid
        .points
        .iter()
        .chain(boundary.iter().flat_map(|b| b.points.iter()))
        .map(project);
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for (x, y) in all {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if !(x1 > x0 && y1 > y0) {
        return Err(render_error("the points span no area"));
    }
    let (lo, hi) = colour_range(&values);
    // Plot area: the width less the margins and the colour bar; its height keeps the
    // points' aspect ratio.
    let (left, right, top, bottom) = (60u32, 130u32, 40u32, 40u32);
    let plot_width = width.saturating_sub(left + right).max(50);
    let plot_height =
        ((f64::from(plot_width) * (y1 - y0) / (x1 - x0)).round() as u32).clamp(50, 4000);
    let height = plot_height + top + bottom;
    let width = plot_width + left + right;
    let mut rgb = vec![255u8; (width * height * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(render_error)?;
        root.draw(&Text::new(
            format!("t = {time:.4} s   {field}"),
            (left as i32, 10),
            ("sans-serif", 18),
        ))
        .map_err(render_error)?;
        let plot = root.margin(top, bottom, left, right);
        let mut chart = ChartBuilder::on(&plot)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(render_error)?;
        let radius = (f64::from(plot_width) / ((fluid.points.len() as f64).sqrt() * 3.0))
            .clamp(1.0, 6.0) as i32;
        if let Some(b) = boundary {
            chart
                .draw_series(b.points.iter().map(|p| {
                    Circle::new(
                        project(p),
                        radius.max(2) - 1,
                        RGBColor(150, 150, 150).filled(),
                    )
                }))
                .map_err(render_error)?;
        }
        chart
            .draw_series(fluid.points.iter().zip(&values).map(|(p, &v)| {
                Circle::new(project(p), radius, colour((v - lo) / (hi - lo)).filled())
            }))
            .map_err(render_error)?;
        // The colour bar, low at the bottom.
        let bar_x = (left + plot_width + 20) as i32;
        let steps = plot_height.max(1);
        for k in 0..steps {
            let t = 1.0 - f64::from(k) / f64::from(steps.max(2) - 1);
            let y = (top + k) as i32;
            root.draw(&Rectangle::new(
                [(bar_x, y), (bar_x + 20, y + 1)],
                colour(t).filled(),
            ))
            .map_err(render_error)?;
        }
        for (label, y) in [
            (label(hi), top as i32),
            (label(lo), (top + plot_height) as i32 - 14),
        ] {
            root.draw(&Text::new(label, (bar_x + 26, y), ("sans-serif", 14)))
                .map_err(render_error)?;
        }
        root.present().map_err(render_error)?;
    }
    Ok(Picture { width, height, rgb })
}

/// The colour bar's range: the 1st to the 99th percentile of the finite values, so that a
/// few particles at an impact or a splash tip do not wash out the rest (values beyond take
/// the end colours).
fn colour_range(values: &[f64]) -> (f64, f64) {
    let mut finite: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    if finite.is_empty() {
        return (0.0, 1.0);
    }
    finite.sort_by(f64::total_cmp);
    let at = |q: f64| finite[((finite.len() - 1) as f64 * q).round() as usize];
    let (lo, hi) = (at(0.01), at(0.99));
    if lo < hi {
        (lo, hi)
    } else {
        (lo - 0.5, lo + 0.5)
    }
}

/// A colour-bar label with four significant digits.
fn label(v: f64) -> String {
    let decimals = if v == 0.0 {
        0
    } else {
        (3 - v.abs().log10().floor() as i32).clamp(0, 8) as usize
    };
    format!("{v:.decimals$}")
}

/// Writes `picture` as a PNG to `path` (atomically).
pub fn write_png(path: &Path, picture: &Picture) -> Result<(), CliError> {
    sph_io::write_atomic(path, |w| {
        let mut encoder = png::Encoder::new(w, picture.width, picture.height);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        encoder
            .write_header()
            .and_then(|mut writer| writer.write_image_data(&picture.rgb))
            .map_err(std::io::Error::other)
    })
    .map_err(CliError::Io)
}

/// Reads a PNG written by [`write_png`].
pub fn read_png(path: &Path) -> Result<Picture, CliError> {
    let file = std::fs::File::open(path).map_err(|e| CliError::Io(sph_io::Error::file(path, e)))?;
    let decoder = png::Decoder::new(std::io::BufReader::new(file));
    let mut reader = decoder.read_info().map_err(render_error)?;
    let size = reader
        .output_buffer_size()
        .ok_or_else(|| render_error("PNG too large"))?;
    let mut rgb = vec![0u8; size];
    let info = reader.next_frame(&mut rgb).map_err(render_error)?;
    if info.color_type != png::ColorType::Rgb || info.bit_depth != png::BitDepth::Eight {
        return Err(render_error(format!("{}: not 8-bit RGB", path.display())));
    }
    rgb.truncate(info.buffer_size());
    Ok(Picture {
        width: info.width,
        height: info.height,
        rgb,
    })
}

/// Writes the PNG frames `frames` (all of one size) as one animated PNG at `path`, each
/// shown for `delay_ms` milliseconds, looping.
pub fn write_animation(
    path: &Path,
    frames: &[std::path::PathBuf],
    delay_ms: u16,
) -> Result<(), CliError> {
    let pictures = frames
        .iter()
        .map(|f| read_png(f))
        .collect::<Result<Vec<_>, _>>()?;
    let Some(first) = pictures.first() else {
        return Ok(());
    };
    let (width, height) = (first.width, first.height);
    sph_io::write_atomic(path, |w| {
        let mut encoder = png::Encoder::new(w, width, height);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        let io = std::io::Error::other;
        encoder.set_animated(pictures.len() as u32, 0).map_err(io)?;
        encoder.set_frame_delay(delay_ms, 1000).map_err(io)?;
        let mut writer = encoder.write_header().map_err(io)?;
        for p in &pictures {
            if (p.width, p.height) != (width, height) {
                return Err(std::io::Error::other("frames of different sizes"));
            }
            writer.write_image_data(&p.rgb).map_err(io)?;
        }
        writer.finish().map_err(io)
    })
    .map_err(CliError::Io)
}
