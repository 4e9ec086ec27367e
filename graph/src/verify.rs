//! The verifier: checks a schedule in contract form against the eight rules (0 to 7) of
//! docs/SCHEDULE.md.
//!
//! It shares nothing with the compile stages but the happens-before clocks (built here from the
//! schedule's own waits), so a bug in a stage shows up as a fault here. Anyone can run it on a
//! JSON schedule: `fgc verify SCHEDULE.json --frame FRAME.ron`.
//!
//! Rules (HB: queue order plus waits, transitively):
//! 0. every instance starts undefined; a barrier moves a sub-resource `from` its current state;
//!    every access finds its sub-resource in its own usage, set by a barrier that happens before
//!    it (the transition that set it, not just any earlier one in submission order);
//! 1. conflicting accesses (a write, or different usages) are HB-ordered, and the later one's
//!    queue has a barrier to its usage after the earlier access and not after the later one;
//!    a transition (a barrier that changes the state) happens after the accesses before it;
//! 2. a transient instance is first accessed by a write, after a barrier from undefined;
//! 3. transient instances overlapping in a heap are HB-ordered, every access of one before
//!    every access of the other;
//! 4. live passes (reaching an output, or with a side effect) run once in every frame, the
//!    rest are culled;
//! 5. a submission's accesses are exactly its pass's declared reads and writes;
//! 6. a wait names a signal already submitted;
//! 7. every read's `sees` names the writer its place in the file gives it, and the read
//!    happens after that write and before the next write of the sub-resource
//!    ([`versions`]).
//!
//! A barrier from a state to the same state with no hazard since the last barrier is reported
//! as redundant. Bytes and alignments ([`memory`]): a schedule's bytes are the formula's, or
//! (fgc-schedule/3) what the memory model it names gives; offsets are multiples of 256, or of
//! each resource's alignment.

mod memory;
mod versions;

use std::collections::{HashMap, HashSet};
use std::fmt;

use crate::contract::Schedule;
use crate::desc::{Lifetime, Usage};
use crate::graph::{Graph, PassId, usage_from_name, usage_writes};
use crate::hb::Clocks;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Rule {
    /// Rule 0: states and barriers.
    States,
    /// Rule 1: hazards ordered and fenced.
    Hazards,
    /// Rule 2: transients start with a write.
    TransientStart,
    /// Rule 3: aliased memory.
    Aliasing,
    /// Rule 4: culling and frames.
    Culling,
    /// Rule 5: accesses match the declaration.
    Accesses,
    /// Rule 6: waits and signals.
    Signals,
    /// Rule 7: each read sees the version its place in the file gives it.
    Versions,
    /// Not one of the eight: a barrier that changes nothing.
    Redundant,
    /// The schedule does not parse into the contract (unknown names, bad ranges).
    Malformed,
}

impl Rule {
    pub fn number(self) -> Option<u8> {
        match self {
            Rule::States => Some(0),
            Rule::Hazards => Some(1),
            Rule::TransientStart => Some(2),
            Rule::Aliasing => Some(3),
            Rule::Culling => Some(4),
            Rule::Accesses => Some(5),
            Rule::Signals => Some(6),
            Rule::Versions => Some(7),
            Rule::Redundant | Rule::Malformed => None,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Fault {
    pub rule: Rule,
    pub submission: Option<usize>,
    pub message: String,
}

impl fmt::Display for Fault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.rule.number() {
            Some(n) => write!(f, "rule {n}: ")?,
            None if self.rule == Rule::Redundant => write!(f, "redundant: ")?,
            None => write!(f, "malformed: ")?,
        }
        if let Some(s) = self.submission {
            write!(f, "submission {s}: ")?;
        }
        f.write_str(&self.message)
    }
}

struct Faults(Vec<Fault>);

impl Faults {
    fn push(&mut self, rule: Rule, submission: Option<usize>, message: String) {
        self.0.push(Fault {
            rule,
            submission,
            message,
        });
    }
}

struct InstanceInfo {
    mips: u32,
    layers: u32,
    transient: bool,
}

/// A sub-resource: (instance index, mip * layers + layer).
type Sub = (usize, u32);

fn sub_ids(
    info: &InstanceInfo,
    mips: Option<[u32; 2]>,
    layers: Option<[u32; 2]>,
) -> Option<Vec<u32>> {
    let [mb, mc] = mips.unwrap_or([0, info.mips]);
    let [lb, lc] = layers.unwrap_or([0, info.layers]);
    if mc == 0 || lc == 0 || mb + mc > info.mips || lb + lc > info.layers {
        return None;
    }
    Some(
        (mb..mb + mc)
            .flat_map(|m| (lb..lb + lc).map(move |l| m * info.layers + l))
            .collect(),
    )
}

/// All faults of `schedule` against the graph it was compiled from; empty means it verifies.
/// A schedule planned with a memory model has its bytes checked against the model only by
/// [`verify_with_model`].
pub fn verify(graph: &Graph, schedule: &Schedule) -> Vec<Fault> {
    verify_with_model(graph, schedule, None)
}

/// [`verify`], and where `model` is given, every resource's bytes and alignment are the
/// model's for its descriptor (the schedule must name that model's target).
pub fn verify_with_model(
    graph: &Graph,
    schedule: &Schedule,
    model: Option<&crate::memory_model::MemoryModel>,
) -> Vec<Fault> {
    let mut faults = Faults(Vec::new());
    let mut by_id: HashMap<&str, usize> = HashMap::new();
    let mut infos = Vec::new();
    for (i, r) in schedule.resources.iter().enumerate() {
        by_id.insert(r.id.as_str(), i);
        let Some(res) = graph
            .resource_by_name(&r.resource)
            .map(|id| graph.resource(id))
        else {
            faults.push(
                Rule::Malformed,
                None,
                format!(
                    "instance '{}' names unknown resource '{}'",
                    r.id, r.resource
                ),
            );
            infos.push(InstanceInfo {
                mips: 1,
                layers: 1,
                transient: false,
            });
            continue;
        };
        infos.push(InstanceInfo {
            mips: res.mips(),
            layers: res.layers(),
            transient: res.is_transient(),
        });
    }
    let queue_of = |name: &str| match name {
        "graphics" => Some(0),
        "compute" => Some(1),
        _ => None,
    };

    // Rule 6, and the HB clocks from the schedule's own waits.
    let mut queues = Vec::with_capacity(schedule.submissions.len());
    let mut signal_at: HashMap<(usize, u32), usize> = HashMap::new();
    let mut signalled = [0u32; 2];
    let mut waits = Vec::with_capacity(schedule.submissions.len());
    for (s, sub) in schedule.submissions.iter().enumerate() {
        let q = queue_of(&sub.queue).unwrap_or_else(|| {
            faults.push(
                Rule::Malformed,
                Some(s),
                format!("unknown queue '{}'", sub.queue),
            );
            0
        });
        queues.push(q);
        let mut list = Vec::new();
        for w in &sub.waits {
            match queue_of(&w.queue).and_then(|wq| signal_at.get(&(wq, w.signal))) {
                Some(&from) => list.push(from),
                None => faults.push(
                    Rule::Signals,
                    Some(s),
                    format!(
                        "waits for {} signal {}, which has not been submitted",
                        w.queue, w.signal
                    ),
                ),
            }
        }
        waits.push(list);
        if let Some(n) = sub.signal {
            if n != signalled[q] + 1 {
                faults.push(
                    Rule::Signals,
                    Some(s),
                    format!(
                        "signals {n} on {}, but the previous signal was {}",
                        sub.queue, signalled[q]
                    ),
                );
            }
            signalled[q] = n;
            signal_at.insert((q, n), s);
        }
    }
    let clocks = Clocks::build(&queues, &waits);

    check_states_and_hazards(schedule, &by_id, &infos, &clocks, &mut faults);
    memory::check_memory(graph, schedule, model, &mut faults);
    check_aliasing(schedule, &by_id, &infos, &clocks, &mut faults);
    check_culling(graph, schedule, &mut faults);
    check_accesses(graph, schedule, &mut faults);
    versions::check_versions(graph, schedule, &by_id, &infos, &clocks, &mut faults);
    faults.0
}

#[derive(Default)]
struct SubState {
    state: Option<String>,
    /// Accesses since the last write, and the last write itself: (submission, usage, write).
    last_write: Option<(usize, String)>,
    reads: Vec<(usize, String)>,
    /// Barriers applied: (submission, to).
    barriers: Vec<(usize, String)>,
    /// Every access in order: (usage, write); and per queue, the log length at its last barrier.
    /// A transition (a barrier that changes the state) is logged as a write: it is a hazard.
    log: Vec<(String, bool)>,
    mark: [usize; 2],
    accessed: bool,
    /// The submission of the last barrier that changed the state, and the accesses since:
    /// a transition must happen after those accesses, and before the accesses that rely on it.
    transition: Option<usize>,
    since_transition: Vec<usize>,
}

fn check_states_and_hazards(
    schedule: &Schedule,
    by_id: &HashMap<&str, usize>,
    infos: &[InstanceInfo],
    clocks: &Clocks,
    faults: &mut Faults,
) {
    let mut subs: HashMap<Sub, SubState> = HashMap::new();
    for (s, sub) in schedule.submissions.iter().enumerate() {
        for b in &sub.barriers {
            let Some(&i) = by_id.get(b.instance.as_str()) else {
                faults.push(
                    Rule::Malformed,
                    Some(s),
                    format!("barrier on unknown instance '{}'", b.instance),
                );
                continue;
            };
            let Some(ids) = sub_ids(&infos[i], b.mips, b.layers) else {
                faults.push(
                    Rule::Malformed,
                    Some(s),
                    format!(
                        "barrier on '{}' has a range outside the instance",
                        b.instance
                    ),
                );
                continue;
            };
            for id in ids {
                let st = subs.entry((i, id)).or_default();
                let current = st.state.as_deref().unwrap_or("undefined");
                if b.from != current {
                    faults.push(
                        Rule::States,
                        Some(s),
                        format!(
                            "barrier on '{}' is from {} but it is {current}",
                            b.instance, b.from
                        ),
                    );
                }
                let q = clocks.queue[s];
                let hazard_since = st.log[st.mark[q]..].iter().any(|(u, w)| *w || *u != b.to);
                if b.from == b.to && !hazard_since {
                    faults.push(Rule::Redundant, Some(s), format!("barrier on '{}' from {} to {} with no hazard since this queue's last one", b.instance, b.from, b.to));
                }
                if b.from != b.to {
                    // A transition races with any access it does not come after.
                    if let Some(&e) = st.since_transition.iter().find(|&&e| !clocks.hb(e, s)) {
                        faults.push(Rule::Hazards, Some(s), format!("barrier on '{}' from {} to {} is not ordered after submission {e}'s access", b.instance, b.from, b.to));
                    }
                    st.transition = Some(s);
                    st.since_transition.clear();
                    st.log.push((b.to.clone(), true));
                }
                st.state = Some(b.to.clone());
                st.barriers.push((s, b.to.clone()));
                st.mark[q] = st.log.len();
            }
        }
        for a in &sub.accesses {
            let Some(&i) = by_id.get(a.instance.as_str()) else {
                faults.push(
                    Rule::Malformed,
                    Some(s),
                    format!("access to unknown instance '{}'", a.instance),
                );
                continue;
            };
            let Some(ids) = sub_ids(&infos[i], a.mips, a.layers) else {
                faults.push(
                    Rule::Malformed,
                    Some(s),
                    format!(
                        "access to '{}' has a range outside the instance",
                        a.instance
                    ),
                );
                continue;
            };
            let write = usage_from_name(&a.usage).map_or(a.write, usage_writes);
            let mut reported = HashSet::new();
            for id in ids {
                let st = subs.entry((i, id)).or_default();
                let mut report = |rule: Rule, message: String| {
                    if reported.insert(rule) {
                        faults.push(rule, Some(s), message);
                    }
                };
                if st.state.as_deref() != Some(a.usage.as_str()) {
                    report(
                        Rule::States,
                        format!(
                            "'{}' is accessed as {} but is {}",
                            a.instance,
                            a.usage,
                            st.state.as_deref().unwrap_or("undefined")
                        ),
                    );
                } else if let Some(b) = st.transition.filter(|&b| !clocks.hb(b, s)) {
                    report(
                        Rule::States,
                        format!(
                            "'{}' was moved to {} by a barrier in submission {b}, which is not ordered before this access",
                            a.instance, a.usage
                        ),
                    );
                }
                if infos[i].transient && !st.accessed {
                    if !write {
                        report(
                            Rule::TransientStart,
                            format!(
                                "transient '{}' is first accessed by a read ({})",
                                a.instance, a.usage
                            ),
                        );
                    }
                    if st.barriers.is_empty() {
                        report(
                            Rule::TransientStart,
                            format!(
                                "transient '{}' has no barrier from undefined before its first access",
                                a.instance
                            ),
                        );
                    }
                }
                let conflicting = st
                    .last_write
                    .iter()
                    .chain(st.reads.iter().filter(|(_, u)| write || *u != a.usage));
                for (e, usage) in conflicting {
                    if !clocks.hb(*e, s) {
                        report(
                            Rule::Hazards,
                            format!(
                                "'{}' ({}) is not ordered after submission {e} ({usage})",
                                a.instance, a.usage
                            ),
                        );
                        continue;
                    }
                    let fenced = st.barriers.iter().any(|(b, to)| {
                        *to == a.usage
                            && clocks.queue[*b] == clocks.queue[s]
                            && *b <= s
                            && *b != *e
                            && clocks.hb(*e, *b)
                    });
                    if !fenced {
                        report(
                            Rule::Hazards,
                            format!(
                                "no barrier on '{}' to {} after submission {e} ({usage}) on this queue",
                                a.instance, a.usage
                            ),
                        );
                    }
                }
                if write {
                    st.last_write = Some((s, a.usage.clone()));
                    st.reads.clear();
                } else {
                    st.reads.push((s, a.usage.clone()));
                }
                st.accessed = true;
                st.log.push((a.usage.clone(), write));
                st.since_transition.push(s);
            }
        }
    }
}

fn check_aliasing(
    schedule: &Schedule,
    by_id: &HashMap<&str, usize>,
    infos: &[InstanceInfo],
    clocks: &Clocks,
    faults: &mut Faults,
) {
    // Per instance, per queue, first and last accessing submission.
    let mut span: Vec<[Option<(usize, usize)>; 2]> = vec![[None, None]; schedule.resources.len()];
    for (s, sub) in schedule.submissions.iter().enumerate() {
        for a in &sub.accesses {
            if let Some(&i) = by_id.get(a.instance.as_str()) {
                let q = clocks.queue[s];
                let e = span[i][q].get_or_insert((s, s));
                e.1 = s;
            }
        }
    }
    let mut placed: Vec<(u32, u64, u64, usize)> = Vec::new();
    for (i, r) in schedule.resources.iter().enumerate() {
        match (r.heap, r.offset, infos[i].transient) {
            (Some(heap), Some(offset), true) => {
                // An alignment that is no power of two is `check_memory`'s fault.
                let alignment = r.alignment.filter(|a| a.is_power_of_two()).unwrap_or(256);
                if offset % alignment != 0 {
                    faults.push(
                        Rule::Malformed,
                        None,
                        format!(
                            "'{}' is at offset {offset}, not a multiple of {alignment}",
                            r.id
                        ),
                    );
                }
                match schedule.heaps.iter().find(|h| h.id == heap) {
                    Some(h) if offset + r.bytes <= h.bytes => {}
                    _ => faults.push(
                        Rule::Malformed,
                        None,
                        format!("'{}' does not fit in heap {heap}", r.id),
                    ),
                }
                placed.push((heap, offset, offset + r.bytes, i));
            }
            (Some(_), _, false) | (_, Some(_), false) => faults.push(
                Rule::Aliasing,
                None,
                format!(
                    "'{}' is {} but is placed in a heap; only transients alias",
                    r.id, r.lifetime
                ),
            ),
            (_, _, true) => faults.push(
                Rule::Malformed,
                None,
                format!("transient '{}' has no heap placement", r.id),
            ),
            _ => {}
        }
    }
    placed.sort_unstable();
    for (k, &(heap, start, end, i)) in placed.iter().enumerate() {
        for &(heap2, start2, end2, j) in &placed[k + 1..] {
            if heap2 != heap || start2 >= end {
                break;
            }
            if start2 >= end2 || start >= end {
                continue;
            }
            let before = |x: usize, y: usize| {
                span[x].iter().flatten().all(|&(_, lx)| {
                    span[y]
                        .iter()
                        .flatten()
                        .all(|&(fy, _)| lx < fy && clocks.hb(lx, fy))
                })
            };
            if !(before(i, j) || before(j, i)) {
                let (a, b) = (&schedule.resources[i].id, &schedule.resources[j].id);
                faults.push(
                    Rule::Aliasing,
                    None,
                    format!("'{a}' and '{b}' share memory in heap {heap} but are alive together"),
                );
            }
        }
    }
}

/// Rule 4, with its own liveness: from the roots, a pass is live when a live pass reads a
/// version of a sub-resource it writes or builds on: the read sees the writers declared
/// before it, or (with none before it, and for last frame's copy) every writer.
fn check_culling(graph: &Graph, schedule: &Schedule, faults: &mut Faults) {
    let n = graph.passes.len();
    let mut writers: HashMap<(usize, usize), Vec<usize>> = HashMap::new();
    for p in 0..n {
        for a in graph
            .accesses_of(PassId(p as u32))
            .iter()
            .filter(|a| a.is_write())
        {
            let layers = graph.resource(a.resource).layers();
            for sub in a.subresources(layers) {
                writers
                    .entry((a.resource.index(), sub))
                    .or_default()
                    .push(p);
            }
        }
    }
    let mut live = vec![false; n];
    let mut stack: Vec<usize> = (0..n)
        .filter(|&p| {
            graph.passes[p].side_effect
                || graph
                    .accesses_of(PassId(p as u32))
                    .iter()
                    .any(|a| a.is_write() && graph.outputs.contains(&a.resource))
        })
        .collect();
    for &p in &stack {
        live[p] = true;
    }
    while let Some(p) = stack.pop() {
        for a in graph
            .accesses_of(PassId(p as u32))
            .iter()
            // A storage_read_write reads the version before it as well as writing the next.
            .filter(|a| !a.is_write() || a.usage == Usage::StorageReadWrite)
        {
            let layers = graph.resource(a.resource).layers();
            for sub in a.subresources(layers) {
                let all = writers
                    .get(&(a.resource.index(), sub))
                    .map_or(&[][..], Vec::as_slice);
                let before = all.iter().take_while(|&&w| w < p).count();
                let seen = if before > 0 && !a.previous {
                    &all[..before]
                } else {
                    all
                };
                for &w in seen {
                    if !live[w] {
                        live[w] = true;
                        stack.push(w);
                    }
                }
            }
        }
    }
    let mut count: HashMap<(&str, u32), usize> = HashMap::new();
    for s in &schedule.submissions {
        *count.entry((s.pass.as_str(), s.frame)).or_default() += 1;
    }
    let culled: HashSet<&str> = schedule.culled.iter().map(|c| c.pass.as_str()).collect();
    for (p, pass) in graph.passes.iter().enumerate() {
        if live[p] {
            for f in 0..schedule.frames {
                let c = count.get(&(pass.name.as_str(), f)).copied().unwrap_or(0);
                if c != 1 {
                    faults.push(
                        Rule::Culling,
                        None,
                        format!("live pass '{}' runs {c} times in frame {f}", pass.name),
                    );
                }
            }
            if culled.contains(pass.name.as_str()) {
                faults.push(
                    Rule::Culling,
                    None,
                    format!("live pass '{}' is listed as culled", pass.name),
                );
            }
        } else {
            if (0..schedule.frames).any(|f| count.contains_key(&(pass.name.as_str(), f))) {
                faults.push(
                    Rule::Culling,
                    None,
                    format!("pass '{}' reaches no output but is scheduled", pass.name),
                );
            }
            if !culled.contains(pass.name.as_str()) {
                faults.push(
                    Rule::Culling,
                    None,
                    format!(
                        "pass '{}' reaches no output but is not listed as culled",
                        pass.name
                    ),
                );
            }
        }
    }
    for s in &schedule.submissions {
        if s.frame >= schedule.frames {
            faults.push(
                Rule::Culling,
                Some(s.index),
                format!(
                    "'{}' runs in frame {}, past the {} frames",
                    s.pass, s.frame, schedule.frames
                ),
            );
        }
    }
}

/// Rule 5: the instance names follow from the lifetimes (`name@f`, `name`, `name[f % 2]`).
fn check_accesses(graph: &Graph, schedule: &Schedule, faults: &mut Faults) {
    for (s, sub) in schedule.submissions.iter().enumerate() {
        let Some(pass) = graph.pass_by_name(&sub.pass) else {
            faults.push(
                Rule::Accesses,
                Some(s),
                format!("pass '{}' is not in the frame", sub.pass),
            );
            continue;
        };
        let f = sub.frame;
        let mut expected: Vec<(String, String, [u32; 2], [u32; 2])> = graph
            .accesses_of(pass)
            .iter()
            .map(|a| {
                let r = graph.resource(a.resource);
                let instance = match r.lifetime {
                    Lifetime::Transient => format!("{}@{f}", r.name),
                    Lifetime::Persistent | Lifetime::Imported => r.name.to_string(),
                    Lifetime::History if a.previous => format!("{}[{}]", r.name, (f + 1) % 2),
                    Lifetime::History => format!("{}[{}]", r.name, f % 2),
                };
                (
                    instance,
                    crate::graph::usage_name(a.usage).to_string(),
                    [a.mips.0, a.mips.1],
                    [a.layers.0, a.layers.1],
                )
            })
            .collect();
        let extent = |name: &str| {
            schedule
                .resources
                .iter()
                .find(|r| r.id == name)
                .map_or((1, 1), |r| (r.mips.unwrap_or(1), r.layers.unwrap_or(1)))
        };
        let mut actual: Vec<(String, String, [u32; 2], [u32; 2])> = sub
            .accesses
            .iter()
            .map(|a| {
                let (mips, layers) = extent(&a.instance);
                (
                    a.instance.clone(),
                    a.usage.clone(),
                    a.mips.unwrap_or([0, mips]),
                    a.layers.unwrap_or([0, layers]),
                )
            })
            .collect();
        expected.sort();
        actual.sort();
        if expected != actual {
            let show = |v: &[(String, String, [u32; 2], [u32; 2])]| {
                v.iter()
                    .map(|(i, u, _, _)| format!("{i} {u}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            faults.push(
                Rule::Accesses,
                Some(s),
                format!(
                    "'{}' accesses [{}] but declares [{}]",
                    sub.pass,
                    show(&actual),
                    show(&expected)
                ),
            );
        }
        for a in &sub.accesses {
            if usage_from_name(&a.usage).is_some_and(|u| usage_writes(u) != a.write) {
                faults.push(
                    Rule::Accesses,
                    Some(s),
                    format!(
                        "access to '{}' as {} has write = {}",
                        a.instance, a.usage, a.write
                    ),
                );
            }
        }
    }
}
