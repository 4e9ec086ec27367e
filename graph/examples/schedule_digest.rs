//! Prints one line per frame of a fixed corpus: its name and a digest of its compiled JSON
//! contract (with `compile_us` zeroed), under every option set. An optimisation of the
//! compiler must leave this output unchanged: run it before and after, and diff.
//! The digest leaves out the contract's `format` string and each read's `sees` (the version it
//! reads, added by fgc-schedule/2), so schedules from before and after that field compare.
//! `cargo run --release -p fg-graph --example schedule_digest -- [frames/*.ron]`

use std::hash::{DefaultHasher, Hash, Hasher};

use fg_graph::desc::FrameDesc;
use fg_graph::synth::{RandomSpec, fan_chain, long_lived, random};
use fg_graph::{Options, compile, contract, validate::validate};

fn digest(name: &str, desc: &FrameDesc) {
    let graph = match validate(desc, &Default::default()) {
        Ok(graph) => graph,
        Err(errors) => return println!("{name}: invalid, {} errors", errors.len()),
    };
    let mut line = format!("{name}:");
    if let Ok(schedule) = compile(&graph, &Options::default()) {
        let st = &schedule.stats;
        line.push_str(&format!(
            " aliased={} bound={} barriers={} waits={}",
            st.transient_bytes_aliased,
            st.transient_bytes_lower_bound,
            st.barriers,
            st.cross_queue_waits
        ));
    }
    for (label, options) in [
        ("default", Options::default()),
        (
            "no_alias",
            Options {
                no_alias: true,
                ..Options::default()
            },
        ),
        (
            "declaration_order",
            Options {
                declaration_order: true,
                ..Options::default()
            },
        ),
    ] {
        let text = match compile(&graph, &options) {
            Ok(mut schedule) => {
                schedule.stats.compile_us = 0.0;
                schedule_text(&contract::to_json(&contract::from_schedule(
                    &graph, &schedule,
                )))
            }
            Err(error) => format!("error: {error}"),
        };
        let mut hasher = DefaultHasher::new();
        text.hash(&mut hasher);
        line.push_str(&format!(" {label}={:016x}", hasher.finish()));
    }
    println!("{line}");
}

/// The contract's JSON without `format` and without any access's `sees`.
fn schedule_text(json: &str) -> String {
    let mut value: serde_json::Value = serde_json::from_str(json).expect("the contract is JSON");
    if let Some(top) = value.as_object_mut() {
        top.remove("format");
    }
    for submission in value["submissions"].as_array_mut().into_iter().flatten() {
        for access in submission["accesses"].as_array_mut().into_iter().flatten() {
            if let Some(access) = access.as_object_mut() {
                access.remove("sees");
            }
        }
    }
    value.to_string()
}

fn main() {
    for path in std::env::args().skip(1) {
        let source = std::fs::read_to_string(&path).expect("readable frame");
        let (desc, _) = fg_graph::parse::parse(&source).expect("parses");
        digest(&path, &desc);
    }
    for chain in (1..=40).chain([100, 190, 400]) {
        digest(&format!("fan_chain({chain})"), &fan_chain(chain));
    }
    for passes in [
        1, 2, 3, 5, 8, 13, 21, 34, 55, 89, 100, 144, 200, 377, 610, 1000,
    ] {
        for seed in 0..12 {
            for frames_in_flight in [1, 2] {
                for async_compute in [0.0, 0.3, 0.6] {
                    let spec = RandomSpec {
                        frames_in_flight,
                        async_compute,
                        ..RandomSpec::new(passes, seed)
                    };
                    digest(&format!("{spec:?}"), &random(&spec));
                }
            }
        }
    }
    for passes in [4000, 10_000] {
        for seed in [1, 3] {
            let spec = RandomSpec {
                frames_in_flight: 1,
                ..RandomSpec::new(passes, seed)
            };
            digest(&format!("{spec:?}"), &random(&spec));
        }
    }
    // The large frames of two frames in flight, both shapes.
    for passes in [300, 1000, 3000, 10_000] {
        let spec = RandomSpec::new(passes, 1);
        digest(&format!("random {spec:?}"), &random(&spec));
        digest(&format!("long_lived {spec:?}"), &long_lived(&spec));
    }
}
