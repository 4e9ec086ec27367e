//! The sweep's charts (plotters): one a technique, GPU ms against FLIP with the Pareto front, the
//! default and the reference marked; and a summary of every default beside its reference.

use std::path::Path;

use plotters::coord::Shift;
use plotters::coord::ranged1d::{Ranged, ValueFormatter};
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

/// `DIR/<technique>.svg` and `.png`; `against`: another technique's rows drawn beside its own
/// (the fixed settings an adaptive rule replaces), its reference left out.
pub fn technique(
    dir: &Path,
    name: &str,
    rows: &[&Row],
    against: &[&Row],
    adapter: &str,
) -> Result<(), String> {
    register_font()?;
    let svg = dir.join(format!("{name}.svg"));
    draw_technique(
        SVGBackend::new(&svg, SIZE).into_drawing_area(),
        name,
        rows,
        against,
        adapter,
    )?;
    let png = dir.join(format!("{name}.png"));
    draw_technique(
        BitMapBackend::new(&png, SIZE).into_drawing_area(),
        name,
        rows,
        against,
        adapter,
    )
}

const AGAINST: RGBColor = RGBColor(120, 120, 120);

fn draw_technique<B: DrawingBackend>(
    area: DrawingArea<B, Shift>,
    name: &str,
    rows: &[&Row],
    against: &[&Row],
    adapter: &str,
) -> Result<(), String> {
    let err = |e: DrawingAreaErrorKind<B::ErrorType>| e.to_string();
    area.fill(&WHITE).map_err(err)?;
    let knob = rows.first().map_or("", |r| r.knob.as_str());
    let timed: Vec<&&Row> = rows.iter().filter(|r| r.gpu_ms.is_some()).collect();
    let others: Vec<&&Row> = against
        .iter()
        .filter(|r| r.gpu_ms.is_some() && !r.is_reference)
        .collect();
    let max_ms = timed
        .iter()
        .chain(&others)
        .filter_map(|r| r.gpu_ms)
        .fold(0.0, f64::max);
    let max_flip = rows
        .iter()
        .map(|r| r.flip_mean)
        .chain(others.iter().map(|r| r.flip_mean))
        .fold(0.0, f64::max);
    let min_ms = timed
        .iter()
        .chain(&others)
        .filter_map(|r| r.gpu_ms)
        .fold(f64::INFINITY, f64::min);
    let mut builder = ChartBuilder::on(&area);
    builder
        .caption(
            format!("{name}: GPU time against error, knob '{knob}'"),
            ("sans-serif", 22),
        )
        .margin(16)
        .x_label_area_size(48)
        .y_label_area_size(64);
    let flips = 0.0..(max_flip * 1.2).max(1e-3);
    let x_desc = format!("GPU ms per frame of the technique's passes ({adapter})");
    // Costs over more than two decades (a fixed 64-texel tile for every particle beside 4 ms)
    // on a log axis, else linear from 0.
    if min_ms > 0.0 && max_ms / min_ms > 100.0 {
        let costs = (min_ms / 1.5..max_ms * 1.5).log_scale();
        let mut chart = builder.build_cartesian_2d(costs, flips).map_err(err)?;
        points(&mut chart, &timed, &others, format!("{x_desc}, log scale"))?;
        legend_and_present(&mut chart, &area)
    } else {
        let costs = 0.0..(max_ms * 1.15).max(1e-3);
        let mut chart = builder.build_cartesian_2d(costs, flips).map_err(err)?;
        points(&mut chart, &timed, &others, x_desc)?;
        legend_and_present(&mut chart, &area)
    }
}

/// A technique chart's mesh, front and points: its own rows and the `against` technique's.
fn points<'a, B, X>(
    chart: &mut ChartContext<'a, B, Cartesian2d<X, RangedCoordf64>>,
    timed: &[&&Row],
    others: &[&&Row],
    x_desc: String,
) -> Result<(), String>
where
    B: DrawingBackend + 'a,
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let err = |e: DrawingAreaErrorKind<B::ErrorType>| e.to_string();
    chart
        .configure_mesh()
        .x_desc(x_desc)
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
    if let Some(first) = others.first() {
        // The other technique's points, joined in order of cost, each a grey cross.
        let mut line: Vec<(f64, f64)> = others.iter().map(|r| xy(r)).collect();
        line.sort_by(|a, b| a.0.total_cmp(&b.0));
        let legend = format!("{} ({})", first.technique, first.knob);
        chart
            .draw_series(LineSeries::new(line, AGAINST.stroke_width(1)))
            .map_err(err)?
            .label(legend)
            .legend(|(x, y)| PathElement::new([(x, y), (x + 18, y)], AGAINST));
        for row in others {
            let text = format!("{} = {}", row.knob, row.value);
            chart
                .draw_series([EmptyElement::at(xy(row))
                    + Cross::new((0, 0), 5, AGAINST.stroke_width(2))
                    + Text::new(text, (8, 4), label_style.clone().color(&AGAINST))])
                .map_err(err)?;
        }
    }
    for row in timed {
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
    Ok(())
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
    let costs: Vec<f64> = names
        .iter()
        .flat_map(|n| [cost(n, false), cost(n, true)])
        .flatten()
        .filter(|ms| *ms > 0.0)
        .collect();
    // A log axis: the costs span a millisecond to seconds (probe capture's first frame).
    let low = 10f64.powf(
        costs
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min)
            .log10()
            .floor(),
    );
    let high = 10f64.powf(costs.iter().copied().fold(0.0, f64::max).log10().ceil());
    let (low, high) = match low.is_finite() && high > low {
        true => (low, high),
        false => (0.1, 10.0),
    };
    let n = names.len();
    let mut chart = ChartBuilder::on(&area)
        .caption(
            "Each technique's default beside its reference",
            ("sans-serif", 22),
        )
        .margin(16)
        .margin_right(40)
        .x_label_area_size(48)
        .y_label_area_size(170)
        .build_cartesian_2d((low..high).log_scale(), -0.5..n as f64 - 0.5)
        .map_err(err)?;
    // The first technique at the top.
    let row_of = |i: usize| (n - 1 - i) as f64;
    let label = |y: &f64| {
        let i = y.round();
        if (y - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < n {
            names[n - 1 - i as usize].to_string()
        } else {
            String::new()
        }
    };
    chart
        .configure_mesh()
        .y_labels(n * 2 + 1)
        .y_label_formatter(&label)
        .disable_y_mesh()
        .x_desc(format!("GPU ms per frame, log scale ({adapter})"))
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(err)?;
    let bars = [
        (false, RGBColor(200, 30, 30), "default", 0.2),
        (true, RGBColor(40, 140, 60), "reference", -0.2),
    ];
    for (reference, colour, legend, shift) in bars {
        chart
            .draw_series(names.iter().enumerate().filter_map(|(i, n)| {
                let ms = cost(n, reference)?.max(low);
                let y = row_of(i) + shift;
                Some(Rectangle::new(
                    [(low, y - 0.18), (ms, y + 0.18)],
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
fn legend_and_present<'a, B: DrawingBackend + 'a, X: Ranged<ValueType = f64>>(
    chart: &mut ChartContext<'a, B, Cartesian2d<X, RangedCoordf64>>,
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

#[cfg(test)]
mod tests {
    use super::*;

    fn row(technique: &str, knob: &str, value: &str, ms: f64, flip: f64, reference: bool) -> Row {
        Row {
            technique: technique.into(),
            knob: knob.into(),
            value: value.into(),
            gpu_ms: Some(ms),
            frame_gpu_ms: None,
            flip_mean: flip,
            flip_p99: flip,
            psnr: 40.0,
            term_flip_mean: None,
            term_psnr: None,
            is_reference: reference,
            is_default: value == "4.0",
            pareto: true,
            knee: false,
        }
    }

    /// The `against` technique's points are drawn as labelled grey crosses (its reference left
    /// out), its name in the legend, and the chart's own points stay one circle each.
    #[test]
    fn a_chart_against_another_technique_draws_its_points_beside_its_own() {
        if register_font().is_err() {
            eprintln!("no font: skipped");
            return;
        }
        let own = [
            row("lod", "shadows.lod_distance", "reference", 400.0, 0.0, true),
            row("lod", "shadows.lod_distance", "4.0", 100.0, 0.008, false),
            row("lod", "shadows.lod_distance", "16.0", 120.0, 0.007, false),
        ];
        let fixed = [
            row("tile", "shadows.tile", "reference", 410.0, 0.0, true),
            row("tile", "shadows.tile", "64", 90.0, 0.009, false),
            row("tile", "shadows.tile", "256", 130.0, 0.0079, false),
        ];
        let dir = std::env::temp_dir().join(format!("fgc-chart-against-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let own: Vec<&Row> = own.iter().collect();
        let fixed: Vec<&Row> = fixed.iter().collect();
        technique(&dir, "lod", &own, &fixed, "test adapter").unwrap();
        let svg = std::fs::read_to_string(dir.join("lod.svg")).unwrap();
        let _ = std::fs::remove_dir_all(&dir);
        for text in [
            "shadows.tile = 64",
            "shadows.tile = 256",
            "tile (shadows.tile)",
        ] {
            assert_eq!(svg.matches(text).count(), 1, "{text} in {svg}");
        }
        assert!(!svg.contains("shadows.tile = reference"), "{svg}");
        assert_eq!(svg.matches("<circle").count(), own.len(), "{svg}");
    }
}
