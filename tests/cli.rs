//! The `fgc` binary end to end: `fgc check` verifies schedules and checks shaders against
//! declarations (no GPU needed); tests/gpu_cli.rs has those that run a frame.

mod common;

use common::{fgc, text};

/// Every frame that ships (frames/ and the teaching frames in frames/learn/) compiles, verifies
/// and, for the kinds the library has, binds exactly what it declares: a pass kind added to the
/// library must not silently break a frame that used the same name.
#[test]
fn check_passes_every_shipped_frame() {
    let mut files: Vec<String> = ["frames", "frames/learn"]
        .iter()
        .flat_map(|dir| {
            std::fs::read_dir(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(dir))
                .unwrap()
                .map(move |entry| format!("{dir}/{}", entry.unwrap().file_name().to_string_lossy()))
        })
        .filter(|name| name.ends_with(".ron"))
        .collect();
    files.sort();
    assert!(files.len() >= 8, "{files:?}");
    for file in &files {
        let output = fgc(&["check", file]);
        let (stdout, stderr) = text(&output);
        assert!(output.status.success(), "{file}: {stdout}\n{stderr}");
    }
}

#[test]
fn check_passes_the_minimal_frame() {
    let output = fgc(&["check", "frames/minimal.ron"]);
    let (stdout, stderr) = text(&output);
    assert!(output.status.success(), "{stdout}\n{stderr}");
    assert!(stdout.contains("frames/minimal.ron: ok"), "{stdout}");
    assert!(
        !stdout.contains("note:"),
        "every minimal.ron kind is implemented: {stdout}"
    );
}

#[test]
fn check_passes_doom() {
    // Every kind of doom.ron is in the library, so check also sets every pass up (noop device).
    let output = fgc(&["check", "frames/doom.ron"]);
    let (stdout, stderr) = text(&output);
    assert!(output.status.success(), "{stdout}\n{stderr}");
    assert!(stdout.contains("frames/doom.ron: ok"), "{stdout}");
}

#[test]
fn check_notes_unimplemented_kinds_without_failing() {
    let output = fgc(&["check", "tests/frames/unknown_kind.ron"]);
    let (stdout, stderr) = text(&output);
    assert!(output.status.success(), "{stdout}\n{stderr}");
    assert!(
        stdout.contains(
            "note: 1 of 1 passes have kinds the pass library does not implement yet (not_in_the_library)"
        ),
        "{stdout}"
    );
}

#[test]
fn check_refuses_a_shader_that_binds_an_undeclared_resource() {
    let output = fgc(&["check", "tests/frames/undeclared_binding.ron"]);
    let (stdout, stderr) = text(&output);
    assert!(!output.status.success(), "{stdout}\n{stderr}");
    assert!(
        stderr.contains("pass 'forward'")
            && stderr.contains("@group(0) @binding(0) `list`")
            && stderr.contains("which the pass does not declare"),
        "{stderr}"
    );
    // A miette report pointing into the file.
    assert!(stderr.contains("undeclared_binding.ron:"), "{stderr}");
    assert!(stderr.contains("1 shader binding error(s)"), "{stderr}");
    assert!(!stdout.contains(": ok"), "{stdout}");
}

/// `fgc check` sets the passes up on wgpu's noop device: a misspelt param, a value out of its
/// range and a composite that disagrees with the frame's `inputs.reflections` are errors at their pass, before any GPU is
/// involved.
#[test]
fn check_refuses_bad_params_at_their_line() {
    let doom = std::fs::read_to_string("frames/doom.ron").unwrap();
    let dir = std::env::temp_dir().join(format!("fgc-check-params-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (name, from, to, expected) in [
        (
            "misspelt",
            "jitter: true",
            "jiter: true",
            "pass 'cluster_upload': bad params: Unexpected field named `jiter`",
        ),
        (
            "out_of_range",
            "bloom_strength: 0.5",
            "bloom_strength: 500.0",
            "pass 'tonemap': bloom_strength must be a number in [0, 100], got 500",
        ),
        (
            "negative_colour",
            r#"mode: "clustered"),"#,
            r#"mode: "clustered", ambient: (0.1, -1.0, 0.0)),"#,
            "pass 'opaque': ambient must be three finite numbers >= 0 (a linear colour), got (0.1, -1, 0)",
        ),
        (
            "reflections_twice",
            "reflections: Deferred",
            "reflections: Forward",
            "pass 'composite': reflections: true would count the probes' reflections twice",
        ),
    ] {
        assert!(doom.contains(from), "{from}");
        let line = doom[..doom.find(from).unwrap()].lines().count();
        let file = dir.join(format!("{name}.ron"));
        std::fs::write(&file, doom.replacen(from, to, 1)).unwrap();
        let output = fgc(&["check", file.to_str().unwrap()]);
        let (stdout, stderr) = text(&output);
        assert!(!output.status.success(), "{name}: {stdout}");
        assert!(stderr.contains(expected), "{name}: {stderr}");
        // The misspelt field is marked on its own line; a range error at its pass's name.
        if name == "misspelt" {
            assert!(
                stderr.contains(&format!("{name}.ron:{line}:")),
                "{name}: {stderr}"
            );
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn check_refuses_a_cycle() {
    let output = fgc(&["check", "tests/graphs/invalid/cycle.ron"]);
    let (stdout, stderr) = text(&output);
    assert!(!output.status.success(), "{stdout}\n{stderr}");
    assert!(stderr.contains("dependency cycle"), "{stderr}");
}

/// A read declared before a later writer of its sub-resource changed meaning with versions:
/// `fgc check` warns at the read's line and column (and the writer's), and still passes.
#[test]
fn check_warns_at_each_read_whose_version_changed() {
    let output = fgc(&["check", "frames/learn/06_versions.ron"]);
    let (stdout, stderr) = text(&output);
    assert!(output.status.success(), "{stdout}\n{stderr}");
    assert!(
        stderr.contains("frames/learn/06_versions.ron:24:50: warning: pass 'blur' reads the version 'opaque' writes of 'lit'"),
        "{stderr}"
    );
    assert!(
        stderr.contains(
            "frames/learn/06_versions.ron:26:19: declared later, writes 'lit' after this read"
        ),
        "{stderr}"
    );
    let output = fgc(&["check", "frames/minimal.ron"]);
    let (_, stderr) = text(&output);
    assert!(!stderr.contains("warning"), "{stderr}");
}

#[test]
fn check_fails_when_any_file_fails() {
    let output = fgc(&[
        "check",
        "frames/minimal.ron",
        "tests/graphs/invalid/cycle.ron",
    ]);
    let (stdout, _) = text(&output);
    assert!(!output.status.success());
    assert!(stdout.contains("frames/minimal.ron: ok"), "{stdout}");
}

#[test]
fn a_closed_output_pipe_is_not_a_panic() {
    use std::io::Read;
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_fgc"))
        .args(["synth", "random", "--passes", "3000"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut first = [0u8; 16];
    child.stdout.take().unwrap().read_exact(&mut first).unwrap(); // then the pipe closes
    let output = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(output.status.success());
}

/// `fgc compile --memory-model` plans with a target's sizes (fgc-schedule/3) and `fgc verify
/// --memory-model` holds the schedule to them; a model lacking a resource's descriptor, or not
/// a model at all, is refused with the resource or the file named.
#[test]
fn compile_and_verify_take_a_memory_model() {
    use fg_graph::memory_model::{Descriptor, Need, model_from_rule};
    let dir = std::env::temp_dir().join(format!("fgc-cli-model-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = |name: &str| dir.join(name).to_str().unwrap().to_string();
    let source = include_str!("../frames/minimal.ron");
    let graph = fg_graph::compile_source("minimal.ron", source, &Default::default())
        .unwrap()
        .graph;
    // Every texture 4 KiB larger than the formula, aligned to 64 KiB.
    let model = model_from_rule("cli test target", &graph, |d| match d {
        Descriptor::Texture {
            width,
            height,
            format,
            ..
        } => Need {
            bytes: *width as u64
                * *height as u64
                * fg_graph::texel::lookup(format).unwrap().bytes_per_texel as u64
                + 4096,
            alignment: 65536,
        },
        Descriptor::Buffer { size, .. } => Need {
            bytes: *size,
            alignment: 16,
        },
    })
    .unwrap();
    std::fs::write(path("model.json"), model.to_json()).unwrap();
    let output = fgc(&[
        "compile",
        "frames/minimal.ron",
        "--memory-model",
        &path("model.json"),
        "-o",
        &path("s.json"),
    ]);
    let (stdout, stderr) = text(&output);
    assert!(output.status.success(), "{stdout}\n{stderr}");
    let schedule = std::fs::read_to_string(path("s.json")).unwrap();
    assert!(schedule.contains("\"format\": \"fgc-schedule/3\""));
    assert!(schedule.contains("\"target\": \"cli test target\""));
    assert!(schedule.contains("\"alignment\": 65536"));
    let output = fgc(&[
        "verify",
        &path("s.json"),
        "--frame",
        "frames/minimal.ron",
        "--memory-model",
        &path("model.json"),
    ]);
    let (stdout, stderr) = text(&output);
    assert!(output.status.success(), "{stdout}\n{stderr}");
    assert!(stdout.contains("verifies"), "{stdout}");

    // The hdr texture's entry removed: compile names it.
    let mut lacking = model.clone();
    lacking
        .needs
        .retain(|d, _| !d.to_string().contains("rgba16float"));
    std::fs::write(path("lacking.json"), lacking.to_json()).unwrap();
    let output = fgc(&[
        "compile",
        "frames/minimal.ron",
        "--memory-model",
        &path("lacking.json"),
    ]);
    let (_, stderr) = text(&output);
    assert!(!output.status.success());
    assert!(
        stderr.contains("has no entry for 1 resource(s): 'hdr'"),
        "{stderr}"
    );
    // Verified against a model it was not planned with, the bytes disagree.
    let mut other = model.clone();
    for need in other.needs.values_mut() {
        need.bytes += 256;
    }
    std::fs::write(path("other.json"), other.to_json()).unwrap();
    let output = fgc(&[
        "verify",
        &path("s.json"),
        "--frame",
        "frames/minimal.ron",
        "--memory-model",
        &path("other.json"),
    ]);
    let (_, stderr) = text(&output);
    assert!(!output.status.success());
    assert!(stderr.contains("but the memory model gives"), "{stderr}");
    std::fs::write(path("bad.json"), "{ \"format\": \"fgc-memory-model/1\" }").unwrap();
    let output = fgc(&[
        "compile",
        "frames/minimal.ron",
        "--memory-model",
        &path("bad.json"),
    ]);
    let (_, stderr) = text(&output);
    assert!(!output.status.success());
    assert!(stderr.contains("bad.json: not a memory model"), "{stderr}");
    std::fs::remove_dir_all(&dir).ok();
}

/// `fgc run --scale` takes [0.5, 1] and `--gpu-budget` a positive time; anything else is
/// refused before it looks for a GPU.
#[test]
fn run_refuses_a_scale_outside_half_to_one_and_a_budget_not_above_zero() {
    for bad in ["0", "-3", "inf"] {
        let flag = format!("--gpu-budget={bad}");
        let output = fgc(&["run", "frames/doom.ron", &flag]);
        let (stdout, stderr) = text(&output);
        assert!(
            !output.status.success(),
            "--gpu-budget {bad} was accepted: {stdout}"
        );
        assert!(
            stderr.contains("--gpu-budget")
                && stderr.contains("not a positive number of milliseconds"),
            "--gpu-budget {bad}: {stderr}"
        );
    }
    for bad in ["0.3", "1.5"] {
        let output = fgc(&["run", "frames/doom.ron", "--scale", bad]);
        let (stdout, stderr) = text(&output);
        assert!(
            !output.status.success(),
            "--scale {bad} was accepted: {stdout}"
        );
        assert!(
            stderr.contains("--scale") && stderr.contains("outside [0.5, 1]"),
            "--scale {bad}: {stderr}"
        );
    }
}
