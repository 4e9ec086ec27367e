//! `fgc view`: one self-contained HTML page of a compiled schedule (timeline, heaps, barriers,
//! culled passes, details on hover and click), no network and no build step for the reader.
//!
//! Pure Rust: the page is `view.html` with `view.js` inlined and two JSON blocks embedded. What
//! it draws (submissions, waits, transient placements and lifetimes, the simulated timeline) is
//! a small block of columns, read at load. What the details panel shows is the JSON contract
//! itself (so the page shows what outside tools read, and a field added to the contract reaches
//! it untouched) beside every pass's declared accesses; that block sits after the script and is
//! parsed on the first click, so a 10,000-pass frame draws before its 16 MB of detail is read.

use serde::{Deserialize, Serialize};

use crate::contract;
use crate::graph::{Graph, PassId, queue_index, queue_name, usage_name};
use crate::schedule::{HeapKind, InstanceCopy, Schedule};
use crate::simulate::simulate;

use super::svg::{lanes, unit_costs};

const TEMPLATE: &str = include_str!("view.html");
const SCRIPT: &str = include_str!("view.js");

/// Measured GPU times per submission (from a run report), and where they came from.
#[derive(Clone, Debug, PartialEq)]
pub struct Measured {
    pub source: String,
    /// `None` where the report has no time for the submission's pass.
    pub gpu_ms: Vec<Option<f64>>,
}

/// The fields of `fgc run`'s report (passes/src/report.rs) the page needs; others are ignored.
#[derive(Deserialize)]
struct Report {
    format: String,
    passes: Vec<ReportPass>,
}

#[derive(Deserialize)]
struct ReportPass {
    pass: String,
    steady_ms: Option<f64>,
    first_frame_ms: Option<f64>,
}

/// The run report format read (passes/src/report.rs `FORMAT`).
const RUN_REPORT: &str = "fgc-run/2";

/// Each submission's GPU time from a run report's per-pass steady means (its first frame's,
/// for a run of one frame). `path` names the report in
/// errors; a report of another frame (a scheduled pass it lacks) or without any GPU time
/// (an adapter without timestamp queries) is refused, saying what to do.
pub fn measured_from_report(
    graph: &Graph,
    schedule: &Schedule,
    path: &str,
    text: &str,
) -> Result<Measured, String> {
    let report: Report = serde_json::from_str(text).map_err(|e| {
        format!(
            "{path}:{}:{}: not a run report (`fgc run` writes one): {e}",
            e.line(),
            e.column()
        )
    })?;
    if report.format != RUN_REPORT {
        return Err(format!(
            "{path}: format is '{}', not a run report of this fgc ('{RUN_REPORT}'): run `fgc run` again",
            report.format
        ));
    }
    let time_of = |name: &str| report.passes.iter().find(|p| p.pass == name);
    let mut gpu_ms = Vec::with_capacity(schedule.submissions.len());
    for sub in &schedule.submissions {
        let name = &graph.pass(sub.pass).name;
        let Some(pass) = time_of(name) else {
            return Err(format!(
                "{path}: has no pass '{name}', which the frame schedules: was the report written by `fgc run` of this frame?"
            ));
        };
        gpu_ms.push(pass.steady_ms.or(pass.first_frame_ms));
    }
    if gpu_ms.iter().all(Option::is_none) {
        return Err(format!(
            "{path}: has no GPU times (the adapter had no timestamp queries); leave out --report to size blocks by unit cost"
        ));
    }
    Ok(Measured {
        source: path.to_string(),
        gpu_ms,
    })
}

/// What the page draws from, parsed at load: columns, so the 10,000-pass frame's is small.
#[derive(Serialize)]
struct Draw<'a> {
    name: &'a str,
    frames: u32,
    stats: &'a crate::schedule::Stats,
    /// "report" (blocks sized by measured GPU times) or "unit" (one unit per submission).
    sizing: &'static str,
    report: Option<&'a str>,
    makespan: f64,
    frame_ms: f64,
    lanes: Vec<&'static str>,
    /// Every pass's name, by the graph's index (submissions and culled passes name them so).
    passes: Vec<&'a str>,
    submissions: Submissions,
    /// Cross-queue waits: [signalling submission, waiting submission].
    waits: Vec<[usize; 2]>,
    heaps: Vec<HeapInfo>,
    transients: Transients,
    culled: Vec<CulledInfo>,
}

/// Per submission, by index.
#[derive(Serialize)]
struct Submissions {
    pass: Vec<u32>,
    frame: Vec<u32>,
    lane: Vec<usize>,
    barriers: Vec<usize>,
    /// Measured GPU ms (null without a report or a time), then the simulated span.
    gpu_ms: Vec<Option<f64>>,
    start: Vec<f64>,
    end: Vec<f64>,
}

#[derive(Serialize)]
struct HeapInfo {
    bytes: u64,
    kind: &'static str,
}

/// Per transient instance (those with a heap placement).
#[derive(Serialize)]
struct Transients {
    id: Vec<String>,
    /// Index into the contract's `resources`, for the details.
    contract: Vec<usize>,
    /// The graph's resource index: one colour per resource in every frame.
    resource: Vec<u32>,
    frame: Vec<u32>,
    heap: Vec<u32>,
    offset: Vec<u64>,
    bytes: Vec<u64>,
    /// First and last submission that accesses it.
    first: Vec<usize>,
    last: Vec<usize>,
}

#[derive(Serialize)]
struct CulledInfo {
    pass: u32,
    reason: &'static str,
}

/// What the details panel reads, parsed on the first click: the contract itself and every
/// pass's declared accesses (culled passes have no submission to show them).
#[derive(Serialize)]
struct Details<'a> {
    schedule: &'a contract::Schedule,
    passes: Vec<PassInfo>,
}

#[derive(Serialize)]
struct PassInfo {
    kind: String,
    queue: &'static str,
    side_effect: bool,
    accesses: Vec<Declared>,
}

#[derive(Serialize)]
struct Declared {
    resource: String,
    usage: &'static str,
    write: bool,
    mips: [u32; 2],
    layers: [u32; 2],
    previous: bool,
}

/// The page of `schedule`, blocks sized by `measured` when given, else one unit each.
pub fn to_html(graph: &Graph, schedule: &Schedule, measured: Option<&Measured>) -> String {
    let contract = contract::from_schedule(graph, schedule);
    let costs = match measured {
        Some(m) => m.gpu_ms.iter().map(|t| t.unwrap_or(0.0)).collect(),
        None => unit_costs(schedule),
    };
    let timeline = simulate(graph, schedule, &costs);
    let lanes = lanes(schedule);
    let subs = &schedule.submissions;
    let mut signallers: [Vec<usize>; 2] = [Vec::new(), Vec::new()];
    for (s, sub) in subs.iter().enumerate() {
        if sub.signal.is_some() {
            signallers[queue_index(sub.queue)].push(s);
        }
    }
    let waits = subs
        .iter()
        .enumerate()
        .flat_map(|(s, sub)| {
            let signallers = &signallers;
            sub.waits.iter().filter_map(move |w| {
                let from = *signallers[queue_index(w.queue)].get(w.signal as usize - 1)?;
                Some([from, s])
            })
        })
        .collect();
    let placed: Vec<usize> = (0..schedule.instances.len())
        .filter(|&i| schedule.instances[i].placement.is_some())
        .collect();
    let instance = |i: usize| &schedule.instances[i];
    let transients = Transients {
        id: placed
            .iter()
            .map(|&i| contract.resources[i].id.clone())
            .collect(),
        contract: placed.clone(),
        resource: placed.iter().map(|&i| instance(i).resource.0).collect(),
        frame: placed
            .iter()
            .map(|&i| match instance(i).copy {
                InstanceCopy::Frame(f) => f,
                _ => 0,
            })
            .collect(),
        heap: placed
            .iter()
            .filter_map(|&i| Some(instance(i).placement?.heap))
            .collect(),
        offset: placed
            .iter()
            .filter_map(|&i| Some(instance(i).placement?.offset))
            .collect(),
        bytes: placed.iter().map(|&i| instance(i).bytes).collect(),
        first: placed.iter().map(|&i| instance(i).first).collect(),
        last: placed.iter().map(|&i| instance(i).last).collect(),
    };
    let draw = Draw {
        name: &graph.name,
        frames: schedule.frames,
        stats: &schedule.stats,
        sizing: if measured.is_some() { "report" } else { "unit" },
        report: measured.map(|m| m.source.as_str()),
        makespan: timeline.makespan_ms,
        frame_ms: timeline.frame_ms,
        lanes: lanes.iter().map(|q| queue_name(*q)).collect(),
        passes: graph.passes.iter().map(|p| p.name.as_str()).collect(),
        submissions: Submissions {
            pass: subs.iter().map(|s| s.pass.0).collect(),
            frame: subs.iter().map(|s| s.frame).collect(),
            lane: subs
                .iter()
                .map(|s| lanes.iter().position(|q| *q == s.queue).unwrap_or(0))
                .collect(),
            barriers: (0..subs.len())
                .map(|s| schedule.barriers.of(s).len())
                .collect(),
            gpu_ms: measured.map_or_else(|| vec![None; subs.len()], |m| m.gpu_ms.clone()),
            start: timeline.spans.iter().map(|s| s.start_ms).collect(),
            end: timeline.spans.iter().map(|s| s.end_ms).collect(),
        },
        waits,
        heaps: schedule
            .heaps
            .iter()
            .map(|h| HeapInfo {
                bytes: h.bytes,
                kind: match h.kind {
                    HeapKind::Textures => "textures",
                    HeapKind::Buffers => "buffers",
                },
            })
            .collect(),
        transients,
        culled: schedule
            .culled
            .iter()
            .map(|c| CulledInfo {
                pass: c.pass.0,
                reason: c.reason,
            })
            .collect(),
    };
    let details = Details {
        schedule: &contract,
        passes: graph
            .passes
            .iter()
            .enumerate()
            .map(|(i, pass)| PassInfo {
                kind: pass.kind.to_string(),
                queue: queue_name(pass.queue),
                side_effect: pass.side_effect,
                accesses: graph
                    .accesses_of(PassId(i as u32))
                    .iter()
                    .map(|a| Declared {
                        resource: graph.resource(a.resource).name.to_string(),
                        usage: usage_name(a.usage),
                        write: a.is_write(),
                        mips: [a.mips.0, a.mips.1],
                        layers: [a.layers.0, a.layers.1],
                        previous: a.previous,
                    })
                    .collect(),
            })
            .collect(),
    };
    fill(
        TEMPLATE,
        &[
            ("{{title}}", &super::svg::escape(&graph.name)),
            ("{{draw}}", &script_json(&draw)),
            ("{{script}}", SCRIPT),
            ("{{details}}", &script_json(&details)),
        ],
    )
}

/// JSON to sit inside a `<script>`: no '<' survives (it is only ever in strings), so nothing
/// in it can close the element.
fn script_json(value: &impl Serialize) -> String {
    serde_json::to_string(value)
        .unwrap_or_default()
        .replace('<', "\\u003c")
}

/// `template` with each marker replaced by its value, in one pass over the template, so a value
/// that happens to contain a marker is left as it is.
fn fill(template: &str, values: &[(&str, &str)]) -> String {
    let mut out =
        String::with_capacity(template.len() + values.iter().map(|v| v.1.len()).sum::<usize>());
    let mut rest = template;
    while let Some((at, (marker, value))) = values
        .iter()
        .filter_map(|v| rest.find(v.0).map(|at| (at, v)))
        .min_by_key(|(at, _)| *at)
    {
        out.push_str(&rest[..at]);
        out.push_str(value);
        rest = &rest[at + marker.len()..];
    }
    out.push_str(rest);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fill_replaces_markers_of_the_template_only() {
        let out = fill("<{{a}}|{{b}}>", &[("{{a}}", "{{b}}"), ("{{b}}", "x")]);
        assert_eq!(out, "<{{b}}|x>");
    }

    const FRAME: &str = r#"Frame(
        name: "tiny", resolution: (64, 64), outputs: ["out"],
        resources: [Texture(name: "out", format: "rgba8unorm", lifetime: Imported)],
        passes: [Pass(name: "draw", kind: "clear", writes: [(resource: "out", usage: ColorAttachment)])],
    )"#;

    fn tiny() -> crate::Compiled {
        crate::compile_source("tiny.ron", FRAME, &crate::Options::default()).unwrap()
    }

    #[test]
    fn a_report_of_another_frame_is_refused_by_name() {
        let c = tiny();
        let text = r#"{"format": "fgc-run/2", "passes": [{"pass": "other", "steady_ms": 1.0, "first_frame_ms": 3.0}]}"#;
        let err = measured_from_report(&c.graph, &c.schedule, "r.json", text).unwrap_err();
        assert!(err.contains("has no pass 'draw'"), "{err}");
        let err = measured_from_report(&c.graph, &c.schedule, "r.json", "{\n  \"format\": 3 }")
            .unwrap_err();
        assert!(err.starts_with("r.json:2:"), "{err}");
        let text = r#"{"format": "fgc-run/2", "passes": [{"pass": "draw", "steady_ms": null, "first_frame_ms": null}]}"#;
        let err = measured_from_report(&c.graph, &c.schedule, "r.json", text).unwrap_err();
        assert!(err.contains("no GPU times"), "{err}");
        let old = r#"{"format": "fgc-run/1", "passes": [{"pass": "draw", "gpu_ms": 1.0}]}"#;
        let err = measured_from_report(&c.graph, &c.schedule, "r.json", old).unwrap_err();
        assert!(err.contains("run `fgc run` again"), "{err}");
        let one_frame = r#"{"format": "fgc-run/2", "passes": [{"pass": "draw", "steady_ms": null, "first_frame_ms": 4.0}]}"#;
        let measured = measured_from_report(&c.graph, &c.schedule, "r.json", one_frame).unwrap();
        assert_eq!(
            measured.gpu_ms[0],
            Some(4.0),
            "a run of one frame has its first frame only"
        );
    }

    #[test]
    fn the_page_embeds_the_contract_and_the_measured_times() {
        let c = tiny();
        let text = r#"{"format": "fgc-run/2", "extra": 1, "passes": [{"pass": "draw", "steady_ms": 2.5, "first_frame_ms": 9.0, "kind": "clear"}]}"#;
        let measured = measured_from_report(&c.graph, &c.schedule, "r.json", text).unwrap();
        assert_eq!(
            measured.gpu_ms,
            vec![Some(2.5); c.schedule.submissions.len()]
        );
        let html = to_html(&c.graph, &c.schedule, Some(&measured));
        assert!(
            html.contains(r#""format":"fgc-schedule/"#),
            "contract embedded"
        );
        assert!(html.contains(r#""sizing":"report""#));
        assert!(
            html.contains(r#""end":[2.5"#),
            "the span is the measured time"
        );
        for marker in ["{{title}}", "{{draw}}", "{{script}}", "{{details}}"] {
            assert!(!html.contains(marker), "{marker} filled");
        }
    }
}
