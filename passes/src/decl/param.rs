//! A kind's params: [`params!`] (each param's type, default, range and one-line doc, from which
//! the serde struct, the range checks and the doc rows follow) and [`choices!`] (a string choice
//! as an enum whose index is the shader's value).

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

#[cfg(test)]
mod tests {
    use super::*;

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
