//! Passes set up on wgpu's noop device (`Gpu::dry_run`, what `fgc check` uses): no GPU needed.

use fg_passes::{ExecOptions, Executor, Gpu, Registry};

const ROOM: &str = include_str!("../frames/doom_room.ron");
const SCENE: &str = r#"(file: "scene/scenes/doom_room.ron")"#;

fn set_up(gpu: &Gpu, source: &str) -> Result<(), String> {
    let compiled = fg_graph::compile_source("doom_room.ron", source, &Default::default())
        .map_err(|e| format!("{:?}", e.reports()))?;
    Executor::new(
        gpu,
        &compiled.graph,
        &compiled.schedule,
        &Registry::builtin(),
        &ExecOptions::default(),
    )
    .map(drop)
    .map_err(|e| e.to_string())
}

/// The scene cache is keyed by the file's text: a scene edited between two set-ups (a hot
/// reload) is read and built again, so a broken edit is an error, not the stale scene.
#[test]
fn an_edited_scene_file_is_built_again() {
    let gpu = Gpu::dry_run().expect("wgpu's noop device");
    let dir = std::env::temp_dir().join(format!("fgc-dry-run-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scene_file = dir.join("room.ron");
    let scene = std::fs::read_to_string("scene/scenes/doom_room.ron").unwrap();
    std::fs::write(&scene_file, &scene).unwrap();
    let frame = ROOM.replace(
        SCENE,
        &format!("(file: {:?})", scene_file.display().to_string()),
    );
    assert!(frame.contains("fgc-dry-run"));
    set_up(&gpu, &frame).expect("the room sets up");
    // The same scene again (from the cache) and then an edit that breaks it.
    set_up(&gpu, &frame).expect("the room sets up twice");
    std::fs::write(&scene_file, scene.replacen("seed: 2016", "seed: -", 1)).unwrap();
    let error = set_up(&gpu, &frame).expect_err("a broken scene file is an error");
    assert!(error.contains("room.ron:5:"), "{error}");
    std::fs::remove_dir_all(&dir).ok();
    assert!(
        gpu.validation_errors().is_empty(),
        "{:?}",
        gpu.validation_errors()
    );
}

/// What `fgc run --watch` watches beside the frame: every scene file its passes name, once.
#[test]
fn scene_files_are_the_files_the_passes_name() {
    let compiled = fg_graph::compile_source(
        "doom.ron",
        include_str!("../frames/doom.ron"),
        &Default::default(),
    )
    .unwrap_or_else(|e| panic!("{:?}", e.reports()));
    let files = fg_passes::passes::clustered::room::scene_files(&compiled.graph);
    assert_eq!(
        files,
        vec![std::path::PathBuf::from("scene/scenes/doom_room.ron")]
    );
    let minimal = fg_graph::compile_source(
        "minimal.ron",
        include_str!("../frames/minimal.ron"),
        &Default::default(),
    )
    .unwrap_or_else(|e| panic!("{:?}", e.reports()));
    assert!(fg_passes::passes::clustered::room::scene_files(&minimal.graph).is_empty());
}
