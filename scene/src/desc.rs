//! The scene format: RON text -> [`SceneDesc`] (serde types, the format and nothing else).
//! [`crate::procedural::build_scene`] turns a description into a runtime [`crate::scene::Scene`].
//!
//! Every float is checked while parsing, so a `NaN`, `inf` or an overflowing literal (`1e99` in
//! an f32) is reported by RON with the line and column where it stands, never later as a NaN
//! light. The camera lens is checked the same way (`0 < near < far`). Unknown fields are errors.

use serde::de::{Deserializer, Error as _};
use serde::{Deserialize, Serialize};
use std::path::Path;
use thiserror::Error;

#[derive(Debug, Error, PartialEq)]
pub enum SceneError {
    #[error("{origin}:{line}:{column}: {message}")]
    Parse {
        origin: String,
        line: usize,
        column: usize,
        message: String,
    },
    #[error("{origin}: cannot read the scene file: {message}")]
    Read { origin: String, message: String },
    #[error("{what}: {message}")]
    Invalid { what: String, message: String },
}

/// A whole scene file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneDesc {
    pub name: String,
    /// Seed of the procedural builder: one seed, one scene, on every machine.
    #[serde(default)]
    pub seed: u64,
    #[serde(deserialize_with = "checked_lens")]
    pub camera: LensDesc,
    /// The generated level; `None` for a scene made only of the explicit lists below.
    #[serde(default)]
    pub procedural: Option<ProceduralDesc>,
    /// Camera keyframes; empty means the procedural walk through the rooms.
    #[serde(default)]
    pub camera_path: Vec<KeyframeDesc>,
    /// Explicit items, added after the procedural ones.
    #[serde(default)]
    pub lights: Vec<LightDesc>,
    #[serde(default)]
    pub decals: Vec<DecalDesc>,
    #[serde(default)]
    pub probes: Vec<ProbeDesc>,
    /// Particle emitters (crate::effects); none in older files.
    #[serde(default)]
    pub emitters: Vec<crate::effects::EmitterDesc>,
    /// Rough glass panes (crate::effects); none in older files.
    #[serde(default)]
    pub glass: Vec<crate::effects::GlassPaneDesc>,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LensDesc {
    #[serde(deserialize_with = "finite")]
    pub fov_y_degrees: f32,
    #[serde(deserialize_with = "finite")]
    pub near: f32,
    #[serde(deserialize_with = "finite")]
    pub far: f32,
}

/// Counts of the procedural level. Defaults: a DOOM-like room set with 256 lights, 128 decals
/// and 8 probes.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ProceduralDesc {
    pub rooms: u32,
    pub lights: u32,
    /// Share of the lights that are projectors, in percent.
    pub projector_percent: u32,
    pub decals: u32,
    pub probes: u32,
    pub moving_objects: u32,
    pub pillars_per_room: u32,
    pub crates_per_room: u32,
}

impl Default for ProceduralDesc {
    fn default() -> ProceduralDesc {
        ProceduralDesc {
            rooms: 3,
            lights: 256,
            projector_percent: 25,
            decals: 128,
            probes: 8,
            moving_objects: 4,
            pillars_per_room: 4,
            crates_per_room: 8,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KeyframeDesc {
    #[serde(deserialize_with = "finite")]
    pub time: f32,
    #[serde(deserialize_with = "finite3")]
    pub position: [f32; 3],
    #[serde(deserialize_with = "finite3")]
    pub target: [f32; 3],
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObbDesc {
    #[serde(deserialize_with = "finite3")]
    pub center: [f32; 3],
    #[serde(deserialize_with = "finite3")]
    pub half_extents: [f32; 3],
    #[serde(default, deserialize_with = "finite3")]
    pub yaw_pitch_roll_degrees: [f32; 3],
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProjectorDesc {
    #[serde(deserialize_with = "finite3")]
    pub apex: [f32; 3],
    #[serde(deserialize_with = "finite3")]
    pub target: [f32; 3],
    #[serde(default = "up_y", deserialize_with = "finite3")]
    pub up: [f32; 3],
    #[serde(deserialize_with = "finite")]
    pub fov_x_degrees: f32,
    #[serde(deserialize_with = "finite")]
    pub fov_y_degrees: f32,
    #[serde(deserialize_with = "finite")]
    pub range: f32,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum LightShapeDesc {
    Point(ObbDesc),
    Projector(ProjectorDesc),
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LightDesc {
    pub shape: LightShapeDesc,
    #[serde(default = "white", deserialize_with = "finite3")]
    pub color: [f32; 3],
    #[serde(default = "one", deserialize_with = "finite")]
    pub intensity: f32,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DecalDesc {
    pub obb: ObbDesc,
    /// (scale x, scale y, bias x, bias y) of the decal's atlas rectangle.
    #[serde(default = "whole_atlas", deserialize_with = "finite4")]
    pub atlas_scale_bias: [f32; 4],
    #[serde(default)]
    pub sort_order: i32,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProbeDesc {
    #[serde(deserialize_with = "finite3")]
    pub position: [f32; 3],
    pub influence: ObbDesc,
}

fn up_y() -> [f32; 3] {
    [0.0, 1.0, 0.0]
}
fn white() -> [f32; 3] {
    [1.0; 3]
}
fn one() -> f32 {
    1.0
}
fn whole_atlas() -> [f32; 4] {
    [1.0, 1.0, 0.0, 0.0]
}

fn not_finite<E: serde::de::Error>(value: f32) -> E {
    E::custom(format!(
        "expected a finite number, found {value} (NaN, inf and literals beyond f32 range are rejected)"
    ))
}

fn finite<'de, D: Deserializer<'de>>(deserializer: D) -> Result<f32, D::Error> {
    let value = f32::deserialize(deserializer)?;
    if value.is_finite() {
        Ok(value)
    } else {
        Err(not_finite(value))
    }
}

/// One checked element, so the error fires right after the bad element (RON's position then
/// points at it) rather than after the whole tuple.
struct FiniteElement(f32);

impl<'de> Deserialize<'de> for FiniteElement {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<FiniteElement, D::Error> {
        finite(deserializer).map(FiniteElement)
    }
}

fn finite_array<'de, D: Deserializer<'de>, const N: usize>(
    deserializer: D,
) -> Result<[f32; N], D::Error>
where
    [FiniteElement; N]: Deserialize<'de>,
{
    Ok(<[FiniteElement; N]>::deserialize(deserializer)?.map(|element| element.0))
}

fn finite3<'de, D: Deserializer<'de>>(deserializer: D) -> Result<[f32; 3], D::Error> {
    finite_array::<D, 3>(deserializer)
}

fn finite4<'de, D: Deserializer<'de>>(deserializer: D) -> Result<[f32; 4], D::Error> {
    finite_array::<D, 4>(deserializer)
}

fn checked_lens<'de, D: Deserializer<'de>>(deserializer: D) -> Result<LensDesc, D::Error> {
    let lens = LensDesc::deserialize(deserializer)?;
    if lens.near <= 0.0 {
        return Err(D::Error::custom(format!(
            "camera near must be > 0, got near = {}",
            lens.near
        )));
    }
    if lens.near >= lens.far {
        return Err(D::Error::custom(format!(
            "camera near must be less than far, got near = {} >= far = {}",
            lens.near, lens.far
        )));
    }
    if !(lens.fov_y_degrees > 0.0 && lens.fov_y_degrees < 180.0) {
        return Err(D::Error::custom(format!(
            "camera fov_y_degrees must be in (0, 180), got {}",
            lens.fov_y_degrees
        )));
    }
    Ok(lens)
}

/// Parses scene RON; `origin` names the source (a path) in error messages.
pub fn parse_scene_desc(source: &str, origin: &str) -> Result<SceneDesc, SceneError> {
    ron::from_str(source).map_err(|error| SceneError::Parse {
        origin: origin.to_string(),
        line: error.span.start.line,
        column: error.span.start.col,
        message: error.code.to_string(),
    })
}

/// Reads and parses a scene file.
pub fn load_scene_desc(path: &Path) -> Result<SceneDesc, SceneError> {
    parse_scene_desc(&read_scene_source(path)?, &path.display().to_string())
}

/// A scene file's text (for callers that keep it, as a cache key), or why it cannot be read.
pub fn read_scene_source(path: &Path) -> Result<String, SceneError> {
    std::fs::read_to_string(path).map_err(|error| SceneError::Read {
        origin: path.display().to_string(),
        message: error.to_string(),
    })
}

/// Writes a description back as pretty RON (round-trips through [`parse_scene_desc`]).
pub fn scene_desc_to_ron(desc: &SceneDesc) -> String {
    ron::ser::to_string_pretty(desc, ron::ser::PrettyConfig::default())
        .expect("scene descriptions always serialise")
}
