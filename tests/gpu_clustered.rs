//! GPU tests of clustered forward lighting on frames/doom_room.ron (small images): the clustered
//! L-buffer equals the brute-force reference (the same shader, every light, decal and probe for
//! every pixel) at several light counts, and with TAA's jitter at a fine grid; the clusters miss
//! no light that reaches a pixel (the ratio of lights evaluated to lights reaching is printed, and the CPU recount of it agrees: its
//! goal of 2.0 is measured by `cargo bench -p fg-passes --bench clustered`, not asserted); a full item list is a warning; the
//! room renders; wgpu and the Vulkan validation layer report nothing. Without an adapter they fail, saying how to get one, unless FGC_SKIP_GPU=1.

use fg_passes::passes::clustered::readback::{HdrImage, read_hdr};
#[macro_use]
mod common;

use common::assert_clean;
use fg_passes::{Executor, Gpu};

const ROOM: &str = include_str!("../frames/doom_room.ron");
const SCENE: &str = r#"inputs: (scene: "scene/scenes/doom_room.ron")"#;

/// doom_room.ron at `resolution` with `lights` lights, the opaque pass in `mode`, and the
/// L-buffer Imported so it can be read back.
fn room_frame(resolution: (u32, u32), lights: u32, mode: &str) -> String {
    let text = ROOM
        .replace(
            "resolution: (640, 360)",
            &format!("resolution: ({}, {})", resolution.0, resolution.1),
        )
        .replace(
            SCENE,
            &format!(r#"inputs: (scene: "scene/scenes/doom_room.ron", lights: Some({lights}))"#),
        )
        .replace(r#"mode: "clustered""#, &format!(r#"mode: "{mode}""#))
        .replace(
            r#"Texture(name: "lbuffer", format: "rgba16float", size: Relative(1.0))"#,
            r#"Texture(name: "lbuffer", format: "rgba16float", size: Relative(1.0), lifetime: Imported)"#,
        );
    assert!(text.contains("lifetime: Imported)") && text.contains(&format!("Some({lights})")));
    text
}

fn run(gpu: &Gpu, source: &str, frames: u32) -> Executor {
    common::run(gpu, "doom_room.ron", source, frames)
}

fn lbuffer(gpu: &Gpu, resolution: (u32, u32), lights: u32, mode: &str, frames: u32) -> HdrImage {
    let executor = run(gpu, &room_frame(resolution, lights, mode), frames);
    read_hdr(gpu, &executor, "lbuffer").unwrap()
}

fn clustered_lbuffer_equals_brute_force_at_16_64_256_lights(gpu: &Gpu) {
    let resolution = (160, 90);
    for lights in [16, 64, 256] {
        // Two frames: the second camera differs and its upload goes through the second staging slot.
        let clustered = lbuffer(gpu, resolution, lights, "clustered", 2);
        let reference = lbuffer(gpu, resolution, lights, "brute_force", 2);
        let mut largest = 0f32;
        let mut differing = 0;
        for (a, b) in clustered.texels.iter().zip(&reference.texels) {
            let d = (0..3).map(|c| (a[c] - b[c]).abs()).fold(0.0, f32::max);
            if d > 0.0 {
                differing += 1;
            }
            largest = largest.max(d);
        }
        let mean = reference
            .texels
            .iter()
            .map(|t| t[0] + t[1] + t[2])
            .sum::<f32>()
            / (3 * reference.texels.len()) as f32;
        eprintln!(
            "{lights} lights: largest HDR difference {largest:e}, {differing} of {} pixels differ, mean radiance {mean:.3}",
            reference.texels.len()
        );
        assert!(
            mean > 0.02,
            "{lights} lights: the reference is black ({mean})"
        );
        assert!(
            largest < 1e-3,
            "{lights} lights: clustered differs from brute force by {largest} ({differing} pixels)"
        );
    }
    assert_clean(gpu);
}

/// The same equality with the camera jittered (TAA's sub-pixel offset, as doom.ron has it) at a
/// fine grid, 32 x 16 x 48 at 192 x 108: its rows are 6.75 pixels tall, so pixel row 67's centre
/// lies on a row border and the second frame's jitter (-1/4, +1/6 pixel) carries the points some
/// pixels see across it. The cell lists must be those of the grid the rasteriser samples.
fn jittered_clustered_lbuffer_equals_brute_force_at_a_32_16_48_grid(gpu: &Gpu) {
    let fine = |mode: &str| {
        let source = room_frame((192, 108), 256, mode)
            .replace("grid: (16, 8, 24))", "grid: (32, 16, 48), jitter: true)")
            .replace(
                r#"Buffer(name: "cluster_offsets", bytes: 24576)"#,
                r#"Buffer(name: "cluster_offsets", bytes: 196608)"#,
            )
            .replace(
                r#"Buffer(name: "cluster_items", bytes: 1572864)"#,
                r#"Buffer(name: "cluster_items", bytes: 6291456)"#,
            );
        assert!(source.contains("jitter: true") && source.contains("bytes: 6291456"));
        // Two frames: frame 0's jitter is (0, -1/6) pixel, frame 1's (-1/4, +1/6).
        read_hdr(gpu, &run(gpu, &source, 2), "lbuffer").unwrap()
    };
    let clustered = fine("clustered");
    let reference = fine("brute_force");
    let (mut largest, mut differing) = (0f32, 0);
    for (a, b) in clustered.texels.iter().zip(&reference.texels) {
        let d = (0..3).map(|c| (a[c] - b[c]).abs()).fold(0.0, f32::max);
        differing += usize::from(d > 0.0);
        largest = largest.max(d);
    }
    eprintln!(
        "32 x 16 x 48, jittered: largest HDR difference {largest:e}, {differing} of {} pixels differ",
        reference.texels.len()
    );
    assert!(
        largest < 1e-3,
        "jittered 32 x 16 x 48 grid: clustered differs from brute force by {largest} ({differing} pixels)"
    );
    assert_clean(gpu);
}

/// The talk's four rows ("Leveraging Access Patterns"): per-lane iteration (default), serialised
/// (scalarised) iteration only, single-cell fast path only, both. Each is the same shader with
/// uniform switches; each must equal the default bit for bit (every lane sums its own items in its
/// own order) and brute force exactly.
fn scalarised_iteration_and_fast_path_equal_brute_force_at_64_lights(gpu: &Gpu) {
    assert!(
        gpu.subgroups,
        "the adapter has no subgroup operations (wgpu::Features::SUBGROUP)"
    );
    let resolution = (160, 90);
    let lights = 64;
    let reference = lbuffer(gpu, resolution, lights, "brute_force", 2);
    let default = lbuffer(gpu, resolution, lights, "clustered", 2);
    for (iteration, fast_path) in [
        ("per_lane", false),
        ("scalarised", false),
        ("per_lane", true),
        ("scalarised", true),
    ] {
        let source = room_frame(resolution, lights, "clustered").replace(
            r#"mode: "clustered""#,
            &format!(r#"mode: "clustered", iteration: "{iteration}", fast_path: {fast_path}"#),
        );
        let executor = run(gpu, &source, 2);
        let image = read_hdr(gpu, &executor, "lbuffer").unwrap();
        let differing = image
            .texels
            .iter()
            .zip(&default.texels)
            .filter(|(a, b)| (0..4).any(|c| a[c].to_bits() != b[c].to_bits()))
            .count();
        let largest = image
            .texels
            .iter()
            .zip(&reference.texels)
            .map(|(a, b)| (0..3).map(|c| (a[c] - b[c]).abs()).fold(0.0, f32::max))
            .fold(0.0, f32::max);
        eprintln!(
            "{iteration}, fast path {fast_path}: {differing} pixels differ from the default, \
             largest difference from brute force {largest:e}"
        );
        assert_eq!(
            differing, 0,
            "{iteration}, fast path {fast_path}: {differing} pixels differ from the default"
        );
        assert_eq!(
            largest, 0.0,
            "{iteration}, fast path {fast_path}: differs from brute force by {largest}"
        );
    }
    assert_clean(gpu);
}

/// On a device without subgroup operations (as GL is) the kinds that use them run the same
/// source with subgroups of one lane, and the opaque pass its plain iteration, saying so: the
/// L-buffer equals the subgroup path's bit for bit (each lane sums its own lights in its own order).
fn a_device_without_subgroups_renders_the_same_room_bit_for_bit(gpu: &Gpu) {
    let source = room_frame((160, 90), 64, "clustered").replace(
        r#"mode: "clustered""#,
        r#"mode: "clustered", iteration: "scalarised", fast_path: true"#,
    );
    let with = run(gpu, &source, 2);
    let with_image = read_hdr(gpu, &with, "lbuffer").unwrap();
    let plain_gpu = Gpu::new(&fg_passes::DeviceOptions {
        validation: true,
        no_subgroups: true,
        ..Default::default()
    })
    .unwrap();
    assert!(gpu.subgroups && !plain_gpu.subgroups);
    let without = run(&plain_gpu, &source, 2);
    let without_image = read_hdr(&plain_gpu, &without, "lbuffer").unwrap();
    let warnings = without.pass_warnings();
    assert!(
        warnings.iter().any(|(pass, message)| pass == "opaque"
            && message.contains("needs subgroup operations")
            && message.contains("per_lane")),
        "{warnings:?}"
    );
    assert!(
        with.pass_warnings().is_empty(),
        "{:?}",
        with.pass_warnings()
    );
    let differing = with_image
        .texels
        .iter()
        .zip(&without_image.texels)
        .filter(|(a, b)| (0..4).any(|c| a[c].to_bits() != b[c].to_bits()))
        .count();
    assert_eq!(differing, 0, "{differing} pixels differ without subgroups");
    assert_clean(gpu);
    assert_clean(&plain_gpu);
}

fn clusters_miss_no_light_that_reaches_a_pixel(gpu: &Gpu) {
    for lights in [64, 256] {
        let counts = lbuffer(gpu, (160, 90), lights, "count", 1);
        let (mut evaluated, mut found, mut reaching, mut misses) = (0f64, 0f64, 0f64, 0);
        for t in &counts.texels {
            evaluated += f64::from(t[0]);
            found += f64::from(t[1]);
            reaching += f64::from(t[2]);
            if t[1] != t[2] {
                misses += 1;
            }
        }
        let ratio = evaluated / reaching.max(1.0);
        eprintln!(
            "{lights} lights: {:.2} lights evaluated per pixel, {:.2} reaching it: ratio {ratio:.3}; {misses} pixels with a missed light",
            evaluated / counts.texels.len() as f64,
            reaching / counts.texels.len() as f64
        );
        assert_eq!(
            misses, 0,
            "the clusters missed a light reaching {misses} pixels"
        );
        assert_eq!(found, reaching);
        assert!(ratio > 1.0 && ratio.is_finite());
        // The CPU's ray-cast recount (fg_scene::measure_light_ratio, what `light_ratio` sweeps
        // grids with) sees the same pixels and lists: its sums agree with the shader's.
        let mut desc =
            fg_scene::load_scene_desc(std::path::Path::new("scene/scenes/doom_room.ron")).unwrap();
        desc.procedural.as_mut().unwrap().lights = lights;
        let scene = fg_scene::build_scene(&desc).unwrap();
        let cpu = fg_scene::measure_light_ratio(
            &scene,
            &scene.cluster_items(),
            0.0,
            (160, 90),
            &fg_scene::GridConfig::default(),
        )
        .unwrap();
        eprintln!(
            "CPU recount: {} evaluated, {} reaching (GPU {evaluated}, {reaching}), ratio {:.3}",
            cpu.evaluated,
            cpu.reaching,
            cpu.ratio()
        );
        for (what, gpu, cpu) in [
            ("evaluated", evaluated, cpu.evaluated as f64),
            ("reaching", reaching, cpu.reaching as f64),
        ] {
            assert!(
                (gpu - cpu).abs() <= 0.01 * gpu,
                "{what}: GPU {gpu}, CPU recount {cpu}"
            );
        }
    }
    assert_clean(gpu);
}

fn doom_room_renders_a_lit_room(gpu: &Gpu) {
    let source = ROOM.replace("resolution: (640, 360)", "resolution: (192, 108)");
    let executor = run(gpu, &source, 3);
    let image = executor.read_output("backbuffer").unwrap();
    assert_eq!((image.width, image.height), (192, 108));
    common::assert_lit(&image);
    assert_clean(gpu);
}

/// An item list too small for the room: the build cuts cells (never writes past the buffer) and
/// the upload pass says so in the run's warnings, naming what to change.
fn a_full_item_list_is_a_warning_naming_the_fix(gpu: &Gpu) {
    let source = ROOM
        .replace("resolution: (640, 360)", "resolution: (64, 36)")
        .replace(
            r#"Buffer(name: "cluster_items", bytes: 1572864)"#,
            r#"Buffer(name: "cluster_items", bytes: 4096)"#,
        );
    assert!(source.contains("bytes: 4096)"));
    let executor = run(gpu, &source, 2);
    let warnings = executor.pass_warnings();
    assert_eq!(warnings.len(), 1, "{warnings:?}");
    let (pass, message) = &warnings[0];
    assert_eq!(pass, "cluster_upload");
    assert!(
        message.contains("on 2 frame(s)") && message.contains("Give `cluster_items` more bytes"),
        "{message}"
    );
    let untouched = run(
        gpu,
        &ROOM.replace("resolution: (640, 360)", "resolution: (64, 36)"),
        2,
    );
    assert_eq!(untouched.pass_warnings(), Vec::<(String, String)>::new());
    assert_clean(gpu);
}

gpu_tests!(
    clustered_lbuffer_equals_brute_force_at_16_64_256_lights,
    jittered_clustered_lbuffer_equals_brute_force_at_a_32_16_48_grid,
    clusters_miss_no_light_that_reaches_a_pixel,
    doom_room_renders_a_lit_room,
    a_full_item_list_is_a_warning_naming_the_fix;
    needs_subgroups:
    scalarised_iteration_and_fast_path_equal_brute_force_at_64_lights,
    a_device_without_subgroups_renders_the_same_room_bit_for_bit,
);
