//! [`FrameDesc`] to [`Graph`]: resolve names, check every rule of the format, derive dependencies.
//!
//! All errors are collected, not just the first, each at the span the [`SourceMap`] gives it.
//! Dependency derivation (and so the cycle check) runs only once names and ranges are sound.

use crate::desc::{FrameDesc, ResourceDesc};
use crate::error::{ErrorKind as K, GraphError};
use crate::graph::{Access, Graph, Inputs, Pass, Resource, touches};
use crate::parse::SourceMap;

mod dependencies;
mod names;
mod passes;
mod resources;
mod writers;
use dependencies::{check_acyclic, derive_deps};
use names::{NameIndex, duplicate};
use passes::resolve_passes;
use resources::resolve_resources;
use writers::{check_outputs_written, check_reads_have_writers, resolve_outputs};

pub const MAX_FRAMES_IN_FLIGHT: u32 = 4;
pub const MAX_TEXTURE_SIZE: u32 = 16384;
pub const MAX_LAYERS: u32 = 2048;

/// Validates a description. `map` gives spans (use `SourceMap::default()` for a description built in code).
pub fn validate(desc: &FrameDesc, map: &SourceMap) -> Result<Graph, Vec<GraphError>> {
    let mut errors = Vec::new();
    check_frame(desc, map, &mut errors);
    check_inputs(desc, map, &mut errors);
    // The graph's tables are allocated before the name index, which validation frees: a
    // block freed below them stays a hole in the heap, and the compile's larger peak then
    // reaches further into fresh pages.
    let tables = Tables::for_desc(desc);
    let by_name = NameIndex::new(desc.resources.iter().map(ResourceDesc::name));
    for (first, again) in by_name.duplicates() {
        let name = desc.resources[again].name();
        errors.push(duplicate(
            "resource",
            name,
            map.resource(first).field("name"),
            map.resource(again).field("name"),
        ));
    }
    let resources = resolve_resources(desc, map, tables.resources, &mut errors);
    let (passes, accesses) = resolve_passes(
        desc,
        map,
        &resources,
        &by_name,
        (tables.passes, tables.accesses),
        &mut errors,
    );
    let outputs = resolve_outputs(desc, map, &by_name, &mut errors);
    if !errors.is_empty() {
        return Err(errors);
    }
    let (touches, touch_start) = touches(&resources, &passes, &accesses);
    check_reads_have_writers(&resources, (&passes, &accesses), &touches, &mut errors);
    check_outputs_written(
        desc,
        map,
        &resources,
        (&touches, &touch_start),
        &outputs,
        &mut errors,
    );
    let deps = derive_deps(&resources, &touches);
    check_acyclic(&resources, (&passes, &accesses), &deps, &mut errors);
    if !errors.is_empty() {
        return Err(errors);
    }
    Ok(Graph {
        name: desc.name.clone(),
        resolution: desc.resolution,
        frames_in_flight: desc.frames_in_flight,
        resources,
        passes,
        accesses,
        outputs,
        deps,
        touches,
        touch_start,
        inputs: Inputs {
            values: desc.inputs.clone(),
            spans: map.inputs.clone(),
        },
    })
}

/// The graph's per-item tables, empty, sized for a description.
struct Tables {
    resources: Vec<Resource>,
    passes: Vec<Pass>,
    accesses: Vec<Access>,
}

impl Tables {
    fn for_desc(desc: &FrameDesc) -> Tables {
        let listed_accesses = desc
            .passes
            .iter()
            .map(|p| p.reads.len() + p.writes.len())
            .sum();
        Tables {
            resources: Vec::with_capacity(desc.resources.len()),
            passes: Vec::with_capacity(desc.passes.len()),
            accesses: Vec::with_capacity(listed_accesses),
        }
    }
}

fn check_frame(desc: &FrameDesc, map: &SourceMap, errors: &mut Vec<GraphError>) {
    if desc.frames_in_flight == 0 || desc.frames_in_flight > MAX_FRAMES_IN_FLIGHT {
        errors.push(
            GraphError::new(K::BadFrame, format!("frames_in_flight is {}", desc.frames_in_flight))
                .at(map.field("frames_in_flight"), "out of range")
                .help(format!("use 1 (frames run back to back) up to {MAX_FRAMES_IN_FLIGHT}; 2 lets async post overlap the next frame")),
        );
    }
    let (w, h) = desc.resolution;
    if w == 0 || h == 0 || w > MAX_TEXTURE_SIZE || h > MAX_TEXTURE_SIZE {
        errors.push(
            GraphError::new(K::BadFrame, format!("resolution {w}x{h} is out of range"))
                .at(map.field("resolution"), "here")
                .help(format!("width and height must be 1..={MAX_TEXTURE_SIZE}")),
        );
    }
}

fn check_inputs(desc: &FrameDesc, map: &SourceMap, errors: &mut Vec<GraphError>) {
    let seconds = desc.inputs.seconds_per_frame;
    if !(seconds.is_finite() && seconds >= 0.0) {
        errors.push(
            GraphError::new(
                K::BadFrame,
                format!("inputs.seconds_per_frame is {seconds}"),
            )
            .at(map.inputs.field("seconds_per_frame"), "not a usable clock")
            .help("a finite number of seconds >= 0 (0 holds the scene still; 1/30 is the default)"),
        );
    }
}
