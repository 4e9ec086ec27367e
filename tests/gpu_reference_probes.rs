//! GPU tests of the probes' GGX prefilter, the reference the sweep measures the probe filter
//! against (`probe_capture` `filter: "ggx"`; small cubes, lavapipe): it converges as its samples
//! double, keeps a uniform cube its colour and spreads a bright face more at higher roughness;
//! the production box mips' error against it is reported per mip. Also: the filter runs where
//! nothing else samples the cubes. Costs (GPU ms from timestamps where the adapter has them,
//! else wall ms) are printed.

#[macro_use]
mod common;

use common::assert_clean;
use fg_passes::passes::clustered::probe_filter::{Filter, ProbeFilter, mip_roughness};
use fg_passes::passes::clustered::readback::{HdrImage, f16_to_f32};
use fg_passes::{Gpu, wgpu};

const CUBE: u32 = 32;
const MIPS: u32 = 5;

/// A texel per [r, g, b, a]; `layers[l][y * size + x]`.
type Layers = Vec<Vec<[f32; 4]>>;

/// f32 to f16 bits, round to nearest (0 and normal values only: the tests' colours).
fn f32_to_f16(value: f32) -> u16 {
    if value == 0.0 {
        return 0;
    }
    let bits = value.to_bits();
    let sign = ((bits >> 16) & 0x8000) as u16;
    let exponent = ((bits >> 23) & 0xff) as i32 - 127 + 15;
    let mantissa = bits & 0x7f_ffff;
    let rounded = (mantissa + 0x1000) >> 13;
    let (exponent, rounded) = if rounded == 0x400 {
        (exponent + 1, 0)
    } else {
        (exponent, rounded)
    };
    sign | ((exponent as u16) << 10) | rounded as u16
}

/// Whether a square texture of `layers` layers gets a spare one on `gpu`: on GL, as the
/// executor does (passes/src/resources.rs), since wgpu's GL backend would make it a cube map,
/// which the filter's `texture_2d_array` binding samples as black.
fn spare_layer(gpu: &Gpu, layers: u32) -> bool {
    gpu.adapter.is_gl() && layers.is_multiple_of(6)
}

/// The layers of a square `texture` that hold faces: all but the spare one GL gets.
fn face_layers(gpu: &Gpu, texture: &wgpu::Texture) -> u32 {
    let layers = texture.depth_or_array_layers();
    if layers > 1 && spare_layer(gpu, layers - 1) && texture.width() == texture.height() {
        layers - 1
    } else {
        layers
    }
}

/// A cube-map array texture (rgba16float, CUBE x CUBE, MIPS mips) whose mip 0 is `faces`.
fn cube_texture(gpu: &Gpu, faces: &Layers) -> wgpu::Texture {
    let layers = faces.len() as u32;
    let texture = gpu.device.create_texture(&wgpu::TextureDescriptor {
        label: Some("test cube"),
        size: wgpu::Extent3d {
            width: CUBE,
            height: CUBE,
            depth_or_array_layers: layers + u32::from(spare_layer(gpu, layers)),
        },
        mip_level_count: MIPS,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::Rgba16Float,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT
            | wgpu::TextureUsages::TEXTURE_BINDING
            | wgpu::TextureUsages::COPY_SRC
            | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    let bytes: Vec<u8> = faces
        .iter()
        .flatten()
        .flat_map(|t| t.map(f32_to_f16))
        .flat_map(u16::to_le_bytes)
        .collect();
    gpu.queue.write_texture(
        texture.as_image_copy(),
        &bytes,
        wgpu::TexelCopyBufferLayout {
            offset: 0,
            bytes_per_row: Some(CUBE * 8),
            rows_per_image: Some(CUBE),
        },
        wgpu::Extent3d {
            width: CUBE,
            height: CUBE,
            depth_or_array_layers: layers,
        },
    );
    // The upload lands now, not in the first filter's timed submission.
    gpu.queue.submit([]);
    fg_passes::device::wait_until_idle(&gpu.device);
    texture
}

/// Every layer of mip `mip` of an rgba16float array texture.
fn read_mip(gpu: &Gpu, texture: &wgpu::Texture, mip: u32) -> Layers {
    let size = (texture.width() >> mip).max(1);
    let layers = face_layers(gpu, texture);
    let row = (size * 8).div_ceil(256) * 256;
    let buffer = gpu.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("mip readback"),
        size: u64::from(row * size * layers),
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let mut encoder = gpu.device.create_command_encoder(&Default::default());
    encoder.copy_texture_to_buffer(
        wgpu::TexelCopyTextureInfo {
            texture,
            mip_level: mip,
            origin: wgpu::Origin3d::ZERO,
            aspect: wgpu::TextureAspect::All,
        },
        wgpu::TexelCopyBufferInfo {
            buffer: &buffer,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(row),
                rows_per_image: Some(size),
            },
        },
        wgpu::Extent3d {
            width: size,
            height: size,
            depth_or_array_layers: layers,
        },
    );
    gpu.queue.submit([encoder.finish()]);
    buffer.slice(..).map_async(wgpu::MapMode::Read, |_| {});
    fg_passes::device::wait_until_idle(&gpu.device);
    let data = buffer.slice(..).get_mapped_range().unwrap();
    (0..layers)
        .map(|l| {
            (0..size * size)
                .map(|i| {
                    let at = (l * size * row + (i / size) * row + (i % size) * 8) as usize;
                    let c = |k: usize| {
                        f16_to_f32(u16::from_le_bytes([data[at + 2 * k], data[at + 2 * k + 1]]))
                    };
                    [c(0), c(1), c(2), c(3)]
                })
                .collect()
        })
        .collect()
}

/// Filters `texture`'s mips from its mip 0; returns every mip and the wall ms of the filter.
fn filter(gpu: &Gpu, texture: &wgpu::Texture, filter: Filter, samples: u32) -> (Vec<Layers>, f64) {
    let probe_filter = ProbeFilter::new(
        &gpu.device,
        wgpu::TextureFormat::Rgba16Float,
        filter,
        samples,
    )
    .unwrap();
    let mut encoder = gpu.device.create_command_encoder(&Default::default());
    probe_filter.record(
        &gpu.device,
        &mut encoder,
        texture,
        MIPS,
        face_layers(gpu, texture),
    );
    let start = std::time::Instant::now();
    gpu.queue.submit([encoder.finish()]);
    fg_passes::device::wait_until_idle(&gpu.device);
    let ms = start.elapsed().as_secs_f64() * 1e3;
    ((0..MIPS).map(|m| read_mip(gpu, texture, m)).collect(), ms)
}

fn uniform_faces(colour: [f32; 4], layers: usize) -> Layers {
    vec![vec![colour; (CUBE * CUBE) as usize]; layers]
}

/// The largest channel difference between two mip chains, per mip.
fn max_difference(a: &[Layers], b: &[Layers]) -> Vec<f32> {
    a.iter()
        .zip(b)
        .map(|(a, b)| {
            a.iter()
                .flatten()
                .zip(b.iter().flatten())
                .flat_map(|(x, y)| (0..3).map(move |k| (x[k] - y[k]).abs()))
                .fold(0.0, f32::max)
        })
        .collect()
}

fn mean(layer: &[[f32; 4]]) -> f32 {
    layer.iter().map(|t| t[0]).sum::<f32>() / layer.len() as f32
}

/// A cube of one colour is that colour at every roughness (the prefilter is a normalised
/// weighted mean of the cube).
fn ggx_prefilter_keeps_a_uniform_cube_its_colour_at_every_roughness(gpu: &Gpu) {
    let colour = [0.25, 0.5, 0.75, 1.0];
    let texture = cube_texture(gpu, &uniform_faces(colour, 6));
    let (mips, _) = filter(gpu, &texture, Filter::Ggx, 256);
    for (m, mip) in mips.iter().enumerate() {
        for texel in mip.iter().flatten() {
            for k in 0..3 {
                // f16 of 0.75 is exact; the sum's rounding stays well under 1e-3.
                assert!(
                    (texel[k] - colour[k]).abs() < 1e-3,
                    "mip {m} texel {texel:?} is not {colour:?}"
                );
            }
        }
    }
    assert_clean(gpu);
}

/// Face +X at 10, the rest black: the light the other faces receive grows with roughness (mip),
/// the middle of the opposite face -X (|ndc| < 1/2, where N.L > 0 never reaches +X) gets none at
/// any roughness, and the bright face's centre stays at most 10.
fn ggx_prefilter_spreads_a_bright_face_more_at_higher_roughness(gpu: &Gpu) {
    let mut faces = uniform_faces([0.0, 0.0, 0.0, 1.0], 6);
    faces[0] = vec![[10.0, 10.0, 10.0, 1.0]; (CUBE * CUBE) as usize];
    let texture = cube_texture(gpu, &faces);
    let (mips, _) = filter(gpu, &texture, Filter::Ggx, 512);
    let mut previous_spread = 0.0;
    for (m, mip) in mips.iter().enumerate().skip(1) {
        let rougher = mip_roughness(m as u32) > mip_roughness(m as u32 - 1);
        let spread = (2..6).map(|f| mean(&mip[f])).sum::<f32>() / 4.0;
        let size = (CUBE >> m) as usize;
        let middle = |i: usize| {
            let ndc = |c: usize| ((c as f32 + 0.5) / size as f32 * 2.0 - 1.0).abs();
            ndc(i % size) < 0.5 && ndc(i / size) < 0.5
        };
        let opposite = (0..size * size)
            .filter(|&i| middle(i))
            .map(|i| mip[1][i][0])
            .fold(0.0, f32::max);
        let centre = mip[0][size / 2 * size + size / 2][0];
        eprintln!(
            "mip {m} (roughness {:.2}): side faces mean {spread:.4}, -X max {opposite}, +X centre {centre:.3}",
            mip_roughness(m as u32)
        );
        // Mips past roughness 1 (mip 4, read only by the diffuse lookup) stay at 1.
        assert!(
            spread > previous_spread || !rougher,
            "mip {m}: the side faces get {spread}, no more than the mip above ({previous_spread})"
        );
        assert_eq!(opposite, 0.0, "mip {m}: light reached the opposite face");
        assert!(
            centre <= 10.0 + 1e-2,
            "mip {m}: the bright face's centre is {centre}"
        );
        previous_spread = spread;
    }
    assert_clean(gpu);
}

/// tests/frames/doom_lit.ron at 64x36 with probe_capture's `params` and the cubes Imported, so
/// they can be read back.
fn probe_frame(params: &str) -> String {
    let frame = include_str!("frames/doom_lit.ron")
        .replace("resolution: (320, 180)", "resolution: (64, 36)")
        .replace(
            "mips: 5, layers: 48, lifetime: Persistent",
            "mips: 5, layers: 48, lifetime: Imported",
        );
    // The capture's params (the decal bake's read the same), after its kind.
    let capture = r#"params: (once: true)"#;
    let kind = frame
        .find(r#"kind: "probe_capture""#)
        .expect("doom_lit.ron changed");
    let at = kind + frame[kind..].find(capture).expect("doom_lit.ron changed");
    let mut frame = frame;
    frame.replace_range(
        at..at + capture.len(),
        &format!(r#"params: (once: true, {params})"#),
    );
    frame
}

/// The room's probe cubes (every mip) after one frame with `params`, and the first frame's GPU
/// ms of the probe_capture submission (None without timestamps).
fn room_probes(gpu: &Gpu, params: &str) -> (Vec<Layers>, Option<f64>) {
    let mut executor = common::executor(
        gpu,
        "doom_lit.ron",
        &probe_frame(params),
        &Default::default(),
        &Default::default(),
    );
    let repetition = executor.run_repetition(1);
    let capture = executor
        .schedule
        .submissions
        .iter()
        .position(|s| executor.graph.pass(s.pass).name == "probe_capture")
        .expect("probe_capture is scheduled");
    let ms = repetition.gpu_ms.get(capture).copied().flatten();
    let texture = texture_of(&executor, "probe_cubes");
    ((0..MIPS).map(|m| read_mip(gpu, texture, m)).collect(), ms)
}

/// The wgpu texture of the single-instance resource `name`.
fn texture_of<'e>(executor: &'e fg_passes::Executor, name: &str) -> &'e wgpu::Texture {
    let id = executor.graph.resource_by_name(name).unwrap();
    let instance = executor
        .schedule
        .instances
        .iter()
        .position(|i| i.resource == id && i.copy == fg_graph::schedule::InstanceCopy::Single)
        .unwrap();
    &executor.resources.textures[executor.resources.plan.texture_of[instance].unwrap()]
}

/// Per mip: mean absolute difference over every texel and channel, relative to the mean of `b`.
fn relative_error(a: &[Layers], b: &[Layers]) -> Vec<f64> {
    a.iter()
        .zip(b)
        .map(|(a, b)| {
            let (mut difference, mut total, mut n) = (0.0, 0.0, 0.0);
            for (x, y) in a.iter().flatten().zip(b.iter().flatten()) {
                for k in 0..3 {
                    difference += f64::from((x[k] - y[k]).abs());
                    total += f64::from(y[k].abs());
                    n += 1.0;
                }
            }
            difference / n / (total / n).max(1e-9)
        })
        .collect()
}

fn ms(value: Option<f64>) -> String {
    value.map_or("no timestamps".into(), |v| format!("{v:.2} GPU ms"))
}

/// The room's 8 probes: mip 0 from the frame (box filter), refiltered here with GGX at 1024,
/// 2048 and 4096 samples. The second doubling changes every mip less than the first, 2048 ->
/// 4096 by less than 4% (mean absolute change over the mean: the bright lights seen by a probe
/// are small, and the roughness-1 lobe covers a hemisphere); the frame's own `filter: "ggx"`
/// (at 64 samples, to keep the test short) equals the refiltering at its sample count; mip 0 is the capture whatever the filter; the box mips' error
/// against GGX 4096 is reported per mip, and the first frame's cost of each filter.
fn ggx_prefilter_converges_on_the_room_probes_and_box_mips_are_measured_against_it(gpu: &Gpu) {
    let (boxed, box_ms) = room_probes(gpu, r#"filter: "box""#);
    let brightest = boxed[0]
        .iter()
        .flatten()
        .map(|t| t[0].max(t[1]).max(t[2]))
        .fold(0.0, f32::max);
    assert!(brightest > 0.1, "the capture is black ({brightest})");
    let (in_frame, ggx_ms) = room_probes(gpu, r#"filter: "ggx", ggx_samples: 64"#);
    eprintln!(
        "probe_capture first frame (capture and filter): box {}, ggx 64 {}",
        ms(box_ms),
        ms(ggx_ms)
    );
    let texture = cube_texture(gpu, &boxed[0]);
    let runs: Vec<(u32, Vec<Layers>)> = [64, 1024, 2048, 4096]
        .into_iter()
        .map(|n| (n, filter(gpu, &texture, Filter::Ggx, n).0))
        .collect();
    assert_eq!(
        max_difference(&in_frame, &runs[0].1),
        vec![0.0; MIPS as usize],
        "the pass's ggx filter differs from the same filter run here"
    );
    assert_eq!(
        max_difference(&boxed[..1], &in_frame[..1]),
        [0.0],
        "mip 0 depends on the filter"
    );
    let steps: Vec<Vec<f64>> = runs[1..]
        .windows(2)
        .map(|w| relative_error(&w[0].1, &w[1].1))
        .collect();
    for (w, step) in runs[1..].windows(2).zip(&steps) {
        eprintln!(
            "ggx {} -> {}: per-mip relative change {step:.4?}",
            w[0].0, w[1].0
        );
    }
    let last = steps.last().unwrap();
    for m in 1..MIPS as usize {
        assert!(
            last[m] < 0.04,
            "mip {m}: 2048 -> 4096 samples still changes it by {:.4}",
            last[m]
        );
        for pair in steps.windows(2) {
            assert!(
                pair[1][m] < pair[0][m],
                "mip {m}: a doubling changed it more ({:.5}) than the one before ({:.5})",
                pair[1][m],
                pair[0][m]
            );
        }
    }
    if let Ok(dir) = std::env::var("FGC_REFERENCE_IMAGES") {
        let dir = std::path::Path::new(&dir);
        common::save_hdr_png(&probe_sheet(&boxed, 0), &dir.join("probe0_box.png"), 1.0);
        common::save_hdr_png(
            &probe_sheet(&runs[3].1, 0),
            &dir.join("probe0_ggx4096.png"),
            1.0,
        );
    }
    let box_error = relative_error(&boxed, &runs[3].1);
    eprintln!("box against ggx 4096: per-mip relative error {box_error:.4?}");
    assert!(
        box_error[1..].iter().all(|e| *e > 0.0),
        "the box mips equal the GGX mips: {box_error:?}"
    );
    assert_clean(gpu);
}

/// Probe `probe`'s six faces (columns) at every mip (rows), each upsampled to CUBE x CUBE.
fn probe_sheet(mips: &[Layers], probe: usize) -> HdrImage {
    let (width, height) = (6 * CUBE, MIPS * CUBE);
    let mut texels = vec![[0.0; 4]; (width * height) as usize];
    for (m, mip) in mips.iter().enumerate() {
        let size = CUBE >> m;
        for face in 0..6u32 {
            let layer = &mip[6 * probe + face as usize];
            for y in 0..CUBE {
                for x in 0..CUBE {
                    let source = (y * size / CUBE) * size + x * size / CUBE;
                    let at = (m as u32 * CUBE + y) * width + face * CUBE + x;
                    texels[at as usize] = layer[source as usize];
                }
            }
        }
    }
    HdrImage {
        width,
        height,
        texels,
    }
}

/// The filter alone on one cube-map array of 8 probes, box and GGX at 256/512/1024 samples
/// (wall ms of the submission: lavapipe runs on this CPU; the pipeline is compiled before).
fn probe_filter_costs_are_measured(gpu: &Gpu) {
    let mut faces = uniform_faces([0.1, 0.2, 0.3, 1.0], 48);
    faces[0] = vec![[5.0, 5.0, 5.0, 1.0]; (CUBE * CUBE) as usize];
    let texture = cube_texture(gpu, &faces);
    for (name, kind, samples) in [
        ("box", Filter::Box, 1),
        ("ggx 1024", Filter::Ggx, 1024),
        ("ggx 4096", Filter::Ggx, 4096),
    ] {
        let (_, wall) = filter(gpu, &texture, kind, samples);
        eprintln!(
            "probe filter, 48 layers of {CUBE}x{CUBE}, {MIPS} mips: {name}: {wall:.1} wall ms"
        );
    }
    assert_clean(gpu);
}

/// The probe capture with nothing after it: the cubes are the frame's output, so no pass of the
/// frame samples them (issue 16: the executor gave the texture only the declared accesses'
/// usages, and the filter's sampled view of each mip failed wgpu validation).
fn probes_alone_frame(filter: &str) -> String {
    format!(
        r#"Frame(
    name: "probes_alone",
    inputs: (scene: "scene/scenes/doom_room.ron"),
    resolution: (64, 36),
    outputs: ["probe_cubes"],
    resources: [
        Texture(name: "decal_atlas", format: "rgba8unorm", size: Absolute(512, 512), mips: 6, layers: 2, lifetime: Persistent),
        Texture(name: "probe_cubes", format: "rgba16float", size: Absolute(32, 32), mips: 5, layers: 48, lifetime: Imported),
        Buffer(name: "view", bytes: 512),
        Buffer(name: "cluster_offsets", bytes: 24576),
        Buffer(name: "cluster_items", bytes: 1572864),
        Buffer(name: "light_data", bytes: 360448),
        Buffer(name: "decal_data", bytes: 131072),
        Buffer(name: "probe_data", bytes: 4896),
    ],
    passes: [
        Pass(
            name: "cluster_upload",
            kind: "cluster_upload",
            writes: [
                (resource: "view", usage: CopyDst),
                (resource: "cluster_offsets", usage: CopyDst),
                (resource: "cluster_items", usage: CopyDst),
                (resource: "light_data", usage: CopyDst),
                (resource: "decal_data", usage: CopyDst),
                (resource: "probe_data", usage: CopyDst),
            ],
            params: (grid: (16, 8, 24)),
        ),
        Pass(
            name: "decal_bake",
            kind: "decal_atlas",
            writes: [(resource: "decal_atlas", usage: ColorAttachment)],
            params: (once: true),
        ),
        Pass(
            name: "probe_capture",
            kind: "probe_capture",
            reads: [
                (resource: "view", usage: Uniform),
                (resource: "cluster_offsets", usage: StorageRead),
                (resource: "cluster_items", usage: StorageRead),
                (resource: "light_data", usage: StorageRead),
                (resource: "decal_data", usage: StorageRead),
                (resource: "probe_data", usage: StorageRead),
                (resource: "decal_atlas", usage: Sampled),
            ],
            writes: [(resource: "probe_cubes", usage: ColorAttachment)],
            params: (once: true, {filter}),
        ),
    ],
)"#
    )
}

/// Issue 16: where nothing but the capture's own filter samples the cubes, both filters run
/// without a validation error and fill every mip: the box keeps each mip's mean red within 0.5%
/// of mip 0's (a 2x2 box of a power-of-two mip keeps it exactly, up to f16 rounding; measured
/// 0.12% at mip 4 on lavapipe and llvmpipe); GGX at 16 samples leaves each mip lit (mean above
/// half of mip 0's; measured 0.83 of it at mip 4).
fn probe_filter_runs_where_nothing_else_samples_the_cubes(gpu: &Gpu) {
    let layers = 48;
    for filter in [r#"filter: "box""#, r#"filter: "ggx", ggx_samples: 16"#] {
        let mut executor = common::executor(
            gpu,
            "probes_alone.ron",
            &probes_alone_frame(filter),
            &Default::default(),
            &Default::default(),
        );
        common::advance(&mut executor, 1);
        assert_clean(gpu);
        let texture = texture_of(&executor, "probe_cubes");
        let mips: Vec<Layers> = (0..MIPS).map(|m| read_mip(gpu, texture, m)).collect();
        let means: Vec<f32> = mips
            .iter()
            .map(|mip| mip[..layers].iter().map(|l| mean(l)).sum::<f32>() / layers as f32)
            .collect();
        println!("{filter}: each mip's mean red over the 48 faces {means:?}");
        assert!(means[0] > 0.0, "{filter}: the capture left mip 0 black");
        for (mip, m) in means.iter().enumerate().skip(1) {
            if filter.contains("box") {
                assert!(
                    (m - means[0]).abs() < 0.005 * means[0],
                    "{filter}: mip {mip}'s mean {m} is not mip 0's {}",
                    means[0]
                );
            } else {
                assert!(
                    *m > 0.5 * means[0],
                    "{filter}: mip {mip}'s mean {m}, mip 0's {}",
                    means[0]
                );
            }
        }
    }
    assert_clean(gpu);
}

/// A bad probe-filter param is refused at the capture pass, naming it.
fn bad_probe_filter_params_are_errors_at_the_capture(gpu: &Gpu) {
    let cases = [
        (
            r#"filter: "trilinear""#,
            r#"filter 'trilinear': expected "ggx" or "box""#,
        ),
        (
            r#"filter: "ggx", ggx_samples: 0"#,
            "ggx_samples 0: expected 1..=16384",
        ),
    ];
    for (params, expected) in cases {
        let source = probe_frame(params);
        assert!(
            source.contains(params),
            "the edit for {expected} did not apply"
        );
        let message = common::setup_error(gpu, &source);
        assert!(
            message.contains("'probe_capture'") && message.contains(expected),
            "expected 'probe_capture': {expected}, got {message}"
        );
    }
}

gpu_tests!(
    ggx_prefilter_keeps_a_uniform_cube_its_colour_at_every_roughness,
    ggx_prefilter_spreads_a_bright_face_more_at_higher_roughness,
    ggx_prefilter_converges_on_the_room_probes_and_box_mips_are_measured_against_it,
    probe_filter_costs_are_measured,
    probe_filter_runs_where_nothing_else_samples_the_cubes,
    bad_probe_filter_params_are_errors_at_the_capture,
);
