//! A kind's access signature: its [`Slot`]s by name and usage, optional ones for a condition,
//! which slot each access of a pass is ([`assign_slots`]) and the check of a pass's accesses
//! against them ([`check_accesses`]).

use fg_graph::desc::Usage;
use fg_graph::graph::usage_name;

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
    quoted_signature_text(signature, "")
}

/// [`signature_text`] with each name and condition between `quote`s (the docs' code spans).
pub(super) fn quoted_signature_text(signature: &[Slot], quote: &str) -> String {
    let slots: Vec<String> = signature
        .iter()
        .map(|s| match s.when {
            None => format!("{quote}{}{quote} ({})", s.name, usage_name(s.usage)),
            Some(when) => format!(
                "{quote}{}{quote} ({}, optional: for {quote}{when}{quote})",
                s.name,
                usage_name(s.usage)
            ),
        })
        .collect();
    slots.join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::decl::{KindDecl, NoParams, Params};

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
}
