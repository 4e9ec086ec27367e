//! A sweep point is the frame's own text with some pass params set: the edits are made in the
//! text (params are read from it, with their line and column), so a point's frame is exactly
//! what a user would get by editing the file by hand.

use fg_graph::parse::{SourceMap, struct_fields};

/// One param of one pass, or one field of the frame's `inputs` (`pass: None`), set to a value
/// (RON text).
#[derive(Clone, Debug, PartialEq)]
pub struct ParamEdit {
    pub pass: Option<String>,
    pub param: String,
    pub value: String,
}

/// `source` with every edit applied; errors name the pass or param that cannot be edited.
pub fn apply(source: &str, edits: &[ParamEdit]) -> Result<String, String> {
    let mut text = source.to_string();
    // One edit at a time against fresh spans: edits may touch the same pass.
    for edit in edits {
        text = apply_one(&text, edit)?;
    }
    Ok(text)
}

fn apply_one(source: &str, edit: &ParamEdit) -> Result<String, String> {
    let Some(pass) = &edit.pass else {
        return set_input(source, &edit.param, &edit.value);
    };
    let (desc, map) = fg_graph::parse::parse(source).map_err(|e| e.message.clone())?;
    let index = desc
        .passes
        .iter()
        .position(|p| p.name == *pass)
        .ok_or_else(|| {
            let names: Vec<&str> = desc.passes.iter().map(|p| p.name.as_str()).collect();
            format!(
                "no pass '{pass}' in the frame (its passes: {})",
                names.join(", ")
            )
        })?;
    let spans = map.pass(index);
    let field = format!("{}: {}", edit.param, edit.value);
    let (at, replaced, insert) = match &spans.params {
        Some((params, offset)) => {
            let fields = struct_fields(params).ok_or_else(|| {
                format!("the params of pass '{pass}' are not a struct `(name: value, ..)`")
            })?;
            match fields.fields.iter().find(|(name, _)| *name == edit.param) {
                Some((_, span)) => (offset + span.start, span.len(), edit.value.clone()),
                None => (offset + fields.open, 0, format!("{field}, ")),
            }
        }
        None => (
            pass_open(&map, index, source).ok_or("the pass has no `Pass(` to add params to")?,
            0,
            format!("params: ({field}), "),
        ),
    };
    let mut text = String::with_capacity(source.len() + insert.len());
    text.push_str(&source[..at]);
    text.push_str(&insert);
    text.push_str(&source[at + replaced..]);
    Ok(text)
}

/// `source` with field `field` of the frame's `inputs` set to `value` (RON text), the section
/// added after the frame's opening parenthesis when the frame has none.
pub fn set_input(source: &str, field: &str, value: &str) -> Result<String, String> {
    let (_, map) = fg_graph::parse::parse(source).map_err(|e| e.message.clone())?;
    let inputs = &map.inputs;
    let (at, replaced, insert) = match inputs.fields.get(field) {
        Some(span) => (span.start, span.len(), value.to_string()),
        None if !inputs.item.is_empty() => {
            let open = source[inputs.item.clone()]
                .find('(')
                .ok_or("the frame's `inputs` is not a struct `(name: value, ..)`")?;
            (
                inputs.item.start + open + 1,
                0,
                format!("{field}: {value}, "),
            )
        }
        None => {
            let open = struct_fields(source)
                .ok_or("the frame is not a struct `Frame(..)` to add `inputs` to")?
                .open;
            (open, 0, format!("inputs: ({field}: {value}), "))
        }
    };
    let mut text = String::with_capacity(source.len() + insert.len());
    text.push_str(&source[..at]);
    text.push_str(&insert);
    text.push_str(&source[at + replaced..]);
    Ok(text)
}

/// `source` with field `field` of resource `resource` set to `value` (RON text), e.g. a
/// reference that needs a target at full size: `size: Relative(1.0)`.
pub fn set_resource_field(
    source: &str,
    resource: &str,
    field: &str,
    value: &str,
) -> Result<String, String> {
    let (desc, map) = fg_graph::parse::parse(source).map_err(|e| e.message.clone())?;
    let index = desc
        .resources
        .iter()
        .position(|r| r.name() == resource)
        .ok_or_else(|| format!("no resource '{resource}' in the frame"))?;
    let spans = map.resource(index);
    let (at, replaced, insert) = match spans.fields.get(field) {
        Some(span) => (span.start, span.len(), value.to_string()),
        None => {
            let item = spans.item.clone();
            let open = source
                .get(item.clone())
                .and_then(|text| text.find('('))
                .ok_or_else(|| format!("resource '{resource}' has no `(` to add `{field}` to"))?;
            (item.start + open + 1, 0, format!("{field}: {value}, "))
        }
    };
    let mut text = String::with_capacity(source.len() + insert.len());
    text.push_str(&source[..at]);
    text.push_str(&insert);
    text.push_str(&source[at + replaced..]);
    Ok(text)
}

/// `source` with `reads` (`(resource: "x", usage: StorageRead)` items, RON text) added after
/// pass `pass`'s declared reads: for a reference mode that binds more than production does, its
/// extra bindings after production's.
pub fn add_reads(source: &str, pass: &str, reads: &[String]) -> Result<String, String> {
    if reads.is_empty() {
        return Ok(source.to_string());
    }
    let (desc, map) = fg_graph::parse::parse(source).map_err(|e| e.message.clone())?;
    let index = desc
        .passes
        .iter()
        .position(|p| p.name == pass)
        .ok_or_else(|| format!("no pass '{pass}' in the frame to add reads to"))?;
    let items = reads.join(", ");
    let spans = &map.pass(index).spans;
    let (at, insert) = match spans.fields.get("reads") {
        Some(list) => {
            let text = source.get(list.clone()).unwrap_or("");
            let (Some(open), Some(close)) = (text.find('['), text.rfind(']')) else {
                return Err(format!("the reads of pass '{pass}' are not a list"));
            };
            let inside = text[open + 1..close].trim_end();
            let separator = if inside.trim().is_empty() || inside.ends_with(',') {
                " "
            } else {
                ", "
            };
            (
                list.start + open + 1 + inside.len(),
                format!("{separator}{items}"),
            )
        }
        None => (
            pass_open(&map, index, source).ok_or("the pass has no `Pass(` to add reads to")?,
            format!("reads: [{items}], "),
        ),
    };
    let mut text = source.to_string();
    text.insert_str(at, &insert);
    Ok(text)
}

/// `source` with the accesses of pass `pass` to resource `from` naming `to` instead: for a
/// reference that writes a target of its own where production works in place, and the passes
/// that read that target after it.
pub fn rename_accesses(source: &str, pass: &str, from: &str, to: &str) -> Result<String, String> {
    let (desc, map) = fg_graph::parse::parse(source).map_err(|e| e.message.clone())?;
    let index = desc
        .passes
        .iter()
        .position(|p| p.name == pass)
        .ok_or_else(|| format!("no pass '{pass}' in the frame to rename accesses in"))?;
    let (declared, spans) = (&desc.passes[index], map.pass(index));
    let accesses = declared.reads.iter().zip(&spans.reads);
    let mut at: Vec<std::ops::Range<usize>> = accesses
        .chain(declared.writes.iter().zip(&spans.writes))
        .filter(|(access, _)| access.resource == from)
        .filter_map(|(_, spans)| spans.fields.get("resource").cloned())
        .collect();
    if at.is_empty() {
        return Err(format!("pass '{pass}' has no access to '{from}' to rename"));
    }
    at.sort_by_key(|span| std::cmp::Reverse(span.start));
    let mut text = source.to_string();
    for span in at {
        text.replace_range(span, &format!("{to:?}"));
    }
    Ok(text)
}

/// `source` with `items` (RON resource items, e.g. `Texture(name: "x", format: "rgba8unorm")`)
/// added to its resources.
pub fn add_resources(source: &str, items: &[String]) -> Result<String, String> {
    if items.is_empty() {
        return Ok(source.to_string());
    }
    let (_, map) = fg_graph::parse::parse(source).map_err(|e| e.message.clone())?;
    let at = list_start(&map, source, "resources")?;
    let mut text = source.to_string();
    text.insert_str(at, &format!("{}, ", items.join(", ")));
    Ok(text)
}

/// Just after the `[` of the frame's list `field`.
fn list_start(map: &SourceMap, source: &str, field: &str) -> Result<usize, String> {
    let span = map.field(field);
    source
        .get(span.clone())
        .and_then(|list| list.find('['))
        .map(|open| span.start + open + 1)
        .ok_or_else(|| format!("the frame has no `{field}: [..]` list to add to"))
}

/// The output a technique's own term is read from (see [`add_term_view`]).
pub const TERM_OUTPUT: &str = "sweep_term";

/// `source` with one more output, `sweep_term`: a `debug_view` pass showing the first channel of
/// `resource` (a technique's own output, e.g. the AO term the final image hides) at the frame's
/// resolution.
pub fn add_term_view(source: &str, resource: &str) -> Result<String, String> {
    let (desc, map) = fg_graph::parse::parse(source).map_err(|e| e.message.clone())?;
    if !desc.resources.iter().any(|r| r.name() == resource) {
        return Err(format!(
            "no resource '{resource}' in the frame to read the term from"
        ));
    }
    let inserts = [
        (
            "resources",
            format!(
                "Texture(name: \"{TERM_OUTPUT}\", format: \"rgba8unorm\", lifetime: Imported), "
            ),
        ),
        (
            "passes",
            format!(
                "Pass(name: \"{TERM_OUTPUT}\", kind: \"debug_view\", \
                 reads: [(resource: \"{resource}\", usage: Sampled)], \
                 writes: [(resource: \"{TERM_OUTPUT}\", usage: ColorAttachment)], \
                 params: (show: \"red\")), "
            ),
        ),
        ("outputs", format!("\"{TERM_OUTPUT}\", ")),
    ];
    let mut at: Vec<(usize, String)> = inserts
        .into_iter()
        .map(|(field, text)| Ok((list_start(&map, source, field)?, text)))
        .collect::<Result<_, String>>()?;
    // From the end, so earlier offsets stay valid.
    at.sort_by_key(|(offset, _)| std::cmp::Reverse(*offset));
    let mut text = source.to_string();
    for (offset, insert) in at {
        text.insert_str(offset, &insert);
    }
    Ok(text)
}

/// Just after the opening parenthesis of pass `index`.
fn pass_open(map: &SourceMap, index: usize, source: &str) -> Option<usize> {
    let item = map.pass(index).spans.item.clone();
    Some(item.start + source.get(item)?.find('(')? + 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    const FRAME: &str = r#"Frame(
    name: "t",
    resolution: (64, 32),
    resources: [Texture(name: "a", format: "rgba8unorm")],
    passes: [
        Pass(name: "one", kind: "k", writes: [(resource: "a", usage: ColorAttachment)],
             params: (samples: 12, /* kept */ mode: "screen")),
        Pass(name: "two", kind: "k", reads: [(resource: "a", usage: Sampled)], side_effect: true),
    ],
)"#;

    fn edit(pass: &str, param: &str, value: &str) -> ParamEdit {
        ParamEdit {
            pass: Some(pass.into()),
            param: param.into(),
            value: value.into(),
        }
    }

    fn params_of(text: &str, pass: &str) -> ron::Value {
        let (desc, _) = fg_graph::parse::parse(text).unwrap();
        desc.passes
            .into_iter()
            .find(|p| p.name == pass)
            .unwrap()
            .params
            .unwrap()
    }

    fn input(field: &str, value: &str) -> ParamEdit {
        ParamEdit {
            pass: None,
            param: field.into(),
            value: value.into(),
        }
    }

    #[test]
    fn an_input_edit_adds_the_inputs_section_then_sets_its_fields() {
        let added = apply(
            FRAME,
            &[input("scene", "\"sweeps/scenes/particles_close.ron\"")],
        )
        .unwrap();
        let (desc, _) = fg_graph::parse::parse(&added).unwrap();
        assert_eq!(
            desc.inputs.scene.as_deref(),
            Some("sweeps/scenes/particles_close.ron")
        );
        let more = apply(
            &added,
            &[
                input("seconds_per_frame", "0.1"),
                input("scene", "\"other.ron\""),
            ],
        )
        .unwrap();
        let (desc, _) = fg_graph::parse::parse(&more).unwrap();
        assert_eq!(desc.inputs.scene.as_deref(), Some("other.ron"));
        assert_eq!(desc.inputs.seconds_per_frame, 0.1);
        assert_eq!(desc.passes, fg_graph::parse::parse(FRAME).unwrap().0.passes);
    }

    #[test]
    fn an_existing_param_is_replaced_and_the_rest_of_the_text_kept() {
        let text = apply(FRAME, &[edit("one", "samples", "48")]).unwrap();
        assert_eq!(text, FRAME.replace("samples: 12", "samples: 48"));
    }

    #[test]
    fn a_missing_param_or_params_field_is_added() {
        let text = apply(
            FRAME,
            &[
                edit("one", "radius", "2.0"),
                edit("two", "mode", "\"reference\""),
            ],
        )
        .unwrap();
        let one: ron::Value =
            ron::from_str(r#"(radius: 2.0, samples: 12, mode: "screen")"#).unwrap();
        assert_eq!(params_of(&text, "one"), one);
        assert_eq!(
            params_of(&text, "two"),
            ron::from_str::<ron::Value>(r#"(mode: "reference")"#).unwrap()
        );
    }

    #[test]
    fn a_term_view_adds_a_resource_a_pass_and_an_output() {
        let frame = FRAME.replace("    passes: [", "    outputs: [\"a\"],\n    passes: [");
        let text = add_term_view(&frame, "a").unwrap();
        let (desc, _) = fg_graph::parse::parse(&text).unwrap();
        assert_eq!(desc.outputs, [TERM_OUTPUT, "a"]);
        let view = desc.passes.iter().find(|p| p.name == TERM_OUTPUT).unwrap();
        assert_eq!(
            (view.kind.as_str(), view.reads[0].resource.as_str()),
            ("debug_view", "a")
        );
        assert!(desc.resources.iter().any(|r| r.name() == TERM_OUTPUT));
        assert!(
            add_term_view(&frame, "nothing")
                .unwrap_err()
                .contains("no resource 'nothing'")
        );
    }

    #[test]
    fn reads_are_added_after_the_declared_ones_or_as_a_new_list() {
        let read = r#"(resource: "a", usage: StorageRead)"#.to_string();
        let text = add_reads(FRAME, "two", std::slice::from_ref(&read)).unwrap();
        let text = add_reads(&text, "one", &[read]).unwrap();
        let (desc, _) = fg_graph::parse::parse(&text).unwrap();
        let reads = |name: &str| -> Vec<(String, fg_graph::desc::Usage)> {
            let pass = desc.passes.iter().find(|p| p.name == name).unwrap();
            pass.reads
                .iter()
                .map(|r| (r.resource.clone(), r.usage))
                .collect()
        };
        use fg_graph::desc::Usage::{Sampled, StorageRead};
        assert_eq!(
            reads("two"),
            [("a".into(), Sampled), ("a".into(), StorageRead)]
        );
        assert_eq!(reads("one"), [("a".into(), StorageRead)]);
        // A list ending in a trailing comma takes the new item after it.
        let trailing = FRAME.replace("usage: Sampled)]", "usage: Sampled),\n]");
        let uniform = r#"(resource: "a", usage: Uniform)"#.to_string();
        let text = add_reads(&trailing, "two", &[uniform]).unwrap();
        assert!(fg_graph::parse::parse(&text).is_ok(), "{text}");
    }

    #[test]
    fn a_resource_field_is_replaced_or_added() {
        let text = set_resource_field(FRAME, "a", "format", "\"rgba16float\"").unwrap();
        let text = set_resource_field(&text, "a", "size", "Relative(0.5)").unwrap();
        let (desc, _) = fg_graph::parse::parse(&text).unwrap();
        let fg_graph::desc::ResourceDesc::Texture(texture) = &desc.resources[0] else {
            panic!("a texture")
        };
        assert_eq!(texture.format, "rgba16float");
        assert_eq!(texture.size, fg_graph::desc::SizeDesc::Relative(0.5));
        assert!(set_resource_field(FRAME, "b", "size", "Relative(1.0)").is_err());
    }

    #[test]
    fn accesses_are_renamed_and_resources_added() {
        let text = add_resources(
            FRAME,
            &[r#"Texture(name: "b", format: "rgba8unorm")"#.into()],
        )
        .unwrap();
        let text = rename_accesses(&text, "two", "a", "b").unwrap();
        let (desc, _) = fg_graph::parse::parse(&text).unwrap();
        assert_eq!(
            desc.resources.iter().map(|r| r.name()).collect::<Vec<_>>(),
            ["b", "a"]
        );
        assert_eq!(desc.passes[1].reads[0].resource, "b");
        assert_eq!(desc.passes[0].writes[0].resource, "a");
        let error = rename_accesses(FRAME, "two", "c", "b").unwrap_err();
        assert!(error.contains("no access to 'c'"), "{error}");
        assert!(rename_accesses(FRAME, "three", "a", "b").is_err());
    }

    #[test]
    fn an_unknown_pass_is_an_error_naming_the_passes() {
        let error = apply(FRAME, &[edit("three", "samples", "1")]).unwrap_err();
        assert!(
            error.contains("no pass 'three'") && error.contains("one, two"),
            "{error}"
        );
    }
}
