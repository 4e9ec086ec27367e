//! Rule 7: every read sees the version its place in the file gives it.
//!
//! Derived here from the frame alone, per sub-resource (docs/SCHEDULE.md): a read sees the last
//! writer declared before it in its frame; with none, a transient's read sees the frame's last
//! writer, and any other resource's read sees the last writer of the frame that last wrote its
//! instance (the previous frame, two back for a History resource's own copy), or nothing
//! before the schedule's first frames. A `previous` read sees last frame's last writer. The
//! schedule's `sees` must name that writer's submission, and the read must happen after it and
//! before the next write of that sub-resource, so that the GPU gives it exactly that version.

use std::collections::HashMap;

use crate::contract::Schedule;
use crate::desc::Lifetime;
use crate::graph::{Graph, PassId, ResourceId};
use crate::hb::Clocks;

use super::{Faults, InstanceInfo, Rule, sub_ids};

pub(super) fn check_versions(
    graph: &Graph,
    schedule: &Schedule,
    by_id: &HashMap<&str, usize>,
    infos: &[InstanceInfo],
    clocks: &Clocks,
    faults: &mut Faults,
) {
    // Per (resource, sub-resource), the passes that declare a write of it, in declaration order.
    let mut writers: HashMap<(usize, usize), Vec<usize>> = HashMap::new();
    for p in 0..graph.passes.len() {
        for a in graph
            .accesses_of(PassId(p as u32))
            .iter()
            .filter(|a| a.is_write())
        {
            for sub in a.subresources(graph.resource(a.resource).layers()) {
                writers
                    .entry((a.resource.index(), sub))
                    .or_default()
                    .push(p);
            }
        }
    }
    let submission_of: HashMap<(&str, u32), usize> = schedule
        .submissions
        .iter()
        .enumerate()
        .map(|(s, sub)| ((sub.pass.as_str(), sub.frame), s))
        .collect();
    // Per (instance, sub-resource), the submissions that write it, in order.
    let mut writes: HashMap<(usize, u32), Vec<usize>> = HashMap::new();
    for (s, sub) in schedule.submissions.iter().enumerate() {
        for a in sub.accesses.iter().filter(|a| a.write) {
            let Some(&i) = by_id.get(a.instance.as_str()) else {
                continue;
            };
            for id in sub_ids(&infos[i], a.mips, a.layers).into_iter().flatten() {
                writes.entry((i, id)).or_default().push(s);
            }
        }
    }
    let resources: HashMap<&str, ResourceId> = (0..graph.resources.len())
        .map(|r| (graph.resources[r].name.as_str(), ResourceId(r as u32)))
        .collect();
    let passes: HashMap<&str, PassId> = (0..graph.passes.len())
        .map(|p| (graph.passes[p].name.as_str(), PassId(p as u32)))
        .collect();
    let resource_of: Vec<Option<ResourceId>> = schedule
        .resources
        .iter()
        .map(|r| resources.get(r.resource.as_str()).copied())
        .collect();
    for (s, sub) in schedule.submissions.iter().enumerate() {
        let Some(&pass) = passes.get(sub.pass.as_str()) else {
            continue; // rule 5 reports it
        };
        let f = sub.frame as i64;
        for a in sub.accesses.iter().filter(|a| !a.write) {
            let Some(&i) = by_id.get(a.instance.as_str()) else {
                continue; // malformed, reported by rule 0
            };
            let Some(r) = resource_of[i] else {
                continue;
            };
            let resource = graph.resource(r);
            let previous = resource.lifetime == Lifetime::History
                && a.instance == format!("{}[{}]", resource.name, (sub.frame + 1) % 2);
            let Some(ids) = sub_ids(&infos[i], a.mips, a.layers) else {
                continue;
            };
            let Some(sees) = &a.sees else {
                faults.push(
                    Rule::Versions,
                    Some(s),
                    format!("read of '{}' does not say which write it sees", a.instance),
                );
                continue;
            };
            for (k, &id) in ids.iter().enumerate() {
                let declared = writers
                    .get(&(r.index(), id as usize))
                    .map_or(&[][..], Vec::as_slice);
                let before = declared.partition_point(|&w| w < pass.index());
                // The writer whose version the file gives this read, and its frame.
                let expected = match (declared.last(), previous) {
                    (None, _) => None,
                    (Some(&last), true) => Some((last, f - 1)),
                    (Some(_), false) if before > 0 => Some((declared[before - 1], f)),
                    (Some(&last), false) => match resource.lifetime {
                        Lifetime::Transient => Some((last, f)),
                        Lifetime::History => Some((last, f - 2)),
                        Lifetime::Persistent | Lifetime::Imported => Some((last, f - 1)),
                    },
                };
                let expected = expected.filter(|&(_, frame)| frame >= 0);
                let want = match expected {
                    None => None,
                    Some((w, frame)) => {
                        let name = graph.passes[w].name.as_str();
                        match submission_of.get(&(name, frame as u32)) {
                            Some(&w) => Some(w),
                            None => {
                                faults.push(Rule::Versions, Some(s), format!("'{}' reads the version '{name}' writes in frame {frame}, which is not scheduled", a.instance));
                                break;
                            }
                        }
                    }
                };
                let got = sees.of(k);
                if got != Some(want) {
                    let show = |x: Option<usize>| x.map_or("null".to_string(), |w| w.to_string());
                    let got = got.map_or("nothing".to_string(), show);
                    faults.push(Rule::Versions, Some(s), format!("read of '{}' says it sees {got}, but its place in the file gives it submission {}", a.instance, show(want)));
                    break;
                }
                if let Some(w) = want
                    && !(w < s && clocks.hb(w, s))
                {
                    faults.push(Rule::Versions, Some(s), format!("read of '{}' is not ordered after submission {w}, whose version it sees", a.instance));
                    break;
                }
                let all = writes.get(&(i, id)).map_or(&[][..], Vec::as_slice);
                let next = all.get(want.map_or(0, |w| all.partition_point(|&x| x <= w)));
                if let Some(&next) = next
                    && !(s < next && clocks.hb(s, next))
                {
                    faults.push(Rule::Versions, Some(s), format!("read of '{}' is not ordered before submission {next}, the next write after the version it sees", a.instance));
                    break;
                }
            }
        }
    }
}
