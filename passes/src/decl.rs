//! One declaration per pass kind: its typed params, its settings uniform and its access signature,
//! in the kind's file, from which the checks and docs/PASSES.md's tables follow.
//!
//! - [`params!`] declares a kind's `Params`: each field with its type, default, range and a
//!   one-line doc. It derives the serde struct (`deny_unknown_fields`, every field defaulted), the
//!   range checks ([`Params::check`], run by [`crate::SetupContext::params`]) and the doc rows.
//! - [`choices!`] declares a string-valued choice (`mode: "reference"`) as an enum whose index is
//!   the shader's value; a misspelt choice is refused at its line with the choices listed.
//! - [`settings!`] declares the `#[repr(C)]` uniform a kind uploads; [`check_layout`] holds it to
//!   the WGSL struct of the same name through naga's layouter (a test runs it for every kind).
//! - [`Slot`]s list the accesses a pass of the kind declares, by usage; the counts follow
//!   ([`crate::SetupContext::check_signature`]).

use fg_graph::desc::Usage;
use fg_graph::graph::usage_name;

/// One documented param: what docs/PASSES.md's table shows.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamSpec {
    pub name: &'static str,
    /// As the frame writes it: `f32`, `u32, optional`, `string`, `(f32, f32, f32)`...
    pub ty: String,
    /// The default, as the frame would write it.
    pub default: String,
    /// What the kind accepts (a range, the choices), empty when any value of the type is.
    pub valid: String,
    pub doc: &'static str,
}

/// A kind's params struct, as [`params!`] declares it.
pub trait Params: serde::de::DeserializeOwned + Default {
    fn specs() -> Vec<ParamSpec>;
    /// The first param outside its declared range: `(name, message)`.
    fn check(&self) -> Result<(), (&'static str, String)>;
}

/// No params at all: any `params` field is an error at its line.
#[derive(Debug, Default, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoParams {}

impl Params for NoParams {
    fn specs() -> Vec<ParamSpec> {
        Vec::new()
    }
    fn check(&self) -> Result<(), (&'static str, String)> {
        Ok(())
    }
}

/// A param's type as the docs show it.
pub trait ParamValue {
    fn type_name() -> String;
    /// The value as a frame writes it.
    fn render(&self) -> String;
    /// What the type alone restricts it to (a choice's names), if anything.
    fn valid() -> Option<String> {
        None
    }
}

/// A param with a declared range.
pub trait InRange: ParamValue + Sized {
    fn in_range(&self, low: &Self, high: &Self) -> bool;
    /// A bound as the docs show it.
    fn show(&self) -> String;
    /// The message for a value outside `low..=high`.
    fn refusal(&self, name: &str, low: &Self, high: &Self) -> String;
}

impl ParamValue for f32 {
    fn type_name() -> String {
        "f32".into()
    }
    fn render(&self) -> String {
        format!("{self:?}")
    }
}

impl InRange for f32 {
    fn in_range(&self, low: &f32, high: &f32) -> bool {
        self.is_finite() && (*low..=*high).contains(self)
    }
    fn show(&self) -> String {
        self.to_string()
    }
    fn refusal(&self, name: &str, low: &f32, high: &f32) -> String {
        format!("{name} must be a number in [{low}, {high}], got {self}")
    }
}

impl ParamValue for u32 {
    fn type_name() -> String {
        "u32".into()
    }
    fn render(&self) -> String {
        self.to_string()
    }
}

impl InRange for u32 {
    fn in_range(&self, low: &u32, high: &u32) -> bool {
        (*low..=*high).contains(self)
    }
    fn show(&self) -> String {
        self.to_string()
    }
    fn refusal(&self, name: &str, low: &u32, high: &u32) -> String {
        format!("{name} {self}: expected {low}..={high}")
    }
}

impl ParamValue for bool {
    fn type_name() -> String {
        "bool".into()
    }
    fn render(&self) -> String {
        self.to_string()
    }
}

impl ParamValue for (f32, f32, f32) {
    fn type_name() -> String {
        "(f32, f32, f32)".into()
    }
    fn render(&self) -> String {
        format!("({:?}, {:?}, {:?})", self.0, self.1, self.2)
    }
}

impl ParamValue for (u32, u32, u32) {
    fn type_name() -> String {
        "(u32, u32, u32)".into()
    }
    fn render(&self) -> String {
        format!("({}, {}, {})", self.0, self.1, self.2)
    }
}

/// An optional param: absent (or `None`) falls back to what the kind's doc says.
impl<T: ParamValue> ParamValue for Option<T> {
    fn type_name() -> String {
        format!("{}, optional", T::type_name())
    }
    fn render(&self) -> String {
        self.as_ref().map_or_else(|| "None".into(), T::render)
    }
    fn valid() -> Option<String> {
        T::valid()
    }
}

/// An optional param's range holds its value when given (bounds written `Some(low)`, `Some(high)`).
impl<T: InRange> InRange for Option<T> {
    fn in_range(&self, low: &Self, high: &Self) -> bool {
        match (self, low, high) {
            (Some(value), Some(low), Some(high)) => value.in_range(low, high),
            _ => true,
        }
    }
    fn show(&self) -> String {
        self.as_ref().map_or_else(String::new, T::show)
    }
    fn refusal(&self, name: &str, low: &Self, high: &Self) -> String {
        match (self, low, high) {
            (Some(value), Some(low), Some(high)) => value.refusal(name, low, high),
            _ => format!("{name} is out of range"),
        }
    }
}

/// `name`'s value checked against `low..=high` (the declared range).
pub fn check_range<T: InRange>(
    name: &'static str,
    value: &T,
    low: T,
    high: T,
) -> Result<(), (&'static str, String)> {
    if value.in_range(&low, &high) {
        Ok(())
    } else {
        Err((name, value.refusal(name, &low, &high)))
    }
}

/// The docs' "valid" cell of a param with a declared range.
pub fn range_text<T: InRange>(low: T, high: T) -> String {
    format!("{}..={}", low.show(), high.show())
}

/// Joins the parts of a "valid" cell that are there.
pub fn valid_text(parts: &[Option<String>]) -> String {
    parts
        .iter()
        .flatten()
        .cloned()
        .collect::<Vec<_>>()
        .join(", ")
}

/// Declares a kind's params struct: each field `name: type = default` (optionally
/// `, in [low, high]`, checked when the pass is created), after a one-line `///` doc.
macro_rules! params {
    ($(#[$meta:meta])* struct $name:ident {
        $( $(#[doc = $doc:literal])+ $field:ident : $ty:ty = $default:expr $(, in [$low:expr, $high:expr])? ; )*
    }) => {
        $(#[$meta])*
        #[derive(Debug, Clone, serde::Deserialize)]
        #[serde(deny_unknown_fields, default)]
        struct $name {
            $( $(#[doc = $doc])+ $field: $ty, )*
        }

        impl Default for $name {
            fn default() -> Self {
                $name { $( $field: $default, )* }
            }
        }

        impl $crate::decl::Params for $name {
            fn specs() -> Vec<$crate::decl::ParamSpec> {
                let defaults = <$name as Default>::default();
                vec![$( $crate::decl::ParamSpec {
                    name: stringify!($field),
                    ty: <$ty as $crate::decl::ParamValue>::type_name(),
                    default: $crate::decl::ParamValue::render(&defaults.$field),
                    valid: $crate::decl::valid_text(&[
                        <$ty as $crate::decl::ParamValue>::valid(),
                        None $( .or(Some($crate::decl::range_text::<$ty>($low, $high))) )?,
                    ]),
                    doc: concat!($($doc),+).trim_start(),
                }, )*]
            }

            fn check(&self) -> Result<(), (&'static str, String)> {
                $( $( $crate::decl::check_range::<$ty>(stringify!($field), &self.$field, $low, $high)?; )? )*
                Ok(())
            }
        }
    };
}
pub(crate) use params;

/// Declares a string-valued choice: `Variant = "name"`, the first the default; the variant's
/// index is its shader code ([`choices!`]'s `code`).
macro_rules! choices {
    ($(#[$meta:meta])* $vis:vis enum $name:ident { $( $(#[doc = $doc:literal])* $variant:ident = $text:literal ),+ $(,)? }) => {
        $(#[$meta])*
        #[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
        $vis enum $name {
            #[default]
            $( $(#[doc = $doc])* $variant ),+
        }

        #[allow(dead_code)]
        impl $name {
            $vis const CHOICES: &'static [&'static str] = &[$($text),+];
            /// The shader's value: the choice's index in the declaration.
            $vis fn code(self) -> u32 {
                self as u32
            }
            $vis fn name(self) -> &'static str {
                Self::CHOICES[self as usize]
            }
        }

        impl<'de> serde::Deserialize<'de> for $name {
            fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
                let text = <String as serde::Deserialize>::deserialize(deserializer)?;
                $( if text == $text { return Ok($name::$variant); } )+
                Err(<D::Error as serde::de::Error>::custom($crate::decl::not_a_choice(&text, Self::CHOICES)))
            }
        }

        impl $crate::decl::ParamValue for $name {
            fn type_name() -> String {
                "string".into()
            }
            fn render(&self) -> String {
                format!("\"{}\"", self.name())
            }
            fn valid() -> Option<String> {
                Some($crate::decl::choice_list(Self::CHOICES))
            }
        }
    };
}
pub(crate) use choices;

/// `"a"`, `"b"` or `"c"`.
pub fn choice_list(choices: &[&str]) -> String {
    let quoted: Vec<String> = choices.iter().map(|c| format!("`\"{c}\"`")).collect();
    match quoted.split_last() {
        Some((last, [])) => last.clone(),
        Some((last, rest)) => format!("{} or {last}", rest.join(", ")),
        None => String::new(),
    }
}

/// The message of a choice the kind does not have (`SetupContext::params` prefixes the field).
pub fn not_a_choice(text: &str, choices: &[&str]) -> String {
    format!(
        "'{text}': expected {}",
        choice_list(choices).replace('`', "")
    )
}

/// The scalar a uniform field is made of, to compare with the WGSL member's.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scalar {
    F32,
    U32,
    I32,
    /// A nested struct: compared by size and offset only.
    Struct,
}

/// A Rust type a [`settings!`] field may have.
pub trait WgslField {
    const SCALAR: Scalar;
}

impl WgslField for f32 {
    const SCALAR: Scalar = Scalar::F32;
}
impl WgslField for u32 {
    const SCALAR: Scalar = Scalar::U32;
}
impl WgslField for i32 {
    const SCALAR: Scalar = Scalar::I32;
}
impl<T: WgslField, const N: usize> WgslField for [T; N] {
    const SCALAR: Scalar = T::SCALAR;
}

/// One field of a settings uniform, as Rust lays it out.
#[derive(Clone, Debug, PartialEq)]
pub struct Field {
    pub name: &'static str,
    pub offset: usize,
    pub size: usize,
    pub scalar: Scalar,
}

/// A `#[repr(C)]` uniform declared with [`settings!`].
pub trait Uniform: bytemuck::Pod {
    fn fields() -> Vec<Field>;
}

/// Declares a kind's settings uniform: the `#[repr(C)]` Pod struct and its field list, which
/// [`check_layout`] compares with the WGSL struct of the same name. Fields may be `pub` (the
/// structs several kinds share, `clustered/gpu.rs`).
macro_rules! settings {
    ($(#[$meta:meta])* $vis:vis struct $name:ident { $( $(#[doc = $doc:literal])* $fvis:vis $field:ident : $ty:ty ),+ $(,)? }) => {
        $(#[$meta])*
        #[repr(C)]
        #[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
        $vis struct $name {
            $( $(#[doc = $doc])* $fvis $field: $ty, )+
        }

        impl $crate::decl::Uniform for $name {
            fn fields() -> Vec<$crate::decl::Field> {
                vec![$( $crate::decl::Field {
                    name: stringify!($field),
                    offset: std::mem::offset_of!($name, $field),
                    size: std::mem::size_of::<$ty>(),
                    scalar: <$ty as $crate::decl::WgslField>::SCALAR,
                }, )+]
            }
        }
    };
}
pub(crate) use settings;

/// A kind's settings uniform: the WGSL struct it mirrors and its Rust layout.
#[derive(Clone, Copy)]
pub struct SettingsDecl {
    /// The WGSL struct's name.
    pub wgsl: &'static str,
    pub fields: fn() -> Vec<Field>,
    pub size: usize,
}

impl SettingsDecl {
    pub const fn of<S: Uniform>(wgsl: &'static str) -> SettingsDecl {
        SettingsDecl {
            wgsl,
            fields: S::fields,
            size: std::mem::size_of::<S>(),
        }
    }
}

/// One access a pass of the kind declares: its name (the shader's variable for a bindable one)
/// and usage. A kind's slots of one usage are that usage's accesses in the order listed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Slot {
    pub name: &'static str,
    pub usage: Usage,
}

pub const fn slot(name: &'static str, usage: Usage) -> Slot {
    Slot { name, usage }
}

/// Everything a kind declares about itself.
#[derive(Clone, Copy)]
pub struct KindDecl {
    pub params: fn() -> Vec<ParamSpec>,
    pub settings: Option<SettingsDecl>,
    /// Every access a pass of the kind declares.
    pub signature: &'static [Slot],
}

impl KindDecl {
    /// `view (uniform), depth (sampled), ...`
    pub fn signature_text(&self) -> String {
        let slots: Vec<String> = self
            .signature
            .iter()
            .map(|s| format!("{} ({})", s.name, usage_name(s.usage)))
            .collect();
        slots.join(", ")
    }

    /// The kind's doc entry: its signature and params table, as docs/PASSES.md holds them.
    pub fn doc(&self, kind: &str) -> String {
        let mut out = format!(
            "<!-- generated from kind `{kind}`'s declaration: FGC_BLESS=1 cargo test --test dry_run passes_md -->\n"
        );
        let accesses: Vec<String> = self
            .signature
            .iter()
            .map(|s| format!("`{}` ({})", s.name, usage_name(s.usage)))
            .collect();
        out.push_str(&format!("Signature: {}.\n", accesses.join(", ")));
        let params = (self.params)();
        if params.is_empty() {
            out.push_str("\nNo params: any `params` field is refused at its line.\n");
            return out;
        }
        out.push_str("\n| param | type | default | valid |\n|---|---|---|---|\n");
        for p in params {
            let valid = match (p.valid.is_empty(), p.doc.is_empty()) {
                (true, _) => p.doc.to_string(),
                (false, true) => p.valid,
                (false, false) => format!("{}: {}", p.valid, p.doc),
            };
            out.push_str(&format!(
                "| `{}` | {} | `{}` | {} |\n",
                p.name, p.ty, p.default, valid
            ));
        }
        out
    }
}

/// The markers around a kind's generated entry in docs/PASSES.md.
pub fn doc_markers(kind: &str) -> (String, String) {
    (
        format!("<!-- begin {kind} -->\n"),
        format!("<!-- end {kind} -->"),
    )
}

/// `docs` with every declared kind's entry regenerated between its markers; errors name a kind
/// whose markers are missing.
pub fn regenerate_docs(docs: &str, kinds: &[(&str, KindDecl)]) -> Result<String, String> {
    let mut out = docs.to_string();
    for (kind, decl) in kinds {
        let (begin, end) = doc_markers(kind);
        let (Some(start), Some(stop)) = (out.find(&begin), out.find(&end)) else {
            return Err(format!(
                "docs/PASSES.md has no `{}` .. `{end}` for kind '{kind}'",
                begin.trim_end()
            ));
        };
        let body_start = start + begin.len();
        if stop < body_start {
            return Err(format!(
                "kind '{kind}': its end marker comes before its begin"
            ));
        }
        out.replace_range(body_start..stop, &decl.doc(kind));
    }
    Ok(out)
}

/// `settings`' Rust layout against the WGSL struct `settings.wgsl` of `module`, as naga lays it
/// out for a uniform: the same members by name, offset, size and scalar, and the same size.
pub fn check_layout(module: &naga::Module, settings: &SettingsDecl) -> Result<(), String> {
    let Some((_, ty)) = module
        .types
        .iter()
        .find(|(_, t)| t.name.as_deref() == Some(settings.wgsl))
    else {
        return Err(format!("the shader has no struct {}", settings.wgsl));
    };
    let naga::TypeInner::Struct { members, span } = &ty.inner else {
        return Err(format!("{} is not a struct", settings.wgsl));
    };
    let mut layouter = naga::proc::Layouter::default();
    layouter
        .update(module.to_ctx())
        .map_err(|e| format!("naga cannot lay out the shader's types: {e}"))?;
    let wgsl: Vec<Field> = members
        .iter()
        .map(|m| Field {
            name: "",
            offset: m.offset as usize,
            size: layouter[m.ty].size as usize,
            scalar: scalar_of(&module.types[m.ty].inner, module).unwrap_or(Scalar::F32),
        })
        .collect();
    let rust = (settings.fields)();
    let name = settings.wgsl;
    for (i, field) in rust.iter().enumerate() {
        let Some(member) = members.get(i) else {
            return Err(format!(
                "{name}: Rust field `{}` (offset {}) has no WGSL member",
                field.name, field.offset
            ));
        };
        let member_name = member.name.as_deref().unwrap_or("?");
        let theirs = &wgsl[i];
        if member_name != field.name
            || theirs.offset != field.offset
            || theirs.size != field.size
            || scalar_of(&module.types[member.ty].inner, module) != Some(field.scalar)
        {
            return Err(format!(
                "{name}: Rust field `{}` ({:?}, {} bytes at offset {}) against WGSL member `{member_name}` ({:?}, {} bytes at offset {})",
                field.name,
                field.scalar,
                field.size,
                field.offset,
                scalar_of(&module.types[member.ty].inner, module),
                theirs.size,
                theirs.offset
            ));
        }
    }
    if let Some(extra) = members.get(rust.len()) {
        return Err(format!(
            "{name}: WGSL member `{}` (offset {}) has no Rust field",
            extra.name.as_deref().unwrap_or("?"),
            extra.offset
        ));
    }
    if *span as usize != settings.size {
        return Err(format!(
            "{name}: {span} bytes in WGSL, {} in Rust",
            settings.size
        ));
    }
    Ok(())
}

/// The scalar a WGSL type is made of (vectors, matrices and arrays of it).
fn scalar_of(inner: &naga::TypeInner, module: &naga::Module) -> Option<Scalar> {
    let scalar = match inner {
        naga::TypeInner::Scalar(s)
        | naga::TypeInner::Vector { scalar: s, .. }
        | naga::TypeInner::Matrix { scalar: s, .. }
        | naga::TypeInner::Atomic(s) => *s,
        naga::TypeInner::Array { base, .. } => {
            return scalar_of(&module.types[*base].inner, module);
        }
        naga::TypeInner::Struct { .. } => return Some(Scalar::Struct),
        _ => return None,
    };
    match (scalar.kind, scalar.width) {
        (naga::ScalarKind::Float, 4) => Some(Scalar::F32),
        (naga::ScalarKind::Uint, 4) => Some(Scalar::U32),
        (naga::ScalarKind::Sint, 4) => Some(Scalar::I32),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    settings! {
        struct Three {
            radius: f32,
            samples: u32,
            pad: [u32; 2],
        }
    }

    fn module(wgsl: &str) -> naga::Module {
        naga::front::wgsl::parse_str(wgsl).unwrap()
    }

    const DECL: SettingsDecl = SettingsDecl::of::<Three>("Three");

    #[test]
    fn a_matching_struct_passes() {
        let m = module("struct Three { radius: f32, samples: u32, pad: vec2<u32> };");
        assert_eq!(check_layout(&m, &DECL), Ok(()));
    }

    #[test]
    fn a_field_on_one_side_only_fails() {
        let extra_wgsl =
            module("struct Three { radius: f32, samples: u32, pad: vec2<u32>, more: f32 };");
        let error = check_layout(&extra_wgsl, &DECL).unwrap_err();
        assert!(
            error.contains("`more` (offset 16) has no Rust field"),
            "{error}"
        );
        let missing_wgsl = module("struct Three { radius: f32, samples: u32 };");
        let error = check_layout(&missing_wgsl, &DECL).unwrap_err();
        assert!(
            error.contains("Rust field `pad` (offset 8) has no WGSL member"),
            "{error}"
        );
        // A field added in the middle on the WGSL side shifts the next member.
        let shifted =
            module("struct Three { radius: f32, extra: f32, samples: u32, pad: vec2<u32> };");
        let error = check_layout(&shifted, &DECL).unwrap_err();
        assert!(error.contains("WGSL member `extra`"), "{error}");
    }

    #[test]
    fn alignment_types_and_size_are_compared() {
        // vec2 aligns to 8: after one f32 it starts at 8, where Rust's [u32; 2] follows at 4.
        settings! {
            struct Packed { a: f32, b: [u32; 2], c: f32 }
        }
        let m = module("struct Packed { a: f32, b: vec2<u32>, c: f32 };");
        let error = check_layout(&m, &SettingsDecl::of::<Packed>("Packed")).unwrap_err();
        assert!(
            error.contains("offset 4") && error.contains("offset 8"),
            "{error}"
        );
        let float = module("struct Three { radius: f32, samples: f32, pad: vec2<u32> };");
        let error = check_layout(&float, &DECL).unwrap_err();
        assert!(error.contains("U32") && error.contains("F32"), "{error}");
        assert!(check_layout(&float, &SettingsDecl::of::<Three>("Four")).is_err());
    }

    params! {
        struct Example {
            /// Metres.
            radius: f32 = 1.0, in [0.0, 8.0];
            /// Per pixel.
            samples: u32 = 8, in [1, 64];
            /// Whether.
            on: bool = true;
            /// Which.
            mode: Mode = Mode::Screen;
        }
    }

    choices! {
        enum Mode { Screen = "screen", Reference = "reference" }
    }

    /// The proof of the declarations: every declared kind's settings uniform against its
    /// shader's struct, through naga's layouter.
    #[test]
    fn every_declared_settings_uniform_matches_its_wgsl_struct() {
        let registry = crate::Registry::builtin();
        let mut checked = Vec::new();
        for (kind, decl) in registry.decls() {
            let Some(settings) = decl.settings else {
                continue;
            };
            let shader = registry
                .shader(kind)
                .unwrap()
                .expect("a kind with settings has a shader");
            if let Err(error) = check_layout(&shader.module, &settings) {
                panic!("kind '{kind}': {error}");
            }
            checked.push(kind);
        }
        assert!(checked.len() >= 11, "{checked:?}");
        for room in [
            "shadow_atlas",
            "probe_capture",
            "forward_opaque",
            "deferred_composite",
        ] {
            assert!(checked.contains(&room), "{room}: {checked:?}");
        }
    }

    #[test]
    fn params_give_their_docs_and_check_their_ranges() {
        let specs = Example::specs();
        let rows: Vec<(&str, &str, &str, &str)> = specs
            .iter()
            .map(|s| (s.name, s.ty.as_str(), s.default.as_str(), s.valid.as_str()))
            .collect();
        assert_eq!(
            rows,
            [
                ("radius", "f32", "1.0", "0..=8"),
                ("samples", "u32", "8", "1..=64"),
                ("on", "bool", "true", ""),
                (
                    "mode",
                    "string",
                    "\"screen\"",
                    "`\"screen\"` or `\"reference\"`"
                ),
            ]
        );
        assert_eq!(specs[0].doc, "Metres.");
        let parse = |text: &str| fg_graph::parse::ron_options().from_str::<Example>(text);
        let ok = parse("(radius: 2.0, mode: \"reference\")").unwrap();
        assert_eq!(
            (ok.mode, ok.mode.code(), ok.samples),
            (Mode::Reference, 1, 8)
        );
        assert_eq!(ok.check(), Ok(()));
        let far = parse("(radius: 9.0)").unwrap();
        assert_eq!(
            far.check(),
            Err(("radius", "radius must be a number in [0, 8], got 9".into()))
        );
        let nan = parse("(radius: NaN)").unwrap();
        assert!(nan.check().is_err());
        let error = parse("(mode: \"exact\")").unwrap_err();
        let text = "(radius: 1.0,\n mode: \"exact\")";
        let spanned = parse(text).unwrap_err();
        let at = fg_graph::error::offset_of(text, spanned.span.start.line, spanned.span.start.col);
        assert_eq!(
            crate::registry::field_before(text, at),
            Some("mode"),
            "at {at}"
        );
        assert!(
            error
                .to_string()
                .contains("'exact': expected \"screen\" or \"reference\""),
            "{error}"
        );
    }
}
