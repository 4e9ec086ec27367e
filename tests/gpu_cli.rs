//! The `fgc` binary running frames on the adapter (the GPU-free commands are tests/cli.rs).

#[macro_use]
mod common;

use common::{fgc, text};
use fg_passes::Gpu;

fn run_refuses_a_kind_the_pass_library_does_not_have(_: &Gpu) {
    let out = std::env::temp_dir().join(format!("fgc-cli-unknown-{}", std::process::id()));
    let output = fgc(&[
        "run",
        "tests/frames/unknown_kind.ron",
        "--frames",
        "1",
        "--out",
        out.to_str().unwrap(),
    ]);
    let (stdout, stderr) = text(&output);
    let _ = std::fs::remove_dir_all(&out);
    assert!(!output.status.success(), "{stdout}\n{stderr}");
    assert!(
        stderr.contains("pass 'paint' has kind 'not_in_the_library', which the pass library does not have (it has: lights,"),
        "{stderr}"
    );
}

/// The report's figures agree for any `--frames`, whole repetitions of the schedule or not: the
/// first frame apart, the steady serial time the sum of the passes' steady means, two queues no
/// slower than one.
fn run_reports_first_and_steady_frames_that_agree_for_any_frame_count(_: &Gpu) {
    for frames in [1u64, 2, 4, 7] {
        let out =
            std::env::temp_dir().join(format!("fgc-cli-steady-{}-{frames}", std::process::id()));
        let output = fgc(&[
            "run",
            "frames/minimal.ron",
            "--resolution",
            "64x36",
            "--frames",
            &frames.to_string(),
            "--out",
            out.to_str().unwrap(),
        ]);
        let (stdout, stderr) = text(&output);
        assert!(output.status.success(), "{stdout}\n{stderr}");
        let report: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(out.join("minimal.report.json")).unwrap(),
        )
        .unwrap();
        let _ = std::fs::remove_dir_all(&out);
        assert_eq!(report["format"], "fgc-run/2");
        assert_eq!(report["frames_rendered"], frames);
        let time = &report["frame_time"];
        assert_eq!(time["steady_frames"], frames - 1);
        let passes = report["passes"].as_array().unwrap();
        assert!(
            passes.iter().all(|p| p["first_frame_ms"].is_f64()),
            "{passes:?}"
        );
        if frames == 1 {
            assert!(time["steady_gpu_ms"].is_null() && time["simulated_two_queue_ms"].is_null());
            assert!(passes.iter().all(|p| p["steady_ms"].is_null()));
            continue;
        }
        let steady: f64 = passes
            .iter()
            .map(|p| p["steady_ms"].as_f64().unwrap())
            .sum();
        let serial = time["steady_gpu_ms"].as_f64().unwrap();
        let two_queue = time["simulated_two_queue_ms"].as_f64().unwrap();
        let simulated_serial = time["simulated_serial_ms"].as_f64().unwrap();
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * a.abs().max(1.0);
        assert!(
            close(serial, steady),
            "{frames} frames: serial {serial}, passes sum to {steady}"
        );
        assert!(close(serial, simulated_serial), "{frames} frames: {time}");
        assert!(
            two_queue <= serial * (1.0 + 1e-9),
            "{frames} frames: {time}"
        );
        let rows: f64 = report["talk_rows"]
            .as_array()
            .unwrap()
            .iter()
            .filter_map(|row| row["steady_ms"].as_f64())
            .sum();
        assert!(
            close(rows, serial),
            "{frames} frames: the talk's rows sum to {rows}, not {serial}"
        );
    }
}

/// `fgc view --report` reads the report `fgc run` writes (not one made up in its format).
fn view_sizes_blocks_by_the_report_fgc_run_writes(_: &Gpu) {
    let out = std::env::temp_dir().join(format!("fgc-cli-view-report-{}", std::process::id()));
    let dir = out.to_str().unwrap();
    let run = fgc(&[
        "run",
        "frames/minimal.ron",
        "--resolution",
        "64x36",
        "--frames",
        "2",
        "--out",
        dir,
    ]);
    assert!(run.status.success(), "{:?}", text(&run));
    let page = out.join("minimal.html");
    let report = out.join("minimal.report.json");
    let view = fgc(&[
        "view",
        "frames/minimal.ron",
        "--out",
        page.to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
    ]);
    let html = std::fs::read_to_string(&page).unwrap_or_default();
    let _ = std::fs::remove_dir_all(&out);
    assert!(view.status.success(), "{:?}", text(&view));
    assert!(
        html.contains("minimal.report.json"),
        "the page names the report it was sized by"
    );
}

/// `fgc run --gpu-budget` on doom.ron (96x54, 5 frames): a budget no frame meets drives the
/// scale down to 0.5 and holds it there; one every frame meets keeps 1. The report has a step a
/// frame, each rendering the scale the one before chose.
fn run_gpu_budget_drives_the_scale_from_the_measured_time(_: &Gpu) {
    let steps = |budget: &str| {
        let out =
            std::env::temp_dir().join(format!("fgc-cli-budget-{}-{budget}", std::process::id()));
        let output = fgc(&[
            "run",
            "frames/doom.ron",
            "--resolution",
            "96x54",
            "--frames",
            "5",
            "--gpu-budget",
            budget,
            "--out",
            out.to_str().unwrap(),
        ]);
        let (stdout, stderr) = text(&output);
        assert!(output.status.success(), "{stdout}\n{stderr}");
        let report: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("doom.report.json")).unwrap())
                .unwrap();
        let _ = std::fs::remove_dir_all(&out);
        let steps = report["scale_steps"].as_array().unwrap().clone();
        assert_eq!(steps.len(), 5, "{steps:?}");
        for (k, pair) in steps.windows(2).enumerate() {
            assert_eq!(pair[0]["frame"], k as u64);
            assert_eq!(pair[1]["scale"], pair[0]["next_scale"], "{steps:?}");
        }
        assert!(
            steps.iter().all(|s| s["gpu_ms"].as_f64().unwrap() > 0.0),
            "{steps:?}"
        );
        (steps, report["render_scale"].clone())
    };
    let (tight, render_scale) = steps("0.001");
    // The first frame (once-only work) is not fed: frame 1 still renders at 1.
    assert_eq!(tight[1]["scale"], 1.0, "{tight:?}");
    assert!(tight[1]["next_scale"].as_f64().unwrap() < 1.0, "{tight:?}");
    assert_eq!(tight[4]["scale"], 0.5, "{tight:?}");
    assert_eq!(render_scale, serde_json::json!([0.5, 0.5]));
    let (loose, render_scale) = steps("1000000");
    assert!(loose.iter().all(|s| s["next_scale"] == 1.0), "{loose:?}");
    assert_eq!(render_scale, serde_json::json!([1.0, 1.0]));
}

gpu_tests!(
    run_gpu_budget_drives_the_scale_from_the_measured_time,
    run_refuses_a_kind_the_pass_library_does_not_have,
    view_sizes_blocks_by_the_report_fgc_run_writes,
    run_reports_first_and_steady_frames_that_agree_for_any_frame_count,
);
