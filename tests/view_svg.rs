//! `fgc compile --emit svg`: the timeline of every shipped frame is well-formed XML with one
//! block per submission, each titled with its pass's name, and one arrow per cross-queue wait.

use std::path::Path;
use std::process::Command;

fn shipped_frames() -> Vec<String> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files: Vec<String> = ["frames", "frames/learn"]
        .iter()
        .flat_map(|dir| {
            std::fs::read_dir(root.join(dir))
                .unwrap()
                .map(move |e| format!("{dir}/{}", e.unwrap().file_name().to_string_lossy()))
        })
        .filter(|name| name.ends_with(".ron"))
        .collect();
    files.sort();
    files
}

#[test]
fn every_frames_svg_is_xml_naming_every_scheduled_pass() {
    let files = shipped_frames();
    assert!(files.len() >= 8, "{files:?}");
    for file in &files {
        let output = Command::new(env!("CARGO_BIN_EXE_fgc"))
            .args(["compile", file, "--emit", "svg"])
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .output()
            .expect("fgc runs");
        assert!(
            output.status.success(),
            "{file}: {}",
            String::from_utf8_lossy(&output.stderr)
        );
        let text = String::from_utf8(output.stdout).expect("UTF-8");
        let doc = roxmltree::Document::parse(&text)
            .unwrap_or_else(|e| panic!("{file}: not well-formed XML: {e}"));
        assert!(doc.root_element().has_tag_name("svg"), "{file}");

        let compiled = fg_graph::compile_file(
            &Path::new(env!("CARGO_MANIFEST_DIR")).join(file),
            &fg_graph::Options::default(),
        )
        .unwrap();
        let (graph, schedule) = (&compiled.graph, &compiled.schedule);
        let blocks: Vec<_> = doc
            .descendants()
            .filter(|n| n.attribute("class") == Some("block"))
            .collect();
        assert_eq!(
            blocks.len(),
            schedule.submissions.len(),
            "{file}: one block per submission"
        );
        for (s, sub) in schedule.submissions.iter().enumerate() {
            let block = blocks
                .iter()
                .find(|b| b.attribute("data-submission") == Some(s.to_string().as_str()))
                .unwrap_or_else(|| panic!("{file}: no block for submission {s}"));
            let title = block
                .children()
                .find(|n| n.has_tag_name("title"))
                .and_then(|t| t.text())
                .unwrap_or_default();
            let name = &graph.pass(sub.pass).name;
            assert!(
                title.starts_with(&format!("{name} (")),
                "{file}: block {s} is titled '{title}', not pass '{name}'"
            );
        }
        let arrows = doc
            .descendants()
            .filter(|n| n.attribute("class") == Some("wait"))
            .count();
        let waits: usize = schedule.submissions.iter().map(|s| s.waits.len()).sum();
        assert_eq!(arrows, waits, "{file}: one arrow per cross-queue wait");
    }
}
