//! Graph-level tests as data: every frame under tests/graphs/ carries its expectations in
//! `// expect:` comment lines, and this runner checks them.
//!
//! Valid frames must compile and verify, then meet each expectation:
//! `culled P...`, `scheduled P...`, `before A B` (in frame 0), `frames N`,
//! `peak_transient_bytes N`, `aliased_equals_lower_bound`, `waits_at_least N`,
//! `overlap A@f B@g` (on a unit-cost two-queue timeline, the two submissions run at once),
//! `sees R X W` (in frame 0, R's read of X sees W's write, or `null`), `version_notes N`
//! (`fgc check` notes N reads whose version changed).
//! Invalid frames must fail with `error KIND line N "text" ["more text"]`.

use std::path::{Path, PathBuf};

use fg_graph::simulate::simulate;
use fg_graph::{Options, compile_source, contract, verify::verify};

fn frames(dir: &str) -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/graphs")
        .join(dir);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "ron"))
        .collect();
    files.sort();
    assert!(!files.is_empty(), "no frames in {}", dir.display());
    files
}

fn expectations(source: &str) -> Vec<Vec<String>> {
    source
        .lines()
        .filter_map(|l| l.trim().strip_prefix("// expect:"))
        .map(|rest| {
            // Words, with "quoted strings" kept whole.
            let mut words = Vec::new();
            let mut chars = rest.trim().chars().peekable();
            while let Some(&c) = chars.peek() {
                if c.is_whitespace() {
                    chars.next();
                } else if c == '"' {
                    chars.next();
                    let mut word = String::new();
                    while let Some(c) = chars.next() {
                        match c {
                            '\\' => word.extend(chars.next()),
                            '"' => break,
                            c => word.push(c),
                        }
                    }
                    words.push(word);
                } else {
                    let mut word = String::new();
                    while let Some(&c) = chars.peek() {
                        if c.is_whitespace() {
                            break;
                        }
                        word.push(c);
                        chars.next();
                    }
                    words.push(word);
                }
            }
            words
        })
        .collect()
}

#[test]
fn invalid_frames_fail_with_their_error_at_their_line() {
    for path in frames("invalid") {
        let source = std::fs::read_to_string(&path).unwrap();
        let name = path.display().to_string();
        let errors = match compile_source(&name, &source, &Options::default()) {
            Ok(_) => panic!("{name} compiled but should fail"),
            Err(e) => e,
        };
        let plain = errors.plain();
        for expect in expectations(&source) {
            assert_eq!(expect[0], "error", "{name}: invalid frames expect errors");
            let kind = &expect[1];
            let line: usize = expect[3].parse().unwrap();
            let found = errors
                .errors
                .iter()
                .find(|e| format!("{:?}", e.kind) == *kind);
            let error = found.unwrap_or_else(|| panic!("{name}: no {kind} error in\n{plain}"));
            assert_eq!(
                error.line_col(&source).map(|(l, _)| l),
                Some(line),
                "{name}: {kind} at the wrong line:\n{plain}"
            );
            for text in &expect[4..] {
                let all = format!(
                    "{} {}",
                    error.message,
                    error.help.clone().unwrap_or_default()
                );
                assert!(
                    all.contains(text.as_str()),
                    "{name}: '{text}' not in: {all}"
                );
            }
            assert!(
                plain.contains(&format!("{name}:{line}:")),
                "{name}: plain report lacks file:line:\n{plain}"
            );
        }
    }
}

#[test]
fn valid_frames_verify_and_meet_their_expectations() {
    for path in frames("valid") {
        let source = std::fs::read_to_string(&path).unwrap();
        let name = path.display().to_string();
        let compiled =
            compile_source(&name, &source, &Options::default()).unwrap_or_else(|e| panic!("{e}"));
        let (graph, schedule) = (&compiled.graph, &compiled.schedule);
        let faults = verify(graph, &contract::from_schedule(graph, schedule));
        assert!(faults.is_empty(), "{name}: {faults:#?}");
        let position = |pass: &str, frame: u32| {
            schedule
                .submissions
                .iter()
                .position(|s| graph.pass(s.pass).name == pass && s.frame == frame)
                .unwrap_or_else(|| panic!("{name}: '{pass}' is not scheduled in frame {frame}"))
        };
        let culled: Vec<&str> = schedule
            .culled
            .iter()
            .map(|c| graph.pass(c.pass).name.as_str())
            .collect();
        for expect in expectations(&source) {
            let args = &expect[1..];
            match expect[0].as_str() {
                "culled" => assert_eq!(culled, args, "{name}"),
                "scheduled" => args.iter().for_each(|p| {
                    position(p, 0);
                }),
                "before" => assert!(
                    position(&args[0], 0) < position(&args[1], 0),
                    "{name}: {} before {}",
                    args[0],
                    args[1]
                ),
                "frames" => assert_eq!(schedule.frames.to_string(), args[0], "{name}"),
                "peak_transient_bytes" => {
                    assert_eq!(
                        schedule.stats.transient_bytes_lower_bound.to_string(),
                        args[0],
                        "{name}"
                    )
                }
                "aliased_equals_lower_bound" => assert_eq!(
                    schedule.stats.transient_bytes_aliased,
                    schedule.stats.transient_bytes_lower_bound,
                    "{name}"
                ),
                "waits_at_least" => {
                    assert!(
                        schedule.stats.cross_queue_waits >= args[0].parse().unwrap(),
                        "{name}"
                    )
                }
                "overlap" => {
                    let at = |s: &str| {
                        let (pass, frame) = s.split_once('@').unwrap();
                        position(pass, frame.parse().unwrap())
                    };
                    let timeline =
                        simulate(graph, schedule, &vec![1.0; schedule.submissions.len()]);
                    let (a, b) = (&timeline.spans[at(&args[0])], &timeline.spans[at(&args[1])]);
                    assert!(
                        a.start_ms < b.end_ms && b.start_ms < a.end_ms,
                        "{name}: {} and {} do not overlap: {a:?} {b:?}",
                        args[0],
                        args[1]
                    );
                }
                "sees" => {
                    // `sees READER RESOURCE WRITER|null`: in frame 0, READER's read of
                    // RESOURCE sees WRITER's write (the contract's `sees`).
                    let contract = contract::from_schedule(graph, schedule);
                    let reader = &contract.submissions[position(&args[0], 0)];
                    let read = reader
                        .accesses
                        .iter()
                        .find(|a| !a.write && a.instance.starts_with(args[1].as_str()))
                        .unwrap_or_else(|| panic!("{name}: '{}' reads no '{}'", args[0], args[1]));
                    let want = match args[2].as_str() {
                        "null" => None,
                        writer => Some(position(writer, 0)),
                    };
                    assert_eq!(
                        read.sees,
                        Some(contract::Sees::One(want)),
                        "{name}: {} reads {}",
                        args[0],
                        args[1]
                    );
                }
                "version_notes" => {
                    let notes = fg_graph::versions::changed_reads(graph);
                    assert_eq!(notes.len().to_string(), args[0], "{name}: {notes:#?}");
                }
                other => panic!("{name}: unknown expectation '{other}'"),
            }
        }
    }
}
