//! Text to [`FrameDesc`], plus a [`SourceMap`] of where every item sits in the text.
//!
//! serde gives no spans, so after ron has accepted the text a small tolerant reader walks it
//! once more into a concrete syntax tree of brackets, fields and atoms, and records the span of
//! every resource, pass, access and field that validation may need to point at.

use std::collections::HashMap;

use ron::extensions::Extensions;

use crate::desc::FrameDesc;
use crate::error::{ErrorKind, GraphError, offset_of};
use crate::graph::Span;

/// The RON options every frame is read with: `Some(..)` may be left out, and
/// `Texture(name: ..)` needs no inner parentheses.
pub fn ron_options() -> ron::Options {
    ron::Options::default()
        .with_default_extension(Extensions::IMPLICIT_SOME | Extensions::UNWRAP_VARIANT_NEWTYPES)
}

/// A frame description as RON that [`parse`] reads back (`fgc synth` writes this).
pub fn to_ron(desc: &FrameDesc) -> Result<String, ron::Error> {
    let pretty = ron::ser::PrettyConfig::default()
        .struct_names(true)
        .extensions(Extensions::IMPLICIT_SOME | Extensions::UNWRAP_VARIANT_NEWTYPES);
    ron::ser::to_string_pretty(desc, pretty)
}

/// Parses a frame description. Errors carry the ron parser's position.
pub fn parse(source: &str) -> Result<(FrameDesc, SourceMap), GraphError> {
    let desc: FrameDesc = ron_options()
        .from_str(source)
        .map_err(|e| ron_error(source, &e))?;
    Ok((desc, SourceMap::build(source)))
}

/// Turns ron's error into ours, at its position; unknown fields and variants list what is allowed.
pub fn ron_error(source: &str, error: &ron::error::SpannedError) -> GraphError {
    use ron::error::Error as E;
    let start = offset_of(source, error.span.start.line, error.span.start.col);
    let end = offset_of(source, error.span.end.line, error.span.end.col).max(start);
    let kind = match &error.code {
        E::NoSuchStructField { .. } => ErrorKind::UnknownField,
        E::NoSuchEnumVariant { .. } => ErrorKind::UnknownVariant,
        E::MissingStructField { .. } => ErrorKind::MissingField,
        _ => ErrorKind::Syntax,
    };
    let (label, help) = match kind {
        ErrorKind::UnknownField => ("unknown field", "docs/FORMAT.md lists every field"),
        ErrorKind::UnknownVariant => ("unknown variant", "docs/FORMAT.md lists every variant"),
        ErrorKind::MissingField => (
            "in here",
            "add the field; docs/FORMAT.md says which are required",
        ),
        _ => (
            "here",
            "see docs/FORMAT.md for the frame description syntax",
        ),
    };
    GraphError::new(kind, error.code.to_string())
        .at(start..end, label)
        .help(help)
}

/// Spans of the items of a frame description, by their index in the [`FrameDesc`].
/// Missing entries (a description built in code) read as the empty span `0..0`.
#[derive(Clone, Debug, Default)]
pub struct SourceMap {
    pub fields: HashMap<String, Span>,
    pub resources: Vec<ItemSpans>,
    pub passes: Vec<PassSpans>,
    pub outputs: Vec<Span>,
    /// The `inputs` section and its fields.
    pub inputs: ItemSpans,
}

#[derive(Clone, Debug, Default)]
pub struct ItemSpans {
    /// The whole item.
    pub item: Span,
    /// The value of each field, by field name.
    pub fields: HashMap<String, Span>,
}

#[derive(Clone, Debug, Default)]
pub struct PassSpans {
    pub spans: ItemSpans,
    pub reads: Vec<ItemSpans>,
    pub writes: Vec<ItemSpans>,
    /// The raw text of `params` and its byte offset.
    pub params: Option<(String, usize)>,
}

/// What a description built in code (no text) has: no spans at all.
fn empty() -> &'static PassSpans {
    static EMPTY: std::sync::OnceLock<PassSpans> = std::sync::OnceLock::new();
    EMPTY.get_or_init(PassSpans::default)
}

impl PassSpans {
    /// The spans of read `index` (or of write `index`, when `write`).
    pub fn access(&self, write: bool, index: usize) -> &ItemSpans {
        let list = if write { &self.writes } else { &self.reads };
        list.get(index).unwrap_or(&empty().spans)
    }
}

impl ItemSpans {
    /// The span of field `name`'s value, or of the whole item when the field was not written.
    pub fn field(&self, name: &str) -> Span {
        self.fields
            .get(name)
            .cloned()
            .unwrap_or_else(|| self.item.clone())
    }
}

impl SourceMap {
    pub fn resource(&self, index: usize) -> &ItemSpans {
        self.resources.get(index).unwrap_or_else(|| &empty().spans)
    }

    pub fn pass(&self, index: usize) -> &PassSpans {
        self.passes.get(index).unwrap_or_else(|| empty())
    }

    pub fn output(&self, index: usize) -> Span {
        self.outputs.get(index).cloned().unwrap_or_default()
    }

    pub fn field(&self, name: &str) -> Span {
        self.fields.get(name).cloned().unwrap_or_default()
    }

    fn build(source: &str) -> SourceMap {
        let mut reader = Reader {
            src: source.as_bytes(),
            pos: 0,
        };
        let root = reader.value();
        let mut map = SourceMap::default();
        let Some(root) = root else { return map };
        let root = root.innermost_fields();
        for (name, value) in root.fields() {
            map.fields.insert(name.to_string(), value.span.clone());
        }
        if let Some(list) = root.field("resources") {
            map.resources = list.elems().into_iter().map(Node::item_spans).collect();
        }
        if let Some(inputs) = root.field("inputs") {
            map.inputs = inputs.item_spans();
        }
        if let Some(list) = root.field("outputs") {
            map.outputs = list.elems().iter().map(|n| n.span.clone()).collect();
        }
        if let Some(list) = root.field("passes") {
            map.passes = list
                .elems()
                .iter()
                .map(|pass| {
                    let fields = pass.innermost_fields();
                    let accesses = |name: &str| {
                        fields.field(name).map_or(Vec::new(), |l| {
                            l.elems().into_iter().map(Node::item_spans).collect()
                        })
                    };
                    PassSpans {
                        spans: pass.item_spans(),
                        reads: accesses("reads"),
                        writes: accesses("writes"),
                        params: fields
                            .field("params")
                            .map(|v| (source[v.span.clone()].to_string(), v.span.start)),
                    }
                })
                .collect();
        }
        map
    }
}

/// The top-level fields of one RON struct value (`(a: 1, b: (2, 3))` or `Name(..)`), for
/// tools that edit a field in place (`fgc sweep` sets pass params in the frame's text).
#[derive(Clone, Debug, PartialEq)]
pub struct StructFields {
    /// Byte offset just after the struct's opening parenthesis.
    pub open: usize,
    /// Each field's name and the span of its value, in order.
    pub fields: Vec<(String, Span)>,
}

/// The fields of the struct `text` holds, with spans relative to `text`; `None` when `text` is
/// not a parenthesised struct. Run it on text ron has accepted.
pub fn struct_fields(text: &str) -> Option<StructFields> {
    let mut reader = Reader {
        src: text.as_bytes(),
        pos: 0,
    };
    let node = reader.value()?;
    node.children.as_ref()?;
    let open = node.span.start + text[node.span.clone()].find('(')? + 1;
    let name = text[node.span.start..open - 1].trim_end();
    if !name.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'_') {
        return None; // a list or a map, not a struct
    }
    let fields = node
        .fields()
        .map(|(name, value)| (name.to_string(), value.span.clone()))
        .collect();
    Some(StructFields { open, fields })
}

/// A node of the concrete syntax tree: a bracketed group, or an atom (string, number, identifier).
#[derive(Debug)]
struct Node {
    span: Span,
    /// `Some` for groups: the positional elements and the `field: value` pairs, in order.
    children: Option<Vec<Child>>,
}

#[derive(Debug)]
enum Child {
    Elem(Node),
    Field(String, Node),
}

impl Node {
    fn fields(&self) -> impl Iterator<Item = (&str, &Node)> {
        self.children.iter().flatten().filter_map(|c| match c {
            Child::Field(name, value) => Some((name.as_str(), value)),
            Child::Elem(_) => None,
        })
    }

    fn field(&self, name: &str) -> Option<&Node> {
        self.fields().find(|(n, _)| *n == name).map(|(_, v)| v)
    }

    fn elems(&self) -> Vec<&Node> {
        self.children
            .iter()
            .flatten()
            .filter_map(|c| match c {
                Child::Elem(n) => Some(n),
                Child::Field(..) => None,
            })
            .collect()
    }

    /// `Texture((name: ..))` and `Texture(name: ..)` both lead to the node holding the fields.
    fn innermost_fields(&self) -> &Node {
        let mut node = self;
        while node.fields().next().is_none() {
            match node.elems().as_slice() {
                [only] if only.children.is_some() => node = only,
                _ => break,
            }
        }
        node
    }

    fn item_spans(&self) -> ItemSpans {
        ItemSpans {
            item: self.span.clone(),
            fields: self
                .innermost_fields()
                .fields()
                .map(|(n, v)| (n.to_string(), v.span.clone()))
                .collect(),
        }
    }
}

/// A forgiving reader of RON structure; it runs only on text ron has accepted.
struct Reader<'a> {
    src: &'a [u8],
    pos: usize,
}

impl Reader<'_> {
    fn skip_trivia(&mut self) {
        loop {
            while self.pos < self.src.len() && self.src[self.pos].is_ascii_whitespace() {
                self.pos += 1;
            }
            if self.src[self.pos..].starts_with(b"//") {
                while self.pos < self.src.len() && self.src[self.pos] != b'\n' {
                    self.pos += 1;
                }
            } else if self.src[self.pos..].starts_with(b"/*") {
                let mut depth = 0;
                while self.pos < self.src.len() {
                    if self.src[self.pos..].starts_with(b"/*") {
                        depth += 1;
                        self.pos += 2;
                    } else if self.src[self.pos..].starts_with(b"*/") {
                        depth -= 1;
                        self.pos += 2;
                        if depth == 0 {
                            break;
                        }
                    } else {
                        self.pos += 1;
                    }
                }
            } else {
                return;
            }
        }
    }

    fn peek(&self) -> Option<u8> {
        self.src.get(self.pos).copied()
    }

    /// One value: an optional identifier, then an optional group; or a string or other atom.
    fn value(&mut self) -> Option<Node> {
        self.skip_trivia();
        let start = self.pos;
        match self.peek()? {
            b'(' | b'[' | b'{' => {
                let children = self.group();
                Some(Node {
                    span: start..self.pos,
                    children: Some(children),
                })
            }
            b'"' => {
                self.string();
                Some(Node {
                    span: start..self.pos,
                    children: None,
                })
            }
            b'r' if matches!(self.src.get(self.pos + 1), Some(b'"') | Some(b'#')) => {
                self.raw_string();
                Some(Node {
                    span: start..self.pos,
                    children: None,
                })
            }
            _ => {
                self.atom();
                let after_atom = self.pos;
                self.skip_trivia();
                if self.peek() == Some(b'(') {
                    let children = self.group();
                    Some(Node {
                        span: start..self.pos,
                        children: Some(children),
                    })
                } else {
                    self.pos = after_atom;
                    Some(Node {
                        span: start..self.pos,
                        children: None,
                    })
                }
            }
        }
    }

    fn group(&mut self) -> Vec<Child> {
        self.pos += 1; // the opening bracket
        let mut children = Vec::new();
        loop {
            self.skip_trivia();
            match self.peek() {
                None => return children,
                Some(b')' | b']' | b'}') => {
                    self.pos += 1;
                    return children;
                }
                Some(b',' | b':') => self.pos += 1,
                Some(_) => {
                    let before = self.pos;
                    let Some(value) = self.value() else {
                        return children;
                    };
                    self.skip_trivia();
                    let is_field = value.children.is_none()
                        && self.peek() == Some(b':')
                        && is_ident(&self.src[value.span.clone()]);
                    if is_field {
                        self.pos += 1;
                        let name =
                            String::from_utf8_lossy(&self.src[value.span.clone()]).into_owned();
                        match self.value() {
                            Some(v) => children.push(Child::Field(name, v)),
                            None => return children,
                        }
                    } else {
                        children.push(Child::Elem(value));
                    }
                    if self.pos == before {
                        self.pos += 1; // never stall on unexpected bytes
                    }
                }
            }
        }
    }

    fn string(&mut self) {
        self.pos += 1;
        while let Some(c) = self.peek() {
            self.pos += 1;
            match c {
                b'\\' => self.pos += 1,
                b'"' => return,
                _ => {}
            }
        }
    }

    fn raw_string(&mut self) {
        self.pos += 1; // r
        let mut hashes = 0;
        while self.peek() == Some(b'#') {
            hashes += 1;
            self.pos += 1;
        }
        self.pos += 1; // "
        while self.pos < self.src.len() {
            if self.src[self.pos] == b'"'
                && self.src[self.pos + 1..]
                    .iter()
                    .take(hashes)
                    .filter(|&&c| c == b'#')
                    .count()
                    == hashes
            {
                self.pos += 1 + hashes;
                return;
            }
            self.pos += 1;
        }
    }

    fn atom(&mut self) {
        while let Some(c) = self.peek() {
            if c.is_ascii_whitespace()
                || b"()[]{},:\"".contains(&c)
                || self.src[self.pos..].starts_with(b"//")
            {
                return;
            }
            self.pos += 1;
        }
    }
}

fn is_ident(text: &[u8]) -> bool {
    !text.is_empty()
        && (text[0].is_ascii_alphabetic() || text[0] == b'_')
        && text.iter().all(|c| c.is_ascii_alphanumeric() || *c == b'_')
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn struct_fields_span_each_top_level_value() {
        let text = "Settings( // a comment\n  grid: (16, 8, 24), name: \"a, b\", on: true )";
        let fields = struct_fields(text).unwrap();
        let values: Vec<(&str, &str)> = fields
            .fields
            .iter()
            .map(|(name, span)| (name.as_str(), &text[span.clone()]))
            .collect();
        assert_eq!(
            values,
            [
                ("grid", "(16, 8, 24)"),
                ("name", "\"a, b\""),
                ("on", "true")
            ]
        );
        assert_eq!(&text[..fields.open], "Settings(");
        assert_eq!(struct_fields("()").unwrap().fields, []);
        assert_eq!(struct_fields("[(a: 1)]"), None);
        assert_eq!(struct_fields("12"), None);
    }

    #[test]
    fn source_map_points_at_items_and_fields() {
        let src = r#"// a frame
Frame(
    name: "t",
    resources: [
        Texture(name: "a", format: "rgba8unorm"),
        Buffer(name: "b", bytes: 16),
    ],
    passes: [
        Pass(name: "p", kind: "k", writes: [(resource: "a", usage: ColorAttachment)], params: { "x": [1, 2] }),
    ],
    outputs: ["a"],
)"#;
        let (desc, map) = parse(src).unwrap();
        assert_eq!(desc.passes.len(), 1);
        assert_eq!(&src[map.resource(0).field("name")], "\"a\"");
        assert_eq!(&src[map.resource(1).field("bytes")], "16");
        assert_eq!(&src[map.pass(0).writes[0].field("resource")], "\"a\"");
        assert_eq!(map.pass(0).params.clone().unwrap().0, "{ \"x\": [1, 2] }");
        assert_eq!(&src[map.output(0)], "\"a\"");
    }
}
