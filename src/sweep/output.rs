//! What a sweep writes besides its charts: results.csv, cases.csv, summary.md, the images and
//! the table printed at the end.

use std::path::Path;

use miette::IntoDiagnostic;

use super::measure::Measured;
use super::spec::Spec;
use super::{CaseRow, Row};

/// Per technique: its default, its reference and its knee, in one table (RESULTS.md quotes it).
pub fn summary_markdown(rows: &[Row], adapter: &str, spec: &Spec) -> String {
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

pub fn cases_csv(rows: &[CaseRow]) -> String {
    let mut out = String::from(
        "case,technique,gpu_ms,reference_gpu_ms,flip_mean,flip_p99,psnr,term_flip_mean,bound\n",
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
            psnr_text(r.psnr),
            opt(r.term_flip_mean, 5),
            opt(r.bound, 5),
        ];
        out.push_str(&fields.join(","));
        out.push('\n');
    }
    out
}

/// One case on one line, for the terminal: its error against its bound.
pub fn case_line(r: &CaseRow) -> String {
    let verdict = match r.bound {
        Some(bound) if r.flip_mean <= bound => format!("within its bound {bound}"),
        Some(bound) => format!("OVER its bound {bound}"),
        None => "no bound".into(),
    };
    format!(
        "case {} ({}): FLIP mean {:.5}, p99 {:.4}, PSNR {:.2} dB; {verdict}",
        r.case, r.technique, r.flip_mean, r.flip_p99, r.psnr
    )
}

pub fn cases_markdown(rows: &[CaseRow]) -> String {
    if rows.is_empty() {
        return String::new();
    }
    let mut out = String::from(
        "\n| case | technique | FLIP mean | bound | FLIP p99 | PSNR | term FLIP | what breaks |\n|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        out.push_str(&format!(
            "| {} | {} | {:.4} | {} | {:.4} | {:.2} | {} | {} |\n",
            r.case,
            r.technique,
            r.flip_mean,
            r.bound.map_or("none".into(), |v| format!("{v}")),
            r.flip_p99,
            r.psnr,
            r.term_flip_mean.map_or("n/a".into(), |v| format!("{v:.4}")),
            r.about
        ));
    }
    out
}

/// `DIR/images/<technique>.<value>.camera<c>.png` (and `.term.png`) at each of `cameras`.
pub fn save_images(
    dir: &Path,
    row: &Row,
    cameras: &[u64],
    measured: &Measured,
) -> miette::Result<()> {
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

pub fn to_csv(rows: &[Row]) -> String {
    let mut out = String::from(CSV_HEADER);
    out.push('\n');
    let ms = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v:.4}"));
    for r in rows {
        let fields = [
            quoted(&r.technique),
            quoted(&r.knob),
            quoted(&r.value),
            ms(r.gpu_ms),
            ms(r.frame_gpu_ms),
            format!("{:.5}", r.flip_mean),
            format!("{:.5}", r.flip_p99),
            psnr_text(r.psnr),
            u8::from(r.is_reference).to_string(),
            u8::from(r.is_default).to_string(),
            u8::from(r.pareto).to_string(),
            u8::from(r.knee).to_string(),
            r.term_flip_mean
                .map_or(String::new(), |v| format!("{v:.5}")),
            r.term_psnr.map_or(String::new(), psnr_text),
        ];
        out.push_str(&fields.join(","));
        out.push('\n');
    }
    out
}

/// PSNR in dB for a CSV: `inf` for identical images.
fn psnr_text(psnr: f64) -> String {
    if psnr.is_finite() {
        format!("{psnr:.3}")
    } else {
        "inf".into()
    }
}

/// A CSV field, quoted when it holds a comma or a quote (values such as `(16, 8, 24)`).
pub fn quoted(field: &str) -> String {
    if field.contains([',', '"', '\n']) {
        format!("\"{}\"", field.replace('"', "\"\""))
    } else {
        field.to_string()
    }
}

pub fn print_table(rows: &[Row]) {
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
