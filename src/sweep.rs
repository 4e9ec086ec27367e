//! `fgc sweep SPEC.ron --out DIR`: each technique's knob swept over its values with every other
//! technique at its default, each point's GPU time (timestamps of the passes it owns, steady
//! frames) and its error against the technique's reference (FLIP and PSNR of the display image),
//! written as `results.csv`, one chart a technique and a summary chart.

mod chart;
mod edit;
mod measure;
mod metrics;
mod spec;

use std::path::{Path, PathBuf};

use fg_passes::{DeviceOptions, Gpu, Registry, RgbaImage};
use miette::{IntoDiagnostic, WrapErr, miette};

use edit::ParamEdit;
use measure::{Measured, Plan};
use metrics::ImageError;
use spec::{Case, Motion, Spec, Technique, ron_text};

#[derive(clap::Args, Clone, Debug)]
pub struct SweepArgs {
    /// The sweep file (RON): frame, resolution, cameras and per technique its knob and reference.
    pub spec: PathBuf,
    /// Where results.csv, the charts and every point's images go.
    #[arg(long)]
    pub out: PathBuf,
    /// Only these techniques (by name; all when not given).
    #[arg(long = "only")]
    pub only: Vec<String>,
    /// Which points' images to write under DIR/images.
    #[arg(long, value_enum, default_value_t = Images::All)]
    pub images: Images,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Images {
    /// Every point at every camera.
    All,
    /// The reference, the default and the knee, at the first camera (what docs/results keeps).
    Marked,
    None,
}

/// One point of the sweep: a row of results.csv.
#[derive(Clone, Debug)]
pub struct Row {
    pub technique: String,
    pub knob: String,
    /// The knob's value as RON, or the reference's edits.
    pub value: String,
    pub gpu_ms: Option<f64>,
    pub frame_gpu_ms: Option<f64>,
    pub flip_mean: f64,
    pub flip_p99: f64,
    pub psnr: f64,
    /// The technique's own term against the reference's (when the technique names one).
    pub term_flip_mean: Option<f64>,
    pub term_psnr: Option<f64>,
    pub is_reference: bool,
    pub is_default: bool,
    pub pareto: bool,
    /// The knee of the front ([`metrics::knee`]).
    pub knee: bool,
}

pub fn sweep(args: &SweepArgs) -> miette::Result<()> {
    let spec = Spec::load(&args.spec)?;
    let frame_path = spec.frame_path(&args.spec);
    let source = std::fs::read_to_string(&frame_path)
        .into_diagnostic()
        .wrap_err_with(|| format!("cannot read {} (the sweep's frame)", frame_path.display()))?;
    let techniques: Vec<&Technique> = spec
        .techniques
        .iter()
        .filter(|t| args.only.is_empty() || args.only.contains(&t.name))
        .collect();
    if let Some(name) = args
        .only
        .iter()
        .find(|n| !spec.techniques.iter().any(|t| &t.name == *n))
    {
        let names: Vec<&str> = spec.techniques.iter().map(|t| t.name.as_str()).collect();
        miette::bail!(
            "no technique '{name}' in {} ({})",
            args.spec.display(),
            names.join(", ")
        );
    }
    // Every point's frame text first: a misspelt pass or param fails before the GPU work.
    let points: Vec<Vec<Point>> = techniques
        .iter()
        .map(|t| points(t, &source))
        .collect::<Result<_, _>>()
        .map_err(|e| miette!("{}: {e}", args.spec.display()))?;
    let images = args.out.join("images");
    std::fs::create_dir_all(&images)
        .into_diagnostic()
        .wrap_err_with(|| format!("cannot create {}", images.display()))?;

    let gpu = Gpu::new(&DeviceOptions::default()).into_diagnostic()?;
    let adapter = format!("{}, {}", gpu.adapter.name, gpu.adapter.backend);
    eprintln!("adapter: {adapter}");
    let registry = Registry::builtin();
    let cases: Vec<&Case> = spec
        .cases
        .iter()
        .filter(|c| techniques.iter().any(|t| t.name == c.technique))
        .collect();
    let case_cameras = |case: &Case| case.cameras.clone().unwrap_or_else(|| spec.cameras.clone());
    let total: usize = points.iter().flatten().count() * spec.cameras.len()
        + cases
            .iter()
            .map(|c| 2 * case_cameras(c).len())
            .sum::<usize>();
    let bar = indicatif::ProgressBar::new(total as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} points x cameras, {elapsed} elapsed, eta {eta}  {msg}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let mut rows = Vec::new();
    for (technique, points) in techniques.iter().zip(&points) {
        let mut measured = Vec::new();
        for point in points {
            bar.set_message(format!("{} = {}", technique.name, point.value));
            let label = format!(
                "{} [{} = {}]",
                frame_path.display(),
                technique.name,
                point.value
            );
            let plan = plan(
                &spec,
                technique,
                &label,
                &point.source,
                &spec.cameras,
                point.is_reference,
            );
            measured.push(measure::measure(&gpu, &registry, &plan, || bar.inc(1))?);
        }
        let own = technique_rows(technique, points, &measured)?;
        for (row, result) in own.iter().zip(&measured) {
            let cameras = match args.images {
                Images::All => &spec.cameras[..],
                Images::Marked if row.is_reference || row.is_default || row.knee => {
                    &spec.cameras[..1]
                }
                _ => &[],
            };
            save_images(&images, row, cameras, result)?;
        }
        rows.extend(own);
    }
    let mut case_rows = Vec::new();
    for case in &cases {
        bar.set_message(format!("case {}", case.name));
        let technique = techniques
            .iter()
            .find(|t| t.name == case.technique)
            .expect("Spec::load checks every case's technique");
        let cameras = case_cameras(case);
        let (production, reference) = case_sources(technique, case, &source)
            .map_err(|e| miette!("{}: case '{}': {e}", args.spec.display(), case.name))?;
        let label = |what: &str| format!("{} [case {}, {what}]", frame_path.display(), case.name);
        let (production_label, reference_label) = (label("default"), label("reference"));
        let measured = [
            (&production_label, &production, false),
            (&reference_label, &reference, true),
        ]
        .map(|(label, source, is_reference)| {
            let plan = plan(&spec, technique, label, source, &cameras, is_reference);
            measure::measure(&gpu, &registry, &plan, || bar.inc(1))
        });
        let [production, reference] = measured;
        let (production, reference) = (production?, reference?);
        case_rows.push(case_row(case, &production, &reference, &args.out)?);
    }
    bar.finish_and_clear();
    let errors = gpu.validation_errors();
    if !errors.is_empty() {
        miette::bail!(
            "{} wgpu validation error(s) during the sweep; first: {}",
            errors.len(),
            errors[0]
        );
    }

    let csv = args.out.join("results.csv");
    std::fs::write(&csv, to_csv(&rows)).into_diagnostic()?;
    println!("wrote {}", csv.display());
    for technique in &techniques {
        let own: Vec<&Row> = rows
            .iter()
            .filter(|r| r.technique == technique.name)
            .collect();
        match chart::technique(&args.out, &technique.name, &own, &adapter) {
            Ok(()) => println!(
                "wrote {}",
                args.out.join(format!("{}.svg", technique.name)).display()
            ),
            Err(e) => eprintln!("warning: chart of '{}' not drawn: {e}", technique.name),
        }
    }
    match chart::summary(&args.out, &rows, &adapter) {
        Ok(()) => println!("wrote {}", args.out.join("summary.svg").display()),
        Err(e) => eprintln!("warning: summary chart not drawn: {e}"),
    }
    if !case_rows.is_empty() {
        let path = args.out.join("cases.csv");
        std::fs::write(&path, cases_csv(&case_rows)).into_diagnostic()?;
        println!("wrote {}", path.display());
    }
    let summary = args.out.join("summary.md");
    let text = summary_markdown(&rows, &adapter, &spec) + &cases_markdown(&case_rows);
    std::fs::write(&summary, text).into_diagnostic()?;
    println!("wrote {}", summary.display());
    print_table(&rows);
    Ok(())
}

/// Per technique: its default, its reference and its knee, in one table (RESULTS.md quotes it).
fn summary_markdown(rows: &[Row], adapter: &str, spec: &Spec) -> String {
    let ms = |r: Option<&Row>| {
        r.and_then(|r| r.gpu_ms)
            .map_or("n/a".into(), |v| format!("{v:.3}"))
    };
    let flip = |r: Option<&Row>| r.map_or("n/a".into(), |r| format!("{:.4}", r.flip_mean));
    let value = |r: Option<&Row>| r.map_or("none".into(), |r| format!("`{}`", r.value));
    let mut out = format!(
        "{} at {}x{} on {adapter}, cameras {:?}, {} settle + {} measured frames a point.\n\n\
         | technique | knob | default | default ms | default FLIP | reference ms | knee | knee ms | knee FLIP |\n\
         |---|---|---|---|---|---|---|---|---|\n",
        spec.frame.display(),
        spec.resolution.0,
        spec.resolution.1,
        spec.cameras,
        spec.settle_frames,
        spec.measure_frames
    );
    let mut names: Vec<&str> = rows.iter().map(|r| r.technique.as_str()).collect();
    names.dedup();
    for name in names {
        let own = || rows.iter().filter(move |r| r.technique == name);
        let default = own().find(|r| r.is_default);
        let reference = own().find(|r| r.is_reference);
        let knee = own().find(|r| r.knee);
        out.push_str(&format!(
            "| {name} | `{}` | {} | {} | {} | {} | {} | {} | {} |\n",
            default.map_or("", |r| r.knob.as_str()),
            value(default),
            ms(default),
            flip(default),
            ms(reference),
            value(knee),
            ms(knee),
            flip(knee),
        ));
    }
    out
}

/// How to render one point: a reference holds the camera and renders `reference_frames` (its
/// cost is measured over the last `measure_frames` of them).
fn plan<'a>(
    spec: &Spec,
    technique: &'a Technique,
    label: &'a str,
    source: &'a str,
    cameras: &'a [u64],
    is_reference: bool,
) -> Plan<'a> {
    let (settle_frames, motion) = if is_reference {
        let frames = technique
            .reference_frames
            .unwrap_or(spec.settle_frames + spec.measure_frames);
        (frames.saturating_sub(spec.measure_frames), Motion::Held)
    } else {
        (spec.settle_frames, technique.motion)
    };
    Plan {
        label,
        source,
        resolution: spec.resolution,
        passes: &technique.passes,
        cameras,
        motion,
        settle_frames,
        measure_frames: spec.measure_frames,
        term: technique.term.is_some(),
    }
}

/// One point's frame: the knob at one value, or the reference.
struct Point {
    value: String,
    source: String,
    is_reference: bool,
    is_default: bool,
}

/// The technique's reference first (every other point is compared with it), then its values.
fn points(technique: &Technique, source: &str) -> Result<Vec<Point>, String> {
    let context = |e: String| format!("technique '{}': {e}", technique.name);
    let source = &technique_frame(technique, source).map_err(context)?;
    let reference_source = reference_frame(technique, source, &[]).map_err(context)?;
    let mut points = vec![Point {
        value: "reference".into(),
        source: reference_source,
        is_reference: true,
        is_default: false,
    }];
    for value in technique.values() {
        let edit = ParamEdit {
            pass: technique.knob.pass.clone(),
            param: technique.knob.param.clone(),
            value: ron_text(&value),
        };
        points.push(Point {
            source: edit::apply(source, std::slice::from_ref(&edit)).map_err(context)?,
            value: edit.value,
            is_reference: false,
            is_default: ron_text(&value) == ron_text(&technique.default),
        });
    }
    Ok(points)
}

fn technique_rows(
    technique: &Technique,
    points: &[Point],
    measured: &[Measured],
) -> miette::Result<Vec<Row>> {
    let mut rows: Vec<Row> = Vec::new();
    for (point, result) in points.iter().zip(measured) {
        let compare =
            |images: &[RgbaImage], references: &[RgbaImage]| -> miette::Result<ImageError> {
                let mut error = ImageError::default();
                for (image, reference) in images.iter().zip(references) {
                    error.add(image, reference).map_err(|e| {
                        miette!("technique '{}' = {}: {e}", technique.name, point.value)
                    })?;
                }
                Ok(error)
            };
        let error = compare(&result.images, &measured[0].images)?;
        let term = match technique.term {
            Some(_) => Some(compare(&result.terms, &measured[0].terms)?),
            None => None,
        };
        rows.push(Row {
            technique: technique.name.clone(),
            knob: format!("{}.{}", technique.knob.pass, technique.knob.param),
            value: point.value.clone(),
            gpu_ms: result.gpu_ms,
            frame_gpu_ms: result.frame_gpu_ms,
            flip_mean: error.flip_mean(),
            flip_p99: error.flip_p99(),
            psnr: error.psnr(),
            term_flip_mean: term.as_ref().map(ImageError::flip_mean),
            term_psnr: term.as_ref().map(ImageError::psnr),
            is_reference: point.is_reference,
            is_default: point.is_default,
            pareto: false,
            knee: false,
        });
    }
    let costs: Vec<(f64, f64)> = rows
        .iter()
        .map(|r| (r.gpu_ms.unwrap_or(f64::INFINITY), r.flip_mean))
        .collect();
    for (row, on_front) in rows.iter_mut().zip(metrics::pareto(&costs)) {
        row.pareto = on_front && row.gpu_ms.is_some();
    }
    let front: Vec<usize> = (0..rows.len()).filter(|&i| rows[i].pareto).collect();
    let front_points: Vec<(f64, f64)> = front.iter().map(|&i| costs[i]).collect();
    if let Some(k) = metrics::knee(&front_points) {
        rows[front[k]].knee = true;
    }
    Ok(rows)
}

/// A case's two frames: the technique at its default and its reference, both under the case's
/// edits (and with the technique's term view when it has one).
fn case_sources(
    technique: &Technique,
    case: &Case,
    source: &str,
) -> Result<(String, String), String> {
    let source = technique_frame(technique, source)?;
    let production = edit::apply(&source, &param_edits(&case.edits))?;
    Ok((
        production,
        reference_frame(technique, &source, &case.edits)?,
    ))
}

/// The frame every point of `technique` starts from: `source` with the term view, if any.
fn technique_frame(technique: &Technique, source: &str) -> Result<String, String> {
    match &technique.term {
        Some(resource) => edit::add_term_view(source, resource),
        None => Ok(source.to_string()),
    }
}

/// The reference's frame: the reference's edits, then `more`, then its extra reads.
fn reference_frame(
    technique: &Technique,
    source: &str,
    more: &[spec::Edit],
) -> Result<String, String> {
    let mut edits = param_edits(&technique.reference);
    edits.extend(param_edits(more));
    let mut text = edit::apply(source, &edits)?;
    for extra in &technique.reference_reads {
        text = edit::add_reads(&text, &extra.pass, &[ron_text(&extra.read)])?;
    }
    for change in &technique.reference_resources {
        text = edit::set_resource_field(&text, &change.resource, &change.field, &ron_text(&change.value))?;
    }
    Ok(text)
}

fn param_edits(list: &[spec::Edit]) -> Vec<ParamEdit> {
    list.iter()
        .map(|e| ParamEdit {
            pass: e.pass.clone(),
            param: e.param.clone(),
            value: ron_text(&e.value),
        })
        .collect()
}

/// One row of cases.csv; writes the case's images at its first camera: the default, the
/// reference and the FLIP map between them (and the same for the term).
fn case_row(
    case: &Case,
    production: &Measured,
    reference: &Measured,
    out: &Path,
) -> miette::Result<CaseRow> {
    let dir = out.join("cases");
    std::fs::create_dir_all(&dir).into_diagnostic()?;
    let fail = |e: String| miette!("case '{}': {e}", case.name);
    let mut error = ImageError::default();
    for (image, reference) in production.images.iter().zip(&reference.images) {
        error.add(image, reference).map_err(fail)?;
    }
    let mut term_error = ImageError::default();
    for (image, reference) in production.terms.iter().zip(&reference.terms) {
        term_error.add(image, reference).map_err(fail)?;
    }
    let pairs = [
        ("", production.images.first(), reference.images.first()),
        (".term", production.terms.first(), reference.terms.first()),
    ];
    for (suffix, image, reference) in pairs {
        let (Some(image), Some(reference)) = (image, reference) else {
            continue;
        };
        let path = |what: &str| dir.join(format!("{}{suffix}.{what}.png", case.name));
        image.save_png(&path("default")).into_diagnostic()?;
        reference.save_png(&path("reference")).into_diagnostic()?;
        let heatmap = image
            .flip_heatmap(reference)
            .map_err(|e| fail(e.to_string()))?;
        heatmap.save_png(&path("flip")).into_diagnostic()?;
    }
    Ok(CaseRow {
        case: case.name.clone(),
        technique: case.technique.clone(),
        about: case.about.clone(),
        gpu_ms: production.gpu_ms,
        reference_gpu_ms: reference.gpu_ms,
        flip_mean: error.flip_mean(),
        flip_p99: error.flip_p99(),
        psnr: error.psnr(),
        term_flip_mean: (!production.terms.is_empty()).then(|| term_error.flip_mean()),
    })
}

/// A failure case measured: the technique's default against its reference under the case.
pub struct CaseRow {
    pub case: String,
    pub technique: String,
    pub about: String,
    pub gpu_ms: Option<f64>,
    pub reference_gpu_ms: Option<f64>,
    pub flip_mean: f64,
    pub flip_p99: f64,
    pub psnr: f64,
    pub term_flip_mean: Option<f64>,
}

fn cases_csv(rows: &[CaseRow]) -> String {
    let mut out = String::from(
        "case,technique,gpu_ms,reference_gpu_ms,flip_mean,flip_p99,psnr,term_flip_mean\n",
    );
    let opt = |v: Option<f64>, digits: usize| v.map_or(String::new(), |v| format!("{v:.digits$}"));
    for r in rows {
        let fields = [
            quoted(&r.case),
            quoted(&r.technique),
            opt(r.gpu_ms, 4),
            opt(r.reference_gpu_ms, 4),
            format!("{:.5}", r.flip_mean),
            format!("{:.5}", r.flip_p99),
            if r.psnr.is_finite() {
                format!("{:.3}", r.psnr)
            } else {
                "inf".into()
            },
            opt(r.term_flip_mean, 5),
        ];
        out.push_str(&fields.join(","));
        out.push('\n');
    }
    out
}

fn cases_markdown(rows: &[CaseRow]) -> String {
    if rows.is_empty() {
        return String::new();
    }
    let mut out = String::from(
        "\n| case | technique | FLIP mean | FLIP p99 | PSNR | term FLIP | what breaks |\n|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        out.push_str(&format!(
            "| {} | {} | {:.4} | {:.4} | {:.2} | {} | {} |\n",
            r.case,
            r.technique,
            r.flip_mean,
            r.flip_p99,
            r.psnr,
            r.term_flip_mean.map_or("n/a".into(), |v| format!("{v:.4}")),
            r.about
        ));
    }
    out
}

/// `DIR/images/<technique>.<value>.camera<c>.png` (and `.term.png`) at each of `cameras`.
fn save_images(dir: &Path, row: &Row, cameras: &[u64], measured: &Measured) -> miette::Result<()> {
    let technique = &row.technique;
    let value: String = row
        .value
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '.' || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect();
    for (k, camera) in cameras.iter().enumerate() {
        let name = format!("{technique}.{value}.camera{camera}");
        if let Some(image) = measured.images.get(k) {
            image
                .save_png(&dir.join(format!("{name}.png")))
                .into_diagnostic()?;
        }
        if let Some(term) = measured.terms.get(k) {
            term.save_png(&dir.join(format!("{name}.term.png")))
                .into_diagnostic()?;
        }
    }
    Ok(())
}

pub const CSV_HEADER: &str = "technique,knob,value,gpu_ms,frame_gpu_ms,flip_mean,flip_p99,psnr,is_reference,is_default,pareto,knee,term_flip_mean,term_psnr";

fn to_csv(rows: &[Row]) -> String {
    let mut out = String::from(CSV_HEADER);
    out.push('\n');
    let ms = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v:.4}"));
    let psnr = |v: f64| {
        if v.is_finite() {
            format!("{v:.3}")
        } else {
            "inf".into()
        }
    };
    for r in rows {
        let fields = [
            quoted(&r.technique),
            quoted(&r.knob),
            quoted(&r.value),
            ms(r.gpu_ms),
            ms(r.frame_gpu_ms),
            format!("{:.5}", r.flip_mean),
            format!("{:.5}", r.flip_p99),
            psnr(r.psnr),
            u8::from(r.is_reference).to_string(),
            u8::from(r.is_default).to_string(),
            u8::from(r.pareto).to_string(),
            u8::from(r.knee).to_string(),
            r.term_flip_mean
                .map_or(String::new(), |v| format!("{v:.5}")),
            r.term_psnr.map_or(String::new(), psnr),
        ];
        out.push_str(&fields.join(","));
        out.push('\n');
    }
    out
}

/// A CSV field, quoted when it holds a comma or a quote (values such as `(16, 8, 24)`).
fn quoted(field: &str) -> String {
    if field.contains([',', '"', '\n']) {
        format!("\"{}\"", field.replace('"', "\"\""))
    } else {
        field.to_string()
    }
}

fn print_table(rows: &[Row]) {
    println!(
        "  {:22} {:26} {:>10} {:>10} {:>9} {:>8}",
        "technique", "value", "gpu ms", "FLIP mean", "FLIP p99", "PSNR"
    );
    for r in rows {
        let mark = match (r.is_reference, r.is_default, r.pareto) {
            (true, _, _) => " reference",
            (_, true, true) => " default, on the front",
            (_, true, false) => " default",
            (_, _, true) => " on the front",
            _ => "",
        };
        println!(
            "  {:22} {:26} {:>10} {:>10.4} {:>9.4} {:>8.2}{mark}",
            r.technique,
            r.value,
            r.gpu_ms.map_or("n/a".into(), |v| format!("{v:.3}")),
            r.flip_mean,
            r.flip_p99,
            r.psnr
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_fields_with_commas_are_quoted() {
        let row = Row {
            technique: "clusters".into(),
            knob: "cluster_upload.grid".into(),
            value: "(16, 8, 24)".into(),
            gpu_ms: Some(1.5),
            frame_gpu_ms: None,
            flip_mean: 0.0,
            flip_p99: 0.0,
            psnr: f64::INFINITY,
            term_flip_mean: None,
            term_psnr: None,
            is_reference: false,
            is_default: true,
            pareto: true,
            knee: false,
        };
        let csv = to_csv(&[row]);
        assert_eq!(
            csv.lines().nth(1).unwrap(),
            "clusters,cluster_upload.grid,\"(16, 8, 24)\",1.5000,,0.00000,0.00000,inf,0,1,1,0,,"
        );
    }
}
