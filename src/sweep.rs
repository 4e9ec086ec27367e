//! `fgc sweep SPEC.ron --out DIR`: each technique's knob swept over its values with every other
//! technique at its default, each point's GPU time (timestamps of the passes it owns, steady
//! frames) and its error against the technique's reference (FLIP and PSNR of the display image),
//! written as `results.csv`, one chart a technique and a summary chart.

mod chart;
mod edit;
mod measure;
mod metrics;
mod output;
mod points;
mod spec;

use std::path::{Path, PathBuf};

use fg_passes::{DeviceOptions, Gpu, Registry};
use miette::{IntoDiagnostic, WrapErr, miette};

use measure::Measured;
use metrics::ImageError;
use output::{
    cases_csv, cases_from_csv, cases_markdown, from_csv, print_table, save_images,
    summary_markdown, to_csv,
};
use points::{Point, case_sources, plan, points};
use spec::{Case, Spec, Technique};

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
    /// Only set every point's frame up on wgpu's noop device (params, scenes, pipelines), then
    /// stop: checks a sweep file in a second.
    #[arg(long)]
    pub check: bool,
    /// Which points' images to write under DIR/images.
    #[arg(long, value_enum, default_value_t = Images::All)]
    pub images: Images,
    /// Only the failure cases (each against its bound): no technique's points, so only
    /// cases.csv and the cases' images are written.
    #[arg(long)]
    pub cases: bool,
    /// Render nothing: redraw every chart and summary.md from DIR/results.csv (and cases.csv),
    /// as the sweep that wrote them drew them.
    #[arg(long, conflicts_with_all = ["only", "check", "cases", "merge"])]
    pub charts_only: bool,
    /// Keep the rows DIR/results.csv (and cases.csv) hold of the techniques (and cases) not run
    /// now: `--only NAME --merge` reruns one technique into a whole study.
    #[arg(long)]
    pub merge: bool,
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
    if args.charts_only {
        return redraw(&args.out, &spec);
    }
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
        .map(|t| match args.cases {
            true => Ok(Vec::new()),
            false => points(t, &source),
        })
        .collect::<Result<_, _>>()
        .map_err(|e| miette!("{}: {e}", args.spec.display()))?;
    let cases: Vec<&Case> = spec
        .cases
        .iter()
        .filter(|c| techniques.iter().any(|t| t.name == c.technique))
        .collect();
    let technique_of = |case: &Case| {
        *techniques
            .iter()
            .find(|t| t.name == case.technique)
            .expect("Spec::load checks every case's technique")
    };
    let case_frames: Vec<(String, String)> = cases
        .iter()
        .map(|case| {
            case_sources(technique_of(case), case, &source)
                .map_err(|e| miette!("{}: case '{}': {e}", args.spec.display(), case.name))
        })
        .collect::<miette::Result<_>>()?;
    let label = |what: &str| format!("{} [{what}]", frame_path.display());
    // Every frame set up on wgpu's noop device first (params, scenes, pipelines), as `fgc check`
    // does: a bad edit fails in a second, not after the GPU work before it.
    let noop = Gpu::dry_run().map_err(|e| miette!("cannot make wgpu's noop device: {e}"))?;
    let registry = Registry::builtin();
    let every_frame = techniques.iter().zip(&points).flat_map(|(t, points)| {
        points
            .iter()
            .map(move |p| (format!("{} = {}", t.name, p.value), p.source.as_str()))
    });
    let every_case = cases
        .iter()
        .zip(&case_frames)
        .flat_map(|(case, (production, reference))| {
            [
                (format!("case {}, default", case.name), production.as_str()),
                (format!("case {}, reference", case.name), reference.as_str()),
            ]
        });
    let mut frames = 0;
    for (what, frame) in every_frame.chain(every_case) {
        measure::set_up(&noop, &registry, &label(&what), frame, spec.resolution)?;
        frames += 1;
    }
    if args.check {
        println!(
            "{}: {frames} frames set up on the noop device",
            args.spec.display()
        );
        return Ok(());
    }
    let images = args.out.join("images");
    std::fs::create_dir_all(&images)
        .into_diagnostic()
        .wrap_err_with(|| format!("cannot create {}", images.display()))?;

    let gpu = Gpu::new(&DeviceOptions::default()).into_diagnostic()?;
    let adapter = format!("{}, {}", gpu.adapter.name, gpu.adapter.backend);
    eprintln!("adapter: {adapter}");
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
            let label = label(&format!("{} = {}", technique.name, point.value));
            let plan = plan(
                &spec,
                technique,
                &label,
                &point.source,
                &spec.cameras,
                point.is_reference,
                vec![point.scale],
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
    for (case, (production, reference)) in cases.iter().zip(&case_frames) {
        bar.set_message(format!("case {}", case.name));
        let technique = technique_of(case);
        let cameras = case_cameras(case);
        let (production_label, reference_label) = (
            label(&format!("case {}, default", case.name)),
            label(&format!("case {}, reference", case.name)),
        );
        let production_scales = match case.scales.is_empty() {
            true => vec![technique.default_scale()],
            false => case.scales.clone(),
        };
        let measured = [
            (&production_label, production, false, production_scales),
            (&reference_label, reference, true, vec![1.0]),
        ]
        .map(|(label, source, is_reference, scales)| {
            let plan = plan(
                &spec,
                technique,
                label,
                source,
                &cameras,
                is_reference,
                scales,
            );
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

    let old_adapter = summary_adapter(&args.out, &spec);
    let case_rows = match args.merge {
        true => merge_cases(read_cases(&args.out, &spec)?, case_rows),
        false => case_rows,
    };
    if !case_rows.is_empty() {
        let path = args.out.join("cases.csv");
        std::fs::write(&path, cases_csv(&case_rows)).into_diagnostic()?;
        println!("wrote {}", path.display());
    }
    let over: Vec<String> = case_rows
        .iter()
        .filter_map(|row| {
            let bound = row.bound?;
            // A NaN error is over any bound.
            (row.flip_mean.is_nan() || row.flip_mean > bound).then(|| {
                format!(
                    "case '{}': FLIP mean {:.5} over its bound {bound}",
                    row.case, row.flip_mean
                )
            })
        })
        .collect();
    if args.cases {
        for row in &case_rows {
            println!("{}", output::case_line(row));
        }
    } else {
        let rows = match args.merge {
            true => {
                if let Some(old) = old_adapter.filter(|old| *old != adapter) {
                    eprintln!(
                        "warning: the rows kept were measured on {old}, the new ones on {adapter}"
                    );
                }
                merge_rows(&spec, read_rows(&args.out)?, rows)
            }
            false => rows,
        };
        let names: Vec<&str> = techniques.iter().map(|t| t.name.as_str()).collect();
        write_technique_outputs(&args.out, &spec, &names, &rows, &case_rows, &adapter)?;
    }
    if !over.is_empty() {
        miette::bail!(
            "{} case(s) over their bound: {}",
            over.len(),
            over.join("; ")
        );
    }
    Ok(())
}

/// results.csv, then the charts of `names` and summary.md drawn from the file as written (what
/// `--charts-only` draws from it later).
fn write_technique_outputs(
    out: &Path,
    spec: &Spec,
    names: &[&str],
    rows: &[Row],
    case_rows: &[CaseRow],
    adapter: &str,
) -> miette::Result<()> {
    let csv = out.join("results.csv");
    let text = to_csv(rows);
    std::fs::write(&csv, &text).into_diagnostic()?;
    println!("wrote {}", csv.display());
    let rows = from_csv(&text).map_err(|e| miette!("{}: {e}", csv.display()))?;
    draw(out, spec, names, &rows, case_rows, adapter)
}

/// Every chart and summary.md again from `dir`'s results.csv and cases.csv; the adapter named on
/// the axes is the one summary.md names.
fn redraw(dir: &Path, spec: &Spec) -> miette::Result<()> {
    let rows = read_rows(dir)?;
    if rows.is_empty() {
        miette::bail!("{} has no rows to draw", dir.join("results.csv").display());
    }
    let case_rows = read_cases(dir, spec)?;
    let adapter = summary_adapter(dir, spec).ok_or_else(|| {
        miette!(
            "{} does not name the adapter the rows were measured on (its first line, as `fgc \
             sweep` writes it, for this sweep file's frame and resolution)",
            dir.join("summary.md").display()
        )
    })?;
    let mut names: Vec<&str> = rows.iter().map(|r| r.technique.as_str()).collect();
    names.dedup();
    draw(dir, spec, &names, &rows, &case_rows, &adapter)
}

/// The charts of `names` (each with its `against` technique's points), the summary chart and
/// summary.md, from `rows`.
fn draw(
    out: &Path,
    spec: &Spec,
    names: &[&str],
    rows: &[Row],
    case_rows: &[CaseRow],
    adapter: &str,
) -> miette::Result<()> {
    let of = |name: &str| -> Vec<&Row> { rows.iter().filter(|r| r.technique == name).collect() };
    for &name in names {
        let against = spec
            .techniques
            .iter()
            .find(|t| t.name == name)
            .and_then(|t| t.against.as_deref())
            .map_or(Vec::new(), of);
        match chart::technique(out, name, &of(name), &against, adapter) {
            Ok(()) => println!("wrote {}", out.join(format!("{name}.svg")).display()),
            Err(e) => eprintln!("warning: chart of '{name}' not drawn: {e}"),
        }
    }
    match chart::summary(out, rows, adapter) {
        Ok(()) => println!("wrote {}", out.join("summary.svg").display()),
        Err(e) => eprintln!("warning: summary chart not drawn: {e}"),
    }
    let summary = out.join("summary.md");
    let text = summary_markdown(rows, adapter, spec) + &cases_markdown(case_rows);
    std::fs::write(&summary, text).into_diagnostic()?;
    println!("wrote {}", summary.display());
    print_table(rows);
    Ok(())
}

/// `dir`'s results.csv, or no rows when it has none.
fn read_rows(dir: &Path) -> miette::Result<Vec<Row>> {
    let path = dir.join("results.csv");
    match std::fs::read_to_string(&path) {
        Ok(text) => from_csv(&text).map_err(|e| miette!("{}: {e}", path.display())),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(Vec::new()),
        Err(e) => Err(miette!("cannot read {}: {e}", path.display())),
    }
}

/// `dir`'s cases.csv, or none when it has none.
fn read_cases(dir: &Path, spec: &Spec) -> miette::Result<Vec<CaseRow>> {
    let path = dir.join("cases.csv");
    match std::fs::read_to_string(&path) {
        Ok(text) => cases_from_csv(&text, spec).map_err(|e| miette!("{}: {e}", path.display())),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(Vec::new()),
        Err(e) => Err(miette!("cannot read {}: {e}", path.display())),
    }
}

/// The adapter `dir`'s summary.md names on its first line ([`summary_markdown`]).
fn summary_adapter(dir: &Path, spec: &Spec) -> Option<String> {
    let text = std::fs::read_to_string(dir.join("summary.md")).ok()?;
    output::adapter_of_summary(text.lines().next()?, spec)
}

/// The kept rows with the new ones: a technique run now has only its new rows, in the spec's
/// order, then the kept rows of techniques the spec no longer has.
fn merge_rows(spec: &Spec, kept: Vec<Row>, new: Vec<Row>) -> Vec<Row> {
    let ran = |name: &str| new.iter().any(|r| r.technique == name);
    let (mut merged, mut rest) = (Vec::new(), kept);
    for technique in &spec.techniques {
        let source = match ran(&technique.name) {
            true => &new,
            false => &rest,
        };
        merged.extend(
            source
                .iter()
                .filter(|r| r.technique == technique.name)
                .cloned(),
        );
        rest.retain(|r| r.technique != technique.name);
    }
    merged.extend(rest);
    merged
}

/// The kept cases with the new ones in place of theirs, new cases last.
fn merge_cases(kept: Vec<CaseRow>, new: Vec<CaseRow>) -> Vec<CaseRow> {
    let mut merged = kept;
    for row in new {
        match merged.iter().position(|k| k.case == row.case) {
            Some(i) => merged[i] = row,
            None => merged.push(row),
        }
    }
    merged
}

fn technique_rows(
    technique: &Technique,
    points: &[Point],
    measured: &[Measured],
) -> miette::Result<Vec<Row>> {
    let mut rows: Vec<Row> = Vec::new();
    for (point, result) in points.iter().zip(measured) {
        let fail = |e: String| miette!("technique '{}' = {}: {e}", technique.name, point.value);
        let error = ImageError::between(&result.images, &measured[0].images).map_err(fail)?;
        let term = match technique.term {
            Some(_) => Some(ImageError::between(&result.terms, &measured[0].terms).map_err(fail)?),
            None => None,
        };
        let untimed = point.is_reference && technique.untimed_reference;
        rows.push(Row {
            technique: technique.name.clone(),
            knob: technique.knob.name(),
            value: point.value.clone(),
            gpu_ms: result.gpu_ms.filter(|_| !untimed),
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
    let error = ImageError::between(&production.images, &reference.images).map_err(fail)?;
    let term_error = ImageError::between(&production.terms, &reference.terms).map_err(fail)?;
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
        bound: case.bound,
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
    /// The FLIP mean the case is held under, if it states one.
    pub bound: Option<f64>,
}
