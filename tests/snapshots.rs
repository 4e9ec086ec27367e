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
/// sub-resource's final contents. Only the reads meant to (noted by `fgc check`) rely on the
/// difference: the lesson on versions, and the DOOM frames' glass chain, which reads the lit
/// buffer that glass then draws onto in place. No other frame changed meaning.
#[test]
fn only_the_intended_reads_see_a_version_other_than_the_final_one() {
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    frame_files(&manifest.join("frames"), &mut files);
    frame_files(&manifest.join("tests/frames"), &mut files);
    files.sort();
    for path in files {
        let compiled = compile_file(&path, &Options::default()).unwrap_or_else(|e| panic!("{e}"));
        let notes: Vec<String> = fg_graph::versions::changed_reads(&compiled.graph)
            .iter()
            .map(|note| note.message.clone())
            .collect();
        let name = path.file_name().unwrap().to_string_lossy();
        let expected: &[&str] = match name.as_ref() {
            "06_versions.ron" => &["pass 'blur' reads the version 'opaque' writes of 'lit'"],
            "doom.ron" | "doom_post.ron" | "particles_reference.ron" => {
                &["pass 'glass_blur0' reads the version 'particles' writes of 'hdr'"]
            }
            _ => &[],
        };
        assert_eq!(
            notes.len(),
            expected.len(),
            "{}: {notes:#?}",
            path.display()
        );
        for (note, start) in notes.iter().zip(expected) {
            assert!(note.starts_with(start), "{}: {note}", path.display());
        }
    }
}
