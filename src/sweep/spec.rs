//! The sweep file (RON): which frame, where the camera stands, and per technique the knob, the
//! values to try and what its reference is. docs/RESULTS.md describes it with an example.

use std::path::{Path, PathBuf};

use fg_passes::MIN_SCALE;
use miette::{LabeledSpan, NamedSource, miette};
use serde::Deserialize;

/// A RON value kept as written (`12`, `"reference"`, `(16, 8, 24)`, `StorageRead`): it goes
/// into the frame's text as it is.
pub type RonText = Box<ron::value::RawValue>;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, rename = "Sweep")]
pub struct Spec {
    /// The frame description every point starts from (relative to the sweep file's folder's
    /// parent when it is not found as written, so `sweeps/quick.ron` can name `frames/doom.ron`).
    pub frame: PathBuf,
    /// Render resolution of every point.
    pub resolution: (u32, u32),
    /// Scene frames (positions along the camera path) each point is measured at.
    pub cameras: Vec<u64>,
    /// Frames rendered before the measured ones: caches fill, TAA's history settles.
    pub settle_frames: u32,
    /// Frames whose GPU times are averaged; the image is the last one's.
    pub measure_frames: u32,
    pub techniques: Vec<Technique>,
    /// Where a technique is known to break: its default and its reference, both under the case's
    /// edits, side by side.
    #[serde(default)]
    pub cases: Vec<Case>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, rename = "Case")]
pub struct Case {
    pub name: String,
    /// The technique whose default and reference are compared (by name).
    pub technique: String,
    /// What makes it break (a faster camera, a thinner object), applied to both.
    #[serde(default)]
    pub edits: Vec<Edit>,
    /// Cameras instead of the sweep's.
    #[serde(default)]
    pub cameras: Option<Vec<u64>>,
    /// The render scale of each of the default's frames in turn (dynamic resolution changing
    /// scale between frames); the reference renders at 1. Empty: the technique's own scale.
    #[serde(default)]
    pub scales: Vec<f32>,
    /// One sentence for the reader: what breaks and what the frame does about it.
    pub about: String,
    /// The FLIP mean against the reference the case is held under (at this sweep's resolution
    /// and cameras): `fgc sweep` fails when the case measures above it.
    #[serde(default)]
    pub bound: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, rename = "Technique")]
pub struct Technique {
    /// The chart's and the CSV's name for it.
    pub name: String,
    /// The passes whose GPU time is the technique's cost.
    pub passes: Vec<String>,
    /// The param of one pass the sweep varies.
    pub knob: Knob,
    /// The values tried, as RON values (a list `[a, b]` is written as the tuple `(a, b)`).
    pub values: Vec<RonText>,
    /// The value the frame ships with (added to `values` when missing).
    pub default: RonText,
    /// The param edits that select the technique's reference (with every other technique at its
    /// default).
    pub reference: Vec<Edit>,
    /// Accesses the reference mode reads beyond production's, added after a pass's declared
    /// reads in the reference's frame (a mode that binds more than production declares).
    #[serde(default)]
    pub reference_reads: Vec<ExtraRead>,
    /// Resource fields the reference needs changed (e.g. a full-size target), as
    /// `(resource: "bloom", field: "size", value: Relative(1.0))`.
    #[serde(default)]
    pub reference_resources: Vec<ResourceEdit>,
    /// Resources the reference's frame adds, as RON items (`Texture(name: .., format: ..)`):
    /// a target of its own where production works in place.
    #[serde(default)]
    pub reference_new_resources: Vec<RonText>,
    /// Accesses the reference's frame points at another resource, as `(pass: "glass", from:
    /// "hdr", to: "glass_out")`; made before `reference_reads` are added.
    #[serde(default)]
    pub reference_renames: Vec<Rename>,
    /// Frames the reference renders before it is read (default: as many as the technique's
    /// points, its `settle_frames` or the sweep's plus `measure_frames`): an accumulating
    /// reference needs more.
    #[serde(default)]
    pub reference_frames: Option<u32>,
    /// Frames each point settles before it is measured, instead of the sweep's (TAA's history
    /// takes a few dozen).
    #[serde(default)]
    pub settle_frames: Option<u32>,
    /// How the camera reaches each camera position at the measured points.
    #[serde(default)]
    pub motion: Motion,
    /// How it reaches it in the reference's frames (default held): `Moving` where the reference
    /// is exact frame by frame and only the technique should differ from it under motion (ray
    /// traced shadows against cached tiles, with TAA's history the same in both).
    #[serde(default)]
    pub reference_motion: Motion,
    /// Another technique of the sweep whose points this chart draws too (the fixed settings an
    /// adaptive rule replaces, measured against the same reference).
    #[serde(default)]
    pub against: Option<String>,
    /// The reference's answer is computed outside `passes` (shadows ray traced in the opaque
    /// pass while the cost is the shadow pass's): its row gets no time, so it neither sits on
    /// the front nor beats the points at a cost it does not have.
    #[serde(default)]
    pub untimed_reference: bool,
    /// A resource holding the technique's own term (e.g. `"ssao"`): its first channel is read
    /// too and compared with the reference's, where the final image hides the error.
    #[serde(default)]
    pub term: Option<String>,
    /// Edits every point of the technique starts from, the reference's too: for a knob that
    /// only acts in a mode the frame does not ship (`ggx_samples` under `filter: "ggx"`).
    #[serde(default)]
    pub with: Vec<Edit>,
    /// Resource fields every point's frame sets, the reference's too: buffers big enough for
    /// the largest value the knob tries (a finer cluster grid).
    #[serde(default)]
    pub resources: Vec<ResourceEdit>,
    /// Which frames' time is the technique's cost.
    #[serde(default)]
    pub cost: Cost,
}

/// A pass that works once (probe capture, decal bake) costs nothing in steady frames: its cost
/// is its first frame.
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
pub enum Cost {
    /// The mean of the measured frames.
    #[default]
    Steady,
    /// The executor's first frame (at the first camera), when once-only work runs.
    FirstFrame,
}

/// What a technique varies: a param of one pass, `(pass: "ssao", param: "samples")`, or with no
/// pass the executor's dynamic-resolution scale, `(param: "render_scale")` (`fgc run --scale`).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Knob {
    #[serde(default)]
    pub pass: Option<String>,
    pub param: String,
}

/// The knob without a pass: the share of the output the passes before TAA render.
pub const RENDER_SCALE: &str = "render_scale";

impl Knob {
    /// Whether the knob is the render scale rather than a pass param.
    pub fn is_render_scale(&self) -> bool {
        self.pass.is_none()
    }

    /// `pass.param`, or `render_scale`: the CSV's and the charts' name for it.
    pub fn name(&self) -> String {
        match &self.pass {
            Some(pass) => format!("{pass}.{}", self.param),
            None => self.param.clone(),
        }
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Edit {
    /// The pass whose param `param` the edit sets (with `param`; without `input`).
    #[serde(default)]
    pub pass: Option<String>,
    #[serde(default)]
    pub param: Option<String>,
    /// A field of the frame's `inputs` (`scene`, `seconds_per_frame`, ...) the edit sets instead.
    #[serde(default)]
    pub input: Option<String>,
    pub value: RonText,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ResourceEdit {
    pub resource: String,
    pub field: String,
    pub value: RonText,
}

/// A pass's accesses of resource `from` made to name `to`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Rename {
    pub pass: String,
    pub from: String,
    pub to: String,
}

/// One access added to a pass's reads, e.g. `(pass: "particles", read: (resource:
/// "light_data", usage: StorageRead))`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExtraRead {
    pub pass: String,
    pub read: RonText,
}

/// The camera during a point's frames. The reference holds it unless its technique says
/// `reference_motion: Moving`: a reference is the converged answer for one camera.
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
pub enum Motion {
    /// Every frame shows the camera position.
    #[default]
    Held,
    /// The camera moves along its path and reaches the position at the last frame (TAA under
    /// motion).
    Moving,
}

impl Spec {
    /// Reads and checks a sweep file; errors point at its line and column.
    pub fn load(path: &Path) -> miette::Result<Spec> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| miette!("cannot read sweep file {}: {e}", path.display()))?;
        let named = || NamedSource::new(path.display().to_string(), text.clone());
        let spec: Spec = fg_graph::parse::ron_options()
            .from_str(&text)
            .map_err(|e| {
                let at = fg_graph::error::offset_of(&text, e.span.start.line, e.span.start.col);
                miette!(
                    labels = vec![LabeledSpan::at(at..at, "here")],
                    help = "docs/RESULTS.md shows a sweep file field by field",
                    "{}:{}:{}: {}",
                    path.display(),
                    e.span.start.line,
                    e.span.start.col,
                    e.code
                )
                .with_source_code(named())
            })?;
        spec.check()
            .map_err(|message| miette!("{}: {message}", path.display()))?;
        Ok(spec)
    }

    fn check(&self) -> Result<(), String> {
        if self.cameras.is_empty() {
            return Err("`cameras` is empty: name at least one scene frame".into());
        }
        if self.measure_frames == 0 {
            return Err("`measure_frames` must be at least 1".into());
        }
        let (w, h) = self.resolution;
        if !(1..=8192).contains(&w) || !(1..=8192).contains(&h) {
            return Err(format!(
                "resolution {w}x{h}: expected 1..=8192 on each side"
            ));
        }
        let mut names = std::collections::HashSet::new();
        for t in &self.techniques {
            if !names.insert(&t.name) {
                return Err(format!("technique '{}' is named twice", t.name));
            }
            if t.passes.is_empty() {
                return Err(format!("technique '{}': `passes` is empty", t.name));
            }
            if t.knob.is_render_scale() {
                if t.knob.param != RENDER_SCALE {
                    return Err(format!(
                        "technique '{}': knob `(param: \"{}\")` names no pass; the only knob \
                         without one is `(param: \"{RENDER_SCALE}\")`",
                        t.name, t.knob.param
                    ));
                }
                for value in t.values() {
                    let text = ron_text(&value);
                    if !text
                        .parse::<f32>()
                        .is_ok_and(|s| (MIN_SCALE..=1.0).contains(&s))
                    {
                        return Err(format!(
                            "technique '{}': render scale {text}: expected a number in [{MIN_SCALE}, 1]",
                            t.name
                        ));
                    }
                }
            } else if t.reference.is_empty() {
                return Err(format!(
                    "technique '{}': `reference` is empty; name the param edits that select its reference",
                    t.name
                ));
            }
            let frames = t.settle_frames.unwrap_or(self.settle_frames) + self.measure_frames;
            let moving_frames = match (t.motion, t.reference_motion) {
                (_, Motion::Moving) => frames.max(t.reference_frames.unwrap_or(frames)),
                (Motion::Moving, Motion::Held) => frames,
                (Motion::Held, Motion::Held) => 0,
            };
            if let Some(camera) = self.cameras.iter().min()
                && moving_frames > 0
                && *camera + 1 < u64::from(moving_frames)
            {
                return Err(format!(
                    "technique '{}' moves the camera into place over {frames} frames, so it cannot \
                     reach camera {camera}: make every camera at least {} or settle fewer frames",
                    t.name,
                    moving_frames - 1
                ));
            }
            if let Some(other) = &t.against
                && (other == &t.name || !self.techniques.iter().any(|o| &o.name == other))
            {
                return Err(format!(
                    "technique '{}': `against: \"{other}\"` names no other technique of this sweep",
                    t.name
                ));
            }
            if t.reference_frames == Some(0) {
                return Err(format!(
                    "technique '{}': `reference_frames` must be at least 1",
                    t.name
                ));
            }
        }
        for case in &self.cases {
            if !self.techniques.iter().any(|t| t.name == case.technique) {
                return Err(format!(
                    "case '{}': no technique '{}' in this sweep",
                    case.name, case.technique
                ));
            }
            if case.cameras.as_ref().is_some_and(Vec::is_empty) {
                return Err(format!("case '{}': `cameras` is empty", case.name));
            }
            if let Some(scale) = case.scales.iter().find(|s| !(MIN_SCALE..=1.0).contains(*s)) {
                return Err(format!(
                    "case '{}': render scale {scale}: expected [{MIN_SCALE}, 1]",
                    case.name
                ));
            }
        }
        Ok(())
    }

    /// The frame file: as written, else beside the sweep file's folder (`sweeps/x.ron` naming
    /// `frames/doom.ron` from anywhere).
    pub fn frame_path(&self, spec_path: &Path) -> PathBuf {
        if self.frame.is_absolute() || self.frame.exists() {
            return self.frame.clone();
        }
        let root = spec_path
            .parent()
            .and_then(Path::parent)
            .unwrap_or(Path::new("."));
        root.join(&self.frame)
    }
}

impl Technique {
    /// The render scale its default runs at: the default's value for a `render_scale` knob,
    /// else 1.
    pub fn default_scale(&self) -> f32 {
        match self.knob.is_render_scale() {
            true => ron_text(&self.default).parse().unwrap_or(1.0),
            false => 1.0,
        }
    }

    /// The knob's values, the default among them (first when it was missing; values are
    /// compared as written).
    pub fn values(&self) -> Vec<RonText> {
        let mut values = self.values.clone();
        if !values
            .iter()
            .any(|v| ron_text(v) == ron_text(&self.default))
        {
            values.insert(0, self.default.clone());
        }
        values
    }
}

/// A value's RON text, trimmed.
pub fn ron_text(value: &RonText) -> String {
    value.trim().get_ron().to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn value(text: &str) -> RonText {
        ron::from_str(text).unwrap()
    }

    #[test]
    fn values_keep_the_text_they_were_written_with() {
        for text in [
            "12",
            "0.5",
            "\"reference\"",
            "true",
            "(16, 8, 24)",
            "(file: \"a.ron\")",
        ] {
            assert_eq!(ron_text(&value(text)), text);
        }
        assert_eq!(
            ron_text(&value(" (resource: \"a\", usage: StorageRead) ")),
            "(resource: \"a\", usage: StorageRead)"
        );
    }

    #[test]
    fn a_moving_camera_must_have_room_to_move_into_place() {
        let spec = |camera: u32| {
            format!(
                r#"Sweep(frame: "f.ron", resolution: (64, 36), cameras: [{camera}], settle_frames: 6,
                   measure_frames: 4, techniques: [Technique(name: "taa", passes: ["taa"],
                   knob: (pass: "taa", param: "blend"), values: [], default: 0.1,
                   reference: [(pass: "taa", param: "mode", value: "accumulate")], motion: Moving)])"#
            )
        };
        let check = |camera| {
            fg_graph::parse::ron_options()
                .from_str::<Spec>(&spec(camera))
                .unwrap()
                .check()
        };
        assert_eq!(check(9), Ok(()));
        let error = check(8).unwrap_err();
        assert!(
            error.contains("cannot reach camera 8: make every camera at least 9"),
            "{error}"
        );
    }

    #[test]
    fn a_moving_reference_and_a_chart_against_another_technique_are_checked() {
        let spec = |extra: &str| {
            format!(
                r#"Sweep(frame: "f.ron", resolution: (64, 36), cameras: [5], settle_frames: 2,
                   measure_frames: 2, techniques: [Technique(name: "lod", passes: ["shadows"],
                   knob: (pass: "shadows", param: "lod_distance"), values: [], default: 4.0,
                   reference: [(pass: "opaque", param: "shadows", value: "ray_traced_all")]{extra}),
                   Technique(name: "tile", passes: ["shadows"], knob: (pass: "shadows", param:
                   "tile"), values: [], default: 256, reference: [(pass: "opaque", param:
                   "shadows", value: "ray_traced_all")])])"#
            )
        };
        let check = |extra: &str| {
            fg_graph::parse::ron_options()
                .from_str::<Spec>(&spec(extra))
                .unwrap()
                .check()
        };
        assert_eq!(
            check(r#", motion: Moving, reference_motion: Moving, against: "tile""#),
            Ok(())
        );
        // The reference's 8 frames moving into camera 5 do not fit.
        let error = check(", reference_motion: Moving, reference_frames: 8").unwrap_err();
        assert!(error.contains("make every camera at least 7"), "{error}");
        for against in ["lod", "tiles"] {
            let error = check(&format!(r#", against: "{against}""#)).unwrap_err();
            assert!(error.contains("names no other technique"), "{error}");
        }
    }

    #[test]
    fn a_knob_without_a_pass_is_the_render_scale_in_its_range() {
        let spec = |param: &str, values: &str| {
            format!(
                r#"Sweep(frame: "f.ron", resolution: (64, 36), cameras: [0], settle_frames: 1,
                   measure_frames: 1, techniques: [Technique(name: "dynres", passes: ["opaque"],
                   knob: (param: "{param}"), values: {values}, default: 1.0, reference: [])],
                   cases: [Case(name: "switching", technique: "dynres", scales: [1.0, 0.5],
                   about: "")])"#
            )
        };
        let check = |param: &str, values: &str| {
            fg_graph::parse::ron_options()
                .from_str::<Spec>(&spec(param, values))
                .unwrap()
                .check()
        };
        assert_eq!(check("render_scale", "[0.5, 0.75]"), Ok(()));
        let error = check("render_scale", "[0.25]").unwrap_err();
        assert!(
            error.contains("render scale 0.25: expected a number in [0.5, 1]"),
            "{error}"
        );
        let error = check("blend", "[0.5]").unwrap_err();
        assert!(error.contains("the only knob without one is"), "{error}");
        let spec: Spec = fg_graph::parse::ron_options()
            .from_str(&spec("render_scale", "[0.5]"))
            .unwrap();
        assert_eq!(spec.techniques[0].knob.name(), "render_scale");
        assert_eq!(spec.techniques[0].default_scale(), 1.0);
        assert_eq!(spec.cases[0].scales, [1.0, 0.5]);
    }

    #[test]
    fn the_default_joins_the_values_when_missing() {
        let spec: Technique = fg_graph::parse::ron_options()
            .from_str(
                r#"Technique(name: "ssao", passes: ["ssao"], knob: (pass: "ssao", param: "samples"),
                   values: [4, 8], default: 12, reference: [(pass: "ssao", param: "mode", value: "reference")])"#,
            )
            .unwrap();
        assert_eq!(
            spec.values().iter().map(ron_text).collect::<Vec<_>>(),
            ["12", "4", "8"]
        );
        assert_eq!(spec.motion, Motion::Held);
    }
}
