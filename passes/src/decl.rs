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
//!   ([`crate::SetupContext::check_signature`]). An [`optional`] slot is for when a condition
//!   holds (`blur: "reference"`): the pass declares it or not, the access counts say which
//!   ([`assign_slots`]), and the kind says which conditions its params make hold, so a missing
//!   slot one of them needs is an error at that param
//!   ([`crate::SetupContext::check_signature_for`]).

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

/// A colour or vector param, its range channel by channel.
impl InRange for (f32, f32, f32) {
    fn in_range(&self, low: &Self, high: &Self) -> bool {
        self.0.in_range(&low.0, &high.0)
            && self.1.in_range(&low.1, &high.1)
            && self.2.in_range(&low.2, &high.2)
    }
    fn show(&self) -> String {
        format!("({}, {}, {})", self.0, self.1, self.2)
    }
    fn refusal(&self, name: &str, low: &Self, high: &Self) -> String {
        format!(
            "{name} must be three numbers from {} to {}, channel by channel, got {}",
            low.show(),
            high.show(),
            self.show()
        )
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
                // Any value, so a number or a bool (`shadows: false`) is refused with the
                // choices listed rather than a bare "expected string".
                struct Choice;
                impl<'de> serde::de::Visitor<'de> for Choice {
                    type Value = $name;
                    fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                        f.write_str(&$crate::decl::choice_list($name::CHOICES).replace('`', ""))
                    }
                    fn visit_str<E: serde::de::Error>(self, text: &str) -> Result<$name, E> {
                        $( if text == $text { return Ok($name::$variant); } )+
                        Err(E::custom($crate::decl::not_a_choice(text, $name::CHOICES)))
                    }
                }
                deserializer.deserialize_any(Choice)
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
    /// `None`: every pass of the kind declares it. `Some(when)`: an optional slot, for when
    /// `when` holds, written as the param setting that reads it (`blur: "reference"`) or as a
    /// form of the kind (`copying`); the kind says when it is required
    /// ([`crate::SetupContext::check_signature_for`]).
    pub when: Option<&'static str>,
}

pub const fn slot(name: &'static str, usage: Usage) -> Slot {
    Slot {
        name,
        usage,
        when: None,
    }
}

/// An optional slot, for when `when` holds. The optional slots of one usage are declared all
/// or none, and those of one `when` together.
pub const fn optional(name: &'static str, usage: Usage, when: &'static str) -> Slot {
    Slot {
        name,
        usage,
        when: Some(when),
    }
}

/// Each access's slot, for accesses of `usages` (in declaration order): the k-th access of a
/// usage is the k-th of that usage's slots the pass declares, which are its required slots,
/// and its optional ones too when the pass declares more accesses of the usage than it has
/// required slots. `None`: the signature has no slot left for the access.
pub fn assign_slots<'s>(signature: &'s [Slot], usages: &[Usage]) -> Vec<Option<&'s Slot>> {
    usages
        .iter()
        .enumerate()
        .map(|(i, usage)| {
            let rank = usages[..i].iter().filter(|u| *u == usage).count();
            let found = usages.iter().filter(|u| *u == usage).count();
            let required = signature
                .iter()
                .filter(|s| s.usage == *usage && s.when.is_none())
                .count();
            signature
                .iter()
                .filter(|s| s.usage == *usage && (s.when.is_none() || found > required))
                .nth(rank)
        })
        .collect()
}

/// What a pass declares of its kind's optional slots.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Declared {
    /// The optional slots it declares, in the signature's order.
    pub optional: Vec<&'static str>,
}

impl Declared {
    pub fn has(&self, slot: &str) -> bool {
        self.optional.contains(&slot)
    }
}

/// Why a pass's accesses are not its kind's signature.
#[derive(Clone, Debug, PartialEq)]
pub struct SignatureError {
    pub message: String,
    /// The condition whose slots are missing, when that is the error (the param it names is
    /// where the error points).
    pub required: Option<&'static str>,
}

/// The conditions of `slots`' optional ones, each once, in order.
fn conditions(slots: &[&Slot]) -> Vec<&'static str> {
    let mut whens = Vec::new();
    for when in slots.iter().filter_map(|s| s.when) {
        if !whens.contains(&when) {
            whens.push(when);
        }
    }
    whens
}

/// `name (usage), ...`
fn slot_list(slots: &[&Slot]) -> String {
    let names: Vec<String> = slots
        .iter()
        .map(|s| format!("`{}` ({})", s.name, usage_name(s.usage)))
        .collect();
    names.join(", ")
}

/// A pass of kind `kind` with accesses of `usages` against `signature`: for each usage, as many
/// accesses as its required slots, or as its required and optional slots; the optional slots of
/// one `when` all declared or none; and every `when` in `required` (the conditions the pass's
/// params make hold) declared.
pub fn check_accesses(
    kind: &str,
    signature: &[Slot],
    usages: &[Usage],
    required: &[&str],
) -> Result<Declared, SignatureError> {
    let error = |message: String| SignatureError {
        message,
        required: None,
    };
    let mut seen: Vec<Usage> = Vec::new();
    for usage in signature
        .iter()
        .map(|s| s.usage)
        .chain(usages.iter().copied())
    {
        if seen.contains(&usage) {
            continue;
        }
        seen.push(usage);
        let of_usage = |optional: bool| -> Vec<&Slot> {
            signature
                .iter()
                .filter(|s| s.usage == usage && s.when.is_some() == optional)
                .collect()
        };
        let (needed, optional) = (of_usage(false), of_usage(true));
        let found = usages.iter().filter(|u| **u == usage).count();
        if found == needed.len() || (!optional.is_empty() && found == needed.len() + optional.len())
        {
            continue;
        }
        let names: Vec<&str> = needed.iter().map(|s| s.name).collect();
        let mut message = format!(
            "a '{kind}' pass declares {} {} access(es){}",
            needed.len(),
            usage_name(usage),
            if names.is_empty() {
                String::new()
            } else {
                format!(" ({})", names.join(", "))
            }
        );
        if !optional.is_empty() {
            let whens_unique = conditions(&optional);
            message.push_str(&format!(
                ", or {} with the optional {} (for {})",
                needed.len() + optional.len(),
                optional
                    .iter()
                    .map(|s| s.name)
                    .collect::<Vec<_>>()
                    .join(", "),
                whens_unique.join(", ")
            ));
        }
        message.push_str(&format!(", this one {found}"));
        if found < needed.len() {
            message.push_str(&format!(": missing {}", slot_list(&needed[found..])));
        } else if found > needed.len() + optional.len() {
            message.push_str(&format!(
                ": {} more than it has slots for",
                found - needed.len() - optional.len()
            ));
        } else {
            message.push_str(": the optional ones are declared all or none");
        }
        return Err(error(message));
    }
    let slots = assign_slots(signature, usages);
    let declared: Vec<&Slot> = signature
        .iter()
        .filter(|s| s.when.is_some() && slots.contains(&Some(*s)))
        .collect();
    for when in conditions(&signature.iter().collect::<Vec<_>>()) {
        let (present, absent): (Vec<&Slot>, Vec<&Slot>) = signature
            .iter()
            .filter(|s| s.when == Some(when))
            .partition(|s| declared.contains(s));
        if !present.is_empty() && !absent.is_empty() {
            return Err(error(format!(
                "a '{kind}' pass declares the slots for {when} together: this one declares {} \
                 but not {}",
                slot_list(&present),
                slot_list(&absent)
            )));
        }
        if present.is_empty() && required.contains(&when) {
            return Err(SignatureError {
                message: format!(
                    "{when} reads {}, which this pass does not declare",
                    slot_list(&absent)
                ),
                required: Some(when),
            });
        }
    }
    Ok(Declared {
        optional: declared.iter().map(|s| s.name).collect(),
    })
}

/// `view (uniform), source (sampled, optional: for blur: "reference"), ...`
pub fn signature_text(signature: &[Slot]) -> String {
    let slots: Vec<String> = signature
        .iter()
        .map(|s| match s.when {
            None => format!("{} ({})", s.name, usage_name(s.usage)),
            Some(when) => format!("{} ({}, optional: for {when})", s.name, usage_name(s.usage)),
        })
        .collect();
    slots.join(", ")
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
        signature_text(self.signature)
    }

    /// The kind's doc entry: its signature and params table, as docs/PASSES.md holds them.
    pub fn doc(&self, kind: &str) -> String {
        let mut out = format!(
            "<!-- generated from kind `{kind}`'s declaration: FGC_BLESS=1 cargo test --test dry_run passes_md -->\n"
        );
        let accesses: Vec<String> = self
            .signature
            .iter()
            .map(|s| match s.when {
                None => format!("`{}` ({})", s.name, usage_name(s.usage)),
                Some(when) => format!(
                    "`{}` ({}, optional: for `{when}`)",
                    s.name,
                    usage_name(s.usage)
                ),
            })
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

    const REFERENCE: &str = "blur: \"reference\"";
    /// glass's shape: one optional sampled slot between required ones of other usages.
    const SIGNATURE: &[Slot] = &[
        slot("view", Usage::Uniform),
        slot("chain", Usage::Sampled),
        optional("source", Usage::Sampled, REFERENCE),
        slot("depth", Usage::DepthRead),
    ];
    /// particles' shape: one condition's slots across two usages.
    const LIGHTS: &str = "lighting: \"per_pixel\"";
    const SPREAD: &[Slot] = &[
        slot("atlas", Usage::Sampled),
        optional("shadows", Usage::Sampled, LIGHTS),
        optional("lights", Usage::StorageRead, LIGHTS),
        optional("casters", Usage::StorageRead, LIGHTS),
    ];

    fn check(signature: &[Slot], usages: &[Usage], required: &[&str]) -> Result<Declared, String> {
        check_accesses("k", signature, usages, required).map_err(|e| e.message)
    }

    #[test]
    fn optional_slots_present_or_absent_bind_by_name() {
        use Usage::*;
        // Absent: the required slots only, and nothing binds `source`.
        let without = [Uniform, Sampled, DepthRead];
        assert_eq!(check(SIGNATURE, &without, &[]), Ok(Declared::default()));
        let names = |usages: &[Usage]| -> Vec<Option<&str>> {
            assign_slots(SIGNATURE, usages)
                .iter()
                .map(|s| s.map(|s| s.name))
                .collect()
        };
        assert_eq!(
            names(&without),
            [Some("view"), Some("chain"), Some("depth")]
        );
        // Present, whatever the order of other usages: the k-th sampled access is the k-th slot.
        let with = [Sampled, DepthRead, Sampled, Uniform];
        let declared = check(SIGNATURE, &with, &[REFERENCE]).unwrap();
        assert!(declared.has("source") && !declared.has("chain"));
        assert_eq!(
            names(&with),
            [Some("chain"), Some("depth"), Some("source"), Some("view")]
        );
        // Present while not required is the kind's business (particles allow it).
        assert!(check(SIGNATURE, &with, &[]).unwrap().has("source"));
    }

    #[test]
    fn a_missing_required_slot_names_itself_and_its_condition() {
        use Usage::*;
        let error = check_accesses(
            "glass",
            SIGNATURE,
            &[Uniform, Sampled, DepthRead],
            &[REFERENCE],
        )
        .unwrap_err();
        assert_eq!(error.required, Some(REFERENCE));
        assert!(
            error.message.starts_with(
                "blur: \"reference\" reads `source` (sampled), which this pass does not declare"
            ),
            "{}",
            error.message
        );
        // A required slot of the kind itself, missing: the count and the slot it lacks.
        let error = check(SIGNATURE, &[Sampled, DepthRead], &[]).unwrap_err();
        assert_eq!(
            error,
            "a 'k' pass declares 1 uniform access(es) (view), this one 0: missing `view` (uniform)"
        );
        let error = check(SIGNATURE, &[Uniform, DepthRead], &[]).unwrap_err();
        assert!(
            error.contains("declares 1 sampled access(es) (chain), or 2 with the optional source (for blur: \"reference\"), this one 0: missing `chain` (sampled)"),
            "{error}"
        );
    }

    #[test]
    fn extra_accesses_and_half_declared_conditions_are_refused() {
        use Usage::*;
        let error = check(
            SIGNATURE,
            &[Uniform, Sampled, Sampled, Sampled, DepthRead],
            &[],
        )
        .unwrap_err();
        assert!(
            error.ends_with("this one 3: 1 more than it has slots for"),
            "{error}"
        );
        let error = check(SIGNATURE, &[Uniform, Sampled, DepthRead, Present], &[]).unwrap_err();
        assert_eq!(
            error,
            "a 'k' pass declares 0 present access(es), this one 1: 1 more than it has slots for"
        );
        // One usage's optional slots are declared all or none...
        let error = check(SPREAD, &[Sampled, Sampled, StorageRead], &[]).unwrap_err();
        assert!(
            error.contains("this one 1: the optional ones are declared all or none"),
            "{error}"
        );
        // ... and one condition's slots together, across usages.
        let error = check(SPREAD, &[Sampled, StorageRead, StorageRead], &[]).unwrap_err();
        assert!(
            error.contains("declares the slots for lighting: \"per_pixel\" together: this one declares `lights` (storage_read), `casters` (storage_read) but not `shadows` (sampled)"),
            "{error}"
        );
        let all = [Sampled, StorageRead, Sampled, StorageRead];
        assert_eq!(
            check(SPREAD, &all, &[LIGHTS]).unwrap().optional,
            ["shadows", "lights", "casters"]
        );
        assert!(check(SPREAD, &[Sampled], &[LIGHTS]).is_err());
    }

    #[test]
    fn the_doc_line_marks_optional_slots_and_their_condition() {
        let decl = KindDecl {
            params: NoParams::specs,
            settings: None,
            signature: SIGNATURE,
        };
        assert!(
            decl.doc("k").contains(
                "Signature: `view` (uniform), `chain` (sampled), `source` (sampled, optional: for `blur: \"reference\"`), `depth` (depth_read)."
            ),
            "{}",
            decl.doc("k")
        );
        assert!(
            decl.signature_text()
                .contains("source (sampled, optional: for blur: \"reference\")")
        );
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
        assert!(checked.len() >= 14, "{checked:?}");
        for kind in [
            "glass",
            "particles",
            "particle_light_atlas",
            "bloom",
            "taa",
            "shadow_atlas",
            "probe_capture",
            "forward_opaque",
            "deferred_composite",
        ] {
            assert!(checked.contains(&kind), "{kind} not checked: {checked:?}");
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
        // A value of another type (an old bool form) still lists the choices.
        let bool_form = parse("(mode: false)").unwrap_err().to_string();
        assert!(
            bool_form.contains("Expected \"screen\" or \"reference\" but found the boolean"),
            "{bool_form}"
        );
    }
}
