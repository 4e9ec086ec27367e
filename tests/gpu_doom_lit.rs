//! GPU tests of the lit middle of the DOOM frame on tests/frames/doom_lit.ron (small images):
//! the cached atlas renders only the tiles of lights new to it and those a moving object is in,
//! yet equals re-rendering every tile; in tests/scenes/shadow_room.ron the pixels a pillar hides from a shadowed light (found
//! by a CPU ray cast) lose its light and the others keep it; SSAO darkens the floor at the foot
//! of boxes against open floor; SSR is confident on the shiny floor, never on rough pixels nor before a history exists;
//! the composite without reflections or fog leaves the L-buffer bit for bit, and its probe
//! reflections reproduce the forward pass's; the debug view draws normals; wgpu and the Vulkan
//! validation layer report nothing. Without an adapter they fail, saying how to get one, unless
//! FGC_SKIP_GPU=1.

#[macro_use]
mod common;

use common::{assert_clean, luminance};
use fg_graph::schedule::InstanceCopy;
use fg_passes::passes::clustered::readback::{HdrImage, read_hdr};
use fg_passes::passes::clustered::shadow_atlas::{ShadowFrameStats, take_stats, tiles_of};
use fg_passes::{Executor, Gpu};
use glam::Vec3;

const LIT: &str = include_str!("frames/doom_lit.ron");
const SCENE: &str = r#"inputs: (scene: "scene/scenes/doom_room.ron""#;
const RESOLUTION: (u32, u32) = (160, 90);

/// doom_lit.ron at [`RESOLUTION`] with each `(from, to)` replaced (each must occur) and the
/// textures named in `imported` made Imported, so they can be read back.
fn frame(edits: &[(&str, &str)], imported: &[&str]) -> String {
    let mut text = LIT.replace(
        "resolution: (320, 180)",
        &format!("resolution: ({}, {})", RESOLUTION.0, RESOLUTION.1),
    );
    for (from, to) in edits {
        assert!(text.contains(from), "doom_lit.ron has no `{from}`");
        text = text.replace(from, to);
    }
    common::imported(text, imported)
}

/// The frame without its `name` pass.
fn without_pass(text: &str, name: &str) -> String {
    let at = text.find(&format!(r#"name: "{name}","#)).unwrap();
    let start = text[..at].rfind("        Pass(").unwrap();
    let end = at + text[at..].find("\n        ),\n").unwrap() + "\n        ),\n".len();
    format!("{}{}", &text[..start], &text[end..])
}

/// The scene with `lights` lights (None: the scene's 256), the camera moving `seconds_per_frame`.
fn scene_edit(lights: Option<u32>, seconds_per_frame: f32) -> (String, String) {
    let lights = lights.map_or(String::new(), |n| format!(", lights: Some({n})"));
    (
        SCENE.to_string(),
        format!(
            r#"inputs: (scene: "scene/scenes/doom_room.ron"{lights}, seconds_per_frame: {seconds_per_frame}"#
        ),
    )
}

fn run(gpu: &Gpu, source: &str, frames: u32) -> Executor {
    common::run(gpu, "doom_lit.ron", source, frames)
}

/// The bytes of the single-instance texture `name`, rows packed.
fn read_raw(
    gpu: &Gpu,
    executor: &Executor,
    name: &str,
    bytes_per_texel: u32,
) -> (u32, u32, Vec<u8>) {
    let id = executor.graph.resource_by_name(name).unwrap();
    let instance = executor
        .schedule
        .instances
        .iter()
        .position(|i| i.resource == id && i.copy == InstanceCopy::Single)
        .unwrap_or_else(|| panic!("'{name}' has no single instance"));
    let texture =
        &executor.resources.textures[executor.resources.plan.texture_of[instance].unwrap()];
    let bytes =
        fg_passes::readback::read_rows(&gpu.device, &gpu.queue, texture, bytes_per_texel).unwrap();
    (texture.width(), texture.height(), bytes)
}

fn hdr(gpu: &Gpu, executor: &Executor, name: &str) -> HdrImage {
    read_hdr(gpu, executor, name).unwrap()
}

/// The composite adds nothing: the L-buffer is the forward pass's.
const NO_COMPOSITE_EFFECTS: (&str, &str) = (
    "params: (fog: true)",
    "params: (fog: false, reflections: false)",
);

fn the_cached_atlas_renders_only_tiles_of_lights_new_to_it_and_equals_rerendering(gpu: &Gpu) {
    // One second of camera path per frame: the lights that matter most change between frames.
    let (scene, moving) = scene_edit(None, 1.0);
    let lit = |extra: &[(&str, &str)]| {
        let mut edits = vec![(scene.as_str(), moving.as_str()), NO_COMPOSITE_EFFECTS];
        edits.extend_from_slice(extra);
        frame(&edits, &["hdr"])
    };
    let frames = 4;
    take_stats();
    let cached = hdr(gpu, &run(gpu, &lit(&[]), frames), "hdr");
    let cached_stats = take_stats();
    let rerendered = hdr(
        gpu,
        &run(gpu, &lit(&[("cached: true", "cached: false")]), frames),
        "hdr",
    );
    let rerendered_stats = take_stats();
    take_stats();

    // The cache: every tile on the first frame (up to 8 point lights' cubes and 16 projectors:
    // the defaults), then only the tiles of lights new to the atlas.
    let (scene_lights, _, _) = scene_and_camera(None);
    let tiles = |lights: &mut dyn Iterator<Item = &usize>| -> usize {
        lights
            .map(|&l| tiles_of(&scene_lights.lights[l].shape))
            .sum()
    };
    let points = scene_lights
        .lights
        .iter()
        .filter(|l| tiles_of(&l.shape) == 6)
        .count();
    let projectors = scene_lights.lights.len() - points;
    let all_tiles = points.min(8) * 6 + projectors.min(16);
    assert_eq!(cached_stats.len(), frames as usize);
    assert_eq!(
        cached_stats[0].casters.len(),
        points.min(8) + projectors.min(16)
    );
    assert_eq!(cached_stats[0].rendered_tiles, all_tiles);
    assert_eq!(tiles(&mut cached_stats[0].casters.iter()), all_tiles);
    let mut later = 0;
    for pair in cached_stats.windows(2) {
        let new = tiles(
            &mut pair[1]
                .casters
                .iter()
                .filter(|light| !pair[0].casters.contains(light)),
        );
        eprintln!(
            "frame {}: {} tiles rendered, {new} tiles of lights new to the atlas, {} of held \
             lights a moving object is in",
            pair[1].frame, pair[1].rendered_tiles, pair[1].moved_tiles
        );
        assert_eq!(
            pair[1].rendered_tiles,
            new + pair[1].moved_tiles,
            "frame {}",
            pair[1].frame
        );
        assert_eq!(pair[1].static_tiles, new, "frame {}", pair[1].frame);
        assert!(pair[1].rendered_tiles < all_tiles);
        later += pair[1].rendered_tiles;
    }
    assert!(
        later > 0,
        "the camera moved but no tile changed: the test shows nothing"
    );
    assert!(
        rerendered_stats
            .iter()
            .all(|s: &ShadowFrameStats| s.rendered_tiles == all_tiles)
    );
    // ... and it is exact: the L-buffer equals the one from an atlas re-rendered every frame.
    assert!(
        cached.texels == rerendered.texels,
        "the cached atlas shades differently from a re-rendered one"
    );

    // A static camera (and world: the objects move on the same clock): after the first frame
    // nothing is re-rendered.
    let (scene, still) = scene_edit(None, 0.0);
    run(gpu, &frame(&[(scene.as_str(), still.as_str())], &[]), 3);
    let still_stats = take_stats();
    assert_eq!(
        still_stats
            .iter()
            .map(|s| s.rendered_tiles)
            .collect::<Vec<_>>(),
        vec![8 * 6 + 16, 0, 0]
    );
    assert_clean(gpu);
}

fn pixels_the_pillars_hide_from_a_shadowed_light_lose_its_light_and_no_other_pixel_does(gpu: &Gpu) {
    let scene_file = (SCENE, r#"inputs: (scene: "tests/scenes/shadow_room.ron""#);
    let lbuffer = |extra: &[(&str, &str)]| {
        let mut edits = vec![scene_file, NO_COMPOSITE_EFFECTS];
        edits.extend_from_slice(extra);
        hdr(gpu, &run(gpu, &frame(&edits, &["hdr"]), 1), "hdr")
    };
    let shadowed = lbuffer(&[]);
    let unshadowed = lbuffer(&[(
        r#"mode: "clustered""#,
        r#"mode: "clustered", shadows: "none""#,
    )]);
    let stats = take_stats();
    // (Casters are listed most important first.)
    let mut casters = stats[0].casters.clone();
    casters.sort_unstable();
    assert_eq!(casters, vec![0, 1], "both lights hold tiles");
    // Shadows only take light away ...
    for (lit, open) in shadowed.texels.iter().zip(&unshadowed.texels) {
        for c in 0..3 {
            assert!(
                lit[c] <= open[c] * 1.001 + 1e-4,
                "a shadowed pixel is brighter ({} > {})",
                lit[c],
                open[c]
            );
        }
    }
    // ... from the pixels the CPU finds hidden: the camera ray's first box hit, within the point
    // light's reach, with a box between it and the light; pixels in view of both lights keep it.
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/scenes/shadow_room.ron");
    let scene =
        fg_scene::build_scene(&fg_scene::load_scene_desc(std::path::Path::new(path)).unwrap())
            .unwrap();
    let camera = scene
        .camera_at(0.0, RESOLUTION.0 as f32 / RESOLUTION.1 as f32)
        .unwrap();
    let boxes = scene.boxes_at(0.0);
    let fg_scene::LightShape::Point(point_light) = scene.lights[0].shape else {
        panic!("light 0 of shadow_room.ron is a point light");
    };
    let fg_scene::LightShape::Projector(projector) = scene.lights[1].shape else {
        panic!("light 1 of shadow_room.ron is a projector");
    };
    let to_world = (camera.projection_matrix() * camera.view_matrix()).inverse();
    let mut hidden = Vec::new();
    let mut seen = Vec::new();
    for y in 0..RESOLUTION.1 {
        for x in 0..RESOLUTION.0 {
            let ndc = glam::Vec2::new(
                (x as f32 + 0.5) / RESOLUTION.0 as f32 * 2.0 - 1.0,
                1.0 - (y as f32 + 0.5) / RESOLUTION.1 as f32 * 2.0,
            );
            let ray = (
                to_world.project_point3(ndc.extend(0.0)),
                to_world.project_point3(ndc.extend(1.0)),
            );
            let Some((point, normal)) = first_hit(&boxes, ray.0, ray.1) else {
                continue;
            };
            let center = point_light.center;
            if point.distance(center) > 0.8 * point_light.half_extents.max_element()
                || (center - point).dot(normal) < 0.3
            {
                continue;
            }
            let lifted = point + normal * 0.08;
            let pixel = (y * RESOLUTION.0 + x) as usize;
            let kept =
                luminance(&shadowed.texels[pixel]) / luminance(&unshadowed.texels[pixel]).max(1e-6);
            if !visible(&boxes, lifted, center) {
                hidden.push(kept);
            } else if visible(&boxes, lifted, projector.apex) {
                seen.push(kept);
            }
        }
    }
    let mean = |v: &[f32]| v.iter().sum::<f32>() / v.len().max(1) as f32;
    eprintln!(
        "{} pixels hidden from the point light keep {:.3} of their light; {} in view of both lights keep {:.3}",
        hidden.len(),
        mean(&hidden),
        seen.len(),
        mean(&seen)
    );
    assert!(
        hidden.len() >= 20 && seen.len() >= 20,
        "too few pixels to compare"
    );
    assert!(
        mean(&hidden) < 0.6,
        "hidden pixels keep {} of their light",
        mean(&hidden)
    );
    assert!(
        mean(&seen) > 0.97,
        "pixels in view of the lights keep only {}",
        mean(&seen)
    );
    assert_clean(gpu);
}

/// The scene at frame 0 and its camera's view-projection for [`RESOLUTION`].
fn scene_and_camera(lights: Option<u32>) -> (fg_scene::Scene, glam::Mat4, Vec3) {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scene/scenes/doom_room.ron");
    let mut desc = fg_scene::load_scene_desc(std::path::Path::new(path)).unwrap();
    if let (Some(n), Some(procedural)) = (lights, desc.procedural.as_mut()) {
        procedural.lights = n;
    }
    let scene = fg_scene::build_scene(&desc).unwrap();
    let camera = scene
        .camera_at(0.0, RESOLUTION.0 as f32 / RESOLUTION.1 as f32)
        .unwrap();
    let view_proj = camera.projection_matrix() * camera.view_matrix();
    (scene.clone(), view_proj, camera.position())
}

/// The first box surface the segment from `from` to `to` meets, and its outward normal.
fn first_hit(boxes: &[fg_scene::SceneBox], from: Vec3, to: Vec3) -> Option<(Vec3, Vec3)> {
    let direction = to - from;
    let inverse = direction.recip();
    let mut best: Option<(f32, Vec3)> = None;
    for b in boxes {
        let t0 = (b.min - from) * inverse;
        let t1 = (b.max - from) * inverse;
        let near = t0.min(t1);
        let entry = near.max_element();
        let exit = t0.max(t1).min_element();
        if entry <= exit && entry > 0.0 && best.is_none_or(|(t, _)| entry < t) {
            // The entry face is the axis whose near slab was crossed last.
            let axis = if entry == near.x {
                0
            } else if entry == near.y {
                1
            } else {
                2
            };
            let mut normal = Vec3::ZERO;
            normal[axis] = -direction[axis].signum();
            best = Some((entry, normal));
        }
    }
    best.map(|(t, normal)| (from + direction * t, normal))
}

/// Whether the segment from `eye` to `point` reaches it past every box (slab test).
fn visible(boxes: &[fg_scene::SceneBox], eye: Vec3, point: Vec3) -> bool {
    let direction = point - eye;
    boxes.iter().all(|b| {
        let inverse = direction.recip();
        let t0 = (b.min - eye) * inverse;
        let t1 = (b.max - eye) * inverse;
        let near = t0.min(t1).max_element();
        let far = t0.max(t1).min_element();
        !(near <= far && far > 0.0 && near < 0.995)
    })
}

/// The pixel of `point` in an image of `size` (None off screen).
fn pixel(view_proj: glam::Mat4, point: Vec3, size: (u32, u32)) -> Option<(u32, u32)> {
    let clip = view_proj * point.extend(1.0);
    if clip.w <= 0.0 {
        return None;
    }
    let ndc = clip.truncate() / clip.w;
    let x = (ndc.x * 0.5 + 0.5) * size.0 as f32;
    let y = (0.5 - ndc.y * 0.5) * size.1 as f32;
    (x >= 1.0 && y >= 1.0 && x < size.0 as f32 - 1.0 && y < size.1 as f32 - 1.0)
        .then_some((x as u32, y as u32))
}

fn ssao_darkens_the_floor_at_the_foot_of_boxes_against_open_floor(gpu: &Gpu) {
    let executor = run(gpu, &frame(&[], &["ssao"]), 1);
    let (width, height, ao) = read_raw(gpu, &executor, "ssao", 1);
    let (scene, view_proj, eye) = scene_and_camera(None);
    let boxes = scene.boxes_at(0.0);
    let sample = |point: Vec3| {
        if !visible(&boxes, eye, point) {
            return None;
        }
        pixel(view_proj, point, (width, height))
            .map(|(x, y)| ao[(y * width + x) as usize] as f32 / 255.0)
    };
    // Pillars, crates and moving boxes (materials 2, 3, 4) stand on the floor: the floor just in
    // front of each face is a crease.
    let mut creases = Vec::new();
    for crate_box in boxes
        .iter()
        .filter(|b| (2..=4).contains(&b.material) && b.min.y.abs() < 0.01)
    {
        let center = (crate_box.min + crate_box.max) * 0.5;
        for point in [
            Vec3::new(center.x, 0.0, crate_box.max.z + 0.06),
            Vec3::new(center.x, 0.0, crate_box.min.z - 0.06),
            Vec3::new(crate_box.max.x + 0.06, 0.0, center.z),
            Vec3::new(crate_box.min.x - 0.06, 0.0, center.z),
        ] {
            creases.extend(sample(point));
        }
    }
    // Open floor: at least 1.5 m from every box standing on it.
    let mut open = Vec::new();
    for i in 0..40 {
        for k in 0..60 {
            let point = Vec3::new(-12.0 + i as f32 * 0.6, 0.0, -1.0 - k as f32 * 0.5);
            let clear = boxes
                .iter()
                .filter(|b| b.max.y > 0.01 && b.min.y < 0.01)
                .all(|b| {
                    point.x < b.min.x - 1.5
                        || point.x > b.max.x + 1.5
                        || point.z < b.min.z - 1.5
                        || point.z > b.max.z + 1.5
                });
            if clear {
                open.extend(sample(point));
            }
        }
    }
    let mean = |v: &[f32]| v.iter().sum::<f32>() / v.len().max(1) as f32;
    eprintln!(
        "AO at {} crease pixels {:.3}, at {} open-floor pixels {:.3}",
        creases.len(),
        mean(&creases),
        open.len(),
        mean(&open)
    );
    assert!(
        creases.len() >= 4 && open.len() >= 20,
        "too few visible sample points"
    );
    assert!(
        mean(&open) > 0.9,
        "open floor is occluded ({})",
        mean(&open)
    );
    assert!(
        mean(&creases) < mean(&open) - 0.08,
        "creases {} are not darker than open floor {}",
        mean(&creases),
        mean(&open)
    );
    assert_clean(gpu);
}

fn ssr_reflects_where_the_exact_hit_does_and_never_on_rough_pixels_or_without_history(gpu: &Gpu) {
    let mut executor = run(gpu, &frame(&[], &["ssr", "specular"]), 1);
    let first = hdr(gpu, &executor, "ssr");
    assert!(
        first.texels.iter().all(|t| t[3] == 0.0),
        "SSR is confident on the first frame, before any history"
    );
    common::advance(&mut executor, 2);
    let traced = hdr(gpu, &executor, "ssr");
    let (width, _, specular) = read_raw(gpu, &executor, "specular", 4);
    let mut rough = 0;
    for y in 0..traced.height {
        for x in 0..traced.width {
            // Each half-resolution texel reads full-resolution texel (2x + 1, 2y + 1).
            let full = ((2 * y + 1) * width + 2 * x + 1) as usize;
            let smoothness = specular[4 * full + 3] as f32 / 255.0;
            if smoothness < 0.3 {
                rough += 1;
                let confidence = traced.texels[(y * traced.width + x) as usize][3];
                assert_eq!(
                    confidence, 0.0,
                    "confident reflection on a rough pixel ({x}, {y})"
                );
            }
        }
    }
    // The bottom quarter of the picture is the tiled metal floor. Its mirror rays mostly find
    // nothing within max_distance, so the march reflects where the exact hit does (ssr's
    // reference mode: the scene's boxes ray cast), not wherever the floor is shiny.
    let reference = {
        let writes = "writes: [(resource: \"ssr\", usage: ColorAttachment)],\n        ),\n        Pass(\n            name: \"composite\",";
        let with_reference = writes.replace(
            "ColorAttachment)],",
            "ColorAttachment)],\n            params: (mode: \"reference\"),",
        );
        let mut exact = run(gpu, &frame(&[(writes, &with_reference)], &["ssr"]), 1);
        common::advance(&mut exact, 2);
        hdr(gpu, &exact, "ssr")
    };
    let rows = traced.height * 3 / 4..traced.height;
    let floor: Vec<usize> = rows
        .flat_map(|y| (0..traced.width).map(move |x| (y * traced.width + x) as usize))
        .collect();
    let hits = |image: &HdrImage| floor.iter().filter(|&&i| image.texels[i][3] > 0.0).count();
    let agree = floor
        .iter()
        .filter(|&&i| (traced.texels[i][3] > 0.0) == (reference.texels[i][3] > 0.0))
        .count();
    eprintln!(
        "floor: {} of {} texels reflect, the exact hit {}; hit or miss agree at {agree}; {rough} rough texels",
        hits(&traced),
        floor.len(),
        hits(&reference)
    );
    assert!(rough > 0, "no rough pixel to test");
    assert!(
        hits(&reference) > 0,
        "nothing on the floor reflects: no case to test"
    );
    assert!(
        agree * 10 >= floor.len() * 9,
        "the march and the exact hit agree on hit or miss at only {agree} of {} floor texels",
        floor.len()
    );
    assert!(
        floor
            .iter()
            .filter(|&&i| traced.texels[i][3] > 0.3)
            .any(|&i| luminance(&traced.texels[i]) > 0.01),
        "reflections are black"
    );
    assert_clean(gpu);
}

/// The composite's probes come from the pixel's cluster cell: the same L-buffer, bit for bit, as
/// its reference that walks every probe for every pixel (SSR off, so the probes reflect everywhere).
fn composite_cluster_probes_equal_every_probe_for_every_pixel(gpu: &Gpu) {
    let lbuffer = |mode: &str| {
        let edit = format!(r#"params: (fog: false, ssr: false, mode: "{mode}")"#);
        hdr(
            gpu,
            &run(gpu, &frame(&[("params: (fog: true)", &edit)], &["hdr"]), 1),
            "hdr",
        )
    };
    let clustered = lbuffer("clustered");
    let reference = lbuffer("brute_force");
    let differing = clustered
        .texels
        .iter()
        .zip(&reference.texels)
        .filter(|(a, b)| (0..4).any(|c| a[c].to_bits() != b[c].to_bits()))
        .count();
    assert_eq!(
        differing, 0,
        "{differing} pixels differ from every-probe composite"
    );
    // The reflections are there to compare: the composite changed the L-buffer.
    let without = hdr(
        gpu,
        &run(gpu, &without_pass(&frame(&[], &["hdr"]), "composite"), 1),
        "hdr",
    );
    let changed = clustered
        .texels
        .iter()
        .zip(&without.texels)
        .filter(|(a, b)| (luminance(a) - luminance(b)).abs() > 1e-3)
        .count();
    assert!(
        changed > clustered.texels.len() / 4,
        "only {changed} pixels reflect"
    );
    assert_clean(gpu);
}

fn composite_without_effects_leaves_the_lbuffer_and_its_probes_reproduce_forward_reflections(
    gpu: &Gpu,
) {
    // Identity: a composite with no reflections and no fog blends src 0, alpha 1.
    let without = without_pass(&frame(&[], &["hdr"]), "composite");
    let forward_only = hdr(gpu, &run(gpu, &without, 1), "hdr");
    let identity = hdr(
        gpu,
        &run(gpu, &frame(&[NO_COMPOSITE_EFFECTS], &["hdr"]), 1),
        "hdr",
    );
    assert!(
        forward_only.texels == identity.texels,
        "a composite without effects changed the L-buffer"
    );
    // The probes' reflections moved from the forward pass to the composite (no SSR, AO, fog):
    // the same light, up to the G-buffer's 8-bit specular and 16-bit normals.
    let forward_reflections = without_pass(
        &frame(
            &[("reflections: Deferred", "reflections: Forward")],
            &["hdr"],
        ),
        "composite",
    );
    let forward = hdr(gpu, &run(gpu, &forward_reflections, 1), "hdr");
    let deferred = hdr(
        gpu,
        &run(
            gpu,
            &frame(
                &[(
                    "params: (fog: true)",
                    "params: (fog: false, ssr: false, ambient_occlusion: false)",
                )],
                &["hdr"],
            ),
            1,
        ),
        "hdr",
    );
    let mut largest = 0f32;
    let mut off_by_5_percent = 0;
    let mut total = 0f32;
    let mut reflected = 0f32;
    for ((f, d), lit) in forward
        .texels
        .iter()
        .zip(&deferred.texels)
        .zip(&forward_only.texels)
    {
        let difference = (luminance(f) - luminance(d)).abs();
        let relative = difference / luminance(f).max(0.05);
        largest = largest.max(relative);
        if relative > 0.05 {
            off_by_5_percent += 1;
        }
        total += difference;
        reflected += luminance(f) - luminance(lit);
    }
    let n = forward.texels.len() as f32;
    eprintln!(
        "probe reflections: mean {:.4} per pixel; forward vs composite: mean difference {:.5}, largest relative {largest:.4}",
        reflected / n,
        total / n
    );
    assert!(
        reflected / n > 0.005,
        "the probes reflect nothing: the test shows nothing"
    );
    assert!(
        total / n < 0.05 * reflected / n,
        "composite reflections differ from forward ones"
    );
    // Edges (a G-buffer normal quantised across a crease) may differ more; 1 pixel in 100 may.
    assert!(
        off_by_5_percent * 100 < forward.texels.len(),
        "{off_by_5_percent} pixels differ by over 5% (largest {largest})"
    );

    // Fog: with a dense fog every pixel moves toward the fog colour.
    let foggy = hdr(
        gpu,
        &run(
            gpu,
            &frame(
                &[(
                    "params: (fog: true)",
                    "params: (fog: true, reflections: false, fog_colour: (1.0, 0.0, 0.0), fog_density: 0.2)",
                )],
                &["hdr"],
            ),
            1,
        ),
        "hdr",
    );
    let redder = foggy
        .texels
        .iter()
        .zip(&forward_only.texels)
        .filter(|(fog, clear)| fog[0] - fog[1] > clear[0] - clear[1] + 0.05)
        .count();
    assert!(
        redder * 10 > foggy.texels.len() * 9,
        "fog reached only {redder} pixels"
    );
    assert_clean(gpu);
}

fn debug_view_draws_world_normals_the_floor_green(gpu: &Gpu) {
    let source = frame(
        &[(
            r#"outputs: ["backbuffer"]"#,
            r#"outputs: ["backbuffer", "debug_view"]"#,
        )],
        &["debug_view"],
    );
    let executor = run(gpu, &source, 1);
    let image = executor.read_output("debug_view").unwrap();
    let (x, y) = (image.width / 2, image.height - 2);
    let at = 4 * (y * image.width + x) as usize;
    let floor = &image.pixels[at..at + 3];
    // The floor's normal +y: (0.5, 1.0, 0.5).
    assert!(
        floor[1] >= 250 && (120..=136).contains(&floor[0]) && (120..=136).contains(&floor[2]),
        "floor pixel {floor:?} is not (128, 255, 128)"
    );
    let distinct: std::collections::HashSet<&[u8]> = image.pixels.chunks_exact(4).collect();
    assert!(
        distinct.len() > 5,
        "the view shows {} colours only",
        distinct.len()
    );
    assert_clean(gpu);
}

gpu_tests!(
    the_cached_atlas_renders_only_tiles_of_lights_new_to_it_and_equals_rerendering,
    pixels_the_pillars_hide_from_a_shadowed_light_lose_its_light_and_no_other_pixel_does,
    ssao_darkens_the_floor_at_the_foot_of_boxes_against_open_floor,
    ssr_reflects_where_the_exact_hit_does_and_never_on_rough_pixels_or_without_history,
    composite_cluster_probes_equal_every_probe_for_every_pixel,
    composite_without_effects_leaves_the_lbuffer_and_its_probes_reproduce_forward_reflections,
    debug_view_draws_world_normals_the_floor_green,
);
