//! Bytes and alignments. Without a memory model (fgc-schedule/2) every instance's bytes are
//! the contract's formula and no resource carries an alignment. With one (fgc-schedule/3,
//! `memory_model` naming the target) every resource carries its alignment, a power of two of
//! at least 256, and its bytes are the target's: checked against a model when one is given,
//! else only above zero (the model is the target's word, not the schedule's).

use std::collections::HashMap;

use super::{Faults, Rule};
use crate::contract::{FORMAT, MODEL_FORMAT, Schedule};
use crate::graph::{Graph, usage_from_name};
use crate::memory_model::{Descriptor, MemoryModel, Usages};

pub(super) fn check_memory(
    graph: &Graph,
    schedule: &Schedule,
    model: Option<&MemoryModel>,
    faults: &mut Faults,
) {
    let mut malformed = |message: String| faults.push(Rule::Malformed, None, message);
    let planned = schedule.memory_model.as_ref();
    let expected_format = if planned.is_some() {
        MODEL_FORMAT
    } else {
        FORMAT
    };
    if schedule.format != expected_format {
        malformed(format!(
            "format is '{}', but a schedule {} a memory model is '{expected_format}'",
            schedule.format,
            if planned.is_some() { "with" } else { "without" }
        ));
    }
    match (planned, model) {
        (None, Some(m)) => malformed(format!(
            "the schedule was planned without a memory model, not with '{}'",
            m.target
        )),
        (Some(p), Some(m)) if p.target != m.target => malformed(format!(
            "the schedule was planned with the memory model of '{}', not '{}'",
            p.target, m.target
        )),
        _ => {}
    }
    // Per resource, the usages of its instances' accesses: the descriptor's usages.
    let mut usages: HashMap<&str, Usages> = HashMap::new();
    let resource_of: HashMap<&str, &str> = schedule
        .resources
        .iter()
        .map(|r| (r.id.as_str(), r.resource.as_str()))
        .collect();
    for a in schedule.submissions.iter().flat_map(|s| &s.accesses) {
        if let (Some(&resource), Some(usage)) = (
            resource_of.get(a.instance.as_str()),
            usage_from_name(&a.usage),
        ) {
            usages.entry(resource).or_default().insert(usage);
        }
    }
    for r in &schedule.resources {
        let Some(res) = graph
            .resource_by_name(&r.resource)
            .map(|id| graph.resource(id))
        else {
            continue; // an unknown resource is verify's own fault
        };
        match (planned, r.alignment) {
            (None, Some(_)) => malformed(format!(
                "'{}' has an alignment, but the schedule names no memory model",
                r.id
            )),
            (Some(_), None) => malformed(format!(
                "'{}' has no alignment, but the schedule was planned with a memory model",
                r.id
            )),
            (Some(_), Some(a)) if !a.is_power_of_two() || a < 256 => malformed(format!(
                "'{}' has alignment {a}, not a power of two of at least 256",
                r.id
            )),
            _ => {}
        }
        if planned.is_none() && r.bytes != res.bytes() {
            malformed(format!(
                "'{}' has {} bytes, but the formula gives {}",
                r.id,
                r.bytes,
                res.bytes()
            ));
        }
        if planned.is_some() && r.bytes == 0 {
            malformed(format!("'{}' has 0 bytes", r.id));
        }
        let (Some(model), Some(_), Some(&usages)) =
            (model, planned, usages.get(r.resource.as_str()))
        else {
            continue;
        };
        let descriptor = Descriptor::of(&res.kind, usages);
        match model.needs.get(&descriptor) {
            None => malformed(format!(
                "'{}': the memory model has no entry for {descriptor}",
                r.id
            )),
            Some(need) => {
                if r.bytes != need.bytes {
                    malformed(format!(
                        "'{}' has {} bytes, but the memory model gives {}",
                        r.id, r.bytes, need.bytes
                    ));
                }
                if r.alignment.is_some_and(|a| a != need.placement_alignment()) {
                    malformed(format!(
                        "'{}' has alignment {:?}, but the memory model gives {}",
                        r.id,
                        r.alignment,
                        need.placement_alignment()
                    ));
                }
            }
        }
    }
}
