//! The `fgc` binary running frames on the adapter (the GPU-free commands are tests/cli.rs).

#[macro_use]
mod common;

use common::{fgc, text};
use fg_passes::Gpu;

fn run_refuses_a_kind_the_pass_library_does_not_have(_: &Gpu) {
    let out = std::env::temp_dir().join(format!("fgc-cli-unknown-{}", std::process::id()));
    let output = fgc(&[
        "run",
        "tests/frames/unknown_kind.ron",
        "--frames",
        "1",
        "--out",
        out.to_str().unwrap(),
    ]);
    let (stdout, stderr) = text(&output);
    let _ = std::fs::remove_dir_all(&out);
    assert!(!output.status.success(), "{stdout}\n{stderr}");
    assert!(
        stderr.contains("pass 'paint' has kind 'not_in_the_library', which the pass library does not have (it has: lights,"),
        "{stderr}"
    );
}

gpu_tests!(run_refuses_a_kind_the_pass_library_does_not_have);
