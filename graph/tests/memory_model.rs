//! Planning with a target's memory model (docs/SCHEDULE.md, fgc-schedule/3): every shipped
//! frame and random frames of both shapes, compiled with a model that needs more bytes than
//! the formula and larger alignments than 256, verify under the rules, with each resource's
//! bytes and alignment the model's; a schedule that breaks the model, or a /2 schedule that
//! breaks the formula, is refused.

use fg_graph::desc::{FrameDesc, Usage};
use fg_graph::memory_model::{Descriptor, MemoryModel, Need, model_from_rule};
use fg_graph::synth::{RandomSpec, long_lived, random};
use fg_graph::verify::{verify, verify_with_model};
use fg_graph::{Graph, Options, compile, compile_with_model, contract, validate::validate};
use proptest::prelude::*;

/// A target unlike the formula: every mip's height rounded up to 4 rows (lavapipe does this),
/// 4 KiB of metadata on attachments, textures aligned to 64 KiB (attachments) or 4 KiB;
/// buffers rounded up to 1 KiB, aligned to 64 bytes (under 256: placement keeps 256).
fn padded(d: &Descriptor) -> Need {
    match d {
        Descriptor::Texture {
            format,
            width,
            height,
            mips,
            layers,
            usages,
        } => {
            let texel = fg_graph::texel::lookup(format).unwrap().bytes_per_texel as u64;
            let rows: u64 = (0..*mips)
                .map(|m| {
                    (*width >> m).max(1) as u64 * ((*height >> m).max(1) as u64).next_multiple_of(4)
                })
                .sum();
            let attachment = usages.iter().any(|u| {
                matches!(
                    u,
                    Usage::ColorAttachment | Usage::DepthWrite | Usage::DepthRead
                )
            });
            Need {
                bytes: rows * texel * *layers as u64 + if attachment { 4096 } else { 0 },
                alignment: if attachment { 65536 } else { 4096 },
            }
        }
        Descriptor::Buffer { size, .. } => Need {
            bytes: size.next_multiple_of(1024),
            alignment: 64,
        },
    }
}

fn model(graph: &Graph) -> MemoryModel {
    model_from_rule("padded test target", graph, padded).unwrap()
}

/// Compiles `graph` with and without the model and checks the planned schedule.
fn check(graph: &Graph, options: &Options) -> Result<(), String> {
    let model = model(graph);
    let planned = compile_with_model(graph, options, Some(&model)).map_err(|e| e.to_string())?;
    let schedule = contract::from_schedule(graph, &planned);
    let name = &graph.name;
    if schedule.format != contract::MODEL_FORMAT {
        return Err(format!("{name}: format {}", schedule.format));
    }
    let faults = verify_with_model(graph, &schedule, Some(&model));
    if let Some(first) = faults.first() {
        return Err(format!(
            "{name} {options:?}: {} faults, first: {first}",
            faults.len()
        ));
    }
    let formula = compile(graph, options).map_err(|e| e.to_string())?;
    for (with, without) in planned.instances.iter().zip(&formula.instances) {
        // The padded target always needs at least the formula's bytes.
        if with.bytes < without.bytes {
            return Err(format!("{name}: fewer bytes with the model"));
        }
        if let Some(p) = with.placement
            && p.offset % with.alignment != 0
        {
            return Err(format!(
                "{name}: offset {} off {}",
                p.offset, with.alignment
            ));
        }
    }
    let st = &planned.stats;
    if st.transient_bytes_aliased < st.transient_bytes_lower_bound {
        return Err(format!("{name}: aliased under the bound"));
    }
    Ok(())
}

fn frames(dir: &str) -> Vec<Graph> {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join(dir);
    let mut files: Vec<_> = std::fs::read_dir(&root)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "ron"))
        .collect();
    files.sort();
    files
        .iter()
        .filter_map(|f| {
            let text = std::fs::read_to_string(f).unwrap();
            let (desc, map) = fg_graph::parse::parse(&text).ok()?;
            validate(&desc, &map).ok()
        })
        .collect()
}

#[test]
fn every_shipped_frame_planned_with_a_padded_model_verifies_aliased_or_not() {
    let graphs: Vec<Graph> = [
        "frames",
        "frames/learn",
        "tests/frames",
        "tests/graphs/valid",
    ]
    .iter()
    .flat_map(|d| frames(d))
    .collect();
    assert!(graphs.len() >= 15, "{} frames", graphs.len());
    for graph in &graphs {
        for no_alias in [false, true] {
            let options = Options {
                no_alias,
                ..Options::default()
            };
            check(graph, &options).unwrap();
        }
    }
}

fn graph_of(desc: &FrameDesc) -> Graph {
    validate(desc, &Default::default()).unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 150, ..ProptestConfig::default() })]

    #[test]
    fn random_frames_planned_with_a_padded_model_verify(passes in 1usize..=150, seed in any::<u64>(), frames_in_flight in 1u32..=2, long in any::<bool>()) {
        let spec = RandomSpec { frames_in_flight, ..RandomSpec::new(passes, seed) };
        let desc = if long { long_lived(&spec) } else { random(&spec) };
        let result = check(&graph_of(&desc), &Options::default());
        prop_assert!(result.is_ok(), "{spec:?}: {}", result.unwrap_err());
    }
}

fn doom() -> Graph {
    let text = include_str!("../../frames/doom.ron");
    let (desc, map) = fg_graph::parse::parse(text).unwrap();
    validate(&desc, &map).unwrap()
}

#[test]
fn a_model_schedule_that_breaks_the_model_or_a_formula_schedule_that_breaks_the_formula_is_refused()
{
    let graph = doom();
    let model = model(&graph);
    let planned = contract::from_schedule(
        &graph,
        &compile_with_model(&graph, &Options::default(), Some(&model)).unwrap(),
    );
    assert!(verify_with_model(&graph, &planned, Some(&model)).is_empty());
    // Planned as the formula would, the padded target's bytes are missing.
    let transient = planned
        .resources
        .iter()
        .position(|r| r.heap.is_some() && r.kind == "texture")
        .unwrap();
    let formula = contract::from_schedule(&graph, &compile(&graph, &Options::default()).unwrap());
    let mut broken = planned.clone();
    broken.resources[transient].bytes = formula.resources[transient].bytes;
    let faults = verify_with_model(&graph, &broken, Some(&model));
    assert!(
        faults
            .iter()
            .any(|f| f.message.contains("the memory model gives")),
        "{faults:?}"
    );
    // Without the model in hand the verifier cannot know the target's bytes, but it still
    // holds the offsets to each resource's alignment.
    assert!(verify(&graph, &broken).is_empty());
    let mut off = planned.clone();
    let offset = off.resources[transient].offset.as_mut().unwrap();
    *offset += 256;
    let faults = verify(&graph, &off);
    assert!(
        faults
            .iter()
            .any(|f| f.message.contains("not a multiple of")),
        "{faults:?}"
    );
    // A /3 schedule without its alignments, or calling itself /2, is malformed.
    let mut bare = planned.clone();
    bare.resources[0].alignment = None;
    assert!(
        verify(&graph, &bare)
            .iter()
            .any(|f| f.message.contains("has no alignment"))
    );
    let mut mislabelled = planned.clone();
    mislabelled.format = contract::FORMAT.to_string();
    assert!(
        verify(&graph, &mislabelled)
            .iter()
            .any(|f| f.message.contains("format is"))
    );
    // Another target's model is not this schedule's.
    let other = MemoryModel {
        target: "another gpu".to_string(),
        ..model.clone()
    };
    assert!(
        verify_with_model(&graph, &planned, Some(&other))
            .iter()
            .any(|f| f.message.contains("not 'another gpu'"))
    );
    // A formula schedule's bytes are the formula's: padding them is a fault too.
    assert!(verify(&graph, &formula).is_empty());
    let mut padded_formula = formula.clone();
    padded_formula.resources[transient].bytes += 256;
    assert!(
        verify(&graph, &padded_formula)
            .iter()
            .any(|f| f.message.contains("the formula gives"))
    );
}

#[test]
fn no_model_leaves_the_schedule_as_it_was_and_a_missing_entry_is_an_error() {
    let graph = doom();
    let plain = compile(&graph, &Options::default()).unwrap();
    let none = compile_with_model(&graph, &Options::default(), None).unwrap();
    let json = |s| contract::to_json(&contract::from_schedule(&graph, s));
    let mut a = json(&plain);
    let mut b = json(&none);
    // compile_us differs from run to run.
    for text in [&mut a, &mut b] {
        let start = text.find("\"compile_us\"").unwrap();
        text.truncate(start);
    }
    assert_eq!(a, b);
    assert!(a.contains("\"format\": \"fgc-schedule/2\""));
    assert!(!a.contains("alignment") && !a.contains("memory_model"));
    let mut model = model(&graph);
    let first = model.needs.keys().next().unwrap().clone();
    model.needs.remove(&first);
    let error = compile_with_model(&graph, &Options::default(), Some(&model)).unwrap_err();
    assert_eq!(error.kind, fg_graph::ErrorKind::MemoryModel);
    assert!(
        error.message.contains(&first.to_string()),
        "{}",
        error.message
    );
}

#[test]
fn larger_alignments_cost_memory_but_the_model_of_the_formula_plans_the_same_heaps() {
    let graph = doom();
    let formula = compile(&graph, &Options::default()).unwrap();
    // A model that says exactly the formula (bytes as computed, 256-byte alignment) plans the
    // same heaps and offsets as no model.
    let live = fg_graph::stages::cull::cull(&graph);
    let mut same = MemoryModel::new("formula");
    for (d, r) in fg_graph::memory_model::descriptors(&graph, &live)
        .into_iter()
        .zip(&graph.resources)
    {
        if let Some(d) = d {
            same.needs.insert(
                d,
                Need {
                    bytes: r.bytes(),
                    alignment: 256,
                },
            );
        }
    }
    let planned = compile_with_model(&graph, &Options::default(), Some(&same)).unwrap();
    assert_eq!(planned.heaps, formula.heaps);
    let placements = |s: &fg_graph::Schedule| {
        s.instances
            .iter()
            .map(|i| (i.bytes, i.placement))
            .collect::<Vec<_>>()
    };
    assert_eq!(placements(&planned), placements(&formula));
    let padded = compile_with_model(&graph, &Options::default(), Some(&model(&graph))).unwrap();
    assert!(padded.stats.transient_bytes_aliased > formula.stats.transient_bytes_aliased);
}
