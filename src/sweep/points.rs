//! What each point renders: the frame's text with the knob at one value, or with the
//! technique's reference selected, and how many frames it settles and measures.

use super::edit::{self, ParamEdit};
use super::measure::Plan;
use super::spec::{self, Case, Spec, Technique, ron_text};

/// How to render one point: a reference moves as `reference_motion` says (held by default) and
/// renders `reference_frames` (its cost is measured over the last `measure_frames` of them);
/// `scales` is the render scale of each frame in turn (`[1.0]` at native resolution).
pub fn plan<'a>(
    spec: &Spec,
    technique: &'a Technique,
    label: &'a str,
    source: &'a str,
    cameras: &'a [u64],
    is_reference: bool,
    scales: Vec<f32>,
) -> Plan<'a> {
    let (settle_frames, motion) = if is_reference {
        // As many frames as the points render, unless the reference accumulates more.
        let points_settle = technique.settle_frames.unwrap_or(spec.settle_frames);
        let frames = technique
            .reference_frames
            .unwrap_or(points_settle + spec.measure_frames);
        (
            frames.saturating_sub(spec.measure_frames),
            technique.reference_motion,
        )
    } else {
        (
            technique.settle_frames.unwrap_or(spec.settle_frames),
            technique.motion,
        )
    };
    Plan {
        label,
        source,
        resolution: spec.resolution,
        passes: &technique.passes,
        cameras,
        motion,
        settle_frames,
        measure_frames: spec.measure_frames,
        term: technique.term.is_some(),
        cost: technique.cost,
        scales,
    }
}

/// One point's frame: the knob at one value, or the reference.
pub struct Point {
    pub value: String,
    pub source: String,
    /// The render scale it runs at (the knob's value for a `render_scale` technique, else 1).
    pub scale: f32,
    pub is_reference: bool,
    pub is_default: bool,
}

/// The technique's reference first (every other point is compared with it), then its values.
/// A `render_scale` technique's reference is its frame at native resolution (scale 1, plus any
/// reference edits), and each value runs the frame at that scale.
pub fn points(technique: &Technique, source: &str) -> Result<Vec<Point>, String> {
    let context = |e: String| format!("technique '{}': {e}", technique.name);
    let source = &technique_frame(technique, source).map_err(context)?;
    let reference_source = reference_frame(technique, source, &[]).map_err(context)?;
    let mut points = vec![Point {
        value: "reference".into(),
        source: reference_source,
        scale: 1.0,
        is_reference: true,
        is_default: false,
    }];
    for value in technique.values() {
        let text = ron_text(&value);
        let (source, scale) = match &technique.knob.pass {
            Some(pass) => {
                let edit = ParamEdit {
                    pass: Some(pass.clone()),
                    param: technique.knob.param.clone(),
                    value: text.clone(),
                };
                let edited = edit::apply(source, std::slice::from_ref(&edit)).map_err(context)?;
                (edited, 1.0)
            }
            // Spec::load checks it is a number in [0.5, 1].
            None => (source.clone(), text.parse().unwrap_or(1.0)),
        };
        points.push(Point {
            source,
            scale,
            is_reference: false,
            is_default: text == ron_text(&technique.default),
            value: text,
        });
    }
    Ok(points)
}

/// A case's two frames: the technique at its default and its reference, both under the case's
/// edits (and with the technique's term view when it has one).
pub fn case_sources(
    technique: &Technique,
    case: &Case,
    source: &str,
) -> Result<(String, String), String> {
    let source = technique_frame(technique, source)?;
    let production = edit::apply(&source, &param_edits(&case.edits)?)?;
    Ok((
        production,
        reference_frame(technique, &source, &case.edits)?,
    ))
}

/// The frame every point of `technique` starts from: `source` with its `with` edits, its
/// resource fields and the term view, if any.
pub fn technique_frame(technique: &Technique, source: &str) -> Result<String, String> {
    let mut source = edit::apply(source, &param_edits(&technique.with)?)?;
    for change in &technique.resources {
        source = edit::set_resource_field(
            &source,
            &change.resource,
            &change.field,
            &ron_text(&change.value),
        )?;
    }
    match &technique.term {
        Some(resource) => edit::add_term_view(&source, resource),
        None => Ok(source),
    }
}

/// The reference's frame: the reference's edits, then `more`, its new resources, renamed
/// accesses, extra reads and resource fields.
pub fn reference_frame(
    technique: &Technique,
    source: &str,
    more: &[spec::Edit],
) -> Result<String, String> {
    let mut edits = param_edits(&technique.reference)?;
    edits.extend(param_edits(more)?);
    let mut text = edit::apply(source, &edits)?;
    let resources: Vec<String> = technique
        .reference_new_resources
        .iter()
        .map(ron_text)
        .collect();
    text = edit::add_resources(&text, &resources)?;
    for rename in &technique.reference_renames {
        text = edit::rename_accesses(&text, &rename.pass, &rename.from, &rename.to)?;
    }
    for extra in &technique.reference_reads {
        text = edit::add_reads(&text, &extra.pass, &[ron_text(&extra.read)])?;
    }
    for change in &technique.reference_resources {
        text = edit::set_resource_field(
            &text,
            &change.resource,
            &change.field,
            &ron_text(&change.value),
        )?;
    }
    Ok(text)
}

/// The spec's edits as text edits: each names a pass and its param, or a field of `inputs`.
pub fn param_edits(list: &[spec::Edit]) -> Result<Vec<ParamEdit>, String> {
    list.iter()
        .map(|e| {
            let (pass, param) = match (&e.pass, &e.param, &e.input) {
                (Some(pass), Some(param), None) => (Some(pass.clone()), param.clone()),
                (None, None, Some(input)) => (None, input.clone()),
                _ => {
                    return Err(format!(
                        "edit to {}: an edit is `(pass: \"..\", param: \"..\", value: ..)` or \
                         `(input: \"..\", value: ..)` for a field of the frame's `inputs`",
                        ron_text(&e.value)
                    ));
                }
            };
            Ok(ParamEdit {
                pass,
                param,
                value: ron_text(&e.value),
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::*;

    /// A reference renders as many frames as its technique's points (their own settle frames
    /// plus the measured ones) unless it names more: dynamic resolution's native frame must
    /// have TAA's history at the same frame as the scaled points'.
    #[test]
    fn a_reference_renders_as_many_frames_as_its_points_by_default() {
        let spec: Spec = fg_graph::parse::ron_options()
            .from_str(
                r#"Sweep(frame: "f.ron", resolution: (64, 36), cameras: [0], settle_frames: 4,
                   measure_frames: 4, techniques: [
                   Technique(name: "dynres", passes: ["taa"], knob: (param: "render_scale"),
                       settle_frames: 8, values: [0.5], default: 1.0, reference: []),
                   Technique(name: "taa", passes: ["taa"], knob: (pass: "taa", param: "blend"),
                       settle_frames: 6, values: [], default: 0.2, reference_frames: 32,
                       reference: [(pass: "taa", param: "mode", value: "accumulate")])])"#,
            )
            .unwrap();
        let frames = |technique: &Technique, is_reference: bool| {
            let plan = plan(&spec, technique, "", "", &[0], is_reference, vec![1.0]);
            plan.settle_frames + plan.measure_frames
        };
        let [dynres, taa] = &spec.techniques[..] else {
            panic!("two techniques")
        };
        assert_eq!((frames(dynres, false), frames(dynres, true)), (12, 12));
        assert_eq!((frames(taa, false), frames(taa, true)), (10, 32));
    }

    /// Every shipped sweep's frames (each case's two, each technique's reference) are frames the
    /// executor sets up on the noop device: the edits that set the scene or its clock target
    /// the frame's `inputs`, and no pass is left naming a param the format moved there.
    #[test]
    fn every_shipped_sweeps_frames_set_up() {
        let gpu = fg_passes::Gpu::dry_run().expect("wgpu's noop device");
        let registry = fg_passes::Registry::builtin();
        let set_up = |what: &str, source: &str| {
            let compiled = fg_graph::compile_source(what, source, &Default::default())
                .unwrap_or_else(|e| panic!("{what}: {:?}", e.reports()));
            if let Err(error) = fg_passes::Executor::new(
                &gpu,
                &compiled.graph,
                &compiled.schedule,
                &registry,
                &Default::default(),
            ) {
                panic!("{what}: {error}");
            }
            compiled.graph
        };
        for file in [
            "sweeps/quick.ron",
            "sweeps/full.ron",
            "tests/sweeps/cases.ron",
            "tests/sweeps/tiny.ron",
        ] {
            let spec = spec::Spec::load(Path::new(file)).unwrap_or_else(|e| panic!("{e:?}"));
            let source = std::fs::read_to_string(spec.frame_path(Path::new(file))).unwrap();
            for technique in &spec.techniques {
                let start = technique_frame(technique, &source).unwrap();
                let reference = reference_frame(technique, &start, &[]).unwrap();
                set_up(&format!("{file}: {} reference", technique.name), &reference);
            }
            for case in &spec.cases {
                let technique = spec
                    .techniques
                    .iter()
                    .find(|t| t.name == case.technique)
                    .unwrap();
                let (production, reference) = case_sources(technique, case, &source).unwrap();
                let graph = set_up(&format!("{file}: case {}", case.name), &production);
                set_up(&format!("{file}: case {} reference", case.name), &reference);
                // The case's input edits reached the frame's inputs.
                for edit in case.edits.iter().filter(|e| e.input.is_some()) {
                    let value = ron_text(&edit.value);
                    let inputs = &graph.inputs.values;
                    match edit.input.as_deref() {
                        Some("scene") => {
                            assert_eq!(Some(value.trim_matches('"')), inputs.scene.as_deref())
                        }
                        Some("seconds_per_frame") => {
                            assert_eq!(value.parse::<f32>().ok(), Some(inputs.seconds_per_frame))
                        }
                        other => panic!("{file}: case {} edits input {other:?}", case.name),
                    }
                }
            }
        }
    }
}
