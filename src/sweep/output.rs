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

/// The adapter named by summary.md's first line, as [`summary_markdown`] writes it for `spec`.
pub fn adapter_of_summary(line: &str, spec: &Spec) -> Option<String> {
    let (w, h) = spec.resolution;
    let start = format!("{} at {w}x{h} on ", spec.frame.display());
    let rest = line.strip_prefix(&start)?;
    let end = rest.rfind(", cameras [")?;
    Some(rest[..end].to_string())
}

pub const CASES_HEADER: &str =
    "case,technique,gpu_ms,reference_gpu_ms,flip_mean,flip_p99,psnr,term_flip_mean,bound";

pub fn cases_csv(rows: &[CaseRow]) -> String {
    let mut out = format!("{CASES_HEADER}\n");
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

/// The rows of a results.csv [`to_csv`] wrote: `fgc sweep --charts-only` and `--merge` draw and
/// keep what it holds, and the sweep itself draws its charts from the file it wrote.
pub fn from_csv(text: &str) -> Result<Vec<Row>, String> {
    let mut rows = Vec::new();
    for record in records(text, CSV_HEADER, "results.csv")? {
        let record = record?;
        let [
            technique,
            knob,
            value,
            gpu_ms,
            frame_gpu_ms,
            flip_mean,
            flip_p99,
            psnr,
            is_reference,
            is_default,
            pareto,
            knee,
            term_flip_mean,
            term_psnr,
        ] = &record.fields[..]
        else {
            return Err(record.error(format!("{} fields, expected 14", record.fields.len())));
        };
        rows.push(Row {
            technique: technique.clone(),
            knob: knob.clone(),
            value: value.clone(),
            gpu_ms: record.optional(gpu_ms)?,
            frame_gpu_ms: record.optional(frame_gpu_ms)?,
            flip_mean: record.number(flip_mean)?,
            flip_p99: record.number(flip_p99)?,
            psnr: record.number(psnr)?,
            term_flip_mean: record.optional(term_flip_mean)?,
            term_psnr: record.optional(term_psnr)?,
            is_reference: record.flag(is_reference)?,
            is_default: record.flag(is_default)?,
            pareto: record.flag(pareto)?,
            knee: record.flag(knee)?,
        });
    }
    Ok(rows)
}

/// The cases of a cases.csv [`cases_csv`] wrote; each case's `about` is the spec's (the CSV does
/// not keep it), empty for a case the spec no longer has.
pub fn cases_from_csv(text: &str, spec: &Spec) -> Result<Vec<CaseRow>, String> {
    let mut rows = Vec::new();
    for record in records(text, CASES_HEADER, "cases.csv")? {
        let record = record?;
        let [
            case,
            technique,
            gpu_ms,
            reference_gpu_ms,
            flip_mean,
            flip_p99,
            psnr,
            term,
            bound,
        ] = &record.fields[..]
        else {
            return Err(record.error(format!("{} fields, expected 9", record.fields.len())));
        };
        let about = spec.cases.iter().find(|c| &c.name == case);
        rows.push(CaseRow {
            case: case.clone(),
            technique: technique.clone(),
            about: about.map_or(String::new(), |c| c.about.clone()),
            gpu_ms: record.optional(gpu_ms)?,
            reference_gpu_ms: record.optional(reference_gpu_ms)?,
            flip_mean: record.number(flip_mean)?,
            flip_p99: record.number(flip_p99)?,
            psnr: record.number(psnr)?,
            term_flip_mean: record.optional(term)?,
            bound: record.optional(bound)?,
        });
    }
    Ok(rows)
}

/// One data line of a CSV this module wrote: its fields, and the line number errors name.
struct Record {
    line: usize,
    fields: Vec<String>,
}

impl Record {
    fn error(&self, message: String) -> String {
        format!("line {}: {message}", self.line)
    }

    fn number(&self, field: &str) -> Result<f64, String> {
        field
            .parse::<f64>()
            .map_err(|_| self.error(format!("'{field}' is not a number")))
    }

    /// Empty is `None`.
    fn optional(&self, field: &str) -> Result<Option<f64>, String> {
        match field.is_empty() {
            true => Ok(None),
            false => self.number(field).map(Some),
        }
    }

    fn flag(&self, field: &str) -> Result<bool, String> {
        match field {
            "0" => Ok(false),
            "1" => Ok(true),
            _ => Err(self.error(format!("'{field}' is not 0 or 1"))),
        }
    }
}

/// The non-empty lines after `text`'s header, which must be `header` (`file` names it).
fn records<'a>(
    text: &'a str,
    header: &str,
    file: &str,
) -> Result<impl Iterator<Item = Result<Record, String>> + 'a, String> {
    let mut lines = text.lines();
    if lines.next() != Some(header) {
        return Err(format!("the first line is not {file}'s header ({header})"));
    }
    Ok(lines
        .enumerate()
        .filter(|(_, l)| !l.is_empty())
        .map(|(n, line)| {
            let line_number = n + 2;
            csv_fields(line)
                .map(|fields| Record {
                    line: line_number,
                    fields,
                })
                .map_err(|e| format!("line {line_number}: {e}"))
        }))
}

/// One CSV line's fields, a quoted field's doubled quotes made one ([`quoted`] inverted).
fn csv_fields(line: &str) -> Result<Vec<String>, String> {
    let (mut fields, mut field) = (Vec::new(), String::new());
    let mut chars = line.chars().peekable();
    let mut in_quotes = false;
    while let Some(c) = chars.next() {
        match (c, in_quotes) {
            ('"', false) if field.is_empty() => in_quotes = true,
            ('"', true) if chars.peek() == Some(&'"') => {
                field.push('"');
                chars.next();
            }
            ('"', true) => in_quotes = false,
            (',', false) => fields.push(std::mem::take(&mut field)),
            _ => field.push(c),
        }
    }
    if in_quotes {
        return Err("a quoted field is not closed".into());
    }
    fields.push(field);
    Ok(fields)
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
        // Read back, the same rows: what --charts-only draws is what the sweep wrote.
        let back = from_csv(&csv).unwrap();
        assert_eq!(to_csv(&back), csv);
        assert_eq!(back[0].value, "(16, 8, 24)");
        assert_eq!(back[0].psnr, f64::INFINITY);
        assert_eq!((back[0].gpu_ms, back[0].frame_gpu_ms), (Some(1.5), None));
    }

    #[test]
    fn a_broken_csv_is_refused_with_its_line() {
        let header = format!("{CSV_HEADER}\n");
        assert!(from_csv("technique,knob\n").unwrap_err().contains("header"));
        let short = from_csv(&format!("{header}ssao,ssao.samples,8\n")).unwrap_err();
        assert!(short.contains("line 2: 3 fields, expected 14"), "{short}");
        let text = format!("{header}ssao,ssao.samples,8,x,,0,0,inf,0,1,1,0,,\n");
        let error = from_csv(&text).unwrap_err();
        assert!(error.contains("line 2: 'x' is not a number"), "{error}");
        let open = from_csv(&format!("{header}\"ssao,b\n")).unwrap_err();
        assert!(open.contains("not closed"), "{open}");
        assert_eq!(
            csv_fields("a,\"b, \"\"c\"\"\",").unwrap(),
            ["a", "b, \"c\"", ""]
        );
    }
}
