//! Shared by the GPU tests: the harness that runs them (or reports them skipped), the device,
//! and the check that nothing raised a validation error.

use fg_passes::{DeviceOptions, Gpu};

/// The GPU test files' `main`: `gpu_tests!(a, b)` runs `fn a(gpu: &Gpu)` and `fn b(gpu: &Gpu)`
/// as libtest would, each on a device of its own. With FGC_SKIP_GPU=1 each is reported ignored
/// (the summary counts it as skipped, never as passed).
/// `gpu_tests!(a, b; needs_subgroups: c)`: `c` is reported ignored where the adapter has no
/// subgroup operations (Mesa's GL llvmpipe), saying so.
#[allow(unused_macros)]
macro_rules! gpu_tests {
    ($($test:ident),* ; needs_subgroups: $($needs:ident),* $(,)?) => {
        fn main() -> std::process::ExitCode {
            common::run_gpu_tests_needing_subgroups(
                &[$((stringify!($test), $test as fn(&fg_passes::Gpu))),*],
                &[$((stringify!($needs), $needs as fn(&fg_passes::Gpu))),*],
            )
        }
    };
    ($($test:ident),* $(,)?) => {
        fn main() -> std::process::ExitCode {
            common::run_gpu_tests(&[$((stringify!($test), $test as fn(&fg_passes::Gpu))),*])
        }
    };
}

/// `device_tests!(a, b)`: the same for tests that make their own device (`fn a()`).
#[allow(unused_macros)]
macro_rules! device_tests {
    ($($test:ident),* $(,)?) => {
        fn main() -> std::process::ExitCode {
            common::run_device_tests(&[$((stringify!($test), $test as fn())),*])
        }
    };
}

/// A test by name, given a device.
pub type GpuTest = (&'static str, fn(&Gpu));

/// A test by name that makes its own device, ready to run.
pub type DeviceTest = (&'static str, Box<dyn FnOnce() + Send>);

/// Runs `tests` under libtest's command line (filters, `--list`, `--test-threads` ...), each on
/// a wgpu device of its own.
#[allow(dead_code)] // each test binary uses its own part of this module
pub fn run_gpu_tests(tests: &[GpuTest]) -> std::process::ExitCode {
    harness(
        tests
            .iter()
            .map(|&(name, test)| (name, Box::new(move || test(&gpu(name))) as Box<_>))
            .collect(),
    )
}

/// [`run_gpu_tests`], with `needing` reported ignored where the adapter has no subgroup
/// operations (the adapter is asked once, before any test runs).
#[allow(dead_code)]
pub fn run_gpu_tests_needing_subgroups(
    tests: &[GpuTest],
    needing: &[GpuTest],
) -> std::process::ExitCode {
    let skip_gpu = skip_gpu();
    let listing = std::env::args().any(|a| a == "--list");
    let no_subgroups = match (skip_gpu, listing) {
        (None, false) => Gpu::new(&DeviceOptions::default())
            .ok()
            .filter(|gpu| !gpu.subgroups)
            .map(|gpu| {
                format!(
                    "the adapter '{}' ({}) has no subgroup operations",
                    gpu.adapter.name, gpu.adapter.backend
                )
            }),
        _ => None,
    };
    if let (Some(reason), false) = (&no_subgroups, needing.is_empty()) {
        eprintln!(
            "{reason}: the {} tests that need them are skipped",
            needing.len()
        );
    }
    let trial =
        |&(name, test): &GpuTest| -> DeviceTest { (name, Box::new(move || test(&gpu(name)))) };
    let trials = tests
        .iter()
        .map(|t| (trial(t), skip_gpu.is_some()))
        .chain(
            needing
                .iter()
                .map(|t| (trial(t), skip_gpu.is_some() || no_subgroups.is_some())),
        )
        .collect();
    if let Some(reason) = skip_gpu {
        eprintln!(
            "{reason}: the {} tests here are skipped",
            tests.len() + needing.len()
        );
    }
    run_marked(trials)
}

/// Tests that drive Vulkan themselves (fg-exercise). Where wgpu finds an adapter but none of
/// Vulkan (a machine with only GL) each is reported ignored, saying so; with no adapter at all
/// they run and fail, as the other GPU tests do.
#[allow(dead_code)]
pub fn run_device_tests(tests: &[(&'static str, fn())]) -> std::process::ExitCode {
    let tests = tests
        .iter()
        .map(|&(name, test)| (name, Box::new(test) as Box<_>))
        .collect();
    let listing = std::env::args().any(|a| a == "--list");
    let no_vulkan = match (skip_gpu(), listing) {
        (None, false) => only_other_adapters(),
        _ => None,
    };
    match no_vulkan {
        Some(reason) => run_or_skip(tests, Some(&reason)),
        None => harness(tests),
    }
}

/// Where no Vulkan adapter is there but another is: why (naming the other).
#[allow(dead_code)]
fn only_other_adapters() -> Option<String> {
    use fg_passes::device::DeviceError;
    use fg_passes::wgpu::Backends;
    let gpu = |backends| {
        Gpu::new(&DeviceOptions {
            backends: Some(backends),
            ..Default::default()
        })
    };
    let Err(DeviceError::NoAdapter { .. }) = gpu(Backends::VULKAN) else {
        return None;
    };
    let other = gpu(Backends::all()).ok()?;
    Some(format!(
        "no Vulkan adapter (the adapter here is '{}' on {})",
        other.adapter.name, other.adapter.backend
    ))
}

/// Tests that need a device: with FGC_SKIP_GPU=1 each is reported ignored.
#[allow(dead_code)]
fn harness(tests: Vec<DeviceTest>) -> std::process::ExitCode {
    run_or_skip(tests, skip_gpu())
}

/// `Some("FGC_SKIP_GPU=1")` when the GPU tests are to be skipped.
fn skip_gpu() -> Option<&'static str> {
    (std::env::var("FGC_SKIP_GPU").as_deref() == Ok("1")).then_some("FGC_SKIP_GPU=1")
}

/// Runs `tests` under libtest's command line; with a reason to skip, each is reported ignored
/// (the summary counts it as skipped, never as passed) and the reason printed once.
#[allow(dead_code)]
pub fn run_or_skip(tests: Vec<DeviceTest>, skip: Option<&str>) -> std::process::ExitCode {
    if let Some(reason) = skip {
        eprintln!("{reason}: the {} tests here are skipped", tests.len());
    }
    run_marked(tests.into_iter().map(|t| (t, skip.is_some())).collect())
}

/// Runs each test under libtest's command line, or reports it ignored where its flag is set.
#[allow(dead_code)]
fn run_marked(tests: Vec<(DeviceTest, bool)>) -> std::process::ExitCode {
    let arguments = libtest_mimic::Arguments::from_args();
    let trials = tests
        .into_iter()
        .map(|((name, test), ignored)| {
            libtest_mimic::Trial::test(name, move || {
                test();
                Ok(())
            })
            .with_ignored_flag(ignored)
        })
        .collect();
    let conclusion = libtest_mimic::run(&arguments, trials);
    exit_without_driver_teardown(conclusion.exit_code())
}

/// Ends the test process once every result is printed, without the C library's exit handlers:
/// Mesa's lavapipe has been seen to corrupt its heap while it tears down after every test of a
/// file had passed ("corrupted size vs. prev_size in fastbins"), which would fail the run
/// after the fact. Every device the tests made is dropped by then; nothing is left to flush
/// but the standard streams.
fn exit_without_driver_teardown(code: std::process::ExitCode) -> std::process::ExitCode {
    use std::io::Write;
    let _ = std::io::stdout().flush();
    let _ = std::io::stderr().flush();
    let failed = code != std::process::ExitCode::SUCCESS;
    // SAFETY: `_exit` ends the process at once; no Rust state is used after it.
    unsafe { libc::_exit(if failed { 101 } else { 0 }) }
}

/// A device with validation on; without one the test fails, saying how to get one.
#[allow(dead_code)]
pub fn gpu(test: &str) -> Gpu {
    fg_passes::device::count_layer_errors(); // installs the logger before the device exists
    Gpu::new(&DeviceOptions {
        validation: true,
        ..Default::default()
    })
    .unwrap_or_else(|error| {
        panic!("{test} needs a GPU adapter: {error}\n(set FGC_SKIP_GPU=1 to skip the GPU tests)")
    })
}

/// Runs the `fgc` binary in the repository root, without colours.
#[allow(dead_code)]
pub fn fgc(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_fgc"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .env("NO_COLOR", "1")
        .output()
        .expect("fgc runs")
}

/// stdout and stderr, with miette's line wrapping undone (its frame characters and runs of
/// whitespace become one space) so that messages can be matched whole.
#[allow(dead_code)]
pub fn text(output: &std::process::Output) -> (String, String) {
    let unwrap = |bytes: &[u8]| {
        String::from_utf8_lossy(bytes)
            .replace('│', " ")
            .split_whitespace()
            .collect::<Vec<_>>()
            .join(" ")
    };
    (unwrap(&output.stdout), unwrap(&output.stderr))
}

/// No wgpu validation error and no Vulkan validation-layer error so far.
#[allow(dead_code)]
pub fn assert_clean(gpu: &Gpu) {
    assert_eq!(
        gpu.validation_errors(),
        Vec::<String>::new(),
        "wgpu validation errors"
    );
    assert_eq!(
        fg_passes::device::count_layer_errors().messages(),
        Vec::<String>::new(),
        "Vulkan validation-layer errors"
    );
}

/// Compiles `source` (called `name` in its errors) and sets up its executor on `gpu`; a frame
/// that does not compile or set up fails the test with its reports.
#[allow(dead_code)] // each test binary uses its own part of this module
pub fn executor(
    gpu: &Gpu,
    name: &str,
    source: &str,
    options: &fg_graph::Options,
    exec: &fg_passes::ExecOptions,
) -> fg_passes::Executor {
    let compiled = fg_graph::compile_source(name, source, options)
        .unwrap_or_else(|e| panic!("{:?}", e.reports()));
    fg_passes::Executor::new(
        gpu,
        &compiled.graph,
        &compiled.schedule,
        &fg_passes::Registry::builtin(),
        exec,
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

/// Runs `frames` more frames, a whole repetition of the schedule at a time.
#[allow(dead_code)]
pub fn advance(executor: &mut fg_passes::Executor, frames: u32) {
    let mut left = frames;
    while left > 0 {
        left -= executor.run_repetition(left).frames;
    }
}

/// [`executor`] with the default options, after `frames` frames.
#[allow(dead_code)]
pub fn run(gpu: &Gpu, name: &str, source: &str, frames: u32) -> fg_passes::Executor {
    let mut executor = executor(gpu, name, source, &Default::default(), &Default::default());
    advance(&mut executor, frames);
    executor
}

/// A rendered game frame: more than a fifth of its pixels lit, less than half near black.
#[allow(dead_code)]
pub fn assert_lit(image: &fg_passes::RgbaImage) {
    let pixels: Vec<&[u8]> = image.pixels.chunks_exact(4).collect();
    let brightest = |p: &&[u8]| p[0].max(p[1]).max(p[2]);
    let lit = pixels.iter().filter(|p| brightest(p) > 60).count();
    let dark = pixels.iter().filter(|p| brightest(p) < 20).count();
    assert!(
        lit > pixels.len() / 5,
        "only {lit} of {} pixels lit",
        pixels.len()
    );
    assert!(
        dark < pixels.len() / 2,
        "{dark} of {} pixels near black",
        pixels.len()
    );
}

/// `image` against the PNG at `reference` (mean FLIP below `tolerance`); FGC_BLESS=1 rewrites
/// the reference from `image` first.
#[allow(dead_code)]
pub fn assert_matches_reference(image: &fg_passes::RgbaImage, reference: &str, tolerance: f32) {
    let path = std::path::Path::new(reference);
    if std::env::var("FGC_BLESS").as_deref() == Ok("1") {
        image.save_png(path).unwrap();
    }
    let expected = fg_passes::RgbaImage::load_png(path)
        .unwrap_or_else(|e| panic!("{reference} (FGC_BLESS=1 writes it): {e}"));
    let error = image.flip_mean(&expected).unwrap();
    assert!(
        error < tolerance,
        "mean FLIP {error} against {reference} (tolerance {tolerance})"
    );
}

/// `text` with each named texture declared `lifetime: Imported` (its one instance can be read
/// back after the frame), unless its declaration already gives a lifetime. Each declaration is
/// one line, `Texture(name: "x", ...)`.
#[allow(dead_code)]
pub fn imported(mut text: String, names: &[&str]) -> String {
    for name in names {
        let start = text
            .find(&format!(r#"Texture(name: "{name}""#))
            .unwrap_or_else(|| panic!("the frame has no texture {name}"));
        let line_end = start + text[start..].find('\n').unwrap_or(text.len() - start);
        let end = start + text[start..line_end].rfind(')').unwrap();
        if !text[start..end].contains("lifetime:") {
            text.insert_str(end, ", lifetime: Imported");
        }
    }
    text
}

/// `image` times `gain`, Reinhard-tonemapped, scaled 4x, as a PNG (FGC_REFERENCE_IMAGES only).
#[allow(dead_code)]
pub fn save_hdr_png(
    image: &fg_passes::passes::clustered::readback::HdrImage,
    path: &std::path::Path,
    gain: f32,
) {
    let scale = 4;
    let (w, h) = (image.width * scale, image.height * scale);
    let mut pixels = Vec::with_capacity((w * h * 4) as usize);
    for y in 0..h {
        for x in 0..w {
            let t = image.texels[((y / scale) * image.width + x / scale) as usize];
            for c in &t[..3] {
                let v = c * gain;
                pixels.push(((v / (1.0 + v)).powf(1.0 / 2.2) * 255.0) as u8);
            }
            pixels.push(255);
        }
    }
    fg_passes::RgbaImage {
        width: w,
        height: h,
        pixels,
    }
    .save_png(path)
    .unwrap();
}

/// The setup error of `source` (compiled, then set up on `gpu`); panics when it is accepted.
#[allow(dead_code)]
pub fn setup_error(gpu: &Gpu, source: &str) -> String {
    let compiled = fg_graph::compile_source("edited.ron", source, &Default::default())
        .unwrap_or_else(|e| panic!("{:?}", e.reports()));
    match fg_passes::Executor::new(
        gpu,
        &compiled.graph,
        &compiled.schedule,
        &fg_passes::Registry::builtin(),
        &Default::default(),
    ) {
        Ok(_) => panic!("the frame was accepted"),
        Err(error) => error.to_string(),
    }
}

/// Pixel rectangle (min inclusive, max exclusive) at `resolution` holding the projections of
/// `points`, grown by `margin` pixels; `None` when any point is behind the camera (the test then
/// avoids it).
#[allow(dead_code)]
pub fn footprint(
    view_proj: glam::Mat4,
    points: &[glam::Vec3],
    resolution: (u32, u32),
    margin: f32,
) -> Option<[i64; 4]> {
    let (w, h) = (resolution.0 as f32, resolution.1 as f32);
    let mut rect = [f32::MAX, f32::MAX, f32::MIN, f32::MIN];
    for p in points {
        let clip = view_proj * p.extend(1.0);
        if clip.w <= 0.0 {
            return None;
        }
        let x = (clip.x / clip.w * 0.5 + 0.5) * w;
        let y = (0.5 - clip.y / clip.w * 0.5) * h;
        rect = [
            rect[0].min(x),
            rect[1].min(y),
            rect[2].max(x),
            rect[3].max(y),
        ];
    }
    Some([
        (rect[0] - margin).floor() as i64,
        (rect[1] - margin).floor() as i64,
        (rect[2] + margin).ceil() as i64,
        (rect[3] + margin).ceil() as i64,
    ])
}

/// The eight corners of the cube of half-size `half` about `centre`.
#[allow(dead_code)]
pub fn cube_corners(centre: glam::Vec3, half: f32) -> Vec<glam::Vec3> {
    (0..8)
        .map(|i| {
            let s = |bit: u32| if i & bit != 0 { half } else { -half };
            centre + glam::Vec3::new(s(1), s(2), s(4))
        })
        .collect()
}

/// Rec. 709 luminance of a linear texel.
#[allow(dead_code)]
pub fn luminance(t: &[f32; 4]) -> f32 {
    0.2126 * t[0] + 0.7152 * t[1] + 0.0722 * t[2]
}
