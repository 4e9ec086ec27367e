//! The sweep file (RON): which frame, where the camera stands, and per technique the knob, the
//! values to try and what its reference is. docs/RESULTS.md describes it with an example.

use std::path::{Path, PathBuf};

use miette::{LabeledSpan, NamedSource, miette};
use serde::Deserialize;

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
    /// One sentence for the reader: what breaks and what the frame does about it.
    pub about: String,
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
    pub values: Vec<ron::Value>,
    /// The value the frame ships with (added to `values` when missing).
    pub default: ron::Value,
    /// The param edits that select the technique's reference (with every other technique at its
    /// default).
    pub reference: Vec<Edit>,
    /// Frames the reference renders before it is read (default `settle_frames + measure_frames`):
    /// an accumulating reference needs more.
    #[serde(default)]
    pub reference_frames: Option<u32>,
    /// How the camera reaches each camera position at the measured points.
    #[serde(default)]
    pub motion: Motion,
    /// A resource holding the technique's own term (e.g. `"ssao"`): its first channel is read
    /// too and compared with the reference's, where the final image hides the error.
    #[serde(default)]
    pub term: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Knob {
    pub pass: String,
    pub param: String,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Edit {
    pub pass: String,
    pub param: String,
    pub value: ron::Value,
}

/// The camera during a point's frames. The reference always holds it: a reference is the
/// converged answer for one camera.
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
                let at =
                    fg_graph::error::offset_of(&text, e.span.start.line, e.span.start.col);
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
        spec.check().map_err(|message| miette!("{}: {message}", path.display()))?;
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
            return Err(format!("resolution {w}x{h}: expected 1..=8192 on each side"));
        }
        let mut names = std::collections::HashSet::new();
        for t in &self.techniques {
            if !names.insert(&t.name) {
                return Err(format!("technique '{}' is named twice", t.name));
            }
            if t.passes.is_empty() {
                return Err(format!("technique '{}': `passes` is empty", t.name));
            }
            if t.reference.is_empty() {
                return Err(format!(
                    "technique '{}': `reference` is empty; name the param edits that select its reference",
                    t.name
                ));
            }
            if t.reference_frames == Some(0) {
                return Err(format!("technique '{}': `reference_frames` must be at least 1", t.name));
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
        }
        Ok(())
    }

    /// The frame file: as written, else beside the sweep file's folder (`sweeps/x.ron` naming
    /// `frames/doom.ron` from anywhere).
    pub fn frame_path(&self, spec_path: &Path) -> PathBuf {
        if self.frame.is_absolute() || self.frame.exists() {
            return self.frame.clone();
        }
        let root = spec_path.parent().and_then(Path::parent).unwrap_or(Path::new("."));
        root.join(&self.frame)
    }
}

impl Technique {
    /// The knob's values, the default among them (first when it was missing).
    pub fn values(&self) -> Vec<ron::Value> {
        let mut values = self.values.clone();
        if !values.contains(&self.default) {
            values.insert(0, self.default.clone());
        }
        values
    }
}

/// A RON value as param text. ron's `Value` has no tuples, so a list prints as a tuple: the
/// params that take several numbers (`grid: (16, 8, 24)`) are tuples.
pub fn ron_text(value: &ron::Value) -> String {
    use ron::Value as V;
    match value {
        V::Bool(b) => b.to_string(),
        V::Char(c) => format!("'{c}'"),
        V::String(s) => format!("{s:?}"),
        V::Number(n) => match n {
            ron::Number::F32(f) => float_text(f64::from(f.get())),
            ron::Number::F64(f) => float_text(f.get()),
            other => ron::to_string(other).unwrap_or_default(),
        },
        V::Option(None) | V::Unit => "None".into(),
        V::Option(Some(v)) => format!("Some({})", ron_text(v)),
        V::Seq(items) => format!(
            "({})",
            items.iter().map(ron_text).collect::<Vec<_>>().join(", ")
        ),
        V::Map(map) => format!(
            "({})",
            map.iter()
                .map(|(k, v)| format!("{}: {}", unquoted(k), ron_text(v)))
                .collect::<Vec<_>>()
                .join(", ")
        ),
        V::Bytes(bytes) => format!("{bytes:?}"),
    }
}

fn float_text(f: f64) -> String {
    if f.fract() == 0.0 && f.abs() < 1e15 {
        format!("{f:.1}")
    } else {
        f.to_string()
    }
}

fn unquoted(key: &ron::Value) -> String {
    match key {
        ron::Value::String(s) => s.clone(),
        other => ron_text(other),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn value(text: &str) -> ron::Value {
        ron::from_str(text).unwrap()
    }

    #[test]
    fn values_print_as_the_param_text_a_pass_reads() {
        assert_eq!(ron_text(&value("12")), "12");
        assert_eq!(ron_text(&value("0.5")), "0.5");
        assert_eq!(ron_text(&value("2.0")), "2.0");
        assert_eq!(ron_text(&value("\"reference\"")), "\"reference\"");
        assert_eq!(ron_text(&value("true")), "true");
        assert_eq!(ron_text(&value("(16, 8, 24)")), "(16, 8, 24)");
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
