//! `fgc sweep` end to end on the adapter: the CSV and the charts drawn from it agree; `--merge`
//! keeps what it did not run and `--charts-only` redraws the charts from the CSV.

#[macro_use]
mod common;

use common::{fgc, text};
use fg_passes::Gpu;

/// A CSV line's fields (the tiny sweep's values hold no commas or quotes).
fn fields(line: &str) -> Vec<&str> {
    line.split(',').collect()
}

fn sweep_writes_a_csv_whose_rows_match_its_charts(_: &Gpu) {
    let out = std::env::temp_dir().join(format!("fgc-sweep-tiny-{}", std::process::id()));
    let output = fgc(&[
        "sweep",
        "tests/sweeps/tiny.ron",
        "--out",
        out.to_str().unwrap(),
    ]);
    let (stdout, stderr) = text(&output);
    assert!(output.status.success(), "{stdout}\n{stderr}");
    let csv = std::fs::read_to_string(out.join("results.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next(),
        Some(
            "technique,knob,value,gpu_ms,frame_gpu_ms,flip_mean,flip_p99,psnr,is_reference,is_default,pareto,knee,term_flip_mean,term_psnr"
        )
    );
    let rows: Vec<Vec<&str>> = lines.map(fields).collect();
    // The reference, the default (8, not among the values) and the two values.
    let values: Vec<&str> = rows.iter().map(|r| r[2]).collect();
    assert_eq!(values, ["reference", "8", "2", "24"]);
    let flag = |r: &Vec<&str>, i: usize| r[i] == "1";
    assert_eq!(rows.iter().filter(|r| flag(r, 8)).count(), 1, "{csv}");
    assert_eq!(
        rows.iter()
            .filter(|r| flag(r, 9))
            .map(|r| r[2])
            .collect::<Vec<_>>(),
        ["8"]
    );
    let reference = &rows[0];
    assert_eq!(
        (reference[5], reference[6], reference[7]),
        ("0.00000", "0.00000", "inf")
    );
    // Every other point differs from the reference, and the front is the one the CSV implies.
    let points: Vec<(f64, f64)> = rows
        .iter()
        .map(|r| (r[3].parse().unwrap(), r[5].parse().unwrap()))
        .collect();
    assert!(points[1..].iter().all(|&(_, flip)| flip > 0.0), "{csv}");
    // The AO term itself, read through the term view, differs more than the lit image does.
    assert_eq!((reference[12], reference[13]), ("0.00000", "inf"));
    for row in &rows[1..] {
        let (image, term): (f64, f64) = (row[5].parse().unwrap(), row[12].parse().unwrap());
        assert!(
            term > image,
            "term error {term} should exceed the image's {image}: {row:?}"
        );
    }
    for (row, &(ms, flip)) in rows.iter().zip(&points) {
        let beaten = points
            .iter()
            .any(|&(m, f)| m <= ms && f <= flip && (m < ms || f < flip));
        assert_eq!(flag(row, 10), !beaten, "pareto of {row:?} in\n{csv}");
    }
    // The chart labels each point once, the default and the reference as such, and names the
    // adapter on its axis.
    let svg = std::fs::read_to_string(out.join("ssao.svg")).unwrap();
    let document = roxmltree::Document::parse(&svg).unwrap();
    let texts: Vec<String> = document
        .descendants()
        .filter(|n| n.has_tag_name("text"))
        .map(|n| n.text().unwrap_or("").trim().to_string())
        .collect();
    assert!(
        rows.iter().filter(|r| flag(r, 11)).all(|r| flag(r, 10)),
        "the knee is on the front"
    );
    let labels = rows
        .iter()
        .map(|r| match (flag(r, 8), flag(r, 9), flag(r, 11)) {
            (true, _, _) => "reference".to_string(),
            (_, true, knee) => format!("{} (default{})", r[2], if knee { ", knee" } else { "" }),
            (_, false, true) => format!("{} (knee)", r[2]),
            _ => r[2].to_string(),
        });
    for label in labels {
        assert_eq!(
            texts.iter().filter(|t| **t == label).count(),
            1,
            "label {label} in {texts:?}"
        );
    }
    assert!(
        texts.iter().any(|t| t.starts_with("GPU ms per frame")),
        "{texts:?}"
    );
    assert!(texts.iter().any(|t| t == "Pareto front"), "{texts:?}");
    let circles = document
        .descendants()
        .filter(|n| n.has_tag_name("circle"))
        .count();
    assert_eq!(circles, rows.len(), "one marker a row");
    // The case: its row, and the default, reference and FLIP map of the image and the term.
    let cases = std::fs::read_to_string(out.join("cases.csv")).unwrap();
    let case: Vec<&str> = cases.lines().nth(1).map(fields).unwrap();
    assert_eq!((case[0], case[1]), ("ssao_wide_radius", "ssao"), "{cases}");
    assert!(case[4].parse::<f64>().unwrap() > 0.0, "{cases}");
    for what in [
        "default",
        "reference",
        "flip",
        "term.default",
        "term.reference",
        "term.flip",
    ] {
        let file = format!("cases/ssao_wide_radius.{what}.png");
        assert!(out.join(&file).is_file(), "{file} missing");
    }
    let summary = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(summary.contains("| ssao_wide_radius | ssao |"), "{summary}");
    for file in [
        "ssao.png",
        "summary.svg",
        "summary.png",
        "images/ssao.reference.camera20.png",
        "images/ssao.reference.camera20.term.png",
    ] {
        assert!(out.join(file).is_file(), "{file} missing");
    }
    let _ = std::fs::remove_dir_all(&out);
}

/// `--merge` keeps the rows and cases of what it did not run, and `--charts-only` redraws every
/// chart and summary.md from the CSVs byte for byte as the sweep drew them.
fn merged_rows_are_kept_and_charts_redraw_from_the_csv_as_drawn(_: &Gpu) {
    let out = std::env::temp_dir().join(format!("fgc-sweep-merge-{}", std::process::id()));
    std::fs::create_dir_all(&out).unwrap();
    let arg = |path: &std::path::Path| path.to_str().unwrap().to_string();
    let dir = arg(&out);
    // Nothing to draw yet: refused, naming the file.
    let output = fgc(&[
        "sweep",
        "tests/sweeps/tiny.ron",
        "--out",
        &dir,
        "--charts-only",
    ]);
    let (_, stderr) = text(&output);
    assert!(!output.status.success());
    assert!(
        stderr.contains("results.csv has no rows to draw"),
        "{stderr}"
    );
    // A study with a technique and a case the tiny sweep does not run.
    let header = std::fs::read_to_string("docs/results/results.csv").unwrap();
    let header = header.lines().next().unwrap();
    let kept = [
        "kept,kept.knob,reference,50.0000,80.0000,0.00000,0.00000,inf,1,0,1,0,,",
        "kept,kept.knob,\"(1, 2)\",10.0000,40.0000,0.01000,0.10000,40.000,0,1,1,1,,",
    ];
    std::fs::write(
        out.join("results.csv"),
        format!("{header}\n{}\n", kept.join("\n")),
    )
    .unwrap();
    let kept_case = "kept_case,kept,10.0000,50.0000,0.02000,0.20000,30.000,,0.05000";
    std::fs::write(
        out.join("cases.csv"),
        format!(
            "case,technique,gpu_ms,reference_gpu_ms,flip_mean,flip_p99,psnr,term_flip_mean,bound\n{kept_case}\n"
        ),
    )
    .unwrap();
    let output = fgc(&[
        "sweep",
        "tests/sweeps/tiny.ron",
        "--out",
        &dir,
        "--merge",
        "--images",
        "none",
    ]);
    let (stdout, stderr) = text(&output);
    assert!(output.status.success(), "{stdout}\n{stderr}");
    let csv = std::fs::read_to_string(out.join("results.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    // The technique run first (the spec's order), then the kept rows as they were.
    assert_eq!(lines.len(), 1 + 4 + 2, "{csv}");
    assert!(lines[1..5].iter().all(|l| l.starts_with("ssao,")), "{csv}");
    assert_eq!(lines[5..], kept, "{csv}");
    let cases = std::fs::read_to_string(out.join("cases.csv")).unwrap();
    let case_lines: Vec<&str> = cases.lines().collect();
    assert_eq!(case_lines.len(), 3, "{cases}");
    assert_eq!(case_lines[1], kept_case);
    assert!(
        case_lines[2].starts_with("ssao_wide_radius,ssao,"),
        "{cases}"
    );
    let summary = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(
        summary.contains("| kept | `kept.knob` | `(1, 2)` | 10.000 | 0.0100 | 50.000 |"),
        "{summary}"
    );
    assert!(
        summary.contains("| kept_case | kept | 0.0200 | 0.05 |"),
        "{summary}"
    );
    assert!(
        !out.join("kept.svg").exists(),
        "a merge draws only what it ran"
    );
    // Redrawn from the CSVs: the same files, and the kept technique's chart too.
    let drawn = [
        "ssao.svg",
        "ssao.png",
        "summary.svg",
        "summary.png",
        "summary.md",
    ]
    .map(|file| (file, std::fs::read(out.join(file)).unwrap()));
    for (file, bytes) in &drawn {
        match *file {
            // The adapter's line is kept: --charts-only reads the adapter there.
            "summary.md" => {
                let first = String::from_utf8_lossy(bytes)
                    .lines()
                    .next()
                    .unwrap()
                    .to_string();
                std::fs::write(out.join(file), first + "\n").unwrap();
            }
            _ => std::fs::remove_file(out.join(file)).unwrap(),
        }
    }
    let output = fgc(&[
        "sweep",
        "tests/sweeps/tiny.ron",
        "--out",
        &dir,
        "--charts-only",
    ]);
    let (stdout, stderr) = text(&output);
    assert!(output.status.success(), "{stdout}\n{stderr}");
    assert!(!stderr.contains("adapter:"), "no device made: {stderr}");
    for (file, bytes) in &drawn {
        let redrawn = std::fs::read(out.join(file)).unwrap();
        assert!(redrawn == *bytes, "{file} redrawn from the CSV differs");
    }
    let svg = std::fs::read_to_string(out.join("kept.svg")).unwrap();
    assert!(svg.contains("(1, 2) (default, knee)"), "{svg}");
    let summary_svg = std::fs::read_to_string(out.join("summary.svg")).unwrap();
    let document = roxmltree::Document::parse(&summary_svg).unwrap();
    let names: Vec<&str> = document
        .descendants()
        .filter(|n| n.has_tag_name("text"))
        .filter_map(|n| n.text().map(str::trim))
        .collect();
    for name in ["ssao", "kept"] {
        assert_eq!(names.iter().filter(|t| **t == name).count(), 1, "{names:?}");
    }
    let _ = std::fs::remove_dir_all(&out);
}

fn sweep_names_a_misspelt_pass_before_rendering(_: &Gpu) {
    let dir = std::env::temp_dir().join(format!("fgc-sweep-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let spec = std::fs::read_to_string("tests/sweeps/tiny.ron")
        .unwrap()
        .replace("knob: (pass: \"ssao\"", "knob: (pass: \"ssoa\"")
        .replace(
            "frames/doom.ron",
            &format!("{}/frames/doom.ron", env!("CARGO_MANIFEST_DIR")),
        );
    let path = dir.join("bad.ron");
    std::fs::write(&path, spec).unwrap();
    let output = fgc(&[
        "sweep",
        path.to_str().unwrap(),
        "--out",
        dir.join("out").to_str().unwrap(),
    ]);
    let (stdout, stderr) = text(&output);
    let _ = std::fs::remove_dir_all(&dir);
    assert!(!output.status.success(), "{stdout}\n{stderr}");
    assert!(
        stderr.contains("technique 'ssao': no pass 'ssoa' in the frame"),
        "{stderr}"
    );
    assert!(
        !stderr.contains("adapter:"),
        "failed before making a device: {stderr}"
    );
}

gpu_tests!(
    sweep_writes_a_csv_whose_rows_match_its_charts,
    merged_rows_are_kept_and_charts_redraw_from_the_csv_as_drawn,
    sweep_names_a_misspelt_pass_before_rendering,
);
