//! `fgc view` pages in headless Chromium. The page writes a self-check into its DOM after its
//! first draw (every block and heap rectangle it drew, with positions; its render time; any
//! error it caught); these tests load the page with `--dump-dom` and hold that record against
//! the schedule, computed here independently: one block per submission at its simulated span,
//! heap rectangles at the contract's offsets and bytes over each instance's accesses, culled
//! passes listed, no console output. One test takes a screenshot; one renders the 10,000-pass
//! random frame within the issue's two seconds.
//!
//! Needs Chromium (Debian's `chromium`; .ci/run installs it; `FGC_CHROMIUM` names another
//! binary). Without one the tests fail saying how to get it, unless `FGC_SKIP_BROWSER=1`: then
//! each is reported ignored (as `FGC_SKIP_GPU=1` does for the GPU tests), never passed.

use std::path::{Path, PathBuf};
use std::process::Command;

mod common;

use serde_json::Value;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// Chromium: FGC_CHROMIUM, or the first of its names on PATH.
fn find_browser() -> Option<PathBuf> {
    std::env::var_os("FGC_CHROMIUM")
        .map(PathBuf::from)
        .or_else(|| {
            let path = std::env::var_os("PATH")?;
            std::env::split_paths(&path)
                .flat_map(|dir| {
                    ["chromium", "chromium-browser", "google-chrome"].map(|b| dir.join(b))
                })
                .find(|p| p.is_file())
        })
}

fn browser(test: &str) -> PathBuf {
    find_browser().unwrap_or_else(|| {
        panic!(
            "{test} needs headless Chromium: `apt-get install chromium` (or FGC_CHROMIUM=/path/to/it); FGC_SKIP_BROWSER=1 skips the browser tests"
        )
    })
}

fn scratch(test: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("view_page-{test}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn fgc(args: &[&str]) -> String {
    let output = Command::new(env!("CARGO_BIN_EXE_fgc"))
        .args(args)
        .current_dir(ROOT)
        .output()
        .expect("fgc runs");
    assert!(
        output.status.success(),
        "fgc {args:?}: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    String::from_utf8(output.stdout).unwrap()
}

/// Runs headless Chromium on `page` with `extra` flags; its stdout and the console lines it logged.
fn chromium(browser: &Path, dir: &Path, page: &Path, extra: &[&str]) -> (String, Vec<String>) {
    let profile = dir.join("profile");
    let output = Command::new(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--hide-scrollbars",
        ])
        .args([
            "--enable-logging=stderr",
            "--v=0",
            "--window-size=1600,1100",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .args(extra)
        .arg(format!("file://{}", page.canonicalize().unwrap().display()))
        .output()
        .expect("chromium runs");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "chromium failed: {stderr}");
    let console = stderr
        .lines()
        .filter(|l| l.contains(":CONSOLE"))
        .map(str::to_string)
        .collect();
    (
        String::from_utf8_lossy(&output.stdout).into_owned(),
        console,
    )
}

/// The page's self-check, out of the DOM Chromium dumped; no error caught, nothing logged.
fn selfcheck(dom: &str, console: &[String]) -> Value {
    let tag = dom
        .find(r#"id="fgc-selfcheck""#)
        .unwrap_or_else(|| panic!("no self-check in the page: the script did not finish"));
    let at = tag + dom[tag..].find('>').unwrap() + 1;
    let end = at + dom[at..].find("</script>").unwrap();
    let check: Value = serde_json::from_str(&dom[at..end]).expect("self-check is JSON");
    assert_eq!(check["errors"], Value::Array(vec![]), "errors on the page");
    assert!(console.is_empty(), "console output: {console:#?}");
    check
}

fn close(a: f64, b: f64, what: &str) {
    assert!(
        (a - b).abs() <= 0.02 + 1e-6 * b.abs(),
        "{what}: drawn {a}, expected {b}"
    );
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

/// Blocks: one per submission, in its queue's lane, at its simulated span; the detail window
/// draws exactly the blocks and waits that reach into it. Heaps: one rectangle per transient
/// instance, at the contract's offset and bytes, from its first to its last access.
fn check_against_schedule(check: &Value, frame: &Path, gpu_ms: &[f64]) {
    let compiled = fg_graph::compile_file(frame, &fg_graph::Options::default()).unwrap();
    let (graph, schedule) = (&compiled.graph, &compiled.schedule);
    let contract = fg_graph::contract::from_schedule(graph, schedule);
    let timeline = fg_graph::simulate::simulate(graph, schedule, gpu_ms);
    let n = schedule.submissions.len();
    assert_eq!(check["submissions"], n);
    let lanes: Vec<&str> = check["lanes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|l| l.as_str().unwrap())
        .collect();

    let overview = &check["overview"];
    let (left, scale) = (f(&overview["left"]), f(&overview["scale"]));
    let blocks = overview["blocks"].as_array().unwrap();
    assert_eq!(blocks.len(), n, "one block per submission");
    let mut seen = vec![false; n];
    for b in blocks {
        let s = b[0].as_u64().unwrap() as usize;
        assert!(
            !std::mem::replace(&mut seen[s], true),
            "submission {s} drawn twice"
        );
        let sub = &contract.submissions[s];
        assert_eq!(
            lanes[b[1].as_u64().unwrap() as usize],
            sub.queue,
            "lane of #{s}"
        );
        let span = &timeline.spans[s];
        close(
            f(&b[2]),
            left + span.start_ms * scale,
            &format!("x of #{s}"),
        );
        close(
            f(&b[3]),
            (span.end_ms - span.start_ms) * scale,
            &format!("width of #{s}"),
        );
    }

    let detail = &check["detail"];
    let (t0, t1) = (f(&detail["t0"]), f(&detail["t1"]));
    let mut drawn: Vec<usize> = detail["blocks"]
        .as_array()
        .unwrap()
        .iter()
        .map(|b| b.as_u64().unwrap() as usize)
        .collect();
    drawn.sort_unstable();
    let visible: Vec<usize> = (0..n)
        .filter(|&s| timeline.spans[s].end_ms >= t0 && timeline.spans[s].start_ms <= t1)
        .collect();
    assert!(!visible.is_empty());
    assert_eq!(
        drawn, visible,
        "the detail window draws the blocks in [{t0}, {t1}]"
    );
    let mut signallers: std::collections::HashMap<(&str, u32), usize> = Default::default();
    for sub in &contract.submissions {
        if let Some(k) = sub.signal {
            signallers.insert((&sub.queue, k), sub.index);
        }
    }
    let mut waits: Vec<(usize, usize)> = Vec::new();
    for sub in &contract.submissions {
        for w in &sub.waits {
            let from = signallers[&(w.queue.as_str(), w.signal)];
            let (a, b) = (
                timeline.spans[from].end_ms,
                timeline.spans[sub.index].start_ms,
            );
            if a.max(b) >= t0 && a.min(b) <= t1 {
                waits.push((from, sub.index));
            }
        }
    }
    let mut arrows: Vec<(usize, usize)> = detail["waits"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| {
            (
                w[0].as_u64().unwrap() as usize,
                w[1].as_u64().unwrap() as usize,
            )
        })
        .collect();
    arrows.sort_unstable();
    waits.sort_unstable();
    assert_eq!(arrows, waits, "one arrow per wait reaching into the window");

    let heaps = &check["heaps"];
    let (hl, column, height) = (f(&heaps["left"]), f(&heaps["column"]), f(&heaps["height"]));
    let rects = heaps["rects"].as_array().unwrap();
    let transient: Vec<_> = contract
        .resources
        .iter()
        .filter(|r| r.heap.is_some())
        .collect();
    assert_eq!(
        rects.len(),
        transient.len(),
        "one rectangle per transient instance"
    );
    for r in transient {
        let rect = rects
            .iter()
            .find(|x| x[0] == r.id.as_str())
            .unwrap_or_else(|| panic!("no rectangle for {}", r.id));
        let heap = r.heap.unwrap() as usize;
        assert_eq!(rect[1], heap, "{}", r.id);
        assert_eq!(rect[2], r.offset.unwrap(), "offset of {}", r.id);
        assert_eq!(rect[3], r.bytes, "bytes of {}", r.id);
        let heap_bytes = contract.heaps[heap].bytes as f64;
        let users: Vec<usize> = contract
            .submissions
            .iter()
            .filter(|s| s.accesses.iter().any(|a| a.instance == r.id))
            .map(|s| s.index)
            .collect();
        let (first, last) = (users[0], *users.last().unwrap());
        close(
            f(&rect[4]),
            hl + first as f64 * column,
            &format!("x of {}", r.id),
        );
        close(
            f(&rect[6]),
            (last - first + 1) as f64 * column,
            &format!("width of {}", r.id),
        );
        close(
            f(&rect[5]),
            r.offset.unwrap() as f64 / heap_bytes * height,
            &format!("y of {}", r.id),
        );
        close(
            f(&rect[7]),
            r.bytes as f64 / heap_bytes * height,
            &format!("height of {}", r.id),
        );
    }
    assert_eq!(
        check["culled"],
        contract.culled.len(),
        "every culled pass listed"
    );
}

fn doom_page_draws_every_submission_and_heap_rectangle() {
    let browser = browser("doom_page_draws_every_submission_and_heap_rectangle");
    let dir = scratch("doom");
    let page = dir.join("doom.html");
    fgc(&["view", "frames/doom.ron", "--out", page.to_str().unwrap()]);
    let (dom, console) = chromium(&browser, &dir, &page, &["--dump-dom"]);
    let check = selfcheck(&dom, &console);
    let frame = Path::new(ROOT).join("frames/doom.ron");
    let n = fg_graph::compile_file(&frame, &Default::default())
        .unwrap()
        .schedule
        .submissions
        .len();
    check_against_schedule(&check, &frame, &vec![1.0; n]);
    assert!(
        !check["detail"]["waits"].as_array().unwrap().is_empty(),
        "the first window shows waits"
    );
}

/// With a run report, blocks are as long as the report's per-pass GPU times.
fn report_sizes_the_blocks_by_measured_gpu_time() {
    let browser = browser("report_sizes_the_blocks_by_measured_gpu_time");
    let dir = scratch("report");
    let frame = Path::new(ROOT).join("frames/doom.ron");
    let compiled = fg_graph::compile_file(&frame, &Default::default()).unwrap();
    // A report as `fgc run` writes it (passes/src/report.rs), times made up: 0.1 ms per letter.
    let passes: Vec<Value> = compiled
        .graph
        .passes
        .iter()
        .map(|p| serde_json::json!({ "pass": p.name.as_str(), "kind": p.kind.as_str(), "steady_ms": p.name.len() as f64 * 0.1, "first_frame_ms": 100.0 }))
        .collect();
    let report = dir.join("run.json");
    std::fs::write(
        &report,
        serde_json::json!({ "format": "fgc-run/2", "passes": passes }).to_string(),
    )
    .unwrap();
    let page = dir.join("doom.html");
    fgc(&[
        "view",
        "frames/doom.ron",
        "--out",
        page.to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
    ]);
    let (dom, console) = chromium(&browser, &dir, &page, &["--dump-dom"]);
    let check = selfcheck(&dom, &console);
    let gpu_ms: Vec<f64> = compiled
        .schedule
        .submissions
        .iter()
        .map(|s| compiled.graph.pass(s.pass).name.len() as f64 * 0.1)
        .collect();
    check_against_schedule(&check, &frame, &gpu_ms);
}

/// The screenshot shows the timeline: its frame colours cover many pixels.
fn doom_page_screenshot_shows_the_timeline() {
    let browser = browser("doom_page_screenshot_shows_the_timeline");
    let dir = scratch("screenshot");
    let page = dir.join("doom.html");
    fgc(&["view", "frames/doom.ron", "--out", page.to_str().unwrap()]);
    let png = dir.join("doom.png");
    let (_, console) = chromium(
        &browser,
        &dir,
        &page,
        &[&format!("--screenshot={}", png.display())],
    );
    assert!(console.is_empty(), "console output: {console:#?}");
    let image = image::open(&png).expect("a PNG screenshot").to_rgb8();
    assert_eq!(image.dimensions(), (1600, 1100));
    for colour in [[0x7a, 0xa6, 0xe0], [0xe6, 0xa1, 0x5c]] {
        let count = image.pixels().filter(|p| p.0 == colour).count();
        assert!(
            count > 2000,
            "frame colour {colour:?} covers {count} pixels"
        );
    }
}

/// The issue's speed goal: the 10,000-pass random frame (about 30,000 submissions) is drawn
/// within two seconds of navigation start, everything in it counted.
fn random_10000_pass_page_renders_within_two_seconds() {
    let browser = browser("random_10000_pass_page_renders_within_two_seconds");
    let dir = scratch("random");
    let frame = dir.join("random.ron");
    std::fs::write(
        &frame,
        fgc(&[
            "synth",
            "random",
            "--passes",
            "10000",
            "--frames-in-flight",
            "2",
        ]),
    )
    .unwrap();
    let page = dir.join("random.html");
    fgc(&[
        "view",
        frame.to_str().unwrap(),
        "--out",
        page.to_str().unwrap(),
    ]);
    let (dom, console) = chromium(&browser, &dir, &page, &["--dump-dom"]);
    let check = selfcheck(&dom, &console);
    let compiled = fg_graph::compile_file(&frame, &Default::default()).unwrap();
    let n = compiled.schedule.submissions.len();
    assert!(n > 10_000, "{n}");
    assert_eq!(check["overview"]["blocks"].as_array().unwrap().len(), n);
    let rects = compiled
        .schedule
        .instances
        .iter()
        .filter(|i| i.placement.is_some())
        .count();
    assert_eq!(check["heaps"]["rects"].as_array().unwrap().len(), rects);
    let ms = f(&check["render_ms"]);
    eprintln!(
        "10,000-pass page ({n} submissions, {rects} heap rectangles): rendered {ms:.0} ms after navigation start"
    );
    assert!(ms < 2000.0, "rendered after {ms:.0} ms");
}

/// The harness: without Chromium and with FGC_SKIP_BROWSER=1, each test is reported ignored.
fn main() -> std::process::ExitCode {
    let skip = find_browser().is_none() && std::env::var("FGC_SKIP_BROWSER").as_deref() == Ok("1");
    let tests: [(&'static str, fn()); 4] = [
        (
            "doom_page_draws_every_submission_and_heap_rectangle",
            doom_page_draws_every_submission_and_heap_rectangle,
        ),
        (
            "report_sizes_the_blocks_by_measured_gpu_time",
            report_sizes_the_blocks_by_measured_gpu_time,
        ),
        (
            "doom_page_screenshot_shows_the_timeline",
            doom_page_screenshot_shows_the_timeline,
        ),
        (
            "random_10000_pass_page_renders_within_two_seconds",
            random_10000_pass_page_renders_within_two_seconds,
        ),
    ];
    common::run_or_skip(
        tests
            .iter()
            .map(|&(name, test)| (name, Box::new(test) as Box<_>))
            .collect(),
        skip.then_some("FGC_SKIP_BROWSER=1 and no chromium on PATH"),
    )
}
