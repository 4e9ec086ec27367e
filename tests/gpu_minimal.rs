//! GPU tests of the executor on frames/minimal.ron: it renders, matches its reference image,
//! aliasing and clobbering do not change the picture, and wgpu and the Vulkan validation layer
//! report nothing. Without an adapter they fail, saying how to get one, unless FGC_SKIP_GPU=1.
//!
//! FGC_BLESS=1 rewrites tests/reference/minimal.png from the current rendering.

#[macro_use]
mod common;

use common::assert_clean;
use fg_passes::{
    ExecError, ExecOptions, Executor, Gpu, Kind, Registry, RgbaImage, SetupContext, SetupError,
};

const MINIMAL: &str = include_str!("../frames/minimal.ron");
const REFERENCE: &str = "tests/reference/minimal.png";
/// Mean FLIP error allowed against the reference (lavapipe versions and GPUs differ a little).
const FLIP_TOLERANCE: f32 = 0.02;

fn render(gpu: &Gpu, options: fg_graph::Options, exec: ExecOptions, frames: u32) -> RgbaImage {
    let mut executor = common::executor(gpu, "frames/minimal.ron", MINIMAL, &options, &exec);
    common::advance(&mut executor, frames);
    executor.read_output("backbuffer").unwrap()
}

fn minimal_renders_and_matches_its_reference(gpu: &Gpu) {
    let image = render(gpu, Default::default(), Default::default(), 4);
    assert_eq!((image.width, image.height), (256, 144));
    let lit = image
        .pixels
        .chunks_exact(4)
        .filter(|p| p[0].max(p[1]).max(p[2]) > 64)
        .count();
    assert!(
        lit > 256 * 144 / 10,
        "only {lit} lit pixels: the lights did not reach the terrain"
    );
    common::assert_matches_reference(&image, REFERENCE, FLIP_TOLERANCE);
    assert_clean(gpu);
}

fn no_alias_gives_the_same_image_as_aliasing(gpu: &Gpu) {
    let aliased = render(gpu, Default::default(), Default::default(), 3);
    let no_alias = fg_graph::Options {
        no_alias: true,
        ..Default::default()
    };
    let separate = render(
        gpu,
        no_alias,
        ExecOptions {
            no_alias: true,
            ..Default::default()
        },
        3,
    );
    assert!(
        aliased == separate,
        "--no-alias changed the image (mean FLIP {})",
        aliased.flip_mean(&separate).unwrap()
    );
    assert_clean(gpu);
}

fn clobbering_transients_does_not_change_the_image(gpu: &Gpu) {
    let plain = render(gpu, Default::default(), Default::default(), 3);
    let clobbered = render(
        gpu,
        Default::default(),
        ExecOptions {
            clobber: true,
            ..Default::default()
        },
        3,
    );
    assert!(
        plain == clobbered,
        "--clobber changed the image: a pass reads undefined memory (mean FLIP {})",
        plain.flip_mean(&clobbered).unwrap()
    );
    let declaration_order = fg_graph::Options {
        declaration_order: true,
        ..Default::default()
    };
    assert!(
        plain == render(gpu, declaration_order, Default::default(), 3),
        "--declaration-order changed the image"
    );
    assert_clean(gpu);
}

fn never_created(ctx: &SetupContext<'_>) -> Result<Box<dyn fg_passes::Pass>, SetupError> {
    Err(ctx.error("the binding check should have refused this pass"))
}

fn a_pass_whose_shader_binds_an_undeclared_resource_is_refused(gpu: &Gpu) {
    // The tonemap pass, but its shader also samples the depth buffer, which it does not declare.
    let mut registry = Registry::builtin();
    registry.register(Kind {
        name: "tonemap",
        shader: vec![
            r#"@group(0) @binding(0) var hdr: texture_2d<f32>;
               @group(0) @binding(1) var ldr: texture_storage_2d<rgba8unorm, write>;
               @group(0) @binding(2) var depth: texture_depth_2d;
               @compute @workgroup_size(8, 8) fn main(@builtin(global_invocation_id) id: vec3<u32>) {
                   textureStore(ldr, id.xy, textureLoad(hdr, id.xy, 0) * textureLoad(depth, id.xy, 0));
               }"#,
        ],
        create: never_created,
        internal_usages: &[],
        decl: None,
    });
    let compiled =
        fg_graph::compile_source("frames/minimal.ron", MINIMAL, &Default::default()).unwrap();
    let result = Executor::new(
        gpu,
        &compiled.graph,
        &compiled.schedule,
        &registry,
        &Default::default(),
    );
    let Err(ExecError::Bindings { errors }) = result else {
        panic!("the executor accepted an undeclared binding")
    };
    assert_eq!(errors.len(), 1, "{errors:?}");
    assert_eq!(errors[0].pass, "tonemap");
    assert!(errors[0].to_string().contains("`depth`"), "{}", errors[0]);
    assert!(
        fg_passes::check_bindings(&compiled.graph).is_empty(),
        "the built-in tonemap is fine"
    );
    assert_clean(gpu);
}

gpu_tests!(
    minimal_renders_and_matches_its_reference,
    no_alias_gives_the_same_image_as_aliasing,
    clobbering_transients_does_not_change_the_image,
    a_pass_whose_shader_binds_an_undeclared_resource_is_refused,
);
