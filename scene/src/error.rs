//! What is wrong with a scene, and where: a mistake in a scene file carries the file's name and
//! text and the byte span of the value, so it renders as a miette snippet like frame errors do;
//! `Display` gives the plain `file:line:column: message` line.

use miette::{Diagnostic, LabeledSpan, NamedSource, SourceSpan};
use std::fmt;
use std::ops::Range;
use std::sync::Arc;
use thiserror::Error;

/// Where every scene error sends the reader.
pub const HELP: &str = "docs/SCENE.md lists every field of a scene file, its range and default";

#[derive(Clone, Debug, Error, PartialEq)]
pub enum SceneError {
    /// A mistake at a place in a scene file (also: the file does not parse).
    #[error("{origin}:{line}:{column}: {message}")]
    Parse {
        origin: String,
        line: usize,
        column: usize,
        message: String,
        /// Byte span of the value in `text`.
        span: Range<usize>,
        /// The file's text, for the snippet.
        text: Arc<String>,
    },
    #[error("{origin}: cannot read the scene file: {message}")]
    Read { origin: String, message: String },
    /// A description built in code, which has no file to point into.
    #[error("{what}: {message}")]
    Invalid { what: String, message: String },
}

impl SceneError {
    /// A parse error of `text` (read from `origin`) from RON's span of it.
    pub fn from_ron(origin: &str, text: &str, error: &ron::error::SpannedError) -> SceneError {
        let start = offset_of(text, error.span.start.line, error.span.start.col);
        let end = offset_of(text, error.span.end.line, error.span.end.col).max(start);
        SceneError::Parse {
            origin: origin.to_string(),
            line: error.span.start.line,
            column: error.span.start.col,
            message: error.code.to_string(),
            span: start..end,
            text: Arc::new(text.to_string()),
        }
    }

    /// The error as a miette report, with the scene file's snippet when it has one; `asked_by`
    /// (which frame and pass loaded the scene) goes into its help.
    pub fn report(&self, asked_by: Option<&str>) -> miette::Report {
        let help = match asked_by {
            Some(asked_by) => format!("{asked_by}\n{HELP}"),
            None => HELP.to_string(),
        };
        let diagnostic = Located {
            message: self.to_string(),
            span: match self {
                SceneError::Parse { span, .. } => Some(span.clone()),
                _ => None,
            },
            help,
        };
        match self {
            SceneError::Parse { origin, text, .. } => miette::Report::new(diagnostic)
                .with_source_code(NamedSource::new(origin, text.as_str().to_owned())),
            _ => miette::Report::new(diagnostic),
        }
    }
}

/// [`SceneError::report`]'s diagnostic.
#[derive(Debug)]
struct Located {
    message: String,
    span: Option<Range<usize>>,
    help: String,
}

impl fmt::Display for Located {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for Located {}

impl Diagnostic for Located {
    fn help<'a>(&'a self) -> Option<Box<dyn fmt::Display + 'a>> {
        Some(Box::new(&self.help))
    }

    fn labels(&self) -> Option<Box<dyn Iterator<Item = LabeledSpan> + '_>> {
        let span = self.span.clone()?;
        let label = LabeledSpan::new_primary_with_span(Some("here".into()), SourceSpan::from(span));
        Some(Box::new(std::iter::once(label)))
    }
}

/// Byte offset of 1-based `line`, `col` (in characters), clamped to the text.
fn offset_of(text: &str, line: usize, col: usize) -> usize {
    let mut offset = 0;
    for (index, line_text) in text.split_inclusive('\n').enumerate() {
        if index + 1 == line {
            return offset
                + line_text
                    .char_indices()
                    .nth(col.saturating_sub(1))
                    .map_or(line_text.len(), |(byte, _)| byte);
        }
        offset += line_text.len();
    }
    text.len()
}
