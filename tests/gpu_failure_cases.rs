//! Every failure case of the frame held under its bound: `fgc sweep tests/sweeps/cases.ron
//! --cases` renders each case's default and its technique's reference and fails when a case's
//! FLIP mean is above the bound the file states beside it (what breaks, and by how much, is in
//! the file). Also: a case over its bound fails the run, naming the case.

#[macro_use]
mod common;

use common::{fgc, text};
use fg_passes::Gpu;

const CASES: [&str; 7] = [
    "taa_fast_motion",
    "ssr_edges_and_occluders",
    "ssao_silhouettes",
    "pcf_grazing",
    "particles_filling_the_screen",
    "light_at_the_near_plane",
    "resolution_changing_every_frame",
];

fn out_dir(tag: &str) -> std::path::PathBuf {
    std::env::temp_dir().join(format!("fgc-cases-{tag}-{}", std::process::id()))
}

fn every_failure_case_stays_under_its_bound(_: &Gpu) {
    let out = out_dir("all");
    let output = fgc(&[
        "sweep",
        "tests/sweeps/cases.ron",
        "--cases",
        "--out",
        out.to_str().unwrap(),
    ]);
    let (stdout, stderr) = text(&output);
    eprintln!("{stdout}");
    assert!(output.status.success(), "{stdout}\n{stderr}");
    let csv = std::fs::read_to_string(out.join("cases.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next(),
        Some("case,technique,gpu_ms,reference_gpu_ms,flip_mean,flip_p99,psnr,term_flip_mean,bound")
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(
        rows.iter().map(|r| r[0]).collect::<Vec<_>>(),
        CASES,
        "{csv}"
    );
    for row in &rows {
        let (flip, bound): (f64, f64) = (row[4].parse().unwrap(), row[8].parse().unwrap());
        assert!(flip <= bound, "{}: {flip} over {bound}", row[0]);
    }
    // --cases writes no technique outputs.
    assert!(!out.join("results.csv").exists());
    // The near-plane light: the cluster lists are exact, so clustered equals brute force.
    let near = rows
        .iter()
        .find(|r| r[0] == "light_at_the_near_plane")
        .unwrap();
    assert_eq!(near[4], "0.00000", "{csv}");
}

/// The same run with one bound tightened below what its case measures fails, naming the case.
fn a_case_over_its_bound_fails_the_sweep(_: &Gpu) {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let spec = std::fs::read_to_string(root.join("tests/sweeps/cases.ron")).unwrap();
    // Only the cheapest case, its bound below any error it can have.
    let start = spec
        .find("        Case(\n            name: \"pcf_grazing\"")
        .unwrap();
    let end = start + spec[start..].find("        ),\n").unwrap() + "        ),\n".len();
    let case = spec[start..end].to_string();
    let bound_at = case.find("bound: ").unwrap();
    let bound_end = bound_at + case[bound_at..].find(',').unwrap();
    let strict = format!("{}bound: 0.0{}", &case[..bound_at], &case[bound_end..]);
    let cases_start = spec.find("    cases: [\n").unwrap() + "    cases: [\n".len();
    let cases_end = spec.rfind("    ],\n)").unwrap();
    let mut text_spec = spec.clone();
    text_spec.replace_range(cases_start..cases_end, &strict);
    let path = std::env::temp_dir().join(format!("fgc-cases-strict-{}.ron", std::process::id()));
    std::fs::write(&path, text_spec).unwrap();
    let out = out_dir("strict");
    let output = fgc(&[
        "sweep",
        path.to_str().unwrap(),
        "--cases",
        "--out",
        out.to_str().unwrap(),
    ]);
    let _ = std::fs::remove_file(&path);
    let (stdout, stderr) = text(&output);
    assert!(!output.status.success(), "{stdout}\n{stderr}");
    assert!(
        stderr.contains("case 'pcf_grazing': FLIP mean") && stderr.contains("over its bound 0"),
        "{stderr}"
    );
}

gpu_tests!(
    every_failure_case_stays_under_its_bound,
    a_case_over_its_bound_fails_the_sweep,
);
