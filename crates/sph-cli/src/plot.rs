//! PNG line plots of a study's curves over reference data, drawn with `plotters` into an
//! RGB buffer and encoded with `png`. The text is set in DejaVu Sans, embedded in the
//! binary (the `dejavu` crate), so a plot looks the same on a machine without fonts.

use std::path::Path;
use std::sync::OnceLock;

use plotters::prelude::*;
use plotters::style::FontStyle;

use crate::CliError;
use crate::score::{PlotSpec, ReferenceStyle};

/// Pixel size of a plot.
const SIZE: (u32, u32) = (900, 560);

/// Ten distinguishable colours (the "tab10" palette of matplotlib's default cycle).
const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

pub(crate) fn register_font() -> Result<(), CliError> {
    static FONT: OnceLock<bool> = OnceLock::new();
    let ok = *FONT.get_or_init(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular())
            .is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(CliError::Setup(
            "plot: the embedded font did not load".into(),
        ))
    }
}

fn plot_error(path: &Path, e: impl std::fmt::Display) -> CliError {
    CliError::Setup(format!("plot {}: {e}", path.display()))
}

/// The range of `values` with 5 % margins; `(0, 1)` if there are none.
fn padded_range(values: impl Iterator<Item = f64>) -> std::ops::Range<f64> {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    if !lo.is_finite() || !hi.is_finite() {
        return 0.0..1.0;
    }
    let pad = if hi > lo { 0.05 * (hi - lo) } else { 0.5 };
    (lo - pad)..(hi + pad)
}

/// Writes a PNG of `curves` (legend label, points) over `spec`'s reference to `path`.
/// Points that are not finite (a run that did not reach a measure) are left out.
pub fn write_png(
    path: &Path,
    spec: &PlotSpec,
    title: &str,
    curves: &[(String, &[(f64, f64)])],
) -> Result<(), CliError> {
    register_font()?;
    let finite = |p: &&(f64, f64)| p.0.is_finite() && p.1.is_finite();
    let all = || {
        spec.references
            .iter()
            .flat_map(|r| r.points.iter())
            .chain(curves.iter().flat_map(|(_, c)| c.iter()))
            .filter(finite)
    };
    let x_range = padded_range(all().map(|p| p.0));
    let y_range = padded_range(all().map(|p| p.1));
    // The legend goes in whichever upper corner holds fewer points.
    let in_corner = |left: bool| {
        let (xs, ys) = (&x_range, &y_range);
        let x_cut = xs.start + if left { 0.35 } else { 0.65 } * (xs.end - xs.start);
        let y_cut = ys.start + 0.6 * (ys.end - ys.start);
        all()
            .filter(|p| p.1 > y_cut && if left { p.0 < x_cut } else { p.0 > x_cut })
            .count()
    };
    let legend_right = in_corner(false) < in_corner(true);
    let mut buffer = vec![0u8; (SIZE.0 * SIZE.1 * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buffer, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(|e| plot_error(path, e))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(60)
            .build_cartesian_2d(x_range, y_range)
            .map_err(|e| plot_error(path, e))?;
        chart
            .configure_mesh()
            .x_desc(spec.x_label.as_str())
            .y_desc(spec.y_label.as_str())
            .label_style(("sans-serif", 14))
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(|e| plot_error(path, e))?;
        for (k, (label, points)) in curves.iter().enumerate() {
            let colour = PALETTE[k % PALETTE.len()];
            // Past ten curves, the colours repeat with a thicker line.
            let style = colour.stroke_width(if k < PALETTE.len() { 2 } else { 4 });
            chart
                .draw_series(LineSeries::new(
                    points.iter().filter(finite).copied(),
                    style,
                ))
                .map_err(|e| plot_error(path, e))?
                .label(label.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], style));
        }
        for reference in &spec.references {
            let points = reference.points.iter().filter(finite).copied();
            let label = reference.label.as_str();
            match reference.style {
                ReferenceStyle::Markers => chart
                    .draw_series(points.map(|p| Circle::new(p, 4, BLACK.filled())))
                    .map_err(|e| plot_error(path, e))?
                    .label(label)
                    .legend(|(x, y)| Circle::new((x + 12, y), 4, BLACK.filled())),
                ReferenceStyle::OpenMarkers => chart
                    .draw_series(points.map(|p| Circle::new(p, 5, BLACK.stroke_width(2))))
                    .map_err(|e| plot_error(path, e))?
                    .label(label)
                    .legend(|(x, y)| Circle::new((x + 12, y), 5, BLACK.stroke_width(2))),
                ReferenceStyle::Line => chart
                    .draw_series(LineSeries::new(points, BLACK.stroke_width(1)))
                    .map_err(|e| plot_error(path, e))?
                    .label(label)
                    .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], BLACK)),
            };
        }
        chart
            .configure_series_labels()
            .position(if legend_right {
                SeriesLabelPosition::UpperRight
            } else {
                SeriesLabelPosition::UpperLeft
            })
            .label_font(("sans-serif", 14))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(|e| plot_error(path, e))?;
        root.present().map_err(|e| plot_error(path, e))?;
    }
    sph_io::write_atomic(path, |w| {
        let mut encoder = png::Encoder::new(w, SIZE.0, SIZE.1);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        encoder
            .write_header()
            .and_then(|mut writer| writer.write_image_data(&buffer))
            .map_err(std::io::Error::other)
    })
    .map_err(CliError::Io)
}
