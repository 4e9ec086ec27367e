//! Every schedule fgc emits is an instance of docs/schedule.schema.json, the contract's shape
//! (docs/SCHEDULE.md): the frames that ship, the graph-level tests, the fan/chain frame and
//! random frames of both shapes, aliased or not. A field added to the contract without the
//! schema (or the schema drifting from the contract) fails here.

use std::path::Path;

use fg_graph::{Options, compile, contract, synth, validate::validate};

const SCHEMA: &str = include_str!("../../docs/schedule.schema.json");

fn validator() -> jsonschema::Validator {
    let schema: serde_json::Value = serde_json::from_str(SCHEMA).expect("the schema is JSON");
    jsonschema::validator_for(&schema).expect("the schema is a valid JSON Schema")
}

/// `json` against the schema; every violation, named by its place in the document.
fn violations(validator: &jsonschema::Validator, json: &str) -> Vec<String> {
    let instance: serde_json::Value = serde_json::from_str(json).unwrap();
    validator
        .iter_errors(&instance)
        .map(|e| format!("{}: {e}", e.instance_path()))
        .collect()
}

fn ron_files(dir: &str) -> Vec<std::path::PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(dir);
    let mut files: Vec<_> = std::fs::read_dir(&root)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "ron"))
        .collect();
    files.sort();
    files
}

#[test]
fn every_shipped_and_test_frame_emits_a_schedule_the_schema_accepts() {
    let validator = validator();
    let mut checked = 0;
    for dir in [
        "frames",
        "frames/learn",
        "tests/frames",
        "tests/graphs/valid",
    ] {
        for file in ron_files(dir) {
            let source = std::fs::read_to_string(&file).unwrap();
            let name = file.display().to_string();
            let Ok(compiled) = fg_graph::compile_source(&name, &source, &Options::default()) else {
                continue; // a frame fgc refuses has no schedule (tests/frames holds two)
            };
            let json = contract::to_json(&contract::from_schedule(
                &compiled.graph,
                &compiled.schedule,
            ));
            let faults = violations(&validator, &json);
            assert!(faults.is_empty(), "{name}:\n{}", faults.join("\n"));
            checked += 1;
        }
    }
    assert!(checked >= 20, "only {checked} frames compiled");
}

#[test]
fn synthetic_frames_aliased_or_not_emit_schedules_the_schema_accepts() {
    let validator = validator();
    let mut frames = vec![synth::fan_chain(10)];
    for seed in 0..8 {
        let spec = synth::RandomSpec::new(60, seed);
        frames.push(synth::random(&spec));
        frames.push(synth::long_lived(&spec));
    }
    for desc in &frames {
        let graph = validate(desc, &Default::default()).unwrap();
        for no_alias in [false, true] {
            let options = Options {
                no_alias,
                ..Options::default()
            };
            let schedule = compile(&graph, &options).unwrap();
            let json = contract::to_json(&contract::from_schedule(&graph, &schedule));
            let faults = violations(&validator, &json);
            assert!(
                faults.is_empty(),
                "{} (no_alias {no_alias}):\n{}",
                graph.name,
                faults.join("\n")
            );
        }
    }
}

/// A schedule planned with a memory model is fgc-schedule/3, and the schema holds it too:
/// `memory_model` and every resource's `alignment` there, and only there.
#[test]
fn schedules_planned_with_a_memory_model_are_fgc_schedule_3_and_the_schema_holds_them() {
    use fg_graph::memory_model::{Descriptor, Need, model_from_rule};
    let validator = validator();
    let mut frames = vec![synth::fan_chain(10)];
    for seed in 0..4 {
        frames.push(synth::long_lived(&synth::RandomSpec::new(60, seed)));
    }
    for desc in &frames {
        let graph = validate(desc, &Default::default()).unwrap();
        // Larger than the formula, aligned to 4 KiB.
        let model = model_from_rule("test target", &graph, |d| Need {
            bytes: match d {
                Descriptor::Texture { width, height, .. } => {
                    8 * *width as u64 * *height as u64 + 100
                }
                Descriptor::Buffer { size, .. } => *size,
            },
            alignment: 4096,
        })
        .unwrap();
        let schedule =
            fg_graph::compile_with_model(&graph, &Options::default(), Some(&model)).unwrap();
        let json = contract::to_json(&contract::from_schedule(&graph, &schedule));
        let value: serde_json::Value = serde_json::from_str(&json).unwrap();
        assert_eq!(value["format"], contract::MODEL_FORMAT);
        assert_eq!(value["memory_model"]["target"], "test target");
        let faults = violations(&validator, &json);
        assert!(faults.is_empty(), "{}:\n{}", graph.name, faults.join("\n"));
        let broken = |edit: &dyn Fn(&mut serde_json::Value)| {
            let mut v = value.clone();
            edit(&mut v);
            validator.is_valid(&v)
        };
        let remove = |field: &'static str| {
            move |v: &mut serde_json::Value| {
                v["resources"][0].as_object_mut().unwrap().remove(field);
            }
        };
        assert!(!broken(&remove("alignment")));
        assert!(!broken(&|v| {
            v.as_object_mut().unwrap().remove("memory_model");
        }));
        // A /2 schedule carries neither.
        assert!(!broken(&|v| v["format"] = contract::FORMAT.into()));
        assert!(!broken(&|v| v["resources"][0]["alignment"] = 100.into()));
    }
}

/// The schema is strict where the contract is: it refuses what no fgc writes.
#[test]
fn the_schema_refuses_an_unknown_field_a_bad_usage_and_a_write_that_sees() {
    let validator = validator();
    let compiled = fg_graph::compile_source(
        "minimal.ron",
        include_str!("../../frames/minimal.ron"),
        &Options::default(),
    )
    .unwrap();
    let good: serde_json::Value = serde_json::from_str(&contract::to_json(
        &contract::from_schedule(&compiled.graph, &compiled.schedule),
    ))
    .unwrap();
    assert!(validator.is_valid(&good));
    let broken = |edit: &dyn Fn(&mut serde_json::Value)| {
        let mut value = good.clone();
        edit(&mut value);
        validator.is_valid(&value)
    };
    assert!(!broken(&|v| v["stats"]["extra"] = 1.into()));
    assert!(!broken(
        &|v| v["submissions"][0]["accesses"][0]["usage"] = "sampeld".into()
    ));
    assert!(!broken(&|v| v["format"] = "fgc-schedule/1".into()));
    let write = good["submissions"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|s| {
            s["accesses"]
                .as_array()
                .unwrap()
                .iter()
                .enumerate()
                .map(move |(a, x)| (s["index"].clone(), a, x))
        })
        .find(|(_, _, access)| access["write"] == true)
        .map(|(s, a, _)| (s.as_u64().unwrap() as usize, a))
        .unwrap();
    assert!(!broken(
        &|v| v["submissions"][write.0]["accesses"][write.1]["sees"] = 0.into()
    ));
}
