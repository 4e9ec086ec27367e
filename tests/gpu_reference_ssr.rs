//! GPU tests of `ssr`'s `mode: "reference"` (tests/frames/doom_lit.ron on
//! tests/scenes/reference_room.ron, 320 x 180, SSR at 160 x 90, the second frame: the first has
//! no history). The composite adds nothing (no fog, no reflections), so the history SSR reads is
//! the forward pass's L-buffer, the same every frame (one camera keyframe, nothing animates), and
//! the `hdr` read back after the frame is exactly the image SSR sampled.
//!
//! - the reference's hits on the floor are the CPU's ray cast of the same mirror ray
//!   (fg_passes::passes::clustered::raycast): the same hit or no hit, the confidence (which holds
//!   the hit's distance and screen position) and the colour fetched at the hit's pixel;
//! - the march's error against the reference as its `steps` grow;
//! - where the exact hit is off screen or hidden behind an occluder the reference reports no hit
//!   (the probes take over) and the march may report a wrong one: counted.
//!
//! Without an adapter they fail, saying how to get one, unless FGC_SKIP_GPU=1.

#[macro_use]
mod common;

use common::assert_clean;
use fg_graph::schedule::InstanceCopy;
use fg_passes::passes::clustered::raycast;
use fg_passes::passes::clustered::readback::{HdrImage, read_hdr};
use fg_passes::{Executor, Gpu};
use fg_scene::SceneBox;
use glam::{Mat4, Vec2, Vec3, Vec4};

const LIT: &str = include_str!("frames/doom_lit.ron");
const SCENE_FILE: &str = "tests/scenes/reference_room.ron";
/// The frame's resolution; SSR runs at half of it.
const RESOLUTION: (u32, u32) = (320, 180);
/// The ssr pass's defaults (ssr.rs).
const MAX_DISTANCE: f32 = 12.0;
const MIN_SMOOTHNESS: f32 = 0.3;
const TOLERANCE: f32 = 0.02;

/// doom_lit.ron at [`RESOLUTION`] on the reference room, `ssr` given `ssr` params, the composite
/// adding nothing, and ssr, hdr and specular readable.
fn frame(ssr: &str) -> String {
    let mut text = LIT
        .replace("scene/scenes/doom_room.ron", SCENE_FILE)
        .replace(
            "params: (fog: true)",
            "params: (fog: false, reflections: false)",
        );
    assert!(text.contains("resolution: (320, 180)"));
    let ssr_writes = r#"writes: [(resource: "ssr", usage: ColorAttachment)],"#;
    assert!(text.contains(ssr_writes));
    text = text.replace(
        ssr_writes,
        &format!("{ssr_writes}\n            params: ({ssr}),"),
    );
    common::imported(text, &["ssr", "hdr", "specular"])
}

fn reference() -> String {
    r#"mode: "reference""#.to_string()
}

/// What one frame gives the tests: the SSR target, the image it sampled, the smoothness SSR read.
struct Images {
    ssr: HdrImage,
    hdr: HdrImage,
    /// The specular G-buffer's alpha (full resolution).
    smoothness: Vec<f32>,
}

fn render(gpu: &Gpu, ssr: &str) -> Images {
    let executor = common::run(gpu, "doom_lit.ron", &frame(ssr), 2);
    Images {
        ssr: read_hdr(gpu, &executor, "ssr").unwrap(),
        hdr: read_hdr(gpu, &executor, "hdr").unwrap(),
        smoothness: read_rgba8(gpu, &executor, "specular")
            .chunks_exact(4)
            .map(|t| t[3] as f32 / 255.0)
            .collect(),
    }
}

fn read_rgba8(gpu: &Gpu, executor: &Executor, name: &str) -> Vec<u8> {
    let id = executor.graph.resource_by_name(name).unwrap();
    let instance = executor
        .schedule
        .instances
        .iter()
        .position(|i| i.resource == id && i.copy == InstanceCopy::Single)
        .unwrap_or_else(|| panic!("{name} has no single instance"));
    let texture =
        &executor.resources.textures[executor.resources.plan.texture_of[instance].unwrap()];
    fg_passes::readback::read_rows(&gpu.device, &gpu.queue, texture, 4).unwrap()
}

/// The CPU's view of the room: its boxes (moving objects at time 0) and camera.
struct Cpu {
    boxes: Vec<SceneBox>,
    eye: Vec3,
    view_proj: Mat4,
}

fn cpu() -> Cpu {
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
    // `render` shows the second frame: the moving boxes where scene frame 1 has them (the
    // scene's default 1/30 s a frame; the camera is held).
    Cpu {
        boxes: scene.boxes_at(1.0 / 30.0),
        eye: camera.position(),
        view_proj: camera.projection_matrix() * camera.view_matrix(),
    }
}

/// What the CPU finds for the mirror ray of one SSR pixel.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Cast {
    /// No box under the pixel, or the ray turns back to the camera (`away` <= 0): SSR skips it.
    Skipped,
    /// No box within max_distance.
    Nothing,
    /// The nearest hit projects outside the viewport (or behind the camera).
    OffScreen,
    /// On screen, but the depth buffer sees another surface there.
    Occluded,
    /// Seen: the fade of rays toward the camera, the distance and the hit's uv.
    Visible { away: f32, t: f32, uv: Vec2 },
}

impl Cpu {
    /// The first box the camera ray through the full-resolution pixel position `pixel` meets:
    /// the point, the face's outward normal and the box's index.
    fn camera_hit(&self, pixel: Vec2) -> Option<(Vec3, Vec3, usize)> {
        let to_world = self.view_proj.inverse();
        let ndc = Vec2::new(
            pixel.x / RESOLUTION.0 as f32 * 2.0 - 1.0,
            1.0 - pixel.y / RESOLUTION.1 as f32 * 2.0,
        );
        let from = to_world.project_point3(ndc.extend(0.0));
        let direction = to_world.project_point3(ndc.extend(1.0)) - from;
        let (t, index) = raycast::nearest_hit(&self.boxes, from, direction, f32::INFINITY)?;
        let point = from + direction * t;
        Some((
            point,
            raycast::box_face_normal(&self.boxes[index], point),
            index,
        ))
    }

    /// The SSR pixel (x, y) reads the full-resolution texel (2x + 1, 2y + 1): its surface.
    fn ssr_pixel_hit(&self, x: u32, y: u32) -> Option<(Vec3, Vec3, usize)> {
        self.camera_hit(Vec2::new(2.0 * x as f32 + 1.5, 2.0 * y as f32 + 1.5))
    }

    /// shaders/ssr.wgsl's reference for the SSR pixel (x, y), from the exact surface.
    fn cast(&self, x: u32, y: u32) -> Cast {
        let Some((point, normal, _)) = self.ssr_pixel_hit(x, y) else {
            return Cast::Skipped;
        };
        let incoming = (point - self.eye).normalize();
        let direction = incoming - 2.0 * incoming.dot(normal) * normal;
        let away = (direction.dot(-incoming) * -2.0 + 1.5).clamp(0.0, 1.0);
        if away <= 0.0 {
            return Cast::Skipped;
        }
        let start = point + normal * 0.02;
        let Some((t, index)) = raycast::nearest_hit(&self.boxes, start, direction, MAX_DISTANCE)
        else {
            return Cast::Nothing;
        };
        let hit = start + direction * t;
        let clip = self.view_proj * hit.extend(1.0);
        let uv = Vec2::new(clip.x / clip.w * 0.5 + 0.5, 0.5 - clip.y / clip.w * 0.5);
        if clip.w <= 0.0 || uv.min_element() < 0.0 || uv.max_element() > 1.0 {
            return Cast::OffScreen;
        }
        let size = Vec2::new(RESOLUTION.0 as f32, RESOLUTION.1 as f32);
        let texel = (uv * size).clamp(Vec2::ZERO, size - 1.0).floor();
        let face = raycast::box_face_normal(&self.boxes[index], hit);
        match self.camera_hit(texel + 0.5) {
            Some((seen, _, _)) if (seen - hit).dot(face).abs() <= TOLERANCE => {
                Cast::Visible { away, t, uv }
            }
            _ => Cast::Occluded,
        }
    }
}

/// ssr.wgsl's confidence of a hit at distance `t` and `uv` on a surface of `smoothness`.
fn confidence(away: f32, t: f32, uv: Vec2, smoothness: f32) -> f32 {
    let edge = ((uv.x.min(1.0 - uv.x)).min(uv.y.min(1.0 - uv.y)) * 10.0).clamp(0.0, 1.0);
    let smooth_fade =
        ((smoothness - MIN_SMOOTHNESS) / (1.0 - MIN_SMOOTHNESS) * 2.0).clamp(0.0, 1.0);
    edge * (1.0 - t / MAX_DISTANCE) * smooth_fade * away
}

/// The image at `uv` as a linear, clamp-to-edge sampler reads it.
fn bilinear(image: &HdrImage, uv: Vec2) -> Vec4 {
    let p = uv * Vec2::new(image.width as f32, image.height as f32) - 0.5;
    let base = p.floor();
    let f = p - base;
    let texel = |dx: f32, dy: f32| {
        let x = (base.x + dx).clamp(0.0, image.width as f32 - 1.0) as u32;
        let y = (base.y + dy).clamp(0.0, image.height as f32 - 1.0) as u32;
        Vec4::from(image.texels[(y * image.width + x) as usize])
    };
    let top = texel(0.0, 0.0).lerp(texel(1.0, 0.0), f.x);
    let bottom = texel(0.0, 1.0).lerp(texel(1.0, 1.0), f.x);
    top.lerp(bottom, f.y)
}

fn ssr_at(images: &Images, x: u32, y: u32) -> Vec4 {
    Vec4::from(images.ssr.texels[(y * images.ssr.width + x) as usize])
}

/// The smoothness at the full-resolution texel the SSR pixel (x, y) reads.
fn smoothness_at(images: &Images, x: u32, y: u32) -> f32 {
    images.smoothness[((2 * y + 1) * RESOLUTION.0 + 2 * x + 1) as usize]
}

fn mean(v: &[f32]) -> f32 {
    v.iter().sum::<f32>() / v.len().max(1) as f32
}

/// With FGC_REFERENCE_IMAGES=<dir>, writes the SSR target's rgb times its confidence there
/// (Reinhard tone mapped, 4x enlarged) to look at.
fn save_ssr(path: &str, image: &HdrImage) {
    let Ok(dir) = std::env::var("FGC_REFERENCE_IMAGES") else {
        return;
    };
    const SCALE: u32 = 4;
    let (width, height) = (image.width, image.height);
    let pixels = (0..height * SCALE)
        .flat_map(|y| (0..width * SCALE).map(move |x| (y / SCALE) * width + x / SCALE))
        .flat_map(|i| {
            let t = image.texels[i as usize];
            let tone = |c: f32| ((c * t[3] / (1.0 + c * t[3])).powf(1.0 / 2.2) * 255.0) as u8;
            [tone(t[0]), tone(t[1]), tone(t[2]), 255]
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

/// At every floor pixel (a flat plane): hit or no hit as the CPU finds them, and at the hits the
/// confidence (distance fade and screen edge: the hit's distance and position) and the colour
/// (the CPU's bilinear fetch of the hit's uv). Measured on lavapipe: 6427 of 6427 agree; at 2395
/// hits the confidence differs by 0.00009 on average (99th percentile 0.00044), and every colour
/// is within 0.01 + 5%.
fn the_ssr_reference_on_the_floor_is_the_cpu_ray_cast_of_the_mirror_ray(gpu: &Gpu) {
    let images = render(gpu, &reference());
    let cpu = cpu();
    let (width, height) = (images.ssr.width, images.ssr.height);
    assert_eq!((width, height), (RESOLUTION.0 / 2, RESOLUTION.1 / 2));
    let (mut floor, mut agree, mut hits) = (0, 0, 0);
    let (mut confidence_error, mut colour_close) = (Vec::new(), 0);
    for y in 0..height {
        for x in 0..width {
            // The floor: a flat plane, each pixel its own mirror ray.
            let Some((_, normal, index)) = cpu.ssr_pixel_hit(x, y) else {
                continue;
            };
            if cpu.boxes[index].material != 0 || normal.y < 0.5 {
                continue;
            }
            floor += 1;
            let gpu_ssr = ssr_at(&images, x, y);
            let smoothness = smoothness_at(&images, x, y);
            let expected = match cpu.cast(x, y) {
                Cast::Visible { away, t, uv } => Some((confidence(away, t, uv, smoothness), uv)),
                _ => None,
            };
            let expected = expected.filter(|(a, _)| *a > 0.0 && smoothness >= MIN_SMOOTHNESS);
            if expected.is_some() != (gpu_ssr.w > 0.0) {
                continue;
            }
            agree += 1;
            let Some((alpha, uv)) = expected else {
                continue;
            };
            hits += 1;
            confidence_error.push((gpu_ssr.w - alpha).abs());
            let colour = bilinear(&images.hdr, uv).truncate();
            let fetched = gpu_ssr.truncate();
            if (fetched - colour).abs().max_element() <= 0.01 + 0.05 * colour.max_element() {
                colour_close += 1;
            }
        }
    }
    let agreement = agree as f32 / floor as f32;
    let close = colour_close as f32 / hits as f32;
    let sorted = {
        let mut v = confidence_error.clone();
        v.sort_by(f32::total_cmp);
        v
    };
    eprintln!(
        "{floor} floor pixels: GPU and CPU agree on hit or no hit at {agree} ({:.2}%); {hits} hits: \
         |confidence - CPU's| mean {:.5}, 99th percentile {:.5}; colour within 0.01 + 5% at {colour_close} ({:.2}%)",
        100.0 * agreement,
        mean(&confidence_error),
        sorted.get(sorted.len() * 99 / 100).copied().unwrap_or(0.0),
        100.0 * close
    );
    assert!(floor > 3000 && hits > 1000, "too few floor pixels hit");
    assert!(
        agreement > 0.99,
        "GPU and CPU agree on hit or no hit at only {agreement} of floor pixels"
    );
    assert!(
        mean(&confidence_error) < 0.002,
        "confidence differs from the CPU's by {}",
        mean(&confidence_error)
    );
    assert!(
        close > 0.97,
        "colour close to the CPU's fetch at only {close} of hits"
    );
    assert_clean(gpu);
}

/// Mean |ssr - reference| (the mean of the 4 channels) over the pixels SSR reflects (smoothness
/// at least min_smoothness): all of them, those where the reference hits, those where it does
/// not; and the fraction of pixels where one of the two hits and the other does not.
#[derive(Debug)]
struct Error {
    all: f32,
    reference_hits: f32,
    reference_misses: f32,
    disagree: f32,
}

fn error_against(images: &Images, reference: &Images) -> Error {
    error_against_where(images, reference, |_| true)
}

fn error_against_where(images: &Images, reference: &Images, keep: impl Fn(usize) -> bool) -> Error {
    let (mut all, mut hits, mut misses, mut disagree) = (Vec::new(), Vec::new(), Vec::new(), 0);
    for y in 0..images.ssr.height {
        for x in 0..images.ssr.width {
            if smoothness_at(reference, x, y) < MIN_SMOOTHNESS
                || !keep((y * images.ssr.width + x) as usize)
            {
                continue;
            }
            let (a, r) = (ssr_at(images, x, y), ssr_at(reference, x, y));
            let d = (a - r).abs();
            let d = (d.x + d.y + d.z + d.w) / 4.0;
            all.push(d);
            if r.w > 0.0 {
                hits.push(d);
            } else {
                misses.push(d);
            }
            disagree += u32::from((a.w > 0.0) != (r.w > 0.0));
        }
    }
    Error {
        all: mean(&all),
        reference_hits: mean(&hits),
        reference_misses: mean(&misses),
        disagree: disagree as f32 / all.len() as f32,
    }
}

/// The pixels whose hit lies within 0.12 m of the ray's start (by its confidence: at least 0.99
/// of a hit at distance 0 beside the pixel itself) and fetched the pixel's own colour: the march
/// stopping on its own surface (the reference does only in corners, on another face).
fn hits_on_own_surface(images: &Images, cpu: &Cpu) -> Vec<bool> {
    let size = Vec2::new(RESOLUTION.0 as f32, RESOLUTION.1 as f32);
    let mut mask = vec![false; images.ssr.texels.len()];
    for y in 0..images.ssr.height {
        for x in 0..images.ssr.width {
            let ssr = ssr_at(images, x, y);
            let Some((point, normal, _)) = cpu.ssr_pixel_hit(x, y) else {
                continue;
            };
            if ssr.w <= 0.0 {
                continue;
            }
            let incoming = (point - cpu.eye).normalize();
            let direction = incoming - 2.0 * incoming.dot(normal) * normal;
            let away = (direction.dot(-incoming) * -2.0 + 1.5).clamp(0.0, 1.0);
            let uv = (Vec2::new(2.0 * x as f32 + 1.0, 2.0 * y as f32 + 1.0) + 0.5) / size;
            let at_zero = confidence(away, 0.0, uv, smoothness_at(images, x, y));
            let own = bilinear(&images.hdr, uv).truncate();
            let same =
                (ssr.truncate() - own).abs().max_element() <= 0.01 + 0.05 * own.max_element();
            mask[(y * images.ssr.width + x) as usize] = ssr.w >= 0.99 * at_zero && same;
        }
    }
    mask
}

fn count(mask: &[bool]) -> usize {
    mask.iter().filter(|m| **m).count()
}

/// The march's error against the reference falls as its steps grow. Measured on lavapipe (mean
/// |ssr - reference| over the reflecting pixels): 0.0169, 0.0088, 0.0038, 0.0036 for 8, 16, 32,
/// 64 steps. Before the march ignored hits within a texel and a half of its start it was
/// 0.0177, 0.0181, 0.0380, 0.0504: finer first steps, 2 cm off a grazing floor, fell behind the
/// depth buffer's texel-constant depth at once and stopped on their own surface (6209 of 14400
/// pixels at 32 steps; now about 200, at the room's corners, where the reference too hits within
/// 0.12 m).
fn the_march_error_against_the_reference_falls_with_steps(gpu: &Gpu) {
    let reference = render(gpu, &reference());
    let cpu = cpu();
    eprintln!(
        "the reference: {} hits within 0.12 m on the pixel's own colour (corners)",
        count(&hits_on_own_surface(&reference, &cpu))
    );
    let mut errors = Vec::new();
    for steps in [8, 16, 32, 64] {
        let march = render(gpu, &format!("steps: {steps}"));
        if steps == 32 {
            save_ssr("ssr_screen_32.png", &march.ssr);
        }
        let error = error_against(&march, &reference);
        let own = hits_on_own_surface(&march, &cpu);
        eprintln!(
            "SSR steps {steps}: mean |ssr - reference| {:.5} over the reflecting pixels ({:.5} where \
             the reference hits, {:.5} where it does not; hit or miss differs at {:.2}%); {} pixels \
             hit within 0.12 m on their own colour",
            error.all,
            error.reference_hits,
            error.reference_misses,
            100.0 * error.disagree,
            count(&own),
        );
        errors.push(error.all);
    }
    assert!(
        errors[0] > errors[1] && errors[1] > errors[2] && errors[3] <= errors[2] * 1.05,
        "the march's error {errors:?} does not fall with 8, 16, 32, 64 steps"
    );
    assert!(
        errors[2] < 0.006,
        "32 steps: error {} (measured 0.0038)",
        errors[2]
    );
    assert_clean(gpu);
}

/// Where the CPU's exact hit is off screen or hidden behind an occluder, the reference reports no
/// hit (the composite's probes take over), as where nothing lies within max_distance; where the
/// CPU sees the hit, it reports one. The march's hits in each case are counted (measured at 32
/// steps, all wrong: 33 of 580 occluded pixels; 0 of 1330 off screen; 23 of 6311 with nothing
/// within reach; before the march skipped its first texel and a half: 529, 12 and 2573).
fn where_the_exact_hit_is_off_screen_or_hidden_the_reference_reports_none(gpu: &Gpu) {
    let reference = render(gpu, &reference());
    let march = render(gpu, "");
    save_ssr("ssr_reference.png", &reference.ssr);
    let cpu = cpu();
    let own = hits_on_own_surface(&march, &cpu);
    let (width, height) = (reference.ssr.width, reference.ssr.height);
    // Per CPU case: pixels, reference hits, march hits, march hits on its own surface.
    let mut counts = std::collections::BTreeMap::<&str, [u32; 4]>::new();
    for y in 0..height {
        for x in 0..width {
            if smoothness_at(&reference, x, y) < MIN_SMOOTHNESS {
                continue;
            }
            let case = match cpu.cast(x, y) {
                Cast::Skipped => continue,
                Cast::Nothing => "nothing within max_distance",
                Cast::OffScreen => "off screen",
                Cast::Occluded => "occluded",
                Cast::Visible { .. } => "visible",
            };
            let entry = counts.entry(case).or_default();
            entry[0] += 1;
            entry[1] += u32::from(ssr_at(&reference, x, y).w > 0.0);
            entry[2] += u32::from(ssr_at(&march, x, y).w > 0.0);
            entry[3] += u32::from(own[(y * width + x) as usize]);
        }
    }
    for (case, [pixels, reference_hits, march_hits, own]) in &counts {
        eprintln!(
            "{case}: {pixels} pixels; the reference hits at {reference_hits}, the march (32 steps) \
             at {march_hits} ({own} on its own surface)"
        );
    }
    let case = |name: &str| counts.get(name).copied().unwrap_or_default();
    let (off, hidden, nothing, visible) = (
        case("off screen"),
        case("occluded"),
        case("nothing within max_distance"),
        case("visible"),
    );
    assert!(
        off[0] >= 100 && hidden[0] >= 100 && visible[0] >= 1000,
        "too few pixels of each case: {counts:?}"
    );
    // Measured: 0 of 1336, 1 of 572, 0 of 6306 (a G-buffer normal a hair off the face's).
    let wrong = off[1] + hidden[1] + nothing[1];
    let misses = off[0] + hidden[0] + nothing[0];
    assert!(
        wrong as f32 <= 0.002 * misses as f32,
        "the reference hits at {wrong} of {misses} pixels whose exact hit the frame does not see"
    );
    // Measured: 5205 of 5207.
    assert!(
        visible[1] as f32 >= 0.99 * visible[0] as f32,
        "the reference hits at only {} of {} pixels whose hit is seen",
        visible[1],
        visible[0]
    );
    assert_clean(gpu);
}

/// The setup error of the frame with `ssr` params (None: it sets up).
fn setup_error(gpu: &Gpu, ssr: &str) -> Option<String> {
    let compiled = fg_graph::compile_source("doom_lit.ron", &frame(ssr), &Default::default())
        .unwrap_or_else(|e| panic!("{:?}", e.reports()));
    Executor::new(
        gpu,
        &compiled.graph,
        &compiled.schedule,
        &fg_passes::Registry::builtin(),
        &Default::default(),
    )
    .err()
    .map(|e| e.to_string())
}

fn the_reference_params_are_refused_when_wrong(gpu: &Gpu) {
    for (params, expected) in [
        (r#"mode: "exact""#, "mode 'exact': expected"),
        ("reference_tolerance: 0.0", "reference_tolerance must be"),
    ] {
        let error = setup_error(gpu, params).unwrap_or_else(|| panic!("{params} was accepted"));
        assert!(error.contains(expected), "{params}: {error}");
    }
    assert_eq!(setup_error(gpu, &reference()), None);
}

gpu_tests!(
    the_reference_params_are_refused_when_wrong,
    the_ssr_reference_on_the_floor_is_the_cpu_ray_cast_of_the_mirror_ray,
    the_march_error_against_the_reference_falls_with_steps,
    where_the_exact_hit_is_off_screen_or_hidden_the_reference_reports_none,
);
