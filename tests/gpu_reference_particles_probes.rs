//! GPU tests of the references the sweep measures approximations against (small images,
//! lavapipe), each checked itself:
//! - the probes' GGX prefilter (`probe_capture` `filter: "ggx"`): converges as its samples double,
//!   keeps a uniform cube its colour and spreads a bright face more at higher roughness; the
//!   production box mips' error against it is reported per mip.
//! - the per-pixel particle lighting (`particles` `lighting: "per_pixel"`, frame
//!   tests/frames/particles_reference.ron): agrees with the atlas in the particles' footprints
//!   and nowhere else differs, within a FLIP bound; finer atlas tiles are closer to it. The
//!   atlas's per-particle tiles follow the particles' screen size, and a full atlas lowers
//!   tiles, then drops particles, and says so.
//!
//! Costs (GPU ms from timestamps where the adapter has them, else wall ms) are printed.

#[macro_use]
mod common;

use common::assert_clean;
use fg_passes::passes::clustered::probe_filter::{Filter, ProbeFilter, mip_roughness};
use fg_passes::passes::clustered::readback::{HdrImage, f16_to_f32, read_hdr};
use fg_passes::passes::post::particle_tiles::{ParticleAtlasStats, take_stats, tile_for};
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
        save_png(&probe_sheet(&boxed, 0), &dir.join("probe0_box.png"), 1.0);
        save_png(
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

const PARTICLES_REFERENCE: &str = include_str!("frames/particles_reference.ron");
const DOOM_POST: &str = include_str!("frames/doom_post.ron");
const SCENE_FILE: &str = "scene/scenes/doom_room.ron";
const RESOLUTION: (u32, u32) = (160, 90);

/// particles_reference.ron at 160x90, camera and particles frozen, hdr Imported, without the
/// probe capture (the probe cubes Imported instead: both modes see the same black cubes), with
/// `lighting` and the atlas pass's `max_tile`.
fn particle_frame(source: &str, lighting: &str, max_tile: u32) -> String {
    let mut text = source
        .replace(
            "resolution: (320, 180)",
            &format!("resolution: ({}, {})", RESOLUTION.0, RESOLUTION.1),
        )
        .replace(
            &format!(r#"inputs: (scene: "{SCENE_FILE}")"#),
            &format!(r#"inputs: (scene: "{SCENE_FILE}", seconds_per_frame: 0.0)"#),
        )
        .replace("seconds_per_frame: 0.033333", "seconds_per_frame: 0.0")
        .replace(
            r#"lighting: "per_pixel""#,
            &format!("lighting: {lighting:?}"),
        )
        .replace(
            r#"Texture(name: "hdr", format: "rgba16float")"#,
            r#"Texture(name: "hdr", format: "rgba16float", lifetime: Imported)"#,
        )
        .replace(
            "mips: 5, layers: 48, lifetime: Persistent",
            "mips: 5, layers: 48, lifetime: Imported",
        );
    let atlas = r#"writes: [(resource: "particle_atlas", usage: StorageWrite)],"#;
    assert!(text.contains(atlas), "the atlas pass changed");
    text = text.replace(
        atlas,
        &format!("{atlas}\n            params: (max_tile: {max_tile}),"),
    );
    remove_pass(&text, "probe_capture")
}

/// `source` without the pass named `name` (its whole `Pass( ... ),` entry).
fn remove_pass(source: &str, name: &str) -> String {
    let at = source
        .find(&format!("name: \"{name}\","))
        .unwrap_or_else(|| panic!("no pass {name}"));
    let start = source[..at].rfind("        Pass(").unwrap();
    let end = at + source[at..].find("\n        ),\n").unwrap() + "\n        ),\n".len();
    format!("{}{}", &source[..start], &source[end..])
}

/// One frame of `source`: hdr, and the GPU ms of the submissions named `timed` (None without
/// timestamps) over `frames` more frames (the first frame captures and bakes).
fn particle_run(
    gpu: &Gpu,
    source: &str,
    timed: &[&str],
    frames: u32,
) -> (HdrImage, Vec<Option<f64>>) {
    let mut executor = common::executor(
        gpu,
        "particles_reference.ron",
        source,
        &Default::default(),
        &Default::default(),
    );
    executor.run_repetition(1);
    let image = read_hdr(gpu, &executor, "hdr").unwrap_or_else(|e| panic!("{e}"));
    let mut times = vec![None; timed.len()];
    for _ in 0..frames {
        let repetition = executor.run_repetition(1);
        for (k, name) in timed.iter().enumerate() {
            let ms: f64 = executor
                .schedule
                .submissions
                .iter()
                .enumerate()
                .filter(|(_, s)| s.frame == 0 && executor.graph.pass(s.pass).name == *name)
                .filter_map(|(i, _)| repetition.gpu_ms[i])
                .sum();
            if repetition.gpu_ms.iter().any(Option::is_some) {
                times[k] = Some(times[k].unwrap_or(0.0) + ms / f64::from(frames));
            }
        }
    }
    (image, times)
}

/// Pixel rectangles (min inclusive, max exclusive) of the emitters' bounding cubes on screen,
/// grown by a pixel: where particles may draw.
fn emitter_footprints() -> Vec<[i64; 4]> {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let scene =
        fg_scene::build_scene(&fg_scene::load_scene_desc(&root.join(SCENE_FILE)).unwrap()).unwrap();
    let camera = scene
        .camera_at(0.0, RESOLUTION.0 as f32 / RESOLUTION.1 as f32)
        .unwrap();
    let view_proj = camera.projection_matrix() * camera.view_matrix();
    let (w, h) = (RESOLUTION.0 as f32, RESOLUTION.1 as f32);
    scene
        .emitters
        .iter()
        .filter_map(|e| {
            let (centre, radius) = e.bounds();
            let mut rect = [f32::MAX, f32::MAX, f32::MIN, f32::MIN];
            for i in 0..8 {
                let s = |bit: u32| if i & bit != 0 { radius } else { -radius };
                let clip = view_proj * (centre + glam::Vec3::new(s(1), s(2), s(4))).extend(1.0);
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
                (rect[0] - 1.0).floor() as i64,
                (rect[1] - 1.0).floor() as i64,
                (rect[2] + 1.0).ceil() as i64,
                (rect[3] + 1.0).ceil() as i64,
            ])
        })
        .collect()
}

/// `image` times `gain`, Reinhard-tonemapped, scaled 4x, as a PNG (FGC_REFERENCE_IMAGES only).
fn save_png(image: &HdrImage, path: &std::path::Path, gain: f32) {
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

fn luminance(t: &[f32; 4]) -> f64 {
    f64::from(0.2126 * t[0] + 0.7152 * t[1] + 0.0722 * t[2])
}

/// Over the pixels where either image differs from `behind` (the frame without particles): the
/// mean absolute luminance difference of `a` and `b` over the mean luminance `b` adds to
/// `behind`, and how many pixels that is.
fn particle_error(a: &HdrImage, b: &HdrImage, behind: &HdrImage) -> (f64, usize) {
    let (mut difference, mut added, mut n) = (0.0, 0.0, 0);
    for ((x, y), z) in a.texels.iter().zip(&b.texels).zip(&behind.texels) {
        if x == z && y == z {
            continue;
        }
        difference += (luminance(x) - luminance(y)).abs();
        added += (luminance(y) - luminance(z)).abs();
        n += 1;
    }
    (difference / added.max(1e-9), n)
}

/// `image` Reinhard-tonemapped and gamma-encoded (as `save_png`, unscaled): what FLIP compares.
fn ldr(image: &HdrImage) -> fg_passes::RgbaImage {
    let mut pixels = Vec::with_capacity(image.texels.len() * 4);
    for t in &image.texels {
        for c in &t[..3] {
            pixels.push(((c / (1.0 + c)).powf(1.0 / 2.2) * 255.0).round() as u8);
        }
        pixels.push(255);
    }
    fg_passes::RgbaImage {
        width: image.width,
        height: image.height,
        pixels,
    }
}

/// FLIP of `a` against `b` (their `ldr` images): the mean over the image, and the mean over the
/// pixels where either differs from `behind` (the frame without particles).
fn particle_flip(a: &HdrImage, b: &HdrImage, behind: &HdrImage) -> (f64, f64) {
    let map = ldr(a).flip_map(&ldr(b)).unwrap();
    let whole = map.iter().map(|&e| f64::from(e)).sum::<f64>() / map.len() as f64;
    let drawn: Vec<f64> = map
        .iter()
        .zip(a.texels.iter().zip(&b.texels).zip(&behind.texels))
        .filter(|(_, ((x, y), z))| x != z || y != z)
        .map(|(&e, _)| f64::from(e))
        .collect();
    (whole, drawn.iter().sum::<f64>() / drawn.len().max(1) as f64)
}

/// particles_reference.ron with `lighting: "atlas"` renders hdr as doom_post.ron does (the extra
/// declared reads change nothing); `"per_pixel"` differs from it only inside the emitters'
/// footprints, and there by at most 25% of the light the particles add (mean absolute luminance
/// difference over the particle pixels), and FLIP of the atlas image against the per-pixel one
/// is under 0.001 over the image and 0.01 over the particle pixels; the per-pixel GPU cost of the
/// particles pass is printed beside the atlas pass and the atlas-lit particles.
fn per_pixel_particle_lighting_agrees_with_the_atlas_in_particle_footprints_and_nowhere_else(
    gpu: &Gpu,
) {
    let timed = ["particle_lighting", "particles"];
    let (atlas, atlas_ms) = particle_run(
        gpu,
        &particle_frame(PARTICLES_REFERENCE, "atlas", 32),
        &timed,
        3,
    );
    let (production, _) = particle_run(gpu, &particle_frame(DOOM_POST, "atlas", 32), &[], 0);
    let (per_pixel, per_pixel_ms) = particle_run(
        gpu,
        &particle_frame(PARTICLES_REFERENCE, "per_pixel", 32),
        &timed,
        3,
    );
    let none = remove_pass(
        &particle_frame(PARTICLES_REFERENCE, "atlas", 32),
        "particles",
    );
    let (behind, _) = particle_run(gpu, &none, &[], 0);
    assert!(
        atlas.texels == production.texels,
        "the reference frame with lighting \"atlas\" differs from doom_post.ron"
    );
    eprintln!(
        "GPU ms per frame (lavapipe): atlas mode [particle_lighting, particles] {atlas_ms:.3?}; per_pixel mode {per_pixel_ms:.3?}"
    );
    let footprints = emitter_footprints();
    assert!(!footprints.is_empty(), "no emitter in front of the camera");
    let mut outside = 0;
    let mut inside = 0;
    for (i, (a, b)) in atlas.texels.iter().zip(&per_pixel.texels).enumerate() {
        if a == b {
            continue;
        }
        let (x, y) = (
            (i as u32 % RESOLUTION.0) as i64,
            (i as u32 / RESOLUTION.0) as i64,
        );
        if footprints
            .iter()
            .any(|r| x >= r[0] && y >= r[1] && x < r[2] && y < r[3])
        {
            inside += 1;
        } else {
            outside += 1;
        }
    }
    let (error, pixels) = particle_error(&atlas, &per_pixel, &behind);
    let (flip, flip_drawn) = particle_flip(&atlas, &per_pixel, &behind);
    eprintln!(
        "atlas (32) vs per-pixel: {inside} pixels differ inside {} footprints, {outside} outside; over {pixels} particle pixels the mean |luminance difference| is {error:.4} of the particles' light; FLIP {flip:.5} over the image, {flip_drawn:.5} over the particle pixels",
        footprints.len()
    );
    if let Ok(dir) = std::env::var("FGC_REFERENCE_IMAGES") {
        let dir = std::path::Path::new(&dir);
        save_png(&atlas, &dir.join("particles_atlas.png"), 1.0);
        save_png(&per_pixel, &dir.join("particles_per_pixel.png"), 1.0);
        let difference = HdrImage {
            width: atlas.width,
            height: atlas.height,
            texels: atlas
                .texels
                .iter()
                .zip(&per_pixel.texels)
                .map(|(a, b)| {
                    [
                        (a[0] - b[0]).abs(),
                        (a[1] - b[1]).abs(),
                        (a[2] - b[2]).abs(),
                        1.0,
                    ]
                })
                .collect(),
        };
        save_png(&difference, &dir.join("particles_difference_x8.png"), 8.0);
    }
    assert_eq!(
        outside, 0,
        "per-pixel lighting changed pixels outside every emitter"
    );
    assert!(
        inside > 20,
        "per-pixel lighting changed only {inside} pixels"
    );
    assert!(
        error < 0.25,
        "the atlas is {error:.3} away from the per-pixel reference"
    );
    assert!(
        flip < 0.001 && flip_drawn < 0.01,
        "FLIP of the atlas against the per-pixel reference: {flip:.5} over the image, {flip_drawn:.5} over the particles"
    );
    assert_clean(gpu);
}

/// The atlas's error against the per-pixel reference at `max_tile` 8, 16, 32 and 64 (each
/// particle's tile follows its screen size up to it): printed, and each finer cap no worse than
/// 1.05x the coarser one, 64 better than 8.
fn finer_atlas_tiles_are_closer_to_the_per_pixel_reference(gpu: &Gpu) {
    let (reference, _) = particle_run(
        gpu,
        &particle_frame(PARTICLES_REFERENCE, "per_pixel", 32),
        &[],
        0,
    );
    let none = remove_pass(
        &particle_frame(PARTICLES_REFERENCE, "atlas", 32),
        "particles",
    );
    let (behind, _) = particle_run(gpu, &none, &[], 0);
    let errors: Vec<(u32, f64)> = [8, 16, 32, 64]
        .into_iter()
        .map(|tile| {
            let (atlas, _) = particle_run(
                gpu,
                &particle_frame(PARTICLES_REFERENCE, "atlas", tile),
                &[],
                0,
            );
            (tile, particle_error(&atlas, &reference, &behind).0)
        })
        .collect();
    eprintln!("atlas error against per-pixel by tile size: {errors:.4?}");
    for pair in errors.windows(2) {
        assert!(
            pair[1].1 <= pair[0].1 * 1.05,
            "tile {} ({:.4}) is further from the reference than tile {} ({:.4})",
            pair[1].0,
            pair[1].1,
            pair[0].0,
            pair[0].1
        );
    }
    assert!(
        errors[3].1 < errors[0].1,
        "max_tile 64 is no better than max_tile 8: {errors:?}"
    );
    assert_clean(gpu);
}

/// sweeps/scenes/particles_close.ron: a plume a metre and a half in front of the first camera
/// (emitter 1) and one ninety metres away (emitter 4).
const CLOSE_SCENE: &str = "sweeps/scenes/particles_close.ron";

/// The particle atlas stats of the last frame of `source` (run for two repetitions).
fn atlas_stats(gpu: &Gpu, source: &str) -> ParticleAtlasStats {
    take_stats();
    let (_, _) = particle_run(gpu, source, &[], 1);
    let stats = take_stats();
    assert!(
        stats.len() >= 2,
        "one stats record a frame: {}",
        stats.len()
    );
    stats.into_iter().last().unwrap()
}

/// Each smoke particle's tile follows its billboard's width on screen: the near plume's
/// particles (over 32 pixels wide at 160x90) get 32, the far plume's (a pixel or two) get 8,
/// every tile is `tile_for` its width, embers get none, and the atlas holds them all.
fn atlas_tile_sizes_follow_particle_screen_size_near_and_far(gpu: &Gpu) {
    let source = particle_frame(PARTICLES_REFERENCE, "atlas", 32).replace(SCENE_FILE, CLOSE_SCENE);
    let stats = atlas_stats(gpu, &source);
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let scene = fg_scene::build_scene(&fg_scene::load_scene_desc(&root.join(CLOSE_SCENE)).unwrap())
        .unwrap();
    let mut first = 0;
    let mut by_emitter = Vec::new();
    for emitter in &scene.emitters {
        let count = emitter.count as usize;
        by_emitter.push((emitter.kind, &stats.tiles[first..first + count]));
        first += count;
    }
    assert_eq!(first, stats.tiles.len(), "a stats entry per particle");
    for (kind, tiles) in &by_emitter {
        for &(tile, width) in *tiles {
            let expected = if *kind == fg_scene::EmitterKind::Smoke {
                tile_for(width, 32)
            } else {
                0
            };
            assert_eq!(tile, expected, "{kind:?} particle {width:.1} px wide");
        }
    }
    let (near, far) = (by_emitter[1].1, by_emitter[4].1);
    let widths = |tiles: &[(u32, f32)]| {
        let w: Vec<f32> = tiles.iter().map(|t| t.1).collect();
        (
            w.iter().copied().fold(f32::MAX, f32::min),
            w.iter().copied().fold(0.0, f32::max),
        )
    };
    eprintln!(
        "near plume: widths {:.1?} px, far plume: {:.1?} px; tiles by size: {:?}",
        widths(near),
        widths(far),
        [32, 16, 8, 0].map(|s| stats.tiles.iter().filter(|t| t.0 == s).count())
    );
    assert!(near.iter().all(|t| t.0 == 32), "near tiles: {near:?}");
    assert!(far.iter().all(|t| t.0 == 8), "far tiles: {far:?}");
    assert_eq!((stats.lowered, stats.dropped), (0, 0));
    assert_clean(gpu);
}

/// An atlas too small for every tile (64x64: four 32x32 tiles' room for 216 smoke particles)
/// lowers tiles, then drops particles, says so in the stats, keeps every tile inside the atlas
/// without overlap, and renders without a validation error.
fn a_full_particle_atlas_lowers_tiles_then_drops_and_reports_it(gpu: &Gpu) {
    let full =
        r#"Texture(name: "particle_atlas", format: "rgba16float", size: Absolute(1024, 1024))"#;
    let source = particle_frame(PARTICLES_REFERENCE, "atlas", 32).replace(SCENE_FILE, CLOSE_SCENE);
    assert!(source.contains(full), "the atlas declaration changed");
    let source = source.replace(full, &full.replace("1024, 1024", "64, 64"));
    let stats = atlas_stats(gpu, &source);
    let smoke = stats.tiles.iter().filter(|t| t.0 > 0).count();
    let cells: u32 = stats.tiles.iter().map(|t| (t.0 / 8) * (t.0 / 8)).sum();
    eprintln!(
        "64x64 atlas: {smoke} tiles ({cells} of 64 8x8 cells), {} lowered, {} dropped",
        stats.lowered, stats.dropped
    );
    assert!(stats.lowered > 0 && stats.dropped > 0, "{stats:?}");
    assert!(cells <= 64, "{cells} cells in a 64x64 atlas");
    assert_eq!(smoke, 64, "the atlas should be full of 8x8 tiles");
    assert_clean(gpu);
}

/// The frame file holds to doom_post.ron: the same frame but for its header, name and the
/// particles pass's extra reads and `lighting`.
fn particles_reference_frame_is_doom_post_with_the_reference_reads(_gpu: &Gpu) {
    let strip = |text: &str| -> Vec<String> {
        text.lines()
            .filter(|l| !l.starts_with("//"))
            .filter(|l| {
                !l.contains("name: \"doom_post\"") && !l.contains("name: \"particles_reference\"")
            })
            .map(|l| l.replace(r#", lighting: "per_pixel""#, ""))
            .collect()
    };
    let (reference, post) = (strip(PARTICLES_REFERENCE), strip(DOOM_POST));
    let extra: Vec<&String> = reference.iter().filter(|l| !post.contains(l)).collect();
    assert!(extra.is_empty(), "lines doom_post.ron lacks: {extra:?}");
    let added = reference.len() - post.len();
    assert_eq!(
        added, 5,
        "the reference frame adds {added} lines, not the 5 reads"
    );
}

/// Each bad reference param, or the per-pixel reference without its reads, is a setup error
/// naming its pass and what is wrong.
fn bad_reference_params_are_errors_at_their_pass(gpu: &Gpu) {
    let setup_error = |source: &str| -> String {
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
    };
    let reference = particle_frame(PARTICLES_REFERENCE, "per_pixel", 32);
    let cases = [
        (reference.replace(r#"lighting: "per_pixel""#, r#"lighting: "bicubic""#), "'particles'", "lighting must be"),
        (particle_frame(DOOM_POST, "atlas", 32).replace(
            "seconds_per_frame: 0.0),\n        ),\n        // The blur chain",
            "seconds_per_frame: 0.0, lighting: \"per_pixel\"),\n        ),\n        // The blur chain",
        ), "'particles'", "declare, after particle_atlas"),
        (particle_frame(PARTICLES_REFERENCE, "per_pixel", 4), "'particle_lighting'", "max_tile of 'particle_lighting' must be one of [8, 16, 32, 64], not 4"),
        (particle_frame(PARTICLES_REFERENCE, "per_pixel", 32).replace("size: Absolute(1024, 1024)", "size: Absolute(16, 16)"), "'particle_lighting'", "the particle atlas (16x16) is smaller than one tile of max_tile 32"),
        (probe_frame(r#"filter: "trilinear""#), "'probe_capture'", "filter must be"),
        (probe_frame(r#"filter: "ggx", ggx_samples: 0"#), "'probe_capture'", "ggx_samples must be 1..=16384"),
    ];
    for (source, pass, expected) in &cases {
        assert!(
            *source != reference,
            "the edit for {expected} did not apply"
        );
        let message = setup_error(source);
        assert!(
            message.contains(pass) && message.contains(expected),
            "expected {pass}: {expected}, got {message}"
        );
    }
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

gpu_tests!(
    per_pixel_particle_lighting_agrees_with_the_atlas_in_particle_footprints_and_nowhere_else,
    atlas_tile_sizes_follow_particle_screen_size_near_and_far,
    a_full_particle_atlas_lowers_tiles_then_drops_and_reports_it,
    finer_atlas_tiles_are_closer_to_the_per_pixel_reference,
    particles_reference_frame_is_doom_post_with_the_reference_reads,
    bad_reference_params_are_errors_at_their_pass,
    ggx_prefilter_keeps_a_uniform_cube_its_colour_at_every_roughness,
    ggx_prefilter_spreads_a_bright_face_more_at_higher_roughness,
    ggx_prefilter_converges_on_the_room_probes_and_box_mips_are_measured_against_it,
    probe_filter_costs_are_measured,
    probe_filter_runs_where_nothing_else_samples_the_cubes,
);
