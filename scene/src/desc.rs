//! The scene format: RON text -> [`SceneDesc`] (serde types, the format and nothing else).
//! [`crate::procedural::build_scene`] turns a description into a runtime [`crate::scene::Scene`].
//!
//! Every value is checked while parsing (docs/SCENE.md gives each range), so a `NaN`, an
//! overflowing literal (`1e99` in an f32), a count past what the frame can use
//! ([`crate::limits`]), a negative extent or a camera looking straight up is reported by RON with
//! the line and column where it stands, never later as a NaN light or a 10 GB allocation.
//! Unknown fields are errors.

use serde::de::{Deserializer, Error as _};
use serde::{Deserialize, Serialize};
use std::path::Path;

use crate::camera::Camera;
use crate::limits;
use glam::Vec3;

pub use crate::error::SceneError;

/// A whole scene file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneDesc {
    pub name: String,
    /// Seed of the procedural builder: one seed, one scene, on every machine.
    #[serde(default)]
    pub seed: u64,
    #[serde(deserialize_with = "limits::checked")]
    pub camera: LensDesc,
    /// The generated level; `None` for a scene made only of the explicit lists below.
    #[serde(default)]
    pub procedural: Option<ProceduralDesc>,
    /// Camera keyframes; empty means the procedural walk through the rooms.
    #[serde(default, deserialize_with = "limits::keyframes")]
    pub camera_path: Vec<KeyframeDesc>,
    /// Explicit items, added after the procedural ones.
    #[serde(default, deserialize_with = "limits::lights")]
    pub lights: Vec<LightDesc>,
    #[serde(default, deserialize_with = "limits::decals")]
    pub decals: Vec<DecalDesc>,
    #[serde(default, deserialize_with = "limits::probes")]
    pub probes: Vec<ProbeDesc>,
    /// Particle emitters (crate::effects); none in older files.
    #[serde(default, deserialize_with = "limits::emitters")]
    pub emitters: Vec<crate::effects::EmitterDesc>,
    /// Rough glass panes (crate::effects); none in older files.
    #[serde(default, deserialize_with = "limits::glass")]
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
    #[serde(deserialize_with = "limits::rooms")]
    pub rooms: u32,
    #[serde(deserialize_with = "limits::procedural_lights")]
    pub lights: u32,
    /// Share of the lights that are projectors, in percent.
    #[serde(deserialize_with = "limits::projector_percent")]
    pub projector_percent: u32,
    #[serde(deserialize_with = "limits::procedural_decals")]
    pub decals: u32,
    #[serde(deserialize_with = "limits::procedural_probes")]
    pub probes: u32,
    #[serde(deserialize_with = "limits::moving_objects")]
    pub moving_objects: u32,
    #[serde(deserialize_with = "limits::pillars_per_room")]
    pub pillars_per_room: u32,
    #[serde(deserialize_with = "limits::crates_per_room")]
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
    Point(#[serde(deserialize_with = "limits::checked")] ObbDesc),
    Projector(#[serde(deserialize_with = "limits::checked")] ProjectorDesc),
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
    #[serde(deserialize_with = "limits::checked")]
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
    #[serde(deserialize_with = "limits::checked")]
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

/// A number of the format (finite, within [`limits::MAX_MAGNITUDE`]), refused at its position.
pub(crate) fn finite<'de, D: Deserializer<'de>>(deserializer: D) -> Result<f32, D::Error> {
    let value = f32::deserialize(deserializer)?;
    limits::check_number(value).map_err(D::Error::custom)?;
    Ok(value)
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

pub(crate) fn finite2<'de, D: Deserializer<'de>>(deserializer: D) -> Result<[f32; 2], D::Error> {
    finite_array::<D, 2>(deserializer)
}

pub(crate) fn finite3<'de, D: Deserializer<'de>>(deserializer: D) -> Result<[f32; 3], D::Error> {
    finite_array::<D, 3>(deserializer)
}

pub(crate) fn finite4<'de, D: Deserializer<'de>>(deserializer: D) -> Result<[f32; 4], D::Error> {
    finite_array::<D, 4>(deserializer)
}

impl limits::Checked for LensDesc {
    fn check(&self) -> Result<(), String> {
        if self.near <= 0.0 {
            return Err(format!("camera near must be > 0, got near = {}", self.near));
        }
        if self.near >= self.far {
            return Err(format!(
                "camera near must be less than far, got near = {} >= far = {}",
                self.near, self.far
            ));
        }
        limits::angle("camera fov_y_degrees", self.fov_y_degrees)
    }
}

impl limits::Checked for KeyframeDesc {
    fn check(&self) -> Result<(), String> {
        // The camera's own test, so every keyframe makes a camera (crate::camera).
        let (position, target) = (Vec3::from(self.position), Vec3::from(self.target));
        Camera::new(position, target, Vec3::Y, 60.0, 1.0, 1.0, 2.0)
            .map(|_| ())
            .map_err(|_| {
                format!(
                    "camera_path keyframe at time {}: target must differ from position and not lie straight above or below it",
                    self.time
                )
            })
    }
}

impl limits::Checked for ObbDesc {
    fn check(&self) -> Result<(), String> {
        if self.half_extents.iter().any(|extent| *extent < 0.0) {
            return Err(format!(
                "half_extents must be >= 0, got {:?}",
                self.half_extents
            ));
        }
        Ok(())
    }
}

impl limits::Checked for ProjectorDesc {
    fn check(&self) -> Result<(), String> {
        limits::angle("fov_x_degrees", self.fov_x_degrees)?;
        limits::angle("fov_y_degrees", self.fov_y_degrees)?;
        if self.range < 0.0 {
            return Err(format!("range must be >= 0, got {}", self.range));
        }
        let forward = (Vec3::from(self.target) - Vec3::from(self.apex)).normalize_or_zero();
        if forward == Vec3::ZERO
            || Vec3::from(self.up).cross(forward).normalize_or_zero() == Vec3::ZERO
        {
            return Err("target must differ from apex and not lie along up".to_string());
        }
        Ok(())
    }
}

impl limits::Checked for LightDesc {
    fn check(&self) -> Result<(), String> {
        match &self.shape {
            LightShapeDesc::Point(obb) => obb.check(),
            LightShapeDesc::Projector(projector) => projector.check(),
        }
    }
}

impl limits::Checked for DecalDesc {
    fn check(&self) -> Result<(), String> {
        self.obb.check()
    }
}

impl limits::Checked for ProbeDesc {
    fn check(&self) -> Result<(), String> {
        self.influence.check()
    }
}

/// Parses scene RON; `origin` names the source (a path) in error messages.
pub fn parse_scene_desc(source: &str, origin: &str) -> Result<SceneDesc, SceneError> {
    ron::from_str(source).map_err(|error| SceneError::from_ron(origin, source, &error))
}

/// Parses and builds a scene file's text: the scene, or an error at a line of `source`.
pub fn load_scene(source: &str, origin: &str) -> Result<crate::scene::Scene, SceneError> {
    crate::procedural::build_scene(&parse_scene_desc(source, origin)?)
}

/// Reads and parses a scene file.
pub fn load_scene_desc(path: &Path) -> Result<SceneDesc, SceneError> {
    parse_scene_desc(&read_scene_source(path)?, &path.display().to_string())
}

/// A scene file's text (for callers that keep it, as a cache key), or why it cannot be read;
/// a file over [`limits::MAX_FILE_BYTES`] is refused before it is read.
pub fn read_scene_source(path: &Path) -> Result<String, SceneError> {
    let read_error = |message: String| SceneError::Read {
        origin: path.display().to_string(),
        message,
    };
    let bytes = std::fs::metadata(path)
        .map_err(|e| read_error(e.to_string()))?
        .len();
    if bytes > limits::MAX_FILE_BYTES {
        return Err(read_error(format!(
            "it has {bytes} bytes, more than the {} a scene file may have (the longest lists take half that)",
            limits::MAX_FILE_BYTES
        )));
    }
    std::fs::read_to_string(path).map_err(|e| read_error(e.to_string()))
}

/// Writes a description back as pretty RON (round-trips through [`parse_scene_desc`]).
pub fn scene_desc_to_ron(desc: &SceneDesc) -> String {
    ron::ser::to_string_pretty(desc, ron::ser::PrettyConfig::default())
        .expect("scene descriptions always serialise")
}
