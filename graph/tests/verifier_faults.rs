//! The verifier can fail: schedules broken on purpose, each expecting its fault.
//!
//! Each test compiles the fan/chain graph (two queues, aliasing, cross-queue waits), checks it
//! verifies, breaks one thing, and expects the rule that thing violates.

use fg_graph::contract::{self, Schedule};
use fg_graph::verify::{Rule, verify};
use fg_graph::{Graph, Options, compile, synth, validate::validate};

fn compiled() -> (Graph, Schedule) {
    let graph = validate(&synth::fan_chain(4), &Default::default()).unwrap();
    let schedule = contract::from_schedule(&graph, &compile(&graph, &Options::default()).unwrap());
    assert!(
        verify(&graph, &schedule).is_empty(),
        "the unbroken schedule must verify"
    );
    (graph, schedule)
}

fn rules(graph: &Graph, schedule: &Schedule) -> Vec<Rule> {
    let mut rules: Vec<Rule> = verify(graph, schedule)
        .into_iter()
        .map(|f| f.rule)
        .collect();
    rules.dedup();
    rules
}

fn index_of(schedule: &Schedule, pass: &str, frame: u32) -> usize {
    schedule
        .submissions
        .iter()
        .position(|s| s.pass == pass && s.frame == frame)
        .unwrap()
}

#[test]
fn dropping_a_barrier_is_a_state_fault() {
    let (graph, mut schedule) = compiled();
    let s = index_of(&schedule, "combine", 0);
    let dropped = schedule.submissions[s].barriers.remove(0);
    let faults = verify(&graph, &schedule);
    assert!(
        faults.iter().any(|f| f.rule == Rule::States
            && f.submission == Some(s)
            && f.message.contains(&dropped.instance)),
        "{faults:#?}"
    );
}

#[test]
fn dropping_a_wait_leaves_a_hazard_unordered() {
    let (graph, mut schedule) = compiled();
    let s = schedule
        .submissions
        .iter()
        .position(|s| !s.waits.is_empty())
        .expect("fan/chain has cross-queue waits");
    schedule.submissions[s].waits.clear();
    assert!(rules(&graph, &schedule).contains(&Rule::Hazards));
}

#[test]
fn overlapping_two_live_aliased_instances_is_an_aliasing_fault() {
    let (graph, mut schedule) = compiled();
    // albedo lives from gbuffer to final; put it on top of fan3's (larger) output.
    let fan = schedule
        .resources
        .iter()
        .find(|r| r.id == "fan3_out@0")
        .unwrap()
        .clone();
    let albedo = schedule
        .resources
        .iter_mut()
        .find(|r| r.id == "albedo@0")
        .unwrap();
    albedo.heap = fan.heap;
    albedo.offset = fan.offset;
    assert_eq!(rules(&graph, &schedule), vec![Rule::Aliasing]);
}

#[test]
fn a_consumer_before_its_producer_reads_an_undefined_transient() {
    let (graph, mut schedule) = compiled();
    let producer = index_of(&schedule, "gbuffer", 0);
    let consumer = index_of(&schedule, "fan3", 0);
    schedule.submissions.swap(producer, consumer);
    let rules = rules(&graph, &schedule);
    assert!(rules.contains(&Rule::TransientStart), "{rules:?}");
    assert!(rules.contains(&Rule::States), "{rules:?}");
}

#[test]
fn a_missing_submission_of_a_live_pass_is_a_culling_fault() {
    let (graph, mut schedule) = compiled();
    let s = index_of(&schedule, "final", schedule.frames - 1);
    schedule.submissions.remove(s);
    assert!(rules(&graph, &schedule).contains(&Rule::Culling));
}

#[test]
fn scheduling_a_culled_pass_is_a_culling_fault() {
    let (graph, mut schedule) = compiled();
    schedule.culled.clear();
    assert_eq!(rules(&graph, &schedule), vec![Rule::Culling]);
}

#[test]
fn an_access_the_pass_does_not_declare_is_an_access_fault() {
    let (graph, mut schedule) = compiled();
    let s = index_of(&schedule, "fan4", 0);
    schedule.submissions[s].accesses.pop();
    assert!(rules(&graph, &schedule).contains(&Rule::Accesses));
}

#[test]
fn waiting_for_a_signal_not_yet_submitted_is_a_signal_fault() {
    let (graph, mut schedule) = compiled();
    let s = schedule
        .submissions
        .iter()
        .position(|s| !s.waits.is_empty())
        .unwrap();
    schedule.submissions[s].waits[0].signal += 100;
    assert!(rules(&graph, &schedule).contains(&Rule::Signals));
}

#[test]
fn a_repeated_barrier_is_redundant() {
    let (graph, mut schedule) = compiled();
    let s = index_of(&schedule, "combine", 0);
    let mut again = schedule.submissions[s].barriers[0].clone();
    again.from = again.to.clone();
    schedule.submissions[s].barriers.insert(1, again);
    assert_eq!(rules(&graph, &schedule), vec![Rule::Redundant]);
}

#[test]
fn a_write_after_write_in_one_usage_still_needs_its_barrier() {
    // Two passes write one buffer as storage_write: the second one's barrier
    // storage_write -> storage_write is a real hazard, not redundancy.
    let source = r#"Frame(name: "waw", outputs: ["counts"],
        resources: [Buffer(name: "counts", bytes: 256)],
        passes: [
            Pass(name: "first", kind: "k", writes: [(resource: "counts", usage: StorageWrite)]),
            Pass(name: "second", kind: "k", writes: [(resource: "counts", usage: StorageWrite)]),
        ])"#;
    let compiled = fg_graph::compile_source("waw.ron", source, &Options::default()).unwrap();
    let graph = compiled.graph;
    let mut schedule = contract::from_schedule(&graph, &compiled.schedule);
    assert!(verify(&graph, &schedule).is_empty());
    let s = index_of(&schedule, "second", 0);
    assert_eq!(schedule.submissions[s].barriers[0].from, "storage_write");
    assert_eq!(schedule.submissions[s].barriers[0].to, "storage_write");
    schedule.submissions[s].barriers.clear();
    assert!(rules(&graph, &schedule).contains(&Rule::Hazards));
}

/// Two independent passes, one per queue: `a` writes `x` on graphics, `b` writes `y` on compute.
fn two_queues() -> (Graph, Schedule) {
    let source = r#"Frame(name: "two", outputs: ["x", "y"],
        resources: [Texture(name: "x", format: "rgba8unorm"), Buffer(name: "y", bytes: 256)],
        passes: [
            Pass(name: "a", kind: "k", writes: [(resource: "x", usage: ColorAttachment)]),
            Pass(name: "b", kind: "k", queue: AsyncCompute, writes: [(resource: "y", usage: StorageWrite)]),
        ])"#;
    let compiled = fg_graph::compile_source("two.ron", source, &Options::default()).unwrap();
    let schedule = contract::from_schedule(&compiled.graph, &compiled.schedule);
    assert!(verify(&compiled.graph, &schedule).is_empty());
    (compiled.graph, schedule)
}

#[test]
fn a_transition_on_the_other_queue_not_ordered_before_the_access_is_a_state_fault() {
    let (graph, mut schedule) = two_queues();
    // Run `b` first, and let it carry the transition `a`'s write relies on, with no wait.
    let (a, b) = (index_of(&schedule, "a", 0), index_of(&schedule, "b", 0));
    schedule.submissions.swap(a, b);
    let (a, b) = (b, a);
    let moved = schedule.submissions[a].barriers.remove(0);
    assert_eq!(moved.instance, "x@0");
    schedule.submissions[b].barriers.push(moved);
    for (i, s) in schedule.submissions.iter_mut().enumerate() {
        s.index = i;
    }
    let faults = verify(&graph, &schedule);
    assert!(
        faults.iter().any(|f| f.rule == Rule::States && f.message.contains("not ordered before this access")),
        "{faults:#?}"
    );
}

#[test]
fn a_stray_transition_racing_an_access_on_the_other_queue_is_a_hazard() {
    let (graph, mut schedule) = two_queues();
    let b = index_of(&schedule, "b", 0);
    let a = index_of(&schedule, "a", 0);
    assert!(a < b);
    schedule.submissions[b]
        .barriers
        .push(fg_graph::contract::Barrier {
            instance: "x@0".into(),
            from: "color_attachment".into(),
            to: "sampled".into(),
            mips: None,
            layers: None,
        });
    let faults = verify(&graph, &schedule);
    assert!(
        faults
            .iter()
            .any(|f| f.rule == Rule::Hazards && f.message.contains("not ordered after submission")),
        "{faults:#?}"
    );
}

/// The DOOM transparency step on two queues: `blur` (async compute) reads `lit` as `opaque`
/// left it, then `transparents` (graphics) overwrites `lit` in place, so it waits for `blur`.
const READ_THEN_OVERWRITE: &str = r#"Frame(
    name: "read_then_overwrite",
    outputs: ["out"],
    resources: [
        Texture(name: "lit", format: "rgba16float"),
        Texture(name: "chain", format: "rgba16float", size: Relative(0.5)),
        Texture(name: "out", format: "rgba8unorm"),
    ],
    passes: [
        Pass(name: "opaque", kind: "k", writes: [(resource: "lit", usage: ColorAttachment)]),
        Pass(name: "blur", kind: "k", queue: AsyncCompute,
            reads: [(resource: "lit", usage: Sampled)],
            writes: [(resource: "chain", usage: StorageWrite)]),
        Pass(name: "transparents", kind: "k",
            reads: [(resource: "chain", usage: Sampled)],
            writes: [(resource: "lit", usage: ColorAttachment)]),
        Pass(name: "resolve", kind: "k",
            reads: [(resource: "lit", usage: Sampled)],
            writes: [(resource: "out", usage: ColorAttachment)]),
    ],
)"#;

fn versioned() -> (Graph, Schedule) {
    let compiled = fg_graph::compile_source(
        "read_then_overwrite.ron",
        READ_THEN_OVERWRITE,
        &Options::default(),
    )
    .unwrap();
    let schedule = contract::from_schedule(&compiled.graph, &compiled.schedule);
    assert!(
        verify(&compiled.graph, &schedule).is_empty(),
        "the unbroken schedule must verify"
    );
    (compiled.graph, schedule)
}

/// `blur`'s read of `lit` in frame 0.
fn blur_read(schedule: &mut Schedule) -> &mut contract::Access {
    let s = index_of(schedule, "blur", 0);
    schedule.submissions[s]
        .accesses
        .iter_mut()
        .find(|a| a.instance == "lit@0")
        .unwrap()
}

fn versions_fault_at(graph: &Graph, schedule: &Schedule, submission: usize) -> bool {
    verify(graph, schedule)
        .iter()
        .any(|f| f.rule == Rule::Versions && f.submission == Some(submission))
}

#[test]
fn the_read_between_two_writers_sees_the_first_and_the_second_waits_for_it() {
    let (_, mut schedule) = versioned();
    let (opaque, transparents) = (
        index_of(&schedule, "opaque", 0),
        index_of(&schedule, "transparents", 0),
    );
    assert_eq!(
        blur_read(&mut schedule).sees,
        Some(contract::Sees::One(Some(opaque)))
    );
    assert!(
        !schedule.submissions[transparents].waits.is_empty(),
        "the overwrite waits for the async read"
    );
}

#[test]
fn a_read_claiming_the_later_writers_version_is_a_versions_fault() {
    let (graph, mut schedule) = versioned();
    let transparents = index_of(&schedule, "transparents", 0);
    blur_read(&mut schedule).sees = Some(contract::Sees::One(Some(transparents)));
    assert!(versions_fault_at(
        &graph,
        &schedule,
        index_of(&schedule, "blur", 0)
    ));
}

#[test]
fn a_read_claiming_contents_from_before_the_schedule_is_a_versions_fault() {
    let (graph, mut schedule) = versioned();
    blur_read(&mut schedule).sees = Some(contract::Sees::One(None));
    assert!(versions_fault_at(
        &graph,
        &schedule,
        index_of(&schedule, "blur", 0)
    ));
}

#[test]
fn a_read_without_sees_is_a_versions_fault() {
    let (graph, mut schedule) = versioned();
    blur_read(&mut schedule).sees = None;
    assert!(versions_fault_at(
        &graph,
        &schedule,
        index_of(&schedule, "blur", 0)
    ));
}

#[test]
fn an_overwrite_not_waiting_for_the_read_of_the_old_version_is_a_versions_fault() {
    let (graph, mut schedule) = versioned();
    let transparents = index_of(&schedule, "transparents", 0);
    schedule.submissions[transparents].waits.clear();
    let faults = verify(&graph, &schedule);
    let blur = index_of(&schedule, "blur", 0);
    assert!(
        faults.iter().any(|f| f.rule == Rule::Versions
            && f.submission == Some(blur)
            && f.message
                .contains(&format!("before submission {transparents}"))),
        "{faults:#?}"
    );
}

#[test]
fn a_read_moved_before_the_writer_it_sees_is_a_versions_fault() {
    let (graph, mut schedule) = versioned();
    // blur on the compute queue no longer waits for opaque: its read of lit races the write.
    let blur = index_of(&schedule, "blur", 0);
    schedule.submissions[blur].waits.clear();
    let faults = verify(&graph, &schedule);
    assert!(
        faults.iter().any(|f| f.rule == Rule::Versions
            && f.submission == Some(blur)
            && f.message.contains("not ordered after")),
        "{faults:#?}"
    );
}
