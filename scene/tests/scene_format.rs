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
fn negative_extent_is_an_error_at_its_line() {
    let error = parse_with("-1.0").unwrap_err();
    assert!(
        matches!(error, SceneError::Parse { line: 6, .. }),
        "{error}"
    );
    assert!(
        error
            .to_string()
            .contains("half_extents must be >= 0, got [2.0, -1.0, 2.0]"),
        "{error}"
    );
}

/// A description built in code has no file: its errors name the item instead.
#[test]
fn built_descriptions_are_checked_before_they_are_built() {
    let mut desc = parse_with("1.0").unwrap();
    desc.lights[1].color = [1.0; 3];
    if let fg_scene::desc::LightShapeDesc::Point(obb) = &mut desc.lights[1].shape {
        obb.half_extents[1] = -1.0;
    }
    let error = build_scene(&desc).unwrap_err();
    assert_eq!(
        error.to_string(),
        "lights[1]: half_extents must be >= 0, got [2.0, -1.0, 2.0]"
    );
    let mut desc = load_scene_desc(&default_scene_path()).unwrap();
    desc.procedural.as_mut().unwrap().lights = 99_999_999;
    let error = build_scene(&desc).unwrap_err();
    assert!(
        error
            .to_string()
            .contains("procedural.lights must be in 0..=4096"),
        "{error}"
    );
}

/// The issue's examples (issue 20): one number of doom_room.ron changed at a time, each an error
/// at the line and column of that number, none an allocation.
#[test]
fn counts_past_their_range_are_errors_at_their_number() {
    let text = std::fs::read_to_string(default_scene_path()).unwrap();
    for (field, value, message) in [
        (
            "lights: 256",
            "99999999",
            "procedural.lights must be in 0..=4096",
        ),
        ("rooms: 3", "99999999", "procedural.rooms must be in 1..=64"),
        ("rooms: 3", "0", "procedural.rooms must be in 1..=64"),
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
        (
            "projector_percent: 25",
            "101",
            "procedural.projector_percent must be in 0..=100",
        ),
        ("count: 48", "257", "an emitter's count must be in 0..=256"),
        (
            "moving_objects: 4",
            "4294967296",
            "Integer is out of bounds",
        ),
    ] {
        let name = field.split(':').next().unwrap();
        let edited = text.replacen(field, &format!("{name}: {value}"), 1);
        assert_ne!(edited, text, "{field}");
        let at = edited.find(&format!("{name}: {value}")).unwrap() + name.len() + 2;
        let line = edited[..at].lines().count();
        let error = load_scene(&edited, "doom_room.ron").unwrap_err();
        let SceneError::Parse {
            line: error_line,
            column,
            ref span,
            ..
        } = error
        else {
            panic!("{field}: {error:?}")
        };
        assert!(error.to_string().contains(message), "{field}: {error}");
        assert_eq!(error_line, line, "{field}: {error}");
        let number_column = at - edited[..at].rfind('\n').unwrap();
        assert!(
            (number_column..=number_column + value.len()).contains(&column),
            "{field}: column {column}, the number at {number_column}: {error}"
        );
        assert!(
            span.start <= at + value.len() && span.end >= span.start,
            "{span:?}"
        );
    }
}

/// A list longer than its range stops at the first item past it, at that item's line.
#[test]
fn a_list_past_its_range_stops_at_the_first_item_too_many() {
    let probe = "(position: (0.0, 1.0, 0.0), influence: (center: (0.0, 1.0, 0.0), half_extents: (1.0, 1.0, 1.0))),\n";
    let text = format!(
        "(\nname: \"probes\",\ncamera: (fov_y_degrees: 60.0, near: 0.1, far: 100.0),\nprobes: [\n{}],\n)",
        probe.repeat(300)
    );
    let error = parse_scene_desc(&text, "probes.ron").unwrap_err();
    assert!(
        matches!(error, SceneError::Parse { line: 261, .. }),
        "the 257th probe is on line 4 + 257: {error}"
    );
    assert!(
        error.to_string().contains("probes has more than 256 items"),
        "{error}"
    );
}

/// A camera keyframe looking straight down, or at itself, makes no camera: refused at its line.
#[test]
fn a_keyframe_that_makes_no_camera_is_an_error_at_its_line() {
    let text = std::fs::read_to_string(default_scene_path()).unwrap();
    let edited = text.replacen("target: (1.0, 1.5, -12.0)", "target: (0.0, -5.0, -2.0)", 1);
    let error = parse_scene_desc(&edited, "doom_room.ron").unwrap_err();
    let line = 1 + text.lines().position(|l| l.contains("time: 0.0")).unwrap();
    assert!(
        matches!(error, SceneError::Parse { line: l, .. } if l == line),
        "{error}"
    );
    assert!(
        error.to_string().contains("straight above or below"),
        "{error}"
    );
}

/// The report shows the scene file's line under the message and who asked for the scene.
#[test]
fn scene_errors_render_the_file_snippet() {
    let text = std::fs::read_to_string(default_scene_path())
        .unwrap()
        .replacen("lights: 256", "lights: 99999999", 1);
    let error = load_scene(&text, "scene/scenes/edited.ron").unwrap_err();
    let mut rendered = String::new();
    miette::GraphicalReportHandler::new_themed(miette::GraphicalTheme::unicode_nocolor())
        .render_report(
            &mut rendered,
            error.report(Some("asked for by pass 'shadows'")).as_ref(),
        )
        .unwrap();
    assert!(
        rendered.contains("scene/scenes/edited.ron:9:"),
        "{rendered}"
    );
    assert!(rendered.contains("lights: 99999999,"), "{rendered}");
    assert!(
        rendered.contains("asked for by pass 'shadows'"),
        "{rendered}"
    );
    assert!(rendered.contains("docs/SCENE.md"), "{rendered}");
}

/// docs/SCENE.md gives every range of `fg_scene::limits`, with its reason, in its field's row.
#[test]
fn the_scene_format_page_gives_every_range() {
    let page =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/SCENE.md"))
            .unwrap();
    for range in fg_scene::limits::RANGES {
        let field = range.field.rsplit(['.', ' ']).next().unwrap();
        let row = format!("| `{field}` |");
        let span = format!("{}..={} ({})", range.min, range.max, range.why);
        assert!(
            page.lines()
                .any(|line| line.starts_with(&row) && line.contains(&span)),
            "docs/SCENE.md has no row {row} with {span}"
        );
    }
}
