//! insta snapshots of the compiled schedule (contract form, RON) of every frame in frames/.
//! A change to a schedule shows up as a reviewable diff of tests/snapshots/*.snap.

use std::path::{Path, PathBuf};

use fg_graph::{Options, compile_file, contract};

fn frame_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            frame_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "ron") {
            out.push(path);
        }
    }
}

#[test]
fn every_frame_schedule_matches_its_snapshot() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("frames");
    let mut files = Vec::new();
    frame_files(&root, &mut files);
    files.sort();
    for path in files {
        let compiled = compile_file(&path, &Options::default()).unwrap_or_else(|e| panic!("{e}"));
        let mut schedule = contract::from_schedule(&compiled.graph, &compiled.schedule);
        schedule.stats.compile_us = 0.0; // the one field that depends on the machine
        let name = path
            .strip_prefix(&root)
            .unwrap()
            .with_extension("")
            .display()
            .to_string()
            .replace('/', "__");
        insta::assert_snapshot!(name, contract::to_ron(&schedule));
    }
}

/// Reads see the writer declared before them (fgc-schedule/2); until then they saw their
/// sub-resource's final contents. Only the lesson on versions relies on the difference (one
/// read, noted by `fgc check`), so no other frame changed meaning.
#[test]
fn only_the_versions_lesson_reads_a_version_other_than_the_final_one() {
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    frame_files(&manifest.join("frames"), &mut files);
    frame_files(&manifest.join("tests/frames"), &mut files);
    files.sort();
    for path in files {
        let compiled = compile_file(&path, &Options::default()).unwrap_or_else(|e| panic!("{e}"));
        let notes = fg_graph::versions::changed_reads(&compiled.graph);
        let expected = usize::from(path.ends_with("learn/06_versions.ron"));
        assert_eq!(notes.len(), expected, "{}: {notes:#?}", path.display());
    }
}
