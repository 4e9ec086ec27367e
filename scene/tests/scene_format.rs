//! The scene RON format: the default file loads, bad numbers and bad cameras are clear errors
//! with a line and column, never panics.

use fg_scene::*;
use std::path::Path;

fn default_scene_path() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/doom_room.ron")
}

#[test]
fn default_scene_file_builds_a_doom_room() {
    let desc = load_scene_desc(&default_scene_path()).unwrap();
    let scene = build_scene(&desc).unwrap();
    assert_eq!(
        (scene.lights.len(), scene.decals.len(), scene.probes.len()),
        (256, 128, 8)
    );
    assert_eq!(scene.camera_path.keyframes.len(), 4);
    assert_eq!((scene.emitters.len(), scene.glass_panes.len()), (4, 2));
    let camera = scene.camera_at(6.0, 16.0 / 9.0).unwrap();
    let clusters = build_clusters(&camera, &scene.cluster_items(), &GridConfig::default());
    assert!(!clusters.stats.anything_dropped());
    assert!(clusters.stats.lights.packed > 20, "{:?}", clusters.stats);
}

#[test]
fn description_round_trips_through_ron() {
    let desc = load_scene_desc(&default_scene_path()).unwrap();
    let text = fg_scene::desc::scene_desc_to_ron(&desc);
    assert_eq!(parse_scene_desc(&text, "round-trip").unwrap(), desc);
}

const LIGHT_SCENE: &str = r#"(
    name: "one light",
    camera: (fov_y_degrees: 60.0, near: 0.1, far: 100.0),
    lights: [
        (shape: Point((center: (0.0, 1.0, -5.0), half_extents: (2.0, 2.0, 2.0)))),
        (shape: Point((center: (0.0, 1.0, -5.0), half_extents: (2.0, VALUE, 2.0)))),
    ],
)"#;

fn parse_with(value: &str) -> Result<SceneDesc, SceneError> {
    parse_scene_desc(&LIGHT_SCENE.replace("VALUE", value), "light.ron")
}

#[test]
fn finite_values_parse() {
    let desc = parse_with("2.0").unwrap();
    assert_eq!(build_scene(&desc).unwrap().lights.len(), 2);
}

#[test]
fn nan_and_infinite_values_name_line_and_column() {
    for bad in ["NaN", "inf", "-inf", "1e39"] {
        let error = parse_with(bad).unwrap_err();
        let SceneError::Parse {
            line,
            column,
            ref message,
            ..
        } = error
        else {
            panic!("{bad}: {error:?}")
        };
        assert_eq!(line, 6, "{bad}: {error}");
        // The column lands on or just after the bad number inside the half_extents tuple.
        let text_line = LIGHT_SCENE
            .replace("VALUE", bad)
            .lines()
            .nth(5)
            .unwrap()
            .to_string();
        let start = text_line.find(bad).unwrap() + 1;
        assert!(
            column >= start && column <= start + bad.len() + 2,
            "{bad}: column {column}, token at {start}: {error}"
        );
        assert!(message.contains("finite"), "{message}");
        assert!(error.to_string().starts_with("light.ron:6:"), "{error}");
        println!("{error}");
    }
}

#[test]
fn camera_near_equal_far_is_an_error_at_its_line() {
    let text = LIGHT_SCENE
        .replace("VALUE", "1.0")
        .replace("far: 100.0", "far: 0.1");
    let error = parse_scene_desc(&text, "light.ron").unwrap_err();
    let SceneError::Parse {
        line, ref message, ..
    } = error
    else {
        panic!("{error:?}")
    };
    assert_eq!(line, 3, "{error}");
    assert!(message.contains("near = 0.1 >= far = 0.1"), "{message}");
}

#[test]
fn camera_near_zero_is_an_error() {
    let text = LIGHT_SCENE
        .replace("VALUE", "1.0")
        .replace("near: 0.1", "near: 0.0");
    let error = parse_scene_desc(&text, "light.ron").unwrap_err();
    assert!(error.to_string().contains("near must be > 0"), "{error}");
}

#[test]
fn unknown_field_and_syntax_errors_name_a_position() {
    let error = parse_scene_desc(
        &LIGHT_SCENE
            .replace("VALUE", "1.0")
            .replace("intensity", "x")
            .replace("name:", "nmae:"),
        "light.ron",
    )
    .unwrap_err();
    assert!(
        matches!(error, SceneError::Parse { line: 2, .. }),
        "{error}"
    );
    let error = parse_scene_desc("(name: \"x\", camera: (", "broken.ron").unwrap_err();
    assert!(
        matches!(error, SceneError::Parse { line: 1, .. }),
        "{error}"
    );
}

#[test]
fn negative_extent_is_an_error_naming_the_item() {
    let error = build_scene(&parse_with("-1.0").unwrap()).unwrap_err();
    assert_eq!(
        error.to_string(),
        "lights[1]: half_extents must be >= 0, got [2.0, -1.0, 2.0]"
    );
}
