//! `fgc check` on frames whose scene file is edited (issue 20): every mistake is reported at the
//! scene file's line with its snippet and the frame and pass that asked for the scene; no count
//! aborts the process.

use std::path::{Path, PathBuf};
use std::process::Command;

const SCENE: &str = include_str!("../scene/scenes/doom_room.ron");

/// A scratch directory of this test's own.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("fgc-cli-scene-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Writes `scene` as `scene/scenes/doom_room.ron` under `dir`, and the shipped `frame` as
/// `frame.ron`: fgc runs in `dir`, so every pass that names the scene, or takes it by default,
/// finds the edited one (and the paths in messages are short enough not to be wrapped).
fn frame_with_scene(dir: &Path, frame: &str, scene: &str) {
    std::fs::create_dir_all(dir.join("scene/scenes")).unwrap();
    std::fs::write(dir.join(EDITED), scene).unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    std::fs::copy(root.join(frame), dir.join("frame.ron")).unwrap();
}

const EDITED: &str = "scene/scenes/doom_room.ron";

/// `fgc check frame.ron` in `dir`: success, and stderr with miette's frame characters and runs
/// of whitespace made one space.
fn check(dir: &Path) -> (bool, String) {
    let output = Command::new(env!("CARGO_BIN_EXE_fgc"))
        .args(["check", "frame.ron"])
        .current_dir(dir)
        .env("NO_COLOR", "1")
        .output()
        .expect("fgc runs");
    let stderr = String::from_utf8_lossy(&output.stderr)
        .replace('│', " ")
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ");
    (output.status.success(), stderr)
}

/// The five aborting edits and its misplaced emitter error, each at its line and column.
#[test]
fn scene_counts_past_their_range_are_errors_at_the_scene_files_line() {
    let dir = scratch("counts");
    for (field, value, message) in [
        (
            "lights: 256",
            "99999999",
            "procedural.lights must be in 0..=4096",
        ),
        ("rooms: 3", "99999999", "procedural.rooms must be in 1..=64"),
        (
            "decals: 128",
            "99999999",
            "procedural.decals must be in 0..=4096",
        ),
        (
            "pillars_per_room: 4",
            "99999999",
            "procedural.pillars_per_room must be in 0..=48",
        ),
        (
            "moving_objects: 4",
            "4294967295",
            "procedural.moving_objects must be in 0..=256",
        ),
        ("count: 48", "300", "an emitter's count must be in 0..=256"),
    ] {
        let name = field.split(':').next().unwrap();
        let edited_line = format!("{name}: {value}");
        let scene = SCENE.replacen(field, &edited_line, 1);
        let at = scene.find(&edited_line).unwrap() + name.len() + 2;
        let line = scene[..at].lines().count();
        let column = at - scene[..at].rfind('\n').unwrap();
        frame_with_scene(&dir, "frames/doom_room.ron", &scene);
        let (ok, stderr) = check(&dir);
        assert!(!ok, "{field}: {stderr}");
        let located = format!("{EDITED}:{line}:{column}: {message}");
        assert!(
            stderr.contains(&located),
            "{field}: wanted {located}\n{stderr}"
        );
        assert!(
            stderr.contains(&edited_line),
            "{field}: the snippet\n{stderr}"
        );
        let asked = "the scene was asked for by pass 'shadows' of frame.ron:45:19";
        assert!(stderr.contains(asked), "{field}: {stderr}");
        assert!(!stderr.contains("panicked") && !stderr.contains("memory allocation"));
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// A scene that does not parse is reported the same way, in the whole DOOM frame too.
#[test]
fn a_scene_syntax_error_names_the_scene_file_and_the_pass() {
    let dir = scratch("syntax");
    let scene = SCENE.replacen("seed: 2016,", "seed: 2016", 1);
    frame_with_scene(&dir, "frames/doom.ron", &scene);
    let (ok, stderr) = check(&dir);
    assert!(!ok, "{stderr}");
    // RON finds the missing comma where the next field starts.
    assert!(
        stderr.contains(&format!("{EDITED}:6:5: Expected comma")),
        "{stderr}"
    );
    assert!(
        stderr.contains("6 camera: (fov_y_degrees"),
        "the snippet: {stderr}"
    );
    assert!(
        stderr.contains("asked for by pass 'shadows' of frame.ron:"),
        "{stderr}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// A frame's override of a procedural count is the frame's mistake: reported at its `inputs`.
#[test]
fn a_frame_override_past_the_range_is_an_error_at_the_frames_pass() {
    let dir = scratch("override");
    let text =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("frames/doom_room.ron"))
            .unwrap()
            .replacen(
                "inputs: (scene: \"scene/scenes/doom_room.ron\")",
                "inputs: (scene: \"scene/scenes/doom_room.ron\", lights: 99999999)",
                1,
            )
            .replace("scene/scenes/doom_room.ron", "edited.ron");
    std::fs::write(dir.join("edited.ron"), SCENE).unwrap();
    std::fs::write(dir.join("frame.ron"), &text).unwrap();
    let (ok, stderr) = check(&dir);
    assert!(!ok, "{stderr}");
    assert!(
        stderr.contains("scene override: procedural.lights must be in 0..=4096"),
        "{stderr}"
    );
    let at = text.find("99999999").unwrap();
    let (line, column) = (
        text[..at].lines().count(),
        at - text[..at].rfind('\n').unwrap(),
    );
    assert!(
        stderr.contains(&format!("frame.ron:{line}:{column}")),
        "at the inputs field: {stderr}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// Each procedural count at the edges of its range, in the whole DOOM frame: `fgc check` sets
/// every pass up with it and either accepts it or refuses it cleanly (the frame's buffers may
/// hold fewer items than the scene format allows: that is the frame's error, at its pass).
#[test]
fn the_edges_of_every_range_set_the_doom_frame_up_or_fail_cleanly() {
    let dir = scratch("edges");
    let mut accepted = 0;
    for (field, edges) in [
        ("rooms: 3", ["1", "64"]),
        ("lights: 256", ["0", "4096"]),
        ("projector_percent: 25", ["0", "100"]),
        ("decals: 128", ["0", "4096"]),
        ("probes: 8", ["0", "256"]),
        ("moving_objects: 4", ["0", "256"]),
        ("pillars_per_room: 4", ["0", "48"]),
        ("crates_per_room: 8", ["0", "200"]),
        ("count: 48", ["0", "256"]),
    ] {
        let name = field.split(':').next().unwrap();
        for value in edges {
            let scene = SCENE.replacen(field, &format!("{name}: {value}"), 1);
            frame_with_scene(&dir, "frames/doom.ron", &scene);
            let output = Command::new(env!("CARGO_BIN_EXE_fgc"))
                .args(["check", "frame.ron"])
                .current_dir(&dir)
                .env("NO_COLOR", "1")
                .output()
                .expect("fgc runs");
            let stderr = String::from_utf8_lossy(&output.stderr);
            let code = output.status.code();
            assert!(
                matches!(code, Some(0 | 1)) && !stderr.contains("panicked"),
                "{name}: {value}: exit {code:?}\n{stderr}"
            );
            if code == Some(0) {
                accepted += 1;
            } else {
                let first = stderr.lines().next().unwrap_or_default();
                println!("{name}: {value} refused: {first}");
                assert!(
                    stderr.contains("frame.ron:"),
                    "{name}: {value}: at the frame's pass\n{stderr}"
                );
            }
        }
    }
    assert!(accepted >= 9, "only {accepted} of 18 edges accepted");
    std::fs::remove_dir_all(&dir).ok();
}
