//! Shared by the post passes' reference tests (gpu_reference_taa, gpu_reference_bloom,
//! gpu_reference_glass): the registry with a `spots` kind (single bright texels), the static
//! doom_post frame at a chosen size, and HDR readback.
#![allow(dead_code)] // each test binary uses its own part of this module

use fg_graph::desc::Usage;
use fg_passes::passes::clustered::readback::{HdrImage, read_hdr};
use fg_passes::{Executor, Gpu, Kind, Pass, Registry, SetupContext, SetupError};

pub const FRAME: &str = include_str!("../frames/doom_post.ron");
pub const SCENE_FILE: &str = "scene/scenes/doom_room.ron";

/// `spots`: `fill` (black by default), with up to four texels of value `value` (in every channel).
const SPOTS: &str = r#"
@group(0) @binding(0) var dst: texture_storage_2d<rgba16float, write>;

struct Spots {
    at: array<vec4<f32>, 4>, // xy: the texel; z: 1 when used
    value: vec4<f32>,
};
@group(1) @binding(0) var<uniform> spots: Spots;

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(dst);
    if (id.x >= size.x || id.y >= size.y) {
        return;
    }
    var c = spots.value.y;
    for (var k = 0; k < 4; k++) {
        let s = spots.at[k];
        if (s.z > 0.5 && u32(s.x) == id.x && u32(s.y) == id.y) {
            c = spots.value.x;
        }
    }
    textureStore(dst, id.xy, vec4<f32>(c, c, c, 1.0));
}
"#;

#[derive(serde::Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct SpotParams {
    at: Vec<(u32, u32)>,
    value: f32,
    /// Every other texel's value.
    #[serde(default)]
    fill: f32,
}

fn create_spots(ctx: &SetupContext<'_>) -> Result<Box<dyn Pass>, SetupError> {
    let params: SpotParams = ctx.params()?;
    ctx.expect(Usage::StorageWrite, 1)?;
    let mut settings = [0.0f32; 20];
    for (k, (x, y)) in params.at.iter().take(4).enumerate() {
        settings[4 * k..4 * k + 3].copy_from_slice(&[*x as f32, *y as f32, 1.0]);
    }
    settings[16] = params.value;
    settings[17] = params.fill;
    let bytes: Vec<u8> = settings.iter().flat_map(|v| v.to_le_bytes()).collect();
    fg_passes::passes::storage_target_compute(ctx, &bytes)
}

pub fn registry() -> Registry {
    let mut registry = Registry::builtin();
    registry.register(Kind {
        name: "spots",
        shader: vec![SPOTS],
        create: create_spots,
        internal_usages: &[],
        decl: None,
    });
    registry
}

pub fn executor(gpu: &Gpu, source: &str) -> Executor {
    let compiled = fg_graph::compile_source("references.ron", source, &Default::default())
        .unwrap_or_else(|e| panic!("{:?}", e.reports()));
    Executor::new(
        gpu,
        &compiled.graph,
        &compiled.schedule,
        &registry(),
        &Default::default(),
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

pub fn hdr(gpu: &Gpu, executor: &Executor, name: &str) -> HdrImage {
    read_hdr(gpu, executor, name).unwrap_or_else(|e| panic!("{e}"))
}

/// doom_post.ron at `resolution`, the camera and particles held at time 0, a small decal atlas
/// and small probe cubes (on lavapipe their first frame took 12 s at full size, 0.6 s so), the
/// textures in `imported` made Imported, then `edits` (from, to), each of which must match.
pub fn frame(resolution: (u32, u32), imported: &[&str], edits: &[(&str, &str)]) -> String {
    let mut text = FRAME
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
            &format!("resolution: ({}, {})", resolution.0, resolution.1),
        )
        .replace(
            &format!(r#"inputs: (scene: "{SCENE_FILE}")"#),
            &format!(r#"inputs: (scene: "{SCENE_FILE}", seconds_per_frame: 0.0)"#),
        )
        .replace("seconds_per_frame: 0.033333)", "seconds_per_frame: 0.0)");
    text = crate::common::imported(text, imported);
    for (from, to) in edits {
        assert!(text.contains(from), "the frame has no `{from}`");
        text = text.replacen(from, to, 1);
    }
    text
}

/// `source` without the pass named `name`.
pub fn remove_pass(source: &str, name: &str) -> String {
    let at = source.find(&format!("name: \"{name}\",")).unwrap();
    let start = source[..at].rfind("        Pass(").unwrap();
    let end = at + source[at..].find("\n        ),\n").unwrap() + "\n        ),\n".len();
    format!("{}{}", &source[..start], &source[end..])
}

/// Mean over pixels and colour channels of |a - b|, relative to the mean of `b`.
pub fn relative_l1(a: &HdrImage, b: &HdrImage) -> f64 {
    let (mut difference, mut total) = (0.0, 0.0);
    for (x, y) in a.texels.iter().zip(&b.texels) {
        for c in 0..3 {
            difference += f64::from((x[c] - y[c]).abs());
            total += f64::from(y[c].abs());
        }
    }
    difference / total.max(1e-12)
}

/// The setup error of `source` with this module's registry; panics when it is accepted.
pub fn refused(gpu: &Gpu, source: &str) -> String {
    let compiled = fg_graph::compile_source("references.ron", source, &Default::default())
        .unwrap_or_else(|e| panic!("{:?}", e.reports()));
    match Executor::new(
        gpu,
        &compiled.graph,
        &compiled.schedule,
        &registry(),
        &Default::default(),
    ) {
        Ok(_) => panic!("accepted"),
        Err(error) => error.to_string(),
    }
}

/// Per-axis second moments (x, y) of `values` (row-major, `width` wide) about the centre of
/// texel `spot`, over the window of +-`window` pixels, and the mean offset of the spread from it.
pub fn moments(values: &[f32], width: u32, spot: (u32, u32), window: i64) -> (f64, f64, f64, f64) {
    let (mut total, mut mx, mut my, mut xx, mut yy) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for dy in -window..=window {
        for dx in -window..=window {
            let (x, y) = (spot.0 as i64 + dx, spot.1 as i64 + dy);
            let v = f64::from(values[(y * width as i64 + x) as usize]);
            total += v;
            mx += v * dx as f64;
            my += v * dy as f64;
            xx += v * (dx * dx) as f64;
            yy += v * (dy * dy) as f64;
        }
    }
    (xx / total, yy / total, mx / total, my / total)
}
