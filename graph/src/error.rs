//! Errors in a frame description: what is wrong, where (byte spans into the file), and what would be right.
//!
//! Every error carries the spans it is about, the first one primary; a duplicate points at both
//! definitions, a cycle at every pass on it. [`FrameErrors`] bundles them with the file for
//! miette's snippet rendering; [`FrameErrors::plain`] gives `file:line:column: message` lines
//! for logs and tests.

use std::fmt;
use std::sync::Arc;

use miette::{Diagnostic, LabeledSpan, NamedSource, SourceSpan};

use crate::graph::Span;

/// What kind of mistake an error reports; tests match on this rather than on wording.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ErrorKind {
    Syntax,
    UnknownField,
    UnknownVariant,
    MissingField,
    DuplicateName,
    UnknownResource,
    UnknownFormat,
    BadSize,
    BadRange,
    UsageMismatch,
    WrongDirection,
    QueueMismatch,
    OverlappingAccess,
    ReadBeforeWrite,
    PreviousOfNonHistory,
    HistoryNeverWritten,
    PersistentNeverWritten,
    /// Not an error: a read whose version changed when reads began to see the writer declared
    /// before them (`fgc check` prints it as a note).
    VersionChanged,
    Cycle,
    DeclarationOrder,
    OutputNeverWritten,
    BadFrame,
    /// A pass param the format moved to the frame's `inputs` (`scene`, `deferred_reflections`).
    MovedToInputs,
    /// A memory model (`--memory-model`) without an entry for a resource the frame uses.
    MemoryModel,
}

/// One mistake in a frame description.
#[derive(Clone, Debug, PartialEq)]
pub struct GraphError {
    pub kind: ErrorKind,
    pub message: String,
    /// Where, primary first, each with a short label.
    pub labels: Vec<(Span, String)>,
    pub help: Option<String>,
}

impl GraphError {
    pub fn new(kind: ErrorKind, message: impl Into<String>) -> Self {
        GraphError {
            kind,
            message: message.into(),
            labels: Vec::new(),
            help: None,
        }
    }

    pub fn at(mut self, span: Span, label: impl Into<String>) -> Self {
        self.labels.push((span, label.into()));
        self
    }

    pub fn help(mut self, help: impl Into<String>) -> Self {
        self.help = Some(help.into());
        self
    }

    /// The primary span, if any.
    pub fn span(&self) -> Option<Span> {
        self.labels.first().map(|(s, _)| s.clone())
    }

    /// 1-based line and column of the primary span in `source`.
    pub fn line_col(&self, source: &str) -> Option<(usize, usize)> {
        self.span().map(|s| line_col(source, s.start))
    }
}

impl fmt::Display for GraphError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for GraphError {}

impl Diagnostic for GraphError {
    fn help<'a>(&'a self) -> Option<Box<dyn fmt::Display + 'a>> {
        self.help
            .as_ref()
            .map(|h| Box::new(h) as Box<dyn fmt::Display>)
    }

    fn labels(&self) -> Option<Box<dyn Iterator<Item = LabeledSpan> + '_>> {
        if self.labels.is_empty() {
            return None;
        }
        Some(Box::new(self.labels.iter().enumerate().map(
            |(i, (span, label))| {
                let span = SourceSpan::from(span.start..span.end.max(span.start));
                if i == 0 {
                    LabeledSpan::new_primary_with_span(Some(label.clone()), span)
                } else {
                    LabeledSpan::new_with_span(Some(label.clone()), span)
                }
            },
        )))
    }
}

/// All the errors of one frame description, with the file they are in.
#[derive(Debug, Clone)]
pub struct FrameErrors {
    pub path: String,
    pub source: Arc<String>,
    pub errors: Vec<GraphError>,
}

impl FrameErrors {
    /// `file:line:column: message` per error, with help lines indented below.
    pub fn plain(&self) -> String {
        let mut out = String::new();
        for error in &self.errors {
            match error.line_col(&self.source) {
                Some((line, col)) => {
                    out.push_str(&format!("{}:{line}:{col}: {}\n", self.path, error.message))
                }
                None => out.push_str(&format!("{}: {}\n", self.path, error.message)),
            }
            for (span, label) in error.labels.iter().skip(1) {
                let (line, col) = line_col(&self.source, span.start);
                out.push_str(&format!("  {}:{line}:{col}: {label}\n", self.path));
            }
            if let Some(help) = &error.help {
                out.push_str(&format!("  help: {help}\n"));
            }
        }
        out
    }

    /// One miette report per error, each with its source snippet.
    pub fn reports(&self) -> Vec<miette::Report> {
        self.errors
            .iter()
            .map(|e| {
                miette::Report::new(e.clone()).with_source_code(NamedSource::new(
                    self.path.clone(),
                    self.source.as_str().to_owned(),
                ))
            })
            .collect()
    }
}

impl fmt::Display for FrameErrors {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.plain().trim_end())
    }
}

impl std::error::Error for FrameErrors {}

/// 1-based line and column (in characters) of byte `offset` in `source`.
pub fn line_col(source: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(source.len());
    let before = &source[..floor_char_boundary(source, offset)];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

/// Byte offset of 1-based `line`, `col` (in characters), clamped to the text.
pub fn offset_of(source: &str, line: usize, col: usize) -> usize {
    let mut offset = 0;
    for (i, text) in source.split_inclusive('\n').enumerate() {
        if i + 1 == line {
            return offset
                + text
                    .char_indices()
                    .nth(col.saturating_sub(1))
                    .map_or(text.len(), |(b, _)| b);
        }
        offset += text.len();
    }
    source.len()
}

fn floor_char_boundary(s: &str, mut i: usize) -> usize {
    while !s.is_char_boundary(i) {
        i -= 1;
    }
    i
}
