//! wgpu's GL backend (Mesa's llvmpipe where GL is all there is) renders the frames as Vulkan
//! does (issue 16). Both devices are made once; without a GL or a Vulkan adapter the tests are
//! reported ignored, saying which is missing.
//!
//! The bug these hold fixed: wgpu's GL backend picks a texture's GL target from its shape, and
//! made the square 48-layer `probe_cubes` a cube-map array, which the shaders' `texture_2d_array`
//! bindings sampled as black: the room lost its probe lighting (mean |diff| 35/255). The
//! executor now gives such a texture a spare layer on GL (passes/src/resources.rs).

#[macro_use]
mod common;

use std::sync::{Arc, Mutex};

use fg_passes::wgpu::Backends;
use fg_passes::{DeviceOptions, Gpu, RgbaImage};

const ROOM: &str = include_str!("../frames/doom_room.ron");
const DOOM: &str = include_str!("../frames/doom.ron");

/// The GL device and the Vulkan device. One test at a time: a GL context is one thread's.
type Devices = Arc<Mutex<(Gpu, Gpu)>>;

fn device(backends: Backends) -> Result<Gpu, String> {
    Gpu::new(&DeviceOptions {
        validation: true,
        backends: Some(backends),
        ..Default::default()
    })
    .map_err(|e| e.to_string())
}

/// `source` at `resolution` (its `resolution: ...` line replaced) on `gpu`, after `frames`
/// frames: the backbuffer.
fn render(gpu: &Gpu, source: &str, from: &str, resolution: (u32, u32), frames: u32) -> RgbaImage {
    let text = source.replace(
        from,
        &format!("resolution: ({}, {})", resolution.0, resolution.1),
    );
    assert_ne!(text, source, "the frame's resolution line moved");
    let executor = common::run(gpu, "gl.ron", &text, frames);
    executor.read_output("backbuffer").unwrap()
}

/// Both images lit, and their mean FLIP under `bound`.
fn assert_same(what: &str, gl: &RgbaImage, vulkan: &RgbaImage, bound: f32) {
    common::assert_lit(vulkan);
    let flip = gl.flip_mean(vulkan).unwrap();
    let mean_difference = gl
        .pixels
        .iter()
        .zip(&vulkan.pixels)
        .map(|(a, b)| f64::from(a.abs_diff(*b)))
        .sum::<f64>()
        / gl.pixels.len() as f64;
    eprintln!(
        "{what}: GL against Vulkan, mean FLIP {flip:.5}, mean |diff| {mean_difference:.3}/255"
    );
    assert!(
        flip < bound,
        "{what}: GL is {flip} mean FLIP from Vulkan (bound {bound})"
    );
}

/// doom_room.ron (the lit room with its probes) at 160x90, its first frames.
fn gl_renders_the_room_as_vulkan_does(devices: &Devices) {
    let devices = devices.lock().unwrap_or_else(|e| e.into_inner());
    let (gl, vulkan) = (&devices.0, &devices.1);
    let from = "resolution: (640, 360)";
    let images: Vec<RgbaImage> = [gl, vulkan]
        .iter()
        .map(|gpu| render(gpu, ROOM, from, (160, 90), 1))
        .collect();
    // Measured 0.0011 (mean |diff| 0.006/255).
    assert_same("doom_room.ron", &images[0], &images[1], 0.002);
    common::assert_clean(gl);
    common::assert_clean(vulkan);
}

/// doom.ron (post, particles and glass too) at 160x90 after three frames.
fn gl_renders_the_doom_frame_as_vulkan_does(devices: &Devices) {
    let devices = devices.lock().unwrap_or_else(|e| e.into_inner());
    let (gl, vulkan) = (&devices.0, &devices.1);
    let from = "resolution: (1920, 1080)";
    let images: Vec<RgbaImage> = [gl, vulkan]
        .iter()
        .map(|gpu| render(gpu, DOOM, from, (160, 90), 3))
        .collect();
    // Measured 0.0045 (mean |diff| 0.06/255): small differences scattered over the ceiling,
    // carried from frame to frame by TAA and SSR's history. 0.0076 (0.17/255) before SSAO and
    // SSR picked their full-resolution texel explicitly (fullscreen.wgsl's texel_at).
    assert_same("doom.ron", &images[0], &images[1], 0.015);
    common::assert_clean(gl);
    common::assert_clean(vulkan);
}

type Test = fn(&Devices);

fn main() -> std::process::ExitCode {
    let tests: [(&'static str, Test); 2] = [
        (
            "gl_renders_the_room_as_vulkan_does",
            gl_renders_the_room_as_vulkan_does,
        ),
        (
            "gl_renders_the_doom_frame_as_vulkan_does",
            gl_renders_the_doom_frame_as_vulkan_does,
        ),
    ];
    let listing = std::env::args().any(|a| a == "--list");
    let skip_gpu = std::env::var("FGC_SKIP_GPU").as_deref() == Ok("1");
    let mut reason = skip_gpu.then(|| "FGC_SKIP_GPU=1".to_string());
    let mut devices = None;
    if reason.is_none() && !listing {
        fg_passes::device::count_layer_errors(); // the logger before the devices
        match (device(Backends::GL), device(Backends::VULKAN)) {
            (Ok(gl), Ok(vulkan)) => devices = Some(Arc::new(Mutex::new((gl, vulkan)))),
            (Err(error), _) => reason = Some(format!("no GL adapter ({error})")),
            (_, Err(error)) => reason = Some(format!("no Vulkan adapter ({error})")),
        }
    }
    let trials = tests
        .into_iter()
        .map(|(name, test)| {
            let devices = devices.clone();
            let run: common::DeviceTest = (
                name,
                Box::new(move || test(devices.as_ref().expect("skipped without devices"))),
            );
            run
        })
        .collect();
    common::run_or_skip(trials, reason.as_deref())
}
