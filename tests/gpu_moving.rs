//! GPU tests of the moving world on tests/frames/doom_lit.ron and doom_post.ron (small images):
//! prez's velocity at a moving object's pixels is the object's screen-space motion as the CPU
//! computes it (camera and object motion together); the cached shadow atlas, compositing the
//! moving objects onto cached static tiles where they are, equals re-rendering every tile every
//! frame; behind a moving box
//! TAA's output stays inside its input's neighbourhood and its ghost fades under a bound within
//! 16 frames. Without an adapter they
//! fail, saying how to get one, unless FGC_SKIP_GPU=1.

#[macro_use]
mod common;

use common::{assert_clean, luminance};
use fg_graph::schedule::InstanceCopy;
use fg_passes::passes::clustered::gpu::view_proj;
use fg_passes::passes::clustered::raycast::nearest_hit;
use fg_passes::passes::clustered::readback::{HdrImage, f16_to_f32, read_hdr};
use fg_passes::passes::clustered::shadow_atlas::{
    ShadowFrameStats, take_stats, tile_bounds, tiles_of,
};
use fg_passes::{Executor, Gpu};
use fg_scene::Scene;
use glam::{Mat4, Vec2, Vec3};

const LIT: &str = include_str!("frames/doom_lit.ron");
const SCENE: &str = r#"inputs: (scene: "scene/scenes/doom_room.ron""#;
const RESOLUTION: (u32, u32) = (160, 90);

/// doom_lit.ron at [`RESOLUTION`], its scene advancing `seconds_per_frame` a frame, the
/// textures in `imported` made Imported, then each `(from, to)` (each must occur).
fn lit_frame(seconds_per_frame: f32, imported: &[&str], edits: &[(&str, &str)]) -> String {
    let mut text = LIT
        .replace(
            "resolution: (320, 180)",
            &format!("resolution: ({}, {})", RESOLUTION.0, RESOLUTION.1),
        )
        .replace(
            SCENE,
            &format!(
                r#"inputs: (scene: "scene/scenes/doom_room.ron", seconds_per_frame: {seconds_per_frame}"#
            ),
        );
    for (from, to) in edits {
        assert!(text.contains(from), "doom_lit.ron has no `{from}`");
        text = text.replace(from, to);
    }
    common::imported(text, imported)
}

/// The held-camera scene of the TAA test.
const MOVING_ROOM: &str = "tests/scenes/moving_room.ron";

/// The scene file `file` (relative to the workspace), built.
fn scene_of(file: &str) -> Scene {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(file);
    fg_scene::build_scene(&fg_scene::load_scene_desc(&path).unwrap()).unwrap()
}

fn scene() -> Scene {
    scene_of("scene/scenes/doom_room.ron")
}

fn camera_view_proj(scene: &Scene, time: f32) -> Mat4 {
    let aspect = RESOLUTION.0 as f32 / RESOLUTION.1 as f32;
    view_proj(&scene.camera_at(time, aspect).unwrap())
}

/// Pixel centre (x, y) as NDC.
fn ndc(x: u32, y: u32) -> Vec2 {
    Vec2::new(
        (x as f32 + 0.5) / RESOLUTION.0 as f32 * 2.0 - 1.0,
        1.0 - (y as f32 + 0.5) / RESOLUTION.1 as f32 * 2.0,
    )
}

/// For every pixel, the box index (static first, then moving objects) the camera ray through
/// its centre hits first at `time`, and the world point hit.
fn hits(scene: &Scene, time: f32) -> Vec<Option<(usize, Vec3)>> {
    let boxes = scene.boxes_at(time);
    let to_world = camera_view_proj(scene, time).inverse();
    let mut out = Vec::new();
    for y in 0..RESOLUTION.1 {
        for x in 0..RESOLUTION.0 {
            let p = ndc(x, y);
            let near = to_world.project_point3(p.extend(0.0));
            let far = to_world.project_point3(p.extend(1.0));
            let direction = far - near;
            out.push(
                nearest_hit(&boxes, near, direction, 1.0)
                    .map(|(t, index)| (index, near + direction * t)),
            );
        }
    }
    out
}

/// The pixels whose 3x3 neighbourhood hits box `index` (clear of its silhouette, where the
/// rasteriser and the ray through the centre may disagree).
fn interior(hits: &[Option<(usize, Vec3)>], index: usize) -> Vec<(u32, u32, Vec3)> {
    let (w, h) = (RESOLUTION.0 as i64, RESOLUTION.1 as i64);
    let at = |x: i64, y: i64| hits[(y * w + x) as usize];
    let mut pixels = Vec::new();
    for y in 1..h - 1 {
        for x in 1..w - 1 {
            let all = (-1..=1)
                .all(|dy| (-1..=1).all(|dx| at(x + dx, y + dy).map(|h| h.0) == Some(index)));
            if all && let Some((_, point)) = at(x, y) {
                pixels.push((x as u32, y as u32, point));
            }
        }
    }
    pixels
}

/// The rg16float texture `name` as (u, v) velocities, rows packed.
fn read_velocity(gpu: &Gpu, executor: &Executor, name: &str) -> Vec<Vec2> {
    let id = executor.graph.resource_by_name(name).unwrap();
    let instance = executor
        .schedule
        .instances
        .iter()
        .position(|i| i.resource == id && i.copy == InstanceCopy::Single)
        .unwrap_or_else(|| panic!("'{name}' has no single instance"));
    let texture =
        &executor.resources.textures[executor.resources.plan.texture_of[instance].unwrap()];
    assert_eq!(format!("{:?}", texture.format()), "Rg16Float");
    let bytes = fg_passes::readback::read_rows(&gpu.device, &gpu.queue, texture, 4).unwrap();
    bytes
        .chunks_exact(4)
        .map(|t| {
            Vec2::new(
                f16_to_f32(u16::from_le_bytes([t[0], t[1]])),
                f16_to_f32(u16::from_le_bytes([t[2], t[3]])),
            )
        })
        .collect()
}

/// Seconds per frame for the velocity and TAA tests: fast enough that the objects move pixels
/// a frame.
const SECONDS_PER_FRAME: f32 = 0.1;

/// The frame (scene frame = executor frame, the clock running from 0) at which a moving object
/// covers the most interior pixels, within the first `frames`: (frame, object's box index,
/// its interior pixels).
fn best_view_of_a_moving_object(scene: &Scene, frames: u32) -> (u32, usize, Vec<(u32, u32, Vec3)>) {
    let mut best = (0, 0, Vec::new());
    for frame in 1..frames {
        let time = frame as f32 * SECONDS_PER_FRAME;
        let hits = hits(scene, time);
        for object in 0..scene.moving_objects.len() {
            let index = scene.boxes.len() + object;
            let pixels = interior(&hits, index);
            if pixels.len() > best.2.len() {
                best = (frame, index, pixels);
            }
        }
    }
    best
}

/// Velocity is current minus previous position in uv (prez: (ndc_now - ndc_before) * (0.5,
/// -0.5)). At an interior pixel of a moving object the CPU takes the ray's hit point p at the
/// frame's time, moves it back by the object's motion over the frame, and projects both with
/// the frame's and the previous frame's camera.
fn velocity_at_a_moving_objects_pixels_is_its_screen_motion(gpu: &Gpu) {
    let scene = scene();
    let (frame, index, pixels) = best_view_of_a_moving_object(&scene, 24);
    let object = &scene.moving_objects[index - scene.boxes.len()];
    assert!(
        pixels.len() >= 20,
        "no moving object covers 20 interior pixels in the first 24 frames ({} at best)",
        pixels.len()
    );
    let (now, before) = (
        frame as f32 * SECONDS_PER_FRAME,
        (frame - 1) as f32 * SECONDS_PER_FRAME,
    );
    let motion = object.center_at(now) - object.center_at(before);
    let (current, previous) = (
        camera_view_proj(&scene, now),
        camera_view_proj(&scene, before),
    );
    let uv = |m: Mat4, p: Vec3| {
        let c = m.project_point3(p);
        Vec2::new(c.x * 0.5, -c.y * 0.5)
    };

    let source = lit_frame(SECONDS_PER_FRAME, &["velocity"], &[]);
    let executor = common::run(gpu, "doom_lit.ron", &source, frame + 1);
    let velocity = read_velocity(gpu, &executor, "velocity");
    let (mut worst, mut worst_relative, mut mean_motion, mut object_share) =
        (0.0f32, 0.0f32, 0.0, 0.0);
    for &(x, y, p) in &pixels {
        let expected = uv(current, p) - uv(previous, p - motion);
        let camera_only = uv(current, p) - uv(previous, p);
        let got = velocity[(y * RESOLUTION.0 + x) as usize];
        let error = (got - expected).length();
        worst = worst.max(error);
        worst_relative = worst_relative.max(error / expected.length().max(1e-6));
        mean_motion += expected.length() / pixels.len() as f32;
        object_share += (expected - camera_only).length() / pixels.len() as f32;
    }
    eprintln!(
        "frame {frame}: moving object {} over {} interior pixels; mean screen motion {mean_motion:.5} uv \
         ({:.2} px), of it the object's own {object_share:.5} uv; worst |velocity - CPU| {worst:.2e} uv \
         ({:.4} px), worst relative {worst_relative:.2e}",
        index - scene.boxes.len(),
        pixels.len(),
        mean_motion * RESOLUTION.0 as f32,
        worst * RESOLUTION.0 as f32,
    );
    // The object's own motion must be what the test sees, not the camera's alone.
    assert!(
        object_share > 0.5 / RESOLUTION.0 as f32,
        "the object moves only {object_share} uv a frame: the test shows nothing"
    );
    // rg16float keeps 11 bits: 1e-3 relative, plus the ray's hit against the rasterised point.
    assert!(
        worst < 2e-3 * mean_motion.max(object_share) + 1e-4,
        "velocity is off by {worst} uv (mean motion {mean_motion})"
    );
    assert_clean(gpu);
}

/// With objects moving every frame, the cache renders the static tiles of new lights, composites
/// (static tile copied in, moving objects drawn on top) those and the tiles whose frustum bounds
/// a moving object is in (now or at the tile's last render), and the L-buffer equals an atlas
/// re-rendered every frame, bit for bit (the camera walks its path too, so
/// lights also enter the atlas).
fn the_cached_atlas_with_objects_moving_equals_rerendering_every_tile(gpu: &Gpu) {
    let scene = scene();
    let frames = 6u32;
    let edits = [(
        "params: (fog: true)",
        "params: (fog: false, reflections: false)",
    )];
    let lbuffer = |cached: bool| {
        let mut source = lit_frame(SECONDS_PER_FRAME, &["hdr"], &edits);
        if !cached {
            source = source.replace("cached: true", "cached: false");
        }
        let executor = common::run(gpu, "doom_lit.ron", &source, frames);
        read_hdr(gpu, &executor, "hdr").unwrap()
    };
    take_stats();
    let cached = lbuffer(true);
    let cached_stats = take_stats();
    let rerendered = lbuffer(false);
    let rerendered_stats = take_stats();
    let all_tiles = rerendered_stats[0].rendered_tiles;
    assert!(
        rerendered_stats
            .iter()
            .all(|s| s.rendered_tiles == all_tiles && s.static_tiles == 0)
    );
    assert_eq!(cached_stats[0].static_tiles, all_tiles);
    let mut moved_total = 0;
    for pair in cached_stats.windows(2) {
        let (before, now) = (&pair[0], &pair[1]);
        let (t_before, t_now) = (
            before.frame as f32 * SECONDS_PER_FRAME,
            now.frame as f32 * SECONDS_PER_FRAME,
        );
        let new: usize = now
            .casters
            .iter()
            .filter(|l| !before.casters.contains(l))
            .map(|&l| tiles_of(&scene.lights[l].shape))
            .sum();
        // A tile of a light held both frames was clean last frame (no object that moved since
        // its last render was in it) or rendered last frame: it is stale exactly when an object
        // (they all move every frame here) is in its frustum's bounds now or was last frame.
        let in_tile = |shape, face, time: f32| {
            let (min, max): (Vec3, Vec3) = tile_bounds(shape, face);
            scene.moving_objects.iter().any(|object| {
                let b = object.box_at(time);
                (0..3).all(|k| b.min[k] <= max[k] && b.max[k] >= min[k])
            })
        };
        let reached: usize = now
            .casters
            .iter()
            .filter(|l| before.casters.contains(l))
            .map(|&l| {
                let shape = &scene.lights[l].shape;
                (0..tiles_of(shape))
                    .filter(|&face| in_tile(shape, face, t_now) || in_tile(shape, face, t_before))
                    .count()
            })
            .sum();
        eprintln!(
            "frame {}: {} of {all_tiles} atlas tiles updated: {new} of lights new to the atlas \
             ({} static tiles rendered), {} composited because an object is in them now or was \
             last frame (CPU: {reached})",
            now.frame, now.rendered_tiles, now.static_tiles, now.moved_tiles
        );
        assert_eq!(now.moved_tiles, reached, "frame {}", now.frame);
        assert_eq!(now.static_tiles, new, "frame {}", now.frame);
        assert_eq!(now.rendered_tiles, new + reached, "frame {}", now.frame);
        moved_total += now.moved_tiles;
    }
    assert!(
        moved_total > 0,
        "no moving object came within a shadowed light's reach: the test shows nothing"
    );
    assert!(
        cached_stats[1..]
            .iter()
            .all(|s: &ShadowFrameStats| s.rendered_tiles < all_tiles),
        "the cache re-rendered everything"
    );
    assert!(
        cached.texels == rerendered.texels,
        "the cached atlas shades differently from a re-rendered one with objects moving"
    );
    assert_clean(gpu);
}

const POST: &str = include_str!("frames/doom_post.ron");

/// doom_post.ron at [`RESOLUTION`] on [`MOVING_ROOM`] (the camera held, no particles or glass),
/// the scene advancing [`SECONDS_PER_FRAME`],
/// jitter off (TAA's input is then the truth it converges to), small decal and probe atlases,
/// `scene` Imported and TAA's history copied into the Imported `taa_out`.
fn taa_frame() -> String {
    let mut text = POST
        .replace(
            r#"size: Absolute(512, 512), mips: 6, layers: 2"#,
            r#"size: Absolute(64, 64), mips: 1, layers: 2"#,
        )
        .replace(
            r#"size: Absolute(32, 32), mips: 5, layers: 48"#,
            r#"size: Absolute(8, 8), mips: 1, layers: 48"#,
        )
        .replace(
            "resolution: (320, 180)",
            &format!("resolution: ({}, {})", RESOLUTION.0, RESOLUTION.1),
        )
        .replace(
            SCENE,
            &format!(r#"inputs: (scene: "{MOVING_ROOM}", seconds_per_frame: {SECONDS_PER_FRAME}"#),
        )
        .replace(
            "seconds_per_frame: 0.033333)",
            &format!("seconds_per_frame: {SECONDS_PER_FRAME})"),
        )
        .replace("jitter: true", "jitter: false");
    for (from, to) in [
        (
            r#"        Texture(name: "bloom", "#,
            r#"        Texture(name: "taa_out", format: "rgba16float", lifetime: Imported),
        Texture(name: "bloom", "#,
        ),
        (
            r#"        Pass(
            name: "bloom","#,
            r#"        Pass(
            name: "taa_copy",
            kind: "present",
            queue: AsyncCompute,
            reads: [(resource: "taa_history", usage: CopySrc)],
            writes: [(resource: "taa_out", usage: CopyDst)],
            side_effect: true,
        ),
        Pass(
            name: "bloom","#,
        ),
    ] {
        assert!(text.contains(from), "doom_post.ron has no `{from}`");
        text = text.replacen(from, to, 1);
    }
    common::imported(text, &["hdr"])
}

fn to_ycocg(c: &[f32; 4]) -> [f32; 3] {
    [
        0.25 * c[0] + 0.5 * c[1] + 0.25 * c[2],
        0.5 * c[0] - 0.5 * c[2],
        -0.25 * c[0] + 0.5 * c[1] - 0.25 * c[2],
    ]
}

/// How far (YCoCg units, the largest channel) TAA's output at `pixel` lies outside the range
/// of its input's 3x3 neighbourhood: the variance clip keeps it inside, up to f16 rounding.
fn outside_neighbourhood(taa: &HdrImage, input: &HdrImage, pixel: usize) -> f32 {
    let (w, h) = (input.width as i64, input.height as i64);
    let (x, y) = (pixel as i64 % w, pixel as i64 / w);
    let (mut low, mut high) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
    for dy in -1..=1 {
        for dx in -1..=1 {
            let (px, py) = ((x + dx).clamp(0, w - 1), (y + dy).clamp(0, h - 1));
            let c = to_ycocg(&input.texels[(py * w + px) as usize]);
            for k in 0..3 {
                low[k] = low[k].min(c[k]);
                high[k] = high[k].max(c[k]);
            }
        }
    }
    let out = to_ycocg(&taa.texels[pixel]);
    (0..3)
        .map(|k| {
            (low[k] - out[k]).max(out[k] - high[k]).max(0.0)
                / high[k].abs().max(low[k].abs()).max(1e-3)
        })
        .fold(0.0, f32::max)
}

/// Frames after the box leaves a pixel within which TAA's ghost there must have faded.
const GHOST_FRAMES: u32 = 16;
/// The faded ghost: mean |TAA - its input| on the trail, relative to the input's mean there.
/// The clip leaves the history on the edge of the neighbourhood's colour box, and the blend
/// (0.1) takes a tenth of what is left each frame: 0.29 a frame after the box left, 0.062 after
/// 16 on lavapipe.
const GHOST_BOUND: f64 = 0.08;

/// The trail a moving box leaves: pixels inside it at frame F that show static geometry (3x3
/// clear of every moving object) at each of the frames F+1 .. F+GHOST_FRAMES. There TAA's
/// history holds the box, and its reprojection (the background's velocity) finds it; the
/// neighbourhood clip must bring it inside the input's 3x3 range at once, and the ghost left
/// must fade frame by frame under [`GHOST_BOUND`] within [`GHOST_FRAMES`]. The ghost (mean |TAA output - TAA input| over the trail,
/// relative to the input) is measured each frame after F, beside the same measure on the static
/// pixels no moving object comes near (TAA's error where nothing moves: the camera is held).
fn taa_ghosting_behind_a_moving_box_stays_in_the_neighbourhood_and_fades_within_16_frames(
    gpu: &Gpu,
) {
    let scene = scene_of(MOVING_ROOM);
    let (first, index, inside) = best_view_of_a_moving_object(&scene, 20);
    assert!(
        inside.len() >= 20,
        "no moving object in view ({} pixels)",
        inside.len()
    );
    let moving = |hit: &Option<(usize, Vec3)>| hit.is_some_and(|(i, _)| i >= scene.boxes.len());
    let later: Vec<Vec<Option<(usize, Vec3)>>> = (1..=GHOST_FRAMES)
        .map(|k| hits(&scene, (first + k) as f32 * SECONDS_PER_FRAME))
        .collect();
    let (w, h) = (RESOLUTION.0 as i64, RESOLUTION.1 as i64);
    let clear = |hits: &[Option<(usize, Vec3)>], x: i64, y: i64, r: i64| {
        (-r..=r).all(|dy| {
            (-r..=r).all(|dx| {
                let (px, py) = ((x + dx).clamp(0, w - 1), (y + dy).clamp(0, h - 1));
                let hit = &hits[(py * w + px) as usize];
                hit.is_some() && !moving(hit)
            })
        })
    };
    let trail: Vec<usize> = inside
        .iter()
        .filter(|&&(x, y, _)| later.iter().all(|hits| clear(hits, x as i64, y as i64, 1)))
        .map(|&(x, y, _)| (y * RESOLUTION.0 + x) as usize)
        .collect();
    // Static pixels at least 8 pixels from any moving object on every frame looked at.
    let now = hits(&scene, first as f32 * SECONDS_PER_FRAME);
    let calm: Vec<usize> = (0..h)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .filter(|&(x, y)| {
            std::iter::once(&now)
                .chain(&later)
                .all(|hits| clear(hits, x, y, 8))
        })
        .map(|(x, y)| (y * w + x) as usize)
        .collect();
    assert!(
        trail.len() >= 10,
        "the box at frame {first} leaves only {} trail pixels",
        trail.len()
    );

    let source = taa_frame();
    let mut executor = common::executor(
        gpu,
        "doom_post.ron",
        &source,
        &Default::default(),
        &Default::default(),
    );
    common::advance(&mut executor, first + 1);
    let error = |taa: &HdrImage, input: &HdrImage, pixels: &[usize]| {
        let (mut difference, mut total) = (0.0f64, 0.0f64);
        for &p in pixels {
            difference +=
                f64::from((luminance(&taa.texels[p]) - luminance(&input.texels[p])).abs());
            total += f64::from(luminance(&input.texels[p]));
        }
        difference / total.max(1e-9)
    };
    let mut ghosts = Vec::new();
    let mut calms = Vec::new();
    let mut outside = 0.0f32;
    for k in 0..=GHOST_FRAMES {
        if k > 0 {
            executor.run_repetition(1);
        }
        let taa = read_hdr(gpu, &executor, "taa_out").unwrap();
        let input = read_hdr(gpu, &executor, "hdr").unwrap();
        ghosts.push(error(&taa, &input, &trail));
        calms.push(error(&taa, &input, &calm));
        if k > 0 {
            let worst = trail
                .iter()
                .map(|&p| outside_neighbourhood(&taa, &input, p))
                .fold(0.0f32, f32::max);
            outside = outside.max(worst);
        }
    }
    eprintln!(
        "moving object {} at frame {first}: {} trail pixels, {} calm pixels; relative |TAA - input|          on the trail at frames {first}..={}: {ghosts:.4?}; on the calm pixels: {calms:.4?} (bound {GHOST_BOUND}          within {GHOST_FRAMES} frames); worst output outside its input's 3x3 range on the trail \
         {outside:.2e} (relative)",
        index - scene.boxes.len(),
        trail.len(),
        calm.len(),
        first + GHOST_FRAMES,
    );
    assert!(
        outside < 5e-3,
        "TAA kept colour outside its input's neighbourhood behind the box: {outside}"
    );
    assert!(
        ghosts[1..].windows(2).all(|pair| pair[1] <= pair[0]),
        "the ghost does not fade frame by frame: {ghosts:?}"
    );
    assert!(
        calms.iter().all(|&calm| calm < 0.02),
        "TAA is off its input where nothing moves: {calms:?}"
    );
    let settled = ghosts[GHOST_FRAMES as usize];
    assert!(
        settled < GHOST_BOUND,
        "TAA's ghost behind the box is {settled} after {GHOST_FRAMES} frames (bound {GHOST_BOUND}): {ghosts:?}"
    );
    assert_clean(gpu);
}

gpu_tests!(
    velocity_at_a_moving_objects_pixels_is_its_screen_motion,
    the_cached_atlas_with_objects_moving_equals_rerendering_every_tile,
    taa_ghosting_behind_a_moving_box_stays_in_the_neighbourhood_and_fades_within_16_frames,
);
