//! Passes set up on wgpu's noop device (`Gpu::dry_run`, what `fgc check` uses): no GPU needed.
//! The scene cache sees edits, `--watch` finds the files the frame's inputs name, and every documented numeric
//! param of every kind survives hostile values (refused, never a panic).

use fg_passes::{ExecOptions, Executor, Gpu, Registry};

const ROOM: &str = include_str!("../frames/doom_room.ron");
const SCENE: &str = r#"scene: "scene/scenes/doom_room.ron""#;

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
        &format!("scene: {:?}", scene_file.display().to_string()),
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

/// A room pass in a frame whose `inputs` name no scene is refused at that pass, saying what to
/// add (the scene used to default per pass; now the frame names it once).
#[test]
fn a_room_pass_without_the_frames_scene_is_refused_naming_the_inputs_field() {
    let gpu = Gpu::dry_run().expect("wgpu's noop device");
    let line = ROOM.lines().find(|l| l.contains(SCENE)).unwrap();
    let frame = ROOM.replace(&format!("{line}\n"), "");
    assert!(
        !frame.contains("inputs:"),
        "doom_room.ron has one inputs line"
    );
    let error = set_up(&gpu, &frame).expect_err("no scene is an error");
    assert!(
        error.contains("pass 'shadows'")
            && error
                .contains("kind 'shadow_atlas' draws the frame's scene, but the frame names none")
            && error.contains(r#"inputs: (scene: "scene/scenes/doom_room.ron")"#),
        "{error}"
    );
}

/// What `fgc run --watch` watches beside the frame: the files its `inputs` name.
#[test]
fn watched_files_are_the_files_the_frame_inputs_name() {
    let compiled = fg_graph::compile_source(
        "doom.ron",
        include_str!("../frames/doom.ron"),
        &Default::default(),
    )
    .unwrap_or_else(|e| panic!("{:?}", e.reports()));
    let files = fg_passes::passes::clustered::room::input_files(&compiled.graph);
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
    assert!(fg_passes::passes::clustered::room::input_files(&minimal.graph).is_empty());
}

/// The numeric params of every kind, as docs/PASSES.md's tables list them: `(kind, param, type)`.
fn documented_numeric_params() -> Vec<(String, String, String)> {
    let docs = std::fs::read_to_string("docs/PASSES.md").unwrap();
    let mut kind = String::new();
    let mut params = Vec::new();
    for line in docs.lines() {
        if let Some(heading) = line.strip_prefix("### `") {
            kind = heading.trim_end_matches('`').to_string();
        }
        let cells: Vec<&str> = line.split('|').map(str::trim).collect();
        if cells.len() > 3 && cells[1].starts_with('`') && !kind.is_empty() {
            let ty = cells[2];
            if [
                "f32",
                "u32",
                "u32, optional",
                "(f32, f32, f32)",
                "(u32, u32, u32)",
            ]
            .contains(&ty)
            {
                params.push((
                    kind.clone(),
                    cells[1].trim_matches('`').to_string(),
                    ty.to_string(),
                ));
            }
        }
    }
    params
}

/// `source` with `name: value` in the params of the first pass of `kind` (replacing the value
/// the pass gives, or added).
fn with_param(source: &str, kind: &str, name: &str, value: &str) -> Option<String> {
    let at = source.find(&format!("kind: \"{kind}\""))?;
    let end = at + source[at..].find("\n        ),")?;
    let pass = &source[at..end];
    let edited = match pass.find("params: (") {
        Some(p) => {
            let body = &pass[p + "params: (".len()..];
            match body.find(&format!("{name}: ")) {
                Some(n) => {
                    let value_start = n + name.len() + 2;
                    let rest = &body[value_start..];
                    let length = if rest.starts_with('(') {
                        rest.find(')')? + 1
                    } else {
                        rest.find([',', ')'])?
                    };
                    format!(
                        "{}params: ({}{value}{}",
                        &pass[..p],
                        &body[..value_start],
                        &body[value_start + length..]
                    )
                }
                None => format!("{}params: ({name}: {value}, {body}", &pass[..p]),
            }
        }
        None => {
            let line_end = pass.find('\n')?;
            format!(
                "{}\n            params: ({name}: {value}),{}",
                &pass[..line_end],
                &pass[line_end..]
            )
        }
    };
    Some(format!("{}{edited}{}", &source[..at], &source[end..]))
}

/// Every documented numeric param of every kind, given hostile values (negative, zero, huge, NaN,
/// infinite): setting the frame up never panics, a non-finite number is always refused, and
/// every param the docs list is one the kind reads.
#[test]
fn hostile_params_are_refused_never_a_panic() {
    let gpu = Gpu::dry_run().expect("wgpu's noop device");
    let frames = [
        include_str!("../frames/doom.ron"),
        include_str!("frames/doom_post.ron"),
        include_str!("../frames/minimal.ron"),
    ];
    // The editing reaches the pass: a pass without params, and a value replaced in place.
    let bloom = with_param(frames[0], "bloom", "levels", "9").unwrap();
    let refused = set_up(&gpu, &bloom).unwrap_err();
    assert!(refused.contains("levels 9: expected 1..=8"), "{refused}");
    let grid = with_param(frames[0], "cluster_upload", "grid", "(0, 8, 24)").unwrap();
    assert!(grid.contains("grid: (0, 8, 24), jitter: true)"), "{grid}");
    assert!(set_up(&gpu, &grid).is_err());
    let params = documented_numeric_params();
    assert!(
        params.len() > 30,
        "found only {} params in the docs",
        params.len()
    );
    let mut tried = 0;
    let mut problems = Vec::new();
    for (kind, name, ty) in &params {
        let Some(frame) = frames
            .iter()
            .find(|f| f.contains(&format!("kind: \"{kind}\"")))
        else {
            problems.push(format!("{kind}: no frame uses it"));
            continue;
        };
        let values: &[(&str, bool)] = match ty.as_str() {
            "f32" => &[
                ("-1.0", true),
                ("0.0", true),
                ("1e30", true),
                ("NaN", false),
                ("inf", false),
                ("-inf", false),
            ],
            "u32" => &[("0", true), ("1", true), ("4294967295", true)],
            "u32, optional" => &[("Some(0)", true), ("Some(4294967295)", true)],
            "(f32, f32, f32)" => &[
                ("(-1.0, -1.0, -1.0)", true),
                ("(NaN, 0.0, 0.0)", false),
                ("(inf, 1.0, 1.0)", false),
            ],
            _ => &[
                ("(0, 0, 0)", true),
                ("(1, 1, 1)", true),
                ("(4096, 4096, 4096)", true),
                ("(65536, 65536, 1)", true),
            ],
        };
        for (value, may_pass) in values {
            let Some(source) = with_param(frame, kind, name, value) else {
                problems.push(format!("{kind}: cannot edit its pass"));
                continue;
            };
            // The edit must leave a frame that compiles: refusing it is the passes' job.
            if let Err(errors) =
                fg_graph::compile_source("edited.ron", &source, &Default::default())
            {
                problems.push(format!(
                    "{kind} {name}: {value} broke the frame: {:?}",
                    errors.reports()
                ));
                continue;
            }
            tried += 1;
            let outcome =
                std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| set_up(&gpu, &source)));
            match outcome {
                Err(_) => problems.push(format!("{kind} {name}: {value} panicked")),
                Ok(Ok(())) if !may_pass => {
                    problems.push(format!("{kind} {name}: {value} was accepted"))
                }
                Ok(Err(error)) if error.contains("Unexpected field") => problems.push(format!(
                    "{kind}: docs/PASSES.md lists `{name}`, which the kind does not have"
                )),
                Ok(_) => {}
            }
        }
    }
    eprintln!("{tried} hostile params tried");
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

/// The line of the frame a setup error points at (`None`: no setup error).
fn setup_error_line(gpu: &Gpu, source: &str) -> Option<(String, String)> {
    let compiled = fg_graph::compile_source("edited.ron", source, &Default::default()).ok()?;
    let error = match Executor::new(
        gpu,
        &compiled.graph,
        &compiled.schedule,
        &Registry::builtin(),
        &ExecOptions::default(),
    ) {
        Err(fg_passes::ExecError::Setup(error)) => error,
        _ => return None,
    };
    let start = error.span().start;
    let line_start = source[..start].rfind('\n').map_or(0, |i| i + 1);
    let line_end = start + source[start..].find('\n').unwrap_or(source.len() - start);
    Some((
        error.to_string(),
        source[line_start..line_end].trim().to_string(),
    ))
}

/// A mode whose optional reads the pass does not declare is refused at the param that selects
/// it, naming the slots it lacks; a declared param out of its range, or not one of its
/// choices, at its own line.
#[test]
fn a_mode_without_its_optional_reads_is_refused_at_the_mode() {
    let gpu = Gpu::dry_run().expect("wgpu's noop device");
    let doom = include_str!("../frames/doom.ron");
    let cases = [
        (
            "particles",
            "lighting",
            "\"per_pixel\"",
            "lighting: \"per_pixel\" reads `shadow_atlas` (sampled), `cluster_offsets` (storage_read), `cluster_items` (storage_read), `light_data` (storage_read), `shadow_casters` (storage_read), which this pass does not declare",
        ),
        (
            "glass",
            "blur",
            "\"reference\"",
            "blur: \"reference\" reads `source` (sampled), which this pass does not declare",
        ),
        (
            "glass",
            "refraction",
            "0.9",
            "refraction must be a number in [0, 0.5], got 0.9",
        ),
        (
            "particles",
            "lighting",
            "\"bicubic\"",
            "lighting 'bicubic': expected \"atlas\" or \"per_pixel\"",
        ),
        (
            "particle_light_atlas",
            "max_tile",
            "48",
            "max_tile 48: expected 8, 16, 32 or 64",
        ),
        (
            "particle_light_atlas",
            "ambient",
            "(0.03, -1.0, 0.035)",
            "ambient must be three numbers from (0, 0, 0) to (10000, 10000, 10000), channel by channel, got (0.03, -1, 0.035)",
        ),
    ];
    for (kind, param, value, expected) in cases {
        let source = with_param(doom, kind, param, value).unwrap();
        let (message, line) = setup_error_line(&gpu, &source)
            .unwrap_or_else(|| panic!("{kind} {param}: {value} was not a setup error"));
        assert!(message.contains(expected), "{kind}: {message}");
        assert!(
            line.contains(&format!("{param}: {value}")),
            "{kind} {param}: the error points at `{line}`"
        );
    }
    // Declared while the chain is selected, glass's optional read is refused too.
    let chain_with_source = doom.replace(
        "                (resource: \"glass_chain\", usage: Sampled),\n",
        "                (resource: \"glass_chain\", usage: Sampled),\n                (resource: \"normals\", usage: Sampled),\n",
    );
    assert_ne!(chain_with_source, doom);
    let (message, _) = setup_error_line(&gpu, &chain_with_source).unwrap();
    assert!(
        message.contains("reads one sampled texture, the blur chain"),
        "{message}"
    );
}

/// docs/PASSES.md's signature lines and params tables are generated from the kinds'
/// declarations (`fg_passes::decl`); `FGC_BLESS=1` rewrites them.
#[test]
fn passes_md_tables_are_the_declarations() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/PASSES.md");
    let docs = std::fs::read_to_string(&path).unwrap();
    let decls = fg_passes::Registry::builtin().decls();
    assert!(decls.len() >= 7, "{} declared kinds", decls.len());
    let generated =
        fg_passes::decl::regenerate_docs(&docs, &decls).unwrap_or_else(|e| panic!("{e}"));
    if generated == docs {
        return;
    }
    if std::env::var_os("FGC_BLESS").is_some() {
        std::fs::write(&path, generated).unwrap();
        return;
    }
    let stale: Vec<&str> = decls
        .iter()
        .map(|(kind, _)| *kind)
        .filter(|kind| {
            let (begin, end) = fg_passes::decl::doc_markers(kind);
            let part = |text: &str| {
                let start = text.find(&begin).unwrap();
                text[start..text.find(&end).unwrap()].to_string()
            };
            part(&docs) != part(&generated)
        })
        .collect();
    panic!(
        "docs/PASSES.md is stale for {stale:?}: run `FGC_BLESS=1 cargo test --test dry_run passes_md`"
    );
}
