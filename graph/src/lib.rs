//! fg-graph: the GPU-free frame-graph compiler of fgc.
//!
//! Data flows one way: text -> [`desc::FrameDesc`] ([`parse`]) -> [`Graph`] ([`validate`])
//! -> the [`stages`] -> [`Schedule`] -> {[`contract`] (JSON/RON), [`emit`] (DOT), [`verify`],
//! [`simulate`]}. Each stage is a pure function in its own file.

pub mod contract;
pub mod desc;
pub mod emit;
pub mod error;
pub mod flat_lists;
pub mod graph;
pub mod hb;
pub mod memory_model;
pub mod name;
pub mod parse;
pub mod schedule;
pub mod simulate;
pub mod stages;
pub mod synth;
pub mod texel;
pub mod validate;
pub mod verify;
pub mod versions;

use std::sync::Arc;
use std::time::Instant;

pub use error::{ErrorKind, FrameErrors, GraphError};
pub use graph::Graph;
pub use schedule::Schedule;

use schedule::{Culled, Stats, Submission, Wait};
use stages::{alias, barriers, cull, lifetimes, order, sync, unroll};

/// Compiler switches, in the spirit of Unreal RDG's console variables.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Options {
    /// Run live passes exactly in declaration order (refused if that order breaks a dependency).
    pub declaration_order: bool,
    /// Give every transient instance memory of its own.
    pub no_alias: bool,
}

/// A validated graph and its schedule.
#[derive(Clone, Debug)]
pub struct Compiled {
    pub graph: Graph,
    pub schedule: Schedule,
}

/// Parses, validates and compiles a frame description. `path` names the file in errors.
pub fn compile_source(
    path: &str,
    source: &str,
    options: &Options,
) -> Result<Compiled, FrameErrors> {
    compile_source_with_model(path, source, options, None)
}

/// [`compile_source`] with a target's memory model ([`compile_with_model`]).
pub fn compile_source_with_model(
    path: &str,
    source: &str,
    options: &Options,
    model: Option<&memory_model::MemoryModel>,
) -> Result<Compiled, FrameErrors> {
    let errors = |errors| FrameErrors {
        path: path.to_string(),
        source: Arc::new(source.to_string()),
        errors,
    };
    let (desc, map) = parse::parse(source).map_err(|e| errors(vec![e]))?;
    let graph = validate::validate(&desc, &map).map_err(errors)?;
    let schedule = compile_with_model(&graph, options, model).map_err(|e| errors(vec![e]))?;
    Ok(Compiled { graph, schedule })
}

/// Reads and compiles a frame description file.
pub fn compile_file(path: &std::path::Path, options: &Options) -> Result<Compiled, FrameErrors> {
    compile_file_with_model(path, options, None)
}

/// [`compile_file`] with a target's memory model ([`compile_with_model`]).
pub fn compile_file_with_model(
    path: &std::path::Path,
    options: &Options,
    model: Option<&memory_model::MemoryModel>,
) -> Result<Compiled, FrameErrors> {
    let shown = path.display().to_string();
    let source = std::fs::read_to_string(path).map_err(|e| FrameErrors {
        path: shown.clone(),
        source: Arc::new(String::new()),
        errors: vec![
            GraphError::new(ErrorKind::Syntax, format!("cannot read {shown}: {e}"))
                .help("check the path; frame descriptions live in frames/"),
        ],
    })?;
    compile_source_with_model(&shown, &source, options, model)
}

/// Runs the compile stages on a validated graph.
pub fn compile(graph: &Graph, options: &Options) -> Result<Schedule, GraphError> {
    compile_with_model(graph, options, None)
}

/// Runs the compile stages with a target's memory model: instances take the model's bytes
/// and heap offsets its alignments (at least 256). Without one, the contract's formula.
/// A resource the model has no entry for is an error.
pub fn compile_with_model(
    graph: &Graph,
    options: &Options,
    model: Option<&memory_model::MemoryModel>,
) -> Result<Schedule, GraphError> {
    let started = Instant::now();
    let live = cull::cull(graph);
    let needs = model.map(|m| m.needs_of(graph, &live)).transpose()?;
    let order = if options.declaration_order {
        order::declaration_order(graph, &live)?
    } else {
        order::order(graph, &live)
    };
    let unrolled = unroll::unroll(graph, &order);
    let lifetimes::Lifetimes {
        mut instances,
        accesses,
        table,
    } = lifetimes::lifetimes(graph, &unrolled, needs.as_deref());
    let (heaps, placements) = alias::alias(graph, &instances, options.no_alias);
    for (instance, placement) in instances.iter_mut().zip(placements) {
        instance.placement = placement;
    }
    let memory_predecessors = alias::memory_predecessors(&instances);
    let sync = sync::sync(&unrolled, &accesses, &table, &memory_predecessors);
    let barriers = barriers::barriers(&accesses, &table, &sync.clocks);

    let submissions: Vec<Submission> = unrolled
        .slots
        .iter()
        .zip(&sync.waits)
        .zip(&sync.signals)
        .map(|((slot, &wait), &signal)| Submission {
            pass: slot.pass,
            frame: slot.frame,
            queue: slot.queue,
            waits: match wait {
                Some(w) => smallvec::SmallVec::from_buf([Wait {
                    queue: unrolled.slots[w].queue,
                    signal: sync.signals[w].unwrap_or(0),
                }]),
                None => smallvec::SmallVec::new(),
            },
            signal,
        })
        .collect();
    let culled: Vec<Culled> = live
        .iter()
        .enumerate()
        .filter(|(_, live)| !**live)
        .map(|(p, _)| Culled {
            pass: graph::PassId(p as u32),
            reason: cull::NO_PATH_TO_OUTPUT,
        })
        .collect();
    let transient = |i: &&schedule::Instance| graph.resource(i.resource).is_transient();
    let stats = Stats {
        passes: order.len(),
        culled: culled.len(),
        submissions: submissions.len(),
        barriers: barriers.items().len(),
        cross_queue_waits: submissions.iter().map(|s| s.waits.len()).sum(),
        transient_bytes_unaliased: instances.iter().filter(transient).map(|i| i.bytes).sum(),
        transient_bytes_aliased: heaps.iter().map(|h| h.bytes).sum(),
        transient_bytes_lower_bound: lifetimes::transient_lower_bound(graph, &instances),
        compile_us: 0.0,
    };
    let mut schedule = Schedule {
        frames: unrolled.frames,
        instances,
        heaps,
        submissions,
        barriers,
        accesses,
        culled,
        stats,
        memory_model: model.map(|m| m.target.clone()),
    };
    schedule.stats.compile_us = started.elapsed().as_secs_f64() * 1e6;
    Ok(schedule)
}
