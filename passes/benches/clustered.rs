//! Clustered forward lighting against its brute-force reference, side by side in one run, with
//! GPU timestamps (frames/doom_room.ron, the same shader with `mode` switched):
//!
//! 1. opaque pass GPU time, clustered vs brute force, at 64, 256 and 1024 lights (goal: >= 20x at 1024);
//! 2. the talk's "Leveraging Access Patterns" table at 256 lights: default (per-lane iteration),
//!    serialised (scalarised, subgroupMin) iteration only, single-cell fast path only, both; each
//!    as a ratio to the default beside the talk's 1.00 / 0.75 / 0.81 / 0.70 (needs subgroups);
//! 3. lights evaluated per pixel / lights truly reaching the pixel (`mode: "count"`, goal <= 2.0
//!    with the default 16 x 8 x 24 grid) over seven views of the camera walk and at its first
//!    view, also for finer grids to show the trend.
//!
//! `cargo bench -p fg-passes --bench clustered --profile dev` (the GPU work is lavapipe's, so the
//! dev profile measures the same; it avoids a release build of wgpu). FGC_BENCH_RESOLUTION=WxH
//! (default 320x180), FGC_BENCH_FRAMES (steady-state frames per row, default 3),
//! FGC_BENCH_ONLY=access (only table 2).

use fg_passes::passes::clustered::readback::read_hdr;
use fg_passes::{DeviceOptions, ExecOptions, Executor, Gpu, Registry};

const ROOM: &str = include_str!("../../frames/doom_room.ron");
const SCENE: &str = r#"(file: "scene/scenes/doom_room.ron")"#;

fn frame(resolution: (u32, u32), lights: u32, mode: &str, grid: (u32, u32, u32)) -> String {
    let cells = grid.0 * grid.1 * grid.2;
    ROOM.replace(
        "resolution: (640, 360)",
        &format!("resolution: ({}, {})", resolution.0, resolution.1),
    )
    .replace(
        SCENE,
        &format!(r#"(file: "scene/scenes/doom_room.ron", lights: Some({lights}))"#),
    )
    .replace(r#"mode: "clustered""#, &format!(r#"mode: "{mode}""#))
    .replace("grid: (16, 8, 24)", &format!("grid: {grid:?}"))
    .replace(
        r#"Buffer(name: "cluster_offsets", bytes: 24576)"#,
        &format!(r#"Buffer(name: "cluster_offsets", bytes: {})"#, cells * 8),
    )
    .replace(
        r#"Buffer(name: "cluster_items", bytes: 1572864)"#,
        &format!(r#"Buffer(name: "cluster_items", bytes: {})"#, (cells * 4 * 64).max(1572864)),
    )
    .replace(
        r#"Texture(name: "lbuffer", format: "rgba16float", size: Relative(1.0))"#,
        r#"Texture(name: "lbuffer", format: "rgba16float", size: Relative(1.0), lifetime: Imported)"#,
    )
}

fn executor(gpu: &Gpu, source: &str) -> Executor {
    let compiled = fg_graph::compile_source("doom_room.ron", source, &Default::default())
        .unwrap_or_else(|e| panic!("{:?}", e.reports()));
    Executor::new(
        gpu,
        &compiled.graph,
        &compiled.schedule,
        &Registry::builtin(),
        &ExecOptions::default(),
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

/// Mean GPU ms of the `opaque` submissions over `frames` steady-state frames (after a first
/// frame that bakes the atlas and captures the probes).
fn opaque_ms(executor: &mut Executor, frames: u32) -> f64 {
    executor.run_repetition(1);
    let opaque: Vec<usize> = executor
        .schedule
        .submissions
        .iter()
        .enumerate()
        .filter(|(_, s)| executor.graph.pass(s.pass).name == "opaque")
        .map(|(i, _)| i)
        .collect();
    let mut times = Vec::new();
    let mut left = frames;
    while left > 0 {
        let repetition = executor.run_repetition(left);
        left -= repetition.frames;
        times.extend(opaque.iter().filter_map(|&s| repetition.gpu_ms[s]));
    }
    assert!(!times.is_empty(), "no GPU timestamps on this adapter");
    times.iter().sum::<f64>() / times.len() as f64
}

fn main() {
    // `cargo bench` passes --bench; ignore arguments.
    let resolution = std::env::var("FGC_BENCH_RESOLUTION")
        .ok()
        .and_then(|v| {
            let (w, h) = v.split_once('x')?;
            Some((w.parse().ok()?, h.parse().ok()?))
        })
        .unwrap_or((320, 180));
    let frames: u32 = std::env::var("FGC_BENCH_FRAMES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(3);
    let gpu = Gpu::new(&DeviceOptions {
        validation: false,
        ..Default::default()
    })
    .expect("a GPU adapter (lavapipe)");
    println!(
        "adapter: {} ({}); {}x{}, {frames} steady-state frames per row",
        gpu.adapter.name, gpu.adapter.backend, resolution.0, resolution.1
    );
    let only_access = std::env::var("FGC_BENCH_ONLY").as_deref() == Ok("access");
    println!(
        "subgroups: {}, subgroup size {}..{}",
        gpu.subgroups, gpu.subgroup_sizes.0, gpu.subgroup_sizes.1
    );
    if gpu.subgroups {
        access_patterns(&gpu, resolution, frames);
    }
    if only_access {
        return;
    }
    println!("\nopaque pass, GPU timestamps (same shader, uniform mode switch):");
    println!(
        "{:>7} {:>14} {:>16} {:>9}",
        "lights", "clustered ms", "brute force ms", "speedup"
    );
    for lights in [64, 256, 1024] {
        let mut clustered = executor(&gpu, &frame(resolution, lights, "clustered", (16, 8, 24)));
        let clustered_ms = opaque_ms(&mut clustered, frames);
        drop(clustered);
        let mut brute = executor(&gpu, &frame(resolution, lights, "brute_force", (16, 8, 24)));
        let brute_ms = opaque_ms(&mut brute, frames);
        drop(brute);
        println!(
            "{lights:>7} {clustered_ms:>14.3} {brute_ms:>16.3} {:>8.1}x",
            brute_ms / clustered_ms
        );
    }
    println!(
        "\nlights evaluated per pixel / lights truly reaching it (mode count), over the camera walk \
         (frames at 0, 2, ..., 12 s) and at its first frame:"
    );
    println!(
        "{:>7} {:>12} {:>10} {:>10} {:>7} {:>9} {:>7}",
        "lights", "grid", "evaluated", "reaching", "ratio", "frame 0", "misses"
    );
    for lights in [64, 256, 1024] {
        for grid in [(16, 8, 24), (32, 16, 32), (64, 32, 48)] {
            let source = frame(resolution, lights, "count", grid).replace(
                &format!("lights: Some({lights}))"),
                &format!("lights: Some({lights}), seconds_per_frame: {WALK_STEP_SECONDS})"),
            );
            let mut counting = executor(&gpu, &source);
            let (mut evaluated, mut reaching, mut misses, mut pixels) = (0f64, 0f64, 0usize, 0f64);
            let mut first_frame = 0.0;
            for step in 0..WALK_STEPS {
                counting.run_repetition(1);
                let image = read_hdr(&gpu, &counting, "lbuffer").unwrap();
                let (mut e, mut r) = (0f64, 0f64);
                for t in &image.texels {
                    e += f64::from(t[0]);
                    r += f64::from(t[2]);
                    misses += usize::from(t[1] != t[2]);
                }
                if step == 0 {
                    first_frame = e / r.max(1.0);
                }
                evaluated += e;
                reaching += r;
                pixels += image.texels.len() as f64;
            }
            println!(
                "{lights:>7} {:>12} {:>10.2} {:>10.2} {:>7.3} {first_frame:>9.3} {misses:>7}",
                format!("{}x{}x{}", grid.0, grid.1, grid.2),
                evaluated / pixels,
                reaching / pixels,
                evaluated / reaching.max(1.0)
            );
        }
    }
}

/// The count rows sample the camera walk (12 s) every 2 s: one view is a handful of lights at
/// 64 lights, too few for a ratio that describes the grid.
const WALK_STEP_SECONDS: f32 = 2.0;
const WALK_STEPS: u32 = 7;

/// The talk's table ("Leveraging Access Patterns", 1080p on a GCN console): default 8.8 ms, serialised
/// iteration only 6.6 ms, single-cell fast path only 7.2 ms, both 6.2 ms.
fn access_patterns(gpu: &Gpu, resolution: (u32, u32), frames: u32) {
    let lights = 256;
    let rows = [
        ("default (per lane)", "per_lane", false, 1.00),
        ("serialised only", "scalarised", false, 0.75),
        ("fast path only", "per_lane", true, 0.81),
        ("both", "scalarised", true, 0.70),
    ];
    println!(
        "\nopaque pass at {lights} lights, cell-list iteration (same shader, uniform switches):"
    );
    println!("{:>20} {:>10} {:>8} {:>8}", "row", "ms", "ratio", "talk");
    let mut default_ms = 0.0;
    for (name, iteration, fast_path, talk) in rows {
        let source = frame(resolution, lights, "clustered", (16, 8, 24)).replace(
            r#"mode: "clustered""#,
            &format!(r#"mode: "clustered", iteration: "{iteration}", fast_path: {fast_path}"#),
        );
        let mut run = executor(gpu, &source);
        let ms = opaque_ms(&mut run, frames);
        if default_ms == 0.0 {
            default_ms = ms;
        }
        println!("{name:>20} {ms:>10.3} {:>8.2} {talk:>8.2}", ms / default_ms);
    }
}
