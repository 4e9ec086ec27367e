//! The frame description: the RON format, as serde types.
//!
//! These types *are* the format (docs/FORMAT.md documents every field); they carry no
//! validation. [`crate::validate`] turns a [`FrameDesc`] into the checked [`crate::Graph`].
//! Unknown fields are refused everywhere, so a typo is an error at its line, not a silent default.

use serde::{Deserialize, Serialize};

/// A whole frame: resources, passes and what the frame must produce.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename = "Frame")]
pub struct FrameDesc {
    /// Shown in dumps and reports.
    pub name: String,
    /// Render resolution in pixels; `Relative` texture sizes scale it.
    #[serde(default = "default_resolution")]
    pub resolution: (u32, u32),
    /// 1: frames run one after another. 2: frame N's tail (async post) may overlap frame N+1.
    #[serde(default = "default_frames_in_flight")]
    pub frames_in_flight: u32,
    /// Culling roots: every pass that (transitively) contributes to one of these is kept.
    #[serde(default)]
    pub outputs: Vec<String>,
    #[serde(default)]
    pub resources: Vec<ResourceDesc>,
    #[serde(default)]
    pub passes: Vec<PassDesc>,
    /// What many passes share, named once (the scene they draw, its clock, agreements between
    /// passes). The compiler carries it to the pass library; it changes no schedule.
    #[serde(default, skip_serializing_if = "InputsDesc::is_default")]
    pub inputs: InputsDesc,
}

/// The frame's shared inputs (docs/FORMAT.md, "inputs"): what every pass that draws the scene
/// must agree on, so it is written once instead of in each pass's `params`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default, rename = "Inputs")]
pub struct InputsDesc {
    /// The scene RON (geometry, lights, probes, camera path, moving objects) the room passes
    /// draw, relative to the working directory or the workspace root. `None`: no pass draws one.
    pub scene: Option<String>,
    /// Overrides of the scene's procedural light and decal counts (tests and sweeps vary them).
    pub lights: Option<u32>,
    pub decals: Option<u32>,
    /// The scene clock: scene frame `f` shows the camera path and the moving objects at
    /// `f * seconds_per_frame` seconds.
    pub seconds_per_frame: f32,
    /// Which pass adds the probes' reflections to the lit colour: the forward opaque pass
    /// (`Forward`) or the deferred composite (`Deferred`). Both read it, so they cannot both add them.
    pub reflections: Reflections,
}

impl Default for InputsDesc {
    fn default() -> Self {
        InputsDesc {
            scene: None,
            lights: None,
            decals: None,
            seconds_per_frame: 1.0 / 30.0,
            reflections: Reflections::Forward,
        }
    }
}

impl InputsDesc {
    pub fn is_default(&self) -> bool {
        *self == InputsDesc::default()
    }
}

/// Where the probes' reflections are added (see [`InputsDesc::reflections`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Reflections {
    /// The forward opaque pass adds them; a deferred composite must not.
    #[default]
    Forward,
    /// The deferred composite adds them (after SSR); the opaque pass leaves them out.
    Deferred,
}

pub fn default_resolution() -> (u32, u32) {
    (1920, 1080)
}

pub fn default_frames_in_flight() -> u32 {
    1
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum ResourceDesc {
    Texture(TextureDesc),
    Buffer(BufferDesc),
}

impl ResourceDesc {
    pub fn name(&self) -> &str {
        match self {
            ResourceDesc::Texture(t) => &t.name,
            ResourceDesc::Buffer(b) => &b.name,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename = "Texture")]
pub struct TextureDesc {
    pub name: String,
    /// A wgpu texture format name: `"rgba16float"`, `"depth32float"`, `"Rg16Float"` (case and `-`/`_` ignored).
    pub format: String,
    #[serde(default)]
    pub size: SizeDesc,
    #[serde(default = "one")]
    pub mips: u32,
    #[serde(default = "one")]
    pub layers: u32,
    #[serde(default)]
    pub lifetime: Lifetime,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename = "Buffer")]
pub struct BufferDesc {
    pub name: String,
    pub bytes: u64,
    #[serde(default)]
    pub lifetime: Lifetime,
}

fn one() -> u32 {
    1
}

/// Texture size: fixed pixels, or a scale of the frame's `resolution` (rounded up, at least 1).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum SizeDesc {
    Absolute(u32, u32),
    Relative(f32),
}

impl Default for SizeDesc {
    fn default() -> Self {
        SizeDesc::Relative(1.0)
    }
}

/// How long a resource's contents live. See the `Lifetime` section of the IR docs in [`crate::graph`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Lifetime {
    /// Lives within one frame; one instance per frame; may share memory with other transients.
    #[default]
    Transient,
    /// Survives across frames (a cached shadow atlas); one instance.
    Persistent,
    /// A ping-pong pair: frame f writes copy `f % 2` and may read last frame's copy.
    History,
    /// Owned outside the graph (the backbuffer); one instance.
    Imported,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename = "Pass")]
pub struct PassDesc {
    pub name: String,
    /// Which pass-library implementation runs this pass.
    pub kind: String,
    #[serde(default)]
    pub queue: Queue,
    #[serde(default)]
    pub reads: Vec<AccessDesc>,
    #[serde(default)]
    pub writes: Vec<AccessDesc>,
    /// Free-form parameters for the pass implementation; kept as written.
    #[serde(default)]
    pub params: Option<ron::Value>,
    /// Keep the pass even when nothing consumes what it writes.
    #[serde(default)]
    pub side_effect: bool,
}

#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize,
)]
pub enum Queue {
    #[default]
    Graphics,
    AsyncCompute,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename = "Access")]
pub struct AccessDesc {
    pub resource: String,
    pub usage: Usage,
    /// `(base, count)` of the mips accessed; all mips when absent.
    #[serde(default)]
    pub mips: Option<(u32, u32)>,
    /// `(base, count)` of the array layers accessed; all layers when absent.
    #[serde(default)]
    pub layers: Option<(u32, u32)>,
    /// Read last frame's copy of a `History` resource.
    #[serde(default)]
    pub previous: bool,
}

/// How a pass uses a resource. The JSON schedule spells these in snake_case.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Usage {
    Sampled,
    StorageRead,
    StorageWrite,
    StorageReadWrite,
    ColorAttachment,
    DepthWrite,
    DepthRead,
    Uniform,
    Vertex,
    Index,
    Indirect,
    CopySrc,
    CopyDst,
    Present,
}
