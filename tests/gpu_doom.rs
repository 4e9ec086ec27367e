//! GPU tests of the whole DOOM frame, frames/doom.ron, end to end (small images): it renders the
//! lit, decaled, shadowed room with its post and HUD and matches its reference image; aliasing,
//! clobbering transients and declaration order leave the picture unchanged (so no pass reads
//! memory the schedule did not give it); the cluster build drops nothing; wgpu and the Vulkan
//! validation layer report nothing. Without an adapter they fail, saying how to get one, unless
//! FGC_SKIP_GPU=1.
//!
//! FGC_BLESS=1 rewrites tests/reference/doom.png from the current rendering.

#[macro_use]
mod common;

use common::assert_clean;
use fg_passes::{ExecOptions, Executor, Gpu};

const DOOM: &str = include_str!("../frames/doom.ron");
const REFERENCE: &str = "tests/reference/doom.png";
/// Mean FLIP error allowed against the reference (lavapipe versions and GPUs differ a little).
const FLIP_TOLERANCE: f32 = 0.03;

fn at_resolution(width: u32, height: u32) -> String {
    let source = DOOM.replace(
        "resolution: (1920, 1080)",
        &format!("resolution: ({width}, {height})"),
    );
    assert_ne!(source, DOOM, "doom.ron's resolution line moved");
    source
}

fn run(
    gpu: &Gpu,
    source: &str,
    options: fg_graph::Options,
    exec: ExecOptions,
    frames: u32,
) -> Executor {
    let mut executor = common::executor(gpu, "frames/doom.ron", source, &options, &exec);
    common::advance(&mut executor, frames);
    executor
}

fn doom_frame_renders_the_lit_room_and_matches_its_reference(gpu: &Gpu) {
    let executor = run(
        gpu,
        &at_resolution(256, 144),
        Default::default(),
        Default::default(),
        4,
    );
    let image = executor.read_output("backbuffer").unwrap();
    assert_eq!((image.width, image.height), (256, 144));
    common::assert_lit(&image);
    assert_eq!(
        executor.pass_warnings(),
        Vec::<(String, String)>::new(),
        "the default frame leaves nothing out"
    );
    common::assert_matches_reference(&image, REFERENCE, FLIP_TOLERANCE);
    assert_clean(gpu);
}

/// The compiler's memory plan, barriers and order on the real frame: separate memory for every
/// transient, transients filled with NaN or magenta when acquired, and passes in declaration
/// order all give the very same pixels.
fn doom_frame_is_unchanged_by_no_alias_clobber_and_declaration_order(gpu: &Gpu) {
    let source = at_resolution(128, 72);
    let image = |options: fg_graph::Options, exec: ExecOptions| {
        run(gpu, &source, options, exec, 3)
            .read_output("backbuffer")
            .unwrap()
    };
    let plain = image(Default::default(), Default::default());
    let separate = image(
        fg_graph::Options {
            no_alias: true,
            ..Default::default()
        },
        ExecOptions {
            no_alias: true,
            ..Default::default()
        },
    );
    assert!(
        plain == separate,
        "--no-alias changed the image (mean FLIP {})",
        plain.flip_mean(&separate).unwrap()
    );
    let clobbered = image(
        Default::default(),
        ExecOptions {
            clobber: true,
            ..Default::default()
        },
    );
    assert!(
        plain == clobbered,
        "--clobber changed the image: a pass reads undefined memory (mean FLIP {})",
        plain.flip_mean(&clobbered).unwrap()
    );
    let in_declaration_order = image(
        fg_graph::Options {
            declaration_order: true,
            ..Default::default()
        },
        Default::default(),
    );
    assert!(
        plain == in_declaration_order,
        "--declaration-order changed the image (mean FLIP {})",
        plain.flip_mean(&in_declaration_order).unwrap()
    );
    assert_clean(gpu);
}

gpu_tests!(
    doom_frame_renders_the_lit_room_and_matches_its_reference,
    doom_frame_is_unchanged_by_no_alias_clobber_and_declaration_order,
);
