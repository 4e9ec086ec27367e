//! GPU tests of the references (tests/frames/doom_lit.ron on tests/scenes/reference_room.ron,
//! small images): `ssao`'s `mode: "reference"` (rays against the scene's boxes) converges, agrees
//! with the same ray cast on the CPU (fg_passes::passes::clustered::raycast) and with the
//! analytic open floor (AO 1) and floor beside a tall wall (a circular segment of the projected
//! disk); the screen-space SSAO's error against it as its samples grow; `forward_opaque`'s
//! `shadows: "ray_traced"` is exactly dark where the CPU finds both lights hidden, exactly the
//! unshadowed L-buffer where it finds both in view, and matches PCF over most lit pixels;
//! `"ray_traced_all"` needs no shadow tile.
//! Without an adapter they fail, saying how to get one, unless FGC_SKIP_GPU=1.

#[macro_use]
mod common;

use common::{assert_clean, luminance};
use fg_graph::schedule::InstanceCopy;
use fg_passes::passes::clustered::raycast;
use fg_passes::passes::clustered::readback::{HdrImage, read_hdr};
use fg_passes::passes::clustered::shadow_atlas::take_stats;
use fg_passes::{Executor, Gpu};
use fg_scene::SceneBox;
use glam::{Vec2, Vec3};

const LIT: &str = include_str!("frames/doom_lit.ron");
const SCENE_FILE: &str = "tests/scenes/reference_room.ron";
/// The frame's resolution; SSAO runs at half of it.
const RESOLUTION: (u32, u32) = (320, 180);
/// The composite adds nothing: the L-buffer is the forward pass's.
const NO_COMPOSITE_EFFECTS: (&str, &str) = (
    "params: (fog: true)",
    "params: (fog: false, reflections: false)",
);

/// The scene has no decals: a small atlas (baking doom_lit.ron's takes seconds on lavapipe).
const DECAL_ATLAS: (&str, &str) = (
    "size: Absolute(512, 512), mips: 6, layers: 2",
    "size: Absolute(16, 16), mips: 1, layers: 2",
);

/// doom_lit.ron at [`RESOLUTION`] on the reference room, `ssao` given `ssao` params and the
/// opaque pass `opaque` more params, `imported` textures made readable.
fn frame(ssao: &str, opaque: &str, imported: &[&str]) -> String {
    let mut text = LIT
        .replace(
            "resolution: (320, 180)",
            &format!("resolution: ({}, {})", RESOLUTION.0, RESOLUTION.1),
        )
        .replace("scene/scenes/doom_room.ron", SCENE_FILE)
        .replace(NO_COMPOSITE_EFFECTS.0, NO_COMPOSITE_EFFECTS.1)
        .replace(DECAL_ATLAS.0, DECAL_ATLAS.1);
    let ssao_writes = r#"writes: [(resource: "ssao", usage: ColorAttachment)],"#;
    assert!(text.contains(ssao_writes));
    text = text.replace(
        ssao_writes,
        &format!("{ssao_writes}\n            params: ({ssao}),"),
    );
    let opaque_params = r#"mode: "clustered""#;
    assert!(text.contains(opaque_params));
    text = text.replace(opaque_params, &format!("{opaque_params}{opaque}"));
    common::imported(text, imported)
}

fn run(gpu: &Gpu, source: &str) -> Executor {
    common::run(gpu, "doom_lit.ron", source, 1)
}

/// The r8unorm `ssao` texture as 0..1 values, and its size.
fn read_ao(gpu: &Gpu, executor: &Executor) -> (u32, u32, Vec<f32>) {
    let id = executor.graph.resource_by_name("ssao").unwrap();
    let instance = executor
        .schedule
        .instances
        .iter()
        .position(|i| i.resource == id && i.copy == InstanceCopy::Single)
        .expect("ssao has a single instance");
    let texture =
        &executor.resources.textures[executor.resources.plan.texture_of[instance].unwrap()];
    let bytes = fg_passes::readback::read_rows(&gpu.device, &gpu.queue, texture, 1).unwrap();
    let values = bytes.iter().map(|&b| b as f32 / 255.0).collect();
    (texture.width(), texture.height(), values)
}

/// The AO image for `ssao` params.
fn ao(gpu: &Gpu, ssao: &str) -> (u32, u32, Vec<f32>) {
    read_ao(gpu, &run(gpu, &frame(ssao, "", &["ssao"])))
}

fn reference_params(rays: u32) -> String {
    format!(r#"mode: "reference", reference_rays: {rays}"#)
}

fn mean(v: &[f32]) -> f32 {
    v.iter().sum::<f32>() / v.len().max(1) as f32
}

fn mean_abs_difference(a: &[f32], b: &[f32]) -> f32 {
    mean(
        &a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .collect::<Vec<_>>(),
    )
}

/// With FGC_REFERENCE_IMAGES=<dir>, writes `values` there as a grey PNG, 4x enlarged (to look at).
fn save_grey(path: &str, width: u32, height: u32, values: &[f32]) {
    let Ok(dir) = std::env::var("FGC_REFERENCE_IMAGES") else {
        return;
    };
    const SCALE: u32 = 4;
    let pixels = (0..height * SCALE)
        .flat_map(|y| (0..width * SCALE).map(move |x| (y / SCALE) * width + x / SCALE))
        .flat_map(|i| {
            let g = (values[i as usize].clamp(0.0, 1.0) * 255.0).round() as u8;
            [g, g, g, 255]
        })
        .collect();
    fg_passes::RgbaImage {
        width: width * SCALE,
        height: height * SCALE,
        pixels,
    }
    .save_png(&std::path::Path::new(&dir).join(path))
    .unwrap();
}

/// The scene as the passes build it, its boxes (moving objects at time 0) and camera.
fn scene() -> (fg_scene::Scene, Vec<SceneBox>, fg_scene::Camera) {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/scenes/reference_room.ron"
    );
    let scene =
        fg_scene::build_scene(&fg_scene::load_scene_desc(std::path::Path::new(path)).unwrap())
            .unwrap();
    let camera = scene
        .camera_at(0.0, RESOLUTION.0 as f32 / RESOLUTION.1 as f32)
        .unwrap();
    let boxes = scene.boxes_at(0.0);
    (scene, boxes, camera)
}

/// The first box the camera ray through the full-resolution pixel centre `pixel` meets: the
/// point, the face's outward normal and the box's index.
fn camera_hit(
    camera: &fg_scene::Camera,
    boxes: &[SceneBox],
    pixel: Vec2,
) -> Option<(Vec3, Vec3, usize)> {
    let to_world = (camera.projection_matrix() * camera.view_matrix()).inverse();
    let ndc = Vec2::new(
        pixel.x / RESOLUTION.0 as f32 * 2.0 - 1.0,
        1.0 - pixel.y / RESOLUTION.1 as f32 * 2.0,
    );
    let from = to_world.project_point3(ndc.extend(0.0));
    let direction = to_world.project_point3(ndc.extend(1.0)) - from;
    let inverse = direction.recip();
    let mut best: Option<(f32, Vec3, usize)> = None;
    for (index, b) in boxes.iter().enumerate() {
        let t0 = (b.min - from) * inverse;
        let t1 = (b.max - from) * inverse;
        let near = t0.min(t1);
        let entry = near.max_element();
        let exit = t0.max(t1).min_element();
        if entry <= exit && entry > 0.0 && best.is_none_or(|(t, _, _)| entry < t) {
            let axis = if entry == near.x {
                0
            } else if entry == near.y {
                1
            } else {
                2
            };
            let mut normal = Vec3::ZERO;
            normal[axis] = -direction[axis].signum();
            best = Some((entry, normal, index));
        }
    }
    best.map(|(t, normal, index)| (from + direction * t, normal, index))
}

/// The analytic AO of a floor point `distance` metres from an infinite wall, rays of `radius`:
/// cosine-weighted directions are uniform on the projected unit disk, and a ray reaches the wall
/// within the radius when its component toward it exceeds a = distance / radius: the circular
/// segment beyond a, (acos a - a sqrt(1 - a^2)) / pi of the disk, is occluded.
fn beside_wall(distance: f32, radius: f32) -> f32 {
    let a = (distance / radius).clamp(0.0, 1.0);
    1.0 - (a.acos() - a * (1.0 - a * a).sqrt()) / std::f32::consts::PI
}

/// What the boxes near a floor point (apart from the floor under it) let one predict of its AO.
enum Analytic {
    /// No box but the floor within the radius: AO 1.
    Open,
    /// One box, a wall taller and wider than the radius, `distance` away: [`beside_wall`].
    Wall { distance: f32 },
}

fn analytic_case(boxes: &[SceneBox], point: Vec3, radius: f32) -> Option<Analytic> {
    let origin = point + Vec3::Y * raycast::RAY_ORIGIN_OFFSET;
    let near: Vec<&SceneBox> = boxes
        .iter()
        .filter(|b| b.max.y > point.y + 1e-3)
        .filter(|b| origin.clamp(b.min, b.max).distance(origin) <= radius + 0.05)
        .collect();
    match near.as_slice() {
        [] => Some(Analytic::Open),
        [wall] if wall.max.y > origin.y + radius + 0.05 && wall.min.y <= point.y + 1e-3 => {
            // Outside the wall on exactly one horizontal axis, and the wall spans the radius
            // both ways along the other.
            let outside =
                |axis: usize| point[axis] < wall.min[axis] || point[axis] > wall.max[axis];
            let spans = |axis: usize| {
                wall.min[axis] < point[axis] - radius - 0.05
                    && wall.max[axis] > point[axis] + radius + 0.05
            };
            let (across, along) = match (outside(0), outside(2)) {
                (true, false) => (0, 2),
                (false, true) => (2, 0),
                _ => return None,
            };
            spans(along).then(|| Analytic::Wall {
                distance: (point[across] - wall.min[across])
                    .abs()
                    .min((point[across] - wall.max[across]).abs()),
            })
        }
        _ => None,
    }
}

/// The CPU mirror alone (the device goes unused): the GPU test below checks the pass against it.
fn the_ray_cast_ao_matches_the_analytic_open_floor_and_wall_on_the_cpu(_gpu: &Gpu) {
    // The mirror lifts its origins as the shader does.
    let shader = include_str!("../shaders/box_raycast.wgsl");
    let offset = format!(
        "const RAY_ORIGIN_OFFSET: f32 = {};",
        raycast::RAY_ORIGIN_OFFSET
    );
    assert!(
        shader.contains(&offset),
        "box_raycast.wgsl has no `{offset}`"
    );
    // A floor slab and one wall 10 m tall and wide: the ray cast against the formula.
    let floor = SceneBox {
        min: Vec3::new(-20.0, -1.0, -20.0),
        max: Vec3::new(20.0, 0.0, 20.0),
        material: 0,
    };
    let wall = SceneBox {
        min: Vec3::new(-10.0, 0.0, -0.5),
        max: Vec3::new(10.0, 10.0, 0.0),
        material: 1,
    };
    let boxes = [floor, wall];
    for rays in [256, 1024] {
        let open = raycast::ambient_occlusion(&boxes, Vec3::new(0.0, 0.0, 5.0), Vec3::Y, 1.0, rays);
        assert_eq!(open, 1.0, "open floor, {rays} rays");
        for distance in [0.0, 0.1, 0.3, 0.6] {
            let point = Vec3::new(0.3, 0.0, distance);
            let cast = raycast::ambient_occlusion(&boxes, point, Vec3::Y, 1.0, rays);
            let expected = beside_wall(distance, 1.0);
            eprintln!(
                "{rays} rays, {distance} m from the wall: {cast:.4} (analytic {expected:.4})"
            );
            assert!(
                (cast - expected).abs() < 0.01,
                "{rays} rays {distance} m from the wall: {cast} against {expected}"
            );
        }
    }
}

/// The CPU's view of the AO image's pixel (x, y): the full-resolution pixel the pass reads its
/// depth from, (2x + 1, 2y + 1), its box hit.
fn ao_pixel_hit(
    camera: &fg_scene::Camera,
    boxes: &[SceneBox],
    x: u32,
    y: u32,
) -> Option<(Vec3, Vec3, usize)> {
    camera_hit(
        camera,
        boxes,
        Vec2::new(2.0 * x as f32 + 1.5, 2.0 * y as f32 + 1.5),
    )
}

fn the_ao_reference_converges_matches_the_cpu_ray_cast_and_the_analytic_cases(gpu: &Gpu) {
    let radius = 1.0;
    let (width, height, coarse) = ao(gpu, &reference_params(256));
    let (_, _, fine) = ao(gpu, &reference_params(512));
    save_grey("ao_reference_512.png", width, height, &fine);
    // Converged: doubling the rays moves the image's mean and each pixel little.
    let mean_change = (mean(&coarse) - mean(&fine)).abs();
    let pixel_change = mean_abs_difference(&coarse, &fine);
    eprintln!(
        "AO reference mean {:.4} (256 rays) / {:.4} (512): mean changes {mean_change:.5}, \
         pixels by {pixel_change:.5} on average",
        mean(&coarse),
        mean(&fine)
    );
    // Measured on lavapipe: 0.00016 and 0.0005 (r8unorm steps are 0.004).
    assert!(
        mean_change < 0.002,
        "mean AO moved {mean_change} from 256 to 512 rays"
    );
    assert!(
        pixel_change < 0.005,
        "pixels moved {pixel_change} from 256 to 512 rays"
    );

    // The same ray cast on the CPU, from the camera ray's box hit, at every 5th pixel; the
    // analytic cases at every floor pixel that is one.
    let (_, boxes, camera) = scene();
    let mut differences = Vec::new();
    let (mut open, mut walls) = (Vec::new(), Vec::new());
    for y in 0..height {
        for x in 0..width {
            let Some((point, normal, _)) = ao_pixel_hit(&camera, &boxes, x, y) else {
                continue;
            };
            let gpu_ao = fine[(y * width + x) as usize];
            if x % 5 == 0 && y % 5 == 0 {
                let cpu_ao = raycast::ambient_occlusion(&boxes, point, normal, radius, 512);
                differences.push((gpu_ao - cpu_ao).abs());
            }
            if normal.y > 0.5 {
                match analytic_case(&boxes, point, radius) {
                    Some(Analytic::Open) => open.push(gpu_ao),
                    Some(Analytic::Wall { distance }) => {
                        walls.push((gpu_ao, beside_wall(distance, radius), distance))
                    }
                    None => {}
                }
            }
        }
    }
    let close =
        differences.iter().filter(|d| **d <= 0.03).count() as f32 / differences.len() as f32;
    eprintln!(
        "GPU against CPU at {} pixels: mean |difference| {:.4}, {:.1}% within 0.03",
        differences.len(),
        mean(&differences),
        100.0 * close
    );
    // Measured: 0.0001 and 100% (a grazing ray may flip between the two positions).
    assert!(differences.len() > 500, "too few pixels hit a box");
    assert!(
        mean(&differences) < 0.003,
        "GPU and CPU ray casts differ by {}",
        mean(&differences)
    );
    assert!(
        close > 0.99,
        "only {close} of pixels within 0.03 of the CPU"
    );

    // Analytic: open floor is 1, floor beside a tall wall the circular segment.
    let wall_error = walls
        .iter()
        .map(|(g, e, _)| (g - e).abs())
        .collect::<Vec<_>>();
    eprintln!(
        "{} open-floor pixels: AO min {:.4}; {} pixels beside a wall ({:.2}..{:.2} m): |AO - analytic| mean {:.4}, max {:.4}",
        open.len(),
        open.iter().cloned().fold(1.0, f32::min),
        walls.len(),
        walls.iter().map(|w| w.2).fold(f32::INFINITY, f32::min),
        walls.iter().map(|w| w.2).fold(0.0, f32::max),
        mean(&wall_error),
        wall_error.iter().cloned().fold(0.0, f32::max)
    );
    assert!(
        open.len() >= 20 && walls.len() >= 5,
        "too few analytic pixels"
    );
    assert!(open.iter().all(|&v| v == 1.0), "open floor is not 1");
    // Measured: mean 0.0019 (512 rays and r8unorm against the exact segment).
    assert!(
        mean(&wall_error) < 0.01,
        "beside a wall: {}",
        mean(&wall_error)
    );
    assert_clean(gpu);
}

fn screen_space_ao_error_against_the_reference_falls_as_its_samples_grow(gpu: &Gpu) {
    let (width, height, reference) = ao(gpu, &reference_params(512));
    let error = |strength: f32, samples: u32| {
        let (_, _, screen) = ao(gpu, &format!("samples: {samples}, strength: {strength}"));
        if samples == 64 && strength == 1.5 {
            save_grey("ao_screen_64.png", width, height, &screen);
        }
        let error = mean_abs_difference(&screen, &reference);
        eprintln!("SSAO strength {strength}, {samples} samples: mean |AO - reference| {error:.4}");
        error
    };
    // Measured on lavapipe, strength 1.5 (the default): 0.0216, 0.0168, 0.0161 for 4, 16, 64
    // samples; strength 1: 0.0198, 0.0184, 0.0182. The rest is SSAO's bias (depth buffer only,
    // range check, strength), which more samples do not remove.
    let default = [4, 16, 64].map(|samples| error(1.5, samples));
    assert!(
        default[0] > default[1] && default[1] > default[2],
        "strength 1.5: errors {default:?} do not fall with 4, 16, 64 samples"
    );
    let plain = [4, 64].map(|samples| error(1.0, samples));
    assert!(
        plain[0] > plain[1],
        "strength 1: errors {plain:?} do not fall from 4 to 64 samples"
    );
    assert_clean(gpu);
}

/// The L-buffer with the opaque pass given `opaque` params (no probes, no ambient: a floor pixel
/// holds only the direct light).
fn lbuffer(gpu: &Gpu, opaque: &str) -> HdrImage {
    lbuffer_with_atlas(gpu, opaque, "")
}

/// [`lbuffer`] with the `shadow_atlas` pass given `atlas` params too.
fn lbuffer_with_atlas(gpu: &Gpu, opaque: &str, atlas: &str) -> HdrImage {
    let source = frame(
        "",
        &format!(", probes: false, ambient: (0.0, 0.0, 0.0){opaque}"),
        &["hdr"],
    )
    .replace("cached: true", &format!("cached: true{atlas}"));
    read_hdr(gpu, &run(gpu, &source), "hdr").unwrap()
}

fn ray_traced_shadows_are_exact_where_the_cpu_knows_and_match_pcf_over_most_lit_pixels(gpu: &Gpu) {
    let traced = lbuffer(gpu, r#", shadows: "ray_traced""#);
    let pcf = lbuffer(gpu, "");
    let open = lbuffer(gpu, r#", shadows: "none""#);
    let (scene, boxes, camera) = scene();
    let lights: Vec<Vec3> = scene
        .lights
        .iter()
        .map(|l| match l.shape {
            fg_scene::LightShape::Point(p) => p.center,
            fg_scene::LightShape::Projector(p) => p.apex,
        })
        .collect();
    assert_eq!(lights.len(), 2);
    eprintln!("{} boxes", boxes.len());
    let (mut hidden, mut seen, mut lit, mut agree) = (Vec::new(), Vec::new(), 0, 0);
    for y in 0..RESOLUTION.1 {
        for x in 0..RESOLUTION.0 {
            let pixel = (y * RESOLUTION.0 + x) as usize;
            let unshadowed = luminance(&open.texels[pixel]);
            if unshadowed > 1e-3 {
                lit += 1;
                let difference =
                    (luminance(&traced.texels[pixel]) - luminance(&pcf.texels[pixel])).abs();
                if difference <= 0.05 * unshadowed {
                    agree += 1;
                }
            }
            let Some((point, normal, index)) =
                camera_hit(&camera, &boxes, Vec2::new(x as f32 + 0.5, y as f32 + 0.5))
            else {
                continue;
            };
            // Walls glow in a strip and the moving boxes glow: only the dull materials.
            if !matches!(boxes[index].material, 0 | 2 | 3) || unshadowed <= 1e-3 {
                continue;
            }
            let visible: Vec<bool> = lights
                .iter()
                .map(|&l| raycast::light_visible(&boxes, point, normal, l))
                .collect();
            if visible.iter().all(|v| !v) {
                hidden.push(luminance(&traced.texels[pixel]));
            } else if visible.iter().all(|v| *v) {
                seen.push((traced.texels[pixel], open.texels[pixel]));
            }
        }
    }
    let size = (RESOLUTION.0, RESOLUTION.1);
    // The lights are dim: luminance x 16, tone mapped; and |ray traced - PCF| x 16.
    for (name, image) in [("shadows_traced.png", &traced), ("shadows_pcf.png", &pcf)] {
        let tone: Vec<f32> = image
            .texels
            .iter()
            .map(|t| 16.0 * luminance(t) / (1.0 + 16.0 * luminance(t)))
            .collect();
        save_grey(name, size.0, size.1, &tone);
    }
    let difference: Vec<f32> = (0..traced.texels.len())
        .map(|p| 16.0 * (luminance(&traced.texels[p]) - luminance(&pcf.texels[p])).abs())
        .collect();
    save_grey("shadows_difference.png", size.0, size.1, &difference);
    let dark = hidden.iter().filter(|&&l| l == 0.0).count();
    let same = seen.iter().filter(|(t, o)| t == o).count();
    let agreement = agree as f32 / lit as f32;
    eprintln!(
        "{} lit pixels hidden from both lights by the CPU: {dark} exactly 0; {} in view of both: \
         {same} equal to the unshadowed L-buffer; ray traced within 5% of PCF at {:.1}% of {lit} lit pixels",
        hidden.len(),
        seen.len(),
        100.0 * agreement
    );
    // Measured: 42 of 42, 7311 of 7311, 98.9% (PCF's soft edges and bias are the rest).
    assert!(
        hidden.len() >= 20 && seen.len() >= 1000,
        "too few pixels to compare"
    );
    assert_eq!(dark, hidden.len(), "hidden pixels keep light");
    assert_eq!(same, seen.len(), "pixels in view of both lights lose light");
    assert!(
        agreement > 0.95,
        "ray traced and PCF agree at only {agreement} of lit pixels"
    );

    // The PCF kernel's knob reaches the shader: its error against the reference (mean
    // |luminance difference| over lit pixels) for 1, 3 (the default) and 5 taps a side.
    let error = |image: &HdrImage| {
        let lit: Vec<f32> = (0..traced.texels.len())
            .filter(|&p| luminance(&open.texels[p]) > 1e-3)
            .map(|p| (luminance(&image.texels[p]) - luminance(&traced.texels[p])).abs())
            .collect();
        mean(&lit)
    };
    let one = lbuffer(gpu, ", pcf_taps: 1");
    let five = lbuffer(gpu, ", pcf_taps: 5");
    eprintln!(
        "PCF mean |luminance - ray traced| over lit pixels: {:.5} (1 tap), {:.5} (3 x 3), {:.5} (5 x 5)",
        error(&one),
        error(&pcf),
        error(&five)
    );
    // Every light ray traced does not need the atlas: with no light holding a tile it equals
    // the ray-traced lights that hold one (here both lights do).
    take_stats();
    let every = lbuffer_with_atlas(
        gpu,
        r#", shadows: "ray_traced_all""#,
        ", point_lights: Some(0), projectors: Some(0)",
    );
    assert!(
        every.texels == traced.texels,
        "ray_traced_all depends on the atlas"
    );
    assert!(
        one.texels != pcf.texels && five.texels != pcf.texels,
        "pcf_taps changes nothing"
    );
    assert_clean(gpu);
}

gpu_tests!(
    the_ray_cast_ao_matches_the_analytic_open_floor_and_wall_on_the_cpu,
    the_ao_reference_converges_matches_the_cpu_ray_cast_and_the_analytic_cases,
    screen_space_ao_error_against_the_reference_falls_as_its_samples_grow,
    ray_traced_shadows_are_exact_where_the_cpu_knows_and_match_pcf_over_most_lit_pixels,
);
