//! The sweep's charts (plotters): one a technique, GPU ms against FLIP with the Pareto front, the
//! default and the reference marked; and a summary of every default beside its reference.

use std::path::Path;

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use super::Row;

/// Where a TrueType font may be; plotters draws text with the first one found.
const FONTS: &[&str] = &[
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
];

/// Registers a system font for the charts' text, once.
pub fn register_font() -> Result<(), String> {
    static RESULT: std::sync::OnceLock<Result<(), String>> = std::sync::OnceLock::new();
    RESULT
        .get_or_init(|| {
            let path = FONTS
                .iter()
                .find(|p| Path::new(p).exists())
                .ok_or("charts need a TrueType font (apt-get install fonts-dejavu-core)")?;
            let bytes = std::fs::read(path).map_err(|e| format!("cannot read {path}: {e}"))?;
            // plotters keeps fonts for the life of the process.
            let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
            plotters::style::register_font("sans-serif", FontStyle::Normal, bytes)
                .map_err(|_| format!("{path} is not a font plotters can read"))
        })
        .clone()
}

const SIZE: (u32, u32) = (900, 600);

/// `DIR/<technique>.svg` and `.png`.
pub fn technique(dir: &Path, name: &str, rows: &[&Row], adapter: &str) -> Result<(), String> {
    register_font()?;
    let svg = dir.join(format!("{name}.svg"));
    draw_technique(
        SVGBackend::new(&svg, SIZE).into_drawing_area(),
        name,
        rows,
        adapter,
    )?;
    let png = dir.join(format!("{name}.png"));
    draw_technique(
        BitMapBackend::new(&png, SIZE).into_drawing_area(),
        name,
        rows,
        adapter,
    )
}

fn draw_technique<B: DrawingBackend>(
    area: DrawingArea<B, Shift>,
    name: &str,
    rows: &[&Row],
    adapter: &str,
) -> Result<(), String> {
    let err = |e: DrawingAreaErrorKind<B::ErrorType>| e.to_string();
    area.fill(&WHITE).map_err(err)?;
    let knob = rows.first().map_or("", |r| r.knob.as_str());
    let timed: Vec<&&Row> = rows.iter().filter(|r| r.gpu_ms.is_some()).collect();
    let max_ms = timed.iter().filter_map(|r| r.gpu_ms).fold(0.0, f64::max);
    let max_flip = rows.iter().map(|r| r.flip_mean).fold(0.0, f64::max);
    let mut chart = ChartBuilder::on(&area)
        .caption(
            format!("{name}: GPU time against error, knob '{knob}'"),
            ("sans-serif", 22),
        )
        .margin(16)
        .x_label_area_size(48)
        .y_label_area_size(64)
        .build_cartesian_2d(
            0.0..(max_ms * 1.15).max(1e-3),
            0.0..(max_flip * 1.2).max(1e-3),
        )
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc(format!(
            "GPU ms per frame of the technique's passes ({adapter})"
        ))
        .y_desc("FLIP mean against the reference")
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(err)?;
    let xy = |r: &Row| (r.gpu_ms.unwrap_or(0.0), r.flip_mean);
    let mut front: Vec<(f64, f64)> = timed.iter().filter(|r| r.pareto).map(|r| xy(r)).collect();
    front.sort_by(|a, b| a.0.total_cmp(&b.0));
    chart
        .draw_series(LineSeries::new(
            front,
            RGBColor(220, 120, 30).stroke_width(2),
        ))
        .map_err(err)?
        .label("Pareto front")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 18, y)], RGBColor(220, 120, 30)));
    let label_style = ("sans-serif", 13).into_font();
    for row in &timed {
        let (x, y) = xy(row);
        let (colour, size, text) = if row.is_reference {
            (RGBColor(40, 140, 60), 7, "reference".to_string())
        } else if row.is_default {
            let knee = if row.knee { ", knee" } else { "" };
            (
                RGBColor(200, 30, 30),
                7,
                format!("{} (default{knee})", row.value),
            )
        } else if row.knee {
            (RGBColor(40, 70, 170), 6, format!("{} (knee)", row.value))
        } else {
            (RGBColor(40, 70, 170), 4, row.value.clone())
        };
        // The marker at the point, its label a few pixels up and right of it.
        chart
            .draw_series([EmptyElement::at((x, y))
                + Circle::new((0, 0), size, colour.filled())
                + Text::new(text, (8, -16), label_style.clone())])
            .map_err(err)?;
    }
    legend_and_present(&mut chart, &area)
}

/// `DIR/summary.svg` and `.png`: each technique's default cost beside its reference's.
pub fn summary(dir: &Path, rows: &[Row], adapter: &str) -> Result<(), String> {
    register_font()?;
    let svg = dir.join("summary.svg");
    draw_summary(
        SVGBackend::new(&svg, SIZE).into_drawing_area(),
        rows,
        adapter,
    )?;
    let png = dir.join("summary.png");
    draw_summary(
        BitMapBackend::new(&png, SIZE).into_drawing_area(),
        rows,
        adapter,
    )
}

fn draw_summary<B: DrawingBackend>(
    area: DrawingArea<B, Shift>,
    rows: &[Row],
    adapter: &str,
) -> Result<(), String> {
    let err = |e: DrawingAreaErrorKind<B::ErrorType>| e.to_string();
    area.fill(&WHITE).map_err(err)?;
    let mut names: Vec<&str> = rows.iter().map(|r| r.technique.as_str()).collect();
    names.dedup();
    let cost = |name: &str, reference: bool| {
        rows.iter()
            .find(|r| {
                r.technique == name && r.is_reference == reference && (reference || r.is_default)
            })
            .and_then(|r| r.gpu_ms)
    };
    let max_ms = names
        .iter()
        .flat_map(|n| [cost(n, false), cost(n, true)])
        .flatten()
        .fold(0.0, f64::max);
    let mut chart = ChartBuilder::on(&area)
        .caption(
            "Each technique's default beside its reference",
            ("sans-serif", 22),
        )
        .margin(16)
        .x_label_area_size(64)
        .y_label_area_size(64)
        .build_cartesian_2d(
            -0.5..names.len() as f64 - 0.5,
            0.0..(max_ms * 1.15).max(1e-3),
        )
        .map_err(err)?;
    let label = |x: &f64| {
        let i = x.round();
        if (x - i).abs() < 1e-6 && i >= 0.0 {
            names
                .get(i as usize)
                .map_or(String::new(), |n| n.to_string())
        } else {
            String::new()
        }
    };
    chart
        .configure_mesh()
        .x_labels(names.len() * 2 + 1)
        .x_label_formatter(&label)
        .disable_x_mesh()
        .y_desc(format!("GPU ms per frame ({adapter})"))
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(err)?;
    let bars = [
        (false, RGBColor(200, 30, 30), "default", -0.2),
        (true, RGBColor(40, 140, 60), "reference", 0.2),
    ];
    for (reference, colour, legend, shift) in bars {
        chart
            .draw_series(names.iter().enumerate().filter_map(|(i, n)| {
                let ms = cost(n, reference)?;
                let x = i as f64 + shift;
                Some(Rectangle::new(
                    [(x - 0.18, 0.0), (x + 0.18, ms)],
                    colour.filled(),
                ))
            }))
            .map_err(err)?
            .label(legend)
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 14, y + 5)], colour.filled()));
    }
    legend_and_present(&mut chart, &area)
}

/// Draws the chart's legend box and writes the file: the end of every chart here.
fn legend_and_present<'a, B: DrawingBackend + 'a>(
    chart: &mut ChartContext<'a, B, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    area: &DrawingArea<B, Shift>,
) -> Result<(), String> {
    let err = |e: DrawingAreaErrorKind<B::ErrorType>| e.to_string();
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()
        .map_err(err)?;
    area.present().map_err(err)
}
