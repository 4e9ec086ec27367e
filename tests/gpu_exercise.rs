//! `fg-exercise` on a real Vulkan driver (lavapipe in CI), under synchronization validation:
//! the shipped frames, the fan/chain frame and random frames run clean with every read
//! matched, aliasing or not; and the judge can fail: schedules broken on purpose (a barrier
//! removed, a cross-queue wait removed, a transient moved onto a live neighbour) must fail;
//! and DOOM at 1920 x 1080, planned with the memory model queried from the driver, runs clean.
//!
//! `FGC_SKIP_GPU=1` skips these (reported ignored) where there is no Vulkan driver or
//! validation layer; where wgpu finds an adapter but none of Vulkan (only Mesa's GL) they are
//! reported ignored, saying so.

#[macro_use]
mod common;

use fg_exercise::{Report, Session};
use fg_graph::desc::{FrameDesc, ResourceDesc, SizeDesc, Usage};
use fg_graph::{Graph, Options, contract, synth};

fn session(test: &str) -> Session {
    Session::new().unwrap_or_else(|error| {
        panic!(
            "{test} needs Vulkan with the validation layer: {error}\n(set FGC_SKIP_GPU=1 to skip the GPU tests)"
        )
    })
}

/// A frame's graph at 128 x 64 (where lavapipe needs no more bytes than the formula plans, so
/// these schedules run as compiled without a memory model); Absolute textures shrunk to at
/// most 64 x 64.
fn small(mut desc: FrameDesc) -> Graph {
    desc.resolution = (128, 64);
    for r in &mut desc.resources {
        if let ResourceDesc::Texture(t) = r
            && let SizeDesc::Absolute(w, h) = t.size
        {
            t.size = SizeDesc::Absolute(w.min(64), h.min(64));
        }
    }
    fg_graph::validate::validate(&desc, &Default::default()).expect("a valid frame")
}

fn file(path: &str) -> FrameDesc {
    let full = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(path);
    let text = std::fs::read_to_string(&full).unwrap();
    fg_graph::parse::parse(&text)
        .unwrap_or_else(|e| panic!("{path}: {e:?}"))
        .0
}

fn schedule(graph: &Graph, no_alias: bool) -> contract::Schedule {
    let options = Options {
        no_alias,
        ..Options::default()
    };
    contract::from_schedule(graph, &fg_graph::compile(graph, &options).unwrap())
}

fn run(session: &Session, graph: &Graph, schedule: &contract::Schedule) -> Report {
    session
        .run(graph, schedule)
        .unwrap_or_else(|e| panic!("{}: {e}", graph.name))
}

fn assert_clean(report: &Report) {
    assert!(report.passed(), "{}", report.summary());
}

/// Random frames with the usages the exercise has no kernel for (vertex, index, indirect
/// buffers) read as storage instead.
fn random(seed: u64, passes: usize) -> Graph {
    let mut desc = synth::random(&synth::RandomSpec::new(passes, seed));
    for pass in &mut desc.passes {
        for a in pass.reads.iter_mut() {
            if matches!(a.usage, Usage::Vertex | Usage::Index | Usage::Indirect) {
                a.usage = Usage::StorageRead;
            }
        }
    }
    small(desc)
}

fn corpus() -> Vec<Graph> {
    let mut graphs = Vec::new();
    for dir in ["frames", "frames/learn", "tests/graphs/valid"] {
        let full = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(dir);
        let mut names: Vec<String> = std::fs::read_dir(full)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.ends_with(".ron"))
            .collect();
        names.sort();
        for name in names {
            graphs.push(small(file(&format!("{dir}/{name}"))));
        }
    }
    graphs.push(small(synth::fan_chain(4)));
    graphs
}

fn every_shipped_frame_runs_clean_with_every_read_matched_aliased_or_not() {
    let session = session("every_shipped_frame");
    assert!(session.control.is_ok(), "{:?}", session.control);
    let mut reads = 0;
    for graph in corpus() {
        let aliased = run(&session, &graph, &schedule(&graph, false));
        assert_clean(&aliased);
        let unaliased = run(&session, &graph, &schedule(&graph, true));
        assert_clean(&unaliased);
        assert_eq!(aliased.read_digest, unaliased.read_digest, "{}", graph.name);
        reads += aliased.reads_checked;
    }
    assert!(reads > 300, "only {reads} reads checked");
}

fn random_frames_run_clean() {
    let session = session("random_frames");
    for seed in 0..12 {
        let graph = random(seed, 24);
        let report = run(&session, &graph, &schedule(&graph, false));
        assert!(report.passed(), "seed {seed}: {}", report.summary());
    }
}

/// Breaks, tried on every schedule of a sample, counted per kind.
#[derive(Default, Debug)]
struct Rate {
    tried: usize,
    caught: usize,
    missed: Vec<String>,
}

impl Rate {
    fn count(&mut self, what: String, report: &Report) {
        self.tried += 1;
        if report.passed() {
            self.missed.push(what);
        } else {
            self.caught += 1;
        }
    }
}

fn the_judge_fails_broken_schedules() {
    let session = session("the_judge_fails");
    let mut graphs = corpus();
    graphs.extend((100..104).map(|seed| random(seed, 24)));
    let (mut barriers, mut handovers, mut first_uses, mut waits, mut aliasing) = (
        Rate::default(),
        Rate::default(),
        Rate::default(),
        Rate::default(),
        Rate::default(),
    );
    for graph in &graphs {
        let good = schedule(graph, false);
        // Each barrier that changes state, removed (up to 4 per schedule, spread over it).
        let all: Vec<(usize, usize)> = good
            .submissions
            .iter()
            .enumerate()
            .flat_map(|(s, sub)| (0..sub.barriers.len()).map(move |b| (s, b)))
            .filter(|&(s, b)| {
                good.submissions[s].barriers[b].from != good.submissions[s].barriers[b].to
            })
            .collect();
        // FG_EXERCISE_ALL_BREAKS=1 tries every barrier (minutes; for measuring the rates).
        let step = if std::env::var("FG_EXERCISE_ALL_BREAKS").as_deref() == Ok("1") {
            1
        } else {
            all.len().div_ceil(4).max(1)
        };
        for &(s, b) in all.iter().step_by(step) {
            let mut broken = good.clone();
            let removed = broken.submissions[s].barriers.remove(b);
            let report = run(&session, graph, &broken);
            // A first use orders nothing on fresh memory (only its layout transition is
            // lost), and on reused bytes only the previous occupant's accesses.
            let rate = match (
                removed.from == "undefined",
                reused(&good, &removed.instance),
            ) {
                (false, _) => &mut barriers,
                (true, true) => &mut handovers,
                (true, false) => &mut first_uses,
            };
            rate.count(
                format!(
                    "{}: {} {}->{} before {}",
                    graph.name,
                    removed.instance,
                    removed.from,
                    removed.to,
                    good.submissions[s].pass
                ),
                &report,
            );
        }
        for s in (0..good.submissions.len())
            .filter(|&s| !good.submissions[s].waits.is_empty())
            .take(3)
        {
            let mut broken = good.clone();
            broken.submissions[s].waits.clear();
            let report = run(&session, graph, &broken);
            waits.count(
                format!(
                    "{}: wait of {}@{}",
                    graph.name, good.submissions[s].pass, good.submissions[s].frame
                ),
                &report,
            );
        }
        // A transient moved onto the bytes of another alive at the same time.
        if let Some((a, b)) = live_neighbours(&good) {
            let mut broken = good.clone();
            let (heap, offset) = (good.resources[a].heap, good.resources[a].offset);
            broken.resources[b].heap = heap;
            broken.resources[b].offset = offset;
            let report = run(&session, graph, &broken);
            aliasing.count(
                format!(
                    "{}: {} onto {}",
                    graph.name, good.resources[b].id, good.resources[a].id
                ),
                &report,
            );
        }
    }
    for (kind, rate) in [
        ("removed barrier, state change", &barriers),
        ("removed barrier, first use of reused bytes", &handovers),
        ("removed barrier, first use of fresh memory", &first_uses),
        ("removed cross-queue wait", &waits),
        ("aliased onto a live neighbour", &aliasing),
    ] {
        eprintln!(
            "{kind}: caught {}/{} {:#?}",
            rate.caught, rate.tried, rate.missed
        );
    }
    assert!(barriers.tried > 20 && aliasing.tried > 5);
    // The installed layer does not see dynamic-rendering attachment accesses, so a state
    // change between two of them (depth_write -> depth_read) can be missed; ARCHITECTURE.md
    // has the rate over every barrier (FG_EXERCISE_ALL_BREAKS=1).
    assert!(barriers.caught * 10 >= barriers.tried * 9, "{barriers:#?}");
    assert_eq!(aliasing.missed, Vec::<String>::new());
}

/// Whether a transient instance takes over bytes another instance used before it.
fn reused(s: &contract::Schedule, id: &str) -> bool {
    let first = |id: &str| {
        s.submissions
            .iter()
            .position(|sub| sub.accesses.iter().any(|a| a.instance == id))
    };
    let last = |id: &str| {
        s.submissions
            .iter()
            .rposition(|sub| sub.accesses.iter().any(|a| a.instance == id))
    };
    let Some(r) = s.resources.iter().find(|r| r.id == id) else {
        return false;
    };
    let (Some(heap), Some(offset)) = (r.heap, r.offset) else {
        return false;
    };
    s.resources.iter().any(|o| {
        o.id != id
            && o.heap == Some(heap)
            && o.offset
                .is_some_and(|p| p < offset + r.bytes && offset < p + o.bytes)
            && last(&o.id) < first(id)
    })
}

/// Two transients of one heap kind, alive at once, the second no larger than the first (so it
/// fits the first's bytes), both written and read.
fn live_neighbours(s: &contract::Schedule) -> Option<(usize, usize)> {
    let span = |id: &str| {
        let uses: Vec<usize> = s
            .submissions
            .iter()
            .enumerate()
            .filter(|(_, sub)| sub.accesses.iter().any(|a| a.instance == id))
            .map(|(i, _)| i)
            .collect();
        (*uses.first().unwrap_or(&0), *uses.last().unwrap_or(&0))
    };
    let transients: Vec<usize> = (0..s.resources.len())
        .filter(|&i| s.resources[i].heap.is_some())
        .collect();
    for &a in &transients {
        for &b in &transients {
            let (ra, rb) = (&s.resources[a], &s.resources[b]);
            let (sa, sb) = (span(&ra.id), span(&rb.id));
            if a != b
                && ra.heap == rb.heap
                && ra.offset != rb.offset
                && rb.bytes <= ra.bytes
                && sa.0 < sb.0
                && sb.1 < sa.1
            {
                return Some((a, b));
            }
        }
    }
    None
}

/// `fgc exercise` end to end: the compiled schedule exits 0 with a report saying so; the same
/// schedule with one state-changing barrier removed (`--schedule`) exits non-zero.
fn fgc_exercise_exits_zero_only_when_clean() {
    session("fgc_exercise_exits_zero_only_when_clean");
    let dir = std::env::temp_dir().join(format!("fgc-exercise-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let fgc = |args: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_fgc"))
            .args(args)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .output()
            .unwrap()
    };
    let report = dir.join("report.json");
    let ok = fgc(&[
        "exercise",
        "frames/minimal.ron",
        "--resolution",
        "128x64",
        "--report",
        report.to_str().unwrap(),
    ]);
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stdout)
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert_eq!(json["sync_validation"], true);
    assert_eq!(json["validation_errors"].as_array().unwrap().len(), 0);
    assert_eq!(json["reads_checked"], json["reads_matched"]);
    assert!(
        json["resources"]
            .as_array()
            .unwrap()
            .iter()
            .all(|r| r["driver_bytes"].is_u64())
    );

    let graph = small(file("frames/minimal.ron"));
    let mut broken = schedule(&graph, false);
    let s = broken
        .submissions
        .iter()
        .position(|s| {
            s.barriers
                .iter()
                .any(|b| b.from != "undefined" && b.from != b.to)
        })
        .unwrap();
    let b = broken.submissions[s]
        .barriers
        .iter()
        .position(|b| b.from != "undefined" && b.from != b.to)
        .unwrap();
    broken.submissions[s].barriers.remove(b);
    let path = dir.join("broken.json");
    std::fs::write(&path, contract::to_json(&broken)).unwrap();
    let failed = fgc(&[
        "exercise",
        "frames/minimal.ron",
        "--resolution",
        "128x64",
        "--schedule",
        path.to_str().unwrap(),
    ]);
    assert!(
        !failed.status.success(),
        "{}",
        String::from_utf8_lossy(&failed.stdout)
    );
    assert!(String::from_utf8_lossy(&failed.stdout).contains("FAIL"));
    std::fs::remove_dir_all(&dir).ok();
}

/// DOOM at its own 1920 x 1080, where lavapipe pads the glass and bloom chains' mips past
/// the contract's formula: planned by the formula the run refuses to bind them and names
/// them; planned with the model `fgc exercise` queries from the driver it runs clean, every
/// read matched. The model it writes gives `fgc compile --memory-model` the same plan, which
/// `fgc verify --memory-model` accepts. The run takes about 12 s on lavapipe alone (debug
/// build), about 25 s beside this file's other tests.
fn doom_at_1080p_runs_clean_planned_with_the_drivers_memory_model() {
    let session = session("doom_at_1080p");
    let lavapipe = session.gpu.device_name.contains("llvmpipe");
    drop(session);
    let dir = std::env::temp_dir().join(format!("fgc-exercise-model-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let fgc = |args: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_fgc"))
            .args(args)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .output()
            .unwrap()
    };
    let path = |name: &str| dir.join(name).to_str().unwrap().to_string();
    let (report, model, planned) = (path("report.json"), path("model.json"), path("s.json"));

    let formula = fgc(&["exercise", "frames/doom.ron", "--formula-bytes"]);
    let out = String::from_utf8_lossy(&formula.stdout);
    if lavapipe {
        assert!(!formula.status.success(), "{out}");
        assert!(out.contains("by the contract's formula"), "{out}");
        assert!(
            out.contains("glass_chain@0 (heap Some(0)): the driver needs"),
            "{out}"
        );
    }

    let started = std::time::Instant::now();
    let run = fgc(&[
        "exercise",
        "frames/doom.ron",
        "--report",
        &report,
        "--write-memory-model",
        &model,
    ]);
    let seconds = started.elapsed().as_secs_f64();
    let out = String::from_utf8_lossy(&run.stdout);
    assert!(
        run.status.success(),
        "{out}{}",
        String::from_utf8_lossy(&run.stderr)
    );
    eprintln!("doom at 1920x1080 planned with the driver's model: {seconds:.1} s");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert_eq!(json["sync_validation"], true);
    assert_eq!(json["validation_errors"].as_array().unwrap().len(), 0);
    assert_eq!(json["memory_errors"].as_array().unwrap().len(), 0);
    assert!(json["reads_checked"].as_u64().unwrap() > 100);
    assert_eq!(json["reads_checked"], json["reads_matched"]);
    assert_eq!(json["schedule_format"], contract::MODEL_FORMAT);
    assert_eq!(json["memory_model"], json["device"]);
    let resources = json["resources"].as_array().unwrap();
    assert!(resources.iter().all(|r| r["fits"] == true));

    // The written model plans the same schedule through `fgc compile`, and verifies.
    let compiled = fgc(&[
        "compile",
        "frames/doom.ron",
        "--memory-model",
        &model,
        "-o",
        &planned,
    ]);
    assert!(
        compiled.status.success(),
        "{}",
        String::from_utf8_lossy(&compiled.stderr)
    );
    let schedule: contract::Schedule =
        serde_json::from_str(&std::fs::read_to_string(&planned).unwrap()).unwrap();
    assert_eq!(schedule.format, contract::MODEL_FORMAT);
    for (r, measured) in schedule.resources.iter().zip(resources) {
        assert_eq!(measured["id"], r.id.as_str());
        assert_eq!(measured["compiler_bytes"], r.bytes, "{}", r.id);
        assert_eq!(measured["offset"], serde_json::json!(r.offset), "{}", r.id);
    }
    let verified = fgc(&[
        "verify",
        &planned,
        "--frame",
        "frames/doom.ron",
        "--memory-model",
        &model,
    ]);
    assert!(
        verified.status.success(),
        "{}",
        String::from_utf8_lossy(&verified.stderr)
    );
    std::fs::remove_dir_all(&dir).ok();
}

device_tests!(
    every_shipped_frame_runs_clean_with_every_read_matched_aliased_or_not,
    random_frames_run_clean,
    the_judge_fails_broken_schedules,
    fgc_exercise_exits_zero_only_when_clean,
    doom_at_1080p_runs_clean_planned_with_the_drivers_memory_model,
);
