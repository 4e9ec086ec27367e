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

mod param;
mod signature;
mod uniform;

pub use param::*;
pub(crate) use param::{choices, params};
pub use signature::*;
pub(crate) use uniform::settings;
pub use uniform::*;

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
        out.push_str(&format!(
            "Signature: {}.\n",
            signature::quoted_signature_text(self.signature, "`")
        ));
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

#[cfg(test)]
mod tests {
    use super::*;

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
}
